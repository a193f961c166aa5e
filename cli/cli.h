/* spflow command line: subcommand entry points.  Each returns the process
 * exit status. */
#ifndef SPFLOW_CLI_H
#define SPFLOW_CLI_H

/* Exit statuses (SP_EXIT_*) and the NDJSON progress keys: shared with the
 * daemon. */
#include "spflow/sp_protocol.h"

#include <stddef.h>
#include <stdio.h>

int sp_cli_validate(int argc, char **argv);
int sp_cli_schema(int argc, char **argv);
int sp_cli_run(int argc, char **argv);
/* analyze_cmd.c: msd.csv, vacf.csv, analysis.json of a run directory */
int sp_cli_analyze(int argc, char **argv);
/* import_udf.c: a KAPSEL input UDF as a job document */
int sp_cli_import_udf(int argc, char **argv);
/* Thin HTTP client of spflowd (client.c): submit, status, watch, fetch. */
int sp_cli_client(const char *cmd, int argc, char **argv);

/* common.c */
/* 1 when argv[1..] asks for help (-h or --help before any "--"). */
int sp_cli_wants_help(int argc, char **argv);
/* The data directory of spflowd, the client and scripts/demo: $SPFLOW_DATA,
 * else $HOME/spflow-data.  *origin (may be NULL) says which. */
void sp_cli_data_dir(char *out, size_t n, const char **origin);
/* One redraw of the progress bar (carriage return, no newline). */
void sp_cli_bar(FILE *f, double fraction, long long step, long long steps, double steps_per_s,
                double eta_s);

#endif

/* spflow command line: subcommand entry points.  Each returns the process
 * exit status. */
#ifndef SPFLOW_CLI_H
#define SPFLOW_CLI_H

/* Exit statuses (SP_EXIT_*) and the NDJSON progress keys: shared with the
 * daemon. */
#include "spflow/sp_protocol.h"

int sp_cli_validate(int argc, char **argv);
int sp_cli_schema(int argc, char **argv);
int sp_cli_run(int argc, char **argv);
/* Thin HTTP client of spflowd (client.c): submit, status, watch, fetch. */
int sp_cli_client(const char *cmd, int argc, char **argv);

#endif

/* spflow command line: subcommand entry points.  Each returns the process
 * exit status. */
#ifndef SPFLOW_CLI_H
#define SPFLOW_CLI_H

/* Exit statuses shared by every subcommand (the daemon maps them to job
 * states). */
enum {
  SP_EXIT_OK = 0,       /* completed */
  SP_EXIT_FAILED = 1,   /* the run failed (numerical blow-up, I/O, ...) */
  SP_EXIT_USAGE = 2,    /* bad command line or invalid spec */
  SP_EXIT_STOPPED = 143 /* stopped by SIGTERM/SIGINT after writing a checkpoint */
};

int sp_cli_validate(int argc, char **argv);
int sp_cli_schema(int argc, char **argv);
int sp_cli_run(int argc, char **argv);
/* Thin HTTP client of spflowd (client.c): submit, status, watch, fetch. */
int sp_cli_client(const char *cmd, int argc, char **argv);

#endif

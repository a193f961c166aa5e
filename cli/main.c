/* spflow: command-line entry point (dispatch to subcommands). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "spflow/sp.h"

static void usage(FILE *f) {
  fprintf(f, "usage: spflow <command> [options]       (spflow <command> --help for each)\n"
             "\n"
             "run on this machine:\n"
             "  run JOB.json --out DIR     run a simulation\n"
             "  validate JOB.json          check a job document, list every error\n"
             "  schema                     print the JSON Schema of job documents\n"
             "  import-udf INPUT.udf       convert a KAPSEL input UDF into a job document\n"
             "  analyze DIR                MSD and velocity autocorrelation of a run's particles\n"
             "\n"
             "client of a running spflowd (token and port from the data directory):\n"
             "  submit JOB.json            submit a job, print its id\n"
             "  status [ID]                one job, or the list\n"
             "  watch ID                   follow a job's progress until it ends\n"
             "  fetch ID [NAME...]         download a job's files, check their sha256\n"
             "\n"
             "  version                    print the version\n"
             "\n"
             "environment: SPFLOW_DATA (data directory, default ~/spflow-data),\n"
             "SPFLOW_URL, SPFLOW_TOKEN (client), OMP_NUM_THREADS, SLURM_CPUS_PER_TASK (run)\n");
}

int main(int argc, char **argv) {
  if (argc < 2) {
    usage(stderr);
    return SP_EXIT_USAGE;
  }
  const char *cmd = argv[1];
  /* OpenMP threads that spin while they wait make a run 10x slower as soon
   * as another process takes a core (measured: 64^3 step 40 ms instead of
   * 27 ms, FFT 15 ms instead of 1 ms, on 2 cores with a load of 2).  libgomp
   * reads OMP_WAIT_POLICY when it loads, so set it and start again, unless
   * the user chose a policy. */
  if (!strcmp(cmd, "run") && !getenv("OMP_WAIT_POLICY")) {
    setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
    execv("/proc/self/exe", argv);
    /* exec failed: carry on with the default policy */
  }
  if (!strcmp(cmd, "run")) return sp_cli_run(argc - 1, argv + 1);
  if (!strcmp(cmd, "validate")) return sp_cli_validate(argc - 1, argv + 1);
  if (!strcmp(cmd, "schema")) return sp_cli_schema(argc - 1, argv + 1);
  if (!strcmp(cmd, "import-udf")) return sp_cli_import_udf(argc - 1, argv + 1);
  if (!strcmp(cmd, "analyze")) return sp_cli_analyze(argc - 1, argv + 1);
  if (!strcmp(cmd, "submit") || !strcmp(cmd, "status") || !strcmp(cmd, "watch") ||
      !strcmp(cmd, "fetch"))
    return sp_cli_client(cmd, argc - 1, argv + 1);
  if (!strcmp(cmd, "version") || !strcmp(cmd, "--version")) {
    printf("spflow %s\n", SP_VERSION_STRING);
    return 0;
  }
  if (!strcmp(cmd, "help") || !strcmp(cmd, "--help") || !strcmp(cmd, "-h")) {
    usage(stdout);
    return 0;
  }
  fprintf(stderr, "spflow: unknown command '%s'\n", cmd);
  usage(stderr);
  return SP_EXIT_USAGE;
}

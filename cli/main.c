/* spflow: command-line entry point (dispatch to subcommands). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "spflow/sp.h"

static void usage(FILE *f) {
  fprintf(f, "usage: spflow <command> [options]\n"
             "  run JOB.json --out DIR [--resume CHECKPOINT] [--threads N]\n"
             "      [--progress bar|ndjson[:FD]|none]   run a simulation\n"
             "  validate JOB.json                       check a job spec, list every error\n"
             "  schema                                  print the JSON Schema of job specs\n"
             "  submit|status|watch|fetch ...           client of a running spflowd\n"
             "  version                                 print the version\n");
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

/* Temporary stubs, replaced as the subcommands land. */
#include <stdio.h>

#include "cli.h"

int sp_cli_run(int argc, char **argv) { (void)argc; (void)argv; fprintf(stderr, "not yet\n"); return 2; }

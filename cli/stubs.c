/* Temporary stubs, replaced as the subcommands land. */
#include <stdio.h>

#include "cli.h"


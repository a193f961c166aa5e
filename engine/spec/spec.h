/* spflow engine: what the rest of the engine uses of engine/spec beyond the
 * public spflow/sp_spec.h.  The simulation includes this header only; the
 * spec layers never include the simulation. */
#ifndef SPFLOW_SPEC_SPEC_H
#define SPFLOW_SPEC_SPEC_H

#include <stddef.h>

#include "spflow/sp_params.h"

/* Whether a run of spec a may be resumed with spec b: every entry of the
 * table equal, after resolving the defaults that depend on other fields,
 * except those flagged SP__F_RESUME (name, steps, output).  On
 * a difference returns 0 and writes the JSON Pointer of the first
 * differing entry into where (n bytes). */
int sp__spec_resume_compatible(const sp_params *a, const sp_params *b, char *where, size_t n);

#endif

/* spflow engine, spec layer 3: operations on a whole sp_params, driven by
 * the table (the public ones are in spflow/sp_spec.h). */
#ifndef SPFLOW_SPEC_OPS_H
#define SPFLOW_SPEC_OPS_H

#include "ctx.h"
#include "spec.h"

/* Write the table defaults of tab into the struct at base. */
void sp__spec_fill_defaults(const sp__field *tab, char *base);
/* Fill optional-field defaults that depend on other fields (output.every,
 * checkpoint_every, species radius, fix_cell y in mode shear). */
void sp__spec_resolve(sp_params *p);
/* Species count clamped to [0, SP_MAX_SPECIES]. */
int sp__spec_nspecies(const sp_params *p);

/* Field-by-field equality over the table; on a difference returns 0 and
 * writes the JSON Pointer of the first differing field into where. */
int sp__spec_equal(const sp_params *a, const sp_params *b, char *where, size_t n);
/* sp__spec_resume_compatible (spec.h): the same without the SP__F_RESUME entries. */

#endif

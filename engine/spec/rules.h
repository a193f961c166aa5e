/* spflow engine, spec layer 5: the cross-field rules of a job. */
#ifndef SPFLOW_SPEC_RULES_H
#define SPFLOW_SPEC_RULES_H

#include "derived.h"

/* Section bits for skipping cross checks whose inputs already had errors. */
enum {
  SP__SEC_MODE = 1u << 0,
  SP__SEC_MESH = 1u << 1,
  SP__SEC_FLUID = 1u << 2,
  SP__SEC_SHEAR = 1u << 3,
  SP__SEC_ELECTROLYTE = 1u << 4,
  SP__SEC_PARTICLES = 1u << 5,
  SP__SEC_GRAVITY = 1u << 6,
  SP__SEC_TIME = 1u << 7,
  SP__SEC_STEPS = 1u << 8,
  SP__SEC_OUTPUT = 1u << 9,
  SP__SEC_OTHER = 1u << 10,
  SP__SEC_ALL = (1u << 11) - 1
};
/* Sections named by the errors items[from..count) of e. */
unsigned sp__spec_sections_of(const sp_spec_errors *e, int from);
/* Cross-field rules on a resolved p, skipping those that read a section in
 * `skip`.  Adds to errs; *nerr counts the errors added (errs may be NULL).
 * Returns SP_OK or SP_ENOMEM. */
int sp__spec_cross_check(const sp_params *p, unsigned skip, sp_spec_errors *errs, int *nerr);

#endif

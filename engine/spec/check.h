/* spflow engine, spec layer 6: per-field checks (sp_params_validate is
 * public); the number check the parser shares. */
#ifndef SPFLOW_SPEC_CHECK_H
#define SPFLOW_SPEC_CHECK_H

#include "rules.h"

/* Range, parity and integrality of a number (kind SP__T_INT or
 * SP__T_NUMBER) with bound b; got is the text of the received value.
 * Reports at c's pointer and returns 1 on an error. */
int sp__spec_check_number(sp__spec_ctx *c, int kind, const sp__bound *b, double v, const char *got);

#endif

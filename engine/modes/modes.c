/* spflow engine: the table of modes, indexed by sp_mode (sp_params.h; the
 * mode names are the spec's, params.c).  Adding a mode = one sp_mode_ops
 * in modes/ and one entry here. */
#include "modes.h"

static const sp_mode_ops *const sp__modes_table[] = {
    [SP_MODE_NAVIER_STOKES] = &sp__ns_ops,
    [SP_MODE_SHEAR] = &sp__shear_ops,
    [SP_MODE_ELECTROLYTE] = &sp__electrolyte_ops,
};

const sp_mode_ops *sp__modes_ops(const sp_params *p) {
  const int n = (int)(sizeof sp__modes_table / sizeof *sp__modes_table), mode = p->mode;
  if (mode == SP_MODE_SHEAR && p->shear.method == SP_SHEAR_LEES_EDWARDS) return &sp__shear_le_ops;
  return (mode >= 0 && mode < n) ? sp__modes_table[mode] : NULL;
}

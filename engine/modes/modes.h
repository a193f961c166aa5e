/* spflow engine: the modes (navier_stokes.c, shear.c, electrolyte.c). */
#ifndef SPFLOW_MODES_H
#define SPFLOW_MODES_H

#include "sim.h"

/* The plug-in of the parameters' mode (and shear method), NULL for a value
 * that is not an sp_mode. */
const sp_mode_ops *sp__modes_ops(const sp_params *p);

/* the entries of the table (modes.c) */
extern const sp_mode_ops sp__ns_ops;
extern const sp_mode_ops sp__shear_ops;
extern const sp_mode_ops sp__shear_le_ops; /* shear.method lees_edwards (shear_le.c) */
/* The largest |gamma| of the Lees-Edwards sheared grid (the stencils'
 * reach, profile.c): L_x / (2 L_y) for shear.method lees_edwards, else 0. */
double sp__shear_le_gamma_max(const sp_params *p);
extern const sp_mode_ops sp__electrolyte_ops;

#endif

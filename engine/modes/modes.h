/* spflow engine: the modes (navier_stokes.c, shear.c, electrolyte.c). */
#ifndef SPFLOW_MODES_H
#define SPFLOW_MODES_H

#include "sim.h"

/* The mode's plug-in, NULL for a value that is not an sp_mode. */
const sp_mode_ops *sp__modes_ops(int mode);

/* the entries of the table (modes.c) */
extern const sp_mode_ops sp__ns_ops;
extern const sp_mode_ops sp__shear_ops;
extern const sp_mode_ops sp__electrolyte_ops;

#endif

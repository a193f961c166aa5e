/* spflow engine: the modes (navier_stokes.c, shear.c, electrolyte.c). */
#ifndef SPFLOW_MODES_H
#define SPFLOW_MODES_H

#include "sim.h"

extern const sp_mode_ops sp__ns_ops;
extern const sp_mode_ops sp__shear_ops;
extern const sp_mode_ops sp__electrolyte_ops;

#endif

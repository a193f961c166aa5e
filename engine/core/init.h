/* spflow engine: initial particle configurations (init.c). */
#ifndef SPFLOW_INIT_H
#define SPFLOW_INIT_H

#include "sp_internal.h"

/* ---- initial configurations (init.c) ----------------------------------- */
/* Place p's particles (species order) into pos[3N], wrapped into the box,
 * reproducibly from p->seed.  For mode shear, y stays inside the channel
 * (away from the walls by the wall force range).  Returns SP_EINVAL with a
 * message naming particles.init when the configuration is impossible
 * (overlap-free placement not found within a bounded number of attempts,
 * lattice denser than close packing, particle larger than L/2): never hangs,
 * never overlaps.  vel/omega (may be NULL) receive the initial velocities
 * (user configuration; species velocity otherwise). */
int sp__init_positions(const sp_params *p, double *pos, double *vel, double *omega, sp_error *err);

#endif

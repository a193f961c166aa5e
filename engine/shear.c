/* spflow engine: mode shear (not implemented yet: the step is NULL, so
 * sp_sim_create refuses the mode with a clear message). */
#include "sp_sim.h"

const sp_mode_ops sp__shear_ops = {0};

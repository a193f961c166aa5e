/* spflow engine, spec layer 4: derived quantities (sp_params_derived is
 * public); the time-step limits the cross-field rules also use. */
#ifndef SPFLOW_SPEC_DERIVED_H
#define SPFLOW_SPEC_DERIVED_H

#include "ops.h"

/* K^2_max = sum_d (2 pi TRN_d / L_d)^2, TRN_d = floor((N_d + 2) / 3). */
double sp__spec_k2max(const sp_params *p);
/* Ion-diffusion limit 1/(kT Gamma_max K^2_max) of mode electrolyte. */
double sp__spec_dt_diffusion(const sp_params *p);

#endif

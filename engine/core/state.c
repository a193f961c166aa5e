/* spflow engine: the parts of the simulation state every mode shares --
 * failure messages, the observables list, the finiteness check, and the
 * transform of the constrained velocity back to spectral space. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "sim.h"

int sp__state_fail(sp_sim *s, int code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(s->errmsg, sizeof s->errmsg, fmt, ap);
  va_end(ap);
  return code;
}

/* u_k = P[FFT ur], truncated; refreshes the spectral sums. */
void sp__to_spectral(sp_sim *s) {
  for (int d = 0; d < 3; d++)
    sp__fft_r2c(s->fft, s->ur[d], s->uk[d]);
  if (s->pik) sp__fluid_pressure_impulse(&s->g, s->uk, s->pik);
  sp__fluid_project(&s->g, s->uk, 1, &s->ke_sum, &s->div_sum);
}

void sp__fix_cell(sp_sim *s) {
  if (s->g.x0 != 0) return; /* k = 0 lives on the first slab */
  for (int d = 0; d < 3; d++)
    if (s->p.fluid.fix_cell[d]) s->uk[d][0] = 0;
}

int sp__state_check_finite(sp_sim *s) {
  if (!isfinite(s->ke_sum))
    return sp__state_fail(s, SP_ENUMERIC, "step %lld: kinetic_energy is %g (the fluid blew up)",
                          (long long)s->step, s->ke_sum);
  for (int64_t i = 0; i < s->np; i++)
    for (int d = 0; d < 3; d++) {
      if (!isfinite(s->vel[3 * i + d]) || !isfinite(s->pos[3 * i + d]) ||
          !isfinite(s->omg[3 * i + d]))
        return sp__state_fail(
            s, SP_ENUMERIC,
            "step %lld: particle %lld velocity/position is not finite (v = %g %g %g)",
            (long long)s->step, (long long)i, s->vel[3 * i], s->vel[3 * i + 1], s->vel[3 * i + 2]);
      /* a particle crossing more than a box length per step is a blow-up */
      if (fabs(s->vel[3 * i + d]) * s->dt > s->g.L[d])
        return sp__state_fail(s, SP_ENUMERIC, "step %lld: particle %lld speed %g exceeds L/dt",
                              (long long)s->step, (long long)i, fabs(s->vel[3 * i + d]));
    }
  return SP_OK;
}

int sp__state_add_obs(sp_sim *s, const char *name, const char *suffix) {
  if (s->nobs >= SP_MAX_OBS) return SP_ENOMEM;
  char buf[64];
  snprintf(buf, sizeof buf, "%s%s", name, suffix);
  s->obs_names[s->nobs] = sp__strdup(buf);
  if (!s->obs_names[s->nobs]) return SP_ENOMEM;
  s->nobs++;
  return SP_OK;
}

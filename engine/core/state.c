/* spflow engine: the parts of the simulation state every mode shares --
 * failure messages, the observables list, the finiteness check, the
 * transform of the constrained velocity back to spectral space, and the
 * snapshot fields.
 *
 * Pressure (fluid.c, "pressure"): p = rho pi / dt, pi the constraint
 * impulse of the last step, plus with advection the advective pressure
 * p_a = -rho lap^{-1} div div (u u) of the current velocity. */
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

/* The fluid's fields: velocity, pressure; phi; then the mode's. */
int sp__state_fields(sp_sim *s, int want, sp_field_sink sink, void *ud) {
  const sp_params *p = &s->p;
  const sp_grid *g = &s->g;
  int rc = SP_OK;
  if (want & SP_OUT_VELOCITY) {
    for (int d = 0; d < 3; d++)
      sp__fft_c2r(s->fft, s->uk[d], s->ur[d]);
    rc = sink(ud, "u", 3, (const double *const *)s->ur, 0);
    if (rc) return rc;
  }
  if ((want & SP_OUT_PRESSURE) && s->pik) {
    const double c = p->fluid.rho / s->dt;
    for (size_t q = 0; q < g->ncplx; q++)
      s->pik[q] *= c;
    const double *out[3] = {s->ur[0], NULL, NULL};
    if (p->fluid.advection) {
      if (!(want & SP_OUT_VELOCITY))
        for (int d = 0; d < 3; d++)
          sp__fft_c2r(s->fft, s->uk[d], s->ur[d]);
      sp_cplx *w[5] = {s->nk[0], s->nk[1], s->nk[2], s->wc, s->wc2};
      sp__fluid_pressure_advective(g, s->fft, s->ur, w, p->fluid.rho, s->pik);
      sp__fft_c2r(s->fft, s->pik, s->wr);
      /* the -rho U_zz part, in real space */
      for (size_t q = 0; q < g->nreal; q++)
        s->wr[q] -= p->fluid.rho * s->ur[2][q] * s->ur[2][q];
      out[0] = s->wr;
    } else {
      sp__fft_c2r(s->fft, s->pik, s->ur[0]);
    }
    rc = sink(ud, "pressure", 1, out, 0);
    if (rc) return rc;
  }
  if (want & SP_OUT_PHI) {
    const double *phi[3] = {s->phisum, NULL, NULL};
    rc = sink(ud, "phi", 1, phi, 1);
    if (rc) return rc;
  }
  return s->mode_ops->fields ? s->mode_ops->fields(s, want, sink, ud) : SP_OK;
}

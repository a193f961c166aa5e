/* spflow engine: the imposed deformation of mode shear and the oscillatory
 * moduli, shared by its two methods (shear.c, shear_le.c; docs/method.md
 * §4.6).
 *
 * Strain and rate (shear.rate S, shear.oscillation {gamma_0, f}):
 *   gamma(t) = S t + gamma_0 sin(w t),   rate(t) = S + gamma_0 w cos(w t),
 *   w = 2 pi f  (steady: gamma_0 = 0).
 *
 * Moduli.  For a linear response sigma(t) = sigma_0 + gamma_0' [G' sin(w t)
 * + G'' cos(w t)] to the strain gamma_0' sin(w t) (gamma_0' the observed
 * amplitude: the walls method's mean profile carries 0.966 of the imposed
 * one), over n whole periods of N steps (derived.c makes a period a whole
 * number of steps when dt is auto) the discrete sums
 *   G'  = w sum sigma_k sin(w t_k) / sum rate_k cos(w t_k),
 *   G'' = w sum sigma_k cos(w t_k) / sum rate_k cos(w t_k)
 * are exact (discrete orthogonality of sin, cos and 1 over a period of
 * N >= 3 equally spaced samples; the constant sigma_0 and the steady rate
 * drop out), sigma_k and rate_k the stress and the observed rate of step
 * k at t_k.  A Newtonian fluid, sigma = eta rate, gives G' = 0 and
 * G'' = eta w to rounding.  The sums start at the first period boundary
 * after the summary's averaging start (output.average_from) and the
 * moduli are published at every period's end (0 before the first). */
#include "modes.h"

#include <math.h>

static double rheo_omega(const sp_params *p) {
  return p->shear.oscillating ? 2 * M_PI * p->shear.frequency : 0.0;
}

double sp__rheo_strain(const sp_params *p, double t) {
  const double w = rheo_omega(p);
  return p->shear.rate * t + (w > 0 ? p->shear.strain_amplitude * sin(w * t) : 0.0);
}

double sp__rheo_rate(const sp_params *p, double t) {
  const double w = rheo_omega(p);
  return p->shear.rate + (w > 0 ? p->shear.strain_amplitude * w * cos(w * t) : 0.0);
}

/* steps per period and the step the sums start after */
static void rheo_window(const sp_sim *s, int64_t *period, int64_t *start) {
  const sp_params *p = &s->p;
  const double f = p->output.average_from;
  const int64_t avg = f >= 1 ? (int64_t)f : (int64_t)floor(f * (double)p->steps);
  *period = (int64_t)llround(1.0 / (p->shear.frequency * s->dt));
  if (*period < 1) *period = 1;
  *start = (avg + *period - 1) / *period * *period;
}

void sp__rheo_sample(const sp_sim *s, double *acc, double stress, double rate) {
  if (!s->p.shear.oscillating) return;
  int64_t period, start;
  rheo_window(s, &period, &start);
  if (s->step <= start) return;
  const double w = rheo_omega(&s->p), c = cos(w * s->time), sn = sin(w * s->time);
  acc[0] += stress * sn;
  acc[1] += stress * c;
  acc[2] += rate * c;
  if ((s->step - start) % period == 0 && acc[2] != 0) {
    acc[3] = w * acc[0] / acc[2];
    acc[4] = w * acc[1] / acc[2];
  }
}

int sp__rheo_obs_setup(sp_sim *s) {
  static const char *const names[] = {"stress_in_phase", "stress_out_of_phase", "g_prime",
                                      "g_double_prime"};
  return s->p.shear.oscillating ? sp__state_add_obs_list(s, names, 4) : SP_OK;
}

int sp__rheo_observe(const sp_sim *s, const double *acc, double stress, double *v) {
  if (!s->p.shear.oscillating) return 0;
  const double w = rheo_omega(&s->p);
  v[0] = 2 * stress * sin(w * s->time);
  v[1] = 2 * stress * cos(w * s->time);
  v[2] = acc[3];
  v[3] = acc[4];
  return 4;
}

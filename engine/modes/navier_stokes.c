/* spflow engine: the Smoothed-Profile time step (mode navier_stokes).
 *
 * Model (Nakayama & Yamamoto, PRE 71, 036707 (2005); the seed paper §2;
 * docs/method.md §2.4, §3): one velocity field u is defined in the
 * whole box, inside the particles too, with
 *   du/dt + (u.grad)u = -grad p/rho + nu lap u + phi f_p,   div u = 0,
 *   M_i dV_i/dt = F_i^H + F_i^r,  I_i dW_i/dt = N_i^H + N_i^r,  dR_i/dt = V_i,
 * where phi = min(sum_i phi_i, 1) and phi f_p is the force that makes the
 * fluid move rigidly with the particles.  It is never formed: it is the
 * velocity correction (the rigidity constraint) below.
 *
 * One step, in this order (docs/method.md §3.5):
 *  1. u(x) = IFFT u_k (3 inverse); N_k = -P[i k.(uu)] (5 forward);
 *     u*_k = E u_k + (1 - E) N_k / (nu K^2)  (exact viscous factor).
 *     FIX_CELL: zero the mean of u*_k along the flagged axes.
 *  2. u*(x) = IFFT u*_k (3 inverse).
 *  3. R^{n+1} = R^n + dt (3 V^n - V^{n-1})/2, quaternion likewise (Euler at
 *     the first step); profiles phi_i at the new positions.
 *  4. F^H_i = (rho dV/dt) sum_x w_i (u* - V_i^n - W_i^n x r),
 *     N^H_i = (rho dV/dt) sum_x w_i r x (u* - V_i^n - W_i^n x r),
 *     with the coupling's weights w_i (core/coupling.c).
 *  5. V^{n+1} = V^n + dt (2 F^H + F^r(R^{n+1}) + F^r(R^n)) / (2M) (Euler
 *     at the first step), W likewise with the torques, I = 2/5 M a^2.
 *  6. Constraint: u <- u* + alpha (u_p - u*) with
 *     alpha u_p = sum_i w_i (V_i + W_i x r) (core/coupling.c); then
 *     u_k = P[FFT u] (3 forward).
 * particles.coupling = kapsel keeps the state in the 2/3 mask, as KAPSEL
 * (its u* comes from a truncated zeta), so u* and the products are
 * alias-free.  The default (relaxation) coupling keeps every mode but the
 * Nyquist planes and truncates only the advected velocity (a masked copy
 * before the products): truncating the constrained field once per step is
 * a filter whose strength per unit time grows as 1/dt (issue 18: at
 * xi = 1 dx it doubled the dt dependence of the drag).
 * 14 FFTs per step (KAPSEL v3 uses 20; the projection of the correction is
 * redundant, docs/method.md §3.3); 6 in the Stokes approximation
 * (fluid.advection = false drops the nonlinear term).
 *
 * Determinism: grid reductions are summed per plane and then in plane
 * order; particle-to-grid scatters run serially in particle order; all
 * other loops write disjoint data.  Hence the result depends on the thread
 * count only through FFTW's own work split.
 */
#include "modes.h"

static int ns_step(sp_sim *s) {
  sp_fluid *f = &s->fl;
  /* With particles u*_k is only needed as u*(x): it is made pre-scaled by
   * 1/N and transformed in place, without the scratch copy (u_k is rebuilt
   * from u* + f at the end of the step). */
  const double scale = s->np > 0 ? 1.0 / (double)f->g.ntot : 1.0;
  sp__fluid_advance_step(f, scale);
  sp__thermal_fluid(&s->thermal, &f->g, f->uk, f->visc, s->step,
                    s->np > 0 ? f->state_mask : SP_MASK_23, 0, SP_THERMAL_STREAM_FLUID, scale);
  int rc = sp__particles_fluid_step(s);
  if (rc) return rc;
  s->step++;
  s->time += s->dt;
  return sp__state_check_finite(s);
}

const sp_mode_ops sp__ns_ops = {.step = ns_step};

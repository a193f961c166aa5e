/* spflow engine: the Smoothed-Profile time step (mode navier_stokes).
 *
 * Model (Nakayama & Yamamoto, PRE 71, 036707 (2005); KAPSEL seed paper §2;
 * sp-method.md §1.4, §2, §3.1): one velocity field u is defined in the
 * whole box, inside the particles too, with
 *   du/dt + (u.grad)u = -grad p/rho + nu lap u + phi f_p,   div u = 0,
 *   M_i dV_i/dt = F_i^H + F_i^r,  I_i dW_i/dt = N_i^H + N_i^r,  dR_i/dt = V_i,
 * where phi = min(sum_i phi_i, 1) and phi f_p is the force that makes the
 * fluid move rigidly with the particles.  It is never formed: it is the
 * velocity correction (the rigidity constraint) below.
 *
 * One step, in this order (sp-method.md §3.1 / §12):
 *  1. u(x) = IFFT u_k (3 inverse); N_k = -P[i k.(uu)] (5 forward);
 *     u*_k = E u_k + (1 - E) N_k / (nu K^2)  (exact viscous factor).
 *     FIX_CELL: zero the mean of u*_k along the flagged axes.
 *  2. u*(x) = IFFT u*_k (3 inverse).
 *  3. R^{n+1} = R^n + dt (3 V^n - V^{n-1})/2, quaternion likewise (Euler at
 *     the first step); profiles phi_i at the new positions.
 *  4. F^H_i = (rho dV/dt) sum_x phit_i (u* - V_i^n - W_i^n x r),
 *     N^H_i = (rho dV/dt) sum_x phit_i r x (u* - V_i^n - W_i^n x r),
 *     with the overlap weight phit_i = phi_i / max(sum phi, 1).
 *  5. V^{n+1} = V^n + dt (2 F^H + F^r(R^{n+1}) + F^r(R^n)) / (2M) (Euler
 *     at the first step), W likewise with the torques, I = 2/5 M a^2.
 *  6. Constraint: u <- u* + phi (u_p - u*) with
 *     phi u_p = sum_i phit_i (V_i + W_i x r); then u_k = P[FFT u]
 *     (3 forward), truncated to the 2/3 mask.
 * The state is kept truncated, as in KAPSEL (its u* comes from a truncated
 * zeta), so u* and the products are alias-free.  Keeping the modes beyond
 * the mask in the state instead was tried: it changes the drag of a sphere
 * by -1 to -3 % (a = 4, xi = 2, default dt) and was not kept.
 * 14 FFTs per step (KAPSEL v3 uses 20; the projection of the correction is
 * redundant, sp-method.md §10.4); 6 in the Stokes approximation
 * (fluid.advection = false drops the nonlinear term).
 *
 * Determinism: grid reductions are summed per plane and then in plane
 * order; particle-to-grid scatters run serially in particle order; all
 * other loops write disjoint data.  Hence the result depends on the thread
 * count only through FFTW's own work split.
 */
#include <math.h>
#include <omp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sp_sim.h"

int sp__fail(sp_sim *s, int code, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(s->errmsg, sizeof s->errmsg, fmt, ap);
  va_end(ap);
  return code;
}

/* ---- small vector helpers ------------------------------------------------ */
static inline void sp__cross(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* dq/dt = 1/2 (0, W) o q for a space-frame angular velocity W. */
static void sp__qdot(const double q[4], const double w[3], double dq[4]) {
  dq[0] = -0.5 * (w[0] * q[1] + w[1] * q[2] + w[2] * q[3]);
  dq[1] = 0.5 * (q[0] * w[0] + w[1] * q[3] - w[2] * q[2]);
  dq[2] = 0.5 * (q[0] * w[1] + w[2] * q[1] - w[0] * q[3]);
  dq[3] = 0.5 * (q[0] * w[2] + w[0] * q[2] - w[1] * q[1]);
}

/* ---- accessors -------------------------------------------------------------- */
const char *sp_sim_errmsg(const sp_sim *s) { return s ? s->errmsg : "no simulation"; }
const sp_params *sp_sim_params(const sp_sim *s) { return &s->p; }
int64_t sp_sim_step_count(const sp_sim *s) { return s->step; }
double sp_sim_time(const sp_sim *s) { return s->time; }
double sp_sim_dt(const sp_sim *s) { return s->dt; }
int64_t sp_sim_nparticles(const sp_sim *s) { return s->np; }

int sp_sim_get_particles(const sp_sim *s, double *pos, double *vel, double *omega, double *force_h,
                         double *torque_h) {
  size_t n = (size_t)s->np * 3 * sizeof(double);
  if (pos) memcpy(pos, s->pos, n);
  if (vel) memcpy(vel, s->vel, n);
  if (omega) memcpy(omega, s->omg, n);
  if (force_h) memcpy(force_h, s->fh, n);
  if (torque_h) memcpy(torque_h, s->th, n);
  return SP_OK;
}

/* ---- particle-grid coupling ---------------------------------------------- */

/* Profiles at the current positions: stencil entries (parallel, disjoint
 * per particle) and phi_sum (serial scatter, fixed order). */
void sp__build_profiles(sp_sim *s) {
  const sp_params *p = &s->p;
  /* phi_sum is nonzero only on the previous stencils: clear those nodes
   * rather than the whole grid */
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    for (int m = 0; m < s->ent_n[i]; m++)
      s->phisum[e[m].idx] = 0;
  }
#pragma omp parallel for schedule(dynamic, 4)
  for (int64_t i = 0; i < s->np; i++) {
    const int sp = s->spec[i];
    s->ent_n[i] = sp__stencil_build(&s->g, &s->shape[sp], &s->pos[3 * i], s->rad[i],
                                    p->particles.xi, s->ent + s->ent_off[i]);
  }
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    for (int m = 0; m < s->ent_n[i]; m++)
      s->phisum[e[m].idx] += e[m].phi;
  }
}

/* Hydrodynamic force and torque from the fluid velocity ur (u*). */
void sp__hydro_force(sp_sim *s) {
  const double c = s->p.fluid.rho * s->g.dV / s->dt;
  const int rot = s->p.particles.rotation;
#pragma omp parallel for schedule(dynamic, 4)
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    const double *V = &s->vel[3 * i], *W = &s->omg[3 * i];
    double F[3] = {0, 0, 0}, N[3] = {0, 0, 0};
    for (int m = 0; m < s->ent_n[i]; m++) {
      const double ps = s->phisum[e[m].idx];
      const double w = ps > 1.0 ? e[m].phi / ps : e[m].phi;
      double wr[3] = {0, 0, 0};
      if (rot) sp__cross(W, e[m].r, wr);
      double du[3];
      for (int d = 0; d < 3; d++)
        du[d] = w * (s->ur[d][e[m].idx] - V[d] - wr[d]);
      double rxdu[3];
      sp__cross(e[m].r, du, rxdu);
      for (int d = 0; d < 3; d++) {
        F[d] += du[d];
        N[d] += rxdu[d];
      }
    }
    for (int d = 0; d < 3; d++) {
      s->fh[3 * i + d] = c * F[d];
      s->th[3 * i + d] = c * N[d];
    }
  }
}

/* Other forces at the current positions: pair forces (LJ family), gravity
 * with buoyancy, and each species' constant force and torque. */
int sp__other_forces(sp_sim *s) {
  const sp_params *p = &s->p;
  s->epot = 0;
  if (s->np == 0) return SP_OK;
  if (p->particles.lj.truncate != SP_LJ_NONE && s->np > 1) {
    /* mode shear: walls in y, so no periodic image across them */
    int rc =
        p->mode == SP_MODE_SHEAR
            ? sp__lj_forces_channel(s->cl, &s->lj, s->np, s->pos, s->rad, s->g.L, s->fr, &s->epot)
            : sp__lj_forces(s->cl, &s->lj, s->np, s->pos, s->rad, s->g.L, s->fr, &s->epot);
    if (rc) return sp__fail(s, rc, "pair forces failed at step %lld", (long long)s->step);
  } else {
    memset(s->fr, 0, (size_t)s->np * 3 * sizeof(double));
  }
  memset(s->tr, 0, (size_t)s->np * 3 * sizeof(double));
  const int gd = p->gravity.direction % 3;
  const double gsign = p->gravity.direction >= 3 ? 1.0 : -1.0;
  for (int64_t i = 0; i < s->np; i++) {
    const sp_species *sp = &p->particles.species[s->spec[i]];
    for (int d = 0; d < 3; d++) {
      s->fr[3 * i + d] += sp->force[d];
      s->tr[3 * i + d] += sp->torque[d];
    }
    if (p->gravity.g > 0) {
      const double a = s->rad[i];
      const double vol = 4.0 / 3.0 * M_PI * a * a * a;
      s->fr[3 * i + gd] += gsign * p->gravity.g * p->fluid.rho * (sp->mass_ratio - 1.0) * vol;
    }
  }
  if (p->mode == SP_MODE_SHEAR) { /* repulsive walls at y = 0 and y = L_y (forces.c) */
    double ew = 0;
    int rc = sp__wall_forces(&s->lj, s->np, s->pos, s->rad, s->g.L[1], s->fr, &ew);
    if (rc) return sp__fail(s, rc, "wall forces failed at step %lld", (long long)s->step);
    s->epot += ew;
  }
  return SP_OK;
}

/* Rigidity constraint: ur <- ur (1 - phi) + sum_i phit_i (V_i + W_i x r). */
void sp__constraint(sp_sim *s) {
  const sp_grid *g = &s->g;
  const int ny = g->n[1], nz = g->n[2];
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++) {
        const double ps = s->phisum[r];
        if (ps == 0) continue;
        const double keep = ps >= 1.0 ? 0.0 : 1.0 - ps;
        s->ur[0][r] *= keep;
        s->ur[1][r] *= keep;
        s->ur[2][r] *= keep;
      }
    }
  const int rot = s->p.particles.rotation;
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    const double *V = &s->vel[3 * i], *W = &s->omg[3 * i];
    for (int m = 0; m < s->ent_n[i]; m++) {
      const double ps = s->phisum[e[m].idx];
      const double w = ps > 1.0 ? e[m].phi / ps : e[m].phi;
      double wr[3] = {0, 0, 0};
      if (rot) sp__cross(W, e[m].r, wr);
      for (int d = 0; d < 3; d++)
        s->ur[d][e[m].idx] += w * (V[d] + wr[d]);
    }
  }
}

/* R^{n+1} (AB2; Euler at the first step), wrapped with image counters;
 * quaternions likewise, renormalised. */
void sp__advance_positions(sp_sim *s, int first) {
  const double dt = s->dt;
  const int rot = s->p.particles.rotation;
  for (int64_t i = 0; i < s->np; i++) {
    double *R = &s->pos[3 * i];
    for (int d = 0; d < 3; d++) {
      const double v = s->vel[3 * i + d], vo = s->vel_old[3 * i + d];
      R[d] += first ? dt * v : 0.5 * dt * (3.0 * v - vo);
      const double L = s->g.L[d];
      while (R[d] >= L) {
        R[d] -= L;
        s->img[3 * i + d]++;
      }
      while (R[d] < 0) {
        R[d] += L;
        s->img[3 * i + d]--;
      }
      /* R + L - L can round to exactly L */
      if (R[d] >= L) R[d] = 0;
    }
    if (rot) {
      double *q = &s->q[4 * i], dq[4];
      sp__qdot(q, &s->omg[3 * i], dq);
      double norm = 0;
      for (int c = 0; c < 4; c++) {
        q[c] += first ? dt * dq[c] : 0.5 * dt * (3.0 * dq[c] - s->qdot_old[4 * i + c]);
        norm += q[c] * q[c];
      }
      norm = 1.0 / sqrt(norm);
      for (int c = 0; c < 4; c++)
        q[c] *= norm;
      memcpy(&s->qdot_old[4 * i], dq, sizeof dq);
    }
  }
}

/* V^{n+1}, W^{n+1} from F^H (this step) and F^r at the new (fr) and old
 * (fr_old) positions. */
void sp__advance_velocities(sp_sim *s, int first) {
  const double dt = s->dt;
  const int rot = s->p.particles.rotation;
  for (int64_t i = 0; i < s->np; i++) {
    double *V = &s->vel[3 * i], *W = &s->omg[3 * i];
    memcpy(&s->vel_old[3 * i], V, 3 * sizeof(double));
    memcpy(&s->omg_old[3 * i], W, 3 * sizeof(double));
    const sp_species *sp = &s->p.particles.species[s->spec[i]];
    if (s->fixed[i]) {
      memcpy(V, sp->velocity, 3 * sizeof(double));
      if (rot) memcpy(W, sp->omega, 3 * sizeof(double));
      continue;
    }
    const double m = s->mass[i], inert = s->inertia[i];
    for (int d = 0; d < 3; d++) {
      const double fh = s->fh[3 * i + d], f1 = s->fr[3 * i + d], f0 = s->fr_old[3 * i + d];
      V[d] += first ? dt / m * (fh + f1) : 0.5 * dt / m * (2.0 * fh + f1 + f0);
      if (rot) {
        const double nh = s->th[3 * i + d], n1 = s->tr[3 * i + d], n0 = s->tr_old[3 * i + d];
        W[d] += first ? dt / inert * (nh + n1) : 0.5 * dt / inert * (2.0 * nh + n1 + n0);
      }
    }
  }
  memcpy(s->fr_old, s->fr, (size_t)s->np * 3 * sizeof(double));
  memcpy(s->tr_old, s->tr, (size_t)s->np * 3 * sizeof(double));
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

/* ---- the step ---------------------------------------------------------------- */
int sp__check_finite(sp_sim *s) {
  if (!isfinite(s->ke_sum))
    return sp__fail(s, SP_ENUMERIC, "step %lld: kinetic_energy is %g (the fluid blew up)",
                    (long long)s->step, s->ke_sum);
  for (int64_t i = 0; i < s->np; i++)
    for (int d = 0; d < 3; d++) {
      if (!isfinite(s->vel[3 * i + d]) || !isfinite(s->pos[3 * i + d]) ||
          !isfinite(s->omg[3 * i + d]))
        return sp__fail(s, SP_ENUMERIC,
                        "step %lld: particle %lld velocity/position is not finite (v = %g %g %g)",
                        (long long)s->step, (long long)i, s->vel[3 * i], s->vel[3 * i + 1],
                        s->vel[3 * i + 2]);
      /* a particle crossing more than a box length per step is a blow-up */
      if (fabs(s->vel[3 * i + d]) * s->dt > s->g.L[d])
        return sp__fail(s, SP_ENUMERIC, "step %lld: particle %lld speed %g exceeds L/dt",
                        (long long)s->step, (long long)i, fabs(s->vel[3 * i + d]));
    }
  return SP_OK;
}

static int sp__step_ns(sp_sim *s) {
  const int first = s->step == 0;
  const int adv = s->p.fluid.advection;
  if (adv)
    for (int d = 0; d < 3; d++)
      sp__fft_c2r(s->fft, s->uk[d], s->ur[d]);
  sp_cplx *w[5] = {s->nk[0], s->nk[1], s->nk[2], s->wc, s->wc2};
  /* With particles u*_k is only needed as u*(x): it is made pre-scaled by
   * 1/N and transformed in place, without the scratch copy (u_k is rebuilt
   * from u* + f at the end of the step). */
  const double scale = s->np > 0 ? 1.0 / (double)s->g.ntot : 1.0;
  sp__fluid_advance(&s->g, s->fft, s->uk, adv ? s->ur : NULL, w, s->nu, s->dt, s->visc, scale);
  sp__fix_cell(s);
  if (s->np > 0) {
    for (int d = 0; d < 3; d++)
      sp__fft_c2r_destroy(s->fft, s->uk[d], s->ur[d]);
    sp__advance_positions(s, first);
    sp__build_profiles(s);
    sp__hydro_force(s);
    int rc = sp__other_forces(s);
    if (rc) return rc;
    sp__advance_velocities(s, first);
    sp__constraint(s);
    sp__to_spectral(s);
  } else {
    sp__fluid_project(&s->g, s->uk, 1, &s->ke_sum, &s->div_sum);
  }
  s->step++;
  s->time += s->dt;
  return sp__check_finite(s);
}

int sp_sim_step(sp_sim *s, int64_t n) {
  if (!s) return SP_EINVAL;
  /* the thread count is a per-thread OpenMP setting: set it for the caller's
   * thread on every call, so simulations with different counts coexist */
  omp_set_num_threads(s->threads);
  for (int64_t t = 0; t < n; t++) {
    int rc;
    switch (s->p.mode) {
    case SP_MODE_NAVIER_STOKES: rc = sp__step_ns(s); break;
    case SP_MODE_SHEAR: rc = s->mode_ops ? s->mode_ops->step(s) : SP_ENOTSUP; break;
    case SP_MODE_ELECTROLYTE: rc = s->mode_ops ? s->mode_ops->step(s) : SP_ENOTSUP; break;
    default: rc = sp__fail(s, SP_ENOTSUP, "mode %d is not implemented", s->p.mode);
    }
    if (rc) return rc;
  }
  return SP_OK;
}

/* ---- observables -------------------------------------------------------------- */
int sp__add_obs(sp_sim *s, const char *name, const char *suffix) {
  if (s->nobs >= SP_MAX_OBS) return SP_ENOMEM;
  char buf[64];
  snprintf(buf, sizeof buf, "%s%s", name, suffix);
  s->obs_names[s->nobs] = sp__strdup(buf);
  if (!s->obs_names[s->nobs]) return SP_ENOMEM;
  s->nobs++;
  return SP_OK;
}

static const char *const sp__pobs[] = {"vp_x", "vp_y", "vp_z", "wp_x", "wp_y", "wp_z",
                                       "fh_x", "fh_y", "fh_z", "th_x", "th_y", "th_z"};

static int sp__setup_observables(sp_sim *s) {
  static const char *const base[] = {"step",
                                     "time",
                                     "kinetic_energy",
                                     "max_divergence",
                                     "mean_velocity_x",
                                     "mean_velocity_y",
                                     "mean_velocity_z"};
  int rc = 0;
  for (size_t i = 0; i < sizeof base / sizeof *base; i++)
    rc |= sp__add_obs(s, base[i], "");
  for (int c = 0; c < 12; c++)
    rc |= sp__add_obs(s, sp__pobs[c], "");
  if (s->p.particles.nspecies > 1)
    for (int sp = 0; sp < s->p.particles.nspecies; sp++) {
      char suf[16];
      snprintf(suf, sizeof suf, "_%d", sp);
      for (int c = 0; c < 12; c++)
        rc |= sp__add_obs(s, sp__pobs[c], suf);
    }
  return rc ? SP_ENOMEM : SP_OK;
}

int sp_sim_observable_count(const sp_sim *s) { return s->nobs; }
const char *sp_sim_observable_name(const sp_sim *s, int i) {
  return (i >= 0 && i < s->nobs) ? s->obs_names[i] : NULL;
}

/* Means of (V, W, F^H, N^H) over particles of species sp (-1 = all). */
static void sp__particle_means(const sp_sim *s, int sp, double out[12]) {
  memset(out, 0, 12 * sizeof(double));
  int64_t cnt = 0;
  for (int64_t i = 0; i < s->np; i++) {
    if (sp >= 0 && s->spec[i] != sp) continue;
    cnt++;
    for (int d = 0; d < 3; d++) {
      out[d] += s->vel[3 * i + d];
      out[3 + d] += s->omg[3 * i + d];
      out[6 + d] += s->fh[3 * i + d];
      out[9 + d] += s->th[3 * i + d];
    }
  }
  if (cnt)
    for (int c = 0; c < 12; c++)
      out[c] /= (double)cnt;
}

int sp_sim_observe(sp_sim *s, double *v) {
  const sp_grid *g = &s->g;
  int n = 0;
  v[n++] = (double)s->step;
  v[n++] = s->time;
  /* Parseval: sum_x |u|^2 = (1/N) sum_k w |u_k|^2 */
  v[n++] = 0.5 * s->p.fluid.rho * g->dV * s->ke_sum / (double)g->ntot;
  /* |div u(x)| <= (1/N) sum_k w |k.u_k| for every x: a rigorous bound on
   * the maximum divergence, without an extra inverse FFT. */
  v[n++] = s->div_sum / (double)g->ntot;
  for (int d = 0; d < 3; d++)
    v[n++] = creal(s->uk[d][0]) / (double)g->ntot;
  double m[12];
  sp__particle_means(s, -1, m);
  for (int c = 0; c < 12; c++)
    v[n++] = m[c];
  if (s->p.particles.nspecies > 1)
    for (int sp = 0; sp < s->p.particles.nspecies; sp++) {
      sp__particle_means(s, sp, m);
      for (int c = 0; c < 12; c++)
        v[n++] = m[c];
    }
  if (s->mode_ops && s->mode_ops->observe) return s->mode_ops->observe(s, v + n);
  return SP_OK;
}

/* ---- creation ---------------------------------------------------------------- */
void sp_sim_destroy(sp_sim *s) {
  if (!s) return;
  if (s->mode_ops && s->mode_ops->destroy) s->mode_ops->destroy(s);
  for (int d = 0; d < 3; d++) {
    sp__field_free(s->uk[d]);
    sp__field_free(s->ur[d]);
    sp__field_free(s->nk[d]);
  }
  sp__field_free(s->wr);
  sp__field_free(s->wc);
  sp__field_free(s->wc2);
  sp__field_free(s->pik);
  for (int d = 0; d < 3; d++)
    sp__free(s->visc[d]);
  sp__field_free(s->phisum);
  sp__fft_destroy(s->fft);
  void *parr[] = {s->spec,     s->img, s->rad,     s->mass,   s->inertia, s->fixed,
                  s->pos,      s->vel, s->omg,     s->q,      s->vel_old, s->omg_old,
                  s->qdot_old, s->fr,  s->tr,      s->fr_old, s->tr_old,  s->fh,
                  s->th,       s->ent, s->ent_off, s->ent_n};
  for (size_t i = 0; i < sizeof parr / sizeof *parr; i++)
    sp__free(parr[i]);
  for (int i = 0; i < SP_MAX_SPECIES; i++)
    sp__stencil_shape_free(&s->shape[i]);
  if (s->cl) sp__celllist_destroy(s->cl);
  for (int i = 0; i < s->nobs; i++)
    sp__free(s->obs_names[i]);
  sp__grid_free(&s->g);
  sp_params_free(&s->p);
  sp__free(s);
}

sp_sim *sp_sim_create(const sp_params *p, const sp_sim_opts *opts, sp_error *err) {
  const sp_mode_ops *ops = NULL;
  if (p->mode == SP_MODE_SHEAR && sp__shear_ops.step) ops = &sp__shear_ops;
  if (p->mode == SP_MODE_ELECTROLYTE && sp__electrolyte_ops.step) ops = &sp__electrolyte_ops;
  if (p->mode != SP_MODE_NAVIER_STOKES && !ops) {
    static const char *const names[] = {"navier_stokes", "shear", "electrolyte"};
    sp__seterr(err, SP_ENOTSUP, "mode", "mode: \"%s\" is not implemented yet in this version",
               (p->mode >= 0 && p->mode < 3) ? names[p->mode] : "?");
    return NULL;
  }
  sp_sim *s = sp__calloc(1, sizeof *s);
  if (!s) {
    sp__seterr(err, SP_ENOMEM, "", "out of memory");
    return NULL;
  }
  if (sp_params_copy(&s->p, p) != SP_OK) {
    sp__free(s);
    sp__seterr(err, SP_ENOMEM, "", "out of memory");
    return NULL;
  }
  p = &s->p;
  s->mode_ops = ops;
  s->threads = (opts && opts->threads > 0) ? opts->threads : omp_get_num_procs();
  omp_set_num_threads(s->threads);
  int rc = sp__grid_init(&s->g, p->mesh.n, p->mesh.dx, err);
  if (rc) goto fail;
  s->fft = sp__fft_create(&s->g, s->threads, err);
  if (!s->fft) goto fail;
  s->nu = p->fluid.eta / p->fluid.rho;
  s->dt = sp_params_derived(p).dt; /* auto: factor x the limits (params_check.c) */
  for (int d = 0; d < 3; d++) {
    s->uk[d] = sp__cfield_alloc(&s->g);
    s->ur[d] = sp__field_alloc(&s->g);
    if (!s->uk[d] || !s->ur[d]) goto oom;
    if (p->fluid.advection) {
      s->nk[d] = sp__cfield_alloc(&s->g);
      if (!s->nk[d]) goto oom;
    }
  }
  if (p->fluid.advection) {
    s->wr = sp__field_alloc(&s->g);
    s->wc = sp__cfield_alloc(&s->g);
    s->wc2 = sp__cfield_alloc(&s->g);
    if (!s->wr || !s->wc || !s->wc2) goto oom;
  }
  for (int d = 0; d < 3; d++) {
    s->visc[d] = sp__malloc((size_t)(d == 2 ? s->g.nzc : s->g.n[d]) * sizeof(double));
    if (!s->visc[d]) goto oom;
  }
  sp__fluid_visc_tables(&s->g, s->nu, s->dt, s->visc);
  s->phisum = sp__field_alloc(&s->g);
  if (!s->phisum) goto oom;
  if (p->output.fields & SP_OUT_PRESSURE) {
    s->pik = sp__cfield_alloc(&s->g);
    if (!s->pik) goto oom;
  }

  /* particles */
  s->np = sp_params_nparticles(p);
  const size_t np = (size_t)s->np;
#define SP__ALLOC(ptr, n)                                                                          \
  do {                                                                                             \
    (ptr) = sp__calloc((size_t)(n) > 0 ? (size_t)(n) : 1, sizeof *(ptr));                          \
    if (!(ptr)) goto oom;                                                                          \
  } while (0)
  SP__ALLOC(s->spec, np);
  SP__ALLOC(s->img, 3 * np);
  SP__ALLOC(s->rad, np);
  SP__ALLOC(s->mass, np);
  SP__ALLOC(s->inertia, np);
  SP__ALLOC(s->fixed, np);
  SP__ALLOC(s->pos, 3 * np);
  SP__ALLOC(s->vel, 3 * np);
  SP__ALLOC(s->omg, 3 * np);
  SP__ALLOC(s->q, 4 * np);
  SP__ALLOC(s->vel_old, 3 * np);
  SP__ALLOC(s->omg_old, 3 * np);
  SP__ALLOC(s->qdot_old, 4 * np);
  SP__ALLOC(s->fr, 3 * np);
  SP__ALLOC(s->tr, 3 * np);
  SP__ALLOC(s->fr_old, 3 * np);
  SP__ALLOC(s->tr_old, 3 * np);
  SP__ALLOC(s->fh, 3 * np);
  SP__ALLOC(s->th, 3 * np);
  SP__ALLOC(s->ent_off, np + 1);
  SP__ALLOC(s->ent_n, np);
#undef SP__ALLOC
  if (s->np > 0) {
    double rmax = 0;
    for (int sp = 0; sp < p->particles.nspecies; sp++) {
      const double a = sp_params_species_radius(p, sp);
      rc = sp__stencil_shape_init(&s->shape[sp], a, p->particles.xi, p->mesh.dx, err);
      if (rc) goto fail;
      if (a > rmax) rmax = a;
    }
    int64_t i = 0;
    size_t off = 0;
    for (int sp = 0; sp < p->particles.nspecies; sp++) {
      const sp_species *spc = &p->particles.species[sp];
      const double a = sp_params_species_radius(p, sp);
      for (int64_t c = 0; c < spc->count; c++, i++) {
        s->spec[i] = sp;
        s->rad[i] = a;
        s->mass[i] = spc->mass_ratio * p->fluid.rho * 4.0 / 3.0 * M_PI * a * a * a;
        s->inertia[i] = 0.4 * s->mass[i] * a * a;
        s->fixed[i] = spc->motion == SP_MOTION_FIXED;
        s->ent_off[i] = (int64_t)off;
        off += (size_t)s->shape[sp].count;
        s->q[4 * i] = 1.0;
      }
    }
    s->ent_off[s->np] = (int64_t)off;
    s->ent = sp__malloc(off * sizeof *s->ent);
    if (!s->ent) goto oom;
    rc = sp__init_positions(p, s->pos, s->vel, s->omg, err);
    if (rc) goto fail;
    if (!p->particles.rotation) memset(s->omg, 0, 3 * np * sizeof(double));
    s->lj.epsilon = p->particles.lj.epsilon;
    s->lj.powers = p->particles.lj.powers;
    s->lj.truncate = p->particles.lj.truncate;
    if (p->particles.lj.truncate != SP_LJ_NONE && s->np > 1) {
      s->cl = sp__celllist_create(s->g.L, sp__lj_cutoff(&s->lj, 2.0 * rmax), s->np, err);
      if (!s->cl) goto fail;
    }
  }
  sp__rng_seed(&s->rng, p->seed);

  /* Initial state (KAPSEL): fluid at rest, the particles' rigid motion
   * imposed once through the constraint. */
  memcpy(s->vel_old, s->vel, 3 * np * sizeof(double));
  memcpy(s->omg_old, s->omg, 3 * np * sizeof(double));
  for (size_t i = 0; i < np; i++)
    sp__qdot(&s->q[4 * i], &s->omg[3 * i], &s->qdot_old[4 * i]);
  if (s->np > 0) {
    sp__build_profiles(s);
    rc = sp__other_forces(s);
    if (rc) {
      sp__seterr(err, rc, "", "%s", s->errmsg);
      goto fail;
    }
    memcpy(s->fr_old, s->fr, 3 * np * sizeof(double));
    memcpy(s->tr_old, s->tr, 3 * np * sizeof(double));
    sp__constraint(s);
    sp__to_spectral(s);
    sp__fix_cell(s);
    sp__fluid_project(&s->g, s->uk, 1, &s->ke_sum, &s->div_sum);
  }
  if (s->mode_ops && s->mode_ops->init) {
    rc = s->mode_ops->init(s, err);
    if (rc) goto fail;
  }
  rc = sp__setup_observables(s);
  if (!rc && s->mode_ops && s->mode_ops->obs_setup) rc = s->mode_ops->obs_setup(s);
  if (rc) goto oom;
  return s;
oom:
  sp__seterr(err, SP_ENOMEM, "", "out of memory creating the simulation");
fail:
  sp_sim_destroy(s);
  return NULL;
}

/* ---- checkpoints ------------------------------------------------------------ *
 * Everything the next step reads: u_k, the particles with their previous
 * velocities, quaternion rates and non-hydrodynamic forces (AB2 and the
 * trapezoidal rule need them), image counters, step, time and the RNG.
 * F^H and N^H are stored too, so the particle state is complete. */
#define SP__CK_MAX 48
static int sp__ck_items(sp_sim *s, sp_ck_item *it, int64_t *meta_i, double *meta_d, int64_t *img64,
                        uint64_t *rngw) {
  int n = 0;
  const uint64_t np = (uint64_t)s->np;
  it[n++] = (sp_ck_item){"meta/step", SP_CK_I64, 1, {1}, meta_i};
  it[n++] = (sp_ck_item){"meta/time_dt_sums", SP_CK_F64, 1, {4}, meta_d};
  it[n++] = (sp_ck_item){"meta/rng", SP_CK_U64, 1, {4}, rngw};
  static const char *const un[3] = {"fluid/u_x", "fluid/u_y", "fluid/u_z"};
  for (int d = 0; d < 3; d++)
    it[n++] = (sp_ck_item){un[d],
                           SP_CK_F64,
                           4,
                           {(uint64_t)s->g.n[0], (uint64_t)s->g.n[1], (uint64_t)s->g.nzc, 2},
                           s->uk[d]};
  if (np) {
    struct {
      const char *name;
      double *p;
      int w;
    } pa[] = {{"particles/position", s->pos, 3},
              {"particles/velocity", s->vel, 3},
              {"particles/omega", s->omg, 3},
              {"particles/quaternion", s->q, 4},
              {"particles/velocity_old", s->vel_old, 3},
              {"particles/omega_old", s->omg_old, 3},
              {"particles/qdot_old", s->qdot_old, 4},
              {"particles/force_other_old", s->fr_old, 3},
              {"particles/torque_other_old", s->tr_old, 3},
              {"particles/force_h", s->fh, 3},
              {"particles/torque_h", s->th, 3}};
    for (size_t i = 0; i < sizeof pa / sizeof *pa; i++)
      it[n++] = (sp_ck_item){pa[i].name, SP_CK_F64, 2, {np, (uint64_t)pa[i].w}, pa[i].p};
    it[n++] = (sp_ck_item){"particles/image", SP_CK_I64, 2, {np, 3}, img64};
  }
  if (s->mode_ops && s->mode_ops->ck_items) n += s->mode_ops->ck_items(s, it + n);
  return n;
}

int sp_sim_save_checkpoint(sp_sim *s, const char *path) {
  sp_ck_item it[SP__CK_MAX];
  int64_t meta_i[1] = {s->step};
  double meta_d[4] = {s->time, s->dt, s->ke_sum, s->div_sum};
  uint64_t rngw[4];
  memcpy(rngw, s->rng.s, sizeof rngw);
  int64_t *img64 = sp__malloc(((size_t)s->np * 3 + 1) * sizeof(int64_t));
  if (!img64) return sp__fail(s, SP_ENOMEM, "out of memory writing a checkpoint");
  for (int64_t i = 0; i < 3 * s->np; i++)
    img64[i] = s->img[i];
  int n = sp__ck_items(s, it, meta_i, meta_d, img64, rngw);
  char *spec = sp_spec_to_json(&s->p);
  sp_error err = {0};
  int rc = spec ? sp__ckpt_write(path, it, n, spec, &err) : SP_ENOMEM;
  free(spec);
  sp__free(img64);
  if (rc) return sp__fail(s, rc, "checkpoint %s: %s", path, err.msg);
  return SP_OK;
}

/* The physics of two specs must agree for a resume: everything but steps,
 * output and name. */
static const char *sp__resume_mismatch(const sp_params *a, const sp_params *b) {
  if (a->mode != b->mode) return "mode";
  if (memcmp(a->mesh.n, b->mesh.n, sizeof a->mesh.n) || a->mesh.dx != b->mesh.dx) return "mesh";
  if (a->fluid.rho != b->fluid.rho || a->fluid.eta != b->fluid.eta ||
      a->fluid.advection != b->fluid.advection ||
      memcmp(a->fluid.fix_cell, b->fluid.fix_cell, sizeof a->fluid.fix_cell))
    return "fluid";
  if (a->particles.nspecies != b->particles.nspecies ||
      a->particles.radius != b->particles.radius || a->particles.xi != b->particles.xi ||
      a->particles.rotation != b->particles.rotation)
    return "particles";
  for (int i = 0; i < a->particles.nspecies; i++) {
    const sp_species *x = &a->particles.species[i], *y = &b->particles.species[i];
    if (x->count != y->count || x->mass_ratio != y->mass_ratio || x->charge != y->charge ||
        sp_params_species_radius(a, i) != sp_params_species_radius(b, i) ||
        x->motion != y->motion || memcmp(x->force, y->force, 24) ||
        memcmp(x->torque, y->torque, 24) || memcmp(x->velocity, y->velocity, 24) ||
        memcmp(x->omega, y->omega, 24))
      return "particles.species";
  }
  if (a->particles.lj.epsilon != b->particles.lj.epsilon ||
      a->particles.lj.powers != b->particles.lj.powers ||
      a->particles.lj.truncate != b->particles.lj.truncate)
    return "particles.lj";
  if (a->gravity.g != b->gravity.g || a->gravity.direction != b->gravity.direction)
    return "gravity";
  if (a->shear.rate != b->shear.rate) return "shear";
  if (memcmp(&a->electrolyte, &b->electrolyte, sizeof a->electrolyte)) return "electrolyte";
  return NULL;
}

int sp_sim_load_checkpoint(sp_sim *s, const char *path) {
  sp_ck_item it[SP__CK_MAX];
  int64_t meta_i[1];
  double meta_d[4];
  uint64_t rngw[4];
  int64_t *img64 = sp__malloc(((size_t)s->np * 3 + 1) * sizeof(int64_t));
  if (!img64) return sp__fail(s, SP_ENOMEM, "out of memory reading a checkpoint");
  /* The spec is checked before any state is read; a failure after that
   * leaves the simulation half-restored, and the caller must destroy it. */
  int n = sp__ck_items(s, it, meta_i, meta_d, img64, rngw);
  char *spec = NULL;
  sp_error err = {0};
  int rc = sp__ckpt_read(path, it, 0, &spec, &err);
  if (rc) {
    sp__free(img64);
    return sp__fail(s, rc, "checkpoint %s: %s", path, err.msg);
  }
  sp_params old;
  sp_spec_errors errs = {0};
  rc = spec ? sp_spec_parse(spec, strlen(spec), &old, &errs) : SP_EINVAL;
  sp__free(spec);
  sp_spec_errors_free(&errs);
  if (rc) {
    sp__free(img64);
    return sp__fail(s, SP_EINVAL, "checkpoint %s: its stored spec does not parse", path);
  }
  const char *mm = sp__resume_mismatch(&old, &s->p);
  sp_params_free(&old);
  if (mm) {
    sp__free(img64);
    return sp__fail(s, SP_EINVAL,
                    "checkpoint %s was written for a different %s; a resumed spec may differ "
                    "only in steps and output",
                    path, mm);
  }
  rc = sp__ckpt_read(path, it, n, NULL, &err);
  if (rc == SP_OK) {
    for (int64_t i = 0; i < 3 * s->np; i++)
      s->img[i] = (int32_t)img64[i];
    s->step = meta_i[0];
    s->time = meta_d[0];
    if (meta_d[1] != s->dt) rc = SP_EINVAL;
    memcpy(s->rng.s, rngw, sizeof rngw);
    s->ke_sum = meta_d[2];
    s->div_sum = meta_d[3];
  }
  sp__free(img64);
  if (rc == SP_EINVAL && err.msg[0] == 0)
    return sp__fail(s, rc, "checkpoint %s: time step differs (%.17g vs %.17g)", path, meta_d[1],
                    s->dt);
  if (rc) return sp__fail(s, rc, "checkpoint %s: %s", path, err.msg);
  /* derived state: the profiles at the restored positions (u_k is used as
   * stored: re-projecting it would change its last bits) */
  if (s->np > 0) sp__build_profiles(s);
  if (s->mode_ops && s->mode_ops->after_load) return s->mode_ops->after_load(s);
  return SP_OK;
}

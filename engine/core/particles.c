/* spflow engine: the particles' equations of motion (sp-method.md §3.1):
 *   R^{n+1} = R^n + dt (3 V^n - V^{n-1})/2  (Euler at the first step),
 *   q likewise with dq/dt = 1/2 (0, W) o q, renormalised,
 *   V^{n+1} = V^n + dt (2 F^H + F^r(R^{n+1}) + F^r(R^n)) / (2M),
 *   W likewise with the torques, I = 2/5 M a^2,
 * and the non-hydrodynamic forces F^r: LJ-family pairs, gravity with
 * buoyancy, each species' constant force and torque. */
#include <math.h>
#include <string.h>

#include "forces.h"
#include "sim.h"
#include "vec.h"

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

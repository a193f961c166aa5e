/* spflow engine: the Smoothed-Profile coupling between the particles and
 * the fluid (docs/method.md §2, §3.2-3.3; the step of navier_stokes.c's file comment, items
 * 3, 4 and 6):
 *   phi_i(x) = g(|x - R_i|) on each particle's stencil, phi = sum_i phi_i;
 *   F^H_i = (rho dV/dt) sum_x w_i (u* - V_i - W_i x r),
 *   N^H_i = (rho dV/dt) sum_x w_i r x (u* - V_i - W_i x r),
 *   u <- u* (1 - alpha) + sum_i w_i (V_i + W_i x r)   (rigidity constraint),
 * with alpha and w_i set by particles.coupling (issue 18):
 *
 * "kapsel" (KAPSEL): alpha = min(phi, 1), w_i = phi_i / max(phi, 1), once
 * per step.  Per unit time the interface fluid relaxes to the particle at
 * the rate -ln(1 - phi)/dt, so the model itself depends on dt: as dt -> 0
 * every node with phi > 0 locks to the particle and the hydrodynamic
 * radius grows towards a + xi/2 (measured, one sphere a = 4, xi = 2,
 * L = 32: a_h = 3.79, 3.96, 4.11, 4.23, 4.34 at dt factors 2, 1, 0.5,
 * 0.25, 0.125).
 *
 * "relaxation" (default) fixes the relaxation instead: the constraint is
 * the exact solution over dt of the penalty du/dt = chi (u_p - u),
 * chi = -ln(1 - phi)/tau, tau = 3 dx^2/(4 pi^2 nu) (the large-grid default
 * step, so both couplings coincide at dt = tau):
 *   alpha = 1 - (1 - phi)^q,  q = dt/tau  (alpha = 1 where phi >= 1),
 *   w_i = alpha phi_i / phi,
 * a Brinkman penalisation (Angot, Bruneau & Fabrie, Numer. Math. 81, 497
 * (1999)) that is a fixed function of a/dx, xi/dx, applied after the
 * viscous step as a direct forcing (Uhlmann, J. Comput. Phys. 209, 448
 * (2005)); the splitting error is first order in dt, ~ nu dt/xi^2.  The
 * backward-Euler form alpha = q phi/(1 - phi + q phi) was tried: twice
 * the dt dependence.  F^H uses the same w_i, so the exchanged momentum is
 * the correction's (total momentum conserved with the excess mass
 * M - rho dV sum w_i).  Cost: one exp/log1p per interface node and entry.
 *
 * Determinism: the per-particle loops write disjoint data; the scatters
 * into grid fields run serially in particle order. */
#include <string.h>

#include "sim.h"
#include "vec.h"

/* Walls (mode shear, modes/shear.c): drop profile entries on or behind a
 * wall (node y <= 0 or y >= L_y, the part of phi_i the periodic stencil
 * would wrap onto the opposite wall), so the two wall planes are always
 * fluid. */
static void sp__coupling_cut_walls(sp_sim *s) {
  const double L = s->fl.g.L[1], h = 0.5 * s->fl.g.dx;
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < s->np; i++) {
    sp_stencil_entry *e = s->ent + s->ent_off[i];
    const double y = s->pos[3 * i + 1];
    int n = 0;
    for (int q = 0; q < s->ent_n[i]; q++) {
      const double yu = y + e[q].r[1]; /* unwrapped node y */
      if (yu > h && yu < L - h) e[n++] = e[q];
    }
    s->ent_n[i] = n;
  }
}

/* Profiles at the current positions: stencil entries (parallel, disjoint
 * per particle) and phi_sum (serial scatter, fixed order). */
void sp__coupling_profiles(sp_sim *s) {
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
    s->ent_n[i] = sp__stencil_build(&s->fl.g, &s->shape[sp], &s->pos[3 * i], s->rad[i],
                                    p->particles.xi, s->ent + s->ent_off[i]);
  }
  if (s->walls) sp__coupling_cut_walls(s);
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    for (int m = 0; m < s->ent_n[i]; m++)
      s->phisum[e[m].idx] += e[m].phi;
  }
}

/* Hydrodynamic force and torque from the fluid velocity ur (u*). */
void sp__coupling_hydro_force(sp_sim *s) {
  const double c = s->p.fluid.rho * s->fl.g.dV / s->dt;
  const int rot = s->p.particles.rotation;
#pragma omp parallel for schedule(dynamic, 4)
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    const double *V = &s->vel[3 * i], *W = &s->omg[3 * i];
    double F[3] = {0, 0, 0}, N[3] = {0, 0, 0};
    for (int m = 0; m < s->ent_n[i]; m++) {
      const double ps = s->phisum[e[m].idx];
      const double w = sp__cw(s, ps, e[m].phi);
      double wr[3] = {0, 0, 0};
      if (rot) sp__cross(W, e[m].r, wr);
      double du[3];
      for (int d = 0; d < 3; d++)
        du[d] = w * (s->fl.ur[d][e[m].idx] - V[d] - wr[d]);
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

/* Rigidity constraint: ur <- ur (1 - alpha) + sum_i w_i (V_i + W_i x r). */
void sp__coupling_constraint(sp_sim *s) {
  const sp_grid *g = &s->fl.g;
  const int ny = g->n[1], nz = g->n[2];
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++) {
        const double ps = s->phisum[r];
        if (ps == 0) continue;
        const double keep = sp__ckeep(s, ps);
        s->fl.ur[0][r] *= keep;
        s->fl.ur[1][r] *= keep;
        s->fl.ur[2][r] *= keep;
      }
    }
  const int rot = s->p.particles.rotation;
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    const double *V = &s->vel[3 * i], *W = &s->omg[3 * i];
    for (int m = 0; m < s->ent_n[i]; m++) {
      const double ps = s->phisum[e[m].idx];
      const double w = sp__cw(s, ps, e[m].phi);
      double wr[3] = {0, 0, 0};
      if (rot) sp__cross(W, e[m].r, wr);
      for (int d = 0; d < 3; d++)
        s->fl.ur[d][e[m].idx] += w * (V[d] + wr[d]);
    }
  }
}

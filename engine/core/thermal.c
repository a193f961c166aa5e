/* spflow engine: fluctuating hydrodynamics -- the thermal noise of the fluid
 * (docs/method.md §12).
 *
 * Landau-Lifshitz fluctuating hydrodynamics (Landau & Lifshitz, Fluid
 * Mechanics, 2nd ed., §132; Fox & Uhlenbeck, Phys. Fluids 13, 1893 (1970)):
 *   rho (du/dt + u.grad u) = -grad p + eta lap u + div s,   div u = 0,
 *   <s_ab(x,t) s_cd(x',t')> = 2 kT eta (d_ac d_bd + d_ad d_bc - 2/3 d_ab d_cd)
 *                             d(x - x') d(t - t').
 * On the periodic grid, per Fourier mode k != 0 and per direction e
 * transverse to k (the Leray projection removes the rest), the linear part
 * is an Ornstein-Uhlenbeck process
 *   du_k = -nu K^2 u_k dt + sqrt(2 nu K^2 kT N / (rho dV)) dW_k,
 * (u_k: the unnormalised forward transform of the node values, N nodes,
 * dV = dx^3), whose exact solution over one step is
 *   u_k(t + dt) = E u_k(t) + sqrt((1 - E^2) N kT / (rho dV)) zeta_k,
 *   E = exp(-nu K^2 dt),  zeta_k a unit complex Gaussian transverse vector:
 * the same exact viscous factor as the deterministic step (fluid.c), so the
 * stationary spectrum is <|u_k.e|^2> = N kT / (rho dV) per transverse
 * direction for any dt, i.e. every real degree of freedom of u(x) carries
 * kT / 2 with the mass rho dV (equipartition of the discrete fluid; the
 * exponential integrator of Delong, Griffith, Vanden-Eijnden & Donev, PRE 87,
 * 033302 (2013), for the Stokes part).  The advection term (held constant
 * over the step, fluid.c) is added unchanged.  k = 0 has E = 1 and no noise:
 * the total momentum is conserved.  Hermitian symmetry: on the planes
 * k_z = 0 (and k_z = N_z/2) of the half spectrum the mode -k is stored too;
 * both draw the noise of the one with the smaller global index, -k takes its
 * complex conjugate, so u(x) stays real; a self-conjugate mode (every index
 * 0 or N_d/2) would take a real zeta of unit variance (the kept modes have
 * none but k = 0).
 *
 * Lees-Edwards (modes/shear_le.c): the same with the row's exact factor
 * over the step (g->le.visc_row, set while the fluid advances) and the lab
 * wavevector at the start of the step for the transverse directions.
 *
 * Mode shear's doubled grid (fields even in y for u_x, u_z, odd for u_y):
 * the noise is the orthogonal projection of the periodic noise onto that
 * parity, zeta_sym(k) = [zeta(k) + R zeta(k~)] / 2, k~ = (k_x, -k_y, k_z),
 * R = diag(1, -1, 1), with twice the variance (m = 2): the energy of the
 * physical half is half that of the doubled field, so its Gibbs measure on
 * the symmetric fields has the covariance (2 kT / (rho dV)) P_sym.  The
 * projection commutes with E and the Leray projector, so the exactness above
 * is kept.
 *
 * The Gaussians are counter-based (Philox4x64-10: Salmon, Moraes, Dror &
 * Shaw, "Parallel random numbers: as easy as 1, 2, 3", SC'11; Random123):
 * key = (seed, stream), counter = (step, global mode index, 0, 0); one
 * call gives four 53-bit uniforms, made into four normals by Box-Muller
 * (Box & Muller, Ann. Math. Statist. 29, 610 (1958)).  The noise is a pure
 * function of (seed, step, mode): independent of threads and of how the
 * spectrum is spread over MPI ranks, and a checkpoint needs nothing but the
 * step (the seed is in the spec, which a resume must keep).
 */
#include "thermal.h"

#include <Random123/philox.h>
#include <math.h>

#include "fluid.h"
#include "sim.h"
#include "vec.h"

#define SQRT1_2 0.70710678118654752440

void sp__thermal_init(sp_thermal *t, double kT, double rho, double dV, uint64_t seed) {
  t->kT = kT;
  t->var = kT > 0 ? kT / (rho * dV) : 0;
  t->seed = seed;
}

/* four standard normals from one Philox block */
static void normals4(uint64_t seed, uint64_t stream, uint64_t step, uint64_t idx, double n[4]) {
  philox4x64_ctr_t c = {{step, idx, 0, 0}};
  philox4x64_key_t k = {{seed, stream}};
  philox4x64_ctr_t r = philox4x64(c, k);
  for (int q = 0; q < 4; q += 2) {
    const double u1 = ((double)(r.v[q] >> 11) + 0.5) * 0x1p-53; /* (0, 1) */
    const double u2 = (double)(r.v[q + 1] >> 11) * 0x1p-53;
    const double rad = sqrt(-2.0 * log(u1)), th = 2.0 * M_PI * u2;
    n[q] = rad * cos(th);
    n[q + 1] = rad * sin(th);
  }
}

/* e1, e2: an orthonormal pair transverse to k != 0 (e1 ~ k x the axis
 * along which |k_d| is smallest, e2 = k^ x e1) */
static void transverse_basis(const double kv[3], double e1[3], double e2[3]) {
  int a = 0;
  for (int d = 1; d < 3; d++)
    if (fabs(kv[d]) < fabs(kv[a])) a = d;
  double ax[3] = {0, 0, 0};
  ax[a] = 1;
  e1[0] = kv[1] * ax[2] - kv[2] * ax[1];
  e1[1] = kv[2] * ax[0] - kv[0] * ax[2];
  e1[2] = kv[0] * ax[1] - kv[1] * ax[0];
  const double n1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  const double kn = sqrt(kv[0] * kv[0] + kv[1] * kv[1] + kv[2] * kv[2]);
  for (int d = 0; d < 3; d++)
    e1[d] /= n1;
  e2[0] = (kv[1] * e1[2] - kv[2] * e1[1]) / kn;
  e2[1] = (kv[2] * e1[0] - kv[0] * e1[2]) / kn;
  e2[2] = (kv[0] * e1[1] - kv[1] * e1[0]) / kn;
}

void sp__thermal_zeta(const sp_thermal *t, const sp_grid *g, int64_t step, uint64_t stream, int i,
                      int j, int k, sp_cplx z[3]) {
  const int nx = g->n[0], ny = g->n[1], nzc = g->nzc;
  int conj = 0, self = 0;
  if (k == 0 || 2 * k == g->n[2]) { /* the stored plane holds -k too */
    const int ip = (nx - i) % nx, jp = (ny - j) % ny;
    if (ip == i && jp == j)
      self = 1;
    else if ((int64_t)ip * ny + jp < (int64_t)i * ny + j) {
      i = ip;
      j = jp;
      conj = 1;
    }
  }
  /* the lab wavevector (Lees-Edwards: K_y = k_y - gamma k_x, grid.h) */
  const double kv[3] = {g->k[0][i], g->k[1][j] - g->le.gamma * g->k[0][i], g->k[2][k]};
  if (kv[0] == 0 && kv[1] == 0 && kv[2] == 0) {
    z[0] = z[1] = z[2] = 0;
    return;
  }
  double n[4], e1[3], e2[3];
  normals4(t->seed, stream, (uint64_t)step,
           ((uint64_t)i * (uint64_t)ny + (uint64_t)j) * (uint64_t)nzc + (uint64_t)k, n);
  transverse_basis(kv, e1, e2);
  const double h = self ? 1.0 : SQRT1_2, im = self ? 0.0 : (conj ? -SQRT1_2 : SQRT1_2);
  for (int d = 0; d < 3; d++)
    z[d] = (h * n[0] + I * im * n[1]) * e1[d] + (h * n[2] + I * im * n[3]) * e2[d];
}

void sp__thermal_fluid(const sp_thermal *t, const sp_grid *g, sp_cplx *u[3], double *const visc[3],
                       int64_t step, int mask, int mirror_y, uint64_t stream, double scale) {
  if (!(t->kT > 0)) return;
  const int nzc = g->nzc, ny = g->n[1];
  const double nvar = (double)g->ntot * t->var * (mirror_y ? 2.0 : 1.0);
  SP__FOR_LOCAL_MODES(g, pl, row) {
    if (2 * row.i == g->n[0] || 2 * row.j == ny) continue; /* Nyquist planes: never kept */
    if (mask == SP_MASK_23 && !row.keep) continue;
    const double exy = sp__fluid_row_visc(g, visc, &row);
    for (int k = 0; k < nzc; k++) {
      if (2 * k == g->n[2] || (mask == SP_MASK_23 && !g->keep[2][k])) continue;
      if (k == 0 && row.kx == 0 && row.ky == 0) continue; /* k = 0: E = 1, no noise */
      const double e = exy * visc[2][k];
      const double amp = scale * sqrt((1.0 - e * e) * nvar);
      sp_cplx z[3];
      sp__thermal_zeta(t, g, step, stream, row.i, row.j, k, z);
      if (mirror_y) {
        sp_cplx zm[3];
        sp__thermal_zeta(t, g, step, stream, row.i, (ny - row.j) % ny, k, zm);
        z[0] = 0.5 * (z[0] + zm[0]);
        z[1] = 0.5 * (z[1] - zm[1]);
        z[2] = 0.5 * (z[2] + zm[2]);
      }
      const size_t c = row.c + (size_t)k;
      for (int d = 0; d < 3; d++)
        u[d][c] += amp * z[d];
    }
  }
}

/* ---- the coupling's noise (docs/method.md §12.3) ------------------------- */

/* standard normals of real node g (global index) at `step`, three of them */
static void node_normals(const sp_thermal *t, int64_t step, uint64_t gidx, double n[3]) {
  double n4[4];
  normals4(t->seed, SP_THERMAL_STREAM_COUPLING, (uint64_t)step, gidx, n4);
  n[0] = n4[0];
  n[1] = n4[1];
  n[2] = n4[2];
}

static uint64_t node_global(const sp_grid *g, size_t idx) {
  const size_t nzp = (size_t)g->nzp, ny = (size_t)g->n[1];
  const size_t k = idx % nzp, j = (idx / nzp) % ny, il = idx / (nzp * ny);
  return (((uint64_t)il + (uint64_t)g->x0) * ny + j) * (uint64_t)g->n[2] + k;
}

/* zeta at node idx: sigma sqrt(1 - keep^2) xi */
static void node_zeta(const sp_sim *s, size_t idx, double z[3]) {
  const double ps = s->phisum[idx];
  const double keep = sp__ckeep(s, ps);
  const double b = sqrt(s->thermal.var * (1.0 - keep * keep));
  node_normals(&s->thermal, s->step, node_global(&s->fl.g, idx), z);
  for (int d = 0; d < 3; d++)
    z[d] *= b;
}

void sp__thermal_coupling(sp_sim *s) {
  if (!(s->thermal.kT > 0) || s->np == 0) return;
  const int rot = s->p.particles.rotation;
  /* per particle: sum zeta, sum r x zeta, sum w, sum w r^2 */
  double *buf = sp__coupling_sums_begin(s, 8);
#pragma omp parallel for schedule(dynamic, 4)
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    for (int m = 0; m < s->ent_n[i]; m++) {
      double z[3], rz[3];
      node_zeta(s, (size_t)e[m].idx, z);
      sp__cross(e[m].r, z, rz);
      double *S = sp__coupling_sums_at(s, buf, 8, i, &e[m]);
      for (int d = 0; d < 3; d++) {
        S[d] += z[d];
        S[3 + d] += rz[d];
      }
      S[6] += e[m].w;
      S[7] += e[m].w * (e[m].r[0] * e[m].r[0] + e[m].r[1] * e[m].r[1] + e[m].r[2] * e[m].r[2]);
    }
  }
  /* the sums stay in the simulation's buffer until the next sums_begin */
  const double *S = sp__coupling_sums_end(s, 8);
  /* add zeta at every node inside a profile, then remove each particle's
   * rigid part */
  const sp_grid *g = &s->fl.g;
  const int ny = g->n[1], nz = g->n[2];
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++) {
        if (s->phisum[r] == 0) continue;
        double z[3];
        node_zeta(s, r, z);
        for (int d = 0; d < 3; d++)
          s->fl.ur[d][r] += z[d];
      }
    }
  for (int64_t i = 0; i < s->np; i++) {
    const sp_stencil_entry *e = s->ent + s->ent_off[i];
    /* the rigid part of zeta: V = sum zeta / sum w, W = sum r x zeta / (2/3 sum w r^2) */
    const double *q = S + 8 * i;
    double V[3], W[3];
    for (int d = 0; d < 3; d++) {
      V[d] = q[6] > 0 ? q[d] / q[6] : 0;
      W[d] = rot && q[7] > 0 ? q[3 + d] / ((2.0 / 3.0) * q[7]) : 0;
    }
    for (int m = 0; m < s->ent_n[i]; m++) {
      double wr[3];
      sp__cross(W, e[m].r, wr);
      for (int d = 0; d < 3; d++)
        s->fl.ur[d][e[m].idx] -= e[m].w * (V[d] + wr[d]);
    }
  }
}

/* spflow engine: incompressible spectral Navier-Stokes on the periodic grid.
 *
 *   du/dt + (u.grad)u = -grad p / rho + nu lap u  [+ body forces],  div u = 0
 *
 * State: the solenoidal Fourier coefficients u_k (3 components), which is
 * equivalent to KAPSEL's reduced vorticity (docs/method.md §1.3) but simpler.
 * The pressure is never formed: the Leray projector P_k = I - k k / K^2
 * removes gradients.
 *
 * Nonlinear term in divergence form, pseudo-spectrally (docs/method.md §3.1):
 * the dyad U = u u is formed in real space; its isotropic part is a gradient
 * and drops under P, so only the five combinations U_xx - U_zz, U_yy - U_zz,
 * U_xy, U_xz, U_yz are transformed (5 forward FFTs), and
 *   N_k = -P_k [ i k . U'_k ]
 * with every mode outside the 2/3 mask zeroed (the velocity itself is kept
 * de-aliased, so the products are alias-free; Orszag 1971).
 *
 * Time integration: exact viscous integrating factor with N held constant
 * over the step ("slaved Euler", KAPSEL v3):
 *   u_k(t + dt) = E u_k + (1 - E) N_k / (nu K^2),   E = exp(-nu K^2 dt),
 * so the viscous term imposes no stability limit of its own; the k = 0
 * mode (mean velocity) only changes by body forces and FIX_CELL.
 */
#include <math.h>
#include <string.h>

#include "fluid.h"

void sp__fluid_project(const sp_grid *g, sp_cplx *u[3], int dealias, double *ke_sum,
                       double *div_sum) {
  const int nzc = g->nzc;
  /* per-plane partial sums, added in plane order afterwards: the result
   * does not depend on the number of threads or their scheduling */
  SP__FOR_KPLANES(g, pl) {
    double ke = 0, dv = 0;
    SP__FOR_KROWS(g, pl, w) {
      const double kx = w.kx, ky = w.ky;
      size_t c = w.c;
      for (int k = 0; k < nzc; k++, c++) {
        if (dealias == SP_MASK_NYQUIST
                ? (2 * w.i == g->n[0] || 2 * w.j == g->n[1] || 2 * k == g->n[2])
                : dealias && !(w.keep && g->keep[2][k])) {
          u[0][c] = u[1][c] = u[2][c] = 0;
          continue;
        }
        const double kz = g->k[2][k];
        const double k2 = kx * kx + ky * ky + kz * kz;
        sp_cplx ux = u[0][c], uy = u[1][c], uz = u[2][c];
        if (k2 > 0) {
          sp_cplx kdu = (kx * ux + ky * uy + kz * uz) / k2;
          ux -= kx * kdu;
          uy -= ky * kdu;
          uz -= kz * kdu;
          u[0][c] = ux;
          u[1][c] = uy;
          u[2][c] = uz;
        }
        const double wt = sp__hermitian_weight(g, k);
        ke += wt * (creal(ux) * creal(ux) + cimag(ux) * cimag(ux) + creal(uy) * creal(uy) +
                    cimag(uy) * cimag(uy) + creal(uz) * creal(uz) + cimag(uz) * cimag(uz));
        const sp_cplx kd = kx * ux + ky * uy + kz * uz;
        dv += wt * sqrt(creal(kd) * creal(kd) + cimag(kd) * cimag(kd));
      }
    }
    *sp__grid_part(g, pl, 0) = ke;
    *sp__grid_part(g, pl, 1) = dv;
  }
  double t[SP_GRID_NPART];
  sp__grid_totals(g, 1, t);
  if (ke_sum) *ke_sum = t[0];
  if (div_sum) *div_sum = t[1];
}

void sp__fluid_masked_copy(const sp_grid *g, const sp_cplx *src, sp_cplx *dst, double scale) {
  const int nzc = g->nzc;
  SP__FOR_LOCAL_MODES(g, pl, w) {
    for (int k = 0; k < nzc; k++)
      dst[w.c + k] = w.keep && g->keep[2][k] ? scale * src[w.c + k] : 0;
  }
}

/* The five independent components of the traceless dyad, U_xx - U_zz,
 * U_yy - U_zz, U_xy, U_xz, U_yz, formed in one pass straight into the
 * spectral arrays w[0..4] (a padded real row has the size of a complex row)
 * and transformed in place: 5 forward FFTs. */
static void sp__products5(const sp_grid *g, sp_fft *f, double *const ur[3], sp_cplx *w[5]) {
  const int ny = g->n[1], nz = g->n[2];
  double *p0 = (double *)w[0], *p1 = (double *)w[1], *p2 = (double *)w[2], *p3 = (double *)w[3],
         *p4 = (double *)w[4];
#pragma omp parallel for schedule(static)
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < ny; j++) {
      size_t r = sp__ridx(g, il, j, 0);
      for (int k = 0; k < nz; k++, r++) {
        const double ux = ur[0][r], uy = ur[1][r], uz = ur[2][r], zz = uz * uz;
        p0[r] = ux * ux - zz;
        p1[r] = uy * uy - zz;
        p2[r] = ux * uy;
        p3[r] = ux * uz;
        p4[r] = uy * uz;
      }
    }
  for (int q = 0; q < 5; q++)
    sp__fft_r2c_inplace(f, w[q]);
}

/* N_k = -P[i k.U'_k] at one mode from the five product coefficients
 * (U'_zz = 0), for k2 = |k|^2 > 0. */
static inline void sp__nonlinear_at(double kx, double ky, double kz, double k2, sp_cplx *const w[5],
                                    size_t c, sp_cplx n[3]) {
  const sp_cplx uxx = w[0][c], uyy = w[1][c], uxy = w[2][c], uxz = w[3][c], uyz = w[4][c];
  n[0] = -I * (kx * uxx + ky * uxy + kz * uxz);
  n[1] = -I * (kx * uxy + ky * uyy + kz * uyz);
  n[2] = -I * (kx * uxz + ky * uyz);
  const sp_cplx kn = (kx * n[0] + ky * n[1] + kz * n[2]) / k2;
  n[0] -= kx * kn;
  n[1] -= ky * kn;
  n[2] -= kz * kn;
}

void sp__fluid_nonlinear(const sp_grid *g, sp_fft *f, double *const ur[3], sp_cplx *nk[3],
                         double *work_r, sp_cplx *work_c) {
  /* the five products go into nk[0..2], work_c and work_r (a padded real
   * field has the size of a spectral one); N_k then overwrites nk mode by
   * mode, after all five coefficients of that mode were read */
  sp_cplx *w[5] = {nk[0], nk[1], nk[2], work_c, (sp_cplx *)work_r};
  sp__products5(g, f, ur, w);
  const int nzc = g->nzc;
  SP__FOR_LOCAL_MODES(g, pl, row) {
    const double kx = row.kx, ky = row.ky;
    size_t c = row.c;
    for (int k = 0; k < nzc; k++, c++) {
      const double kz = g->k[2][k], k2 = kx * kx + ky * ky + kz * kz;
      sp_cplx n[3] = {0, 0, 0};
      if (k2 > 0 && row.keep && g->keep[2][k]) sp__nonlinear_at(kx, ky, kz, k2, w, c, n);
      nk[0][c] = n[0];
      nk[1][c] = n[1];
      nk[2][c] = n[2];
    }
  }
}

/* ---- the fluid update (the one every mode uses) -----------------------------
 * Same mathematics as sp__fluid_nonlinear followed by the exact viscous
 * factor u_k <- E u_k + (1 - E) N_k / (nu K^2), E = exp(-nu K^2 dt) (the
 * straightforward form is tests/unit/test_fft.c's reference), in one pass
 * over the spectrum after the five product transforms: N_k is formed,
 * projected and used at once, never stored, and the integrating factor is
 * the product of three per-axis tables, E = ex[i] ey[j] ez[k]
 * (exp is separable), so the pass has no exp() per mode. */
void sp__fluid_visc_tables(const sp_grid *g, double nu, double dt, double *tab[3]) {
  for (int d = 0; d < 3; d++) {
    const int len = d == 2 ? g->nzc : g->n[d];
    for (int i = 0; i < len; i++)
      tab[d][i] = exp(-nu * dt * g->k[d][i] * g->k[d][i]);
  }
}

void sp__fluid_advance(const sp_grid *g, sp_fft *f, sp_cplx *u[3], double *const ur[3],
                       sp_cplx *w[5], double nu, double dt, double *const tab[3], double scale) {
  const int nzc = g->nzc;
  if (ur) sp__products5(g, f, ur, w);
  SP__FOR_LOCAL_MODES(g, pl, row) {
    /* Lees-Edwards: K_y varies over the step, the row's factor is the mode's */
    const double kx = row.kx, ky = row.ky, exy = sp__fluid_row_visc(g, tab, &row);
    const int kyk = row.keep;
    size_t c = row.c;
    for (int k = 0; k < nzc; k++, c++) {
      const double kz = g->k[2][k];
      const double k2 = kx * kx + ky * ky + kz * kz;
      if (k2 == 0) { /* the mean: no nonlinear term, no viscosity */
        for (int d = 0; d < 3; d++)
          u[d][c] *= scale;
        continue;
      }
      const double e = exy * tab[2][k] * scale;
      if (!ur || !(kyk && g->keep[2][k])) {
        u[0][c] *= e;
        u[1][c] *= e;
        u[2][c] *= e;
        continue;
      }
      /* (1 - E)/(nu K^2), with the series where it would cancel */
      const double x = nu * k2 * dt;
      const double e1 = e / scale;
      const double phi1 = scale * (x > 1e-4 ? (1.0 - e1) / (nu * k2) : dt * (1.0 - 0.5 * x));
      sp_cplx n[3];
      sp__nonlinear_at(kx, ky, kz, k2, w, c, n);
      u[0][c] = e * u[0][c] + phi1 * n[0];
      u[1][c] = e * u[1][c] + phi1 * n[1];
      u[2][c] = e * u[2][c] + phi1 * n[2];
    }
  }
}

/* ---- pressure ----------------------------------------------------------------
 * The pressure is never needed by the step (the projection removes it), but
 * it is an output field.  Two parts (rho = fluid density):
 *  - the constraint (particle) part: the projection u = w - grad pi with
 *    lap pi = div w removes the impulse pi = p_c dt / rho; for w = u* + f,
 *    k.w_k = k.f_k, so pi_k = -i (k.w_k) / K^2;
 *  - the advective part: p_a = -rho lap^{-1} div div (u u), i.e.
 *    p_a,k = -rho k.U'_k.k / K^2 - rho U_zz with the traceless U' of the
 *    nonlinear term (the U_zz I part is added back in real space). */
void sp__fluid_pressure_impulse(const sp_grid *g, sp_cplx *const w[3], sp_cplx *pi) {
  const int nzc = g->nzc;
  SP__FOR_LOCAL_MODES(g, pl, row) {
    const double kx = row.kx, ky = row.ky;
    size_t c = row.c;
    for (int k = 0; k < nzc; k++, c++) {
      const double kz = g->k[2][k], k2 = kx * kx + ky * ky + kz * kz;
      pi[c] = k2 > 0 ? -I * (kx * w[0][c] + ky * w[1][c] + kz * w[2][c]) / k2 : 0;
    }
  }
}

void sp__fluid_pressure_advective(const sp_grid *g, sp_fft *f, double *const ur[3], sp_cplx *w[5],
                                  double rho, sp_cplx *pk) {
  const int nzc = g->nzc;
  sp__products5(g, f, ur, w);
  SP__FOR_LOCAL_MODES(g, pl, row) {
    const double kx = row.kx, ky = row.ky;
    size_t c = row.c;
    for (int k = 0; k < nzc; k++, c++) {
      const double kz = g->k[2][k], k2 = kx * kx + ky * ky + kz * kz;
      if (k2 == 0) continue;
      const sp_cplx kuk = kx * kx * w[0][c] + ky * ky * w[1][c] + 2 * kx * ky * w[2][c] +
                          2 * kx * kz * w[3][c] + 2 * ky * kz * w[4][c];
      pk[c] += -rho * kuk / k2;
    }
  }
}

/* ---- the fluid object ---------------------------------------------------------- */

int sp__fluid_create(sp_fluid *f, const int n[3], double dx, double nu, double dt, int advection,
                     const int fix_cell[3], int pressure, int threads, const sp_fft_plan_opts *po,
                     sp_comm *comm, sp_error *err) {
  memset(f, 0, sizeof *f);
  f->nu = nu;
  f->dt = dt;
  f->advection = advection;
  f->state_mask = SP_MASK_23;
  for (int d = 0; d < 3; d++)
    f->fix_cell[d] = fix_cell[d];
  int rc = sp__grid_init_comm(&f->g, n, dx, comm, err);
  if (rc) return rc;
  f->fft = sp__fft_create_planned(&f->g, threads, po, err);
  if (!f->fft) {
    sp__fluid_destroy(f);
    return err && err->code ? err->code : SP_ENOMEM;
  }
  for (int d = 0; d < 3; d++) {
    f->uk[d] = sp__cfield_alloc(&f->g);
    f->ur[d] = sp__field_alloc(&f->g);
    f->visc[d] = sp__malloc((size_t)(d == 2 ? f->g.nzc : f->g.n[d]) * sizeof(double));
    if (!f->uk[d] || !f->ur[d] || !f->visc[d]) goto oom;
  }
  if (advection) {
    for (int q = 0; q < 5; q++)
      if (!(f->w[q] = sp__cfield_alloc(&f->g))) goto oom;
    if (!(f->wr = sp__field_alloc(&f->g))) goto oom;
  }
  if (pressure && !(f->pik = sp__cfield_alloc(&f->g))) goto oom;
  sp__fluid_visc_tables(&f->g, nu, dt, f->visc);
  return SP_OK;
oom:
  sp__fluid_destroy(f);
  return sp__seterr(err, SP_ENOMEM, "", "out of memory (fluid fields)");
}

void sp__fluid_destroy(sp_fluid *f) {
  for (int d = 0; d < 3; d++) {
    sp__field_free(f->uk[d]);
    sp__field_free(f->ur[d]);
    sp__free(f->visc[d]);
  }
  for (int q = 0; q < 5; q++)
    sp__field_free(f->w[q]);
  sp__field_free(f->wr);
  sp__field_free(f->pik);
  sp__fft_destroy(f->fft);
  sp__grid_free(&f->g);
  memset(f, 0, sizeof *f);
}

void sp__fluid_advance_step(sp_fluid *f, double scale) {
  if (f->advection && f->state_mask == SP_MASK_23) {
    for (int d = 0; d < 3; d++)
      sp__fft_c2r(f->fft, f->uk[d], f->ur[d]);
  } else if (f->advection) { /* the advected velocity in the 2/3 mask: products alias-free */
    for (int d = 0; d < 3; d++) {
      sp__fluid_masked_copy(&f->g, f->uk[d], f->w[0], 1.0 / (double)f->g.ntot);
      sp__fft_c2r_destroy(f->fft, f->w[0], f->ur[d]);
    }
  }
  sp__fluid_advance(&f->g, f->fft, f->uk, f->advection ? f->ur : NULL, f->w, f->nu, f->dt, f->visc,
                    scale);
  sp__fluid_fix_cell(f);
}

void sp__fluid_fix_cell(sp_fluid *f) {
  if (!sp__grid_has_k0(&f->g)) return;
  for (int d = 0; d < 3; d++)
    if (f->fix_cell[d]) f->uk[d][0] = 0;
}

void sp__fluid_from_real(sp_fluid *f) {
  for (int d = 0; d < 3; d++)
    sp__fft_r2c(f->fft, f->ur[d], f->uk[d]);
  if (f->pik) sp__fluid_pressure_impulse(&f->g, f->uk, f->pik);
  sp__fluid_project(&f->g, f->uk, f->state_mask, &f->ke_sum, &f->div_sum);
}

void sp__fluid_pressure(sp_fluid *f, double rho, int have_velocity, const double **out) {
  const sp_grid *g = &f->g;
  const double c = rho / f->dt;
  for (size_t q = 0; q < g->ncplx; q++)
    f->pik[q] *= c;
  if (f->advection) {
    if (!have_velocity)
      for (int d = 0; d < 3; d++)
        sp__fft_c2r(f->fft, f->uk[d], f->ur[d]);
    sp__fluid_pressure_advective(g, f->fft, f->ur, f->w, rho, f->pik);
    sp__fft_c2r(f->fft, f->pik, f->wr);
    /* the -rho U_zz part, in real space */
    for (size_t q = 0; q < g->nreal; q++)
      f->wr[q] -= rho * f->ur[2][q] * f->ur[2][q];
    *out = f->wr;
  } else {
    sp__fft_c2r(f->fft, f->pik, f->ur[0]);
    *out = f->ur[0];
  }
}

/* spflow engine: grid, FFT, fluid and particle-coupling internals (the
 * time-step core).  See sp_internal.h for the layout conventions. */
#ifndef SPFLOW_SP_CORE_H
#define SPFLOW_SP_CORE_H

#include <complex.h>
#include <stddef.h>
#include <stdint.h>

#include "sp_internal.h"

typedef double complex sp_cplx;

/* ---- grid (grid.c) ------------------------------------------------------ */
typedef struct sp_grid {
  int n[3];               /* nx, ny, nz */
  double dx;              /* spacing */
  double L[3];            /* box lengths n dx */
  int nzp;                /* padded real row length 2 (nz/2 + 1) */
  int nzc;                /* complex row length nz/2 + 1 */
  int x0, nxl;            /* local x-slab [x0, x0 + nxl) (serial: 0, nx) */
  size_t nreal;           /* doubles in a local real field: nxl ny nzp */
  size_t ncplx;           /* complex values in a local spectral field: nxl ny nzc */
  int64_t ntot;           /* nx ny nz */
  double dV;              /* dx^3 */
  int trn[3];             /* 2/3-rule cut: keep |n_d| < trn[d] = floor((N_d + 2) / 3) */
  double k2max;           /* sum_d (2 pi trn_d / L_d)^2 (KAPSEL's K^2_max) */
  double *k[3];           /* k[d][index]: wavenumber of the index along d (k[2] has nzc entries) */
  unsigned char *keep[3]; /* dealias mask per index along d */
} sp_grid;

int sp__grid_init(sp_grid *g, const int n[3], double dx, sp_error *err);
void sp__grid_free(sp_grid *g);
/* Real index of local node (i - x0, j, k). */
static inline size_t sp__ridx(const sp_grid *g, int il, int j, int k) {
  return ((size_t)il * (size_t)g->n[1] + (size_t)j) * (size_t)g->nzp + (size_t)k;
}
static inline size_t sp__cidx(const sp_grid *g, int il, int j, int k) {
  return ((size_t)il * (size_t)g->n[1] + (size_t)j) * (size_t)g->nzc + (size_t)k;
}
/* Weight of a half-spectrum mode in sums over the full spectrum (Parseval):
 * 1 for kz = 0 and kz = nz/2, 2 otherwise. */
static inline double sp__hermitian_weight(const sp_grid *g, int k) {
  return (k == 0 || 2 * k == g->n[2]) ? 1.0 : 2.0;
}

/* ---- FFT (fft.c) ------------------------------------------------------------ */
typedef struct sp_fft sp_fft;
/* Plans once (FFTW_ESTIMATE, deterministic) with `threads` threads. */
sp_fft *sp__fft_create(const sp_grid *g, int threads, sp_error *err);
void sp__fft_destroy(sp_fft *f);
/* Forward, unnormalised: out_k = sum_x in(x) e^{-i k.x}. in is not modified. */
void sp__fft_r2c(sp_fft *f, const double *in, sp_cplx *out);
/* Inverse WITHOUT normalisation, destroying `in` (no scratch copy): for
 * spectral fields that are not needed afterwards and were pre-scaled. */
void sp__fft_c2r_destroy(sp_fft *f, sp_cplx *in, double *out);
/* Forward in place: inout holds a padded real field on entry (read it as
 * double *) and its transform on return. */
void sp__fft_r2c_inplace(sp_fft *f, sp_cplx *inout);
/* Inverse, normalised (1/N): out(x) = (1/N) sum_k in_k e^{i k.x}; in is not
 * modified (a scratch copy is transformed). */
void sp__fft_c2r(sp_fft *f, const sp_cplx *in, double *out);
/* FFTW-aligned field allocation (zeroed), and release. */
double *sp__field_alloc(const sp_grid *g);
sp_cplx *sp__cfield_alloc(const sp_grid *g);
void sp__field_free(void *p);
/* Number of r2c/c2r executions so far (for the benchmark's FFT count). */
int64_t sp__fft_count(const sp_fft *f);

/* ---- fluid (fluid.c) -------------------------------------------------------- */
/* Leray projection u_k <- u_k - k (k.u_k)/K^2, zeroing the modes outside
 * the 2/3 mask when `dealias`;
 * accumulates, when non-NULL, the kinetic-energy sum sum_k w |u_k|^2 and the
 * divergence bound sum_k w |k.u_k| of the result.  k = 0 untouched. */
void sp__fluid_project(const sp_grid *g, sp_cplx *u[3], int dealias, double *ke_sum,
                       double *div_sum);
/* The nonlinear term N_k = -P[i k.(u u)] of the real field ur (3
 * components), dealiased, into nk[3]; uses one real and one complex work
 * field. 5 forward FFTs. */
void sp__fluid_nonlinear(const sp_grid *g, sp_fft *f, double *const ur[3], sp_cplx *nk[3],
                         double *work_r, sp_cplx *work_c);
/* Exact viscous integration over dt with N_k constant:
 * u_k <- E u_k + (1 - E)/(nu K^2) N_k, E = exp(-nu K^2 dt); nk may be NULL
 * (Stokes).  k = 0 gets u_0 += dt N_0 (= 0). */
void sp__fluid_viscous(const sp_grid *g, sp_cplx *u[3], sp_cplx *const nk[3], double nu, double dt);

/* Per-axis factors tab[d][i] = exp(-nu dt k_d(i)^2) (sizes nx, ny, nzc). */
void sp__fluid_visc_tables(const sp_grid *g, double nu, double dt, double *tab[3]);
/* One fluid update, fused: with ur (the real, de-aliased velocity) the five
 * products are transformed into w[0..4] and u_k <- E u_k + (1 - E) N_k /
 * (nu K^2) in one pass (N_k = -P[i k.U'], de-aliased); ur == NULL gives the
 * Stokes update u_k <- E u_k.  k = 0 is untouched.  The result is
 * multiplied by `scale` (1/N lets the caller run an unnormalised,
 * destructive inverse transform next).  5 forward FFTs. */
void sp__fluid_advance(const sp_grid *g, sp_fft *f, sp_cplx *u[3], double *const ur[3],
                       sp_cplx *w[5], double nu, double dt, double *const tab[3], double scale);

/* Pressure impulse pi_k = -i (k.w_k)/K^2 removed by projecting w. */
void sp__fluid_pressure_impulse(const sp_grid *g, sp_cplx *const w[3], sp_cplx *pi);
/* Adds the advective pressure -rho k.U'_k.k/K^2 of the real velocity ur to
 * pk (the -rho U_zz part is the caller's, in real space); w[5] scratch. */
void sp__fluid_pressure_advective(const sp_grid *g, sp_fft *f, double *const ur[3], sp_cplx *w[5],
                                  double rho, sp_cplx *pk);

/* ---- smoothed profile (profile.c) ------------------------------------------ */
/* KAPSEL's profile g(r) for radius a, interface xi, grid spacing dx. */
double sp__profile(double r, double a, double xi, double dx);

/* One particle's stencil entries: node index, phi_i, and the vector r from
 * the particle centre to the node (minimum image through the stencil). */
typedef struct sp_stencil_entry {
  int32_t idx; /* real-field index of the node */
  float pad_;
  double phi;  /* phi_i(node) */
  double r[3]; /* node - R_i */
} sp_stencil_entry;

/* The offsets of a stencil of support radius a + xi/2 (in dx units) plus the
 * sqrt(3) dx anchoring margin. */
typedef struct sp_stencil_shape {
  int count;
  int (*c)[3];
} sp_stencil_shape;
int sp__stencil_shape_init(sp_stencil_shape *s, double a, double xi, double dx, sp_error *err);
void sp__stencil_shape_free(sp_stencil_shape *s);
/* Fill out[] (capacity shape->count) for a particle at R; returns the
 * number of entries with phi > 0. */
int sp__stencil_build(const sp_grid *g, const sp_stencil_shape *shape, const double R[3], double a,
                      double xi, sp_stencil_entry *out);

#endif

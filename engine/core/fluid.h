/* spflow engine: the spectral incompressible fluid (fluid.c). */
#ifndef SPFLOW_FLUID_H
#define SPFLOW_FLUID_H

#include "fft.h"

/* ---- fluid (fluid.c) -------------------------------------------------------- */
/* Leray projection u_k <- u_k - k (k.u_k)/K^2, zeroing the modes outside
 * the 2/3 mask when `dealias` is SP_MASK_23 (1), only the Nyquist planes
 * n_d = N_d/2 when SP_MASK_NYQUIST (their sine part is lost in the real
 * transform, so keeping them breaks the mirror symmetries);
 * accumulates, when non-NULL, the kinetic-energy sum sum_k w |u_k|^2 and the
 * divergence bound sum_k w |k.u_k| of the result.  k = 0 untouched. */
enum { SP_MASK_NONE = 0, SP_MASK_23 = 1, SP_MASK_NYQUIST = 2 };
void sp__fluid_project(const sp_grid *g, sp_cplx *u[3], int dealias, double *ke_sum,
                       double *div_sum);
/* dst = scale src on the 2/3 mask, 0 elsewhere (one scalar spectral field) */
void sp__fluid_masked_copy(const sp_grid *g, const sp_cplx *src, sp_cplx *dst, double scale);
/* The nonlinear term N_k = -P[i k.(u u)] of the real field ur (3
 * components), dealiased, into nk[3]; uses one real and one complex work
 * field. 5 forward FFTs. */
void sp__fluid_nonlinear(const sp_grid *g, sp_fft *f, double *const ur[3], sp_cplx *nk[3],
                         double *work_r, sp_cplx *work_c);
/* Per-axis factors tab[d][i] = exp(-nu dt k_d(i)^2) (sizes nx, ny, nzc). */
void sp__fluid_visc_tables(const sp_grid *g, double nu, double dt, double *tab[3]);
/* E_x E_y of spectral row w over the step: the product of the per-axis
 * tables, or the row's own factor in the sheared frame (Lees-Edwards,
 * g->le.visc_row); the mode's factor is this times tab[2][k]. */
static inline double sp__fluid_row_visc(const sp_grid *g, double *const tab[3], const sp_krow *w) {
  return g->le.visc_row ? g->le.visc_row[(size_t)w->i * (size_t)g->n[1] + (size_t)w->j]
                        : tab[0][w->i] * tab[1][w->j];
}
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

/* ---- the fluid object ---------------------------------------------------
 * One periodic fluid: its grid and FFT, the state u_k, the real velocity
 * u(x), the work fields of the advection term, the viscous tables and,
 * when the pressure is an output, the constraint's pressure impulse.  The
 * simulation owns one on the particles' grid; mode shear a second one on
 * its doubled grid. */
typedef struct sp_fluid {
  sp_grid g;
  sp_fft *fft;
  double nu, dt;
  int advection;
  int fix_cell[3];
  sp_cplx *uk[3];         /* state: solenoidal, de-aliased spectral velocity */
  double *ur[3];          /* real velocity: u^n, then u*, then u* + f */
  sp_cplx *w[5];          /* the five products of the advection term (advection only) */
  double *wr;             /* real work field (advection only) */
  double *visc[3];        /* per-axis viscous factors exp(-nu dt k_d^2) */
  sp_cplx *pik;           /* pressure impulse of the last constraint (pressure output only) */
  double ke_sum, div_sum; /* spectral sums of the current u_k (sp__fluid_project) */
  /* the modes the state keeps (sp__fluid_from_real): SP_MASK_23 (the
   * default, as KAPSEL) or SP_MASK_NYQUIST (the relaxation coupling, issue
   * 18); with SP_MASK_NYQUIST the advected velocity is a 2/3-masked copy */
  int state_mask;
} sp_fluid;

/* Grid n x dx, kinematic viscosity nu, step dt; advection allocates the
 * work fields, pressure the impulse; FFTs planned with threads and *po
 * (NULL = estimate); comm: the ranks the grid is spread over (NULL:
 * serial; it must outlive the fluid).  On failure *f is released. */
int sp__fluid_create(sp_fluid *f, const int n[3], double dx, double nu, double dt, int advection,
                     const int fix_cell[3], int pressure, int threads, const sp_fft_plan_opts *po,
                     sp_comm *comm, sp_error *err);
void sp__fluid_destroy(sp_fluid *f);
/* u_k <- u*_k: the fused update (advection from u(x) = IFFT u_k, made
 * here, of the 2/3-masked u_k), times scale, then FIX_CELL. */
void sp__fluid_advance_step(sp_fluid *f, double scale);
/* FIX_CELL: zero the mean of u_k along the flagged axes. */
void sp__fluid_fix_cell(sp_fluid *f);
/* u_k = P[FFT ur], truncated to state_mask; the pressure impulse and the
 * spectral sums. */
void sp__fluid_from_real(sp_fluid *f);
/* The pressure of the current state (see "pressure" in fluid.c) into a
 * real field returned in *out (f->wr or f->ur[0]); ur must hold u(x) when
 * have_velocity.  Scales the stored impulse in place: once per state. */
void sp__fluid_pressure(sp_fluid *f, double rho, int have_velocity, const double **out);

#endif

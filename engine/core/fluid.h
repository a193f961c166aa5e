/* spflow engine: the spectral incompressible fluid (fluid.c). */
#ifndef SPFLOW_FLUID_H
#define SPFLOW_FLUID_H

#include "fft.h"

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

#endif

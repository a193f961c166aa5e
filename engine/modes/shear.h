/* spflow engine: mode shear internals (shear.c), for the tests.
 * All functions take a simulation created in mode shear. */
#ifndef SPFLOW_SHEAR_H
#define SPFLOW_SHEAR_H

#include "sim.h"

/* The forcing-moment stress of the last step about the origin x0
 * (original coordinates x, y, z), with the mean force subtracted:
 *   out[0] = (1/V) int (x - x0)(rho_t f - <rho_t f>) dV        (stress_xx)
 *   out[1] = -(1/V) int (y - y0)(rho_t f - <rho_t f>) dV       (stress_xy)
 *   out[2] = (1/V) int (z - z0)(rho_t f - <rho_t f>) dV        (stress_zx)
 * f = f_shear,x (the only non-zero component).  `subtract_mean` = 0 drops
 * the <rho_t f> term (to show that it is what makes out[] origin free). */
void sp__shear_stress(const sp_sim *s, const double x0[3], int subtract_mean, double out[3]);
/* x-z mean of u_x at y = j dx, j = 0 .. n-1 (n <= n_y + 1), from the
 * spectral state (exact trigonometric sum). */
void sp__shear_mean_profile(const sp_sim *s, double *ux, int n);
/* The band-limited target profile sum_j A_j cos(pi j y / L_y) (the forced
 * odd modes of S (L_y/2 - y)). */
double sp__shear_target_profile(const sp_sim *s, double y);
/* Number of forced modes; the largest magnitude of the x-z mean u_x
 * coefficients (as amplitudes of cos(pi j y/L_y), j >= 1) that are NOT
 * forced. */
int sp__shear_forced_modes(const sp_sim *s);
double sp__shear_unforced_max(const sp_sim *s);

#endif

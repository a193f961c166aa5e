/* spflow engine (spec): derived quantities of a job (sp_params_derived).
 *
 * Source: docs/method.md §5 (automatic time step, Reynolds number, Debye and
 * Bjerrum lengths).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "derived.h"
/* K^2_max = sum_d (2 pi TRN_d / L_d)^2, TRN_d = floor((N_d + 2) / 3). */
double sp__spec_k2max(const sp_params *p) {
  double k2 = 0;
  for (int d = 0; d < 3; d++) {
    double L = p->mesh.n[d] * p->mesh.dx;
    double k = 2.0 * M_PI * (double)((p->mesh.n[d] + 2) / 3) / L;
    k2 += k * k;
  }
  return k2;
}

/* Ion-diffusion limit 1/(kT Gamma_max K^2_max) of mode electrolyte. */
double sp__spec_dt_diffusion(const sp_params *p) {
  double gmax = p->electrolyte.has_salt
                    ? fmax(p->electrolyte.salt_onsager[0], p->electrolyte.salt_onsager[1])
                    : p->electrolyte.counterion_onsager;
  return 1.0 / (p->electrolyte.kT * gmax * sp__spec_k2max(p));
}

/* ---- the calibrated hydrodynamic radius a_h of an SP sphere ----------------
 *
 * The drag of one sphere of nominal radius a under a constant force F in a
 * periodic cube of side L (a simple-cubic array) is matched to the exact
 * array drag: a_h solves  F / (6 pi eta a_h U) = K(a_h / L), K from
 * Hasimoto (1959) with the Sangani & Acrivos (1982) terms
 * (K = 1/(1 - 1.7601 c^1/3 + c - 1.5593 c^2 + 3.9799 c^8/3 - 3.0734 c^10/3),
 * c = 4 pi a_h^3 / (3 L^3)).  a_h depends on a/dx, xi/dx, the coupling and
 * nu dt/dx^2 (sim.c, issue 18); the table below is measured by
 * tests/physics/test_convergence.c (one sphere at the centre of a 32^3
 * box, Stokes approximation, FIX_CELL; dt = f / (nu K^2_max) with the
 * 32^3 limit K^2_max = 3 (2 pi 11/32)^2, f = 1, 0.5, 0.25), which also
 * checks it.  Between the tabulated points a_h/dx is interpolated linearly
 * in a/dx, xi/dx and nu dt/dx^2 (extrapolated up to 10 % beyond the longest
 * step).  Beyond a/dx = 8 the offset a_h - a of a/dx = 8 is kept: the
 * interface is then locally flat, and from a/dx = 4 to 8 the offset varies
 * by <= 0.0014 dx (relaxation, xi = 2), <= 0.008 dx (kapsel, xi = 2) and
 * <= 0.1 dx (xi = 1); tests/physics/test_zick_homsy.c uses it up to
 * a/dx = 17.4.  Outside these ranges a_h is not defined (NaN). */
#define NA 3
#define NX 2
#define NT 3
static const double tab_a[NA] = {4, 6, 8};
static const double tab_xi[NX] = {1, 2};
/* nu dt / dx^2 at f = 1, 0.5, 0.25 on 32^3: 1 / (3 (2 pi 11/32)^2) f */
static double tab_t(int i) {
  const double k = 2 * M_PI * 11.0 / 32.0;
  return 1.0 / (3 * k * k) * (i == 0 ? 0.25 : i == 1 ? 0.5 : 1.0);
}
/* a_h / dx, [coupling][a][xi][dt: f = 0.25, 0.5, 1] */
static const double tab_ah[2][NA][NX][NT] = {
    /* relaxation: xi = 1, xi = 2 */
    {{{3.7334, 3.7025, 3.6501}, {3.9497, 3.9437, 3.9301}},
     {{5.8080, 5.7859, 5.7437}, {5.9483, 5.9426, 5.9299}},
     {{7.7734, 7.7480, 7.7016}, {7.9489, 7.9432, 7.9305}}},
    /* kapsel */
    {{{3.8883, 3.7993, 3.6965}, {4.2321, 4.1052, 3.9596}},
     {{5.9928, 5.8969, 5.7899}, {6.2243, 6.0997, 5.9596}},
     {{7.9509, 7.8595, 7.7536}, {8.2263, 8.1024, 7.9632}}}};

/* index i and weight w of x in the sorted grid v[0..n-1]; -1 outside;
 * beyond v[n-1] up to v[n-1] (1 + over) by linear extrapolation */
static int bracket(const double *v, int n, double x, double over, double *w) {
  const double eps = 1e-9;
  if (x < v[0] * (1 - eps) || x > v[n - 1] * (1 + over + eps)) return -1;
  int i = 0;
  while (i < n - 2 && x > v[i + 1])
    i++;
  *w = fmax((x - v[i]) / (v[i + 1] - v[i]), 0.0);
  if (*w > 1 && over == 0) *w = 1;
  return i;
}

static double sp__hydro_radius(int coupling, double a, double xi, double nu, double dt, double dx) {
  if (coupling < 0 || coupling > 1 || dx <= 0) return NAN;
  const double t[NT] = {tab_t(0), tab_t(1), tab_t(2)};
  double wa, wx, wt;
  const double a_big = a / dx - tab_a[NA - 1]; /* > 0: beyond the table, the offset of a = 8 */
  if (a_big > 0) a = tab_a[NA - 1] * dx;
  /* the auto step at other grid sizes is up to 6 % longer than on 32^3 */
  const int ia = bracket(tab_a, NA, a / dx, 0, &wa), ix = bracket(tab_xi, NX, xi / dx, 0, &wx),
            it = bracket(t, NT, nu * dt / (dx * dx), 0.1, &wt);
  if (ia < 0 || ix < 0 || it < 0) return NAN;
  double r = 0;
  for (int p = 0; p < 2; p++)
    for (int q = 0; q < 2; q++)
      for (int s = 0; s < 2; s++)
        r += (p ? wa : 1 - wa) * (q ? wx : 1 - wx) * (s ? wt : 1 - wt) *
             tab_ah[coupling][ia + p][ix + q][it + s];
  return (r + fmax(a_big, 0.0)) * dx;
}

sp_derived sp_params_derived(const sp_params *p0) {
  sp_derived d;
  memset(&d, 0, sizeof d);
  sp_params p = *p0; /* shallow; resolved species radii */
  sp__spec_resolve(&p);
  const double dx = p.mesh.dx, rho = p.fluid.rho, eta = p.fluid.eta, nu = eta / rho;
  for (int k = 0; k < 3; k++)
    d.box[k] = p.mesh.n[k] * dx;
  const double V = d.box[0] * d.box[1] * d.box[2];
  const double K2 = sp__spec_k2max(&p);
  d.dt_viscous = 1.0 / (nu * K2);

  double T = d.dt_viscous;
  /* the largest rate: steady plus oscillating, S + gamma_0 2 pi f */
  const double osc_rate = p.mode == SP_MODE_SHEAR && p.shear.oscillating
                              ? 2 * M_PI * p.shear.frequency * p.shear.strain_amplitude
                              : 0.0;
  if (p.mode == SP_MODE_SHEAR && (p.shear.rate != 0 || osc_rate > 0)) {
    const double S = fabs(p.shear.rate) + osc_rate, Ly = d.box[1];
    T = fmin(T, dx / (S * Ly));
    if (sp__spec_nspecies(&p) > 0 && p.particles.xi > 0) T = fmin(T, p.particles.xi / (S * Ly / 2));
  }
  if (p.mode == SP_MODE_ELECTROLYTE) {
    T = fmin(T, sp__spec_dt_diffusion(&p));
    if (p.electrolyte.field_type == SP_FIELD_AC && p.electrolyte.field_frequency > 0)
      T = fmin(T, 0.01 / p.electrolyte.field_frequency);
  }
  d.dt = p.time.dt_auto ? p.time.factor * T : p.time.dt;
  /* oscillatory shear: at least 100 steps per period and a whole number of
   * them, so that sums over whole periods are exact quadratures of the
   * moduli (shear.c, shear_le.c) */
  if (p.mode == SP_MODE_SHEAR && p.shear.oscillating && p.time.dt_auto) {
    const double period = 1.0 / p.shear.frequency;
    d.dt = period / ceil(fmax(period / d.dt, 100.0) - 1e-9);
  }

  /* Volume fraction, particle volume and charge; Reynolds number from the
   * largest velocity scale of any species. */
  double vp = 0, q = 0;
  const int gd = p.gravity.direction % 3;
  const double gs = p.gravity.direction >= 3 ? 1.0 : -1.0;
  for (int s = 0; s < sp__spec_nspecies(&p); s++) {
    const sp_species *sp = &p.particles.species[s];
    if (sp->count <= 0) continue;
    const double a = sp_params_species_radius(&p, s), vol = 4.0 / 3.0 * M_PI * a * a * a;
    vp += (double)sp->count * vol;
    q += (double)sp->count * sp->charge;
    double U = 0;
    if (sp->motion == SP_MOTION_FIXED) {
      U = sqrt(sp->velocity[0] * sp->velocity[0] + sp->velocity[1] * sp->velocity[1] +
               sp->velocity[2] * sp->velocity[2]);
    } else {
      double F[3] = {sp->force[0], sp->force[1], sp->force[2]};
      F[gd] += gs * p.gravity.g * rho * (sp->mass_ratio - 1.0) * vol;
      U = sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]) / (6 * M_PI * eta * a);
    }
    if (p.mode == SP_MODE_SHEAR) U = fmax(U, (fabs(p.shear.rate) + osc_rate) * a);
    d.reynolds = fmax(d.reynolds, 2 * a * U * rho / eta);
  }
  d.volume_fraction = V > 0 ? vp / V : 0;
  for (int s = 0; s < sp__spec_nspecies(&p) && s < SP_MAX_SPECIES; s++)
    d.hydrodynamic_radius[s] =
        p.mode == SP_MODE_NAVIER_STOKES
            ? sp__hydro_radius(p.particles.coupling, sp_params_species_radius(&p, s),
                               p.particles.xi, nu, d.dt, dx)
            : 0;
  for (int s = 0; s < SP_MAX_SPECIES; s++) /* outside the table: 0 (the schema has numbers) */
    if (!isfinite(d.hydrodynamic_radius[s])) d.hydrodynamic_radius[s] = 0;

  if (p.mode == SP_MODE_ELECTROLYTE) {
    const double kT = p.electrolyte.kT, eps = p.electrolyte.dielectric;
    d.bjerrum_length = 1.0 / (4 * M_PI * eps * kT);
    if (p.electrolyte.has_salt) {
      d.debye_length = p.electrolyte.salt_debye_length;
    } else {
      const double z = p.electrolyte.counterion_valence;
      const double c = fabs(q) / z / (V - vp);
      d.debye_length = c > 0 ? 1.0 / sqrt(4 * M_PI * d.bjerrum_length * z * z * c) : INFINITY;
    }
    d.kappa_a = (sp__spec_nspecies(&p) > 0 && isfinite(d.debye_length) && d.debye_length > 0)
                    ? p.particles.radius / d.debye_length
                    : 0;
    const double kappa = (isfinite(d.debye_length) && d.debye_length > 0) ? 1 / d.debye_length : 0;
    for (int s = 0; s < sp__spec_nspecies(&p) && s < SP_MAX_SPECIES; s++) {
      const double a = sp_params_species_radius(&p, s);
      d.zeta_dh[s] = kT * p.particles.species[s].charge * d.bjerrum_length / (a * (1 + kappa * a));
    }
  }
  return d;
}

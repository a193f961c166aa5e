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
  if (p.mode == SP_MODE_SHEAR && p.shear.rate != 0) {
    const double S = fabs(p.shear.rate), Ly = d.box[1];
    T = fmin(T, dx / (S * Ly));
    if (sp__spec_nspecies(&p) > 0 && p.particles.xi > 0) T = fmin(T, p.particles.xi / (S * Ly / 2));
  }
  if (p.mode == SP_MODE_ELECTROLYTE) {
    T = fmin(T, sp__spec_dt_diffusion(&p));
    if (p.electrolyte.field_type == SP_FIELD_AC && p.electrolyte.field_frequency > 0)
      T = fmin(T, 0.01 / p.electrolyte.field_frequency);
  }
  d.dt = p.time.dt_auto ? p.time.factor * T : p.time.dt;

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
    if (p.mode == SP_MODE_SHEAR) U = fmax(U, fabs(p.shear.rate) * a);
    d.reynolds = fmax(d.reynolds, 2 * a * U * rho / eta);
  }
  d.volume_fraction = V > 0 ? vp / V : 0;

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

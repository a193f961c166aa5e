/* Drag on a simple-cubic array of spheres in Stokes flow -- one sphere in
 * a periodic cube -- at high volume fraction, against Zick & Homsy (1982)
 * J. Fluid Mech. 115, 13, Table 2 (tests/data/zick_homsy_sc.csv):
 *
 *     K(phi) = F / (6 pi eta a U),   phi = (4 pi / 3) a^3 / L^3,
 *
 * U the sphere's velocity in the zero-mean-velocity frame (FIX_CELL on) under
 * a constant force F.  These spheres are larger than L/2 (2a = 0.74 L at
 * phi = 0.216, 0.87 L at 0.343): the validation rule is that a sphere does
 * not overlap its own periodic image, 2a < L (engine/spec/rules.c).
 *
 * The comparison is at the table's own volume fractions (0.216 and 0.343,
 * the points nearest the 0.2 and 0.3), not at interpolated ones: K
 * doubles between neighbouring points, and an interpolation through them
 * is off by 1-2 %, the size of what is measured.
 *
 * The default (relaxation) coupling is compared through its hydrodynamic
 * radius (docs/method.md §3.7): the nominal radius is set so that a_h
 * (spec.json derived.hydrodynamic_radius, a_h = a - 0.070 dx at xi = 2 and
 * the default step, calibrated on one sphere at phi = 0.008-0.065) gives
 * the table's phi, and K = F / (6 pi eta a_h U).  A dense array's drag is
 * steep in a (K ~ phi^2 here), so the nominal radius would carry the
 * radius error several times over.  Tolerance 1.5 %.  The KAPSEL coupling
 * at its default step is checked with the nominal radius, tolerance 3 %:
 *
 *     phi     L    relaxation, a_h               kapsel, nominal a
 *     0.216   32   -0.22 % (a = 11.98, a_h 11.91)  -1.83 % (a = 11.91)
 *     0.343   40   -1.07 % (a = 17.44, a_h 17.37)  -2.16 % (a = 17.37)
 *     0.45    40   -1.59 % (a = 19.08, a_h 19.02)  (slow, reported only)
 *
 * (kapsel at L = 24: -3.65 % and -5.69 %; xi = 1 is under-resolved, -13 %
 * at phi = 0.216, L = 24).  phi = 0.45 (gap L - 2a = 2 dx at L = 40, the
 * width of one interface) is in the slow set and only reported: the gap
 * is not resolved there. */
#include "phys_util.h"
#include "sp_test.h"

/* K of Zick & Homsy at phi (a row of the table, within 1e-9). */
static double zick_homsy(double phi) {
  char path[1024];
  snprintf(path, sizeof path, "%s/tests/data/zick_homsy_sc.csv", SP_SOURCE_DIR);
  FILE *f = fopen(path, "r");
  if (!f) return NAN;
  char line[512];
  double K = NAN;
  while (fgets(line, sizeof line, f)) {
    double ph, k;
    if (line[0] != '#' && sscanf(line, "%lf,%lf", &ph, &k) == 2 && fabs(ph - phi) < 1e-9) K = k;
  }
  fclose(f);
  return K;
}

/* Velocity of the steady state: run to t1, then one more 1/lambda, and
 * extrapolate the single-exponential approach (lambda = nu (2 pi / L)^2,
 * the slowest fluid mode). */
static int steady_velocity(sp_sim *s, double L, double *U) {
  const double lambda = pow(2 * M_PI / L, 2);
  const double t1 = fmax(2.5 / lambda, 40.0), t2 = t1 + 1.0 / lambda;
  double v[3], q1, ta;
  while (sp_sim_time(s) < t1)
    if (sp_sim_step(s, 1)) return 1;
  sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
  q1 = v[0];
  ta = sp_sim_time(s);
  while (sp_sim_time(s) < t2)
    if (sp_sim_step(s, 1)) return 1;
  sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
  const double e = exp(-lambda * (sp_sim_time(s) - ta));
  *U = (v[0] - q1 * e) / (1 - e);
  return 0;
}

/* One sphere at phi_table in an n^3 cube; fails beyond tol (tol < 0:
 * report only).  hydro: the nominal radius is chosen so that a_h gives
 * phi_table and K uses a_h; else K uses the nominal radius. */
static int sc_case(int n, double phi_table, double xi, int coupling, int hydro, double tol) {
  const double a_t = n * cbrt(3 * phi_table / (4 * M_PI));
  sp_params p = one_sphere(n, a_t, xi);
  p.particles.coupling = coupling;
  double a = a_t, a_eff = a_t;
  for (int it = 0; hydro && it < 6; it++) { /* a_h - a is nearly constant: converges at once */
    p.particles.radius = a;
    a_eff = sp_params_derived(&p).hydrodynamic_radius[0];
    ASSERT_MSG(a_eff > 0, "no hydrodynamic radius for a = %g", a);
    if (fabs(a_eff - a_t) < 1e-9) break;
    a += a_t - a_eff;
  }
  const double F = 0.05;
  p.particles.species[0].force[0] = F;
  sp_spec_errors ve = {0, 0, NULL};
  const int valid = sp_params_validate(&p, &ve);
  sp_spec_errors_free(&ve);
  ASSERT_MSG(valid == SP_OK, "phi = %g (2a = %.2f, L = %d) is refused by validation", phi_table,
             2 * a, n);
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT_MSG(s, "create: %s", err.msg);
  double U = 0;
  ASSERT(steady_velocity(s, n, &U) == 0);
  const double K = F / (6 * M_PI * a_eff * U), Kr = zick_homsy(phi_table);
  ASSERT_MSG(isfinite(Kr), "no Zick-Homsy value at phi = %g in tests/data/zick_homsy_sc.csv",
             phi_table);
  const double e = (K - Kr) / Kr;
  fprintf(stderr,
          "simple-cubic drag, %s: L=%d a=%.4f radius used %.4f xi=%g phi=%.4f  U=%.6e  K=%.4f  "
          "Zick-Homsy %.4f  error %+.2f%%  (%lld steps)\n",
          hydro ? "a_h" : "nominal radius", n, a, a_eff, xi, phi_table, U, K, Kr, 100 * e,
          (long long)sp_sim_step_count(s));
  sp_sim_destroy(s);
  sp_params_free(&p);
  if (tol > 0) ASSERT_MSG(fabs(e) <= tol, "error %+.2f%% exceeds %.1f%%", 100 * e, 100 * tol);
  return 0;
}

SP_TEST(phi_0216) { return sc_case(32, 0.216, 2, SP_COUPLING_RELAXATION, 1, 0.015); }
SP_TEST(phi_0343) { return sc_case(40, 0.343, 2, SP_COUPLING_RELAXATION, 1, 0.015); }
SP_TEST(kapsel_phi_0216) { return sc_case(32, 0.216, 2, SP_COUPLING_KAPSEL, 0, 0.03); }
SP_TEST(kapsel_phi_0343) { return sc_case(40, 0.343, 2, SP_COUPLING_KAPSEL, 0, 0.03); }
SP_TEST(phi_0450) { return sc_case(40, 0.45, 2, SP_COUPLING_RELAXATION, 1, -1); }

SP_TEST_MAIN(T(phi_0216), T(phi_0343), T(kapsel_phi_0216), T(kapsel_phi_0343), T(phi_0450))

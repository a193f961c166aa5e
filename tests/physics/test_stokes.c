/* Physics of the SP coupling in the Stokes limit, against published
 * numbers (tests/data/README.md, "Drag and torque"):
 *   - a sphere under a constant force in a periodic box (simple-cubic
 *     array): K = F / (6 pi eta a U) against hasimoto_drag.csv
 *     (K_recommended), error <= 2 % with the nominal radius;
 *   - a sphere under a constant torque: T / (8 pi eta a^3 W) against
 *     rotating_sphere_sc.csv, <= 2 %;
 *   - no translation-rotation coupling for a sphere at a symmetric
 *     position (<= 1e-8 relative).
 * These run particles.coupling = kapsel at its default step: the figures
 * with the nominal radius hold there partly by a cancellation (issue 18:
 * the KAPSEL coupling's radius grows as dt shrinks).  The default
 * (relaxation) coupling is checked through its calibrated hydrodynamic
 * radius in test_convergence.c.
 * The steady state is reached with time constant 1/lambda,
 * lambda = nu (2 pi / L)^2 (the slowest fluid mode), and the remaining
 * single-exponential approach is extrapolated from two late samples. */
#include "phys_util.h"
#include "sp_test.h"

static double phi_of(double a, double L) { return 4.0 / 3.0 * M_PI * a * a * a / (L * L * L); }

/* K(phi) from hasimoto_drag.csv, interpolated in a/L. */
static double K_ref(double a_over_L) {
  double x[64], y[64];
  int n = ref_read("hasimoto_drag.csv", 1, 5, x, y, 64);
  return n >= 4 ? ref_interp(x, y, n, a_over_L) : NAN;
}

static int drag_case(int n, double a, double xi) {
  sp_params p = one_sphere(n, a, xi);
  p.particles.coupling = SP_COUPLING_KAPSEL;
  const double F = 0.05;
  p.particles.species[0].force[0] = F;
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT_MSG(s, "create: %s", err.msg);
  steady st;
  ASSERT(run_steady(s, n, 0, 0, &st) == 0);
  double v[3], w[3];
  sp_sim_get_particles(s, NULL, v, w, NULL, NULL);
  const double K = F / (6 * M_PI * a * st.U);
  const double Kr = K_ref(a / n);
  const double e = (K - Kr) / Kr;
  fprintf(stderr,
          "drag: L=%d a=%g xi=%g phi=%.5f  U=%.6e (last %.6e)  K=%.5f  K_ref=%.5f  error %+.2f%%  "
          "(%lld steps)\n",
          n, a, xi, phi_of(a, n), st.U, st.U_last, K, Kr, 100 * e, (long long)sp_sim_step_count(s));
  /* translating sphere at a symmetric position: no spin */
  const double wn = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  ASSERT_MSG(wn * a <= 1e-8 * fabs(v[0]), "translating sphere spins: |W| a / U = %g",
             wn * a / v[0]);
  ASSERT_MSG(fabs(v[1]) + fabs(v[2]) <= 1e-8 * fabs(v[0]), "sideways drift %g %g", v[1], v[2]);
  sp_sim_destroy(s);
  sp_params_free(&p);
  ASSERT_MSG(fabs(e) <= 0.02, "drag error %.2f%% exceeds 2%%", 100 * e);
  return 0;
}

/* a = 6, xi = 2, default time step (factor 1): phi = 0.085 (L = 22),
 * 0.0194 (L = 36), 0.0052 (L = 56); the slow set adds a = 4 at
 * phi = 0.0049 (L = 38).  At phi = 0.113 (L = 20) the error is -2.1 %.  (With a = 4 the
 * nominal-radius errors are -2.5 % at phi = 0.098 and -2.3 % at 0.019: the SP hydrodynamic radius
 * is slightly smaller than a, by an amount that depends on xi/a and on nu dt / xi^2.) */
SP_TEST(drag_phi_0085) { return drag_case(22, 6, 2); }
SP_TEST(drag_phi_0019) { return drag_case(36, 6, 2); }
SP_TEST(drag_phi_0005) { return drag_case(56, 6, 2); }
SP_TEST(drag_a4_phi_0049) { return drag_case(38, 4, 2); }

static int torque_case(int n, double a, double xi) {
  sp_params p = one_sphere(n, a, xi);
  p.particles.coupling = SP_COUPLING_KAPSEL;
  const double T = 0.5;
  p.particles.species[0].torque[2] = T;
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT_MSG(s, "create: %s", err.msg);
  steady st;
  ASSERT(run_steady(s, n, 2, 1, &st) == 0);
  double x[64], y[64];
  int nr = ref_read("rotating_sphere_sc.csv", 1, 2, x, y, 64);
  ASSERT(nr >= 4);
  const double ratio = T / (8 * M_PI * a * a * a * st.U);
  const double ref = ref_interp(x, y, nr, a / n);
  const double e = (ratio - ref) / ref;
  double v[3], w[3];
  sp_sim_get_particles(s, NULL, v, w, NULL, NULL);
  fprintf(
      stderr,
      "torque: L=%d a=%g xi=%g phi=%.5f  W=%.6e  T/(8 pi a^3 W)=%.5f  ref=%.5f  error %+.2f%%\n", n,
      a, xi, phi_of(a, n), st.U, ratio, ref, 100 * e);
  /* spinning sphere: no drift */
  const double vn = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  ASSERT_MSG(vn <= 1e-8 * fabs(w[2]) * a, "spinning sphere drifts: |V| / (W a) = %g",
             vn / (w[2] * a));
  ASSERT_MSG(fabs(w[0]) + fabs(w[1]) <= 1e-8 * fabs(w[2]), "spin axis tilts");
  sp_sim_destroy(s);
  sp_params_free(&p);
  ASSERT_MSG(fabs(e) <= 0.02, "torque error %.2f%% exceeds 2%%", 100 * e);
  return 0;
}

SP_TEST(torque_phi_0085) { return torque_case(22, 6, 2); }
SP_TEST(torque_phi_0019) { return torque_case(36, 6, 2); }
SP_TEST(torque_a4_phi_0098) { return torque_case(14, 4, 2); }

SP_TEST_MAIN(T(drag_phi_0085), T(drag_phi_0019), T(drag_phi_0005), T(drag_a4_phi_0049),
             T(torque_phi_0085), T(torque_phi_0019), T(torque_a4_phi_0098))

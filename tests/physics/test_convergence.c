/* Time-step convergence of the SP coupling and the calibrated
 * hydrodynamic radius (issue 18; engine/core/coupling.c, engine/spec/derived.c).
 *
 * One sphere under a constant force (or torque) at the centre of a
 * periodic 32^3 box, Stokes approximation, FIX_CELL, steady state
 * extrapolated as in test_stokes.c.  The hydrodynamic radius a_h solves
 *   F / (6 pi eta a_h U) = K(a_h / L)
 * with K the simple-cubic array drag (Hasimoto 1959 + Sangani & Acrivos
 * 1982, the formula of engine/spec/derived.c; it agrees with
 * hasimoto_drag.csv to 1e-5 at these phi).  Checks:
 *   - the measured a_h equals the engine's table (spec.json derived
 *     hydrodynamic_radius) within 2e-4 dx: the table is this test's output
 *     (the slow tests print its rows), so a change of the coupling that
 *     moves a_h shows here;
 *   - relaxation coupling (default), xi = 2 dx: the drag changes by <= 1 %
 *     from dt factor 1 to 0.5 and by <= 0.5 % from 0.5 to 0.25 (issue 18);
 *     at xi = 1 dx the change is 1.2-1.7 % and 0.6-1.0 %, recorded in the
 *     table, not asserted (first-order splitting error ~ nu dt / xi^2);
 *   - torque T / (8 pi eta a^3 W) at xi = 2: the same bounds.
 * CI runs a = 4, xi = 2 at factors 1 and 0.5 with both couplings (the
 * KAPSEL coupling's a_h grows by 0.15 dx when dt halves). */
#include "phys_util.h"
#include "sp_test.h"

static double K_sc(double a, double L) {
  const double c = 4.0 / 3.0 * M_PI * a * a * a / (L * L * L);
  return 1 / (1 - 1.7601 * cbrt(c) + c - 1.5593 * c * c + 3.9799 * pow(c, 8.0 / 3) -
              3.0734 * pow(c, 10.0 / 3));
}

/* a_h from F = 6 pi a_h U K(a_h / L): a contraction, iterated to 1e-12 */
static double ah_from(double F, double U, double L, double a) {
  double ah = a;
  for (int it = 0; it < 500; it++) {
    const double nx = 0.5 * ah + 0.5 * F / (6 * M_PI * U * K_sc(ah, L));
    if (fabs(nx - ah) < 1e-12) return nx;
    ah = nx;
  }
  return ah;
}

typedef struct {
  double K;    /* F / (6 pi a U), nominal radius */
  double ah;   /* measured a_h */
  double ah_d; /* spec.json derived hydrodynamic_radius */
  double T;    /* torque ratio T / (8 pi a^3 W) */
} meas;

enum { L_BOX = 32 };

static int measure(double a, double xi, double factor, int coupling, int torque, meas *m) {
  sp_params p = one_sphere(L_BOX, a, xi);
  p.time.factor = factor;
  p.particles.coupling = coupling;
  const double F = 0.05, T = 0.5;
  if (torque)
    p.particles.species[0].torque[2] = T;
  else
    p.particles.species[0].force[0] = F;
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT_MSG(s, "create: %s", err.msg);
  steady st;
  ASSERT(run_steady(s, L_BOX, torque ? 2 : 0, torque, &st) == 0);
  m->ah_d = sp_params_derived(&p).hydrodynamic_radius[0];
  if (torque) {
    m->T = T / (8 * M_PI * a * a * a * st.U);
  } else {
    m->K = F / (6 * M_PI * a * st.U);
    m->ah = ah_from(F, st.U, L_BOX, a);
  }
  fprintf(stderr, "%s a=%g xi=%g factor=%g nu dt=%.5f: ", coupling ? "kapsel" : "relaxation", a, xi,
          factor, sp_sim_dt(s));
  if (torque)
    fprintf(stderr, "T/(8 pi a^3 W) = %.5f\n", m->T);
  else
    fprintf(stderr, "K = %.5f  a_h = %.4f (table %.4f)\n", m->K, m->ah, m->ah_d);
  sp_sim_destroy(s);
  sp_params_free(&p);
  /* SP_TABLE_PRINT=1 (regenerating the table) skips the comparison */
  if (!torque && !getenv("SP_TABLE_PRINT"))
    ASSERT_MSG(fabs(m->ah - m->ah_d) <= 2e-4, "a_h %.5f differs from the engine table %.5f", m->ah,
               m->ah_d);
  return 0;
}

/* the change of q between successive factors, relative */
static double rel(double x, double y) { return fabs(y - x) / fabs(x); }

/* factors 1, 0.5 (and 0.25 when nf = 3) of one case; asserts the issue's
 * bounds when bounds is set; prints the table row (a_h at 0.25, 0.5, 1) */
static int sweep(double a, double xi, int coupling, int torque, int nf, int bounds) {
  const double fac[3] = {1, 0.5, 0.25};
  meas m[3];
  double q[3];
  for (int i = 0; i < nf; i++) {
    if (measure(a, xi, fac[i], coupling, torque, &m[i])) return 1;
    q[i] = torque ? m[i].T : m[i].K;
  }
  if (!torque && nf == 3)
    fprintf(stderr, "table row (a=%g xi=%g %s): {%.4f, %.4f, %.4f}\n", a, xi,
            coupling ? "kapsel" : "relaxation", m[2].ah, m[1].ah, m[0].ah);
  fprintf(stderr, "  change 1 -> 0.5: %.2f %%", 100 * rel(q[0], q[1]));
  if (nf == 3) fprintf(stderr, ", 0.5 -> 0.25: %.2f %%", 100 * rel(q[1], q[2]));
  fprintf(stderr, "\n");
  if (bounds) {
    ASSERT_MSG(rel(q[0], q[1]) <= 0.01, "change from dt factor 1 to 0.5 is %.2f %% > 1 %%",
               100 * rel(q[0], q[1]));
    if (nf == 3)
      ASSERT_MSG(rel(q[1], q[2]) <= 0.005, "change from 0.5 to 0.25 is %.2f %% > 0.5 %%",
                 100 * rel(q[1], q[2]));
  }
  return 0;
}

/* The calibrated radius is the particle's, not the box's: measured at
 * phi = 0.028 (L = 32), it predicts the drag at phi = 0.085 (a = 6, L = 22,
 * the README case) within 0.5 %: F / (6 pi eta a_h U) against K(a_h / L). */
SP_TEST(relaxation_ah_phi_0085) {
  sp_params p = one_sphere(22, 6, 2);
  const double F = 0.05;
  p.particles.species[0].force[0] = F;
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT_MSG(s, "create: %s", err.msg);
  steady st;
  ASSERT(run_steady(s, 22, 0, 0, &st) == 0);
  const double ah = sp_params_derived(&p).hydrodynamic_radius[0];
  const double Kh = F / (6 * M_PI * ah * st.U), Kr = K_sc(ah, 22), e = Kh / Kr - 1;
  fprintf(stderr,
          "L=22 a=6 xi=2: a_h = %.4f (table), K(a_h) = %.5f, K_ref(a_h/L) = %.5f: %+.2f %%; "
          "nominal radius: K = %.5f vs %.5f: %+.2f %%\n",
          ah, Kh, Kr, 100 * e, F / (6 * M_PI * 6 * st.U), K_sc(6, 22),
          100 * (F / (6 * M_PI * 6 * st.U) / K_sc(6, 22) - 1));
  sp_sim_destroy(s);
  sp_params_free(&p);
  ASSERT_MSG(fabs(e) <= 0.005, "drag with a_h off by %.2f %%", 100 * e);
  return 0;
}

SP_TEST(relaxation_dt_a4_xi2) { return sweep(4, 2, SP_COUPLING_RELAXATION, 0, 2, 1); }
SP_TEST(kapsel_dt_a4_xi2) { return sweep(4, 2, SP_COUPLING_KAPSEL, 0, 2, 0); }

/* the table (slow): every a, xi, factor, both couplings */
static int table(int coupling) {
  const double as[3] = {4, 6, 8}, xis[2] = {2, 1};
  int fail = 0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 2; j++)
      fail |=
          sweep(as[i], xis[j], coupling, 0, 3, coupling == SP_COUPLING_RELAXATION && xis[j] == 2);
  return fail;
}
SP_TEST(relaxation_drag_table) { return table(SP_COUPLING_RELAXATION); }
SP_TEST(kapsel_drag_table) { return table(SP_COUPLING_KAPSEL); }
SP_TEST(relaxation_torque) {
  int fail = 0;
  for (int i = 4; i <= 8; i += 2)
    fail |= sweep(i, 2, SP_COUPLING_RELAXATION, 1, 3, 1);
  return fail;
}

SP_TEST_MAIN(T(relaxation_ah_phi_0085), T(relaxation_dt_a4_xi2), T(kapsel_dt_a4_xi2),
             T(relaxation_drag_table), T(kapsel_drag_table), T(relaxation_torque))

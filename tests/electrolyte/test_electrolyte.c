/* Mode electrolyte (engine/electrolyte.c) against published numbers
 * (tests/data/README.md, "Electrophoresis") and its own invariants:
 *   dh_equilibrium      one fixed, weakly charged sphere, no field, salt:
 *                       Psi(r) outside a + xi follows Debye-Hueckel
 *                       Psi0 (a/r) e^{-kappa (r - a)} (Psi0 fitted) to 3 %,
 *                       and the total charge is 0 to 1e-10 (relative to |Z|);
 *                       the stationary state of the dynamics is the
 *                       Poisson-Boltzmann initial state.
 *   conservation_moving ion totals conserved to 1e-10 over a run with a
 *                       particle moving through the box (salt, advection).
 *   saltfree_counterions counter-ion charge = -sum Z (uniform and PB init,
 *                       two particles), conserved while they move.
 *   field_reverse_linear reversing E reverses V (bitwise symmetric setup),
 *                       doubling a small E doubles V (<= 1 %).
 *   ac_field_follows    an ac field drives the velocity back and forth
 *                       (extrema just after the field's, equal and opposite
 *                       to 30 %).
 *   per_particle_charge each particle carries exactly Z e (overlapping
 *                       shells included, 1e-12).
 *   resume_bitwise      checkpoint at N, resume to N + M == one run of
 *                       N + M steps, bit for bit (fields, ions, particles,
 *                       observables), ac field, two particles, advection.
 *   threads_deterministic two 2-thread runs agree bit for bit.
 *   mobility_fast       a cheap Henry check (32^3, a = 4, kappa a = 1,
 *                       zeta~ = -0.04) at 5 %: measured -4.1 %, mostly the
 *                       small box (the double layers of the images overlap
 *                       at the e^{-3} level, phi = 0.8 %; a = 4 is also
 *                       coarser than the slow set's a = 5, 6).
 *   slow set (boxes in which the images' double layers do not overlap:
 *   e^{-(L/2 - a)/lambda_D} < 0.5 %):
 *     mobility_henry_ka1  64^3, a = 5, lambda_D = 5, zeta~ = -0.04: -0.2 %
 *     mobility_henry_ka3  48^3, a = 6, lambda_D = 2, zeta~ = -0.033: -0.9 %
 *     mobility_ow_ka1     64^3, a = 5, lambda_D = 5, zeta~ = -1.5 against
 *                         O'Brien-White with the run's m = 1/(6 pi eta
 *                         lambda_B Gamma) = 2/3 (tests/data/obrien_white.py with
 *                         m = 2/3: Qt = 3.10275, E_m = 1.424617)
 *   The mobility runs start from the PB equilibrium, switch E on at t = 0
 *   and extrapolate the exponential approach (see mobility()).
 */
#include <stdint.h>
#include <unistd.h>

#include "electrolyte.h"
#include "physics/phys_util.h"
#include "sp_test.h"

/* One sphere of radius a at the box centre, salt with Debye length lD
 * (lD = 0: salt-free), charge Z, Stokes flow, Gamma = kT = eps = 1. */
static sp_params elec_sphere(int n, double a, double xi, double Z, double lD) {
  sp_params p = one_sphere(n, a, xi);
  p.mode = SP_MODE_ELECTROLYTE;
  p.particles.species[0].charge = Z;
  p.electrolyte.has_salt = lD > 0;
  p.electrolyte.salt_debye_length = lD;
  p.electrolyte.init_profile = SP_PROFILE_PB;
  return p;
}

static sp_sim *mk(const sp_params *p) {
  sp_error err;
  sp_sim *s = sp_sim_create(p, &(sp_sim_opts){.threads = test_threads()}, &err);
  if (!s) fprintf(stderr, "create: %s\n", err.msg);
  return s;
}

static double obs(sp_sim *s, const char *name) {
  double v[SP_MAX_OBS];
  sp_sim_observe(s, v);
  for (int i = 0; i < sp_sim_observable_count(s); i++)
    if (strcmp(sp_sim_observable_name(s, i), name) == 0) return v[i];
  return NAN;
}

/* ---- equilibrium ------------------------------------------------------------ */

/* Potential along +x, +y, +z from the centre node; fit Psi = A f(r) + B,
 * f = (a/r) e^{-kappa (r - a)}, B the corner value, over r in
 * [a + xi, a + xi + 2/kappa], and
 * return the largest relative deviation there. */
static int dh_check(int n, double a, double xi, double Z, double lD, int steps) {
  sp_params p = elec_sphere(n, a, xi, Z, lD);
  p.particles.species[0].motion = SP_MOTION_FIXED;
  sp_sim *s = mk(&p);
  ASSERT(s);
  ASSERT(sp_sim_step(s, steps) == SP_OK);
  const sp_grid *g = &s->fl.g;
  double *psi = sp__field_alloc(g);
  ASSERT(psi && sp__elec_potential(s, psi) == SP_OK);
  /* the bulk kappa from the far-field concentrations (corner of the box) */
  const size_t corner = sp__ridx(g, 0, 0, 0);
  double k2 = 0;
  for (int al = 0; al < sp__elec_nspecies(s); al++) {
    const double z = sp__elec_valence(s, al);
    k2 += 4 * M_PI * (1.0 / (4 * M_PI)) * z * z * sp__elec_ions(s, al)[corner];
  }
  const double kappa = sqrt(k2);
  const int c = n / 2;
  double r_[256], y_[256];
  int m = 0;
  for (int d = 0; d < 3; d++)
    for (int t = 1; t < n / 2; t++) {
      const double r = t;
      if (r < a + xi || r > a + xi + 2 / kappa) continue;
      int ii[3] = {c, c, c};
      ii[d] += t;
      r_[m] = r;
      y_[m] = psi[sp__ridx(g, ii[0], ii[1], ii[2])];
      m++;
    }
  /* the far-field potential (zero of DH) is the value at the box corner,
   * the point farthest from the sphere; least squares for A */
  const double B = psi[corner];
  double sff = 0, sfy = 0;
  for (int i = 0; i < m; i++) {
    const double f = a / r_[i] * exp(-kappa * (r_[i] - a));
    sff += f * f, sfy += f * (y_[i] - B);
  }
  const double A = sfy / sff;
  double worst = 0;
  for (int i = 0; i < m; i++) {
    const double f = A * a / r_[i] * exp(-kappa * (r_[i] - a)) + B;
    worst = fmax(worst, fabs(y_[i] - f) / fabs(y_[i] - B));
    if (getenv("SPX_DEBUG"))
      fprintf(stderr, "  r=%g psi=%.6g fit=%.6g dev=%.4f\n", r_[i], y_[i], f,
              (y_[i] - f) / (y_[i] - B));
  }
  /* DH surface potential for the charge Z (seed eq. 41), for reference */
  const double zdh = Z / (4 * M_PI * a * (1 + kappa * a));
  const double qtot = obs(s, "total_charge");
  fprintf(stderr,
          "dh: L=%d a=%g xi=%g Z=%g lD=%g kappa=%.5f (1/lD %.5f)  Psi0 fit %.5g (DH %.5g)  B=%.3g  "
          "worst dev %.3f%% over %d points  total charge %.3g  PB iterations %d  max|V| %.2g\n",
          n, a, xi, Z, lD, kappa, 1 / lD, A, zdh, B, 100 * worst, m, qtot,
          sp__elec_pb_iterations(s), obs(s, "vp_x"));
  sp__field_free(psi);
  sp_sim_destroy(s);
  sp_params_free(&p);
  ASSERT_MSG(worst <= 0.03, "DH deviation %.2f%% > 3%%", 100 * worst);
  ASSERT_MSG(fabs(qtot) <= 1e-10 * fabs(Z), "total charge %g", qtot);
  return 0;
}

/* L = 48 with lD = 4: the images of the double layer are 48 away, their
 * potential at r <= a + xi + 3 lD is below e^{-(48-18)/4} ~ 6e-4 of the
 * local value, so the free-space DH form applies. */
SP_TEST(dh_equilibrium) { return dh_check(48, 4, 2, -4, 4, 200); }

/* ---- conservation -------------------------------------------------------------- */

SP_TEST(conservation_moving) {
  sp_params p = elec_sphere(32, 4, 2, -40, 4);
  p.fluid.advection = 1;
  p.fluid.fix_cell[0] = p.fluid.fix_cell[1] = p.fluid.fix_cell[2] = 1;
  p.particles.species[0].motion = SP_MOTION_FIXED;
  p.particles.species[0].velocity[0] = 0.05; /* crosses several cells */
  p.particles.species[0].velocity[1] = 0.03;
  p.electrolyte.field_type = SP_FIELD_DC;
  p.electrolyte.field_E[0] = 0.05;
  sp_sim *s = mk(&p);
  ASSERT(s);
  const double n0 = obs(s, "ion_total_positive"), n1 = obs(s, "ion_total_negative");
  double worst = 0, qworst = 0;
  for (int t = 0; t < 150; t++) {
    ASSERT(sp_sim_step(s, 1) == SP_OK);
    worst = fmax(worst, fabs(obs(s, "ion_total_positive") - n0) / n0);
    worst = fmax(worst, fabs(obs(s, "ion_total_negative") - n1) / n1);
    qworst = fmax(qworst, fabs(obs(s, "total_charge")));
  }
  double pos[3];
  sp_sim_get_particles(s, pos, NULL, NULL, NULL, NULL);
  fprintf(stderr,
          "conservation: N+ %.15g N- %.15g  worst rel change %.3g  worst |Q| %.3g  "
          "particle at %.3f %.3f\n",
          n0, n1, worst, qworst, pos[0], pos[1]);
  sp_sim_destroy(s);
  sp_params_free(&p);
  ASSERT(worst <= 1e-10);
  ASSERT(qworst <= 1e-10 * 40);
  return 0;
}

static int saltfree_case(int profile) {
  sp_params p = elec_sphere(32, 4, 2, -30, 0);
  p.electrolyte.init_profile = profile;
  p.electrolyte.counterion_valence = 2;
  p.particles.species[0].count = 2;
  p.particles.species[0].motion = SP_MOTION_FIXED;
  p.particles.species[0].velocity[2] = 0.04;
  p.particles.init.nuser = 2;
  p.particles.init.user = realloc(p.particles.init.user, 2 * sizeof(sp_user_particle));
  memset(p.particles.init.user, 0, 2 * sizeof(sp_user_particle));
  p.particles.init.user[0].r[0] = 8, p.particles.init.user[0].r[1] = 8,
  p.particles.init.user[0].r[2] = 8;
  p.particles.init.user[1].r[0] = 24, p.particles.init.user[1].r[1] = 20,
  p.particles.init.user[1].r[2] = 16;
  sp_sim *s = mk(&p);
  ASSERT(s);
  ASSERT_EQ_INT(sp__elec_nspecies(s), 1);
  ASSERT(sp__elec_valence(s, 0) == 2);
  double w = 0;
  for (int t = 0; t <= 60; t++) {
    if (t) ASSERT(sp_sim_step(s, 1) == SP_OK);
    const double qi = obs(s, "total_ion_charge"), nc = obs(s, "ion_total_counterion");
    w = fmax(w, fabs(qi - 60) / 60);
    ASSERT_NEAR(qi, 2 * nc, 1e-12 * 60);
  }
  fprintf(stderr,
          "saltfree (%s): counter-ion charge %.15g (-sum Z = 60), worst rel dev %.3g, PB its %d\n",
          profile ? "PB" : "uniform", obs(s, "total_ion_charge"), w, sp__elec_pb_iterations(s));
  sp_sim_destroy(s);
  sp_params_free(&p);
  ASSERT(w <= 1e-10);
  return 0;
}
SP_TEST(saltfree_counterions) {
  return saltfree_case(SP_PROFILE_UNIFORM) || saltfree_case(SP_PROFILE_PB);
}

static sp_params three_particles(int which) {
  /* which = -1: all three; 0..2: only that one (same place) */
  static const double R[3][3] = {{8.3, 8.1, 8.7}, {16.4, 8.2, 8.6}, {20, 22.5, 19.25}};
  static const double Zs[3] = {-25, -25, 13};
  sp_params p = elec_sphere(32, 4, 2, 0, 5);
  const int n = which < 0 ? 3 : 1;
  p.particles.nspecies = n;
  p.particles.init.nuser = n;
  p.particles.init.user = realloc(p.particles.init.user, (size_t)n * sizeof(sp_user_particle));
  memset(p.particles.init.user, 0, (size_t)n * sizeof(sp_user_particle));
  for (int i = 0; i < n; i++) {
    const int src = which < 0 ? i : which;
    p.particles.species[i] = p.particles.species[0];
    p.particles.species[i].count = 1;
    p.particles.species[i].charge = Zs[src];
    memcpy(p.particles.init.user[i].r, R[src], sizeof R[src]);
  }
  return p;
}

static double field_sum(const sp_sim *s, const double *q) {
  const sp_grid *g = &s->fl.g;
  double t = 0;
  for (int i = 0; i < g->n[0]; i++)
    for (int j = 0; j < g->n[1]; j++)
      for (int k = 0; k < g->n[2]; k++)
        t += q[sp__ridx(g, i, j, k)];
  return t * g->dV;
}

/* Three particles, the shells of the first two overlapping (centres 8.1
 * apart, shells reach a + xi/2 = 5): the surface charge is the sum of the
 * single-particle charges, each integrating to exactly Z. */
SP_TEST(per_particle_charge) {
  sp_params p = three_particles(-1);
  sp_sim *s = mk(&p);
  ASSERT(s);
  const sp_grid *g = &s->fl.g;
  double *sum = calloc(g->nreal, sizeof(double));
  ASSERT(sum);
  static const double Zs[3] = {-25, -25, 13};
  for (int w = 0; w < 3; w++) {
    sp_params p1 = three_particles(w);
    sp_sim *s1 = mk(&p1);
    ASSERT(s1);
    double *q1 = sp__field_alloc(&s1->fl.g);
    ASSERT(q1 && sp__elec_surface_charge(s1, q1) == SP_OK);
    const double Q = field_sum(s1, q1);
    fprintf(stderr, "particle %d alone: charge %.15g (Z = %g)\n", w, Q, Zs[w]);
    ASSERT_NEAR(Q, Zs[w], 1e-12 * fabs(Zs[w]));
    for (size_t r = 0; r < g->nreal; r++)
      sum[r] += q1[r];
    sp__field_free(q1);
    sp_sim_destroy(s1);
    sp_params_free(&p1);
  }
  double *q = sp__field_alloc(g);
  ASSERT(q && sp__elec_surface_charge(s, q) == SP_OK);
  double dmax = 0, qmax = 0;
  for (size_t r = 0; r < g->nreal; r++) {
    dmax = fmax(dmax, fabs(q[r] - sum[r]));
    qmax = fmax(qmax, fabs(q[r]));
  }
  const double Q = field_sum(s, q), qt = obs(s, "total_charge");
  fprintf(stderr,
          "three particles: surface charge %.15g (sum Z = -37), max |q - sum q_i| %.3g "
          "(max q %.3g), total charge with ions %.3g\n",
          Q, dmax, qmax, qt);
  ASSERT(dmax <= 1e-14 * qmax);
  ASSERT_NEAR(Q, -37, 1e-11);
  ASSERT(fabs(qt) <= 1e-10 * 63);
  sp__field_free(q);
  free(sum);
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 0;
}

/* ---- field response ------------------------------------------------------------- */

static double vx_after(double Ex, int steps, int64_t *nsteps) {
  sp_params p = elec_sphere(32, 4, 2, -20, 4);
  p.electrolyte.field_type = SP_FIELD_DC;
  p.electrolyte.field_E[0] = Ex;
  p.fluid.advection = 1;
  sp_sim *s = mk(&p);
  if (!s || sp_sim_step(s, steps) != SP_OK) return NAN;
  double v[3];
  sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
  *nsteps = sp_sim_step_count(s);
  sp_sim_destroy(s);
  sp_params_free(&p);
  return v[0];
}

SP_TEST(field_reverse_linear) {
  int64_t n;
  const int steps = 300;
  const double E = 0.002;
  const double v1 = vx_after(E, steps, &n), vm = vx_after(-E, steps, &n),
               v2 = vx_after(2 * E, steps, &n);
  fprintf(stderr, "field: V(E)=%.10e V(-E)=%.10e V(2E)=%.10e  V(2E)/V(E)=%.6f  (%lld steps)\n", v1,
          vm, v2, v2 / v1, (long long)n);
  ASSERT(v1 < 0); /* Z < 0 moves against E */
  ASSERT_REL(vm, -v1, 1e-9);
  ASSERT_REL(v2 / v1, 2.0, 0.01);
  return 0;
}

/* AC field E0 sin(2 pi f t): the particle velocity follows the field with
 * the sign of Z E (a negative sphere moves against E), reversing with it. */
SP_TEST(ac_field_follows) {
  sp_params p = elec_sphere(16, 3, 2, -10, 3);
  p.electrolyte.field_type = SP_FIELD_AC;
  p.electrolyte.field_E[0] = 0.01;
  p.electrolyte.field_frequency = 0.01; /* period 100, relaxation times <~ 9 */
  sp_sim *s = mk(&p);
  ASSERT(s);
  double vmin = 0, vmax = 0, tmin = 0, tmax = 0, v[3];
  while (sp_sim_time(s) < 100) {
    ASSERT(sp_sim_step(s, 1) == SP_OK);
    sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
    if (v[0] < vmin) vmin = v[0], tmin = sp_sim_time(s);
    if (v[0] > vmax) vmax = v[0], tmax = sp_sim_time(s);
  }
  fprintf(stderr, "ac: V_x min %.4e at t = %.1f, max %.4e at t = %.1f (E max at 25, min at 75)\n",
          vmin, tmin, vmax, tmax);
  sp_sim_destroy(s);
  sp_params_free(&p);
  ASSERT(tmin > 25 && tmin < 50); /* lags the field maximum a little */
  ASSERT(tmax > 75 && tmax <= 100);
  ASSERT_REL(vmax, -vmin, 0.3);
  return 0;
}

/* ---- resume ---------------------------------------------------------------------- */

static sp_params resume_params(int64_t steps) {
  sp_params p = elec_sphere(16, 3, 2, -15, 3);
  p.fluid.advection = 1;
  p.particles.species[0].count = 2;
  p.particles.init.type = SP_INIT_USER;
  p.particles.init.nuser = 2;
  p.particles.init.user = realloc(p.particles.init.user, 2 * sizeof(sp_user_particle));
  memset(p.particles.init.user, 0, 2 * sizeof(sp_user_particle));
  p.particles.init.user[0].r[0] = 4.2, p.particles.init.user[0].r[1] = 4,
  p.particles.init.user[0].r[2] = 5;
  p.particles.init.user[1].r[0] = 12, p.particles.init.user[1].r[1] = 11.5,
  p.particles.init.user[1].r[2] = 10.8;
  p.electrolyte.field_type = SP_FIELD_AC;
  p.electrolyte.field_E[0] = 0.05;
  p.electrolyte.field_E[1] = 0.02;
  p.electrolyte.field_frequency = 0.05;
  p.steps = steps;
  p.output.every = 5;
  p.output.checkpoint_every = 10;
  p.output.observables_every = 1;
  p.output.formats = SP_FMT_HDF5;
  return p;
}

static int same_elec_state(sp_sim *a, sp_sim *b) {
  if (a->step != b->step || a->time != b->time) return 0;
  for (int d = 0; d < 3; d++)
    if (memcmp(a->fl.uk[d], b->fl.uk[d], a->fl.g.ncplx * sizeof(sp_cplx))) return 0;
  const size_t n3 = (size_t)a->np * 3 * sizeof(double);
  if (memcmp(a->pos, b->pos, n3) || memcmp(a->vel, b->vel, n3) || memcmp(a->fh, b->fh, n3))
    return 0;
  for (int al = 0; al < sp__elec_nspecies(a); al++)
    if (memcmp(sp__elec_ions(a, al), sp__elec_ions(b, al), a->fl.g.nreal * sizeof(double)))
      return 0;
  double *ra = sp__field_alloc(&a->fl.g), *rb = sp__field_alloc(&b->fl.g);
  int same = ra && rb && sp__elec_charge_density(a, ra) == SP_OK &&
             sp__elec_charge_density(b, rb) == SP_OK &&
             !memcmp(ra, rb, a->fl.g.nreal * sizeof(double));
  sp__field_free(ra);
  sp__field_free(rb);
  return same;
}

SP_TEST(resume_bitwise) {
  char base[] = "/tmp/spflow_elec_resume_XXXXXX";
  ASSERT(mkdtemp(base));
  char d1[600], d2[600];
  snprintf(d1, sizeof d1, "%s/split", base);
  snprintf(d2, sizeof d2, "%s/whole", base);
  sp_error err;
  ASSERT_MSG(split_and_whole_runs(resume_params, 20, 35, base, &err) == SP_OK, "run: %s", err.msg);
  sp_params p = resume_params(35);
  /* final states, loaded from each run's last checkpoint */
  sp_sim *a = mk(&p), *b = mk(&p);
  ASSERT(a && b);
  char c1[700], c2[700];
  snprintf(c1, sizeof c1, "%s/checkpoint.h5", d1);
  snprintf(c2, sizeof c2, "%s/checkpoint.h5", d2);
  ASSERT_MSG(sp_sim_load_checkpoint(a, c1) == SP_OK, "%s", sp_sim_errmsg(a));
  ASSERT_MSG(sp_sim_load_checkpoint(b, c2) == SP_OK, "%s", sp_sim_errmsg(b));
  ASSERT_EQ_INT(sp_sim_step_count(a), 35);
  ASSERT_MSG(same_elec_state(a, b), "resumed state differs from the uninterrupted run");
  /* and one more step from each agrees too */
  ASSERT(sp_sim_step(a, 1) == SP_OK && sp_sim_step(b, 1) == SP_OK);
  ASSERT(same_elec_state(a, b));
  sp_sim_destroy(a);
  sp_sim_destroy(b);
  sp_params_free(&p);
  char f1[700], f2[700];
  snprintf(f1, sizeof f1, "%s/observables.csv", d1);
  snprintf(f2, sizeof f2, "%s/observables.csv", d2);
  char *o1 = slurp_file(f1), *o2 = slurp_file(f2);
  ASSERT(o1 && o2);
  ASSERT_MSG(strcmp(o1, o2) == 0, "observables of the resumed run differ");
  ASSERT(strstr(o1, "free_energy_electrostatic") && strstr(o1, "ion_total_negative"));
  free(o1);
  free(o2);
  char cmd[700];
  snprintf(cmd, sizeof cmd, "rm -rf %s", base);
  ASSERT(system(cmd) == 0);
  return 0;
}

/* Two runs with 2 threads agree bit for bit (reductions per plane, serial
 * scatters). */
SP_TEST(threads_deterministic) {
  sp_params p = resume_params(30);
  sp_error err;
  sp_sim *a = sp_sim_create(&p, &(sp_sim_opts){.threads = 2}, &err),
         *b = sp_sim_create(&p, &(sp_sim_opts){.threads = 2}, &err),
         *c = sp_sim_create(&p, &(sp_sim_opts){.threads = 1}, &err);
  ASSERT(a && b && c);
  ASSERT(sp_sim_step(a, 30) == SP_OK && sp_sim_step(b, 30) == SP_OK && sp_sim_step(c, 30) == SP_OK);
  ASSERT_MSG(same_elec_state(a, b), "two 2-thread runs differ");
  ASSERT_MSG(same_elec_state(a, c), "1 and 2 threads differ");
  sp_sim_destroy(a);
  sp_sim_destroy(b);
  sp_sim_destroy(c);
  sp_params_free(&p);
  return 0;
}

/* ---- mobility --------------------------------------------------------------------- */

/* Start from the PB equilibrium, switch E on at t = 0, run to t1 =
 * max(2.5 / lambda, 6 / (D kappa^2)) and t2 = t1 + 1/lambda, lambda =
 * nu (2 pi / L)^2 the slowest fluid mode, and extrapolate the
 * single-exponential approach.  Returns the dimensionless mobility
 * E_m = 3 eta e mu / (2 eps kT), mu = V / E; here eta = e = eps = kT = 1,
 * so E_m = 1.5 V / E. */
static double mobility(int n, double a, double xi, double Z, double lD, double Ex, int adv,
                       double *Em_last) {
  sp_params p = elec_sphere(n, a, xi, Z, lD);
  p.electrolyte.field_type = SP_FIELD_DC;
  p.electrolyte.field_E[0] = Ex;
  p.fluid.advection = adv;
  sp_sim *s = mk(&p);
  if (!s) return NAN;
  const double lambda = pow(2 * M_PI / n, 2);
  const double t1 = fmax(2.5 / lambda, 6 * lD * lD), t2 = t1 + 1 / lambda;
  double v[3];
  while (sp_sim_time(s) < t1)
    if (sp_sim_step(s, 1)) return NAN;
  sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
  const double q1 = v[0], ta = sp_sim_time(s);
  while (sp_sim_time(s) < t2)
    if (sp_sim_step(s, 1)) return NAN;
  sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
  const double q2 = v[0], tb = sp_sim_time(s);
  const double e = exp(-lambda * (tb - ta));
  const double U = (q2 - q1 * e) / (1 - e);
  *Em_last = 1.5 * q2 / Ex;
  if (getenv("SPX_DUMP")) {
    const sp_grid *g = &s->fl.g;
    double *psi = sp__field_alloc(g), *rho = sp__field_alloc(g);
    sp__elec_potential(s, psi);
    sp__elec_charge_density(s, rho);
    for (int i = 0; i < n; i++) {
      const size_t r = sp__ridx(g, i, n / 2, n / 2);
      fprintf(stderr, "x=%2d phi=%.3f C+=%.6e C-=%.6e psi=%.4e rho=%.3e\n", i, s->phisum[r],
              sp__elec_ions(s, 0)[r], sp__elec_ions(s, 1)[r], psi[r], rho[r]);
    }
    sp__field_free(psi);
    sp__field_free(rho);
  }
  fprintf(stderr,
          "  mobility run: L=%d a=%g lD=%g Z=%g E=%g: V %.6e (last %.6e, at t1 %.6e), %lld steps\n",
          n, a, lD, Z, Ex, U, q2, q1, (long long)sp_sim_step_count(s));
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 1.5 * U / Ex;
}

/* Henry: E_m = (3/2) f(kappa a) zeta~ with f from henry_function.csv and
 * zeta~ from the charge by Debye-Hueckel, Qt / (1 + kappa a) (at these
 * |zeta~| <= 0.04 the exact PB relation differs by < 0.1 %). */
static double henry_case(int n, double a, double Z, double lD, double tol) {
  const double ka = a / lD, Qt = fabs(Z) / (4 * M_PI * a);
  double x[64], y[64];
  int nh = ref_read("henry_function.csv", 0, 1, x, y, 64);
  const double f = ref_interp(x, y, nh, ka);
  const double zt = Qt / (1 + ka);
  double Eml;
  const double Em = mobility(n, a, 2, Z, lD, 0.01, 0, &Eml);
  const double Emh = -1.5 * f * zt;
  const double err = (Em - Emh) / Emh;
  fprintf(stderr,
          "henry: L=%d a=%g kappa a=%g zeta~=%.4f f=%.5f  E_m sim %.5f (last %.5f)  Henry %.5f  "
          "error %+.2f%%\n",
          n, a, ka, -zt, f, Em, Eml, Emh, 100 * err);
  return fabs(err) <= tol ? 0 : 1;
}

/* 32^3, a = 4, lD = 4: cheap, images overlap at ~e^{-3}; phi = 0.8 %. */
SP_TEST(mobility_fast) { return henry_case(32, 4, -4, 4, 0.05); }
SP_TEST(mobility_henry_ka1) { return henry_case(64, 5, -5, 5, 0.05); }
SP_TEST(mobility_henry_ka3) { return henry_case(48, 6, -10, 2, 0.05); }

/* electrolyte.self_force (issue 18 item 4) on KAPSEL's colloid_1 sample
 * (examples/electrophoresis_single: 64^3, a = 5, xi = 2, Z = -100, Debye
 * length 10, E_x = 0.1, 5000 steps): "particle" (default) against the
 * isolated-sphere O'Brien-White value -0.0688 (validation.md §5, the
 * finite box and double-layer overlap allow a few %: within 3 %);
 * "fluid" with the KAPSEL coupling against KAPSEL's own result -0.0624
 * (an independent run of KAPSEL's way reproduced it within 0.3 %; here
 * within 1 %). */
static double kapsel_sample_vx(int self_force, int coupling) {
  sp_params p = elec_sphere(64, 5, 2, -100, 10);
  p.particles.species[0].mass_ratio = 1.1;
  p.particles.coupling = coupling;
  p.electrolyte.self_force = self_force;
  p.electrolyte.field_type = SP_FIELD_DC;
  p.electrolyte.field_E[0] = 0.1;
  sp_sim *s = mk(&p);
  if (!s) return NAN;
  double v[3] = {NAN, NAN, NAN};
  if (sp_sim_step(s, 5000) == SP_OK) sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
  fprintf(stderr, "colloid_1, self_force %s, coupling %s: V_x = %.5f at step 5000\n",
          self_force ? "fluid" : "particle", coupling ? "kapsel" : "relaxation", v[0]);
  sp_sim_destroy(s);
  sp_params_free(&p);
  return v[0];
}
SP_TEST(kapsel_sample_self_force_particle) {
  const double V = kapsel_sample_vx(SP_SELF_FORCE_PARTICLE, SP_COUPLING_RELAXATION);
  ASSERT_MSG(fabs(V / -0.0688 - 1) <= 0.03, "V_x %.5f vs O'Brien-White -0.0688", V);
  return 0;
}
SP_TEST(kapsel_sample_self_force_fluid) {
  const double V = kapsel_sample_vx(SP_SELF_FORCE_FLUID, SP_COUPLING_KAPSEL);
  ASSERT_MSG(fabs(V / -0.0624 - 1) <= 0.01, "V_x %.5f vs KAPSEL -0.0624", V);
  return 0;
}

/* CI: the two self_force settings differ the way the header says: with the
 * shell force on the fluid the particle is slower (32^3, a = 4, kappa a =
 * 1, 400 steps from the PB equilibrium). */
SP_TEST(self_force_fluid_slower) {
  double V[2];
  for (int k = 0; k < 2; k++) {
    sp_params p = elec_sphere(32, 4, 2, -4, 4);
    p.electrolyte.self_force = k ? SP_SELF_FORCE_FLUID : SP_SELF_FORCE_PARTICLE;
    p.electrolyte.field_type = SP_FIELD_DC;
    p.electrolyte.field_E[0] = 0.01;
    sp_sim *s = mk(&p);
    ASSERT(s);
    ASSERT(sp_sim_step(s, 400) == SP_OK);
    double v[3];
    sp_sim_get_particles(s, NULL, v, NULL, NULL, NULL);
    V[k] = v[0];
    sp_sim_destroy(s);
    sp_params_free(&p);
  }
  fprintf(stderr, "V_x particle %.5e, fluid %.5e (ratio %.3f)\n", V[0], V[1], V[1] / V[0]);
  ASSERT(V[0] < 0 && V[1] < 0);
  ASSERT_MSG(V[1] / V[0] < 0.95, "fluid/particle velocity ratio %.3f", V[1] / V[0]);
  return 0;
}

/* O'Brien-White at kappa a = 1, zeta~ = 1.5 (Qt = 3.10275), m = 2/3. */
SP_TEST(mobility_ow_ka1) {
  const double a = 5, lD = 5, Qt = 3.10275, Em_ow = 1.424617;
  const double Z = -Qt * 4 * M_PI * a;
  double Eml;
  const double Em = mobility(64, a, 2, Z, lD, 0.01, 0, &Eml);
  const double err = (-Em - Em_ow) / Em_ow;
  fprintf(stderr, "ow: kappa a=1 zeta~=1.5 Z=%.2f  E_m sim %.5f  OW %.5f  error %+.2f%%\n", Z, -Em,
          Em_ow, 100 * err);
  ASSERT(fabs(err) <= 0.05);
  return 0;
}

/* Exploration (not registered): SPX_N, SPX_A, SPX_LD, SPX_Z, SPX_E, SPX_ADV. */
SP_TEST(explore) {
  const char *g;
  int n = (g = getenv("SPX_N")) ? atoi(g) : 32;
  double a = (g = getenv("SPX_A")) ? atof(g) : 4, lD = (g = getenv("SPX_LD")) ? atof(g) : 4;
  double Z = (g = getenv("SPX_Z")) ? atof(g) : -4, E = (g = getenv("SPX_E")) ? atof(g) : 0.01;
  int adv = (g = getenv("SPX_ADV")) ? atoi(g) : 0;
  double Eml;
  double Em = mobility(n, a, 2, Z, lD, E, adv, &Eml);
  fprintf(stderr, "explore: E_m %.6f (last %.6f)\n", Em, Eml);
  return 0;
}

/* Benchmark (not registered): ms per step of the 64^3 single-particle
 * salt example and of one 64^3 r2c FFT in the same process. */
#include <time.h>
static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
SP_TEST(bench) {
  const char *g = getenv("SPX_N");
  const int n = g ? atoi(g) : 64;
  sp_params p = elec_sphere(n, 5, 2, -100, 10);
  p.fluid.advection = 1;
  p.electrolyte.field_type = SP_FIELD_DC;
  p.electrolyte.field_E[0] = 0.1;
  sp_sim *s = mk(&p);
  ASSERT(s);
  ASSERT(sp_sim_step(s, 5) == SP_OK);
  const int64_t f0 = sp__fft_count(s->fl.fft);
  const int nst = 50;
  double t0 = now_s();
  ASSERT(sp_sim_step(s, nst) == SP_OK);
  const double ms_step = 1e3 * (now_s() - t0) / nst;
  const double ffts = (double)(sp__fft_count(s->fl.fft) - f0) / nst;
  double *r = sp__field_alloc(&s->fl.g);
  sp_cplx *c = sp__cfield_alloc(&s->fl.g);
  for (size_t i = 0; i < s->fl.g.nreal; i++)
    r[i] = sin(0.001 * (double)i);
  const int nf = 200;
  t0 = now_s();
  for (int i = 0; i < nf; i++)
    sp__fft_r2c(s->fl.fft, r, c);
  const double ms_fft = 1e3 * (now_s() - t0) / nf;
  t0 = now_s();
  for (int i = 0; i < nf; i++)
    sp__fft_c2r(s->fl.fft, c, r);
  const double ms_ifft = 1e3 * (now_s() - t0) / nf;
  fprintf(stderr,
          "bench %d^3 electrolyte salt, 1 particle, %d threads: %.2f ms/step, %.1f FFTs/step; "
          "r2c %.3f ms, c2r %.3f ms; step / r2c = %.1f\n",
          n, test_threads(), ms_step, ffts, ms_fft, ms_ifft, ms_step / ms_fft);
  sp__field_free(r);
  sp__field_free(c);
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 0;
}

SP_TEST_MAIN(T(bench), T(ac_field_follows), T(threads_deterministic), T(dh_equilibrium),
             T(conservation_moving), T(saltfree_counterions), T(per_particle_charge),
             T(field_reverse_linear), T(resume_bitwise), T(mobility_fast), T(mobility_henry_ka1),
             T(mobility_henry_ka3), T(mobility_ow_ka1), T(explore),
             T(kapsel_sample_self_force_particle), T(kapsel_sample_self_force_fluid),
             T(self_force_fluid_slower))

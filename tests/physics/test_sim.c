/* Whole-simulation properties of the navier_stokes mode: momentum
 * conservation, bit-for-bit resume, determinism with two simulations in
 * one process, and the blow-up report. */
#include <sys/stat.h>
#include <unistd.h>

#include "phys_util.h"
#include "sim.h"
#include "sim_compare.h"
#include "sp_test.h"

/* Two spheres of different radius and density pushed by opposite forces,
 * FIX_CELL off, full Navier-Stokes.  The external forces cancel, so the
 * total momentum -- fluid field (which includes the particle interiors) plus
 * the particles' excess mass (M_i - rho dV sum w_i) V_i, w_i the coupling's
 * weights (sp__cw) -- stays zero.
 * The scheme conserves it up to the change of the discrete particle volume
 * sum phi_i as a sphere moves across the grid (docs/method.md §3.2-3.3), a
 * few 1e-4 of its mass; the bound asserted is 1e-3 of the applied impulse
 * F t. */
SP_TEST(momentum_conservation) {
  sp_params p = sp_params_default();
  p.mode = SP_MODE_NAVIER_STOKES;
  p.mesh.n[0] = p.mesh.n[1] = p.mesh.n[2] = 32;
  p.particles.nspecies = 2;
  p.particles.radius = 4;
  p.particles.xi = 2;
  p.particles.species[0].count = 1;
  p.particles.species[0].mass_ratio = 1.5;
  p.particles.species[0].force[0] = 0.3;
  p.particles.species[0].force[1] = 0.1;
  p.particles.species[1].count = 1;
  p.particles.species[1].radius = 5;
  p.particles.species[1].mass_ratio = 1.0;
  p.particles.species[1].force[0] = -0.3;
  p.particles.species[1].force[1] = -0.1;
  p.particles.init.type = SP_INIT_USER;
  p.particles.init.nuser = 2;
  p.particles.init.user = calloc(2, sizeof(sp_user_particle));
  const double r0[3] = {8.3, 10.1, 16.7}, r1[3] = {22.6, 21.2, 15.4};
  memcpy(p.particles.init.user[0].r, r0, sizeof r0);
  memcpy(p.particles.init.user[1].r, r1, sizeof r1);
  p.steps = 400;
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT_MSG(s, "create: %s", err.msg);
  const double box = 32.0 * 32 * 32;
  double worst = 0, impulse = 0, vmax = 0;
  for (int it = 0; it < 400; it++) {
    ASSERT(sp_sim_step(s, 1) == 0);
    double P[3];
    for (int d = 0; d < 3; d++)
      P[d] = p.fluid.rho * box * creal(s->fl.uk[d][0]) / s->fl.g.ntot;
    for (int64_t i = 0; i < s->np; i++) {
      double mt = 0;
      for (int m = 0; m < s->ent_n[i]; m++) {
        const sp_stencil_entry *e = s->ent + s->ent_off[i] + m;
        const double ps = s->phisum[e->idx];
        mt += sp__cw(s, ps, e->phi);
      }
      for (int d = 0; d < 3; d++)
        P[d] += (s->mass[i] - p.fluid.rho * s->fl.g.dV * mt) * s->vel[3 * i + d];
      vmax = fmax(vmax, fabs(s->vel[3 * i]));
    }
    impulse = 0.3 * sp_sim_time(s);
    worst = fmax(worst, sqrt(P[0] * P[0] + P[1] * P[1] + P[2] * P[2]) / impulse);
  }
  fprintf(stderr, "max |P| / (F t) = %.3g over 400 steps (particle speed %.3g)\n", worst, vmax);
  ASSERT(vmax > 1e-3); /* the particles did move */
  ASSERT_MSG(worst < 1e-3, "momentum drift %.3g of the impulse", worst);
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 0;
}

static sp_params small_suspension(int64_t steps) {
  sp_params p = sp_params_default();
  p.mode = SP_MODE_NAVIER_STOKES;
  p.mesh.n[0] = 24;
  p.mesh.n[1] = 20;
  p.mesh.n[2] = 16;
  p.fluid.fix_cell[0] = p.fluid.fix_cell[1] = p.fluid.fix_cell[2] = 1;
  p.particles.nspecies = 1;
  p.particles.radius = 3;
  p.particles.xi = 2;
  p.particles.species[0].count = 6;
  p.particles.species[0].mass_ratio = 2;
  p.particles.init.type = SP_INIT_RANDOM;
  p.gravity.g = 0.05;
  p.steps = steps;
  p.seed = 42;
  p.output.every = 5;
  p.output.checkpoint_every = 10;
  p.output.observables_every = 1;
  p.output.formats = SP_FMT_HDF5 | SP_FMT_VTK;
  return p;
}

static sp_sim *load_spec(sp_params (*mk)(int64_t), const char *dir, int64_t steps) {
  sp_params p = mk(steps);
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  sp_params_free(&p);
  char ck[512];
  snprintf(ck, sizeof ck, "%s/checkpoint.h5", dir);
  if (s && sp_sim_load_checkpoint(s, ck)) {
    fprintf(stderr, "load %s: %s\n", ck, sp_sim_errmsg(s));
    sp_sim_destroy(s);
    return NULL;
  }
  return s;
}

static sp_sim *load(const char *dir, int64_t steps) {
  return load_spec(small_suspension, dir, steps);
}

/* Two spheres with prescribed velocities that cross faces of a 16^3 box
 * in both directions within a few steps (sphere 0 starts 0.6 below x = L
 * moving +x and 0.5 above y = 0 moving -y; sphere 1 0.5 below z = L moving
 * +z and 1.5 above x = 0 moving -x).  A fixed particle moves by exactly dt V per step
 * (AB2 of a constant velocity), so its unwrapped position is R0 + V t. */
static const double cross_r0[2][3] = {{15.4, 0.5, 8.0}, {1.5, 9.0, 15.5}};
static const double cross_v[2][3] = {{0.8, -0.6, 0.1}, {-0.7, 0.05, 0.9}};

static sp_params crossing_spheres(int64_t steps) {
  sp_params p = sp_params_default();
  p.mode = SP_MODE_NAVIER_STOKES;
  p.mesh.n[0] = p.mesh.n[1] = p.mesh.n[2] = 16;
  p.particles.nspecies = 2;
  p.particles.radius = 3;
  p.particles.xi = 2;
  for (int k = 0; k < 2; k++) {
    p.particles.species[k].count = 1;
    p.particles.species[k].mass_ratio = 1;
    p.particles.species[k].motion = SP_MOTION_FIXED;
    memcpy(p.particles.species[k].velocity, cross_v[k], sizeof cross_v[k]);
  }
  p.particles.init.type = SP_INIT_USER;
  p.particles.init.nuser = 2;
  p.particles.init.user = calloc(2, sizeof(sp_user_particle));
  for (int k = 0; k < 2; k++) {
    memcpy(p.particles.init.user[k].r, cross_r0[k], sizeof cross_r0[k]);
    memcpy(p.particles.init.user[k].v, cross_v[k], sizeof cross_v[k]);
  }
  p.steps = steps;
  p.output.every = 10;
  p.output.checkpoint_every = 0;
  return p;
}

/* Image counters: each wrap into the box counts +1 or -1 on its axis, so
 * pos + image L is the unwrapped (continuous) trajectory R0 + V t, read
 * through the public accessor; a run resumed from a checkpoint in the
 * middle, with crossings before and after it, ends with the same counters
 * and positions bit for bit as the uninterrupted run. */
SP_TEST(image_counters) {
  sp_params p = crossing_spheres(60);
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT_MSG(s, "create: %s", err.msg);
  const double L = 16, dt = sp_sim_dt(s);
  int crossings = 0;
  for (int it = 1; it <= 60; it++) {
    ASSERT(sp_sim_step(s, 1) == 0);
    double pos[6];
    int64_t img[6];
    ASSERT(sp_sim_get_particles(s, pos, NULL, NULL, NULL, NULL) == SP_OK);
    ASSERT(sp_sim_get_images(s, img) == SP_OK);
    for (int i = 0; i < 6; i++) {
      ASSERT(pos[i] >= 0 && pos[i] < L);
      const double want = cross_r0[i / 3][i % 3] + cross_v[i / 3][i % 3] * dt * it;
      ASSERT_MSG(fabs(pos[i] + (double)img[i] * L - want) < 1e-9,
                 "step %d, coordinate %d: unwrapped %.12g, want %.12g (image %lld)", it, i,
                 pos[i] + (double)img[i] * L, want, (long long)img[i]);
      crossings += it == 60 ? (int)llabs(img[i]) : 0;
    }
  }
  int64_t img[6];
  ASSERT(sp_sim_get_images(s, img) == SP_OK);
  fprintf(stderr, "dt %.4g, images after 60 steps: %lld %lld %lld / %lld %lld %lld\n", dt,
          (long long)img[0], (long long)img[1], (long long)img[2], (long long)img[3],
          (long long)img[4], (long long)img[5]);
  /* +x and -y for sphere 0, +z and -x for sphere 1 */
  ASSERT(img[0] >= 1 && img[1] <= -1 && img[5] >= 1 && img[3] <= -1 && crossings >= 4);
  ASSERT(sp_sim_get_images(s, NULL) == SP_EINVAL);
  sp_sim_destroy(s);
  sp_params_free(&p);

  char base[] = "/tmp/spflow_images_XXXXXX";
  ASSERT(mkdtemp(base));
  char d1[600], d2[600];
  snprintf(d1, sizeof d1, "%s/split", base);
  snprintf(d2, sizeof d2, "%s/whole", base);
  ASSERT_MSG(split_and_whole_runs(crossing_spheres, 30, 60, base, &err) == SP_OK, "run: %s",
             err.msg);
  sp_sim *a = load_spec(crossing_spheres, d1, 60), *b = load_spec(crossing_spheres, d2, 60);
  ASSERT(a && b);
  int64_t ia[6], ib[6];
  ASSERT(sp_sim_get_images(a, ia) == SP_OK && sp_sim_get_images(b, ib) == SP_OK);
  ASSERT(memcmp(ia, img, sizeof ia) == 0 && memcmp(ib, img, sizeof ib) == 0);
  ASSERT_MSG(same_state(a, b), "resumed state differs from the uninterrupted run");
  sp_sim_destroy(a);
  sp_sim_destroy(b);
  char cmd[800];
  snprintf(cmd, sizeof cmd, "rm -rf %s", base);
  ASSERT(system(cmd) == 0);
  return 0;
}

/* N steps, then a resumed run to N + M, equals one run of N + M steps bit
 * for bit: the final states (fields, particles and their history) and the
 * observables rows. */
SP_TEST(resume_bitwise) {
  char base[] = "/tmp/spflow_resume_XXXXXX";
  ASSERT(mkdtemp(base));
  char d1[600], d2[600];
  snprintf(d1, sizeof d1, "%s/split", base);
  snprintf(d2, sizeof d2, "%s/whole", base);
  sp_error err;
  ASSERT_MSG(split_and_whole_runs(small_suspension, 20, 45, base, &err) == SP_OK, "run: %s",
             err.msg);
  sp_sim *a = load(d1, 45), *b = load(d2, 45);
  ASSERT(a && b);
  ASSERT_EQ_INT(sp_sim_step_count(a), 45);
  ASSERT_MSG(same_state(a, b), "resumed state differs from the uninterrupted run");
  sp_sim_destroy(a);
  sp_sim_destroy(b);
  char f1[700], f2[700];
  snprintf(f1, sizeof f1, "%s/observables.csv", d1);
  snprintf(f2, sizeof f2, "%s/observables.csv", d2);
  char *c1 = slurp_file(f1), *c2 = slurp_file(f2);
  ASSERT(c1 && c2);
  ASSERT_MSG(strcmp(c1, c2) == 0, "observables.csv differ");
  int rows = 0;
  for (char *q = c1; *q; q++)
    rows += *q == '\n';
  ASSERT_EQ_INT(rows, 47); /* header + steps 0..45 */
  free(c1);
  free(c2);
  char cmd[800];
  snprintf(cmd, sizeof cmd, "rm -rf %s", base);
  ASSERT(system(cmd) == 0);
  return 0;
}

/* Two simulations of the same spec in one process, stepped alternately,
 * stay bit-identical (no shared mutable state); a different seed gives a
 * different configuration. */
SP_TEST(two_sims_deterministic) {
  sp_params p = small_suspension(30);
  p.fluid.fix_cell[0] = 0;
  sp_error err;
  sp_sim *a = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  sp_sim *b = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  p.seed = 43;
  sp_sim *c = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT(a && b && c);
  for (int i = 0; i < 30; i++) {
    ASSERT(sp_sim_step(a, 1) == 0);
    ASSERT(sp_sim_step(b, 1) == 0);
  }
  ASSERT(same_state(a, b));
  ASSERT(memcmp(a->pos, c->pos, 3 * sizeof(double) * (size_t)a->np) != 0);
  sp_sim_destroy(a);
  sp_sim_destroy(b);
  sp_sim_destroy(c);
  sp_params_free(&p);
  return 0;
}

/* With two threads (FFTW threads + parallel grid and particle loops, the
 * scatters by x-slab ownership) a run is reproducible bit for bit and equal
 * bit for bit to the one-thread run, with and without advection (modes
 * navier_stokes and Stokes flow; the kapsel and the relaxation coupling). */
SP_TEST(threads_deterministic) {
  for (int v = 0; v < 3; v++) {
    sp_params p = small_suspension(25);
    p.fluid.advection = v != 1;
    if (v == 2) p.particles.coupling = SP_COUPLING_KAPSEL;
    sp_error err;
    sp_sim *a = sp_sim_create(&p, &(sp_sim_opts){.threads = 2}, &err);
    sp_sim *b = sp_sim_create(&p, &(sp_sim_opts){.threads = 2}, &err);
    sp_sim *c = sp_sim_create(&p, &(sp_sim_opts){.threads = 1}, &err);
    ASSERT(a && b && c);
    ASSERT(sp_sim_step(a, 25) == 0 && sp_sim_step(b, 25) == 0 && sp_sim_step(c, 25) == 0);
    ASSERT_MSG(same_state(a, b), "two runs with 2 threads differ (variant %d)", v);
    double dv = 0, vmax = 0;
    for (int64_t i = 0; i < 3 * a->np; i++) {
      dv = fmax(dv, fabs(a->vel[i] - c->vel[i]));
      vmax = fmax(vmax, fabs(c->vel[i]));
    }
    fprintf(stderr,
            "variant %d, 1 vs 2 threads: max velocity difference %.3g (max velocity %.3g)\n", v, dv,
            vmax);
    ASSERT(vmax > 0);
    ASSERT_MSG(same_state(a, c), "1 and 2 threads differ (variant %d)", v);
    sp_sim_destroy(a);
    sp_sim_destroy(b);
    sp_sim_destroy(c);
    sp_params_free(&p);
  }
  return 0;
}

/* Measured FFT plans keep a resume bit for bit: the checkpoint holds the
 * FFTW wisdom of the plans, a simulation created with it rebuilds every
 * plan from it (none measured again) and continues exactly as the
 * uninterrupted run.  And an estimate simulation created after measured
 * ones plans as if nothing had been measured: each planning starts from
 * its own wisdom only. */
SP_TEST(resume_measured_plans) {
  char base[] = "/tmp/spflow_plans_XXXXXX";
  ASSERT(mkdtemp(base));
  char ck[600];
  snprintf(ck, sizeof ck, "%s/checkpoint.h5", base);
  sp_params p = small_suspension(20);
  p.fluid.advection = 1;
  sp_error err;
  const int t = test_threads();
  sp_sim *e0 = sp_sim_create(&p, &(sp_sim_opts){.threads = t}, &err);
  sp_sim *a = sp_sim_create(&p, &(sp_sim_opts){.threads = t, .fft_planning = SP_FFT_MEASURE}, &err);
  ASSERT(e0 && a);
  ASSERT(sp_sim_fft_wisdom(e0) == NULL && sp_sim_fft_wisdom(a) != NULL);
  ASSERT(!sp_sim_fft_from_wisdom(a));
  ASSERT(sp_sim_step(a, 10) == 0 && sp_sim_save_checkpoint(a, ck) == 0 && sp_sim_step(a, 10) == 0);
  int pl = -1;
  char *w = NULL;
  ASSERT(sp_checkpoint_fft_planning(ck, &pl, &w, &err) == SP_OK);
  ASSERT_EQ_INT(pl, SP_FFT_MEASURE);
  ASSERT(w && strcmp(w, sp_sim_fft_wisdom(a)) == 0);
  sp_sim *b = sp_sim_create(
      &p, &(sp_sim_opts){.threads = t, .fft_planning = SP_FFT_MEASURE, .fft_wisdom = w}, &err);
  free(w);
  ASSERT(b);
  ASSERT_MSG(sp_sim_fft_from_wisdom(b), "the plans were measured again instead of rebuilt");
  ASSERT(sp_sim_load_checkpoint(b, ck) == 0 && sp_sim_step(b, 10) == 0);
  ASSERT_MSG(same_state(a, b), "resumed state differs from the uninterrupted run");
  sp_sim *e1 = sp_sim_create(&p, &(sp_sim_opts){.threads = t}, &err);
  ASSERT(e1 && sp_sim_step(e0, 20) == 0 && sp_sim_step(e1, 20) == 0);
  ASSERT_MSG(same_state(e0, e1), "estimate plans changed after measured planning");
  sp_sim_destroy(a);
  sp_sim_destroy(b);
  sp_sim_destroy(e0);
  sp_sim_destroy(e1);
  sp_params_free(&p);
  char cmd[800];
  snprintf(cmd, sizeof cmd, "rm -rf %s", base);
  ASSERT(system(cmd) == 0);
  return 0;
}

/* A blow-up stops the step with SP_ENUMERIC and a message naming the step
 * and the quantity; the state stays readable. */
SP_TEST(blowup_reported) {
  sp_params p = small_suspension(100);
  p.particles.species[0].force[0] = 1e200;
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = test_threads()}, &err);
  ASSERT(s);
  int rc = sp_sim_step(s, 100);
  ASSERT_EQ_INT(rc, SP_ENUMERIC);
  const char *m = sp_sim_errmsg(s);
  fprintf(stderr, "message: %s\n", m);
  ASSERT(strstr(m, "step ") != NULL);
  ASSERT(strstr(m, "particle") || strstr(m, "kinetic_energy"));
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 0;
}

/* Modes not implemented are refused by create with a message naming the
 * mode, and a create failure leaves nothing behind (ASan checks leaks). */
/* A mode value outside sp_mode is refused with an error naming the field. */
SP_TEST(refuses_unknown_mode) {
  sp_params p = small_suspension(10);
  p.mode = 7;
  sp_error err = {0};
  sp_sim *s = sp_sim_create(&p, NULL, &err);
  ASSERT(s == NULL);
  ASSERT_EQ_INT(err.code, SP_EINVAL);
  ASSERT(strcmp(err.field, "mode") == 0);
  sp_params_free(&p);
  return 0;
}

SP_TEST_MAIN(T(momentum_conservation), T(resume_bitwise), T(resume_measured_plans),
             T(image_counters), T(two_sims_deterministic), T(threads_deterministic),
             T(blowup_reported), T(refuses_unknown_mode))

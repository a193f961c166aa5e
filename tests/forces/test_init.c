/* Tests of engine/init.c (sp__init_positions): every init type gives the
 * right count, inside the box, without overlaps, reproducibly from the
 * seed; lattices have the expected nearest-neighbour distance; infeasible
 * requests fail quickly with SP_EINVAL naming particles.init; mode shear
 * keeps the centres out of the wall-force range. */
#include <time.h>

#include "forces.h"
#include "init.h"
#include "sp_test.h"

/* A parameter set built by hand (independent of params.c). */
static sp_params mk(int type, int nx, int ny, int nz, double a, int64_t count) {
  sp_params p;
  memset(&p, 0, sizeof p);
  p.mode = SP_MODE_NAVIER_STOKES;
  p.mesh.n[0] = nx;
  p.mesh.n[1] = ny;
  p.mesh.n[2] = nz;
  p.mesh.dx = 1.0;
  p.particles.radius = a;
  p.particles.xi = 1.0;
  p.particles.nspecies = 1;
  p.particles.species[0].count = count;
  p.particles.lj.epsilon = 1.0;
  p.particles.lj.powers = SP_LJ_12_6;
  p.particles.lj.truncate = SP_LJ_REPULSIVE;
  p.particles.init.type = type;
  p.particles.init.iterations = 100;
  p.seed = 1;
  return p;
}

#define np_ sp_params_nparticles
/* radius of particle i (species order) */
static double rad_(const sp_params *p, int64_t i) {
  for (int s = 0; s < p->particles.nspecies; s++) {
    if (i < p->particles.species[s].count) return sp_params_species_radius(p, s);
    i -= p->particles.species[s].count;
  }
  return 0;
}

/* Brute-force geometry check: inside the box (y inside the channel in
 * mode shear), min over pairs of distance / sigma_ij >= minratio.  Returns
 * the minimum pair distance (absolute) in *dmin. */
static int check(const sp_params *p, const double *pos, double minratio, double *dmin) {
  double L[3];
  for (int d = 0; d < 3; d++)
    L[d] = p->mesh.n[d] * p->mesh.dx;
  int shear = p->mode == SP_MODE_SHEAR;
  int64_t n = np_(p);
  double worst = 1e300, dm = 1e300;
  sp_lj lj = {1, p->particles.lj.powers, SP_LJ_REPULSIVE};
  for (int64_t i = 0; i < n; i++) {
    for (int d = 0; d < 3; d++) {
      ASSERT_MSG(isfinite(pos[3 * i + d]), "particle %lld not finite", (long long)i);
      ASSERT_MSG(pos[3 * i + d] >= 0 && pos[3 * i + d] < L[d], "particle %lld axis %d at %g",
                 (long long)i, d, pos[3 * i + d]);
    }
    if (shear) {
      double w = sp__wall_range(&lj, rad_(p, i));
      ASSERT_MSG(pos[3 * i + 1] >= w && pos[3 * i + 1] <= L[1] - w,
                 "shear: particle %lld y = %g outside [%g, %g]", (long long)i, pos[3 * i + 1], w,
                 L[1] - w);
    }
    for (int64_t j = 0; j < i; j++) {
      double r2 = 0;
      for (int d = 0; d < 3; d++) {
        double x = pos[3 * i + d] - pos[3 * j + d];
        if (!(shear && d == 1)) x -= L[d] * nearbyint(x / L[d]);
        r2 += x * x;
      }
      double r = sqrt(r2);
      worst = fmin(worst, r / (rad_(p, i) + rad_(p, j)));
      dm = fmin(dm, r);
    }
  }
  ASSERT_MSG(n < 2 || worst >= minratio, "min distance / sigma_ij = %.15g < %g", worst, minratio);
  if (dmin) *dmin = dm;
  return 0;
}

/* Run init, check, return 0 on success. */
static int run(const sp_params *p, double minratio, double *pos, double *dmin) {
  sp_error err;
  memset(&err, 0, sizeof err);
  /* NaN everywhere first: check() then proves all N entries were written */
  for (int64_t k = 0; k < 3 * np_(p); k++)
    pos[k] = NAN;
  int rc = sp__init_positions(p, pos, NULL, NULL, &err);
  ASSERT_MSG(rc == SP_OK, "init failed: %d %s", rc, err.msg);
  return check(p, pos, minratio, dmin);
}

SP_TEST(random) {
  sp_params p = mk(SP_INIT_RANDOM, 64, 64, 64, 4, 200); /* phi 0.2 */
  double *pos = malloc(sizeof(double) * 600);
  ASSERT(run(&p, 1.05, pos, NULL) == 0);
  /* non-cubic, smaller box, more particles */
  sp_params q = mk(SP_INIT_RANDOM, 48, 32, 16, 2.5, 60);
  ASSERT(run(&q, 1.05, pos, NULL) == 0);
  free(pos);
  return 0;
}

SP_TEST(random_polydisperse) {
  sp_params p = mk(SP_INIT_RANDOM, 64, 48, 64, 3, 100);
  p.particles.nspecies = 3;
  p.particles.species[1].count = 20;
  p.particles.species[1].radius = 6;
  p.particles.species[2].count = 50;
  p.particles.species[2].radius = 1.5;
  double *pos = malloc(sizeof(double) * 3 * 170);
  ASSERT(run(&p, 1.05, pos, NULL) == 0);
  free(pos);
  return 0;
}

SP_TEST(random_walk) {
  sp_params p = mk(SP_INIT_RANDOM_WALK, 48, 48, 48, 4, 108); /* fcc 3x3x3, phi 0.27 */
  double *pos = malloc(sizeof(double) * 3 * 108), *lat = malloc(sizeof(double) * 3 * 108);
  ASSERT(run(&p, 1.0, pos, NULL) == 0);
  sp_params f = p;
  f.particles.init.type = SP_INIT_FCC;
  ASSERT(run(&f, 1.0, lat, NULL) == 0);
  /* moved off the lattice, but only by a random walk of ~ 0.025 a sqrt(100) */
  double dmax = 0, dsum = 0;
  for (int i = 0; i < 108; i++) {
    double r2 = 0;
    for (int d = 0; d < 3; d++) {
      double x = pos[3 * i + d] - lat[3 * i + d];
      x -= 48 * nearbyint(x / 48);
      r2 += x * x;
    }
    dmax = fmax(dmax, sqrt(r2));
    dsum += sqrt(r2);
  }
  fprintf(stderr, "random_walk: mean displacement from fcc %.3g, max %.3g (a = 4)\n", dsum / 108,
          dmax);
  ASSERT(dsum > 0 && dmax < 4 * 0.075 * 100);
  /* dense: a lattice at the contact limit still comes out overlap-free */
  sp_params d = mk(SP_INIT_RANDOM_WALK, 32, 32, 32, 2.8, 256); /* b = 8, nn 5.66 = 1.01 sigma */
  double *pd = malloc(sizeof(double) * 3 * 256);
  ASSERT(run(&d, 1.0, pd, NULL) == 0);
  /* iterations 0 = the fcc lattice itself */
  p.particles.init.iterations = 0;
  ASSERT(run(&p, 1.0, pos, NULL) == 0);
  ASSERT(memcmp(pos, lat, sizeof(double) * 3 * 108) == 0);
  free(pos);
  free(lat);
  free(pd);
  return 0;
}

SP_TEST(fcc) {
  /* 4 x 4 x 4 cells of 16 in 64^3: 256 sites, nearest neighbour 16/sqrt(2) */
  sp_params p = mk(SP_INIT_FCC, 64, 64, 64, 4, 256);
  double *pos = malloc(sizeof(double) * 3 * 256), dmin;
  ASSERT(run(&p, 1.0, pos, &dmin) == 0);
  ASSERT_NEAR(dmin, 16 / sqrt(2.0), 1e-9);
  /* the origin at a quarter lattice constant */
  ASSERT_NEAR(pos[0], 4, 1e-12);
  ASSERT_NEAR(pos[1], 4, 1e-12);
  ASSERT_NEAR(pos[2], 4, 1e-12);
  /* box aspect: 128 x 64 x 32 with 256 = 4 * 8 * 4 * 2 -> cubic cells of 16 */
  sp_params q = mk(SP_INIT_FCC, 128, 64, 32, 4, 256);
  ASSERT(run(&q, 1.0, pos, &dmin) == 0);
  ASSERT_NEAR(dmin, 16 / sqrt(2.0), 1e-9);
  /* at the contact limit: sigma = 8 = nn distance 16/sqrt(2)... a = 5.65 */
  sp_params r = mk(SP_INIT_FCC, 64, 64, 64, 8 / sqrt(2.0), 256);
  ASSERT(run(&r, 1.0 - 1e-12, pos, &dmin) == 0);
  free(pos);
  return 0;
}

SP_TEST(fcc_vacancies) {
  /* 250 particles on 256 sites: spread vacancies, still no overlap */
  sp_params p = mk(SP_INIT_FCC, 64, 64, 64, 4, 250);
  double *pos = malloc(sizeof(double) * 3 * 500), dmin;
  ASSERT(run(&p, 1.0, pos, &dmin) == 0);
  ASSERT_NEAR(dmin, 16 / sqrt(2.0), 1e-9);
  /* vacancies spread: every z quarter of the box holds 62 or 63 */
  int cnt[4] = {0};
  for (int i = 0; i < 250; i++)
    cnt[(int)(pos[3 * i + 2] / 16)]++;
  for (int k = 0; k < 4; k++)
    ASSERT_MSG(cnt[k] >= 61 && cnt[k] <= 64, "z slab %d: %d", k, cnt[k]);
  /* non-cubic box, odd count, two species (mixed by a seeded permutation) */
  sp_params q = mk(SP_INIT_FCC, 64, 32, 96, 3, 300);
  q.particles.nspecies = 2;
  q.particles.species[1].count = 200;
  q.particles.species[1].radius = 2;
  ASSERT(run(&q, 1.0, pos, &dmin) == 0);
  /* species 1 not all in one region: its mean z near the box centre */
  double mz = 0;
  for (int i = 300; i < 500; i++)
    mz += pos[3 * i + 2] / 200;
  ASSERT_MSG(fabs(mz - 48) < 10, "species 1 mean z %g (segregated?)", mz);
  free(pos);
  return 0;
}

SP_TEST(bcc) {
  /* 4^3 cells of 8 in 32^3: 128 sites, nn = 8 sqrt(3)/2 */
  sp_params p = mk(SP_INIT_BCC, 32, 32, 32, 3, 128);
  double *pos = malloc(sizeof(double) * 3 * 128), dmin;
  ASSERT(run(&p, 1.0, pos, &dmin) == 0);
  ASSERT_NEAR(dmin, 4 * sqrt(3.0), 1e-9);
  /* every particle has exactly 8 neighbours at the nn distance */
  for (int i = 0; i < 128; i++) {
    int k = 0;
    for (int j = 0; j < 128; j++) {
      if (j == i) continue;
      double r2 = 0;
      for (int d = 0; d < 3; d++) {
        double x = pos[3 * i + d] - pos[3 * j + d];
        x -= 32 * nearbyint(x / 32);
        r2 += x * x;
      }
      k += fabs(sqrt(r2) - dmin) < 1e-9;
    }
    ASSERT_EQ_INT(k, 8);
  }
  free(pos);
  return 0;
}

/* KAPSEL shifts the body-centre layer by a_x/2 in y too: with cells of
 * 12 x 8 x 8 the centre would sit 6 (not 4) above its layer, 2 from the
 * next one.  Here the min distance is 8 (the lattice translation along y
 * and z), sigma = 7 fits. */
SP_TEST(bcc_noncubic) {
  sp_params p = mk(SP_INIT_BCC, 48, 32, 32, 3.5, 128);
  double *pos = malloc(sizeof(double) * 3 * 128), dmin;
  ASSERT(run(&p, 1.0, pos, &dmin) == 0);
  ASSERT_NEAR(dmin, 8, 1e-9);
  free(pos);
  return 0;
}

SP_TEST(user) {
  sp_params p = mk(SP_INIT_USER, 32, 32, 32, 3, 3);
  sp_user_particle u[3] = {{{1, 2, 3}, {0.1, 0.2, 0.3}, {1, 2, 3}},
                           {{-5, 40, 16}, {0, 0, 0}, {0, 0, -1}},
                           {{16, 16, 16}, {0, 0, 1}, {0, 0, 0}}};
  p.particles.init.user = u;
  p.particles.init.nuser = 3;
  double pos[9], vel[9], om[9];
  sp_error err;
  ASSERT_EQ_INT(sp__init_positions(&p, pos, vel, om, &err), SP_OK);
  double want[9] = {1, 2, 3, 27, 8, 16, 16, 16, 16};
  for (int k = 0; k < 9; k++) {
    ASSERT_NEAR(pos[k], want[k], 1e-12);
    ASSERT(vel[k] == u[k / 3].v[k % 3]);
    ASSERT(om[k] == u[k / 3].omega[k % 3]);
  }
  /* overlap (distance 5 < 6 across the boundary): EINVAL, outputs unchanged */
  u[1].r[0] = 29;
  u[1].r[1] = 2;
  u[1].r[2] = 3;
  double keep[9];
  memcpy(keep, pos, sizeof keep);
  ASSERT_EQ_INT(sp__init_positions(&p, pos, vel, om, &err), SP_EINVAL);
  ASSERT(strstr(err.msg, "particles.init") && strstr(err.msg, "overlap"));
  ASSERT(memcmp(keep, pos, sizeof keep) == 0);
  /* count mismatch */
  u[1].r[0] = 20;
  p.particles.init.nuser = 2;
  ASSERT_EQ_INT(sp__init_positions(&p, pos, vel, om, &err), SP_EINVAL);
  ASSERT(strstr(err.msg, "particles.init"));
  /* shear: a sphere through a wall */
  p.particles.init.nuser = 3;
  p.mode = SP_MODE_SHEAR;
  ASSERT_EQ_INT(sp__init_positions(&p, pos, vel, om, &err), SP_EINVAL); /* y = 2 < a */
  u[0].r[1] = 3;
  u[1].r[1] = 29; /* = L_y - a: touching the upper wall is allowed */
  ASSERT_EQ_INT(sp__init_positions(&p, pos, vel, om, &err), SP_OK);
  return 0;
}

SP_TEST(reproducible) {
  int types[4] = {SP_INIT_RANDOM, SP_INIT_RANDOM_WALK, SP_INIT_FCC, SP_INIT_BCC};
  for (int t = 0; t < 4; t++) {
    sp_params p = mk(types[t], 48, 40, 32, 3, 80);
    p.particles.nspecies = 2;
    p.particles.species[1].count = 40;
    p.particles.species[1].radius = 2;
    double a[360], b[360], c[360];
    p.seed = 12345;
    ASSERT(run(&p, 1.0, a, NULL) == 0);
    ASSERT(run(&p, 1.0, b, NULL) == 0);
    ASSERT(memcmp(a, b, sizeof a) == 0);
    p.seed = 12346;
    ASSERT(run(&p, 1.0, c, NULL) == 0);
    ASSERT_MSG(memcmp(a, c, sizeof a) != 0, "type %d: seed does not matter", types[t]);
  }
  return 0;
}

static double seconds(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int expect_einval(const sp_params *p, double maxsec) {
  int64_t n = np_(p);
  double *pos = malloc(sizeof(double) * 3 * (size_t)(n ? n : 1));
  for (int64_t k = 0; k < 3 * n; k++)
    pos[k] = -7;
  sp_error err;
  memset(&err, 0, sizeof err);
  double t0 = seconds();
  int rc = sp__init_positions(p, pos, NULL, NULL, &err);
  double dt = seconds() - t0;
  fprintf(stderr, "  -> %s in %.3f s: %s\n", sp_err_name(rc), dt, err.msg);
  ASSERT_EQ_INT(rc, SP_EINVAL);
  ASSERT_STR_EQ(err.field, "particles.init");
  ASSERT(strstr(err.msg, "particles.init") != NULL);
  ASSERT(dt < maxsec);
  for (int64_t k = 0; k < 3 * n; k++)
    ASSERT(pos[k] == -7); /* untouched */
  free(pos);
  return 0;
}

SP_TEST(infeasible_random) {
  /* phi = 0.6 (beyond RSA, below close packing): bounded attempts */
  sp_params p = mk(SP_INIT_RANDOM, 32, 32, 32, 4, 73);
  if (expect_einval(&p, 10)) return 1;
  /* beyond close packing even with the exclusion: immediate */
  sp_params q = mk(SP_INIT_RANDOM, 32, 32, 32, 4, 100);
  if (expect_einval(&q, 0.1)) return 1;
  /* two big spheres that cannot be 1.05 sigma apart in a 16^3 box */
  sp_params r = mk(SP_INIT_RANDOM, 16, 16, 16, 7.5, 2);
  if (expect_einval(&r, 10)) return 1;
  return 0;
}

SP_TEST(infeasible_fcc) {
  /* 256 sites in 32^3: nn 5.66 < sigma 8 */
  sp_params p = mk(SP_INIT_FCC, 32, 32, 32, 4, 256);
  if (expect_einval(&p, 1)) return 1;
  p.particles.init.type = SP_INIT_RANDOM_WALK;
  if (expect_einval(&p, 1)) return 1;
  return 0;
}

SP_TEST(infeasible_bcc) {
  /* 128 sites in 32^3: nn 6.93 < sigma 7.2 */
  sp_params p = mk(SP_INIT_BCC, 32, 32, 32, 3.6, 128);
  if (expect_einval(&p, 1)) return 1;
  return 0;
}

SP_TEST(too_large) {
  for (int t = SP_INIT_RANDOM; t <= SP_INIT_USER; t++) {
    sp_params p = mk(t, 16, 32, 32, 8.5, 1);
    sp_user_particle u = {{8, 8, 8}, {0}, {0}};
    p.particles.init.user = &u;
    p.particles.init.nuser = 1;
    if (expect_einval(&p, 1)) return 1;
  }
  /* one particle of radius L/2 is allowed (a periodic array) */
  sp_params q = mk(SP_INIT_FCC, 16, 16, 16, 8, 1);
  double pos[3];
  ASSERT(run(&q, 1.0, pos, NULL) == 0);
  return 0;
}

SP_TEST(shear_range) {
  int types[4] = {SP_INIT_RANDOM, SP_INIT_RANDOM_WALK, SP_INIT_FCC, SP_INIT_BCC};
  int pw[3] = {SP_LJ_12_6, SP_LJ_24_12, SP_LJ_36_18};
  for (int t = 0; t < 4; t++)
    for (int k = 0; k < 3; k++) {
      sp_params p = mk(types[t], 64, 40, 64, 4, 120); /* phi 0.2 */
      p.mode = SP_MODE_SHEAR;
      p.particles.lj.powers = pw[k];
      double *pos = malloc(sizeof(double) * 3 * 120);
      ASSERT(run(&p, types[t] == SP_INIT_RANDOM ? 1.05 : 1.0, pos, NULL) == 0);
      /* the lattices reach the channel bounds */
      if (types[t] == SP_INIT_FCC) {
        double ymin = 1e9, w = sp__wall_range(&(sp_lj){1, pw[k], 0}, 4.0);
        for (int i = 0; i < 120; i++)
          ymin = fmin(ymin, pos[3 * i + 1]);
        ASSERT_NEAR(ymin, w, 1e-9);
      }
      free(pos);
    }
  /* channel too narrow for the lattice: EINVAL */
  sp_params p = mk(SP_INIT_FCC, 32, 12, 32, 4, 300);
  p.mode = SP_MODE_SHEAR;
  if (expect_einval(&p, 1)) return 1;
  /* narrower than 2 wall ranges: EINVAL */
  sp_params q = mk(SP_INIT_RANDOM, 32, 9, 32, 4, 1);
  q.mode = SP_MODE_SHEAR;
  if (expect_einval(&q, 1)) return 1;
  return 0;
}

SP_TEST(velocities) {
  sp_params p = mk(SP_INIT_FCC, 32, 32, 32, 3, 10);
  p.particles.nspecies = 2;
  p.particles.species[0].velocity[0] = 0.5;
  p.particles.species[0].omega[2] = -0.25;
  p.particles.species[1].count = 5;
  p.particles.species[1].motion = SP_MOTION_FIXED;
  p.particles.species[1].velocity[1] = 1.5;
  double pos[45], vel[45], om[45];
  ASSERT_EQ_INT(sp__init_positions(&p, pos, vel, om, NULL), SP_OK);
  for (int i = 0; i < 15; i++) {
    ASSERT(vel[3 * i] == (i < 10 ? 0.5 : 0) && vel[3 * i + 1] == (i < 10 ? 0 : 1.5) &&
           vel[3 * i + 2] == 0);
    ASSERT(om[3 * i] == 0 && om[3 * i + 1] == 0 && om[3 * i + 2] == (i < 10 ? -0.25 : 0));
  }
  ASSERT_EQ_INT(sp__init_positions(&p, pos, NULL, NULL, NULL), SP_OK);
  return 0;
}

SP_TEST(no_particles) {
  sp_params p = mk(SP_INIT_RANDOM, 16, 16, 16, 3, 0);
  ASSERT_EQ_INT(sp__init_positions(&p, NULL, NULL, NULL, NULL), SP_OK);
  p.particles.nspecies = 0;
  ASSERT_EQ_INT(sp__init_positions(&p, NULL, NULL, NULL, NULL), SP_OK);
  return 0;
}

/* Every allocation failure is reported as SP_ENOMEM, leaves pos untouched
 * and leaks nothing (run under ASan to see leaks). */
SP_TEST(oom_sweep) {
  int types[5] = {SP_INIT_RANDOM, SP_INIT_RANDOM_WALK, SP_INIT_FCC, SP_INIT_BCC, SP_INIT_USER};
  sp_user_particle u[2] = {{{2, 2, 2}, {0}, {0}}, {{9, 9, 9}, {0}, {0}}};
  for (int t = 0; t < 5; t++) {
    sp_params p = mk(types[t], 16, 16, 16, 2, 2);
    p.particles.init.user = u;
    p.particles.init.nuser = 2;
    p.particles.init.iterations = 3;
    int ok = 0;
    for (long k = 1; k < 100 && !ok; k++) {
      double pos[6] = {-1, -1, -1, -1, -1, -1};
      sp__alloc_fail_after(k);
      int rc = sp__init_positions(&p, pos, NULL, NULL, NULL);
      sp__alloc_fail_after(0);
      if (rc == SP_OK) {
        ok = 1;
      } else {
        ASSERT_EQ_INT(rc, SP_ENOMEM);
        for (int q = 0; q < 6; q++)
          ASSERT(pos[q] == -1);
      }
    }
    ASSERT(ok);
  }
  return 0;
}

SP_TEST_MAIN(T(random), T(random_polydisperse), T(random_walk), T(fcc), T(fcc_vacancies), T(bcc),
             T(bcc_noncubic), T(user), T(reproducible), T(infeasible_random), T(infeasible_fcc),
             T(infeasible_bcc), T(too_large), T(shear_range), T(velocities), T(no_particles),
             T(oom_sweep))

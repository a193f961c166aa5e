/* Helpers for the physics tests: reference tables from tests/data
 * and hand-built parameter sets (independent of the JSON parser). */
#ifndef SPFLOW_PHYS_UTIL_H
#define SPFLOW_PHYS_UTIL_H

#include <math.h>
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "spflow/sp.h"
#include "spflow/sp_spec.h"

/* Read columns x_col and y_col of a reference CSV (tests/data/README.md) (comment lines start
 * with '#', one header line).  Returns the row count (<= max). */
static inline int ref_read(const char *name, int x_col, int y_col, double *x, double *y, int max) {
  char path[1024];
  snprintf(path, sizeof path, "%s/%s", SP_DATA_DIR, name);
  FILE *f = fopen(path, "r");
  if (!f) {
    fprintf(stderr, "cannot open reference %s\n", path);
    return 0;
  }
  char line[4096];
  int n = 0, header = 1;
  while (fgets(line, sizeof line, f) && n < max) {
    if (line[0] == '#') continue;
    if (header) {
      header = 0;
      continue;
    }
    double v[32];
    int nc = 0;
    char *q = line;
    while (nc < 32) {
      char *e;
      v[nc] = strtod(q, &e);
      if (e == q) v[nc] = NAN; /* non-numeric column */
      nc++;
      q = strchr(q, ',');
      if (!q) break;
      q++;
    }
    if (x_col < nc && y_col < nc && isfinite(v[x_col]) && isfinite(v[y_col])) {
      x[n] = v[x_col];
      y[n] = v[y_col];
      n++;
    }
  }
  fclose(f);
  return n;
}

/* 4-point Lagrange interpolation of y(x) on a sorted table. */
static inline double ref_interp(const double *x, const double *y, int n, double xv) {
  int i = 1;
  while (i < n - 2 && x[i + 1] < xv)
    i++;
  int i0 = i - 1;
  if (i0 < 0) i0 = 0;
  if (i0 > n - 4) i0 = n - 4;
  double s = 0;
  for (int a = i0; a < i0 + 4; a++) {
    double w = 1;
    for (int b = i0; b < i0 + 4; b++)
      if (b != a) w *= (xv - x[b]) / (x[a] - x[b]);
    s += w * y[a];
  }
  return s;
}

/* Tests run one per core under ctest -j: one thread each unless
 * SP_TEST_THREADS says otherwise. */
static inline int test_threads(void) {
  const char *e = getenv("SP_TEST_THREADS");
  return e ? atoi(e) : 1;
}

/* One sphere of radius a, interface xi, in a periodic cube of n^3 points. */
static inline sp_params one_sphere(int n, double a, double xi) {
  sp_params p = sp_params_default();
  p.mode = SP_MODE_NAVIER_STOKES;
  p.mesh.n[0] = p.mesh.n[1] = p.mesh.n[2] = n;
  p.mesh.dx = 1;
  p.fluid.advection = 0;
  p.fluid.fix_cell[0] = p.fluid.fix_cell[1] = p.fluid.fix_cell[2] = 1;
  p.particles.nspecies = 1;
  p.particles.radius = a;
  p.particles.xi = xi;
  p.particles.species[0].count = 1;
  p.particles.species[0].mass_ratio = 1;
  p.particles.init.type = SP_INIT_USER;
  p.particles.init.nuser = 1;
  p.particles.init.user = calloc(1, sizeof(sp_user_particle));
  for (int d = 0; d < 3; d++)
    p.particles.init.user[0].r[d] = 0.5 * n;
  p.steps = 1000000;
  return p;
}

/* ---- steady states of one sphere ------------------------------------------ */
typedef struct {
  double U;      /* extrapolated steady value */
  double U_last; /* last sample */
} steady;

/* Run to t1 = max(2.5/lambda, 40), then t2 = t1 + 1/lambda; sample the
 * quantity q(sim) (a particle velocity component). */
static inline int run_steady(sp_sim *s, double L, int comp, int angular, steady *out) {
  const double lambda = pow(2 * M_PI / L, 2); /* nu = 1 */
  double t1 = fmax(2.5 / lambda, 40.0), t2 = t1 + 1.0 / lambda;
  double v[3], w[3], q1 = 0, q2 = 0, ta = 0, tb = 0;
  while (sp_sim_time(s) < t1)
    if (sp_sim_step(s, 1)) return 1;
  sp_sim_get_particles(s, NULL, v, w, NULL, NULL);
  q1 = angular ? w[comp] : v[comp];
  ta = sp_sim_time(s);
  while (sp_sim_time(s) < t2)
    if (sp_sim_step(s, 1)) return 1;
  sp_sim_get_particles(s, NULL, v, w, NULL, NULL);
  q2 = angular ? w[comp] : v[comp];
  tb = sp_sim_time(s);
  const double e = exp(-lambda * (tb - ta));
  out->U = (q2 - q1 * e) / (1 - e);
  out->U_last = q2;
  return 0;
}

/* Whole file as a NUL-terminated string (caller frees), NULL if absent. */
static inline char *slurp_file(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *b = malloc((size_t)n + 1);
  if (fread(b, 1, (size_t)n, f) != (size_t)n) n = 0;
  b[n] = 0;
  fclose(f);
  return b;
}

/* The resume experiment through the run driver: in base/split, n1 steps and
 * then a resumed run to n2; in base/whole, one run of n2 steps.  mk(steps)
 * builds the spec.  Returns SP_OK or the failing run's error (err filled). */
static inline int split_and_whole_runs(sp_params (*mk)(int64_t), int64_t n1, int64_t n2,
                                       const char *base, sp_error *err) {
  char d1[600], d2[600], ck[700];
  snprintf(d1, sizeof d1, "%s/split", base);
  snprintf(d2, sizeof d2, "%s/whole", base);
  snprintf(ck, sizeof ck, "%s/checkpoint.h5", d1);
  sp_run_opts o = {0};
  o.sim.threads = test_threads();
  o.out_dir = d1;
  sp_params p = mk(n1);
  int rc = sp_run(&p, &o, err);
  sp_params_free(&p);
  p = mk(n2);
  if (rc == SP_OK) {
    o.resume = ck;
    rc = sp_run(&p, &o, err);
  }
  if (rc == SP_OK) {
    o.resume = NULL;
    o.out_dir = d2;
    rc = sp_run(&p, &o, err);
  }
  sp_params_free(&p);
  return rc;
}

#endif

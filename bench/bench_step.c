/* Benchmark of one SP time step against the FFT it is built on.
 *
 *   bench_step CASE [steps] [threads[,threads2]] [planning[,planning2]]
 *   CASE: ns1 (64^3, one particle, a = 4, xi = 2), ns100 and ns300
 *   (64^3, 100 or 300 particles, random), ns288 (64^3, 288 particles,
 *   fcc), stokes1 (ns1 in the Stokes approximation), shear288 (the seed
 *   paper's shear tutorial: 64^3, S = 0.01, a = 4, xi = 1, 288 particles
 *   fcc), shear288_le (the same in the Lees-Edwards box), elec1 (electrolyte 64^3, one particle a =
 * 5, xi = 2, Z = -100, salt with Debye length 10, E_x = 0.1), ns500 (128^3, 500 particles a = 4, xi
 * = 2, random: KAPSEL's Ex. 03 size), ns1_256 (256^3, one particle a = 4, xi = 2), ex02 (KAPSEL's
 * Ex. 02 size: 256x256x512, 3204 particles a = 5, xi = 2, mass ratio 5, random, WCA). threads: one
 * count, or two ("1,2"): then one simulation per count lives in the process and their rounds
 * alternate, so that the ratio of the two is measured under the same load. planning: estimate
 * (default), measure or patient (the engine's plans), or two ("estimate,measure"): one simulation
 * per planning and thread count, all alternating, and the gain of the second planning.
 *
 * Per thread count it prints ms per step, FFTs per step, the time of one
 * r2c of the same grid measured in the same process with the engine's own
 * plan and with plans made by FFTW_MEASURE and FFTW_ESTIMATE (same
 * threads), the ratios step / r2c(MEASURE) (the FFT floor is the FFT
 * count), the planning time, and the memory per grid point in doubles
 * (peak RSS growth over the simulation's creation and first steps, before
 * the benchmark's own buffers).  Times are the fastest of 5 alternating
 * rounds.  Ratios within one run, not absolute times, are the figures to
 * compare between machines.
 */
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_util.h"
#include "sim.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double cpu(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void one_user_particle(sp_params *p, double x) {
  p->particles.species[0].count = 1;
  p->particles.init.type = SP_INIT_USER;
  p->particles.init.nuser = 1;
  p->particles.init.user = calloc(1, sizeof(sp_user_particle));
  for (int d = 0; d < 3; d++)
    p->particles.init.user[0].r[d] = x;
}

/* The parameters of a case; returns 0 for an unknown name. */
static int case_params(const char *cs, int steps, sp_params *p) {
  *p = sp_params_default();
  p->mode = SP_MODE_NAVIER_STOKES;
  p->mesh.n[0] = p->mesh.n[1] = p->mesh.n[2] = 64;
  p->fluid.fix_cell[0] = p->fluid.fix_cell[1] = p->fluid.fix_cell[2] = 1;
  p->particles.nspecies = 1;
  p->particles.radius = 4;
  p->particles.xi = 2;
  p->particles.species[0].mass_ratio = 1.5;
  p->gravity.g = 0.001;
  p->steps = steps;
  if (!strcmp(cs, "shear288") || !strcmp(cs, "shear288_le")) {
    p->mode = SP_MODE_SHEAR;
    if (cs[8] == '_') p->shear.method = SP_SHEAR_LEES_EDWARDS;
    p->shear.rate = 0.01;
    p->fluid.fix_cell[0] = p->fluid.fix_cell[2] = 0;
    p->gravity.g = 0;
    p->particles.xi = 1;
    p->particles.species[0].mass_ratio = 1;
    p->particles.species[0].count = 288;
    p->particles.init.type = SP_INIT_FCC;
  } else if (!strcmp(cs, "elec1")) {
    p->mode = SP_MODE_ELECTROLYTE;
    p->gravity.g = 0;
    p->particles.radius = 5;
    one_user_particle(p, 32);
    p->particles.species[0].mass_ratio = 1.1;
    p->particles.species[0].charge = -100;
    p->electrolyte.has_salt = 1;
    p->electrolyte.salt_debye_length = 10;
    p->electrolyte.field_type = SP_FIELD_DC;
    p->electrolyte.field_E[0] = 0.1;
  } else if (!strcmp(cs, "ns288")) {
    p->particles.species[0].count = 288;
    p->particles.init.type = SP_INIT_FCC;
  } else if (!strcmp(cs, "ns100") || !strcmp(cs, "ns300")) {
    p->particles.species[0].count = cs[2] == '1' ? 100 : 300;
    p->particles.init.type = SP_INIT_RANDOM;
  } else if (!strcmp(cs, "ns500")) {
    p->mesh.n[0] = p->mesh.n[1] = p->mesh.n[2] = 128;
    p->particles.species[0].count = 500;
    p->particles.init.type = SP_INIT_RANDOM;
  } else if (!strcmp(cs, "ns1_256")) {
    p->mesh.n[0] = p->mesh.n[1] = p->mesh.n[2] = 256;
    one_user_particle(p, 128.3);
  } else if (!strcmp(cs, "ex02")) {
    p->mesh.n[0] = p->mesh.n[1] = 256;
    p->mesh.n[2] = 512;
    p->particles.radius = 5;
    p->particles.species[0].count = 3204;
    p->particles.species[0].mass_ratio = 5;
    p->particles.init.type = SP_INIT_RANDOM;
    p->particles.lj.epsilon = 0.1;
    p->gravity.direction = SP_DIR_MZ;
  } else if (!strcmp(cs, "ns1") || !strcmp(cs, "stokes1")) {
    one_user_particle(p, 32.3);
    if (!strcmp(cs, "stokes1")) p->fluid.advection = 0;
  } else {
    return 0;
  }
  return 1;
}

typedef struct run {
  int threads;
  const char *planning;
  sp_sim *s;
  /* r2c of the grid planned by FFTW_MEASURE / ESTIMATE, once per thread
   * count (own: this run made them) */
  fftw_plan meas, est;
  int own;
  double t_step, c_step, t_fft, t_meas, t_est, t_plan, mem;
  int64_t nff, nst;
} run;

static double time_fft_dft(fftw_plan pl, double *a, sp_cplx *c, int n) {
  const double t0 = now();
  for (int i = 0; i < n; i++)
    fftw_execute_dft_r2c(pl, a, (fftw_complex *)c);
  return (now() - t0) / n;
}

int main(int argc, char **argv) {
  char cs[64];
  snprintf(cs, sizeof cs, "%s", argc > 1 ? argv[1] : "ns1");
  char *kap = strstr(cs, "_kapsel");
  if (kap) *kap = 0;
  const int steps = argc > 2 ? atoi(argv[2]) : 50;
  const char *tl = argc > 3 ? argv[3] : "0";
  const char *pl = argc > 4 ? argv[4] : "estimate";
  /* "noref": no reference plans (for profiling the step alone) */
  const int ref = !(argc > 5 && !strcmp(argv[5], "noref"));
  static const char *const plan_names[3] = {"estimate", "measure", "patient"};
  int tn[2], pn[2], ntn = 0, npn = 0;
  for (const char *q = tl; q && ntn < 2; q = strchr(q, ',')) {
    if (*q == ',') q++;
    tn[ntn++] = atoi(q);
  }
  for (const char *q = pl; q && npn < 2; q = strchr(q, ',')) {
    if (*q == ',') q++;
    int k = 2;
    while (k > 0 && strncmp(q, plan_names[k], strlen(plan_names[k])))
      k--;
    pn[npn++] = k;
  }
  run rr[4] = {{0}};
  int nrun = 0;
  for (int j = 0; j < npn; j++)
    for (int i = 0; i < ntn; i++) {
      rr[nrun].threads = tn[i];
      rr[nrun++].planning = plan_names[pn[j]];
    }
  sp_params p;
  if (!case_params(cs, steps, &p)) {
    fprintf(stderr, "bench_step: unknown case %s\n", cs);
    return 2;
  }
  if (kap) p.particles.coupling = SP_COUPLING_KAPSEL; /* "<case>_kapsel" */
  sp_sim_opts o = {0};
  const double npts = (double)p.mesh.n[0] * p.mesh.n[1] * p.mesh.n[2];
  for (int k = 0; k < nrun; k++) {
    const long rss0 = bench_rss_kb("VmRSS:"), hwm0 = bench_rss_kb("VmHWM:");
    sp_error err;
    o.threads = rr[k].threads;
    o.fft_planning = !strcmp(rr[k].planning, "patient")   ? SP_FFT_PATIENT
                     : !strcmp(rr[k].planning, "measure") ? SP_FFT_MEASURE
                                                          : SP_FFT_ESTIMATE;
    rr[k].s = sp_sim_create(&p, &o, &err);
    if (!rr[k].s) {
      fprintf(stderr, "create: %s\n", err.msg);
      return 1;
    }
    rr[k].t_plan = sp_sim_fft_planning_seconds(rr[k].s);
    if (sp_sim_step(rr[k].s, 2)) { /* warm up; a step never allocates */
      fprintf(stderr, "step: %s\n", sp_sim_errmsg(rr[k].s));
      return 1;
    }
    const long hwm = bench_rss_kb("VmHWM:");
    /* growth of the peak over the resident size before creation (a second
     * simulation starts from the first one's peak) */
    rr[k].mem = (hwm - (hwm0 > rss0 && k > 0 ? hwm0 : rss0)) * 1024.0 / 8 / npts;
    rr[k].threads = rr[k].s->threads;
  }
  /* The benchmark's own r2c plans of the same grid, same threads. */
  const sp_grid *g = &rr[0].s->fl.g;
  double *a = sp__field_alloc(g);
  sp_cplx *c = sp__cfield_alloc(g);
  for (size_t i = 0; i < g->nreal; i++)
    a[i] = (double)(i % 17) * 0.1;
  int n[3] = {g->n[0], g->n[1], g->n[2]};
  int rembed[3] = {g->n[0], g->n[1], g->nzp}, cembed[3] = {g->n[0], g->n[1], g->nzc};
  fftw_init_threads();
  for (int k = 0; k < nrun; k++) {
    rr[k].t_step = rr[k].c_step = rr[k].t_fft = rr[k].t_meas = rr[k].t_est = 1e300;
    if (k >= ntn) { /* the same thread count as run k - ntn: its plans */
      rr[k].meas = rr[k - ntn].meas;
      rr[k].est = rr[k - ntn].est;
      continue;
    }
    rr[k].own = 1;
    fftw_plan_with_nthreads(rr[k].threads);
    /* FFTW_MEASURE overwrites the arrays: plan on a copy's buffers first */
    double *b = sp__field_alloc(g);
    sp_cplx *cb = sp__cfield_alloc(g);
    if (ref) {
      /* ESTIMATE takes any plan the wisdom holds: plan it first, from none */
      fftw_forget_wisdom();
      rr[k].est = fftw_plan_many_dft_r2c(3, n, 1, b, rembed, 1, 0, (fftw_complex *)cb, cembed, 1, 0,
                                         FFTW_ESTIMATE);
      rr[k].meas = fftw_plan_many_dft_r2c(3, n, 1, b, rembed, 1, 0, (fftw_complex *)cb, cembed, 1,
                                          0, FFTW_MEASURE);
    }
    sp__field_free(b);
    sp__field_free(cb);
  }
  /* Rounds of FFTs and of steps alternate, and the fastest round of each is
   * kept: the least disturbed by whatever else the machine runs. */
  const int rounds = steps < 5 ? (steps > 0 ? steps : 1) : 5;
  const int nfft = npts > 4e6 ? 4 : 40;
  const int per = steps / rounds > 0 ? steps / rounds : 1;
  /* profiling the steps alone: perf record -D -1 --control fifo:CTL,ACK */
  const char *ctl = getenv("SP_BENCH_PERF_CTL");
  if (!ref && ctl) {
    FILE *cf = fopen(ctl, "w");
    if (cf) {
      fputs("enable\n", cf);
      fclose(cf);
    }
  }
  for (int r = 0; r < rounds; r++)
    for (int k = 0; k < nrun; k++) {
      sp_sim *s = rr[k].s;
      double t0 = now();
      if (ref) {
        for (int i = 0; i < nfft; i++)
          sp__fft_r2c(s->fl.fft, a, c);
        rr[k].t_fft = fmin(rr[k].t_fft, (now() - t0) / nfft);
        rr[k].t_meas = fmin(rr[k].t_meas, time_fft_dft(rr[k].meas, a, c, nfft));
        rr[k].t_est = fmin(rr[k].t_est, time_fft_dft(rr[k].est, a, c, nfft));
      }
      const int64_t f0 = sp__fft_count(s->fl.fft);
      t0 = now();
      const double c0 = cpu();
      if (sp_sim_step(s, per)) {
        fprintf(stderr, "step: %s\n", sp_sim_errmsg(s));
        return 1;
      }
      rr[k].t_step = fmin(rr[k].t_step, (now() - t0) / per);
      rr[k].c_step = fmin(rr[k].c_step, (cpu() - c0) / per);
      rr[k].nff += sp__fft_count(s->fl.fft) - f0;
      rr[k].nst += per;
    }
  sp__field_free(a);
  sp__field_free(c);
  for (int k = 0; k < nrun; k++) {
    const run *x = &rr[k];
    const double ffts = (double)x->nff / (double)x->nst;
    char fbuf[64];
    /* mode shear transforms on its own doubled grid, not counted here */
    snprintf(fbuf, sizeof fbuf, sp_params_walls(&p) ? "%.0f+doubled" : "%.0f", ffts);
    printf("%-12s %dx%dx%d particles=%-4lld threads=%d plan=%s  step %.2f ms (cpu %.2f)  "
           "FFTs/step %s  ",
           argc > 1 ? argv[1] : "ns1", n[0], n[1], n[2], (long long)x->s->np, x->threads,
           x->planning, 1e3 * x->t_step, 1e3 * x->c_step, fbuf);
    if (ref)
      printf("r2c engine %.3f MEASURE %.3f ESTIMATE %.3f ms  step/r2c(MEASURE) %.1f  ",
             1e3 * x->t_fft, 1e3 * x->t_meas, 1e3 * x->t_est, x->t_step / x->t_meas);
    printf("planning %.2f s  memory %.1f doubles/point", x->t_plan, x->mem);
    const run *t1 = &rr[k - k % ntn], *e1 = &rr[k % ntn];
    if (x != t1) printf("  speedup %.2f vs threads=%d", t1->t_step / x->t_step, t1->threads);
    if (x != e1)
      printf("  gain %.2f vs plan=%s (r2c %.2f)", e1->t_step / x->t_step, e1->planning,
             e1->t_fft / x->t_fft);
    printf("\n");
  }
  for (int k = 0; k < nrun; k++) {
    if (ref && rr[k].own) {
      fftw_destroy_plan(rr[k].meas);
      fftw_destroy_plan(rr[k].est);
    }
    sp_sim_destroy(rr[k].s);
  }
  sp_params_free(&p);
  return 0;
}

/* Benchmark of one SP time step against the FFT it is built on.
 *
 *   bench_step CASE [steps] [threads]
 *   CASE: ns1 (64^3, one particle, a = 4, xi = 2), ns288 (64^3, 288
 *   particles, fcc), stokes1 (ns1 in the Stokes approximation),
 *   shear288 (the seed paper's shear tutorial: 64^3, S = 0.01, a = 4,
 *   xi = 1, 288 particles fcc), elec1 (electrolyte 64^3, one particle
 *   a = 5, xi = 2, Z = -100, salt with Debye length 10, E_x = 0.1)
 *
 * Prints ms per step, FFTs per step, the time of one 64^3 r2c FFT measured
 * in the same process (same plan flags, same threads), the ratio step/FFT,
 * and the peak memory per grid point in doubles (peak RSS growth from
 * before the simulation was created, and total).  Times are the fastest of
 * 5 alternating rounds.  Ratios within one run,
 * not absolute times, are the figures to compare between machines.
 */
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>
#include <time.h>

#include "bench_util.h"
#include "sim.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
  const char *cs = argc > 1 ? argv[1] : "ns1";
  const int steps = argc > 2 ? atoi(argv[2]) : 50;
  const int threads = argc > 3 ? atoi(argv[3]) : 0;
  const long rss0 = bench_rss_kb("VmRSS:");
  sp_params p = sp_params_default();
  p.mode = SP_MODE_NAVIER_STOKES;
  p.mesh.n[0] = p.mesh.n[1] = p.mesh.n[2] = 64;
  p.fluid.fix_cell[0] = p.fluid.fix_cell[1] = p.fluid.fix_cell[2] = 1;
  p.particles.nspecies = 1;
  p.particles.radius = 4;
  p.particles.xi = 2;
  p.particles.species[0].mass_ratio = 1.5;
  p.gravity.g = 0.001;
  p.steps = steps;
  if (!strcmp(cs, "shear288")) {
    p.mode = SP_MODE_SHEAR;
    p.shear.rate = 0.01;
    p.fluid.fix_cell[0] = p.fluid.fix_cell[2] = 0;
    p.gravity.g = 0;
    p.particles.xi = 1;
    p.particles.species[0].mass_ratio = 1;
    p.particles.species[0].count = 288;
    p.particles.init.type = SP_INIT_FCC;
  } else if (!strcmp(cs, "elec1")) {
    p.mode = SP_MODE_ELECTROLYTE;
    p.gravity.g = 0;
    p.particles.radius = 5;
    p.particles.species[0].count = 1;
    p.particles.species[0].mass_ratio = 1.1;
    p.particles.species[0].charge = -100;
    p.particles.init.type = SP_INIT_USER;
    p.particles.init.nuser = 1;
    p.particles.init.user = calloc(1, sizeof(sp_user_particle));
    for (int d = 0; d < 3; d++)
      p.particles.init.user[0].r[d] = 32;
    p.electrolyte.has_salt = 1;
    p.electrolyte.salt_debye_length = 10;
    p.electrolyte.field_type = SP_FIELD_DC;
    p.electrolyte.field_E[0] = 0.1;
  } else if (!strcmp(cs, "ns288")) {
    p.particles.species[0].count = 288;
    p.particles.init.type = SP_INIT_FCC;
  } else {
    p.particles.species[0].count = 1;
    p.particles.init.type = SP_INIT_USER;
    p.particles.init.nuser = 1;
    p.particles.init.user = calloc(1, sizeof(sp_user_particle));
    for (int d = 0; d < 3; d++)
      p.particles.init.user[0].r[d] = 32.3;
    if (!strcmp(cs, "stokes1")) p.fluid.advection = 0;
  }
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){.threads = threads}, &err);
  if (!s) {
    fprintf(stderr, "create: %s\n", err.msg);
    return 1;
  }
  /* One r2c of the same grid, same plan, same process.  Rounds of FFTs
   * and of steps alternate, and the fastest round of each is kept: the
   * least disturbed by whatever else the machine runs. */
  double *a = sp__field_alloc(&s->fl.g);
  sp_cplx *c = sp__cfield_alloc(&s->fl.g);
  for (size_t i = 0; i < s->fl.g.nreal; i++)
    a[i] = (double)(i % 17) * 0.1;
  for (int i = 0; i < 5; i++)
    sp__fft_r2c(s->fl.fft, a, c);
  sp_sim_step(s, 2); /* warm up */
  const int rounds = 5, nfft = 40;
  const int per = steps / rounds > 0 ? steps / rounds : 1;
  double t_fft = 1e300, t_step = 1e300;
  int64_t nff = 0, nst = 0;
  for (int r = 0; r < rounds; r++) {
    double t0 = now();
    for (int i = 0; i < nfft; i++)
      sp__fft_r2c(s->fl.fft, a, c);
    t_fft = fmin(t_fft, (now() - t0) / nfft);
    const int64_t f0 = sp__fft_count(s->fl.fft);
    t0 = now();
    if (sp_sim_step(s, per)) {
      fprintf(stderr, "step: %s\n", sp_sim_errmsg(s));
      return 1;
    }
    t_step = fmin(t_step, (now() - t0) / per);
    nff += sp__fft_count(s->fl.fft) - f0;
    nst += per;
  }
  sp__field_free(a);
  sp__field_free(c);
  const double ffts = (double)nff / (double)nst;
  const long hwm = bench_rss_kb("VmHWM:");
  const double npts = (double)s->fl.g.ntot;
  char fbuf[64];
  /* mode shear transforms on its own doubled grid, not counted here */
  if (p.mode == SP_MODE_SHEAR)
    snprintf(fbuf, sizeof fbuf, "%.0f + doubled-grid", ffts);
  else
    snprintf(fbuf, sizeof fbuf, "%.0f", ffts);
  printf("%-8s 64^3 particles=%-4lld threads=%d  step %.3f ms  FFTs/step %s  r2c %.3f ms  "
         "step/r2c %.1f  memory %.1f doubles/point (%.1f incl. the program)\n",
         cs, (long long)s->np, s->threads, 1e3 * t_step, fbuf, 1e3 * t_fft, t_step / t_fft,
         (hwm - rss0) * 1024.0 / 8 / npts, hwm * 1024.0 / 8 / npts);
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 0;
}

/* Benchmark of one SP time step against the FFT it is built on.
 *
 *   bench_step CASE [steps] [threads]
 *   CASE: ns1 (64^3, one particle, a = 4, xi = 2), ns288 (64^3, 288
 *   particles, fcc), stokes1 (ns1 in the Stokes approximation)
 *
 * Prints ms per step, FFTs per step, the time of one 64^3 r2c FFT measured
 * in the same process (same plan flags, same threads), the ratio step/FFT,
 * and the peak memory per grid point in doubles (peak RSS growth from
 * before the simulation was created, and total).  Ratios within one run,
 * not absolute times, are the figures to compare between machines.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sp_sim.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static long rss_kb(const char *key) {
  FILE *f = fopen("/proc/self/status", "r");
  char line[256];
  long v = -1;
  while (f && fgets(line, sizeof line, f))
    if (!strncmp(line, key, strlen(key))) v = atol(line + strlen(key));
  if (f) fclose(f);
  return v;
}

int main(int argc, char **argv) {
  const char *cs = argc > 1 ? argv[1] : "ns1";
  const int steps = argc > 2 ? atoi(argv[2]) : 50;
  const int threads = argc > 3 ? atoi(argv[3]) : 0;
  const long rss0 = rss_kb("VmRSS:");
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
  if (!strcmp(cs, "ns288")) {
    p.particles.species[0].count = 288;
    p.particles.init.type = SP_INIT_FCC;
  } else {
    p.particles.species[0].count = 1;
    p.particles.init.type = SP_INIT_USER;
    p.particles.init.nuser = 1;
    p.particles.init.user = calloc(1, sizeof(sp_user_particle));
    for (int d = 0; d < 3; d++) p.particles.init.user[0].r[d] = 32.3;
    if (!strcmp(cs, "stokes1")) p.fluid.advection = 0;
  }
  sp_error err;
  sp_sim *s = sp_sim_create(&p, &(sp_sim_opts){threads}, &err);
  if (!s) {
    fprintf(stderr, "create: %s\n", err.msg);
    return 1;
  }
  /* one r2c of the same grid, same plan, same process */
  double *a = sp__field_alloc(&s->g);
  sp_cplx *c = sp__cfield_alloc(&s->g);
  for (size_t i = 0; i < s->g.nreal; i++) a[i] = (double)(i % 17) * 0.1;
  for (int i = 0; i < 5; i++) sp__fft_r2c(s->fft, a, c);
  const int nfft = 200;
  double t0 = now();
  for (int i = 0; i < nfft; i++) sp__fft_r2c(s->fft, a, c);
  const double t_fft = (now() - t0) / nfft;
  sp__field_free(a);
  sp__field_free(c);
  sp_sim_step(s, 3); /* warm up */
  const int64_t f0 = sp__fft_count(s->fft);
  t0 = now();
  if (sp_sim_step(s, steps)) {
    fprintf(stderr, "step: %s\n", sp_sim_errmsg(s));
    return 1;
  }
  const double t_step = (now() - t0) / steps;
  const double ffts = (double)(sp__fft_count(s->fft) - f0) / steps;
  const long hwm = rss_kb("VmHWM:");
  const double npts = (double)s->g.ntot;
  printf("%-8s 64^3 particles=%-4lld threads=%d  step %.3f ms  FFTs/step %.0f  r2c %.3f ms  "
         "step/r2c %.1f  memory %.1f doubles/point (%.1f incl. the program)\n",
         cs, (long long)s->np, s->threads, 1e3 * t_step, ffts, 1e3 * t_fft, t_step / t_fft,
         (hwm - rss0) * 1024.0 / 8 / npts, hwm * 1024.0 / 8 / npts);
  sp_sim_destroy(s);
  sp_params_free(&p);
  return 0;
}

/* The cost of the thermal noise (issue 14): one step with thermal.kT > 0
 * against the same simulation with kT = 0, in one process, rounds
 * alternating, the fastest round of each kept (CPU time of the steps).
 *
 *   bench_thermal [CASE] [steps]
 *   CASE: fluid (64^3, no particles), ns1 (64^3, one sphere a = 4,
 *   xi = 2), ns100 (64^3, 100 spheres, random), all full Navier-Stokes,
 *   one thread.
 * Prints ms per step for both and their ratio: the noise draws one Philox
 * block and two Box-Muller pairs per kept Fourier mode, and one block per
 * node inside a profile. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "spflow/sp.h"

static double cpu(void) {
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
  const char *cs = argc > 1 ? argv[1] : "ns100";
  const int steps = argc > 2 ? atoi(argv[2]) : 30;
  sp_params p = sp_params_default();
  p.mode = SP_MODE_NAVIER_STOKES;
  p.mesh.n[0] = p.mesh.n[1] = p.mesh.n[2] = 64;
  if (strcmp(cs, "fluid")) {
    p.particles.nspecies = 1;
    p.particles.radius = 4;
    p.particles.xi = 2;
    p.particles.species[0].count = !strcmp(cs, "ns1") ? 1 : 100;
    p.particles.init.type = SP_INIT_RANDOM;
  }
  p.steps = steps;
  sp_sim *s[2];
  for (int k = 0; k < 2; k++) {
    p.thermal.kT = k ? 1e-3 : 0;
    sp_error err;
    s[k] = sp_sim_create(&p, &(sp_sim_opts){.threads = 1}, &err);
    if (!s[k] || sp_sim_step(s[k], 2)) {
      fprintf(stderr, "bench_thermal: %s\n", s[k] ? sp_sim_errmsg(s[k]) : err.msg);
      return 1;
    }
  }
  const int rounds = 5, per = steps / rounds > 0 ? steps / rounds : 1;
  double best[2] = {1e300, 1e300};
  for (int r = 0; r < rounds; r++)
    for (int k = 0; k < 2; k++) {
      const double t0 = cpu();
      if (sp_sim_step(s[k], per)) return 1;
      const double t = (cpu() - t0) / per;
      if (t < best[k]) best[k] = t;
    }
  printf("%s 64^3: kT = 0 %.2f ms/step, kT > 0 %.2f ms/step, ratio %.3f (CPU, fastest of %d "
         "rounds of %d steps)\n",
         cs, 1e3 * best[0], 1e3 * best[1], best[1] / best[0], rounds, per);
  for (int k = 0; k < 2; k++)
    sp_sim_destroy(s[k]);
  sp_params_free(&p);
  return 0;
}

/* spflow command line: `spflow analyze DIR`, the mean-square displacement
 * and velocity autocorrelations of a run's particle frames (sp_analyze,
 * engine/run/analyze.c, where the formulas and their sources are). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "spflow/sp.h"

static void analyze_usage(FILE *f) {
  fprintf(f, "usage: spflow analyze DIR [--fit-from T] [--fit-to T] [--quiet]\n"
             "Mean-square displacement and velocity autocorrelations of the particle frames in\n"
             "DIR/result.h5 (written every output.particles_every steps), from the unwrapped\n"
             "positions (position + image x box), averaged over the particles and every time\n"
             "origin.  spflow run writes the same files when a run with particles completes.\n"
             "\n"
             "writes into DIR:\n"
             "  msd.csv        lag, lag_time, msd_x, msd_y, msd_z, msd, samples\n"
             "  vacf.csv       lag, lag_time, vacf, vacf_normalised, wacf, wacf_normalised,\n"
             "                 samples (<V(0).V(t)>, and <W(0).W(t)> of the angular velocity)\n"
             "  analysis.json  frames used, frame interval, and the diffusion coefficient D\n"
             "                 from MSD_a = 2 D_a t + c_a fitted over the lag-time window\n"
             "                 (mean of D_a over the periodic axes), with the window used\n"
             "\n"
             "options:\n"
             "  --fit-from T, --fit-to T   the fit window in lag time (tau = rho dx^2/eta);\n"
             "                             default 10 %% to 50 %% of the frames' time span\n"
             "  -q, --quiet                print nothing on success\n"
             "  -h, --help                 this text\n"
             "\n"
             "environment: none.  exit status: 0 done; 1 no frames, one frame, unreadable\n"
             "result.h5, a window without two lags; 2 bad command line or DIR not a directory\n");
}

static int parse_time(const char *opt, const char *v, double *out) {
  char *end = NULL;
  errno = 0;
  double x = v ? strtod(v, &end) : NAN;
  if (!v || end == v || *end || errno || !isfinite(x) || x < 0) {
    fprintf(stderr, "spflow analyze: %s needs a lag time >= 0 (got '%s')\n", opt, v ? v : "");
    return -1;
  }
  *out = x;
  return 0;
}

int sp_cli_analyze(int argc, char **argv) {
  const char *dir = NULL;
  sp_analyze_opts o = {0, 0};
  int quiet = 0, from_given = 0;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
      analyze_usage(stdout);
      return SP_EXIT_OK;
    } else if (!strcmp(a, "--quiet") || !strcmp(a, "-q")) {
      quiet = 1;
    } else if (!strcmp(a, "--fit-from") || !strcmp(a, "--fit-to")) {
      const int to = !strcmp(a, "--fit-to");
      if (parse_time(a, i + 1 < argc ? argv[i + 1] : NULL, to ? &o.fit_to : &o.fit_from))
        return SP_EXIT_USAGE;
      from_given |= !to;
      i++;
    } else if (!dir && a[0] != '-') {
      dir = a;
    } else {
      fprintf(stderr, "spflow analyze: unexpected argument '%s'\n", a);
      analyze_usage(stderr);
      return SP_EXIT_USAGE;
    }
  }
  if (!dir) {
    analyze_usage(stderr);
    return SP_EXIT_USAGE;
  }
  if (from_given && o.fit_to <= 0) {
    fprintf(stderr, "spflow analyze: --fit-from needs --fit-to\n");
    return SP_EXIT_USAGE;
  }
  struct stat sb;
  if (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
    fprintf(stderr, "spflow analyze: %s: %s\n", dir,
            stat(dir, &sb) != 0 ? strerror(errno) : "not a directory");
    return SP_EXIT_USAGE;
  }
  sp_error err = {0};
  sp_analysis an;
  if (sp_analyze(dir, &o, &an, &err) != SP_OK) {
    fprintf(stderr, "spflow analyze: %s\n", err.msg);
    return SP_EXIT_FAILED;
  }
  if (!quiet) {
    printf("%s: %lld of %lld particle frames (every %lld steps), %lld lags -> msd.csv, "
           "vacf.csv, analysis.json\n",
           dir, (long long)an.frames_used, (long long)an.frames, (long long)an.interval_steps,
           (long long)an.lags);
    if (an.fit_points >= 2)
      printf("D = %.6g dx^2/tau (D_x %.6g, D_y %.6g, D_z %.6g) from %d lags, lag time %.6g to "
             "%.6g\n",
             an.D, an.D_axis[0], an.D_axis[1], an.D_axis[2], an.fit_points, an.fit_from, an.fit_to);
    else
      printf("no diffusion fit: fewer than two lags\n");
  }
  return SP_EXIT_OK;
}

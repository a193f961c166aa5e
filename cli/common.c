/* spflow command line: what several subcommands share -- the progress bar
 * drawn by `run` and `watch`, the default data directory shared with
 * spflowd and scripts/demo, and the -h/--help test. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

int sp_cli_wants_help(int argc, char **argv) {
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--")) return 0;
    if (!strcmp(argv[i], "-h") || !strcmp(argv[i], "--help")) return 1;
  }
  return 0;
}

void sp_cli_data_dir(char *out, size_t n, const char **origin) {
  const char *env = getenv("SPFLOW_DATA");
  const char *home = getenv("HOME");
  if (env && env[0]) {
    snprintf(out, n, "%s", env);
    if (origin) *origin = "$SPFLOW_DATA";
  } else {
    snprintf(out, n, "%s/spflow-data", home && home[0] ? home : ".");
    if (origin) *origin = "the default";
  }
}

static void fmt_eta(double s, char *buf, size_t n) {
  if (!(s >= 0) || !isfinite(s)) {
    snprintf(buf, n, "--:--");
    return;
  }
  long t = (long)(s + 0.5);
  if (t >= 3600)
    snprintf(buf, n, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else
    snprintf(buf, n, "%02ld:%02ld", t / 60, t % 60);
}

void sp_cli_bar(FILE *f, double fraction, long long step, long long steps, double steps_per_s,
                double eta_s) {
  const int width = 30;
  if (!(fraction >= 0)) fraction = 0;
  int fill = (int)(fraction * width + 0.5);
  if (fill > width) fill = width;
  char eta[32], bar[64];
  fmt_eta(eta_s, eta, sizeof eta);
  for (int i = 0; i < width; i++)
    bar[i] = i < fill ? '#' : '.';
  bar[width] = 0;
  fprintf(f, "\r[%s] %5.1f%%  step %lld/%lld  %.1f steps/s  ETA %s   ", bar, 100 * fraction, step,
          steps, isfinite(steps_per_s) ? steps_per_s : 0.0, eta);
  fflush(f);
}

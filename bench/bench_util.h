/* Helpers shared by the benchmark programs. */
#ifndef SPFLOW_BENCH_UTIL_H
#define SPFLOW_BENCH_UTIL_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* A "VmRSS:" / "VmHWM:" line of /proc/self/status, in kB (-1 if absent). */
static inline long bench_rss_kb(const char *key) {
  FILE *f = fopen("/proc/self/status", "r");
  char line[256];
  long v = -1;
  while (f && fgets(line, sizeof line, f))
    if (!strncmp(line, key, strlen(key))) v = atol(line + strlen(key));
  if (f) fclose(f);
  return v;
}

#endif

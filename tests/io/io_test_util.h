/* Helpers shared by the output-file tests (tests/io). */
#ifndef SPFLOW_IO_TEST_UTIL_H
#define SPFLOW_IO_TEST_UTIL_H

#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io.h"

/* Exit code ctest reports as "skipped" (SKIP_RETURN_CODE in CMakeLists). */
#define IO_SKIP 77

/* A fresh directory under the build tree, unique per test process. */
static inline char *io_tmpdir(const char *tag) {
  static char buf[512];
  snprintf(buf, sizeof buf, "%s/io-tmp/%s-%ld", SP_BINARY_DIR, tag, (long)getpid());
  char cmd[1200];
  snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir -p '%s'", buf, buf);
  if (system(cmd) != 0) return NULL;
  return buf;
}

static inline void io_rmdir(const char *dir) {
  char cmd[1200];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  if (system(cmd) != 0) fprintf(stderr, "warning: could not remove %s\n", dir);
}

/* Whole file, NUL-terminated (malloc); *len its size. NULL if unreadable. */
static inline char *io_slurp(const char *path, size_t *len) {
  FILE *fp = fopen(path, "rb");
  if (!fp) return NULL;
  fseek(fp, 0, SEEK_END);
  long n = ftell(fp);
  fseek(fp, 0, SEEK_SET);
  char *b = malloc((size_t)n + 1);
  if (b && fread(b, 1, (size_t)n, fp) != (size_t)n) {
    free(b);
    b = NULL;
  }
  fclose(fp);
  if (b) {
    b[n] = '\0';
    if (len) *len = (size_t)n;
  }
  return b;
}

static inline int io_exists(const char *path) {
  struct stat sb;
  return stat(path, &sb) == 0;
}

/* Number of entries of dir whose name ends in suffix (e.g. ".tmp"). */
static inline int io_count_suffix(const char *dir, const char *suffix) {
  DIR *d = opendir(dir);
  if (!d) return -1;
  int n = 0;
  size_t sl = strlen(suffix);
  for (struct dirent *e; (e = readdir(d));) {
    size_t l = strlen(e->d_name);
    if (l >= sl && strcmp(e->d_name + l - sl, suffix) == 0) n++;
  }
  closedir(d);
  return n;
}

/* The test grid: non-cubic, shifted origin, dx != 1. */
static inline sp_io_grid io_grid(void) {
  sp_io_grid g = {{12, 8, 6}, 0.5, {1.0, 2.0, 3.0}, 0};
  return g;
}

/* f(i,j,k) = i + 100 j + 10000 k (+ offset), exact in float32; vectors get
 * components (f, -f, 2 f). */
static inline float *io_field(const sp_io_grid *g, int ncomp, float offset) {
  int nx = g->n[0], ny = g->n[1], nz = g->n[2];
  float *d = malloc(sizeof(float) * (size_t)nx * ny * nz * ncomp);
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++) {
        float f = (float)(i + 100 * j + 10000 * k) + offset;
        size_t at = (((size_t)k * ny + j) * nx + i) * ncomp;
        d[at] = f;
        if (ncomp == 3) {
          d[at + 1] = -f;
          d[at + 2] = 2 * f;
        }
      }
  return d;
}

/* Particle arrays for frame `frame` (values depend on it). */
typedef struct io_parts {
  sp_io_particles p;
  double *pos, *vel, *omega, *quat, *force, *torque, *radius;
  int32_t *image, *species;
} io_parts;

static inline double io_pval(int frame, int64_t i, int c, int what) {
  return 1000.0 * what + 100.0 * frame + 10.0 * (double)i + c + 0.25;
}

static inline void io_parts_make(io_parts *q, int64_t n, int frame) {
  q->pos = malloc(sizeof(double) * 3 * (n ? n : 1));
  q->vel = malloc(sizeof(double) * 3 * (n ? n : 1));
  q->omega = malloc(sizeof(double) * 3 * (n ? n : 1));
  q->force = malloc(sizeof(double) * 3 * (n ? n : 1));
  q->torque = malloc(sizeof(double) * 3 * (n ? n : 1));
  q->quat = malloc(sizeof(double) * 4 * (n ? n : 1));
  q->radius = malloc(sizeof(double) * (n ? n : 1));
  q->image = malloc(sizeof(int32_t) * 3 * (n ? n : 1));
  q->species = malloc(sizeof(int32_t) * (n ? n : 1));
  for (int64_t i = 0; i < n; i++) {
    for (int c = 0; c < 3; c++) {
      q->pos[3 * i + c] = io_pval(frame, i, c, 0);
      q->vel[3 * i + c] = io_pval(frame, i, c, 1);
      q->omega[3 * i + c] = io_pval(frame, i, c, 2);
      q->force[3 * i + c] = io_pval(frame, i, c, 3);
      q->torque[3 * i + c] = io_pval(frame, i, c, 4);
      q->image[3 * i + c] = (int32_t)(frame - c - i);
    }
    for (int c = 0; c < 4; c++)
      q->quat[4 * i + c] = io_pval(frame, i, c, 5);
    q->radius[i] = 2.0 + 0.5 * (double)i;
    q->species[i] = (int32_t)(i % 2);
  }
  q->p = (sp_io_particles){n,       q->pos,   q->image,  q->vel,     q->omega,
                           q->quat, q->force, q->torque, q->species, q->radius};
}

static inline void io_parts_free(io_parts *q) {
  free(q->pos);
  free(q->vel);
  free(q->omega);
  free(q->force);
  free(q->torque);
  free(q->quat);
  free(q->radius);
  free(q->image);
  free(q->species);
}

/* Run a shell command; its exit status (or -1). */
static inline int io_sh(const char *cmd) {
  int st = system(cmd);
  if (st == -1 || !WIFEXITED(st)) return -1;
  return WEXITSTATUS(st);
}

/* A python3 that can import `modules` ("h5py, numpy"), or NULL: the first
 * python3 on PATH may be a private one (pyenv) without Debian's
 * python3-* packages, which live in /usr/bin/python3. */
static inline const char *io_python_with(const char *modules) {
  static const char *cand[] = {"python3", "/usr/bin/python3"};
  for (int i = 0; i < 2; i++) {
    char cmd[400];
    snprintf(cmd, sizeof cmd, "%s -c 'import %s' 2>/dev/null", cand[i], modules);
    if (io_sh(cmd) == 0) return cand[i];
  }
  return NULL;
}

/* Run a Python check script (argv[1] = dir) with a python3 that has
 * `modules`; returns its exit status.  When no such python3 exists the
 * test is skipped, loudly: exit(IO_SKIP) after naming the packages. */
static inline int io_python_run(const char *modules, const char *apt, const char *dir,
                                const char *script) {
  const char *python = io_python_with(modules);
  if (!python) {
    fprintf(stderr, "SKIP: python3 modules %s not installed (apt-get install %s)\n", modules, apt);
    exit(IO_SKIP);
  }
  char py[700], cmd[1600];
  snprintf(py, sizeof py, "%s/check.py", dir);
  FILE *fp = fopen(py, "w");
  if (!fp || fputs(script, fp) < 0) return -1;
  if (fclose(fp) != 0) return -1;
  snprintf(cmd, sizeof cmd, "%s '%s' '%s'", python, py, dir);
  return io_sh(cmd);
}

#endif

/* spflow engine (base): allocation, errors, random numbers, atomic file writes.
 *
 * Random numbers: xoshiro256** (Blackman & Vigna, "Scrambled linear
 * pseudorandom number generators", ACM TOMS 47, 2021) seeded by splitmix64
 * from the job's `seed`; uniform doubles take the top 53 bits; normals use
 * the Marsaglia polar method without a cached second value, so the RNG
 * state alone (4 words, checkpointed) determines every later draw.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base.h"

/* ---- allocation ----------------------------------------------------------
 * The fail-after counter is the one piece of process-wide mutable state
 * besides the FFTW planner lock; it exists only for the OOM tests and is
 * atomic so that concurrent simulations stay race-free. */
static _Atomic long sp__fail_countdown = 0;

void sp__alloc_fail_after(long k) { atomic_store(&sp__fail_countdown, k); }

static int sp__should_fail(void) {
  long c = atomic_load(&sp__fail_countdown);
  if (c <= 0) return 0;
  c = atomic_fetch_sub(&sp__fail_countdown, 1);
  return c == 1;
}

void *sp__malloc(size_t n) {
  if (sp__should_fail()) return NULL;
  return malloc(n ? n : 1);
}
void *sp__calloc(size_t n, size_t size) {
  if (sp__should_fail()) return NULL;
  return calloc(n ? n : 1, size ? size : 1);
}
void *sp__realloc(void *p, size_t n) {
  if (sp__should_fail()) return NULL;
  return realloc(p, n ? n : 1);
}
void sp__free(void *p) { free(p); }
char *sp__strdup(const char *s) {
  size_t n = strlen(s) + 1;
  char *d = sp__malloc(n);
  if (d) memcpy(d, s, n);
  return d;
}

char *sp__path_join(const char *dir, const char *name) {
  size_t n = strlen(dir) + strlen(name) + 2;
  char *p = sp__malloc(n);
  if (p) snprintf(p, n, "%s/%s", dir, name);
  return p;
}

/* ---- errors -------------------------------------------------------------- */
const char *sp_err_name(int code) {
  switch (code) {
  case SP_OK: return "OK";
#define SP__XX(name, val, txt)                                                                     \
  case SP_##name: return #name;
    SP_ERRNO_MAP(SP__XX)
#undef SP__XX
  default: return "UNKNOWN";
  }
}

const char *sp_strerror(int code) {
  switch (code) {
  case SP_OK: return "success";
#define SP__XX(name, val, txt)                                                                     \
  case SP_##name: return txt;
    SP_ERRNO_MAP(SP__XX)
#undef SP__XX
  default: return "unknown error";
  }
}

int sp__seterr(sp_error *err, int code, const char *field, const char *fmt, ...) {
  if (!err) return code;
  err->code = code;
  snprintf(err->field, sizeof err->field, "%s", field ? field : "");
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(err->msg, sizeof err->msg, fmt, ap);
  va_end(ap);
  return code;
}

void sp_spec_errors_free(sp_spec_errors *e) {
  if (!e) return;
  sp__free(e->items);
  e->items = NULL;
  e->count = e->capacity = 0;
}

int sp__spec_error_add(sp_spec_errors *e, const char *pointer, const char *rule, const char *fmt,
                       ...) {
  if (!e) return SP_OK;
  if (e->count == e->capacity) {
    int cap = e->capacity ? 2 * e->capacity : 8;
    sp_spec_error *n = sp__realloc(e->items, (size_t)cap * sizeof *n);
    if (!n) return SP_ENOMEM;
    e->items = n;
    e->capacity = cap;
  }
  sp_spec_error *it = &e->items[e->count++];
  snprintf(it->pointer, sizeof it->pointer, "%s", pointer ? pointer : "");
  snprintf(it->rule, sizeof it->rule, "%s", rule ? rule : "");
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(it->msg, sizeof it->msg, fmt, ap);
  va_end(ap);
  return SP_OK;
}

/* ---- random numbers --------------------------------------------------- */
static uint64_t sp__splitmix64(uint64_t *x) {
  uint64_t z = (*x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void sp__rng_seed(sp_rng *r, uint64_t seed) {
  uint64_t x = seed;
  for (int i = 0; i < 4; i++)
    r->s[i] = sp__splitmix64(&x);
}

static inline uint64_t sp__rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

uint64_t sp__rng_next(sp_rng *r) {
  uint64_t *s = r->s;
  const uint64_t result = sp__rotl(s[1] * 5, 7) * 9;
  const uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = sp__rotl(s[3], 45);
  return result;
}

double sp__rng_uniform(sp_rng *r) { return (double)(sp__rng_next(r) >> 11) * 0x1.0p-53; }

double sp__rng_normal(sp_rng *r) {
  for (;;) {
    double u = 2.0 * sp__rng_uniform(r) - 1.0, v = 2.0 * sp__rng_uniform(r) - 1.0;
    double s = u * u + v * v;
    if (s > 0.0 && s < 1.0) return u * sqrt(-2.0 * log(s) / s);
  }
}

/* ---- files ------------------------------------------------------------- */
/* Readers never see a half-written file: write a sibling temp file, fsync
 * it, rename it over the target. */
int sp__write_file_atomic(const char *path, const char *data, size_t len, sp_error *err) {
  size_t n = strlen(path) + 16;
  char *tmp = sp__malloc(n);
  if (!tmp) return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", path);
  snprintf(tmp, n, "%s.tmp", path);
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    int e = errno;
    sp__free(tmp);
    return sp__seterr(err, SP_EIO, "", "cannot create %s.tmp: %s", path, strerror(e));
  }
  size_t off = 0;
  while (off < len) {
    ssize_t w = write(fd, data + off, len - off);
    if (w < 0) {
      if (errno == EINTR) continue;
      int e = errno;
      close(fd);
      unlink(tmp);
      sp__free(tmp);
      return sp__seterr(err, SP_EIO, "", "cannot write %s: %s", path, strerror(e));
    }
    off += (size_t)w;
  }
  if (fsync(fd) != 0 || close(fd) != 0) {
    int e = errno;
    unlink(tmp);
    sp__free(tmp);
    return sp__seterr(err, SP_EIO, "", "cannot write %s: %s", path, strerror(e));
  }
  if (rename(tmp, path) != 0) {
    int e = errno;
    unlink(tmp);
    sp__free(tmp);
    return sp__seterr(err, SP_EIO, "", "cannot rename into %s: %s", path, strerror(e));
  }
  sp__free(tmp);
  return SP_OK;
}

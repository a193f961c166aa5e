/* spflow engine, lowest layer: allocation, errors, random numbers, atomic
 * file writes.  Everything else in the engine may include this header; it
 * includes only the public headers, never an engine module.
 */
#ifndef SPFLOW_BASE_H
#define SPFLOW_BASE_H

#include <stddef.h>
#include <stdint.h>

#include "spflow/sp.h"
#include "spflow/sp_params.h"
#include "spflow/sp_spec.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- allocation (all engine allocations go through these) ------------ */
void *sp__malloc(size_t n);
void *sp__calloc(size_t n, size_t size);
void *sp__realloc(void *p, size_t n);
void sp__free(void *p);
char *sp__strdup(const char *s);
/* "dir/name" (sp__malloc'ed), NULL when out of memory. */
char *sp__path_join(const char *dir, const char *name);
/* Test hook: fail the k-th allocation from now (k >= 1), 0 = never. */
void sp__alloc_fail_after(long k);

/* ---- errors ------------------------------------------------------------ */
/* Fill *err (may be NULL) and return code. printf-style message. */
int sp__seterr(sp_error *err, int code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Append one error to a list; returns SP_OK or SP_ENOMEM. */
int sp__spec_error_add(sp_spec_errors *e, const char *pointer, const char *rule, const char *fmt,
                       ...) __attribute__((format(printf, 4, 5)));

/* ---- random numbers ---------------------------------------------------- */
/* xoshiro256** seeded through splitmix64: small, fast, and its whole state
 * (4 words) goes into the checkpoint. */
typedef struct sp_rng {
  uint64_t s[4];
} sp_rng;
void sp__rng_seed(sp_rng *r, uint64_t seed);
uint64_t sp__rng_next(sp_rng *r);
double sp__rng_uniform(sp_rng *r); /* [0, 1) with 53 random bits */
double sp__rng_normal(sp_rng *r);  /* standard normal (polar method, no cached value) */

/* Whole-file helpers for small text outputs: write temp, fsync, rename. */
int sp__write_file_atomic(const char *path, const char *data, size_t len, sp_error *err);

#endif

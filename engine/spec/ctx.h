/* spflow engine, spec layer 2: the context of a walk over the table -- the
 * JSON Pointer of the entry being visited and the errors found so far. */
#ifndef SPFLOW_SPEC_CTX_H
#define SPFLOW_SPEC_CTX_H

#include "table.h"

typedef struct sp__spec_ctx {
  sp_spec_errors *errs; /* may be NULL: errors are only counted */
  int nerr;
  int oom;
  size_t plen;
  char ptr[320];
  const void *aux; /* the walk's own data (parse.c: the document's texts) */
} sp__spec_ctx;

/* Append "/key" (escaped, RFC 6901) or "/i" to the pointer; cut it back to len. */
void sp__spec_ctx_key(sp__spec_ctx *c, const char *key);
void sp__spec_ctx_index(sp__spec_ctx *c, int64_t i);
void sp__spec_ctx_pop(sp__spec_ctx *c, size_t len);
/* One error at the current pointer (counted; added to errs if any). */
void sp__spec_ctx_err(sp__spec_ctx *c, const char *rule, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

#endif

/* spflow engine (spec): JSON Pointer and error list of a table walk (ctx.h).
 * Pointers follow RFC 6901 ("~" -> "~0", "/" -> "~1"). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctx.h"

void sp__spec_ctx_key(sp__spec_ctx *c, const char *key) {
  size_t n = c->plen;
  if (n + 1 < sizeof c->ptr) c->ptr[n++] = '/';
  for (const char *s = key; *s && n + 3 < sizeof c->ptr; s++) {
    if (*s == '~' || *s == '/') {
      c->ptr[n++] = '~';
      c->ptr[n++] = *s == '~' ? '0' : '1';
    } else {
      c->ptr[n++] = *s;
    }
  }
  c->ptr[n] = '\0';
  c->plen = n;
}

void sp__spec_ctx_index(sp__spec_ctx *c, int64_t i) {
  int w = snprintf(c->ptr + c->plen, sizeof c->ptr - c->plen, "/%lld", (long long)i);
  if (w > 0 && c->plen + (size_t)w < sizeof c->ptr) c->plen += (size_t)w;
  c->ptr[c->plen] = '\0';
}

void sp__spec_ctx_pop(sp__spec_ctx *c, size_t len) {
  c->plen = len;
  c->ptr[len] = '\0';
}

__attribute__((format(printf, 3, 4))) void sp__spec_ctx_err(sp__spec_ctx *c, const char *rule,
                                                            const char *fmt, ...) {
  char msg[384];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  c->nerr++;
  if (sp__spec_error_add(c->errs, c->ptr, rule, "%s", msg) != SP_OK) c->oom = 1;
}

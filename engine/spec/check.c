/* spflow engine (spec): per-field checks of a typed struct
 * (sp_params_validate) and the number check the parser shares: each entry
 * against the rule of its table entry, then the cross-field rules. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
static void fmt_value(double v, int kind, char *buf, size_t n) {
  if (kind == SP__T_INT && fabs(v) < 1e18 && v == floor(v))
    snprintf(buf, n, "%lld", (long long)v);
  else
    sp__spec_fmt_double(v, buf, n);
}

/* Range, parity and integrality of a number already known to be a number
 * (kind SP__T_INT or SP__T_NUMBER).  got: text of the received value. */
int sp__spec_check_number(sp__spec_ctx *c, int kind, const sp__bound *b, double v,
                          const char *got) {
  char rule[96];
  sp__spec_rule_text(kind, b, rule, sizeof rule);
  if (!isfinite(v)) {
    sp__spec_ctx_err(c, "finite", "must be %s; non-finite values are not allowed (got %s)", rule,
                     got);
    return 1;
  }
  if (kind == SP__T_INT) {
    if (v != floor(v)) {
      sp__spec_ctx_err(c, "integer", "must be %s (got %s)", rule, got);
      return 1;
    }
    if (fabs(v) > SP__INT_MAX_EXACT) {
      sp__spec_ctx_err(c, "integer", "must be %s of magnitude at most 2^53 (got %s)", rule, got);
      return 1;
    }
    if ((b->flags & SP__B_EVEN) && fmod(v, 2.0) != 0) {
      sp__spec_ctx_err(c, "even", "must be %s (got %s)", rule, got);
      return 1;
    }
  }
  if (!sp__spec_in_bounds(b, v)) {
    sp__spec_ctx_err(c, "range", "must be %s (got %s)", rule, got);
    return 1;
  }
  return 0;
}

static void check_struct(sp__spec_ctx *c, const sp__field *tab, char *base) {
  size_t len = c->plen;
  for (const sp__field *f = tab; f->type != SP__T_END; f++) {
    if (f->cond_key && !sp__spec_cond(tab, f, base)) continue;
    char *a = base + f->off;
    char got[64];
    sp__spec_ctx_key(c, f->key);
    switch (f->type) {
    case SP__T_INT:
    case SP__T_NUMBER: {
      double v = sp__spec_get(a, f->store);
      fmt_value(v, f->type, got, sizeof got);
      sp__spec_check_number(c, f->type, &f->b[0], v, got);
      break;
    }
    case SP__T_ENUM: {
      int v = sp__spec_int_at(base, f->off);
      if (!sp__spec_enum_name(f->enums, v)) {
        char list[256];
        sp__spec_enum_list(f->enums, list, sizeof list);
        sp__spec_ctx_err(c, "enum", "must be one of %s (got the value %d)", list, v);
      }
      break;
    }
    case SP__T_FLAGS: {
      int allowed = 0, v = sp__spec_int_at(base, f->off);
      for (const sp__enumval *e = f->enums; e->name; e++)
        allowed |= e->value;
      if (v & ~allowed)
        sp__spec_ctx_err(c, "enum", "has unknown bits 0x%x", (unsigned)(v & ~allowed));
      break;
    }
    case SP__T_STRING:
      if (!memchr(a, '\0', (size_t)f->n + 1))
        sp__spec_ctx_err(c, "length", "must be a string of at most %d bytes (not terminated)",
                         f->n);
      break;
    case SP__T_VEC:
      if (f->elem == SP__T_BOOL) break;
      for (int i = 0; i < f->n; i++) {
        size_t l2 = c->plen;
        sp__spec_ctx_index(c, i);
        double v = sp__spec_get(a + (size_t)i * sp__spec_store_size(f->store), f->store);
        fmt_value(v, f->elem, got, sizeof got);
        sp__spec_check_number(c, f->elem, sp__spec_elem_bound(f, i), v, got);
        sp__spec_ctx_pop(c, l2);
      }
      break;
    case SP__T_DT:
      if (!sp__spec_int_at(base, f->aux)) {
        double v = *(double *)a;
        sp__spec_fmt_double(v, got, sizeof got);
        if (!isfinite(v) || !(v > 0))
          sp__spec_ctx_err(c, "range", "must be \"auto\" or a number > 0 (got %s)", got);
      }
      break;
    case SP__T_OBJECT:
      if ((f->flags & SP__F_PRESENCE) && sp__spec_int_at(base, f->aux) == 0) break;
      check_struct(c, f->sub, base);
      break;
    case SP__T_ARRAY: {
      int64_t n = sp__spec_count(f, base);
      if (n < f->n || n > f->nmax) {
        sp__spec_ctx_err(c, "items", "must have %d to %d entries (got %lld)", f->n, f->nmax,
                         (long long)n);
        break;
      }
      if (n > 0 && !sp__spec_elem(f, base, 0)) {
        sp__spec_ctx_err(c, "items", "has %lld entries but no array", (long long)n);
        break;
      }
      size_t l2 = c->plen;
      for (int64_t i = 0; i < n; i++) {
        sp__spec_ctx_index(c, i);
        check_struct(c, f->sub, sp__spec_elem(f, base, i));
        sp__spec_ctx_pop(c, l2);
      }
      break;
    }
    default: break;
    }
    sp__spec_ctx_pop(c, len);
  }
}

int sp_params_validate(const sp_params *p, sp_spec_errors *errs) {
  sp__spec_ctx c;
  memset(&c, 0, sizeof c);
  c.errs = errs;
  const int start = errs ? errs->count : 0;
  sp_params q = *p; /* shallow: the user array is only read */
  sp__spec_resolve(&q);
  check_struct(&c, sp__spec_root, (char *)&q);
  if (!c.oom) {
    unsigned skip = errs ? sp__spec_sections_of(errs, start) : (c.nerr ? SP__SEC_ALL : 0u);
    if (sp__spec_cross_check(&q, skip, errs, &c.nerr) != SP_OK) c.oom = 1;
  }
  return c.oom ? SP_ENOMEM : c.nerr ? SP_EINVAL : SP_OK;
}

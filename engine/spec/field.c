/* spflow engine (spec): accessors of the descriptor table (table.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "table.h"

int sp__spec_find(const sp__field *tab, const char *key) {
  for (int i = 0; tab[i].type != SP__T_END; i++)
    if (strcmp(tab[i].key, key) == 0) return i;
  return -1;
}

const char *sp__spec_enum_name(const sp__enumval *e, int v) {
  for (; e && e->name; e++)
    if (e->value == v) return e->name;
  return NULL;
}

const sp__enumval *sp__spec_enum_find(const sp__enumval *e, const char *name) {
  for (; e && e->name; e++)
    if (strcmp(e->name, name) == 0) return e;
  return NULL;
}

double sp__spec_get(const void *addr, int store) {
  switch (store) {
  case SP__S_INT: return (double)*(const int *)addr;
  case SP__S_I64: return (double)*(const int64_t *)addr;
  case SP__S_U64: return (double)*(const uint64_t *)addr;
  case SP__S_DBL: return *(const double *)addr;
  default: return 0;
  }
}

void sp__spec_set(void *addr, int store, double v) {
  switch (store) {
  case SP__S_INT: *(int *)addr = (int)v; break;
  case SP__S_I64: *(int64_t *)addr = (int64_t)v; break;
  case SP__S_U64: *(uint64_t *)addr = (uint64_t)v; break;
  case SP__S_DBL: *(double *)addr = v; break;
  default: break;
  }
}

size_t sp__spec_store_size(int store) {
  switch (store) {
  case SP__S_INT: return sizeof(int);
  case SP__S_I64: return sizeof(int64_t);
  case SP__S_U64: return sizeof(uint64_t);
  case SP__S_DBL: return sizeof(double);
  default: return 0;
  }
}

int64_t sp__spec_count(const sp__field *f, const char *base) {
  if (f->flags & SP__F_HEAP) return *(const int64_t *)(base + f->aux);
  return sp__spec_int_at(base, f->aux);
}

char *sp__spec_elem(const sp__field *f, char *base, int64_t i) {
  char *first = (f->flags & SP__F_HEAP) ? *(char **)(base + f->off) : base + f->off;
  return first ? first + (size_t)i * f->stride : NULL;
}

int sp__spec_cond(const sp__field *tab, const sp__field *f, const char *base) {
  if (!f->cond_key) return 1;
  int si = sp__spec_find(tab, f->cond_key);
  if (si < 0) return 1;
  const sp__field *s = &tab[si];
  if (s->type == SP__T_OBJECT) /* condition "sibling is null" */
    return sp__spec_int_at(base, s->aux) == 0;
  const sp__enumval *e = sp__spec_enum_find(s->enums, f->cond_val);
  return e && sp__spec_int_at(base, s->off) == e->value;
}

void sp__spec_fmt_double(double v, char *buf, size_t n) {
  if (!isfinite(v)) {
    snprintf(buf, n, "%s", isnan(v) ? "NaN" : v > 0 ? "Infinity" : "-Infinity");
    return;
  }
  for (int prec = 15; prec <= 17; prec++) {
    snprintf(buf, n, "%.*g", prec, v);
    if (strtod(buf, NULL) == v) return;
  }
}

void sp__spec_rule_text(int kind, const sp__bound *b, char *buf, size_t n) {
  const char *what =
      kind == SP__T_INT ? ((b->flags & SP__B_EVEN) ? "an even integer" : "an integer") : "a number";
  char lo[32], hi[32];
  sp__spec_fmt_double(b->lo, lo, sizeof lo);
  sp__spec_fmt_double(b->hi, hi, sizeof hi);
  int haslo = (b->flags & SP__B_LO) != 0, hashi = (b->flags & SP__B_HI) != 0;
  if (haslo && hashi)
    snprintf(buf, n, "%s in %c%s, %s%c", what, (b->flags & SP__B_LO_OPEN) ? '(' : '[', lo, hi,
             (b->flags & SP__B_HI_OPEN) ? ')' : ']');
  else if (haslo)
    snprintf(buf, n, "%s %s %s", what, (b->flags & SP__B_LO_OPEN) ? ">" : ">=", lo);
  else if (hashi)
    snprintf(buf, n, "%s %s %s", what, (b->flags & SP__B_HI_OPEN) ? "<" : "<=", hi);
  else
    snprintf(buf, n, "%s", what);
}

int sp__spec_in_bounds(const sp__bound *b, double v) {
  if (b->flags & SP__B_LO) {
    if ((b->flags & SP__B_LO_OPEN) ? !(v > b->lo) : !(v >= b->lo)) return 0;
  }
  if (b->flags & SP__B_HI) {
    if ((b->flags & SP__B_HI_OPEN) ? !(v < b->hi) : !(v <= b->hi)) return 0;
  }
  return 1;
}

const sp__bound *sp__spec_elem_bound(const sp__field *f, int i) {
  return (f->flags & SP__F_PER_ELEM) ? &f->b[i] : &f->b[0];
}

void sp__spec_enum_list(const sp__enumval *e, char *buf, size_t n) {
  size_t k = 0;
  buf[0] = '\0';
  for (; e && e->name && k < n; e++) {
    int w = snprintf(buf + k, n - k, "%s\"%s\"", k ? ", " : "", e->name);
    if (w < 0) break;
    k += (size_t)w;
  }
}

/* spflow engine (spec): the job document (schema spflow/job/1) -> sp_params.
 *
 * Source: docs/job-spec.md (every key, type, default and rule comes from
 * its tables; table.c holds them).
 *
 * One descriptor table (sp__spec_root, below) drives
 *   - the defaults (sp_params_default),
 *   - the strict parser (sp_spec_parse): unknown keys, duplicate keys, wrong
 *     types, non-finite numbers, non-integral or > 2^53 integers, values out
 *     of range, missing required keys, enum values not in the list, strings
 *     too long, sections for another mode; every error of the document is
 *     collected with its JSON Pointer, a rule id and a message that names the
 *     rule and the value received,
 *   - the per-field checks of a typed struct (sp_params_validate),
 *   - the resolved echo and the JSON Schema (json.c).
 * Cross-field rules (sizes vs box, packing, electrolyte, ...) and derived
 * quantities live in rules.c and derived.c; scan.c checks the text.
 *
 * Rule ids (sp_spec_error.rule): parse (malformed JSON; pointer ""), type,
 * finite, integer (not whole, or beyond 2^53, judged by the number's
 * digits), even, range, enum, unique
 * (repeated entry of a list), schema (wrong schema id), length, items
 * (array size), unknown, duplicate, required, condition (key not allowed
 * here: section for another mode, ...), nul (a string or key with an escaped
 * NUL); from rules.c: resolution,
 * box, channel, count, overlap, packing, mode, neutrality, stability.
 *
 * Conventions of the parser that the spec leaves open:
 *   - a top-level "derived" object (written by sp_spec_to_json) is accepted
 *     and ignored, so the resolved echo parses back to the same params;
 *   - time.factor is accepted with a numeric dt (it is then unused), and so
 *     is init.iterations for every init.type (used only by random_walk);
 *   - sections and keys tied to a condition (shear, electrolyte,
 *     electrolyte.counterion, field.frequency, init.particles) are errors
 *     when the condition does not hold;
 *   - name is limited to 128 bytes (UTF-8), the size of sp_params.name;
 *   - the parsed struct is resolved: output.every, checkpoint_every and
 *     every species radius hold their effective values, and fix_cell y is
 *     on in mode shear.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "scan.h"

/* ======================================================================
 * The table
 * ====================================================================== */
/* Copy at most max bytes of src for a message: control characters, quotes
 * and backslashes become '?', a cut never splits a UTF-8 sequence, and a
 * cut text ends in "...". */
static void safe_text(char *dst, size_t n, const char *src, size_t max) {
  size_t len = strlen(src), k = 0;
  if (max + 4 > n) max = n > 4 ? n - 4 : 0;
  size_t take = len < max ? len : max;
  while (take < len && take > 0 && ((unsigned char)src[take] & 0xC0) == 0x80)
    take--;
  for (size_t i = 0; i < take; i++) {
    unsigned char ch = (unsigned char)src[i];
    dst[k++] = (ch < 0x20 || ch == '"' || ch == '\\' || ch == 0x7f) ? '?' : (char)ch;
  }
  if (take < len) {
    memcpy(dst + k, "...", 3);
    k += 3;
  }
  dst[k] = '\0';
}

/* Short text of a received JSON value for messages. */
static void describe(const cJSON *v, char *buf, size_t n) {
  if (cJSON_IsNumber(v)) {
    if (isinf(v->valuedouble))
      snprintf(buf, n, "a number that overflows to %sinfinity", v->valuedouble < 0 ? "-" : "");
    else
      sp__spec_fmt_double(v->valuedouble, buf, n);
  } else if (cJSON_IsString(v)) {
    char t[64];
    safe_text(t, sizeof t, v->valuestring, 48);
    snprintf(buf, n, "\"%s\"", t);
  } else if (cJSON_IsBool(v)) {
    snprintf(buf, n, "%s", cJSON_IsTrue(v) ? "true" : "false");
  } else if (cJSON_IsNull(v)) {
    snprintf(buf, n, "null");
  } else if (cJSON_IsArray(v)) {
    snprintf(buf, n, "an array of %d", cJSON_GetArraySize(v));
  } else if (cJSON_IsObject(v)) {
    snprintf(buf, n, "an object");
  } else {
    snprintf(buf, n, "an invalid value");
  }
}

/* Byte offset -> 1-based line and column. */
static void line_col(const char *s, size_t off, int *line, int *col) {
  int l = 1, cl = 1;
  for (size_t i = 0; i < off; i++) {
    if (s[i] == '\n') {
      l++;
      cl = 1;
    } else {
      cl++;
    }
  }
  *line = l;
  *col = cl;
}

static void parse_error(sp__spec_ctx *c, const char *json, size_t len, size_t off,
                        const char *what) {
  int line, col;
  if (off > len) off = len;
  line_col(json, off, &line, &col);
  char near[40];
  size_t k = 0;
  for (size_t i = off; i < len && k < 24; i++) {
    const unsigned char ch = (unsigned char)json[i];
    near[k++] = (ch < 0x20 || ch >= 0x7f || ch == '"' || ch == '\\') ? ' ' : (char)ch;
  }
  near[k] = '\0';
  const char *hint = "";
  const char *at = json + off;
  size_t rest = len - off;
  if ((rest >= 3 && !strncmp(at, "NaN", 3)) || (rest >= 8 && !strncmp(at, "Infinity", 8)) ||
      (rest >= 9 && !strncmp(at, "-Infinity", 9)) || (rest >= 3 && !strncmp(at, "inf", 3)))
    hint = "; NaN and Infinity are not numbers in JSON, and non-finite values are not allowed";
  sp__spec_ctx_err(c, "parse", "%s at byte %zu (line %d, column %d)%s%s%s%s", what, off, line, col,
                   k ? ", near \"" : "", near, k ? "\"" : "", hint);
}

static int parse_object(sp__spec_ctx *c, const sp__field *tab, const cJSON *obj, char *base);

/* A string holding an escaped NUL: cJSON ends it there ("a\u0000b" would
 * read as "a"), so it is refused instead of silently cut. */
static int nul_string(sp__spec_ctx *c, const cJSON *it) {
  const sp__spec_tok *t = cJSON_IsString(it) ? sp__spec_text_value(c->aux, it) : NULL;
  if (!t || !t->nul) return 0;
  sp__spec_ctx_err(c, "nul", "must not contain a NUL character (\\u0000)");
  return 1;
}

/* An integer judged by its digits, not by cJSON's double (which rounds
 * 9007199254740993 to 2^53 and 4503599627370496.5 to 2^52). */
static int integer_text(sp__spec_ctx *c, const sp__bound *b, const cJSON *it) {
  const sp__spec_text *x = c->aux;
  const sp__spec_tok *t = x ? sp__spec_text_value(x, it) : NULL;
  if (!t || !isfinite(it->valuedouble)) return 0;
  const int cls = sp__spec_number_class(x->s + t->off, t->len);
  if (cls == SP__NUM_WHOLE) return 0;
  char rule[96], got[64];
  sp__spec_rule_text(SP__T_INT, b, rule, sizeof rule);
  const size_t n = t->len < 48 ? t->len : 48;
  memcpy(got, x->s + t->off, n);
  memcpy(got + n, t->len > n ? "..." : "", t->len > n ? 4 : 1);
  if (cls == SP__NUM_FRACTION)
    sp__spec_ctx_err(c, "integer", "must be %s (got %s)", rule, got);
  else
    sp__spec_ctx_err(c, "integer", "must be %s of magnitude at most 2^53 (got %s)", rule, got);
  return 1;
}

/* One scalar (INT, NUMBER, BOOL) into addr. */
static int parse_scalar(sp__spec_ctx *c, const sp__field *f, int kind, const sp__bound *b,
                        const cJSON *it, void *addr) {
  char got[96];
  describe(it, got, sizeof got);
  if (kind == SP__T_BOOL) {
    if (!cJSON_IsBool(it)) {
      sp__spec_ctx_err(c, "type", "must be a boolean (got %s)", got);
      return 1;
    }
    sp__spec_set(addr, f->store, cJSON_IsTrue(it) ? 1 : 0);
    return 0;
  }
  if (!cJSON_IsNumber(it)) {
    char rule[96];
    sp__spec_rule_text(kind, b, rule, sizeof rule);
    sp__spec_ctx_err(c, "type", "must be %s (got %s)", rule, got);
    return 1;
  }
  if (kind == SP__T_INT && integer_text(c, b, it)) return 1;
  if (sp__spec_check_number(c, kind, b, it->valuedouble, got)) return 1;
  sp__spec_set(addr, f->store, it->valuedouble);
  return 0;
}

static int parse_value(sp__spec_ctx *c, const sp__field *f, const cJSON *it, char *base) {
  if (nul_string(c, it)) return 1;
  char got[96];
  describe(it, got, sizeof got);
  char *a = base + f->off;
  switch (f->type) {
  case SP__T_INT:
  case SP__T_NUMBER:
  case SP__T_BOOL: return parse_scalar(c, f, f->type, &f->b[0], it, a);

  case SP__T_ENUM:
  case SP__T_CONST: {
    const sp__enumval *e =
        cJSON_IsString(it) ? sp__spec_enum_find(f->enums, it->valuestring) : NULL;
    if (!e) {
      char list[256];
      sp__spec_enum_list(f->enums, list, sizeof list);
      if (f->type == SP__T_CONST)
        sp__spec_ctx_err(c, cJSON_IsString(it) ? "schema" : "type", "must be %s (got %s)", list,
                         got);
      else
        sp__spec_ctx_err(c, cJSON_IsString(it) ? "enum" : "type", "must be one of %s (got %s)",
                         list, got);
      return 1;
    }
    if (f->type == SP__T_ENUM) sp__spec_set(a, f->store, e->value);
    return 0;
  }

  case SP__T_STRING: {
    if (!cJSON_IsString(it)) {
      sp__spec_ctx_err(c, "type", "must be a string of at most %d bytes (got %s)", f->n, got);
      return 1;
    }
    size_t len = strlen(it->valuestring);
    if (len > (size_t)f->n) {
      sp__spec_ctx_err(c, "length", "must be a string of at most %d bytes (got %zu bytes)", f->n,
                       len);
      return 1;
    }
    memcpy(a, it->valuestring, len + 1);
    return 0;
  }

  case SP__T_VEC: {
    const char *ename = f->elem == SP__T_INT    ? "integers"
                        : f->elem == SP__T_BOOL ? "booleans"
                                                : "numbers";
    if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != f->n) {
      sp__spec_ctx_err(c, cJSON_IsArray(it) ? "items" : "type",
                       "must be an array of %d %s (got %s)", f->n, ename, got);
      return 1;
    }
    int bad = 0, i = 0;
    size_t len = c->plen;
    for (const cJSON *e = it->child; e; e = e->next, i++) {
      sp__spec_ctx_index(c, i);
      bad |= parse_scalar(c, f, f->elem, sp__spec_elem_bound(f, i), e,
                          a + (size_t)i * sp__spec_store_size(f->store));
      sp__spec_ctx_pop(c, len);
    }
    return bad;
  }

  case SP__T_FLAGS: {
    if (!cJSON_IsArray(it)) {
      char list[256];
      sp__spec_enum_list(f->enums, list, sizeof list);
      sp__spec_ctx_err(c, "type", "must be an array of distinct strings from %s (got %s)", list,
                       got);
      return 1;
    }
    int mask = 0, bad = 0, i = 0;
    size_t len = c->plen;
    for (const cJSON *e = it->child; e; e = e->next, i++) {
      sp__spec_ctx_index(c, i);
      if (nul_string(c, e)) {
        bad = 1;
        sp__spec_ctx_pop(c, len);
        continue;
      }
      const sp__enumval *ev =
          cJSON_IsString(e) ? sp__spec_enum_find(f->enums, e->valuestring) : NULL;
      char g[96];
      describe(e, g, sizeof g);
      if (!ev) {
        char list[256];
        sp__spec_enum_list(f->enums, list, sizeof list);
        sp__spec_ctx_err(c, cJSON_IsString(e) ? "enum" : "type", "must be one of %s (got %s)", list,
                         g);
        bad = 1;
      } else if (mask & ev->value) {
        sp__spec_ctx_err(c, "unique", "must not repeat an entry (got %s twice)", g);
        bad = 1;
      } else {
        mask |= ev->value;
      }
      sp__spec_ctx_pop(c, len);
    }
    if (!bad) sp__spec_set(a, f->store, mask);
    return bad;
  }

  case SP__T_DT: {
    if (cJSON_IsString(it) && strcmp(it->valuestring, "auto") == 0) {
      *(int *)(base + f->aux) = 1;
      *(double *)a = 0;
      return 0;
    }
    if (!cJSON_IsNumber(it)) {
      sp__spec_ctx_err(c, "type", "must be \"auto\" or a number > 0 (got %s)", got);
      return 1;
    }
    if (sp__spec_check_number(c, SP__T_NUMBER, &f->b[0], it->valuedouble, got)) return 1;
    *(int *)(base + f->aux) = 0;
    *(double *)a = it->valuedouble;
    return 0;
  }

  case SP__T_OBJECT:
    if ((f->flags & SP__F_NULLABLE) && cJSON_IsNull(it)) {
      if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 0;
      return 0;
    }
    if (!cJSON_IsObject(it)) {
      sp__spec_ctx_err(c, "type", "must be an object%s (got %s)",
                       (f->flags & SP__F_NULLABLE) ? " or null" : "", got);
      return 1;
    }
    if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 1;
    return parse_object(c, f->sub, it, base);

  case SP__T_IGNORE:
    if (!cJSON_IsObject(it)) {
      sp__spec_ctx_err(c, "type", "must be an object (got %s)", got);
      return 1;
    }
    return 0;

  case SP__T_ARRAY: {
    int n = cJSON_IsArray(it) ? cJSON_GetArraySize(it) : -1;
    if (n < 0) {
      sp__spec_ctx_err(c, "type", "must be an array of objects (got %s)", got);
      return 1;
    }
    if (n < f->n || n > f->nmax) {
      sp__spec_ctx_err(c, "items", "must have %d to %d entries (got %d)", f->n, f->nmax, n);
      return 1;
    }
    if (f->flags & SP__F_HEAP) {
      char **slot = (char **)a;
      sp__free(*slot);
      *slot = NULL;
      *(int64_t *)(base + f->aux) = 0;
      if (n > 0) {
        *slot = sp__calloc((size_t)n, f->stride);
        if (!*slot) {
          c->oom = 1;
          return 1;
        }
        for (int i = 0; i < n; i++)
          sp__spec_fill_defaults(f->sub, *slot + (size_t)i * f->stride);
      }
      *(int64_t *)(base + f->aux) = n;
    } else {
      *(int *)(base + f->aux) = n;
    }
    int bad = 0, i = 0;
    size_t len = c->plen;
    for (const cJSON *e = it->child; e; e = e->next, i++) {
      sp__spec_ctx_index(c, i);
      char *eb = sp__spec_elem(f, base, i);
      if (!cJSON_IsObject(e)) {
        char g[96];
        describe(e, g, sizeof g);
        sp__spec_ctx_err(c, "type", "must be an object (got %s)", g);
        bad = 1;
      } else {
        bad |= parse_object(c, f->sub, e, eb);
      }
      sp__spec_ctx_pop(c, len);
    }
    return bad;
  }
  default: return 1;
  }
}

/* Text of a condition for messages: `mode "shear"`, `salt null`. */
static void cond_text(const sp__field *f, char *buf, size_t n) {
  if (f->cond_val)
    snprintf(buf, n, "%s \"%s\"", f->cond_key, f->cond_val);
  else
    snprintf(buf, n, "%s null", f->cond_key);
}

/* Current value of the condition's sibling, for messages. */
static void cond_actual(const sp__field *tab, const sp__field *f, const char *base, char *buf,
                        size_t n) {
  int si = sp__spec_find(tab, f->cond_key);
  const sp__field *s = &tab[si];
  if (s->type == SP__T_OBJECT)
    snprintf(buf, n, "%s is an object", s->key);
  else
    snprintf(buf, n, "%s is \"%s\"", s->key,
             sp__spec_enum_name(s->enums, sp__spec_int_at(base, s->off))
                 ? sp__spec_enum_name(s->enums, sp__spec_int_at(base, s->off))
                 : "?");
}

/* Walk obj's members: unknown and duplicate keys, each known value (those
 * with a condition after their sibling), then missing required keys. */
static int parse_object(sp__spec_ctx *c, const sp__field *tab, const cJSON *obj, char *base) {
  enum { MAXF = 32 };
  const cJSON *items[MAXF] = {0};
  unsigned char bad[MAXF] = {0};
  int nf = 0, anybad = 0;
  while (tab[nf].type != SP__T_END)
    nf++;
  size_t len = c->plen;

  for (const cJSON *m = obj->child; m; m = m->next) {
    const char *key = m->string ? m->string : "";
    sp__spec_ctx_key(c, key);
    const sp__spec_tok *kt = sp__spec_text_key(c->aux, m);
    int i = kt && kt->nul ? -2 : sp__spec_find(tab, key);
    if (i == -2) {
      sp__spec_ctx_err(c, "nul", "key must not contain a NUL character (\\u0000)");
      anybad = 1;
    } else if (i < 0) {
      char allowed[256];
      size_t k = 0;
      allowed[0] = '\0';
      for (int j = 0; j < nf && k < sizeof allowed; j++) {
        int w = snprintf(allowed + k, sizeof allowed - k, "%s%s", j ? ", " : "", tab[j].key);
        if (w < 0) break;
        k += (size_t)w;
      }
      char k64[80];
      safe_text(k64, sizeof k64, key, 64);
      sp__spec_ctx_err(c, "unknown", "unknown key \"%s\" (allowed: %s)", k64, allowed);
      anybad = 1;
    } else if (items[i]) {
      sp__spec_ctx_err(c, "duplicate", "duplicate key \"%s\" (each key may appear once)", key);
      anybad = 1;
    } else {
      items[i] = m;
      if (!tab[i].cond_key && parse_value(c, &tab[i], m, base)) bad[i] = anybad = 1;
    }
    sp__spec_ctx_pop(c, len);
    if (c->oom) return 1;
  }

  for (int i = 0; i < nf; i++) {
    const sp__field *f = &tab[i];
    if (!f->cond_key) continue;
    int si = sp__spec_find(tab, f->cond_key);
    /* The condition is known unless its sibling failed or is missing. */
    int known = si >= 0 && !bad[si] && (items[si] || !(tab[si].flags & SP__F_REQUIRED));
    int holds = known ? sp__spec_cond(tab, f, base) : -1;
    sp__spec_ctx_key(c, f->key);
    char want[96], actual[96];
    cond_text(f, want, sizeof want);
    if (items[i]) {
      if (holds == 0 && (f->flags & SP__F_COND_ONLY)) {
        cond_actual(tab, f, base, actual, sizeof actual);
        sp__spec_ctx_err(c, "condition", "only allowed with %s (%s)", want, actual);
        bad[i] = anybad = 1;
      } else if (parse_value(c, f, items[i], base)) {
        bad[i] = anybad = 1;
      }
    } else if (holds == 1 && (f->flags & SP__F_COND_REQ)) {
      sp__spec_ctx_err(c, "required", "missing: required with %s", want);
      anybad = 1;
    }
    sp__spec_ctx_pop(c, len);
    if (c->oom) return 1;
  }

  for (int i = 0; i < nf; i++) {
    if (!(tab[i].flags & SP__F_REQUIRED) || items[i]) continue;
    sp__spec_ctx_key(c, tab[i].key);
    sp__spec_ctx_err(c, "required", "missing: required key \"%s\"", tab[i].key);
    sp__spec_ctx_pop(c, len);
    anybad = 1;
  }
  return anybad;
}
int sp_spec_parse(const char *json, size_t len, sp_params *out, sp_spec_errors *errs) {
  sp__spec_ctx c;
  memset(&c, 0, sizeof c);
  c.errs = errs;
  const int start = errs ? errs->count : 0;
  sp_params p = sp_params_default();
  sp__spec_text text;
  memset(&text, 0, sizeof text);
  cJSON *root = NULL;
  int malformed = 1;

  if (!json || len == 0) {
    sp__spec_ctx_err(&c, "parse", "invalid JSON at byte 0: the document is empty");
    goto done;
  }
  const char *end = NULL;
  root = cJSON_ParseWithLengthOpts(json, len, &end, 0);
  if (!root) {
    size_t off = end ? (size_t)(end - json) : 0;
    parse_error(&c, json, len, off, "invalid JSON");
    goto done;
  }
  size_t off = end ? (size_t)(end - json) : len;
  while (off < len &&
         (json[off] == ' ' || json[off] == '\t' || json[off] == '\n' || json[off] == '\r'))
    off++;
  if (off < len) {
    parse_error(&c, json, len, off, "invalid JSON: text after the document");
    goto done;
  }
  size_t bad_off = 0;
  const char *bad_what = NULL;
  int src = sp__spec_scan(json, off, &text, &bad_off, &bad_what);
  if (src == 1) {
    parse_error(&c, json, len, bad_off, bad_what);
    goto done;
  }
  if (!cJSON_IsObject(root)) {
    char got[96];
    describe(root, got, sizeof got);
    sp__spec_ctx_err(&c, "type", "the document must be a JSON object (got %s)", got);
    goto done;
  }
  malformed = 0;
  if (src == SP_OK) src = sp__spec_text_bind(&text, root);
  if (src == SP_ENOMEM) {
    c.oom = 1;
    goto done;
  }
  /* SP_ESTATE (texts and tree out of step) cannot happen for a text both
   * cJSON and the scan accepted; the texts are then simply not used. */
  c.aux = src == SP_OK ? &text : NULL;
  parse_object(&c, sp__spec_root, root, (char *)&p);
  if (c.oom) goto done;

  sp__spec_resolve(&p);
  unsigned skip = errs ? sp__spec_sections_of(errs, start) : (c.nerr ? SP__SEC_ALL : 0u);
  if (sp__spec_cross_check(&p, skip, errs, &c.nerr) != SP_OK) c.oom = 1;

done:
  cJSON_Delete(root);
  sp__spec_text_free(&text);
  const int rc = c.oom ? SP_ENOMEM : c.nerr == 0 ? SP_OK : malformed ? SP_EJSON : SP_EINVAL;
  if (rc == SP_OK && out) {
    *out = p;
  } else {
    sp_params_free(&p);
    if (out) *out = sp_params_default();
  }
  return rc;
}

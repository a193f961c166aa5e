/* spflow engine (spec): the strict scan of a job document and the texts of
 * its numbers and strings (see scan.h).
 *
 * Source: RFC 8259 (JSON: number grammar, strings, whitespace) and RFC 3629
 * (UTF-8: no overlong forms, no surrogates, nothing above U+10FFFF).
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "scan.h"

/* Length of the valid UTF-8 sequence at s (max n bytes), 0 if invalid
 * (overlong forms, surrogates and code points above U+10FFFF included). */
static size_t utf8_len(const unsigned char *s, size_t n) {
  unsigned c = s[0];
  if (c < 0x80) return 1;
  size_t k = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 ? 2 : 0;
  if (k == 0 || c > 0xF4 || k > n) return 0;
  for (size_t i = 1; i < k; i++)
    if ((s[i] & 0xC0) != 0x80) return 0;
  if (c == 0xE0 && s[1] < 0xA0) return 0;  /* overlong */
  if (c == 0xED && s[1] >= 0xA0) return 0; /* surrogate */
  if (c == 0xF0 && s[1] < 0x90) return 0;  /* overlong */
  if (c == 0xF4 && s[1] >= 0x90) return 0; /* > U+10FFFF */
  return k;
}

static int is_digit(char c) { return c >= '0' && c <= '9'; }

static int push(sp__spec_text *t, size_t off, size_t len, int str, int nul) {
  if (t->ntok == t->cap) {
    int64_t cap = t->cap ? 2 * t->cap : 64;
    sp__spec_tok *n = sp__realloc(t->tok, (size_t)cap * sizeof *n);
    if (!n) return 1;
    t->tok = n;
    t->cap = cap;
  }
  t->tok[t->ntok++] = (sp__spec_tok){off, len, (unsigned char)str, (unsigned char)nul};
  return 0;
}

int sp__spec_scan(const char *s, size_t len, sp__spec_text *t, size_t *off, const char **what) {
  size_t i = 0;
  t->s = s;
  while (i < len) {
    const unsigned char c = (unsigned char)s[i];
    if (c >= 0x80) {
      size_t k = utf8_len((const unsigned char *)s + i, len - i);
      if (!k) {
        *off = i, *what = "invalid UTF-8";
        return 1;
      }
      i += k;
    } else if (c == '"') {
      const size_t start = i;
      int nul = 0;
      for (i++; i < len && s[i] != '"'; i++) {
        if ((unsigned char)s[i] < 0x20) {
          *off = i, *what = "invalid JSON: control character in a string (escape it)";
          return 1;
        }
        if ((unsigned char)s[i] >= 0x80) {
          size_t k = utf8_len((const unsigned char *)s + i, len - i);
          if (!k) {
            *off = i, *what = "invalid UTF-8";
            return 1;
          }
          i += k - 1;
        } else if (s[i] == '\\') {
          i++;
          if (i + 4 < len && !memcmp(s + i, "u0000", 5)) nul = 1;
        }
      }
      i++;
      if (push(t, start, i - start, 1, nul)) return SP_ENOMEM;
    } else if (c == '-' || is_digit((char)c)) {
      const size_t start = i;
      if (s[i] == '-') i++;
      if (i < len && s[i] == '0') {
        i++;
      } else if (i < len && is_digit(s[i])) {
        while (i < len && is_digit(s[i]))
          i++;
      } else {
        *off = start, *what = "invalid JSON number: a digit must follow '-'";
        return 1;
      }
      if (i < len && is_digit(s[i])) {
        *off = start, *what = "invalid JSON number: leading zero";
        return 1;
      }
      if (i < len && s[i] == '.') {
        i++;
        if (!(i < len && is_digit(s[i]))) {
          *off = start, *what = "invalid JSON number: a digit must follow '.'";
          return 1;
        }
        while (i < len && is_digit(s[i]))
          i++;
      }
      if (i < len && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        if (i < len && (s[i] == '+' || s[i] == '-')) i++;
        if (!(i < len && is_digit(s[i]))) {
          *off = start, *what = "invalid JSON number: a digit must follow the exponent";
          return 1;
        }
        while (i < len && is_digit(s[i]))
          i++;
      }
      if (push(t, start, i - start, 0, 0)) return SP_ENOMEM;
    } else if (c <= 0x20 && c != ' ' && c != '\t' && c != '\n' && c != '\r') {
      *off = i, *what = "invalid JSON: control character outside a string";
      return 1;
    } else {
      i++;
    }
  }
  return 0;
}

/* Depth-first over the tree in document order: a member's key token, then
 * its value's tokens. */
static int bind_walk(sp__spec_text *t, const cJSON *it, int has_key, int64_t *k) {
  sp__spec_bind b = {it, -1, -1};
  if (has_key) {
    if (*k >= t->ntok || !t->tok[*k].str) return SP_ESTATE;
    b.key = (*k)++;
  }
  if (cJSON_IsNumber(it) || cJSON_IsString(it)) {
    if (*k >= t->ntok || t->tok[*k].str != (cJSON_IsString(it) ? 1 : 0)) return SP_ESTATE;
    b.val = (*k)++;
  }
  if (b.key >= 0 || b.val >= 0) t->bind[t->nbind++] = b;
  if (cJSON_IsArray(it) || cJSON_IsObject(it)) {
    for (const cJSON *c = it->child; c; c = c->next) {
      int rc = bind_walk(t, c, cJSON_IsObject(it), k);
      if (rc) return rc;
    }
  }
  return SP_OK;
}

static int cmp_bind(const void *a, const void *b) {
  const uintptr_t x = (uintptr_t)((const sp__spec_bind *)a)->item;
  const uintptr_t y = (uintptr_t)((const sp__spec_bind *)b)->item;
  return x < y ? -1 : x > y;
}

int sp__spec_text_bind(sp__spec_text *t, const cJSON *root) {
  t->bind = sp__malloc(((size_t)t->ntok + 1) * sizeof *t->bind);
  if (!t->bind) return SP_ENOMEM;
  t->nbind = 0;
  int64_t k = 0;
  int rc = bind_walk(t, root, 0, &k);
  if (rc == SP_OK && k != t->ntok) rc = SP_ESTATE;
  if (rc) return rc;
  qsort(t->bind, (size_t)t->nbind, sizeof *t->bind, cmp_bind);
  return SP_OK;
}

static const sp__spec_bind *find_bind(const sp__spec_text *t, const cJSON *item) {
  if (!t || !t->bind) return NULL;
  const sp__spec_bind key = {item, -1, -1};
  return bsearch(&key, t->bind, (size_t)t->nbind, sizeof key, cmp_bind);
}

const sp__spec_tok *sp__spec_text_value(const sp__spec_text *t, const cJSON *item) {
  const sp__spec_bind *b = find_bind(t, item);
  return b && b->val >= 0 ? &t->tok[b->val] : NULL;
}

const sp__spec_tok *sp__spec_text_key(const sp__spec_text *t, const cJSON *item) {
  const sp__spec_bind *b = find_bind(t, item);
  return b && b->key >= 0 ? &t->tok[b->key] : NULL;
}

void sp__spec_text_free(sp__spec_text *t) {
  sp__free(t->tok);
  sp__free(t->bind);
  memset(t, 0, sizeof *t);
}

/* The number is d_0 d_1 ... d_{n-1} x 10^(e - nf) with the digits of its
 * integer and fraction parts (nf of them after the point).  It is whole
 * when no nonzero digit sits right of the point after the shift, and it
 * exceeds 2^53 = 9007199254740992 (16 digits) when its integer part has
 * more digits, or as many and compares greater. */
int sp__spec_number_class(const char *s, size_t len) {
  static const char two53[] = "9007199254740992";
  size_t i = 0;
  if (i < len && s[i] == '-') i++;
  const char *ip = s + i;
  size_t ni = 0, nf = 0;
  while (i < len && is_digit(s[i]))
    i++, ni++;
  const char *fp = s + i + 1;
  if (i < len && s[i] == '.') {
    i++;
    while (i < len && is_digit(s[i]))
      i++, nf++;
  }
  long e = 0;
  if (i < len && (s[i] == 'e' || s[i] == 'E')) {
    i++;
    int neg = 0;
    if (i < len && (s[i] == '+' || s[i] == '-')) neg = s[i++] == '-';
    while (i < len && is_digit(s[i])) {
      if (e < 1000000) e = 10 * e + (s[i] - '0');
      i++;
    }
    if (neg) e = -e;
  }
  const size_t n = ni + nf;
#define DIGIT(k) ((k) < ni ? ip[(k)] : fp[(k)-ni])
  size_t first = 0, last = n;
  while (first < n && DIGIT(first) == '0')
    first++;
  if (first == n) return SP__NUM_WHOLE; /* zero */
  while (DIGIT(last - 1) == '0')
    last--;
  /* place of digit k: 10^(e + ni - 1 - k) */
  if (e + (long)ni - 1 - (long)(last - 1) < 0) return SP__NUM_FRACTION;
  const long m = e + (long)ni - (long)first; /* digits of the integer */
  if (m != 16) return m > 16 ? SP__NUM_BEYOND_2_53 : SP__NUM_WHOLE;
  for (long k = 0; k < 16; k++) {
    const size_t at = first + (size_t)k;
    const char d = at < last ? DIGIT(at) : '0';
    if (d != two53[k]) return d > two53[k] ? SP__NUM_BEYOND_2_53 : SP__NUM_WHOLE;
  }
#undef DIGIT
  return SP__NUM_WHOLE;
}

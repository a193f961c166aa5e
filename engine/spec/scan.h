/* spflow engine, spec layer 7: the strict scan of a job document's text.
 *
 * cJSON builds the tree but accepts more than RFC 8259 and keeps no text:
 * it rounds every number to a double (9007199254740993 -> 2^53) and ends a
 * string at an escaped NUL ("a\u0000b" -> "a").  The scan rejects what
 * JSON does not allow and records, in document order, the text of every
 * number and string (keys included); sp__spec_text_bind then pairs those
 * texts with the cJSON items (the tree keeps document order), so the
 * parser can judge an integer by its digits and refuse a NUL with an
 * error naming the field.
 */
#ifndef SPFLOW_SPEC_SCAN_H
#define SPFLOW_SPEC_SCAN_H

#include <stddef.h>
#include <stdint.h>

#include <cjson/cJSON.h>

#include "check.h"

typedef struct sp__spec_tok {
  size_t off, len;   /* the token's bytes in the text (a string with its quotes) */
  unsigned char str; /* 1 string, 0 number */
  unsigned char nul; /* string with an escaped NUL (\u0000) */
} sp__spec_tok;

typedef struct sp__spec_bind {
  const cJSON *item;
  int64_t key, val; /* token indices of the item's key and number/string value, -1 if none */
} sp__spec_bind;

typedef struct sp__spec_text {
  const char *s;
  sp__spec_tok *tok;
  int64_t ntok, cap;
  sp__spec_bind *bind; /* sorted by item address */
  int64_t nbind;
} sp__spec_text;

/* Scan s[0..len).  SP_OK; 1 with *off and *what describing the first
 * violation of RFC 8259 that cJSON lets through (numbers such as 01, 1. or
 * 1.e5, raw control characters in strings, whitespace other than space,
 * tab, CR and LF, invalid UTF-8); or SP_ENOMEM.  Run on a text cJSON
 * accepted, with t zero-initialised. */
int sp__spec_scan(const char *s, size_t len, sp__spec_text *t, size_t *off, const char **what);
/* Pair the tokens with the items of root (the tree cJSON built from the
 * same text).  SP_OK, SP_ENOMEM, or SP_ESTATE if they do not line up. */
int sp__spec_text_bind(sp__spec_text *t, const cJSON *root);
/* The value token / key token of item, NULL if none. */
const sp__spec_tok *sp__spec_text_value(const sp__spec_text *t, const cJSON *item);
const sp__spec_tok *sp__spec_text_key(const sp__spec_text *t, const cJSON *item);
void sp__spec_text_free(sp__spec_text *t);

/* What the digits of a JSON number say about it as an integer. */
enum { SP__NUM_WHOLE = 0, SP__NUM_FRACTION = 1, SP__NUM_BEYOND_2_53 = 2 };
int sp__spec_number_class(const char *s, size_t len);

#endif

/* spflow engine, spec layer 1 (of engine/spec): the descriptor table of the
 * job document and the accessors that walk it.
 *
 * Source: docs/job-spec.md (schema spflow/job/1).  One table of sp__field
 * entries describes every key of the document: its JSON type, where it
 * lives in sp_params (offsetof), its bounds, default, requiredness, the
 * condition under which it is allowed, whether a resume may change it, and
 * its documentation.  Every other spec file walks this table: the defaults
 * and struct operations (params.c), the per-field checks (check.c), the
 * parser (parse.c), the resolved echo and the JSON Schema (json.c).
 *
 * Layers of engine/spec, each including only the headers below it (checked
 * by tests/spec/layers.sh; engine/spec cannot include the simulation at
 * all, its include path holds only include/, engine/base and engine/spec):
 *   table.h   field.c table.c   the table and its accessors
 *   ctx.h     ctx.c             JSON Pointer + error list of a walk
 *   ops.h     params.c          defaults, copy, resolve, equality, resume rule
 *   derived.h derived.c         derived quantities (dt, volume fraction, ...)
 *   rules.h   rules.c           cross-field rules
 *   check.h   check.c           per-field checks, sp_params_validate
 *   scan.h    scan.c            strict RFC 8259 scan, number and string texts
 *             parse.c           sp_spec_parse (cJSON tree -> sp_params)
 *             json.c            sp_spec_to_json, sp_spec_schema
 * and spec.h, the one header the rest of the engine includes.
 */
#ifndef SPFLOW_SPEC_TABLE_H
#define SPFLOW_SPEC_TABLE_H

#include <stddef.h>
#include <stdint.h>

#include "base.h"

/* JSON-level kind of an entry. */
typedef enum sp__ftype {
  SP__T_END = 0, /* table terminator */
  SP__T_OBJECT,  /* nested object; children in .sub (same base) */
  SP__T_ARRAY,   /* array of objects; elements of .stride bytes, children relative to one element */
  SP__T_INT,     /* whole JSON number, |v| <= 2^53 */
  SP__T_NUMBER,  /* finite JSON number */
  SP__T_BOOL,
  SP__T_ENUM,   /* string from .enums, stored as its value */
  SP__T_STRING, /* string of at most .n bytes, stored in a char array */
  SP__T_CONST,  /* string that must equal .enums[0].name; not stored */
  SP__T_VEC,    /* array of exactly .n scalars of kind .elem */
  SP__T_FLAGS,  /* array of distinct strings from .enums, stored as the OR of their values */
  SP__T_DT,     /* "auto" or a number; .aux is the int flag "auto" */
  SP__T_IGNORE  /* accepted object, not stored (the echoed "derived") */
} sp__ftype;

/* Storage of a scalar (or of each element of a VEC). */
typedef enum sp__store { SP__S_NONE = 0, SP__S_INT, SP__S_I64, SP__S_U64, SP__S_DBL } sp__store;

/* Bound flags. */
enum {
  SP__B_LO = 1u << 0,      /* has a lower bound */
  SP__B_LO_OPEN = 1u << 1, /* ... which is exclusive */
  SP__B_HI = 1u << 2,
  SP__B_HI_OPEN = 1u << 3,
  SP__B_EVEN = 1u << 4 /* integer must be even */
};
typedef struct sp__bound {
  double lo, hi;
  unsigned flags;
} sp__bound;

/* Enum value flags. */
enum { SP__EV_ELECTROLYTE = 1u << 0 /* output.fields entries only valid in mode electrolyte */ };
typedef struct sp__enumval {
  const char *name; /* NULL terminates the list */
  int value;
  unsigned flags;
} sp__enumval;

/* Entry flags. */
enum {
  SP__F_REQUIRED = 1u << 0, /* key must be present */
  SP__F_NULLABLE = 1u << 1, /* OBJECT may be null (presence flag 0) */
  SP__F_PRESENCE = 1u << 2, /* OBJECT: int at .aux is 1 when present, 0 when absent/null */
  SP__F_HEAP =
      1u << 3, /* ARRAY: .off is a pointer to sp__malloc'ed elements, .aux an int64 count */
  SP__F_COND_REQ = 1u << 4,  /* required when the condition holds */
  SP__F_COND_ONLY = 1u << 5, /* allowed only when the condition holds */
  SP__F_PER_ELEM = 1u << 6,  /* VEC: .b[i] bounds element i (else .b[0] for all) */
  SP__F_RESOLVED =
      1u << 7,           /* default depends on other fields (.dflt_doc); resolved after parsing */
  SP__F_RESUME = 1u << 8 /* a resume may change it (steps, output, name): not compared */
};

typedef struct sp__field {
  const char *key;
  int type;       /* sp__ftype */
  int elem;       /* VEC: element kind (SP__T_INT, SP__T_NUMBER or SP__T_BOOL) */
  int store;      /* sp__store of the scalar / elements */
  size_t off;     /* offset from the base (sp_params, or the array element) */
  size_t aux;     /* DT: auto flag; ARRAY: count (int for inline, int64 for heap); PRESENCE: flag */
  int n;          /* VEC: length; STRING: max bytes; ARRAY: min items */
  int nmax;       /* ARRAY: max items */
  size_t stride;  /* ARRAY: element size */
  sp__bound b[3]; /* bounds (b[0], or per element with SP__F_PER_ELEM) */
  double dflt[3]; /* default scalar / VEC elements / FLAGS mask / ENUM value */
  const sp__enumval *enums;    /* ENUM, FLAGS, CONST */
  const struct sp__field *sub; /* OBJECT, ARRAY: child table */
  const char *cond_key;        /* condition: sibling key ... */
  const char *cond_val;        /* ... has this enum value (NULL: the sibling object is null) */
  unsigned flags;              /* SP__F_* */
  const char *dflt_doc;        /* SP__F_RESOLVED: the default in words */
  const char *doc;             /* description [units] */
} sp__field;

/* The root table (keys of the top level) and the "derived" table (base
 * sp_derived, NUMBER/VEC entries only). */
extern const sp__field sp__spec_root[];
extern const sp__field sp__spec_derived[];

#define SP__SCHEMA_ID "spflow/job/1"
/* Largest integer magnitude accepted (exactly representable as a double). */
#define SP__INT_MAX_EXACT 9007199254740992.0

/* The int at byte offset off of base (enum values, flags, presence, counts). */
static inline int sp__spec_int_at(const char *base, size_t off) {
  return *(const int *)(base + off);
}
/* Look up key in a table; -1 if absent. */
int sp__spec_find(const sp__field *tab, const char *key);
/* Whether f's condition holds for the object at base (1), fails (0); 1 when
 * f has no condition. */
int sp__spec_cond(const sp__field *tab, const sp__field *f, const char *base);
/* Scalar access by storage kind, and the size of one scalar. */
double sp__spec_get(const void *addr, int store);
void sp__spec_set(void *addr, int store, double v);
size_t sp__spec_store_size(int store);
/* Element count and element base of an ARRAY entry at base. */
int64_t sp__spec_count(const sp__field *f, const char *base);
char *sp__spec_elem(const sp__field *f, char *base, int64_t i);
/* Name of the enum value v, NULL if none; the entry named name, NULL if none. */
const char *sp__spec_enum_name(const sp__enumval *e, int v);
const sp__enumval *sp__spec_enum_find(const sp__enumval *e, const char *name);
/* "\"a\", \"b\"": the names of an enum list, for messages. */
void sp__spec_enum_list(const sp__enumval *e, char *buf, size_t n);
/* "a number > 0", "an even integer in [8, 1024]": the rule of kind
 * (SP__T_INT or SP__T_NUMBER) with bound b. */
void sp__spec_rule_text(int kind, const sp__bound *b, char *buf, size_t n);
/* Whether v satisfies b; the bound of element i of a VEC entry. */
int sp__spec_in_bounds(const sp__bound *b, double v);
const sp__bound *sp__spec_elem_bound(const sp__field *f, int i);
/* The shortest "%.*g" text (15..17 digits) that reads back to v exactly. */
void sp__spec_fmt_double(double v, char *buf, size_t n);

#endif

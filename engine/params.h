/* spflow engine: the descriptor table of the job document (private to
 * params*.c).
 *
 * Source: shared design job-spec.md (schema spflow/job/1) and style.md
 * rules 16-19.  One table of sp__field entries describes every key of the
 * document: its JSON type, where it lives in sp_params (offsetof), its
 * bounds, default, requiredness, the condition under which it is allowed
 * and its documentation.  params.c walks the table to fill defaults, parse
 * and check; params_json.c walks it to write the resolved spec and the
 * JSON Schema; params_check.c holds the cross-field rules and the derived
 * quantities.
 */
#ifndef SPFLOW_PARAMS_H
#define SPFLOW_PARAMS_H

#include <stddef.h>
#include <stdint.h>

#include "sp_internal.h"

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
  SP__F_RESOLVED = 1u << 7 /* default depends on other fields (.dflt_doc); resolved after parsing */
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

/* ---- params.c: table walkers -------------------------------------------- */
/* Look up key in a table; -1 if absent. */
int sp__field_find(const sp__field *tab, const char *key);
/* Whether f's condition holds for the object at base (1), fails (0); 1 when
 * f has no condition. */
int sp__field_cond(const sp__field *tab, const sp__field *f, const char *base);
/* Scalar access by storage kind. */
double sp__field_get(const void *addr, int store);
void sp__field_set(void *addr, int store, double v);
/* Element count and element base of an ARRAY entry at base. */
int64_t sp__array_count(const sp__field *f, const char *base);
char *sp__array_elem(const sp__field *f, char *base, int64_t i);
/* Name of the enum value v, NULL if none. */
const char *sp__enum_name(const sp__enumval *e, int v);
/* "a number > 0", "an even integer in [8, 1024]": the rule of kind
 * (SP__T_INT or SP__T_NUMBER) with bound b. */
void sp__field_rule(int kind, const sp__bound *b, char *buf, size_t n);
/* The shortest "%.*g" text (15..17 digits) that reads back to v exactly. */
void sp__fmt_double(double v, char *buf, size_t n);

/* Write the table defaults of tab into the struct at base. */
void sp__fill_defaults(const sp__field *tab, char *base);
/* Fill optional-field defaults that depend on other fields (output.every,
 * checkpoint_every, species radius, fix_cell y in mode shear). */
void sp__params_resolve(sp_params *p);

/* Field-by-field equality over the table; on a difference returns 0 and
 * writes the JSON Pointer of the first differing field into where. */
int sp__params_equal(const sp_params *a, const sp_params *b, char *where, size_t n);

/* ---- params_check.c ------------------------------------------------------- */
/* Section bits for skipping cross checks whose inputs already had errors. */
enum {
  SP__SEC_MODE = 1u << 0,
  SP__SEC_MESH = 1u << 1,
  SP__SEC_FLUID = 1u << 2,
  SP__SEC_SHEAR = 1u << 3,
  SP__SEC_ELECTROLYTE = 1u << 4,
  SP__SEC_PARTICLES = 1u << 5,
  SP__SEC_GRAVITY = 1u << 6,
  SP__SEC_TIME = 1u << 7,
  SP__SEC_STEPS = 1u << 8,
  SP__SEC_OUTPUT = 1u << 9,
  SP__SEC_OTHER = 1u << 10,
  SP__SEC_ALL = (1u << 11) - 1
};
/* Sections named by the errors items[from..count) of e. */
unsigned sp__sections_of(const sp_spec_errors *e, int from);
/* Cross-field rules on a resolved p, skipping those that read a section in
 * `skip`.  Adds to errs; *nerr counts the errors added (errs may be NULL).
 * Returns SP_OK or SP_ENOMEM. */
int sp__params_cross_check(const sp_params *p, unsigned skip, sp_spec_errors *errs, int *nerr);

/* ---- params_json.c -------------------------------------------------------- */
/* Growable text buffer with a small pretty-printing JSON writer. */
typedef struct sp__jw {
  char *buf;
  size_t len, cap;
  int oom;
  int depth;
  int after_key; /* a key was just written: the next value needs no separator */
  int count[48]; /* items written in the container at each depth */
  int inl[48];   /* container at each depth is written on one line */
} sp__jw;
void sp__jw_raw(sp__jw *w, const char *s, size_t n);
void sp__jw_str(sp__jw *w, const char *s); /* quoted, escaped */

#endif

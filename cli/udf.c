/* UDF reader (see udf.h): a tokenizer, the definition and data parsers, and
 * the binding of data values to definitions.  Written from OCTA's published
 * format as KAPSEL's manual and seed paper describe it (§3.3, §4.4). */
#include "udf.h"

#include <ctype.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { K_PRIM_NUM, K_PRIM_STR, K_SELECT, K_STRUCT, K_CLASS };

typedef struct udf_type udf_type;
typedef struct udf_field {
  char name[128];
  int array;
  udf_type *type;
} udf_field;
struct udf_type {
  int kind;
  char cls[128];
  udf_field *fields;
  int n, cap;
};

enum { V_NUM, V_STR, V_LIST, V_ARR };
typedef struct udf_val {
  int kind;
  double num;
  char *str;
  struct udf_val **items;
  int n, cap;
} udf_val;

typedef struct udf_ctx {
  udf_type top;     /* every top-level definition, as one struct */
  udf_type classes; /* class definitions, as fields named by the class */
  cJSON *out;
  char *msg;
  size_t msgn;
  int failed;
  int depth;
} udf_ctx;

typedef struct lexer {
  const char *s, *path;
  size_t i, n;
  int line;
  udf_ctx *cx;
} lexer;

static void fail(lexer *L, const char *fmt, ...) {
  if (L->cx->failed) return;
  L->cx->failed = 1;
  char m[300];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(m, sizeof m, fmt, ap);
  va_end(ap);
  snprintf(L->cx->msg, L->cx->msgn, "%s:%d: %s", L->path, L->line, m);
}

/* ---- tokens ----------------------------------------------------------------- */
enum { T_EOF, T_PUNCT, T_STR, T_NUM, T_IDENT, T_CMD };
typedef struct token {
  int kind;
  char c;         /* T_PUNCT: { } [ ] : */
  char text[512]; /* T_STR, T_IDENT, T_CMD (the word after \), T_NUM */
} token;

static void skip_space(lexer *L) {
  while (L->i < L->n) {
    char c = L->s[L->i];
    if (c == '\n') L->line++;
    if (isspace((unsigned char)c) || c == ',' || c == ';') {
      L->i++;
    } else if (c == '/' && L->i + 1 < L->n && L->s[L->i + 1] == '/') {
      while (L->i < L->n && L->s[L->i] != '\n')
        L->i++;
    } else {
      break;
    }
  }
}

static token next(lexer *L) {
  token t = {T_EOF, 0, ""};
  skip_space(L);
  if (L->i >= L->n) return t;
  char c = L->s[L->i];
  size_t k = 0;
  if (strchr("{}[]:", c)) {
    t.kind = T_PUNCT;
    t.c = c;
    L->i++;
  } else if (c == '"' || c == '\'') {
    t.kind = T_STR;
    L->i++;
    while (L->i < L->n && L->s[L->i] != c) {
      if (L->s[L->i] == '\n') L->line++;
      if (k + 1 < sizeof t.text) t.text[k++] = L->s[L->i];
      L->i++;
    }
    if (L->i >= L->n) fail(L, "unterminated string");
    L->i++;
  } else if (c == '\\') {
    t.kind = T_CMD;
    L->i++;
    while (L->i < L->n && isalpha((unsigned char)L->s[L->i]) && k + 1 < sizeof t.text)
      t.text[k++] = L->s[L->i++];
  } else if (isdigit((unsigned char)c) || c == '-' || c == '+' || c == '.') {
    t.kind = T_NUM;
    while (L->i < L->n && (isalnum((unsigned char)L->s[L->i]) || strchr("+-.", L->s[L->i])) &&
           k + 1 < sizeof t.text)
      t.text[k++] = L->s[L->i++];
  } else if (isalpha((unsigned char)c) || c == '_') {
    t.kind = T_IDENT;
    while (L->i < L->n && (isalnum((unsigned char)L->s[L->i]) || L->s[L->i] == '_') &&
           k + 1 < sizeof t.text)
      t.text[k++] = L->s[L->i++];
  } else {
    fail(L, "unexpected character '%c'", c);
    L->i = L->n;
  }
  t.text[k] = 0;
  return t;
}

static token peek(lexer *L) {
  lexer save = *L;
  token t = next(L);
  int failed = L->cx->failed;
  *L = save;
  L->cx->failed = failed;
  return t;
}

static int is_punct(const token *t, char c) { return t->kind == T_PUNCT && t->c == c; }

static int expect(lexer *L, char c) {
  token t = next(L);
  if (!is_punct(&t, c)) {
    fail(L, "expected '%c'", c);
    return -1;
  }
  return 0;
}

/* ---- definitions --------------------------------------------------------------- */
static udf_field *add_field(udf_type *s, const char *name) {
  for (int i = 0; i < s->n; i++) /* a redefinition replaces the earlier one */
    if (!strcmp(s->fields[i].name, name)) return &s->fields[i];
  if (s->n == s->cap) {
    int cap = s->cap ? 2 * s->cap : 8;
    udf_field *nf = realloc(s->fields, (size_t)cap * sizeof *nf);
    if (!nf) return NULL;
    s->fields = nf;
    s->cap = cap;
  }
  udf_field *f = &s->fields[s->n++];
  memset(f, 0, sizeof *f);
  snprintf(f->name, sizeof f->name, "%.127s", name);
  return f;
}

static void free_type(udf_type *t) {
  if (!t) return;
  for (int i = 0; i < t->n; i++) {
    free_type(t->fields[i].type);
    free(t->fields[i].type);
  }
  free(t->fields);
}

static udf_type *parse_type(lexer *L);

/* fields up to the closing brace (or the end of a def section) */
static void parse_fields(lexer *L, udf_type *s, int braced) {
  for (;;) {
    token t = peek(L);
    if (L->cx->failed || t.kind == T_EOF || t.kind == T_CMD) {
      if (braced) fail(L, "missing '}'");
      return;
    }
    if (is_punct(&t, '}')) {
      if (braced)
        next(L);
      else
        fail(L, "unexpected '}'");
      return;
    }
    t = next(L);
    if (t.kind != T_IDENT) {
      fail(L, "expected a field name");
      return;
    }
    int is_class = !braced && !strcmp(t.text, "class") && peek(L).kind == T_IDENT;
    if (is_class) t = next(L);
    int array = 0;
    if (is_punct((token[]){peek(L)}, '[')) {
      next(L);
      if (expect(L, ']')) return;
      array = 1;
    }
    if (expect(L, ':')) return;
    udf_type *ty = parse_type(L);
    if (!ty) return;
    udf_field *f = add_field(is_class ? &L->cx->classes : s, t.text);
    if (!f) {
      free_type(ty);
      free(ty);
      fail(L, "out of memory");
      return;
    }
    free_type(f->type);
    free(f->type);
    f->type = ty;
    f->array = array;
  }
}

static udf_type *parse_type(lexer *L) {
  udf_type *ty = calloc(1, sizeof *ty);
  if (!ty) return fail(L, "out of memory"), NULL;
  token t = next(L);
  if (is_punct(&t, '{')) {
    ty->kind = K_STRUCT;
    parse_fields(L, ty, 1);
  } else if (t.kind == T_IDENT && !strcmp(t.text, "select")) {
    ty->kind = K_SELECT;
    if (expect(L, '{') == 0)
      for (token o = next(L); !is_punct(&o, '}') && !L->cx->failed; o = next(L))
        if (o.kind != T_STR && o.kind != T_IDENT) fail(L, "bad select option");
  } else if (t.kind == T_IDENT) {
    const char *num[] = {"int", "float", "double", "bool"};
    ty->kind = K_CLASS;
    for (size_t i = 0; i < sizeof num / sizeof num[0]; i++)
      if (!strcmp(t.text, num[i])) ty->kind = K_PRIM_NUM;
    if (!strcmp(t.text, "string")) ty->kind = K_PRIM_STR;
    snprintf(ty->cls, sizeof ty->cls, "%.127s", t.text);
  } else {
    fail(L, "expected a type");
  }
  if (is_punct((token[]){peek(L)}, '[')) { /* a unit, free text: [L*tau^-2] */
    next(L);
    while (L->i < L->n && L->s[L->i] != ']' && L->s[L->i] != '\n')
      L->i++;
    if (L->i < L->n && L->s[L->i] == ']')
      L->i++;
    else
      fail(L, "unterminated unit");
  }
  if (peek(L).kind == T_STR) next(L); /* the description */
  if (L->cx->failed) {
    free_type(ty);
    free(ty);
    return NULL;
  }
  return ty;
}

/* ---- data -------------------------------------------------------------------- */
static void free_val(udf_val *v) {
  if (!v) return;
  for (int i = 0; i < v->n; i++)
    free_val(v->items[i]);
  free(v->items);
  free(v->str);
  free(v);
}

static udf_val *parse_val(lexer *L) {
  if (++L->cx->depth > 64) return fail(L, "values nested too deeply"), NULL;
  udf_val *v = calloc(1, sizeof *v);
  token t = next(L);
  if (!v) {
    fail(L, "out of memory");
  } else if (t.kind == T_NUM) {
    char *end;
    errno = 0;
    v->num = strtod(t.text, &end);
    if (*end || errno) fail(L, "bad number '%s'", t.text);
  } else if (t.kind == T_STR || t.kind == T_IDENT) {
    v->kind = V_STR;
    v->str = strdup(t.text);
  } else if (is_punct(&t, '{') || is_punct(&t, '[')) {
    char close = t.c == '{' ? '}' : ']';
    v->kind = t.c == '{' ? V_LIST : V_ARR;
    for (;;) {
      token p = peek(L);
      if (is_punct(&p, close)) {
        next(L);
        break;
      }
      if (p.kind == T_EOF || p.kind == T_CMD || L->cx->failed) {
        fail(L, "missing '%c'", close);
        break;
      }
      udf_val *item = parse_val(L);
      if (!item) break;
      if (v->n == v->cap) {
        int cap = v->cap ? 2 * v->cap : 8;
        udf_val **ni = realloc(v->items, (size_t)cap * sizeof *ni);
        if (!ni) {
          free_val(item);
          fail(L, "out of memory");
          break;
        }
        v->items = ni;
        v->cap = cap;
      }
      v->items[v->n++] = item;
    }
  } else {
    fail(L, "expected a value");
  }
  L->cx->depth--;
  if (L->cx->failed) {
    free_val(v);
    return NULL;
  }
  return v;
}

static const udf_type *find_class(udf_ctx *cx, const char *name) {
  for (int i = 0; i < cx->classes.n; i++)
    if (!strcmp(cx->classes.fields[i].name, name)) return cx->classes.fields[i].type;
  return NULL;
}

/* A value without a definition: numbers, strings, lists as arrays. */
static cJSON *raw(const udf_val *v) {
  if (v->kind == V_NUM) return cJSON_CreateNumber(v->num);
  if (v->kind == V_STR) return cJSON_CreateString(v->str);
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; i < v->n; i++)
    cJSON_AddItemToArray(a, raw(v->items[i]));
  return a;
}

static cJSON *bind(udf_ctx *cx, const udf_type *ty, int array, const udf_val *v, int depth) {
  if (!ty || depth > 32) return raw(v);
  if (array) {
    cJSON *a = cJSON_CreateArray();
    if (v->kind == V_ARR || v->kind == V_LIST)
      for (int i = 0; i < v->n; i++)
        cJSON_AddItemToArray(a, bind(cx, ty, 0, v->items[i], depth + 1));
    return a;
  }
  if (ty->kind == K_CLASS) {
    const udf_type *c = find_class(cx, ty->cls);
    return c ? bind(cx, c, 0, v, depth + 1) : raw(v);
  }
  if (ty->kind != K_STRUCT || v->kind != V_LIST) return raw(v);
  cJSON *o = cJSON_CreateObject();
  for (int i = 0; i < ty->n && i < v->n; i++)
    cJSON_AddItemToObject(
        o, ty->fields[i].name,
        bind(cx, ty->fields[i].type, ty->fields[i].array, v->items[i], depth + 1));
  return o;
}

static void parse_data(lexer *L) {
  for (;;) {
    token t = peek(L);
    if (L->cx->failed || t.kind == T_EOF || t.kind == T_CMD) return;
    t = next(L);
    if (t.kind != T_IDENT) {
      fail(L, "expected a data name");
      return;
    }
    if (expect(L, ':')) return;
    udf_val *v = parse_val(L);
    if (!v) return;
    const udf_field *f = NULL;
    for (int i = 0; i < L->cx->top.n; i++)
      if (!strcmp(L->cx->top.fields[i].name, t.text)) f = &L->cx->top.fields[i];
    cJSON *j = f ? bind(L->cx, f->type, f->array, v, 0) : raw(v);
    cJSON_DeleteItemFromObjectCaseSensitive(L->cx->out, t.text);
    cJSON_AddItemToObject(L->cx->out, t.text, j);
    free_val(v);
  }
}

/* ---- files and sections ---------------------------------------------------------------- */
static void read_file(udf_ctx *cx, const char *path);

static void skip_to_end(lexer *L, const char *section) {
  for (;;) {
    token t = next(L);
    if (t.kind == T_EOF) {
      fail(L, "missing \\end{%s}", section);
      return;
    }
    if (t.kind == T_CMD && !strcmp(t.text, "end")) {
      expect(L, '{');
      token s = next(L);
      expect(L, '}');
      if (!strcmp(s.text, section)) return;
    }
  }
}

static void run(lexer *L) {
  while (!L->cx->failed) {
    token t = next(L);
    if (t.kind == T_EOF) return;
    if (t.kind != T_CMD) {
      fail(L, "expected \\begin, \\end or \\include");
      return;
    }
    if (expect(L, '{')) return;
    token arg = next(L);
    if (expect(L, '}')) return;
    if (!strcmp(t.text, "include")) {
      char inc[4096];
      const char *slash = strrchr(L->path, '/');
      if (arg.text[0] == '/' || !slash)
        snprintf(inc, sizeof inc, "%s", arg.text);
      else
        snprintf(inc, sizeof inc, "%.*s/%s", (int)(slash - L->path), L->path, arg.text);
      read_file(L->cx, inc);
    } else if (!strcmp(t.text, "begin")) {
      if (!strcmp(arg.text, "def") || !strcmp(arg.text, "global_def")) {
        parse_fields(L, &L->cx->top, 0);
      } else if (!strcmp(arg.text, "data")) {
        parse_data(L);
      } else {
        skip_to_end(L, arg.text); /* header, unit, ... */
        continue;
      }
      if (L->cx->failed) return;
      token e = next(L);
      if (e.kind != T_CMD || strcmp(e.text, "end")) {
        fail(L, "expected \\end{%s}", arg.text);
        return;
      }
      expect(L, '{');
      next(L);
      expect(L, '}');
    } else {
      {
        fail(L, "unknown command \\%s", t.text);
        return;
      }
    }
  }
}

static void read_file(udf_ctx *cx, const char *path) {
  if (++cx->depth > 16) {
    cx->failed = 1;
    snprintf(cx->msg, cx->msgn, "%s: \\include nested too deeply", path);
    return;
  }
  FILE *f = fopen(path, "rb");
  if (!f) {
    cx->failed = 1;
    snprintf(cx->msg, cx->msgn, "%s: %s", path, strerror(errno));
    return;
  }
  size_t cap = 1 << 16, n = 0;
  char *buf = malloc(cap);
  size_t r;
  while (buf && (r = fread(buf + n, 1, cap - n, f)) > 0) {
    n += r;
    if (n == cap) {
      char *nb = realloc(buf, cap *= 2);
      if (!nb) free(buf);
      buf = nb;
    }
  }
  fclose(f);
  if (!buf) {
    cx->failed = 1;
    snprintf(cx->msg, cx->msgn, "%s: out of memory", path);
    return;
  }
  lexer L = {buf, path, 0, n, 1, cx};
  int depth = cx->depth;
  cx->depth = 0; /* value nesting counts per file */
  run(&L);
  cx->depth = depth - 1;
  free(buf);
}

cJSON *sp_udf_read(const char *path, char *msg, size_t msgn) {
  udf_ctx cx;
  memset(&cx, 0, sizeof cx);
  cx.top.kind = cx.classes.kind = K_STRUCT;
  cx.out = cJSON_CreateObject();
  cx.msg = msg;
  cx.msgn = msgn;
  msg[0] = 0;
  read_file(&cx, path);
  free_type(&cx.top);
  free_type(&cx.classes);
  if (cx.failed) {
    cJSON_Delete(cx.out);
    return NULL;
  }
  return cx.out;
}

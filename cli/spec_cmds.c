/* spflow command line: `spflow validate JOB.json` and `spflow schema`.
 *
 * Source: docs/job-spec.md.  validate parses the document with
 * sp_spec_parse (every error of the document, each as "<pointer>: <message>"
 * on stderr, exit 2) and on success prints "JOB.json: valid" with a few
 * derived numbers (exit 0).  schema prints the JSON Schema (draft 2020-12).
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "spflow/sp_spec.h"

/* Read a whole file (or stdin for "-"); NULL with a message on failure. */
static char *read_all(const char *path, size_t *len) {
  FILE *f = strcmp(path, "-") == 0 ? stdin : fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "spflow validate: cannot open %s: %s\n", path, strerror(errno));
    return NULL;
  }
  size_t cap = 1 << 16, n = 0;
  char *buf = malloc(cap);
  while (buf) {
    size_t r = fread(buf + n, 1, cap - n, f);
    n += r;
    if (n < cap) {
      if (ferror(f)) {
        fprintf(stderr, "spflow validate: cannot read %s: %s\n", path, strerror(errno));
        free(buf);
        buf = NULL;
      }
      break;
    }
    char *nb = realloc(buf, cap * 2);
    if (!nb) {
      free(buf);
      buf = NULL;
      break;
    }
    buf = nb;
    cap *= 2;
  }
  if (!buf && !ferror(f)) fprintf(stderr, "spflow validate: out of memory reading %s\n", path);
  if (f != stdin) fclose(f);
  *len = n;
  return buf;
}

int sp_cli_validate(int argc, char **argv) {
  int quiet = 0, echo = 0;
  const char *path = NULL;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--quiet") || !strcmp(argv[i], "-q"))
      quiet = 1;
    else if (!strcmp(argv[i], "--resolved"))
      echo = 1;
    else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
      printf("usage: spflow validate [--quiet] [--resolved] JOB.json\n"
             "Check a job document (\"-\" = stdin) and list every error as\n"
             "<pointer>: <message> [rule] on stderr.\n"
             "\n"
             "options:\n"
             "  -q, --quiet   print nothing on success\n"
             "  --resolved    print the resolved spec (defaults and derived values) on success\n"
             "  -h, --help    this text\n"
             "\n"
             "environment: none.  exit status: 0 valid, 2 invalid or unreadable\n");
      return SP_EXIT_OK;
    } else if (!path && (argv[i][0] != '-' || !strcmp(argv[i], "-")))
      path = argv[i];
    else {
      fprintf(stderr, "spflow validate: unexpected argument '%s'\n", argv[i]);
      return SP_EXIT_USAGE;
    }
  }
  if (!path) {
    fprintf(stderr, "usage: spflow validate [--quiet] [--resolved] JOB.json\n");
    return SP_EXIT_USAGE;
  }
  size_t len = 0;
  char *text = read_all(path, &len);
  if (!text) return SP_EXIT_USAGE;

  sp_params p;
  sp_spec_errors errs = {0, 0, NULL};
  int rc = sp_spec_parse(text, len, &p, &errs);
  free(text);
  if (rc != SP_OK) {
    for (int i = 0; i < errs.count; i++) {
      const sp_spec_error *e = &errs.items[i];
      fprintf(stderr, "%s: %s [%s]\n", e->pointer[0] ? e->pointer : path, e->msg, e->rule);
    }
    if (rc == SP_ENOMEM) fprintf(stderr, "%s: out of memory while validating\n", path);
    fprintf(stderr, "%s: invalid (%d error%s)\n", path, errs.count, errs.count == 1 ? "" : "s");
    sp_spec_errors_free(&errs);
    return SP_EXIT_USAGE;
  }
  sp_spec_errors_free(&errs);
  if (echo) {
    char *json = sp_spec_to_json(&p);
    if (!json) {
      fprintf(stderr, "%s: out of memory\n", path);
      sp_params_free(&p);
      return SP_EXIT_FAILED;
    }
    fputs(json, stdout);
    free(json);
  } else if (!quiet) {
    sp_derived d = sp_params_derived(&p);
    printf("%s: valid (dt %.6g, %lld particles, volume fraction %.6g", path, d.dt,
           (long long)sp_params_nparticles(&p), d.volume_fraction);
    if (p.mode == SP_MODE_ELECTROLYTE)
      printf(", Bjerrum length %.6g, Debye length %.6g", d.bjerrum_length, d.debye_length);
    if (d.reynolds > 0) printf(", Reynolds %.6g", d.reynolds);
    printf(")\n");
  }
  sp_params_free(&p);
  return SP_EXIT_OK;
}

int sp_cli_schema(int argc, char **argv) {
  if (sp_cli_wants_help(argc, argv)) {
    printf("usage: spflow schema\n"
           "Print the JSON Schema (draft 2020-12) of job documents (schema spflow/job/1).\n"
           "\n"
           "options:\n"
           "  -h, --help    this text\n"
           "\n"
           "environment: none.  exit status: 0\n");
    return SP_EXIT_OK;
  }
  if (argc > 1) {
    fprintf(stderr, "usage: spflow schema   (spflow schema --help)\n");
    return SP_EXIT_USAGE;
  }
  char *s = sp_spec_schema();
  if (!s) {
    fprintf(stderr, "spflow schema: out of memory\n");
    return SP_EXIT_FAILED;
  }
  fputs(s, stdout);
  free(s);
  return SP_EXIT_OK;
}

/* libFuzzer harness: the engine's public spec parser (sp_spec_parse).
 *
 * Any input must come back as SP_OK, or SP_EINVAL / SP_EJSON (malformed
 * JSON) with at least one error
 * that names a rule; an accepted spec must serialise (sp_spec_to_json) and
 * that text must parse again to the same serialisation (the resolved spec
 * the daemon stores and re-reads at resume is a fixed point).
 *
 *   scripts/fuzz spec [seconds]      (corpus: fuzz/corpus/spec)
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "spflow/sp_spec.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  sp_params p;
  sp_spec_errors errs = {0, 0, NULL};
  int rc = sp_spec_parse((const char *)data, size, &p, &errs);
  if (rc == SP_EINVAL || rc == SP_EJSON) {
    if (errs.count < 1 || !errs.items[0].rule[0]) abort(); /* refused without a reason */
    sp_spec_errors_free(&errs);
    return 0;
  }
  sp_spec_errors_free(&errs);
  if (rc != SP_OK) {
    if (rc == SP_ENOMEM) return 0;
    abort();
  }
  char *text = sp_spec_to_json(&p);
  sp_params_free(&p);
  if (!text) abort();
  sp_params q;
  sp_spec_errors e2 = {0, 0, NULL};
  if (sp_spec_parse(text, strlen(text), &q, &e2) != SP_OK) {
    fprintf(stderr, "fuzz_spec: the resolved spec does not parse again: %s\n%s\n",
            e2.count ? e2.items[0].msg : "?", text);
    abort();
  }
  sp_spec_errors_free(&e2);
  char *again = sp_spec_to_json(&q);
  sp_params_free(&q);
  if (!again || strcmp(text, again) != 0) {
    fprintf(stderr, "fuzz_spec: resolve(resolve(x)) != resolve(x)\n%s\n%s\n", text,
            again ? again : "(null)");
    abort();
  }
  free(again);
  free(text);
  return 0;
}

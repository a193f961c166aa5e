/* spflow: the job document (schema spflow/job/1) <-> sp_params.
 *
 * One descriptor table in engine/params.c drives parsing, defaults,
 * validation, the resolved-spec echo and the JSON Schema.  The parser is
 * strict: unknown keys, duplicate keys, wrong types, non-finite numbers,
 * non-integral counts, out-of-range values and missing required fields are
 * all errors, and every error of a document is reported, each with the JSON
 * Pointer of the field, the rule and the value received.
 */
#ifndef SPFLOW_SP_SPEC_H
#define SPFLOW_SP_SPEC_H

#include <stddef.h>

#include "sp_params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One validation error. */
typedef struct sp_spec_error {
  char pointer[160]; /* JSON Pointer, e.g. "/particles/species/0/count"; "" = whole document */
  char rule[64];     /* short rule id: "type", "range", "required", "unknown", "duplicate", ... */
  char msg[384];     /* "must be an integer >= 0 (got 2.5)" */
} sp_spec_error;

/* A list of errors; owned by the caller, released with sp_spec_errors_free(). */
typedef struct sp_spec_errors {
  int count;
  int capacity;
  sp_spec_error *items;
} sp_spec_errors;

SP_API void sp_spec_errors_free(sp_spec_errors *e);

/* Parse and validate a JSON document of len bytes.  On success returns
 * SP_OK and fills *out (release with sp_params_free).  On failure *out
 * holds no owned memory and errs lists every problem (document order):
 * SP_EJSON when the text is not a JSON document (RFC 8259) with an object
 * at the top -- one error, pointer "", rule "parse" (or "type" for another
 * top-level value); a daemon answers it like any malformed body (HTTP 400);
 * SP_EINVAL when it is one but breaks the job schema (HTTP 422).  SP_ENOMEM
 * if memory runs out. */
SP_API int sp_spec_parse(const char *json, size_t len, sp_params *out, sp_spec_errors *errs);

/* Cross-field validation of an already-typed sp_params (the checks that do
 * not depend on JSON: sizes vs box, configuration feasibility, ...).
 * Appends to errs; returns SP_OK or SP_EINVAL.  sp_spec_parse calls it. */
SP_API int sp_params_validate(const sp_params *p, sp_spec_errors *errs);

/* The resolved spec as a JSON text (every default filled in) plus a
 * "derived" object (dt, volume fraction, Reynolds number, Debye and Bjerrum
 * lengths, ...).  Returns a malloc'ed NUL-terminated string the caller
 * frees with free(), or NULL on allocation failure. */
SP_API char *sp_spec_to_json(const sp_params *p);

/* The JSON Schema (draft 2020-12) of the job document, generated from the
 * same table.  Caller frees with free(). */
SP_API char *sp_spec_schema(void);

/* Derived quantities of a parameter set (functions of the params only). */
typedef struct sp_derived {
  double dt;              /* the time step used */
  double dt_viscous;      /* 1/(nu K^2_max) */
  double box[3];          /* L = n dx */
  double volume_fraction; /* sum over particles of (4/3) pi a^3 / V */
  double reynolds;        /* based on particle radius and a velocity scale; 0 if none */
  double bjerrum_length;  /* e^2 / (4 pi eps kT), electrolyte */
  double debye_length;    /* electrolyte */
  double kappa_a;         /* electrolyte */
  /* electrolyte: Debye-Hueckel zeta potential of each species,
   * zeta = (kT/e) Z l_B / (a (1 + kappa a)) (seed paper eq. 41); entries
   * beyond particles.nspecies are 0 */
  double zeta_dh[SP_MAX_SPECIES];
  /* navier_stokes: calibrated hydrodynamic radius a_h of each species for
   * its (a/dx, xi/dx, nu dt/dx^2, coupling), 0 outside the measured
   * table (engine/spec/derived.c); 0 beyond the species count */
  double hydrodynamic_radius[SP_MAX_SPECIES];
} sp_derived;

SP_API sp_derived sp_params_derived(const sp_params *p);

#ifdef __cplusplus
}
#endif
#endif

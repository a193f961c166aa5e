/* Tests of the job-specification layer: sp_spec_parse, sp_params_validate,
 * sp_params_derived, sp_spec_to_json, sp_spec_schema and the `spflow
 * validate` / `spflow schema` commands (docs/job-spec.md).
 *
 * Every rule has a failing case that checks the JSON Pointer and the rule
 * id of the error; documents are built from small valid bases by editing
 * one value (edit()), or written literally where cJSON cannot hold the
 * text (duplicate keys, NaN, 1e400).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "ops.h"
#include "sp_test.h"
#include "spflow/sp_spec.h"

/* ---- helpers ------------------------------------------------------------ */

static const char *BASE_NS =
    "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":100}";
static const char *BASE_P = "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":100,"
                            "\"particles\":{\"radius\":4,\"xi\":1,\"species\":[{\"count\":2}]}}";
static const char *BASE_SHEAR =
    "{\"mode\":\"shear\",\"mesh\":{\"n\":[32,32,32]},\"steps\":100,\"shear\":{\"rate\":0.01},"
    "\"particles\":{\"radius\":4,\"xi\":1,\"species\":[{\"count\":2}]}}";
static const char *BASE_EL =
    "{\"mode\":\"electrolyte\",\"mesh\":{\"n\":[32,32,32]},\"steps\":100,"
    "\"electrolyte\":{\"salt\":{\"debye_length\":4}},"
    "\"particles\":{\"radius\":4,\"xi\":2,\"species\":[{\"count\":2,\"charge\":-10}]}}";
static const char *BASE_USER =
    "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":100,"
    "\"particles\":{\"radius\":4,\"xi\":1,\"species\":[{\"count\":2}],"
    "\"init\":{\"type\":\"user\",\"particles\":[{\"r\":[5,5,5]},{\"r\":[20,20,20],\"v\":[1,0,0]}]}}"
    "}";

/* Copy of base with the value at path ("a/b/0/c") replaced by the JSON
 * text val, or removed when val is NULL; missing objects on the way are
 * created, index == size appends.  Caller frees. */
static char *edit(const char *base, const char *path, const char *val) {
  cJSON *root = cJSON_Parse(base);
  if (!root) return NULL;
  cJSON *node = root;
  char buf[256];
  snprintf(buf, sizeof buf, "%s", path);
  char *save = NULL, *tok = strtok_r(buf, "/", &save);
  while (tok) {
    char *next = strtok_r(NULL, "/", &save);
    int isarr = cJSON_IsArray(node);
    int idx = atoi(tok);
    if (!next) {
      cJSON *v = val ? cJSON_Parse(val) : NULL;
      if (val && !v) v = cJSON_CreateString(val);
      if (isarr) {
        if (!v)
          cJSON_DeleteItemFromArray(node, idx);
        else if (idx < cJSON_GetArraySize(node))
          cJSON_ReplaceItemInArray(node, idx, v);
        else
          cJSON_AddItemToArray(node, v);
      } else {
        if (!v)
          cJSON_DeleteItemFromObjectCaseSensitive(node, tok);
        else if (cJSON_GetObjectItemCaseSensitive(node, tok))
          cJSON_ReplaceItemInObjectCaseSensitive(node, tok, v);
        else
          cJSON_AddItemToObject(node, tok, v);
      }
      break;
    }
    cJSON *child =
        isarr ? cJSON_GetArrayItem(node, idx) : cJSON_GetObjectItemCaseSensitive(node, tok);
    if (!child) child = cJSON_AddObjectToObject(node, tok);
    node = child;
    tok = next;
  }
  char *out = cJSON_PrintUnformatted(root);
  cJSON_Delete(root);
  return out;
}

/* Two edits. */
static char *edit2(const char *base, const char *p1, const char *v1, const char *p2,
                   const char *v2) {
  char *d = edit(base, p1, v1);
  char *e = d ? edit(d, p2, v2) : NULL;
  free(d);
  return e;
}

static void dump(const char *doc, const sp_spec_errors *e) {
  fprintf(stderr, "document: %s\n", doc);
  for (int i = 0; i < e->count; i++)
    fprintf(stderr, "  %s: %s [%s]\n", e->items[i].pointer, e->items[i].msg, e->items[i].rule);
}

static const sp_spec_error *find_err(const sp_spec_errors *e, const char *ptr, const char *rule) {
  for (int i = 0; i < e->count; i++)
    if (!strcmp(e->items[i].pointer, ptr) && (!rule || !strcmp(e->items[i].rule, rule)))
      return &e->items[i];
  return NULL;
}

/* The document fails with an error at ptr with rule (and text part in the
 * message, if given). */
static int expect_err(const char *doc, const char *ptr, const char *rule, const char *part,
                      int line) {
  sp_params p;
  sp_spec_errors e = {0, 0, NULL};
  int rc = sp_spec_parse(doc, strlen(doc), &p, &e);
  const sp_spec_error *it = find_err(&e, ptr, rule);
  /* a text that is not a JSON object is SP_EJSON (the daemon's 400), every
   * other failure SP_EINVAL (422) */
  const int want =
      !strcmp(rule, "parse") || (!ptr[0] && !strcmp(rule, "type")) ? SP_EJSON : SP_EINVAL;
  int ok = rc == want && it && (!part || strstr(it->msg, part));
  if (!ok) {
    fprintf(stderr, "line %d: expected error %s [%s] \"%s\", rc %d\n", line, ptr, rule,
            part ? part : "", rc);
    dump(doc, &e);
  }
  /* on failure the output owns nothing */
  if (rc != SP_OK && p.particles.init.user) ok = 0;
  sp_params_free(&p);
  sp_spec_errors_free(&e);
  return !ok;
}

static int expect_ok(const char *doc, sp_params *out, int line) {
  sp_params p;
  sp_spec_errors e = {0, 0, NULL};
  int rc = sp_spec_parse(doc, strlen(doc), &p, &e);
  if (rc != SP_OK) {
    fprintf(stderr, "line %d: expected a valid document, rc %d\n", line, rc);
    dump(doc, &e);
  }
  sp_spec_errors_free(&e);
  if (out)
    *out = p;
  else
    sp_params_free(&p);
  return rc != SP_OK;
}

#define EXPECT_ERR(doc, ptr, rule, part)                                                           \
  do {                                                                                             \
    if (expect_err((doc), (ptr), (rule), (part), __LINE__)) return 1;                              \
  } while (0)
/* Edit one value of base, expect an error. */
#define EXPECT_EDIT(base, path, val, ptr, rule, part)                                              \
  do {                                                                                             \
    char *d_ = edit((base), (path), (val));                                                        \
    ASSERT(d_);                                                                                    \
    int r_ = expect_err(d_, (ptr), (rule), (part), __LINE__);                                      \
    free(d_);                                                                                      \
    if (r_) return 1;                                                                              \
  } while (0)
#define EXPECT_EDIT_OK(base, path, val)                                                            \
  do {                                                                                             \
    char *d_ = edit((base), (path), (val));                                                        \
    ASSERT(d_);                                                                                    \
    int r_ = expect_ok(d_, NULL, __LINE__);                                                        \
    free(d_);                                                                                      \
    if (r_) return 1;                                                                              \
  } while (0)
#define EXPECT_EDIT2(base, p1, v1, p2, v2, ptr, rule, part)                                        \
  do {                                                                                             \
    char *d_ = edit2((base), (p1), (v1), (p2), (v2));                                              \
    ASSERT(d_);                                                                                    \
    int r_ = expect_err(d_, (ptr), (rule), (part), __LINE__);                                      \
    free(d_);                                                                                      \
    if (r_) return 1;                                                                              \
  } while (0)
#define EXPECT_EDIT2_OK(base, p1, v1, p2, v2)                                                      \
  do {                                                                                             \
    char *d_ = edit2((base), (p1), (v1), (p2), (v2));                                              \
    ASSERT(d_);                                                                                    \
    int r_ = expect_ok(d_, NULL, __LINE__);                                                        \
    free(d_);                                                                                      \
    if (r_) return 1;                                                                              \
  } while (0)
#define EXPECT_OK(doc, out)                                                                        \
  do {                                                                                             \
    if (expect_ok((doc), (out), __LINE__)) return 1;                                               \
  } while (0)

static const char *EXAMPLE =
    "{\n"
    "  \"schema\": \"spflow/job/1\",\n"
    "  \"name\": \"shear, 288 particles, phi 0.29\",\n"
    "  \"mode\": \"shear\",\n"
    "  \"mesh\": {\"n\": [64, 64, 64]},\n"
    "  \"shear\": {\"rate\": 0.01},\n"
    "  \"particles\": {\"radius\": 4, \"xi\": 1, \"species\": [{\"count\": 288}],\n"
    "                \"init\": {\"type\": \"fcc\"}},\n"
    "  \"steps\": 20000,\n"
    "  \"output\": {\"every\": 500, \"formats\": [\"hdf5\", \"vtk\"]}\n"
    "}\n";

/* Every key of every section with a non-default value. */
static const char *FULL =
    "{\"schema\":\"spflow/job/1\",\"name\":\"all \\\"keys\\\" \\u00e9\",\"mode\":\"electrolyte\","
    "\"mesh\":{\"n\":[32,48,64],\"dx\":0.5},"
    "\"fluid\":{\"rho\":2,\"eta\":3,\"advection\":false,\"fix_cell\":[true,false,true]},"
    "\"electrolyte\":{\"kT\":0.5,\"dielectric\":2,\"init_profile\":\"poisson_boltzmann\",\"salt\":"
    "null,"
    "\"counterion\":{\"valence\":2,\"onsager\":0.25},\"field\":{\"type\":\"ac\",\"E\":[0.1,0,0],"
    "\"frequency\":0.001}},"
    "\"particles\":{\"radius\":3,\"xi\":1.5,\"rotation\":false,"
    "\"species\":[{\"count\":1,\"mass_ratio\":2,\"charge\":-5,\"radius\":2.5,\"force\":[1,2,3],"
    "\"torque\":[4,5,6],\"motion\":\"fixed\",\"velocity\":[0.1,0.2,0.3],\"omega\":[0,0,1]},{"
    "\"count\":1,\"charge\":-1}],"
    "\"lj\":{\"epsilon\":0.5,\"powers\":\"36:18\",\"truncate\":\"attractive\"},"
    "\"init\":{\"type\":\"user\",\"iterations\":7,\"particles\":[{\"r\":[1,8,1],\"v\":[1,2,3],"
    "\"omega\":[3,2,1]},{\"r\":[8,20,9]}]}},"
    "\"gravity\":{\"g\":9.8,\"direction\":\"+x\"},\"time\":{\"dt\":0.001,\"factor\":0.3},\"steps\":"
    "77,"
    "\"output\":{\"every\":7,\"fields\":[\"ions\",\"velocity\"],\"formats\":[\"vtk\"],\"checkpoint_"
    "every\":0,"
    "\"observables_every\":3},\"seed\":123456789}";

/* ---- documents that parse -------------------------------------------------- */

SP_TEST(example_parses) {
  sp_params p;
  EXPECT_OK(EXAMPLE, &p);
  ASSERT_EQ_INT(p.mode, SP_MODE_SHEAR);
  ASSERT_STR_EQ(p.name, "shear, 288 particles, phi 0.29");
  for (int d = 0; d < 3; d++)
    ASSERT_EQ_INT(p.mesh.n[d], 64);
  ASSERT_NEAR(p.shear.rate, 0.01, 0);
  ASSERT_EQ_INT(p.shear.method, SP_SHEAR_WALLS);
  ASSERT_EQ_INT(p.particles.nspecies, 1);
  ASSERT_EQ_INT(p.particles.species[0].count, 288);
  ASSERT_NEAR(p.particles.species[0].radius, 4, 0); /* resolved */
  ASSERT_EQ_INT(p.particles.init.type, SP_INIT_FCC);
  ASSERT_EQ_INT(p.steps, 20000);
  ASSERT_EQ_INT(p.output.every, 500);
  ASSERT_EQ_INT(p.output.checkpoint_every, 5000);
  ASSERT_EQ_INT(p.output.formats, SP_FMT_HDF5 | SP_FMT_VTK);
  ASSERT_EQ_INT(p.fluid.fix_cell[1], 1); /* forced on in mode shear */
  ASSERT_EQ_INT(sp_params_nparticles(&p), 288);
  sp_params_free(&p);
  return 0;
}

SP_TEST(defaults_filled) {
  sp_params p;
  EXPECT_OK(BASE_NS, &p);
  ASSERT_STR_EQ(p.name, "");
  ASSERT_NEAR(p.mesh.dx, 1, 0);
  ASSERT_NEAR(p.fluid.rho, 1, 0);
  ASSERT_NEAR(p.fluid.eta, 1, 0);
  ASSERT_EQ_INT(p.fluid.advection, 1);
  for (int d = 0; d < 3; d++)
    ASSERT_EQ_INT(p.fluid.fix_cell[d], 0);
  ASSERT_EQ_INT(p.particles.nspecies, 0);
  ASSERT_NEAR(p.gravity.g, 0, 0);
  ASSERT_EQ_INT(p.gravity.direction, SP_DIR_MY);
  ASSERT_EQ_INT(p.time.dt_auto, 1);
  ASSERT_NEAR(p.time.factor, 1, 0);
  ASSERT_EQ_INT(p.output.every, 1); /* max(1, 100/100) */
  ASSERT_EQ_INT(p.output.checkpoint_every, 10);
  ASSERT_EQ_INT(p.output.fields, SP_OUT_VELOCITY | SP_OUT_PHI);
  ASSERT_EQ_INT(p.output.formats, SP_FMT_HDF5);
  ASSERT_EQ_INT(p.output.observables_every, 1);
  ASSERT_EQ_INT(p.seed, 1);
  ASSERT_EQ_INT(p.electrolyte.has_salt, 0);
  ASSERT_EQ_INT(p.electrolyte.field_type, SP_FIELD_NONE);
  sp_params_free(&p);

  char *d = edit(BASE_P, "steps", "12345");
  EXPECT_OK(d, &p);
  free(d);
  ASSERT_EQ_INT(p.output.every, 123);
  ASSERT_EQ_INT(p.output.checkpoint_every, 1230);
  const sp_species *s = &p.particles.species[0];
  ASSERT_NEAR(s->mass_ratio, 1, 0);
  ASSERT_NEAR(s->charge, 0, 0);
  ASSERT_NEAR(s->radius, 4, 0);
  ASSERT_EQ_INT(s->motion, SP_MOTION_FREE);
  for (int k = 0; k < 3; k++)
    ASSERT(s->force[k] == 0 && s->velocity[k] == 0 && s->omega[k] == 0);
  ASSERT_EQ_INT(p.particles.rotation, 1);
  ASSERT_NEAR(p.particles.lj.epsilon, 1, 0);
  ASSERT_EQ_INT(p.particles.lj.powers, SP_LJ_12_6);
  ASSERT_EQ_INT(p.particles.lj.truncate, SP_LJ_REPULSIVE);
  ASSERT_EQ_INT(p.particles.init.type, SP_INIT_RANDOM);
  ASSERT_EQ_INT(p.particles.init.iterations, 100);
  ASSERT(p.particles.init.user == NULL);
  sp_params_free(&p);

  /* electrolyte defaults; salt null, counterion default, field null */
  d = edit(BASE_EL, "electrolyte/salt", "null");
  EXPECT_OK(d, &p);
  free(d);
  ASSERT_NEAR(p.electrolyte.kT, 1, 0);
  ASSERT_NEAR(p.electrolyte.dielectric, 1, 0);
  ASSERT_EQ_INT(p.electrolyte.init_profile, SP_PROFILE_UNIFORM);
  ASSERT_EQ_INT(p.electrolyte.has_salt, 0);
  ASSERT_NEAR(p.electrolyte.counterion_valence, 1, 0);
  ASSERT_NEAR(p.electrolyte.counterion_onsager, 1, 0);
  ASSERT_EQ_INT(p.electrolyte.field_type, SP_FIELD_NONE);
  sp_params_free(&p);
  EXPECT_OK(BASE_EL, &p);
  ASSERT_EQ_INT(p.electrolyte.has_salt, 1);
  ASSERT_NEAR(p.electrolyte.salt_valence[0], 1, 0);
  ASSERT_NEAR(p.electrolyte.salt_valence[1], -1, 0);
  ASSERT_NEAR(p.electrolyte.salt_onsager[1], 1, 0);
  ASSERT_NEAR(p.electrolyte.salt_debye_length, 4, 0);
  sp_params_free(&p);
  return 0;
}

SP_TEST(params_default) {
  sp_params p = sp_params_default();
  ASSERT_NEAR(p.mesh.dx, 1, 0);
  ASSERT_EQ_INT(p.mesh.n[0], 0); /* required: zero */
  ASSERT_EQ_INT(p.steps, 0);
  ASSERT_EQ_INT(p.output.every, 0);             /* resolved later */
  ASSERT_EQ_INT(p.output.checkpoint_every, -1); /* resolved later */
  for (int s = 0; s < SP_MAX_SPECIES; s++)
    ASSERT_NEAR(p.particles.species[s].mass_ratio, 1, 0);
  ASSERT_NEAR(p.electrolyte.salt_valence[1], -1, 0);
  ASSERT_EQ_INT(p.particles.init.iterations, 100);
  ASSERT_EQ_INT(p.time.dt_auto, 1);
  ASSERT_EQ_INT(p.seed, 1);
  ASSERT_NEAR(sp_params_species_radius(&p, 0), 0, 0);
  p.particles.radius = 3;
  ASSERT_NEAR(sp_params_species_radius(&p, 0), 3, 0);
  sp_params_free(&p); /* nothing owned: no-op */
  sp_params_free(NULL);
  return 0;
}

/* ---- one rule at a time ----------------------------------------------------- */

SP_TEST(wrong_type) {
  EXPECT_EDIT(BASE_NS, "mesh/dx", "\"1\"", "/mesh/dx", "type", "must be a number > 0 (got \"1\")");
  EXPECT_EDIT(BASE_NS, "mesh/n", "64", "/mesh/n", "type", "array of 3 integers");
  EXPECT_EDIT(BASE_NS, "mesh/n", "[64,64]", "/mesh/n", "items", "got an array of 2");
  EXPECT_EDIT(BASE_NS, "mesh/n/1", "true", "/mesh/n/1", "type", NULL);
  EXPECT_EDIT(BASE_NS, "mesh", "[]", "/mesh", "type", "must be an object");
  EXPECT_EDIT(BASE_NS, "fluid/advection", "1", "/fluid/advection", "type",
              "must be a boolean (got 1)");
  EXPECT_EDIT(BASE_NS, "fluid/fix_cell", "[false,true,0]", "/fluid/fix_cell/2", "type", NULL);
  EXPECT_EDIT(BASE_NS, "mode", "1", "/mode", "type", NULL);
  EXPECT_EDIT(BASE_NS, "steps", "\"100\"", "/steps", "type", "must be an integer >= 1");
  EXPECT_EDIT(BASE_NS, "name", "7", "/name", "type", NULL);
  EXPECT_EDIT(BASE_NS, "time/dt", "\"fast\"", "/time/dt", "type", "\"auto\" or a number > 0");
  EXPECT_EDIT(BASE_NS, "output/fields", "\"phi\"", "/output/fields", "type", NULL);
  EXPECT_EDIT(BASE_NS, "output/formats", "[1]", "/output/formats/0", "type", NULL);
  EXPECT_EDIT(BASE_P, "particles/species", "{}", "/particles/species", "type", NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0", "3", "/particles/species/0", "type", NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0/force", "[1,2,\"x\"]", "/particles/species/0/force/2",
              "type", NULL);
  EXPECT_EDIT(BASE_P, "particles", "null", "/particles", "type", NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/salt", "7", "/electrolyte/salt", "type", "object or null");
  EXPECT_EDIT(BASE_NS, "derived", "3", "/derived", "type", NULL);
  return 0;
}

SP_TEST(non_finite) {
  /* cJSON rejects the NaN / Infinity literals: a parse error at their offset */
  const char *nan_doc =
      "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32],\"dx\":NaN},\"steps\":1}";
  char at[64];
  snprintf(at, sizeof at, "at byte %d", (int)(strstr(nan_doc, "NaN") - nan_doc));
  EXPECT_ERR(nan_doc, "", "parse", at);
  EXPECT_ERR(nan_doc, "", "parse", "NaN");
  const char *inf_doc =
      "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":Infinity}";
  snprintf(at, sizeof at, "at byte %d", (int)(strstr(inf_doc, "Infinity") - inf_doc));
  EXPECT_ERR(inf_doc, "", "parse", at);
  /* 1e400 parses as inf in cJSON: rejected as non-finite */
  EXPECT_ERR("{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32],\"dx\":1e400},\"steps\":1}",
             "/mesh/dx", "finite", "overflows to infinity");
  EXPECT_ERR(
      "{\"mode\":\"shear\",\"mesh\":{\"n\":[32,32,32]},\"shear\":{\"rate\":-1e400},\"steps\":1}",
      "/shear/rate", "finite", "-infinity");
  EXPECT_ERR("{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1e400}", "/steps",
             "finite", NULL);
  EXPECT_ERR(
      "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1,"
      "\"particles\":{\"radius\":4,\"xi\":1,\"species\":[{\"count\":1,\"force\":[0,1e999,0]}]}}",
      "/particles/species/0/force/1", "finite", NULL);
  return 0;
}

SP_TEST(integer_rules) {
  EXPECT_EDIT(BASE_P, "particles/species/0/count", "2.5", "/particles/species/0/count", "integer",
              "must be an integer >= 0 (got 2.5)");
  EXPECT_EDIT(BASE_NS, "steps", "10.5", "/steps", "integer", "(got 10.5)");
  EXPECT_EDIT(BASE_NS, "mesh/n/0", "32.5", "/mesh/n/0", "integer", NULL);
  EXPECT_EDIT(BASE_NS, "seed", "1e20", "/seed", "integer", "2^53");
  EXPECT_EDIT(BASE_NS, "steps", "18446744073709551616", "/steps", "integer", "2^53");
  EXPECT_EDIT(BASE_NS, "output/every", "-3", "/output/every", "range", "(got -3)");
  /* whole numbers written with a fraction or exponent are integers */
  EXPECT_EDIT_OK(BASE_NS, "steps", "1.0e2");
  /* (literal: cJSON prints large numbers with 15 digits) */
  sp_params p;
  EXPECT_OK("{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1,"
            "\"seed\":9007199254740992}",
            &p);
  ASSERT(p.seed == 9007199254740992ULL);
  sp_params_free(&p);
  return 0;
}

SP_TEST(duplicate_key) {
  EXPECT_ERR(
      "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32],\"dx\":1,\"dx\":2},\"steps\":1}",
      "/mesh/dx", "duplicate", "duplicate key \"dx\"");
  EXPECT_ERR(
      "{\"mode\":\"navier_stokes\",\"mode\":\"shear\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1}",
      "/mode", "duplicate", NULL);
  EXPECT_ERR("{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1,"
             "\"particles\":{\"radius\":4,\"xi\":1,\"species\":[{\"count\":1,\"count\":1}]}}",
             "/particles/species/0/count", "duplicate", NULL);
  /* the first value is kept, the duplicate is reported once */
  const char *doc =
      "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1,\"steps\":2}";
  sp_params p;
  sp_spec_errors e = {0, 0, NULL};
  ASSERT_EQ_INT(sp_spec_parse(doc, strlen(doc), &p, &e), SP_EINVAL);
  ASSERT_EQ_INT(e.count, 1);
  ASSERT_STR_EQ(e.items[0].pointer, "/steps");
  sp_spec_errors_free(&e);
  return 0;
}

SP_TEST(unknown_key) {
  EXPECT_EDIT(BASE_NS, "viscosity", "1", "/viscosity", "unknown", "unknown key \"viscosity\"");
  EXPECT_EDIT(BASE_NS, "fluid/viscosity", "1", "/fluid/viscosity", "unknown", "allowed: rho, eta");
  EXPECT_EDIT(BASE_P, "particles/species/0/colour", "1", "/particles/species/0/colour", "unknown",
              NULL);
  EXPECT_EDIT(BASE_USER, "particles/init/particles/1/q", "1", "/particles/init/particles/1/q",
              "unknown", NULL);
  EXPECT_EDIT(BASE_NS, "Mode", "\"shear\"", "/Mode", "unknown", NULL); /* case-sensitive */
  /* JSON Pointer escaping of '/' and '~' */
  EXPECT_ERR("{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1,\"a/b~c\":1}",
             "/a~1b~0c", "unknown", NULL);
  return 0;
}

SP_TEST(out_of_range) {
  EXPECT_EDIT(BASE_NS, "mesh/dx", "0", "/mesh/dx", "range", "must be a number > 0 (got 0)");
  EXPECT_EDIT(BASE_NS, "mesh/n/0", "6", "/mesh/n/0", "range", "even integer in [8, 1024] (got 6)");
  EXPECT_EDIT(BASE_NS, "mesh/n/2", "1026", "/mesh/n/2", "range", NULL);
  EXPECT_EDIT(BASE_NS, "mesh/n/1", "33", "/mesh/n/1", "even", "(got 33)");
  EXPECT_EDIT_OK(BASE_NS, "mesh/n", "[8,12,1024]"); /* not powers of two */
  EXPECT_EDIT(BASE_NS, "fluid/rho", "-1", "/fluid/rho", "range", "(got -1)");
  EXPECT_EDIT(BASE_NS, "fluid/eta", "0", "/fluid/eta", "range", NULL);
  EXPECT_EDIT(BASE_NS, "time/factor", "0", "/time/factor", "range", "in (0, 2] (got 0)");
  EXPECT_EDIT(BASE_NS, "time/factor", "2.0000001", "/time/factor", "range", NULL);
  EXPECT_EDIT_OK(BASE_NS, "time/factor", "2");
  EXPECT_EDIT(BASE_NS, "time/dt", "0", "/time/dt", "range", NULL);
  EXPECT_EDIT(BASE_NS, "time/dt", "-0.1", "/time/dt", "range", NULL);
  EXPECT_EDIT(BASE_NS, "gravity/g", "-9.8", "/gravity/g", "range", NULL);
  EXPECT_EDIT(BASE_NS, "thermal", "{\"kT\":-0.001}", "/thermal/kT", "range",
              "must be a number >= 0 (got -0.001)");
  EXPECT_EDIT_OK(BASE_NS, "thermal", "{\"kT\":0}");
  EXPECT_EDIT(BASE_NS, "steps", "0", "/steps", "range", NULL);
  EXPECT_EDIT(BASE_NS, "seed", "-1", "/seed", "range", NULL);
  EXPECT_EDIT(BASE_NS, "output/every", "0", "/output/every", "range", NULL);
  EXPECT_EDIT(BASE_NS, "output/observables_every", "0", "/output/observables_every", "range", NULL);
  EXPECT_EDIT(BASE_NS, "output/checkpoint_every", "-1", "/output/checkpoint_every", "range", NULL);
  EXPECT_EDIT_OK(BASE_NS, "output/checkpoint_every", "0");
  EXPECT_EDIT(BASE_P, "particles/radius", "0", "/particles/radius", "range", NULL);
  EXPECT_EDIT(BASE_P, "particles/xi", "-1", "/particles/xi", "range", NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0/count", "-1", "/particles/species/0/count", "range",
              NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0/mass_ratio", "0", "/particles/species/0/mass_ratio",
              "range", NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0/radius", "-2", "/particles/species/0/radius", "range",
              NULL);
  EXPECT_EDIT(BASE_P, "particles/lj/epsilon", "-1", "/particles/lj/epsilon", "range", NULL);
  EXPECT_EDIT_OK(BASE_P, "particles/lj/epsilon", "0");
  EXPECT_EDIT(BASE_P, "particles/init/iterations", "-5", "/particles/init/iterations", "range",
              NULL);
  EXPECT_EDIT(BASE_P, "particles/species", "[]", "/particles/species", "items",
              "1 to 16 entries (got 0)");
  {
    char *d = strdup(BASE_P), *e;
    for (int i = 1; i < 16; i++) {
      char path[64];
      snprintf(path, sizeof path, "particles/species/%d", i);
      e = edit(d, path, "{\"count\":0}");
      free(d);
      d = e;
    }
    if (expect_ok(d, NULL, __LINE__)) { /* 16 species are allowed */
      free(d);
      return 1;
    }
    e = edit(d, "particles/species/16", "{\"count\":0}");
    free(d);
    int r = expect_err(e, "/particles/species", "items", "(got 17)", __LINE__);
    free(e);
    if (r) return 1;
  }
  EXPECT_EDIT(BASE_EL, "electrolyte/kT", "0", "/electrolyte/kT", "range", NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/dielectric", "-1", "/electrolyte/dielectric", "range", NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/salt/valence", "[1,1]", "/electrolyte/salt/valence/1", "range",
              "must be a number < 0 (got 1)");
  EXPECT_EDIT(BASE_EL, "electrolyte/salt/valence", "[0,-1]", "/electrolyte/salt/valence/0", "range",
              "> 0");
  EXPECT_EDIT(BASE_EL, "electrolyte/salt/onsager", "[1,0]", "/electrolyte/salt/onsager/1", "range",
              NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/salt/debye_length", "0", "/electrolyte/salt/debye_length",
              "range", NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/field", "{\"type\":\"ac\",\"E\":[1,0,0],\"frequency\":0}",
              "/electrolyte/field/frequency", "range", NULL);
  return 0;
}

SP_TEST(missing_required) {
  EXPECT_EDIT(BASE_NS, "mode", NULL, "/mode", "required", "missing");
  EXPECT_EDIT(BASE_NS, "mesh", NULL, "/mesh", "required", NULL);
  EXPECT_EDIT(BASE_NS, "mesh/n", NULL, "/mesh/n", "required", NULL);
  EXPECT_EDIT(BASE_NS, "steps", NULL, "/steps", "required", NULL);
  EXPECT_EDIT(BASE_P, "particles/radius", NULL, "/particles/radius", "required", NULL);
  EXPECT_EDIT(BASE_P, "particles/xi", NULL, "/particles/xi", "required", NULL);
  EXPECT_EDIT(BASE_P, "particles/species", NULL, "/particles/species", "required", NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0", "{\"mass_ratio\":2}", "/particles/species/0/count",
              "required", NULL);
  EXPECT_EDIT(BASE_SHEAR, "shear/rate", NULL, "/shear/rate", "required", NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/salt", "{}", "/electrolyte/salt/debye_length", "required",
              NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/field", "{\"E\":[1,0,0]}", "/electrolyte/field/type",
              "required", NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/field", "{\"type\":\"dc\"}", "/electrolyte/field/E", "required",
              NULL);
  EXPECT_EDIT(BASE_USER, "particles/init/particles/0", "{\"v\":[0,0,0]}",
              "/particles/init/particles/0/r", "required", NULL);
  return 0;
}

SP_TEST(bad_enum) {
  EXPECT_EDIT(BASE_NS, "mode", "\"stokes\"", "/mode", "enum",
              "must be one of \"navier_stokes\", \"shear\", \"electrolyte\" (got \"stokes\")");
  EXPECT_EDIT(BASE_P, "particles/lj/powers", "\"12-6\"", "/particles/lj/powers", "enum", NULL);
  EXPECT_EDIT(BASE_P, "particles/lj/truncate", "\"on\"", "/particles/lj/truncate", "enum", NULL);
  EXPECT_EDIT(BASE_P, "particles/init/type", "\"hcp\"", "/particles/init/type", "enum", NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0/motion", "\"pinned\"", "/particles/species/0/motion",
              "enum", NULL);
  EXPECT_EDIT(BASE_NS, "gravity/direction", "\"down\"", "/gravity/direction", "enum", NULL);
  EXPECT_EDIT(BASE_NS, "thermal", "{\"kT\":1e-4,\"method\":\"kapsel\"}", "/thermal/method", "enum",
              "must be one of \"fluctuating_hydrodynamics\" (got \"kapsel\")");
  EXPECT_EDIT(BASE_NS, "output/formats", "[\"png\"]", "/output/formats/0", "enum", NULL);
  EXPECT_EDIT(BASE_NS, "output/fields", "[\"phi\",\"phi\"]", "/output/fields/1", "unique", NULL);
  EXPECT_EDIT(BASE_SHEAR, "shear/method", "\"lees-edwards\"", "/shear/method", "enum", NULL);
  EXPECT_EDIT_OK(BASE_SHEAR, "shear/method", "\"lees_edwards\"");
  EXPECT_EDIT(BASE_EL, "electrolyte/init_profile", "\"pb\"", "/electrolyte/init_profile", "enum",
              NULL);
  EXPECT_EDIT(BASE_EL, "electrolyte/field", "{\"type\":\"rf\",\"E\":[1,0,0]}",
              "/electrolyte/field/type", "enum", NULL);
  EXPECT_EDIT_OK(BASE_NS, "output/fields", "[]");
  EXPECT_EDIT_OK(BASE_NS, "gravity/direction", "\"+z\"");
  return 0;
}

SP_TEST(schema_and_name) {
  EXPECT_EDIT(BASE_NS, "schema", "\"spflow/job/2\"", "/schema", "schema",
              "must be \"spflow/job/1\" (got \"spflow/job/2\")");
  EXPECT_EDIT_OK(BASE_NS, "schema", "\"spflow/job/1\"");
  char name[200];
  memset(name, 'x', sizeof name);
  name[0] = '"';
  name[129] = '"';
  name[130] = '\0'; /* 128 chars */
  EXPECT_EDIT_OK(BASE_NS, "name", name);
  name[129] = 'x';
  name[130] = '"';
  name[131] = '\0'; /* 129 chars */
  EXPECT_EDIT(BASE_NS, "name", name, "/name", "length", "at most 128 bytes (got 129 bytes)");
  return 0;
}

SP_TEST(mode_sections) {
  EXPECT_EDIT(BASE_NS, "shear", "{\"rate\":1}", "/shear", "condition",
              "only allowed with mode \"shear\" (mode is \"navier_stokes\")");
  EXPECT_EDIT(BASE_NS, "electrolyte", "{}", "/electrolyte", "condition", NULL);
  EXPECT_EDIT(BASE_SHEAR, "electrolyte", "{}", "/electrolyte", "condition", "mode is \"shear\"");
  EXPECT_EDIT(BASE_SHEAR, "shear", NULL, "/shear", "required", "required with mode \"shear\"");
  EXPECT_EDIT(BASE_EL, "electrolyte", NULL, "/electrolyte", "required", NULL);
  EXPECT_EDIT(BASE_EL, "shear", "{\"rate\":1}", "/shear", "condition", NULL);
  /* counterion only salt-free */
  EXPECT_EDIT(BASE_EL, "electrolyte/counterion", "{\"valence\":2}", "/electrolyte/counterion",
              "condition", "salt null");
  EXPECT_EDIT2_OK(BASE_EL, "electrolyte/salt", "null", "electrolyte/counterion",
                  "{\"valence\":2,\"onsager\":0.5}");
  /* field.frequency: required for ac, not allowed for dc */
  EXPECT_EDIT(BASE_EL, "electrolyte/field", "{\"type\":\"ac\",\"E\":[1,0,0]}",
              "/electrolyte/field/frequency", "required", "type \"ac\"");
  EXPECT_EDIT(BASE_EL, "electrolyte/field", "{\"type\":\"dc\",\"E\":[1,0,0],\"frequency\":1}",
              "/electrolyte/field/frequency", "condition", NULL);
  EXPECT_EDIT_OK(BASE_EL, "electrolyte/field",
                 "{\"type\":\"ac\",\"E\":[1,0,0],\"frequency\":0.01}");
  EXPECT_EDIT_OK(BASE_EL, "electrolyte/field", "null");
  /* init.particles only for type user, required there */
  EXPECT_EDIT(BASE_USER, "particles/init/type", "\"random\"", "/particles/init/particles",
              "condition", "only allowed with type \"user\"");
  EXPECT_EDIT(BASE_USER, "particles/init/particles", NULL, "/particles/init/particles", "required",
              NULL);
  /* a bad mode does not also report the sections as misplaced */
  char *d = edit(BASE_SHEAR, "mode", "\"sheer\"");
  sp_params p;
  sp_spec_errors e = {0, 0, NULL};
  ASSERT_EQ_INT(sp_spec_parse(d, strlen(d), &p, &e), SP_EINVAL);
  ASSERT_EQ_INT(e.count, 1);
  ASSERT_STR_EQ(e.items[0].pointer, "/mode");
  sp_spec_errors_free(&e);
  free(d);
  return 0;
}

SP_TEST(output_fields_mode) {
  EXPECT_EDIT(BASE_NS, "output/fields", "[\"velocity\",\"charge\"]", "/output/fields", "mode",
              "\"charge\" is only available in mode electrolyte");
  EXPECT_EDIT(BASE_SHEAR, "output/fields", "[\"ions\"]", "/output/fields", "mode", NULL);
  EXPECT_EDIT(BASE_NS, "output/fields", "[\"potential\"]", "/output/fields", "mode", NULL);
  EXPECT_EDIT_OK(BASE_EL, "output/fields",
                 "[\"velocity\",\"phi\",\"pressure\",\"charge\",\"potential\",\"ions\"]");
  sp_params p;
  char *d = edit(BASE_EL, "output/fields", "[\"charge\",\"ions\"]");
  EXPECT_OK(d, &p);
  free(d);
  ASSERT_EQ_INT(p.output.fields, SP_OUT_CHARGE | SP_OUT_IONS);
  sp_params_free(&p);
  return 0;
}

SP_TEST(user_particles) {
  sp_params p;
  EXPECT_OK(BASE_USER, &p);
  ASSERT_EQ_INT(p.particles.init.nuser, 2);
  ASSERT(p.particles.init.user != NULL);
  ASSERT_NEAR(p.particles.init.user[1].r[0], 20, 0);
  ASSERT_NEAR(p.particles.init.user[1].v[0], 1, 0);
  ASSERT_NEAR(p.particles.init.user[0].v[0], 0, 0);
  sp_params q;
  ASSERT_EQ_INT(sp_params_copy(&q, &p), SP_OK);
  ASSERT(q.particles.init.user != p.particles.init.user);
  ASSERT(sp__spec_equal(&p, &q, NULL, 0));
  sp_params_free(&q);
  sp_params_free(&p);
  /* one entry per particle */
  EXPECT_EDIT(BASE_USER, "particles/species/0/count", "3", "/particles/init/particles", "count",
              "3 particles (sum of species counts), got 2 entries");
  EXPECT_EDIT(BASE_USER, "particles/init/particles", "[]", "/particles/init/particles", "count",
              NULL);
  /* inside the box */
  EXPECT_EDIT(BASE_USER, "particles/init/particles/1/r", "[20,32,20]",
              "/particles/init/particles/1/r", "box", "inside the box");
  EXPECT_EDIT(BASE_USER, "particles/init/particles/0/r", "[-0.5,5,5]",
              "/particles/init/particles/0/r", "box", NULL);
  /* overlaps, also across the periodic boundary */
  EXPECT_EDIT(BASE_USER, "particles/init/particles/1/r", "[10,6,5]", "/particles/init/particles/1",
              "overlap", "overlaps particle 0");
  EXPECT_EDIT(BASE_USER, "particles/init/particles/1/r", "[30,5,5]", "/particles/init/particles/1",
              "overlap", "distance 7 < a_i + a_j = 8");
  EXPECT_EDIT_OK(BASE_USER, "particles/init/particles/1/r", "[29,5,5]"); /* distance 8 */
  /* polydisperse: the second particle belongs to species 1 (radius 2) */
  static const char *poly = "[{\"count\":1},{\"count\":1,\"radius\":2}]";
  EXPECT_EDIT2_OK(BASE_USER, "particles/species", poly, "particles/init/particles/1/r",
                  "[11.5,5,5]");
  EXPECT_EDIT2(BASE_USER, "particles/species", poly, "particles/init/particles/1/r", "[10.9,5,5]",
               "/particles/init/particles/1", "overlap", "a_i + a_j = 6");
  /* many overlaps: the first 10 listed and the rest counted */
  {
    char *d = edit(BASE_USER, "particles/species/0/count", "30");
    char *list = malloc(4096);
    size_t k = (size_t)snprintf(list, 4096, "[");
    for (int i = 0; i < 30; i++)
      k += (size_t)snprintf(list + k, 4096 - k, "%s{\"r\":[16,16,%d.5]}", i ? "," : "", i);
    snprintf(list + k, 4096 - k, "]");
    char *e = edit(d, "particles/init/particles", list);
    int r =
        expect_err(e, "/particles/init/particles", "overlap", "more overlapping pairs", __LINE__);
    free(e);
    free(list);
    free(d);
    if (r) return 1;
  }
  /* mode shear: inside the channel */
  {
    char *d = edit(BASE_SHEAR, "particles/init",
                   "{\"type\":\"user\",\"particles\":[{\"r\":[5,5,5]},{\"r\":[20,2,20]}]}");
    int r =
        expect_err(d, "/particles/init/particles/1/r", "channel", "between the walls", __LINE__);
    free(d);
    if (r) return 1;
    /* no periodic image in y with walls: y = 4.5 and y = 27.5 do not overlap */
    d = edit(BASE_SHEAR, "particles/init",
             "{\"type\":\"user\",\"particles\":[{\"r\":[5,4.5,5]},{\"r\":[5,27.5,5]}]}");
    r = expect_ok(d, NULL, __LINE__);
    free(d);
    if (r) return 1;
  }
  return 0;
}

SP_TEST(electrolyte_rules) {
  EXPECT_EDIT(BASE_EL, "particles/xi", "1", "/particles/xi", "resolution",
              "must be >= 2 dx = 2 in mode electrolyte (got 1)");
  {
    /* xi = 2 dx with dx = 0.5; a = 3 keeps the 2-particle cut-off 6.7 <= L/2 = 8 */
    char *d = edit(BASE_EL, "mesh/dx", "0.5");
    char *d2 = edit(d, "particles/xi", "1");
    char *d3 = edit(d2, "particles/radius", "3");
    free(d);
    free(d2);
    int r = expect_ok(d3, NULL, __LINE__);
    free(d3);
    if (r) return 1;
  }
  EXPECT_EDIT_OK(BASE_P, "particles/xi", "1"); /* only in mode electrolyte */
  /* salt-free needs one sign */
  EXPECT_EDIT2(BASE_EL, "electrolyte/salt", "null", "particles/species",
               "[{\"count\":1,\"charge\":10},{\"count\":1,\"charge\":-10}]", "/particles/species",
               "neutrality", "one sign");
  EXPECT_EDIT_OK(BASE_EL, "particles/species",
                 "[{\"count\":1,\"charge\":10},{\"count\":1,\"charge\":-10}]");
  EXPECT_EDIT(BASE_EL, "electrolyte/salt/debye_length", "0.5", "/electrolyte/salt/debye_length",
              "resolution", NULL);
  /* explicit viscous / diffusion terms: dt <= 2 T */
  EXPECT_EDIT(BASE_EL, "time/dt", "1", "/time/dt", "stability", "must be <= 2 T");
  EXPECT_EDIT_OK(BASE_EL, "time/dt", "0.05");
  EXPECT_EDIT_OK(BASE_P, "time/dt", "1"); /* integrating factor in navier_stokes */
  /* charge only in mode electrolyte */
  EXPECT_EDIT(BASE_P, "particles/species/0/charge", "-3", "/particles/species/0/charge", "mode",
              "only used in mode electrolyte");
  return 0;
}

/* resources (docs/job-spec.md): where the job runs, checked against the
 * mesh; a resume may change it. */
SP_TEST(resources_rules) {
  EXPECT_EDIT_OK(BASE_P, "resources",
                 "{\"backend\":\"slurm\",\"ranks\":32,\"threads\":4,\"nodes\":2,"
                 "\"walltime\":3600,\"partition\":\"debug-1.a_b\"}");
  EXPECT_EDIT_OK(BASE_P, "resources", "{}");
  EXPECT_EDIT(BASE_P, "resources", "{\"ranks\":33}", "/resources/ranks", "ranks",
              "must be at most min(nx, ny) = 32");
  EXPECT_EDIT(BASE_P, "resources", "{\"ranks\":2,\"nodes\":3}", "/resources/nodes", "nodes",
              "at most resources.ranks = 2");
  EXPECT_EDIT(BASE_P, "resources", "{\"partition\":\"a b\"}", "/resources/partition", "partition",
              "letters, digits");
  EXPECT_EDIT(BASE_P, "resources", "{\"backend\":\"pbs\"}", "/resources/backend", "enum", NULL);
  EXPECT_EDIT(BASE_P, "resources", "{\"ranks\":0}", "/resources/ranks", "range", NULL);
  EXPECT_EDIT(BASE_P, "resources", "{\"gpus\":1}", "/resources/gpus", "unknown", NULL);
  EXPECT_EDIT(BASE_P, "resources", "{\"walltime\":-1}", "/resources/walltime", "range", NULL);
  /* echoed with its defaults; absent stays absent */
  sp_params p;
  char *d = edit(BASE_P, "resources", "{\"ranks\":4}");
  ASSERT(d);
  if (expect_ok(d, &p, __LINE__)) return 1;
  free(d);
  ASSERT(p.resources.present && p.resources.ranks == 4 && p.resources.nodes == 1 &&
         p.resources.threads == 0 && p.resources.backend == SP_BACKEND_LOCAL);
  char *echo = sp_spec_to_json(&p);
  ASSERT(echo && strstr(echo, "\"resources\"") && strstr(echo, "\"ranks\": 4"));
  sp_params q;
  if (expect_ok(BASE_P, &q, __LINE__)) return 1;
  char *echo0 = sp_spec_to_json(&q);
  ASSERT(echo0 && !strstr(echo0, "\"resources\""));
  /* not physics: a resume may change it */
  char where[256] = "";
  ASSERT(sp__spec_resume_compatible(&q, &p, where, sizeof where) == 1);
  free(echo);
  free(echo0);
  sp_params_free(&p);
  sp_params_free(&q);
  return 0;
}

SP_TEST(impossible_configs) {
  /* a sphere may not overlap its own image (2a < L); two particles or more: the
   * repulsive cut-off 2^(1/6) 2a <= L/2 (BASE_P has 2 particles of a = 4 in 32^3) */
  EXPECT_EDIT(BASE_P, "particles/radius", "16", "/particles/radius", "box",
              "overlaps its own periodic image: diameter 32 >= L_x = 32");
  EXPECT_EDIT(BASE_P, "particles/radius", "9", "/particles/radius", "cutoff",
              "with 2 particles the pair cut-off");
  {
    char *d = edit(BASE_P, "mesh/n", "[32,14,32]");
    int r = expect_err(d, "/particles/radius", "cutoff", "must be at most L_y/2 = 7", __LINE__);
    free(d);
    if (r) return 1;
  }
  EXPECT_EDIT(BASE_P, "particles/species/0/radius", "10", "/particles/species/0/radius", "cutoff",
              NULL);
  EXPECT_EDIT(BASE_P, "particles/species/0/radius", "17", "/particles/species/0/radius", "box",
              NULL);
  /* one sphere in a small cell (a simple-cubic array) is valid up to 2a < L */
  EXPECT_EDIT_OK(BASE_P, "particles/species/0/count", "1");
  /* (phi = 0.49) */
  EXPECT_EDIT2_OK(BASE_P, "particles/species/0/count", "1", "particles/radius", "15.5");
  /* the attractive cut-off is clamped to L/2 by the engine: no cutoff error */
  EXPECT_EDIT2_OK(BASE_P, "particles/lj", "{\"truncate\":\"attractive\"}", "particles/radius", "9");
  /* resolution: radius >= 2 dx */
  EXPECT_EDIT(BASE_P, "particles/radius", "1.5", "/particles/radius", "resolution",
              "2 grid spacings");
  /* a species with count 0 is not checked */
  EXPECT_EDIT_OK(BASE_P, "particles/species/1", "{\"count\":0,\"radius\":100}");
  /* fcc: (4 V / N)^(1/3) >= sqrt(2) sigma; 32^3 box, a = 4: N = 4 * 8 = 32 at a_lat = 16 */
  EXPECT_EDIT2_OK(BASE_P, "particles/init/type", "\"fcc\"", "particles/species/0/count", "32");
  /* N = 100: a_lat = 10.9 < 11.3 */
  EXPECT_EDIT2(BASE_P, "particles/init/type", "\"fcc\"", "particles/species/0/count", "100",
               "/particles/init/type", "packing", "denser than close packing");
  EXPECT_EDIT2(BASE_P, "particles/init/type", "\"random_walk\"", "particles/species/0/count", "100",
               "/particles/init/type", "packing", "fcc lattice");
  /* bcc: nn = (sqrt 3 / 2)(2 V/N)^(1/3) >= sigma = 8: N <= 2 (32 sqrt3/2/8)^3 = 83 */
  EXPECT_EDIT2_OK(BASE_P, "particles/init/type", "\"bcc\"", "particles/species/0/count", "80");
  EXPECT_EDIT2(BASE_P, "particles/init/type", "\"bcc\"", "particles/species/0/count", "90",
               "/particles/init/type", "packing", "bcc lattice");
  /* random: exclusion volume fraction <= 0.30; a = 4 in 32^3 => 0.00947 per particle */
  EXPECT_EDIT_OK(BASE_P, "particles/species/0/count", "31");
  EXPECT_EDIT(BASE_P, "particles/species/0/count", "32", "/particles/init/type", "packing",
              "random placement infeasible");
  /* an error in an unrelated section does not hide the placement rule */
  EXPECT_EDIT2(BASE_P, "particles/species/0/count", "32", "output/formats", "[\"png\"]",
               "/particles/init/type", "packing", NULL);
  /* ... but one in the particles section does (no rule on half-parsed input) */
  {
    char *d = edit2(BASE_P, "particles/species/0/count", "32", "particles/xi", "\"1\"");
    sp_spec_errors e = {0, 0, NULL};
    sp_params p;
    ASSERT_EQ_INT(sp_spec_parse(d, strlen(d), &p, &e), SP_EINVAL);
    free(d);
    ASSERT_EQ_INT(e.count, 1);
    ASSERT_STR_EQ(e.items[0].pointer, "/particles/xi");
    sp_spec_errors_free(&e);
  }
  /* the job-spec example at phi 0.29 is fine as fcc but not as random */
  {
    char *d = edit(EXAMPLE, "particles/init/type", "\"random\"");
    int r = expect_err(d, "/particles/init/type", "packing", "0.30", __LINE__);
    free(d);
    if (r) return 1;
  }
  /* mode shear: the channel */
  EXPECT_EDIT(BASE_SHEAR, "particles/xi", "13", "/particles/radius", "channel",
              "fit in the channel");
  /* a huge count is caught without placing anything */
  EXPECT_EDIT(BASE_P, "particles/species/0/count", "1000000000000", "/particles/init/type",
              "packing", NULL);
  return 0;
}

/* One document with many problems reports all of them. */
SP_TEST(many_errors) {
  const char *doc =
      "{\"schema\":\"spflow/job/"
      "0\",\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[64,63,64],\"dx\":1,\"dx\":1},"
      "\"fluid\":{\"rho\":-1,\"colour\":\"red\"},\"shear\":{\"rate\":1},"
      "\"particles\":{\"radius\":4,\"xi\":\"1\",\"species\":[{\"count\":2.5},{\"count\":1e400}]},"
      "\"time\":{\"factor\":3},\"output\":{\"formats\":[\"png\"]},\"seed\":0.5}";
  static const char *want[][2] = {
      {"/schema", "schema"},
      {"/mesh/n/1", "even"},
      {"/mesh/dx", "duplicate"},
      {"/fluid/rho", "range"},
      {"/fluid/colour", "unknown"},
      {"/particles/xi", "type"},
      {"/particles/species/0/count", "integer"},
      {"/particles/species/1/count", "finite"},
      {"/time/factor", "range"},
      {"/output/formats/0", "enum"},
      {"/seed", "integer"},
      {"/shear", "condition"},
      {"/steps", "required"},
  };
  const int nwant = (int)(sizeof want / sizeof want[0]);
  sp_params p;
  sp_spec_errors e = {0, 0, NULL};
  ASSERT_EQ_INT(sp_spec_parse(doc, strlen(doc), &p, &e), SP_EINVAL);
  for (int i = 0; i < nwant; i++)
    if (!find_err(&e, want[i][0], want[i][1])) {
      dump(doc, &e);
      ASSERT_MSG(0, "missing error %s [%s]", want[i][0], want[i][1]);
    }
  if (e.count != nwant) dump(doc, &e);
  ASSERT_EQ_INT(e.count, nwant);
  /* messages name the rule and the value received */
  ASSERT_STR_EQ(find_err(&e, "/particles/species/0/count", NULL)->msg,
                "must be an integer >= 0 (got 2.5)");
  ASSERT_STR_EQ(find_err(&e, "/fluid/rho", NULL)->msg, "must be a number > 0 (got -1)");
  sp_spec_errors_free(&e);
  /* errs == NULL still works */
  ASSERT_EQ_INT(sp_spec_parse(doc, strlen(doc), &p, NULL), SP_EINVAL);
  /* errors are appended after existing ones */
  sp_spec_errors e2 = {0, 0, NULL};
  ASSERT_EQ_INT(sp_spec_parse(doc, strlen(doc), &p, &e2), SP_EINVAL);
  ASSERT_EQ_INT(sp_spec_parse(doc, strlen(doc), &p, &e2), SP_EINVAL);
  ASSERT_EQ_INT(e2.count, 2 * nwant);
  sp_spec_errors_free(&e2);
  return 0;
}

SP_TEST(malformed_json) {
  EXPECT_ERR("{\"mode\": \"navier_stokes\", \"mesh\": {\"n\": [32, 32, 32]}", "", "parse",
             "invalid JSON at byte");
  EXPECT_ERR("{\"mode\": \"navier_stokes\",\n \"steps\": 1,,}", "", "parse", "line 2");
  EXPECT_ERR("{\"steps\": 1} {}", "", "parse", "text after the document at byte 13");
  EXPECT_ERR("", "", "parse", "empty");
  EXPECT_ERR("   ", "", "parse", NULL);
  EXPECT_ERR("[1,2]", "", "type", "must be a JSON object");
  EXPECT_ERR("\"x\"", "", "type", NULL);
  EXPECT_ERR("{'mode': 'shear'}", "", "parse", "invalid JSON at byte");
  /* what cJSON accepts but JSON does not */
  EXPECT_ERR("{\"steps\": 01}", "", "parse", "leading zero at byte 10");
  EXPECT_ERR("{\"steps\": 1.}", "", "parse", "digit must follow '.'");
  EXPECT_ERR("{\"steps\": 1.e5}", "", "parse", "digit must follow '.'");
  EXPECT_ERR("{\"steps\": -01.5}", "", "parse", "leading zero");
  EXPECT_ERR("{\"name\": \"a\tb\"}", "", "parse", "control character in a string");
  EXPECT_ERR("{\"steps\":\v1}", "", "parse", "control character outside a string");
  EXPECT_ERR("{\"name\": \"\xc3\x28\"}", "", "parse", "invalid UTF-8 at byte 10");
  EXPECT_ERR("{\"name\": \"\xed\xa0\x80\"}", "", "parse", "invalid UTF-8"); /* surrogate */
  EXPECT_ERR("{\"name\": \"\xc0\xaf\"}", "", "parse", "invalid UTF-8");     /* overlong */
  EXPECT_ERR("{\"\xff\": 1}", "", "parse", "invalid UTF-8");
  /* valid UTF-8 (2, 3 and 4 byte sequences, escapes) and number forms pass */
  EXPECT_OK("{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32],\"dx\":0.5E+0},\"steps\":1,"
            "\"name\":\"\xc3\xa9t\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80 \\u00e9\",\"seed\":0}",
            NULL);
  /* an unknown UTF-8 key is quoted whole in the message */
  EXPECT_ERR("{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1,\"\xc3\xa9\":1}",
             "/\xc3\xa9", "unknown", "unknown key \"\xc3\xa9\"");
  /* exactly one error for a malformed text */
  const char *doc = "{\"a\": tru}";
  sp_params p;
  sp_spec_errors e = {0, 0, NULL};
  ASSERT_EQ_INT(sp_spec_parse(doc, strlen(doc), &p, &e), SP_EJSON);
  ASSERT_EQ_INT(e.count, 1);
  ASSERT_STR_EQ(e.items[0].pointer, "");
  sp_spec_errors_free(&e);
  /* the length is honoured: a valid prefix of a longer buffer */
  const char *buf = "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":1}GARBAGE";
  ASSERT_EQ_INT(sp_spec_parse(buf, strlen(buf) - 7, &p, NULL), SP_OK);
  sp_params_free(&p);
  ASSERT_EQ_INT(sp_spec_parse(buf, strlen(buf), &p, NULL), SP_EJSON);
  ASSERT_EQ_INT(sp_spec_parse(NULL, 0, &p, NULL), SP_EJSON);
  return 0;
}

/* cJSON reads every number as a double and ends a string at \u0000: the
 * parser judges integers by their digits and refuses NUL, naming the field. */
/* A navier_stokes document with the texts given verbatim (edit() would go
 * through cJSON's doubles). */
static char *raw_doc(const char *n0, const char *mesh_extra, const char *steps,
                     const char *top_extra) {
  char *d = malloc(1024);
  if (d)
    snprintf(d, 1024, "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[%s,32,32]%s},\"steps\":%s%s}",
             n0, mesh_extra, steps, top_extra);
  return d;
}

SP_TEST(exact_values) {
  char *d;
#define EXPECT_RAW(n0, mesh, steps, top, ptr, rule, part)                                          \
  do {                                                                                             \
    d = raw_doc(n0, mesh, steps, top);                                                             \
    ASSERT(d);                                                                                     \
    int bad_ = expect_err(d, ptr, rule, part, __LINE__);                                           \
    free(d);                                                                                       \
    if (bad_) return 1;                                                                            \
  } while (0)
  /* 2^53 + 1 rounds to 2^53 as a double */
  EXPECT_RAW("32", "", "100", ",\"seed\":9007199254740993", "/seed", "integer",
             "got 9007199254740993");
  EXPECT_RAW("32", "", "100", ",\"seed\":9007199254740993", "/seed", "integer", "at most 2^53");
  EXPECT_RAW("32", "", "9007199254740993", "", "/steps", "integer", "at most 2^53");
  EXPECT_RAW("32", "", "100", ",\"seed\":90071992547409921", "/seed", "integer", "at most 2^53");
  EXPECT_RAW("32", "", "100", ",\"seed\":9.007199254740993e15", "/seed", "integer", "at most 2^53");
  EXPECT_RAW("32", "", "100", ",\"seed\":1e16", "/seed", "integer", "at most 2^53");
  /* 2^52 + 0.5 rounds to the integer 2^52 */
  EXPECT_RAW("32", "", "100", ",\"seed\":4503599627370496.5", "/seed", "integer",
             "got 4503599627370496.5");
  EXPECT_RAW("32", "", "1.00000000000000001", "", "/steps", "integer", NULL);
  EXPECT_RAW("32.000000000000001", "", "100", "", "/mesh/n/0", "integer", NULL);
  /* whole numbers within 2^53 pass, whatever their spelling */
  const char *ok[] = {"9007199254740992",
                      "9.007199254740992e15",
                      "90071992547409920e-1",
                      "1e3",
                      "1000.000",
                      "0.5e1",
                      "0",
                      "-0"};
  sp_params p;
  for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++) {
    char top[96];
    snprintf(top, sizeof top, ",\"seed\":%s", ok[i]);
    d = raw_doc("32", "", "100", top);
    ASSERT(d);
    if (expect_ok(d, &p, __LINE__)) return 1;
    ASSERT((double)p.seed == fabs(strtod(ok[i], NULL)));
    sp_params_free(&p);
    free(d);
  }
  d = raw_doc("3.2e1", "", "1e2", "");
  if (expect_ok(d, &p, __LINE__)) return 1;
  ASSERT(p.mesh.n[0] == 32 && p.steps == 100);
  free(d);
  /* numbers (not integers) keep cJSON's correctly rounded double */
  d = raw_doc("32", ",\"dx\":0.1000000000000000055511151231257827", "100", "");
  if (expect_ok(d, &p, __LINE__)) return 1;
  ASSERT(p.mesh.dx == 0.1);
  free(d);
  /* an escaped NUL in a value or a key: an error at that field, never a cut */
  EXPECT_RAW("32", "", "100", ",\"name\":\"a\\u0000b\"", "/name", "nul", "NUL");
  EXPECT_ERR("{\"mode\":\"shear\\u0000\",\"mesh\":{\"n\":[32,32,32]},\"steps\":100}", "/mode",
             "nul", NULL);
  EXPECT_RAW("32", "", "100", ",\"output\":{\"fields\":[\"velocity\\u0000x\"]}", "/output/fields/0",
             "nul", NULL);
  EXPECT_RAW("32", "", "100", ",\"steps\\u0000x\":5", "/steps", "nul", "key must not contain");
  /* other escapes are fine */
  d = raw_doc("32", "", "100", ",\"name\":\"a\\u0001b\\u00e9\\\\u0000\"");
  if (expect_ok(d, &p, __LINE__)) return 1;
  ASSERT_STR_EQ(p.name, "a\001b\xc3\xa9\\u0000");
  free(d);
#undef EXPECT_RAW
  return 0;
}

/* The resume rule, from the table: changing any one entry flagged
 * SP__F_RESUME (name, steps, output and everything under it) keeps two
 * specs resume-compatible; changing any other entry that is active in the
 * spec makes them incompatible, at that entry's pointer. */
typedef struct resume_count {
  int accepted, rejected, inactive;
} resume_count;

static int resume_walk(const sp__field *tab, sp_params *p, char *base, const char *ptr,
                       int resumable, resume_count *n);

/* Change the entry f at base (one scalar of it), check, restore. */
static int resume_one(const sp__field *tab, const sp__field *f, sp_params *p, char *base,
                      const char *ptr, int resumable, resume_count *n) {
  sp_params q;
  ASSERT_EQ_INT(sp_params_copy(&q, p), SP_OK);
  char *qb = (char *)&q + (base - (char *)p);
  if (base != (char *)p && (base < (char *)p || base >= (char *)p + sizeof *p)) {
    /* heap array element (init.particles): the same offset in q's copy */
    qb = (char *)q.particles.init.user + (base - (char *)p->particles.init.user);
  }
  char *a = qb + f->off;
  int changed = 1;
  switch (f->type) {
  case SP__T_INT:
  case SP__T_NUMBER:
  case SP__T_BOOL:
    sp__spec_set(a, f->store,
                 f->type == SP__T_BOOL ? !sp__spec_get(a, f->store)
                                       : sp__spec_get(a, f->store) + 1);
    break;
  case SP__T_ENUM: {
    const int v = sp__spec_int_at(qb, f->off);
    const sp__enumval *e = f->enums;
    while (e->name && e->value == v)
      e++;
    if (!e->name)
      changed = 0; /* one-value enum */
    else
      *(int *)a = e->value;
    break;
  }
  case SP__T_FLAGS: *(int *)a ^= f->enums[0].value; break;
  case SP__T_VEC:
    sp__spec_set(a, f->store,
                 f->elem == SP__T_BOOL ? !sp__spec_get(a, f->store)
                                       : sp__spec_get(a, f->store) + 1);
    break;
  case SP__T_STRING: snprintf(a, (size_t)f->n, "%s", a[0] ? "" : "x"); break;
  case SP__T_DT: *(int *)(qb + f->aux) = !*(int *)(qb + f->aux); break;
  default: changed = 0; break;
  }
  if (changed) {
    char where[320];
    const int ok = sp__spec_resume_compatible(p, &q, where, sizeof where);
    const int active = sp__spec_cond(tab, f, base);
    if (!active) {
      n->inactive++;
      if (!ok) fprintf(stderr, "%s: inactive entry rejected\n", ptr);
      ASSERT(ok);
    } else if (resumable) {
      n->accepted++;
      if (!ok) fprintf(stderr, "%s: resumable entry rejected at %s\n", ptr, where);
      ASSERT(ok);
    } else {
      n->rejected++;
      if (ok || strcmp(where, ptr))
        fprintf(stderr, "%s: change accepted / reported at %s\n", ptr, where);
      ASSERT(!ok);
      ASSERT_STR_EQ(where, ptr);
    }
    /* equality proper sees every change of an active entry */
    ASSERT(sp__spec_equal(p, &q, NULL, 0) == !active);
  }
  sp_params_free(&q);
  return 0;
}

static int resume_walk(const sp__field *tab, sp_params *p, char *base, const char *ptr,
                       int resumable, resume_count *n) {
  for (const sp__field *f = tab; f->type != SP__T_END; f++) {
    char sub[320];
    snprintf(sub, sizeof sub, "%s/%s", ptr, f->key);
    const int r = resumable || (f->flags & SP__F_RESUME);
    if (f->type == SP__T_OBJECT) {
      if (!sp__spec_cond(tab, f, base)) continue;
      if ((f->flags & SP__F_PRESENCE) && !sp__spec_int_at(base, f->aux)) continue;
      if (resume_walk(f->sub, p, base, sub, r, n)) return 1;
    } else if (f->type == SP__T_ARRAY) {
      if (!sp__spec_cond(tab, f, base)) continue;
      for (int64_t i = 0; i < sp__spec_count(f, base); i++) {
        char el[340];
        snprintf(el, sizeof el, "%s/%lld", sub, (long long)i);
        if (resume_walk(f->sub, p, sp__spec_elem(f, base, i), el, r, n)) return 1;
      }
    } else if (resume_one(tab, f, p, base, sub, r, n)) {
      return 1;
    }
  }
  return 0;
}

SP_TEST(resume_rule) {
  const char *docs[] = {BASE_SHEAR, BASE_EL, BASE_USER, EXAMPLE,
                        "{\"mode\":\"electrolyte\",\"mesh\":{\"n\":[32,32,32]},\"steps\":100,"
                        "\"electrolyte\":{\"salt\":null,\"field\":{\"type\":\"ac\","
                        "\"E\":[0.01,0,0],\"frequency\":0.01}},\"particles\":{\"radius\":4,"
                        "\"xi\":2,\"species\":[{\"count\":1,\"charge\":-10},{\"count\":1,"
                        "\"charge\":-5}]}}"};
  resume_count n = {0, 0, 0};
  for (size_t i = 0; i < sizeof docs / sizeof docs[0]; i++) {
    sp_params p;
    if (expect_ok(docs[i], &p, __LINE__)) return 1;
    if (resume_walk(sp__spec_root, &p, (char *)&p, "", 0, &n)) return 1;
    sp_params_free(&p);
  }
  fprintf(stderr, "resume rule: %d changes accepted, %d rejected, %d inactive\n", n.accepted,
          n.rejected, n.inactive);
  ASSERT(n.accepted >= 5 * 7); /* name, steps and the 5 entries of output, per document */
  ASSERT(n.rejected >= 5 * 30);
  return 0;
}

SP_TEST(derived_values) {
  sp_params p;
  /* docs/method.md §5: N = 64, dx = 1, nu = 1 => TRN 22, K2max 14.0, dt 0.0714 */
  char *d = edit(BASE_NS, "mesh/n", "[64,64,64]");
  EXPECT_OK(d, &p);
  free(d);
  sp_derived D = sp_params_derived(&p);
  const double k = 2 * M_PI * 22 / 64.0, K2 = 3 * k * k;
  ASSERT_REL(D.dt_viscous, 1 / K2, 1e-14);
  ASSERT_NEAR(D.dt, 0.0714, 1e-4);
  ASSERT_NEAR(D.box[1], 64, 0);
  ASSERT_NEAR(D.volume_fraction, 0, 0);
  ASSERT_NEAR(D.reynolds, 0, 0);
  ASSERT_NEAR(D.bjerrum_length, 0, 0);
  /* factor, nu = eta/rho, manual dt */
  p.time.factor = 0.5;
  p.fluid.eta = 2;
  p.fluid.rho = 4;
  D = sp_params_derived(&p);
  ASSERT_REL(D.dt, 0.5 / (0.5 * K2), 1e-14);
  p.time.dt_auto = 0;
  p.time.dt = 0.01;
  ASSERT_NEAR(sp_params_derived(&p).dt, 0.01, 0);
  sp_params_free(&p);

  /* shear limits dx/(S L_y) and xi/(S L_y/2) */
  d = edit(BASE_SHEAR, "shear/rate", "-2");
  EXPECT_OK(d, &p);
  free(d);
  D = sp_params_derived(&p);
  ASSERT_REL(D.dt, fmin(1.0 / (2 * 32), 1.0 / (2 * 16)), 1e-14);
  ASSERT_REL(D.reynolds, 2 * 4 * (2 * 4) * 1 / 1, 1e-14); /* U = |S| a */
  sp_params_free(&p);

  /* electrolyte: 1/(kT Gamma_max K2max), AC 0.01/f; Bjerrum, Debye, kappa a */
  d = edit(BASE_EL, "electrolyte/salt/onsager", "[2,3]");
  EXPECT_OK(d, &p);
  free(d);
  const double k32 = 2 * M_PI * 11 / 32.0, K232 = 3 * k32 * k32;
  D = sp_params_derived(&p);
  ASSERT_REL(D.dt, 1 / (3 * K232), 1e-14);
  ASSERT_REL(D.bjerrum_length, 1 / (4 * M_PI), 1e-14);
  ASSERT_NEAR(D.debye_length, 4, 0);
  ASSERT_NEAR(D.kappa_a, 1, 0);
  p.electrolyte.field_type = SP_FIELD_AC;
  p.electrolyte.field_frequency = 10;
  ASSERT_REL(sp_params_derived(&p).dt, 0.001, 1e-14);
  p.electrolyte.kT = 2;
  p.electrolyte.dielectric = 0.5;
  ASSERT_REL(sp_params_derived(&p).bjerrum_length, 1 / (4 * M_PI), 1e-14);
  sp_params_free(&p);

  /* salt-free: c = |sum Z N| / z / (V - N 4/3 pi a^3), lambda = (4 pi lB z^2 c)^-1/2 */
  d = edit(BASE_EL, "electrolyte", "{\"counterion\":{\"valence\":2}}");
  EXPECT_OK(d, &p);
  free(d);
  D = sp_params_derived(&p);
  const double vp = 2 * 4.0 / 3.0 * M_PI * 64, c = 20.0 / 2 / (32768 - vp), lb = 1 / (4 * M_PI);
  ASSERT_REL(D.volume_fraction, vp / 32768, 1e-14);
  ASSERT_REL(D.debye_length, 1 / sqrt(4 * M_PI * lb * 4 * c), 1e-14);
  ASSERT_REL(D.kappa_a, 4 / D.debye_length, 1e-14);
  p.particles.species[0].charge = 0;
  D = sp_params_derived(&p);
  ASSERT(isinf(D.debye_length));
  ASSERT_NEAR(D.kappa_a, 0, 0);
  sp_params_free(&p);

  /* Reynolds number from the Stokes settling velocity */
  d = edit(BASE_P, "gravity", "{\"g\":0.01}");
  char *e = edit(d, "particles/species/0/mass_ratio", "3");
  free(d);
  EXPECT_OK(e, &p);
  free(e);
  D = sp_params_derived(&p);
  const double F = 0.01 * 1 * 2 * 4.0 / 3.0 * M_PI * 64, U = F / (6 * M_PI * 4);
  ASSERT_REL(D.reynolds, 2 * 4 * U, 1e-14);
  /* a species force adds (here: along +y, against gravity -y) */
  p.particles.species[0].force[1] = F;
  ASSERT_NEAR(sp_params_derived(&p).reynolds, 0, 1e-15);
  p.particles.species[0].motion = SP_MOTION_FIXED;
  p.particles.species[0].velocity[0] = 0.5;
  ASSERT_REL(sp_params_derived(&p).reynolds, 2 * 4 * 0.5, 1e-14);
  sp_params_free(&p);
  return 0;
}

/* default -> JSON -> parse -> equal, for documents of every mode. */
static int round_trip_one(const char *doc) {
  sp_params p, q;
  if (expect_ok(doc, &p, __LINE__)) return 1;
  char *j1 = sp_spec_to_json(&p);
  ASSERT(j1);
  sp_spec_errors e = {0, 0, NULL};
  int rc = sp_spec_parse(j1, strlen(j1), &q, &e);
  if (rc != SP_OK) dump(j1, &e);
  sp_spec_errors_free(&e);
  ASSERT_EQ_INT(rc, SP_OK);
  char where[320];
  int eq = sp__spec_equal(&p, &q, where, sizeof where);
  if (!eq) fprintf(stderr, "differs at %s\n%s\n", where, j1);
  ASSERT(eq);
  char *j2 = sp_spec_to_json(&q);
  ASSERT(j2);
  ASSERT_STR_EQ(j1, j2);
  free(j1);
  free(j2);
  sp_params_free(&p);
  sp_params_free(&q);
  return 0;
}

SP_TEST(round_trip) {
  /* the default struct with only the required fields set */
  sp_params p = sp_params_default();
  p.mesh.n[0] = p.mesh.n[1] = p.mesh.n[2] = 16;
  p.steps = 1000;
  char *j = sp_spec_to_json(&p);
  ASSERT(j);
  sp_params q;
  ASSERT_EQ_INT(sp_spec_parse(j, strlen(j), &q, NULL), SP_OK);
  sp_params r = p;
  sp__spec_resolve(&r);
  ASSERT(sp__spec_equal(&r, &q, NULL, 0));
  ASSERT_EQ_INT(q.output.every, 10);
  ASSERT_EQ_INT(q.output.checkpoint_every, 100);
  free(j);
  sp_params_free(&q);

  if (round_trip_one(BASE_NS) || round_trip_one(BASE_P) || round_trip_one(BASE_SHEAR) ||
      round_trip_one(BASE_EL) || round_trip_one(BASE_USER) || round_trip_one(EXAMPLE))
    return 1;
  /* awkward numbers survive exactly: 0.1, 1/3, 1e-300, -0 */
  char *d = edit(BASE_P, "mesh/dx", "0.1");
  char *e = edit(d, "particles/radius", "0.33333333333333331");
  free(d);
  d = edit(e, "particles/species/0/force", "[1e-300,-0.0,6.02214076e23]");
  free(e);
  e = edit(d, "time/dt", "0.0123456789012345678");
  free(d);
  d = edit(e, "particles/xi", "0.25");
  free(e);
  e = edit(d, "mesh/n", "[128,128,128]");
  free(d);
  int rc = round_trip_one(e);
  free(e);
  if (rc) return 1;
  /* electrolyte without salt, with an AC field, everything non-default */
  if (round_trip_one(FULL)) return 1;
  return 0;
}

SP_TEST(derived_key_ignored) {
  sp_params p;
  EXPECT_OK(BASE_EL, &p);
  char *j = sp_spec_to_json(&p);
  ASSERT(j);
  cJSON *root = cJSON_Parse(j);
  ASSERT(root);
  cJSON *der = cJSON_GetObjectItemCaseSensitive(root, "derived");
  ASSERT(cJSON_IsObject(der));
  for (const sp__field *f = sp__spec_derived; f->type != SP__T_END; f++)
    ASSERT_MSG(cJSON_GetObjectItemCaseSensitive(der, f->key), "derived.%s missing", f->key);
  ASSERT_NEAR(cJSON_GetObjectItemCaseSensitive(der, "debye_length")->valuedouble, 4, 0);
  /* sections of other modes are not echoed */
  ASSERT(!cJSON_GetObjectItemCaseSensitive(root, "shear"));
  ASSERT(cJSON_GetObjectItemCaseSensitive(root, "electrolyte"));
  cJSON_Delete(root);
  free(j);
  sp_params_free(&p);
  /* derived contents are not checked: anything in the object is ignored */
  EXPECT_EDIT_OK(BASE_NS, "derived", "{\"dt\":\"whatever\",\"x\":[1]}");
  /* infinite Debye length is written as null */
  char *d = edit(BASE_EL, "electrolyte", "{}");
  char *e = edit(d, "particles/species/0/charge", "0");
  free(d);
  EXPECT_OK(e, &p);
  free(e);
  j = sp_spec_to_json(&p);
  ASSERT(strstr(j, "\"debye_length\": null"));
  ASSERT_EQ_INT(sp_spec_parse(j, strlen(j), &p, NULL), SP_OK);
  free(j);
  sp_params_free(&p);
  return 0;
}

/* Walk table and schema together: every key present, objects closed. */
static int schema_walk(const sp__field *tab, const cJSON *obj, const char *where, int defaults) {
  const cJSON *props = cJSON_GetObjectItemCaseSensitive(obj, "properties");
  ASSERT_MSG(cJSON_IsObject(props), "%s: no properties", where);
  const cJSON *ap = cJSON_GetObjectItemCaseSensitive(obj, "additionalProperties");
  ASSERT_MSG(cJSON_IsFalse(ap), "%s: additionalProperties is not false", where);
  int n = 0;
  for (const sp__field *f = tab; f->type != SP__T_END; f++, n++) {
    const cJSON *s = cJSON_GetObjectItemCaseSensitive(props, f->key);
    ASSERT_MSG(cJSON_IsObject(s), "%s.%s missing from the schema", where, f->key);
    ASSERT_MSG(cJSON_IsString(cJSON_GetObjectItemCaseSensitive(s, "description")),
               "%s.%s has no description", where, f->key);
    int has_default = cJSON_GetObjectItemCaseSensitive(s, "default") != NULL;
    if (defaults && !(f->flags & (SP__F_REQUIRED | SP__F_RESOLVED | SP__F_COND_REQ)) &&
        f->type != SP__T_OBJECT && f->type != SP__T_ARRAY && f->type != SP__T_IGNORE)
      ASSERT_MSG(has_default, "%s.%s has no default", where, f->key);
    char sub[160];
    snprintf(sub, sizeof sub, "%s.%s", where, f->key);
    if (f->type == SP__T_OBJECT && schema_walk(f->sub, s, sub, 1)) return 1;
    if (f->type == SP__T_IGNORE && schema_walk(f->sub, s, sub, 0)) return 1;
    if (f->type == SP__T_ARRAY &&
        schema_walk(f->sub, cJSON_GetObjectItemCaseSensitive(s, "items"), sub, 1))
      return 1;
  }
  ASSERT_EQ_INT(cJSON_GetArraySize(props), n);
  return 0;
}

SP_TEST(schema_valid) {
  char *s = sp_spec_schema();
  ASSERT(s);
  cJSON *root = cJSON_Parse(s);
  ASSERT_MSG(root, "schema is not valid JSON");
  ASSERT_STR_EQ(cJSON_GetObjectItemCaseSensitive(root, "$schema")->valuestring,
                "https://json-schema.org/draft/2020-12/schema");
  if (schema_walk(sp__spec_root, root, "", 1)) return 1;
  const cJSON *req = cJSON_GetObjectItemCaseSensitive(root, "required");
  ASSERT_EQ_INT(cJSON_GetArraySize(req), 3); /* mode, mesh, steps */
  /* a few specific constraints */
  ASSERT(strstr(s, "\"exclusiveMinimum\": 0"));
  ASSERT(strstr(s, "\"multipleOf\": 2"));
  ASSERT(strstr(s, "\"const\": \"spflow/job/1\""));
  ASSERT(strstr(s, "\"if\""));
  const cJSON *mesh = cJSON_GetObjectItemCaseSensitive(
      cJSON_GetObjectItemCaseSensitive(root, "properties"), "mesh");
  const cJSON *n =
      cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(mesh, "properties"), "n");
  ASSERT_NEAR(
      cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(n, "items"), "maximum")
          ->valuedouble,
      1024, 0);
  cJSON_Delete(root);
  free(s);
  return 0;
}

SP_TEST(validate_struct) {
  /* whatever parses also validates as a struct */
  const char *valid[] = {BASE_NS, BASE_P, BASE_SHEAR, BASE_EL, BASE_USER, EXAMPLE, FULL};
  for (int i = 0; i < 7; i++) {
    sp_params v;
    EXPECT_OK(valid[i], &v);
    sp_spec_errors ev = {0, 0, NULL};
    int rc = sp_params_validate(&v, &ev);
    if (rc != SP_OK) dump(valid[i], &ev);
    ASSERT_EQ_INT(rc, SP_OK);
    sp_spec_errors_free(&ev);
    sp_params_free(&v);
  }
  sp_params p = sp_params_default();
  sp_spec_errors e = {0, 0, NULL};
  /* the required fields are zero in the default struct */
  ASSERT_EQ_INT(sp_params_validate(&p, &e), SP_EINVAL);
  ASSERT(find_err(&e, "/mesh/n/0", "range"));
  ASSERT(find_err(&e, "/steps", "range"));
  sp_spec_errors_free(&e);
  p.mesh.n[0] = p.mesh.n[1] = p.mesh.n[2] = 32;
  p.steps = 10;
  ASSERT_EQ_INT(sp_params_validate(&p, &e), SP_OK);
  ASSERT_EQ_INT(e.count, 0);
  /* particles by hand: species radius 0 = particles.radius */
  p.particles.nspecies = 1;
  p.particles.radius = 4;
  p.particles.xi = 1;
  p.particles.species[0].count = 3;
  ASSERT_EQ_INT(sp_params_validate(&p, &e), SP_OK);
  p.particles.nspecies = 17;
  p.mode = 7;
  p.fluid.eta = NAN;
  p.particles.lj.powers = 9;
  ASSERT_EQ_INT(sp_params_validate(&p, &e), SP_EINVAL);
  ASSERT(find_err(&e, "/particles/species", "items"));
  ASSERT(find_err(&e, "/mode", "enum"));
  ASSERT(find_err(&e, "/fluid/eta", "finite"));
  ASSERT(find_err(&e, "/particles/lj/powers", "enum"));
  sp_spec_errors_free(&e);
  p.particles.nspecies = 1;
  p.mode = SP_MODE_NAVIER_STOKES;
  p.fluid.eta = 1;
  p.particles.lj.powers = 0;
  p.particles.radius = 20; /* cross check on the struct */
  ASSERT_EQ_INT(sp_params_validate(&p, &e), SP_EINVAL);
  ASSERT(find_err(&e, "/particles/radius", "box"));
  sp_spec_errors_free(&e);
  p.particles.radius = 4;
  p.time.dt_auto = 0;
  p.time.dt = 0;
  ASSERT_EQ_INT(sp_params_validate(&p, &e), SP_EINVAL);
  ASSERT(find_err(&e, "/time/dt", "range"));
  sp_spec_errors_free(&e);
  ASSERT_EQ_INT(sp_params_validate(&p, NULL), SP_EINVAL);
  return 0;
}

/* Allocation k fails, k = 1, 2, ... until the call succeeds: never a crash
 * or a leak (run under ASan/valgrind), always SP_ENOMEM or the normal
 * result. */
SP_TEST(oom_sweep) {
  const char *bad =
      "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32],\"dx\":-1},\"steps\":2.5,\"x\":1,"
      "\"particles\":{\"radius\":4,\"xi\":1,\"species\":[{\"count\":-1},{\"count\":1}]}}";
  const char *docs[] = {BASE_USER, EXAMPLE, bad};
  const int want[] = {SP_OK, SP_OK, SP_EINVAL};
  for (int i = 0; i < 3; i++) {
    int done = 0;
    for (long k = 1; k < 10000 && !done; k++) {
      sp_params p;
      sp_spec_errors e = {0, 0, NULL};
      sp__alloc_fail_after(k);
      int rc = sp_spec_parse(docs[i], strlen(docs[i]), &p, &e);
      sp__alloc_fail_after(0);
      ASSERT_MSG(rc == SP_ENOMEM || rc == want[i], "doc %d k %ld: rc %d", i, k, rc);
      if (rc != SP_OK) ASSERT(p.particles.init.user == NULL);
      if (rc == want[i]) done = 1;
      sp_params_free(&p);
      sp_spec_errors_free(&e);
    }
    ASSERT_MSG(done, "doc %d never succeeded", i);
  }
  /* to_json, schema, copy, validate */
  sp_params p;
  EXPECT_OK(BASE_USER, &p);
  for (long k = 1;; k++) {
    sp__alloc_fail_after(k);
    char *j = sp_spec_to_json(&p);
    sp__alloc_fail_after(0);
    if (j) {
      free(j);
      break;
    }
  }
  for (long k = 1;; k++) {
    sp__alloc_fail_after(k);
    char *s = sp_spec_schema();
    sp__alloc_fail_after(0);
    if (s) {
      free(s);
      break;
    }
  }
  sp_params q;
  sp__alloc_fail_after(1);
  ASSERT_EQ_INT(sp_params_copy(&q, &p), SP_ENOMEM);
  sp__alloc_fail_after(0);
  ASSERT(q.particles.init.user == NULL);
  for (long k = 1;; k++) {
    sp_spec_errors e = {0, 0, NULL};
    p.particles.init.user[1].r[0] = 6; /* overlap with (5, 5, 5): an error to record */
    p.particles.init.user[1].r[1] = 5;
    p.particles.init.user[1].r[2] = 5;
    sp__alloc_fail_after(k);
    int rc = sp_params_validate(&p, &e);
    sp__alloc_fail_after(0);
    sp_spec_errors_free(&e);
    ASSERT(rc == SP_ENOMEM || rc == SP_EINVAL);
    if (rc == SP_EINVAL) break;
  }
  sp_params_free(&p);
  return 0;
}

static char *slurp(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *b = calloc(1, 1 << 20);
  size_t n = fread(b, 1, (1 << 20) - 1, f);
  b[n] = '\0';
  fclose(f);
  return b;
}

static void write_file(const char *path, const char *text) {
  FILE *f = fopen(path, "wb");
  if (f) {
    fputs(text, f);
    fclose(f);
  }
}

/* The schema is a valid draft 2020-12 schema, the resolved documents
 * satisfy it and documents breaking a per-field rule do not (python3
 * jsonschema; skipped, exit 77, when it is not installed). */
SP_TEST(schema_jsonschema) {
  if (system("python3 -c 'import jsonschema' >/dev/null 2>&1") != 0) {
    fprintf(stderr, "python3 jsonschema not installed: skipped\n");
    exit(77);
  }
  char dir[] = "/tmp/sp_spec_js_XXXXXX";
  ASSERT(mkdtemp(dir));
  char path[512];
  char *schema = sp_spec_schema();
  ASSERT(schema);
  snprintf(path, sizeof path, "%s/schema.json", dir);
  write_file(path, schema);
  free(schema);
  const char *valid[] = {BASE_NS, BASE_P, BASE_SHEAR, BASE_EL, BASE_USER, EXAMPLE, FULL};
  for (int i = 0; i < 7; i++) {
    sp_params p;
    EXPECT_OK(valid[i], &p);
    char *j = sp_spec_to_json(&p);
    sp_params_free(&p);
    ASSERT(j);
    snprintf(path, sizeof path, "%s/valid_%d.json", dir, i);
    write_file(path, j);
    free(j);
    snprintf(path, sizeof path, "%s/valid_in_%d.json", dir, i);
    write_file(path, valid[i]);
  }
  static const char *bad[][3] = {
      {"mesh/n/1", "33", NULL},
      {"mesh/dx", "0", NULL},
      {"steps", "2.5", NULL},
      {"mode", "\"stokes\"", NULL},
      {"fluid/colour", "1", NULL},
      {"shear", "{\"rate\":1}", NULL},
      {"output/fields", "[\"charge\"]", NULL},
      {"time/factor", "3", NULL},
      {"time/dt", "\"fast\"", NULL},
      {"particles/species", "[]", NULL},
      {"name", "7", NULL},
      {"particles/init/particles", "[]", NULL},
  };
  const int nbad = (int)(sizeof bad / sizeof bad[0]);
  for (int i = 0; i < nbad; i++) {
    char *d = edit(BASE_P, bad[i][0], bad[i][1]);
    ASSERT(d);
    snprintf(path, sizeof path, "%s/invalid_%d.json", dir, i);
    write_file(path, d);
    free(d);
  }
  snprintf(path, sizeof path, "%s/check.py", dir);
  write_file(path, "import glob, json, sys, jsonschema\n"
                   "d = sys.argv[1]\n"
                   "s = json.load(open(d + '/schema.json'))\n"
                   "jsonschema.Draft202012Validator.check_schema(s)\n"
                   "v = jsonschema.Draft202012Validator(s)\n"
                   "bad = 0\n"
                   "for f in sorted(glob.glob(d + '/valid_*.json')):\n"
                   "    for e in v.iter_errors(json.load(open(f))):\n"
                   "        print(f, 'should be valid:', e.message); bad = 1\n"
                   "for f in sorted(glob.glob(d + '/invalid_*.json')):\n"
                   "    if v.is_valid(json.load(open(f))):\n"
                   "        print(f, 'should be invalid'); bad = 1\n"
                   "sys.exit(bad)\n");
  char cmd[1200];
  snprintf(cmd, sizeof cmd, "python3 %s/check.py %s", dir, dir);
  int rc = system(cmd);
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
  ASSERT_EQ_INT(rc, 0);
  return 0;
}

/* ---- the command line ----------------------------------------------------------- */

static int run(const char *cmd) {
  int st = system(cmd);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

SP_TEST(cli_validate) {
  char dir[] = "/tmp/sp_spec_cli_XXXXXX";
  ASSERT(mkdtemp(dir));
  char bad[256], good[256], out[256], err[256], cmd[1024];
  snprintf(bad, sizeof bad, "%s/bad.json", dir);
  snprintf(good, sizeof good, "%s/good.json", dir);
  snprintf(out, sizeof out, "%s/out.txt", dir);
  snprintf(err, sizeof err, "%s/err.txt", dir);
  write_file(bad,
             "{\"mode\":\"navier_stokes\",\"mesh\":{\"n\":[32,32,32]},\"steps\":10,"
             "\"particles\":{\"radius\":4,\"xi\":1,\"species\":[{\"count\":2.5}]},\"extra\":1}");
  write_file(good, EXAMPLE);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow validate %s >%s 2>%s", SP_BINARY_DIR, bad, out, err);
  ASSERT_EQ_INT(run(cmd), 2);
  char *e = slurp(err);
  ASSERT(e);
  ASSERT_MSG(strstr(e, "/particles/species/0/count: must be an integer >= 0 (got 2.5)"),
             "stderr: %s", e);
  ASSERT_MSG(strstr(e, "/extra: unknown key"), "stderr: %s", e);
  free(e);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow validate %s >%s 2>%s", SP_BINARY_DIR, good, out, err);
  ASSERT_EQ_INT(run(cmd), 0);
  char *o = slurp(out);
  ASSERT_MSG(strstr(o, "good.json: valid"), "stdout: %s", o);
  free(o);
  /* --resolved prints a document that validates again */
  char res[256];
  snprintf(res, sizeof res, "%s/resolved.json", dir);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow validate --resolved %s >%s", SP_BINARY_DIR, good, res);
  ASSERT_EQ_INT(run(cmd), 0);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow validate %s >%s 2>%s", SP_BINARY_DIR, res, out, err);
  ASSERT_EQ_INT(run(cmd), 0);
  /* malformed JSON and a missing file */
  write_file(bad, "{\"mode\": NaN}");
  snprintf(cmd, sizeof cmd, "%s/bin/spflow validate %s >%s 2>%s", SP_BINARY_DIR, bad, out, err);
  ASSERT_EQ_INT(run(cmd), 2);
  e = slurp(err);
  ASSERT_MSG(strstr(e, "invalid JSON at byte 9"), "stderr: %s", e);
  free(e);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow validate %s/none.json >%s 2>%s", SP_BINARY_DIR, dir, out,
           err);
  ASSERT_EQ_INT(run(cmd), 2);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow validate >%s 2>%s", SP_BINARY_DIR, out, err);
  ASSERT_EQ_INT(run(cmd), 2);
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  run(cmd);
  return 0;
}

SP_TEST(cli_schema) {
  char dir[] = "/tmp/sp_spec_cli_XXXXXX";
  ASSERT(mkdtemp(dir));
  char out[256], cmd[1024];
  snprintf(out, sizeof out, "%s/schema.json", dir);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow schema >%s", SP_BINARY_DIR, out);
  ASSERT_EQ_INT(run(cmd), 0);
  char *s = slurp(out);
  ASSERT(s);
  char *ref = sp_spec_schema();
  ASSERT_STR_EQ(s, ref);
  free(ref);
  free(s);
  snprintf(cmd, sizeof cmd, "%s/bin/spflow schema extra >%s 2>&1", SP_BINARY_DIR, out);
  ASSERT_EQ_INT(run(cmd), 2);
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  run(cmd);
  return 0;
}

SP_TEST_MAIN(T(example_parses), T(defaults_filled), T(params_default), T(wrong_type), T(non_finite),
             T(integer_rules), T(duplicate_key), T(unknown_key), T(out_of_range),
             T(missing_required), T(bad_enum), T(schema_and_name), T(mode_sections),
             T(output_fields_mode), T(user_particles), T(electrolyte_rules), T(resources_rules),
             T(impossible_configs), T(many_errors), T(malformed_json), T(exact_values),
             T(resume_rule), T(derived_values), T(round_trip), T(derived_key_ignored),
             T(schema_valid), T(schema_jsonschema), T(validate_struct), T(oom_sweep),
             T(cli_validate), T(cli_schema))

/* spflow import-udf: a KAPSEL input UDF (with its define.udf) as a job
 * document (spflow/job/1) on stdout.
 *
 * The mapping follows the input definition of KAPSEL 3/4 as the seed paper
 * lists it (§3.3 Navier_Stokes / Shear_Navier_Stokes, §4.4 Electrolyte;
 * names of both versions are accepted, e.g. gravity.direction and
 * gravity.G_direction) onto shared design job-spec.md, whose tables name the
 * KAPSEL field behind each key.  Every value is consumed as it is mapped;
 * what is left (in the chosen alternative of each select) is named on stderr
 * as not mapped, unless it is a neutral setting (OFF, NO, NONE, 0, empty).
 * Exit status: 0 converted (maybe with options named as not mapped; 2 with
 * --strict), 2 unreadable or not convertible (mode, object type, resume
 * CONTINUE) or the result is not a valid job document (its errors listed).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <cjson/cJSON.h>

#include "cli.h"
#include "spflow/sp_spec.h"
#include "udf.h"

typedef struct imp {
  cJSON *udf; /* what is left of the input */
  int unmapped, fatal;
} imp;

static void note(imp *m, int fatal, const char *path, const char *why) {
  fprintf(stderr, "import-udf: %s %s: %s\n", fatal ? "cannot convert" : "not mapped", path, why);
  if (fatal)
    m->fatal++;
  else
    m->unmapped++;
}

/* Detach the item at a dotted path ("switch.FIX_CELL.x"); NULL if absent. */
static cJSON *grab(cJSON *o, const char *path) {
  char part[128];
  const char *p = path;
  for (;;) {
    const char *dot = strchr(p, '.');
    size_t n = dot ? (size_t)(dot - p) : strlen(p);
    if (n >= sizeof part || !cJSON_IsObject(o)) return NULL;
    memcpy(part, p, n);
    part[n] = 0;
    if (!dot) return cJSON_DetachItemFromObjectCaseSensitive(o, part);
    o = cJSON_GetObjectItemCaseSensitive(o, part);
    p = dot + 1;
  }
}

static cJSON *grab_any(cJSON *o, const char *a, const char *b) {
  cJSON *x = grab(o, a);
  return x ? x : (b ? grab(o, b) : NULL);
}

static int take_num(cJSON *o, const char *path, double *out) {
  cJSON *x = grab(o, path);
  int ok = cJSON_IsNumber(x);
  if (ok) *out = x->valuedouble;
  cJSON_Delete(x);
  return ok;
}

/* a string into buf ("" when absent).  The `type` of a select stays in
 * place: leftovers() needs it to skip the alternatives not chosen. */
static const char *take_str(cJSON *o, const char *path, char *buf, size_t n) {
  const char *last = strrchr(path, '.');
  int keep = !strcmp(last ? last + 1 : path, "type");
  cJSON *x = grab(o, path);
  snprintf(buf, n, "%s", cJSON_IsString(x) ? x->valuestring : "");
  if (keep && x) {
    char parent[256];
    snprintf(parent, sizeof parent, "%.*s", last ? (int)(last - path) : 0, path);
    cJSON *p = o;
    for (char *tok = strtok(parent, "."); tok && p; tok = strtok(NULL, "."))
      p = cJSON_GetObjectItemCaseSensitive(p, tok);
    if (p) {
      cJSON_AddItemToObject(p, "type", x);
      x = NULL;
    }
  }
  cJSON_Delete(x);
  return buf;
}

static cJSON *vec3(double x, double y, double z) {
  const double v[3] = {x, y, z};
  return cJSON_CreateDoubleArray(v, 3);
}

/* {x, y, z} objects (KAPSEL Vector3d) as [x, y, z] */
static cJSON *take_vec(cJSON *o, const char *path) {
  cJSON *v = grab(o, path);
  if (!v) return NULL;
  double x = 0, y = 0, z = 0;
  take_num(v, "x", &x);
  take_num(v, "y", &y);
  take_num(v, "z", &z);
  cJSON_Delete(v);
  return vec3(x, y, z);
}

static int on(const char *s) { return !strcasecmp(s, "ON") || !strcasecmp(s, "YES"); }

/* ---- sections ---------------------------------------------------------------- */

static void map_fluid(imp *m, cJSON *ce, const char *ce_path, int mode_electrolyte, cJSON *job) {
  cJSON *mesh = cJSON_GetObjectItemCaseSensitive(job, "mesh");
  cJSON *fluid = cJSON_AddObjectToObject(job, "fluid");
  double v;
  char path[256];
  if (take_num(ce, "DX", &v)) cJSON_AddNumberToObject(mesh, "dx", v);
  if (take_num(ce, "RHO", &v)) cJSON_AddNumberToObject(fluid, "rho", v);
  if (take_num(ce, "ETA", &v)) cJSON_AddNumberToObject(fluid, "eta", v);
  if (!mode_electrolyte && take_num(ce, "kBT", &v) && v != 0) {
    snprintf(path, sizeof path, "%s.kBT", ce_path);
    note(m, 0, path, "thermal fluctuations are not in spflow/job/1 (the run is deterministic)");
  }
  const char *alpha[] = {"alpha_v", "alpha_o"};
  for (int i = 0; i < 2; i++)
    if (take_num(ce, alpha[i], &v) && v != 1) {
      snprintf(path, sizeof path, "%s.%s = %g", ce_path, alpha[i], v);
      note(m, 0, path, "no correction coefficients in spflow (the rigidity constraint is exact)");
    }
}

static void map_shear(imp *m, cJSON *ce, cJSON *job) {
  cJSON *sh = cJSON_AddObjectToObject(job, "shear");
  double rate;
  char ef[32];
  if (take_num(ce, "Shear_rate", &rate)) { /* KAPSEL 3 */
    cJSON_AddNumberToObject(sh, "rate", rate);
    return;
  }
  take_str(ce, "External_field.type", ef, sizeof ef);
  if (!strcmp(ef, "DC") && take_num(ce, "External_field.DC.Shear_rate", &rate)) {
    cJSON_AddNumberToObject(sh, "rate", rate);
  } else if (!strcmp(ef, "AC")) {
    note(m, 1, "constitutive_eq.Shear_Navier_Stokes.External_field = AC",
         "oscillatory shear is not built yet (shear.oscillation)");
  } else {
    note(m, 1, "constitutive_eq.Shear_Navier_Stokes", "no shear rate found");
  }
}

static void map_electrolyte(imp *m, cJSON *ce, cJSON *job) {
  (void)m;
  cJSON *el = cJSON_AddObjectToObject(job, "electrolyte");
  double v;
  char s[64];
  if (take_num(ce, "kBT", &v)) cJSON_AddNumberToObject(el, "kT", v);
  if (take_num(ce, "Dielectric_cst", &v)) cJSON_AddNumberToObject(el, "dielectric", v);
  take_str(ce, "INIT_profile", s, sizeof s);
  if (!s[0]) take_str(ce, "Init_profile", s, sizeof s);
  if (!strcasecmp(s, "Poisson_Boltzmann") || !strcasecmp(s, "Poisson Boltzmann"))
    cJSON_AddStringToObject(el, "init_profile", "poisson_boltzmann");
  else if (s[0])
    cJSON_AddStringToObject(el, "init_profile", "uniform");
  take_str(ce, "Add_salt.type", s, sizeof s);
  if (!strcmp(s, "salt")) {
    cJSON *salt = cJSON_AddObjectToObject(el, "salt");
    double zp = 1, zn = -1, gp = 1, gn = 1, debye = 0;
    take_num(ce, "Add_salt.salt.Valency_positive_ion", &zp);
    take_num(ce, "Add_salt.salt.Valency_negative_ion", &zn);
    take_num(ce, "Add_salt.salt.Onsager_coeff_positive_ion", &gp);
    take_num(ce, "Add_salt.salt.Onsager_coeff_negative_ion", &gn);
    /* KAPSEL writes the negative valency as a magnitude or with its sign */
    const double val[2] = {fabs(zp), -fabs(zn)}, ons[2] = {gp, gn};
    cJSON_AddItemToObject(salt, "valence", cJSON_CreateDoubleArray(val, 2));
    cJSON_AddItemToObject(salt, "onsager", cJSON_CreateDoubleArray(ons, 2));
    if (take_num(ce, "Add_salt.salt.Debye_length", &debye))
      cJSON_AddNumberToObject(salt, "debye_length", debye);
  } else if (!strcmp(s, "saltfree")) {
    cJSON_AddNullToObject(el, "salt");
    cJSON *ci = cJSON_AddObjectToObject(el, "counterion");
    if (take_num(ce, "Add_salt.saltfree.Valency_counterion", &v))
      cJSON_AddNumberToObject(ci, "valence", fabs(v));
    if (take_num(ce, "Add_salt.saltfree.Onsager_coeff_counterion", &v))
      cJSON_AddNumberToObject(ci, "onsager", v);
  }
  take_str(ce, "Electric_field.type", s, sizeof s);
  if (on(s)) {
    char kind[16];
    take_str(ce, "Electric_field.ON.type", kind, sizeof kind);
    char base[64];
    snprintf(base, sizeof base, "Electric_field.ON.%s", kind);
    cJSON *f = grab(ce, base);
    double ex = 0, ey = 0, ez = 0, freq = 0;
    take_num(f, "Ex", &ex);
    take_num(f, "Ey", &ey);
    take_num(f, "Ez", &ez);
    cJSON *field = cJSON_AddObjectToObject(el, "field");
    cJSON_AddStringToObject(field, "type", !strcmp(kind, "AC") ? "ac" : "dc");
    cJSON_AddItemToObject(field, "E", vec3(ex, ey, ez));
    if (!strcmp(kind, "AC") && take_num(f, "Frequency", &freq))
      cJSON_AddNumberToObject(field, "frequency", freq);
    cJSON_Delete(f);
  } else {
    cJSON_AddNullToObject(el, "field");
  }
}

static cJSON *map_species(imp *m, cJSON *spec, int i, int electrolyte, long long *count) {
  cJSON *sp = cJSON_CreateObject();
  double v;
  char s[64], path[160];
  *count = 0;
  if (take_num(spec, "Particle_number", &v)) *count = (long long)v;
  cJSON_AddNumberToObject(sp, "count", (double)*count);
  if (take_num(spec, "MASS_RATIO", &v)) cJSON_AddNumberToObject(sp, "mass_ratio", v);
  if (take_num(spec, "Surface_charge", &v) && v != 0) {
    if (electrolyte)
      cJSON_AddNumberToObject(sp, "charge", v);
    else {
      snprintf(path, sizeof path, "particle_spec[%d].Surface_charge = %g", i, v);
      note(m, 0, path, "charges act only in mode electrolyte");
    }
  }
  take_str(spec, "janus_axis", s, sizeof s);
  if (s[0] && strcmp(s, "NONE")) {
    snprintf(path, sizeof path, "particle_spec[%d].janus_axis = %s", i, s);
    note(m, 0, path, "Janus particles (squirmers, tumblers) are not in spflow/job/1");
  }
  return sp;
}

static void map_particles(imp *m, cJSON *u, cJSON *job, int electrolyte) {
  char ot[64];
  take_str(u, "object_type.type", ot, sizeof ot);
  cJSON *specs = NULL;
  if (ot[0] && strcmp(ot, "spherical_particle")) {
    char path[96];
    snprintf(path, sizeof path, "object_type = %s", ot);
    note(m, 1, path, "only spherical particles are in spflow/job/1");
    return;
  }
  specs = grab_any(u, "object_type.spherical_particle.Particle_spec", "particle_spec");
  if (!specs) specs = grab(u, "Particle_spec");
  cJSON *species = cJSON_CreateArray();
  long long total = 0;
  int i = 0;
  cJSON *sp;
  cJSON_ArrayForEach(sp, specs) {
    long long c;
    cJSON_AddItemToArray(species, map_species(m, sp, i++, electrolyte, &c));
    total += c;
  }
  cJSON_Delete(specs);
  double a = 0, xi = 0;
  int has_a = take_num(u, "A", &a), has_xi = take_num(u, "A_XI", &xi);
  if (total == 0 && !i) {
    cJSON_Delete(species);
    return;
  }
  cJSON *p = cJSON_AddObjectToObject(job, "particles");
  if (has_a) cJSON_AddNumberToObject(p, "radius", a);
  if (has_xi) cJSON_AddNumberToObject(p, "xi", xi);
  cJSON_AddItemToObject(p, "species", species);

  char s[64];
  take_str(u, "switch.ROTATION", s, sizeof s);
  if (s[0]) cJSON_AddBoolToObject(p, "rotation", on(s));
  cJSON *lj = cJSON_AddObjectToObject(p, "lj");
  double eps;
  if (take_num(u, "EPSILON", &eps)) cJSON_AddNumberToObject(lj, "epsilon", eps);
  take_str(u, "LJ_powers", s, sizeof s);
  if (!strcmp(s, "12:6") || !strcmp(s, "24:12") || !strcmp(s, "36:18"))
    cJSON_AddStringToObject(lj, "powers", s);
  else if (s[0]) {
    char path[96];
    snprintf(path, sizeof path, "LJ_powers = %s", s);
    note(m, 0, path, "spflow has the 12:6, 24:12 and 36:18 potentials (default 12:6 used)");
  }
  take_str(u, "switch.LJ_truncate", s, sizeof s);
  if (s[0])
    cJSON_AddStringToObject(lj, "truncate",
                            !strcmp(s, "ON")    ? "repulsive"
                            : !strcmp(s, "OFF") ? "attractive"
                                                : "none");

  cJSON *init = cJSON_AddObjectToObject(p, "init");
  take_str(u, "switch.INIT_distribution.type", s, sizeof s);
  const char *kind = !strcmp(s, "random_walk")    ? "random_walk"
                     : !strcmp(s, "FCC")          ? "fcc"
                     : !strcmp(s, "BCC")          ? "bcc"
                     : !strcmp(s, "user_specify") ? "user"
                                                  : "random";
  cJSON_AddStringToObject(init, "type", kind);
  double it;
  if (!strcmp(kind, "random_walk") &&
      take_num(u, "switch.INIT_distribution.random_walk.iteration", &it))
    cJSON_AddNumberToObject(init, "iterations", it);
  if (!strcmp(kind, "user")) {
    cJSON *list = grab(u, "switch.INIT_distribution.user_specify.Particles");
    cJSON *ps = cJSON_AddArrayToObject(init, "particles"), *q;
    cJSON_ArrayForEach(q, list) {
      cJSON *e = cJSON_CreateObject();
      cJSON *r = take_vec(q, "R"), *v = take_vec(q, "v"), *w = take_vec(q, "omega");
      if (r) cJSON_AddItemToObject(e, "r", r);
      if (v) cJSON_AddItemToObject(e, "v", v);
      if (w) cJSON_AddItemToObject(e, "omega", w);
      cJSON_Delete(grab(q, "q")); /* orientation: the spec starts at the identity */
      cJSON_AddItemToArray(ps, e);
    }
    cJSON_Delete(list);
  }
}

static void map_switches(imp *m, cJSON *u, cJSON *job) {
  cJSON *fluid = cJSON_GetObjectItemCaseSensitive(job, "fluid");
  char s[64];
  take_str(u, "switch.Stokes", s, sizeof s); /* KAPSEL 3 */
  if (s[0]) cJSON_AddBoolToObject(fluid, "advection", strstr(s, "w/o") == NULL);
  take_str(u, "switch.HYDRO_int", s, sizeof s);
  if (s[0] && strcmp(s, "Correct")) {
    char path[96];
    snprintf(path, sizeof path, "switch.HYDRO_int = %s", s);
    note(m, 0, path, "spflow always solves the Navier-Stokes equation (\"Correct\")");
  }
  cJSON *fc = grab(u, "switch.FIX_CELL");
  if (cJSON_IsString(fc)) {
    cJSON *b = cJSON_CreateArray();
    for (int i = 0; i < 3; i++)
      cJSON_AddItemToArray(b, cJSON_CreateBool(on(fc->valuestring)));
    cJSON_AddItemToObject(fluid, "fix_cell", b);
  } else if (cJSON_IsObject(fc)) {
    cJSON *b = cJSON_CreateArray();
    const char *ax[] = {"x", "y", "z"};
    for (int i = 0; i < 3; i++)
      cJSON_AddItemToArray(b, cJSON_CreateBool(on(take_str(fc, ax[i], s, sizeof s))));
    cJSON_AddItemToObject(fluid, "fix_cell", b);
  }
  cJSON_Delete(fc);
}

static void map_rest(imp *m, cJSON *u, cJSON *job) {
  double g = 0;
  char s[64];
  if (take_num(u, "gravity.G", &g) && g != 0) {
    cJSON *gr = cJSON_AddObjectToObject(job, "gravity");
    cJSON_AddNumberToObject(gr, "g", g);
    take_str(u, "gravity.direction", s, sizeof s);
    if (!s[0]) take_str(u, "gravity.G_direction", s, sizeof s);
    if (strlen(s) == 2 && strchr("+-", s[0]) && strchr("XYZxyz", s[1])) {
      char d[3] = {s[0], (char)(s[1] | 0x20), 0};
      cJSON_AddStringToObject(gr, "direction", d);
    }
  }
  cJSON_Delete(grab(u, "gravity"));
  cJSON *mesh = cJSON_GetObjectItemCaseSensitive(job, "mesh");
  const char *np[] = {"mesh.NPX", "mesh.NPY", "mesh.NPZ"};
  double n[3] = {0, 0, 0};
  for (int i = 0; i < 3; i++)
    if (take_num(u, np[i], &n[i])) n[i] = ldexp(1, (int)n[i]); /* L = 2^NP */
  cJSON_AddItemToObjectCS(mesh, "n", cJSON_CreateDoubleArray(n, 3));

  take_str(u, "time_increment.type", s, sizeof s);
  cJSON *t = cJSON_AddObjectToObject(job, "time");
  double v;
  if (!strcmp(s, "manual") && take_num(u, "time_increment.manual.delta_t", &v))
    cJSON_AddNumberToObject(t, "dt", v);
  else {
    cJSON_AddStringToObject(t, "dt", "auto");
    if (take_num(u, "time_increment.auto.factor", &v)) cJSON_AddNumberToObject(t, "factor", v);
  }

  double gts = 0, nsnap = 0;
  take_num(u, "output.GTS", &gts);
  take_num(u, "output.Num_snap", &nsnap);
  cJSON_AddNumberToObject(job, "steps", gts * nsnap); /* KAPSEL: GTS x Num_snap */
  cJSON *out = cJSON_AddObjectToObject(job, "output");
  if (gts >= 1) cJSON_AddNumberToObject(out, "every", gts);
  cJSON *formats = cJSON_AddArrayToObject(out, "formats");
  cJSON_AddItemToArray(formats, cJSON_CreateString("hdf5"));
  take_str(u, "output.AVS.type", s, sizeof s);
  if (!s[0]) take_str(u, "output.AVS", s, sizeof s);
  if (on(s)) {
    /* AVS field files are what ParaView reads: VTK is spflow's equivalent */
    cJSON_AddItemToArray(formats, cJSON_CreateString("vtk"));
    cJSON_Delete(grab(u, "output.AVS"));
  }
  take_str(u, "output.UDF", s, sizeof s);
  if (on(s))
    fprintf(stderr, "import-udf: output.UDF = ON: the particle records are in result.h5 "
                    "(H5MD particles/colloids)\n");
  take_str(u, "resume.Calculation", s, sizeof s);
  if (!s[0]) take_str(u, "resume.caclucation", s, sizeof s); /* the manual's spelling */
  if (!strcmp(s, "CONTINUE"))
    note(m, 1, "resume.Calculation = CONTINUE",
         "convert the original input, then continue with spflow run --resume CHECKPOINT");
  cJSON_Delete(grab(u, "resume"));
}

/* What is left: name every non-neutral leaf, skipping the alternatives of a
 * select that were not chosen. */
static int neutral(const cJSON *x) {
  if (cJSON_IsNumber(x)) return x->valuedouble == 0;
  if (cJSON_IsString(x))
    return !x->valuestring[0] || !strcmp(x->valuestring, "OFF") || !strcmp(x->valuestring, "NO") ||
           !strcmp(x->valuestring, "NONE");
  if (cJSON_IsArray(x)) return cJSON_GetArraySize(x) == 0;
  return 0;
}

static void leftovers(imp *m, const cJSON *x, const char *path) {
  char p[512];
  if (cJSON_IsObject(x)) {
    const cJSON *type = cJSON_GetObjectItemCaseSensitive(x, "type");
    const cJSON *c;
    cJSON_ArrayForEach(c, x) {
      if (cJSON_IsString(type) && c != type && cJSON_IsObject(c) &&
          strcmp(c->string, type->valuestring))
        continue;              /* an alternative that was not selected */
      if (c == type) continue; /* the choice itself: mapped or named where it is read */
      snprintf(p, sizeof p, "%s%s%s", path, path[0] ? "." : "", c->string);
      leftovers(m, c, p);
    }
  } else if (cJSON_IsArray(x)) {
    int i = 0;
    const cJSON *c;
    cJSON_ArrayForEach(c, x) {
      snprintf(p, sizeof p, "%s[%d]", path, i++);
      leftovers(m, c, p);
    }
  } else if (!neutral(x)) {
    char *v = cJSON_PrintUnformatted(x);
    snprintf(p, sizeof p, "%s = %s", path, v ? v : "?");
    free(v);
    note(m, 0, p, "no equivalent in spflow/job/1");
  }
}

static const char usage[] =
    "usage: spflow import-udf INPUT.udf [--strict] > job.json\n"
    "Convert a KAPSEL 3/4 input UDF into a job document (spflow/job/1) on stdout.\n"
    "The definitions come from the file's \\include{\"define.udf\"} (relative to it) or its\n"
    "own def sections; every option that cannot be mapped is named on stderr.\n"
    "\n"
    "options:\n"
    "  --strict      exit 2 when any option is not mapped\n"
    "  -h, --help    this text\n"
    "\n"
    "Mapped: constitutive_eq (Navier_Stokes, Shear_Navier_Stokes, Electrolyte with their\n"
    "DX, RHO, ETA, shear rate, kBT, Dielectric_cst, INIT_profile, Add_salt, Electric_field),\n"
    "object_type / particle_spec (Particle_number, MASS_RATIO, Surface_charge), A, A_XI,\n"
    "gravity, EPSILON, LJ_powers, mesh (2^NP), time_increment, switch (ROTATION, Stokes,\n"
    "LJ_truncate, INIT_distribution, FIX_CELL), output (GTS x Num_snap = steps, GTS =\n"
    "output.every, AVS = vtk), resume (NEW only).\n"
    "\n"
    "environment: none.  exit status: 0 converted, 2 not convertible or invalid\n";

int sp_cli_import_udf(int argc, char **argv) {
  const char *path = NULL;
  int strict = 0;
  if (sp_cli_wants_help(argc, argv)) {
    fputs(usage, stdout);
    return SP_EXIT_OK;
  }
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--strict"))
      strict = 1;
    else if (!path && argv[i][0] != '-')
      path = argv[i];
    else {
      fprintf(stderr, "spflow import-udf: unexpected argument %s (spflow import-udf --help)\n",
              argv[i]);
      return SP_EXIT_USAGE;
    }
  }
  if (!path) {
    fprintf(stderr, "usage: spflow import-udf INPUT.udf [--strict] > job.json\n");
    return SP_EXIT_USAGE;
  }
  char msg[512];
  imp m = {sp_udf_read(path, msg, sizeof msg), 0, 0};
  if (!m.udf) {
    fprintf(stderr, "spflow import-udf: %s\n", msg);
    return SP_EXIT_USAGE;
  }
  cJSON *u = m.udf, *job = cJSON_CreateObject();
  const char *slash = strrchr(path, '/');
  cJSON_AddStringToObject(job, "name", slash ? slash + 1 : path);
  char ce_type[64], ce_path[128];
  take_str(u, "constitutive_eq.type", ce_type, sizeof ce_type);
  snprintf(ce_path, sizeof ce_path, "constitutive_eq.%s", ce_type);
  cJSON *ce = grab(u, ce_path);
  const char *mode = !strcmp(ce_type, "Navier_Stokes")         ? "navier_stokes"
                     : !strcmp(ce_type, "Shear_Navier_Stokes") ? "shear"
                     : !strcmp(ce_type, "Electrolyte")         ? "electrolyte"
                                                               : NULL;
  if (!mode) {
    char p[160];
    snprintf(p, sizeof p, "constitutive_eq = %s", ce_type[0] ? ce_type : "(missing)");
    note(&m, 1, p, "spflow has Navier_Stokes, Shear_Navier_Stokes and Electrolyte");
    mode = "navier_stokes";
  }
  cJSON_AddStringToObject(job, "mode", mode);
  cJSON_AddObjectToObject(job, "mesh");
  int electrolyte = !strcmp(mode, "electrolyte");
  map_fluid(&m, ce, ce_path, electrolyte, job);
  if (!strcmp(mode, "shear")) map_shear(&m, ce, job);
  if (electrolyte) map_electrolyte(&m, ce, job);
  leftovers(&m, ce, ce_path);
  cJSON_Delete(ce);
  cJSON_Delete(grab(u, "constitutive_eq")); /* the alternatives not chosen */
  map_particles(&m, u, job, electrolyte);
  map_switches(&m, u, job);
  map_rest(&m, u, job);
  if (!cJSON_GetObjectItemCaseSensitive(job, "particles")) {
    cJSON_Delete(grab(u, "A"));
    cJSON_Delete(grab(u, "A_XI"));
    cJSON_Delete(grab(u, "EPSILON"));
    cJSON_Delete(grab(u, "LJ_powers"));
    cJSON_Delete(grab(u, "switch.LJ_truncate"));
    cJSON_Delete(grab(u, "switch.ROTATION"));
    cJSON_Delete(grab(u, "switch.INIT_distribution"));
  }
  cJSON_Delete(grab(u, "object_type"));
  leftovers(&m, u, "");
  cJSON_Delete(u);

  char *text = cJSON_Print(job);
  cJSON_Delete(job);
  if (!text) return SP_EXIT_FAILED;
  int rc = SP_EXIT_OK;
  if (m.fatal) {
    fprintf(stderr, "spflow import-udf: %s: %d option%s cannot be converted\n", path, m.fatal,
            m.fatal == 1 ? "" : "s");
    rc = SP_EXIT_USAGE;
  } else {
    sp_params p;
    sp_spec_errors errs = {0, 0, NULL};
    if (sp_spec_parse(text, strlen(text), &p, &errs) != SP_OK) {
      for (int i = 0; i < errs.count; i++)
        fprintf(stderr, "import-udf: the converted document: %s: %s\n",
                errs.items[i].pointer[0] ? errs.items[i].pointer : "/", errs.items[i].msg);
      rc = SP_EXIT_USAGE;
    } else {
      sp_params_free(&p);
    }
    sp_spec_errors_free(&errs);
  }
  if (rc == SP_EXIT_OK && strict && m.unmapped) rc = SP_EXIT_USAGE;
  if (m.unmapped)
    fprintf(stderr, "spflow import-udf: %s: %d option%s not mapped (named above)\n", path,
            m.unmapped, m.unmapped == 1 ? "" : "s");
  printf("%s\n", text);
  free(text);
  return rc;
}

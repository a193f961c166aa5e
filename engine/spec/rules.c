/* spflow engine (spec): cross-field rules of a job.
 *
 * Source: docs/job-spec.md ("A configuration that cannot be built ... is an
 * error at validation time"), docs/method.md §5 (time step, salt) and §6
 * (initial configurations).
 *
 * Rules (rule id in brackets; each skipped when a section it reads already
 * had a per-field error, so one mistake is not reported twice):
 *   [resolution] every species radius a >= 2 dx; xi >= 2 dx in mode
 *                electrolyte; salt.debye_length >= dx.
 *   [box]        a sphere does not overlap its own periodic image:
 *                2a < L_d on every axis (one sphere in a small cell is the
 *                simple-cubic array of Zick & Homsy 1982, up to phi = 0.52);
 *                user positions inside [0, L_d).
 *   [cutoff]     with two particles or more, the repulsive pair cut-off
 *                r_c = 2^(1/p) (a_i + a_j) of the largest pair is at most
 *                L_min / 2, so each pair has one nearest image (core/forces.c;
 *                the attractive cut-off is clamped to L_min / 2 there).
 *                KAPSEL's 2a <= L/2 mixed the two and refused the arrays.
 *   [channel]    mode shear: a particle with its interface fits between the
 *                walls, 2 a + 2 xi <= L_y; user positions keep a <= y <= L_y - a.
 *   [count]      init.particles has one entry per particle.
 *   [overlap]    user particles do not overlap: |r_i - r_j| >= a_i + a_j
 *                (minimum image; no image in y in mode shear).
 *   [packing]    fcc / random_walk: the lattice constant of N sites in the
 *                volume, (4 V / N)^(1/3), is >= sqrt(2) sigma_max (KAPSEL:
 *                "beyond close packing"); bcc: (sqrt(3)/2) (2 V / N)^(1/3)
 *                >= sigma_max; random: the volume fraction of the exclusion
 *                spheres (random sequential addition rejects centres closer
 *                than 1.05 sigma, i.e. spheres of radius 1.05 a) is at most
 *                0.30, safely below the RSA jamming limit 0.38 where
 *                placement stalls.  V is the volume available to centres
 *                (mode shear: L_x (L_y - 2 a_max) L_z).  These are necessary
 *                conditions; init.c still detects the rest at run time.
 *   [mode]       output.fields charge/potential/ions and a non-zero species
 *                charge only in mode electrolyte.
 *   [neutrality] salt-free: colloid charges all of one sign (docs/method.md §5).
 *   [stability]  mode electrolyte, numeric dt: dt <= 2 T, T the smaller of
 *                the viscous and ion-diffusion limits (explicit terms).
 *   [window]     output.average_from: in [0, 1) a fraction, else an integer
 *                step below steps (docs/job-spec.md "output").
 *   [ranks]      resources.ranks <= min(nx, ny): the distributed engine
 *                cuts x into slabs in real space and y in spectral space
 *                (docs/scaling.md), every rank holds at least one plane.
 *   [nodes]      resources.nodes <= resources.ranks.
 *   [partition]  resources.partition holds only letters, digits, "_", "-"
 *                and "." (it becomes a batch script's #SBATCH line).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rules.h"
/* ---- error helper ------------------------------------------------------- */

typedef struct sp__xctx {
  sp_spec_errors *errs;
  int *nerr;
  int oom;
} sp__xctx;

__attribute__((format(printf, 4, 5))) static void xerr(sp__xctx *x, const char *ptr,
                                                       const char *rule, const char *fmt, ...) {
  char msg[384];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  (*x->nerr)++;
  if (sp__spec_error_add(x->errs, ptr, rule, "%s", msg) != SP_OK) x->oom = 1;
}

static const char *g(double v, char *buf) {
  sp__spec_fmt_double(v, buf, 32);
  return buf;
}

unsigned sp__spec_sections_of(const sp_spec_errors *e, int from) {
  static const struct {
    const char *name;
    unsigned bit;
  } map[] = {{"mode", SP__SEC_MODE},
             {"mesh", SP__SEC_MESH},
             {"fluid", SP__SEC_FLUID},
             {"shear", SP__SEC_SHEAR},
             {"electrolyte", SP__SEC_ELECTROLYTE},
             {"particles", SP__SEC_PARTICLES},
             {"gravity", SP__SEC_GRAVITY},
             {"time", SP__SEC_TIME},
             {"steps", SP__SEC_STEPS},
             {"output", SP__SEC_OUTPUT}};
  unsigned m = 0;
  if (!e) return 0;
  for (int i = from; i < e->count; i++) {
    const char *p = e->items[i].pointer;
    if (p[0] != '/') {
      m |= SP__SEC_ALL; /* whole document */
      continue;
    }
    size_t n = strcspn(p + 1, "/");
    unsigned bit = SP__SEC_OTHER;
    for (size_t k = 0; k < sizeof map / sizeof map[0]; k++)
      if (strlen(map[k].name) == n && strncmp(p + 1, map[k].name, n) == 0) bit = map[k].bit;
    m |= bit;
  }
  return m;
}

/* ---- geometry shared by the rules and the derived numbers --------------- */

static double species_radius(const sp_params *p, int s) { return sp_params_species_radius(p, s); }

static int nspecies(const sp_params *p) { return sp__spec_nspecies(p); }

/* Largest radius among species with particles; 0 without particles. */
static double max_radius(const sp_params *p) {
  double a = 0;
  for (int s = 0; s < nspecies(p); s++)
    if (p->particles.species[s].count > 0 && species_radius(p, s) > a) a = species_radius(p, s);
  return a;
}

/* Pointer of species s's radius: the species' own key if it differs from
 * particles.radius, else particles.radius. */
static void radius_ptr(const sp_params *p, int s, char *buf, size_t n) {
  if (species_radius(p, s) == p->particles.radius)
    snprintf(buf, n, "/particles/radius");
  else
    snprintf(buf, n, "/particles/species/%d/radius", s);
}

static const char *mode_name(int m) {
  return m == SP_MODE_SHEAR ? "shear" : m == SP_MODE_ELECTROLYTE ? "electrolyte" : "navier_stokes";
}

/* ---- rules --------------------------------------------------------------- */

static void check_sizes(const sp_params *p, sp__xctx *x) {
  const double dx = p->mesh.dx;
  char b1[32], b2[32], b3[32], ptr[64];
  int base_done_res = 0, base_done_box = 0;
  for (int s = 0; s < nspecies(p); s++) {
    if (p->particles.species[s].count <= 0) continue;
    const double a = species_radius(p, s);
    const int is_base = a == p->particles.radius;
    radius_ptr(p, s, ptr, sizeof ptr);
    if (a < 2 * dx && !(is_base && base_done_res)) {
      xerr(x, ptr, "resolution",
           "must be at least 2 grid spacings (2 dx = %s) to resolve the particle (got %s)",
           g(2 * dx, b1), g(a, b2));
      base_done_res |= is_base;
    }
    for (int d = 0; d < 3; d++) {
      const double L = p->mesh.n[d] * dx;
      if (2 * a >= L && !(is_base && base_done_box)) {
        xerr(x, ptr, "box",
             "the sphere overlaps its own periodic image: diameter %s >= L_%c = %s (needs 2a < L)",
             g(2 * a, b1), "xyz"[d], g(L, b3));
        base_done_box |= is_base;
        break;
      }
    }
  }
  /* distinct pairs: one nearest image within the repulsive cut-off */
  const double amax = max_radius(p);
  if (sp_params_nparticles(p) >= 2 && amax > 0 && p->particles.lj.truncate == SP_LJ_REPULSIVE &&
      !base_done_box) {
    /* the potential minimum 2^(1/p) sigma of the 2p:p potential (core/forces.c;
     * the spec layer sits below core, so the ratio is restated here) */
    const int pw = p->particles.lj.powers == SP_LJ_24_12   ? 12
                   : p->particles.lj.powers == SP_LJ_36_18 ? 18
                                                           : 6;
    const double rc = pow(2.0, 1.0 / pw) * 2 * amax;
    double lmin = HUGE_VAL;
    int dmin = 0;
    for (int d = 0; d < 3; d++)
      if (p->mesh.n[d] * dx < lmin) lmin = p->mesh.n[d] * dx, dmin = d;
    int smax = 0;
    for (int s2 = 0; s2 < nspecies(p); s2++)
      if (p->particles.species[s2].count > 0 && species_radius(p, s2) == amax) {
        smax = s2;
        break;
      }
    radius_ptr(p, smax, ptr, sizeof ptr);
    if (rc > lmin / 2)
      xerr(x, ptr, "cutoff",
           "with %lld particles the pair cut-off r_c = %s (2^(1/p) x 2 a_max) must be at most "
           "L_%c/2 = %s, so each pair interacts through one nearest image",
           (long long)sp_params_nparticles(p), g(rc, b1), "xyz"[dmin], g(lmin / 2, b2));
  }
  if (p->mode == SP_MODE_ELECTROLYTE && nspecies(p) > 0 && p->particles.xi < 2 * dx)
    xerr(x, "/particles/xi", "resolution", "must be >= 2 dx = %s in mode electrolyte (got %s)",
         g(2 * dx, b1), g(p->particles.xi, b2));
  if (sp_params_walls(p) && nspecies(p) > 0) {
    const double a = max_radius(p), Ly = p->mesh.n[1] * dx;
    if (a > 0 && 2 * a + 2 * p->particles.xi > Ly)
      xerr(x, "/particles/radius", "channel",
           "particles must fit in the channel: 2 a + 2 xi = %s > L_y = %s",
           g(2 * a + 2 * p->particles.xi, b1), g(Ly, b2));
  }
}

static void check_mode_only(const sp_params *p, sp__xctx *x) {
  char b[32], ptr[64];
  if (p->mode == SP_MODE_ELECTROLYTE) return;
  static const struct {
    int bit;
    const char *name;
  } ef[] = {{SP_OUT_CHARGE, "charge"}, {SP_OUT_POTENTIAL, "potential"}, {SP_OUT_IONS, "ions"}};
  for (size_t i = 0; i < sizeof ef / sizeof ef[0]; i++)
    if (p->output.fields & ef[i].bit)
      xerr(x, "/output/fields", "mode",
           "\"%s\" is only available in mode electrolyte (mode is \"%s\")", ef[i].name,
           mode_name(p->mode));
  for (int s = 0; s < nspecies(p); s++)
    if (p->particles.species[s].charge != 0) {
      snprintf(ptr, sizeof ptr, "/particles/species/%d/charge", s);
      xerr(x, ptr, "mode", "is only used in mode electrolyte; must be 0 with mode \"%s\" (got %s)",
           mode_name(p->mode), g(p->particles.species[s].charge, b));
    }
}

static void check_electrolyte(const sp_params *p, sp__xctx *x) {
  char b1[32], b2[32], b3[32];
  if (p->mode != SP_MODE_ELECTROLYTE) return;
  if (!p->electrolyte.has_salt) {
    int pos = -1, neg = -1;
    for (int s = 0; s < nspecies(p); s++) {
      if (p->particles.species[s].count <= 0) continue;
      if (p->particles.species[s].charge > 0 && pos < 0) pos = s;
      if (p->particles.species[s].charge < 0 && neg < 0) neg = s;
    }
    if (pos >= 0 && neg >= 0)
      xerr(x, "/particles/species", "neutrality",
           "salt-free electrolyte needs colloid charges of one sign, the counter-ions have one "
           "valence (species %d has %s, species %d has %s); add electrolyte.salt",
           pos, g(p->particles.species[pos].charge, b1), neg,
           g(p->particles.species[neg].charge, b2));
  } else if (p->electrolyte.salt_debye_length < p->mesh.dx) {
    xerr(x, "/electrolyte/salt/debye_length", "resolution",
         "must be >= dx = %s to resolve the double layer (got %s)", g(p->mesh.dx, b1),
         g(p->electrolyte.salt_debye_length, b2));
  }
  if (!p->time.dt_auto) {
    const double T =
        fmin(1.0 / (p->fluid.eta / p->fluid.rho * sp__spec_k2max(p)), sp__spec_dt_diffusion(p));
    if (p->time.dt > 2 * T)
      xerr(x, "/time/dt", "stability",
           "must be <= 2 T = %s in mode electrolyte, T = min(1/(nu K2max), 1/(kT Gamma_max "
           "K2max)), the explicit viscous and ion-diffusion limits (got %s; T = %s)",
           g(2 * T, b1), g(p->time.dt, b2), g(T, b3));
  }
}

/* Volume available to particle centres; 0 if none. */
static double centre_volume(const sp_params *p, double L[3]) {
  for (int d = 0; d < 3; d++)
    L[d] = p->mesh.n[d] * p->mesh.dx;
  double Ly = L[1];
  if (sp_params_walls(p)) Ly -= 2 * max_radius(p);
  return Ly > 0 ? L[0] * Ly * L[2] : 0;
}

static void check_packing(const sp_params *p, sp__xctx *x) {
  char b1[32], b2[32], b3[32];
  const int64_t N = sp_params_nparticles(p);
  /* one sphere always has a place (the box rule keeps 2a < L) */
  if (N <= 1 || p->particles.init.type == SP_INIT_USER) return;
  double L[3];
  const double V = centre_volume(p, L);
  if (V <= 0) return; /* reported by the channel rule */
  const double sigma = 2 * max_radius(p);
  const char *where = sp_params_walls(p) ? "the channel" : "the box";
  switch (p->particles.init.type) {
  case SP_INIT_FCC:
  case SP_INIT_RANDOM_WALK: {
    const double alat = cbrt(4 * V / (double)N);
    if (alat < sqrt(2.0) * sigma)
      xerr(x, "/particles/init/type", "packing",
           "fcc lattice denser than close packing: %lld particles in %s give a lattice "
           "constant (4 V/N)^(1/3) = %s < sqrt(2) sigma = %s (sigma = 2 a_max)",
           (long long)N, where, g(alat, b1), g(sqrt(2.0) * sigma, b2));
    break;
  }
  case SP_INIT_BCC: {
    const double alat = cbrt(2 * V / (double)N), nn = 0.5 * sqrt(3.0) * alat;
    if (nn < sigma)
      xerr(x, "/particles/init/type", "packing",
           "bcc lattice denser than close packing: %lld particles in %s give a "
           "nearest-neighbour distance (sqrt(3)/2) (2 V/N)^(1/3) = %s < sigma = %s",
           (long long)N, where, g(nn, b1), g(sigma, b2));
    break;
  }
  case SP_INIT_RANDOM: {
    double vex = 0;
    for (int s = 0; s < nspecies(p); s++) {
      if (p->particles.species[s].count <= 0) continue;
      const double r = 1.05 * species_radius(p, s);
      vex += (double)p->particles.species[s].count * 4.0 / 3.0 * M_PI * r * r * r;
    }
    const double phi_ex = vex / V;
    if (phi_ex > 0.30)
      xerr(x, "/particles/init/type", "packing",
           "random placement infeasible: the volume fraction of the exclusion spheres (radius "
           "1.05 a, random sequential addition) in %s is %s > 0.30, too close to the jamming "
           "limit 0.38 (nominal volume fraction %s); use fcc, bcc or random_walk",
           where, g(phi_ex, b1), g(phi_ex / (1.05 * 1.05 * 1.05), b2));
    (void)b3;
    break;
  }
  default: break;
  }
}

typedef struct {
  double x;
  int64_t i;
} sp__xsort;

static int cmp_x(const void *a, const void *b) {
  double u = ((const sp__xsort *)a)->x, v = ((const sp__xsort *)b)->x;
  return u < v ? -1 : u > v ? 1 : 0;
}

/* Minimum-image separation of user particles i and j (no image in y with
 * walls). */
static double user_dist(const sp_params *p, const double L[3], int64_t i, int64_t j) {
  const sp_user_particle *u = p->particles.init.user;
  double r2 = 0;
  for (int d = 0; d < 3; d++) {
    double dd = u[i].r[d] - u[j].r[d];
    if (!(sp_params_walls(p) && d == 1)) dd -= L[d] * nearbyint(dd / L[d]);
    r2 += dd * dd;
  }
  return sqrt(r2);
}

/* Report user particles i and j if they overlap (the first 10 pairs in
 * full, the rest counted in *more). */
static void overlap_pair(const sp_params *p, sp__xctx *x, const double L[3], const double *rad,
                         int64_t i, int64_t j, int64_t *reported, int64_t *more) {
  if (i > j) {
    int64_t t = i;
    i = j;
    j = t;
  }
  const double dist = user_dist(p, L, i, j);
  if (!(dist < rad[i] + rad[j])) return;
  if (*reported >= 10) {
    (*more)++;
    return;
  }
  char ptr[96], b1[32], b2[32];
  snprintf(ptr, sizeof ptr, "/particles/init/particles/%lld", (long long)j);
  xerr(x, ptr, "overlap", "overlaps particle %lld: distance %s < a_i + a_j = %s", (long long)i,
       g(dist, b1), g(rad[i] + rad[j], b2));
  (*reported)++;
}

static int check_user(const sp_params *p, sp__xctx *x) {
  char b1[32], b2[32], b3[32], ptr[96];
  if (p->particles.init.type != SP_INIT_USER || nspecies(p) == 0) return SP_OK;
  const int64_t N = sp_params_nparticles(p), nu = p->particles.init.nuser;
  if (nu != N) {
    xerr(x, "/particles/init/particles", "count",
         "must have one entry per particle: %lld particles (sum of species counts), got %lld "
         "entries",
         (long long)N, (long long)nu);
    return SP_OK;
  }
  if (N == 0 || !p->particles.init.user) return SP_OK;
  const sp_user_particle *u = p->particles.init.user;
  double L[3];
  centre_volume(p, L);
  double *rad = sp__malloc((size_t)N * sizeof *rad);
  sp__xsort *xs = sp__malloc((size_t)N * sizeof *xs);
  if (!rad || !xs) {
    sp__free(rad);
    sp__free(xs);
    return SP_ENOMEM;
  }
  int64_t k = 0;
  for (int s = 0; s < nspecies(p); s++)
    for (int64_t c = 0; c < p->particles.species[s].count && k < N; c++)
      rad[k++] = species_radius(p, s);

  int inside = 1;
  for (int64_t i = 0; i < N; i++) {
    snprintf(ptr, sizeof ptr, "/particles/init/particles/%lld/r", (long long)i);
    int out = 0;
    for (int d = 0; d < 3; d++)
      out |= !(u[i].r[d] >= 0 && u[i].r[d] < L[d]);
    if (out) {
      xerr(x, ptr, "box", "must lie inside the box [0, L) with L = [%s, %s, %s] (got [%s, %s, %s])",
           g(L[0], b1), g(L[1], b2), g(L[2], b3), g(u[i].r[0], (char[32]){0}),
           g(u[i].r[1], (char[32]){0}), g(u[i].r[2], (char[32]){0}));
      inside = 0;
    } else if (sp_params_walls(p) && (u[i].r[1] < rad[i] || u[i].r[1] > L[1] - rad[i])) {
      xerr(x, ptr, "channel",
           "must keep the particle between the walls: a <= y <= L_y - a = %s "
           "(a = %s, got y = %s)",
           g(L[1] - rad[i], b1), g(rad[i], b2), g(u[i].r[1], b3));
      inside = 0;
    }
    xs[i].x = u[i].r[0];
    xs[i].i = i;
  }

  /* Overlaps by sort and sweep along x (cutoff 2 a_max <= L_x/2, so the
   * direct and the wrapped-around neighbours are distinct pairs). */
  const double cut = 2 * max_radius(p);
  if (inside && cut <= L[0] / 2) {
    qsort(xs, (size_t)N, sizeof *xs, cmp_x);
    int64_t reported = 0, more = 0;
    for (int64_t a = 0; a < N; a++) {
      for (int64_t b = a + 1; b < N && xs[b].x - xs[a].x < cut; b++)
        overlap_pair(p, x, L, rad, xs[a].i, xs[b].i, &reported, &more);
      /* wrapped pairs: xs[a] near 0, xs[b] near L_x */
      for (int64_t b = N - 1; b > a && xs[a].x + L[0] - xs[b].x < cut; b--)
        overlap_pair(p, x, L, rad, xs[a].i, xs[b].i, &reported, &more);
    }
    if (more)
      xerr(x, "/particles/init/particles", "overlap", "%lld more overlapping pairs not listed",
           (long long)more);
  }
  sp__free(rad);
  sp__free(xs);
  return SP_OK;
}

static void check_window(const sp_params *p, sp__xctx *x) {
  char b1[32], b2[32];
  const double f = p->output.average_from;
  if (f < 1) return;
  if (f != floor(f))
    xerr(x, "/output/average_from", "window",
         "must be a fraction in [0, 1) or an integer step number (got %s)", g(f, b1));
  else if (f >= (double)p->steps)
    xerr(x, "/output/average_from", "window",
         "the averaging window must start before the last step: step %s >= steps = %s", g(f, b1),
         g((double)p->steps, b2));
}

static void check_resources(const sp_params *p, unsigned skip, sp__xctx *x) {
  if (!p->resources.present) return;
  int nmin = p->mesh.n[0] < p->mesh.n[1] ? p->mesh.n[0] : p->mesh.n[1];
  if (!(skip & SP__SEC_MESH) && p->resources.ranks > nmin)
    xerr(x, "/resources/ranks", "ranks",
         "must be at most min(nx, ny) = %d (each rank holds at least one x plane and one y "
         "plane), got %d",
         nmin, p->resources.ranks);
  if (p->resources.nodes > p->resources.ranks)
    xerr(x, "/resources/nodes", "nodes", "must be at most resources.ranks = %d, got %d",
         p->resources.ranks, p->resources.nodes);
  for (const char *c = p->resources.partition; *c; c++)
    if (!((*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || (*c >= '0' && *c <= '9') ||
          *c == '_' || *c == '-' || *c == '.')) {
      xerr(x, "/resources/partition", "partition",
           "may hold only letters, digits, \"_\", \"-\" and \".\" (got \"%s\")",
           p->resources.partition);
      break;
    }
}

int sp__spec_cross_check(const sp_params *p, unsigned skip, sp_spec_errors *errs, int *nerr) {
  int dummy = 0;
  sp__xctx x = {errs, nerr ? nerr : &dummy, 0};
  const int start = *x.nerr;
  const unsigned geo = SP__SEC_MODE | SP__SEC_MESH | SP__SEC_PARTICLES;
  if (!(skip & geo)) check_sizes(p, &x);
  if (!(skip & (SP__SEC_MODE | SP__SEC_OUTPUT | SP__SEC_PARTICLES))) check_mode_only(p, &x);
  if (!(skip & (geo | SP__SEC_ELECTROLYTE | SP__SEC_FLUID | SP__SEC_TIME)))
    check_electrolyte(p, &x);
  if (!(skip & (SP__SEC_OUTPUT | SP__SEC_STEPS))) check_window(p, &x);
  /* Placement rules assume sizes are sane: run them only if the rules
   * above passed. */
  const int failed = *x.nerr - start;
  if (!(skip & geo) && failed == 0) {
    check_packing(p, &x);
    if (check_user(p, &x) != SP_OK) x.oom = 1;
  } else if (!(skip & geo) && p->particles.init.type == SP_INIT_USER && nspecies(p) > 0 &&
             p->particles.init.nuser != sp_params_nparticles(p)) {
    xerr(&x, "/particles/init/particles", "count",
         "must have one entry per particle: %lld particles (sum of species counts), got %lld "
         "entries",
         (long long)sp_params_nparticles(p), (long long)p->particles.init.nuser);
  }
  if (!(skip & SP__SEC_OTHER)) check_resources(p, skip, &x);
  return x.oom ? SP_ENOMEM : SP_OK;
}

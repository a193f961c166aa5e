/* spflow engine (spec): operations on a whole sp_params -- defaults, copy,
 * resolution of the defaults that depend on other fields, and equality over
 * the table (tests; the resume rule: every entry but those flagged
 * SP__F_RESUME).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ops.h"

void sp__spec_fill_defaults(const sp__field *tab, char *base) {
  for (const sp__field *f = tab; f->type != SP__T_END; f++) {
    char *a = base + f->off;
    switch (f->type) {
    case SP__T_OBJECT:
      if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 0;
      sp__spec_fill_defaults(f->sub, base);
      if (f->flags & SP__F_PRESENCE) *(int *)(base + f->aux) = 0;
      break;
    case SP__T_ARRAY:
      if (f->flags & SP__F_HEAP) {
        *(void **)a = NULL;
        *(int64_t *)(base + f->aux) = 0;
      } else {
        for (int i = 0; i < f->nmax; i++)
          sp__spec_fill_defaults(f->sub, a + (size_t)i * f->stride);
        *(int *)(base + f->aux) = 0;
      }
      break;
    case SP__T_INT:
    case SP__T_NUMBER:
    case SP__T_BOOL:
    case SP__T_ENUM:
    case SP__T_FLAGS: sp__spec_set(a, f->store, f->dflt[0]); break;
    case SP__T_VEC:
      for (int i = 0; i < f->n; i++)
        sp__spec_set(a + i * sp__spec_store_size(f->store), f->store, f->dflt[i]);
      break;
    case SP__T_STRING: a[0] = '\0'; break;
    case SP__T_DT:
      *(int *)(base + f->aux) = 1;
      *(double *)a = 0;
      break;
    default: break;
    }
  }
}

sp_params sp_params_default(void) {
  sp_params p;
  memset(&p, 0, sizeof p);
  sp__spec_fill_defaults(sp__spec_root, (char *)&p);
  return p;
}

void sp_params_free(sp_params *p) {
  if (!p) return;
  sp__free(p->particles.init.user);
  p->particles.init.user = NULL;
  p->particles.init.nuser = 0;
}

int sp_params_copy(sp_params *dst, const sp_params *src) {
  sp_user_particle *u = NULL;
  int64_t n = src->particles.init.nuser;
  if (src->particles.init.user && n > 0) {
    u = sp__malloc((size_t)n * sizeof *u);
    if (!u) {
      *dst = *src;
      dst->particles.init.user = NULL;
      dst->particles.init.nuser = 0;
      return SP_ENOMEM;
    }
    memcpy(u, src->particles.init.user, (size_t)n * sizeof *u);
  }
  *dst = *src;
  dst->particles.init.user = u;
  if (!u) dst->particles.init.nuser = 0;
  return SP_OK;
}

int64_t sp_params_nparticles(const sp_params *p) {
  int64_t n = 0;
  int ns = p->particles.nspecies;
  if (ns > SP_MAX_SPECIES) ns = SP_MAX_SPECIES;
  for (int s = 0; s < ns; s++)
    if (p->particles.species[s].count > 0) n += p->particles.species[s].count;
  return n;
}

int sp__spec_nspecies(const sp_params *p) {
  int ns = p->particles.nspecies;
  return ns < 0 ? 0 : ns > SP_MAX_SPECIES ? SP_MAX_SPECIES : ns;
}

double sp_params_species_radius(const sp_params *p, int s) {
  if (s < 0 || s >= SP_MAX_SPECIES) return p->particles.radius;
  double r = p->particles.species[s].radius;
  return r > 0 ? r : p->particles.radius;
}

void sp__spec_resolve(sp_params *p) {
  if (p->output.every == 0) p->output.every = p->steps / 100 > 1 ? p->steps / 100 : 1;
  if (p->output.checkpoint_every == -1) {
    double c = 10.0 * (double)p->output.every;
    p->output.checkpoint_every =
        c > SP__INT_MAX_EXACT ? (int64_t)SP__INT_MAX_EXACT : 10 * p->output.every;
  }
  if (p->output.particles_every == -1) p->output.particles_every = p->output.every;
  if (p->output.particles_every == -1) p->output.particles_every = p->output.every;
  int ns = p->particles.nspecies;
  if (ns > SP_MAX_SPECIES) ns = SP_MAX_SPECIES;
  for (int s = 0; s < ns; s++)
    if (p->particles.species[s].radius == 0) p->particles.species[s].radius = p->particles.radius;
  if (p->mode == SP_MODE_SHEAR) p->fluid.fix_cell[1] = 1;
}

/* Entries flagged with a bit of skip are not compared. */
static int equal_walk(const sp__field *tab, const char *a, const char *b, unsigned skip,
                      sp__spec_ctx *c) {
  size_t len = c->plen;
  for (const sp__field *f = tab; f->type != SP__T_END; f++) {
    if (f->flags & skip) continue;
    int ca = sp__spec_cond(tab, f, a), cb = sp__spec_cond(tab, f, b);
    sp__spec_ctx_key(c, f->key);
    int eq = 1;
    if (ca != cb) {
      eq = 0;
    } else if (!ca) {
      eq = 1;
    } else {
      const char *pa = a + f->off, *pb = b + f->off;
      switch (f->type) {
      case SP__T_INT:
      case SP__T_NUMBER:
      case SP__T_BOOL:
      case SP__T_ENUM:
      case SP__T_FLAGS: eq = memcmp(pa, pb, sp__spec_store_size(f->store)) == 0; break;
      case SP__T_VEC: eq = memcmp(pa, pb, (size_t)f->n * sp__spec_store_size(f->store)) == 0; break;
      case SP__T_STRING: eq = strcmp(pa, pb) == 0; break;
      case SP__T_DT:
        eq = sp__spec_int_at(a, f->aux) == sp__spec_int_at(b, f->aux) &&
             (sp__spec_int_at(a, f->aux) || memcmp(pa, pb, sizeof(double)) == 0);
        break;
      case SP__T_OBJECT:
        if (f->flags & SP__F_PRESENCE) {
          int xa = sp__spec_int_at(a, f->aux) != 0, xb = sp__spec_int_at(b, f->aux) != 0;
          if (xa != xb) {
            eq = 0;
            break;
          }
          if (!xa) break;
        }
        if (!equal_walk(f->sub, a, b, skip, c)) return 0;
        break;
      case SP__T_ARRAY: {
        int64_t na = sp__spec_count(f, a), nb = sp__spec_count(f, b);
        if (na != nb) {
          eq = 0;
          break;
        }
        for (int64_t i = 0; i < na; i++) {
          size_t l2 = c->plen;
          sp__spec_ctx_index(c, i);
          if (!equal_walk(f->sub, sp__spec_elem(f, (char *)a, i), sp__spec_elem(f, (char *)b, i),
                          skip, c))
            return 0;
          sp__spec_ctx_pop(c, l2);
        }
        break;
      }
      default: break;
      }
    }
    if (!eq) return 0;
    sp__spec_ctx_pop(c, len);
  }
  return 1;
}

static int equal_ptr(const sp_params *a, const sp_params *b, unsigned skip, char *where, size_t n) {
  sp__spec_ctx c;
  memset(&c, 0, sizeof c);
  int eq = equal_walk(sp__spec_root, (const char *)a, (const char *)b, skip, &c);
  if (where && n) snprintf(where, n, "%s", eq ? "" : c.ptr);
  return eq;
}

int sp__spec_equal(const sp_params *a, const sp_params *b, char *where, size_t n) {
  return equal_ptr(a, b, 0, where, n);
}

int sp__spec_resume_compatible(const sp_params *a, const sp_params *b, char *where, size_t n) {
  /* compare effective values: a spec built in code may leave the resolved
   * defaults (species radius, ...) at 0, a parsed one never does */
  sp_params ra = *a, rb = *b; /* shallow: the user arrays are only read */
  sp__spec_resolve(&ra);
  sp__spec_resolve(&rb);
  return equal_ptr(&ra, &rb, SP__F_RESUME, where, n);
}

/* spflow engine: the run driver behind `spflow run` (docs/job-spec.md
 * "output", "Observables", "Resuming"; README.md "Results of a run").
 *
 * Writes into the output directory:
 *   spec.json        the resolved spec with its "derived" block
 *   log.txt          human-readable log (appended on resume)
 *   observables.csv  one row per output.observables_every steps, %.17g
 *   result.h5/.xmf   snapshots every output.every steps (fields), H5MD particle
 *                    frames every output.particles_every steps (default: with
 *                    the snapshots); result.xmf lists the particle frames at
 *                    snapshot steps
 *   vtk/             .vti/.vtp per snapshot and .pvd series, when asked
 *   checkpoint.h5    every output.checkpoint_every steps, at the end, on stop
 *   summary.json     averages over the rows with step > S, S from
 *                    output.average_from (default: the last three quarters,
 *                    KAPSEL's "excluding the initial one fourth"), with a
 *                    block-average standard error, and the final values
 *
 * Resume: the checkpoint restores the state at step S; rows and frames
 * after S are dropped and rewritten, so the files of a resumed run equal
 * those of an uninterrupted one.
 *
 * On MPI ranks (issue 10, docs/scaling.md) every rank runs this driver:
 * rank 0 alone writes log.txt, observables.csv, summary.json, spec.json,
 * result.xmf and VTK (their fields gathered from the ranks' x-slabs) and
 * reports progress; result.h5 (every rank writes its x-slab of each field,
 * parallel HDF5) and the checkpoint are written by all ranks together.  The ranks
 * agree once per step on a stop request (a signal reaches one rank, or
 * reaches them milliseconds apart) and on failures (the message of the
 * lowest failing rank is the one logged), so they always take the same
 * branch and no rank is left waiting in a collective call.
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "io.h"
#include "sim.h"

typedef struct sp_runner {
  const sp_run_opts *o;
  sp_comm *comm; /* the driver's own copy of the ranks (NULL: one process) */
  int rank0;     /* this process writes the files */
  sp_sim *sim;
  FILE *log;
  FILE *csv;
  char *dir;
  char *spec_json;
  sp_h5_result *h5;
  sp_vtk_series *vtk;
  float *fbuf; /* transposed field buffer, [nz][ny][nx][3] (rank 0; distributed: VTK only) */
  float *lbuf; /* distributed: the local x-slabs of the fields, [nz][ny][nxl][3] */
  int want_h5, want_vtk; /* the output formats (every rank knows them) */
  float *slab;           /* distributed: one component of the local x-slab, [nz][ny][nxl] */
  float *gath;           /* distributed, rank 0: one gathered component, the ranks' slabs in turn */
  double *obs;           /* current observables row */
  const char **obs_names;
} sp_runner;

static double sp__now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sp__rlog(sp_runner *r, int level, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void sp__rlog(sp_runner *r, int level, const char *fmt, ...) {
  char line[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(line, sizeof line, fmt, ap);
  va_end(ap);
  if (r->log) {
    time_t t = time(NULL);
    struct tm tm;
    gmtime_r(&t, &tm);
    char ts[32];
    strftime(ts, sizeof ts, "%Y-%m-%dT%H:%M:%SZ", &tm);
    fprintf(r->log, "%s %s\n", ts, line);
    fflush(r->log);
  }
  if (r->o->log && r->rank0) r->o->log(level, line, r->o->log_ud);
}

static char *sp__path(const sp_runner *r, const char *name) {
  size_t n = strlen(r->dir) + strlen(name) + 2;
  char *p = sp__malloc(n);
  if (p) snprintf(p, n, "%s/%s", r->dir, name);
  return p;
}

/* ---- observables.csv ---------------------------------------------------- */

/* Open observables.csv: a new file with its header, or on resume the old
 * file cut after the row of step `keep_step`. */
static int sp__csv_open(sp_runner *r, int64_t keep_step, sp_error *err) {
  char *path = sp__path(r, "observables.csv");
  if (!path) return sp__seterr(err, SP_ENOMEM, "", "out of memory");
  const int nobs = sp_sim_observable_count(r->sim);
  char *kept = NULL;
  size_t kept_len = 0;
  if (keep_step >= 0) {
    FILE *f = fopen(path, "r");
    if (f) {
      size_t cap = 1 << 16;
      kept = sp__malloc(cap);
      char line[1 << 14];
      int first = 1;
      while (kept && fgets(line, sizeof line, f)) {
        if (!first) {
          long long st = strtoll(line, NULL, 10);
          if (st > keep_step) break;
        }
        first = 0;
        size_t l = strlen(line);
        if (kept_len + l + 1 > cap) {
          cap = 2 * (kept_len + l + 1);
          char *nk = sp__realloc(kept, cap);
          if (!nk) {
            sp__free(kept);
            kept = NULL;
            break;
          }
          kept = nk;
        }
        memcpy(kept + kept_len, line, l);
        kept_len += l;
      }
      fclose(f);
    }
  }
  r->csv = fopen(path, "w");
  sp__free(path);
  if (!r->csv) {
    sp__free(kept);
    return sp__seterr(err, SP_EIO, "output", "cannot write %s/observables.csv: %s", r->dir,
                      strerror(errno));
  }
  if (kept && kept_len) {
    fwrite(kept, 1, kept_len, r->csv);
  } else {
    for (int i = 0; i < nobs; i++)
      fprintf(r->csv, "%s%s", sp_sim_observable_name(r->sim, i), i + 1 < nobs ? "," : "\n");
  }
  sp__free(kept);
  fflush(r->csv);
  return SP_OK;
}

static int sp__csv_row(sp_runner *r) {
  if (!r->csv) return SP_OK; /* not rank 0 */
  const int nobs = sp_sim_observable_count(r->sim);
  for (int i = 0; i < nobs; i++) {
    if (i == 0)
      fprintf(r->csv, "%lld", (long long)r->obs[0]);
    else
      fprintf(r->csv, ",%.17g", r->obs[i]);
  }
  fputc('\n', r->csv);
  return ferror(r->csv) ? SP_EIO : SP_OK;
}

/* ---- snapshots ------------------------------------------------------------- */

/* Transpose a real field (component stride ncomp) from the engine's
 * [x][y][z] padded layout into VTK order [z][y][x][ncomp] (the local
 * x-slab: nx = nxl). */
static void sp__transpose(const sp_grid *g, const double *src, int comp, int ncomp, float *dst,
                          int clip01) {
  const int nx = g->nxl, ny = g->n[1], nz = g->n[2];
#pragma omp parallel for schedule(static)
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++) {
        double v = src[sp__ridx(g, i, j, k)];
        if (clip01 && v > 1.0) v = 1.0;
        dst[(((size_t)k * ny + j) * nx + i) * ncomp + comp] = (float)v;
      }
}

/* The sink of sp__state_fields: each field transposed into the next part
 * of the float buffer. */
typedef struct sp_snap {
  const sp_grid *g;
  sp_runner *r;
  float *buf, *lbuf;       /* whole fields (rank 0), local slabs (distributed) */
  sp_io_field f[8], lf[8]; /* the same fields, whole and local */
  int n;
} sp_snap;

/* Distributed: component c of the ranks' x-slabs, gathered on rank 0 in
 * rank order (= x order: FFTW-MPI gives rank r the r-th slab), into dst at
 * stride ncomp. */
static int sp__snap_gather(sp_snap *sn, const double *src, int c, int ncomp, int clip01) {
  sp_runner *r = sn->r;
  const sp_grid *g = sn->g;
  const int nx = g->n[0], ny = g->n[1], nz = g->n[2];
  sp__transpose(g, src, 0, 1, r->slab, clip01);
  const int P = sp__comm_size(r->comm);
  size_t cnt[P];
  int rc = sp__comm_gather_floats(r->comm, r->slab, (size_t)g->nxl * ny * nz, r->gath, cnt);
  if (rc || !r->rank0) return rc;
  const float *q = r->gath;
  for (int rk = 0, x0 = 0; rk < P; rk++) {
    const int nxl = (int)(cnt[rk] / ((size_t)ny * nz));
    for (int k = 0; k < nz; k++)
      for (int j = 0; j < ny; j++, q += nxl)
        for (int i = 0; i < nxl; i++)
          sn->buf[(((size_t)k * ny + j) * nx + x0 + i) * ncomp + c] = q[i];
    x0 += nxl;
  }
  return SP_OK;
}

static int sp__snap_field(void *ud, const char *name, int ncomp, const double *const comp[3],
                          int clip01) {
  sp_snap *sn = ud;
  if (sn->n >= (int)(sizeof sn->f / sizeof *sn->f)) return SP_EINVAL;
  const sp_grid *g = sn->g;
  for (int c = 0; c < ncomp; c++) {
    if (!sn->r->comm) {
      sp__transpose(g, comp[c], c, ncomp, sn->buf, clip01);
      continue;
    }
    sp__transpose(g, comp[c], c, ncomp, sn->lbuf, clip01);
    int rc = sn->r->want_vtk ? sp__snap_gather(sn, comp[c], c, ncomp, clip01) : SP_OK;
    if (rc) return rc;
  }
  sn->lf[sn->n] = (sp_io_field){name, ncomp, sn->lbuf};
  sn->f[sn->n++] = (sp_io_field){name, ncomp, sn->buf};
  if (sn->buf) sn->buf += (size_t)ncomp * (size_t)g->ntot;
  if (sn->lbuf) sn->lbuf += (size_t)ncomp * (size_t)g->nxl * g->n[1] * g->n[2];
  return SP_OK;
}

/* A snapshot (fields, in result.h5 and VTK, with the particles in VTK) when
 * fields is set, and a particle frame in result.h5 when parts is set
 * (output.particles_every, independent of the snapshots).  A particle
 * frame alone is written by rank 0 only: the particles are replicated. */
static int sp__snapshot(sp_runner *r, int fields_too, int parts_too, sp_error *err) {
  sp_sim *s = r->sim;
  const sp_grid *g = &s->fl.g;
  sp_snap sn = {g, r, r->fbuf, r->lbuf, {{0}}, {{0}}, 0};
  int rc = fields_too ? sp__state_fields(s, s->p.output.fields, sp__snap_field, &sn) : SP_OK;
  if (rc)
    return sp__seterr(err, rc, "", "snapshot at step %lld: the fields failed", (long long)s->step);
  sp_io_field *fields = sn.f;
  const int nf = sn.n;
  sp_io_grid iog = {{g->n[0], g->n[1], g->n[2]}, g->dx, {0, 0, 0}, s->walls};
  sp_io_particles parts = {s->np, s->pos, s->img, s->vel,  s->omg,
                           s->q,  s->fh,  s->th,  s->spec, s->rad};
  sp_io_particles *h5parts = parts_too ? &parts : NULL;
#ifdef SP_HAVE_MPI
  if (r->comm && r->want_h5 && fields_too)
    rc = sp__h5_result_write_dist(r->h5, r->dir, s->step, s->time, sn.lf, nf, h5parts, g->n, g->x0,
                                  g->nxl, r->comm, err);
  else
#endif
      if (r->h5 && (fields_too || parts_too))
    rc = sp__h5_result_write(r->h5, s->step, s->time, fields, nf, h5parts, err);
  if (!rc && r->vtk && fields_too)
    rc = sp__vtk_write(r->vtk, &iog, s->step, s->time, fields, nf, &parts, err);
  return rc;
}

/* ---- summary.json ------------------------------------------------------------ *
 * Averages over the rows with step > S: S = output.average_from when it is an
 * integer step, floor(average_from x steps) when it is a fraction in [0, 1)
 * (default 0.25: steps/4, as before the option existed).  The standard error
 * comes from 10 block averages of m/10 consecutive rows (Flyvbjerg &
 * Petersen, J. Chem. Phys. 91, 461 (1989)): honest for a correlated series
 * when a block is longer than its correlation time, which is why the block
 * length is written next to it. */
static int64_t sp__average_start(const sp_params *p) {
  const double f = p->output.average_from;
  return f >= 1 ? (int64_t)f : (int64_t)floor(f * (double)p->steps);
}

static int sp__write_summary(sp_runner *r, double wall_s, const char *state, sp_error *err) {
  char *path = sp__path(r, "observables.csv");
  if (!path) return sp__seterr(err, SP_ENOMEM, "", "out of memory");
  FILE *f = fopen(path, "r");
  sp__free(path);
  const int nobs = sp_sim_observable_count(r->sim);
  const int64_t steps = r->sim->p.steps, start = sp__average_start(&r->sim->p);
  size_t nrows = 0, cap = 0;
  double *rows = NULL;
  if (f) {
    char line[1 << 14];
    int first = 1;
    while (fgets(line, sizeof line, f)) {
      if (first) {
        first = 0;
        continue;
      }
      if (nrows == cap) {
        cap = cap ? 2 * cap : 1024;
        double *nr = sp__realloc(rows, cap * (size_t)nobs * sizeof(double));
        if (!nr) {
          fclose(f);
          sp__free(rows);
          return sp__seterr(err, SP_ENOMEM, "", "out of memory");
        }
        rows = nr;
      }
      char *q = line;
      for (int i = 0; i < nobs; i++) {
        rows[nrows * nobs + i] = strtod(q, &q);
        if (*q == ',') q++;
      }
      nrows++;
    }
    fclose(f);
  }
  size_t buflen = 4096 + (size_t)nobs * 200;
  char *out = sp__malloc(buflen);
  if (!out) {
    sp__free(rows);
    return sp__seterr(err, SP_ENOMEM, "", "out of memory");
  }
  size_t n = 0;
#define SP__W(...) n += (size_t)snprintf(out + n, buflen - n, __VA_ARGS__)
  SP__W("{\n  \"schema\": \"spflow/summary/1\",\n  \"state\": \"%s\",\n", state);
  SP__W("  \"step\": %lld,\n  \"steps\": %lld,\n  \"time\": %.17g,\n  \"dt\": %.17g,\n",
        (long long)r->sim->step, (long long)steps, r->sim->time, r->sim->dt);
  SP__W("  \"wall_seconds\": %.6g,\n  \"average_from_step\": %lld,\n", wall_s, (long long)start);
  /* rows in the averaging window */
  size_t first = 0;
  while (first < nrows && rows[first * nobs] <= (double)start)
    first++;
  const size_t m = nrows - first;
  const int nblocks = 10;
  const size_t brows = m >= (size_t)nblocks ? m / nblocks : 0;
  SP__W("  \"average_from\": %.17g,\n", r->sim->p.output.average_from);
  SP__W("  \"stderr_blocks\": %d,\n  \"block_rows\": %zu,\n  \"block_steps\": %lld,\n", nblocks,
        brows, (long long)brows * (long long)r->sim->p.output.observables_every);
  SP__W("  \"average_rows\": %zu,\n  \"averages\": {", m);
  for (int i = 2; i < nobs; i++) {
    double mean = 0;
    for (size_t k = first; k < nrows; k++)
      mean += rows[k * nobs + i];
    mean = m ? mean / (double)m : NAN;
    double se = NAN;
    const int nb = nblocks;
    if (brows) {
      double bm[10], bmean = 0;
      const size_t bl = brows;
      for (int b = 0; b < nb; b++) {
        double sum = 0;
        for (size_t k = 0; k < bl; k++)
          sum += rows[(first + b * bl + k) * nobs + i];
        bm[b] = sum / (double)bl;
        bmean += bm[b] / nb;
      }
      double var = 0;
      for (int b = 0; b < nb; b++)
        var += (bm[b] - bmean) * (bm[b] - bmean);
      se = sqrt(var / (nb * (nb - 1)));
    }
    SP__W("%s\n    \"%s\": {\"mean\": ", i > 2 ? "," : "", sp_sim_observable_name(r->sim, i));
    if (isfinite(mean))
      SP__W("%.17g", mean);
    else
      SP__W("null");
    SP__W(", \"stderr\": ");
    if (isfinite(se))
      SP__W("%.6g", se);
    else
      SP__W("null");
    SP__W("}");
  }
  SP__W("\n  },\n  \"final\": {");
  for (int i = 0; i < nobs; i++) {
    double v = nrows ? rows[(nrows - 1) * nobs + i] : NAN;
    SP__W("%s\n    \"%s\": ", i ? "," : "", sp_sim_observable_name(r->sim, i));
    if (isfinite(v))
      SP__W("%.17g", v);
    else
      SP__W("null");
  }
  SP__W("\n  }\n}\n");
#undef SP__W
  sp__free(rows);
  char *sp = sp__path(r, "summary.json");
  int rc = sp ? sp__write_file_atomic(sp, out, n, err) : SP_ENOMEM;
  sp__free(sp);
  sp__free(out);
  return rc;
}

/* The ranks agree on rc (base/comm.c); serially rc itself. */
static int sp__agree(sp_runner *r, int rc, sp_error *err) {
  return sp__comm_agree(r->comm, rc, err);
}

/* Max over the ranks of a flag (stop requested, progress due). */
static int64_t sp__agree_flag(sp_runner *r, int64_t v) {
  if (sp__comm_max_i64(r->comm, &v, 1) != SP_OK) return 1;
  return v;
}

static int sp__checkpoint(sp_runner *r, sp_error *err) {
  char *path = sp__path(r, "checkpoint.h5");
  if (!path) return sp__seterr(err, SP_ENOMEM, "", "out of memory");
  int rc = sp_sim_save_checkpoint(r->sim, path);
  sp__free(path);
  if (rc) return sp__seterr(err, rc, "", "%s", sp_sim_errmsg(r->sim));
  sp__rlog(r, 1, "checkpoint at step %lld", (long long)r->sim->step);
  return SP_OK;
}

static void sp__progress(sp_runner *r, const char *event, int64_t step0, double t0) {
  if (!r->o->progress || !r->rank0) return;
  const sp_sim *s = r->sim;
  const double el = sp__now() - t0;
  const int64_t done = s->step - step0, left = s->p.steps - s->step;
  sp_progress pr = {0};
  pr.step = s->step;
  pr.steps = s->p.steps;
  pr.time = s->time;
  pr.fraction = s->p.steps ? (double)s->step / (double)s->p.steps : 1.0;
  pr.steps_per_s = (el > 0 && done > 0) ? (double)done / el : 0;
  pr.eta_s = pr.steps_per_s > 0 ? (double)left / pr.steps_per_s : -1;
  pr.nobs = sp_sim_observable_count(s);
  pr.obs_names = r->obs_names;
  pr.obs = r->obs;
  pr.event = event;
  if (r->o->progress(&pr, r->o->progress_ud)) {
    if (r->o->stop) atomic_store(r->o->stop, 1);
  }
}

static int sp__mkdir_p(const char *dir) {
  char buf[4096];
  snprintf(buf, sizeof buf, "%s", dir);
  for (char *q = buf + 1; *q; q++) {
    if (*q == '/') {
      *q = 0;
      if (mkdir(buf, 0755) != 0 && errno != EEXIST) return -1;
      *q = '/';
    }
  }
  if (mkdir(buf, 0755) != 0 && errno != EEXIST) return -1;
  return 0;
}

static void sp__runner_free(sp_runner *r) {
  if (r->csv) fclose(r->csv);
  if (r->h5) sp__h5_result_close(r->h5, NULL);
  if (r->vtk) sp__vtk_series_close(r->vtk);
  if (r->log) fclose(r->log);
  sp_sim_destroy(r->sim);
  sp__comm_destroy(r->comm);
  sp__free(r->slab);
  sp__free(r->gath);
  sp__free(r->lbuf);
  free(r->spec_json);
  sp__free(r->dir);
  sp__free(r->fbuf);
  sp__free(r->obs);
  sp__free(r->obs_names);
}

/* Text of a whole small file (sp__malloc'ed), or NULL when unreadable. */
static char *sp__slurp(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *buf = NULL;
  size_t n = 0, cap = 0, k;
  char chunk[8192];
  while ((k = fread(chunk, 1, sizeof chunk, f)) > 0) {
    if (n + k + 1 > cap) {
      cap = 2 * (n + k + 1);
      char *nb = realloc(buf, cap);
      if (!nb) {
        free(buf);
        fclose(f);
        return NULL;
      }
      buf = nb;
    }
    memcpy(buf + n, chunk, k);
    n += k;
  }
  fclose(f);
  if (buf) buf[n] = '\0';
  return buf;
}

/* The simulation with its FFT plans.  A resumed run plans as the run that
 * wrote the checkpoint did, from the checkpoint's wisdom, whatever
 * o->sim.fft_planning says: that keeps it bit for bit.  A new run with
 * measured plans starts from the wisdom cache o->fft_wisdom_file (plans
 * measured once per machine, grid and thread count) and adds its own. */
static sp_sim *sp__run_create(sp_runner *r, const sp_params *p, sp_error *err) {
  const sp_run_opts *o = r->o;
  sp_sim_opts so = o->sim;
  char *wis = NULL;
  const char *from = "";
  if (o->resume) {
    int pl;
    /* each rank reads the file: a rank that cannot (a node without the
     * file) must not leave the others in sp_sim_create's collectives */
    if (sp__agree(r, sp_checkpoint_fft_planning(o->resume, &pl, &wis, err), err)) {
      free(wis);
      return NULL;
    }
    if (pl != so.fft_planning)
      sp__rlog(r, 1, "FFT planning %s, as in the checkpoint (not %s)", sp__state_planning_names[pl],
               sp__state_planning_names[so.fft_planning]);
    so.fft_planning = pl;
    from = "the checkpoint's";
  } else if (so.fft_planning != SP_FFT_ESTIMATE && o->fft_wisdom_file) {
    wis = sp__slurp(o->fft_wisdom_file);
    from = "the cached";
  }
  so.fft_wisdom = wis;
  sp_sim *s = sp_sim_create(p, &so, err);
  free(wis);
  if (!s) return NULL;
  const int pl = sp_sim_fft_planning(s), hit = sp_sim_fft_from_wisdom(s);
  if (pl != so.fft_planning)
    sp__rlog(r, 1,
             "FFT planning estimate, not %s: the grid is spread over MPI ranks, where a measured "
             "plan is one rank count's and a checkpoint must resume bit for bit on any",
             sp__state_planning_names[so.fft_planning]);
  sp__rlog(r, 1, "FFT plans: %s with %d thread%s, %.3f s%s%s%s", sp__state_planning_names[pl],
           s->threads, s->threads > 1 ? "s" : "", sp_sim_fft_planning_seconds(s),
           hit ? " (from " : "", hit ? from : "", hit ? " wisdom)" : "");
  if (pl == SP_FFT_ESTIMATE || hit) return s;
  if (o->resume) {
    sp__rlog(r, 2,
             "warning: the checkpoint's FFT wisdom has no plan for this grid and thread count "
             "(written with another --threads, or on another machine): the plans were measured "
             "again, and the resumed run may differ from an uninterrupted one in the last bits");
  } else if (o->fft_wisdom_file) {
    sp_error e2 = {0};
    const char *w = sp_sim_fft_wisdom(s);
    char *dir = sp__strdup(o->fft_wisdom_file);
    char *slash = dir ? strrchr(dir, '/') : NULL;
    if (slash && slash != dir) {
      *slash = '\0';
      (void)sp__mkdir_p(dir);
    }
    sp__free(dir);
    if (w && sp__write_file_atomic(o->fft_wisdom_file, w, strlen(w), &e2))
      sp__rlog(r, 2, "warning: FFT wisdom not cached: %s", e2.msg);
    else if (w)
      sp__rlog(r, 1, "FFT wisdom cached in %s", o->fft_wisdom_file);
  }
  return s;
}

int sp_run(const sp_params *p, const sp_run_opts *o, sp_error *err) {
  sp_error lerr = {0};
  if (!err) err = &lerr;
  sp_runner r = {0};
  r.o = o;
  int rc = SP_OK;
  const char *state = "failed";
  if (!o || !o->out_dir || !*o->out_dir)
    return sp__seterr(err, SP_EINVAL, "out", "an output directory is required");
  if (sp__mkdir_p(o->out_dir) != 0)
    return sp__seterr(err, SP_EIO, "out", "cannot create output directory %s: %s", o->out_dir,
                      strerror(errno));
  if (o->sim.mpi_comm && !(r.comm = sp__comm_create(o->sim.mpi_comm, err))) return err->code;
  r.rank0 = sp__comm_rank(r.comm) == 0;
  r.dir = sp__strdup(o->out_dir);
  char *lp = r.dir ? sp__path(&r, "log.txt") : NULL;
  if (!lp) {
    sp__runner_free(&r);
    return sp__seterr(err, SP_ENOMEM, "", "out of memory");
  }
  if (r.rank0) r.log = fopen(lp, o->resume ? "a" : "w");
  sp__free(lp);
  rc = sp__agree(&r, r.rank0 && !r.log ? SP_EIO : SP_OK, err);
  if (rc) {
    sp__seterr(err, SP_EIO, "out", "cannot write %s/log.txt: %s", o->out_dir, strerror(errno));
    goto done;
  }
  sp__rlog(&r, 1, "spflow %s: %s run of \"%s\" into %s", SP_VERSION_STRING,
           o->resume ? "resumed" : "new", p->name, o->out_dir);
  r.sim = sp__run_create(&r, p, err);
  rc = sp__agree(&r, r.sim ? SP_OK : err->code ? err->code : SP_EINVAL, err);
  if (rc) {
    rc = err->code ? err->code : SP_EINVAL;
    sp__rlog(&r, 3, "error: %s", err->msg);
    goto done;
  }
  sp_sim *s = r.sim;
  if (sp__comm_size(r.comm) > 1)
    sp__rlog(&r, 1, "%d MPI ranks: x-slabs of %d planes at most", sp__comm_size(r.comm),
             (s->fl.g.n[0] + sp__comm_size(r.comm) - 1) / sp__comm_size(r.comm));
  if (o->resume) {
    rc = sp_sim_load_checkpoint(s, o->resume);
    if (rc) {
      sp__seterr(err, rc, "resume", "%s", sp_sim_errmsg(s));
      sp__rlog(&r, 3, "error: %s", err->msg);
      goto done;
    }
    sp__rlog(&r, 1, "resumed from %s at step %lld (t = %.6g)", o->resume, (long long)s->step,
             s->time);
  }
  {
    sp_derived d = sp_params_derived(&s->p);
    sp__rlog(&r, 1,
             "mesh %dx%dx%d dx=%g  L=(%g, %g, %g)  nu=%g  dt=%.6g (viscous limit %.6g)  "
             "particles=%lld  volume fraction=%.5g  Re=%.3g  steps=%lld",
             s->fl.g.n[0], s->fl.g.n[1], s->fl.g.n[2], s->fl.g.dx, s->fl.g.L[0], s->fl.g.L[1],
             s->fl.g.L[2], s->nu, s->dt, d.dt_viscous, (long long)s->np, d.volume_fraction,
             d.reynolds, (long long)s->p.steps);
    if (s->np > 0) {
      const double kmin = 2 * M_PI *
                          fmin(fmin(s->fl.g.trn[0] / s->fl.g.L[0], s->fl.g.trn[1] / s->fl.g.L[1]),
                               s->fl.g.trn[2] / s->fl.g.L[2]);
      sp__rlog(&r, 1, "resolution k_max min(a, xi) = %.3g (should exceed pi)",
               kmin * fmin(s->p.particles.radius, s->p.particles.xi));
    }
  }
  /* spec.json */
  r.spec_json = sp_spec_to_json(&s->p);
  {
    char *sp = sp__path(&r, "spec.json");
    rc = (r.spec_json && sp)
             ? (r.rank0 ? sp__write_file_atomic(sp, r.spec_json, strlen(r.spec_json), err) : SP_OK)
             : sp__seterr(err, SP_ENOMEM, "", "out of memory");
    sp__free(sp);
    if ((rc = sp__agree(&r, rc, err))) goto fail_log;
  }
  const int nobs = sp_sim_observable_count(s);
  r.obs = sp__calloc((size_t)nobs, sizeof(double));
  r.obs_names = sp__calloc((size_t)nobs, sizeof(char *));
  if (!r.obs || !r.obs_names) {
    rc = sp__seterr(err, SP_ENOMEM, "", "out of memory");
    goto fail_log;
  }
  {
    /* velocity 3, pressure, phi, charge, potential, 2 ion species: 9 float
     * components per point at most */
    size_t nfl = (size_t)s->fl.g.ntot * 9;
    const sp_grid *g = &s->fl.g;
    int ok = 1;
    r.want_h5 = (s->p.output.formats & SP_FMT_HDF5) != 0;
    r.want_vtk = (s->p.output.formats & SP_FMT_VTK) != 0;
    /* distributed: the local slabs; whole fields on rank 0 for VTK only
     * (result.h5 is written from the slabs) */
    if (r.rank0 && (!r.comm || r.want_vtk)) ok = (r.fbuf = sp__malloc(nfl * sizeof(float))) != NULL;
    if (r.comm) {
      const size_t loc = (size_t)g->nxl * g->n[1] * g->n[2];
      ok = ok && (r.lbuf = sp__malloc((loc * 9 + 1) * sizeof(float)));
      if (r.want_vtk) {
        ok = ok && (r.slab = sp__malloc((loc + 1) * sizeof(float)));
        if (r.rank0) ok = ok && (r.gath = sp__malloc((size_t)g->ntot * sizeof(float)));
      }
    }
    rc = sp__agree(&r, ok ? SP_OK : SP_ENOMEM, err);
    if (rc) {
      rc = sp__seterr(err, SP_ENOMEM, "", "out of memory (snapshot buffer)");
      goto fail_log;
    }
  }
  for (int i = 0; i < nobs; i++)
    r.obs_names[i] = sp_sim_observable_name(s, i);
  const int64_t step0 = s->step;
  const int64_t resume_step = o->resume ? step0 : -1;
  rc = r.rank0 ? sp__csv_open(&r, resume_step, err) : SP_OK;
  if (r.rank0 && !rc && (s->p.output.formats & SP_FMT_HDF5)) {
    sp_io_grid iog = {{s->fl.g.n[0], s->fl.g.n[1], s->fl.g.n[2]}, s->fl.g.dx, {0, 0, 0}, s->walls};
    r.h5 = sp__h5_result_open(r.dir, &iog, s->np, r.spec_json, resume_step, err);
    if (!r.h5)
      rc = err->code ? err->code : SP_EHDF5;
    else
      sp__h5_result_set_compression(r.h5, s->p.output.compression);
  }
  if (r.rank0 && !rc && (s->p.output.formats & SP_FMT_VTK)) {
    r.vtk = sp__vtk_series_open(r.dir, resume_step, err);
    if (!r.vtk) rc = err->code ? err->code : SP_EIO;
  }
  if ((rc = sp__agree(&r, rc, err))) goto fail_log;
  const int64_t every =
      s->p.output.every > 0 ? s->p.output.every : (s->p.steps / 100 > 1 ? s->p.steps / 100 : 1);
  const int64_t ck_every =
      s->p.output.checkpoint_every < 0 ? 10 * every : s->p.output.checkpoint_every;
  const int64_t obs_every = s->p.output.observables_every > 0 ? s->p.output.observables_every : 1;
  const int64_t parts_every = s->p.output.particles_every < 0 ? every : s->p.output.particles_every;
  const double t0 = sp__now();
  double last_progress = -1e300;
  sp_sim_observe(s, r.obs);
  if (!o->resume) {
    if ((rc = sp__agree(&r, sp__csv_row(&r), err))) goto io_fail;
    if ((rc = sp__agree(&r, sp__snapshot(&r, 1, parts_every > 0, err), err))) goto fail_log;
  }
  sp__progress(&r, "start", step0, t0);
  if (!o->resume) sp__progress(&r, "snapshot", step0, t0); /* the initial state was written */
  while (s->step < s->p.steps) {
    if (sp__agree_flag(&r, o->stop && atomic_load(o->stop))) {
      sp__rlog(&r, 2, "stop requested at step %lld: writing a checkpoint", (long long)s->step);
      if (r.csv) fflush(r.csv);
      rc = sp__checkpoint(&r, err);
      if (rc) goto fail_log;
      sp__progress(&r, "checkpoint", step0, t0);
      rc = SP_ECANCELED;
      state = "cancelled";
      sp__seterr(err, SP_ECANCELED, "", "stopped at step %lld", (long long)s->step);
      goto done_summary;
    }
    rc = sp_sim_step(s, 1);
    if (rc) sp__seterr(err, rc, "", "%s", sp_sim_errmsg(s));
    if ((rc = sp__agree(&r, rc, err))) goto fail_log;
    const int64_t st = s->step;
    const int last = st == s->p.steps;
    if (st % obs_every == 0 || last) {
      sp_sim_observe(s, r.obs);
      if ((rc = sp__agree(&r, sp__csv_row(&r), err))) goto io_fail;
    }
    const int snap = st % every == 0 || last;
    const int pframe = parts_every > 0 && (st % parts_every == 0 || last);
    if (snap || pframe) {
      if ((rc = sp__agree(&r, sp__snapshot(&r, snap, pframe, err), err))) goto fail_log;
      if (r.csv) fflush(r.csv);
      if (snap) sp__progress(&r, "snapshot", step0, t0);
    }
    if ((ck_every > 0 && st % ck_every == 0) || last) {
      if (r.csv) fflush(r.csv);
      if ((rc = sp__checkpoint(&r, err))) goto fail_log;
      sp__progress(&r, "checkpoint", step0, t0);
    }
    const double now = sp__now();
    /* rank 0's clock decides: the observables below are collective */
    if (sp__agree_flag(&r, r.rank0 && now - last_progress >= o->progress_interval_s) || last) {
      last_progress = now;
      if (st % obs_every) sp_sim_observe(s, r.obs);
      if (r.csv) fflush(r.csv);
      sp__progress(&r, "progress", step0, t0);
    }
  }
  state = "completed";
  rc = SP_OK;
  sp__rlog(&r, 1, "completed %lld steps in %.3f s (%.3f ms/step)", (long long)(s->step - step0),
           sp__now() - t0,
           1e3 * (sp__now() - t0) / (double)(s->step > step0 ? s->step - step0 : 1));
  /* msd.csv, vacf.csv, analysis.json from the particle frames (analyze.c);
   * a run without two frames simply has none */
  if (r.rank0 && r.h5 && s->np > 0 && parts_every > 0) {
    sp_error ea = {0};
    sp_analysis an;
    if (sp_analyze(r.dir, NULL, &an, &ea) == SP_OK)
      sp__rlog(&r, 1,
               "trajectory analysis of %lld frames (every %lld steps): msd.csv, vacf.csv, "
               "analysis.json; D = %.6g dx^2/tau (fit over lag times %.6g to %.6g)",
               (long long)an.frames_used, (long long)an.interval_steps, an.D, an.fit_from,
               an.fit_to);
    else
      sp__rlog(&r, 1, "no trajectory analysis: %s", ea.msg);
  }
done_summary:
  if (r.csv) fflush(r.csv);
  if (r.rank0) {
    sp_error e2 = {0};
    if (sp__write_summary(&r, sp__now() - t0, state, &e2) && rc == SP_OK) {
      *err = e2;
      rc = e2.code;
    }
  }
  goto done;
io_fail:
  sp__seterr(err, SP_EIO, "output", "cannot write %s/observables.csv", r.dir);
fail_log:
  sp__rlog(&r, 3, "error: %s", err->msg);
  if (r.csv) {
    if (r.csv) fflush(r.csv);
    sp_error e2 = {0};
    sp__write_summary(&r, 0, "failed", &e2);
  }
done:
  sp__runner_free(&r);
  return rc;
}

/* spflow engine: 3-D real-to-complex FFTs with FFTW 3.
 *
 * Forward  F_k = sum_x f(x) e^{-i k.x}        (unnormalised, FFTW_FORWARD)
 * Inverse  f(x) = (1/N) sum_k F_k e^{+i k.x}  (the 1/N is applied while the
 *          input is copied to scratch, so it costs no extra pass)
 *
 * Real arrays are padded to nz_p = 2 (nz/2 + 1) per row (the layout FFTW-MPI
 * needs), and transforms are out of place through FFTW's advanced interface
 * with inembed/onembed.  FFTW's multi-dimensional c2r destroys its input
 * (FFTW_PRESERVE_INPUT is not available for it), hence the scratch copy.
 *
 * Plans are made once, with FFTW_ESTIMATE (the default: deterministic, the
 * same algorithm in every process) or by measurement (FFTW_MEASURE /
 * FFTW_PATIENT: 1.3x faster transforms at 64^3, 5.7x at 256^3 on the
 * development machine, bench/).  A measured plan depends on timings, so a
 * resumed process must not measure again: it plans from the FFTW wisdom
 * that the first process exported right after planning (kept in the
 * checkpoint), and FFTW rebuilds exactly the same plans from it ("Words of
 * Wisdom", FFTW manual 3.3), which keeps restarts bit for bit.  The
 * planner is not thread safe and its wisdom is process-wide, so every
 * planner call holds one process-wide mutex (the only global state of the
 * engine apart from HDF5's lock; FFTW manual, "Thread safety"), and each
 * planning starts from forgotten wisdom plus the wisdom it is given: what
 * one simulation plans never depends on what another one planned before.
 *
 * On an MPI communicator (issue 10, docs/scaling.md) the same transforms
 * are FFTW-MPI slabs: real fields are x-slabs [nxl][ny][nzp] from x0, and
 * the spectrum stays transposed, y-slabs [nyl][nx][nzc] from y0
 * (FFTW_MPI_TRANSPOSED_OUT / _IN, FFTW manual §6.4.3), so a forward +
 * inverse pair costs two all-to-alls instead of four.  The plans are made
 * for every rank count, one included, so that one rank and P ranks run the
 * same algorithm (tests/mpi pins that the spectra are bitwise equal).
 * Distributed plans are always FFTW_ESTIMATE, whatever planning is asked
 * for: FFTW-MPI's planner does make the ranks agree on one measured plan,
 * and fftw_mpi_gather_wisdom / fftw_mpi_broadcast_wisdom (§6.8) would carry
 * it through a checkpoint, but a measured plan is a plan for one rank count
 * (the local slab sizes are part of every sub-problem), so a checkpoint
 * resumed on another number of ranks -- which the checkpoint format allows
 * (io_ckpt.c) -- would measure again and differ in the last bits, and the
 * cross-rank-count bitwise equality above would be lost.
 */
#include <fftw3.h>
#include <pthread.h>
#include <string.h>
#ifdef SP_HAVE_MPI
#include <fftw3-mpi.h>
#endif
#include <time.h>

#include "comm.h"
#include "fft.h"

struct sp_fft {
  const sp_grid *g;
  fftw_plan r2c, c2r, r2c_ip;
  sp_cplx *scratch;
  int mpi; /* FFTW-MPI plans: executed with the fftw_mpi_execute_* calls */
  int64_t count;
  double inv_n;
  char *wisdom;        /* exported after planning (measure/patient), or NULL */
  double plan_seconds; /* wall time of the planning */
  int from_wisdom;     /* every plan was rebuilt from the given wisdom */
};

static pthread_mutex_t sp__planner_lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_once_t sp__fftw_threads_once = PTHREAD_ONCE_INIT;
static int sp__fftw_threads_ok = 0;
static void sp__fftw_threads_init(void) { sp__fftw_threads_ok = fftw_init_threads(); }

#ifdef SP_HAVE_MPI
/* fftw_mpi_init after fftw_init_threads (FFTW manual §6.11); MPI itself is
 * initialised by the program (MPI_Init_thread, FUNNELED). */
static pthread_once_t sp__fftw_mpi_once = PTHREAD_ONCE_INIT;
static void sp__fftw_mpi_init(void) {
  pthread_once(&sp__fftw_threads_once, sp__fftw_threads_init);
  fftw_mpi_init();
}
#endif

int sp__fft_layout(sp_grid *g, sp_comm *c, sp_error *err) {
  g->comm = c;
  g->x0 = 0;
  g->nxl = g->n[0];
  g->y0 = 0;
  g->nyl = g->n[1];
  g->transposed = 0;
  g->alloc_cplx = (size_t)g->n[0] * (size_t)g->n[1] * (size_t)g->nzc;
#ifdef SP_HAVE_MPI
  if (sp__comm_is_mpi(c)) {
    pthread_once(&sp__fftw_mpi_once, sp__fftw_mpi_init);
    ptrdiff_t nxl, x0, nyl, y0;
    pthread_mutex_lock(&sp__planner_lock);
    ptrdiff_t alloc = fftw_mpi_local_size_3d_transposed(g->n[0], g->n[1], g->nzc, sp__comm_mpi(c),
                                                        &nxl, &x0, &nyl, &y0);
    pthread_mutex_unlock(&sp__planner_lock);
    g->x0 = (int)x0;
    g->nxl = (int)nxl;
    g->y0 = (int)y0;
    g->nyl = (int)nyl;
    g->transposed = 1;
    g->alloc_cplx = (size_t)alloc;
  }
#else
  if (sp__comm_is_mpi(c))
    return sp__seterr(err, SP_ENOTSUP, "", "this spflow was built without MPI (SP_MPI=OFF)");
#endif
  (void)err;
  g->nreal = (size_t)g->nxl * (size_t)g->n[1] * (size_t)g->nzp;
  g->ncplx = (size_t)g->nyl * (size_t)g->n[0] * (size_t)g->nzc;
  /* a rank with no planes still gets a (dummy) buffer: NULL means ENOMEM */
  if (g->alloc_cplx < g->ncplx) g->alloc_cplx = g->ncplx;
  if (g->alloc_cplx < 1) g->alloc_cplx = 1;
  return SP_OK;
}

/* Real fields get the whole FFTW-MPI allocation (2 alloc doubles, more than
 * the slab: FFTW's transposition scratch); all of it zeroed. */
double *sp__field_alloc(const sp_grid *g) {
  double *p = fftw_alloc_real(2 * g->alloc_cplx);
  if (p) memset(p, 0, 2 * g->alloc_cplx * sizeof(double));
  return p;
}
sp_cplx *sp__cfield_alloc(const sp_grid *g) {
  sp_cplx *p = (sp_cplx *)fftw_alloc_complex(g->alloc_cplx);
  if (p) memset(p, 0, g->alloc_cplx * sizeof(sp_cplx));
  return p;
}
void sp__field_free(void *p) {
  if (p) fftw_free(p);
}

static void sp__fft_destroy_plans(sp_fft *f);

/* ---- planning flags and wisdom ------------------------------------------ */
static double sp__wall(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Takes the planner lock and returns the planner flags.  With wisdom given
 * the plans are first asked of the wisdom alone (FFTW_WISDOM_ONLY, see
 * sp__fft_plan_retry). */
static unsigned sp__fft_plan_begin(sp_fft *f, const sp_fft_plan_opts *o) {
  /* distributed plans: estimate only (see the head of this file) */
  const int pl = o && !f->g->transposed ? o->planning : SP_FFT_ESTIMATE;
  pthread_mutex_lock(&sp__planner_lock);
  f->plan_seconds = sp__wall();
  fftw_forget_wisdom();
  /* a malformed wisdom string is ignored: the plans are then measured */
  f->from_wisdom = pl != SP_FFT_ESTIMATE && o->wisdom && o->wisdom[0] &&
                   fftw_import_wisdom_from_string(o->wisdom);
  const unsigned flags = pl == SP_FFT_PATIENT   ? FFTW_PATIENT
                         : pl == SP_FFT_MEASURE ? FFTW_MEASURE
                                                : FFTW_ESTIMATE;
  return f->from_wisdom ? flags | FFTW_WISDOM_ONLY : flags;
}

/* A plan asked of the wisdom alone is NULL when the wisdom does not hold
 * it (another thread count, another machine): then it is measured. */
static unsigned sp__fft_plan_retry(sp_fft *f, unsigned flags) {
  f->from_wisdom = 0;
  return flags & ~(unsigned)FFTW_WISDOM_ONLY;
}

/* Exports the wisdom of measured plans and releases the planner lock. */
static void sp__fft_plan_end(sp_fft *f, unsigned flags) {
  if (!(flags & FFTW_ESTIMATE)) f->wisdom = fftw_export_wisdom_to_string();
  f->plan_seconds = sp__wall() - f->plan_seconds;
  pthread_mutex_unlock(&sp__planner_lock);
}

const char *sp__fft_wisdom(const sp_fft *f) { return f->wisdom; }
double sp__fft_planning_seconds(const sp_fft *f) { return f->plan_seconds; }
int sp__fft_from_wisdom(const sp_fft *f) { return f->from_wisdom; }

/* ---- plans ------------------------------------------------------------------ */
sp_fft *sp__fft_create(const sp_grid *g, int threads, sp_error *err) {
  return sp__fft_create_planned(g, threads, NULL, err);
}

sp_fft *sp__fft_create_planned(const sp_grid *g, int threads, const sp_fft_plan_opts *po,
                               sp_error *err) {
  sp_fft *f = sp__calloc(1, sizeof *f);
  double *rtmp = f ? sp__field_alloc(g) : NULL;
  if (f) {
    f->g = g;
    f->inv_n = 1.0 / (double)g->ntot;
    f->scratch = sp__cfield_alloc(g);
  }
  int rc = f && f->scratch && rtmp ? SP_OK
                                   : sp__seterr(err, SP_ENOMEM, "", "out of memory (FFT buffers)");
  /* distributed planning is collective: every rank has its buffers first */
  if ((rc = sp__comm_agree(g->comm, rc, err))) {
    sp__field_free(rtmp);
    sp__fft_destroy(f);
    return NULL;
  }
  int n[3] = {g->n[0], g->n[1], g->n[2]};
  int rembed[3] = {g->n[0], g->n[1], g->nzp};
  int cembed[3] = {g->n[0], g->n[1], g->nzc};
  pthread_once(&sp__fftw_threads_once, sp__fftw_threads_init);
  unsigned flags = sp__fft_plan_begin(f, po);
  if (sp__fftw_threads_ok) fftw_plan_with_nthreads(threads > 0 ? threads : 1);
#ifdef SP_HAVE_MPI
  if (g->transposed) {
    /* Collective: every rank of the communicator plans the same three
     * transforms in the same order (flags: estimate, sp__fft_plan_begin). */
    MPI_Comm mc = sp__comm_mpi(g->comm);
    fftw_complex *sc = (fftw_complex *)f->scratch;
    f->r2c = fftw_mpi_plan_dft_r2c_3d(n[0], n[1], n[2], rtmp, sc, mc,
                                      flags | FFTW_MPI_TRANSPOSED_OUT | FFTW_PRESERVE_INPUT);
    f->c2r = fftw_mpi_plan_dft_c2r_3d(n[0], n[1], n[2], sc, rtmp, mc,
                                      flags | FFTW_MPI_TRANSPOSED_IN | FFTW_DESTROY_INPUT);
    f->r2c_ip = fftw_mpi_plan_dft_r2c_3d(n[0], n[1], n[2], (double *)sc, sc, mc,
                                         flags | FFTW_MPI_TRANSPOSED_OUT);
    f->mpi = 1;
  } else
#endif
  {
    for (;;) {
      /* measuring overwrites the arrays: they hold nothing yet */
      f->r2c = fftw_plan_many_dft_r2c(3, n, 1, rtmp, rembed, 1, 0, (fftw_complex *)f->scratch,
                                      cembed, 1, 0, flags);
      f->c2r = fftw_plan_many_dft_c2r(3, n, 1, (fftw_complex *)f->scratch, cembed, 1, 0, rtmp,
                                      rembed, 1, 0, flags);
      /* in place: the padded real row is exactly one complex row */
      f->r2c_ip = fftw_plan_many_dft_r2c(3, n, 1, (double *)f->scratch, rembed, 1, 0,
                                         (fftw_complex *)f->scratch, cembed, 1, 0, flags);
      if ((f->r2c && f->c2r && f->r2c_ip) || !(flags & FFTW_WISDOM_ONLY)) break;
      sp__fft_destroy_plans(f);
      flags = sp__fft_plan_retry(f, flags);
    }
  }
  sp__fft_plan_end(f, flags);
  sp__field_free(rtmp);
  if (!f->r2c || !f->c2r || !f->r2c_ip) {
    sp__fft_destroy(f);
    sp__seterr(err, SP_EFFTW, "mesh.n", "FFTW could not plan a %dx%dx%d transform", n[0], n[1],
               n[2]);
    return NULL;
  }
  return f;
}

/* With the planner lock held. */
static void sp__fft_destroy_plans(sp_fft *f) {
  if (f->r2c) fftw_destroy_plan(f->r2c);
  if (f->c2r) fftw_destroy_plan(f->c2r);
  if (f->r2c_ip) fftw_destroy_plan(f->r2c_ip);
  f->r2c = f->c2r = f->r2c_ip = NULL;
}

void sp__fft_destroy(sp_fft *f) {
  if (!f) return;
  pthread_mutex_lock(&sp__planner_lock);
  sp__fft_destroy_plans(f);
  pthread_mutex_unlock(&sp__planner_lock);
  if (f->wisdom) fftw_free(f->wisdom);
  sp__field_free(f->scratch);
  sp__free(f);
}

static void exec_r2c(sp_fft *f, fftw_plan p, double *in, fftw_complex *out) {
#ifdef SP_HAVE_MPI
  if (f->mpi) {
    fftw_mpi_execute_dft_r2c(p, in, out);
    f->count++;
    return;
  }
#endif
  fftw_execute_dft_r2c(p, in, out);
  f->count++;
}
static void exec_c2r(sp_fft *f, fftw_complex *in, double *out) {
#ifdef SP_HAVE_MPI
  if (f->mpi) {
    fftw_mpi_execute_dft_c2r(f->c2r, in, out);
    f->count++;
    return;
  }
#endif
  fftw_execute_dft_c2r(f->c2r, in, out);
  f->count++;
}

void sp__fft_r2c(sp_fft *f, const double *in, sp_cplx *out) {
  /* The r2c plan does not modify its input (FFTW guarantees this for
   * out-of-place r2c), so the cast is safe. */
  exec_r2c(f, f->r2c, (double *)in, (fftw_complex *)out);
}

void sp__fft_c2r_destroy(sp_fft *f, sp_cplx *in, double *out) {
  exec_c2r(f, (fftw_complex *)in, out);
}

void sp__fft_r2c_inplace(sp_fft *f, sp_cplx *inout) {
  exec_r2c(f, f->r2c_ip, (double *)inout, (fftw_complex *)inout);
}

void sp__fft_c2r(sp_fft *f, const sp_cplx *in, double *out) {
  const size_t n = f->g->ncplx;
  const double s = f->inv_n;
  sp_cplx *sc = f->scratch;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++)
    sc[i] = in[i] * s;
  exec_c2r(f, (fftw_complex *)sc, out);
}

int64_t sp__fft_count(const sp_fft *f) { return f->count; }

/* ---- 1-D transforms (time series) ---------------------------------------- */

int sp__fft_1d_create(sp_fft1d *f, int n) {
  memset(f, 0, sizeof *f);
  f->n = n;
  f->re = fftw_alloc_real((size_t)n);
  f->sp = (sp_cplx *)fftw_alloc_complex((size_t)(n / 2 + 1));
  if (!f->re || !f->sp) {
    sp__fft_1d_destroy(f);
    return SP_ENOMEM;
  }
  pthread_mutex_lock(&sp__planner_lock);
  f->fwd = fftw_plan_dft_r2c_1d(n, f->re, (fftw_complex *)f->sp, FFTW_ESTIMATE);
  f->bwd = fftw_plan_dft_c2r_1d(n, (fftw_complex *)f->sp, f->re, FFTW_ESTIMATE);
  pthread_mutex_unlock(&sp__planner_lock);
  memset(f->re, 0, (size_t)n * sizeof *f->re);
  memset(f->sp, 0, (size_t)(n / 2 + 1) * sizeof *f->sp);
  if (!f->fwd || !f->bwd) {
    sp__fft_1d_destroy(f);
    return SP_ENOMEM;
  }
  return SP_OK;
}

void sp__fft_1d_forward(sp_fft1d *f) { fftw_execute((fftw_plan)f->fwd); }
void sp__fft_1d_backward(sp_fft1d *f) { fftw_execute((fftw_plan)f->bwd); }

void sp__fft_1d_destroy(sp_fft1d *f) {
  pthread_mutex_lock(&sp__planner_lock);
  if (f->fwd) fftw_destroy_plan((fftw_plan)f->fwd);
  if (f->bwd) fftw_destroy_plan((fftw_plan)f->bwd);
  pthread_mutex_unlock(&sp__planner_lock);
  if (f->re) fftw_free(f->re);
  if (f->sp) fftw_free(f->sp);
  memset(f, 0, sizeof *f);
}

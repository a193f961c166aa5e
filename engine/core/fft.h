/* spflow engine: 3-D real-to-complex FFTs and field allocation (fft.c). */
#ifndef SPFLOW_FFT_H
#define SPFLOW_FFT_H

#include "grid.h"

/* ---- FFT (fft.c) ------------------------------------------------------------ */
typedef struct sp_fft sp_fft;
/* Fill g's slabs (x0, nxl, y0, nyl, transposed, nreal, ncplx, alloc_cplx)
 * for the ranks of c (NULL or serial: one slab); called by grid init. */
int sp__fft_layout(sp_grid *g, sp_comm *c, sp_error *err);
/* How plans are made (fft.c): planning is an sp_fft_planning value
 * (include/spflow/sp.h); wisdom (measure/patient only) is FFTW wisdom to
 * rebuild the plans from, e.g. a checkpoint's, or NULL. */
typedef struct sp_fft_plan_opts {
  int planning;
  const char *wisdom;
} sp_fft_plan_opts;
/* Plans once with `threads` threads: FFTW_ESTIMATE (deterministic). */
sp_fft *sp__fft_create(const sp_grid *g, int threads, sp_error *err);
/* The same with the planning of *po (NULL = estimate). */
sp_fft *sp__fft_create_planned(const sp_grid *g, int threads, const sp_fft_plan_opts *po,
                               sp_error *err);
/* The FFTW wisdom exported right after measured planning (NULL with
 * estimate), the planning's wall time, and whether every plan was rebuilt
 * from the wisdom given (then a resumed run repeats the plans exactly). */
const char *sp__fft_wisdom(const sp_fft *f);
double sp__fft_planning_seconds(const sp_fft *f);
int sp__fft_from_wisdom(const sp_fft *f);
void sp__fft_destroy(sp_fft *f);
/* Forward, unnormalised: out_k = sum_x in(x) e^{-i k.x}. in is not modified. */
void sp__fft_r2c(sp_fft *f, const double *in, sp_cplx *out);
/* Inverse WITHOUT normalisation, destroying `in` (no scratch copy): for
 * spectral fields that are not needed afterwards and were pre-scaled. */
void sp__fft_c2r_destroy(sp_fft *f, sp_cplx *in, double *out);
/* Forward in place: inout holds a padded real field on entry (read it as
 * double *) and its transform on return. */
void sp__fft_r2c_inplace(sp_fft *f, sp_cplx *inout);
/* Inverse, normalised (1/N): out(x) = (1/N) sum_k in_k e^{i k.x}; in is not
 * modified (a scratch copy is transformed). */
void sp__fft_c2r(sp_fft *f, const sp_cplx *in, double *out);
/* 1-D real transforms of n points (the time correlations of analyze.c):
 * FFTW_ESTIMATE plans made under the planner lock, each with its own
 * buffers: re (n doubles) and sp (n/2 + 1 complex), both zeroed.
 * forward: sp = sum_t re(t) e^{-i w t}; backward: re = sum_w sp e^{+i w t}
 * (unnormalised, destroys sp). */
typedef struct sp_fft1d {
  int n;
  double *re;
  sp_cplx *sp;
  void *fwd, *bwd; /* fftw_plan */
} sp_fft1d;
int sp__fft_1d_create(sp_fft1d *f, int n);
void sp__fft_1d_forward(sp_fft1d *f);
void sp__fft_1d_backward(sp_fft1d *f);
void sp__fft_1d_destroy(sp_fft1d *f);
/* FFTW-aligned field allocation (zeroed), and release. */
double *sp__field_alloc(const sp_grid *g);
sp_cplx *sp__cfield_alloc(const sp_grid *g);
void sp__field_free(void *p);
/* Number of r2c/c2r executions so far (for the benchmark's FFT count). */
int64_t sp__fft_count(const sp_fft *f);

#endif

/* spflow engine: the periodic Cartesian grid and its wavenumbers.
 *
 * Node (i, j, k) sits at (i dx, j dx, k dx); the box is L_d = N_d dx.
 * Wavenumbers k_d = 2 pi n_d / L_d with n_d in (-N_d/2, N_d/2] for x and y
 * (index i > N/2 maps to i - N) and n_z in [0, N_z/2] (real-to-complex
 * half spectrum) -- FFTW's convention, so d/dx <-> multiplication by +i k_x
 * (docs/method.md §1.2).
 *
 * De-aliasing by Orszag's 2/3 rule as in KAPSEL: keep |n_d| < TRN_d with
 * TRN_d = floor((N_d + 2) / 3) (N = 64: |n| <= 21).  K^2_max =
 * sum_d (2 pi TRN_d / L_d)^2 sets the viscous time T = 1/(nu K^2_max) of
 * the automatic time step (docs/method.md §5.1).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fft.h"
#include "grid.h"

int sp__grid_init(sp_grid *g, const int n[3], double dx, sp_error *err) {
  return sp__grid_init_comm(g, n, dx, NULL, err);
}

int sp__grid_init_comm(sp_grid *g, const int n[3], double dx, sp_comm *c, sp_error *err) {
  memset(g, 0, sizeof *g);
  for (int d = 0; d < 3; d++) {
    if (n[d] < 2 || n[d] % 2)
      return sp__seterr(err, SP_EINVAL, "mesh.n", "mesh.n[%d]: must be even and >= 2 (got %d)", d,
                        n[d]);
    g->n[d] = n[d];
    g->L[d] = n[d] * dx;
  }
  g->dx = dx;
  g->nzc = n[2] / 2 + 1;
  g->nzp = 2 * g->nzc;
  /* Slabs: every rank needs at least... nothing (a rank may hold zero
   * planes), but FFTW-MPI's 1-D slab split cannot use more ranks than
   * planes along x (real) or y (spectral). */
  const int P = sp__comm_size(c), lim = n[0] < n[1] ? n[0] : n[1];
  if (P > lim)
    return sp__seterr(err, SP_EINVAL, "mesh.n",
                      "mesh.n: %d ranks exceed the slab limit min(nx, ny) = %d (x-slabs in real "
                      "space, y-slabs in spectral space); run on at most %d ranks",
                      P, lim, lim);
  int rc = sp__fft_layout(g, c, err);
  if (rc) return rc;
  g->ntot = (int64_t)n[0] * n[1] * n[2];
  g->dV = dx * dx * dx;
  /* one slot pair per plane, real or spectral, whichever has more */
  const int maxpl = g->nxl > n[1] ? g->nxl : n[1], allpl = n[0] > n[1] ? n[0] : n[1];
  g->part = sp__calloc((size_t)maxpl * SP_GRID_NPART, sizeof(double));
  if (g->transposed && !(g->part_all = sp__calloc((size_t)allpl * SP_GRID_NPART, sizeof(double))))
    sp__free(g->part), g->part = NULL;
  if (!g->part) return sp__seterr(err, SP_ENOMEM, "", "out of memory (grid)");
  g->k2max = 0;
  for (int d = 0; d < 3; d++) {
    g->trn[d] = (n[d] + 2) / 3;
    double km = 2.0 * M_PI * g->trn[d] / g->L[d];
    g->k2max += km * km;
    int len = d == 2 ? g->nzc : n[d];
    g->k[d] = sp__malloc((size_t)len * sizeof(double));
    g->keep[d] = sp__malloc((size_t)len);
    if (!g->k[d] || !g->keep[d]) {
      sp__grid_free(g);
      return sp__seterr(err, SP_ENOMEM, "", "out of memory (grid)");
    }
    for (int i = 0; i < len; i++) {
      int m = (d < 2 && i > n[d] / 2) ? i - n[d] : i;
      g->k[d][i] = 2.0 * M_PI * m / g->L[d];
      g->keep[d][i] = (unsigned char)(abs(m) < g->trn[d]);
    }
  }
  return SP_OK;
}

void sp__grid_free(sp_grid *g) {
  sp__free(g->part);
  sp__free(g->part_all);
  g->part = g->part_all = NULL;
  for (int d = 0; d < 3; d++) {
    sp__free(g->k[d]);
    sp__free(g->keep[d]);
    g->k[d] = NULL;
    g->keep[d] = NULL;
  }
}

/* The planes of all ranks in global order: part itself serially, else
 * part_all after the gather (the real planes are the x-slab from x0, the
 * spectral ones the y-slab from y0 when transposed). */
static const double *sp__grid_all_parts(const sp_grid *g, int spectral, int *n) {
  const int np = spectral ? sp__grid_kplanes(g) : sp__grid_rplanes(g);
  if (!g->part_all) {
    *n = np;
    return g->part;
  }
  const int t = spectral && g->transposed;
  *n = t ? g->n[1] : g->n[0];
  /* a failed gather leaves NaN: the step's finiteness check then stops
   * every rank alike */
  if (sp__comm_gather_planes(g->comm, g->part, t ? g->y0 : g->x0, np, *n, SP_GRID_NPART,
                             g->part_all) != SP_OK)
    for (int q = 0; q < *n * SP_GRID_NPART; q++)
      g->part_all[q] = NAN;
  return g->part_all;
}

void sp__grid_totals(const sp_grid *g, int spectral, double out[SP_GRID_NPART]) {
  int n;
  const double *p = sp__grid_all_parts(g, spectral, &n);
  for (int q = 0; q < SP_GRID_NPART; q++) {
    double t = 0;
    for (int pl = 0; pl < n; pl++)
      t += p[(size_t)pl * SP_GRID_NPART + (size_t)q];
    out[q] = t;
  }
}

void sp__grid_maxima(const sp_grid *g, int spectral, double out[SP_GRID_NPART]) {
  int n;
  const double *p = sp__grid_all_parts(g, spectral, &n);
  for (int q = 0; q < SP_GRID_NPART; q++) {
    double t = 0;
    for (int pl = 0; pl < n; pl++)
      t = fmax(t, p[(size_t)pl * SP_GRID_NPART + (size_t)q]);
    out[q] = t;
  }
}

/* File order is the serial order [i][j][k]; the transposed FFTW-MPI
 * spectrum is [j - y0][i][k], so a rank's y-slab is a strided block. */
void sp__grid_spec_to_file(const sp_grid *g, const sp_cplx *f, sp_cplx *blk, sp_ck_slab *sl) {
  const size_t nzc = (size_t)g->nzc, nyl = (size_t)g->nyl;
  for (int i = 0; i < g->n[0]; i++)
    for (int jl = 0; jl < g->nyl; jl++)
      memcpy(blk + ((size_t)i * nyl + (size_t)jl) * nzc, f + sp__sidx(g, i, jl + g->y0, 0),
             nzc * sizeof *f);
  if (sl) {
    *sl = (sp_ck_slab){
        .local = 1, .start = {0, (uint64_t)g->y0, 0, 0}, .count = {(uint64_t)g->n[0], nyl, nzc, 2}};
  }
}

void sp__grid_spec_from_file(const sp_grid *g, const sp_cplx *blk, sp_cplx *f) {
  const size_t nzc = (size_t)g->nzc, nyl = (size_t)g->nyl;
  for (int i = 0; i < g->n[0]; i++)
    for (int jl = 0; jl < g->nyl; jl++)
      memcpy(f + sp__sidx(g, i, jl + g->y0, 0), blk + ((size_t)i * nyl + (size_t)jl) * nzc,
             nzc * sizeof *f);
}

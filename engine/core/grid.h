/* spflow engine: the periodic grid, its wavenumbers and the field layout (grid.c).
 *
 * Grid layout (all modules): the array index order is [x][y][z] with z
 * fastest.  Real fields have a padded z row of nzp = 2 (nz/2 + 1) doubles
 * (FFTW r2c padding, so FFTW-MPI slabs along x can be added without
 * changing any loop); the real value of node (i,j,k) is at
 * ((i - x0) * ny + j) * nzp + k for the local x-slab [x0, x0 + nxl).
 * Spectral fields hold nz/2 + 1 complex values per row.  Node (i,j,k) sits
 * at (i dx, j dx, k dx).  Serial runs are the one-slab case x0 = 0,
 * nxl = nx.
 */
#ifndef SPFLOW_GRID_H
#define SPFLOW_GRID_H

#include <complex.h>
#include <stddef.h>
#include <stdint.h>

#include "comm.h"
#include "io.h"
#include "sp_internal.h"

typedef double complex sp_cplx;

/* ---- grid (grid.c) ------------------------------------------------------ */
/* With FFTW-MPI (a communicator, issue 10) real fields are the x-slab
 * above and spectral fields the transposed y-slab [j - y0][i][k]: index
 * them with sp__sidx. */
typedef struct sp_grid {
  int n[3];          /* nx, ny, nz */
  double dx;         /* spacing */
  double L[3];       /* box lengths n dx */
  int nzp;           /* padded real row length 2 (nz/2 + 1) */
  int nzc;           /* complex row length nz/2 + 1 */
  int x0, nxl;       /* local real x-slab [x0, x0 + nxl) (serial: 0, nx) */
  int y0, nyl;       /* local spectral y-slab [y0, y0 + nyl) (serial: 0, ny) */
  int transposed;    /* 1: spectrum stored [nyl][nx][nzc] (FFTW-MPI), 0: [nx][ny][nzc] */
  sp_comm *comm;     /* the ranks the grid is spread over (NULL: serial) */
  size_t nreal;      /* doubles in a local real field: nxl ny nzp */
  size_t ncplx;      /* complex values in a local spectral field: nyl nx nzc (serial nx ny nzc) */
  size_t alloc_cplx; /* complex values allocated per field (>= ncplx: FFTW-MPI scratch) */
  int64_t ntot;      /* nx ny nz */
  double dV;         /* dx^3 */
  int trn[3];        /* 2/3-rule cut: keep |n_d| < trn[d] = floor((N_d + 2) / 3) */
  double k2max;      /* sum_d (2 pi trn_d / L_d)^2 (KAPSEL's K^2_max) */
  double *k[3];      /* k[d][index]: wavenumber of the index along d (k[2] has nzc entries) */
  unsigned char *keep[3]; /* dealias mask per index along d */
  double *part;           /* per-plane partial sums, SP_GRID_NPART per plane (sp__grid_totals) */
  double *part_all;       /* the same for every global plane (distributed grids) */
  /* Lees-Edwards sheared frame (modes/shear_le.c; all zero otherwise):
   * node (i, j, k) sits at lab x = i dx + gamma (j dx - L_y/2), so mode
   * (k_x, k_y, k_z) has the lab wavevector (k_x, k_y - gamma k_x, k_z)
   * (sp__grid_krow); the fluid state is the velocity minus the mean flow
   * rate (y - L_y/2) e_x (core/coupling.c adds it back at each particle's
   * nodes); remaps counts the remaps (mode shear_le.c): the image offset of
   * the y image is gamma L_y = strain L_y - remaps L_x; visc_row, when set, holds the viscous
   * factor of each (k_x, k_y) row over the step (sp__fluid_advance). */
  struct {
    int on;
    double gamma, rate;
    int64_t remaps;
    const double *visc_row;
  } le;
} sp_grid;

/* Partial sums per plane that one ordered reduction can carry. */
#define SP_GRID_NPART 2

int sp__grid_init(sp_grid *g, const int n[3], double dx, sp_error *err);
/* The same, spread over the ranks of c (NULL: serial, as sp__grid_init).
 * More ranks than min(nx, ny) is an SP_EINVAL naming mesh.n and the limit.
 * The grid keeps the pointer c; c must outlive it. */
int sp__grid_init_comm(sp_grid *g, const int n[3], double dx, sp_comm *c, sp_error *err);
void sp__grid_free(sp_grid *g);
/* A spectral field in the global canonical shape [nx][ny][nzc] of files
 * (checkpoints): this rank's block is i in [0, nx), j in [y0, y0 + nyl);
 * blk holds nx nyl nzc values (i, j - y0, k), *sl (may be NULL) receives
 * the block of the [nx][ny][nzc][2] float64 item.  In place is not allowed. */
void sp__grid_spec_to_file(const sp_grid *g, const sp_cplx *f, sp_cplx *blk, sp_ck_slab *sl);
void sp__grid_spec_from_file(const sp_grid *g, const sp_cplx *blk, sp_cplx *f);
/* Real index of local node (i - x0, j, k). */
static inline size_t sp__ridx(const sp_grid *g, int il, int j, int k) {
  return ((size_t)il * (size_t)g->n[1] + (size_t)j) * (size_t)g->nzp + (size_t)k;
}
static inline size_t sp__cidx(const sp_grid *g, int il, int j, int k) {
  return ((size_t)il * (size_t)g->n[1] + (size_t)j) * (size_t)g->nzc + (size_t)k;
}
/* Spectral index of mode (i, j, k), global i and j, in either layout; the
 * mode must be local (y0 <= j < y0 + nyl when transposed). */
static inline size_t sp__sidx(const sp_grid *g, int i, int j, int k) {
  if (g->transposed)
    return ((size_t)(j - g->y0) * (size_t)g->n[0] + (size_t)i) * (size_t)g->nzc + (size_t)k;
  return ((size_t)i * (size_t)g->n[1] + (size_t)j) * (size_t)g->nzc + (size_t)k;
}
/* Weight of a half-spectrum mode in sums over the full spectrum (Parseval):
 * 1 for kz = 0 and kz = nz/2, 2 otherwise. */
static inline double sp__hermitian_weight(const sp_grid *g, int k) {
  return (k == 0 || 2 * k == g->n[2]) ? 1.0 : 2.0;
}

/* ---- the local spectral modes ----------------------------------------------
 * The local half spectrum is a set of planes of the distributed index (x
 * serially, one plane per x index; y in FFTW-MPI's transposed layout
 * [nyl][nx][nzc], the y-slab [y0, y0 + nyl)), each a set of rows of the
 * nzc modes k = 0 .. nzc - 1 stored contiguously.  sp__grid_krow is the
 * one place that maps a (plane, row) to the global indices (i, j) and to
 * the storage index; every loop over the spectrum goes
 *   SP__FOR_LOCAL_MODES(g, pl, w)                 (omp parallel over planes)
 *     for (int k = 0; k < g->nzc; k++) ... w.c + k ...
 * and a reduction over it sums per plane,
 *   SP__FOR_KPLANES(g, pl) {
 *     double acc = 0;
 *     SP__FOR_KROWS(g, pl, w) ...
 *     *sp__grid_part(g, pl, 0) = acc;
 *   }
 * and then sp__grid_totals (global plane order: the result depends neither
 * on the threads nor on the ranks). */
typedef struct sp_krow {
  int i, j;      /* global indices along x and y */
  double kx, ky; /* their wavenumbers */
  int keep;      /* keep[0][i] && keep[1][j] (the 2/3 mask without kz) */
  size_t c;      /* storage index of the row's mode k = 0 */
} sp_krow;

static inline int sp__grid_kplanes(const sp_grid *g) { return g->transposed ? g->nyl : g->nxl; }
static inline int sp__grid_krows(const sp_grid *g) { return g->transposed ? g->n[0] : g->n[1]; }
static inline sp_krow sp__grid_krow(const sp_grid *g, int pl, int r) {
  const int i = g->transposed ? r : pl + g->x0, j = g->transposed ? pl + g->y0 : r;
  const double ky = g->le.gamma != 0 ? g->k[1][j] - g->le.gamma * g->k[0][i] : g->k[1][j];
  sp_krow w = {i, j, g->k[0][i], ky, g->keep[0][i] && g->keep[1][j], sp__sidx(g, i, j, 0)};
  return w;
}
/* The loops of the comment above: planes (OpenMP, static), the rows of
 * plane pl as the sp_krow w, and both. */
#define SP__FOR_KPLANES(g, pl)                                                                     \
  _Pragma("omp parallel for schedule(static)") for (int pl = 0; pl < sp__grid_kplanes(g); pl++)
#define SP__FOR_KROWS(g, pl, w)                                                                    \
  for (int w##_r = 0; w##_r < sp__grid_krows(g); w##_r++)                                          \
    for (const sp_krow w = sp__grid_krow(g, pl, w##_r), *w##_1 = &w; w##_1; w##_1 = NULL)
#define SP__FOR_LOCAL_MODES(g, pl, w) SP__FOR_KPLANES(g, pl) SP__FOR_KROWS(g, pl, w)

/* |k|^2 of mode k of a row */
static inline double sp__grid_k2(const sp_grid *g, const sp_krow *w, int k) {
  const double kz = g->k[2][k];
  return w->kx * w->kx + w->ky * w->ky + kz * kz;
}

/* Storage index of the global mode (i, j, k), which must be local
 * (serial: always). */
static inline size_t sp__grid_kat(const sp_grid *g, int i, int j, int k) {
  return sp__sidx(g, i, j, k);
}
/* Whether the global mode row (i, j) is local. */
static inline int sp__grid_has_krow(const sp_grid *g, int i, int j) {
  return g->transposed ? (j >= g->y0 && j < g->y0 + g->nyl) : (i >= g->x0 && i < g->x0 + g->nxl);
}

/* Whether the mode k = 0 is local (the mean velocity, FIX_CELL). */
static inline int sp__grid_has_k0(const sp_grid *g) { return sp__grid_has_krow(g, 0, 0); }

/* Planes of the local real field (x-slab, also with FFTW-MPI). */
static inline int sp__grid_rplanes(const sp_grid *g) { return g->nxl; }

/* Slot q (< SP_GRID_NPART) of plane pl's partial sum. */
static inline double *sp__grid_part(const sp_grid *g, int pl, int q) {
  return &g->part[(size_t)pl * SP_GRID_NPART + (size_t)q];
}
/* The totals of every slot over all planes of the grid, in global plane
 * order: spectral (1, sp__grid_kplanes) or real (0, sp__grid_rplanes)
 * planes.  Distributed, the planes of all ranks are gathered first
 * (collective); the sums are those of one rank holding every plane. */
void sp__grid_totals(const sp_grid *g, int spectral, double out[SP_GRID_NPART]);
/* The same for maxima (exact in any order: one reduction). */
void sp__grid_maxima(const sp_grid *g, int spectral, double out[SP_GRID_NPART]);

#endif

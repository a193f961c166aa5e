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

#include "sp_internal.h"

typedef double complex sp_cplx;

/* ---- grid (grid.c) ------------------------------------------------------ */
typedef struct sp_grid {
  int n[3];               /* nx, ny, nz */
  double dx;              /* spacing */
  double L[3];            /* box lengths n dx */
  int nzp;                /* padded real row length 2 (nz/2 + 1) */
  int nzc;                /* complex row length nz/2 + 1 */
  int x0, nxl;            /* local x-slab [x0, x0 + nxl) (serial: 0, nx) */
  size_t nreal;           /* doubles in a local real field: nxl ny nzp */
  size_t ncplx;           /* complex values in a local spectral field: nxl ny nzc */
  int64_t ntot;           /* nx ny nz */
  double dV;              /* dx^3 */
  int trn[3];             /* 2/3-rule cut: keep |n_d| < trn[d] = floor((N_d + 2) / 3) */
  double k2max;           /* sum_d (2 pi trn_d / L_d)^2 (KAPSEL's K^2_max) */
  double *k[3];           /* k[d][index]: wavenumber of the index along d (k[2] has nzc entries) */
  unsigned char *keep[3]; /* dealias mask per index along d */
} sp_grid;

int sp__grid_init(sp_grid *g, const int n[3], double dx, sp_error *err);
void sp__grid_free(sp_grid *g);
/* Real index of local node (i - x0, j, k). */
static inline size_t sp__ridx(const sp_grid *g, int il, int j, int k) {
  return ((size_t)il * (size_t)g->n[1] + (size_t)j) * (size_t)g->nzp + (size_t)k;
}
static inline size_t sp__cidx(const sp_grid *g, int il, int j, int k) {
  return ((size_t)il * (size_t)g->n[1] + (size_t)j) * (size_t)g->nzc + (size_t)k;
}
/* Weight of a half-spectrum mode in sums over the full spectrum (Parseval):
 * 1 for kz = 0 and kz = nz/2, 2 otherwise. */
static inline double sp__hermitian_weight(const sp_grid *g, int k) {
  return (k == 0 || 2 * k == g->n[2]) ? 1.0 : 2.0;
}

#endif

/* spflow engine: internal declarations shared by the engine modules.
 *
 * Nothing here is public API.  Internal extern symbols are named sp__*.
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
#ifndef SPFLOW_SP_INTERNAL_H
#define SPFLOW_SP_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "spflow/sp.h"
#include "spflow/sp_params.h"
#include "spflow/sp_spec.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- allocation (all engine allocations go through these) ------------ */
void *sp__malloc(size_t n);
void *sp__calloc(size_t n, size_t size);
void *sp__realloc(void *p, size_t n);
void sp__free(void *p);
char *sp__strdup(const char *s);
/* Test hook: fail the k-th allocation from now (k >= 1), 0 = never. */
void sp__alloc_fail_after(long k);

/* ---- errors ------------------------------------------------------------ */
/* Fill *err (may be NULL) and return code. printf-style message. */
int sp__seterr(sp_error *err, int code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Append one error to a list; returns SP_OK or SP_ENOMEM. */
int sp__spec_error_add(sp_spec_errors *e, const char *pointer, const char *rule, const char *fmt,
                       ...) __attribute__((format(printf, 4, 5)));

/* ---- random numbers ---------------------------------------------------- */
/* xoshiro256** seeded through splitmix64: small, fast, and its whole state
 * (4 words) goes into the checkpoint. */
typedef struct sp_rng {
  uint64_t s[4];
} sp_rng;
void sp__rng_seed(sp_rng *r, uint64_t seed);
uint64_t sp__rng_next(sp_rng *r);
double sp__rng_uniform(sp_rng *r); /* [0, 1) with 53 random bits */
double sp__rng_normal(sp_rng *r);  /* standard normal (polar method, no cached value) */

/* ---- LJ family and neighbour search (forces.c) ------------------------- */
typedef struct sp_lj {
  double epsilon;
  int powers;   /* sp_lj_powers */
  int truncate; /* sp_lj_truncate */
} sp_lj;

/* Cutoff distance of the pair potential for sigma (0 when truncate = none).
 * Repulsive: the potential minimum 2^(1/p) sigma (p = 6, 12, 18);
 * attractive: 2.5 sigma. */
double sp__lj_cutoff(const sp_lj *lj, double sigma);
/* Pair force magnitude over r, F(r)/r (positive = repulsive), and energy
 * V(r), for distance squared r2 and sigma.  Returns 0 and zeros beyond the
 * cutoff, 1 inside. */
int sp__lj_pair(const sp_lj *lj, double sigma, double r2, double *f_over_r, double *energy);

/* O(N) cell list in a periodic box, correct for every box size (cells are
 * at least the largest cutoff; fewer than 3 cells along an axis falls back
 * to visiting each distinct neighbour cell once). */
typedef struct sp_celllist sp_celllist;
/* rcut: the largest pair cutoff that will be asked for. */
sp_celllist *sp__celllist_create(const double L[3], double rcut, int64_t n, sp_error *err);
void sp__celllist_destroy(sp_celllist *cl);

/* Pair forces of n spheres (positions pos[3n] wrapped into [0,L), radii
 * radius[n], sigma_ij = a_i + a_j, minimum image).  force[3n] is
 * OVERWRITTEN with the pair forces; *energy (may be NULL) gets the total
 * pair energy.  Uses the cell list when cl != NULL, all pairs otherwise. */
int sp__lj_forces(sp_celllist *cl, const sp_lj *lj, int64_t n, const double *pos,
                  const double *radius, const double L[3], double *force, double *energy);

/* -- additions by the forces/init engineer (forces.c) --
 * Returns of sp__lj_forces / sp__lj_forces_channel: SP_OK; SP_EINVAL for
 * bad lj fields, n above the list's capacity, a list made for another box
 * or for a smaller cutoff than the radii need (cells must be >= the
 * largest cutoff used, sp__lj_cutoff(lj, 2 a_max), so create the list
 * with that); SP_ENUMERIC when a force is not finite (coincident
 * centres).  The attractive cutoff used is min(2.5 sigma, L_min / 2)
 * (KAPSEL); the repulsive one is never cut (nearest image only when it
 * exceeds L/2). */

/* As sp__lj_forces, for the shear channel: y is bounded by walls, so no
 * periodic image along y (x and z stay periodic).  Same cell list. */
int sp__lj_forces_channel(sp_celllist *cl, const sp_lj *lj, int64_t n, const double *pos,
                          const double *radius, const double L[3], double *force, double *energy);

/* Wall force of mode shear, walls at y = 0 and y = Ly (no thickness).
 * Particle i feels the LJ of lj->powers and lj->epsilon, always truncated
 * at the potential minimum (purely repulsive, whatever lj->truncate), of
 * a mirror particle of its own radius: sigma_w = 2 a_i at distance
 * h = y + a_i (lower wall) and h = (Ly - y) + a_i (upper wall), i.e.
 * KAPSEL's h = (y - lo) + sigma/2 with lo = 0.  Zero for a centre farther
 * than sp__wall_range() from the wall; V = 0 at contact (y = a_i).
 * ADDS the y forces to force[3n] (x, z untouched); *energy (may be NULL)
 * is SET to the total wall energy.  Returns SP_EINVAL for bad lj fields,
 * SP_ENUMERIC (force[] unchanged) if a centre is a radius or more behind
 * a wall. */
int sp__wall_forces(const sp_lj *lj, int64_t n, const double *pos, const double *radius, double Ly,
                    double *force, double *energy);
/* Centre-to-wall distance beyond which the wall force on a sphere of
 * radius a is zero: (2^(1+1/p) - 1) a (1.245 a for 12:6). */
double sp__wall_range(const sp_lj *lj, double a);

/* Distinct neighbour cells of cell c along one axis of nc cells: c-1, c,
 * c+1 (wrapped when periodic, dropped outside otherwise), duplicates
 * removed, in that order.  Writes out[0..k-1], returns k (1..3). */
int sp__cell_axis_neighbours(int c, int nc, int periodic, int out[3]);
/* Cells per axis for a grid of cells of side >= minside in box L holding
 * n particles (at least 1 per axis, at most about max(2n, 27) in all;
 * minside <= 0 gives one cell). */
void sp__cell_grid_dims(const double L[3], double minside, int64_t n, int nc[3]);
/* -- end of forces/init additions -- */

/* ---- initial configurations (init.c) ----------------------------------- */
/* Place p's particles (species order) into pos[3N], wrapped into the box,
 * reproducibly from p->seed.  For mode shear, y stays inside the channel
 * (away from the walls by the wall force range).  Returns SP_EINVAL with a
 * message naming particles.init when the configuration is impossible
 * (overlap-free placement not found within a bounded number of attempts,
 * lattice denser than close packing, particle larger than L/2): never hangs,
 * never overlaps.  vel/omega (may be NULL) receive the initial velocities
 * (user configuration; species velocity otherwise). */
int sp__init_positions(const sp_params *p, double *pos, double *vel, double *omega, sp_error *err);

/* ---- output files (io_hdf5.c, io_vtk.c) -------------------------------- */
typedef struct sp_io_grid {
  int n[3];  /* nx, ny, nz */
  double dx; /* spacing */
  double origin[3];
} sp_io_grid;

/* One field ready for writing: float32 in VTK order [nz][ny][nx][ncomp]
 * (x fastest). */
typedef struct sp_io_field {
  const char *name; /* "u", "phi", "pressure", ... */
  int ncomp;        /* 1 or 3 */
  const float *data;
} sp_io_field;

typedef struct sp_io_particles {
  int64_t n;
  const double *pos;      /* [n][3] wrapped into the box */
  const int32_t *image;   /* [n][3] periodic image counters (unwrapped = pos + image L) */
  const double *vel;      /* [n][3] */
  const double *omega;    /* [n][3] */
  const double *quat;     /* [n][4] orientation quaternion (w, x, y, z) */
  const double *force;    /* [n][3] hydrodynamic force */
  const double *torque;   /* [n][3] hydrodynamic torque */
  const int32_t *species; /* [n] */
  const double *radius;   /* [n] */
} sp_io_particles;

/* result.h5: fields under /fields/step_<step>/<name> (float32, [nz][ny][nx](,3),
 * attributes step, time), /fields/index/{step,time}; particles in H5MD 1.1
 * layout /particles/colloids/{position,image,velocity,orientation,force,
 * torque,omega}/{step,time,value} with box, species, radius, id; /h5md
 * metadata; /parameters@job_spec.  After each write, result.xmf (XDMF2
 * sidecar) is rewritten (temp + rename). */
typedef struct sp_h5_result sp_h5_result;
/* Open dir/result.h5.  resume_step < 0: create anew (truncating).
 * resume_step >= 0: open the existing file and drop every frame with
 * step > resume_step (so a resumed run rewrites them identically); creates
 * the file if it does not exist. */
sp_h5_result *sp__h5_result_open(const char *dir, const sp_io_grid *g, int64_t nparticles,
                                 const char *spec_json, int64_t resume_step, sp_error *err);
int sp__h5_result_write(sp_h5_result *r, int64_t step, double time, const sp_io_field *fields,
                        int nfields, const sp_io_particles *parts, sp_error *err);
int sp__h5_result_close(sp_h5_result *r, sp_error *err); /* NULL ok */

/* VTK: dir/vtk/fields_<step>.vti (ImageData, appended raw, TimeValue) and
 * dir/vtk/particles_<step>.vtp (PolyData vertices with radius, velocity,
 * ...), and dir/vtk/fields.pvd + particles.pvd listing every snapshot so far
 * (rewritten each call; on resume, entries with step > resume_step are
 * dropped by sp__vtk_series_open). */
typedef struct sp_vtk_series sp_vtk_series;
sp_vtk_series *sp__vtk_series_open(const char *dir, int64_t resume_step, sp_error *err);
int sp__vtk_write(sp_vtk_series *s, const sp_io_grid *g, int64_t step, double time,
                  const sp_io_field *fields, int nfields, const sp_io_particles *parts,
                  sp_error *err);
void sp__vtk_series_close(sp_vtk_series *s);

/* Checkpoint files: a flat list of named float64/int64 arrays plus string
 * attributes, written to a temp file, fsync'ed and renamed over path. */
typedef enum { SP_CK_F64 = 0, SP_CK_I64 = 1, SP_CK_U64 = 2 } sp_ck_type;
typedef struct sp_ck_item {
  const char *name; /* dataset path, e.g. "fluid/u_k" */
  int type;         /* sp_ck_type */
  int rank;         /* 1..4 */
  uint64_t dims[4];
  void *data; /* read: filled (must be dims-sized); write: source */
} sp_ck_item;
int sp__ckpt_write(const char *path, const sp_ck_item *items, int nitems, const char *spec_json,
                   sp_error *err);
/* Reads each item, checking rank and dims match exactly (error otherwise).
 * *spec_json (may be NULL) receives a malloc'ed copy (sp__free) of the
 * stored spec. */
int sp__ckpt_read(const char *path, sp_ck_item *items, int nitems, char **spec_json, sp_error *err);

/* Whole-file helpers for small text outputs: write temp, fsync, rename. */
int sp__write_file_atomic(const char *path, const char *data, size_t len, sp_error *err);

#endif

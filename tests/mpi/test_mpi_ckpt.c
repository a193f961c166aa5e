/* Checkpoints across rank counts (engine/io_ckpt.c, grid.c): a spectral
 * field and a replicated item written collectively on P ranks are read
 * back on P - 1 ranks (a split of the world), on one MPI rank
 * (MPI_COMM_SELF) and without MPI (the serial reader), and a serial
 * checkpoint is read on P ranks; every value must come back bit for bit
 * and equal the serial FFTW spectrum.  The file never shows the rank
 * count: global shapes only (distributed.md §3).
 */
#include <unistd.h>

#include "sp_core.h"
#include "mpi_test.h"

static double field_value(int i, int j, int k) {
  return sin(0.3 * i + 0.7 * j) * cos(0.2 * k) + 1e-3 * (i * 31 + j * 17 + k * 7);
}

typedef struct {
  sp_comm *c;
  sp_grid g;
  sp_fft *f;
  double *r;
  sp_cplx *s, *blk;
} dist;

static int dist_init(dist *d, const int n[3], const MPI_Comm *mc) {
  sp_error err;
  memset(d, 0, sizeof *d);
  if (mc && !(d->c = sp__comm_create(mc, &err))) return 1;
  if (sp__grid_init_comm(&d->g, n, 1.0, d->c, &err)) return 1;
  d->f = sp__fft_create(&d->g, 1, &err);
  d->r = sp__field_alloc(&d->g);
  d->s = sp__cfield_alloc(&d->g);
  d->blk = sp__cfield_alloc(&d->g);
  if (!d->f || !d->r || !d->s || !d->blk) return 1;
  for (int il = 0; il < d->g.nxl; il++)
    for (int j = 0; j < n[1]; j++)
      for (int k = 0; k < n[2]; k++)
        d->r[sp__ridx(&d->g, il, j, k)] = field_value(il + d->g.x0, j, k);
  sp__fft_r2c(d->f, d->r, d->s);
  return 0;
}
static void dist_free(dist *d) {
  sp__field_free(d->r);
  sp__field_free(d->s);
  sp__field_free(d->blk);
  sp__fft_destroy(d->f);
  sp__grid_free(&d->g);
  sp__comm_destroy(d->c);
}

/* The two items of the test file: the spectrum and a replicated array. */
static void items(dist *d, double *rep, sp_ck_item it[2], sp_ck_slab sl[2]) {
  const uint64_t dims[4] = {(uint64_t)d->g.n[0], (uint64_t)d->g.n[1], (uint64_t)d->g.nzc, 2};
  it[0] = (sp_ck_item){.name = "fluid/u_x", .type = SP_CK_F64, .rank = 4, .data = d->blk};
  memcpy(it[0].dims, dims, sizeof dims);
  it[1] = (sp_ck_item){
      .name = "particles/position", .type = SP_CK_F64, .rank = 2, .dims = {5, 3}, .data = rep};
  memset(sl, 0, 2 * sizeof *sl);
  sp__grid_spec_to_file(&d->g, d->s, d->blk, &sl[0]);
}

/* Read path on the ranks of mc (NULL: serial reader) and compare with the
 * serial spectrum: number of differing values. */
static long read_compare(const char *path, const MPI_Comm *mc, const double *rep_ref) {
  const int n[3] = {24, 20, 16};
  dist d;
  if (dist_init(&d, n, mc)) return 1000000;
  double rep[15] = {0};
  sp_ck_item it[2];
  sp_ck_slab sl[2];
  items(&d, rep, it, sl);
  sp_cplx *want = sp__cfield_alloc(&d.g);
  memcpy(want, d.s, d.g.ncplx * sizeof *want);
  memset(d.blk, 0, d.g.ncplx * sizeof *d.blk);
  sp_error err = {0};
  int rc = sp__ckpt_read_dist(path, it, mc ? sl : NULL, 2, NULL, d.c, &err);
  long bad = rc != 0;
  if (rc) fprintf(stderr, "read: %s\n", err.msg);
  memset(d.s, 0, d.g.ncplx * sizeof *d.s);
  sp__grid_spec_from_file(&d.g, d.blk, d.s);
  bad += memcmp(rep, rep_ref, sizeof rep) != 0;
  for (size_t q = 0; q < d.g.ncplx; q++)
    bad += memcmp(&d.s[q], &want[q], sizeof *want) != 0;
  sp__field_free(want);
  dist_free(&d);
  return bad;
}

SP_TEST(restart_across_ranks) {
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  char path[256], spath[256];
  snprintf(path, sizeof path, "%s/mpi_ckpt_np%d.h5", SP_BINARY_DIR, size);
  snprintf(spath, sizeof spath, "%s/mpi_ckpt_serial_np%d.h5", SP_BINARY_DIR, size);
  double rep[15];
  for (int i = 0; i < 15; i++)
    rep[i] = 0.1 * i - 0.35;
  const int n[3] = {24, 20, 16};

  /* written on all P ranks */
  MPI_Comm world = MPI_COMM_WORLD;
  dist d;
  long bad = dist_init(&d, n, &world);
  sp_ck_item it[2];
  sp_ck_slab sl[2];
  double rep_w[15];
  memcpy(rep_w, rep, sizeof rep);
  items(&d, rep_w, it, sl);
  sp_error err = {0};
  int rc = sp__ckpt_write_dist(path, it, sl, 2, "{}", d.c, &err);
  if (rc) fprintf(stderr, "write: %s\n", err.msg);
  bad += rc != 0;
  dist_free(&d);

  /* the serial writer (rank 0 alone, no MPI) for the reverse direction */
  if (rank == 0) {
    dist s;
    bad += dist_init(&s, n, NULL);
    items(&s, rep_w, it, sl);
    rc = sp__ckpt_write(spath, it, 2, "{}", &err);
    bad += rc != 0;
    dist_free(&s);
  }
  MPI_Barrier(MPI_COMM_WORLD);

  /* read on P (world), P - 1 (split), 1 (self), serial (rank 0) */
  long b_world = read_compare(path, &world, rep);
  MPI_Comm sub;
  MPI_Comm_split(MPI_COMM_WORLD, size > 1 && rank == size - 1 ? MPI_UNDEFINED : 0, rank, &sub);
  long b_sub = sub != MPI_COMM_NULL ? read_compare(path, &sub, rep) : 0;
  if (sub != MPI_COMM_NULL) MPI_Comm_free(&sub);
  MPI_Comm self = MPI_COMM_SELF;
  long b_self = rank == 0 ? read_compare(path, &self, rep) : 0;
  long b_serial = rank == 0 ? read_compare(path, NULL, rep) : 0;
  long b_from_serial = read_compare(spath, &world, rep);

  long cnt[6] = {bad, b_world, b_sub, b_self, b_serial, b_from_serial};
  MPI_Allreduce(MPI_IN_PLACE, cnt, 6, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0) {
    fprintf(stderr,
            "written on %d ranks; values differing when read on %d: %ld, on %d: %ld, on 1 "
            "MPI rank: %ld, serially: %ld; serial file read on %d: %ld\n",
            size, size, cnt[1], size > 1 ? size - 1 : 1, cnt[2], cnt[3], cnt[4], size, cnt[5]);
    unlink(path);
    unlink(spath);
  }
  for (int i = 0; i < 6; i++)
    ASSERT_EQ_INT(cnt[i], 0);
  return 0;
}

/* A missing file or a wrong shape: the same error on every rank, no hang. */
SP_TEST(read_errors_agree) {
  MPI_Comm world = MPI_COMM_WORLD;
  const int n[3] = {24, 20, 16};
  dist d;
  long bad = dist_init(&d, n, &world);
  double rep[15] = {0};
  sp_ck_item it[2];
  sp_ck_slab sl[2];
  items(&d, rep, it, sl);
  sp_error err = {0};
  int rc1 = sp__ckpt_read_dist("/nonexistent/ck.h5", it, sl, 2, NULL, d.c, &err);
  char path[256];
  snprintf(path, sizeof path, "%s/mpi_ckpt_shape_np%d.h5", SP_BINARY_DIR, sp__comm_size(d.c));
  int rc2 = sp__ckpt_write_dist(path, it, sl, 2, "{}", d.c, &err);
  it[1].dims[0] = 6; /* 6 particles expected, 5 stored */
  int rc3 = sp__ckpt_read_dist(path, it, sl, 2, NULL, d.c, &err);
  const int agree = rc3 == SP_EINVAL && strstr(err.msg, "particles/position") != NULL;
  dist_free(&d);
  int me;
  MPI_Comm_rank(MPI_COMM_WORLD, &me);
  if (me == 0) unlink(path);
  int v[4] = {rc1 == SP_EIO, rc2 == SP_OK, agree, bad == 0}, all[4];
  MPI_Allreduce(v, all, 4, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  for (int i = 0; i < 4; i++)
    ASSERT_EQ_INT(all[i], 1);
  return 0;
}

SP_MPI_TEST_MAIN(T(restart_across_ranks), T(read_errors_agree))

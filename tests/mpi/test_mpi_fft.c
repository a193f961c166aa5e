/* The distributed FFT layer (engine/fft.c, grid.c, comm.c) under mpirun,
 * tested against the serial transform in the same process.
 *
 * Every rank builds the same global test field (a function of the global
 * node index only), transforms its x-slab with the FFTW-MPI plans on
 * MPI_COMM_WORLD, and compares, bitwise where distributed.md §1 says the
 * bits agree:
 *   - the r2c spectrum with serial FFTW (sp__grid_init, no MPI) at each of
 *     its local modes (y-slab, transposed);
 *   - the c2r result with the FFTW-MPI transform on MPI_COMM_SELF (the
 *     one-rank MPI run), so P ranks = 1 rank bit for bit;
 *   - the round trip with the input to 1e-14.
 * Failures are reduced over the ranks before any rank returns, so a failing
 * rank never leaves the others waiting in a collective.
 */

#include "sp_core.h"
#include "mpi_test.h"

static double field_value(int i, int j, int k) {
  /* smooth plus hashed noise: every mode is populated */
  uint64_t h = (uint64_t)i * 0x9E3779B97F4A7C15ull ^ (uint64_t)j * 0xC2B2AE3D27D4EB4Full ^
               (uint64_t)k * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return sin(0.3 * i + 0.7 * j) * cos(0.2 * k) + ((double)(h >> 11) * 0x1.0p-53 - 0.5);
}

static void fill_slab(const sp_grid *g, double *a) {
  for (int il = 0; il < g->nxl; il++)
    for (int j = 0; j < g->n[1]; j++)
      for (int k = 0; k < g->n[2]; k++)
        a[sp__ridx(g, il, j, k)] = field_value(il + g->x0, j, k);
}

typedef struct {
  sp_comm *c;
  sp_grid g;
  sp_fft *f;
  double *r, *r2;
  sp_cplx *s;
} dist;

static int dist_init(dist *d, const int n[3], MPI_Comm *mc) {
  sp_error err;
  memset(d, 0, sizeof *d);
  d->c = sp__comm_create(mc, &err);
  if (!d->c || sp__grid_init_comm(&d->g, n, 1.0, d->c, &err)) {
    fprintf(stderr, "%s\n", err.msg);
    return 1;
  }
  d->f = sp__fft_create(&d->g, 1, &err);
  d->r = sp__field_alloc(&d->g);
  d->r2 = sp__field_alloc(&d->g);
  d->s = sp__cfield_alloc(&d->g);
  return !d->f || !d->r || !d->r2 || !d->s;
}
static void dist_free(dist *d) {
  sp__field_free(d->r);
  sp__field_free(d->r2);
  sp__field_free(d->s);
  sp__fft_destroy(d->f);
  sp__grid_free(&d->g);
  sp__comm_destroy(d->c);
}

/* Largest failure count over the ranks (collective). */
static int all_fail(int bad) {
  int any = 0;
  MPI_Allreduce(&bad, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return any;
}

/* c2r_tol 0: the inverse transform bitwise equal to one rank's; else its
 * largest difference at most c2r_tol times the field's largest value. */
static int check_size_tol(int nx, int ny, int nz, double c2r_tol) {
  const int n[3] = {nx, ny, nz};
  int rank;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm world = MPI_COMM_WORLD, self = MPI_COMM_SELF;
  dist w, one;
  int bad = dist_init(&w, n, &world);
  bad |= dist_init(&one, n, &self);
  /* serial reference: the whole grid, no MPI */
  sp_grid gs;
  sp_error err;
  sp_fft *fs = NULL;
  double *rs = NULL;
  sp_cplx *ss = NULL;
  if (!bad && !sp__grid_init(&gs, n, 1.0, &err)) {
    fs = sp__fft_create(&gs, 1, &err);
    rs = sp__field_alloc(&gs);
    ss = sp__cfield_alloc(&gs);
  }
  bad |= !fs || !rs || !ss;
  if (all_fail(bad)) return 1;

  fill_slab(&w.g, w.r);
  fill_slab(&one.g, one.r);
  fill_slab(&gs, rs);
  sp__fft_r2c(fs, rs, ss);

  /* r2c: input untouched, spectrum bitwise equal to serial FFTW */
  memcpy(w.r2, w.r, w.g.nreal * sizeof(double));
  sp__fft_r2c(w.f, w.r, w.s);
  long r2c_diff = 0, input_changed = memcmp(w.r2, w.r, w.g.nreal * sizeof(double)) != 0;
  for (int jl = 0; jl < w.g.nyl; jl++)
    for (int i = 0; i < nx; i++)
      for (int k = 0; k < w.g.nzc; k++) {
        const int j = jl + w.g.y0;
        sp_cplx a = w.s[sp__sidx(&w.g, i, j, k)], b = ss[sp__sidx(&gs, i, j, k)];
        r2c_diff += memcmp(&a, &b, sizeof a) != 0;
      }

  /* round trip (normalised c2r) and c2r bitwise equal to one MPI rank */
  sp__fft_c2r(w.f, w.s, w.r2);
  sp__fft_r2c(one.f, one.r, one.s);
  sp__fft_c2r(one.f, one.s, one.r2);
  double rt = 0, c2r_max = 0, vmax = 0;
  long c2r_diff = 0;
  for (int il = 0; il < w.g.nxl; il++)
    for (int j = 0; j < ny; j++)
      for (int k = 0; k < nz; k++) {
        const double a = w.r2[sp__ridx(&w.g, il, j, k)];
        rt = fmax(rt, fabs(a - w.r[sp__ridx(&w.g, il, j, k)]));
        const double b = one.r2[sp__ridx(&one.g, il + w.g.x0, j, k)];
        c2r_diff += memcmp(&a, &b, sizeof a) != 0;
        c2r_max = fmax(c2r_max, fabs(a - b));
        vmax = fmax(vmax, fabs(b));
      }

  /* in-place r2c: bitwise equal to one MPI rank's in-place transform (not
   * to the out-of-place one: FFTW picks another algorithm for 48 and 100),
   * and equal to the out-of-place spectrum to round-off */
  sp_cplx *ip = sp__cfield_alloc(&w.g), *ip1 = sp__cfield_alloc(&one.g);
  long ip_diff = !ip || !ip1;
  if (!ip_diff) {
    memcpy(ip, w.r, w.g.nreal * sizeof(double));
    sp__fft_r2c_inplace(w.f, ip);
    memcpy(ip1, one.r, one.g.nreal * sizeof(double));
    sp__fft_r2c_inplace(one.f, ip1);
    for (int jl = 0; jl < w.g.nyl; jl++)
      for (int i = 0; i < nx; i++)
        for (int k = 0; k < w.g.nzc; k++) {
          const int j = jl + w.g.y0;
          sp_cplx a = ip[sp__sidx(&w.g, i, j, k)], b = ip1[sp__sidx(&one.g, i, j, k)];
          ip_diff += memcmp(&a, &b, sizeof a) != 0;
          if (cabs(a - w.s[sp__sidx(&w.g, i, j, k)]) > 1e-12 * nx * ny * nz) ip_diff++;
        }
  }
  sp__field_free(ip);
  sp__field_free(ip1);

  long cnt[4] = {r2c_diff, c2r_diff, input_changed, ip_diff};
  MPI_Allreduce(MPI_IN_PLACE, cnt, 4, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &rt, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  double mx[2] = {c2r_max, vmax};
  MPI_Allreduce(MPI_IN_PLACE, mx, 2, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  /* every mode is on exactly one rank */
  long modes = (long)w.g.nyl * nx * w.g.nzc, planes = w.g.nxl;
  MPI_Allreduce(MPI_IN_PLACE, &modes, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &planes, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0)
    fprintf(stderr,
            "%dx%dx%d on %d ranks: r2c modes differing from serial %ld, c2r nodes "
            "differing from 1 rank %ld (by %.3g relative at most), round trip %.3g\n",
            nx, ny, nz, sp__comm_size(w.c), cnt[0], cnt[1], mx[0] / mx[1], rt);
  sp__field_free(rs);
  sp__field_free(ss);
  sp__fft_destroy(fs);
  sp__grid_free(&gs);
  dist_free(&w);
  dist_free(&one);
  ASSERT_EQ_INT(modes, (long)nx * ny * (nz / 2 + 1));
  ASSERT_EQ_INT(planes, nx);
  ASSERT_EQ_INT(cnt[2], 0);
  ASSERT_EQ_INT(cnt[0], 0);
  if (c2r_tol == 0)
    ASSERT_EQ_INT(cnt[1], 0);
  else
    ASSERT(mx[0] <= c2r_tol * mx[1]);
  ASSERT_EQ_INT(cnt[3], 0);
  ASSERT(rt < 1e-14 * 8);
  return 0;
}

static int check_size(int nx, int ny, int nz) { return check_size_tol(nx, ny, nz, 0); }

SP_TEST(fft_32) { return check_size(32, 32, 32); }
SP_TEST(fft_48) { return check_size(48, 48, 48); }
SP_TEST(fft_100) { return check_size(100, 100, 100); }
SP_TEST(fft_16) { return check_size(16, 16, 16); }
SP_TEST(fft_16_32_16) { return check_size(16, 32, 16); }
SP_TEST(fft_32_64_32) { return check_size(32, 64, 32); }
/* Not bitwise across rank counts (FFTW 3.3.10, ESTIMATE): the c2r of 24^3
 * on 2-4 ranks and of 24x48x24 on 2 ranks differ from one rank's in the
 * last bits (found by mode shear's doubled grid); pinned to round-off. */
SP_TEST(fft_24) { return check_size_tol(24, 24, 24, 1e-15); }
SP_TEST(fft_24_48_24) { return check_size_tol(24, 48, 24, 1e-15); }
/* uneven box; with 3 ranks one rank holds no x-planes (blocks of 2, 2, 0) */
SP_TEST(fft_zero_planes) { return check_size(4, 4, 12); }

/* Distributed plans are estimate ones whatever planning is asked (fft.c:
 * a measured plan belongs to one rank count, and checkpoints resume on
 * any): no wisdom to keep, and the spectrum of a "measured" plan is that of
 * the estimate plan bit for bit. */
SP_TEST(measure_is_estimate) {
  const int n[3] = {32, 24, 20};
  MPI_Comm world = MPI_COMM_WORLD;
  dist w;
  int bad = dist_init(&w, n, &world);
  sp_error err = {0};
  const sp_fft_plan_opts po = {SP_FFT_MEASURE, NULL};
  sp_fft *fm = bad ? NULL : sp__fft_create_planned(&w.g, 1, &po, &err);
  sp_cplx *sm = sp__cfield_alloc(&w.g);
  bad |= !fm || !sm;
  if (all_fail(bad)) return 1;
  fill_slab(&w.g, w.r);
  sp__fft_r2c(w.f, w.r, w.s);
  sp__fft_r2c(fm, w.r, sm);
  long cnt[2] = {sp__fft_wisdom(fm) != NULL || sp__fft_from_wisdom(fm), 0};
  for (size_t q = 0; q < w.g.ncplx; q++)
    cnt[1] += memcmp(&w.s[q], &sm[q], sizeof(sp_cplx)) != 0;
  MPI_Allreduce(MPI_IN_PLACE, cnt, 2, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  sp__field_free(sm);
  sp__fft_destroy(fm);
  dist_free(&w);
  ASSERT_EQ_INT(cnt[0], 0);
  ASSERT_EQ_INT(cnt[1], 0);
  return 0;
}

/* More ranks than min(nx, ny): a validation error naming mesh.n and the
 * limit, on every rank, and no hang. */
SP_TEST(too_many_ranks) {
  int size;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  MPI_Comm world = MPI_COMM_WORLD;
  sp_error err = {0};
  sp_comm *c = sp__comm_create(&world, &err);
  ASSERT(c);
  const int n[3] = {2 * size, 2, 8}, lim = 2;
  sp_grid g;
  int rc = sp__grid_init_comm(&g, n, 1.0, c, &err);
  if (rc == 0) sp__grid_free(&g);
  sp__comm_destroy(c);
  if (size <= lim) return 0; /* nothing to refuse with this many ranks */
  ASSERT_EQ_INT(rc, SP_EINVAL);
  ASSERT_STR_EQ(err.field, "mesh.n");
  char want[64];
  snprintf(want, sizeof want, "min(nx, ny) = %d", lim);
  ASSERT_MSG(strstr(err.msg, want), "message lacks '%s': %s", want, err.msg);
  return 0;
}

/* The plane-ordered gather and the exact reductions of comm.c. */
SP_TEST(comm_gather) {
  MPI_Comm world = MPI_COMM_WORLD;
  sp_error err;
  sp_comm *c = sp__comm_create(&world, &err);
  ASSERT(c);
  const int n[3] = {12, 12, 4};
  sp_grid g;
  ASSERT(sp__grid_init_comm(&g, n, 1.0, c, &err) == 0);
  double mine[2 * 12], all[2 * 12];
  for (int il = 0; il < g.nxl; il++) {
    mine[2 * il] = il + g.x0;
    mine[2 * il + 1] = -(il + g.x0);
  }
  int rc = sp__comm_gather_planes(c, mine, g.x0, g.nxl, 12, 2, all);
  int bad = rc != 0;
  for (int i = 0; i < 12; i++)
    bad |= all[2 * i] != i || all[2 * i + 1] != -i;
  double v[2] = {sp__comm_rank(c) == 0 ? 1.5 : 0.0, (double)sp__comm_rank(c)};
  sp__comm_sum(c, v, 1);
  sp__comm_max(c, v + 1, 1);
  bad |= v[0] != 1.5 || v[1] != sp__comm_size(c) - 1;
  sp__grid_free(&g);
  sp__comm_destroy(c);
  ASSERT_EQ_INT(all_fail(bad), 0);
  return 0;
}

SP_MPI_TEST_MAIN(T(fft_32), T(fft_48), T(fft_100), T(fft_16), T(fft_16_32_16), T(fft_32_64_32),
                 T(fft_24), T(fft_24_48_24), T(fft_zero_planes), T(measure_is_estimate),
                 T(too_many_ranks), T(comm_gather))

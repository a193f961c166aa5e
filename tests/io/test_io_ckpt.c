/* Checkpoint files (engine/io_ckpt.c): bit-exact round trip, exact shape
 * checks, error reporting, atomic replacement. */
#include <hdf5.h>

#include "io_test_util.h"
#include "sp_test.h"

static const char *SPEC = "{\"schema\":\"spflow/job/1\",\"steps\":100}";

/* The reference state: awkward values included (-0, denormals, inf, NaN
 * with a payload, extreme integers). */
typedef struct ck_state {
  double u[2][3][4][2];
  double pos[7][3];
  int64_t step[1];
  uint64_t rng[4];
  int64_t image[7][3];
} ck_state;

static void ck_fill(ck_state *s, int seed) {
  double *u = &s->u[0][0][0][0];
  for (int i = 0; i < 48; i++)
    u[i] = sin(seed + i * 0.37) * 1e3;
  u[0] = -0.0;
  u[1] = 4.9e-324;
  u[2] = INFINITY;
  uint64_t nanbits = 0x7ff8dead0000beefULL;
  memcpy(&u[3], &nanbits, sizeof nanbits);
  for (int i = 0; i < 21; i++)
    (&s->pos[0][0])[i] = 1.0 / (i + seed + 1);
  s->step[0] = 123456789012LL + seed;
  s->rng[0] = UINT64_MAX;
  s->rng[1] = 0x9e3779b97f4a7c15ULL;
  s->rng[2] = (uint64_t)seed;
  s->rng[3] = 1;
  for (int i = 0; i < 21; i++)
    (&s->image[0][0])[i] = i % 2 ? INT64_MIN + i : INT64_MAX - i;
}

static int ck_items(ck_state *s, sp_ck_item *it) {
  it[0] = (sp_ck_item){"fluid/u_k", SP_CK_F64, 4, {2, 3, 4, 2}, s->u};
  it[1] = (sp_ck_item){"particles/pos", SP_CK_F64, 2, {7, 3, 0, 0}, s->pos};
  it[2] = (sp_ck_item){"step", SP_CK_I64, 1, {1, 0, 0, 0}, s->step};
  it[3] = (sp_ck_item){"rng/state", SP_CK_U64, 1, {4, 0, 0, 0}, s->rng};
  it[4] = (sp_ck_item){"particles/image", SP_CK_I64, 2, {7, 3, 0, 0}, s->image};
  return 5;
}

static char *ck_path(const char *dir, char *buf, size_t n) {
  snprintf(buf, n, "%s/checkpoint.h5", dir);
  return buf;
}

/* A fresh directory with the reference checkpoint (seed 1) in it:
 * returns the directory, fills path, *a, ia[5] and *n. */
static char *ck_setup(const char *tag, char *path, size_t len, ck_state *a, sp_ck_item *ia,
                      int *n) {
  char *dir = io_tmpdir(tag);
  sp_error err = {0};
  if (!dir) return NULL;
  ck_path(dir, path, len);
  ck_fill(a, 1);
  *n = ck_items(a, ia);
  if (sp__ckpt_write(path, ia, *n, SPEC, &err) != SP_OK) {
    fprintf(stderr, "ck_setup: %s\n", err.msg);
    return NULL;
  }
  return dir;
}

/* Write and read back: every array bit for bit, the spec, no temp file. */
SP_TEST(round_trip) {
  char *dir = io_tmpdir("ck_rt"), path[600];
  ASSERT(dir);
  ck_path(dir, path, sizeof path);
  ck_state a, b;
  sp_ck_item ia[5], ib[5];
  ck_fill(&a, 1);
  memset(&b, 0x55, sizeof b);
  int n = ck_items(&a, ia);
  ck_items(&b, ib);
  sp_error err = {0};
  ASSERT_MSG(sp__ckpt_write(path, ia, n, SPEC, &err) == SP_OK, "%s", err.msg);
  ASSERT_EQ_INT(io_count_suffix(dir, ".tmp"), 0);
  char *spec = NULL;
  ASSERT_MSG(sp__ckpt_read(path, ib, n, &spec, &err) == SP_OK, "%s", err.msg);
  ASSERT(memcmp(&a, &b, sizeof a) == 0);
  ASSERT_STR_EQ(spec, SPEC);
  sp__free(spec);
  /* reading a subset, in another order, without the spec */
  memset(&b, 0, sizeof b);
  sp_ck_item two[2] = {ib[3], ib[0]};
  ASSERT_MSG(sp__ckpt_read(path, two, 2, NULL, &err) == SP_OK, "%s", err.msg);
  ASSERT(memcmp(a.rng, b.rng, sizeof a.rng) == 0 && memcmp(a.u, b.u, sizeof a.u) == 0);
  /* stored types and the format mark, seen by a plain HDF5 reader */
  hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT(f >= 0);
  hid_t d = H5Dopen2(f, "fluid/u_k", H5P_DEFAULT), t = H5Dget_type(d);
  ASSERT(H5Tequal(t, H5T_IEEE_F64LE) > 0);
  H5Tclose(t);
  H5Dclose(d);
  d = H5Dopen2(f, "rng/state", H5P_DEFAULT);
  t = H5Dget_type(d);
  ASSERT(H5Tequal(t, H5T_STD_U64LE) > 0);
  H5Tclose(t);
  H5Dclose(d);
  hid_t at = H5Aopen(f, "format", H5P_DEFAULT);
  t = H5Aget_type(at);
  char fmt[64] = {0};
  ASSERT(H5Tget_size(t) < sizeof fmt && H5Aread(at, t, fmt) >= 0);
  ASSERT_STR_EQ(fmt, "spflow-checkpoint-1");
  H5Tclose(t);
  H5Aclose(at);
  H5Fclose(f);
  io_rmdir(dir);
  return 0;
}

/* Writing over an existing checkpoint replaces it whole. */
SP_TEST(overwrite) {
  ck_state a, b, c;
  sp_ck_item ia[5], ic[5];
  sp_error err;
  ck_fill(&b, 2);
  char path[600];
  int n;
  char *dir = ck_setup("ck_over", path, sizeof path, &a, ia, &n);
  ASSERT(dir);
  ck_items(&b, ia);
  ASSERT(sp__ckpt_write(path, ia, n, "{\"v\":2}", &err) == SP_OK);
  ck_items(&c, ic);
  char *spec = NULL;
  ASSERT(sp__ckpt_read(path, ic, n, &spec, &err) == SP_OK);
  ASSERT(memcmp(&b, &c, sizeof b) == 0);
  ASSERT_STR_EQ(spec, "{\"v\":2}");
  sp__free(spec);
  ASSERT_EQ_INT(io_count_suffix(dir, ".tmp"), 0);
  io_rmdir(dir);
  return 0;
}

/* Other dims or rank: SP_EINVAL naming the item and both shapes, and no
 * buffer is touched (checks come before reads). */
SP_TEST(dims_mismatch) {
  ck_state a, b, b0;
  sp_ck_item ia[5], ib[5];
  sp_error err = {0};
  char path[600];
  int n;
  char *dir = ck_setup("ck_dims", path, sizeof path, &a, ia, &n);
  ASSERT(dir);
  memset(&b, 0x33, sizeof b);
  b0 = b;
  ck_items(&b, ib);
  ib[4].dims[0] = 6; /* last item: the earlier ones would have been read */
  char *spec = (char *)"untouched";
  ASSERT_EQ_INT(sp__ckpt_read(path, ib, n, &spec, &err), SP_EINVAL);
  ASSERT_MSG(strstr(err.msg, "particles/image") && strstr(err.msg, "7x3") && strstr(err.msg, "6x3"),
             "%s", err.msg);
  ASSERT_STR_EQ(err.field, "particles/image");
  ASSERT(memcmp(&b, &b0, sizeof b) == 0);
  ASSERT_STR_EQ(spec, "untouched");
  ck_items(&b, ib);
  ib[1].rank = 1;
  ib[1].dims[0] = 21;
  ASSERT_EQ_INT(sp__ckpt_read(path, ib, n, NULL, &err), SP_EINVAL);
  ASSERT_MSG(strstr(err.msg, "particles/pos") && strstr(err.msg, "rank 2"), "%s", err.msg);
  io_rmdir(dir);
  return 0;
}

/* A float64 item read as int64 (or signed as unsigned) is refused. */
SP_TEST(type_mismatch) {
  ck_state a;
  sp_ck_item ia[5];
  sp_error err = {0};
  char path[600];
  int n;
  char *dir = ck_setup("ck_type", path, sizeof path, &a, ia, &n);
  ASSERT(dir);
  ia[1].type = SP_CK_I64;
  ASSERT_EQ_INT(sp__ckpt_read(path, &ia[1], 1, NULL, &err), SP_EINVAL);
  ASSERT_MSG(strstr(err.msg, "particles/pos") && strstr(err.msg, "int64"), "%s", err.msg);
  ia[3].type = SP_CK_I64;
  ASSERT_EQ_INT(sp__ckpt_read(path, &ia[3], 1, NULL, &err), SP_EINVAL);
  io_rmdir(dir);
  return 0;
}

/* A missing item, or one under a missing group, is named in the error. */
SP_TEST(missing_item) {
  ck_state a;
  sp_ck_item ia[5];
  sp_error err = {0};
  char path[600];
  int n;
  char *dir = ck_setup("ck_miss", path, sizeof path, &a, ia, &n);
  ASSERT(dir);
  double x[3];
  sp_ck_item m1 = {"fluid/nope", SP_CK_F64, 1, {3}, x},
             m2 = {"nogroup/deep/x", SP_CK_F64, 1, {3}, x}, m3 = {"fluid", SP_CK_F64, 1, {3}, x};
  ASSERT_EQ_INT(sp__ckpt_read(path, &m1, 1, NULL, &err), SP_EINVAL);
  ASSERT_MSG(strstr(err.msg, "fluid/nope"), "%s", err.msg);
  ASSERT_STR_EQ(err.field, "fluid/nope");
  ASSERT_EQ_INT(sp__ckpt_read(path, &m2, 1, NULL, &err), SP_EINVAL);
  ASSERT_MSG(strstr(err.msg, "nogroup/deep/x"), "%s", err.msg);
  ASSERT_EQ_INT(sp__ckpt_read(path, &m3, 1, NULL, &err), SP_EINVAL); /* a group, not data */
  ASSERT_MSG(strstr(err.msg, "fluid"), "%s", err.msg);
  io_rmdir(dir);
  return 0;
}

SP_TEST(missing_file) {
  char *dir = io_tmpdir("ck_nofile"), path[600];
  ASSERT(dir);
  ck_path(dir, path, sizeof path);
  ck_state a;
  sp_ck_item ia[5];
  int n = ck_items(&a, ia);
  sp_error err = {0};
  ASSERT_EQ_INT(sp__ckpt_read(path, ia, n, NULL, &err), SP_EIO);
  ASSERT_MSG(strstr(err.msg, path) && strstr(err.msg, "No such file"), "%s", err.msg);
  io_rmdir(dir);
  return 0;
}

/* A text file, or an HDF5 file that is not a checkpoint, is refused. */
SP_TEST(not_checkpoint) {
  char *dir = io_tmpdir("ck_notck"), path[600];
  ASSERT(dir);
  ck_path(dir, path, sizeof path);
  sp_error err = {0};
  ASSERT(sp__write_file_atomic(path, "hello\n", 6, &err) == SP_OK);
  double x[3];
  sp_ck_item it = {"x", SP_CK_F64, 1, {3}, x};
  ASSERT_EQ_INT(sp__ckpt_read(path, &it, 1, NULL, &err), SP_EIO);
  hid_t f = H5Fcreate(path, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Fclose(f);
  ASSERT_EQ_INT(sp__ckpt_read(path, &it, 1, NULL, &err), SP_EINVAL);
  ASSERT_MSG(strstr(err.msg, "spflow-checkpoint-1"), "%s", err.msg);
  io_rmdir(dir);
  return 0;
}

/* A write that fails (a duplicate item name here; a full disk alike)
 * leaves the previous checkpoint intact and no temp file. */
SP_TEST(failed_write_keeps_old) {
  ck_state a, b, c;
  sp_ck_item ia[6], ic[5];
  sp_error err = {0};
  ck_fill(&b, 2);
  char path[600];
  int n;
  char *dir = ck_setup("ck_fail", path, sizeof path, &a, ia, &n);
  ASSERT(dir);
  ck_items(&b, ia);
  ia[5] = ia[2]; /* "step" twice */
  ASSERT_EQ_INT(sp__ckpt_write(path, ia, 6, SPEC, &err), SP_EHDF5);
  ASSERT_MSG(strstr(err.msg, "step"), "%s", err.msg);
  ASSERT_EQ_INT(io_count_suffix(dir, ".tmp"), 0);
  ck_items(&c, ic);
  ASSERT(sp__ckpt_read(path, ic, n, NULL, &err) == SP_OK);
  ASSERT(memcmp(&a, &c, sizeof a) == 0);
  /* a directory that does not exist */
  char bad[700];
  snprintf(bad, sizeof bad, "%s/no/such/ck.h5", dir);
  ASSERT_EQ_INT(sp__ckpt_write(bad, ic, n, SPEC, &err), SP_EIO);
  ASSERT_MSG(strstr(err.msg, "no/such"), "%s", err.msg);
  io_rmdir(dir);
  return 0;
}

SP_TEST(bad_items) {
  char *dir = io_tmpdir("ck_bad"), path[600];
  ASSERT(dir);
  ck_path(dir, path, sizeof path);
  double x[3];
  sp_error err = {0};
  sp_ck_item bad[] = {{"", SP_CK_F64, 1, {3}, x},     {"/abs", SP_CK_F64, 1, {3}, x},
                      {"a//b", SP_CK_F64, 1, {3}, x}, {"x", 7, 1, {3}, x},
                      {"x", SP_CK_F64, 0, {3}, x},    {"x", SP_CK_F64, 5, {3}, x},
                      {"x", SP_CK_F64, 1, {3}, NULL}};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    ASSERT_EQ_INT(sp__ckpt_write(path, &bad[i], 1, SPEC, &err), SP_EINVAL);
    ASSERT_EQ_INT(sp__ckpt_read(path, &bad[i], 1, NULL, &err), SP_EINVAL);
  }
  ASSERT(!io_exists(path));
  /* an empty array is fine */
  sp_ck_item empty = {"none", SP_CK_F64, 1, {0}, NULL};
  ASSERT_MSG(sp__ckpt_write(path, &empty, 1, SPEC, &err) == SP_OK, "%s", err.msg);
  ASSERT_MSG(sp__ckpt_read(path, &empty, 1, NULL, &err) == SP_OK, "%s", err.msg);
  io_rmdir(dir);
  return 0;
}

/* Every allocation failure is SP_ENOMEM (never a crash or a half file). */
SP_TEST(oom_sweep) {
  char *dir = io_tmpdir("ck_oom"), path[600];
  ASSERT(dir);
  ck_path(dir, path, sizeof path);
  ck_state a, b;
  sp_ck_item ia[5], ib[5];
  ck_fill(&a, 1);
  int n = ck_items(&a, ia);
  ck_items(&b, ib);
  int done = 0;
  for (long k = 1; k < 100 && !done; k++) {
    sp_error err = {0};
    char *spec = NULL;
    unlink(path);
    sp__alloc_fail_after(k);
    int rc = sp__ckpt_write(path, ia, n, SPEC, &err);
    if (rc == SP_OK) rc = sp__ckpt_read(path, ib, n, &spec, &err);
    sp__alloc_fail_after(0);
    ASSERT_MSG(rc == SP_OK || rc == SP_ENOMEM, "k=%ld rc=%d %s", k, rc, err.msg);
    ASSERT_EQ_INT(io_count_suffix(dir, ".tmp"), 0);
    if (rc == SP_OK) {
      ASSERT(memcmp(&a, &b, sizeof a) == 0 && spec && strcmp(spec, SPEC) == 0);
      ASSERT_MSG(k > 3, "only %ld allocations: the sweep tested nothing", k);
      done = 1;
    }
    sp__free(spec);
  }
  ASSERT(done);
  io_rmdir(dir);
  return 0;
}

SP_TEST_MAIN(T(round_trip), T(overwrite), T(dims_mismatch), T(type_mismatch), T(missing_item),
             T(missing_file), T(not_checkpoint), T(failed_write_keeps_old), T(bad_items),
             T(oom_sweep))

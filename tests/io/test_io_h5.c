/* result.h5 + result.xmf (engine/io_hdf5.c): layout, values on a
 * non-cubic grid, H5MD structure, several frames, resume truncation, the
 * XDMF sidecar, and an h5py read-back. */
#include <fcntl.h>
#include <pthread.h>
#include <time.h>

#include <hdf5.h>

#include "io_test_util.h"
#include "sp_test.h"

#define NP 5
static const char *SPEC = "{\"schema\":\"spflow/job/1\",\"mode\":\"navier_stokes\",\"steps\":30}";

/* ---- HDF5 read helpers (silent; -1 / NaN on failure) --------------------- */

static int h5_dims(hid_t f, const char *path, hsize_t *dims) {
  int rank = -1;
  H5E_BEGIN_TRY {
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    if (d >= 0) {
      hid_t s = H5Dget_space(d);
      rank = H5Sget_simple_extent_ndims(s);
      H5Sget_simple_extent_dims(s, dims, NULL);
      H5Sclose(s);
      H5Dclose(d);
    }
  }
  H5E_END_TRY;
  return rank;
}

static int h5_read(hid_t f, const char *path, hid_t mtype, void *buf) {
  int rc = -1;
  H5E_BEGIN_TRY {
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    if (d >= 0) {
      rc = H5Dread(d, mtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0 ? -1 : 0;
      H5Dclose(d);
    }
  }
  H5E_END_TRY;
  return rc;
}

/* Is the dataset stored with exactly this file type? */
static int h5_type_is(hid_t f, const char *path, hid_t ftype) {
  int eq = 0;
  H5E_BEGIN_TRY {
    hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    if (d >= 0) {
      hid_t t = H5Dget_type(d);
      eq = H5Tequal(t, ftype) > 0;
      H5Tclose(t);
      H5Dclose(d);
    }
  }
  H5E_END_TRY;
  return eq;
}

static int h5_attr(hid_t f, const char *obj, const char *name, hid_t mtype, void *buf) {
  int rc = -1;
  H5E_BEGIN_TRY {
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) {
      rc = H5Aread(a, mtype, buf) < 0 ? -1 : 0;
      H5Aclose(a);
    }
  }
  H5E_END_TRY;
  return rc;
}

/* Scalar fixed-length string attribute into buf (NUL-terminated). */
static int h5_attr_str(hid_t f, const char *obj, const char *name, char *buf, size_t n) {
  int rc = -1;
  H5E_BEGIN_TRY {
    hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
    if (a >= 0) {
      hid_t t = H5Aget_type(a);
      size_t sz = H5Tget_size(t);
      if (sz < n) {
        memset(buf, 0, n);
        rc = H5Aread(a, t, buf) < 0 ? -1 : 0;
      }
      H5Tclose(t);
      H5Aclose(a);
    }
  }
  H5E_END_TRY;
  return rc;
}

static int h5_has(hid_t f, const char *path) {
  int r = 0;
  H5E_BEGIN_TRY { r = H5Oexists_by_name(f, path, H5P_DEFAULT) > 0; }
  H5E_END_TRY;
  return r;
}

static hid_t h5_open(const char *dir) {
  char p[600];
  snprintf(p, sizeof p, "%s/result.h5", dir);
  /* a plain reader: default access, with HDF5's file locking */
  hid_t f;
  H5E_BEGIN_TRY { f = H5Fopen(p, H5F_ACC_RDONLY, H5P_DEFAULT); }
  H5E_END_TRY;
  return f;
}

/* ---- writing frames --------------------------------------------------------- */

/* Write frame `frame` at step 10*frame: phi (scalar), u (vector) with
 * values offset by the frame, and particles. */
static int write_frame(sp_h5_result *r, const sp_io_grid *g, int frame, int64_t np, sp_error *err) {
  float *phi = io_field(g, 1, (float)frame), *u = io_field(g, 3, (float)frame);
  sp_io_field fl[2] = {{"phi", 1, phi}, {"u", 3, u}};
  io_parts q;
  io_parts_make(&q, np, frame);
  int rc = sp__h5_result_write(r, 10 * frame, 0.5 * frame, fl, 2, &q.p, err);
  io_parts_free(&q);
  free(phi);
  free(u);
  return rc;
}

static int write_run(const char *dir, int nframes, int64_t np) {
  sp_io_grid g = io_grid();
  sp_error err = {0};
  sp_h5_result *r = sp__h5_result_open(dir, &g, np, SPEC, -1, &err);
  ASSERT_MSG(r, "open: %s", err.msg);
  for (int fr = 0; fr < nframes; fr++) {
    int rc = write_frame(r, &g, fr, np, &err);
    ASSERT_MSG(rc == SP_OK, "write %d: %s", fr, err.msg);
  }
  ASSERT_EQ_INT(sp__h5_result_close(r, &err), SP_OK);
  return 0;
}

/* Check the field datasets of frame `frame`: shape [nz][ny][nx](,3), type
 * float32 LE, data[k][j][i] = f(i,j,k) + frame. */
static int check_fields(hid_t f, int frame) {
  sp_io_grid g = io_grid();
  int nx = g.n[0], ny = g.n[1], nz = g.n[2];
  char path[128];
  hsize_t dims[4] = {0};
  snprintf(path, sizeof path, "fields/step_%08d/phi", 10 * frame);
  ASSERT_EQ_INT(h5_dims(f, path, dims), 3);
  ASSERT_EQ_INT(dims[0], nz);
  ASSERT_EQ_INT(dims[1], ny);
  ASSERT_EQ_INT(dims[2], nx);
  ASSERT(h5_type_is(f, path, H5T_IEEE_F32LE));
  float *phi = malloc(sizeof(float) * nx * ny * nz), *u = malloc(sizeof(float) * nx * ny * nz * 3);
  ASSERT(h5_read(f, path, H5T_NATIVE_FLOAT, phi) == 0);
  snprintf(path, sizeof path, "fields/step_%08d/u", 10 * frame);
  ASSERT_EQ_INT(h5_dims(f, path, dims), 4);
  ASSERT(dims[0] == (hsize_t)nz && dims[1] == (hsize_t)ny && dims[2] == (hsize_t)nx &&
         dims[3] == 3);
  ASSERT(h5_type_is(f, path, H5T_IEEE_F32LE));
  ASSERT(h5_read(f, path, H5T_NATIVE_FLOAT, u) == 0);
  for (int k = 0; k < nz; k++)
    for (int j = 0; j < ny; j++)
      for (int i = 0; i < nx; i++) {
        float want = (float)(i + 100 * j + 10000 * k + frame);
        size_t at = ((size_t)k * ny + j) * nx + i;
        ASSERT_MSG(phi[at] == want, "phi[%d][%d][%d] = %g, want %g", k, j, i, phi[at], want);
        ASSERT_MSG(u[3 * at] == want && u[3 * at + 1] == -want && u[3 * at + 2] == 2 * want,
                   "u[%d][%d][%d] wrong", k, j, i);
      }
  free(phi);
  free(u);
  int64_t st = -1;
  double t = -1;
  snprintf(path, sizeof path, "fields/step_%08d", 10 * frame);
  ASSERT(h5_attr(f, path, "step", H5T_NATIVE_INT64, &st) == 0);
  ASSERT(h5_attr(f, path, "time", H5T_NATIVE_DOUBLE, &t) == 0);
  ASSERT_EQ_INT(st, 10 * frame);
  ASSERT_NEAR(t, 0.5 * frame, 0);
  return 0;
}

/* /fields/index and H5MD step/time hold exactly frames 0..n-1. */
static int check_index(hid_t f, int n, int64_t np) {
  hsize_t dims[3];
  int64_t st[16];
  double tm[16];
  ASSERT_EQ_INT(h5_dims(f, "fields/index/step", dims), 1);
  ASSERT_EQ_INT(dims[0], n);
  ASSERT_EQ_INT(h5_dims(f, "fields/index/time", dims), 1);
  ASSERT_EQ_INT(dims[0], n);
  ASSERT(h5_type_is(f, "fields/index/step", H5T_STD_I64LE));
  ASSERT(h5_type_is(f, "fields/index/time", H5T_IEEE_F64LE));
  if (n) {
    ASSERT(h5_read(f, "fields/index/step", H5T_NATIVE_INT64, st) == 0);
    ASSERT(h5_read(f, "fields/index/time", H5T_NATIVE_DOUBLE, tm) == 0);
  }
  for (int i = 0; i < n; i++) {
    ASSERT_EQ_INT(st[i], 10 * i);
    ASSERT_NEAR(tm[i], 0.5 * i, 0);
  }
  if (np == 0) return 0;
  ASSERT_EQ_INT(h5_dims(f, "particles/colloids/position/step", dims), 1);
  ASSERT_EQ_INT(dims[0], n);
  ASSERT_EQ_INT(h5_dims(f, "particles/colloids/position/value", dims), 3);
  ASSERT(dims[0] == (hsize_t)n && dims[1] == (hsize_t)np && dims[2] == 3);
  ASSERT_EQ_INT(h5_dims(f, "particles/colloids/orientation/value", dims), 3);
  ASSERT(dims[0] == (hsize_t)n && dims[1] == (hsize_t)np && dims[2] == 4);
  if (n) {
    ASSERT(h5_read(f, "particles/colloids/velocity/step", H5T_NATIVE_INT64, st) == 0);
    ASSERT(h5_read(f, "particles/colloids/torque/time", H5T_NATIVE_DOUBLE, tm) == 0);
  }
  for (int i = 0; i < n; i++) {
    ASSERT_EQ_INT(st[i], 10 * i);
    ASSERT_NEAR(tm[i], 0.5 * i, 0);
  }
  return 0;
}

/* Every element's value of every frame holds what write_frame gave. */
static int check_particles(hid_t f, int n) {
  static const char *el[] = {"position", "velocity", "omega", "force", "torque"};
  static const int what[] = {0, 1, 2, 3, 4};
  double *v = malloc(sizeof(double) * n * NP * 4);
  int32_t *im = malloc(sizeof(int32_t) * n * NP * 3);
  char path[96];
  for (int e = 0; e < 5; e++) {
    snprintf(path, sizeof path, "particles/colloids/%s/value", el[e]);
    ASSERT(h5_type_is(f, path, H5T_IEEE_F64LE));
    ASSERT(h5_read(f, path, H5T_NATIVE_DOUBLE, v) == 0);
    for (int t = 0; t < n; t++)
      for (int i = 0; i < NP; i++)
        for (int c = 0; c < 3; c++)
          ASSERT_MSG(v[(t * NP + i) * 3 + c] == io_pval(t, i, c, what[e]), "%s[%d][%d][%d]", el[e],
                     t, i, c);
  }
  ASSERT(h5_read(f, "particles/colloids/orientation/value", H5T_NATIVE_DOUBLE, v) == 0);
  for (int t = 0; t < n; t++)
    for (int i = 0; i < NP; i++)
      for (int c = 0; c < 4; c++)
        ASSERT(v[(t * NP + i) * 4 + c] == io_pval(t, i, c, 5));
  ASSERT(h5_type_is(f, "particles/colloids/image/value", H5T_STD_I32LE));
  ASSERT(h5_read(f, "particles/colloids/image/value", H5T_NATIVE_INT32, im) == 0);
  for (int t = 0; t < n; t++)
    for (int i = 0; i < NP; i++)
      for (int c = 0; c < 3; c++)
        ASSERT_EQ_INT(im[(t * NP + i) * 3 + c], t - c - i);
  free(v);
  free(im);
  return 0;
}

/* ---- tests -------------------------------------------------------------------- */

/* A 12x8x6 grid: shapes, types, values f(i,j,k) read back as data[k][j][i],
 * per-step attributes, the index, coordinates and the axis attributes. */
SP_TEST(noncubic_fields) {
  char *dir = io_tmpdir("noncubic");
  ASSERT(dir);
  if (write_run(dir, 2, NP)) return 1;
  hid_t f = h5_open(dir);
  ASSERT(f >= 0);
  for (int fr = 0; fr < 2; fr++)
    if (check_fields(f, fr)) return 1;
  if (check_index(f, 2, NP)) return 1;
  /* coordinates */
  sp_io_grid g = io_grid();
  static const char *ax[3] = {"fields/x", "fields/y", "fields/z"};
  double c[16];
  for (int a = 0; a < 3; a++) {
    hsize_t d[1];
    ASSERT_EQ_INT(h5_dims(f, ax[a], d), 1);
    ASSERT_EQ_INT(d[0], g.n[a]);
    ASSERT(h5_type_is(f, ax[a], H5T_IEEE_F64LE));
    ASSERT(h5_read(f, ax[a], H5T_NATIVE_DOUBLE, c) == 0);
    for (int i = 0; i < g.n[a]; i++)
      ASSERT_NEAR(c[i], g.origin[a] + i * g.dx, 1e-15);
  }
  /* axis documentation, on / and /fields */
  static const char *objs[2] = {"/", "/fields"};
  for (int o = 0; o < 2; o++) {
    char s[512];
    int64_t n[3];
    double dx, org[3];
    ASSERT(h5_attr_str(f, objs[o], "axes", s, sizeof s) == 0);
    ASSERT_STR_EQ(s, "z,y,x");
    ASSERT(h5_attr_str(f, objs[o], "layout", s, sizeof s) == 0);
    ASSERT(strstr(s, "[nz][ny][nx]"));
    ASSERT(h5_attr(f, objs[o], "n", H5T_NATIVE_INT64, n) == 0);
    ASSERT(n[0] == 12 && n[1] == 8 && n[2] == 6);
    ASSERT(h5_attr(f, objs[o], "dx", H5T_NATIVE_DOUBLE, &dx) == 0);
    ASSERT_NEAR(dx, 0.5, 0);
    ASSERT(h5_attr(f, objs[o], "origin", H5T_NATIVE_DOUBLE, org) == 0);
    ASSERT(org[0] == 1 && org[1] == 2 && org[2] == 3);
  }
  char s[64];
  ASSERT(h5_attr_str(f, "/fields/step_00000010/u", "axes", s, sizeof s) == 0);
  ASSERT_STR_EQ(s, "z,y,x,component");
  H5Fclose(f);
  io_rmdir(dir);
  return 0;
}

/* H5MD 1.1: /h5md metadata, box, elements with step/time/value, shared
 * step/time (hard links), id/species/radius, /parameters@job_spec. */
SP_TEST(h5md_structure) {
  char *dir = io_tmpdir("h5md");
  ASSERT(dir);
  if (write_run(dir, 3, NP)) return 1;
  hid_t f = h5_open(dir);
  ASSERT(f >= 0);
  int32_t ver[2] = {0, 0}, dim = 0;
  ASSERT(h5_attr(f, "/h5md", "version", H5T_NATIVE_INT32, ver) == 0);
  ASSERT(ver[0] == 1 && ver[1] == 1);
  char s[256];
  ASSERT(h5_attr_str(f, "/h5md/author", "name", s, sizeof s) == 0);
  ASSERT(s[0]);
  ASSERT(h5_attr_str(f, "/h5md/creator", "name", s, sizeof s) == 0);
  ASSERT_STR_EQ(s, "spflow");
  ASSERT(h5_attr_str(f, "/h5md/creator", "version", s, sizeof s) == 0);
  ASSERT_STR_EQ(s, SP_VERSION_STRING);
  ASSERT(h5_attr(f, "/particles/colloids/box", "dimension", H5T_NATIVE_INT32, &dim) == 0);
  ASSERT_EQ_INT(dim, 3);
  char bnd[3][8];
  {
    hid_t a = H5Aopen_by_name(f, "/particles/colloids/box", "boundary", H5P_DEFAULT, H5P_DEFAULT);
    hid_t t = H5Aget_type(a), sp = H5Aget_space(a);
    hsize_t n = 0;
    H5Sget_simple_extent_dims(sp, &n, NULL);
    ASSERT_EQ_INT(n, 3);
    ASSERT_EQ_INT(H5Tget_size(t), 8);
    ASSERT(H5Aread(a, t, bnd) >= 0);
    for (int i = 0; i < 3; i++)
      ASSERT(strncmp(bnd[i], "periodic", 8) == 0);
    H5Sclose(sp);
    H5Tclose(t);
    H5Aclose(a);
  }
  double edges[3];
  ASSERT(h5_read(f, "particles/colloids/box/edges", H5T_NATIVE_DOUBLE, edges) == 0);
  ASSERT(edges[0] == 6 && edges[1] == 4 && edges[2] == 3);
  static const char *el[] = {"position", "image", "velocity", "orientation",
                             "omega",    "force", "torque"};
  H5O_info_t ps, pt;
  ASSERT(H5Oget_info_by_name2(f, "particles/colloids/position/step", &ps, H5O_INFO_BASIC,
                              H5P_DEFAULT) >= 0);
  ASSERT(H5Oget_info_by_name2(f, "particles/colloids/position/time", &pt, H5O_INFO_BASIC,
                              H5P_DEFAULT) >= 0);
  ASSERT_EQ_INT(ps.rc, 7); /* one link per element */
  for (int e = 0; e < 7; e++) {
    char p[96];
    H5O_info_t oi;
    snprintf(p, sizeof p, "particles/colloids/%s/step", el[e]);
    ASSERT(H5Oget_info_by_name2(f, p, &oi, H5O_INFO_BASIC, H5P_DEFAULT) >= 0);
    ASSERT(oi.addr == ps.addr);
    ASSERT(h5_type_is(f, p, H5T_STD_I64LE));
    snprintf(p, sizeof p, "particles/colloids/%s/time", el[e]);
    ASSERT(H5Oget_info_by_name2(f, p, &oi, H5O_INFO_BASIC, H5P_DEFAULT) >= 0);
    ASSERT(oi.addr == pt.addr);
    ASSERT(h5_type_is(f, p, H5T_IEEE_F64LE));
    /* value: chunked, extendible along axis 0 only */
    snprintf(p, sizeof p, "particles/colloids/%s/value", el[e]);
    hid_t d = H5Dopen2(f, p, H5P_DEFAULT), sp = H5Dget_space(d), pl = H5Dget_create_plist(d);
    hsize_t dims[3], maxd[3];
    H5Sget_simple_extent_dims(sp, dims, maxd);
    ASSERT(maxd[0] == H5S_UNLIMITED && maxd[1] == NP && maxd[2] == dims[2]);
    ASSERT(H5Pget_layout(pl) == H5D_CHUNKED);
    H5Pclose(pl);
    H5Sclose(sp);
    H5Dclose(d);
  }
  if (check_index(f, 3, NP) || check_particles(f, 3)) return 1;
  int64_t id[NP];
  int32_t sp[NP];
  double rad[NP];
  ASSERT(h5_type_is(f, "particles/colloids/id", H5T_STD_I64LE));
  ASSERT(h5_type_is(f, "particles/colloids/species", H5T_STD_I32LE));
  ASSERT(h5_type_is(f, "particles/colloids/radius", H5T_IEEE_F64LE));
  ASSERT(h5_read(f, "particles/colloids/id", H5T_NATIVE_INT64, id) == 0);
  ASSERT(h5_read(f, "particles/colloids/species", H5T_NATIVE_INT32, sp) == 0);
  ASSERT(h5_read(f, "particles/colloids/radius", H5T_NATIVE_DOUBLE, rad) == 0);
  for (int i = 0; i < NP; i++) {
    ASSERT_EQ_INT(id[i], i);
    ASSERT_EQ_INT(sp[i], i % 2);
    ASSERT_NEAR(rad[i], 2.0 + 0.5 * i, 0);
  }
  char spec[256];
  ASSERT(h5_attr_str(f, "/parameters", "job_spec", spec, sizeof spec) == 0);
  ASSERT_STR_EQ(spec, SPEC);
  ASSERT(h5_attr_str(f, "/parameters", "engine_version", spec, sizeof spec) == 0);
  ASSERT_STR_EQ(spec, SP_VERSION_STRING);
  H5Fclose(f);
  io_rmdir(dir);
  return 0;
}

/* Mode shear: the walls make the y boundary "none"; a NULL quaternion is
 * stored as the identity; NULL members as zeros. */
SP_TEST(shear_box_and_null_members) {
  char *dir = io_tmpdir("shear");
  ASSERT(dir);
  sp_io_grid g = io_grid();
  g.walls = 1;
  sp_error err = {0};
  sp_h5_result *r = sp__h5_result_open(dir, &g, 2, "{\"mode\":\"shear\",\"steps\":1}", -1, &err);
  ASSERT_MSG(r, "%s", err.msg);
  double pos[6] = {1, 2, 3, 4, 5, 6};
  sp_io_particles p = {2, pos, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
  ASSERT_MSG(sp__h5_result_write(r, 0, 0.0, NULL, 0, &p, &err) == SP_OK, "%s", err.msg);
  ASSERT_EQ_INT(sp__h5_result_close(r, &err), SP_OK);
  hid_t f = h5_open(dir);
  ASSERT(f >= 0);
  hid_t a = H5Aopen_by_name(f, "/particles/colloids/box", "boundary", H5P_DEFAULT, H5P_DEFAULT);
  hid_t t = H5Aget_type(a);
  char bnd[3][8];
  ASSERT(H5Aread(a, t, bnd) >= 0);
  H5Tclose(t);
  H5Aclose(a);
  ASSERT(strncmp(bnd[0], "periodic", 8) == 0 && strcmp(bnd[1], "none") == 0 &&
         strncmp(bnd[2], "periodic", 8) == 0);
  double q[8], v[6];
  ASSERT(h5_read(f, "particles/colloids/orientation/value", H5T_NATIVE_DOUBLE, q) == 0);
  ASSERT(q[0] == 1 && q[1] == 0 && q[2] == 0 && q[3] == 0 && q[4] == 1 && q[7] == 0);
  ASSERT(h5_read(f, "particles/colloids/velocity/value", H5T_NATIVE_DOUBLE, v) == 0);
  for (int i = 0; i < 6; i++)
    ASSERT(v[i] == 0);
  /* fields were not written: the index is empty, no step group exists */
  if (check_index(f, 0, 0)) return 1;
  ASSERT(!h5_has(f, "fields/step_00000000"));
  H5Fclose(f);
  io_rmdir(dir);
  return 0;
}

/* Frames at 0,10,20,30; resume at 10 keeps only 0 and 10 (groups,
 * index, H5MD); writing 20 again gives the same file content as before. */
SP_TEST(resume_truncation) {
  char *dir = io_tmpdir("resume");
  ASSERT(dir);
  if (write_run(dir, 4, NP)) return 1;
  sp_io_grid g = io_grid();
  sp_error err = {0};
  sp_h5_result *r = sp__h5_result_open(dir, &g, NP, SPEC, 10, &err);
  ASSERT_MSG(r, "resume open: %s", err.msg);
  hid_t f = h5_open(dir); /* a second reader while the writer holds it: flushed state */
  ASSERT(f >= 0);
  if (check_index(f, 2, NP)) return 1;
  ASSERT(h5_has(f, "fields/step_00000010"));
  ASSERT(!h5_has(f, "fields/step_00000020"));
  ASSERT(!h5_has(f, "fields/step_00000030"));
  H5Fclose(f);
  char xmf[600];
  snprintf(xmf, sizeof xmf, "%s/result.xmf", dir);
  char *x = io_slurp(xmf, NULL);
  ASSERT(x && strstr(x, "step_00000010") && !strstr(x, "step_00000020"));
  ASSERT(strstr(x, "Dimensions=\"2 5 3\"")); /* H5MD value is [2][N][3] now */
  free(x);
  ASSERT_MSG(write_frame(r, &g, 2, NP, &err) == SP_OK, "%s", err.msg);
  ASSERT_MSG(write_frame(r, &g, 3, NP, &err) == SP_OK, "%s", err.msg);
  ASSERT_EQ_INT(sp__h5_result_close(r, &err), SP_OK);
  f = h5_open(dir);
  ASSERT(f >= 0);
  if (check_index(f, 4, NP) || check_particles(f, 4)) return 1;
  for (int fr = 0; fr < 4; fr++)
    if (check_fields(f, fr)) return 1;
  H5Fclose(f);
  /* the sidecar equals that of a run that was never interrupted */
  char dir2[600], xmf2[700];
  snprintf(dir2, sizeof dir2, "%s/straight", dir);
  ASSERT(mkdir(dir2, 0755) == 0);
  if (write_run(dir2, 4, NP)) return 1;
  snprintf(xmf2, sizeof xmf2, "%s/result.xmf", dir2);
  char *x1 = io_slurp(xmf, NULL), *x2 = io_slurp(xmf2, NULL);
  ASSERT(x1 && x2 && strcmp(x1, x2) == 0);
  free(x1);
  free(x2);
  io_rmdir(dir);
  return 0;
}

/* A step written again (the driver repeating its resume step, or a retry)
 * replaces that frame and drops the later ones. */
SP_TEST(rewrite_step) {
  char *dir = io_tmpdir("rewrite");
  ASSERT(dir);
  sp_io_grid g = io_grid();
  sp_error err = {0};
  sp_h5_result *r = sp__h5_result_open(dir, &g, NP, SPEC, -1, &err);
  ASSERT(r);
  for (int fr = 0; fr < 3; fr++)
    ASSERT(write_frame(r, &g, fr, NP, &err) == SP_OK);
  ASSERT_MSG(write_frame(r, &g, 1, NP, &err) == SP_OK, "%s", err.msg);
  ASSERT_EQ_INT(sp__h5_result_close(r, &err), SP_OK);
  hid_t f = h5_open(dir);
  if (check_index(f, 2, NP) || check_fields(f, 1) || check_particles(f, 2)) return 1;
  ASSERT(!h5_has(f, "fields/step_00000020"));
  H5Fclose(f);
  io_rmdir(dir);
  return 0;
}

/* Resume with no file creates one; resume of a file with another grid or
 * particle count is refused; bad arguments; nothing is printed. */
SP_TEST(open_errors) {
  char *dir = io_tmpdir("openerr");
  ASSERT(dir);
  sp_io_grid g = io_grid();
  sp_error err = {0};
  /* capture stderr: HDF5 must not print its error stack */
  char errpath[600];
  snprintf(errpath, sizeof errpath, "%s/stderr.txt", dir);
  fflush(stderr);
  int saved = dup(2), fd = open(errpath, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  dup2(fd, 2);
  close(fd);
  sp_h5_result *r = sp__h5_result_open(dir, &g, NP, SPEC, 5, &err);
  int ok_create = r != NULL;
  sp__h5_result_close(r, &err);
  sp_io_grid g2 = g;
  g2.n[0] = 10;
  sp_h5_result *r2 = sp__h5_result_open(dir, &g2, NP, SPEC, 5, &err);
  int code_grid = err.code;
  sp_h5_result *r3 = sp__h5_result_open(dir, &g, NP + 1, SPEC, 5, &err);
  int code_np = err.code;
  char msg_np[512];
  snprintf(msg_np, sizeof msg_np, "%s", err.msg);
  char bad[700];
  snprintf(bad, sizeof bad, "%s/no/such/dir", dir);
  sp_h5_result *r4 = sp__h5_result_open(bad, &g, NP, SPEC, -1, &err);
  int code_dir = err.code;
  char msg_dir[512];
  snprintf(msg_dir, sizeof msg_dir, "%s", err.msg);
  fflush(stderr);
  dup2(saved, 2);
  close(saved);
  ASSERT(ok_create);
  ASSERT(!r2 && code_grid == SP_EINVAL);
  ASSERT(!r3 && code_np == SP_EINVAL && strstr(msg_np, "particles"));
  ASSERT(!r4 && code_dir == SP_EIO && strstr(msg_dir, "no/such/dir"));
  size_t n = 1;
  char *captured = io_slurp(errpath, &n);
  ASSERT_MSG(captured && n == 0, "the engine printed: %s", captured ? captured : "?");
  free(captured);
  /* write-time argument errors */
  r = sp__h5_result_open(dir, &g, NP, SPEC, -1, &err);
  ASSERT(r);
  float *phi = io_field(&g, 1, 0);
  sp_io_field bad_name = {"a/b", 1, phi}, bad_nc = {"phi", 2, phi};
  ASSERT_EQ_INT(sp__h5_result_write(r, 0, 0, &bad_name, 1, NULL, &err), SP_EINVAL);
  ASSERT_EQ_INT(sp__h5_result_write(r, 0, 0, &bad_nc, 1, NULL, &err), SP_EINVAL);
  io_parts q;
  io_parts_make(&q, NP - 1, 0);
  ASSERT_EQ_INT(sp__h5_result_write(r, 0, 0, NULL, 0, &q.p, &err), SP_EINVAL);
  io_parts_free(&q);
  free(phi);
  ASSERT_EQ_INT(sp__h5_result_close(r, &err), SP_OK);
  ASSERT_EQ_INT(sp__h5_result_close(NULL, &err), SP_OK);
  io_rmdir(dir);
  return 0;
}

/* ---- XDMF ----------------------------------------------------------------------- */

/* Every "result.h5:/path" the sidecar names exists in the file. */
static int xmf_refs_exist(const char *dir, const char *x, int *count) {
  hid_t f = h5_open(dir);
  ASSERT(f >= 0);
  *count = 0;
  for (const char *p = strstr(x, "result.h5:"); p; p = strstr(p + 1, "result.h5:")) {
    const char *s = p + 10, *e = strchr(s, '<');
    ASSERT(e && e - s < 200);
    char path[256];
    memcpy(path, s, (size_t)(e - s));
    path[e - s] = '\0';
    ASSERT_MSG(h5_has(f, path), "result.xmf names %s, missing in result.h5", path);
    /* the DataItem's Dimensions are the dataset's shape */
    const char *tag = p;
    while (tag > x && strncmp(tag, "<DataItem", 9) != 0)
      tag--;
    const char *dm = strstr(tag, "Dimensions=\"");
    ASSERT(dm && dm < p);
    hsize_t dims[4];
    int rank = h5_dims(f, path, dims);
    char want[96] = "";
    for (int k = 0, l = 0; k < rank; k++)
      l += snprintf(want + l, sizeof want - (size_t)l, "%s%llu", k ? " " : "",
                    (unsigned long long)dims[k]);
    ASSERT_MSG(strncmp(dm + 12, want, strlen(want)) == 0 && dm[12 + strlen(want)] == '"',
               "%s: Dimensions %.20s, dataset shape %s", path, dm + 12, want);
    (*count)++;
  }
  H5Fclose(f);
  return 0;
}

static int xml_well_formed(const char *path) {
  char cmd[800];
  snprintf(cmd, sizeof cmd,
           "python3 -c 'import sys, xml.dom.minidom as m; m.parse(sys.argv[1])' '%s'", path);
  return io_sh(cmd);
}

/* The sidecar: well-formed XML, Dimensions "NZ NY NX", origin and spacing
 * in z y x order, Vector attributes, particle hyperslabs, and no
 * reference to a missing dataset. */
SP_TEST(xdmf_sidecar) {
  char *dir = io_tmpdir("xdmf");
  ASSERT(dir);
  if (write_run(dir, 3, NP)) return 1;
  char xmf[600];
  snprintf(xmf, sizeof xmf, "%s/result.xmf", dir);
  char *x = io_slurp(xmf, NULL);
  ASSERT(x);
  ASSERT(strstr(x, "<Xdmf Version=\"2.0\">"));
  ASSERT(strstr(x, "CollectionType=\"Temporal\""));
  ASSERT(strstr(x, "<Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"6 8 12\"/>"));
  /* origin (1,2,3) written z y x; spacing 0.5 */
  ASSERT(strstr(x, "Format=\"XML\">3 2 1</DataItem>"));
  ASSERT(strstr(x, "Format=\"XML\">0.5 0.5 0.5</DataItem>"));
  ASSERT(strstr(x, "<Attribute Name=\"u\" AttributeType=\"Vector\" Center=\"Node\">"));
  ASSERT(strstr(x, "Dimensions=\"6 8 12 3\" NumberType=\"Float\" Precision=\"4\" "
                   "Format=\"HDF\">result.h5:/fields/step_00000020/u</DataItem>"));
  ASSERT(strstr(x, "<Attribute Name=\"phi\" AttributeType=\"Scalar\""));
  ASSERT(strstr(x, "<Time Value=\"1\"/>"));
  ASSERT(strstr(x, "TopologyType=\"Polyvertex\" NumberOfElements=\"1\" NodesPerElement=\"5\""));
  ASSERT(strstr(x, ">2 0 0 1 1 1 1 5 3</DataItem>")); /* frame 2's start; stride; count */
  ASSERT(strstr(x, "Dimensions=\"3 5 3\" NumberType=\"Float\" Precision=\"8\" "
                   "Format=\"HDF\">result.h5:/particles/colloids/position/value"));
  ASSERT(strstr(x, "result.h5:/particles/colloids/velocity/value"));
  ASSERT(strstr(x, "result.h5:/particles/colloids/radius"));
  int nref = 0;
  if (xmf_refs_exist(dir, x, &nref)) return 1;
  ASSERT_EQ_INT(nref, 3 * 2 + 3 * 4); /* 2 fields + 4 particle items per frame */
  free(x);
  ASSERT_EQ_INT(xml_well_formed(xmf), 0);
  ASSERT_EQ_INT(io_count_suffix(dir, ".tmp"), 0);
  io_rmdir(dir);
  return 0;
}

/* No particles: no /particles group and a sidecar without colloids. */
SP_TEST(no_particles) {
  char *dir = io_tmpdir("nopart");
  ASSERT(dir);
  if (write_run(dir, 2, 0)) return 1;
  hid_t f = h5_open(dir);
  ASSERT(!h5_has(f, "particles"));
  if (check_index(f, 2, 0) || check_fields(f, 1)) return 1;
  H5Fclose(f);
  char xmf[600];
  snprintf(xmf, sizeof xmf, "%s/result.xmf", dir);
  char *x = io_slurp(xmf, NULL);
  ASSERT(x && !strstr(x, "colloids") && !strstr(x, "particles"));
  int nref;
  if (xmf_refs_exist(dir, x, &nref)) return 1;
  ASSERT_EQ_INT(nref, 4);
  free(x);
  ASSERT_EQ_INT(xml_well_formed(xmf), 0);
  /* before any frame: a valid, empty domain */
  sp_io_grid g = io_grid();
  sp_error err;
  sp_h5_result *r = sp__h5_result_open(dir, &g, 0, SPEC, -1, &err);
  ASSERT(r);
  x = io_slurp(xmf, NULL);
  ASSERT(x && !strstr(x, "<Grid"));
  free(x);
  ASSERT_EQ_INT(xml_well_formed(xmf), 0);
  sp__h5_result_close(r, &err);
  io_rmdir(dir);
  return 0;
}

/* A 300 kB job spec (user particle lists get long) fits in @job_spec. */
SP_TEST(large_spec) {
  char *dir = io_tmpdir("bigspec");
  ASSERT(dir);
  size_t n = 300000;
  char *spec = malloc(n + 1);
  memset(spec, 'a', n);
  spec[0] = '"';
  spec[n - 1] = '"';
  spec[n] = '\0';
  sp_io_grid g = io_grid();
  sp_error err = {0};
  sp_h5_result *r = sp__h5_result_open(dir, &g, 0, spec, -1, &err);
  ASSERT_MSG(r, "%s", err.msg);
  ASSERT_EQ_INT(sp__h5_result_close(r, &err), SP_OK);
  hid_t f = h5_open(dir);
  char *back = malloc(n + 16);
  ASSERT(h5_attr_str(f, "/parameters", "job_spec", back, n + 16) == 0);
  ASSERT(strcmp(back, spec) == 0);
  H5Fclose(f);
  free(back);
  free(spec);
  io_rmdir(dir);
  return 0;
}

/* Two simulations in one process write their own files at once. */
typedef struct th_arg {
  char dir[600];
  int rc;
} th_arg;

static void *th_run(void *p) {
  th_arg *a = p;
  sp_io_grid g = io_grid();
  sp_error err;
  a->rc = 1;
  sp_h5_result *r = sp__h5_result_open(a->dir, &g, NP, SPEC, -1, &err);
  if (!r) return NULL;
  for (int rep = 0; rep < 5; rep++)
    for (int fr = 0; fr < 4; fr++)
      if (write_frame(r, &g, fr, NP, &err) != SP_OK) return NULL;
  a->rc = sp__h5_result_close(r, &err);
  return NULL;
}

SP_TEST(two_threads) {
  char *base = io_tmpdir("threads");
  ASSERT(base);
  th_arg a[2];
  pthread_t t[2];
  for (int i = 0; i < 2; i++) {
    snprintf(a[i].dir, sizeof a[i].dir, "%s/%d", base, i);
    ASSERT(mkdir(a[i].dir, 0755) == 0);
    ASSERT(pthread_create(&t[i], NULL, th_run, &a[i]) == 0);
  }
  for (int i = 0; i < 2; i++)
    pthread_join(t[i], NULL);
  for (int i = 0; i < 2; i++) {
    ASSERT_EQ_INT(a[i].rc, SP_OK);
    hid_t f = h5_open(a[i].dir);
    if (check_index(f, 4, NP) || check_particles(f, 4) || check_fields(f, 3)) return 1;
    H5Fclose(f);
  }
  io_rmdir(base);
  return 0;
}

/* A reader in another process can open result.h5 between writes, and
 * one that keeps it open does not stop the run from writing. */
SP_TEST(reader_during_run) {
  char *dir = io_tmpdir("reader");
  ASSERT(dir);
  sp_io_grid g = io_grid();
  sp_error err = {0};
  sp_h5_result *r = sp__h5_result_open(dir, &g, NP, SPEC, -1, &err);
  ASSERT(r);
  ASSERT(write_frame(r, &g, 0, NP, &err) == SP_OK);
  int pfd[2];
  ASSERT(pipe(pfd) == 0);
  fflush(stderr);
  pid_t pid = fork();
  ASSERT(pid >= 0);
  if (pid == 0) {
    /* child: open (with the default shared lock), report, hold it open */
    close(pfd[0]);
    hid_t f = h5_open(dir);
    hsize_t dims[1] = {0};
    char ok = (f >= 0 && h5_dims(f, "fields/index/step", dims) == 1 && dims[0] == 1) ? 'y' : 'n';
    if (write(pfd[1], &ok, 1) != 1) _exit(3);
    nanosleep(&(struct timespec){0, 500000000L}, NULL);
    if (f >= 0) H5Fclose(f);
    _exit(0);
  }
  close(pfd[1]);
  char ok = 0;
  ASSERT(read(pfd[0], &ok, 1) == 1);
  close(pfd[0]);
  ASSERT_MSG(ok == 'y', "the reader could not open result.h5 between writes");
  /* the child still holds the file open */
  int rc = write_frame(r, &g, 1, NP, &err);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_MSG(rc == SP_OK, "write while a reader holds the file: %s", err.msg);
  ASSERT(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  ASSERT_EQ_INT(sp__h5_result_close(r, &err), SP_OK);
  hid_t f = h5_open(dir);
  if (check_index(f, 2, NP) || check_fields(f, 1)) return 1;
  H5Fclose(f);
  io_rmdir(dir);
  return 0;
}

/* Out-of-memory sweep: every allocation failure is reported as SP_ENOMEM
 * (or an HDF5 error) and the run goes on once allocations succeed (leaks
 * are checked in the ASan build). */
SP_TEST(oom_sweep) {
  char *dir = io_tmpdir("oom");
  ASSERT(dir);
  sp_io_grid g = io_grid();
  int done = 0;
  for (long k = 1; k < 400 && !done; k++) {
    sp_error err = {0};
    sp__alloc_fail_after(k);
    sp_h5_result *r = sp__h5_result_open(dir, &g, NP, SPEC, k % 2 ? 0 : -1, &err);
    int rc = r ? SP_OK : err.code;
    for (int fr = 0; r && fr < 2 && rc == SP_OK; fr++)
      rc = write_frame(r, &g, fr, NP, &err);
    int crc = sp__h5_result_close(r, &err);
    sp__alloc_fail_after(0);
    ASSERT_MSG(rc == SP_OK || rc == SP_ENOMEM || rc == SP_EHDF5, "k=%ld rc=%d %s", k, rc, err.msg);
    ASSERT_EQ_INT(crc, SP_OK);
    done = rc == SP_OK;
    if (done) ASSERT_MSG(k > 10, "only %ld allocations: the sweep tested nothing", k);
  }
  ASSERT(done);
  io_rmdir(dir);
  return 0;
}

/* ---- h5py ------------------------------------------------------------------------ */

/* What a Python user does: shapes, axis order, values, H5MD layout. */
SP_TEST(h5py_readback) {
  char *dir = io_tmpdir("h5py");
  ASSERT(dir);
  if (write_run(dir, 3, NP)) return 1;
  static const char script[] =
      "import sys, h5py, numpy as np\n"
      "f = h5py.File(sys.argv[1] + '/result.h5', 'r')\n"
      "fl = f['fields']\n"
      "assert fl.attrs['axes'] in (b'z,y,x', 'z,y,x'), fl.attrs['axes']\n"
      "assert list(fl.attrs['n']) == [12, 8, 6]\n"
      "phi = fl['step_00000020/phi'][...]\n"
      "assert phi.shape == (6, 8, 12) and phi.dtype == np.dtype('<f4'), (phi.shape, phi.dtype)\n"
      "k, j, i = np.meshgrid(np.arange(6), np.arange(8), np.arange(12), indexing='ij')\n"
      "assert (phi == i + 100 * j + 10000 * k + 2).all()\n"
      "u = fl['step_00000020/u'][...]\n"
      "assert u.shape == (6, 8, 12, 3) and (u[..., 1] == -phi).all()\n"
      "x, z = fl['x'][...], fl['z'][...]\n"
      "assert np.allclose(x, 1 + 0.5 * np.arange(12)) and np.allclose(z, 3 + 0.5 * np.arange(6))\n"
      "assert list(fl['index/step'][...]) == [0, 10, 20]\n"
      "assert list(f['h5md'].attrs['version']) == [1, 1]\n"
      "c = f['particles/colloids']\n"
      "pos = c['position/value'][...]\n"
      "assert pos.shape == (3, 5, 3) and pos[2, 4, 1] == 1000 * 0 + 100 * 2 + 40 + 1 + 0.25\n"
      "assert c['orientation/value'].shape == (3, 5, 4)\n"
      "assert c['image/value'].dtype == np.dtype('<i4')\n"
      "assert list(c['velocity/step'][...]) == [0, 10, 20]\n"
      "assert list(c['box/edges'][...]) == [6.0, 4.0, 3.0]\n"
      "assert [b.decode() if isinstance(b, bytes) else b for b in c['box'].attrs['boundary']] == "
      "['periodic'] * 3\n"
      "assert list(c['id'][...]) == list(range(5))\n"
      "import json; assert json.loads(f['parameters'].attrs['job_spec'])['steps'] == 30\n"
      "# result.xmf: every HDF DataItem's Dimensions is its dataset's shape, and\n"
      "# every HyperSlab (start; stride; count) lies inside its dataset\n"
      "import xml.dom.minidom as m\n"
      "doc = m.parse(sys.argv[1] + '/result.xmf')\n"
      "nh = 0\n"
      "for it in doc.getElementsByTagName('DataItem'):\n"
      "    if it.getAttribute('Format') != 'HDF': continue\n"
      "    fn, path = it.firstChild.data.strip().split(':')\n"
      "    assert fn == 'result.h5'\n"
      "    dims = tuple(int(v) for v in it.getAttribute('Dimensions').split())\n"
      "    assert f[path].shape == dims, (path, f[path].shape, dims)\n"
      "    nh += 1\n"
      "    par = it.parentNode\n"
      "    if par.getAttribute('ItemType') == 'HyperSlab':\n"
      "        sel = [int(v) for v in "
      "par.getElementsByTagName('DataItem')[0].firstChild.data.split()]\n"
      "        start, stride, count = sel[0:3], sel[3:6], sel[6:9]\n"
      "        assert all(a + (c - 1) * s < d for a, s, c, d in zip(start, stride, count, dims))\n"
      "        assert tuple(int(v) for v in par.getAttribute('Dimensions').split()) == "
      "tuple(count)\n"
      "assert nh == 3 * 2 + 3 * 4, nh\n"
      "print('h5py ok')\n";
  ASSERT_EQ_INT(io_python_run("h5py, numpy", "python3-h5py python3-numpy", dir, script), 0);
  io_rmdir(dir);
  return 0;
}

SP_TEST_MAIN(T(noncubic_fields), T(h5md_structure), T(shear_box_and_null_members),
             T(resume_truncation), T(rewrite_step), T(open_errors), T(xdmf_sidecar),
             T(no_particles), T(large_spec), T(two_threads), T(reader_during_run), T(oom_sweep),
             T(h5py_readback))

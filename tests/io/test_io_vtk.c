/* VTK XML snapshots (engine/io_vtk.c): .vti/.vtp headers and appended
 * blocks parsed back, .pvd collections, resume, and (when python3-vtk9 is
 * installed) a read-back with VTK's own readers. */
#include "io_test_util.h"
#include "sp_test.h"

/* ---- parsing our own files ------------------------------------------------ */

/* Value of attribute key="..." in the first tag at or after `from` that
 * contains `tagsig`; copied into out.  0 on success. */
static int attr_of(const char *doc, const char *tagsig, const char *key, char *out, size_t n) {
  const char *t = strstr(doc, tagsig);
  if (!t) return -1;
  const char *s = t;
  while (s > doc && *s != '<')
    s--;
  const char *e = strchr(t, '>');
  char pat[64];
  snprintf(pat, sizeof pat, " %s=\"", key);
  const char *v = strstr(s, pat);
  if (!v || v > e) return -1;
  v += strlen(pat);
  const char *q = strchr(v, '"');
  if (!q || (size_t)(q - v) >= n) return -1;
  memcpy(out, v, (size_t)(q - v));
  out[q - v] = '\0';
  return 0;
}

/* The appended block of the array whose DataArray tag contains `sig`:
 * checks the UInt64 byte count equals nbytes and returns the data. */
static const unsigned char *block_of(const char *doc, size_t len, const char *sig,
                                     uint64_t nbytes) {
  char off[32];
  if (attr_of(doc, sig, "offset", off, sizeof off) < 0) return NULL;
  const char *ap = strstr(doc, "<AppendedData encoding=\"raw\">");
  if (!ap) return NULL;
  const char *us = strchr(ap, '_');
  if (!us) return NULL;
  const unsigned char *base = (const unsigned char *)us + 1;
  uint64_t o = strtoull(off, NULL, 10), nb;
  if ((size_t)(base - (const unsigned char *)doc) + o + 8 + nbytes > len) return NULL;
  memcpy(&nb, base + o, 8);
  if (nb != nbytes) {
    fprintf(stderr, "%s: block says %llu bytes, expected %llu\n", sig, (unsigned long long)nb,
            (unsigned long long)nbytes);
    return NULL;
  }
  return base + o + 8;
}

static int write_snap(sp_vtk_series *s, int frame, int np, sp_error *err) {
  sp_io_grid g = io_grid();
  float *phi = io_field(&g, 1, (float)frame), *u = io_field(&g, 3, (float)frame);
  sp_io_field fl[2] = {{"phi", 1, phi}, {"u", 3, u}};
  io_parts q;
  io_parts_make(&q, np, frame);
  int rc = sp__vtk_write(s, &g, 10 * frame, 0.5 * frame, fl, 2, np ? &q.p : NULL, err);
  io_parts_free(&q);
  free(phi);
  free(u);
  return rc;
}

static char *vpath(const char *dir, const char *name) {
  static char b[800];
  snprintf(b, sizeof b, "%s/vtk/%s", dir, name);
  return b;
}

/* .vti: header attributes, offsets and block sizes, values, file end. */
SP_TEST(vti_layout) {
  char *dir = io_tmpdir("vti");
  ASSERT(dir);
  sp_error err = {0};
  sp_vtk_series *s = sp__vtk_series_open(dir, -1, &err);
  ASSERT_MSG(s, "%s", err.msg);
  ASSERT_MSG(write_snap(s, 3, 0, &err) == SP_OK, "%s", err.msg);
  sp__vtk_series_close(s);
  size_t len;
  char *d = io_slurp(vpath(dir, "fields_00000030.vti"), &len);
  ASSERT(d);
  char v[128];
  ASSERT(strstr(d, "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                   "header_type=\"UInt64\">"));
  ASSERT(attr_of(d, "<ImageData", "WholeExtent", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "0 11 0 7 0 5");
  ASSERT(attr_of(d, "<ImageData", "Origin", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "1 2 3");
  ASSERT(attr_of(d, "<ImageData", "Spacing", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "0.5 0.5 0.5");
  ASSERT(attr_of(d, "<Piece", "Extent", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "0 11 0 7 0 5");
  ASSERT(strstr(d, "Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">1.5</DataArray>"));
  ASSERT(strstr(d, "<PointData Scalars=\"phi\" Vectors=\"u\">"));
  ASSERT(attr_of(d, "Name=\"u\"", "NumberOfComponents", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "3");
  ASSERT(attr_of(d, "Name=\"u\"", "type", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "Float32");
  uint64_t npts = 12 * 8 * 6;
  ASSERT(attr_of(d, "Name=\"phi\"", "offset", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "0");
  ASSERT(attr_of(d, "Name=\"u\"", "offset", v, sizeof v) == 0);
  ASSERT_EQ_INT(strtoull(v, NULL, 10), 8 + 4 * npts);
  const unsigned char *bp = block_of(d, len, "Name=\"phi\"", 4 * npts);
  const unsigned char *bu = block_of(d, len, "Name=\"u\"", 12 * npts);
  ASSERT(bp && bu);
  for (int k = 0; k < 6; k++)
    for (int j = 0; j < 8; j++)
      for (int i = 0; i < 12; i++) {
        size_t at = ((size_t)k * 8 + j) * 12 + i;
        float p, u[3], want = (float)(i + 100 * j + 10000 * k + 3);
        memcpy(&p, bp + 4 * at, 4);
        memcpy(u, bu + 12 * at, 12);
        ASSERT_MSG(p == want && u[0] == want && u[1] == -want && u[2] == 2 * want,
                   "node (%d,%d,%d)", i, j, k);
      }
  /* the file ends right after the last block */
  const char *tail = "\n  </AppendedData>\n</VTKFile>\n";
  ASSERT((const char *)bu + 12 * npts + strlen(tail) == d + len);
  ASSERT(memcmp(bu + 12 * npts, tail, strlen(tail)) == 0);
  free(d);
  char vd[700];
  snprintf(vd, sizeof vd, "%s/vtk", dir);
  ASSERT_EQ_INT(io_count_suffix(vd, ".tmp"), 0);
  io_rmdir(dir);
  return 0;
}

/* .vtp: points, vertex cells, point data arrays and their values. */
SP_TEST(vtp_layout) {
  char *dir = io_tmpdir("vtp");
  ASSERT(dir);
  sp_error err = {0};
  sp_vtk_series *s = sp__vtk_series_open(dir, -1, &err);
  ASSERT(s);
  ASSERT_MSG(write_snap(s, 2, 4, &err) == SP_OK, "%s", err.msg);
  sp__vtk_series_close(s);
  size_t len;
  char *d = io_slurp(vpath(dir, "particles_00000020.vtp"), &len);
  ASSERT(d);
  char v[64];
  ASSERT(strstr(d, "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                   "header_type=\"UInt64\">"));
  ASSERT(attr_of(d, "<Piece", "NumberOfPoints", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "4");
  ASSERT(attr_of(d, "<Piece", "NumberOfVerts", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "4");
  ASSERT(strstr(d, "format=\"ascii\">1</DataArray>")); /* TimeValue */
  const unsigned char *pts = block_of(d, len, "<DataArray type=\"Float64\" NumberOfComponents", 96);
  const unsigned char *con = block_of(d, len, "Name=\"connectivity\"", 32);
  const unsigned char *off = block_of(d, len, "Name=\"offsets\"", 32);
  const unsigned char *rad = block_of(d, len, "Name=\"radius\"", 32);
  const unsigned char *vel = block_of(d, len, "Name=\"velocity\"", 96);
  const unsigned char *om = block_of(d, len, "Name=\"omega\"", 96);
  const unsigned char *fo = block_of(d, len, "Name=\"force\"", 96);
  const unsigned char *to = block_of(d, len, "Name=\"torque\"", 96);
  const unsigned char *sp = block_of(d, len, "Name=\"species\"", 16);
  const unsigned char *id = block_of(d, len, "Name=\"id\"", 32);
  ASSERT(pts && con && off && rad && vel && om && fo && to && sp && id);
  for (int i = 0; i < 4; i++) {
    int64_t c, o, ii;
    int32_t s32;
    double r;
    memcpy(&c, con + 8 * i, 8);
    memcpy(&o, off + 8 * i, 8);
    memcpy(&ii, id + 8 * i, 8);
    memcpy(&s32, sp + 4 * i, 4);
    memcpy(&r, rad + 8 * i, 8);
    ASSERT(c == i && o == i + 1 && ii == i && s32 == i % 2 && r == 2.0 + 0.5 * i);
    for (int k = 0; k < 3; k++) {
      double x[5];
      memcpy(&x[0], pts + 8 * (3 * i + k), 8);
      memcpy(&x[1], vel + 8 * (3 * i + k), 8);
      memcpy(&x[2], om + 8 * (3 * i + k), 8);
      memcpy(&x[3], fo + 8 * (3 * i + k), 8);
      memcpy(&x[4], to + 8 * (3 * i + k), 8);
      for (int w = 0; w < 5; w++)
        ASSERT(x[w] == io_pval(2, i, k, w));
    }
  }
  ASSERT(attr_of(d, "Name=\"species\"", "type", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "Int32");
  ASSERT(attr_of(d, "Name=\"id\"", "type", v, sizeof v) == 0);
  ASSERT_STR_EQ(v, "Int64");
  free(d);
  io_rmdir(dir);
  return 0;
}

/* Count DataSet entries in a .pvd and check each names an existing file. */
static int pvd_entries(const char *dir, const char *pvd, int64_t *steps, int max) {
  char *d = io_slurp(vpath(dir, pvd), NULL);
  if (!d) return -1;
  int n = 0;
  for (char *p = strstr(d, "<DataSet"); p && n < max; p = strstr(p + 1, "<DataSet")) {
    char file[128], ts[64];
    if (attr_of(p, "<DataSet", "file", file, sizeof file) < 0 ||
        attr_of(p, "<DataSet", "timestep", ts, sizeof ts) < 0 || !io_exists(vpath(dir, file))) {
      free(d);
      return -1;
    }
    const char *us = strchr(file, '_');
    steps[n] = strtoll(us + 1, NULL, 10);
    if (strtod(ts, NULL) != (double)steps[n] / 20.0) {
      free(d);
      return -1;
    }
    n++;
  }
  free(d);
  return n;
}

static int xml_ok(const char *path) {
  char cmd[900];
  snprintf(cmd, sizeof cmd,
           "python3 -c 'import sys, xml.dom.minidom as m; m.parse(sys.argv[1])' '%s'", path);
  return io_sh(cmd) == 0;
}

/* Collections list every snapshot, in order, with its time; valid XML. */
SP_TEST(pvd_series) {
  char *dir = io_tmpdir("pvd");
  ASSERT(dir);
  sp_error err = {0};
  sp_vtk_series *s = sp__vtk_series_open(dir, -1, &err);
  ASSERT(s);
  for (int fr = 0; fr < 3; fr++)
    ASSERT_MSG(write_snap(s, fr, 3, &err) == SP_OK, "%s", err.msg);
  sp__vtk_series_close(s);
  int64_t st[8];
  ASSERT_EQ_INT(pvd_entries(dir, "fields.pvd", st, 8), 3);
  ASSERT(st[0] == 0 && st[1] == 10 && st[2] == 20);
  ASSERT_EQ_INT(pvd_entries(dir, "particles.pvd", st, 8), 3);
  ASSERT(xml_ok(vpath(dir, "fields.pvd")) && xml_ok(vpath(dir, "particles.pvd")));
  char *d = io_slurp(vpath(dir, "fields.pvd"), NULL);
  ASSERT(d && strstr(d, "<VTKFile type=\"Collection\" version=\"0.1\""));
  ASSERT(
      strstr(d, "<DataSet timestep=\"0.5\" group=\"\" part=\"0\" file=\"fields_00000010.vti\"/>"));
  free(d);
  char vd[700];
  snprintf(vd, sizeof vd, "%s/vtk", dir);
  ASSERT_EQ_INT(io_count_suffix(vd, ".tmp"), 0);
  /* a new run in the same directory starts a new collection */
  s = sp__vtk_series_open(dir, -1, &err);
  ASSERT(s && !io_exists(vpath(dir, "fields.pvd")));
  ASSERT(write_snap(s, 0, 0, &err) == SP_OK);
  sp__vtk_series_close(s);
  ASSERT_EQ_INT(pvd_entries(dir, "fields.pvd", st, 8), 1);
  ASSERT(!io_exists(vpath(dir, "particles.pvd")));
  io_rmdir(dir);
  return 0;
}

/* Resume at 10 after 0..30: entries and files after 10 go; writing 20
 * again lists 0, 10, 20.  A step written again replaces later ones. */
SP_TEST(pvd_resume) {
  char *dir = io_tmpdir("pvdres");
  ASSERT(dir);
  sp_error err = {0};
  sp_vtk_series *s = sp__vtk_series_open(dir, -1, &err);
  ASSERT(s);
  for (int fr = 0; fr < 4; fr++)
    ASSERT(write_snap(s, fr, 2, &err) == SP_OK);
  sp__vtk_series_close(s);
  s = sp__vtk_series_open(dir, 10, &err);
  ASSERT_MSG(s, "%s", err.msg);
  int64_t st[8];
  ASSERT_EQ_INT(pvd_entries(dir, "fields.pvd", st, 8), 2);
  ASSERT_EQ_INT(pvd_entries(dir, "particles.pvd", st, 8), 2);
  ASSERT(st[0] == 0 && st[1] == 10);
  ASSERT(!io_exists(vpath(dir, "fields_00000020.vti")) &&
         !io_exists(vpath(dir, "particles_00000030.vtp")));
  ASSERT(io_exists(vpath(dir, "fields_00000010.vti")));
  ASSERT(write_snap(s, 2, 2, &err) == SP_OK);
  ASSERT_EQ_INT(pvd_entries(dir, "fields.pvd", st, 8), 3);
  ASSERT(st[2] == 20);
  ASSERT(write_snap(s, 1, 2, &err) == SP_OK); /* step 10 again */
  ASSERT_EQ_INT(pvd_entries(dir, "fields.pvd", st, 8), 2);
  ASSERT(!io_exists(vpath(dir, "fields_00000020.vti")));
  sp__vtk_series_close(s);
  /* resume with no collections yet */
  char d2[700];
  snprintf(d2, sizeof d2, "%s/fresh", dir);
  ASSERT(mkdir(d2, 0755) == 0);
  s = sp__vtk_series_open(d2, 50, &err);
  ASSERT(s);
  sp__vtk_series_close(s);
  io_rmdir(dir);
  return 0;
}

SP_TEST(errors) {
  char *dir = io_tmpdir("vtkerr");
  ASSERT(dir);
  sp_error err = {0};
  char bad[700];
  snprintf(bad, sizeof bad, "%s/no/such", dir);
  ASSERT(!sp__vtk_series_open(bad, -1, &err));
  ASSERT_EQ_INT(err.code, SP_EIO);
  ASSERT(strstr(err.msg, "no/such"));
  sp_vtk_series *s = sp__vtk_series_open(dir, -1, &err);
  ASSERT(s);
  sp_io_grid g = io_grid();
  float x[1];
  sp_io_field f1 = {"a\"b", 1, x}, f2 = {"u", 2, x};
  ASSERT_EQ_INT(sp__vtk_write(s, &g, 0, 0, &f1, 1, NULL, &err), SP_EINVAL);
  ASSERT_EQ_INT(sp__vtk_write(s, &g, 0, 0, &f2, 1, NULL, &err), SP_EINVAL);
  ASSERT_EQ_INT(sp__vtk_write(s, NULL, 0, 0, &f2, 1, NULL, &err), SP_EINVAL);
  sp_io_particles p = {3, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
  ASSERT_EQ_INT(sp__vtk_write(s, &g, 0, 0, NULL, 0, &p, &err), SP_EINVAL);
  ASSERT_EQ_INT(sp__vtk_write(NULL, &g, 0, 0, NULL, 0, NULL, &err), SP_ESTATE);
  /* positions only: optional arrays are left out */
  double pos[9] = {0};
  p.pos = pos;
  ASSERT_MSG(sp__vtk_write(s, &g, 0, 0, NULL, 0, &p, &err) == SP_OK, "%s", err.msg);
  char *d = io_slurp(vpath(dir, "particles_00000000.vtp"), NULL);
  ASSERT(d && !strstr(d, "radius") && strstr(d, "Name=\"id\""));
  free(d);
  sp__vtk_series_close(s);
  sp__vtk_series_close(NULL);
  io_rmdir(dir);
  return 0;
}

SP_TEST(oom_sweep) {
  char *dir = io_tmpdir("vtkoom");
  ASSERT(dir);
  int done = 0;
  for (long k = 1; k < 200 && !done; k++) {
    sp_error err = {0};
    sp__alloc_fail_after(k);
    sp_vtk_series *s = sp__vtk_series_open(dir, k % 2 ? 10 : -1, &err);
    int rc = s ? SP_OK : err.code;
    for (int fr = 0; s && fr < 3 && rc == SP_OK; fr++)
      rc = write_snap(s, fr, 3, &err);
    sp__vtk_series_close(s);
    sp__alloc_fail_after(0);
    ASSERT_MSG(rc == SP_OK || rc == SP_ENOMEM, "k=%ld rc=%d %s", k, rc, err.msg);
    done = rc == SP_OK;
    if (done) ASSERT_MSG(k > 10, "only %ld allocations: the sweep tested nothing", k);
  }
  ASSERT(done);
  io_rmdir(dir);
  return 0;
}

/* VTK's own readers (python3-vtk9, VTK 9.1 = ParaView 5.10). */
SP_TEST(vtk_readback) {
  char *dir = io_tmpdir("vtkread");
  ASSERT(dir);
  sp_error err = {0};
  sp_vtk_series *s = sp__vtk_series_open(dir, -1, &err);
  ASSERT(s);
  for (int fr = 0; fr < 2; fr++)
    ASSERT(write_snap(s, fr, 4, &err) == SP_OK);
  sp__vtk_series_close(s);
  static const char script[] =
      "import sys, vtk\n"
      "from vtk.util.numpy_support import vtk_to_numpy as np_\n"
      "d = sys.argv[1] + '/vtk/'\n"
      "r = vtk.vtkXMLImageDataReader(); r.SetFileName(d + 'fields_00000010.vti'); r.Update()\n"
      "im = r.GetOutput()\n"
      "assert im.GetDimensions() == (12, 8, 6), im.GetDimensions()\n"
      "assert im.GetOrigin() == (1.0, 2.0, 3.0) and im.GetSpacing() == (0.5, 0.5, 0.5)\n"
      "phi = np_(im.GetPointData().GetArray('phi'))\n"
      "for (i, j, k) in [(0, 0, 0), (11, 0, 0), (3, 7, 5), (11, 7, 5)]:\n"
      "    pid = im.ComputePointId([i, j, k])\n"
      "    assert phi[pid] == i + 100 * j + 10000 * k + 1, (i, j, k, phi[pid])\n"
      "u = np_(im.GetPointData().GetArray('u'))\n"
      "assert u.shape == (576, 3) and u[im.ComputePointId([2, 3, 4])][2] == 2 * (2 + 300 + 40000 + "
      "1)\n"
      "assert im.GetFieldData().GetArray('TimeValue').GetValue(0) == 0.5\n"
      "p = vtk.vtkXMLPolyDataReader(); p.SetFileName(d + 'particles_00000010.vtp'); p.Update()\n"
      "pd = p.GetOutput()\n"
      "assert pd.GetNumberOfPoints() == 4 and pd.GetNumberOfVerts() == 4\n"
      "assert pd.GetPoint(3)[1] == 100 + 30 + 1 + 0.25\n"
      "assert np_(pd.GetPointData().GetArray('radius'))[1] == 2.5\n"
      "assert list(np_(pd.GetPointData().GetArray('id'))) == [0, 1, 2, 3]\n"
      "print('vtk ok')\n";
  ASSERT_EQ_INT(io_python_run("vtk", "python3-vtk9", dir, script), 0);
  io_rmdir(dir);
  return 0;
}

SP_TEST_MAIN(T(vti_layout), T(vtp_layout), T(pvd_series), T(pvd_resume), T(errors), T(oom_sweep),
             T(vtk_readback))

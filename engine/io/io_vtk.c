/* spflow engine: VTK XML snapshots for ParaView and VisIt.
 *
 * Source: the VTK XML file format
 * (https://docs.vtk.org/en/latest/design_documents/VTKFileFormats.html):
 * ImageData with appended raw data and UInt64 block headers, a TimeValue
 * field, .pvd collections for the time series; read back with VTK 9.1
 * (python3-vtk9) in tests/io.
 *
 * Files, all in dir/vtk/:
 *   fields_<%08lld step>.vti     ImageData: WholeExtent 0..n-1 per axis,
 *                                Origin, Spacing, identity Direction; one
 *                                Float32 point-data array per field, data
 *                                as given ([nz][ny][nx][ncomp], x fastest,
 *                                which is VTK's own order); FieldData
 *                                TimeValue.
 *   particles_<%08lld step>.vtp  PolyData: one vertex cell per particle;
 *                                Float64 points; point data radius,
 *                                velocity, omega, orientation (quaternion
 *                                w, x, y, z), force, torque (Float64),
 *                                species (Int32), id (Int64).
 *   fields.pvd, particles.pvd    Collections listing every snapshot with
 *                                its time, rewritten (temp + rename) on
 *                                every write.
 *
 * Appended raw data: after the '_' marker each array is a UInt64 byte
 * count followed by the bytes; an array's offset counts from the byte after
 * '_'.  This is VTK's fastest form; the file is then not well-formed XML
 * (VTK's own writer does the same).  byte_order is the host's, since the
 * bytes are written as they sit in memory.
 *
 * Snapshot files are written as name.tmp, fsync'ed and renamed, so a reader
 * never opens half a file.  A resumed run (resume_step >= 0) keeps the
 * .pvd entries with step <= resume_step and deletes the snapshot files of
 * the others, which the run then writes again.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io.h"

typedef struct sp__pvd_entry {
  int64_t step;
  double time;
  char file[64]; /* relative to vtk/ */
} sp__pvd_entry;

typedef struct sp__pvd {
  const char *prefix; /* "fields_" or "particles_" */
  const char *ext;    /* "vti" or "vtp" */
  char *path;         /* dir/vtk/<x>.pvd */
  sp__pvd_entry *e;
  size_t n, cap;
} sp__pvd;

struct sp_vtk_series {
  char *vdir;     /* dir/vtk */
  sp__pvd pvd[2]; /* 0: fields, 1: particles */
};

static int sp__host_le(void) {
  const uint16_t one = 1;
  return *(const unsigned char *)&one == 1;
}

static char *sp__vpath(const char *dir, const char *name) {
  size_t n = strlen(dir) + strlen(name) + 2;
  char *p = sp__malloc(n);
  if (p) snprintf(p, n, "%s/%s", dir, name);
  return p;
}

/* ---- .pvd collections ------------------------------------------------------ */

static int sp__pvd_write(const sp__pvd *c, sp_error *err) {
  size_t cap = 256 + c->n * 160, len = 0;
  char *b = sp__malloc(cap);
  if (!b) return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", c->path);
  len += (size_t)snprintf(b + len, cap - len,
                          "<?xml version=\"1.0\"?>\n"
                          "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"%s\">\n"
                          "  <Collection>\n",
                          sp__host_le() ? "LittleEndian" : "BigEndian");
  for (size_t i = 0; i < c->n; i++)
    len += (size_t)snprintf(b + len, cap - len,
                            "    <DataSet timestep=\"%.17g\" group=\"\" part=\"0\" file=\"%s\"/>\n",
                            c->e[i].time, c->e[i].file);
  len += (size_t)snprintf(b + len, cap - len, "  </Collection>\n</VTKFile>\n");
  int rc = sp__write_file_atomic(c->path, b, len, err);
  sp__free(b);
  return rc;
}

/* Value of attribute `key="..."` inside the tag [s, end), copied to out. */
static int sp__xml_attr(const char *s, const char *end, const char *key, char *out, size_t n) {
  size_t kl = strlen(key);
  for (const char *p = s; p + kl + 2 <= end; p++) {
    if ((p == s || p[-1] == ' ' || p[-1] == '\t' || p[-1] == '\n') && strncmp(p, key, kl) == 0 &&
        p[kl] == '=' && p[kl + 1] == '"') {
      const char *v = p + kl + 2, *q = memchr(v, '"', (size_t)(end - v));
      if (!q || (size_t)(q - v) >= n) return -1;
      memcpy(out, v, (size_t)(q - v));
      out[q - v] = '\0';
      return 0;
    }
  }
  return -1;
}

/* Read an existing collection written by us; keep entries with
 * step <= keep, delete the snapshot files of the others.  A missing file
 * is an empty collection; lines we cannot read are skipped. */
static int sp__pvd_load(sp__pvd *c, const char *vdir, int64_t keep, sp_error *err) {
  FILE *fp = fopen(c->path, "rb");
  if (!fp)
    return errno == ENOENT
               ? SP_OK
               : sp__seterr(err, SP_EIO, "", "cannot read %s: %s", c->path, strerror(errno));
  char *txt = NULL;
  size_t len = 0, cap = 0;
  int rc = SP_OK;
  for (;;) {
    if (len + 4096 + 1 > cap) {
      cap = cap ? 2 * cap : 8192;
      char *q = sp__realloc(txt, cap);
      if (!q) {
        rc = sp__seterr(err, SP_ENOMEM, "", "out of memory reading %s", c->path);
        goto done;
      }
      txt = q;
    }
    size_t k = fread(txt + len, 1, 4096, fp);
    len += k;
    if (k < 4096) break;
  }
  if (ferror(fp)) {
    rc = sp__seterr(err, SP_EIO, "", "cannot read %s", c->path);
    goto done;
  }
  txt[len] = '\0';
  size_t pl = strlen(c->prefix);
  for (const char *p = strstr(txt, "<DataSet"); p; p = strstr(p + 1, "<DataSet")) {
    const char *end = strchr(p, '>');
    if (!end) break;
    char ts[64], file[64];
    if (sp__xml_attr(p, end, "timestep", ts, sizeof ts) < 0 ||
        sp__xml_attr(p, end, "file", file, sizeof file) < 0 || strncmp(file, c->prefix, pl) != 0)
      continue;
    char *e1, *e2;
    long long step = strtoll(file + pl, &e1, 10);
    double t = strtod(ts, &e2);
    if (e1 == file + pl || *e1 != '.' || *e2) continue;
    if (step > keep) {
      char *fp2 = sp__vpath(vdir, file);
      if (fp2) unlink(fp2); /* rewritten by the resumed run */
      sp__free(fp2);
      continue;
    }
    if (c->n == c->cap) {
      size_t nc = c->cap ? 2 * c->cap : 32;
      sp__pvd_entry *q = sp__realloc(c->e, nc * sizeof *q);
      if (!q) {
        rc = sp__seterr(err, SP_ENOMEM, "", "out of memory reading %s", c->path);
        goto done;
      }
      c->e = q;
      c->cap = nc;
    }
    sp__pvd_entry *en = &c->e[c->n++];
    en->step = step;
    en->time = t;
    snprintf(en->file, sizeof en->file, "%s", file);
  }
done:
  fclose(fp);
  sp__free(txt);
  return rc;
}

/* Record a snapshot: entries at or after its step are replaced (a step
 * written again), then the collection is rewritten. */
static int sp__pvd_add(sp__pvd *c, const char *vdir, int64_t step, double time, sp_error *err) {
  while (c->n && c->e[c->n - 1].step >= step) {
    /* later snapshots are stale now (this one was just rewritten in place) */
    if (c->e[c->n - 1].step > step) {
      char *fp = sp__vpath(vdir, c->e[c->n - 1].file);
      if (fp) unlink(fp);
      sp__free(fp);
    }
    c->n--;
  }
  if (c->n == c->cap) {
    size_t nc = c->cap ? 2 * c->cap : 32;
    sp__pvd_entry *q = sp__realloc(c->e, nc * sizeof *q);
    if (!q) return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", c->path);
    c->e = q;
    c->cap = nc;
  }
  sp__pvd_entry *en = &c->e[c->n++];
  en->step = step;
  en->time = time;
  snprintf(en->file, sizeof en->file, "%s%08lld.%s", c->prefix, (long long)step, c->ext);
  return sp__pvd_write(c, err);
}

/* ---- appended-raw writer --------------------------------------------------- */

/* One appended array: its XML description and bytes. */
typedef struct sp__varr {
  const char *name; /* NULL for Points */
  const char *type; /* "Float32", "Float64", "Int32", "Int64" */
  int ncomp;
  const void *data;
  uint64_t nbytes;
  uint64_t offset; /* from the byte after '_' */
} sp__varr;

static void sp__varr_offsets(sp__varr *a, int n) {
  uint64_t off = 0;
  for (int i = 0; i < n; i++) {
    a[i].offset = off;
    off += 8 + a[i].nbytes;
  }
}

static void sp__varr_xml(FILE *fp, const char *indent, const sp__varr *a) {
  fprintf(fp, "%s<DataArray type=\"%s\"", indent, a->type);
  if (a->name) fprintf(fp, " Name=\"%s\"", a->name);
  fprintf(fp, " NumberOfComponents=\"%d\" format=\"appended\" offset=\"%llu\"/>\n", a->ncomp,
          (unsigned long long)a->offset);
}

/* The AppendedData element and the end of the file. */
static void sp__varr_blocks(FILE *fp, const sp__varr *a, int n) {
  fputs("  <AppendedData encoding=\"raw\">\n   _", fp);
  for (int i = 0; i < n; i++) {
    uint64_t nb = a[i].nbytes;
    fwrite(&nb, sizeof nb, 1, fp); /* host order, as byte_order says */
    if (nb) fwrite(a[i].data, 1, (size_t)nb, fp);
  }
  fputs("\n  </AppendedData>\n</VTKFile>\n", fp);
}

/* Atomic stream: open path.tmp into *fp; finish: flush, fsync, rename. */
static int sp__astream_open(const char *path, FILE **fp, char **tmp, sp_error *err) {
  size_t n = strlen(path) + 8;
  *fp = NULL;
  if (!(*tmp = sp__malloc(n)))
    return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", path);
  snprintf(*tmp, n, "%s.tmp", path);
  if (!(*fp = fopen(*tmp, "wb"))) {
    int rc = sp__seterr(err, SP_EIO, "", "cannot create %s: %s", *tmp, strerror(errno));
    sp__free(*tmp);
    *tmp = NULL;
    return rc;
  }
  return SP_OK;
}

static int sp__astream_close(FILE *fp, char *tmp, const char *path, sp_error *err) {
  int bad = ferror(fp) || fflush(fp) != 0 || fsync(fileno(fp)) != 0;
  int e = errno;
  if (fclose(fp) != 0 && !bad) {
    bad = 1;
    e = errno;
  }
  int rc = SP_OK;
  if (bad)
    rc = sp__seterr(err, SP_EIO, "", "cannot write %s: %s", path, strerror(e));
  else if (rename(tmp, path) != 0)
    rc = sp__seterr(err, SP_EIO, "", "cannot rename into %s: %s", path, strerror(errno));
  if (rc != SP_OK) unlink(tmp);
  sp__free(tmp);
  return rc;
}

static const char *sp__bo(void) { return sp__host_le() ? "LittleEndian" : "BigEndian"; }

static void sp__vtk_time(FILE *fp, double time) {
  fprintf(fp,
          "    <FieldData>\n"
          "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" "
          "format=\"ascii\">%.17g</DataArray>\n"
          "    </FieldData>\n",
          time);
}

/* ---- snapshots ----------------------------------------------------------------- */

static int sp__vti_write(const char *path, const sp_io_grid *g, double time,
                         const sp_io_field *fields, int nfields, sp_error *err) {
  sp__varr *a = sp__calloc((size_t)nfields, sizeof *a);
  if (!a) return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", path);
  uint64_t npts = (uint64_t)g->n[0] * (uint64_t)g->n[1] * (uint64_t)g->n[2];
  const char *scal = NULL, *vec = NULL;
  for (int i = 0; i < nfields; i++) {
    a[i] = (sp__varr){fields[i].name,
                      "Float32",
                      fields[i].ncomp,
                      fields[i].data,
                      npts * (uint64_t)fields[i].ncomp * sizeof(float),
                      0};
    if (fields[i].ncomp == 1 && !scal) scal = fields[i].name;
    if (fields[i].ncomp == 3 && !vec) vec = fields[i].name;
  }
  sp__varr_offsets(a, nfields);
  char *tmp;
  FILE *fp;
  int rc = sp__astream_open(path, &fp, &tmp, err);
  if (rc != SP_OK) {
    sp__free(a);
    return rc;
  }
  int ex[3] = {g->n[0] - 1, g->n[1] - 1, g->n[2] - 1};
  fprintf(fp,
          "<?xml version=\"1.0\"?>\n"
          "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"%s\" header_type=\"UInt64\">\n"
          "  <ImageData WholeExtent=\"0 %d 0 %d 0 %d\" Origin=\"%.17g %.17g %.17g\" "
          "Spacing=\"%.17g %.17g %.17g\" Direction=\"1 0 0 0 1 0 0 0 1\">\n",
          sp__bo(), ex[0], ex[1], ex[2], g->origin[0], g->origin[1], g->origin[2], g->dx, g->dx,
          g->dx);
  sp__vtk_time(fp, time);
  fprintf(fp, "    <Piece Extent=\"0 %d 0 %d 0 %d\">\n      <PointData", ex[0], ex[1], ex[2]);
  if (scal) fprintf(fp, " Scalars=\"%s\"", scal);
  if (vec) fprintf(fp, " Vectors=\"%s\"", vec);
  fputs(">\n", fp);
  for (int i = 0; i < nfields; i++)
    sp__varr_xml(fp, "        ", &a[i]);
  fputs("      </PointData>\n      <CellData/>\n    </Piece>\n  </ImageData>\n", fp);
  sp__varr_blocks(fp, a, nfields);
  sp__free(a);
  return sp__astream_close(fp, tmp, path, err);
}

static int sp__vtp_write(const char *path, double time, const sp_io_particles *p, sp_error *err) {
  uint64_t n = (uint64_t)p->n, v3 = 3 * n * sizeof(double);
  int64_t *idx = sp__malloc(2 * (size_t)n * sizeof *idx); /* [0..n-1] then offsets [1..n] */
  if (!idx) return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", path);
  for (uint64_t i = 0; i < n; i++) {
    idx[i] = (int64_t)i;
    idx[n + i] = (int64_t)i + 1;
  }
  /* point data (optional members skipped when NULL), then Points, then
   * Verts: the order of the XML and of the appended blocks */
  sp__varr a[11];
  int na = 0;
  if (p->radius) a[na++] = (sp__varr){"radius", "Float64", 1, p->radius, n * sizeof(double), 0};
  if (p->vel) a[na++] = (sp__varr){"velocity", "Float64", 3, p->vel, v3, 0};
  if (p->omega) a[na++] = (sp__varr){"omega", "Float64", 3, p->omega, v3, 0};
  /* the orientation quaternion (w, x, y, z), as in result.h5 */
  if (p->quat)
    a[na++] = (sp__varr){"orientation", "Float64", 4, p->quat, 4 * n * sizeof(double), 0};
  if (p->force) a[na++] = (sp__varr){"force", "Float64", 3, p->force, v3, 0};
  if (p->torque) a[na++] = (sp__varr){"torque", "Float64", 3, p->torque, v3, 0};
  if (p->species) a[na++] = (sp__varr){"species", "Int32", 1, p->species, n * sizeof(int32_t), 0};
  a[na++] = (sp__varr){"id", "Int64", 1, idx, n * sizeof(int64_t), 0};
  int npd = na;
  a[na++] = (sp__varr){NULL, "Float64", 3, p->pos, v3, 0};
  a[na++] = (sp__varr){"connectivity", "Int64", 1, idx, n * sizeof(int64_t), 0};
  a[na++] = (sp__varr){"offsets", "Int64", 1, idx + n, n * sizeof(int64_t), 0};
  sp__varr_offsets(a, na);

  char *tmp;
  FILE *fp;
  int rc = sp__astream_open(path, &fp, &tmp, err);
  if (rc != SP_OK) {
    sp__free(idx);
    return rc;
  }
  fprintf(fp,
          "<?xml version=\"1.0\"?>\n"
          "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"%s\" header_type=\"UInt64\">\n"
          "  <PolyData>\n",
          sp__bo());
  sp__vtk_time(fp, time);
  fprintf(fp,
          "    <Piece NumberOfPoints=\"%llu\" NumberOfVerts=\"%llu\" NumberOfLines=\"0\" "
          "NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
          "      <PointData%s%s>\n",
          (unsigned long long)n, (unsigned long long)n, p->radius ? " Scalars=\"radius\"" : "",
          p->vel ? " Vectors=\"velocity\"" : "");
  for (int i = 0; i < npd; i++)
    sp__varr_xml(fp, "        ", &a[i]);
  fputs("      </PointData>\n      <Points>\n", fp);
  sp__varr_xml(fp, "        ", &a[npd]);
  fputs("      </Points>\n      <Verts>\n", fp);
  sp__varr_xml(fp, "        ", &a[npd + 1]);
  sp__varr_xml(fp, "        ", &a[npd + 2]);
  fputs("      </Verts>\n    </Piece>\n  </PolyData>\n", fp);
  sp__varr_blocks(fp, a, na);
  rc = sp__astream_close(fp, tmp, path, err);
  sp__free(idx);
  return rc;
}

/* ---- series ------------------------------------------------------------------ */

void sp__vtk_series_close(sp_vtk_series *s) {
  if (!s) return;
  for (int k = 0; k < 2; k++) {
    sp__free(s->pvd[k].path);
    sp__free(s->pvd[k].e);
  }
  sp__free(s->vdir);
  sp__free(s);
}

sp_vtk_series *sp__vtk_series_open(const char *dir, int64_t resume_step, sp_error *err) {
  if (!dir || !dir[0]) {
    sp__seterr(err, SP_EINVAL, "", "sp__vtk_series_open: no directory");
    return NULL;
  }
  sp_vtk_series *s = sp__calloc(1, sizeof *s);
  if (!s || !(s->vdir = sp__vpath(dir, "vtk"))) {
    sp__free(s);
    sp__seterr(err, SP_ENOMEM, "", "out of memory opening %s/vtk", dir);
    return NULL;
  }
  s->pvd[0].prefix = "fields_";
  s->pvd[0].ext = "vti";
  s->pvd[1].prefix = "particles_";
  s->pvd[1].ext = "vtp";
  if (!(s->pvd[0].path = sp__vpath(s->vdir, "fields.pvd")) ||
      !(s->pvd[1].path = sp__vpath(s->vdir, "particles.pvd"))) {
    sp__seterr(err, SP_ENOMEM, "", "out of memory opening %s/vtk", dir);
    sp__vtk_series_close(s);
    return NULL;
  }
  if (mkdir(s->vdir, 0755) != 0 && errno != EEXIST) {
    sp__seterr(err, SP_EIO, "", "cannot create %s: %s", s->vdir, strerror(errno));
    sp__vtk_series_close(s);
    return NULL;
  }
  for (int k = 0; k < 2; k++) {
    struct stat sb;
    int rc = SP_OK;
    if (resume_step < 0) {
      /* a new run: a collection left by an earlier run in this directory
       * would list files this run does not write */
      if (unlink(s->pvd[k].path) != 0 && errno != ENOENT)
        rc = sp__seterr(err, SP_EIO, "", "cannot remove %s: %s", s->pvd[k].path, strerror(errno));
    } else if (stat(s->pvd[k].path, &sb) == 0) {
      rc = sp__pvd_load(&s->pvd[k], s->vdir, resume_step, err);
      if (rc == SP_OK) rc = sp__pvd_write(&s->pvd[k], err);
    }
    if (rc != SP_OK) {
      sp__vtk_series_close(s);
      return NULL;
    }
  }
  return s;
}

int sp__vtk_write(sp_vtk_series *s, const sp_io_grid *g, int64_t step, double time,
                  const sp_io_field *fields, int nfields, const sp_io_particles *parts,
                  sp_error *err) {
  if (!s) return sp__seterr(err, SP_ESTATE, "", "sp__vtk_write: series is not open");
  if (step < 0 || nfields < 0 || (nfields > 0 && (!fields || !g)))
    return sp__seterr(err, SP_EINVAL, "", "sp__vtk_write: bad arguments");
  if (g && (g->n[0] < 1 || g->n[1] < 1 || g->n[2] < 1 || !(g->dx > 0)))
    return sp__seterr(err, SP_EINVAL, "", "sp__vtk_write: bad grid %dx%dx%d dx %g", g->n[0],
                      g->n[1], g->n[2], g->dx);
  for (int i = 0; i < nfields; i++) {
    const char *nm = fields[i].name;
    int ok = nm && nm[0] && strlen(nm) < 64 && !strpbrk(nm, "\"<>&'") && fields[i].data &&
             (fields[i].ncomp == 1 || fields[i].ncomp == 3);
    if (!ok)
      return sp__seterr(err, SP_EINVAL, "", "sp__vtk_write: field %d (%s): bad name, ncomp or data",
                        i, nm ? nm : "(null)");
  }
  if (parts && parts->n > 0 && !parts->pos)
    return sp__seterr(err, SP_EINVAL, "", "sp__vtk_write: particles without positions");
  char name[64];
  if (nfields > 0) {
    snprintf(name, sizeof name, "fields_%08lld.vti", (long long)step);
    char *path = sp__vpath(s->vdir, name);
    if (!path) return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", name);
    int rc = sp__vti_write(path, g, time, fields, nfields, err);
    sp__free(path);
    if (rc == SP_OK) rc = sp__pvd_add(&s->pvd[0], s->vdir, step, time, err);
    if (rc != SP_OK) return rc;
  }
  if (parts && parts->n > 0) {
    snprintf(name, sizeof name, "particles_%08lld.vtp", (long long)step);
    char *path = sp__vpath(s->vdir, name);
    if (!path) return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", name);
    int rc = sp__vtp_write(path, time, parts, err);
    sp__free(path);
    if (rc == SP_OK) rc = sp__pvd_add(&s->pvd[1], s->vdir, step, time, err);
    if (rc != SP_OK) return rc;
  }
  return SP_OK;
}

/* spflow engine: checkpoint files (the restart state of a run).
 *
 * What a checkpoint holds: the complete state (docs/method.md §9), in
 * float64 and recorded as such.  Durability: write a temporary file, fsync
 * it, rename it over the old one, fsync the directory (rename(2) is atomic;
 * the directory fsync makes the rename itself durable).
 *
 * Format "spflow-checkpoint-1", one HDF5 file:
 *
 *   /            @format "spflow-checkpoint-1"   @spec_json (JSON text)
 *                @engine_version (SP_VERSION_STRING of the writer)
 *   <name>       one dataset per item: float64, int64 or uint64 (little-
 *                endian), rank 1..4, contiguous; a name with '/' lives in
 *                intermediate groups created on the way ("fluid/u_k").
 *   <text>       optional scalar fixed-length string datasets at the root
 *                (fft_planning, fft_wisdom: the FFTW wisdom a resumed run
 *                plans from); a dataset, not an attribute, because wisdom
 *                can exceed the 64 KiB of a compact attribute.
 *
 * The file is written as path.tmp, closed (which flushes it), fsync'ed
 * through a plain descriptor, renamed over path, and the directory is
 * fsync'ed, so after a crash path is either the old checkpoint or the new
 * one, whole.  Reading checks every item's type class, rank and dims before
 * touching any caller buffer: a mismatch leaves all buffers unchanged.
 *
 * HDF5 calls run under the engine-wide HDF5 lock of io_hdf5.c.
 */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io_h5.h"

#define SP__CK_FORMAT "spflow-checkpoint-1"

static const char *sp__ck_type_name(int t) {
  return t == SP_CK_F64 ? "float64" : t == SP_CK_I64 ? "int64" : "uint64";
}

/* Memory and file types of an item type. */
static hid_t sp__ck_mtype(int t) {
  return t == SP_CK_F64 ? H5T_NATIVE_DOUBLE : t == SP_CK_I64 ? H5T_NATIVE_INT64 : H5T_NATIVE_UINT64;
}
static hid_t sp__ck_ftype(int t) {
  return t == SP_CK_F64 ? H5T_IEEE_F64LE : t == SP_CK_I64 ? H5T_STD_I64LE : H5T_STD_U64LE;
}

static uint64_t sp__ck_count(const sp_ck_item *it) {
  uint64_t n = 1;
  for (int d = 0; d < it->rank; d++)
    n *= it->dims[d];
  return n;
}

/* Argument checks common to write and read. */
static int sp__ck_check_items(const sp_ck_item *items, int nitems, sp_error *err) {
  if (nitems < 0 || (nitems > 0 && !items))
    return sp__seterr(err, SP_EINVAL, "", "checkpoint: bad item list");
  for (int i = 0; i < nitems; i++) {
    const sp_ck_item *it = &items[i];
    if (!it->name || !it->name[0] || it->name[0] == '/' || strstr(it->name, "//") ||
        it->name[strlen(it->name) - 1] == '/')
      return sp__seterr(err, SP_EINVAL, "", "checkpoint item %d: bad name \"%s\"", i,
                        it->name ? it->name : "(null)");
    if (it->type < SP_CK_F64 || it->type > SP_CK_U64 || it->rank < 1 || it->rank > 4)
      return sp__seterr(err, SP_EINVAL, it->name, "checkpoint item %s: bad type %d or rank %d",
                        it->name, it->type, it->rank);
    if (!it->data && sp__ck_count(it) > 0)
      return sp__seterr(err, SP_EINVAL, it->name, "checkpoint item %s: no data", it->name);
  }
  return SP_OK;
}

/* fsync a file or directory by path (HDF5's sec2 driver does not fsync). */
static int sp__fsync_path(const char *path, int dir) {
  int fd = open(path, dir ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return -1;
  int rc = fsync(fd);
  int e = errno;
  close(fd);
  errno = e;
  return rc;
}

/* The directory part of path ("." when there is none), in buf. */
static void sp__dirname(const char *path, char *buf, size_t n) {
  const char *s = strrchr(path, '/');
  if (!s)
    snprintf(buf, n, ".");
  else if (s == path)
    snprintf(buf, n, "/");
  else
    snprintf(buf, n, "%.*s", (int)(s - path), path);
}

/* Write all items into an open file. */
static int sp__ck_write_items(hid_t f, const char *path, const sp_ck_item *items, int nitems,
                              sp_error *err) {
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE), s = -1, d = -1;
  int rc = SP_OK;
  if (lcpl < 0 || H5Pset_create_intermediate_group(lcpl, 1) < 0) {
    rc = sp__h5_fail(err, SP_EHDF5, "cannot set up link creation for %s", path);
    goto done;
  }
  for (int i = 0; i < nitems && rc == SP_OK; i++) {
    const sp_ck_item *it = &items[i];
    hsize_t dims[4];
    for (int k = 0; k < it->rank; k++)
      dims[k] = (hsize_t)it->dims[k];
    if ((s = H5Screate_simple(it->rank, dims, NULL)) < 0 ||
        (d = H5Dcreate2(f, it->name, sp__ck_ftype(it->type), s, lcpl, H5P_DEFAULT, H5P_DEFAULT)) <
            0 ||
        (sp__ck_count(it) > 0 &&
         H5Dwrite(d, sp__ck_mtype(it->type), H5S_ALL, H5S_ALL, H5P_DEFAULT, it->data) < 0)) {
      rc = sp__h5_fail(err, SP_EHDF5, "cannot write checkpoint item %s (duplicate name?) in %s",
                       it->name, path);
      if (err) snprintf(err->field, sizeof err->field, "%s", it->name);
    }
    sp__h5_close(&d);
    sp__h5_close(&s);
  }
done:
  sp__h5_close(&lcpl);
  return rc;
}

/* A text as a scalar fixed-length string dataset. */
static int sp__ck_write_text(hid_t f, const sp_ck_text *tx) {
  hid_t t = H5I_INVALID_HID, s = H5I_INVALID_HID, d = H5I_INVALID_HID;
  int rc = -1;
  const size_t len = strlen(tx->text);
  if ((t = H5Tcopy(H5T_C_S1)) < 0 || H5Tset_size(t, len ? len : 1) < 0 ||
      H5Tset_strpad(t, H5T_STR_NULLPAD) < 0 || (s = H5Screate(H5S_SCALAR)) < 0 ||
      (d = H5Dcreate2(f, tx->name, t, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT)) < 0 ||
      H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, len ? tx->text : "") < 0)
    goto done;
  rc = 0;
done:
  sp__h5_close(&d);
  sp__h5_close(&s);
  sp__h5_close(&t);
  return rc;
}

int sp__ckpt_write(const char *path, const sp_ck_item *items, int nitems, const char *spec_json,
                   sp_error *err) {
  return sp__ckpt_write_texts(path, items, nitems, spec_json, NULL, 0, err);
}

int sp__ckpt_write_texts(const char *path, const sp_ck_item *items, int nitems,
                         const char *spec_json, const sp_ck_text *texts, int ntexts,
                         sp_error *err) {
  if (!path || !path[0]) return sp__seterr(err, SP_EINVAL, "", "checkpoint: no path");
  int rc = sp__ck_check_items(items, nitems, err);
  if (rc != SP_OK) return rc;
  size_t n = strlen(path) + 8;
  char *tmp = sp__malloc(n), *dir = sp__malloc(n);
  if (!tmp || !dir) {
    sp__free(tmp);
    sp__free(dir);
    return sp__seterr(err, SP_ENOMEM, "", "out of memory writing %s", path);
  }
  snprintf(tmp, n, "%s.tmp", path);
  sp__dirname(path, dir, n);

  sp__h5_guard gd;
  sp__h5_lock(&gd);
  hid_t fapl = sp__h5_fapl(), f = -1;
  if (fapl < 0 || (f = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, fapl)) < 0) {
    rc = sp__h5_fail(err, SP_EIO, "cannot create %s", tmp);
  } else if (sp__h5_attr_str(f, "format", SP__CK_FORMAT) < 0 ||
             sp__h5_attr_str(f, "spec_json", spec_json ? spec_json : "") < 0 ||
             sp__h5_attr_str(f, "engine_version", SP_VERSION_STRING) < 0) {
    rc = sp__h5_fail(err, SP_EHDF5, "cannot write the attributes of %s", tmp);
  } else {
    rc = sp__ck_write_items(f, path, items, nitems, err);
    for (int i = 0; i < ntexts && rc == SP_OK; i++)
      if (texts[i].text && sp__ck_write_text(f, &texts[i]) < 0)
        rc = sp__h5_fail(err, SP_EHDF5, "cannot write %s into %s", texts[i].name, tmp);
  }
  sp__h5_close(&fapl);
  /* closing flushes everything to the OS; its failure is a write error */
  if (f >= 0 && H5Fclose(f) < 0 && rc == SP_OK)
    rc = sp__h5_fail(err, SP_EIO, "cannot close %s", tmp);
  sp__h5_unlock(&gd);

  if (rc == SP_OK && sp__fsync_path(tmp, 0) != 0)
    rc = sp__seterr(err, SP_EIO, "", "cannot fsync %s: %s", tmp, strerror(errno));
  if (rc == SP_OK && rename(tmp, path) != 0)
    rc = sp__seterr(err, SP_EIO, "", "cannot rename %s over %s: %s", tmp, path, strerror(errno));
  /* make the rename itself durable; a failure here (e.g. a filesystem
   * without directory fsync) does not undo a complete checkpoint */
  if (rc == SP_OK) (void)sp__fsync_path(dir, 1);
  if (rc != SP_OK) unlink(tmp);
  sp__free(tmp);
  sp__free(dir);
  return rc;
}

/* Does the dataset path exist?  H5Lexists needs every intermediate link to
 * exist, so walk the prefixes. */
static int sp__ck_exists(hid_t f, const char *name) {
  char buf[512];
  if (strlen(name) >= sizeof buf) return 0;
  snprintf(buf, sizeof buf, "%s", name);
  for (char *p = buf;; p++) {
    if (*p == '/' || *p == '\0') {
      char c = *p;
      *p = '\0';
      if (H5Lexists(f, buf, H5P_DEFAULT) <= 0) return 0;
      if (!c) return 1;
      *p = c;
    }
  }
}

/* Check one stored dataset against the item. */
static int sp__ck_check_one(hid_t f, const char *path, const sp_ck_item *it, sp_error *err) {
  hid_t d = -1, s = -1, t = -1;
  int rc = SP_OK;
  hsize_t dims[H5S_MAX_RANK];
  if (!sp__ck_exists(f, it->name) || H5Oexists_by_name(f, it->name, H5P_DEFAULT) <= 0) {
    rc = sp__seterr(err, SP_EINVAL, it->name, "checkpoint %s has no item %s", path, it->name);
    goto done;
  }
  if ((d = H5Dopen2(f, it->name, H5P_DEFAULT)) < 0 || (s = H5Dget_space(d)) < 0 ||
      (t = H5Dget_type(d)) < 0) {
    rc = sp__h5_fail(err, SP_EINVAL, "checkpoint %s: item %s is not a readable dataset", path,
                     it->name);
    if (err) snprintf(err->field, sizeof err->field, "%s", it->name);
    goto done;
  }
  H5T_class_t cl = H5Tget_class(t);
  int ok_type = H5Tget_size(t) == 8 &&
                (it->type == SP_CK_F64
                     ? cl == H5T_FLOAT
                     : cl == H5T_INTEGER &&
                           H5Tget_sign(t) == (it->type == SP_CK_I64 ? H5T_SGN_2 : H5T_SGN_NONE));
  if (!ok_type) {
    rc = sp__seterr(err, SP_EINVAL, it->name, "checkpoint %s: item %s is not %s", path, it->name,
                    sp__ck_type_name(it->type));
    goto done;
  }
  int rank = H5Sget_simple_extent_ndims(s);
  if (rank < 0 || H5Sget_simple_extent_dims(s, dims, NULL) < 0) {
    rc = sp__h5_fail(err, SP_EINVAL, "checkpoint %s: item %s has no simple shape", path, it->name);
    goto done;
  }
  int same = rank == it->rank;
  for (int k = 0; same && k < rank; k++)
    same = dims[k] == it->dims[k];
  if (!same) {
    char got[96] = "", want[96] = "";
    size_t gl = 0, wl = 0;
    for (int k = 0; k < rank && k < 4; k++)
      gl += (size_t)snprintf(got + gl, sizeof got - gl, "%s%llu", k ? "x" : "",
                             (unsigned long long)dims[k]);
    for (int k = 0; k < it->rank; k++)
      wl += (size_t)snprintf(want + wl, sizeof want - wl, "%s%llu", k ? "x" : "",
                             (unsigned long long)it->dims[k]);
    rc = sp__seterr(err, SP_EINVAL, it->name,
                    "checkpoint %s: item %s has rank %d dims [%s], expected rank %d dims [%s]",
                    path, it->name, rank, got, it->rank, want);
  }
done:
  sp__h5_close(&t);
  sp__h5_close(&s);
  sp__h5_close(&d);
  return rc;
}

int sp__ckpt_read(const char *path, sp_ck_item *items, int nitems, char **spec_json,
                  sp_error *err) {
  if (!path || !path[0]) return sp__seterr(err, SP_EINVAL, "", "checkpoint: no path");
  int rc = sp__ck_check_items(items, nitems, err);
  if (rc != SP_OK) return rc;
  struct stat sb;
  if (stat(path, &sb) != 0)
    return sp__seterr(err, SP_EIO, "", "cannot read checkpoint %s: %s", path, strerror(errno));

  char *fmt = NULL, *spec = NULL;
  sp__h5_guard gd;
  sp__h5_lock(&gd);
  hid_t fapl = sp__h5_fapl(), f = -1;
  if (fapl < 0 || H5Fis_hdf5(path) <= 0 || (f = H5Fopen(path, H5F_ACC_RDONLY, fapl)) < 0) {
    rc = sp__h5_fail(err, SP_EIO, "cannot open checkpoint %s (not an HDF5 file?)", path);
    goto done;
  }
  int e = sp__h5_attr_read_str(f, "format", &fmt);
  if (e == -2) {
    rc = sp__seterr(err, SP_ENOMEM, "", "out of memory reading %s", path);
    goto done;
  }
  if (e < 0 || strcmp(fmt, SP__CK_FORMAT) != 0) {
    rc = sp__seterr(err, SP_EINVAL, "", "%s is not a %s file (format \"%s\")", path, SP__CK_FORMAT,
                    fmt ? fmt : "missing");
    goto done;
  }
  /* validate everything first, so a mismatch leaves the buffers as they were */
  for (int i = 0; i < nitems && rc == SP_OK; i++)
    rc = sp__ck_check_one(f, path, &items[i], err);
  if (rc != SP_OK) goto done;
  if (spec_json) {
    e = sp__h5_attr_read_str(f, "spec_json", &spec);
    if (e < 0) {
      rc = e == -2 ? sp__seterr(err, SP_ENOMEM, "", "out of memory reading %s", path)
                   : sp__h5_fail(err, SP_EINVAL, "checkpoint %s has no @spec_json", path);
      goto done;
    }
  }
  for (int i = 0; i < nitems && rc == SP_OK; i++) {
    sp_ck_item *it = &items[i];
    if (sp__ck_count(it) == 0) continue;
    hid_t d = H5Dopen2(f, it->name, H5P_DEFAULT);
    if (d < 0 || H5Dread(d, sp__ck_mtype(it->type), H5S_ALL, H5S_ALL, H5P_DEFAULT, it->data) < 0) {
      rc = sp__h5_fail(err, SP_EIO, "cannot read checkpoint item %s from %s", it->name, path);
      if (err) snprintf(err->field, sizeof err->field, "%s", it->name);
    }
    sp__h5_close(&d);
  }
  if (rc == SP_OK && spec_json) {
    *spec_json = spec;
    spec = NULL;
  }
done:
  sp__h5_close(&f);
  sp__h5_close(&fapl);
  sp__h5_unlock(&gd);
  sp__free(fmt);
  sp__free(spec);
  return rc;
}

/* ---- checkpoints of a simulation spread over MPI ranks ------------------
 *
 * The file is the same "spflow-checkpoint-1" with the same global shapes
 * (distributed.md §3): a rank count never shows in it, so a run written on
 * P ranks resumes on Q, and serial <-> MPI.  An item with a slab is the
 * local block [start, start + count) of the global dims (the caller's data
 * holds exactly that block, row-major); an item without one is replicated
 * (the same on every rank): rank 0 writes it and every rank reads it.
 * Parallel HDF5 (H5Pset_fapl_mpio) makes every structural call collective,
 * so every rank makes all of them even after a local failure, and the
 * first error is agreed on (max over ranks) before anyone renames. */
/* A serial (or one-process) file access has whole items only. */
static int ck_slabs_serial(const sp_ck_slab *slabs, int nitems, sp_error *err) {
  for (int i = 0; slabs && i < nitems; i++)
    if (slabs[i].local)
      return sp__seterr(err, SP_EINVAL, "", "checkpoint: slabs need an MPI communicator");
  return SP_OK;
}

#ifdef SP_HAVE_MPI
#include "comm.h"

static int ck_select(hid_t fs, hid_t *ms, const sp_ck_item *it, const sp_ck_slab *sl, int rank0) {
  hsize_t start[4], count[4];
  uint64_t n = 1;
  for (int k = 0; k < it->rank; k++) {
    start[k] = sl ? (hsize_t)sl->start[k] : 0;
    count[k] = sl ? (hsize_t)sl->count[k] : (hsize_t)it->dims[k];
    n *= count[k];
  }
  if (n == 0 || (!sl && !rank0)) {
    /* nothing from this rank: an empty selection in a real memory space
     * (an H5S_NULL one let HDF5 1.10's collective write put a stray zero
     * at the start of the dataset when the rank's block was empty) */
    const hsize_t one = 1;
    *ms = H5Screate_simple(1, &one, NULL);
    return *ms < 0 || H5Sselect_none(*ms) < 0 || H5Sselect_none(fs) < 0 ? -1 : 0;
  }
  *ms = H5Screate_simple(it->rank, count, NULL);
  if (*ms < 0) return -1;
  return H5Sselect_hyperslab(fs, H5S_SELECT_SET, start, NULL, count, NULL) < 0 ? -1 : 0;
}

static hid_t ck_fapl_mpi(const sp_comm *c) {
  hid_t fapl = sp__h5_fapl();
  if (fapl >= 0 && H5Pset_fapl_mpio(fapl, sp__comm_mpi(c), MPI_INFO_NULL) < 0) sp__h5_close(&fapl);
  return fapl;
}

int sp__ckpt_write_dist(const char *path, const sp_ck_item *items, const sp_ck_slab *slabs,
                        int nitems, const char *spec_json, sp_comm *c, sp_error *err) {
  if (!sp__comm_is_mpi(c)) {
    if (ck_slabs_serial(slabs, nitems, err)) return SP_EINVAL;
    return sp__ckpt_write(path, items, nitems, spec_json, err);
  }
  if (!path || !path[0]) return sp__seterr(err, SP_EINVAL, "", "checkpoint: no path");
  int rc = sp__ck_check_items(items, nitems, err);
  rc = sp__comm_agree(c, rc, err);
  if (rc != SP_OK) return rc;
  const int rank0 = sp__comm_rank(c) == 0;
  char tmp[4096], dir[4096];
  if (strlen(path) + 5 > sizeof tmp)
    return sp__seterr(err, SP_EINVAL, "", "checkpoint: path too long");
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  sp__dirname(path, dir, sizeof dir);

  sp__h5_guard gd;
  sp__h5_lock(&gd);
  hid_t fapl = ck_fapl_mpi(c), f = -1, lcpl = H5Pcreate(H5P_LINK_CREATE),
        dxpl = H5Pcreate(H5P_DATASET_XFER);
  if (fapl < 0 || lcpl < 0 || dxpl < 0 || H5Pset_create_intermediate_group(lcpl, 1) < 0 ||
      H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE) < 0 ||
      (f = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, fapl)) < 0) {
    rc = sp__h5_fail(err, SP_EIO, "cannot create %s", tmp);
  } else {
    if (sp__h5_attr_str(f, "format", SP__CK_FORMAT) < 0 ||
        sp__h5_attr_str(f, "spec_json", spec_json ? spec_json : "") < 0 ||
        sp__h5_attr_str(f, "engine_version", SP_VERSION_STRING) < 0)
      rc = sp__h5_fail(err, SP_EHDF5, "cannot write the attributes of %s", tmp);
    for (int i = 0; i < nitems; i++) {
      const sp_ck_item *it = &items[i];
      const sp_ck_slab *sl = slabs && slabs[i].local ? &slabs[i] : NULL;
      hsize_t dims[4];
      for (int k = 0; k < it->rank; k++)
        dims[k] = (hsize_t)it->dims[k];
      hid_t fs = H5Screate_simple(it->rank, dims, NULL), ms = -1, d = -1;
      d = fs < 0
              ? -1
              : H5Dcreate2(f, it->name, sp__ck_ftype(it->type), fs, lcpl, H5P_DEFAULT, H5P_DEFAULT);
      if (d < 0 || ck_select(fs, &ms, it, sl, rank0) < 0 ||
          H5Dwrite(d, sp__ck_mtype(it->type), ms, fs, dxpl, it->data) < 0) {
        if (rc == SP_OK) {
          rc = sp__h5_fail(err, SP_EHDF5, "cannot write checkpoint item %s in %s", it->name, path);
          if (err) snprintf(err->field, sizeof err->field, "%s", it->name);
        }
      }
      sp__h5_close(&ms);
      sp__h5_close(&d);
      sp__h5_close(&fs);
    }
  }
  if (f >= 0 && H5Fclose(f) < 0 && rc == SP_OK)
    rc = sp__h5_fail(err, SP_EIO, "cannot close %s", tmp);
  sp__h5_close(&dxpl);
  sp__h5_close(&lcpl);
  sp__h5_close(&fapl);
  sp__h5_unlock(&gd);
  rc = sp__comm_agree(c, rc, err);
  /* the file is complete and closed on every rank: rank 0 makes it durable
   * and renames it, then tells the others */
  if (rank0) {
    if (rc == SP_OK && sp__fsync_path(tmp, 0) != 0)
      rc = sp__seterr(err, SP_EIO, "", "cannot fsync %s: %s", tmp, strerror(errno));
    if (rc == SP_OK && rename(tmp, path) != 0)
      rc = sp__seterr(err, SP_EIO, "", "cannot rename %s over %s: %s", tmp, path, strerror(errno));
    if (rc == SP_OK) (void)sp__fsync_path(dir, 1);
    if (rc != SP_OK) unlink(tmp);
  }
  return sp__comm_agree(c, rc, err);
}

int sp__ckpt_read_dist(const char *path, sp_ck_item *items, const sp_ck_slab *slabs, int nitems,
                       char **spec_json, sp_comm *c, sp_error *err) {
  if (!sp__comm_is_mpi(c)) {
    if (ck_slabs_serial(slabs, nitems, err)) return SP_EINVAL;
    return sp__ckpt_read(path, items, nitems, spec_json, err);
  }
  if (!path || !path[0]) return sp__seterr(err, SP_EINVAL, "", "checkpoint: no path");
  int rc = sp__ck_check_items(items, nitems, err);
  struct stat sb;
  if (rc == SP_OK && stat(path, &sb) != 0)
    rc = sp__seterr(err, SP_EIO, "", "cannot read checkpoint %s: %s", path, strerror(errno));
  rc = sp__comm_agree(c, rc, err);
  if (rc != SP_OK) return rc;
  char *fmt = NULL, *spec = NULL;
  sp__h5_guard gd;
  sp__h5_lock(&gd);
  hid_t fapl = ck_fapl_mpi(c), f = -1, dxpl = H5Pcreate(H5P_DATASET_XFER);
  if (fapl < 0 || dxpl < 0 || H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE) < 0 ||
      (f = H5Fopen(path, H5F_ACC_RDONLY, fapl)) < 0) {
    rc = sp__h5_fail(err, SP_EIO, "cannot open checkpoint %s (not an HDF5 file?)", path);
  } else {
    /* the checks read metadata only */
    int e = sp__h5_attr_read_str(f, "format", &fmt);
    if (e == -2)
      rc = sp__seterr(err, SP_ENOMEM, "", "out of memory reading %s", path);
    else if (e < 0 || strcmp(fmt, SP__CK_FORMAT) != 0)
      rc = sp__seterr(err, SP_EINVAL, "", "%s is not a %s file (format \"%s\")", path,
                      SP__CK_FORMAT, fmt ? fmt : "missing");
    for (int i = 0; i < nitems && rc == SP_OK; i++)
      rc = sp__ck_check_one(f, path, &items[i], err);
    if (rc == SP_OK && spec_json && sp__h5_attr_read_str(f, "spec_json", &spec) < 0)
      rc = sp__h5_fail(err, SP_EINVAL, "checkpoint %s has no @spec_json", path);
    /* the same answer on every rank, except where one rank alone ran out
     * of memory: agree before the collective reads */
    rc = sp__comm_agree(c, rc, err);
    if (rc == SP_OK) {
      for (int i = 0; i < nitems; i++) {
        sp_ck_item *it = &items[i];
        const sp_ck_slab *sl = slabs && slabs[i].local ? &slabs[i] : NULL;
        hid_t d = H5Dopen2(f, it->name, H5P_DEFAULT), fs = d < 0 ? -1 : H5Dget_space(d), ms = -1;
        /* replicated items: every rank reads the whole item */
        if (fs < 0 || ck_select(fs, &ms, it, sl, 1) < 0 ||
            H5Dread(d, sp__ck_mtype(it->type), ms, fs, dxpl, it->data) < 0) {
          if (rc == SP_OK) {
            rc = sp__h5_fail(err, SP_EIO, "cannot read checkpoint item %s from %s", it->name, path);
            if (err) snprintf(err->field, sizeof err->field, "%s", it->name);
          }
        }
        sp__h5_close(&ms);
        sp__h5_close(&fs);
        sp__h5_close(&d);
      }
    }
  }
  sp__h5_close(&f);
  sp__h5_close(&dxpl);
  sp__h5_close(&fapl);
  sp__h5_unlock(&gd);
  sp__free(fmt);
  rc = sp__comm_agree(c, rc, err);
  if (rc == SP_OK && spec_json) {
    *spec_json = spec;
    spec = NULL;
  }
  sp__free(spec);
  return rc;
}
#else
/* the serial engine has no slabs: every item is whole */
int sp__ckpt_write_dist(const char *path, const sp_ck_item *items, const sp_ck_slab *slabs,
                        int nitems, const char *spec_json, struct sp_comm *c, sp_error *err) {
  (void)c;
  if (ck_slabs_serial(slabs, nitems, err)) return SP_EINVAL;
  return sp__ckpt_write(path, items, nitems, spec_json, err);
}
int sp__ckpt_read_dist(const char *path, sp_ck_item *items, const sp_ck_slab *slabs, int nitems,
                       char **spec_json, struct sp_comm *c, sp_error *err) {
  (void)c;
  if (ck_slabs_serial(slabs, nitems, err)) return SP_EINVAL;
  return sp__ckpt_read(path, items, nitems, spec_json, err);
}
#endif

int sp__ckpt_read_text(const char *path, const char *name, char **out, sp_error *err) {
  *out = NULL;
  sp__h5_guard gd;
  sp__h5_lock(&gd);
  int rc = SP_OK;
  hid_t fapl = sp__h5_fapl(), f = -1, d = -1, t = -1, mt = -1;
  char *buf = NULL;
  if (fapl < 0 || H5Fis_hdf5(path) <= 0 || (f = H5Fopen(path, H5F_ACC_RDONLY, fapl)) < 0) {
    rc = sp__h5_fail(err, SP_EIO, "cannot open checkpoint %s (not an HDF5 file?)", path);
    goto done;
  }
  if (H5Lexists(f, name, H5P_DEFAULT) <= 0) goto done; /* absent: *out stays NULL */
  size_t n = 0;
  if ((d = H5Dopen2(f, name, H5P_DEFAULT)) < 0 || (t = H5Dget_type(d)) < 0 ||
      H5Tget_class(t) != H5T_STRING || H5Tis_variable_str(t) != 0 || (n = H5Tget_size(t)) == 0 ||
      (mt = H5Tcopy(t)) < 0 || H5Tset_size(mt, n + 1) < 0 ||
      H5Tset_strpad(mt, H5T_STR_NULLTERM) < 0) {
    rc = sp__h5_fail(err, SP_EINVAL, "checkpoint %s: %s is not a text", path, name);
    goto done;
  }
  if (!(buf = sp__malloc(n + 1))) {
    rc = sp__seterr(err, SP_ENOMEM, "", "out of memory reading %s", path);
    goto done;
  }
  if (H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0) {
    rc = sp__h5_fail(err, SP_EIO, "cannot read %s from %s", name, path);
    goto done;
  }
  buf[n] = '\0';
  *out = buf;
  buf = NULL;
done:
  sp__free(buf);
  sp__h5_close(&mt);
  sp__h5_close(&t);
  sp__h5_close(&d);
  sp__h5_close(&f);
  sp__h5_close(&fapl);
  sp__h5_unlock(&gd);
  return rc;
}

/* spflowd: reads of the engine's result.h5 for the web viewer.
 *
 * Layout (engine contract): /fields/step_<%08d>/<name> float32 [nz][ny][nx]
 * or [nz][ny][nx][3]; /fields/index/step (int64) and /fields/index/time;
 * particles in H5MD /particles/colloids/position/{value [NT][N][3], step,
 * time} and /particles/colloids/radius [N].  Only one hyperslab is read.
 * Every HDF5 call runs under one mutex, which also guards the one-time
 * error-stack setup (Debian's libhdf5 1.10.8 is built thread-safe, but it
 * serialises all calls internally anyway).  The engine takes no HDF5 file
 * lock (engine/io_hdf5.c) and holds result.h5 open only while it writes a
 * snapshot; an open that fails meanwhile is answered 503 + Retry-After.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <hdf5.h>

#include "srv.h"

static pthread_mutex_t h5_mu = PTHREAD_MUTEX_INITIALIZER;

static hid_t open_file(const char *path, int *status, char *msg, size_t msgn) {
  static int quiet;
  if (!quiet) {
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL); /* the daemon prints only its own log */
    quiet = 1;
  }
  struct stat st;
  if (lstat(path, &st) != 0 || !S_ISREG(st.st_mode)) {
    snprintf(msg, msgn, "the job has no result.h5 yet");
    *status = 404;
    return -1;
  }
  hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) {
    snprintf(msg, msgn, "result.h5 cannot be opened now (the engine may be writing it)");
    *status = 503;
  }
  return f;
}

/* Close what is open and release the HDF5 mutex. */
static void close_all(hid_t msp, hid_t fsp, hid_t d, hid_t f) {
  if (msp >= 0) H5Sclose(msp);
  if (fsp >= 0) H5Sclose(fsp);
  if (d >= 0) H5Dclose(d);
  if (f >= 0) H5Fclose(f);
  pthread_mutex_unlock(&h5_mu);
}

/* Read a whole 1-D dataset as doubles (malloc); returns its length or -1. */
static int64_t read_1d(hid_t f, const char *name, double **out) {
  if (H5Lexists(f, name, H5P_DEFAULT) <= 0) return -1;
  hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  if (d < 0) return -1;
  hid_t sp = H5Dget_space(d);
  hsize_t dims[4] = {0};
  int nd = H5Sget_simple_extent_dims(sp, dims, NULL);
  int64_t n = -1;
  if (nd == 1 || nd == 0) {
    hsize_t cnt = nd == 0 ? 1 : dims[0];
    *out = malloc((cnt ? cnt : 1) * sizeof(double));
    if (H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, *out) >= 0)
      n = (int64_t)cnt;
    else
      free(*out);
  }
  H5Sclose(sp);
  H5Dclose(d);
  return n;
}

/* Index of the wanted step in steps[0..n-1] (latest when !has_step), -1 none. */
static int64_t pick_step(const double *steps, int64_t n, int64_t step, int has_step) {
  int64_t best = -1;
  for (int64_t i = 0; i < n; i++) {
    if (has_step) {
      if ((int64_t)steps[i] == step) return i;
    } else if (best < 0 || steps[i] >= steps[best]) {
      best = i;
    }
  }
  return best;
}

int srv_slice_read(const char *h5path, const char *field, int component, char axis, int64_t index,
                   int64_t step, int has_step, srv_slice *out, char *msg, size_t msgn) {
  memset(out, 0, sizeof *out);
  int status = 0;
  pthread_mutex_lock(&h5_mu);
  hid_t f = open_file(h5path, &status, msg, msgn);
  double *steps = NULL, *times = NULL;
  hid_t d = -1, fsp = -1, msp = -1;
  if (f < 0) goto done;
  int64_t ns = read_1d(f, "/fields/index/step", &steps);
  int64_t nt = read_1d(f, "/fields/index/time", &times);
  if (ns <= 0) {
    snprintf(msg, msgn, "result.h5 holds no field snapshots");
    status = 404;
    goto done;
  }
  int64_t k = pick_step(steps, ns, step, has_step);
  if (k < 0) {
    snprintf(msg, msgn, "no snapshot at step %lld", (long long)step);
    status = 404;
    goto done;
  }
  out->step = (int64_t)steps[k];
  out->time = nt > k ? times[k] : 0.0;
  char name[128];
  snprintf(name, sizeof name, "/fields/step_%08lld/%s", (long long)out->step, field);
  char grp[64];
  snprintf(grp, sizeof grp, "/fields/step_%08lld", (long long)out->step);
  if (H5Lexists(f, grp, H5P_DEFAULT) <= 0 || H5Lexists(f, name, H5P_DEFAULT) <= 0) {
    snprintf(msg, msgn, "field %s is not stored at step %lld", field, (long long)out->step);
    status = 404;
    goto done;
  }
  d = H5Dopen2(f, name, H5P_DEFAULT);
  fsp = H5Dget_space(d);
  hsize_t dims[4] = {0};
  int nd = H5Sget_simple_extent_dims(fsp, dims, NULL);
  if (nd != 3 && !(nd == 4 && dims[3] == 3)) {
    snprintf(msg, msgn, "unexpected shape of %s", name);
    status = 404;
    goto done;
  }
  int ax = axis == 'z' ? 0 : axis == 'y' ? 1 : 2; /* array dim of the cut axis */
  if (index < 0) index = (int64_t)dims[ax] / 2;
  if (index >= (int64_t)dims[ax]) {
    snprintf(msg, msgn, "index %lld out of range 0..%llu for axis %c", (long long)index,
             (unsigned long long)dims[ax] - 1, axis);
    status = 422;
    goto done;
  }
  hsize_t start[4] = {0, 0, 0, 0}, count[4] = {dims[0], dims[1], dims[2], nd == 4 ? 3 : 1};
  start[ax] = (hsize_t)index;
  count[ax] = 1;
  out->rows = ax == 0 ? (int)dims[1] : (int)dims[0];
  out->cols = ax == 2 ? (int)dims[1] : (int)dims[2];
  size_t ncell = (size_t)out->rows * (size_t)out->cols;
  size_t nval = ncell * (nd == 4 ? 3 : 1);
  float *buf = malloc(nval * sizeof(float));
  H5Sselect_hyperslab(fsp, H5S_SELECT_SET, start, NULL, count, NULL);
  msp = H5Screate_simple(nd, count, NULL);
  if (H5Dread(d, H5T_NATIVE_FLOAT, msp, fsp, H5P_DEFAULT, buf) < 0) {
    free(buf);
    snprintf(msg, msgn, "reading %s failed", name);
    status = 503;
    goto done;
  }
  if (nd == 4) {
    float *v = malloc(ncell * sizeof(float));
    for (size_t i = 0; i < ncell; i++) {
      const float *c = buf + 3 * i;
      v[i] = component >= 0
                 ? c[component]
                 : (float)sqrt((double)c[0] * c[0] + (double)c[1] * c[1] + (double)c[2] * c[2]);
    }
    free(buf);
    buf = v;
  }
  out->data = buf;
  out->min = INFINITY;
  out->max = -INFINITY;
  for (size_t i = 0; i < ncell; i++) {
    if (buf[i] < out->min) out->min = buf[i];
    if (buf[i] > out->max) out->max = buf[i];
  }
  if (ncell == 0) out->min = out->max = 0;
done:
  close_all(msp, fsp, d, f);
  free(steps);
  free(times);
  return status;
}

int srv_particles_read(const char *h5path, int64_t step, int has_step, int with_steps, cJSON **out,
                       char *msg, size_t msgn) {
  int status = 0;
  *out = NULL;
  pthread_mutex_lock(&h5_mu);
  hid_t f = open_file(h5path, &status, msg, msgn);
  double *steps = NULL, *times = NULL, *radius = NULL, *pos = NULL;
  hid_t d = -1, fsp = -1, msp = -1;
  if (f < 0) goto done;
  const char *vname = "/particles/colloids/position/value";
  if (H5Lexists(f, "/particles", H5P_DEFAULT) <= 0 ||
      H5Lexists(f, "/particles/colloids", H5P_DEFAULT) <= 0 ||
      H5Lexists(f, "/particles/colloids/position", H5P_DEFAULT) <= 0 ||
      H5Lexists(f, vname, H5P_DEFAULT) <= 0) {
    snprintf(msg, msgn, "result.h5 holds no particles");
    status = 404;
    goto done;
  }
  d = H5Dopen2(f, vname, H5P_DEFAULT);
  fsp = H5Dget_space(d);
  hsize_t dims[3] = {0};
  if (H5Sget_simple_extent_dims(fsp, dims, NULL) != 3 || dims[2] != 3 || dims[0] == 0) {
    snprintf(msg, msgn, "no particle frames");
    status = 404;
    goto done;
  }
  int64_t ns = read_1d(f, "/particles/colloids/position/step", &steps);
  int64_t nt = read_1d(f, "/particles/colloids/position/time", &times);
  int64_t k;
  if (ns > 0) {
    k = pick_step(steps, ns < (int64_t)dims[0] ? ns : (int64_t)dims[0], step, has_step);
  } else {
    k = has_step ? -1 : (int64_t)dims[0] - 1;
  }
  if (k < 0) {
    snprintf(msg, msgn, "no particle frame at step %lld", (long long)step);
    status = 404;
    goto done;
  }
  hsize_t start[3] = {(hsize_t)k, 0, 0}, count[3] = {1, dims[1], 3};
  pos = malloc((dims[1] ? dims[1] : 1) * 3 * sizeof(double));
  H5Sselect_hyperslab(fsp, H5S_SELECT_SET, start, NULL, count, NULL);
  msp = H5Screate_simple(3, count, NULL);
  if (H5Dread(d, H5T_NATIVE_DOUBLE, msp, fsp, H5P_DEFAULT, pos) < 0) {
    snprintf(msg, msgn, "reading particle positions failed");
    status = 503;
    goto done;
  }
  int64_t nr = read_1d(f, "/particles/colloids/radius", &radius);
  double *edges = NULL, *species = NULL;
  int64_t ne = H5Lexists(f, "/particles/colloids/box", H5P_DEFAULT) > 0
                   ? read_1d(f, "/particles/colloids/box/edges", &edges)
                   : -1;
  int64_t nsp = read_1d(f, "/particles/colloids/species", &species);
  cJSON *o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "step", ns > k ? steps[k] : (double)k);
  cJSON_AddNumberToObject(o, "time", nt > k ? times[k] : 0.0);
  cJSON_AddNumberToObject(o, "n", (double)dims[1]);
  cJSON *pa = cJSON_AddArrayToObject(o, "position");
  for (hsize_t i = 0; i < dims[1]; i++)
    cJSON_AddItemToArray(pa, cJSON_CreateDoubleArray(pos + 3 * i, 3));
  cJSON *ra = cJSON_AddArrayToObject(o, "radius");
  for (int64_t i = 0; i < nr && i < (int64_t)dims[1]; i++)
    cJSON_AddItemToArray(ra, cJSON_CreateNumber(radius[i]));
  if (nsp == (int64_t)dims[1])
    cJSON_AddItemToObject(o, "species", cJSON_CreateDoubleArray(species, (int)nsp));
  if (ne == 3) cJSON_AddItemToObject(o, "box", cJSON_CreateDoubleArray(edges, 3));
  if (with_steps && ns > 0) {
    /* every frame's step: particle frames have their own interval, so the
     * snapshot steps are not the list (a client's time slider wants this one) */
    int64_t nf = ns < (int64_t)dims[0] ? ns : (int64_t)dims[0];
    cJSON_AddItemToObject(o, "steps", cJSON_CreateDoubleArray(steps, (int)nf));
  }
  if (nsp > 0) free(species);
  if (ne > 0) free(edges);
  *out = o;
done:
  close_all(msp, fsp, d, f);
  free(steps);
  free(times);
  free(radius);
  free(pos);
  return status;
}

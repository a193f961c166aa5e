/* spflowd: a job's results — observables, log, the file manifest and
 * downloads (Range, ETag), field slices and particle positions. */
#define _DEFAULT_SOURCE
#include <ctype.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "srv.h"

static int job_exists(srv_req *r, enum MHD_Result *ret) {
  const char *id = r->params[0];
  int rc = 1;
  if (srv_valid_id(id)) {
    srv_job j;
    pthread_mutex_lock(&g_srv.lock);
    rc = srv_store_get(id, &j);
    pthread_mutex_unlock(&g_srv.lock);
    if (rc == 0) srv_job_free(&j);
  }
  if (rc != 0) {
    *ret = srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "No such job", id);
    return 0;
  }
  return 1;
}

static void job_path(srv_req *r, const char *name, char *out, size_t n) {
  srv_job_dir(r->params[0], out, n);
  size_t l = strlen(out);
  snprintf(out + l, n - l, "/%s", name);
}

/* ---- observables ------------------------------------------------------------ */

static int split_csv(char *line, char **cols, int max) {
  int n = 0;
  char *p = line;
  while (n < max) {
    cols[n++] = p;
    char *c = strchr(p, ',');
    if (!c) break;
    *c = 0;
    p = c + 1;
  }
  for (int i = 0; i < n; i++) {
    while (*cols[i] == ' ')
      cols[i]++;
    size_t l = strlen(cols[i]);
    while (l > 0 && (cols[i][l - 1] == '\r' || cols[i][l - 1] == ' '))
      cols[i][--l] = 0;
  }
  return n;
}

#define MAXCOLS 512

/* First column named `name`, or -1. */
static int find_col(char **names, int ncols, const char *name) {
  for (int c = 0; c < ncols; c++)
    if (!strcmp(names[c], name)) return c;
  return -1;
}

/* Add column c to the selection once (a name asked twice, or a CSV header
 * that repeats a name, selects its first column once). */
static void select_col(int *sel, int *nsel, int c) {
  for (int k = 0; k < *nsel; k++)
    if (sel[k] == c) return;
  if (*nsel < MAXCOLS) sel[(*nsel)++] = c;
}

enum MHD_Result srv_h_job_observables(srv_req *r) {
  enum MHD_Result ret;
  if (!job_exists(r, &ret)) return ret;
  /* opened beneath the job directory without following symlinks: a planted
   * link cannot make us serve a file from elsewhere */
  char dir[4400];
  srv_job_dir(r->params[0], dir, sizeof dir);
  struct stat st;
  int fd = srv_open_beneath(dir, "observables.csv", &st);
  size_t len = 0;
  char *text = fd >= 0 ? srv_read_fd(fd, (size_t)256 << 20, &len) : NULL;
  if (fd >= 0) close(fd);
  if (!text) text = strdup("");
  /* only complete lines: the engine may be appending */
  char *lastnl = strrchr(text, '\n');
  if (lastnl)
    lastnl[1] = 0;
  else
    text[0] = 0;
  char *save = NULL;
  char *header = strtok_r(text, "\n", &save);
  char *names[MAXCOLS];
  int ncols = header ? split_csv(header, names, MAXCOLS) : 0;
  int sel[MAXCOLS], nsel = 0;
  const char *want = srv_arg(r, "names");
  if (want && want[0]) {
    char wbuf[4096];
    snprintf(wbuf, sizeof wbuf, "%s", want);
    char *s2 = NULL;
    for (char *t = strtok_r(wbuf, ",", &s2); t; t = strtok_r(NULL, ",", &s2)) {
      int c = find_col(names, ncols, t);
      if (c >= 0) select_col(sel, &nsel, c);
    }
  } else {
    for (int c = 0; c < ncols; c++)
      select_col(sel, &nsel, find_col(names, ncols, names[c]));
  }
  int step_col = find_col(names, ncols, "step");
  int64_t since = 0;
  int has_since = 0;
  const char *sa = srv_arg(r, "since_step");
  if (sa) {
    if (srv_parse_int64(sa, &since) != 0) {
      free(text);
      return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad since_step", NULL);
    }
    has_since = 1;
  }
  const char *accept = srv_header(r, "Accept");
  int csv = accept && strstr(accept, "text/csv") != NULL;

  cJSON *columns = cJSON_CreateObject();
  cJSON *arrs[MAXCOLS];
  size_t cap = 4096, olen = 0;
  char *out = csv ? malloc(cap) : NULL;
#define APPEND(s)                                                                                  \
  do {                                                                                             \
    size_t l_ = strlen(s);                                                                         \
    while (olen + l_ + 2 > cap)                                                                    \
      out = realloc(out, cap *= 2);                                                                \
    memcpy(out + olen, s, l_);                                                                     \
    olen += l_;                                                                                    \
  } while (0)
  for (int k = 0; k < nsel; k++) {
    if (csv) {
      if (k) APPEND(",");
      APPEND(names[sel[k]]);
    } else {
      arrs[k] = cJSON_AddArrayToObject(columns, names[sel[k]]);
    }
  }
  if (csv && nsel) APPEND("\n");
  char *line;
  char *cols[MAXCOLS];
  while ((line = strtok_r(NULL, "\n", &save))) {
    int n = split_csv(line, cols, MAXCOLS);
    if (n < ncols) continue;
    if (has_since && step_col >= 0 && strtoll(cols[step_col], NULL, 10) <= since) continue;
    for (int k = 0; k < nsel; k++) {
      if (csv) {
        if (k) APPEND(",");
        APPEND(cols[sel[k]]);
      } else {
        char *end;
        double v = strtod(cols[sel[k]], &end);
        cJSON_AddItemToArray(arrs[k],
                             end == cols[sel[k]] ? cJSON_CreateNull() : cJSON_CreateNumber(v));
      }
    }
    if (csv && nsel) APPEND("\n");
  }
#undef APPEND
  if (csv) {
    cJSON_Delete(columns);
    free(text);
    ret = srv_reply_text(r, MHD_HTTP_OK, "text/csv; charset=utf-8", out, olen);
    free(out);
    return ret;
  }
  cJSON *o = cJSON_CreateObject();
  cJSON *na = cJSON_AddArrayToObject(o, "names");
  for (int k = 0; k < nsel; k++)
    cJSON_AddItemToArray(na, cJSON_CreateString(names[sel[k]]));
  cJSON_AddItemToObject(o, "columns", columns);
  free(text);
  return srv_reply_json(r, MHD_HTTP_OK, o);
}

/* ---- log -------------------------------------------------------------------- */

enum MHD_Result srv_h_job_log(srv_req *r) {
  enum MHD_Result ret;
  if (!job_exists(r, &ret)) return ret;
  int64_t tail = -1;
  const char *ta = srv_arg(r, "tail");
  if (ta && (srv_parse_int64(ta, &tail) != 0 || tail < 0))
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad tail",
                             "tail must be an integer >= 0");
  char dir[4400];
  srv_job_dir(r->params[0], dir, sizeof dir);
  struct stat st;
  int fd = srv_open_beneath(dir, "log.txt", &st);
  if (fd >= 0 && st.st_size == 0) {
    close(fd);
    fd = -1;
  }
  if (fd < 0) fd = srv_open_beneath(dir, "stderr.txt", &st);
  /* the last 16 MiB at most */
  const size_t maxlen = (size_t)16 << 20;
  size_t len = 0;
  char *text = NULL;
  if (fd >= 0) {
    off_t start = st.st_size > (off_t)maxlen ? st.st_size - (off_t)maxlen : 0;
    text = malloc((size_t)(st.st_size - start) + 1);
    ssize_t k = pread(fd, text, (size_t)(st.st_size - start), start);
    len = k > 0 ? (size_t)k : 0;
    text[len] = 0;
  }
  if (fd >= 0) close(fd);
  if (!text) {
    text = strdup("");
    len = 0;
  }
  const char *begin = text;
  if (tail >= 0) {
    const char *p = text + len;
    if (p > text && p[-1] == '\n') p--;
    int64_t lines = 0;
    while (p > text) {
      if (p[-1] == '\n' && ++lines == tail) break;
      p--;
    }
    begin = tail == 0 ? text + len : p;
  }
  ret = srv_reply_text(r, MHD_HTTP_OK, "text/plain; charset=utf-8", begin,
                       len - (size_t)(begin - text));
  free(text);
  return ret;
}

/* ---- files -------------------------------------------------------------------- */

enum MHD_Result srv_h_job_files(srv_req *r) {
  enum MHD_Result ret;
  if (!job_exists(r, &ret)) return ret;
  srv_file *items = NULL;
  int n = 0;
  pthread_mutex_lock(&g_srv.lock);
  srv_store_list_files(r->params[0], &items, &n);
  pthread_mutex_unlock(&g_srv.lock);
  cJSON *o = cJSON_CreateObject();
  cJSON *arr = cJSON_AddArrayToObject(o, "items");
  for (int i = 0; i < n; i++) {
    cJSON *f = cJSON_CreateObject();
    cJSON_AddStringToObject(f, "name", items[i].name);
    cJSON_AddNumberToObject(f, "size", (double)items[i].size);
    cJSON_AddStringToObject(f, "sha256", items[i].sha256);
    cJSON_AddStringToObject(f, "media_type", items[i].media_type);
    if (items[i].step >= 0)
      cJSON_AddNumberToObject(f, "step", (double)items[i].step);
    else
      cJSON_AddNullToObject(f, "step");
    char href[800];
    snprintf(href, sizeof href, "/api/v1/jobs/%s/files/%s", r->params[0], items[i].name);
    cJSON_AddStringToObject(f, "href", href);
    cJSON_AddItemToArray(arr, f);
  }
  free(items);
  return srv_reply_json(r, MHD_HTTP_OK, o);
}

/* Parse "bytes=a-b" | "bytes=a-" | "bytes=-n" for a file of size.
 * Returns 1 with [*off, *off+*len) for one satisfiable range, 0 to send the
 * whole file (no/ignored/multiple ranges), -1 unsatisfiable (416). */
static int parse_range(const char *h, int64_t size, int64_t *off, int64_t *len) {
  if (!h) return 0;
  while (*h == ' ')
    h++;
  if (strncasecmp(h, "bytes=", 6) != 0) return 0;
  h += 6;
  if (strchr(h, ',')) return 0; /* several ranges: the whole file (legal) */
  char a[32] = "", b[32] = "";
  const char *dash = strchr(h, '-');
  if (!dash || dash - h >= 31 || strlen(dash + 1) >= 31) return 0;
  memcpy(a, h, (size_t)(dash - h));
  snprintf(b, sizeof b, "%s", dash + 1);
  for (char *p = a; *p; p++)
    if (!isdigit((unsigned char)*p)) return 0;
  for (char *p = b; *p; p++)
    if (!isdigit((unsigned char)*p)) return 0;
  int64_t va = -1, vb = -1;
  if (a[0] && srv_parse_int64(a, &va) != 0) return 0;
  if (b[0] && srv_parse_int64(b, &vb) != 0) return 0;
  if (va < 0 && vb < 0) return 0;
  if (va < 0) { /* suffix */
    if (vb == 0) return -1;
    if (vb > size) vb = size;
    if (size == 0) return -1;
    *off = size - vb;
    *len = vb;
    return 1;
  }
  if (vb >= 0 && vb < va) return 0; /* invalid syntax: ignore the header */
  if (va >= size) return -1;
  if (vb < 0 || vb >= size) vb = size - 1;
  *off = va;
  *len = vb - va + 1;
  return 1;
}

static int etag_matches(const char *inm, const char *etag) {
  if (!inm) return 0;
  if (strstr(inm, "*")) return 1;
  return strstr(inm, etag) != NULL;
}

enum MHD_Result srv_h_job_file(srv_req *r) {
  enum MHD_Result ret;
  if (!job_exists(r, &ret)) return ret;
  const char *name = r->params[1];
  srv_file f;
  pthread_mutex_lock(&g_srv.lock);
  int rc = srv_store_get_file(r->params[0], name, &f);
  pthread_mutex_unlock(&g_srv.lock);
  if (rc != 0) return srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "No such file", NULL);
  char dir[4400];
  srv_job_dir(r->params[0], dir, sizeof dir);
  struct stat st;
  int fd = srv_open_beneath(dir, f.name, &st);
  if (fd < 0) return srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "No such file", NULL);
  int64_t size = (int64_t)st.st_size;
  if (size != f.size ||
      (int64_t)st.st_mtim.tv_sec * 1000000000 + st.st_mtim.tv_nsec != f.mtime_ns) {
    /* the file changed since it was hashed (a checkpoint is rewritten every
     * checkpoint_every steps): hash the version now open, so the ETag and
     * the manifest describe the bytes served */
    srv_file nf = f;
    if (srv_sha256_fd(fd, nf.sha256, &nf.size, &nf.mtime_ns) != 0) {
      close(fd);
      return srv_reply_problem(r, MHD_HTTP_SERVICE_UNAVAILABLE, "unavailable", "File being written",
                               "the file is changing; retry shortly");
    }
    pthread_mutex_lock(&g_srv.lock);
    srv_store_put_file(r->params[0], &nf);
    pthread_mutex_unlock(&g_srv.lock);
    f = nf;
    size = f.size;
  }
  char etag[80], clen[64];
  snprintf(etag, sizeof etag, "\"%s\"", f.sha256);
  const char *base = strrchr(f.name, '/');
  base = base ? base + 1 : f.name;
  char disp[320];
  snprintf(disp, sizeof disp, "attachment; filename=\"%s\"", base);
  struct MHD_Response *resp;
  unsigned status = MHD_HTTP_OK;
  if (etag_matches(srv_header(r, "If-None-Match"), etag)) {
    close(fd);
    resp = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
    MHD_add_response_header(resp, "ETag", etag);
    return srv_queue(r, MHD_HTTP_NOT_MODIFIED, resp);
  }
  int64_t off = 0, len = size;
  const char *range = srv_header(r, "Range");
  const char *ifr = srv_header(r, "If-Range");
  if (ifr && strcmp(ifr, etag) != 0) range = NULL;
  int pr = parse_range(range, size, &off, &len);
  if (pr < 0) {
    close(fd);
    char cr[64];
    snprintf(cr, sizeof cr, "bytes */%lld", (long long)size);
    /* the same problem body as srv_reply_problem, which cannot add Content-Range */
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "type", "https://spflow.invalid/problems/range-not-satisfiable");
    cJSON_AddStringToObject(o, "title", "Range not satisfiable");
    cJSON_AddNumberToObject(o, "status", 416);
    cJSON_AddStringToObject(o, "detail", cr);
    cJSON_AddStringToObject(o, "instance", r->url);
    cJSON_AddStringToObject(o, "request_id", r->request_id);
    cJSON *e = cJSON_AddObjectToObject(o, "error");
    cJSON_AddStringToObject(e, "code", "range-not-satisfiable");
    cJSON_AddStringToObject(e, "field", "");
    cJSON_AddStringToObject(e, "message", "Range not satisfiable");
    char *body = srv_json_print(o);
    cJSON_Delete(o);
    resp = MHD_create_response_from_buffer(strlen(body), body, MHD_RESPMEM_MUST_FREE);
    MHD_add_response_header(resp, "Content-Type", "application/problem+json");
    MHD_add_response_header(resp, "Content-Range", cr);
    MHD_add_response_header(resp, "Accept-Ranges", "bytes");
    return srv_queue(r, MHD_HTTP_RANGE_NOT_SATISFIABLE, resp);
  }
  if (len == 0) {
    close(fd);
    resp = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
  } else {
    resp = MHD_create_response_from_fd_at_offset64((uint64_t)len, fd, (uint64_t)off);
    if (!resp) close(fd);
  }
  if (!resp) return MHD_NO;
  if (pr == 1) {
    status = MHD_HTTP_PARTIAL_CONTENT;
    char cr[96];
    snprintf(cr, sizeof cr, "bytes %lld-%lld/%lld", (long long)off, (long long)(off + len - 1),
             (long long)size);
    MHD_add_response_header(resp, "Content-Range", cr);
  }
  (void)clen;
  MHD_add_response_header(resp, "Content-Type", f.media_type);
  MHD_add_response_header(resp, "ETag", etag);
  MHD_add_response_header(resp, "Accept-Ranges", "bytes");
  MHD_add_response_header(resp, "Content-Disposition", disp);
  MHD_add_response_header(resp, "Cache-Control", "no-cache");
  return srv_queue(r, status, resp);
}

/* ---- slices and particles --------------------------------------------------------- */

enum MHD_Result srv_h_job_slice(srv_req *r) {
  enum MHD_Result ret;
  if (!job_exists(r, &ret)) return ret;
  const char *field = srv_arg(r, "field");
  const char *axis = srv_arg(r, "axis");
  const char *idx = srv_arg(r, "index");
  const char *stp = srv_arg(r, "step");
  const char *comp = srv_arg(r, "component");
  if (!field) field = "phi";
  if (!axis) axis = "z";
  static const char *fields[] = {"phi",    "u",         "velocity", "pressure",
                                 "charge", "potential", "ion_0",    "ion_1"};
  int fok = 0;
  for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++)
    if (!strcmp(field, fields[i])) fok = 1;
  if (!fok)
    return srv_reply_problem(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "validation", "Bad field",
                             "field must be phi, u, pressure, charge, potential, ion_0 or ion_1");
  if (!strcmp(field, "velocity")) field = "u";
  if (strlen(axis) != 1 || !strchr("xyz", axis[0]))
    return srv_reply_problem(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "validation", "Bad axis",
                             "axis must be x, y or z");
  int64_t index = -1, step = -1;
  if (idx && (srv_parse_int64(idx, &index) != 0 || index < 0))
    return srv_reply_problem(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "validation", "Bad index",
                             "index must be an integer >= 0");
  if (stp && (srv_parse_int64(stp, &step) != 0 || step < 0))
    return srv_reply_problem(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "validation", "Bad step",
                             "step must be an integer >= 0");
  int component = -1; /* magnitude */
  if (comp && strcmp(comp, "mag") != 0) {
    if (strlen(comp) != 1 || comp[0] < '0' || comp[0] > '2')
      return srv_reply_problem(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "validation", "Bad component",
                               "component must be 0, 1, 2 or mag");
    component = comp[0] - '0';
  }
  char path[4500];
  job_path(r, "result.h5", path, sizeof path);
  srv_slice s;
  char msg[256] = "";
  int rc = srv_slice_read(path, field, component, axis[0], index, step, stp != NULL, &s, msg,
                          sizeof msg);
  if (rc != 0) {
    const char *type = rc == 404 ? "not-found" : rc == 503 ? "unavailable" : "validation";
    return srv_reply_problem(r, (unsigned)rc, type, "Slice not available", msg);
  }
  size_t nbytes = (size_t)s.rows * (size_t)s.cols * sizeof(float);
  struct MHD_Response *resp =
      MHD_create_response_from_buffer(nbytes, s.data, MHD_RESPMEM_MUST_FREE);
  char h[64];
  MHD_add_response_header(resp, "Content-Type", "application/octet-stream");
  snprintf(h, sizeof h, "%d,%d", s.rows, s.cols);
  MHD_add_response_header(resp, "X-Shape", h);
  snprintf(h, sizeof h, "%lld", (long long)s.step);
  MHD_add_response_header(resp, "X-Step", h);
  snprintf(h, sizeof h, "%.17g", s.time);
  MHD_add_response_header(resp, "X-Time", h);
  snprintf(h, sizeof h, "%.9g", (double)s.min);
  MHD_add_response_header(resp, "X-Min", h);
  snprintf(h, sizeof h, "%.9g", (double)s.max);
  MHD_add_response_header(resp, "X-Max", h);
  MHD_add_response_header(resp, "X-Field", field);
  MHD_add_response_header(resp, "X-Axis", axis);
  MHD_add_response_header(resp, "Access-Control-Expose-Headers",
                          "X-Shape, X-Step, X-Time, X-Min, X-Max, X-Field, X-Axis");
  return srv_queue(r, MHD_HTTP_OK, resp);
}

enum MHD_Result srv_h_job_particles(srv_req *r) {
  enum MHD_Result ret;
  if (!job_exists(r, &ret)) return ret;
  const char *stp = srv_arg(r, "step");
  const char *lst = srv_arg(r, "steps");
  int64_t step = -1;
  if (stp && (srv_parse_int64(stp, &step) != 0 || step < 0))
    return srv_reply_problem(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "validation", "Bad step",
                             "step must be an integer >= 0");
  if (lst && strcmp(lst, "0") != 0 && strcmp(lst, "1") != 0)
    return srv_reply_problem(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "validation", "Bad steps",
                             "steps must be 0 or 1");
  char path[4500];
  job_path(r, "result.h5", path, sizeof path);
  cJSON *o = NULL;
  char msg[256] = "";
  int rc =
      srv_particles_read(path, step, stp != NULL, lst && !strcmp(lst, "1"), &o, msg, sizeof msg);
  if (rc != 0) {
    const char *type = rc == 404 ? "not-found" : rc == 503 ? "unavailable" : "validation";
    return srv_reply_problem(r, (unsigned)rc, type, "Particles not available", msg);
  }
  return srv_reply_json(r, MHD_HTTP_OK, o);
}

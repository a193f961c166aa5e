/* spflow submit|status|watch|fetch: a thin client of spflowd (libcurl).
 *
 * curl is always enough (see the README); this is convenience.  The data
 * directory is --data DIR, else $SPFLOW_DATA, else ~/spflow-data -- the same
 * default as spflowd and scripts/demo.  The daemon address comes from --url,
 * else $SPFLOW_URL, else DIR/port (the daemon writes it), else
 * http://127.0.0.1:8080; the bearer token from --token, $SPFLOW_TOKEN,
 * --token-file F, else DIR/token.  Job ids may be abbreviated to any unique
 * prefix (resolved against the job list).
 *
 *   spflow submit JOB.json [--priority N] [--dry-run] [--wait]   prints the job id
 *   spflow status [ID] [--json]                                  one job or the list
 *   spflow watch ID                                              live progress (SSE)
 *   spflow fetch ID [NAME...|--all] [-o DIR]                     download + verify sha256
 *
 * Exit status: 0 ok (watch: the job completed), 1 failure (watch: failed or
 * cancelled), 2 usage or an invalid spec (the errors are listed).
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cjson/cJSON.h>
#include <curl/curl.h>
#include <openssl/evp.h>

#include "cli.h"

typedef struct client {
  char url[1024];
  char auth[300];
} client;

typedef struct buf {
  char *data;
  size_t len;
} buf;

static size_t buf_write(char *p, size_t size, size_t n, void *ud) {
  buf *b = ud;
  size_t k = size * n;
  char *nd = realloc(b->data, b->len + k + 1);
  if (!nd) return 0;
  b->data = nd;
  memcpy(b->data + b->len, p, k);
  b->len += k;
  b->data[b->len] = 0;
  return k;
}

static char *read_text(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  buf b = {NULL, 0};
  char chunk[8192];
  size_t k;
  while ((k = fread(chunk, 1, sizeof chunk, f)) > 0)
    buf_write(chunk, 1, k, &b);
  fclose(f);
  if (!b.data) b.data = calloc(1, 1);
  if (len) *len = b.len;
  return b.data;
}

static void strip_ws(char *t) {
  size_t n = strlen(t);
  while (n > 0 && (t[n - 1] == '\n' || t[n - 1] == '\r' || t[n - 1] == ' '))
    t[--n] = 0;
}

static int setup(client *c, int *argc, char **argv) {
  const char *url = getenv("SPFLOW_URL");
  const char *token = getenv("SPFLOW_TOKEN");
  const char *token_file = NULL;
  const char *data = NULL;
  int out = 1;
  for (int i = 1; i < *argc; i++) {
    const char *a = argv[i];
    if (i + 1 < *argc && !strcmp(a, "--url")) {
      url = argv[++i];
    } else if (i + 1 < *argc && !strcmp(a, "--token")) {
      token = argv[++i];
    } else if (i + 1 < *argc && !strcmp(a, "--token-file")) {
      token_file = argv[++i];
    } else if (i + 1 < *argc && !strcmp(a, "--data")) {
      data = argv[++i];
    } else {
      argv[out++] = argv[i];
    }
  }
  *argc = out;
  char dir[4096];
  const char *origin = "--data";
  if (data)
    snprintf(dir, sizeof dir, "%s", data);
  else
    sp_cli_data_dir(dir, sizeof dir, &origin);
  char pf[4200];
  snprintf(c->url, sizeof c->url, "%s", url && url[0] ? url : "http://127.0.0.1:8080");
  if (!url || !url[0]) { /* a local daemon: its port file */
    snprintf(pf, sizeof pf, "%s/port", dir);
    char *port = read_text(pf, NULL);
    if (port && atoi(port) > 0) snprintf(c->url, sizeof c->url, "http://127.0.0.1:%d", atoi(port));
    free(port);
  }
  size_t ul = strlen(c->url);
  while (ul > 0 && c->url[ul - 1] == '/')
    c->url[--ul] = 0;
  char *tok = NULL;
  if (token_file) {
    tok = read_text(token_file, NULL);
    if (!tok) {
      fprintf(stderr, "spflow: cannot read the token from --token-file %s: %s\n", token_file,
              strerror(errno));
      return -1;
    }
  } else if (token && token[0]) {
    tok = strdup(token);
  } else {
    snprintf(pf, sizeof pf, "%s/token", dir);
    tok = read_text(pf, NULL);
    if (!tok) {
      fprintf(stderr,
              "spflow: no token: --token and $SPFLOW_TOKEN are not set, and %s (data directory "
              "from %s) cannot be read: %s\n"
              "  start the daemon with that data directory (spflowd --data %s, or "
              "scripts/demo), or pass --data DIR, --token-file F or --token T\n",
              pf, origin, strerror(errno), dir);
      return -1;
    }
  }
  strip_ws(tok);
  snprintf(c->auth, sizeof c->auth, "Authorization: Bearer %s", tok);
  free(tok);
  return 0;
}

/* One request; the body of the answer in *out.  Returns the HTTP status or
 * -1 (transport error, printed). */
static long request(const client *c, const char *method, const char *path, const char *body,
                    size_t body_len, buf *out) {
  CURL *h = curl_easy_init();
  if (!h) return -1;
  char url[2048];
  snprintf(url, sizeof url, "%s%s", c->url, path);
  struct curl_slist *hdr = NULL;
  if (c->auth[0]) hdr = curl_slist_append(hdr, c->auth);
  if (body) hdr = curl_slist_append(hdr, "Content-Type: application/json");
  hdr = curl_slist_append(hdr, "Expect:");
  curl_easy_setopt(h, CURLOPT_URL, url);
  curl_easy_setopt(h, CURLOPT_HTTPHEADER, hdr);
  curl_easy_setopt(h, CURLOPT_CUSTOMREQUEST, method);
  curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, buf_write);
  curl_easy_setopt(h, CURLOPT_WRITEDATA, out);
  curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT, 10L);
  curl_easy_setopt(h, CURLOPT_TIMEOUT, 120L);
  if (body) {
    curl_easy_setopt(h, CURLOPT_POSTFIELDS, body);
    curl_easy_setopt(h, CURLOPT_POSTFIELDSIZE, (long)body_len);
  }
  CURLcode rc = curl_easy_perform(h);
  long status = -1;
  if (rc == CURLE_OK)
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &status);
  else
    fprintf(stderr, "spflow: %s: %s\n", url, curl_easy_strerror(rc));
  curl_slist_free_all(hdr);
  curl_easy_cleanup(h);
  if (!out->data) out->data = calloc(1, 1);
  return status;
}

/* Print a problem+json answer: title, detail and every validation error. */
static void print_problem(long status, const buf *b) {
  cJSON *p = cJSON_Parse(b->data ? b->data : "");
  cJSON *t = cJSON_GetObjectItemCaseSensitive(p, "title");
  cJSON *d = cJSON_GetObjectItemCaseSensitive(p, "detail");
  fprintf(stderr, "spflow: HTTP %ld%s%s%s%s\n", status, cJSON_IsString(t) ? ": " : "",
          cJSON_IsString(t) ? t->valuestring : "", cJSON_IsString(d) ? " — " : "",
          cJSON_IsString(d) ? d->valuestring : "");
  cJSON *errs = cJSON_GetObjectItemCaseSensitive(p, "errors");
  cJSON *e;
  cJSON_ArrayForEach(e, errs) {
    cJSON *ptr = cJSON_GetObjectItemCaseSensitive(e, "pointer");
    cJSON *det = cJSON_GetObjectItemCaseSensitive(e, "detail");
    fprintf(stderr, "  %s: %s\n",
            cJSON_IsString(ptr) && ptr->valuestring[0] ? ptr->valuestring : "/",
            cJSON_IsString(det) ? det->valuestring : "?");
  }
  cJSON_Delete(p);
}

/* GET path: the body (malloc) on 200, else NULL after printing the problem. */
static char *get_ok(const client *c, const char *path) {
  buf b = {NULL, 0};
  long st = request(c, "GET", path, NULL, 0, &b);
  if (st == 200) return b.data;
  if (st > 0) print_problem(st, &b);
  free(b.data);
  return NULL;
}

static const char *jstr(const cJSON *o, const char *k) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
  return cJSON_IsString(v) ? v->valuestring : NULL;
}

static double jnum(const cJSON *o, const char *k, double dflt) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
  return cJSON_IsNumber(v) ? v->valuedouble : dflt;
}

static void print_job_line(const cJSON *j) {
  const cJSON *p = cJSON_GetObjectItemCaseSensitive(j, "progress");
  const char *err = jstr(j, "error");
  printf("%s  %-11s", jstr(j, "id") ? jstr(j, "id") : "?",
         jstr(j, "state") ? jstr(j, "state") : "?");
  if (cJSON_IsObject(p))
    printf("  step %.0f/%.0f (%.1f%%)", jnum(p, "step", 0), jnum(p, "steps", 0),
           100 * jnum(p, "fraction", 0));
  const char *name = jstr(j, "name");
  if (name && name[0]) printf("  %s", name);
  if (err) printf("  error: %s", err);
  printf("\n");
}

static int is_terminal(const char *s) {
  return s && (!strcmp(s, "completed") || !strcmp(s, "failed") || !strcmp(s, "cancelled") ||
               !strcmp(s, "interrupted"));
}

/* ---- watch (SSE) ---------------------------------------------------------- */

typedef struct watch {
  buf line;
  char event[32];
  char last_id[32];
  char final[16];
  int bar;       /* draw the progress bar of `spflow run` (stderr is a terminal) */
  int bar_drawn; /* the cursor is at the end of a bar line */
} watch;

static void watch_event(watch *w, const char *data) {
  cJSON *d = cJSON_Parse(data);
  if (w->bar_drawn && strcmp(w->event, "progress")) {
    fputc('\n', stderr);
    w->bar_drawn = 0;
  }
  if (!strcmp(w->event, "progress") && w->bar) {
    sp_cli_bar(stderr, jnum(d, "fraction", 0), (long long)jnum(d, "step", 0),
               (long long)jnum(d, "steps", 0), jnum(d, "steps_per_s", 0), jnum(d, "eta_s", -1));
    w->bar_drawn = 1;
  } else if (!strcmp(w->event, "progress")) {
    printf("step %.0f/%.0f  t=%g  %.1f%%  %.1f steps/s  eta %.0fs\n", jnum(d, "step", 0),
           jnum(d, "steps", 0), jnum(d, "time", 0), 100 * jnum(d, "fraction", 0),
           jnum(d, "steps_per_s", 0), jnum(d, "eta_s", 0));
  } else if (!strcmp(w->event, "state")) {
    const char *s = jstr(d, "state");
    const char *e = jstr(d, "error");
    printf("state: %s%s%s\n", s ? s : "?", e ? " — " : "", e ? e : "");
    if (is_terminal(s)) snprintf(w->final, sizeof w->final, "%s", s);
  } else if (!strcmp(w->event, "log")) {
    const char *l = jstr(d, "line");
    if (l) printf("| %s\n", l);
  }
  fflush(stdout);
  cJSON_Delete(d);
}

static size_t watch_write(char *p, size_t size, size_t n, void *ud) {
  watch *w = ud;
  size_t k = size * n;
  for (size_t i = 0; i < k; i++) {
    if (p[i] != '\n') {
      char c = p[i];
      buf_write(&c, 1, 1, &w->line);
      continue;
    }
    char *l = w->line.data ? w->line.data : "";
    if (!strncmp(l, "event: ", 7))
      snprintf(w->event, sizeof w->event, "%s", l + 7);
    else if (!strncmp(l, "id: ", 4))
      snprintf(w->last_id, sizeof w->last_id, "%s", l + 4);
    else if (!strncmp(l, "data: ", 6))
      watch_event(w, l + 6);
    else if (!l[0])
      w->event[0] = 0;
    w->line.len = 0;
    if (w->line.data) w->line.data[0] = 0;
  }
  return k;
}

static int cmd_watch(const client *c, const char *id) {
  watch w;
  memset(&w, 0, sizeof w);
  w.bar = isatty(2);
  for (int attempt = 0; attempt < 100 && !w.final[0]; attempt++) {
    CURL *h = curl_easy_init();
    char url[2048], lei[64];
    snprintf(url, sizeof url, "%s/api/v1/jobs/%s/events", c->url, id);
    struct curl_slist *hdr = NULL;
    if (c->auth[0]) hdr = curl_slist_append(hdr, c->auth);
    hdr = curl_slist_append(hdr, "Accept: text/event-stream");
    if (w.last_id[0]) {
      snprintf(lei, sizeof lei, "Last-Event-ID: %s", w.last_id);
      hdr = curl_slist_append(hdr, lei);
    }
    curl_easy_setopt(h, CURLOPT_URL, url);
    curl_easy_setopt(h, CURLOPT_HTTPHEADER, hdr);
    curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, watch_write);
    curl_easy_setopt(h, CURLOPT_WRITEDATA, &w);
    curl_easy_setopt(h, CURLOPT_CONNECTTIMEOUT, 10L);
    curl_easy_setopt(h, CURLOPT_FAILONERROR, 1L);
    CURLcode rc = curl_easy_perform(h);
    long status = 0;
    curl_easy_getinfo(h, CURLINFO_RESPONSE_CODE, &status);
    curl_slist_free_all(hdr);
    curl_easy_cleanup(h);
    if (rc == CURLE_HTTP_RETURNED_ERROR) {
      if (w.bar_drawn) fputc('\n', stderr);
      fprintf(stderr, "spflow: HTTP %ld watching %s\n", status, id);
      free(w.line.data);
      return 1;
    }
    if (!w.final[0]) {
      struct timespec ts = {1, 0};
      nanosleep(&ts, NULL); /* the daemon restarted or the stream dropped */
    }
  }
  if (w.bar_drawn) fputc('\n', stderr);
  free(w.line.data);
  return !strcmp(w.final, "completed") ? 0 : 1;
}

/* ---- fetch ------------------------------------------------------------------ */

typedef struct dl {
  FILE *f;
  EVP_MD_CTX *md;
} dl;

static size_t dl_write(char *p, size_t size, size_t n, void *ud) {
  dl *d = ud;
  size_t k = size * n;
  EVP_DigestUpdate(d->md, p, k);
  return fwrite(p, 1, k, d->f);
}

static int mkparents(char *path) {
  for (char *p = path + 1; *p; p++) {
    if (*p != '/') continue;
    *p = 0;
    int rc = mkdir(path, 0755);
    *p = '/';
    if (rc != 0 && errno != EEXIST) return -1;
  }
  return 0;
}

static int download(const client *c, const char *id, const cJSON *f, const char *dir) {
  const char *name = jstr(f, "name");
  const char *sha = jstr(f, "sha256");
  if (!name || !sha || name[0] == '/' || strstr(name, "..")) return -1;
  char path[4200], tmp[4300], url[2048];
  snprintf(path, sizeof path, "%s/%s", dir, name);
  snprintf(tmp, sizeof tmp, "%s.part", path);
  if (mkparents(path) != 0) return -1;
  dl d = {fopen(tmp, "wb"), EVP_MD_CTX_new()};
  if (!d.f) {
    fprintf(stderr, "spflow: %s: %s\n", tmp, strerror(errno));
    EVP_MD_CTX_free(d.md);
    return -1;
  }
  EVP_DigestInit_ex(d.md, EVP_sha256(), NULL);
  CURL *h = curl_easy_init();
  snprintf(url, sizeof url, "%s/api/v1/jobs/%s/files/%s", c->url, id, name);
  struct curl_slist *hdr = NULL;
  if (c->auth[0]) hdr = curl_slist_append(hdr, c->auth);
  curl_easy_setopt(h, CURLOPT_URL, url);
  curl_easy_setopt(h, CURLOPT_HTTPHEADER, hdr);
  curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, dl_write);
  curl_easy_setopt(h, CURLOPT_WRITEDATA, &d);
  curl_easy_setopt(h, CURLOPT_FAILONERROR, 1L);
  CURLcode rc = curl_easy_perform(h);
  curl_slist_free_all(hdr);
  curl_easy_cleanup(h);
  int bad = fclose(d.f) != 0 || rc != CURLE_OK;
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int mdlen = 0;
  EVP_DigestFinal_ex(d.md, md, &mdlen);
  EVP_MD_CTX_free(d.md);
  char hex[2 * EVP_MAX_MD_SIZE + 1];
  for (unsigned i = 0; i < mdlen; i++)
    snprintf(hex + 2 * i, 3, "%02x", md[i]);
  if (!bad && strcmp(hex, sha) != 0) {
    fprintf(stderr, "spflow: %s: sha256 mismatch\n", name);
    bad = 1;
  }
  if (bad) {
    if (rc != CURLE_OK) fprintf(stderr, "spflow: %s: %s\n", name, curl_easy_strerror(rc));
    remove(tmp);
    return -1;
  }
  if (rename(tmp, path) != 0) return -1;
  printf("%s  %.0f bytes\n", path, jnum(f, "size", 0));
  return 0;
}

/* ---- fetch --all: one GET /archive, unpacked and checked ------------------------ */

typedef struct untar {
  const char *dir, *id;
  const cJSON *manifest; /* items */
  unsigned char hdr[512];
  int hlen;
  int64_t left, pad; /* data bytes of the current member, then its padding */
  FILE *f;
  EVP_MD_CTX *md;
  char path[4200], name[400];
  const char *sha;
  int files, bad, ended;
} untar;

static int64_t tar_size(const unsigned char *h) {
  if (h[124] & 0x80) { /* base-256 */
    int64_t v = 0;
    for (int i = 1; i < 12; i++)
      v = (v << 8) | h[124 + i];
    return v;
  }
  char oct[13];
  memcpy(oct, h + 124, 12);
  oct[12] = 0;
  return (int64_t)strtoll(oct, NULL, 8);
}

static void untar_finish(untar *u) {
  if (!u->f) return;
  int bad = fclose(u->f) != 0;
  u->f = NULL;
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int mdlen = 0;
  EVP_DigestFinal_ex(u->md, md, &mdlen);
  char hex[2 * EVP_MAX_MD_SIZE + 1];
  for (unsigned i = 0; i < mdlen; i++)
    snprintf(hex + 2 * i, 3, "%02x", md[i]);
  char tmp[4300];
  snprintf(tmp, sizeof tmp, "%s.part", u->path);
  if (bad || !u->sha || strcmp(hex, u->sha)) {
    fprintf(stderr, "spflow: %s: %s\n", u->name,
            bad       ? "write error"
            : !u->sha ? "not in the manifest"
                      : "sha256 mismatch");
    remove(tmp);
    u->bad++;
    return;
  }
  if (rename(tmp, u->path) != 0) {
    u->bad++;
    return;
  }
  printf("%s\n", u->path);
  u->files++;
}

static int untar_header(untar *u) {
  const unsigned char *h = u->hdr;
  int zero = 1;
  for (int i = 0; i < 512 && zero; i++)
    zero = h[i] == 0;
  if (zero) {
    u->ended = 1;
    return 0;
  }
  char full[400], name[101], prefix[156];
  memcpy(name, h, 100);
  name[100] = 0;
  memcpy(prefix, h + 345, 155);
  prefix[155] = 0;
  snprintf(full, sizeof full, "%s%s%s", prefix, prefix[0] ? "/" : "", name);
  u->left = tar_size(h);
  u->pad = (512 - u->left % 512) % 512;
  size_t il = strlen(u->id);
  const char *rel = !strncmp(full, u->id, il) && full[il] == '/' ? full + il + 1 : full;
  if (!rel[0] || rel[0] == '/' || strstr(rel, "..") || h[156] != '0') {
    fprintf(stderr, "spflow: archive member %s refused\n", full);
    return -1;
  }
  snprintf(u->name, sizeof u->name, "%s", rel);
  snprintf(u->path, sizeof u->path, "%s/%s", u->dir, rel);
  u->sha = NULL;
  const cJSON *f;
  cJSON_ArrayForEach(f, u->manifest) {
    if (jstr(f, "name") && !strcmp(jstr(f, "name"), rel)) u->sha = jstr(f, "sha256");
  }
  char tmp[4300];
  snprintf(tmp, sizeof tmp, "%s.part", u->path);
  if (mkparents(u->path) != 0 || !(u->f = fopen(tmp, "wb"))) {
    fprintf(stderr, "spflow: %s: %s\n", tmp, strerror(errno));
    return -1;
  }
  EVP_DigestInit_ex(u->md, EVP_sha256(), NULL);
  if (u->left == 0 && u->pad == 0) untar_finish(u);
  return 0;
}

static size_t untar_write(char *p, size_t size, size_t n, void *ud) {
  untar *u = ud;
  size_t k = size * n, i = 0;
  while (i < k && !u->ended) {
    if (u->left > 0) {
      size_t m = (int64_t)(k - i) < u->left ? k - i : (size_t)u->left;
      EVP_DigestUpdate(u->md, p + i, m);
      if (fwrite(p + i, 1, m, u->f) != m) return 0;
      u->left -= (int64_t)m;
      i += m;
      if (u->left == 0 && u->pad == 0) untar_finish(u);
    } else if (u->pad > 0) {
      size_t m = (int64_t)(k - i) < u->pad ? k - i : (size_t)u->pad;
      u->pad -= (int64_t)m;
      i += m;
      if (u->pad == 0) untar_finish(u);
    } else {
      size_t m = 512 - (size_t)u->hlen < k - i ? 512 - (size_t)u->hlen : k - i;
      memcpy(u->hdr + u->hlen, p + i, m);
      u->hlen += (int)m;
      i += m;
      if (u->hlen == 512) {
        u->hlen = 0;
        if (untar_header(u) != 0) return 0;
      }
    }
  }
  return k;
}

static int fetch_all(const client *c, const char *id, const cJSON *manifest, const char *dir) {
  untar u;
  memset(&u, 0, sizeof u);
  u.dir = dir;
  u.id = id;
  u.manifest = manifest;
  u.md = EVP_MD_CTX_new();
  CURL *h = curl_easy_init();
  char url[2048];
  snprintf(url, sizeof url, "%s/api/v1/jobs/%s/archive", c->url, id);
  struct curl_slist *hdr = NULL;
  if (c->auth[0]) hdr = curl_slist_append(hdr, c->auth);
  curl_easy_setopt(h, CURLOPT_URL, url);
  curl_easy_setopt(h, CURLOPT_HTTPHEADER, hdr);
  curl_easy_setopt(h, CURLOPT_WRITEFUNCTION, untar_write);
  curl_easy_setopt(h, CURLOPT_WRITEDATA, &u);
  curl_easy_setopt(h, CURLOPT_FAILONERROR, 1L);
  CURLcode rc = curl_easy_perform(h);
  curl_slist_free_all(hdr);
  curl_easy_cleanup(h);
  if (u.f) { /* cut short */
    fclose(u.f);
    char tmp[4300];
    snprintf(tmp, sizeof tmp, "%s.part", u.path);
    remove(tmp);
    u.bad++;
  }
  EVP_MD_CTX_free(u.md);
  if (rc != CURLE_OK || !u.ended) {
    fprintf(stderr, "spflow: %s: %s\n", url,
            rc != CURLE_OK ? curl_easy_strerror(rc) : "archive cut short");
    return SP_EXIT_FAILED;
  }
  int expected = cJSON_GetArraySize(manifest);
  fprintf(stderr, "%d of %d files, sha256 checked, in %s\n", u.files, expected, dir);
  return u.bad || u.files != expected ? SP_EXIT_FAILED : SP_EXIT_OK;
}

static int cmd_fetch(const client *c, int argc, char **argv) {
  const char *id = NULL, *dir = NULL;
  const char *names[256];
  int nn = 0, all = 0;
  for (int i = 1; i < argc; i++) {
    if ((!strcmp(argv[i], "-o") || !strcmp(argv[i], "--out")) && i + 1 < argc)
      dir = argv[++i];
    else if (!strcmp(argv[i], "--all"))
      all = 1;
    else if (!id)
      id = argv[i];
    else if (nn < 256)
      names[nn++] = argv[i];
  }
  if (!id || (all && nn)) {
    fprintf(stderr, "usage: spflow fetch ID [NAME...|--all] [-o DIR]   (spflow fetch --help)\n");
    return SP_EXIT_USAGE;
  }
  if (!dir) dir = id;
  char path[600];
  snprintf(path, sizeof path, "/api/v1/jobs/%s/files", id);
  char *text = get_ok(c, path);
  if (!text) return SP_EXIT_FAILED;
  cJSON *m = cJSON_Parse(text);
  free(text);
  mkdir(dir, 0755);
  int rc = 0, got = 0;
  if (all) {
    rc = fetch_all(c, id, cJSON_GetObjectItemCaseSensitive(m, "items"), dir);
    cJSON_Delete(m);
    return rc;
  }
  const cJSON *f;
  cJSON_ArrayForEach(f, cJSON_GetObjectItemCaseSensitive(m, "items")) {
    const char *name = jstr(f, "name");
    int want = nn == 0;
    for (int i = 0; i < nn; i++)
      if (name && !strcmp(names[i], name)) want = 1;
    if (!want) continue;
    got++;
    if (download(c, id, f, dir) != 0) rc = SP_EXIT_FAILED;
  }
  cJSON_Delete(m);
  if (nn > 0 && got < nn) {
    fprintf(stderr, "spflow: some names are not in the manifest\n");
    rc = SP_EXIT_FAILED;
  }
  return rc;
}

/* ---- submit / status ------------------------------------------------------------ */

static int cmd_submit(const client *c, int argc, char **argv) {
  const char *file = NULL;
  int dry = 0, wait = 0;
  char query[64] = "";
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--priority") && i + 1 < argc)
      snprintf(query, sizeof query, "?priority=%d", atoi(argv[++i]));
    else if (!strcmp(argv[i], "--dry-run"))
      dry = 1;
    else if (!strcmp(argv[i], "--wait"))
      wait = 1;
    else if (!file)
      file = argv[i];
  }
  if (!file) {
    fprintf(stderr, "usage: spflow submit JOB.json [--priority N] [--dry-run] [--wait]\n");
    return SP_EXIT_USAGE;
  }
  size_t len;
  char *body = read_text(file, &len);
  if (!body) {
    fprintf(stderr, "spflow: %s: %s\n", file, strerror(errno));
    return SP_EXIT_USAGE;
  }
  char path[128];
  snprintf(path, sizeof path, "/api/v1/jobs%s%s", query,
           dry ? (query[0] ? "&dry_run=1" : "?dry_run=1") : "");
  buf b = {NULL, 0};
  long st = request(c, "POST", path, body, len, &b);
  free(body);
  int rc = SP_EXIT_OK;
  if (st == 201 || st == 200) {
    cJSON *j = cJSON_Parse(b.data);
    if (dry)
      printf("%s: valid\n", file);
    else
      printf("%s\n", jstr(j, "id") ? jstr(j, "id") : "?");
    fflush(stdout);
    if (wait && !dry && jstr(j, "id")) rc = cmd_watch(c, jstr(j, "id"));
    cJSON_Delete(j);
  } else {
    if (st > 0) print_problem(st, &b);
    rc = st == 422 || st == 400 ? SP_EXIT_USAGE : SP_EXIT_FAILED;
  }
  free(b.data);
  return rc;
}

static int cmd_status(const client *c, int argc, char **argv) {
  const char *id = NULL;
  int as_json = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--json"))
      as_json = 1;
    else if (!id)
      id = argv[i];
  }
  char path[256];
  if (id)
    snprintf(path, sizeof path, "/api/v1/jobs/%s", id);
  else
    snprintf(path, sizeof path, "/api/v1/jobs?limit=200");
  buf b = {get_ok(c, path), 0};
  if (!b.data) return SP_EXIT_FAILED;
  if (as_json) {
    printf("%s\n", b.data);
  } else {
    cJSON *j = cJSON_Parse(b.data);
    if (id) {
      print_job_line(j);
    } else {
      const cJSON *it;
      cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(j, "items")) print_job_line(it);
    }
    cJSON_Delete(j);
  }
  free(b.data);
  return SP_EXIT_OK;
}

/* ---- job id prefixes ------------------------------------------------------------- */

/* A full id (26 characters) is used as given; anything shorter is matched
 * (case-insensitively: ULIDs are upper case) against the ids of every job. */
static int resolve_id(const client *c, const char *in, char *out, size_t n) {
  if (strlen(in) == 26) {
    snprintf(out, n, "%s", in);
    return 0;
  }
  if (!in[0] || strlen(in) > 26 || strchr(in, '/') || strchr(in, '?') || strchr(in, '&')) {
    fprintf(stderr, "spflow: '%s' is not a job id\n", in);
    return -1;
  }
  char cursor[64] = "", path[256], first[32] = "";
  int matches = 0;
  do {
    snprintf(path, sizeof path, "/api/v1/jobs?limit=200%s%s", cursor[0] ? "&cursor=" : "", cursor);
    char *text = get_ok(c, path);
    if (!text) return -1;
    cJSON *j = cJSON_Parse(text);
    free(text);
    const cJSON *it;
    cJSON_ArrayForEach(it, cJSON_GetObjectItemCaseSensitive(j, "items")) {
      const char *id = jstr(it, "id");
      if (!id || strncasecmp(id, in, strlen(in))) continue;
      if (matches == 0) snprintf(first, sizeof first, "%s", id);
      if (matches == 1) fprintf(stderr, "spflow: job id '%s' is ambiguous: %s", in, first);
      if (matches >= 1) fprintf(stderr, ", %s", id);
      matches++;
    }
    const char *next = jstr(j, "next_cursor");
    snprintf(cursor, sizeof cursor, "%s", next ? next : "");
    cJSON_Delete(j);
  } while (cursor[0]);
  if (matches > 1) {
    fprintf(stderr, " (give more characters)\n");
    return -1;
  }
  if (matches == 0) {
    fprintf(stderr, "spflow: no job id starts with '%s' (spflow status lists them)\n", in);
    return -1;
  }
  snprintf(out, n, "%s", first);
  return 0;
}

/* ---- help ------------------------------------------------------------------------ */

static const char client_common[] =
    "\n"
    "daemon options (every client command):\n"
    "  --data DIR         data directory of the daemon: token from DIR/token, port from\n"
    "                     DIR/port (default $SPFLOW_DATA, else ~/spflow-data)\n"
    "  --url URL          daemon address (default $SPFLOW_URL, else from DIR/port,\n"
    "                     else http://127.0.0.1:8080)\n"
    "  --token T          bearer token (default $SPFLOW_TOKEN, else DIR/token)\n"
    "  --token-file F     read the token from F\n"
    "  -h, --help         this text (contacts nothing)\n"
    "\n"
    "environment: SPFLOW_DATA, SPFLOW_URL, SPFLOW_TOKEN (as above)\n";

static int client_help(const char *cmd) {
  if (!strcmp(cmd, "submit"))
    fputs("usage: spflow submit JOB.json [--priority N] [--dry-run] [--wait]\n"
          "Submit a job document to spflowd and print the job's id.\n"
          "\n"
          "options:\n"
          "  --priority N       -100..100, higher runs sooner (default 0)\n"
          "  --dry-run          only validate with the daemon (every error is listed)\n"
          "  --wait             then follow it like spflow watch\n",
          stdout);
  else if (!strcmp(cmd, "status"))
    fputs("usage: spflow status [ID] [--json]\n"
          "One job's state and progress, or (without ID) every job, newest first.\n"
          "ID may be abbreviated to any unique prefix.\n"
          "\n"
          "options:\n"
          "  --json             the daemon's JSON as it is\n",
          stdout);
  else if (!strcmp(cmd, "watch"))
    fputs("usage: spflow watch ID\n"
          "Follow a job until it ends: the progress bar of spflow run on a terminal (else one\n"
          "line per progress event), state changes and log lines.  ID may be abbreviated to\n"
          "any unique prefix.  Exit status 0 when the job completed, else 1.\n",
          stdout);
  else if (!strcmp(cmd, "fetch"))
    fputs("usage: spflow fetch ID [NAME...|--all] [-o DIR]\n"
          "Download a job's files (all of them, or the NAMEs of its manifest) into DIR\n"
          "(default: the job id) and check each against the manifest's sha256.\n"
          "ID may be abbreviated to any unique prefix.\n"
          "\n"
          "options:\n"
          "  --all              every file in one request (GET .../archive, a tar stream\n"
          "                     unpacked on the fly), each checked against the manifest\n"
          "  -o, --out DIR      destination directory\n",
          stdout);
  fputs(client_common, stdout);
  return SP_EXIT_OK;
}

int sp_cli_client(const char *cmd, int argc, char **argv) {
  if (sp_cli_wants_help(argc, argv)) return client_help(cmd);
  client c;
  if (setup(&c, &argc, argv) != 0) return SP_EXIT_USAGE;
  curl_global_init(CURL_GLOBAL_DEFAULT);
  int rc;
  char id[64];
  /* status, watch and fetch take an (abbreviated) id first */
  int id_arg = 0;
  if (strcmp(cmd, "submit"))
    for (int i = 1; i < argc && !id_arg; i++) {
      if (!strcmp(argv[i], "-o") || !strcmp(argv[i], "--out"))
        i++;
      else if (argv[i][0] != '-')
        id_arg = i;
    }
  if (id_arg && resolve_id(&c, argv[id_arg], id, sizeof id) != 0) {
    rc = SP_EXIT_FAILED;
  } else {
    if (id_arg) argv[id_arg] = id;
    if (!strcmp(cmd, "submit")) {
      rc = cmd_submit(&c, argc, argv);
    } else if (!strcmp(cmd, "status")) {
      rc = cmd_status(&c, argc, argv);
    } else if (!strcmp(cmd, "watch")) {
      if (!id_arg) {
        fprintf(stderr, "usage: spflow watch ID   (spflow watch --help)\n");
        rc = SP_EXIT_USAGE;
      } else {
        rc = cmd_watch(&c, id);
      }
    } else if (!strcmp(cmd, "fetch")) {
      rc = cmd_fetch(&c, argc, argv);
    } else {
      fprintf(stderr, "spflow: unknown client command %s\n", cmd);
      rc = SP_EXIT_USAGE;
    }
  }
  curl_global_cleanup();
  return rc;
}

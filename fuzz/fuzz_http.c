/* libFuzzer harness: spflowd's HTTP request handling, in process.
 *
 * The input is one raw HTTP/1.1 request (request line, headers, blank line,
 * body).  It is split the way libmicrohttpd splits it (headers, cookies,
 * percent-decoded URL and query arguments) and driven through the daemon's
 * own access handler -- first call, the body in chunks, the final call, the
 * completion callback -- against a real store (SQLite in a temporary data
 * directory), the real routes, auth, limits and event ring.  Only the
 * connection side of libmicrohttpd is replaced: the calls that read the
 * request (MHD_lookup_connection_value, MHD_get_connection_values,
 * MHD_get_connection_info) and MHD_queue_response; responses are built and
 * destroyed by the real library.  No engine is started (no scheduler).
 *
 * Checked beyond the sanitizers: at most one response per request, and its
 * status is one the API documents.
 *
 *   scripts/fuzz http [seconds]      (corpus: fuzz/corpus/http; FUZZ_HTTP_LOG=1
 *                                    shows the daemon's log lines)
 */
#define _DEFAULT_SOURCE
#include <ctype.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "srv.h"

srv g_srv;

#define FUZZ_TOKEN "fuzz-token-0123456789abcdef"
#define MAXKV 64

typedef struct kv {
  enum MHD_ValueKind kind;
  char *key, *value;
} kv;

struct MHD_Connection {
  kv v[MAXKV];
  int n;
  void *socket_context;
  int queued;
  unsigned status;
};

static void add_kv(struct MHD_Connection *c, enum MHD_ValueKind kind, const char *k, size_t kl,
                   const char *v, size_t vl) {
  if (c->n >= MAXKV) return;
  kv *e = &c->v[c->n++];
  e->kind = kind;
  e->key = strndup(k, kl);
  e->value = strndup(v, vl);
}

/* ---- the faked connection side of libmicrohttpd -------------------------------- */

const char *MHD_lookup_connection_value(struct MHD_Connection *c, enum MHD_ValueKind kind,
                                        const char *key) {
  for (int i = 0; i < c->n; i++)
    if ((c->v[i].kind & kind) && key && !strcasecmp(c->v[i].key, key)) return c->v[i].value;
  return NULL;
}

int MHD_get_connection_values(struct MHD_Connection *c, enum MHD_ValueKind kind,
                              MHD_KeyValueIterator it, void *cls) {
  int n = 0;
  for (int i = 0; i < c->n; i++)
    if (c->v[i].kind & kind) {
      n++;
      if (it && it(cls, c->v[i].kind, c->v[i].key, c->v[i].value) != MHD_YES) break;
    }
  return n;
}

const union MHD_ConnectionInfo *MHD_get_connection_info(struct MHD_Connection *c,
                                                        enum MHD_ConnectionInfoType t, ...) {
  static _Thread_local union MHD_ConnectionInfo info;
  memset(&info, 0, sizeof info);
  if (t == MHD_CONNECTION_INFO_CONNECTION_FD)
    info.connect_fd = -1;
  else if (t == MHD_CONNECTION_INFO_SOCKET_CONTEXT)
    info.socket_context = c->socket_context;
  else
    return NULL;
  return &info;
}

static int documented(unsigned s) {
  static const unsigned ok[] = {200, 201, 202, 204, 206, 304, 400, 401, 403, 404,
                                405, 409, 413, 415, 416, 421, 422, 501, 503, 507};
  for (size_t i = 0; i < sizeof ok / sizeof ok[0]; i++)
    if (s == ok[i]) return 1;
  return 0;
}

enum MHD_Result MHD_queue_response(struct MHD_Connection *c, unsigned int status,
                                   struct MHD_Response *resp) {
  if (c->queued || !resp || !documented(status)) {
    fprintf(stderr, "fuzz_http: %s (status %u)\n",
            c->queued ? "second response for one request" : "undocumented status", status);
    abort();
  }
  c->queued = 1;
  c->status = status;
  return MHD_YES;
}

/* ---- one-time set-up: a data directory, the store, the event ring ---------- */

static char data_dir[64];

static void cleanup(void) {
  srv_store_close();
  srv_rmtree(data_dir);
}

static void setup(void) {
  g_srv.quiet = !getenv("FUZZ_HTTP_LOG");
  snprintf(data_dir, sizeof data_dir, "/tmp/spflowd-fuzz-XXXXXX");
  if (!mkdtemp(data_dir)) abort();
  srv_config *c = &g_srv.cfg;
  srv_config_defaults(c);
  snprintf(c->data_dir, sizeof c->data_dir, "%s", data_dir);
  snprintf(c->engine, sizeof c->engine, "/bin/false");
  snprintf(c->examples_dir, sizeof c->examples_dir, "%s/examples", SP_SOURCE_DIR);
  snprintf(c->web_dir, sizeof c->web_dir, "%s/web", SP_SOURCE_DIR);
  c->max_queued = 16; /* nothing runs: the queue fills, then submits are 503 */
  c->max_grid_points = 1 << 20;
  c->max_particles = 1000;
  c->disk_quota = 1 << 20;
  c->min_free = 0;
  snprintf(g_srv.token, sizeof g_srv.token, "%s", FUZZ_TOKEN);
  srv_sha256_hex(g_srv.token, strlen(g_srv.token), g_srv.token_hash);
  snprintf(g_srv.jobs_dir, sizeof g_srv.jobs_dir, "%s/jobs", data_dir);
  srv_mkdirs(g_srv.jobs_dir, 0700);
  pthread_mutex_init(&g_srv.lock, NULL);
  pthread_cond_init(&g_srv.sched_cv, NULL);
  srv_events_init();
  char db[200];
  snprintf(db, sizeof db, "%s/jobs.db", data_dir);
  if (srv_store_open(db) != 0) abort();
  atexit(cleanup);
}

/* ---- the request parser (what libmicrohttpd hands the handler) ------------- */

static size_t pct_decode(char *s) {
  char *o = s;
  for (char *p = s; *p; p++) {
    if (*p == '%' && isxdigit((unsigned char)p[1]) && isxdigit((unsigned char)p[2])) {
      char h[3] = {p[1], p[2], 0};
      *o++ = (char)strtol(h, NULL, 16);
      p += 2;
    } else {
      *o++ = *p == '+' ? ' ' : *p;
    }
  }
  *o = 0;
  return (size_t)(o - s);
}

static void parse_query(struct MHD_Connection *c, char *q) {
  for (char *save = NULL, *t = strtok_r(q, "&", &save); t; t = strtok_r(NULL, "&", &save)) {
    char *eq = strchr(t, '=');
    if (eq) *eq = 0;
    pct_decode(t);
    const char *v = "";
    if (eq) {
      pct_decode(eq + 1);
      v = eq + 1;
    }
    add_kv(c, MHD_GET_ARGUMENT_KIND, t, strlen(t), v, strlen(v));
  }
}

static void parse_cookies(struct MHD_Connection *c, const char *h) {
  while (*h) {
    while (*h == ' ' || *h == ';')
      h++;
    const char *eq = strchr(h, '=');
    const char *end = strchr(h, ';');
    if (!end) end = h + strlen(h);
    if (!eq || eq > end) break;
    add_kv(c, MHD_COOKIE_KIND, h, (size_t)(eq - h), eq + 1, (size_t)(end - eq - 1));
    h = end;
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  static int ready;
  if (!ready) {
    setup();
    ready = 1;
  }
  if (size > 256 * 1024) return 0;
  char *in = malloc(size + 1);
  memcpy(in, data, size);
  in[size] = 0;
  const char *hend = strstr(in, "\r\n\r\n");
  const char *body = hend ? hend + 4 : in + size;
  size_t body_len = (size_t)(in + size - body);
  char *head = strndup(in, hend ? (size_t)(hend - in) : strlen(in));
  struct MHD_Connection c;
  memset(&c, 0, sizeof c);
  char *save = NULL;
  char *line = strtok_r(head, "\r\n", &save);
  char method[16] = "GET", url[4096] = "/";
  if (line) {
    char *sp1 = strchr(line, ' ');
    char *sp2 = sp1 ? strchr(sp1 + 1, ' ') : NULL;
    if (sp1 && sp2 && (size_t)(sp1 - line) < sizeof method &&
        (size_t)(sp2 - sp1 - 1) < sizeof url) {
      memcpy(method, line, (size_t)(sp1 - line));
      method[sp1 - line] = 0;
      memcpy(url, sp1 + 1, (size_t)(sp2 - sp1 - 1));
      url[sp2 - sp1 - 1] = 0;
    }
  }
  char *q = strchr(url, '?');
  if (q) {
    *q = 0;
    parse_query(&c, q + 1);
  }
  pct_decode(url);
  while (line && (line = strtok_r(NULL, "\r\n", &save))) {
    char *colon = strchr(line, ':');
    if (!colon) continue;
    char *v = colon + 1;
    while (*v == ' ')
      v++;
    add_kv(&c, MHD_HEADER_KIND, line, (size_t)(colon - line), v, strlen(v));
    if (!strncasecmp(line, "Cookie:", 7)) parse_cookies(&c, v);
  }
  void *sctx = NULL;
  srv_conn_notify(NULL, &c, &sctx, MHD_CONNECTION_NOTIFY_STARTED);
  c.socket_context = sctx;
  void *con_cls = NULL;
  size_t zero = 0;
  enum MHD_Result r = srv_http_access(NULL, &c, url, method, "HTTP/1.1", NULL, &zero, &con_cls);
  /* the body in chunks of up to 1000 bytes, as the network delivers it */
  for (size_t off = 0; r == MHD_YES && off < body_len;) {
    size_t n = body_len - off > 1000 ? 1000 : body_len - off;
    size_t left = n;
    r = srv_http_access(NULL, &c, url, method, "HTTP/1.1", body + off, &left, &con_cls);
    off += n;
  }
  if (r == MHD_YES && !c.queued) {
    zero = 0;
    r = srv_http_access(NULL, &c, url, method, "HTTP/1.1", NULL, &zero, &con_cls);
  }
  srv_http_completed(NULL, &c, &con_cls, MHD_REQUEST_TERMINATED_COMPLETED_OK);
  srv_conn_notify(NULL, &c, &sctx, MHD_CONNECTION_NOTIFY_CLOSED);
  for (int i = 0; i < c.n; i++) {
    free(c.v[i].key);
    free(c.v[i].value);
  }
  free(head);
  free(in);
  return 0;
}

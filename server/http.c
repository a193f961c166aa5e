/* spflowd: libmicrohttpd setup, the route table, authentication and the
 * request lifecycle.
 *
 * Thread per connection (MHD_USE_THREAD_PER_CONNECTION with poll): handlers
 * may block -- SQLite commits with synchronous=FULL, HDF5 reads under one
 * mutex, SSE readers waiting on the event ring -- and with one thread per
 * connection a slow handler delays only its own client.  In a thread pool
 * (epoll + suspend/resume) one slow HDF5 read would stall every connection
 * assigned to that pool thread, and suspended streams would still count
 * against libmicrohttpd's connection limits.  The price is a thread per
 * open connection (1 MiB of virtual stack, little of it touched), which is
 * fine for the few hundred connections a loopback daemon sees; conn.c keeps
 * the event streams and the requests in separate budgets and gives every
 * request a deadline.
 *
 * Lifecycle of a request (libmicrohttpd 0.9.75 contract):
 *   1st call  (*con_cls == NULL): header sanity (one Host, one
 *             Content-Length), Host check, route, auth (bearer or session
 *             cookie; a cookie-authenticated unsafe method must be
 *             same-origin), Content-Type and Content-Length checks; an error
 *             is answered at once (MHD then drops the body and closes the
 *             connection).
 *   body      appended into our own buffer, capped at --max-body.
 *   last call (*upload_data_size == 0): the handler runs and queues a reply.
 *   completed (MHD_OPTION_NOTIFY_COMPLETED): the request state is freed.
 */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "srv.h"

typedef struct route {
  const char *method;
  const char *pattern; /* segments; "{x}" one segment, "{*x}" the rest */
  srv_handler handler;
  int auth; /* needs the token or the session cookie */
  int body; /* 1 JSON body required, 2 JSON body optional, 0 body ignored */
} route;

static const route routes[] = {
    {"GET", "/api/v1/health", srv_h_health, 0, 0},
    {"GET", "/api/v1/openapi.json", srv_h_openapi, 0, 0},
    {"GET", "/api/v1/info", srv_h_info, 1, 0},
    {"GET", "/api/v1/schema/job", srv_h_schema, 1, 0},
    {"GET", "/api/v1/examples", srv_h_examples, 1, 0},
    {"POST", "/api/v1/session", srv_h_session_post, 1, 0},
    {"DELETE", "/api/v1/session", srv_h_session_delete, 0, 0},
    {"POST", "/api/v1/jobs", srv_h_jobs_post, 1, 1},
    {"GET", "/api/v1/jobs", srv_h_jobs_list, 1, 0},
    {"GET", "/api/v1/jobs/{id}", srv_h_job_get, 1, 0},
    {"DELETE", "/api/v1/jobs/{id}", srv_h_job_delete, 1, 0},
    {"POST", "/api/v1/jobs/{id}/cancel", srv_h_job_cancel, 1, 0},
    {"POST", "/api/v1/jobs/{id}/resume", srv_h_job_resume, 1, 2},
    {"GET", "/api/v1/jobs/{id}/events", srv_h_job_events, 1, 0},
    {"GET", "/api/v1/jobs/{id}/observables", srv_h_job_observables, 1, 0},
    {"GET", "/api/v1/jobs/{id}/log", srv_h_job_log, 1, 0},
    {"GET", "/api/v1/jobs/{id}/files", srv_h_job_files, 1, 0},
    {"GET", "/api/v1/jobs/{id}/archive", srv_h_job_archive, 1, 0},
    {"GET", "/api/v1/jobs/{id}/files/{*name}", srv_h_job_file, 1, 0},
    {"GET", "/api/v1/jobs/{id}/slice", srv_h_job_slice, 1, 0},
    {"GET", "/api/v1/jobs/{id}/particles", srv_h_job_particles, 1, 0},
    {"GET", "/api/v1/events", srv_h_events, 1, 0},
    {"GET", "/", srv_h_static, 0, 0},
    {"GET", "/{*path}", srv_h_static, 0, 0},
};
#define NROUTES ((int)(sizeof routes / sizeof routes[0]))

/* ---- route matching ----------------------------------------------------- */

/* Split a path into segments; rejects empty, "." and ".." segments (MHD has
 * already percent-decoded the URL, so "%2e%2e" arrives here as ".."). */
static int split(const char *url, char segs[][512], int max) {
  if (url[0] != '/') return -1;
  if (!strcmp(url, "/")) return 0;
  int n = 0;
  const char *p = url + 1;
  for (;;) {
    const char *slash = strchr(p, '/');
    size_t len = slash ? (size_t)(slash - p) : strlen(p);
    if (len == 0 && !slash && n > 0) break; /* one trailing slash: "/ui/" */
    if (len == 0 || len >= 512 || n >= max) return -1;
    memcpy(segs[n], p, len);
    segs[n][len] = 0;
    if (!strcmp(segs[n], ".") || !strcmp(segs[n], "..") || memchr(segs[n], '\\', len)) return -1;
    n++;
    if (!slash) break;
    p = slash + 1;
  }
  return n;
}

static int match(const char *pattern, char segs[][512], int nsegs, srv_req *r) {
  char pat[16][512];
  int np = split(pattern, pat, 16);
  int api = nsegs > 0 && !strcmp(segs[0], "api");
  r->nparams = 0;
  if (np == 0) return nsegs == 0;
  for (int i = 0; i < np; i++) {
    if (!strncmp(pat[i], "{*", 2)) {
      if (i >= nsegs) return 0;
      if (i == 0 && api) return 0; /* the static catch-all never serves /api */
      char *dst = r->params[r->nparams++];
      dst[0] = 0;
      size_t off = 0;
      for (int k = i; k < nsegs; k++) {
        size_t len = strlen(segs[k]);
        if (off + len + 2 >= sizeof r->params[0]) return 0;
        if (k > i) dst[off++] = '/';
        memcpy(dst + off, segs[k], len + 1);
        off += len;
      }
      return 1;
    }
    if (i >= nsegs) return 0;
    if (pat[i][0] == '{') {
      if (r->nparams >= 3) return 0;
      memcpy(r->params[r->nparams++], segs[i], strlen(segs[i]) + 1); /* both 512 */
    } else if (strcmp(pat[i], segs[i]) != 0) {
      return 0;
    }
  }
  return np == nsegs;
}

/* Returns the route index, -1 no path matched (404), -2 path matched but
 * not the method (405; allow filled). */
static int find_route(srv_req *r, char *allow, size_t allown) {
  char segs[64][512];
  int n = split(r->url, segs, 64);
  if (n < 0) return -1;
  int path_ok = 0;
  allow[0] = 0;
  const char *m = r->head ? "GET" : r->method;
  for (int i = 0; i < NROUTES; i++) {
    if (!match(routes[i].pattern, segs, n, r)) continue;
    if (!strcmp(routes[i].method, m)) return i;
    path_ok = 1;
    if (!strstr(allow, routes[i].method)) {
      size_t l = strlen(allow);
      snprintf(allow + l, allown - l, "%s%s", l ? ", " : "", routes[i].method);
      if (!strcmp(routes[i].method, "GET")) {
        l = strlen(allow);
        snprintf(allow + l, allown - l, ", HEAD");
      }
    }
  }
  return path_ok ? -2 : -1;
}

/* ---- replies --------------------------------------------------------------- */

const char *srv_header(srv_req *r, const char *name) {
  return MHD_lookup_connection_value(r->conn, MHD_HEADER_KIND, name);
}

const char *srv_arg(srv_req *r, const char *name) {
  return MHD_lookup_connection_value(r->conn, MHD_GET_ARGUMENT_KIND, name);
}

enum MHD_Result srv_queue(srv_req *r, unsigned status, struct MHD_Response *resp) {
  if (!resp) return MHD_NO;
  MHD_add_response_header(resp, "X-Request-Id", r->request_id);
  MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
  MHD_add_response_header(resp, "Referrer-Policy", "no-referrer");
  if (!strncmp(r->url, "/api/", 5) && !MHD_get_response_header(resp, "Cache-Control"))
    MHD_add_response_header(resp, "Cache-Control", "no-store");
  srv_conn_request_read(r->conn);
  enum MHD_Result ret = MHD_queue_response(r->conn, status, resp);
  MHD_destroy_response(resp);
  r->replied = 1;
  if (status >= 400 || (strcmp(r->method, "GET") && strcmp(r->method, "HEAD")))
    srv_log("%s %s %u", r->method, r->url, status);
  return ret;
}

enum MHD_Result srv_reply_text(srv_req *r, unsigned status, const char *ctype, const char *text,
                               size_t len) {
  struct MHD_Response *resp =
      MHD_create_response_from_buffer(len, (void *)text, MHD_RESPMEM_MUST_COPY);
  if (!resp) return MHD_NO;
  MHD_add_response_header(resp, "Content-Type", ctype);
  return srv_queue(r, status, resp);
}

enum MHD_Result srv_reply_json(srv_req *r, unsigned status, cJSON *body) {
  char *s = srv_json_print(body);
  cJSON_Delete(body);
  if (!s) return MHD_NO;
  struct MHD_Response *resp = MHD_create_response_from_buffer(strlen(s), s, MHD_RESPMEM_MUST_FREE);
  if (!resp) {
    free(s);
    return MHD_NO;
  }
  MHD_add_response_header(resp, "Content-Type", "application/json; charset=utf-8");
  return srv_queue(r, status, resp);
}

static cJSON *problem(srv_req *r, unsigned status, const char *type, const char *title,
                      const char *detail) {
  cJSON *o = cJSON_CreateObject();
  char t[128];
  snprintf(t, sizeof t, "https://spflow.invalid/problems/%s", type);
  cJSON_AddStringToObject(o, "type", t);
  cJSON_AddStringToObject(o, "title", title);
  cJSON_AddNumberToObject(o, "status", status);
  if (detail) cJSON_AddStringToObject(o, "detail", detail);
  cJSON_AddStringToObject(o, "instance", r->url);
  cJSON_AddStringToObject(o, "request_id", r->request_id);
  return o;
}

static enum MHD_Result reply_problem_obj(srv_req *r, unsigned status, cJSON *o, const char *header,
                                         const char *value) {
  /* style.md rule 29's {"error":{code, field, message}} alongside RFC 9457 */
  cJSON *type = cJSON_GetObjectItemCaseSensitive(o, "type");
  cJSON *detail = cJSON_GetObjectItemCaseSensitive(o, "detail");
  cJSON *title = cJSON_GetObjectItemCaseSensitive(o, "title");
  cJSON *first = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(o, "errors"), 0);
  cJSON *fptr = cJSON_GetObjectItemCaseSensitive(first, "pointer");
  cJSON *fdet = cJSON_GetObjectItemCaseSensitive(first, "detail");
  cJSON *e = cJSON_AddObjectToObject(o, "error");
  const char *slash = cJSON_IsString(type) ? strrchr(type->valuestring, '/') : NULL;
  cJSON_AddStringToObject(e, "code", slash ? slash + 1 : "error");
  cJSON_AddStringToObject(e, "field", cJSON_IsString(fptr) ? fptr->valuestring : "");
  cJSON_AddStringToObject(e, "message",
                          cJSON_IsString(fdet)     ? fdet->valuestring
                          : cJSON_IsString(detail) ? detail->valuestring
                          : cJSON_IsString(title)  ? title->valuestring
                                                   : "");
  char *s = srv_json_print(o);
  cJSON_Delete(o);
  struct MHD_Response *resp = MHD_create_response_from_buffer(strlen(s), s, MHD_RESPMEM_MUST_FREE);
  MHD_add_response_header(resp, "Content-Type", "application/problem+json");
  if (header) MHD_add_response_header(resp, header, value);
  if (status == MHD_HTTP_SERVICE_UNAVAILABLE && !MHD_get_response_header(resp, "Retry-After"))
    MHD_add_response_header(resp, "Retry-After", "5");
  return srv_queue(r, status, resp);
}

enum MHD_Result srv_reply_problem(srv_req *r, unsigned status, const char *type, const char *title,
                                  const char *detail) {
  return reply_problem_obj(r, status, problem(r, status, type, title, detail), NULL, NULL);
}

enum MHD_Result srv_reply_problem_errors(srv_req *r, unsigned status, const char *detail,
                                         cJSON *errors) {
  cJSON *o = problem(r, status, "validation", "Job specification is invalid", detail);
  cJSON_AddItemToObject(o, "errors", errors);
  return reply_problem_obj(r, status, o, NULL, NULL);
}

/* ---- auth and Host ---------------------------------------------------------- */

static int host_allowed(srv_req *r) {
  const char *h = srv_header(r, "Host");
  if (!h) return 1; /* HTTP/1.0; MHD rejects HTTP/1.1 without Host */
  char name[256];
  snprintf(name, sizeof name, "%s", h);
  /* strip the port */
  if (name[0] == '[') {
    char *e = strchr(name, ']');
    if (!e) return 0;
    e[1] = 0;
  } else {
    char *c = strrchr(name, ':');
    if (c) *c = 0;
  }
  if (!strcasecmp(name, "localhost") || !strcmp(name, "127.0.0.1") || !strcmp(name, "[::1]"))
    return 1;
  const char *bind = g_srv.cfg.listen_host;
  if (bind[0] && strcmp(bind, "0.0.0.0") && strcmp(bind, "::")) {
    char b[80];
    snprintf(b, sizeof b, strchr(bind, ':') ? "[%s]" : "%s", bind);
    if (!strcasecmp(name, b)) return 1;
  }
  return 0;
}

/* 0 ok, 1 nothing sent, 2 wrong credentials; *by_cookie when the session
 * cookie (not the bearer header) authenticated the request. */
static int check_auth(srv_req *r, int *by_cookie) {
  *by_cookie = 0;
  const char *a = srv_header(r, "Authorization");
  if (a) {
    if (strncasecmp(a, "Bearer ", 7) != 0) return 2;
    a += 7;
    while (*a == ' ')
      a++;
    return srv_ct_equal(a, g_srv.token) ? 0 : 2;
  }
  const char *c = MHD_lookup_connection_value(r->conn, MHD_COOKIE_KIND, "spflow_session");
  if (c) {
    *by_cookie = 1;
    return srv_session_valid(c) ? 0 : 2;
  }
  return 1;
}

/* CSRF: SameSite does not separate the ports of one host, so a page on
 * http://127.0.0.1:<other port> could make the browser send our cookie.  A
 * cookie-authenticated POST or DELETE must therefore name this daemon as its
 * origin: Origin equal to http://<Host>, or (without Origin) Sec-Fetch-Site:
 * same-origin.  Browsers send at least one of them on such requests; a
 * request with neither is not trusted with the cookie. */
static int same_origin(srv_req *r) {
  const char *sfs = srv_header(r, "Sec-Fetch-Site");
  const char *origin = srv_header(r, "Origin");
  if (sfs && strcmp(sfs, "same-origin") != 0) return 0;
  if (origin) {
    const char *host = srv_header(r, "Host");
    char want[300];
    if (!host || snprintf(want, sizeof want, "http://%s", host) >= (int)sizeof want) return 0;
    return strcasecmp(origin, want) == 0;
  }
  return sfs != NULL;
}

static int is_safe_method(const char *m) {
  return !strcmp(m, "GET") || !strcmp(m, "HEAD") || !strcmp(m, "OPTIONS");
}

typedef struct hcount {
  const char *name;
  int n;
} hcount;

static enum MHD_Result count_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                    const char *value) {
  (void)kind;
  (void)value;
  hcount *h = cls;
  if (key && !strcasecmp(key, h->name)) h->n++;
  return MHD_YES;
}

static int header_count(srv_req *r, const char *name) {
  hcount h = {name, 0};
  MHD_get_connection_values(r->conn, MHD_HEADER_KIND, count_header, &h);
  return h.n;
}

static enum MHD_Result reply_401(srv_req *r, int why) {
  cJSON *o = problem(r, MHD_HTTP_UNAUTHORIZED, "unauthorized", "Unauthorized",
                     why == 1 ? "a bearer token is required" : "invalid token");
  return reply_problem_obj(r, MHD_HTTP_UNAUTHORIZED, o, "WWW-Authenticate",
                           why == 1 ? "Bearer realm=\"spflowd\""
                                    : "Bearer realm=\"spflowd\", error=\"invalid_token\"");
}

/* ---- the access handler -------------------------------------------------------- */

typedef struct req_state {
  srv_req r;
  int replied;
  int route_body;
} req_state;

static int is_json_type(const char *ct) {
  if (!ct) return 0;
  while (*ct == ' ')
    ct++;
  size_t n = strlen("application/json");
  if (strncasecmp(ct, "application/json", n) != 0) return 0;
  return ct[n] == 0 || ct[n] == ';' || ct[n] == ' ';
}

static enum MHD_Result first_call(req_state *s) {
  srv_req *r = &s->r;
  /* a second Host could be the one a proxy or the browser acted on; two
   * Content-Lengths make the body boundary ambiguous (RFC 9112 6.3) */
  if (header_count(r, "Host") > 1)
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad request",
                             "more than one Host header");
  if (header_count(r, "Content-Length") > 1)
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad request",
                             "more than one Content-Length header");
  if (!host_allowed(r))
    return srv_reply_problem(r, MHD_HTTP_MISDIRECTED_REQUEST, "misdirected", "Host not allowed",
                             "the Host header must name this loopback daemon");
  char allow[128];
  int ri = find_route(r, allow, sizeof allow);
  if (ri == -1) return srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "Not found", NULL);
  if (ri == -2) {
    cJSON *o =
        problem(r, MHD_HTTP_METHOD_NOT_ALLOWED, "method-not-allowed", "Method not allowed", NULL);
    return reply_problem_obj(r, MHD_HTTP_METHOD_NOT_ALLOWED, o, "Allow", allow);
  }
  r->route = ri;
  s->route_body = routes[ri].body;
  int by_cookie = 0;
  if (routes[ri].auth) {
    int a = check_auth(r, &by_cookie);
    if (a) return reply_401(r, a);
  } else if (MHD_lookup_connection_value(r->conn, MHD_COOKIE_KIND, "spflow_session")) {
    by_cookie = !srv_header(r, "Authorization"); /* DELETE /session with the cookie */
  }
  if (by_cookie && !is_safe_method(r->method) && !same_origin(r))
    return srv_reply_problem(r, MHD_HTTP_FORBIDDEN, "forbidden", "Cross-origin request refused",
                             "a request authenticated by the session cookie must come from this "
                             "daemon's own page (Origin or Sec-Fetch-Site)");
  const char *te = srv_header(r, "Transfer-Encoding");
  const char *cl = srv_header(r, "Content-Length");
  if (te && cl)
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad request",
                             "both Transfer-Encoding and Content-Length");
  if (te && strcasecmp(te, "chunked") != 0)
    return srv_reply_problem(r, MHD_HTTP_NOT_IMPLEMENTED, "bad-request", "Not implemented",
                             "only chunked Transfer-Encoding is supported");
  int64_t clen = 0;
  if (cl && (srv_parse_int64(cl, &clen) != 0 || clen < 0))
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad request",
                             "bad Content-Length");
  int has_body = te != NULL || clen > 0;
  if (has_body && s->route_body) {
    if (!is_json_type(srv_header(r, "Content-Type")))
      return srv_reply_problem(r, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE, "unsupported-media-type",
                               "Unsupported media type", "the body must be application/json");
  }
  if (clen > (int64_t)g_srv.cfg.max_body) {
    char d[96];
    snprintf(d, sizeof d, "the body is limited to %zu bytes", g_srv.cfg.max_body);
    return srv_reply_problem(r, MHD_HTTP_CONTENT_TOO_LARGE, "payload-too-large",
                             "Payload too large", d);
  }
  return MHD_YES;
}

enum MHD_Result srv_http_access(void *cls, struct MHD_Connection *conn, const char *url,
                                const char *method, const char *version, const char *upload_data,
                                size_t *upload_data_size, void **con_cls) {
  (void)cls;
  (void)version;
  req_state *s = *con_cls;
  if (!s) {
    s = calloc(1, sizeof *s);
    if (!s) return MHD_NO;
    *con_cls = s;
    s->r.conn = conn;
    s->r.url = url;
    s->r.method = method;
    s->r.route = -1;
    s->r.head = !strcmp(method, "HEAD");
    unsigned char rb[8];
    srv_random_bytes(rb, sizeof rb);
    for (int i = 0; i < 8; i++)
      snprintf(s->r.request_id + 2 * i, 3, "%02x", rb[i]);
    enum MHD_Result ret = first_call(s);
    if (ret == MHD_NO || s->r.replied) s->replied = 1;
    return ret;
  }
  if (s->replied) {
    *upload_data_size = 0;
    return MHD_YES;
  }
  if (*upload_data_size > 0) {
    size_t n = *upload_data_size;
    if (!s->route_body || s->r.too_large || s->r.body_len + n > g_srv.cfg.max_body) {
      if (s->route_body && s->r.body_len + n > g_srv.cfg.max_body) s->r.too_large = 1;
    } else {
      if (s->r.body_len + n + 1 > s->r.body_cap) {
        size_t cap = s->r.body_cap ? s->r.body_cap : 4096;
        while (cap < s->r.body_len + n + 1)
          cap *= 2;
        char *nb = realloc(s->r.body, cap);
        if (!nb) return MHD_NO;
        s->r.body = nb;
        s->r.body_cap = cap;
      }
      memcpy(s->r.body + s->r.body_len, upload_data, n);
      s->r.body_len += n;
      s->r.body[s->r.body_len] = 0;
    }
    *upload_data_size = 0;
    return MHD_YES;
  }
  s->replied = 1;
  srv_conn_request_read(conn);
  if (s->r.too_large) {
    char d[96];
    snprintf(d, sizeof d, "the body is limited to %zu bytes", g_srv.cfg.max_body);
    return srv_reply_problem(&s->r, MHD_HTTP_CONTENT_TOO_LARGE, "payload-too-large",
                             "Payload too large", d);
  }
  if (s->route_body == 1 && s->r.body_len == 0 && !is_json_type(srv_header(&s->r, "Content-Type")))
    return srv_reply_problem(&s->r, MHD_HTTP_UNSUPPORTED_MEDIA_TYPE, "unsupported-media-type",
                             "Unsupported media type", "the body must be application/json");
  return routes[s->r.route].handler(&s->r);
}

void srv_http_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                        enum MHD_RequestTerminationCode toe) {
  (void)cls;
  (void)toe;
  srv_conn_request_done(conn);
  req_state *s = *con_cls;
  if (!s) return;
  free(s->r.body);
  free(s);
  *con_cls = NULL;
}

static void mhd_logger(void *cls, const char *fm, va_list ap) {
  (void)cls;
  char buf[512];
  vsnprintf(buf, sizeof buf, fm, ap);
  size_t n = strlen(buf);
  while (n > 0 && buf[n - 1] == '\n')
    buf[--n] = 0;
  srv_log("mhd: %s", buf);
}

int srv_http_start(void) {
  const srv_config *c = &g_srv.cfg;
  struct sockaddr_storage ss;
  memset(&ss, 0, sizeof ss);
  unsigned flags = MHD_USE_POLL_INTERNAL_THREAD | MHD_USE_THREAD_PER_CONNECTION | MHD_USE_ITC |
                   MHD_USE_ERROR_LOG;
  if (strchr(c->listen_host, ':')) {
    struct sockaddr_in6 *a6 = (struct sockaddr_in6 *)&ss;
    a6->sin6_family = AF_INET6;
    a6->sin6_port = htons((uint16_t)c->listen_port);
    if (inet_pton(AF_INET6, c->listen_host, &a6->sin6_addr) != 1) return -1;
    flags |= MHD_USE_IPv6;
  } else {
    struct sockaddr_in *a4 = (struct sockaddr_in *)&ss;
    a4->sin_family = AF_INET;
    a4->sin_port = htons((uint16_t)c->listen_port);
    const char *h = !strcmp(c->listen_host, "localhost") ? "127.0.0.1" : c->listen_host;
    if (inet_pton(AF_INET, h, &a4->sin_addr) != 1) return -1;
  }
  /* the two budgets of conn.c: requests + streams */
  unsigned limit = c->conn_limit + c->max_streams;
  g_srv.mhd = MHD_start_daemon(
      flags, 0, NULL, NULL, srv_http_access, NULL, MHD_OPTION_EXTERNAL_LOGGER, mhd_logger, NULL,
      MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&ss, MHD_OPTION_CONNECTION_TIMEOUT,
      (unsigned)c->conn_timeout_s, MHD_OPTION_CONNECTION_LIMIT, limit,
      MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)c->per_ip_limit,
      MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)c->header_memory, MHD_OPTION_THREAD_STACK_SIZE,
      (size_t)(1024 * 1024), MHD_OPTION_NOTIFY_COMPLETED, srv_http_completed, NULL,
      MHD_OPTION_NOTIFY_CONNECTION, srv_conn_notify, NULL, MHD_OPTION_LISTEN_BACKLOG_SIZE,
      (unsigned)1024, MHD_OPTION_STRICT_FOR_CLIENT, (int)1, MHD_OPTION_END);
  return g_srv.mhd ? 0 : -1;
}

int srv_http_port(void) {
  const union MHD_DaemonInfo *i = MHD_get_daemon_info(g_srv.mhd, MHD_DAEMON_INFO_BIND_PORT);
  return i ? (int)i->port : -1;
}

void srv_http_quiesce(void) {
  if (g_srv.mhd) MHD_quiesce_daemon(g_srv.mhd);
}

void srv_http_stop(void) {
  if (g_srv.mhd) MHD_stop_daemon(g_srv.mhd);
  g_srv.mhd = NULL;
}

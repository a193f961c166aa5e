/* spflowd: health, info, schema, examples, the browser session cookie and
 * the static web page. */
#define _DEFAULT_SOURCE
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "spflow/sp.h"
#include "spflow/sp_spec.h"
#include "srv.h"

enum MHD_Result srv_h_health(srv_req *r) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "status", atomic_load(&g_srv.shutting_down) ? "stopping" : "ok");
  cJSON_AddStringToObject(o, "version", SP_VERSION_STRING);
  return srv_reply_json(r, MHD_HTTP_OK, o);
}

/* The defaults of every limit (spflowd --help lists them; /info reports the
 * values in force). */
void srv_config_defaults(srv_config *c) {
  snprintf(c->listen_host, sizeof c->listen_host, "127.0.0.1");
  c->listen_port = 8080;
  c->max_running = 1;
  c->max_queued = 100;
  c->max_body = 64 * 1024;
  c->header_memory = 32 * 1024;
  c->conn_timeout_s = 30;
  c->request_timeout_s = 10;
  c->conn_limit = 256;
  c->max_streams = 64;
  c->per_ip_limit = 0;
  c->max_grid_points = 256LL * 256 * 256;
  c->max_particles = 1000000;
  c->disk_quota = 10LL << 30;
  c->min_free = 100LL << 20;
  c->max_steps = 100000000;
  c->quota_check_s = 0.5;
  c->heartbeat_s = 15;
  c->cancel_grace_s = 10;
  snprintf(c->mpirun, sizeof c->mpirun, "mpirun");
  c->slurm_grace_s = 60;
  c->slurm_poll_s = 2;
  c->slurm_max_jobs = 100;
  c->max_attempts = 3;
  c->max_rank_memory = 16LL << 30;
  c->max_ranks = 1024;
}

enum MHD_Result srv_h_info(srv_req *r) {
  const srv_config *c = &g_srv.cfg;
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "version", SP_VERSION_STRING);
  cJSON_AddStringToObject(o, "api", "v1");
  cJSON *l = cJSON_AddObjectToObject(o, "limits");
  cJSON_AddNumberToObject(l, "max_body", (double)c->max_body);
  cJSON_AddNumberToObject(l, "header_memory", (double)c->header_memory);
  cJSON_AddNumberToObject(l, "max_running", c->max_running);
  cJSON_AddNumberToObject(l, "max_queued", c->max_queued);
  cJSON_AddNumberToObject(l, "max_grid_points", (double)c->max_grid_points);
  cJSON_AddNumberToObject(l, "max_particles", (double)c->max_particles);
  cJSON_AddNumberToObject(l, "max_steps", (double)c->max_steps);
  cJSON_AddNumberToObject(l, "disk_quota_bytes", (double)c->disk_quota);
  cJSON_AddNumberToObject(l, "min_free_bytes", (double)c->min_free);
  cJSON_AddNumberToObject(l, "connection_timeout_s", c->conn_timeout_s);
  cJSON_AddNumberToObject(l, "request_timeout_s", c->request_timeout_s);
  cJSON_AddNumberToObject(l, "connection_limit", c->conn_limit);
  cJSON_AddNumberToObject(l, "max_streams", c->max_streams);
  cJSON_AddNumberToObject(l, "per_ip_connection_limit", c->per_ip_limit);
  cJSON_AddNumberToObject(l, "heartbeat_s", c->heartbeat_s);
  cJSON_AddNumberToObject(l, "cancel_grace_s", c->cancel_grace_s);
  cJSON *f = cJSON_AddObjectToObject(o, "features");
  cJSON_AddBoolToObject(f, "hdf5", 1);
  cJSON_AddBoolToObject(f, "vtk", 1);
  cJSON_AddNumberToObject(f, "mpi_ranks", c->max_ranks);
  /* the execution backends this daemon may use (spflowd --backend) */
  cJSON *bs = cJSON_AddArrayToObject(o, "backends");
  const char *names[] = {"local", "slurm"};
  for (int i = 0; i < 2; i++) {
    if (!srv_backend_find(names[i])) continue;
    cJSON *b = cJSON_CreateObject();
    cJSON_AddStringToObject(b, "name", names[i]);
    cJSON_AddBoolToObject(b, "default", !strcmp(c->default_backend, names[i]));
    if (i == 0) {
      cJSON_AddNumberToObject(b, "max_running", c->max_running);
      cJSON_AddStringToObject(b, "mpirun", c->mpirun);
    } else {
      cJSON_AddStringToObject(b, "partition", c->slurm_partition);
      cJSON_AddNumberToObject(b, "walltime", (double)c->slurm_walltime_s);
      cJSON_AddNumberToObject(b, "grace_s", c->slurm_grace_s);
      cJSON_AddNumberToObject(b, "max_jobs", c->slurm_max_jobs);
    }
    cJSON_AddItemToArray(bs, b);
  }
  cJSON_AddNumberToObject(l, "max_attempts", c->max_attempts);
  cJSON_AddNumberToObject(l, "max_rank_memory_bytes", (double)c->max_rank_memory);
  cJSON_AddNumberToObject(l, "max_ranks", c->max_ranks);
  cJSON_AddBoolToObject(f, "sse", 1);
  cJSON_AddBoolToObject(f, "tls", 0);
  cJSON *q = cJSON_AddObjectToObject(o, "queue");
  pthread_mutex_lock(&g_srv.lock);
  cJSON_AddNumberToObject(q, "queued", srv_store_count_state(ST(QUEUED)));
  cJSON_AddNumberToObject(q, "running", g_srv.nrunning);
  cJSON_AddNumberToObject(q, "slurm", g_srv.nslurm);
  pthread_mutex_unlock(&g_srv.lock);
  int nconn = 0, nstream = 0;
  srv_conn_counts(&nconn, &nstream);
  cJSON *cn = cJSON_AddObjectToObject(o, "connections");
  cJSON_AddNumberToObject(cn, "open", nconn);
  cJSON_AddNumberToObject(cn, "streams", nstream);
  return srv_reply_json(r, MHD_HTTP_OK, o);
}

enum MHD_Result srv_h_schema(srv_req *r) {
  char *s = sp_spec_schema();
  if (!s)
    return srv_reply_problem(r, MHD_HTTP_INTERNAL_SERVER_ERROR, "internal", "No schema", NULL);
  struct MHD_Response *resp = MHD_create_response_from_buffer(strlen(s), s, MHD_RESPMEM_MUST_FREE);
  MHD_add_response_header(resp, "Content-Type", "application/schema+json");
  return srv_queue(r, MHD_HTTP_OK, resp);
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

enum MHD_Result srv_h_examples(srv_req *r) {
  cJSON *arr = cJSON_CreateArray();
  DIR *d = opendir(g_srv.cfg.examples_dir);
  char *names[256];
  int n = 0;
  struct dirent *e;
  while (d && (e = readdir(d)) && n < 256)
    if (e->d_name[0] != '.') names[n++] = strdup(e->d_name);
  if (d) closedir(d);
  qsort(names, (size_t)n, sizeof names[0], cmp_str);
  for (int i = 0; i < n; i++) {
    char rel[600];
    snprintf(rel, sizeof rel, "%s/spec.json", names[i]);
    struct stat st;
    int fd = srv_open_beneath(g_srv.cfg.examples_dir, rel, &st);
    if (fd >= 0) {
      close(fd);
      char path[4800];
      snprintf(path, sizeof path, "%s/%s", g_srv.cfg.examples_dir, rel);
      char *text = srv_read_file(path, 1 << 20, NULL);
      cJSON *spec = text ? srv_json_parse(text) : NULL;
      free(text);
      if (spec) {
        cJSON *x = cJSON_CreateObject();
        cJSON_AddStringToObject(x, "name", names[i]);
        cJSON_AddItemToObject(x, "spec", spec);
        cJSON_AddItemToArray(arr, x);
      }
    }
    free(names[i]);
  }
  return srv_reply_json(r, MHD_HTTP_OK, arr);
}

static enum MHD_Result session_reply(srv_req *r, const char *cookie) {
  struct MHD_Response *resp =
      MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
  MHD_add_response_header(resp, "Set-Cookie", cookie);
  return srv_queue(r, MHD_HTTP_NO_CONTENT, resp);
}

/* Sessions: the cookie is 32 random bytes (hex); the store keeps only its
 * sha256, bound to the token's hash (a new token ends every session), for
 * SESSION_TTL_S; DELETE /session deletes it, so a copied cookie stops
 * working at logout.  At most SESSION_KEEP live sessions (the oldest go). */
#define SESSION_TTL_S (7 * 24 * 3600)
#define SESSION_KEEP 64

int srv_session_valid(const char *cookie) {
  if (strlen(cookie) != 64) return 0;
  char h[65];
  srv_sha256_hex(cookie, 64, h);
  pthread_mutex_lock(&g_srv.lock);
  int rc = srv_store_session_check(h, g_srv.token_hash, (int64_t)time(NULL));
  pthread_mutex_unlock(&g_srv.lock);
  return rc == 0;
}

enum MHD_Result srv_h_session_post(srv_req *r) {
  /* only the bearer header may open a session (not the cookie itself) */
  if (!srv_header(r, "Authorization"))
    return srv_reply_problem(r, MHD_HTTP_UNAUTHORIZED, "unauthorized", "Unauthorized",
                             "POST /session needs the bearer token");
  unsigned char rnd[32];
  char id[65], h[65];
  if (srv_random_bytes(rnd, sizeof rnd) != 0)
    return srv_reply_problem(r, MHD_HTTP_INTERNAL_SERVER_ERROR, "internal", "Internal error",
                             "no random bytes");
  for (int i = 0; i < 32; i++)
    snprintf(id + 2 * i, 3, "%02x", rnd[i]);
  srv_sha256_hex(id, 64, h);
  int64_t now = (int64_t)time(NULL);
  pthread_mutex_lock(&g_srv.lock);
  int rc = srv_store_session_put(h, g_srv.token_hash, now + SESSION_TTL_S, now, SESSION_KEEP);
  pthread_mutex_unlock(&g_srv.lock);
  if (rc != 0)
    return srv_reply_problem(r, MHD_HTTP_INSUFFICIENT_STORAGE, "insufficient-storage",
                             "Cannot store the session", "the job database could not be written");
  char c[200];
  snprintf(c, sizeof c, "spflow_session=%s; HttpOnly; SameSite=Strict; Path=/; Max-Age=%d", id,
           SESSION_TTL_S);
  return session_reply(r, c);
}

enum MHD_Result srv_h_session_delete(srv_req *r) {
  const char *c = MHD_lookup_connection_value(r->conn, MHD_COOKIE_KIND, "spflow_session");
  if (c && strlen(c) == 64) {
    char h[65];
    srv_sha256_hex(c, 64, h);
    pthread_mutex_lock(&g_srv.lock);
    srv_store_session_delete(h);
    pthread_mutex_unlock(&g_srv.lock);
  }
  return session_reply(r, "spflow_session=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0");
}

enum MHD_Result srv_h_static(srv_req *r) {
  char rel[600];
  if (r->nparams == 0) {
    snprintf(rel, sizeof rel, "index.html");
  } else {
    const char *p = r->params[0];
    if (!strncmp(p, "ui/", 3))
      p += 3;
    else if (!strcmp(p, "ui"))
      p = "index.html";
    snprintf(rel, sizeof rel, "%s", p);
  }
  /* Only the page itself is public: index.html, style.css and the js/ and
   * vendor/ trees -- not node_modules/, tests, e2e scripts or package files
   * that live in the same directory. */
  const int allowed = !strcmp(rel, "index.html") || !strcmp(rel, "style.css") ||
                      !strncmp(rel, "js/", 3) || !strncmp(rel, "vendor/", 7);
  struct stat st;
  int fd = allowed ? srv_open_beneath(g_srv.cfg.web_dir, rel, &st) : -1;
  if (fd < 0) return srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "Not found", NULL);
  struct MHD_Response *resp;
  if (st.st_size == 0) {
    close(fd);
    resp = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
  } else {
    resp = MHD_create_response_from_fd64((uint64_t)st.st_size, fd);
    if (!resp) {
      close(fd);
      return MHD_NO;
    }
  }
  MHD_add_response_header(resp, "Content-Type", srv_media_type(rel));
  MHD_add_response_header(resp, "Cache-Control", "no-cache");
  /* the page loads nothing from elsewhere and has no inline script or style */
  MHD_add_response_header(resp, "Content-Security-Policy",
                          "default-src 'self'; img-src 'self' data: blob:; object-src 'none'; "
                          "frame-ancestors 'none'; base-uri 'none'");
  MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
  return srv_queue(r, MHD_HTTP_OK, resp);
}

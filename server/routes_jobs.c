/* spflowd: /api/v1/jobs — submit, list, get, delete, cancel, resume, and the
 * SSE streams. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

#include "spflow/sp_spec.h"
#include "srv.h"

static void add_str_or_null(cJSON *o, const char *k, const char *v) {
  if (v && v[0])
    cJSON_AddStringToObject(o, k, v);
  else
    cJSON_AddNullToObject(o, k);
}

cJSON *srv_job_to_json(const srv_job *j, int full) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", j->id);
  cJSON_AddStringToObject(o, "name", j->name);
  cJSON_AddStringToObject(o, "mode", j->mode);
  /* an end not yet in the store (disk full) is shown from memory */
  char fstate[16], ferr[700];
  int fin = srv_queue_final(j->id, fstate, ferr, sizeof ferr);
  cJSON_AddStringToObject(o, "state", fin ? fstate : j->state);
  add_str_or_null(o, "error", fin ? ferr : j->error);
  cJSON_AddNumberToObject(o, "priority", j->priority);
  cJSON_AddNumberToObject(o, "attempt", j->attempt);
  if (j->has_exit)
    cJSON_AddNumberToObject(o, "exit_code", j->exit_code);
  else
    cJSON_AddNullToObject(o, "exit_code");
  add_str_or_null(o, "created_at", j->created_at);
  add_str_or_null(o, "started_at", j->started_at);
  add_str_or_null(o, "finished_at", j->finished_at);
  add_str_or_null(o, "updated_at", j->updated_at);
  cJSON_AddBoolToObject(o, "has_checkpoint", srv_job_has_checkpoint(j->id));
  /* where it runs: the backend, the scheduler's id and, while the job
   * waits there, its reason */
  cJSON_AddStringToObject(o, "backend", j->backend[0] ? j->backend : "local");
  char sstate[24] = "", sreason[128] = "";
  int live_sched = srv_queue_sched(j->id, sstate, sreason, sizeof sreason);
  const char *reason = live_sched ? sreason : j->reason;
  long long sid = 0;
  if (sscanf(j->handle, "slurm:%lld", &sid) == 1)
    cJSON_AddNumberToObject(o, "scheduler_id", (double)sid);
  else
    cJSON_AddNullToObject(o, "scheduler_id");
  add_str_or_null(o, "scheduler_state", live_sched && sid ? sstate : "");
  add_str_or_null(o, "reason", reason);
  char *live = srv_queue_progress(j->id);
  cJSON *prog = srv_json_parse(live ? live : (j->progress ? j->progress : "null"));
  free(live);
  cJSON_AddItemToObject(o, "progress", prog ? prog : cJSON_CreateNull());
  cJSON *snaps = srv_json_parse(j->snapshots ? j->snapshots : "[]");
  cJSON_AddItemToObject(o, "snapshots", snaps ? snaps : cJSON_CreateArray());
  if (full) {
    cJSON *spec = srv_json_parse(j->spec_resolved ? j->spec_resolved : j->spec_raw);
    cJSON_AddItemToObject(o, "spec", spec ? spec : cJSON_CreateNull());
  }
  cJSON *l = cJSON_AddObjectToObject(o, "links");
  static const char *rel[] = {"events", "files",  "log",   "observables",
                              "cancel", "resume", "slice", "particles"};
  char href[128];
  snprintf(href, sizeof href, "/api/v1/jobs/%s", j->id);
  cJSON_AddStringToObject(l, "self", href);
  for (size_t i = 0; i < sizeof rel / sizeof rel[0]; i++) {
    snprintf(href, sizeof href, "/api/v1/jobs/%s/%s", j->id, rel[i]);
    cJSON_AddStringToObject(l, rel[i], href);
  }
  return o;
}

/* Look the job up; replies 404 itself when it is missing. */
static int load_job(srv_req *r, srv_job *j, enum MHD_Result *ret) {
  const char *id = r->params[0];
  int rc = 1;
  if (srv_valid_id(id)) {
    pthread_mutex_lock(&g_srv.lock);
    rc = srv_store_get(id, j);
    pthread_mutex_unlock(&g_srv.lock);
  }
  if (rc != 0) {
    *ret = srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "No such job", id);
    return -1;
  }
  return 0;
}

static enum MHD_Result reply_job(srv_req *r, unsigned status, const srv_job *j, int location) {
  cJSON *o = srv_job_to_json(j, 1);
  char *s = srv_json_print(o);
  cJSON_Delete(o);
  struct MHD_Response *resp = MHD_create_response_from_buffer(strlen(s), s, MHD_RESPMEM_MUST_FREE);
  MHD_add_response_header(resp, "Content-Type", "application/json; charset=utf-8");
  if (location) {
    char loc[96];
    snprintf(loc, sizeof loc, "/api/v1/jobs/%s", j->id);
    MHD_add_response_header(resp, "Location", loc);
  }
  return srv_queue(r, status, resp);
}

/* A job just (re-)queued (its state event is out): wake the scheduler,
 * answer 201. */
static enum MHD_Result reply_queued(srv_req *r, srv_job *j) {
  srv_queue_kick();
  enum MHD_Result ret = reply_job(r, MHD_HTTP_CREATED, j, 1);
  srv_job_free(j);
  return ret;
}

static cJSON *spec_errors_json(const sp_spec_errors *e) {
  cJSON *arr = cJSON_CreateArray();
  for (int i = 0; i < e->count; i++) {
    cJSON *x = cJSON_CreateObject();
    cJSON_AddStringToObject(x, "pointer", e->items[i].pointer);
    cJSON_AddStringToObject(x, "rule", e->items[i].rule);
    cJSON_AddStringToObject(x, "detail", e->items[i].msg);
    cJSON_AddItemToArray(arr, x);
  }
  return arr;
}

static void add_error(cJSON *arr, const char *pointer, const char *rule, const char *detail) {
  cJSON *x = cJSON_CreateObject();
  cJSON_AddStringToObject(x, "pointer", pointer);
  cJSON_AddStringToObject(x, "rule", rule);
  cJSON_AddStringToObject(x, "detail", detail);
  cJSON_AddItemToArray(arr, x);
}

/* Validate a spec text: on success *resolved (malloc) and *name are set and
 * 0 is returned; otherwise a reply has been queued (*ret) and -1 returned. */
static const char *mode_name(int mode) {
  return mode == SP_MODE_SHEAR         ? "shear"
         : mode == SP_MODE_ELECTROLYTE ? "electrolyte"
                                       : "navier_stokes";
}

/* Doubles the engine keeps per grid point, by mode (bench/run's
 * "doubles per point", rounded up with a margin: the walls method runs on a
 * doubled grid, 45.6; Lees-Edwards on the physical one, 18.8). */
static double doubles_per_point(const sp_params *p) {
  if (p->mode == SP_MODE_SHEAR) return sp_params_walls(p) ? 48 : 24;
  return p->mode == SP_MODE_ELECTROLYTE ? 44 : 24;
}

/* The resources object against what this daemon offers (the engine has
 * checked its types and ranks <= min(nx, ny)): the backend must be enabled,
 * the ranks within --max-ranks, the memory estimate per rank within
 * --max-rank-memory.  backend: the one the job runs on. */
static void check_resources(const char *text, const sp_params *p, cJSON *lim, char backend[16]) {
  cJSON *doc = srv_json_parse(text);
  cJSON *res = cJSON_GetObjectItemCaseSensitive(doc, "resources");
  cJSON *b = cJSON_GetObjectItemCaseSensitive(res, "backend");
  cJSON *rk = cJSON_GetObjectItemCaseSensitive(res, "ranks");
  char d[200];
  snprintf(backend, 16, "%s", g_srv.cfg.default_backend);
  if (cJSON_IsString(b)) {
    if (!srv_backend_find(b->valuestring)) {
      snprintf(d, sizeof d, "backend \"%.20s\" is not enabled in this daemon (it offers %s%s%s)",
               b->valuestring, g_srv.cfg.use_local ? "\"local\"" : "",
               g_srv.cfg.use_local && g_srv.cfg.use_slurm ? " and " : "",
               g_srv.cfg.use_slurm ? "\"slurm\"" : "");
      add_error(lim, "/resources/backend", "limit", d);
    } else {
      snprintf(backend, 16, "%s", b->valuestring);
    }
  }
  int ranks = cJSON_IsNumber(rk) ? (int)rk->valuedouble : 1;
  if (ranks > g_srv.cfg.max_ranks) {
    snprintf(d, sizeof d, "%d ranks exceed this daemon's limit of %d (--max-ranks)", ranks,
             g_srv.cfg.max_ranks);
    add_error(lim, "/resources/ranks", "limit", d);
  }
  double grid = (double)p->mesh.n[0] * p->mesh.n[1] * p->mesh.n[2];
  double per_rank = grid * doubles_per_point(p) * 8.0 / (ranks > 0 ? ranks : 1);
  if (g_srv.cfg.max_rank_memory > 0 && per_rank > (double)g_srv.cfg.max_rank_memory) {
    snprintf(d, sizeof d,
             "about %.3g GB per rank (%.0f doubles per grid point over %d rank%s) exceed this "
             "daemon's limit of %.3g GB (--max-rank-memory): use more ranks",
             per_rank / 1e9, doubles_per_point(p), ranks, ranks == 1 ? "" : "s",
             (double)g_srv.cfg.max_rank_memory / 1e9);
    add_error(lim, res ? "/resources/ranks" : "/mesh/n", "limit", d);
  }
  cJSON_Delete(doc);
}

/* The resolved spec's resources with this daemon's defaults filled in
 * (the engine knows only its own): the backend the job runs on, the
 * default partition and walltime of Slurm.  Consumes text. */
static char *echo_resources(char *text, const sp_params *p, const char *backend) {
  if (!text || !p->resources.present) return text;
  cJSON *doc = srv_json_parse(text);
  cJSON *res = cJSON_GetObjectItemCaseSensitive(doc, "resources");
  if (!cJSON_IsObject(res)) {
    cJSON_Delete(doc);
    return text;
  }
  cJSON_ReplaceItemInObjectCaseSensitive(res, "backend", cJSON_CreateString(backend));
  if (!strcmp(backend, "slurm") && !p->resources.partition[0])
    cJSON_ReplaceItemInObjectCaseSensitive(res, "partition",
                                           cJSON_CreateString(g_srv.cfg.slurm_partition));
  if (!strcmp(backend, "slurm") && p->resources.walltime == 0)
    cJSON_ReplaceItemInObjectCaseSensitive(res, "walltime",
                                           cJSON_CreateNumber((double)g_srv.cfg.slurm_walltime_s));
  char *out = cJSON_Print(doc);
  cJSON_Delete(doc);
  if (!out) return text;
  free(text);
  return out;
}

static int validate_spec(srv_req *r, const char *text, size_t len, char **resolved, char *name,
                         size_t namen, char *mode, char backend[16], enum MHD_Result *ret) {
  sp_params p;
  sp_spec_errors errs = {0, 0, NULL};
  srv_json_lock();
  int rc = sp_spec_parse(text, len, &p, &errs);
  srv_json_unlock();
  if (rc == SP_EJSON) { /* malformed JSON is a 400 whichever parser notices */
    *ret = srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Malformed JSON",
                             errs.count ? errs.items[0].msg : "malformed JSON");
    sp_spec_errors_free(&errs);
    return -1;
  }
  if (rc == SP_EINVAL) {
    char d[64];
    snprintf(d, sizeof d, "%d field%s failed validation", errs.count, errs.count == 1 ? "" : "s");
    *ret = srv_reply_problem_errors(r, MHD_HTTP_UNPROCESSABLE_CONTENT, d, spec_errors_json(&errs));
    sp_spec_errors_free(&errs);
    return -1;
  }
  sp_spec_errors_free(&errs);
  if (rc != SP_OK) {
    *ret = srv_reply_problem(r, MHD_HTTP_INTERNAL_SERVER_ERROR, "internal", "Internal error",
                             "the spec parser failed");
    return -1;
  }
  cJSON *lim = cJSON_CreateArray();
  int64_t grid = (int64_t)p.mesh.n[0] * p.mesh.n[1] * p.mesh.n[2];
  char d[160];
  if (g_srv.cfg.max_grid_points > 0 && grid > g_srv.cfg.max_grid_points) {
    snprintf(d, sizeof d, "%d x %d x %d = %lld grid points exceed this daemon's limit of %lld",
             p.mesh.n[0], p.mesh.n[1], p.mesh.n[2], (long long)grid,
             (long long)g_srv.cfg.max_grid_points);
    add_error(lim, "/mesh/n", "limit", d);
  }
  if (g_srv.cfg.max_steps > 0 && p.steps > g_srv.cfg.max_steps) {
    snprintf(d, sizeof d, "%lld steps exceed this daemon's limit of %lld", (long long)p.steps,
             (long long)g_srv.cfg.max_steps);
    add_error(lim, "/steps", "limit", d);
  }
  int64_t np = sp_params_nparticles(&p);
  if (g_srv.cfg.max_particles >= 0 && np > g_srv.cfg.max_particles) {
    snprintf(d, sizeof d, "%lld particles exceed this daemon's limit of %lld", (long long)np,
             (long long)g_srv.cfg.max_particles);
    add_error(lim, "/particles/species", "limit", d);
  }
  check_resources(text, &p, lim, backend);
  if (cJSON_GetArraySize(lim) > 0) {
    sp_params_free(&p);
    *ret = srv_reply_problem_errors(r, MHD_HTTP_UNPROCESSABLE_CONTENT,
                                    "the job exceeds this daemon's limits", lim);
    return -1;
  }
  cJSON_Delete(lim);
  snprintf(name, namen, "%s", p.name);
  snprintf(mode, 24, "%s", mode_name(p.mode));
  *resolved = echo_resources(sp_spec_to_json(&p), &p, backend);
  sp_params_free(&p);
  return 0;
}

static cJSON *parse_body(srv_req *r, enum MHD_Result *ret) {
  const char *end = NULL;
  if (!r->body || r->body_len == 0) {
    *ret =
        srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Malformed JSON", "empty body");
    return NULL;
  }
  if (strlen(r->body) != r->body_len) {
    *ret = srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Malformed JSON",
                             "NUL byte in the body");
    return NULL;
  }
  cJSON *j = srv_json_parse_n(r->body, r->body_len, &end);
  while (j && end && end < r->body + r->body_len && strchr(" \t\r\n", *end))
    end++;
  if (j && end && end < r->body + r->body_len) {
    cJSON_Delete(j);
    j = NULL;
  }
  if (!j || !cJSON_IsObject(j)) {
    char d[96];
    if (!j)
      snprintf(d, sizeof d, "syntax error at byte %ld", end ? (long)(end - r->body) : 0L);
    else
      snprintf(d, sizeof d, "the body must be a JSON object");
    cJSON_Delete(j);
    *ret = srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Malformed JSON", d);
    return NULL;
  }
  return j;
}

enum MHD_Result srv_h_jobs_post(srv_req *r) {
  enum MHD_Result ret;
  if (atomic_load(&g_srv.shutting_down))
    return srv_reply_problem(r, MHD_HTTP_SERVICE_UNAVAILABLE, "unavailable", "Shutting down", NULL);
  cJSON *body = parse_body(r, &ret);
  if (!body) return ret;
  cJSON_Delete(body);
  int64_t prio = 0;
  const char *pa = srv_arg(r, "priority");
  if (pa && srv_parse_int64(pa, &prio) != 0)
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad priority",
                             "priority must be an integer");
  if (prio > 100) prio = 100; /* documented range -100..100, clamped */
  if (prio < -100) prio = -100;
  char *resolved = NULL;
  char name[160], mode[24], backend[16];
  if (validate_spec(r, r->body, r->body_len, &resolved, name, sizeof name, mode, backend, &ret) !=
      0)
    return ret;
  const char *dry = srv_arg(r, "dry_run");
  if (dry && strcmp(dry, "0") && strcmp(dry, "false")) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddBoolToObject(o, "valid", 1);
    cJSON *spec = srv_json_parse(resolved ? resolved : "null");
    cJSON_AddItemToObject(o, "spec", spec ? spec : cJSON_CreateNull());
    free(resolved);
    return srv_reply_json(r, MHD_HTTP_OK, o);
  }
  const char *idem = srv_header(r, "Idempotency-Key");
  if (idem && (strlen(idem) == 0 || strlen(idem) > 200)) {
    free(resolved);
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad Idempotency-Key",
                             "1 to 200 characters");
  }
  srv_job j;
  memset(&j, 0, sizeof j);
  srv_sha256_hex(r->body, r->body_len, j.idem_hash);

  pthread_mutex_lock(&g_srv.lock);
  if (idem) {
    srv_job old;
    if (srv_store_find_idem(idem, &old) == 0) {
      pthread_mutex_unlock(&g_srv.lock);
      free(resolved);
      if (strcmp(old.idem_hash, j.idem_hash) != 0) {
        srv_job_free(&old);
        cJSON *e = cJSON_CreateArray();
        add_error(e, "", "idempotency", "Idempotency-Key was used before with a different body");
        return srv_reply_problem_errors(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "Idempotency-Key reused",
                                        e);
      }
      ret = reply_job(r, MHD_HTTP_OK, &old, 1);
      srv_job_free(&old);
      return ret;
    }
  }
  struct statvfs fs;
  if (g_srv.cfg.min_free > 0 && statvfs(g_srv.jobs_dir, &fs) == 0 &&
      (double)fs.f_bavail * (double)fs.f_frsize < (double)g_srv.cfg.min_free) {
    pthread_mutex_unlock(&g_srv.lock);
    free(resolved);
    return srv_reply_problem(r, MHD_HTTP_INSUFFICIENT_STORAGE, "insufficient-storage",
                             "Insufficient storage", "the daemon's data directory is nearly full");
  }
  int queued = srv_store_count_state(ST(QUEUED));
  if (queued >= g_srv.cfg.max_queued) {
    pthread_mutex_unlock(&g_srv.lock);
    free(resolved);
    return srv_reply_problem(r, MHD_HTTP_SERVICE_UNAVAILABLE, "queue-full", "Queue full",
                             "too many queued jobs; retry later");
  }
  srv_new_id(j.id);
  snprintf(j.state, sizeof j.state, "%s", ST(QUEUED));
  snprintf(j.name, sizeof j.name, "%s", name);
  snprintf(j.mode, sizeof j.mode, "%s", mode);
  snprintf(j.backend, sizeof j.backend, "%s", backend);
  j.priority = (int)prio;
  srv_now_iso(j.created_at);
  j.spec_raw = strdup(r->body);
  j.spec_resolved = resolved;
  j.idem_key = idem ? strdup(idem) : NULL;
  char dir[4400], spec[4500];
  srv_job_dir(j.id, dir, sizeof dir);
  snprintf(spec, sizeof spec, "%s/job.json", dir);
  int rc = -1;
  if (srv_mkdirs(dir, 0755) == 0 && srv_write_file_atomic(spec, r->body, r->body_len, 0600) == 0)
    rc = srv_store_insert(&j);
  if (rc == 0) srv_event_state(j.id, ST(QUEUED), NULL); /* before the scheduler can see it */
  pthread_mutex_unlock(&g_srv.lock);
  if (rc != 0) {
    srv_job_free(&j);
    return srv_reply_problem(r, MHD_HTTP_INTERNAL_SERVER_ERROR, "internal", "Internal error",
                             "could not store the job");
  }
  pthread_mutex_lock(&g_srv.lock);
  srv_job stored;
  if (srv_store_get(j.id, &stored) == 0) {
    srv_job_free(&j);
    j = stored;
  }
  pthread_mutex_unlock(&g_srv.lock);
  srv_log("job %s queued (%s)", j.id, j.name);
  return reply_queued(r, &j);
}

enum MHD_Result srv_h_jobs_list(srv_req *r) {
  const char *states[SRV_NSTATES];
  int nstates = 0;
  const char *sa = srv_arg(r, "state");
  char sbuf[256];
  if (sa && sa[0]) {
    snprintf(sbuf, sizeof sbuf, "%s", sa);
    char *save = NULL;
    for (char *t = strtok_r(sbuf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
      srv_state k = srv_state_of(t);
      if (k == SRV_NSTATES || nstates >= SRV_NSTATES)
        return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad state filter", t);
      states[nstates++] = srv_state_names[k];
    }
  }
  int64_t limit = 50;
  const char *la = srv_arg(r, "limit");
  if (la && (srv_parse_int64(la, &limit) != 0 || limit < 1 || limit > 200))
    return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad limit",
                             "limit must be an integer in 1..200");
  int64_t before = 0;
  const char *ca = srv_arg(r, "cursor");
  if (ca && ca[0]) {
    char *end = NULL;
    if (ca[0] != 'c' || !ca[1]) goto bad_cursor;
    unsigned long long v = strtoull(ca + 1, &end, 16);
    if (*end || v == 0 || v > (unsigned long long)INT64_MAX) goto bad_cursor;
    before = (int64_t)v;
  }
  srv_job *items = NULL;
  int n = 0;
  pthread_mutex_lock(&g_srv.lock);
  int rc = srv_store_list(states, nstates, before, (int)limit + 1, &items, &n);
  pthread_mutex_unlock(&g_srv.lock);
  if (rc != 0)
    return srv_reply_problem(r, MHD_HTTP_INTERNAL_SERVER_ERROR, "internal", "Internal error", NULL);
  cJSON *o = cJSON_CreateObject();
  cJSON *arr = cJSON_AddArrayToObject(o, "items");
  int shown = n > limit ? (int)limit : n;
  for (int i = 0; i < shown; i++)
    cJSON_AddItemToArray(arr, srv_job_to_json(&items[i], 0));
  if (n > limit) {
    char cur[32];
    snprintf(cur, sizeof cur, "c%llx", (unsigned long long)items[shown - 1].seq);
    cJSON_AddStringToObject(o, "next_cursor", cur);
  } else {
    cJSON_AddNullToObject(o, "next_cursor");
  }
  char link[512] = "";
  if (n > limit) {
    /* RFC 8288 next link, same filters */
    snprintf(link, sizeof link, "</api/v1/jobs?limit=%lld%s%s&cursor=%s>; rel=\"next\"",
             (long long)limit, sa && sa[0] ? "&state=" : "", sa && sa[0] ? sa : "",
             cJSON_GetObjectItemCaseSensitive(o, "next_cursor")->valuestring);
  }
  for (int i = 0; i < n; i++)
    srv_job_free(&items[i]);
  free(items);
  char *text = srv_json_print(o);
  cJSON_Delete(o);
  struct MHD_Response *resp =
      MHD_create_response_from_buffer(strlen(text), text, MHD_RESPMEM_MUST_FREE);
  MHD_add_response_header(resp, "Content-Type", "application/json; charset=utf-8");
  if (link[0]) MHD_add_response_header(resp, "Link", link);
  return srv_queue(r, MHD_HTTP_OK, resp);
bad_cursor:
  return srv_reply_problem(r, MHD_HTTP_BAD_REQUEST, "bad-request", "Bad cursor", NULL);
}

enum MHD_Result srv_h_job_get(srv_req *r) {
  srv_job j;
  enum MHD_Result ret;
  if (load_job(r, &j, &ret) != 0) return ret;
  ret = reply_job(r, MHD_HTTP_OK, &j, 0);
  srv_job_free(&j);
  return ret;
}

enum MHD_Result srv_h_job_delete(srv_req *r) {
  srv_job j;
  enum MHD_Result ret;
  if (load_job(r, &j, &ret) != 0) return ret;
  pthread_mutex_lock(&g_srv.lock);
  srv_job cur;
  int rc = srv_store_get(j.id, &cur);
  int ok = rc == 0 && srv_is_terminal(cur.state);
  if (ok) srv_store_delete(j.id);
  pthread_mutex_unlock(&g_srv.lock);
  if (rc == 0 && !ok) {
    char d[96];
    snprintf(d, sizeof d, "the job is %s; cancel it first", cur.state);
    srv_job_free(&cur);
    srv_job_free(&j);
    return srv_reply_problem(r, MHD_HTTP_CONFLICT, "conflict-state", "Job not finished", d);
  }
  srv_job_free(&cur);
  char dir[4400];
  srv_job_dir(j.id, dir, sizeof dir);
  srv_rmtree(dir);
  char data[96];
  snprintf(data, sizeof data, "{\"job\":\"%s\"}", j.id);
  srv_event_publish(j.id, "deleted", data);
  srv_job_free(&j);
  struct MHD_Response *resp =
      MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
  return srv_queue(r, MHD_HTTP_NO_CONTENT, resp);
}

enum MHD_Result srv_h_job_cancel(srv_req *r) {
  srv_job j;
  enum MHD_Result ret;
  if (load_job(r, &j, &ret) != 0) return ret;
  int was_running = 0;
  int crc = srv_queue_cancel(j.id, &was_running);
  srv_job_free(&j);
  if (crc < 0)
    return srv_reply_problem(r, MHD_HTTP_INSUFFICIENT_STORAGE, "insufficient-storage",
                             "Cannot record the cancel",
                             "the job database cannot be written (disk full?); retry later");
  pthread_mutex_lock(&g_srv.lock);
  int rc = srv_store_get(r->params[0], &j);
  pthread_mutex_unlock(&g_srv.lock);
  if (rc != 0) return srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "No such job", NULL);
  ret = reply_job(r, was_running ? MHD_HTTP_ACCEPTED : MHD_HTTP_OK, &j, 0);
  srv_job_free(&j);
  return ret;
}

enum MHD_Result srv_h_job_resume(srv_req *r) {
  srv_job j;
  enum MHD_Result ret;
  if (load_job(r, &j, &ret) != 0) return ret;
  int64_t steps = -1;
  cJSON *new_res = NULL;
  if (r->body_len > 0) {
    cJSON *b = parse_body(r, &ret);
    if (!b) {
      srv_job_free(&j);
      return ret;
    }
    cJSON *it;
    cJSON *errs = cJSON_CreateArray();
    cJSON_ArrayForEach(it, b) {
      if (!strcmp(it->string, "resources")) {
        /* where the next run goes may change (checked with the spec below) */
        cJSON_Delete(new_res);
        new_res = cJSON_Duplicate(it, 1);
      } else if (strcmp(it->string, "steps") != 0) {
        char p[160];
        snprintf(p, sizeof p, "/%s", it->string);
        add_error(errs, p, "unknown",
                  "unknown key (only \"steps\" and \"resources\" may be given)");
      } else if (!cJSON_IsNumber(it) || it->valuedouble != (double)(int64_t)it->valuedouble ||
                 it->valuedouble < 1 || it->valuedouble > 9e15) {
        add_error(errs, "/steps", "type", "must be an integer >= 1");
      } else {
        steps = (int64_t)it->valuedouble;
      }
    }
    cJSON_Delete(b);
    if (cJSON_GetArraySize(errs) > 0) {
      srv_job_free(&j);
      cJSON_Delete(new_res);
      return srv_reply_problem_errors(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "bad resume request",
                                      errs);
    }
    cJSON_Delete(errs);
  }
  if (!srv_is_terminal(j.state) || !srv_job_has_checkpoint(j.id)) {
    char d[128];
    snprintf(d, sizeof d, "%s",
             !srv_is_terminal(j.state) ? "the job has not finished" : "the job has no checkpoint");
    srv_job_free(&j);
    cJSON_Delete(new_res);
    return srv_reply_problem(r, MHD_HTTP_CONFLICT, "conflict-state", "Cannot resume", d);
  }
  char *new_raw = NULL, *new_resolved = NULL;
  char new_backend[16] = "";
  srv_file ck;
  pthread_mutex_lock(&g_srv.lock);
  int have_ck = srv_store_get_file(j.id, "checkpoint.h5", &ck) == 0 && ck.step >= 0;
  pthread_mutex_unlock(&g_srv.lock);
  if (steps > 0 && have_ck && steps <= ck.step) {
    char d[96];
    snprintf(d, sizeof d, "must exceed the checkpoint's step %lld (got %lld)", (long long)ck.step,
             (long long)steps);
    cJSON *errs = cJSON_CreateArray();
    add_error(errs, "/steps", "range", d);
    srv_job_free(&j);
    cJSON_Delete(new_res);
    return srv_reply_problem_errors(r, MHD_HTTP_UNPROCESSABLE_CONTENT, "bad resume request", errs);
  }
  if (steps > 0 || new_res) {
    cJSON *spec = srv_json_parse(j.spec_raw);
    if (!spec) {
      srv_job_free(&j);
      cJSON_Delete(new_res);
      return srv_reply_problem(r, MHD_HTTP_INTERNAL_SERVER_ERROR, "internal", "Bad stored spec",
                               NULL);
    }
    if (steps > 0) {
      cJSON_DeleteItemFromObjectCaseSensitive(spec, "steps");
      cJSON_AddNumberToObject(spec, "steps", (double)steps);
    }
    if (new_res) {
      cJSON_DeleteItemFromObjectCaseSensitive(spec, "resources");
      cJSON_AddItemToObject(spec, "resources", new_res);
    }
    new_raw = srv_json_print(spec);
    cJSON_Delete(spec);
    char name[160], mode[24];
    if (validate_spec(r, new_raw, strlen(new_raw), &new_resolved, name, sizeof name, mode,
                      new_backend, &ret) != 0) {
      free(new_raw);
      srv_job_free(&j);
      return ret;
    }
    char path[4500];
    srv_job_dir(j.id, path, sizeof path);
    strncat(path, "/job.json", sizeof path - strlen(path) - 1);
    srv_write_file_atomic(path, new_raw, strlen(new_raw), 0600);
  }
  pthread_mutex_lock(&g_srv.lock);
  srv_job cur;
  int rc = srv_store_get(j.id, &cur);
  int ok = rc == 0 && srv_is_terminal(cur.state);
  if (ok) {
    snprintf(cur.state, sizeof cur.state, "%s", ST(QUEUED));
    cur.resume = 1;
    free(cur.error);
    cur.error = NULL;
    cur.finished_at[0] = 0;
    cur.has_exit = 0;
    if (new_raw) {
      free(cur.spec_raw);
      cur.spec_raw = new_raw;
      free(cur.spec_resolved);
      cur.spec_resolved = new_resolved;
      new_raw = new_resolved = NULL;
      snprintf(cur.backend, sizeof cur.backend, "%s", new_backend);
    }
    cur.handle[0] = 0;
    cur.reason[0] = 0;
    srv_store_update(&cur);
    srv_event_state(cur.id, ST(QUEUED), NULL);
  }
  pthread_mutex_unlock(&g_srv.lock);
  free(new_raw);
  free(new_resolved);
  srv_job_free(&j);
  if (!ok) {
    srv_job_free(&cur);
    return srv_reply_problem(r, MHD_HTTP_CONFLICT, "conflict-state", "Cannot resume",
                             "the job changed state");
  }
  srv_log("job %s re-queued to resume%s%s", cur.id, steps > 0 ? " with new steps" : "",
          new_res ? " with new resources" : "");
  return reply_queued(r, &cur);
}

static int wants_ndjson(srv_req *r) {
  const char *a = srv_header(r, "Accept");
  return a && strstr(a, "application/x-ndjson") != NULL;
}

static int64_t last_event_id(srv_req *r) {
  const char *h = srv_header(r, "Last-Event-ID");
  int64_t v = 0;
  if (h && srv_parse_int64(h, &v) == 0 && v > 0) return v;
  return 0;
}

/* A stream slot for this connection, else a 503 is queued (-1). */
static int stream_slot(srv_req *r, enum MHD_Result *ret) {
  if (srv_conn_stream_acquire(r->conn) == 0) return 0;
  char d[200];
  snprintf(d, sizeof d,
           "%u event streams are open (the --max-streams limit); close one (another tab) or "
           "retry later",
           g_srv.cfg.max_streams);
  *ret = srv_reply_problem(r, MHD_HTTP_SERVICE_UNAVAILABLE, "unavailable", "Too many streams", d);
  return -1;
}

static int conn_fd(srv_req *r) {
  const union MHD_ConnectionInfo *i =
      MHD_get_connection_info(r->conn, MHD_CONNECTION_INFO_CONNECTION_FD);
  return i ? (int)i->connect_fd : -1;
}

enum MHD_Result srv_h_job_events(srv_req *r) {
  int64_t cur = srv_events_current();
  srv_job j;
  enum MHD_Result ret;
  if (load_job(r, &j, &ret) != 0) return ret;
  if (stream_slot(r, &ret) != 0) {
    srv_job_free(&j);
    return ret;
  }
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "job", j.id);
  cJSON_AddStringToObject(o, "state", j.state);
  add_str_or_null(o, "error", j.error);
  char *initial = srv_json_print(o);
  cJSON_Delete(o);
  struct MHD_Response *resp =
      srv_sse_response(j.id, last_event_id(r), initial, cur, wants_ndjson(r), conn_fd(r));
  free(initial);
  srv_job_free(&j);
  return srv_queue(r, MHD_HTTP_OK, resp);
}

enum MHD_Result srv_h_events(srv_req *r) {
  int64_t cur = srv_events_current();
  enum MHD_Result ret;
  if (stream_slot(r, &ret) != 0) return ret;
  return srv_queue(
      r, MHD_HTTP_OK,
      srv_sse_response(NULL, last_event_id(r), NULL, cur, wants_ndjson(r), conn_fd(r)));
}

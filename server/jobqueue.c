/* spflowd: the scheduler and the run monitors.
 *
 * One scheduler thread hands queued jobs (priority DESC, then submission
 * order) to their backend (srv.h: srv_backend; the job's resources.backend,
 * else the daemon's default): local while fewer than --max-running engines
 * run, slurm while fewer than --slurm-max-jobs are handed to it.  Each run is
 *   ENGINE run job.json --out . --progress ndjson:@progress.ndjson
 *          [--resume checkpoint.h5 | --force] [--threads N]
 * inside its job directory DIR (so its messages name files relative to it,
 * never the daemon's absolute paths), stderr appended to DIR/stderr.txt.
 * A monitor thread per run tails DIR/progress.ndjson from a saved byte
 * offset (an inherited fd would not reach ranks under mpirun or srun),
 * publishes progress/log events, enforces the disk quota and the cancel
 * grace period, and records the final state once the poller thread -- one
 * poll call per backend and tick with all of its runs -- has seen the run
 * end.  A crashing engine only fails its job.
 *
 * Exit status -> state: 0 completed; 143/SIGTERM after a cancel -> cancelled,
 * during daemon shutdown -> interrupted; at a scheduler's time limit ->
 * interrupted and re-queued to resume (up to --max-attempts runs); anything
 * else -> failed with a reason (the engine's "done" error, else its last
 * stderr line).
 *
 * A full disk must not leave a job "running" forever: finish_run retries the
 * final store write, first after deleting DATA/reserve (a few MiB set aside
 * at start for exactly this), then every second; meanwhile the API shows the
 * final state from memory and cancel knows the engine has gone.
 */
#define _DEFAULT_SOURCE
#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "spflow/sp_protocol.h"
#include "srv.h"

void srv_job_dir(const char *id, char *out, size_t n) {
  snprintf(out, n, "%s/%s", g_srv.jobs_dir, id);
}

int srv_job_has_checkpoint(const char *id) {
  char p[4400];
  srv_job_dir(id, p, sizeof p);
  strncat(p, "/checkpoint.h5", sizeof p - strlen(p) - 1);
  struct stat st;
  return lstat(p, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0;
}

static void sleep_s(double s) {
  struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

/* ---- the space reserve ---------------------------------------------------- */

#define RESERVE_BYTES ((off_t)4 << 20)
static int reserve_present; /* under g_srv.lock */

static void reserve_path(char *p, size_t n) { snprintf(p, n, "%s/reserve", g_srv.cfg.data_dir); }

/* Set the reserve aside when it is missing and the disk has room for it. */
void srv_reserve_make(void) {
  if (reserve_present) return;
  char p[4200];
  reserve_path(p, sizeof p);
  struct statvfs vs;
  if (statvfs(g_srv.cfg.data_dir, &vs) != 0 ||
      (double)vs.f_bavail * (double)vs.f_frsize < 4.0 * (double)RESERVE_BYTES)
    return;
  int fd = open(p, O_WRONLY | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd < 0) return;
  if (posix_fallocate(fd, 0, RESERVE_BYTES) == 0) reserve_present = 1;
  close(fd);
}

static int reserve_release(void) {
  if (!reserve_present) return 0;
  char p[4200];
  reserve_path(p, sizeof p);
  reserve_present = 0;
  return unlink(p) == 0;
}

/* Absolute paths of the daemon become DATA/...: an error message names the
 * job's files, never where the daemon keeps them. */
static void redact_paths(char *s, size_t n) {
  const char *dd = g_srv.cfg.data_dir;
  size_t dl = strlen(dd);
  if (!dl) return;
  char *p;
  while ((p = strstr(s, dd))) {
    char rest[1024];
    snprintf(rest, sizeof rest, "%s", p + dl);
    snprintf(p, n - (size_t)(p - s), "DATA%s", rest);
  }
}

/* ---- manifest ------------------------------------------------------------ */

static int64_t step_from_name(const char *name) {
  const char *dot = strrchr(name, '.');
  const char *end = dot ? dot : name + strlen(name);
  const char *b = end;
  while (b > name && isdigit((unsigned char)b[-1]))
    b--;
  if (b == end || strchr(b, '/')) return -1;
  return strtoll(b, NULL, 10);
}

typedef struct scanned {
  srv_file f;
} scanned;

/* known: files already in the manifest (name and size), skipped when
 * vtk_only (a snapshot's files do not change once published). */
typedef struct known_files {
  srv_file *items;
  int n;
} known_files;

static int is_known(const known_files *k, const char *name, int64_t size) {
  for (int i = 0; k && i < k->n; i++)
    if (k->items[i].size == size && !strcmp(k->items[i].name, name)) return 1;
  return 0;
}

static void scan_dir(const char *dir, const char *prefix, int vtk_only, const known_files *known,
                     scanned **arr, int *n, int *cap) {
  DIR *d = opendir(dir);
  if (!d) return;
  struct dirent *e;
  while ((e = readdir(d))) {
    const char *nm = e->d_name;
    if (nm[0] == '.') continue;
    size_t l = strlen(nm);
    if (l > 4 && !strcmp(nm + l - 4, ".tmp")) continue;
    if (!prefix[0] && (!strcmp(nm, "job.json"))) continue;
    char path[4400];
    snprintf(path, sizeof path, "%s/%s", dir, nm);
    struct stat st;
    if (lstat(path, &st) != 0) continue;
    if (S_ISDIR(st.st_mode)) {
      if (!prefix[0] && !strcmp(nm, "vtk")) scan_dir(path, "vtk/", vtk_only, known, arr, n, cap);
      continue;
    }
    if (!S_ISREG(st.st_mode)) continue; /* symlinks, fifos: never published */
    if (vtk_only && (!prefix[0] || (l > 4 && !strcmp(nm + l - 4, ".pvd")))) continue;
    char name[256];
    if (snprintf(name, sizeof name, "%s%s", prefix, nm) >= (int)sizeof name) continue;
    if (vtk_only && is_known(known, name, (int64_t)st.st_size)) continue;
    if (*n == *cap) {
      *cap = *cap ? *cap * 2 : 16;
      *arr = realloc(*arr, (size_t)*cap * sizeof **arr);
    }
    srv_file *f = &(*arr)[*n].f;
    memset(f, 0, sizeof *f);
    snprintf(f->name, sizeof f->name, "%s", name);
    if (srv_sha256_file(path, f->sha256, &f->size, &f->mtime_ns) != 0) continue;
    snprintf(f->media_type, sizeof f->media_type, "%s", srv_media_type(name));
    f->step = prefix[0] ? step_from_name(nm) : -1;
    (*n)++;
  }
  closedir(d);
}

/* final: every file of the job dir (the manifest is replaced); otherwise the
 * finished VTK snapshots only (added).  Hashing runs without the lock. */
void srv_manifest_scan(const char *id, int final) {
  char dir[4400];
  srv_job_dir(id, dir, sizeof dir);
  scanned *arr = NULL;
  int n = 0, cap = 0;
  known_files known = {NULL, 0};
  if (!final) {
    pthread_mutex_lock(&g_srv.lock);
    srv_store_list_files(id, &known.items, &known.n);
    pthread_mutex_unlock(&g_srv.lock);
  }
  scan_dir(dir, "", !final, &known, &arr, &n, &cap);
  free(known.items);
  pthread_mutex_lock(&g_srv.lock);
  if (final) {
    /* keep the step recorded for a checkpoint */
    srv_file old;
    for (int i = 0; i < n; i++)
      if (srv_store_get_file(id, arr[i].f.name, &old) == 0 && old.step >= 0 && arr[i].f.step < 0)
        arr[i].f.step = old.step;
    srv_store_clear_files(id);
  }
  for (int i = 0; i < n; i++)
    srv_store_put_file(id, &arr[i].f);
  pthread_mutex_unlock(&g_srv.lock);
  free(arr);
}

static void manifest_add_one(const char *id, const char *name, int64_t step) {
  char path[4400];
  srv_job_dir(id, path, sizeof path);
  size_t l = strlen(path);
  snprintf(path + l, sizeof path - l, "/%s", name);
  struct stat st;
  if (lstat(path, &st) != 0 || !S_ISREG(st.st_mode)) return;
  srv_file f;
  memset(&f, 0, sizeof f);
  snprintf(f.name, sizeof f.name, "%s", name);
  if (srv_sha256_file(path, f.sha256, &f.size, &f.mtime_ns) != 0) return;
  snprintf(f.media_type, sizeof f.media_type, "%s", srv_media_type(name));
  f.step = step;
  pthread_mutex_lock(&g_srv.lock);
  srv_store_put_file(id, &f);
  pthread_mutex_unlock(&g_srv.lock);
}

/* ---- engine events -------------------------------------------------------- */

static void add_num(cJSON *dst, cJSON *src, const char *key) {
  cJSON *v = cJSON_GetObjectItemCaseSensitive(src, key);
  if (cJSON_IsNumber(v)) cJSON_AddNumberToObject(dst, key, v->valuedouble);
}

static void handle_line(srv_run *R, const char *line, double *last_persist) {
  cJSON *o = srv_json_parse(line);
  if (!cJSON_IsObject(o)) {
    cJSON_Delete(o);
    return;
  }
  cJSON *ev = cJSON_GetObjectItemCaseSensitive(o, SP_PK_EVENT);
  const char *type = cJSON_IsString(ev) ? ev->valuestring : "";
  cJSON *stepj = cJSON_GetObjectItemCaseSensitive(o, SP_PK_STEP);
  int64_t step = cJSON_IsNumber(stepj) ? (int64_t)stepj->valuedouble : -1;
  /* every event but done carries the progress fields (engine contract);
   * checkpoint and snapshot ones keep the recorded step exact at the end */
  int is_progress = !strcmp(type, SP_EV_PROGRESS) || !strcmp(type, SP_EV_START) ||
                    (cJSON_IsNumber(cJSON_GetObjectItemCaseSensitive(o, SP_PK_STEPS)) &&
                     (!strcmp(type, SP_EV_CHECKPOINT) || !strcmp(type, SP_EV_SNAPSHOT)));
  if (is_progress) {
    cJSON *p = cJSON_CreateObject();
    cJSON_AddStringToObject(p, "job", R->id);
    static const char *keys[] = SP_PROGRESS_NUMBER_KEYS;
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
      add_num(p, o, keys[i]);
    if (!strcmp(type, SP_EV_START) && !cJSON_GetObjectItemCaseSensitive(p, SP_PK_FRACTION)) {
      cJSON *s = cJSON_GetObjectItemCaseSensitive(o, SP_PK_STEPS);
      double f = (cJSON_IsNumber(s) && s->valuedouble > 0 && step >= 0)
                     ? (double)step / s->valuedouble
                     : 0;
      cJSON_AddNumberToObject(p, SP_PK_FRACTION, f);
    }
    cJSON *obs = cJSON_GetObjectItemCaseSensitive(o, SP_PK_OBSERVABLES);
    cJSON_AddItemToObject(p, SP_PK_OBSERVABLES,
                          cJSON_IsObject(obs) ? cJSON_Duplicate(obs, 1) : cJSON_CreateObject());
    char *data = srv_json_print(p);
    cJSON_DeleteItemFromObjectCaseSensitive(p, "job");
    char *stored = srv_json_print(p);
    cJSON_Delete(p);
    pthread_mutex_lock(&g_srv.lock);
    free(R->progress_json);
    R->progress_json = stored;
    if (step >= 0) R->last_step = step;
    double now = srv_now_mono();
    if (now - *last_persist > 2.0) {
      srv_store_set_progress(R->id, stored, R->prog_off);
      *last_persist = now;
    }
    pthread_mutex_unlock(&g_srv.lock);
    srv_event_publish(R->id, "progress", data);
    free(data);
  }
  if (!strcmp(type, SP_EV_SNAPSHOT)) {
    if (step >= 0) {
      pthread_mutex_lock(&g_srv.lock);
      srv_store_add_snapshot(R->id, step);
      pthread_mutex_unlock(&g_srv.lock);
    }
    srv_manifest_scan(R->id, 0);
  } else if (!strcmp(type, SP_EV_CHECKPOINT)) {
    cJSON *pj = cJSON_GetObjectItemCaseSensitive(o, SP_PK_PATH);
    const char *name = cJSON_IsString(pj) ? pj->valuestring : "checkpoint.h5";
    const char *base = strrchr(name, '/');
    base = base ? base + 1 : name;
    if (base[0] && base[0] != '.') manifest_add_one(R->id, base, step);
  } else if (!strcmp(type, SP_EV_DONE)) {
    cJSON *st = cJSON_GetObjectItemCaseSensitive(o, SP_PK_STATE);
    cJSON *er = cJSON_GetObjectItemCaseSensitive(o, SP_PK_ERROR);
    R->done_seen = 1;
    snprintf(R->done_state, sizeof R->done_state, "%s", cJSON_IsString(st) ? st->valuestring : "");
    snprintf(R->done_error, sizeof R->done_error, "%s", cJSON_IsString(er) ? er->valuestring : "");
  }
  cJSON_Delete(o);
}

/* Publish new complete lines of DIR/stderr.txt as `log` events. */
static void tail_stderr(srv_run *R, const char *path, off_t *off, char *last_line, size_t lln) {
  int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return;
  char buf[8192];
  int lines = 0;
  for (;;) {
    ssize_t k = pread(fd, buf, sizeof buf - 1, *off);
    if (k <= 0) break;
    buf[k] = 0;
    char *p = buf;
    char *nl;
    int consumed = 0;
    while ((nl = memchr(p, '\n', (size_t)(buf + k - p)))) {
      *nl = 0;
      if (nl > p && lines < 200) {
        snprintf(last_line, lln, "%.*s", (int)lln - 1, p);
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "job", R->id);
        cJSON_AddStringToObject(o, "line", p);
        char *s = srv_json_print(o);
        srv_event_publish(R->id, "log", s);
        free(s);
        cJSON_Delete(o);
        lines++;
      }
      p = nl + 1;
      consumed = 1;
    }
    if (!consumed) {
      if (k == (ssize_t)sizeof buf - 1) *off += k; /* an over-long line: skip it */
      break;
    }
    *off += p - buf;
  }
  close(fd);
}

/* Handle the complete lines of DIR/progress.ndjson after R->prog_off (the
 * offset advances past each handled line; a partial last line waits for
 * the rest).  The engine appends and flushes per line, so the same reader
 * serves every backend, and a restarted daemon resumes at the offset it
 * saved.  A line longer than the buffer is skipped. */
static void tail_progress(srv_run *R, const char *path, char *buf, size_t cap,
                          double *last_persist) {
  int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return;
  for (;;) {
    ssize_t k = pread(fd, buf, cap - 1, (off_t)R->prog_off);
    if (k <= 0) break;
    buf[k] = 0;
    char *p = buf, *nl;
    while ((nl = memchr(p, '\n', (size_t)(buf + k - p)))) {
      *nl = 0;
      handle_line(R, p, last_persist);
      R->prog_off += nl + 1 - p;
      p = nl + 1;
    }
    if (p == buf) {
      if (k == (ssize_t)cap - 1) R->prog_off += k; /* an over-long line */
      break;
    }
  }
  close(fd);
}

/* The final record of a run; 0 written, 1 the store failed, -1 no such job.
 * requeue: the job goes back to the queue to resume (a time limit).
 * Called with the lock held. */
static int record_final(srv_run *R, const char *state, const char *err, int has_exit, int code,
                        const char *now, int requeue) {
  srv_job j;
  if (srv_store_get(R->id, &j) != 0) return -1;
  snprintf(j.state, sizeof j.state, "%s", requeue ? ST(QUEUED) : state);
  free(j.error);
  j.error = err[0] ? strdup(err) : NULL;
  j.has_exit = has_exit;
  j.exit_code = code;
  j.pid = 0;
  j.pid_start = 0;
  j.reason[0] = 0;
  j.progress_off = R->prog_off;
  /* a finished job keeps the handle of its last run (the API shows the
   * scheduler's id); a re-queued one is handed out again */
  if (requeue) {
    j.resume = 1;
    j.handle[0] = 0;
  } else
    snprintf(j.finished_at, sizeof j.finished_at, "%s", now);
  if (R->progress_json) {
    free(j.progress);
    j.progress = strdup(R->progress_json);
  }
  int rc = srv_store_update(&j) == 0 ? 0 : 1;
  srv_job_free(&j);
  return rc;
}

/* Attempts of a job so far (the store's count). */
static int job_attempts(const char *id) {
  srv_job j;
  int n = 0;
  if (srv_store_get(id, &j) == 0) n = j.attempt;
  srv_job_free(&j);
  return n;
}

static void finish_run(srv_run *R, int status, const char *last_stderr) {
  char state[16];
  snprintf(state, sizeof state, "%s", ST(FAILED));
  char err[700] = "";
  int has_exit = 0, code = 0, requeue = 0;
  int shutting = atomic_load(&g_srv.shutting_down);
  if (WIFEXITED(status)) {
    has_exit = 1;
    code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    has_exit = 1;
    code = 128 + WTERMSIG(status);
  }
  const char *detail = R->done_error[0] ? R->done_error : last_stderr;
  if (!R->quota_exceeded && !(WIFEXITED(status) && code == SP_EXIT_OK) &&
      g_srv.cfg.disk_quota > 0) {
    /* the file size limit stopped it (SIGXFSZ, or EFBIG where it is ignored) */
    char dir[4400];
    srv_job_dir(R->id, dir, sizeof dir);
    if ((WIFSIGNALED(status) && WTERMSIG(status) == SIGXFSZ) ||
        srv_dir_size(dir) >= g_srv.cfg.disk_quota ||
        srv_dir_max_file(dir) >= (int64_t)R->fsize_limit)
      R->quota_exceeded = 1;
  }
  int stopped =
      (WIFEXITED(status) && code == SP_EXIT_STOPPED) ||
      (WIFSIGNALED(status) && (WTERMSIG(status) == SIGTERM || WTERMSIG(status) == SIGINT));
  if (R->quota_exceeded) {
    snprintf(err, sizeof err,
             "disk quota exceeded: the job directory may hold at most %lld bytes (--disk-quota)",
             (long long)g_srv.cfg.disk_quota);
  } else if (R->cancel_requested) {
    snprintf(state, sizeof state, "%s", ST(CANCELLED));
  } else if (WIFEXITED(status) && code == SP_EXIT_OK && !R->done_seen &&
             R->be != &srv_backend_local) {
    /* srun (or the batch script) said 0, but the engine never said it
     * ended: it did not run (a step that failed to launch) */
    snprintf(err, sizeof err,
             "the batch job ended (status 0) but the engine never reported its end: see "
             "slurm.out and stderr.txt%s%s",
             last_stderr[0] ? ": " : "", last_stderr);
  } else if (WIFEXITED(status) && code == SP_EXIT_OK) {
    snprintf(state, sizeof state, "%s", ST(COMPLETED));
  } else if (shutting && (stopped || WIFSIGNALED(status))) {
    snprintf(state, sizeof state, "%s", ST(INTERRUPTED));
    snprintf(err, sizeof err, "daemon shutdown");
  } else if (R->walltime || (stopped && R->be != &srv_backend_local)) {
    /* the scheduler's time limit (--signal=TERM@GRACE: the engine
     * checkpointed): resubmitted to resume, up to --max-attempts runs */
    pthread_mutex_lock(&g_srv.lock);
    int attempts = job_attempts(R->id);
    pthread_mutex_unlock(&g_srv.lock);
    if (srv_job_has_checkpoint(R->id) && attempts < g_srv.cfg.max_attempts) {
      snprintf(state, sizeof state, "%s", ST(INTERRUPTED));
      snprintf(err, sizeof err, "time limit reached (run %d of at most %d); resubmitted to resume",
               attempts, g_srv.cfg.max_attempts);
      requeue = 1;
    } else {
      snprintf(err, sizeof err, "time limit reached %s(run %d, --max-attempts %d)",
               srv_job_has_checkpoint(R->id) ? "" : "with no checkpoint ", attempts,
               g_srv.cfg.max_attempts);
    }
  } else if (WIFEXITED(status) && code == SP_EXIT_FAILED) {
    snprintf(err, sizeof err, "engine failed: %s", detail[0] ? detail : "exit status 1");
  } else if (WIFEXITED(status) && code == SP_EXIT_USAGE) {
    snprintf(err, sizeof err, "engine rejected the job (exit 2): %s",
             detail[0] ? detail : "invalid spec or usage");
  } else if (stopped) {
    snprintf(err, sizeof err, "engine stopped by SIGTERM (not requested by spflowd)");
  } else if (WIFSIGNALED(status)) {
    snprintf(err, sizeof err, "engine killed by signal %d (%s)", WTERMSIG(status),
             strsignal(WTERMSIG(status)));
  } else {
    snprintf(err, sizeof err, "engine exited with status %d%s%s", code, detail[0] ? ": " : "",
             detail);
  }
  redact_paths(err, sizeof err);
  /* a shutdown leaves the (re)scan to the recovery of the next start */
  if (strcmp(state, ST(INTERRUPTED)) != 0 || requeue) srv_manifest_scan(R->id, 1);
  char now[32];
  srv_now_iso(now);
  pthread_mutex_lock(&g_srv.lock);
  R->reaped = 1;
  snprintf(R->final_state, sizeof R->final_state, "%s", requeue ? ST(QUEUED) : state);
  snprintf(R->final_error, sizeof R->final_error, "%s", err);
  for (int tries = 0;; tries++) {
    int rc = record_final(R, state, err, has_exit, code, now, requeue);
    if (rc <= 0) break; /* written, or the job is gone */
    if (tries == 0)
      srv_log("job %s: cannot record that it %s: the job database cannot be written (disk "
              "full?); retrying",
              R->id, state);
    if (reserve_release()) {
      srv_log("deleted DATA/reserve (%lld bytes) to record the job's end",
              (long long)RESERVE_BYTES);
      continue;
    }
    if (atomic_load(&g_srv.shutting_down) && tries > 3) break; /* recovery re-queues it */
    pthread_mutex_unlock(&g_srv.lock);
    sleep_s(1.0);
    pthread_mutex_lock(&g_srv.lock);
  }
  /* unlink from the runs list */
  for (srv_run **pp = &g_srv.runs; *pp; pp = &(*pp)->next)
    if (*pp == R) {
      *pp = R->next;
      break;
    }
  if (R->be == &srv_backend_local)
    g_srv.nrunning--;
  else
    g_srv.nslurm--;
  pthread_cond_broadcast(&g_srv.sched_cv);
  /* published under the lock, so state events keep the order of the
   * store's transitions (lock order: g_srv.lock, then the event ring's) */
  if (requeue) {
    /* not the end of the job: its event streams go on */
    srv_event_state_ex(R->id, state, err, NULL, 1);
    srv_event_state(R->id, ST(QUEUED), NULL);
  } else {
    srv_event_state(R->id, state, err[0] ? err : NULL);
  }
  pthread_mutex_unlock(&g_srv.lock);
  srv_log("job %s %s%s%s", R->id, state, err[0] ? ": " : "", err);
}

/* A run the next daemon takes over (Slurm, at shutdown): its offsets are
 * saved, the run stays recorded as it is. */
static void detach_run(srv_run *R) {
  pthread_mutex_lock(&g_srv.lock);
  srv_store_set_progress(R->id, R->progress_json, R->prog_off);
  for (srv_run **pp = &g_srv.runs; *pp; pp = &(*pp)->next)
    if (*pp == R) {
      *pp = R->next;
      break;
    }
  g_srv.nslurm--;
  pthread_cond_broadcast(&g_srv.sched_cv);
  pthread_mutex_unlock(&g_srv.lock);
  srv_log("job %s: left to the scheduler (%s); the next start re-attaches to it", R->id, R->handle);
}

static void *monitor(void *arg) {
  srv_run *R = arg;
  char dir[4400], errpath[4500], progpath[4500];
  srv_job_dir(R->id, dir, sizeof dir);
  snprintf(errpath, sizeof errpath, "%s/stderr.txt", dir);
  snprintf(progpath, sizeof progpath, "%s/progress.ndjson", dir);
  struct stat st0;
  off_t err_off = stat(errpath, &st0) == 0 ? st0.st_size : 0;
  char last_line[512] = "";
  size_t cap = 1 << 16;
  char *buf = malloc(cap);
  double next_quota = srv_now_mono() + g_srv.cfg.quota_check_s;
  double last_persist = 0;
  int status = 0, detach = 0;
  for (;;) {
    tail_progress(R, progpath, buf, cap, &last_persist);
    tail_stderr(R, errpath, &err_off, last_line, sizeof last_line);
    double now = srv_now_mono();
    pthread_mutex_lock(&g_srv.lock);
    if (R->ended || R->detach) {
      status = R->status;
      detach = !R->ended;
      pthread_mutex_unlock(&g_srv.lock);
      break;
    }
    if (g_srv.cfg.disk_quota > 0 && now >= next_quota && !R->quota_exceeded) {
      pthread_mutex_unlock(&g_srv.lock);
      int64_t used = srv_dir_size(dir);
      pthread_mutex_lock(&g_srv.lock);
      next_quota = now + g_srv.cfg.quota_check_s;
      if (used > g_srv.cfg.disk_quota && !R->ended) {
        R->quota_exceeded = 1;
        R->be->stop(R);
        if (!R->kill_deadline) R->kill_deadline = now + g_srv.cfg.cancel_grace_s;
        srv_log("job %s: disk quota exceeded (%lld > %lld bytes), stopping", R->id, (long long)used,
                (long long)g_srv.cfg.disk_quota);
      }
    }
    if (R->kill_deadline > 0 && now >= R->kill_deadline && R->be->kill) {
      R->be->kill(R);
      R->kill_deadline = -1; /* sent */
    }
    pthread_mutex_unlock(&g_srv.lock);
    sleep_s(0.05);
  }
  /* what the engine wrote last */
  tail_progress(R, progpath, buf, cap, &last_persist);
  tail_stderr(R, errpath, &err_off, last_line, sizeof last_line);
  free(buf);
  if (detach)
    detach_run(R);
  else
    finish_run(R, status, last_line);
  free(R->progress_json);
  free(R);
  return NULL;
}

static void start_monitor(srv_run *R) {
  pthread_attr_t at;
  pthread_attr_init(&at);
  pthread_attr_setdetachstate(&at, PTHREAD_CREATE_DETACHED);
  pthread_attr_setstacksize(&at, 1 << 20);
  pthread_create(&R->thread, &at, monitor, R);
  pthread_attr_destroy(&at);
}

/* ---- starting a run ---------------------------------------------------------- */

/* The job document's resources object (issue 11): what the backend asks
 * for.  The engine has validated it at submit; absent keys take the
 * daemon's defaults. */
static void launch_resources(const srv_job *j, srv_launch *L) {
  L->ranks = 1;
  L->threads = g_srv.cfg.threads;
  L->nodes = 1;
  L->walltime_s = g_srv.cfg.slurm_walltime_s;
  snprintf(L->partition, sizeof L->partition, "%s", g_srv.cfg.slurm_partition);
  cJSON *spec = srv_json_parse(j->spec_raw ? j->spec_raw : "{}");
  cJSON *res = cJSON_GetObjectItemCaseSensitive(spec, "resources");
  cJSON *v;
  if ((v = cJSON_GetObjectItemCaseSensitive(res, "ranks")) && cJSON_IsNumber(v))
    L->ranks = (int)v->valuedouble;
  if ((v = cJSON_GetObjectItemCaseSensitive(res, "threads")) && cJSON_IsNumber(v))
    L->threads = (int)v->valuedouble;
  if ((v = cJSON_GetObjectItemCaseSensitive(res, "nodes")) && cJSON_IsNumber(v))
    L->nodes = (int)v->valuedouble;
  if ((v = cJSON_GetObjectItemCaseSensitive(res, "walltime")) && cJSON_IsNumber(v))
    L->walltime_s = (int64_t)v->valuedouble;
  if ((v = cJSON_GetObjectItemCaseSensitive(res, "partition")) && cJSON_IsString(v))
    snprintf(L->partition, sizeof L->partition, "%s", v->valuestring);
  cJSON_Delete(spec);
}

/* Called with the lock held. */
static int start_job(srv_job *j, const srv_backend *be) {
  char dir[4400], spec[4500];
  srv_job_dir(j->id, dir, sizeof dir);
  snprintf(spec, sizeof spec, "%s/job.json", dir);
  srv_mkdirs(dir, 0700);
  struct stat st;
  if (stat(spec, &st) != 0) srv_write_file_atomic(spec, j->spec_raw, strlen(j->spec_raw), 0600);
  int resume = j->resume && srv_job_has_checkpoint(j->id);

  srv_launch L;
  memset(&L, 0, sizeof L);
  launch_resources(j, &L);
  char threads[32];
  snprintf(threads, sizeof threads, "%d", L.threads);
  const char *argv[16];
  int a = 0;
  argv[a++] = g_srv.cfg.engine;
  argv[a++] = "run";
  argv[a++] = "job.json"; /* relative to the job directory, the engine's cwd */
  argv[a++] = "--out";
  argv[a++] = ".";
  argv[a++] = "--progress";
  argv[a++] = "ndjson:@progress.ndjson";
  if (resume) {
    argv[a++] = "--resume";
    argv[a++] = "checkpoint.h5";
  } else {
    argv[a++] = "--force"; /* a restart from step 0 replaces the partial results */
  }
  if (L.threads > 0) {
    argv[a++] = "--threads";
    argv[a++] = threads;
  }
  argv[a] = NULL;
  L.dir = dir;
  L.argv = argv;

  /* the quota as a hard limit: no file may grow past what is left of it */
  L.fsize = -1;
  if (g_srv.cfg.disk_quota > 0) {
    int64_t left = g_srv.cfg.disk_quota - srv_dir_size(dir);
    L.fsize = left > 0 ? left : 1;
  }
  /* the progress of this run starts where the file ends now */
  char progpath[4500];
  snprintf(progpath, sizeof progpath, "%s/progress.ndjson", dir);
  srv_run *R = calloc(1, sizeof *R);
  snprintf(R->id, sizeof R->id, "%s", j->id);
  R->be = be;
  R->last_step = -1;
  R->prog_off = stat(progpath, &st) == 0 ? (int64_t)st.st_size : 0;
  R->fsize_limit = L.fsize < 0 ? INT64_MAX : L.fsize;
  char err[512] = "";
  if (be->submit(R, &L, err, sizeof err) != 0) {
    srv_log("job %s: %s backend: %s", j->id, be->name, err);
    free(R);
    return -1;
  }
  R->next = g_srv.runs;
  g_srv.runs = R;
  if (be == &srv_backend_local)
    g_srv.nrunning++;
  else
    g_srv.nslurm++;

  /* a local engine runs now; a scheduler's job is queued there until it
   * starts (poll moves it to running) */
  int now_running = be == &srv_backend_local;
  snprintf(j->state, sizeof j->state, "%s", now_running ? ST(RUNNING) : ST(QUEUED));
  j->attempt++;
  j->resume = 0;
  j->pid = R->pid;
  j->pid_start = R->pid > 0 ? srv_proc_start_time(R->pid) : 0;
  j->has_exit = 0;
  snprintf(j->handle, sizeof j->handle, "%s", R->handle);
  snprintf(j->reason, sizeof j->reason, "%s", R->reason);
  j->progress_off = R->prog_off;
  free(j->error);
  j->error = NULL;
  if (now_running) srv_now_iso(j->started_at);
  j->finished_at[0] = 0;
  free(j->progress);
  j->progress = NULL;
  srv_store_update(j);
  srv_log("job %s %s (%s, attempt %d%s)", j->id, now_running ? "started" : "submitted", R->handle,
          j->attempt, resume ? ", resuming from checkpoint" : "");
  start_monitor(R);
  return now_running ? 1 : 0;
}

static void *scheduler(void *arg) {
  (void)arg;
  const srv_backend *bes[2] = {&srv_backend_local, &srv_backend_slurm};
  pthread_mutex_lock(&g_srv.lock);
  while (!atomic_load(&g_srv.shutting_down)) {
    srv_reserve_make();
    for (int b = 0; b < 2; b++) {
      const srv_backend *be = bes[b];
      int *count = be == &srv_backend_local ? &g_srv.nrunning : &g_srv.nslurm;
      int limit = be == &srv_backend_local ? g_srv.cfg.max_running : g_srv.cfg.slurm_max_jobs;
      while (*count < limit && !atomic_load(&g_srv.shutting_down)) {
        srv_job j;
        if (srv_store_next_queued(be->name, &j) != 0) break;
        char id[SRV_ID_LEN + 1];
        snprintf(id, sizeof id, "%s", j.id);
        int rc = srv_backend_find(be->name) ? start_job(&j, be) : -1;
        const char *why = srv_backend_find(be->name)
                              ? "could not start the engine"
                              : "its backend is not enabled in this daemon (spflowd --backend)";
        if (rc < 0) srv_store_set_state(id, ST(FAILED), why);
        if (rc != 0) srv_event_state(id, rc > 0 ? ST(RUNNING) : ST(FAILED), rc > 0 ? NULL : why);
        if (rc == 0) srv_event_state(id, ST(QUEUED), NULL);
        srv_job_free(&j);
      }
    }
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    ts.tv_sec += 1;
    pthread_cond_timedwait(&g_srv.sched_cv, &g_srv.lock, &ts);
  }
  pthread_mutex_unlock(&g_srv.lock);
  return NULL;
}

/* Every tick of a backend, one poll call with all of its live runs. */
static void *poller(void *arg) {
  (void)arg;
  const srv_backend *bes[2] = {&srv_backend_local, &srv_backend_slurm};
  double next[2] = {0, 0};
  int cap = 16;
  srv_run **arr = malloc((size_t)cap * sizeof *arr);
  while (!atomic_load(&g_srv.poller_stop)) {
    for (int b = 0; b < 2; b++) {
      double now = srv_now_mono();
      if (now < next[b]) continue;
      next[b] = now + (b == 0 ? bes[b]->tick_s : g_srv.cfg.slurm_poll_s);
      int n = 0;
      pthread_mutex_lock(&g_srv.lock);
      for (srv_run *R = g_srv.runs; R; R = R->next) {
        if (R->be != bes[b] || R->ended || R->detach) continue;
        if (n == cap) {
          cap *= 2;
          arr = realloc(arr, (size_t)cap * sizeof *arr);
        }
        arr[n++] = R;
      }
      pthread_mutex_unlock(&g_srv.lock);
      /* a run is freed only by its monitor, after poll set ended or at
       * detach, which waits for this thread to stop */
      if (n) bes[b]->poll(arr, n);
    }
    sleep_s(0.02);
  }
  free(arr);
  return NULL;
}

int srv_queue_start(void) {
  atomic_store(&g_srv.poller_stop, 0);
  if (pthread_create(&g_srv.poll_thread, NULL, poller, NULL) != 0) return -1;
  return pthread_create(&g_srv.sched_thread, NULL, scheduler, NULL) == 0 ? 0 : -1;
}

void srv_queue_kick(void) {
  pthread_mutex_lock(&g_srv.lock);
  pthread_cond_broadcast(&g_srv.sched_cv);
  pthread_mutex_unlock(&g_srv.lock);
}

static void wait_until(int *count, double until) {
  while (*count > 0 && srv_now_mono() < until) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    ts.tv_nsec += 100000000L;
    if (ts.tv_nsec >= 1000000000L) {
      ts.tv_sec++;
      ts.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&g_srv.sched_cv, &g_srv.lock, &ts);
  }
}

/* Local engines are stopped (they checkpoint and resume at the next start);
 * jobs handed to a scheduler go on there: the next daemon re-attaches. */
void srv_queue_stop(void) {
  pthread_mutex_lock(&g_srv.lock);
  pthread_cond_broadcast(&g_srv.sched_cv);
  pthread_mutex_unlock(&g_srv.lock);
  pthread_join(g_srv.sched_thread, NULL);
  double now = srv_now_mono();
  pthread_mutex_lock(&g_srv.lock);
  for (srv_run *R = g_srv.runs; R; R = R->next) {
    if (R->be != &srv_backend_local || R->ended) continue;
    R->be->stop(R);
    if (R->kill_deadline <= 0) R->kill_deadline = now + g_srv.cfg.cancel_grace_s;
  }
  wait_until(&g_srv.nrunning, now + g_srv.cfg.cancel_grace_s + 5);
  pthread_mutex_unlock(&g_srv.lock);
  atomic_store(&g_srv.poller_stop, 1);
  pthread_join(g_srv.poll_thread, NULL);
  pthread_mutex_lock(&g_srv.lock);
  for (srv_run *R = g_srv.runs; R; R = R->next)
    if (R->be != &srv_backend_local) R->detach = 1;
  wait_until(&g_srv.nslurm, srv_now_mono() + 10);
  pthread_mutex_unlock(&g_srv.lock);
}

/* 0 done, 1 no such job, -1 the store could not be written. */
int srv_queue_cancel(const char *id, int *was_running) {
  *was_running = 0;
  pthread_mutex_lock(&g_srv.lock);
  srv_job j;
  int rc = srv_store_get(id, &j);
  if (rc != 0) {
    pthread_mutex_unlock(&g_srv.lock);
    return 1;
  }
  srv_run *live = NULL;
  for (srv_run *R = g_srv.runs; R; R = R->next)
    if (!strcmp(R->id, id)) live = R;
  const char *publish = NULL;
  int orphan = !live && (!strcmp(j.state, ST(RUNNING)) || !strcmp(j.state, ST(CANCELLING)));
  if (!live && (!strcmp(j.state, ST(QUEUED)) || orphan)) {
    /* queued, or recorded running with no engine behind it: nothing to stop */
    snprintf(j.state, sizeof j.state, "%s", ST(CANCELLED));
    srv_now_iso(j.finished_at);
    j.pid = 0;
    if (srv_store_update(&j) != 0) rc = -1;
    publish = rc == 0 ? ST(CANCELLED) : NULL;
  } else if (live && !live->reaped) {
    *was_running = 1;
    if (!live->cancel_requested) {
      live->cancel_requested = 1;
      live->be->stop(live);
      if (live->kill_deadline == 0) live->kill_deadline = srv_now_mono() + g_srv.cfg.cancel_grace_s;
    }
    if (!strcmp(j.state, ST(RUNNING)) || !strcmp(j.state, ST(QUEUED))) {
      if (srv_store_set_state(id, ST(CANCELLING), NULL) != 0) rc = -1;
      publish = ST(CANCELLING);
    }
  } /* else finished (or its end is being recorded): cancel changes nothing */
  srv_job_free(&j);
  if (publish) srv_event_state(id, publish, NULL);
  pthread_mutex_unlock(&g_srv.lock);
  return rc;
}

/* The final state of a run whose end is not yet in the store (disk full):
 * 1 with state/error filled, else 0. */
int srv_queue_final(const char *id, char state[16], char *error, size_t n) {
  int found = 0;
  pthread_mutex_lock(&g_srv.lock);
  for (srv_run *R = g_srv.runs; R; R = R->next)
    if (!strcmp(R->id, id) && R->reaped) {
      snprintf(state, 16, "%s", R->final_state);
      snprintf(error, n, "%s", R->final_error);
      found = 1;
    }
  pthread_mutex_unlock(&g_srv.lock);
  return found;
}

char *srv_queue_progress(const char *id) {
  char *s = NULL;
  pthread_mutex_lock(&g_srv.lock);
  for (srv_run *R = g_srv.runs; R; R = R->next)
    if (!strcmp(R->id, id) && R->progress_json) s = strdup(R->progress_json);
  pthread_mutex_unlock(&g_srv.lock);
  return s;
}

/* A job the scheduler still has (Slurm): a run and its monitor again, from
 * the saved progress offset; the poller then sees how it goes on. */
static void reattach(srv_job *j, const srv_backend *be) {
  srv_run *R = calloc(1, sizeof *R);
  snprintf(R->id, sizeof R->id, "%s", j->id);
  snprintf(R->handle, sizeof R->handle, "%s", j->handle);
  R->be = be;
  R->last_step = -1;
  R->prog_off = j->progress_off;
  R->fsize_limit = INT64_MAX;
  R->seen_running = !strcmp(j->state, ST(RUNNING));
  R->cancel_requested = !strcmp(j->state, ST(CANCELLING));
  snprintf(R->reason, sizeof R->reason, "%s", j->reason);
  if (j->progress) R->progress_json = strdup(j->progress);
  if (be->recover(R) != 1) {
    /* gone without a trace: the poller records how it ended */
    srv_log("job %s: %s is not known to the scheduler any more", j->id, j->handle);
  }
  pthread_mutex_lock(&g_srv.lock);
  R->next = g_srv.runs;
  g_srv.runs = R;
  g_srv.nslurm++;
  pthread_mutex_unlock(&g_srv.lock);
  srv_log("job %s: re-attached to %s (%s)", j->id, j->handle, j->state);
  start_monitor(R);
}

/* Crash recovery, before the scheduler and the HTTP server start.  Jobs
 * handed to Slurm are re-attached (never cancelled).  Local engines of jobs
 * recorded running are stopped (SIGTERM: they checkpoint; SIGKILL after
 * the grace period), since no one can wait for them any more; the jobs
 * become interrupted and are re-queued, resuming from checkpoint.h5 when
 * there is one and from step 0 otherwise. */
void srv_queue_recover(void) {
  const char *states[] = {ST(RUNNING), ST(CANCELLING), ST(INTERRUPTED), ST(QUEUED)};
  for (int s = 0; s < 4; s++) {
    char(*ids)[SRV_ID_LEN + 1] = NULL;
    int n = 0;
    pthread_mutex_lock(&g_srv.lock);
    srv_store_ids_in_state(states[s], &ids, &n);
    pthread_mutex_unlock(&g_srv.lock);
    for (int i = 0; i < n; i++) {
      srv_job j;
      pthread_mutex_lock(&g_srv.lock);
      int rc = srv_store_get(ids[i], &j);
      pthread_mutex_unlock(&g_srv.lock);
      if (rc != 0) continue;
      if (strcmp(j.backend, "local") != 0 && j.handle[0]) {
        const srv_backend *be = srv_backend_find(j.backend);
        if (be) {
          reattach(&j, be);
        } else {
          srv_log("job %s: handed to %s (%s), but this daemon has no --backend %s; left as it is",
                  j.id, j.backend, j.handle, j.backend);
        }
        srv_job_free(&j);
        continue;
      }
      if (s == 3) { /* queued, not yet started: stays queued, in order */
        srv_job_free(&j);
        continue;
      }
      srv_run tmp;
      memset(&tmp, 0, sizeof tmp);
      snprintf(tmp.id, sizeof tmp.id, "%s", j.id);
      if (j.handle[0])
        snprintf(tmp.handle, sizeof tmp.handle, "%s", j.handle);
      else /* a database of an older daemon */
        snprintf(tmp.handle, sizeof tmp.handle, "local:%lld:%lld", (long long)j.pid,
                 (long long)j.pid_start);
      srv_backend_local.recover(&tmp);
      srv_manifest_scan(j.id, 1);
      pthread_mutex_lock(&g_srv.lock);
      j.pid = 0;
      j.pid_start = 0;
      j.handle[0] = 0;
      free(j.error);
      j.error = NULL;
      if (!strcmp(states[s], ST(CANCELLING))) {
        snprintf(j.state, sizeof j.state, "%s", ST(CANCELLED));
        srv_now_iso(j.finished_at);
      } else {
        j.resume = srv_job_has_checkpoint(j.id);
        snprintf(j.state, sizeof j.state, "%s", ST(QUEUED));
        srv_log("job %s interrupted; re-queued to %s", j.id,
                j.resume ? "resume from its checkpoint" : "restart from step 0");
      }
      srv_store_update(&j);
      pthread_mutex_unlock(&g_srv.lock);
      if (strcmp(j.state, ST(QUEUED)) == 0)
        srv_event_state(j.id, ST(INTERRUPTED), "daemon restart");
      srv_event_state(j.id, j.state, NULL);
      srv_job_free(&j);
    }
    free(ids);
  }
}

void srv_queue_sched_update(srv_run *R, int running, const char *reason) {
  pthread_mutex_lock(&g_srv.lock);
  snprintf(R->sched_state, sizeof R->sched_state, "%s", running ? "RUNNING" : "PENDING");
  if (running && !R->seen_running) {
    R->seen_running = 1;
    R->reason[0] = 0;
    srv_job j;
    if (srv_store_get(R->id, &j) == 0) {
      int was_queued = !strcmp(j.state, ST(QUEUED));
      if (was_queued) snprintf(j.state, sizeof j.state, "%s", ST(RUNNING));
      srv_now_iso(j.started_at);
      j.reason[0] = 0;
      srv_store_update(&j);
      if (was_queued) srv_event_state(R->id, ST(RUNNING), NULL);
      srv_log("job %s running (%s)", R->id, R->handle);
      srv_job_free(&j);
    }
  } else if (!running && strcmp(R->reason, reason) != 0) {
    snprintf(R->reason, sizeof R->reason, "%s", reason);
    srv_store_set_sched(R->id, R->handle, reason);
    srv_job j;
    memset(&j, 0, sizeof j);
    if (srv_store_get(R->id, &j) == 0 && !strcmp(j.state, ST(QUEUED)))
      srv_event_state_ex(R->id, ST(QUEUED), NULL, reason, 0);
    srv_job_free(&j);
  }
  pthread_mutex_unlock(&g_srv.lock);
}

int srv_queue_sched(const char *id, char state[24], char *reason, size_t n) {
  int found = 0;
  pthread_mutex_lock(&g_srv.lock);
  for (srv_run *R = g_srv.runs; R; R = R->next)
    if (!strcmp(R->id, id)) {
      snprintf(state, 24, "%s", R->sched_state);
      snprintf(reason, n, "%s", R->reason);
      found = 1;
    }
  pthread_mutex_unlock(&g_srv.lock);
  return found;
}

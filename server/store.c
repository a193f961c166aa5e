/* spflowd: job records and file manifests in SQLite.
 *
 * WAL + synchronous=FULL: a committed insert is on disk before the 201 goes
 * out, so it survives kill -9 and a power cut.  One connection, used under
 * g_srv.lock (every function here expects the lock held).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sqlite3.h>

#include "srv.h"

static sqlite3 *db;

static const char *schema_sql =
    "CREATE TABLE IF NOT EXISTS jobs("
    " seq INTEGER PRIMARY KEY AUTOINCREMENT,"
    " id TEXT UNIQUE NOT NULL,"
    " state TEXT NOT NULL,"
    " priority INTEGER NOT NULL DEFAULT 0,"
    " attempt INTEGER NOT NULL DEFAULT 0,"
    " resume INTEGER NOT NULL DEFAULT 0,"
    " pid INTEGER NOT NULL DEFAULT 0,"
    " pid_start INTEGER NOT NULL DEFAULT 0,"
    " exit_code INTEGER,"
    " name TEXT NOT NULL DEFAULT '',"
    " created_at TEXT NOT NULL DEFAULT '',"
    " started_at TEXT NOT NULL DEFAULT '',"
    " finished_at TEXT NOT NULL DEFAULT '',"
    " updated_at TEXT NOT NULL DEFAULT '',"
    " error TEXT,"
    " spec_raw TEXT NOT NULL,"
    " spec_resolved TEXT,"
    " progress TEXT,"
    " idem_key TEXT UNIQUE,"
    " idem_hash TEXT NOT NULL DEFAULT '',"
    " mode TEXT NOT NULL DEFAULT '',"
    " snapshots TEXT,"
    " backend TEXT NOT NULL DEFAULT 'local',"
    " handle TEXT NOT NULL DEFAULT '',"
    " reason TEXT NOT NULL DEFAULT '',"
    " progress_off INTEGER NOT NULL DEFAULT 0);"
    "CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, priority, seq);"
    "CREATE TABLE IF NOT EXISTS files("
    " job_id TEXT NOT NULL, name TEXT NOT NULL, size INTEGER NOT NULL,"
    " sha256 TEXT NOT NULL, media_type TEXT NOT NULL, step INTEGER,"
    " mtime_ns INTEGER NOT NULL DEFAULT 0,"
    " PRIMARY KEY(job_id, name));"
    "CREATE TABLE IF NOT EXISTS sessions("
    " hash TEXT PRIMARY KEY, token_hash TEXT NOT NULL, expires INTEGER NOT NULL);";

int srv_store_open(const char *path) {
  if (sqlite3_open_v2(path, &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      NULL) != SQLITE_OK) {
    srv_log("cannot open %s: %s", path, db ? sqlite3_errmsg(db) : "?");
    return -1;
  }
  sqlite3_busy_timeout(db, 5000);
  char *err = NULL;
  if (sqlite3_exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;", NULL, NULL, &err) !=
          SQLITE_OK ||
      sqlite3_exec(db, schema_sql, NULL, NULL, &err) != SQLITE_OK) {
    srv_log("store init: %s", err ? err : "?");
    sqlite3_free(err);
    return -1;
  }
  /* databases of older daemons lack files.mtime_ns (the error when it is
   * there already is expected) */
  sqlite3_exec(db, "ALTER TABLE files ADD COLUMN mtime_ns INTEGER NOT NULL DEFAULT 0", NULL, NULL,
               NULL);
  /* ... and the execution backend's columns (issue 11) */
  static const char *const added[] = {
      "ALTER TABLE jobs ADD COLUMN backend TEXT NOT NULL DEFAULT 'local'",
      "ALTER TABLE jobs ADD COLUMN handle TEXT NOT NULL DEFAULT ''",
      "ALTER TABLE jobs ADD COLUMN reason TEXT NOT NULL DEFAULT ''",
      "ALTER TABLE jobs ADD COLUMN progress_off INTEGER NOT NULL DEFAULT 0"};
  for (size_t i = 0; i < sizeof added / sizeof added[0]; i++)
    sqlite3_exec(db, added[i], NULL, NULL, NULL);
  return 0;
}

void srv_store_close(void) {
  if (db) sqlite3_close(db);
  db = NULL;
}

void srv_job_free(srv_job *j) {
  if (!j) return;
  free(j->error);
  free(j->spec_raw);
  free(j->spec_resolved);
  free(j->progress);
  free(j->idem_key);
  free(j->snapshots);
  memset(j, 0, sizeof *j);
}

static char *dup_col(sqlite3_stmt *st, int i) {
  const unsigned char *t = sqlite3_column_text(st, i);
  return t ? strdup((const char *)t) : NULL;
}

static void copy_col(sqlite3_stmt *st, int i, char *dst, size_t n) {
  const unsigned char *t = sqlite3_column_text(st, i);
  snprintf(dst, n, "%s", t ? (const char *)t : "");
}

#define JOB_COLS                                                                                   \
  "seq,id,state,priority,attempt,resume,pid,pid_start,exit_code,name,created_at,"                  \
  "started_at,finished_at,updated_at,error,spec_raw,spec_resolved,progress,idem_key,"              \
  "idem_hash,mode,snapshots,backend,handle,reason,progress_off"

static void row_to_job(sqlite3_stmt *st, srv_job *j, int with_spec) {
  memset(j, 0, sizeof *j);
  j->seq = sqlite3_column_int64(st, 0);
  copy_col(st, 1, j->id, sizeof j->id);
  copy_col(st, 2, j->state, sizeof j->state);
  j->priority = sqlite3_column_int(st, 3);
  j->attempt = sqlite3_column_int(st, 4);
  j->resume = sqlite3_column_int(st, 5);
  j->pid = sqlite3_column_int64(st, 6);
  j->pid_start = sqlite3_column_int64(st, 7);
  j->has_exit = sqlite3_column_type(st, 8) != SQLITE_NULL;
  j->exit_code = sqlite3_column_int(st, 8);
  copy_col(st, 9, j->name, sizeof j->name);
  copy_col(st, 10, j->created_at, sizeof j->created_at);
  copy_col(st, 11, j->started_at, sizeof j->started_at);
  copy_col(st, 12, j->finished_at, sizeof j->finished_at);
  copy_col(st, 13, j->updated_at, sizeof j->updated_at);
  j->error = dup_col(st, 14);
  if (with_spec) {
    j->spec_raw = dup_col(st, 15);
    j->spec_resolved = dup_col(st, 16);
  }
  j->progress = dup_col(st, 17);
  j->idem_key = dup_col(st, 18);
  copy_col(st, 19, j->idem_hash, sizeof j->idem_hash);
  copy_col(st, 20, j->mode, sizeof j->mode);
  j->snapshots = dup_col(st, 21);
  copy_col(st, 22, j->backend, sizeof j->backend);
  copy_col(st, 23, j->handle, sizeof j->handle);
  copy_col(st, 24, j->reason, sizeof j->reason);
  j->progress_off = sqlite3_column_int64(st, 25);
}

static int step_done(sqlite3_stmt *st) {
  int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) {
    srv_log("store: %s", sqlite3_errmsg(db));
    return -1;
  }
  return 0;
}

static void bind_text_or_null(sqlite3_stmt *st, int i, const char *s) {
  if (s)
    sqlite3_bind_text(st, i, s, -1, SQLITE_TRANSIENT);
  else
    sqlite3_bind_null(st, i);
}

int srv_store_insert(const srv_job *j) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db,
                         "INSERT INTO jobs(id,state,priority,attempt,resume,name,created_at,"
                         "updated_at,spec_raw,spec_resolved,idem_key,idem_hash,mode,backend)"
                         " VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                         -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, j->id, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, j->state, -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(st, 3, j->priority);
  sqlite3_bind_int(st, 4, j->attempt);
  sqlite3_bind_int(st, 5, j->resume);
  sqlite3_bind_text(st, 6, j->name, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 7, j->created_at, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 8, j->created_at, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 9, j->spec_raw, -1, SQLITE_TRANSIENT);
  bind_text_or_null(st, 10, j->spec_resolved);
  bind_text_or_null(st, 11, j->idem_key);
  sqlite3_bind_text(st, 12, j->idem_hash, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 13, j->mode, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 14, j->backend[0] ? j->backend : "local", -1, SQLITE_TRANSIENT);
  return step_done(st);
}

static int get_where(const char *where, const char *arg, srv_job *out) {
  char sql[512];
  snprintf(sql, sizeof sql, "SELECT " JOB_COLS " FROM jobs WHERE %s", where);
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, sql, -1, &st, NULL) != SQLITE_OK) return -1;
  if (arg) sqlite3_bind_text(st, 1, arg, -1, SQLITE_TRANSIENT);
  int rc = sqlite3_step(st);
  int ret = 1;
  if (rc == SQLITE_ROW) {
    row_to_job(st, out, 1);
    ret = 0;
  } else if (rc != SQLITE_DONE) {
    ret = -1;
  }
  sqlite3_finalize(st);
  return ret;
}

int srv_store_get(const char *id, srv_job *out) { return get_where("id=?", id, out); }

int srv_store_find_idem(const char *key, srv_job *out) { return get_where("idem_key=?", key, out); }

int srv_store_next_queued(const char *backend, srv_job *out) {
  /* a job handed to a scheduler (handle set) waits there, not here */
  return get_where("state='queued' AND handle='' AND backend=? ORDER BY priority DESC, seq ASC "
                   "LIMIT 1",
                   backend, out);
}

int srv_store_set_state(const char *id, const char *state, const char *error) {
  char now[32];
  srv_now_iso(now);
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "UPDATE jobs SET state=?, error=?, updated_at=? WHERE id=?", -1, &st,
                         NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, state, -1, SQLITE_TRANSIENT);
  bind_text_or_null(st, 2, error);
  sqlite3_bind_text(st, 3, now, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 4, id, -1, SQLITE_TRANSIENT);
  return step_done(st);
}

int srv_store_update(const srv_job *j) {
  char now[32];
  srv_now_iso(now);
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db,
                         "UPDATE jobs SET state=?,priority=?,attempt=?,resume=?,pid=?,pid_start=?,"
                         "exit_code=?,started_at=?,finished_at=?,updated_at=?,error=?,"
                         "spec_raw=?,spec_resolved=?,progress=?,backend=?,handle=?,reason=?,"
                         "progress_off=? WHERE id=?",
                         -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, j->state, -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(st, 2, j->priority);
  sqlite3_bind_int(st, 3, j->attempt);
  sqlite3_bind_int(st, 4, j->resume);
  sqlite3_bind_int64(st, 5, j->pid);
  sqlite3_bind_int64(st, 6, j->pid_start);
  if (j->has_exit)
    sqlite3_bind_int(st, 7, j->exit_code);
  else
    sqlite3_bind_null(st, 7);
  sqlite3_bind_text(st, 8, j->started_at, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 9, j->finished_at, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 10, now, -1, SQLITE_TRANSIENT);
  bind_text_or_null(st, 11, j->error);
  sqlite3_bind_text(st, 12, j->spec_raw ? j->spec_raw : "{}", -1, SQLITE_TRANSIENT);
  bind_text_or_null(st, 13, j->spec_resolved);
  bind_text_or_null(st, 14, j->progress);
  sqlite3_bind_text(st, 15, j->backend[0] ? j->backend : "local", -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 16, j->handle, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 17, j->reason, -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 18, j->progress_off);
  sqlite3_bind_text(st, 19, j->id, -1, SQLITE_TRANSIENT);
  return step_done(st);
}

int srv_store_set_progress(const char *id, const char *progress_json, int64_t offset) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "UPDATE jobs SET progress=?, progress_off=? WHERE id=?", -1, &st,
                         NULL) != SQLITE_OK)
    return -1;
  bind_text_or_null(st, 1, progress_json);
  sqlite3_bind_int64(st, 2, offset);
  sqlite3_bind_text(st, 3, id, -1, SQLITE_TRANSIENT);
  return step_done(st);
}

int srv_store_set_sched(const char *id, const char *handle, const char *reason) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "UPDATE jobs SET handle=?, reason=? WHERE id=?", -1, &st, NULL) !=
      SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, handle, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, reason, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 3, id, -1, SQLITE_TRANSIENT);
  return step_done(st);
}

int srv_store_add_snapshot(const char *id, int64_t step) {
  srv_job j;
  if (srv_store_get(id, &j) != 0) return -1;
  cJSON *arr = srv_json_parse(j.snapshots ? j.snapshots : "[]");
  if (!cJSON_IsArray(arr)) {
    cJSON_Delete(arr);
    arr = cJSON_CreateArray();
  }
  int pos = 0, dup = 0;
  cJSON *it;
  cJSON_ArrayForEach(it, arr) {
    if ((int64_t)it->valuedouble == step) dup = 1;
    if ((int64_t)it->valuedouble < step) pos++;
  }
  int rc = 0;
  if (!dup) {
    cJSON_InsertItemInArray(arr, pos, cJSON_CreateNumber((double)step));
    char *text = srv_json_print(arr);
    sqlite3_stmt *st;
    rc = -1;
    if (sqlite3_prepare_v2(db, "UPDATE jobs SET snapshots=? WHERE id=?", -1, &st, NULL) ==
        SQLITE_OK) {
      sqlite3_bind_text(st, 1, text, -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(st, 2, id, -1, SQLITE_TRANSIENT);
      rc = step_done(st);
    }
    free(text);
  }
  cJSON_Delete(arr);
  srv_job_free(&j);
  return rc;
}

int srv_store_delete(const char *id) {
  if (srv_store_clear_files(id) != 0) return -1;
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "DELETE FROM jobs WHERE id=?", -1, &st, NULL) != SQLITE_OK) return -1;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
  return step_done(st);
}

int srv_store_count_state(const char *state) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "SELECT count(*) FROM jobs WHERE state=?", -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, state, -1, SQLITE_TRANSIENT);
  int n = -1;
  if (sqlite3_step(st) == SQLITE_ROW) n = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  return n;
}

int srv_store_list(const char *const *states, int nstates, int64_t before_seq, int limit,
                   srv_job **items, int *count) {
  char sql[1024];
  int off = snprintf(sql, sizeof sql, "SELECT " JOB_COLS " FROM jobs WHERE 1=1");
  if (before_seq > 0) off += snprintf(sql + off, sizeof sql - (size_t)off, " AND seq<?");
  if (nstates > 0) {
    off += snprintf(sql + off, sizeof sql - (size_t)off, " AND state IN (");
    for (int i = 0; i < nstates; i++)
      off += snprintf(sql + off, sizeof sql - (size_t)off, i ? ",?" : "?");
    off += snprintf(sql + off, sizeof sql - (size_t)off, ")");
  }
  snprintf(sql + off, sizeof sql - (size_t)off, " ORDER BY seq DESC LIMIT ?");
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, sql, -1, &st, NULL) != SQLITE_OK) return -1;
  int b = 1;
  if (before_seq > 0) sqlite3_bind_int64(st, b++, before_seq);
  for (int i = 0; i < nstates; i++)
    sqlite3_bind_text(st, b++, states[i], -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(st, b, limit);
  srv_job *arr = calloc((size_t)limit + 1, sizeof *arr);
  int n = 0, rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW && n < limit)
    row_to_job(st, &arr[n++], 0);
  sqlite3_finalize(st);
  *items = arr;
  *count = n;
  return 0;
}

int srv_store_ids_in_state(const char *state, char (**ids)[SRV_ID_LEN + 1], int *count) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "SELECT id FROM jobs WHERE state=? ORDER BY seq", -1, &st, NULL) !=
      SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, state, -1, SQLITE_TRANSIENT);
  int cap = 16, n = 0;
  char(*arr)[SRV_ID_LEN + 1] = malloc((size_t)cap * sizeof *arr);
  while (sqlite3_step(st) == SQLITE_ROW) {
    if (n == cap) {
      cap *= 2;
      arr = realloc(arr, (size_t)cap * sizeof *arr);
    }
    copy_col(st, 0, arr[n++], SRV_ID_LEN + 1);
  }
  sqlite3_finalize(st);
  *ids = arr;
  *count = n;
  return 0;
}

int srv_store_put_file(const char *id, const srv_file *f) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db,
                         "INSERT OR REPLACE INTO files(job_id,name,size,sha256,media_type,step,"
                         "mtime_ns) VALUES(?,?,?,?,?,?,?)",
                         -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, f->name, -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 3, f->size);
  sqlite3_bind_text(st, 4, f->sha256, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 5, f->media_type, -1, SQLITE_TRANSIENT);
  if (f->step >= 0)
    sqlite3_bind_int64(st, 6, f->step);
  else
    sqlite3_bind_null(st, 6);
  sqlite3_bind_int64(st, 7, f->mtime_ns);
  return step_done(st);
}

static void row_to_file(sqlite3_stmt *st, srv_file *f) {
  copy_col(st, 0, f->name, sizeof f->name);
  f->size = sqlite3_column_int64(st, 1);
  copy_col(st, 2, f->sha256, sizeof f->sha256);
  copy_col(st, 3, f->media_type, sizeof f->media_type);
  f->step = sqlite3_column_type(st, 4) == SQLITE_NULL ? -1 : sqlite3_column_int64(st, 4);
  f->mtime_ns = sqlite3_column_int64(st, 5);
}

int srv_store_get_file(const char *id, const char *name, srv_file *out) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db,
                         "SELECT name,size,sha256,media_type,step,mtime_ns FROM files"
                         " WHERE job_id=? AND name=?",
                         -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, name, -1, SQLITE_TRANSIENT);
  int ret = 1;
  if (sqlite3_step(st) == SQLITE_ROW) {
    row_to_file(st, out);
    ret = 0;
  }
  sqlite3_finalize(st);
  return ret;
}

int srv_store_list_files(const char *id, srv_file **items, int *count) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db,
                         "SELECT name,size,sha256,media_type,step,mtime_ns FROM files"
                         " WHERE job_id=? ORDER BY name",
                         -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
  int cap = 16, n = 0;
  srv_file *arr = malloc((size_t)cap * sizeof *arr);
  while (sqlite3_step(st) == SQLITE_ROW) {
    if (n == cap) {
      cap *= 2;
      arr = realloc(arr, (size_t)cap * sizeof *arr);
    }
    row_to_file(st, &arr[n++]);
  }
  sqlite3_finalize(st);
  *items = arr;
  *count = n;
  return 0;
}

int srv_store_clear_files(const char *id) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "DELETE FROM files WHERE job_id=?", -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
  return step_done(st);
}

/* ---- browser sessions: sha256 of the cookie value, never the value ---- */

int srv_store_session_put(const char *hash, const char *token_hash, int64_t expires, int64_t now,
                          int keep) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "DELETE FROM sessions WHERE expires<=? OR token_hash<>?", -1, &st,
                         NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_int64(st, 1, now);
  sqlite3_bind_text(st, 2, token_hash, -1, SQLITE_TRANSIENT);
  if (step_done(st) != 0) return -1;
  /* the oldest go first when there are too many */
  if (sqlite3_prepare_v2(db,
                         "DELETE FROM sessions WHERE hash IN (SELECT hash FROM sessions "
                         "ORDER BY expires DESC LIMIT -1 OFFSET ?)",
                         -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_int(st, 1, keep - 1);
  if (step_done(st) != 0) return -1;
  if (sqlite3_prepare_v2(db, "INSERT INTO sessions(hash,token_hash,expires) VALUES(?,?,?)", -1, &st,
                         NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, hash, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, token_hash, -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 3, expires);
  return step_done(st);
}

int srv_store_session_check(const char *hash, const char *token_hash, int64_t now) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "SELECT 1 FROM sessions WHERE hash=? AND token_hash=? AND expires>?",
                         -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, hash, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, token_hash, -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 3, now);
  int rc = sqlite3_step(st) == SQLITE_ROW ? 0 : 1;
  sqlite3_finalize(st);
  return rc;
}

int srv_store_session_delete(const char *hash) {
  sqlite3_stmt *st;
  if (sqlite3_prepare_v2(db, "DELETE FROM sessions WHERE hash=?", -1, &st, NULL) != SQLITE_OK)
    return -1;
  sqlite3_bind_text(st, 1, hash, -1, SQLITE_TRANSIENT);
  return step_done(st);
}

/* spflowd: internal interfaces shared by the daemon's modules.
 *
 *   main.c        flags, start-up, signals, shutdown
 *   http.c        libmicrohttpd, the route table, auth, request bodies
 *   routes_*.c    the handlers
 *   store.c       SQLite job records and file manifests
 *   jobqueue.c    scheduler, run monitors, NDJSON progress file, quota
 *   backend_local.c, backend_slurm.c   where runs execute (srv_backend)
 *   events.c      the numbered event ring and SSE streams
 *   conn.c        the connection and stream budgets, the request deadline
 *   slice.c       HDF5 reads for /slice and /particles
 *   jsonutil.c    small cJSON, time, hashing and file helpers
 *
 * Locking: one mutex (srv.lock) protects the store and the in-memory job
 * table; the event ring has its own mutex + condvar; HDF5 calls take
 * slice.c's mutex.  No lock is held while calling into MHD or waiting on a
 * child process.
 */
#ifndef SPFLOWD_SRV_H
#define SPFLOWD_SRV_H

#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include <cjson/cJSON.h>
#include <microhttpd.h>

#include "states.h"

#define SRV_ID_LEN 26 /* ULID text */

/* ---- configuration (flags) ---------------------------------------------- */
typedef struct srv_config {
  char listen_host[64];
  int listen_port;
  char data_dir[4096];
  char token_file[4096];
  char engine[4096];
  char examples_dir[4096];
  char web_dir[4096];
  int max_running;
  int max_queued;
  size_t max_body;
  size_t header_memory;
  unsigned conn_timeout_s;
  double request_timeout_s; /* headers + body of one request */
  unsigned conn_limit;      /* connections that are not event streams */
  unsigned max_streams;     /* event streams open at once */
  unsigned per_ip_limit;
  int64_t max_grid_points;
  int64_t max_particles;
  int64_t max_steps;
  int64_t disk_quota; /* bytes per job directory; 0 = unlimited */
  int64_t min_free;   /* submits get 507 when DATA has less free space */
  double heartbeat_s;
  double cancel_grace_s;
  double quota_check_s;
  int threads; /* --threads passed to the engine; 0 = not passed */
  /* execution backends (--backend, repeatable; the first is the default) */
  int use_local, use_slurm;
  char default_backend[16];
  char mpirun[256];         /* local runs with ranks > 1 */
  char slurm_partition[64]; /* default partition; "" = the cluster's default */
  int64_t slurm_walltime_s; /* default --time; 0 = the partition's */
  int slurm_grace_s;        /* --signal=TERM@GRACE */
  double slurm_poll_s;      /* seconds between two squeue calls */
  int slurm_max_jobs;       /* jobs handed to Slurm at once */
  int max_attempts;         /* runs of a job stopped by its time limit, then failed */
  int64_t max_rank_memory;  /* bytes per rank a job may need (estimate); 0 = no limit */
  int max_ranks;            /* ranks per job */
} srv_config;

void srv_config_defaults(srv_config *c); /* routes_misc.c */

/* ---- the in-memory view of a running engine ---------------------------- */
struct srv_backend;
typedef struct srv_run {
  char id[SRV_ID_LEN + 1];
  const struct srv_backend *be;
  char handle[64];  /* "local:<pid>:<start>" | "slurm:<jobid>" (stored: recover reads it) */
  pid_t pid;        /* local */
  int64_t sched_id; /* slurm job id */
  /* what the backend's poll found (under g_srv.lock) */
  int ended; /* the run is over; status holds how it ended (a wait status) */
  int status;
  int walltime;         /* the scheduler stopped it at its time limit */
  int seen_running;     /* slurm: the job has started (queued -> running) */
  char sched_state[24]; /* slurm: PENDING, RUNNING, ... */
  char reason[128];     /* slurm: why it waits (Priority, Resources, ...) */
  int cancel_pending;   /* slurm: scancel on the next poll tick */
  int unknown_polls;    /* slurm: ticks since the job ended without a status */
  int detach;           /* daemon shutdown: leave the run to the next daemon */
  int64_t prog_off;     /* bytes of DIR/progress.ndjson handled */
  int cancel_requested;
  int quota_exceeded;
  int64_t fsize_limit; /* RLIMIT_FSIZE given to the engine */
  int reaped;          /* the engine has exited; its end is being recorded */
  char final_state[16];
  char final_error[700];
  double kill_deadline; /* monotonic s; 0 = none */
  int done_seen;
  char done_state[16];
  char done_error[512];
  char *progress_json; /* latest progress object text (malloc), or NULL */
  int64_t last_step;
  pthread_t thread;
  struct srv_run *next;
} srv_run;

typedef struct srv {
  srv_config cfg;
  char token[128];
  char token_hash[65];  /* sha256 of the token: sessions are bound to it */
  void *db;             /* sqlite3* */
  pthread_mutex_t lock; /* store + runs list */
  pthread_cond_t sched_cv;
  srv_run *runs;
  int nrunning; /* local engines */
  int nslurm;   /* jobs handed to Slurm */
  atomic_int poller_stop;
  pthread_t poll_thread;
  atomic_int shutting_down;
  struct MHD_Daemon *mhd;
  pthread_t sched_thread;
  char jobs_dir[4200];
  double start_time;
  int quiet; /* srv_log writes nothing (the fuzz harness) */
} srv;

extern srv g_srv;

/* ---- jsonutil.c ---------------------------------------------------------- */
double srv_now_mono(void);
void srv_now_iso(char out[32]);
void srv_new_id(char out[SRV_ID_LEN + 1]);
int srv_valid_id(const char *s);
int srv_random_bytes(void *buf, size_t n);
void srv_sha256_hex(const void *data, size_t n, char out[65]);
/* sha256 of a file; *size and *mtime_ns (may be NULL) describe the bytes
 * hashed; -1 also when the file changed while it was read. */
int srv_sha256_file(const char *path, char out[65], int64_t *size, int64_t *mtime_ns);
int srv_sha256_fd(int fd, char out[65], int64_t *size, int64_t *mtime_ns);
char *srv_read_file(const char *path, size_t max, size_t *len); /* malloc'ed, NUL-terminated */
char *srv_read_fd(int fd, size_t max, size_t *len);             /* likewise, from an open fd */
int srv_write_file_atomic(const char *path, const char *data, size_t len, int mode);
int srv_mkdirs(const char *path, int mode);
int srv_rmtree(const char *path);
int64_t srv_dir_size(const char *path);
int64_t srv_dir_max_file(const char *path);     /* size of the largest regular file below */
int srv_ct_equal(const char *a, const char *b); /* constant-time for equal lengths */
char *srv_json_print(const cJSON *j);           /* unformatted, malloc'ed */
/* Every JSON parse of the daemon (cJSON's error state is process-wide):
 * srv_json_parse_n accepts exactly len bytes (*end: where it stopped). */
cJSON *srv_json_parse(const char *text);
cJSON *srv_json_parse_n(const char *text, size_t len, const char **end);
void srv_json_lock(void); /* around library calls that parse (sp_spec_parse) */
void srv_json_unlock(void);
void srv_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
const char *srv_media_type(const char *name);
int srv_parse_int64(const char *s, int64_t *out); /* strict decimal */
struct stat;
int srv_open_beneath(const char *root, const char *rel, struct stat *st);

/* ---- store.c ----------------------------------------------------------------- */
typedef struct srv_job {
  int64_t seq;
  char id[SRV_ID_LEN + 1];
  char state[16];
  int priority;
  int attempt;
  int resume; /* next run resumes from checkpoint.h5 */
  int64_t pid;
  int64_t pid_start; /* /proc/<pid>/stat starttime */
  int has_exit;
  int exit_code;
  char name[160];
  char created_at[32], started_at[32], finished_at[32], updated_at[32];
  char *error;         /* malloc'ed or NULL */
  char *spec_raw;      /* malloc'ed */
  char *spec_resolved; /* malloc'ed or NULL */
  char *progress;      /* malloc'ed JSON or NULL */
  char *idem_key;
  char idem_hash[65];
  char mode[24];        /* spec mode, for lists */
  char *snapshots;      /* JSON array of snapshot steps (malloc) or NULL */
  char backend[16];     /* "local" | "slurm" */
  char handle[64];      /* the backend's handle of the current run; "" = none */
  char reason[128];     /* the scheduler's reason while queued there */
  int64_t progress_off; /* bytes of DIR/progress.ndjson the daemon has handled */
} srv_job;

void srv_job_free(srv_job *j);
int srv_store_open(const char *path);
void srv_store_close(void);
/* All store calls expect g_srv.lock held. */
int srv_store_insert(const srv_job *j);
int srv_store_get(const char *id, srv_job *out); /* 0 found, 1 not found, <0 error */
int srv_store_find_idem(const char *key, srv_job *out);
int srv_store_set_state(const char *id, const char *state, const char *error);
int srv_store_update(const srv_job *j); /* writes every mutable column */
int srv_store_set_progress(const char *id, const char *progress_json, int64_t offset);
int srv_store_set_sched(const char *id, const char *handle, const char *reason);
/* Record a snapshot step (kept sorted, unique). */
int srv_store_add_snapshot(const char *id, int64_t step);
int srv_store_delete(const char *id);
int srv_store_count_state(const char *state);
/* Next queued job of a backend not yet handed to it: priority DESC, seq
 * ASC.  0 found, 1 none. */
int srv_store_next_queued(const char *backend, srv_job *out);
/* List newest first; states: NULL or array of n names; before_seq: 0 = none. */
int srv_store_list(const char *const *states, int nstates, int64_t before_seq, int limit,
                   srv_job **items, int *count);
/* Ids of jobs in a state (malloc'ed array of ids). */
int srv_store_ids_in_state(const char *state, char (**ids)[SRV_ID_LEN + 1], int *count);

typedef struct srv_file {
  char name[256];
  int64_t size;
  char sha256[65];
  char media_type[64];
  int64_t step;     /* -1 = none */
  int64_t mtime_ns; /* of the version that was hashed */
} srv_file;
int srv_store_put_file(const char *id, const srv_file *f);
int srv_store_get_file(const char *id, const char *name, srv_file *out); /* 0 found, 1 not */
int srv_store_list_files(const char *id, srv_file **items, int *count);
int srv_store_clear_files(const char *id);
/* Sessions by the sha256 of their cookie value, bound to the token's hash. */
int srv_store_session_put(const char *hash, const char *token_hash, int64_t expires, int64_t now,
                          int keep);
int srv_store_session_check(const char *hash, const char *token_hash, int64_t now); /* 0 valid */
int srv_store_session_delete(const char *hash);

/* ---- jobqueue.c ------------------------------------------------------------- */
int srv_queue_start(void);
void srv_queue_stop(void);                              /* SIGTERM engines, wait, join */
void srv_queue_recover(void);                           /* at start, before the scheduler runs */
void srv_queue_kick(void);                              /* wake the scheduler */
int srv_queue_cancel(const char *id, int *was_running); /* 0 ok, 1 not found, -1 store */
int srv_queue_final(const char *id, char state[16], char *error, size_t n);
void srv_reserve_make(void); /* DATA/reserve, deleted to record a job's end on a full disk */
char *srv_queue_progress(const char *id); /* live progress JSON (malloc) or NULL */
/* A backend's poll saw the run waiting (running 0, with the scheduler's
 * reason) or started (1): the job's state and reason follow.  No lock held. */
void srv_queue_sched_update(srv_run *R, int running, const char *reason);
/* The live scheduler view of a job (1 found): state and reason. */
int srv_queue_sched(const char *id, char state[24], char *reason, size_t n);
void srv_job_dir(const char *id, char *out, size_t n);
int srv_job_has_checkpoint(const char *id);
void srv_manifest_scan(const char *id, int final);

/* ---- backends (backend_local.c, backend_slurm.c) ---------------------------
 * Where a run executes.  The scheduler (jobqueue.c) hands a run to its
 * backend and a monitor thread per run tails DIR/progress.ndjson and
 * DIR/stderr.txt the same way for every backend; one poller thread calls
 * each backend's poll with all of its live runs once per tick. */
typedef struct srv_launch {
  const char *dir;   /* the job directory (absolute) */
  const char **argv; /* ENGINE run job.json --out . --progress ndjson:@progress.ndjson ... */
  int ranks, threads, nodes;
  int64_t walltime_s; /* 0 = none / the partition's */
  char partition[64];
  int64_t fsize; /* local: RLIMIT_FSIZE; -1 = none */
} srv_launch;

typedef struct srv_backend {
  const char *name;
  double tick_s; /* poll period */
  /* Start the run (the lock is held): fills R->handle (and pid or
   * sched_id); 0 ok, else -1 with err. */
  int (*submit)(srv_run *R, const srv_launch *L, char *err, size_t n);
  /* Every live run of this backend at once (the lock is not held; the
   * results are written under it): sets ended/status, sched_state, reason. */
  void (*poll)(srv_run **runs, int n);
  /* Ask the run to stop: the engine checkpoints (lock held, must not block). */
  void (*stop)(srv_run *R);
  /* The grace period is over (lock held); NULL: the scheduler does it. */
  void (*kill)(srv_run *R);
  /* After a daemon restart (no lock): 1 the run goes on and is re-attached,
   * 0 it was stopped or has gone (the caller re-queues or records it). */
  int (*recover)(srv_run *R);
} srv_backend;

extern const srv_backend srv_backend_local, srv_backend_slurm;
const srv_backend *srv_backend_find(const char *name); /* enabled ones only; NULL if not */
/* /proc/<pid>/stat start time (clock ticks), 0 if gone */
int64_t srv_proc_start_time(pid_t pid);
/* Run a command (argv[0] looked up in PATH) with stdout captured; its exit
 * status, -1 if it could not run or took more than timeout_s. */
int srv_run_cmd(const char *const *argv, char *out, size_t n, double timeout_s);

/* ---- events.c ----------------------------------------------------------------- */
void srv_events_init(void);
void srv_events_shutdown(void); /* wakes every stream; they end */
/* Publish an event; data is a JSON object text.  Returns the event id. */
int64_t srv_event_publish(const char *job, const char *type, const char *data);
void srv_event_state(const char *job, const char *state, const char *error);
/* ... with the scheduler's reason (NULL: none), and requeued (an interrupted
 * job queued again: not the end of its event streams) */
void srv_event_state_ex(const char *job, const char *state, const char *error, const char *reason,
                        int requeued);
/* Id of the latest event (take it before reading the state a stream starts
 * from, so nothing published in between is missed). */
int64_t srv_events_current(void);
/* An SSE response for one job (job != NULL) or all jobs: replays after
 * last_id (> 0) or starts after cur_id with `initial` (a state event's data)
 * as its first event. */
struct MHD_Response *srv_sse_response(const char *job, int64_t last_id, const char *initial,
                                      int64_t cur_id, int ndjson, int fd);

/* ---- conn.c ------------------------------------------------------------------ */
int srv_conn_start(void); /* the deadline reaper */
void srv_conn_stop(void);
void srv_conn_notify(void *cls, struct MHD_Connection *c, void **socket_context,
                     enum MHD_ConnectionNotificationCode code);
void srv_conn_request_read(struct MHD_Connection *c);  /* headers + body in: no deadline */
void srv_conn_request_done(struct MHD_Connection *c);  /* response sent: next deadline */
int srv_conn_stream_acquire(struct MHD_Connection *c); /* 0 ok, -1 every slot taken */
void srv_conn_counts(int *conns, int *streams);

/* ---- http.c --------------------------------------------------------------------- */
typedef struct srv_req {
  struct MHD_Connection *conn;
  const char *method;
  const char *url;
  char request_id[17];
  char *body;
  size_t body_len;
  size_t body_cap;
  int too_large;
  int route;           /* index into the route table, -1 none */
  char params[4][512]; /* {x} captures in order */
  int nparams;
  int head;    /* HEAD request */
  int replied; /* a response was queued */
} srv_req;

typedef enum MHD_Result (*srv_handler)(srv_req *r);

int srv_http_start(void);
/* libmicrohttpd's access handler and completion callback (the fuzz harness
 * calls them directly) */
enum MHD_Result srv_http_access(void *cls, struct MHD_Connection *conn, const char *url,
                                const char *method, const char *version, const char *upload_data,
                                size_t *upload_data_size, void **con_cls);
void srv_http_completed(void *cls, struct MHD_Connection *conn, void **con_cls,
                        enum MHD_RequestTerminationCode toe);
void srv_http_quiesce(void);
void srv_http_stop(void);
int srv_http_port(void);

/* Response helpers; each queues the response and returns MHD's result. */
enum MHD_Result srv_reply_json(srv_req *r, unsigned status, cJSON *body); /* consumes body */
enum MHD_Result srv_reply_text(srv_req *r, unsigned status, const char *ctype, const char *text,
                               size_t len);
enum MHD_Result srv_reply_problem(srv_req *r, unsigned status, const char *type, const char *title,
                                  const char *detail);
enum MHD_Result srv_reply_problem_errors(srv_req *r, unsigned status, const char *detail,
                                         cJSON *errors); /* consumes errors */
enum MHD_Result srv_queue(srv_req *r, unsigned status, struct MHD_Response *resp);
const char *srv_arg(srv_req *r, const char *name);
const char *srv_header(srv_req *r, const char *name);

/* ---- routes ------------------------------------------------------------------------ */
enum MHD_Result srv_h_health(srv_req *r);
enum MHD_Result srv_h_openapi(srv_req *r);     /* routes_openapi.c */
enum MHD_Result srv_h_job_archive(srv_req *r); /* routes_archive.c */
enum MHD_Result srv_h_info(srv_req *r);
enum MHD_Result srv_h_schema(srv_req *r);
enum MHD_Result srv_h_examples(srv_req *r);
enum MHD_Result srv_h_session_post(srv_req *r);
enum MHD_Result srv_h_session_delete(srv_req *r);
enum MHD_Result srv_h_static(srv_req *r);
enum MHD_Result srv_h_jobs_post(srv_req *r);
enum MHD_Result srv_h_jobs_list(srv_req *r);
enum MHD_Result srv_h_job_get(srv_req *r);
enum MHD_Result srv_h_job_delete(srv_req *r);
enum MHD_Result srv_h_job_cancel(srv_req *r);
enum MHD_Result srv_h_job_resume(srv_req *r);
enum MHD_Result srv_h_job_events(srv_req *r);
enum MHD_Result srv_h_events(srv_req *r);
enum MHD_Result srv_h_job_observables(srv_req *r);
enum MHD_Result srv_h_job_log(srv_req *r);
enum MHD_Result srv_h_job_files(srv_req *r);
enum MHD_Result srv_h_job_file(srv_req *r);
enum MHD_Result srv_h_job_slice(srv_req *r);
enum MHD_Result srv_h_job_particles(srv_req *r);

/* Browser sessions (routes_misc.c): random ids, stored server-side. */
int srv_session_valid(const char *cookie);

/* Job -> JSON (full: with spec). Expects no lock held; reads live progress. */
cJSON *srv_job_to_json(const srv_job *j, int full);

/* ---- slice.c ------------------------------------------------------------------------ */
typedef struct srv_slice {
  float *data;
  int rows, cols;
  int64_t step;
  double time;
  float min, max;
} srv_slice;
/* 0 ok; otherwise an HTTP status with msg filled. */
int srv_slice_read(const char *h5path, const char *field, int component, char axis, int64_t index,
                   int64_t step, int has_step, srv_slice *out, char *msg, size_t msgn);
/* One particle frame of result.h5 (the latest without has_step); with_steps
 * adds "steps", the step of every frame (output.particles_every). */
int srv_particles_read(const char *h5path, int64_t step, int has_step, int with_steps, cJSON **out,
                       char *msg, size_t msgn);

#endif

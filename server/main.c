/* spflowd: the job daemon — flags, start-up, crash recovery, signals and
 * graceful shutdown.
 *
 *   spflowd --listen 127.0.0.1:8080 --data DIR [options]   (see usage())
 *
 * Start-up: lock DATA/lock (one daemon per data dir), open DATA/jobs.db,
 * load or create the token (DATA/token, 0600), recover jobs left running by
 * a previous daemon, start the scheduler and the HTTP server, print
 * "listening on http://HOST:PORT" as the first line of stdout and write the
 * port to DATA/port.  SIGTERM/SIGINT: stop accepting, end SSE streams,
 * SIGTERM every engine (they checkpoint; their jobs become interrupted and
 * resume at the next start), then exit.
 */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "spflow/sp.h"
#include "srv.h"

#ifndef SP_SOURCE_DIR
#define SP_SOURCE_DIR "."
#endif

srv g_srv;

static void usage(FILE *f) {
  fprintf(f, "usage: spflowd [options]\n"
             "  --listen HOST:PORT     bind address (default 127.0.0.1:8080; port 0 = any)\n"
             "  --data DIR             state directory (default $SPFLOW_DATA, else\n"
             "                         ~/spflow-data: the spflow client's default too)\n"
             "  --token-file F         bearer token file (default DATA/token, created 0600)\n"
             "  --max-running N        engines at once (1)\n"
             "  --max-queued N         queued jobs before 503 (100)\n"
             "  --engine PATH          engine executable (the spflow next to spflowd)\n"
             "  --threads N            --threads passed to the engine (default: not passed\n"
             "                         with --max-running 1, else cores / max-running)\n"
             "  --examples DIR         example specs (source examples/)\n"
             "  --web DIR              static web page (source web/)\n"
             "  --max-body BYTES       request body limit (65536)\n"
             "  --header-memory BYTES  header/URI memory per connection (32768)\n"
             "Connections (every loopback client shares one address, so the budgets are\n"
             "for all clients together; event streams and requests are counted apart):\n"
             "  --conn-limit N         connections that are not event streams (256); one\n"
             "                         more is refused (reset) while N are open\n"
             "  --max-streams N        SSE/NDJSON event streams open at once (64); one more\n"
             "                         gets 503 + Retry-After.  The web page opens one per\n"
             "                         tab, `spflow watch` one per job\n"
             "  --request-timeout S    a request's headers and body must arrive within S\n"
             "                         seconds of the connection being ready for it (10);\n"
             "                         slower ones are cut (slow-loris); this also ends a\n"
             "                         kept-alive connection that sends nothing new\n"
             "  --conn-timeout S       idle timeout while a response is sent (30); event\n"
             "                         streams send a heartbeat every --heartbeat S\n"
             "  --per-ip-limit N       connections per client address (0 = off, the\n"
             "                         default: all loopback clients share 127.0.0.1)\n"
             "  --max-grid-points N    nx*ny*nz per job (16777216)\n"
             "  --max-steps N          steps per job (100000000)\n"
             "  --max-particles N      particles per job (1000000)\n"
             "  --disk-quota BYTES     job directory size limit, K/M/G suffix, 0 = none (10G):\n"
             "                         no engine file may grow past what is left of it\n"
             "                         (RLIMIT_FSIZE), and the total is checked every\n"
             "                         --quota-check S; the job fails \"disk quota exceeded\"\n"
             "  --quota-check S        seconds between checks of the total (0.5)\n"
             "  --min-free BYTES       free space DATA needs to accept a job, K/M/G/T (100M)\n"
             "  --heartbeat S          SSE heartbeat interval (15)\n"
             "  --cancel-grace S       SIGTERM -> SIGKILL grace period (10)\n");
  fprintf(f, "Execution backends (a job's resources.backend picks one, else the default):\n"
             "  --backend NAME         local or slurm; repeat for both, the first is the\n"
             "                         default (local)\n"
             "  --mpirun CMD           local: launcher of jobs with ranks > 1 (mpirun),\n"
             "                         run as CMD -np R --bind-to none spflow run ...\n"
             "  --slurm-partition P    slurm: default partition (the cluster's default)\n"
             "  --slurm-walltime S     slurm: default time limit in seconds (the partition's)\n"
             "  --slurm-grace S        slurm: SIGTERM this long before the time limit, so\n"
             "                         the engine checkpoints (60; Slurm may send it up to\n"
             "                         60 s early)\n"
             "  --slurm-poll S         slurm: seconds between two squeue calls (2)\n"
             "  --slurm-max-jobs N     slurm: jobs handed to the cluster at once (100)\n"
             "  --max-attempts N       runs of a job stopped by its time limit before it\n"
             "                         fails; each resumes from the checkpoint (3)\n"
             "  --max-ranks N          ranks per job (1024)\n"
             "  --max-rank-memory B    estimated memory per rank a job may need, K/M/G/T,\n"
             "                         0 = no limit (16G)\n"
             "  The slurm backend runs sbatch, squeue, scontrol, sacct and scancel from\n"
             "  PATH (SLURM_CONF from the environment); the data directory must be on a\n"
             "  file system the compute nodes share.\n"
             "Environment: SPFLOWD_TOKEN sets the token (like --token-file), SPFLOW_DATA\n"
             "the data directory. A bind\n"
             "address other than loopback needs --token-file or SPFLOWD_TOKEN.\n");
}

static int parse_size(const char *s, int64_t *out) {
  char *end;
  double v = strtod(s, &end);
  if (end == s || v < 0) return -1;
  double mul = 1;
  if (*end == 'K' || *end == 'k')
    mul = 1024.0, end++;
  else if (*end == 'M' || *end == 'm')
    mul = 1048576.0, end++;
  else if (*end == 'G' || *end == 'g')
    mul = 1073741824.0, end++;
  else if (*end == 'T' || *end == 't')
    mul = 1099511627776.0, end++;
  if (*end) return -1;
  *out = (int64_t)(v * mul);
  return 0;
}

static int is_loopback(const char *h) {
  return !strcmp(h, "localhost") || !strncmp(h, "127.", 4) || !strcmp(h, "::1");
}

static int load_token(int *explicit_token) {
  char path[4400];
  *explicit_token = 0;
  const char *env = getenv("SPFLOWD_TOKEN");
  char *text = NULL;
  if (g_srv.cfg.token_file[0]) {
    text = srv_read_file(g_srv.cfg.token_file, 4096, NULL);
    if (!text) {
      srv_log("cannot read token file %s: %s", g_srv.cfg.token_file, strerror(errno));
      return -1;
    }
    *explicit_token = 1;
  } else if (env && env[0]) {
    text = strdup(env);
    *explicit_token = 1;
  } else {
    snprintf(path, sizeof path, "%s/token", g_srv.cfg.data_dir);
    text = srv_read_file(path, 4096, NULL);
    struct stat st;
    if (text && stat(path, &st) == 0 && (st.st_mode & 077))
      srv_log("warning: %s is readable by others (chmod 600 it)", path);
    if (!text) {
      unsigned char rnd[32];
      if (srv_random_bytes(rnd, sizeof rnd) != 0) return -1;
      text = malloc(65);
      for (int i = 0; i < 32; i++)
        snprintf(text + 2 * i, 3, "%02x", rnd[i]);
      int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
      if (fd < 0 || write(fd, text, 64) != 64 || write(fd, "\n", 1) != 1 || fsync(fd) != 0) {
        srv_log("cannot write %s: %s", path, strerror(errno));
        if (fd >= 0) close(fd);
        free(text);
        return -1;
      }
      close(fd);
      srv_log("generated a new token in %s", path);
    }
  }
  size_t n = strlen(text);
  while (n > 0 && (text[n - 1] == '\n' || text[n - 1] == '\r' || text[n - 1] == ' '))
    text[--n] = 0;
  if (n < 16 || n >= sizeof g_srv.token) {
    srv_log("the token must be 16 to 127 characters");
    free(text);
    return -1;
  }
  snprintf(g_srv.token, sizeof g_srv.token, "%s", text);
  free(text);
  srv_sha256_hex(g_srv.token, strlen(g_srv.token), g_srv.token_hash);
  return 0;
}

/* DATA holds the token and every job: a pre-existing directory that others
 * can read or enter is tightened to 0700 (with a log line), and one that
 * cannot be (not ours) is refused.  Files left readable by an older daemon
 * (jobs.db was 0644) are tightened too. */
static int private_data_dir(const char *dir) {
  struct stat st;
  if (lstat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
    srv_log("the data directory %s is not a directory", dir);
    return -1;
  }
  if (st.st_uid != geteuid()) {
    srv_log("refusing the data directory %s: it belongs to another user (uid %d)", dir,
            (int)st.st_uid);
    return -1;
  }
  if (st.st_mode & 077) {
    if (chmod(dir, 0700) != 0) {
      srv_log("refusing the data directory %s: mode %04o lets others read it and chmod 700 "
              "failed: %s",
              dir, (unsigned)(st.st_mode & 07777), strerror(errno));
      return -1;
    }
    srv_log("the data directory %s was mode %04o; tightened to 0700", dir,
            (unsigned)(st.st_mode & 07777));
  }
  static const char *files[] = {"jobs.db", "jobs.db-wal", "jobs.db-shm", "token", "jobs"};
  for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
    char p[4400];
    snprintf(p, sizeof p, "%s/%s", dir, files[i]);
    if (lstat(p, &st) == 0 && !S_ISLNK(st.st_mode) && (st.st_mode & 077)) {
      if (chmod(p, S_ISDIR(st.st_mode) ? 0700 : 0600) == 0)
        srv_log("%s was mode %04o; tightened", files[i], (unsigned)(st.st_mode & 07777));
    }
  }
  return 0;
}

static void default_engine(char *out, size_t n) {
  char exe[4096];
  ssize_t k = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (k <= 0) {
    snprintf(out, n, "spflow");
    return;
  }
  exe[k] = 0;
  snprintf(out, n, "%s/spflow", dirname(exe));
}

static int parse_args(int argc, char **argv) {
  srv_config *c = &g_srv.cfg;
  srv_config_defaults(c);
  const char *data_env = getenv("SPFLOW_DATA"), *home = getenv("HOME");
  if (data_env && data_env[0])
    snprintf(c->data_dir, sizeof c->data_dir, "%s", data_env);
  else
    snprintf(c->data_dir, sizeof c->data_dir, "%s/spflow-data", home && home[0] ? home : ".");
  default_engine(c->engine, sizeof c->engine);
  snprintf(c->examples_dir, sizeof c->examples_dir, "%s/examples", SP_SOURCE_DIR);
  snprintf(c->web_dir, sizeof c->web_dir, "%s/web", SP_SOURCE_DIR);
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
      usage(stdout);
      exit(0);
    }
    if (i + 1 >= argc) {
      fprintf(stderr, "spflowd: %s needs a value (or is unknown)\n", a);
      return -1;
    }
    const char *v = argv[++i];
    int64_t x = 0;
    double d = 0;
    char *end = NULL;
    int bad = 0;
#define NUM(field, lo)                                                                             \
  do {                                                                                             \
    bad = parse_size(v, &x) != 0 || x < (lo);                                                      \
    if (!bad) field = x;                                                                           \
  } while (0)
#define SEC(field)                                                                                 \
  do {                                                                                             \
    d = strtod(v, &end);                                                                           \
    bad = end == v || *end || !(d > 0);                                                            \
    if (!bad) field = d;                                                                           \
  } while (0)
    if (!strcmp(a, "--listen")) {
      const char *colon = strrchr(v, ':');
      if (!colon) return fprintf(stderr, "spflowd: --listen HOST:PORT\n"), -1;
      size_t hl = (size_t)(colon - v);
      const char *h = v;
      if (hl >= 2 && v[0] == '[' && v[hl - 1] == ']') h++, hl -= 2;
      if (hl == 0 || hl >= sizeof c->listen_host) return fprintf(stderr, "spflowd: bad host\n"), -1;
      memcpy(c->listen_host, h, hl);
      c->listen_host[hl] = 0;
      int64_t port;
      if (srv_parse_int64(colon + 1, &port) != 0 || port < 0 || port > 65535)
        return fprintf(stderr, "spflowd: bad port\n"), -1;
      c->listen_port = (int)port;
    } else if (!strcmp(a, "--data")) {
      snprintf(c->data_dir, sizeof c->data_dir, "%s", v);
    } else if (!strcmp(a, "--token-file")) {
      snprintf(c->token_file, sizeof c->token_file, "%s", v);
    } else if (!strcmp(a, "--engine")) {
      snprintf(c->engine, sizeof c->engine, "%s", v);
    } else if (!strcmp(a, "--examples")) {
      snprintf(c->examples_dir, sizeof c->examples_dir, "%s", v);
    } else if (!strcmp(a, "--web")) {
      snprintf(c->web_dir, sizeof c->web_dir, "%s", v);
    } else if (!strcmp(a, "--max-running")) {
      NUM(c->max_running, 1);
    } else if (!strcmp(a, "--max-queued")) {
      NUM(c->max_queued, 0);
    } else if (!strcmp(a, "--threads")) {
      NUM(c->threads, 0);
    } else if (!strcmp(a, "--max-body")) {
      NUM(c->max_body, 1);
    } else if (!strcmp(a, "--header-memory")) {
      NUM(c->header_memory, 4096);
    } else if (!strcmp(a, "--conn-timeout")) {
      NUM(c->conn_timeout_s, 1);
    } else if (!strcmp(a, "--conn-limit")) {
      NUM(c->conn_limit, 1);
    } else if (!strcmp(a, "--max-streams")) {
      NUM(c->max_streams, 0);
    } else if (!strcmp(a, "--request-timeout")) {
      SEC(c->request_timeout_s);
    } else if (!strcmp(a, "--max-steps")) {
      NUM(c->max_steps, 1);
    } else if (!strcmp(a, "--per-ip-limit")) {
      NUM(c->per_ip_limit, 0);
    } else if (!strcmp(a, "--max-grid-points")) {
      NUM(c->max_grid_points, 1);
    } else if (!strcmp(a, "--max-particles")) {
      NUM(c->max_particles, 0);
    } else if (!strcmp(a, "--disk-quota")) {
      NUM(c->disk_quota, 0);
    } else if (!strcmp(a, "--min-free")) {
      NUM(c->min_free, 0);
    } else if (!strcmp(a, "--quota-check")) {
      SEC(c->quota_check_s);
    } else if (!strcmp(a, "--heartbeat")) {
      SEC(c->heartbeat_s);
    } else if (!strcmp(a, "--cancel-grace")) {
      SEC(c->cancel_grace_s);
    } else if (!strcmp(a, "--backend")) {
      bad = strcmp(v, "local") != 0 && strcmp(v, "slurm") != 0;
      if (!bad) {
        if (!c->use_local && !c->use_slurm) snprintf(c->default_backend, 16, "%s", v);
        if (!strcmp(v, "local")) c->use_local = 1;
        if (!strcmp(v, "slurm")) c->use_slurm = 1;
      }
    } else if (!strcmp(a, "--mpirun")) {
      bad = !v[0] || snprintf(c->mpirun, sizeof c->mpirun, "%s", v) >= (int)sizeof c->mpirun;
    } else if (!strcmp(a, "--slurm-partition")) {
      bad = snprintf(c->slurm_partition, sizeof c->slurm_partition, "%s", v) >=
                (int)sizeof c->slurm_partition ||
            strpbrk(v, " \t\n'\"\\$`;") != NULL;
    } else if (!strcmp(a, "--slurm-walltime")) {
      NUM(c->slurm_walltime_s, 0);
    } else if (!strcmp(a, "--slurm-grace")) {
      NUM(c->slurm_grace_s, 1);
    } else if (!strcmp(a, "--slurm-poll")) {
      SEC(c->slurm_poll_s);
    } else if (!strcmp(a, "--slurm-max-jobs")) {
      NUM(c->slurm_max_jobs, 1);
    } else if (!strcmp(a, "--max-attempts")) {
      NUM(c->max_attempts, 1);
    } else if (!strcmp(a, "--max-ranks")) {
      NUM(c->max_ranks, 1);
    } else if (!strcmp(a, "--max-rank-memory")) {
      NUM(c->max_rank_memory, 0);
    } else {
      fprintf(stderr, "spflowd: unknown option %s\n", a);
      usage(stderr);
      return -1;
    }
#undef NUM
#undef SEC
    if (bad) {
      fprintf(stderr, "spflowd: bad value for %s: %s\n", a, v);
      return -1;
    }
  }
  return 0;
}

int main(int argc, char **argv) {
  if (parse_args(argc, argv) != 0) return 2;
  srv_config *c = &g_srv.cfg;
  if (!c->use_local && !c->use_slurm) {
    c->use_local = 1;
    snprintf(c->default_backend, sizeof c->default_backend, "local");
  }
  /* an SSE stream must send something before the idle timeout closes it */
  if (c->heartbeat_s >= (double)c->conn_timeout_s) c->heartbeat_s = c->conn_timeout_s / 2.0;

  /* signals: SIGPIPE ignored; SIGTERM/SIGINT taken by sigwait in main, so
   * every thread created below inherits the blocked mask */
  signal(SIGPIPE, SIG_IGN);
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  pthread_sigmask(SIG_BLOCK, &sigs, NULL);

  /* everything the daemon creates (database, token, job directories,
   * results) is private to its user */
  umask(077);
  if (srv_mkdirs(c->data_dir, 0700) != 0) {
    srv_log("cannot create %s: %s", c->data_dir, strerror(errno));
    return 1;
  }
  if (private_data_dir(c->data_dir) != 0) return 1;
  char abs[4096];
  if (realpath(c->data_dir, abs)) snprintf(c->data_dir, sizeof c->data_dir, "%s", abs);
  snprintf(g_srv.jobs_dir, sizeof g_srv.jobs_dir, "%s/jobs", c->data_dir);
  srv_mkdirs(g_srv.jobs_dir, 0700);

  char path[4400];
  snprintf(path, sizeof path, "%s/lock", c->data_dir);
  int lockfd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (lockfd < 0 || flock(lockfd, LOCK_EX | LOCK_NB) != 0) {
    srv_log("another spflowd uses %s", c->data_dir);
    return 1;
  }
  int explicit_token = 0;
  if (load_token(&explicit_token) != 0) return 1;
  if (!is_loopback(c->listen_host) && !explicit_token) {
    srv_log("refusing to bind %s (not loopback) without --token-file or SPFLOWD_TOKEN",
            c->listen_host);
    return 2;
  }
  /* several engines at once share the cores instead of each taking all */
  if (c->threads == 0 && c->max_running > 1) {
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    c->threads = ncpu > c->max_running ? (int)(ncpu / c->max_running) : 1;
  }
  if (strchr(c->engine, '/') && realpath(c->engine, abs))
    snprintf(c->engine, sizeof c->engine, "%s", abs);
  if (access(c->engine, X_OK) != 0) srv_log("warning: engine %s is not executable", c->engine);

  pthread_mutex_init(&g_srv.lock, NULL);
  pthread_condattr_t ca;
  pthread_condattr_init(&ca);
  pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
  pthread_cond_init(&g_srv.sched_cv, &ca);
  pthread_condattr_destroy(&ca);
  srv_events_init();
  g_srv.start_time = srv_now_mono();

  snprintf(path, sizeof path, "%s/jobs.db", c->data_dir);
  if (srv_store_open(path) != 0) return 1;
  srv_reserve_make();
  if (c->use_slurm) {
    /* the backend needs Slurm's client commands; say early when they are missing */
    const char *argv[] = {"sbatch", "--version", NULL};
    char out[256];
    int rc = srv_run_cmd(argv, out, sizeof out, 20);
    out[strcspn(out, "\n")] = 0;
    if (rc == 0)
      srv_log("slurm backend: %s (partition %s)", out,
              c->slurm_partition[0] ? c->slurm_partition : "the cluster's default");
    else
      srv_log("slurm backend: `sbatch --version` failed (%s): jobs for Slurm will fail until "
              "the Slurm client commands are on PATH",
              out[0] ? out : "not found");
  }
  srv_queue_recover();
  if (srv_queue_start() != 0 || srv_conn_start() != 0) return 1;
  if (srv_http_start() != 0) {
    srv_log("cannot listen on %s:%d: %s", c->listen_host, c->listen_port, strerror(errno));
    atomic_store(&g_srv.shutting_down, 1);
    srv_queue_stop();
    return 1;
  }
  int port = srv_http_port();
  const char *fmt =
      strchr(c->listen_host, ':') ? "listening on http://[%s]:%d\n" : "listening on http://%s:%d\n";
  char pbuf[32];
  snprintf(pbuf, sizeof pbuf, "%d\n", port);
  snprintf(path, sizeof path, "%s/port", c->data_dir);
  srv_write_file_atomic(path, pbuf, strlen(pbuf), 0600);
  printf(fmt, c->listen_host, port);
  fflush(stdout);
  srv_log("spflowd %s: data %s, engine %s, max running %d", SP_VERSION_STRING, c->data_dir,
          c->engine, c->max_running);

  int sig = 0;
  while (sigwait(&sigs, &sig) != 0) {
  }
  srv_log("signal %d: shutting down", sig);
  atomic_store(&g_srv.shutting_down, 1);
  srv_http_quiesce();
  srv_events_shutdown();
  srv_queue_stop();
  srv_http_stop();
  srv_conn_stop();
  pthread_mutex_lock(&g_srv.lock);
  /* an engine that outlived the grace period still has a monitor thread
   * using the store: leave it open (WAL commits are already durable) */
  if (g_srv.nrunning == 0) srv_store_close();
  pthread_mutex_unlock(&g_srv.lock);
  srv_log("stopped");
  close(lockfd);
  return 0;
}

/* spflowd: the local backend -- each run a child process of the daemon.
 *
 *   [MPIRUN -np R --bind-to none] ENGINE run job.json --out . --progress ndjson:@progress.ndjson
 * ...
 *
 * in its job directory DIR, in its own process group (setpgid), stdout to
 * /dev/null, stderr appended to DIR/stderr.txt, RLIMIT_FSIZE set to what is
 * left of the disk quota.  A job with ranks > 1 runs under mpirun: its
 * ranks are the children of mpirun, in the same process group, so stop and
 * kill reach them all (mpirun also forwards SIGTERM to the ranks).
 * Handle: "local:<pid>:<start time>", the start time telling a reused pid
 * from the engine.  poll is waitpid(WNOHANG) for each run; a daemon
 * restart cannot wait for an engine it did not start, so recover stops one
 * that is still running (SIGTERM: it checkpoints) and the job is re-queued.
 */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "srv.h"

int64_t srv_proc_start_time(pid_t pid) {
  char p[64];
  snprintf(p, sizeof p, "/proc/%d/stat", (int)pid);
  size_t n;
  char *s = srv_read_file(p, 4096, &n);
  if (!s) return 0;
  char *rp = strrchr(s, ')'); /* the command name may hold spaces */
  int64_t v = 0;
  if (rp) {
    char *tok = rp + 2;
    for (int field = 3; field < 22 && tok; field++) {
      tok = strchr(tok, ' ');
      if (tok) tok++;
    }
    if (tok) v = strtoll(tok, NULL, 10);
  }
  free(s);
  return v;
}

static void sleep_s(double s) {
  struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

static int local_submit(srv_run *R, const srv_launch *L, char *err, size_t n) {
  const char *argv[48];
  int a = 0;
  char np[16];
  if (L->ranks > 1) {
    snprintf(np, sizeof np, "%d", L->ranks);
    argv[a++] = g_srv.cfg.mpirun;
    argv[a++] = "-np";
    argv[a++] = np;
    argv[a++] = "--bind-to";
    argv[a++] = "none";
  }
  for (int i = 0; L->argv[i] && a < 47; i++)
    argv[a++] = L->argv[i];
  argv[a] = NULL;
  char errpath[4500];
  snprintf(errpath, sizeof errpath, "%s/stderr.txt", L->dir);
  rlim_t fsize = L->fsize >= 0 ? (rlim_t)L->fsize : RLIM_INFINITY;
  int errfd = open(errpath, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
  int nullfd = open("/dev/null", O_RDWR | O_CLOEXEC);
  pid_t pid = fork();
  if (pid < 0) {
    snprintf(err, n, "fork: %s", strerror(errno));
    if (errfd >= 0) close(errfd);
    if (nullfd >= 0) close(nullfd);
    return -1;
  }
  if (pid == 0) {
    /* child: own process group, clean signal state, fds 0-2 only */
    setpgid(0, 0);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, NULL);
    signal(SIGPIPE, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    signal(SIGINT, SIG_DFL);
    signal(SIGXFSZ, SIG_DFL);
    struct rlimit fl = {fsize, fsize};
    setrlimit(RLIMIT_FSIZE, &fl);
    if (chdir(L->dir) != 0) _exit(127);
    int e = errfd >= 0 ? fcntl(errfd, F_DUPFD, 10) : -1;
    int nu = fcntl(nullfd, F_DUPFD, 10);
    dup2(nu, 0);
    dup2(nu, 1);
    dup2(e >= 0 ? e : nu, 2);
    struct rlimit rl;
    int maxfd =
        getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur < 65536 ? (int)rl.rlim_cur : 65536;
    for (int fd = 3; fd < maxfd; fd++)
      close(fd);
    if (strchr(argv[0], '/'))
      execv(argv[0], (char *const *)argv);
    else
      execvp(argv[0], (char *const *)argv);
    const char *base = strrchr(argv[0], '/');
    dprintf(2, "spflowd: cannot execute the engine %s: %s\n", base ? base + 1 : argv[0],
            strerror(errno));
    _exit(127);
  }
  setpgid(pid, pid); /* both sides, so a kill(-pid) right away works */
  if (errfd >= 0) close(errfd);
  if (nullfd >= 0) close(nullfd);
  R->pid = pid;
  snprintf(R->handle, sizeof R->handle, "local:%d:%lld", (int)pid,
           (long long)srv_proc_start_time(pid));
  return 0;
}

static void local_poll(srv_run **runs, int n) {
  for (int i = 0; i < n; i++) {
    srv_run *R = runs[i];
    int status = 0;
    if (waitpid(R->pid, &status, WNOHANG) != R->pid) continue;
    kill(-R->pid, SIGKILL); /* whatever is left of the process group */
    pthread_mutex_lock(&g_srv.lock);
    R->status = status;
    R->ended = 1;
    pthread_mutex_unlock(&g_srv.lock);
  }
}

static void local_stop(srv_run *R) { kill(-R->pid, SIGTERM); }

static void local_kill(srv_run *R) { kill(-R->pid, SIGKILL); }

/* The engine of a previous daemon: stopped (it checkpoints), then re-queued
 * by the caller, since no one can wait for it any more. */
static int local_recover(srv_run *R) {
  int pid = 0;
  long long start = 0;
  if (sscanf(R->handle, "local:%d:%lld", &pid, &start) != 2 || pid <= 0 || start <= 0) return 0;
  if (srv_proc_start_time(pid) != start) return 0;
  srv_log("job %s: engine pid %d still running from the previous daemon; stopping it", R->id, pid);
  kill(-pid, SIGTERM);
  double until = srv_now_mono() + g_srv.cfg.cancel_grace_s;
  while (srv_proc_start_time(pid) == start && srv_now_mono() < until)
    sleep_s(0.05);
  if (srv_proc_start_time(pid) == start) {
    kill(-pid, SIGKILL);
    while (srv_proc_start_time(pid) == start && srv_now_mono() < until + 5)
      sleep_s(0.05);
  }
  return 0;
}

const srv_backend srv_backend_local = {
    .name = "local",
    .tick_s = 0.05,
    .submit = local_submit,
    .poll = local_poll,
    .stop = local_stop,
    .kill = local_kill,
    .recover = local_recover,
};

const srv_backend *srv_backend_find(const char *name) {
  if (!strcmp(name, "local") && g_srv.cfg.use_local) return &srv_backend_local;
  if (!strcmp(name, "slurm") && g_srv.cfg.use_slurm) return &srv_backend_slurm;
  return NULL;
}

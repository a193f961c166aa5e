/* spflowd: the slurm backend -- runs handed to a Slurm cluster through its
 * command-line tools (sbatch, squeue, scontrol, sacct, scancel on the
 * daemon's PATH, SLURM_CONF from its environment).  The job directory must
 * be on a file system the compute nodes share (docs: README, "Running jobs
 * on a Slurm cluster").
 *
 * submit   writes DIR/job.sbatch and runs `sbatch --parsable` (handle
 *          "slurm:<jobid>").  The batch script runs the engine under
 *          `srun --mpi=pmix` with the job's ranks, threads per rank
 *          (--cpus-per-task), nodes, walltime and partition, progress
 *          appended to DIR/progress.ndjson, stderr to DIR/stderr.txt; then it
 *          writes "<jobid> <exit status>" to DIR/exit_code (temp + rename).
 *          --signal=TERM@GRACE makes Slurm send SIGTERM to the engine GRACE
 *          seconds before the time limit (it may come up to 60 s early):
 *          the engine checkpoints and exits 143 -> interrupted, re-queued.
 * poll     one `squeue -h -t all -o '%i %T %r' -j id1,id2,...` per tick for
 *          every run; PENDING (with its reason) keeps the job queued,
 *          RUNNING makes it running; for a job that has ended, or that
 *          squeue no longer lists, the exit status comes from DIR/exit_code,
 *          else `scontrol -o show job` (kept for MinJobAge), else sacct
 *          where accounting exists.
 * stop     plain `scancel ID` on the next tick (never under the daemon's
 *          lock): Slurm sends SIGCONT and SIGTERM, the engine checkpoints
 *          and exits 143; SIGKILL only after the cluster's KillWait.  (A
 *          `scancel --signal` would only signal the job, which then ends
 *          FAILED.)  The batch shell traps SIGTERM so that it survives to
 *          write DIR/exit_code.
 * recover  a restarted daemon re-attaches to the job and keeps tailing its
 *          progress from the saved offset; it never cancels it.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "srv.h"

int srv_run_cmd(const char *const *argv, char *out, size_t n, double timeout_s) {
  int fds[2];
  if (n) out[0] = 0;
  if (pipe2(fds, O_CLOEXEC) != 0) return -1;
  pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return -1;
  }
  if (pid == 0) {
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, NULL);
    signal(SIGPIPE, SIG_DFL);
    int nu = open("/dev/null", O_RDWR);
    dup2(nu, 0);
    dup2(fds[1], 1);
    dup2(fds[1], 2); /* the tools' error messages are what a job's error says */
    close_range(3, ~0U, 0);
    execvp(argv[0], (char *const *)argv);
    dprintf(1, "cannot execute %s: %s", argv[0], strerror(errno));
    _exit(127);
  }
  close(fds[1]);
  size_t len = 0;
  double until = srv_now_mono() + timeout_s;
  int timed_out = 0;
  for (;;) {
    double left = until - srv_now_mono();
    if (left <= 0) {
      timed_out = 1;
      break;
    }
    struct pollfd p = {fds[0], POLLIN, 0};
    int pr = poll(&p, 1, (int)(left * 1000) + 1);
    if (pr < 0 && errno == EINTR) continue;
    if (pr <= 0) continue;
    char tmp[4096];
    ssize_t k = read(fds[0], tmp, sizeof tmp);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) break;
    size_t c = (size_t)k;
    if (n && len + c > n - 1) c = n - 1 - len;
    memcpy(out + len, tmp, c);
    len += c;
    if (n) out[len] = 0;
  }
  close(fds[0]);
  if (timed_out) kill(pid, SIGKILL);
  int st = 0;
  while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* 'text' with every ' escaped: a word for the batch script. */
static void shell_quote(const char *s, char *out, size_t n) {
  size_t o = 0;
  if (n < 3) return;
  out[o++] = '\'';
  for (; *s && o + 6 < n; s++) {
    if (*s == '\'') {
      memcpy(out + o, "'\\''", 4);
      o += 4;
    } else {
      out[o++] = *s;
    }
  }
  out[o++] = '\'';
  out[o] = 0;
}

static void trim(char *s) {
  size_t l = strlen(s);
  while (l && (s[l - 1] == '\n' || s[l - 1] == '\r' || s[l - 1] == ' '))
    s[--l] = 0;
}

static int slurm_submit(srv_run *R, const srv_launch *L, char *err, size_t n) {
  char path[4500], tmp[4600], q[4200];
  snprintf(path, sizeof path, "%s/job.sbatch", L->dir);
  snprintf(tmp, sizeof tmp, "%s/exit_code", L->dir);
  unlink(tmp); /* the status of an earlier attempt */
  size_t cap = 16384, len = 0;
  char *s = malloc(cap);
#define ADD(...) len += (size_t)snprintf(s + len, len < cap ? cap - len : 0, __VA_ARGS__)
  ADD("#!/bin/bash\n");
  ADD("# written by spflowd for job %s; the daemon tails progress.ndjson and reads\n"
      "# exit_code, so this directory must be shared with the compute nodes\n",
      R->id);
  ADD("#SBATCH --job-name=spflow-%.8s\n", R->id);
  ADD("#SBATCH --nodes=%d\n", L->nodes > 0 ? L->nodes : 1);
  ADD("#SBATCH --ntasks=%d\n", L->ranks > 0 ? L->ranks : 1);
  ADD("#SBATCH --cpus-per-task=%d\n", L->threads > 0 ? L->threads : 1);
  if (L->walltime_s > 0) {
    int64_t w = L->walltime_s;
    /* Slurm's --time has a resolution of one minute */
    int64_t min = (w + 59) / 60;
    ADD("#SBATCH --time=%lld:%02lld:00\n", (long long)(min / 60), (long long)(min % 60));
  }
  if (L->partition[0]) ADD("#SBATCH --partition=%s\n", L->partition);
  ADD("#SBATCH --chdir=%s\n", L->dir);
  ADD("#SBATCH --output=%s/slurm.out\n", L->dir);
  ADD("#SBATCH --open-mode=append\n");
  ADD("#SBATCH --signal=TERM@%d\n", g_srv.cfg.slurm_grace_s);
  ADD("# scancel and the time limit signal this shell too: it waits for srun and\n"
      "# records the engine's exit status\n");
  ADD("trap 'true' TERM\n");
  ADD("srun --mpi=pmix");
  for (int i = 0; L->argv[i]; i++) {
    shell_quote(L->argv[i], q, sizeof q);
    ADD(" %s", q);
  }
  ADD(" 2>> stderr.txt\n");
  ADD("code=$?\n");
  ADD("echo \"$SLURM_JOB_ID $code\" > exit_code.tmp && mv -f exit_code.tmp exit_code\n");
  ADD("exit $code\n");
#undef ADD
  int wrc = len < cap ? srv_write_file_atomic(path, s, len, 0700) : -1;
  free(s);
  if (wrc != 0) {
    snprintf(err, n, "cannot write job.sbatch");
    return -1;
  }
  const char *argv[] = {"sbatch", "--parsable", path, NULL};
  char out[1024];
  int rc = srv_run_cmd(argv, out, sizeof out, 60);
  trim(out);
  long long id = 0;
  char *semi = strchr(out, ';'); /* "<id>;<cluster>" on federations */
  if (semi) *semi = 0;
  /* the id is the last line (sbatch may warn first) */
  char *last = strrchr(out, '\n');
  last = last ? last + 1 : out;
  if (rc != 0 || sscanf(last, "%lld", &id) != 1 || id <= 0) {
    snprintf(err, n, "sbatch failed (exit %d): %.400s", rc, out);
    return -1;
  }
  R->sched_id = id;
  snprintf(R->handle, sizeof R->handle, "slurm:%lld", id);
  snprintf(R->reason, sizeof R->reason, "submitted");
  return 0;
}

/* Slurm states in which the job still waits or runs. */
static int state_pending(const char *st) {
  static const char *const p[] = {"PENDING",      "CONFIGURING", "REQUEUED",
                                  "REQUEUE_HOLD", "REQUEUE_FED", "RESIZING",
                                  "SUSPENDED",    "STOPPED",     NULL};
  for (int i = 0; p[i]; i++)
    if (!strcmp(st, p[i])) return 1;
  return 0;
}

static int state_running(const char *st) {
  return !strcmp(st, "RUNNING") || !strcmp(st, "COMPLETING") || !strcmp(st, "SIGNALING") ||
         !strcmp(st, "STAGE_OUT");
}

/* The wait status of "a:b" (Slurm's ExitCode: status, signal). */
static int exitcode_status(const char *ec) {
  int code = 0, sig = 0;
  if (sscanf(ec, "%d:%d", &code, &sig) < 1) return -1;
  return sig > 0 ? (sig & 0x7f) : (code & 0xff) << 8;
}

/* How a job that is no longer pending or running ended: 2 from DIR/exit_code,
 * 1 from scontrol or sacct (status, and the Slurm state when known,
 * filled), 0 unknown. */
static int slurm_exit(srv_run *R, int *status, char *sstate, size_t sn) {
  char dir[4400], path[4500];
  srv_job_dir(R->id, dir, sizeof dir);
  snprintf(path, sizeof path, "%s/exit_code", dir);
  size_t len;
  char *t = srv_read_file(path, 256, &len);
  long long id = 0;
  int code = 0;
  int from_file = t && sscanf(t, "%lld %d", &id, &code) == 2 && id == R->sched_id;
  free(t);
  char idtxt[32], out[8192];
  snprintf(idtxt, sizeof idtxt, "%lld", (long long)R->sched_id);
  /* scontrol for the state (TIMEOUT, CANCELLED, NODE_FAIL ...) */
  const char *sc[] = {"scontrol", "-o", "show", "job", idtxt, NULL};
  int have_sc = srv_run_cmd(sc, out, sizeof out, 30) == 0;
  char *js = have_sc ? strstr(out, "JobState=") : NULL;
  char *ec = have_sc ? strstr(out, " ExitCode=") : NULL;
  if (js) sscanf(js + 9, "%23s", sstate);
  if (from_file) {
    *status = (code & 0xff) << 8;
    return 2;
  }
  if (js && ec && !state_pending(sstate) && !state_running(sstate)) {
    *status = exitcode_status(ec + 10);
    return *status >= 0;
  }
  /* sacct, where the cluster keeps accounting */
  const char *sa[] = {"sacct", "-n", "-X", "-P", "-o", "State,ExitCode", "-j", idtxt, NULL};
  if (srv_run_cmd(sa, out, sizeof out, 30) == 0 && out[0]) {
    char st[64] = "", e[32] = "";
    if (sscanf(out, "%63[^|]|%31s", st, e) == 2) {
      char *sp = strchr(st, ' '); /* "CANCELLED by 0" */
      if (sp) *sp = 0;
      snprintf(sstate, sn, "%s", st);
      if (!state_pending(st) && !state_running(st)) {
        *status = exitcode_status(e);
        return *status >= 0;
      }
    }
  }
  return 0;
}

static void slurm_poll(srv_run **runs, int n) {
  for (int i = 0; i < n; i++) {
    srv_run *R = runs[i];
    pthread_mutex_lock(&g_srv.lock);
    int pend = R->cancel_pending;
    R->cancel_pending = 0;
    pthread_mutex_unlock(&g_srv.lock);
    if (pend) {
      char idtxt[32], out[1024];
      snprintf(idtxt, sizeof idtxt, "%lld", (long long)R->sched_id);
      const char *argv[] = {"scancel", idtxt, NULL};
      int rc = srv_run_cmd(argv, out, sizeof out, 30);
      if (rc != 0) srv_log("job %s: scancel %s failed (exit %d): %s", R->id, idtxt, rc, out);
    }
  }
  size_t cap = (size_t)n * 24 + 16;
  char *ids = malloc(cap);
  size_t len = 0;
  ids[0] = 0;
  for (int i = 0; i < n; i++)
    len += (size_t)snprintf(ids + len, cap - len, "%s%lld", i ? "," : "",
                            (long long)runs[i]->sched_id);
  size_t outcap = (size_t)n * 160 + 4096;
  char *out = malloc(outcap);
  const char *argv[] = {"squeue", "-h", "-t", "all", "-o", "%i %T %r", "-j", ids, NULL};
  int rc = srv_run_cmd(argv, out, outcap, 30);
  /* squeue fails as a whole when it knows none of the ids */
  int listing = rc == 0 || strstr(out, "Invalid job id") != NULL;
  for (int i = 0; i < n; i++) {
    srv_run *R = runs[i];
    char want[32], st[24] = "", reason[128] = "";
    snprintf(want, sizeof want, "%lld ", (long long)R->sched_id);
    int found = 0;
    for (char *line = out; rc == 0 && line && *line;) {
      char *nl = strchr(line, '\n');
      if (!strncmp(line, want, strlen(want))) {
        char rest[256];
        size_t l = nl ? (size_t)(nl - line) : strlen(line);
        snprintf(rest, sizeof rest, "%.*s", (int)l, line);
        if (sscanf(rest, "%*s %23s %127[^\n]", st, reason) >= 1) found = 1;
      }
      line = nl ? nl + 1 : NULL;
    }
    if (found && state_pending(st)) {
      /* "None" before the first scheduling pass */
      srv_queue_sched_update(R, 0, strcmp(reason, "None") ? reason : "");
      continue;
    }
    if (found && state_running(st)) {
      srv_queue_sched_update(R, 1, "");
      continue;
    }
    if (!found && !listing) {
      char why[160];
      snprintf(why, sizeof why, "squeue failed (exit %d): %.100s", rc, out);
      trim(why);
      pthread_mutex_lock(&g_srv.lock);
      snprintf(R->sched_state, sizeof R->sched_state, "UNKNOWN");
      pthread_mutex_unlock(&g_srv.lock);
      continue; /* the controller may be restarting: ask again next tick */
    }
    int status = 0;
    char sstate[24] = "";
    if (found) snprintf(sstate, sizeof sstate, "%s", st);
    int known = slurm_exit(R, &status, sstate, sizeof sstate);
    pthread_mutex_lock(&g_srv.lock);
    /* without the status file, a few ticks more: it may be on its way (a
     * shared file system), and the engine may still be writing */
    if (known < 2 && ++R->unknown_polls < (known ? 3 : 5)) {
      pthread_mutex_unlock(&g_srv.lock);
      continue;
    }
    if (!known) {
      status = 1 << 8;
      snprintf(R->done_error, sizeof R->done_error,
               "Slurm job %lld is gone (no exit_code file, scontrol and sacct know nothing)",
               (long long)R->sched_id);
    } else if (strcmp(sstate, "COMPLETED") && strcmp(sstate, "FAILED") &&
               strcmp(sstate, "CANCELLED") && strcmp(sstate, "TIMEOUT") && sstate[0] &&
               !R->done_error[0]) {
      snprintf(R->done_error, sizeof R->done_error, "Slurm job %lld ended %s",
               (long long)R->sched_id, sstate);
    }
    if (!strcmp(sstate, "TIMEOUT")) R->walltime = 1;
    snprintf(R->sched_state, sizeof R->sched_state, "%s", sstate[0] ? sstate : "GONE");
    R->status = status;
    R->ended = 1;
    pthread_mutex_unlock(&g_srv.lock);
  }
  free(out);
  free(ids);
}

static void slurm_stop(srv_run *R) { R->cancel_pending = 1; }

static int slurm_recover(srv_run *R) {
  long long id = 0;
  if (sscanf(R->handle, "slurm:%lld", &id) != 1 || id <= 0) return 0;
  R->sched_id = id;
  return 1;
}

const srv_backend srv_backend_slurm = {
    .name = "slurm",
    .tick_s = 1.0,
    .submit = slurm_submit,
    .poll = slurm_poll,
    .stop = slurm_stop,
    .kill = NULL,
    .recover = slurm_recover,
};

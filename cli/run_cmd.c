/* spflow run: parse the spec, run it, report progress.
 *
 * Progress goes to a terminal as a bar with ETA (stderr), or as NDJSON --
 * one JSON object per line -- to a file descriptor for the daemon
 * (--progress ndjson[:FD], default FD 1).  SIGTERM/SIGINT ask the run to
 * stop: it writes a checkpoint and the process exits with status 143.
 */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "spflow/sp.h"
#include "spflow/sp_spec.h"
#ifdef SP_HAVE_MPI
#include <mpi.h>
#endif

static atomic_int g_stop; /* set by the signal handler: the CLI's own state */
static int g_quiet;       /* MPI ranks other than 0 print nothing */

static void on_signal(int sig) {
  (void)sig;
  atomic_store(&g_stop, 1);
}

typedef struct cli_progress {
  int mode; /* 0 none, 1 bar, 2 ndjson */
  FILE *out;
  int bar_drawn;
  long long step; /* last step reported */
} cli_progress;

static void fmt_eta(double s, char *buf, size_t n) {
  if (!(s >= 0) || !isfinite(s)) {
    snprintf(buf, n, "--:--");
    return;
  }
  long t = (long)(s + 0.5);
  if (t >= 3600)
    snprintf(buf, n, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else
    snprintf(buf, n, "%02ld:%02ld", t / 60, t % 60);
}

/* JSON has no NaN/Infinity: such values become null. */
static void json_num(FILE *f, double v) {
  if (isfinite(v))
    fprintf(f, "%.17g", v);
  else
    fputs("null", f);
}

static int on_progress(const sp_progress *pr, void *ud) {
  cli_progress *c = ud;
  c->step = (long long)pr->step;
  if (g_quiet) return 0;
  if (c->mode == 2) {
    /* the keys of sp_protocol.h, which the daemon reads */
    fprintf(c->out,
            "{\"" SP_PK_EVENT "\":\"%s\",\"" SP_PK_STEP "\":%lld,\"" SP_PK_STEPS
            "\":%lld,\"" SP_PK_TIME "\":",
            pr->event, (long long)pr->step, (long long)pr->steps);
    json_num(c->out, pr->time);
    fprintf(c->out, ",\"" SP_PK_FRACTION "\":");
    json_num(c->out, pr->fraction);
    fprintf(c->out, ",\"" SP_PK_STEPS_PER_S "\":");
    json_num(c->out, pr->steps_per_s);
    fprintf(c->out, ",\"" SP_PK_ETA_S "\":");
    json_num(c->out, pr->eta_s >= 0 ? pr->eta_s : NAN);
    if (!strcmp(pr->event, SP_EV_CHECKPOINT))
      fprintf(c->out, ",\"" SP_PK_PATH "\":\"checkpoint.h5\"");
    fprintf(c->out, ",\"" SP_PK_OBSERVABLES "\":{");
    for (int i = 0; i < pr->nobs; i++) {
      fprintf(c->out, "%s\"%s\":", i ? "," : "", pr->obs_names[i]);
      json_num(c->out, pr->obs[i]);
    }
    fprintf(c->out, "}}\n");
    fflush(c->out);
  } else if (c->mode == 1) {
    const int width = 30;
    int fill = (int)(pr->fraction * width + 0.5);
    if (fill > width) fill = width;
    char eta[32];
    fmt_eta(pr->eta_s, eta, sizeof eta);
    char bar[64];
    for (int i = 0; i < width; i++)
      bar[i] = i < fill ? '#' : '.';
    bar[width] = 0;
    fprintf(stderr, "\r[%s] %5.1f%%  step %lld/%lld  %.1f steps/s  ETA %s   ", bar,
            100 * pr->fraction, (long long)pr->step, (long long)pr->steps, pr->steps_per_s, eta);
    fflush(stderr);
    c->bar_drawn = 1;
  }
  return 0;
}

static void on_log(int level, const char *line, void *ud) {
  cli_progress *c = ud;
  if (g_quiet) return;
  if (c->mode == 1 && c->bar_drawn) {
    fputc('\n', stderr);
    c->bar_drawn = 0;
  }
  (void)level;
  fprintf(stderr, "%s\n", line);
}

static char *read_file(const char *path, size_t *len) {
  FILE *f = strcmp(path, "-") ? fopen(path, "rb") : stdin;
  if (!f) return NULL;
  size_t cap = 1 << 16, n = 0;
  char *buf = malloc(cap);
  while (buf) {
    size_t r = fread(buf + n, 1, cap - n, f);
    n += r;
    if (n < cap) break;
    cap *= 2;
    char *nb = realloc(buf, cap);
    if (!nb) {
      free(buf);
      buf = NULL;
    }
    buf = nb;
  }
  if (f != stdin) fclose(f);
  if (buf) {
    buf[n < cap ? n : cap - 1] = 0;
    *len = n;
  }
  return buf;
}

static int run_main(int argc, char **argv, const void *mpi_comm);

/* The MPI build runs every `spflow run` through MPI, alone (a singleton
 * start, no mpirun) or as one of `mpirun -np N` ranks, so one rank and N
 * ranks run the same code.  Threads inside a rank only call MPI from the
 * main thread (FUNNELED: OpenMP loops and FFTW's threads never do). */
int sp_cli_run(int argc, char **argv) {
#ifdef SP_HAVE_MPI
  int provided = 0;
  if (MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
    fprintf(stderr, "spflow run: MPI_Init_thread failed\n");
    return SP_EXIT_FAILED;
  }
  int rc;
  if (provided < MPI_THREAD_FUNNELED) {
    fprintf(stderr, "spflow run: this MPI does not support MPI_THREAD_FUNNELED\n");
    rc = SP_EXIT_FAILED;
  } else {
    MPI_Comm world = MPI_COMM_WORLD;
    rc = run_main(argc, argv, &world);
  }
  MPI_Finalize();
  return rc;
#else
  return run_main(argc, argv, NULL);
#endif
}

static int run_main(int argc, char **argv, const void *mpi_comm) {
#ifdef SP_HAVE_MPI
  int rank = 0;
  MPI_Comm_rank(*(const MPI_Comm *)mpi_comm, &rank);
  g_quiet = rank != 0;
  if (g_quiet) {
    /* usage and spec errors are the same on every rank: rank 0 says them */
    if (!freopen("/dev/null", "w", stderr)) g_quiet = 1;
  }
#endif
  const char *job = NULL, *out = NULL, *resume = NULL, *prog = NULL;
  int threads = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--out") && i + 1 < argc)
      out = argv[++i];
    else if (!strcmp(argv[i], "--resume") && i + 1 < argc)
      resume = argv[++i];
    else if (!strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--progress") && i + 1 < argc)
      prog = argv[++i];
    else if (argv[i][0] == '-' && argv[i][1]) {
      fprintf(stderr, "spflow run: unknown option %s\n", argv[i]);
      return SP_EXIT_USAGE;
    } else if (!job)
      job = argv[i];
    else {
      fprintf(stderr, "spflow run: unexpected argument %s\n", argv[i]);
      return SP_EXIT_USAGE;
    }
  }
  if (!job || !out) {
    fprintf(stderr, "usage: spflow run JOB.json --out DIR [--resume CHECKPOINT] [--threads N] "
                    "[--progress bar|ndjson[:FD]|none]\n");
    return SP_EXIT_USAGE;
  }
  cli_progress cp = {!g_quiet && isatty(2) ? 1 : 0, NULL, 0, 0};
  if (prog) {
    if (!strcmp(prog, "bar"))
      cp.mode = 1;
    else if (!strcmp(prog, "none"))
      cp.mode = 0;
    else if (!strncmp(prog, "ndjson", 6)) {
      cp.mode = 2;
      int fd = 1;
      if (prog[6] == ':')
        fd = atoi(prog + 7);
      else if (prog[6]) {
        fprintf(stderr, "spflow run: --progress: expected ndjson or ndjson:FD (got %s)\n", prog);
        return SP_EXIT_USAGE;
      }
      /* only rank 0 reports: the fd may not even exist on other ranks */
      cp.out = g_quiet ? NULL : fdopen(fd, "w");
      if (g_quiet) cp.mode = 0;
      if (!cp.out && !g_quiet) {
        fprintf(stderr, "spflow run: --progress: cannot write to fd %d: %s\n", fd, strerror(errno));
        return SP_EXIT_USAGE;
      }
    } else {
      fprintf(stderr, "spflow run: --progress: expected bar, none or ndjson[:FD] (got %s)\n", prog);
      return SP_EXIT_USAGE;
    }
  }
  size_t len = 0;
  char *text = read_file(job, &len);
  if (!text) {
    fprintf(stderr, "spflow run: cannot read %s: %s\n", job, strerror(errno));
    return SP_EXIT_USAGE;
  }
  sp_params p;
  sp_spec_errors errs = {0};
  int rc = sp_spec_parse(text, len, &p, &errs);
  free(text);
  if (rc) {
    for (int i = 0; i < errs.count; i++)
      fprintf(stderr, "%s: %s: %s\n", job, errs.items[i].pointer[0] ? errs.items[i].pointer : "/",
              errs.items[i].msg);
    if (cp.mode == 2)
      fprintf(cp.out,
              "{\"event\":\"done\",\"state\":\"failed\",\"step\":0,\"error\":\"invalid "
              "spec (%d errors)\"}\n",
              errs.count);
    sp_spec_errors_free(&errs);
    return SP_EXIT_USAGE;
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, NULL);
  sigaction(SIGINT, &sa, NULL);

  sp_run_opts o = {0};
  o.out_dir = out;
  o.resume = resume;
  o.progress = on_progress;
  o.progress_ud = &cp;
  o.progress_interval_s = cp.mode == 2 ? 0.5 : 0.2;
  o.log = on_log;
  o.log_ud = &cp;
  o.stop = &g_stop;
  o.sim.threads = threads;
  o.sim.mpi_comm = mpi_comm;
  sp_error err = {0};
  rc = sp_run(&p, &o, &err);
  sp_params_free(&p);
  if (cp.mode == 1 && cp.bar_drawn) fputc('\n', stderr);
  const char *state = rc == SP_OK ? "completed" : rc == SP_ECANCELED ? "cancelled" : "failed";
  if (cp.mode == 2) {
    fprintf(cp.out, "{\"event\":\"done\",\"state\":\"%s\",\"step\":%lld", state, cp.step);
    if (rc && rc != SP_ECANCELED) {
      fprintf(cp.out, ",\"error\":\"");
      for (const char *q = err.msg; *q; q++) {
        if (*q == '"' || *q == '\\') fputc('\\', cp.out);
        if ((unsigned char)*q >= 0x20) fputc(*q, cp.out);
      }
      fputc('"', cp.out);
    }
    fprintf(cp.out, "}\n");
    fflush(cp.out);
  }
  if (rc == SP_OK) {
    fprintf(stderr, "results in %s (result.h5 + result.xmf, observables.csv, summary.json)\n", out);
    return SP_EXIT_OK;
  }
  if (rc == SP_ECANCELED) {
    fprintf(stderr, "stopped; checkpoint in %s/checkpoint.h5 (continue with --resume)\n", out);
    return SP_EXIT_STOPPED;
  }
  fprintf(stderr, "spflow run: %s\n", err.msg);
  return rc == SP_EINVAL || rc == SP_ENOTSUP ? SP_EXIT_USAGE : SP_EXIT_FAILED;
}

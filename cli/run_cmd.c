/* spflow run: parse the spec, run it, report progress.
 *
 * Progress goes to a terminal as a bar with ETA (stderr), or as NDJSON --
 * one JSON object per line -- to a file descriptor for the daemon
 * (--progress ndjson[:FD], default FD 1) or appended to a file
 * (--progress ndjson:@FILE).  SIGTERM/SIGINT ask the run to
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
    sp_cli_bar(stderr, pr->fraction, (long long)pr->step, (long long)pr->steps, pr->steps_per_s,
               pr->eta_s);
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

static const char run_usage[] =
    "usage: spflow run JOB.json --out DIR [options]\n"
    "Run a simulation described by the job document JOB.json (\"-\" = stdin).\n"
    "\n"
    "options:\n"
    "  --out DIR            output directory (created); refused when it already holds the\n"
    "                       results of a run (spec.json, observables.csv, result.h5, ...)\n"
    "  --resume CHECKPOINT  continue from a checkpoint.h5 (the spec may differ only in\n"
    "                       steps and output); writes into DIR\n"
    "  --force              overwrite the results already in DIR\n"
    "  --threads N          threads (default: the job's resources.threads, else\n"
    "                       $OMP_NUM_THREADS, else $SLURM_CPUS_PER_TASK, else every core)\n"
    "  --progress MODE      bar (default on a terminal), none (default otherwise),\n"
    "                       ndjson[:FD] (one JSON object per line on FD, default 1),\n"
    "                       ndjson:@FILE (appended to FILE, flushed per line)\n"
    "  --fft-planning P     estimate, measure or patient: how FFTW plans the transforms\n"
    "                       (default: measure from 128^3 grid points, estimate below);\n"
    "                       a resumed run plans as its checkpoint says\n"
    "  --fft-wisdom FILE    cache of measured FFT plans (default\n"
    "                       $XDG_CACHE_HOME/spflow/fftw-wisdom); none: no cache\n"
    "  --distributed        MPI build, one rank: run the distributed engine anyway (its\n"
    "                       results are bitwise those of `mpirun -np N`); without it one\n"
    "                       rank runs the serial engine\n"
    "  -h, --help           this text\n"
    "\n"
    "environment:\n"
    "  OMP_NUM_THREADS, SLURM_CPUS_PER_TASK   default --threads (in that order)\n"
    "  OMP_WAIT_POLICY      PASSIVE unless set (waiting threads sleep)\n"
    "\n"
    "exit status: 0 completed, 1 failed, 2 bad usage or invalid spec,\n"
    "143 stopped by SIGTERM/SIGINT after writing DIR/checkpoint.h5\n";

/* The files a run writes: a directory holding any of them has results that
 * --out would overwrite.  (Other files -- the job document itself, the
 * daemon's stderr.txt -- may share the directory.) */
static const char *const result_names[] = {
    "spec.json", "observables.csv", "summary.json",  "log.txt",
    "result.h5", "result.xmf",      "checkpoint.h5", "vtk"};

static const char *existing_result(const char *dir) {
  char path[4200];
  for (size_t i = 0; i < sizeof result_names / sizeof result_names[0]; i++) {
    snprintf(path, sizeof path, "%s/%s", dir, result_names[i]);
    if (access(path, F_OK) == 0) return result_names[i];
  }
  return NULL;
}

/* A positive integer from the environment, else 0. */
static int env_threads(const char *name) {
  const char *v = getenv(name);
  if (!v || !v[0]) return 0;
  char *end;
  long n = strtol(v, &end, 10);
  /* OMP_NUM_THREADS may be a list ("4,2") for nested levels: the first counts */
  if (end == v || (*end && *end != ',') || n <= 0 || n > 1 << 16) return 0;
  return (int)n;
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
  const char *job = NULL, *out = NULL, *resume = NULL, *prog = NULL, *wisdom = NULL;
  int threads = 0, force = 0, planning = -2, distributed = 0; /* planning -2: by grid size, below */
  if (sp_cli_wants_help(argc, argv)) {
    fputs(run_usage, stdout);
    return SP_EXIT_OK;
  }
  for (int i = 1; i < argc; i++) {
    const int has_value = i + 1 < argc;
    if (!strcmp(argv[i], "--out") && has_value)
      out = argv[++i];
    else if (!strcmp(argv[i], "--resume") && has_value)
      resume = argv[++i];
    else if (!strcmp(argv[i], "--threads") && has_value) {
      char *end;
      long n = strtol(argv[++i], &end, 10);
      if (*end || n <= 0 || n > 1 << 16) {
        fprintf(stderr, "spflow run: --threads: expected a positive integer (got %s)\n", argv[i]);
        return SP_EXIT_USAGE;
      }
      threads = (int)n;
    } else if (!strcmp(argv[i], "--progress") && has_value)
      prog = argv[++i];
    else if (!strcmp(argv[i], "--force"))
      force = 1;
    else if (!strcmp(argv[i], "--fft-planning") && has_value) {
      const char *v = argv[++i];
      planning = !strcmp(v, "estimate")  ? SP_FFT_ESTIMATE
                 : !strcmp(v, "measure") ? SP_FFT_MEASURE
                 : !strcmp(v, "patient") ? SP_FFT_PATIENT
                                         : -1;
      if (planning < 0) {
        fprintf(stderr,
                "spflow run: --fft-planning: expected estimate, measure or patient (got %s)\n", v);
        return SP_EXIT_USAGE;
      }
    } else if (!strcmp(argv[i], "--fft-wisdom") && has_value)
      wisdom = argv[++i];
    else if (!strcmp(argv[i], "--distributed"))
      distributed = 1;
    else if (argv[i][0] == '-' && argv[i][1]) {
      fprintf(stderr, "spflow run: unknown option %s (spflow run --help)\n", argv[i]);
      return SP_EXIT_USAGE;
    } else if (!job)
      job = argv[i];
    else {
      fprintf(stderr, "spflow run: unexpected argument %s\n", argv[i]);
      return SP_EXIT_USAGE;
    }
  }
  if (!job || !out) {
    fprintf(stderr, "usage: spflow run JOB.json --out DIR [--resume CHECKPOINT] [--force] "
                    "[--threads N] [--progress bar|ndjson[:FD|:@FILE]|none] "
                    "[--fft-planning estimate|measure|patient] [--fft-wisdom FILE|none]   "
                    "(spflow run --help)\n");
    return SP_EXIT_USAGE;
  }
  const char *found = resume || force ? NULL : existing_result(out);
#ifdef SP_HAVE_MPI
  /* rank 0 looks (the others could already see its new files) */
  int nranks = 1, any = found != NULL;
  MPI_Comm_size(*(const MPI_Comm *)mpi_comm, &nranks);
  MPI_Bcast(&any, 1, MPI_INT, 0, *(const MPI_Comm *)mpi_comm);
  if (!any) found = NULL;
  /* one rank is the serial engine unless asked otherwise (bitwise equal
   * to the SP_MPI=OFF build; the distributed engine differs from it in
   * the last bits, docs/scaling.md) */
  if (nranks == 1 && !distributed) mpi_comm = NULL;
#else
  if (distributed) {
    fprintf(stderr, "spflow run: --distributed needs the MPI build (SP_MPI=ON)\n");
    return SP_EXIT_USAGE;
  }
#endif
  if (found) {
    fprintf(stderr,
            "spflow run: %s already holds the results of a run (%s/%s); choose another --out, "
            "continue it with --resume %s/checkpoint.h5, or overwrite it with --force\n",
            out, out, found, out);
    return SP_EXIT_USAGE;
  }
  const char *threads_from = "--threads";
  if (threads == 0 && (threads = env_threads("OMP_NUM_THREADS")) > 0)
    threads_from = "OMP_NUM_THREADS";
  if (threads == 0 && (threads = env_threads("SLURM_CPUS_PER_TASK")) > 0)
    threads_from = "SLURM_CPUS_PER_TASK";
  cli_progress cp = {!g_quiet && isatty(2) ? 1 : 0, NULL, 0, 0};
  if (prog) {
    if (!strcmp(prog, "bar"))
      cp.mode = 1;
    else if (!strcmp(prog, "none"))
      cp.mode = 0;
    else if (!strncmp(prog, "ndjson", 6)) {
      cp.mode = 2;
      int fd = 1;
      const char *file = NULL;
      if (prog[6] == ':' && prog[7] == '@' && prog[8])
        file = prog + 8;
      else if (prog[6] == ':')
        fd = atoi(prog + 7);
      else if (prog[6]) {
        fprintf(stderr,
                "spflow run: --progress: expected ndjson, ndjson:FD or ndjson:@FILE (got %s)\n",
                prog);
        return SP_EXIT_USAGE;
      }
      /* only rank 0 reports: the fd may not even exist on other ranks.  A
       * file is appended to (a resumed run continues it) and flushed per
       * line, so a reader that keeps its offset never sees half a line
       * twice -- the daemon tails it this way under mpirun and srun, where
       * an inherited fd does not reach the ranks. */
      if (!g_quiet) cp.out = file ? fopen(file, "a") : fdopen(fd, "w");
      if (cp.out) setvbuf(cp.out, NULL, _IOFBF, 1 << 16); /* a line goes out in one write */
      if (g_quiet) cp.mode = 0;
      if (!cp.out && !g_quiet) {
        if (file)
          fprintf(stderr, "spflow run: --progress: cannot append to %s: %s\n", file,
                  strerror(errno));
        else
          fprintf(stderr, "spflow run: --progress: cannot write to fd %d: %s\n", fd,
                  strerror(errno));
        return SP_EXIT_USAGE;
      }
    } else {
      fprintf(stderr, "spflow run: --progress: expected bar, none or ndjson[:FD|:@FILE] (got %s)\n",
              prog);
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
  if (p.resources.present) {
    /* where the job runs is the daemon's business; threads per rank is ours */
    fprintf(stderr,
            "spflow run: resources: only threads is used here (backend, ranks, nodes, walltime "
            "and partition are for the job daemon)\n");
    /* after --threads, before the environment */
    int from_flag = threads > 0 && !strcmp(threads_from, "--threads");
    if (p.resources.threads > 0 && !from_flag) {
      threads = p.resources.threads;
      threads_from = "resources.threads";
    }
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
  if (threads > 0)
    fprintf(stderr, "spflow run: %d thread%s (%s)\n", threads, threads == 1 ? "" : "s",
            threads_from);
  else
    fprintf(stderr, "spflow run: one thread per core\n");
  /* Measured plans pay off on the grids where the step is long: at 128^3
   * and above the transforms are 1.6x (128^3) to 6x (256^3) faster for a
   * planning of seconds; below, estimate (the same plans everywhere). */
  if (planning == -2)
    planning = (double)p.mesh.n[0] * p.mesh.n[1] * p.mesh.n[2] >= 128.0 * 128 * 128
                   ? SP_FFT_MEASURE
                   : SP_FFT_ESTIMATE;
  o.sim.fft_planning = planning;
  /* measured plans are cached per user: $XDG_CACHE_HOME/spflow/fftw-wisdom
   * (default ~/.cache/...); FFTW wisdom is valid only on the machine that
   * measured it, so a home directory shared by different CPUs wants
   * --fft-wisdom per machine */
  char wbuf[4096];
  if (!wisdom) {
    const char *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME");
    if (xdg && xdg[0])
      snprintf(wbuf, sizeof wbuf, "%s/spflow/fftw-wisdom", xdg);
    else if (home && home[0])
      snprintf(wbuf, sizeof wbuf, "%s/.cache/spflow/fftw-wisdom", home);
    else
      wbuf[0] = '\0';
    wisdom = wbuf;
  }
  o.fft_wisdom_file = (wisdom[0] && strcmp(wisdom, "none")) ? wisdom : NULL;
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

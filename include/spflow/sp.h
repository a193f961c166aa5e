/* spflow: Smoothed-Profile direct numerical simulation of colloids.
 *
 * Lifecycle of one simulation (no global state: several may coexist in a
 * process, each owning its FFT plans and buffers):
 *
 *     sp_params p = ...;                       // sp_spec_parse() or by hand
 *     sp_error err;
 *     sp_sim *sim = sp_sim_create(&p, NULL, &err); // NULL on failure, err filled
 *     sp_sim_step(sim, 100);                   // advance 100 steps
 *     sp_sim_destroy(sim);                     // NULL is a no-op
 *
 * sp_run() (below) is the whole driver used by `spflow run`: snapshots,
 * observables, checkpoints and the summary in an output directory.
 *
 * The engine never prints, exits or aborts; every failure is a return code
 * and a message from sp_sim_errmsg().
 */
#ifndef SPFLOW_SP_H
#define SPFLOW_SP_H

#include <stdatomic.h>
#include <stdint.h>

#include "sp_error.h"
#include "sp_params.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SP_VERSION_STRING "0.1.0"

typedef struct sp_sim sp_sim;

/* How FFTW plans the transforms.  Estimate picks the algorithm by a model
 * (the same in every process); measure and patient time candidates (faster
 * transforms, 1.3x at 64^3 and 5-6x at 256^3, at a planning cost of
 * seconds to minutes) and give plans that depend on the machine and the
 * moment, so a checkpoint keeps their FFTW wisdom and a resumed run
 * rebuilds the same plans from it. */
typedef enum sp_fft_planning {
  SP_FFT_ESTIMATE = 0, /* FFTW_ESTIMATE (default) */
  SP_FFT_MEASURE = 1,  /* FFTW_MEASURE */
  SP_FFT_PATIENT = 2   /* FFTW_PATIENT */
} sp_fft_planning;

/* Options of the process rather than of the physics (not in the job spec). */
typedef struct sp_sim_opts {
  int threads;            /* threads for FFTW and grid/particle loops; <= 0 = all cores */
  int fft_planning;       /* sp_fft_planning */
  const char *fft_wisdom; /* FFTW wisdom (text) to plan from with measure/patient, or NULL */
  /* MPI builds (SP_MPI=ON): the address of the MPI_Comm whose ranks share
   * this simulation (the engine duplicates it; every rank calls the
   * engine's functions collectively); NULL: this process alone, no MPI
   * call at all.  A build without MPI refuses a non-NULL value. */
  const void *mpi_comm;
} sp_sim_opts;

/* Create a simulation at step 0 with its initial configuration.  Copies *p
 * (the caller keeps ownership of p).  Plans FFTs and allocates everything a
 * step needs; sp_sim_step never allocates.  Returns NULL and fills *err
 * (code, field, message) on failure. */
SP_API sp_sim *sp_sim_create(const sp_params *p, const sp_sim_opts *opts, sp_error *err);

/* Release everything; NULL is a no-op. */
SP_API void sp_sim_destroy(sp_sim *sim);

/* FFT planning of this simulation: the mode, the wall time it took, the
 * FFTW wisdom of its plans (NULL with estimate; owned by sim), and whether
 * the plans were rebuilt from the wisdom given in sp_sim_opts (1) or
 * planned afresh (0). */
SP_API int sp_sim_fft_planning(const sp_sim *sim);
SP_API double sp_sim_fft_planning_seconds(const sp_sim *sim);
SP_API const char *sp_sim_fft_wisdom(const sp_sim *sim);
SP_API int sp_sim_fft_from_wisdom(const sp_sim *sim);

/* Advance n steps.  Returns SP_OK, SP_ENUMERIC on a NaN/blow-up (message
 * names the step and the quantity; the state is that of the last good
 * step). */
SP_API int sp_sim_step(sp_sim *sim, int64_t n);

/* Message of the last failed call on sim; owned by sim, valid until the
 * next call. */
SP_API const char *sp_sim_errmsg(const sp_sim *sim);

/* The parameters in use (owned by sim). */
SP_API const sp_params *sp_sim_params(const sp_sim *sim);

SP_API int64_t sp_sim_step_count(const sp_sim *sim);
SP_API double sp_sim_time(const sp_sim *sim);
SP_API double sp_sim_dt(const sp_sim *sim);

/* Observables: a fixed list of column names for this simulation
 * (job-spec.md "Observables"), and their current values. */
SP_API int sp_sim_observable_count(const sp_sim *sim);
SP_API const char *sp_sim_observable_name(const sp_sim *sim, int i);
/* Fill vals[0..count-1] with the values at the current step. */
SP_API int sp_sim_observe(sp_sim *sim, double *vals);

/* Particle state access (arrays of 3*N doubles, lab frame). */
SP_API int64_t sp_sim_nparticles(const sp_sim *sim);
SP_API int sp_sim_get_particles(const sp_sim *sim, double *pos, double *vel, double *omega,
                                double *force_h, double *torque_h);
/* Periodic image counters (3*N): how many times each particle has been
 * wrapped into the box along each axis since the start (+1 per crossing of
 * the upper face).  The unwrapped position is pos + image * L per axis
 * (L = n dx), continuous in time: what a mean-square displacement needs.
 * Lees-Edwards shear (shear.method lees_edwards): a y crossing also shifts x
 * by the image offset, so the unwrapped x is x + i_x L_x + i_y gamma(t) L_y
 * with the accumulated strain gamma(t) (observable strain; docs/method.md
 * §4.5).
 * Kept in checkpoints, so a resumed run continues them. */
SP_API int sp_sim_get_images(const sp_sim *sim, int64_t *image);

/* Trajectory analysis of a run directory's particle frames (result.h5,
 * output.particles_every): writes DIR/msd.csv (lag, lag_time, msd_x,
 * msd_y, msd_z, msd, samples), DIR/vacf.csv (lag, lag_time, vacf,
 * vacf_normalised, wacf, wacf_normalised, samples: translational and
 * angular velocity autocorrelations) and DIR/analysis.json (frames used,
 * the diffusion coefficient from MSD = 2 D t + c per axis over the fit
 * window, and that window), from the unwrapped positions, averaged over
 * the particles and every time origin.  The fit window is [fit_from,
 * fit_to] in lag time (tau); fit_to <= 0 (or o NULL): 10 % to 50 % of the
 * frames' time span.  Errors (no result.h5, no particle frames, one frame,
 * a window without two lags) name the file or field; nothing is written
 * then. */
typedef struct sp_analyze_opts {
  double fit_from, fit_to;
} sp_analyze_opts;
/* What sp_analyze found (res may be NULL): frames read and on the grid of
 * interval_steps, lags written, the window used and D (NAN without a fit:
 * fewer than two lags), D_axis = slope / 2 per axis. */
typedef struct sp_analysis {
  int64_t frames, frames_used, interval_steps, lags;
  double fit_from, fit_to, D, D_axis[3];
  int fit_points;
} sp_analysis;
SP_API int sp_analyze(const char *dir, const sp_analyze_opts *o, sp_analysis *res, sp_error *err);

/* Checkpoint: the complete state (fields, particles with their history,
 * step, time, RNG) in an HDF5 file, so that a resumed run continues bit for
 * bit.  sp_sim_load_checkpoint refuses a checkpoint of a different grid,
 * mode or particle set. */
SP_API int sp_sim_save_checkpoint(sp_sim *sim, const char *path);
SP_API int sp_sim_load_checkpoint(sp_sim *sim, const char *path);
/* The FFT planning a checkpoint was written with, and its FFTW wisdom
 * (*wisdom: malloc'ed, release with free(); NULL with estimate).  Create
 * the simulation that loads the checkpoint with these in sp_sim_opts, and
 * its plans are those of the run that wrote it (bit-for-bit resume). */
SP_API int sp_checkpoint_fft_planning(const char *path, int *planning, char **wisdom,
                                      sp_error *err);

/* ---- the run driver ------------------------------------------------- */

typedef struct sp_progress {
  int64_t step;       /* current step */
  int64_t steps;      /* final step of the run */
  double time;        /* simulated time */
  double fraction;    /* progress of this run in [0,1] */
  double steps_per_s; /* measured rate */
  double eta_s;       /* estimated seconds to the end */
  int nobs;           /* number of observables */
  const char *const *obs_names;
  const double *obs; /* latest observables row */
  const char *event; /* "progress", "snapshot", "checkpoint" */
} sp_progress;

/* Return nonzero to stop the run (it then checkpoints and returns
 * SP_ECANCELED). */
typedef int (*sp_progress_fn)(const sp_progress *pr, void *ud);
/* Log lines of the run (also written to DIR/log.txt). */
typedef void (*sp_log_fn)(int level, const char *line, void *ud);

typedef struct sp_run_opts {
  const char *out_dir;     /* output directory (created if missing) */
  const char *resume;      /* checkpoint to continue from, or NULL */
  sp_progress_fn progress; /* may be NULL */
  void *progress_ud;
  double progress_interval_s; /* minimum seconds between progress calls (0 = every row) */
  sp_log_fn log;              /* may be NULL */
  void *log_ud;
  atomic_int *stop; /* set nonzero (e.g. from a signal handler) to stop cleanly */
  sp_sim_opts sim;  /* threads, FFT planning (a resume plans as its checkpoint) */
  const char
      *fft_wisdom_file; /* FFTW wisdom cache read and updated by measured planning, or NULL */
} sp_run_opts;

/* Run the job described by *p to p->steps, writing spec.json,
 * observables.csv, log.txt, result.h5 + result.xmf, VTK files when asked,
 * checkpoint.h5 and summary.json into opts->out_dir.  Returns SP_OK,
 * SP_ECANCELED (stopped; a checkpoint was written), or an error with
 * err filled (a failed run leaves its log and last checkpoint). */
SP_API int sp_run(const sp_params *p, const sp_run_opts *opts, sp_error *err);

#ifdef __cplusplus
}
#endif
#endif

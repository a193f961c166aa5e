/* spflow: the contract between `spflow run` and the job daemon spflowd.
 *
 * The daemon starts the engine as
 *   spflow run job.json --out . --progress ndjson:@progress.ndjson [--resume checkpoint.h5]
 * (directly, under mpirun or under srun) and tails one JSON object per line
 * from that file, which the engine appends to and flushes per line.  Every object has the key
 * SP_PK_EVENT naming one of the events below; all but "done" carry the
 * progress keys (step, steps, time, fraction, steps_per_s, eta_s and the
 * object observables); "checkpoint" adds "path"; "done" has "state" and,
 * when the run failed, "error".  The exit status is one of SP_EXIT_*.
 * Both sides include this header (cli/run_cmd.c writes, server/jobqueue.c
 * reads), so a name changes in one place. */
#ifndef SPFLOW_SP_PROTOCOL_H
#define SPFLOW_SP_PROTOCOL_H

/* exit statuses of every spflow subcommand; the daemon maps them to job
 * states */
enum {
  SP_EXIT_OK = 0,       /* completed */
  SP_EXIT_FAILED = 1,   /* the run failed (numerical blow-up, I/O, ...) */
  SP_EXIT_USAGE = 2,    /* bad command line or invalid spec */
  SP_EXIT_STOPPED = 143 /* stopped by SIGTERM/SIGINT after writing a checkpoint */
};

/* events */
#define SP_EV_START "start"
#define SP_EV_PROGRESS "progress"
#define SP_EV_SNAPSHOT "snapshot"
#define SP_EV_CHECKPOINT "checkpoint"
#define SP_EV_DONE "done"

/* keys */
#define SP_PK_EVENT "event"
#define SP_PK_STEP "step"
#define SP_PK_STEPS "steps"
#define SP_PK_TIME "time"
#define SP_PK_FRACTION "fraction"
#define SP_PK_STEPS_PER_S "steps_per_s"
#define SP_PK_ETA_S "eta_s"
#define SP_PK_OBSERVABLES "observables"
#define SP_PK_PATH "path"
#define SP_PK_STATE "state"
#define SP_PK_ERROR "error"

/* the numeric progress keys, in the order the engine writes them */
#define SP_PROGRESS_NUMBER_KEYS                                                                    \
  { SP_PK_STEP, SP_PK_STEPS, SP_PK_TIME, SP_PK_FRACTION, SP_PK_STEPS_PER_S, SP_PK_ETA_S }

#endif

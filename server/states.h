/* spflowd: the job states, defined once (like SP_ERRNO_MAP in sp_error.h).
 *
 *   queued -> running -> completed | failed | cancelled
 *   running -> cancelling (a cancel, until the engine exits) -> cancelled
 *   running -> interrupted (daemon shutdown or restart; re-queued at start)
 *
 * X(NAME, text, terminal): the enum SRV_<NAME>, the text stored in jobs.db
 * and shown by the API, and whether the state is final.  Header-only, so the
 * event ring (events.c) and the scheduler (jobqueue.c) both use it without
 * depending on each other. */
#ifndef SPFLOWD_STATES_H
#define SPFLOWD_STATES_H

#include <string.h>

#define SRV_STATE_MAP(X)                                                                           \
  X(QUEUED, "queued", 0)                                                                           \
  X(RUNNING, "running", 0)                                                                         \
  X(CANCELLING, "cancelling", 0)                                                                   \
  X(COMPLETED, "completed", 1)                                                                     \
  X(FAILED, "failed", 1)                                                                           \
  X(CANCELLED, "cancelled", 1)                                                                     \
  X(INTERRUPTED, "interrupted", 1)

typedef enum srv_state {
#define SRV_STATE_ENUM(name, text, terminal) SRV_##name,
  SRV_STATE_MAP(SRV_STATE_ENUM)
#undef SRV_STATE_ENUM
      SRV_NSTATES
} srv_state;

static const char *const srv_state_names[SRV_NSTATES] = {
#define SRV_STATE_TEXT(name, text, terminal) text,
    SRV_STATE_MAP(SRV_STATE_TEXT)
#undef SRV_STATE_TEXT
};

/* The text of a state: ST(QUEUED) is "queued". */
#define ST(name) (srv_state_names[SRV_##name])

static inline int srv_is_terminal(const char *state) {
#define SRV_STATE_TERM(name, text, terminal)                                                       \
  if ((terminal) && !strcmp(state, text)) return 1;
  SRV_STATE_MAP(SRV_STATE_TERM)
#undef SRV_STATE_TERM
  return 0;
}

/* SRV_NSTATES for a text that is no state. */
static inline srv_state srv_state_of(const char *state) {
  for (int i = 0; i < SRV_NSTATES; i++)
    if (!strcmp(state, srv_state_names[i])) return (srv_state)i;
  return SRV_NSTATES;
}

#endif

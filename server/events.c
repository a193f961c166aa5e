/* spflowd: the numbered event ring and Server-Sent Events streams.
 *
 * One global sequence of ids for every job, seeded from the start time in
 * milliseconds so that ids keep increasing across restarts.  The ring keeps
 * the last SRV_RING events; a stream resumes after Last-Event-ID with what
 * is still in the ring.  Readers run in their connection's own thread
 * (MHD_USE_THREAD_PER_CONNECTION), so they block on the condvar with a
 * heartbeat timeout; they never return 0 (which would spin).  While waiting
 * they look at the socket once a second, so a client that went away (a
 * closed browser tab) frees its stream slot within a second instead of at
 * the next heartbeat.
 *
 * The same streams come as NDJSON (one {"id","event","data"} object per line,
 * heartbeats {"event":"ping"}) when the client asks for
 * Accept: application/x-ndjson (curl | jq).
 */
#define _GNU_SOURCE /* POLLRDHUP */
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "srv.h"

#define SRV_RING 4096

typedef struct ev {
  int64_t id;
  char job[SRV_ID_LEN + 1];
  char type[16];
  int terminal;
  char *data;
} ev;

static ev ring[SRV_RING];
static int64_t base_id, next_id;
static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t cv;
static int ended;

void srv_events_init(void) {
  pthread_condattr_t a;
  pthread_condattr_init(&a);
  pthread_condattr_setclock(&a, CLOCK_MONOTONIC);
  pthread_cond_init(&cv, &a);
  pthread_condattr_destroy(&a);
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  base_id = (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
  next_id = base_id;
}

void srv_events_shutdown(void) {
  pthread_mutex_lock(&mu);
  ended = 1;
  pthread_cond_broadcast(&cv);
  pthread_mutex_unlock(&mu);
}

int64_t srv_event_publish(const char *job, const char *type, const char *data) {
  pthread_mutex_lock(&mu);
  int64_t id = next_id++;
  ev *e = &ring[id % SRV_RING];
  free(e->data);
  e->id = id;
  snprintf(e->job, sizeof e->job, "%s", job ? job : "");
  snprintf(e->type, sizeof e->type, "%s", type);
  e->data = strdup(data);
  e->terminal = 0;
  if (!strcmp(type, "state")) {
    cJSON *j = srv_json_parse(data);
    cJSON *s = cJSON_GetObjectItemCaseSensitive(j, "state");
    /* "interrupted" with requeued (a time limit: resubmitted) goes on */
    e->terminal = cJSON_IsString(s) && srv_is_terminal(s->valuestring) &&
                  !cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(j, "requeued"));
    cJSON_Delete(j);
  }
  pthread_cond_broadcast(&cv);
  pthread_mutex_unlock(&mu);
  return id;
}

void srv_event_state(const char *job, const char *state, const char *error) {
  srv_event_state_ex(job, state, error, NULL, 0);
}

void srv_event_state_ex(const char *job, const char *state, const char *error, const char *reason,
                        int requeued) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "job", job);
  cJSON_AddStringToObject(o, "state", state);
  if (error)
    cJSON_AddStringToObject(o, "error", error);
  else
    cJSON_AddNullToObject(o, "error");
  if (reason) cJSON_AddStringToObject(o, "reason", reason);
  if (requeued) cJSON_AddTrueToObject(o, "requeued");
  char *s = srv_json_print(o);
  srv_event_publish(job, "state", s);
  free(s);
  cJSON_Delete(o);
}

/* ---- streams ------------------------------------------------------------ */

typedef struct sse {
  char job[SRV_ID_LEN + 1]; /* "" = all jobs */
  int64_t last;             /* last event id delivered (or skipped) */
  char *buf;
  size_t len, off;
  int end_after; /* end once buf is flushed */
  int ndjson;    /* application/x-ndjson instead of text/event-stream */
  int fd;        /* the connection's socket (owned by MHD), -1 unknown */
  double next_hb;
} sse;

/* The peer closed its end (or the socket failed). */
static int peer_gone(int fd) {
  if (fd < 0) return 0;
  struct pollfd p = {fd, POLLRDHUP, 0};
  return poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR | POLLNVAL));
}

static void sse_set(sse *s, char *text) {
  free(s->buf);
  s->buf = text;
  s->len = strlen(text);
  s->off = 0;
}

/* One event in the stream's wire format; id 0 = no id (a state snapshot). */
static char *format_event(const sse *s, int64_t id, const char *type, const char *data) {
  size_t n = strlen(data) + 128;
  char *t = malloc(n);
  char ids[40] = "";
  if (s->ndjson) {
    if (id > 0) snprintf(ids, sizeof ids, "\"id\":%lld,", (long long)id);
    snprintf(t, n, "{%s\"event\":\"%s\",\"data\":%s}\n", ids, type, data);
  } else {
    if (id > 0) snprintf(ids, sizeof ids, "id: %lld\n", (long long)id);
    snprintf(t, n, "%sevent: %s\ndata: %s\n\n", ids, type, data);
  }
  return t;
}

static ssize_t sse_reader(void *cls, uint64_t pos, char *buf, size_t max) {
  (void)pos;
  sse *s = cls;
  for (;;) {
    if (s->off < s->len) {
      size_t n = s->len - s->off;
      if (n > max) n = max;
      memcpy(buf, s->buf + s->off, n);
      s->off += n;
      return (ssize_t)n;
    }
    if (s->end_after) return MHD_CONTENT_READER_END_OF_STREAM;
    pthread_mutex_lock(&mu);
    for (;;) {
      if (ended || atomic_load(&g_srv.shutting_down) || peer_gone(s->fd)) {
        pthread_mutex_unlock(&mu);
        return MHD_CONTENT_READER_END_OF_STREAM;
      }
      int64_t oldest = next_id - SRV_RING > base_id ? next_id - SRV_RING : base_id;
      if (s->last + 1 < oldest) s->last = oldest - 1;
      const ev *found = NULL;
      while (s->last + 1 < next_id) {
        const ev *e = &ring[(s->last + 1) % SRV_RING];
        s->last++;
        if (!s->job[0] || !strcmp(e->job, s->job)) {
          found = e;
          break;
        }
      }
      if (found) {
        sse_set(s, format_event(s, found->id, found->type, found->data));
        if (s->job[0] && found->terminal) s->end_after = 1;
        break;
      }
      double now = srv_now_mono();
      if (now >= s->next_hb) {
        s->next_hb = now + g_srv.cfg.heartbeat_s;
        sse_set(s, strdup(s->ndjson ? "{\"event\":\"ping\"}\n" : ": ping\n\n"));
        break;
      }
      struct timespec ts;
      clock_gettime(CLOCK_MONOTONIC, &ts);
      double wait = s->next_hb - now;
      if (wait > 1.0) wait = 1.0;
      ts.tv_sec += (time_t)wait;
      ts.tv_nsec += (long)((wait - (double)(time_t)wait) * 1e9);
      if (ts.tv_nsec >= 1000000000L) {
        ts.tv_sec++;
        ts.tv_nsec -= 1000000000L;
      }
      pthread_cond_timedwait(&cv, &mu, &ts);
    }
    pthread_mutex_unlock(&mu);
  }
}

static void sse_free(void *cls) {
  sse *s = cls;
  free(s->buf);
  free(s);
}

/* Is there a terminal state event of job after id `last` still in the ring? */
static int terminal_in_ring(const char *job, int64_t last) {
  int found = 0;
  int64_t oldest = next_id - SRV_RING > base_id ? next_id - SRV_RING : base_id;
  for (int64_t id = last + 1 > oldest ? last + 1 : oldest; id < next_id; id++) {
    const ev *e = &ring[id % SRV_RING];
    if (e->terminal && !strcmp(e->job, job)) found = 1;
  }
  return found;
}

int64_t srv_events_current(void) {
  pthread_mutex_lock(&mu);
  int64_t id = next_id - 1;
  pthread_mutex_unlock(&mu);
  return id;
}

struct MHD_Response *srv_sse_response(const char *job, int64_t last_id, const char *initial,
                                      int64_t cur_id, int ndjson, int fd) {
  sse *s = calloc(1, sizeof *s);
  s->fd = fd;
  snprintf(s->job, sizeof s->job, "%s", job ? job : "");
  s->ndjson = ndjson;
  int initial_terminal = 0;
  if (job && initial) {
    cJSON *j = srv_json_parse(initial);
    cJSON *st = cJSON_GetObjectItemCaseSensitive(j, "state");
    initial_terminal = cJSON_IsString(st) && srv_is_terminal(st->valuestring);
    cJSON_Delete(j);
  }
  int send_initial;
  pthread_mutex_lock(&mu);
  if (last_id > 0) {
    /* replay; a finished job whose terminal event left the ring gets its
     * state (and the end) instead */
    s->last = last_id;
    send_initial = initial_terminal && !terminal_in_ring(job, last_id);
  } else {
    /* the current state first; the stream ends at once when it is final */
    s->last = cur_id;
    send_initial = job && initial;
  }
  pthread_mutex_unlock(&mu);
  char *first = send_initial ? format_event(s, 0, "state", initial) : strdup("");
  size_t n = strlen(first) + 32;
  char *t = malloc(n);
  snprintf(t, n, "%s%s", ndjson ? "" : "retry: 3000\n\n", first);
  free(first);
  sse_set(s, t);
  s->end_after = send_initial && initial_terminal;
  s->next_hb = srv_now_mono() + g_srv.cfg.heartbeat_s;
  struct MHD_Response *resp =
      MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, sse_reader, s, sse_free);
  if (!resp) {
    sse_free(s);
    return NULL;
  }
  MHD_add_response_header(resp, "Content-Type",
                          ndjson ? "application/x-ndjson" : "text/event-stream; charset=utf-8");
  MHD_add_response_header(resp, "Cache-Control", "no-cache");
  MHD_add_response_header(resp, "X-Accel-Buffering", "no");
  return resp;
}

/* spflowd: the connection budget and the request deadline.
 *
 * Connection model (thread per connection; see http.c for why): every
 * connection libmicrohttpd accepts is tracked here through
 * MHD_OPTION_NOTIFY_CONNECTION.  Two budgets, accounted separately:
 *   requests  --conn-limit connections that are not event streams;
 *   streams   --max-streams open SSE/NDJSON streams (all clients together).
 * libmicrohttpd's own limit is their sum, and a request becomes a stream
 * only when a stream slot is free (else 503), so open streams can never
 * take the connections that requests need.  The per-address limit is off
 * by default: every loopback client (browser tabs, spflow watch, curl)
 * shares 127.0.0.1, so it only locked everyone out.
 *
 * Deadline: libmicrohttpd's --conn-timeout counts idleness only, so a client
 * that trickles one header byte every few seconds would hold its connection
 * forever.  Here each request must be read completely (headers and body)
 * within --request-timeout of the moment the connection became ready for it
 * (accepted, or the previous response finished).  A reaper thread shuts
 * down the socket of a connection past its deadline; libmicrohttpd then sees
 * the end of the stream and closes it.  The response phase has no deadline
 * (a large download to a slow reader is legitimate; idleness still counts).
 *
 * The socket is shut down under `mu`, and libmicrohttpd calls
 * NOTIFY_CLOSED (which removes the entry under `mu`) before it closes the
 * descriptor, so the reaper never touches a descriptor number that was
 * reused by another connection.
 */
#include <pthread.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <time.h>

#include "srv.h"

typedef struct tracked {
  struct MHD_Connection *conn;
  int fd;
  double deadline; /* monotonic s; 0 = none (responding); -1 = already cut */
  int stream;      /* holds a stream slot */
  struct tracked *prev, *next;
} tracked;

static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t cv;
static tracked *head;
static int nconns, nstreams, stopping;
static pthread_t reaper_thread;
static int reaper_started;

static tracked *of(struct MHD_Connection *c) {
  const union MHD_ConnectionInfo *i =
      MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
  return i ? (tracked *)i->socket_context : NULL;
}

void srv_conn_notify(void *cls, struct MHD_Connection *c, void **socket_context,
                     enum MHD_ConnectionNotificationCode code) {
  (void)cls;
  if (code == MHD_CONNECTION_NOTIFY_STARTED) {
    tracked *t = calloc(1, sizeof *t);
    *socket_context = t;
    if (!t) return;
    const union MHD_ConnectionInfo *i =
        MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
    t->conn = c;
    t->fd = i ? (int)i->connect_fd : -1;
    t->deadline = srv_now_mono() + g_srv.cfg.request_timeout_s;
    pthread_mutex_lock(&mu);
    t->next = head;
    if (head) head->prev = t;
    head = t;
    nconns++;
    pthread_mutex_unlock(&mu);
    return;
  }
  tracked *t = *socket_context;
  if (!t) return;
  pthread_mutex_lock(&mu);
  if (t->prev)
    t->prev->next = t->next;
  else
    head = t->next;
  if (t->next) t->next->prev = t->prev;
  nconns--;
  if (t->stream) nstreams--;
  pthread_mutex_unlock(&mu);
  free(t);
  *socket_context = NULL;
}

void srv_conn_request_read(struct MHD_Connection *c) {
  tracked *t = of(c);
  if (!t) return;
  pthread_mutex_lock(&mu);
  if (t->deadline > 0) t->deadline = 0;
  pthread_mutex_unlock(&mu);
}

void srv_conn_request_done(struct MHD_Connection *c) {
  tracked *t = of(c);
  if (!t) return;
  pthread_mutex_lock(&mu);
  if (t->stream) nstreams--;
  t->stream = 0;
  if (t->deadline >= 0) t->deadline = srv_now_mono() + g_srv.cfg.request_timeout_s;
  pthread_mutex_unlock(&mu);
}

int srv_conn_stream_acquire(struct MHD_Connection *c) {
  tracked *t = of(c);
  int ok = 0;
  pthread_mutex_lock(&mu);
  if (t && (t->stream || nstreams < (int)g_srv.cfg.max_streams)) {
    if (!t->stream) nstreams++;
    t->stream = 1;
    ok = 1;
  }
  pthread_mutex_unlock(&mu);
  return ok ? 0 : -1;
}

void srv_conn_counts(int *conns, int *streams) {
  pthread_mutex_lock(&mu);
  *conns = nconns;
  *streams = nstreams;
  pthread_mutex_unlock(&mu);
}

static void *reaper(void *arg) {
  (void)arg;
  pthread_mutex_lock(&mu);
  while (!stopping) {
    double now = srv_now_mono();
    int cut = 0;
    for (tracked *t = head; t; t = t->next) {
      if (t->deadline > 0 && now >= t->deadline && t->fd >= 0) {
        shutdown(t->fd, SHUT_RDWR);
        t->deadline = -1;
        cut++;
      }
    }
    if (cut)
      srv_log("closed %d connection%s that did not send a complete request within %g s", cut,
              cut == 1 ? "" : "s", g_srv.cfg.request_timeout_s);
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    ts.tv_nsec += 250000000L; /* deadlines are enforced to within 0.25 s */
    if (ts.tv_nsec >= 1000000000L) {
      ts.tv_sec++;
      ts.tv_nsec -= 1000000000L;
    }
    pthread_cond_timedwait(&cv, &mu, &ts);
  }
  pthread_mutex_unlock(&mu);
  return NULL;
}

int srv_conn_start(void) {
  pthread_condattr_t a;
  pthread_condattr_init(&a);
  pthread_condattr_setclock(&a, CLOCK_MONOTONIC);
  pthread_cond_init(&cv, &a);
  pthread_condattr_destroy(&a);
  if (pthread_create(&reaper_thread, NULL, reaper, NULL) != 0) return -1;
  reaper_started = 1;
  return 0;
}

void srv_conn_stop(void) {
  if (!reaper_started) return;
  pthread_mutex_lock(&mu);
  stopping = 1;
  pthread_cond_broadcast(&cv);
  pthread_mutex_unlock(&mu);
  pthread_join(reaper_thread, NULL);
  reaper_started = 0;
}

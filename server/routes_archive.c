/* spflowd: GET /api/v1/jobs/{id}/archive[?names=a,b] -- a job's files (the
 * manifest, or the named ones) as one POSIX ustar stream, under the
 * directory <id>/.
 *
 * Hand-written rather than libarchive (Debian libarchive-dev): libarchive
 * writes by pushing into a callback, while libmicrohttpd pulls the body from
 * one, so using it would need a thread and a pipe per download; ustar is a
 * 512-byte header per file (POSIX.1-1988, pax "ustar" format) and zero
 * padding, which this file produces while MHD asks for the next block.
 * Sizes of 8 GiB and more use the base-256 size field (GNU tar's extension,
 * read by GNU tar, bsdtar and Python's tarfile).  Files are opened one at a
 * time when the stream reaches them; a file that shrinks meanwhile is padded
 * with zeros to the size its header declared.  The body is sent chunked (its
 * length is only known file by file). */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "srv.h"

typedef struct arc {
  char id[SRV_ID_LEN + 1];
  char dir[4400];
  srv_file *files;
  int n, cur; /* files, the one being sent */
  int phase;  /* 0 header, 1 data, 2 padding, 3 end blocks, 4 done */
  int fd;
  int64_t size, off; /* of the current file */
  char block[512];
  int block_off, block_len;
  int end_left; /* bytes of the two zero end blocks still to send */
} arc;

static void octal(char *dst, size_t width, uint64_t v) {
  /* width - 1 octal digits and a NUL */
  dst[width - 1] = 0;
  for (size_t i = width - 1; i-- > 0; v >>= 3)
    dst[i] = (char)('0' + (v & 7));
}

/* The ustar header of one file: 0 ok, -1 name too long. */
static int header(char h[512], const char *id, const char *name, int64_t size, time_t mtime) {
  memset(h, 0, 512);
  char full[400];
  snprintf(full, sizeof full, "%s/%s", id, name);
  size_t len = strlen(full);
  if (len <= 100) {
    memcpy(h, full, len);
  } else { /* prefix (155) + "/" + name (100) */
    const char *cut = NULL;
    for (const char *p = full; *p; p++)
      if (*p == '/' && (size_t)(p - full) <= 155 && len - (size_t)(p - full) - 1 <= 100) {
        cut = p;
        break;
      }
    if (!cut) return -1;
    memcpy(h + 345, full, (size_t)(cut - full));
    memcpy(h, cut + 1, len - (size_t)(cut - full) - 1);
  }
  octal(h + 100, 8, 0644);
  octal(h + 108, 8, 0);
  octal(h + 116, 8, 0);
  if ((uint64_t)size < 077777777777ULL) {
    octal(h + 124, 12, (uint64_t)size);
  } else { /* base-256: the high bit of the first byte set */
    uint64_t v = (uint64_t)size;
    for (int i = 11; i >= 1; i--, v >>= 8)
      h[124 + i] = (char)(v & 0xff);
    h[124] = (char)0x80;
  }
  octal(h + 136, 12, (uint64_t)(mtime > 0 ? mtime : 0));
  h[156] = '0';
  memcpy(h + 257, "ustar", 6); /* magic "ustar\0", version "00" */
  memcpy(h + 263, "00", 2);
  memcpy(h + 265, "spflow", 6);
  memcpy(h + 297, "spflow", 6);
  memset(h + 148, ' ', 8);
  unsigned sum = 0;
  for (int i = 0; i < 512; i++)
    sum += (unsigned char)h[i];
  snprintf(h + 148, 8, "%06o", sum); /* six digits, NUL, and the space kept */
  h[155] = ' ';
  return 0;
}

/* Start file a->cur: open it and build its header; skips files that are
 * gone or cannot be named. */
static void next_file(arc *a) {
  for (; a->cur < a->n; a->cur++) {
    struct stat st;
    int fd = srv_open_beneath(a->dir, a->files[a->cur].name, &st);
    if (fd < 0) continue;
    if (header(a->block, a->id, a->files[a->cur].name, st.st_size, st.st_mtime) != 0) {
      close(fd);
      continue;
    }
    a->fd = fd;
    a->size = st.st_size;
    a->off = 0;
    a->block_off = 0;
    a->block_len = 512;
    a->phase = 0;
    return;
  }
  a->phase = 3;
  a->end_left = 1024;
}

static ssize_t arc_read(void *cls, uint64_t pos, char *buf, size_t max) {
  (void)pos;
  arc *a = cls;
  size_t done = 0;
  while (done < max) {
    if (a->phase == 0) { /* header */
      size_t k = (size_t)(a->block_len - a->block_off);
      if (k > max - done) k = max - done;
      memcpy(buf + done, a->block + a->block_off, k);
      a->block_off += (int)k;
      done += k;
      if (a->block_off == a->block_len) a->phase = 1;
    } else if (a->phase == 1) { /* data */
      if (a->off >= a->size) {
        close(a->fd);
        a->fd = -1;
        a->phase = 2;
        int pad = (int)((512 - a->size % 512) % 512);
        memset(a->block, 0, sizeof a->block);
        a->block_off = 0;
        a->block_len = pad;
        continue;
      }
      size_t want = max - done;
      if ((int64_t)want > a->size - a->off) want = (size_t)(a->size - a->off);
      ssize_t r = read(a->fd, buf + done, want);
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) { /* shrank under us: zeros up to the declared size */
        memset(buf + done, 0, want);
        r = (ssize_t)want;
      }
      a->off += r;
      done += (size_t)r;
    } else if (a->phase == 2) { /* padding */
      size_t k = (size_t)(a->block_len - a->block_off);
      if (k > max - done) k = max - done;
      memset(buf + done, 0, k);
      a->block_off += (int)k;
      done += k;
      if (a->block_off == a->block_len) {
        a->cur++;
        next_file(a);
      }
    } else if (a->phase == 3) { /* two zero blocks end the archive */
      size_t k = (size_t)a->end_left < max - done ? (size_t)a->end_left : max - done;
      memset(buf + done, 0, k);
      a->end_left -= (int)k;
      done += k;
      if (a->end_left == 0) a->phase = 4;
    } else {
      break;
    }
  }
  if (done == 0) return MHD_CONTENT_READER_END_OF_STREAM;
  return (ssize_t)done;
}

static void arc_free(void *cls) {
  arc *a = cls;
  if (a->fd >= 0) close(a->fd);
  free(a->files);
  free(a);
}

/* Is name one of the comma-separated names? */
static int listed(const char *names, const char *name) {
  size_t n = strlen(name);
  for (const char *p = names; *p;) {
    const char *c = strchr(p, ',');
    size_t k = c ? (size_t)(c - p) : strlen(p);
    if (k == n && !strncmp(p, name, n)) return 1;
    if (!c) break;
    p = c + 1;
  }
  return 0;
}

enum MHD_Result srv_h_job_archive(srv_req *r) {
  const char *id = r->params[0];
  srv_job j;
  memset(&j, 0, sizeof j);
  int rc = 1;
  srv_file *items = NULL;
  int count = 0;
  if (srv_valid_id(id)) {
    pthread_mutex_lock(&g_srv.lock);
    rc = srv_store_get(id, &j);
    if (rc == 0 && srv_store_list_files(id, &items, &count) != 0) rc = -1;
    pthread_mutex_unlock(&g_srv.lock);
  }
  if (rc != 0) {
    free(items);
    if (rc == 0) srv_job_free(&j);
    return srv_reply_problem(r, rc > 0 ? MHD_HTTP_NOT_FOUND : MHD_HTTP_INTERNAL_SERVER_ERROR,
                             rc > 0 ? "not-found" : "internal",
                             rc > 0 ? "No such job" : "Store error", id);
  }
  srv_job_free(&j);
  const char *names = srv_arg(r, "names");
  if (names && names[0]) { /* every name must be in the manifest */
    int kept = 0;
    for (int i = 0; i < count; i++)
      if (listed(names, items[i].name)) items[kept++] = items[i];
    for (const char *p = names; *p;) {
      const char *c = strchr(p, ',');
      size_t k = c ? (size_t)(c - p) : strlen(p);
      int found = 0;
      for (int i = 0; i < kept && !found; i++)
        found = strlen(items[i].name) == k && !strncmp(items[i].name, p, k);
      if (!found && k > 0) {
        char d[600];
        snprintf(d, sizeof d, "not in the manifest: %.*s", (int)(k < 500 ? k : 500), p);
        free(items);
        return srv_reply_problem(r, MHD_HTTP_NOT_FOUND, "not-found", "No such file", d);
      }
      if (!c) break;
      p = c + 1;
    }
    count = kept;
  }
  arc *a = calloc(1, sizeof *a);
  if (!a) {
    free(items);
    return MHD_NO;
  }
  snprintf(a->id, sizeof a->id, "%.26s", id);
  srv_job_dir(id, a->dir, sizeof a->dir);
  a->files = items;
  a->n = count;
  a->fd = -1;
  next_file(a);
  struct MHD_Response *resp =
      MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 64 * 1024, arc_read, a, arc_free);
  if (!resp) {
    arc_free(a);
    return MHD_NO;
  }
  char disp[96];
  snprintf(disp, sizeof disp, "attachment; filename=\"%.26s.tar\"", id);
  MHD_add_response_header(resp, "Content-Type", "application/x-tar");
  MHD_add_response_header(resp, "Content-Disposition", disp);
  MHD_add_response_header(resp, "Cache-Control", "no-store");
  return srv_queue(r, MHD_HTTP_OK, resp);
}

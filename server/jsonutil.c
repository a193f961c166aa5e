/* spflowd: small helpers — time, ids, hashing (libcrypto EVP), files,
 * logging, media types. */
#define _DEFAULT_SOURCE
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <openssl/evp.h>

#include "srv.h"

double srv_now_mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void srv_now_iso(char out[32]) {
  time_t t = time(NULL);
  struct tm tm;
  gmtime_r(&t, &tm);
  strftime(out, 32, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

int srv_random_bytes(void *buf, size_t n) {
  unsigned char *p = buf;
  while (n > 0) {
    ssize_t k = getrandom(p, n, 0);
    if (k < 0) {
      if (errno == EINTR) continue;
      return -1;
    }
    p += k;
    n -= (size_t)k;
  }
  return 0;
}

/* ULID: 48-bit ms timestamp + 80 random bits, Crockford base32.  Within one
 * millisecond the random part is incremented so ids stay ordered. */
void srv_new_id(char out[SRV_ID_LEN + 1]) {
  static const char alphabet[] = "0123456789ABCDEFGHJKMNPQRSTVWXYZ";
  static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
  static uint64_t last_ms;
  static unsigned char last_rand[10];
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  uint64_t ms = (uint64_t)ts.tv_sec * 1000u + (uint64_t)(ts.tv_nsec / 1000000);
  unsigned char b[16];
  pthread_mutex_lock(&mu);
  if (ms <= last_ms) {
    ms = last_ms;
    for (int i = 9; i >= 0; i--)
      if (++last_rand[i] != 0) break;
  } else {
    last_ms = ms;
    if (srv_random_bytes(last_rand, sizeof last_rand) != 0) memset(last_rand, 0, sizeof last_rand);
    last_rand[0] &= 0x7f; /* leave room for increments */
  }
  for (int i = 0; i < 6; i++)
    b[i] = (unsigned char)(ms >> (8 * (5 - i)));
  memcpy(b + 6, last_rand, 10);
  pthread_mutex_unlock(&mu);
  /* 128 bits -> 26 chars: the first char holds 3 bits */
  int bit = -2; /* 130 bits total, 2 leading zero bits */
  for (int c = 0; c < SRV_ID_LEN; c++) {
    int v = 0;
    for (int k = 0; k < 5; k++, bit++) {
      int bitval = 0;
      if (bit >= 0) bitval = (b[bit / 8] >> (7 - bit % 8)) & 1;
      v = (v << 1) | bitval;
    }
    out[c] = alphabet[v];
  }
  out[SRV_ID_LEN] = 0;
}

int srv_valid_id(const char *s) {
  if (!s || strlen(s) != SRV_ID_LEN) return 0;
  for (const char *p = s; *p; p++)
    if (!((*p >= '0' && *p <= '9') || (*p >= 'A' && *p <= 'Z'))) return 0;
  return 1;
}

static void hex(const unsigned char *d, size_t n, char *out) {
  static const char h[] = "0123456789abcdef";
  for (size_t i = 0; i < n; i++) {
    out[2 * i] = h[d[i] >> 4];
    out[2 * i + 1] = h[d[i] & 15];
  }
  out[2 * n] = 0;
}

void srv_sha256_hex(const void *data, size_t n, char out[65]) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int mdlen = 0;
  EVP_Digest(data, n, md, &mdlen, EVP_sha256(), NULL);
  hex(md, mdlen, out);
}

static int64_t mtime_of(const struct stat *st) {
  return (int64_t)st->st_mtim.tv_sec * 1000000000 + st->st_mtim.tv_nsec;
}

int srv_sha256_fd(int fd, char out[65], int64_t *size, int64_t *mtime_ns) {
  struct stat before, after;
  if (fstat(fd, &before) != 0) return -1;
  EVP_MD_CTX *ctx = EVP_MD_CTX_new();
  if (!ctx || !EVP_DigestInit_ex(ctx, EVP_sha256(), NULL)) {
    EVP_MD_CTX_free(ctx);
    return -1;
  }
  static const size_t bufsz = 1 << 16;
  unsigned char *buf = malloc(bufsz);
  int64_t total = 0;
  int rc = buf ? 0 : -1;
  while (rc == 0) {
    ssize_t k = pread(fd, buf, bufsz, (off_t)total);
    if (k < 0) {
      if (errno == EINTR) continue;
      rc = -1;
      break;
    }
    if (k == 0) break;
    EVP_DigestUpdate(ctx, buf, (size_t)k);
    total += k;
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int mdlen = 0;
  EVP_DigestFinal_ex(ctx, md, &mdlen);
  EVP_MD_CTX_free(ctx);
  free(buf);
  /* a file written while we read it has no single digest */
  if (rc == 0 && (fstat(fd, &after) != 0 || mtime_of(&after) != mtime_of(&before) ||
                  (int64_t)after.st_size != total))
    rc = -1;
  if (rc == 0) {
    hex(md, mdlen, out);
    if (size) *size = total;
    if (mtime_ns) *mtime_ns = mtime_of(&before);
  }
  return rc;
}

int srv_sha256_file(const char *path, char out[65], int64_t *size, int64_t *mtime_ns) {
  int fd = open(path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) return -1;
  int rc = srv_sha256_fd(fd, out, size, mtime_ns);
  close(fd);
  return rc;
}

char *srv_read_fd(int fd, size_t max, size_t *len) {
  size_t cap = 4096, n = 0;
  char *buf = malloc(cap + 1);
  if (!buf) return NULL;
  for (;;) {
    if (n == cap) {
      if (cap >= max) break;
      cap = cap * 2 > max ? max : cap * 2;
      char *nb = realloc(buf, cap + 1);
      if (!nb) break;
      buf = nb;
    }
    ssize_t k = read(fd, buf + n, cap - n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) break;
    n += (size_t)k;
  }
  buf[n] = 0;
  if (len) *len = n;
  return buf;
}

char *srv_read_file(const char *path, size_t max, size_t *len) {
  int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return NULL;
  char *buf = srv_read_fd(fd, max, len);
  close(fd);
  return buf;
}

/* write temp, fsync, rename, fsync the directory */
int srv_write_file_atomic(const char *path, const char *data, size_t len, int mode) {
  char tmp[4400];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) return -1;
  size_t off = 0;
  while (off < len) {
    ssize_t k = write(fd, data + off, len - off);
    if (k < 0) {
      if (errno == EINTR) continue;
      close(fd);
      unlink(tmp);
      return -1;
    }
    off += (size_t)k;
  }
  if (fsync(fd) != 0 || close(fd) != 0) {
    unlink(tmp);
    return -1;
  }
  if (rename(tmp, path) != 0) {
    unlink(tmp);
    return -1;
  }
  char dir[4400];
  snprintf(dir, sizeof dir, "%s", path);
  char *slash = strrchr(dir, '/');
  if (slash) {
    *slash = 0;
    int dfd = open(dir[0] ? dir : "/", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
      fsync(dfd);
      close(dfd);
    }
  }
  return 0;
}

int srv_mkdirs(const char *path, int mode) {
  char buf[4400];
  snprintf(buf, sizeof buf, "%s", path);
  for (char *p = buf + 1; *p; p++) {
    if (*p == '/') {
      *p = 0;
      if (mkdir(buf, (mode_t)mode) != 0 && errno != EEXIST) return -1;
      *p = '/';
    }
  }
  if (mkdir(buf, (mode_t)mode) != 0 && errno != EEXIST) return -1;
  return 0;
}

int srv_rmtree(const char *path) {
  struct stat st;
  if (lstat(path, &st) != 0) return errno == ENOENT ? 0 : -1;
  if (!S_ISDIR(st.st_mode)) return unlink(path);
  DIR *d = opendir(path);
  if (!d) return -1;
  struct dirent *e;
  int rc = 0;
  while ((e = readdir(d))) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    char sub[4400];
    snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
    if (srv_rmtree(sub) != 0) rc = -1;
  }
  closedir(d);
  if (rmdir(path) != 0) rc = -1;
  return rc;
}

/* Sizes of the regular files below path (symlinks not followed). */
static void dir_walk(const char *path, int64_t *total, int64_t *largest) {
  struct stat st;
  if (lstat(path, &st) != 0) return;
  if (!S_ISDIR(st.st_mode)) {
    if (!S_ISREG(st.st_mode)) return;
    *total += (int64_t)st.st_size;
    if ((int64_t)st.st_size > *largest) *largest = (int64_t)st.st_size;
    return;
  }
  DIR *d = opendir(path);
  if (!d) return;
  struct dirent *e;
  while ((e = readdir(d))) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    char sub[4400];
    snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
    dir_walk(sub, total, largest);
  }
  closedir(d);
}

int64_t srv_dir_size(const char *path) {
  int64_t total = 0, largest = 0;
  dir_walk(path, &total, &largest);
  return total;
}

int64_t srv_dir_max_file(const char *path) {
  int64_t total = 0, largest = 0;
  dir_walk(path, &total, &largest);
  return largest;
}

/* Constant time in the length of b (the secret); unequal lengths still
 * scan b fully. */
int srv_ct_equal(const char *a, const char *b) {
  size_t la = strlen(a), lb = strlen(b);
  unsigned char diff = (unsigned char)(la != lb);
  for (size_t i = 0; i < lb; i++) {
    unsigned char ca = i < la ? (unsigned char)a[i] : 0;
    diff |= (unsigned char)(ca ^ (unsigned char)b[i]);
  }
  return diff == 0;
}

char *srv_json_print(const cJSON *j) { return cJSON_PrintUnformatted(j); }

/* cJSON 1.7 records the position of every parse failure in one process-wide
 * variable (for cJSON_GetErrorPtr, which the daemon never calls), written on
 * every parse.  HTTP threads, engine monitors and the spec parser all parse,
 * so every parse in the daemon runs under this one mutex (documents are
 * small; the cost is microseconds).  *end gets the failure position. */
static pthread_mutex_t json_mu = PTHREAD_MUTEX_INITIALIZER;

void srv_json_lock(void) { pthread_mutex_lock(&json_mu); }
void srv_json_unlock(void) { pthread_mutex_unlock(&json_mu); }

cJSON *srv_json_parse_n(const char *text, size_t len, const char **end) {
  const char *e = NULL;
  srv_json_lock();
  cJSON *j = cJSON_ParseWithLengthOpts(text, len, &e, 0);
  srv_json_unlock();
  if (end) *end = e;
  return j;
}

cJSON *srv_json_parse(const char *text) {
  return text ? srv_json_parse_n(text, strlen(text), NULL) : NULL;
}

/* One line per message: control characters (a percent-decoded %0a in a URL,
 * an engine's stray escape sequence) are written as \xNN, so a client cannot
 * forge or hide log lines. */
void srv_log(const char *fmt, ...) {
  static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
  char ts[32], msg[2048], out[4 * sizeof msg];
  if (g_srv.quiet) return;
  srv_now_iso(ts);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(msg, sizeof msg, fmt, ap);
  va_end(ap);
  size_t o = 0;
  for (const unsigned char *p = (const unsigned char *)msg; *p; p++) {
    if (*p < 0x20 || *p == 0x7f || *p == '\\') {
      static const char hx[] = "0123456789abcdef";
      out[o++] = '\\';
      out[o++] = 'x';
      out[o++] = hx[*p >> 4];
      out[o++] = hx[*p & 15];
    } else {
      out[o++] = (char)*p;
    }
  }
  out[o] = 0;
  pthread_mutex_lock(&mu);
  fprintf(stderr, "%s spflowd: %s\n", ts, out);
  fflush(stderr);
  pthread_mutex_unlock(&mu);
}

const char *srv_media_type(const char *name) {
  static const struct {
    const char *ext, *type;
  } map[] = {
      {".html", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".ico", "image/x-icon"},
      {".woff2", "font/woff2"},
      {".map", "application/json"},
      {".txt", "text/plain; charset=utf-8"},
      {".csv", "text/csv; charset=utf-8"},
      {".h5", "application/x-hdf5"},
      {".xmf", "application/xml"},
      {".vti", "application/xml"},
      {".vtp", "application/xml"},
      {".vtu", "application/xml"},
      {".pvd", "application/xml"},
      {".vtkhdf", "application/x-hdf5"},
      {".series", "application/json"},
  };
  const char *dot = strrchr(name, '.');
  if (dot && !strchr(dot, '/'))
    for (size_t i = 0; i < sizeof map / sizeof map[0]; i++)
      if (!strcmp(dot, map[i].ext)) return map[i].type;
  return "application/octet-stream";
}

int srv_parse_int64(const char *s, int64_t *out) {
  if (!s || !*s) return -1;
  const char *p = s;
  int neg = 0;
  if (*p == '-') {
    neg = 1;
    p++;
  }
  if (!*p) return -1;
  int64_t v = 0;
  for (; *p; p++) {
    if (*p < '0' || *p > '9') return -1;
    if (v > (INT64_MAX - (*p - '0')) / 10) return -1;
    v = v * 10 + (*p - '0');
  }
  *out = neg ? -v : v;
  return 0;
}

/* Open root/rel for reading without following any symlink on the way and
 * without leaving root: each segment is opened with openat(O_NOFOLLOW), the
 * final one must be a regular file, and its realpath must lie below root's.
 * Returns the fd (caller closes) or -1. */
int srv_open_beneath(const char *root, const char *rel, struct stat *st) {
  if (!rel[0] || rel[0] == '/' || strlen(rel) >= 1024) return -1;
  char buf[1024];
  snprintf(buf, sizeof buf, "%s", rel);
  int dfd = open(root, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) return -1;
  char *save = NULL;
  char *seg = strtok_r(buf, "/", &save);
  int fd = -1;
  while (seg) {
    char *next = strtok_r(NULL, "/", &save);
    if (seg[0] == '.' || strchr(seg, '\\')) break; /* ".", "..", hidden files */
    if (next) {
      int nd = openat(dfd, seg, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      close(dfd);
      dfd = nd;
      if (dfd < 0) return -1;
    } else {
      fd = openat(dfd, seg, O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
    }
    seg = next;
  }
  close(dfd);
  if (fd < 0) return -1;
  if (fstat(fd, st) != 0 || !S_ISREG(st->st_mode)) {
    close(fd);
    return -1;
  }
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  /* belt and braces: the resolved path stays inside root */
  char full[4400], rroot[4096], rfull[4096];
  snprintf(full, sizeof full, "%s/%s", root, rel);
  if (!realpath(root, rroot) || !realpath(full, rfull) ||
      strncmp(rfull, rroot, strlen(rroot)) != 0 || rfull[strlen(rroot)] != '/') {
    close(fd);
    return -1;
  }
  return fd;
}

#include "cache.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <zlib.h>

/* The LRU is a doubly linked list, most recent first.  It holds one entry
 * per decoded resource (tens to hundreds), so a linear lookup costs less
 * than hashing would save. */
struct entry {
    struct entry *prev, *next;
    struct w3dc_buf *identity, *gzip;
    uint64_t bytes;
    char key[];
};

struct w3dc_cache {
    struct entry *head, *tail;
    uint64_t max_bytes;
    struct w3dc_cache_stats stats;
};

struct w3dc_cache *w3dc_cache_new(uint64_t max_bytes)
{
    struct w3dc_cache *c = calloc(1, sizeof *c);
    if (c)
        c->max_bytes = max_bytes;
    return c;
}

static void unlink_entry(struct w3dc_cache *c, struct entry *e)
{
    if (e->prev)
        e->prev->next = e->next;
    else
        c->head = e->next;
    if (e->next)
        e->next->prev = e->prev;
    else
        c->tail = e->prev;
    e->prev = e->next = NULL;
}

static void push_front(struct w3dc_cache *c, struct entry *e)
{
    e->next = c->head;
    if (c->head)
        c->head->prev = e;
    c->head = e;
    if (!c->tail)
        c->tail = e;
}

static void remove_entry(struct w3dc_cache *c, struct entry *e)
{
    unlink_entry(c, e);
    c->stats.bytes -= e->bytes;
    c->stats.entries--;
    w3dc_buf_unref(e->identity);
    w3dc_buf_unref(e->gzip);
    free(e);
}

void w3dc_cache_free(struct w3dc_cache *c)
{
    if (!c)
        return;
    while (c->head)
        remove_entry(c, c->head);
    free(c);
}

static struct entry *find(const struct w3dc_cache *c, const char *key)
{
    for (struct entry *e = c->head; e; e = e->next)
        if (strcmp(e->key, key) == 0)
            return e;
    return NULL;
}

int w3dc_cache_get(struct w3dc_cache *c, const char *key, struct w3dc_buf **identity,
                   struct w3dc_buf **gzip)
{
    struct entry *e = find(c, key);
    if (!e) {
        c->stats.misses++;
        return -1;
    }
    c->stats.hits++;
    unlink_entry(c, e);
    push_front(c, e);
    *identity = w3dc_buf_ref(e->identity);
    *gzip = w3dc_buf_ref(e->gzip);
    return 0;
}

int w3dc_cache_put(struct w3dc_cache *c, const char *key, struct w3dc_buf *identity,
                   struct w3dc_buf *gzip)
{
    struct entry *old = find(c, key);
    if (old)
        remove_entry(c, old);
    uint64_t bytes = identity->size + (gzip ? gzip->size : 0);
    if (bytes > c->max_bytes)
        return 0;
    size_t n = strlen(key) + 1;
    struct entry *e = malloc(sizeof *e + n);
    if (!e)
        return -1;
    memcpy(e->key, key, n);
    e->prev = e->next = NULL;
    e->identity = w3dc_buf_ref(identity);
    e->gzip = w3dc_buf_ref(gzip);
    e->bytes = bytes;
    push_front(c, e);
    c->stats.bytes += bytes;
    c->stats.entries++;
    while (c->stats.bytes > c->max_bytes) {
        remove_entry(c, c->tail);
        c->stats.evictions++;
    }
    return 0;
}

void w3dc_cache_drop(struct w3dc_cache *c, const char *prefix)
{
    size_t n = strlen(prefix);
    for (struct entry *e = c->head, *next; e; e = next) {
        next = e->next;
        if (strncmp(e->key, prefix, n) == 0)
            remove_entry(c, e);
    }
}

void w3dc_cache_stats(const struct w3dc_cache *c, struct w3dc_cache_stats *out)
{
    *out = c->stats;
}

/* The disk header: magic, version, payload size, CRC-32 of the payload,
 * CRC-32 of the 24 bytes before it; little-endian. */
#define DISK_MAGIC "W3DCACHE"
#define DISK_HEADER 32

static void put32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint32_t crc(const unsigned char *p, size_t n)
{
    uLong c = crc32(0L, Z_NULL, 0);
    /* crc32 takes uInt lengths: feed large payloads in pieces. */
    while (n) {
        uInt step = n > 1u << 30 ? 1u << 30 : (uInt)n;
        c = crc32(c, p, step);
        p += step;
        n -= step;
    }
    return (uint32_t)c;
}

static int key_path(char *out, size_t size, const char *dir, const char *key, const char *suffix)
{
    int n = snprintf(out, size, "%s/%s%s", dir, key, suffix);
    return n > 0 && (size_t)n < size ? 0 : -1;
}

struct w3dc_buf *w3dc_disk_cache_read(const char *dir, const char *key)
{
    char path[2048];
    if (!dir || !*dir || key_path(path, sizeof path, dir, key, ""))
        return NULL;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return NULL;
    struct w3dc_buf *b = NULL;
    unsigned char h[DISK_HEADER];
    struct stat st;
    if (fstat(fd, &st) != 0 || w3dc_read_full(fd, h, sizeof h) != 0 ||
        memcmp(h, DISK_MAGIC, 8) != 0 || get32(h + 8) != 1 ||
        get32(h + 24) != crc(h, 24))
        goto corrupt;
    uint64_t size = (uint64_t)get32(h + 12) | (uint64_t)get32(h + 16) << 32;
    if ((uint64_t)st.st_size != size + DISK_HEADER || size > SIZE_MAX)
        goto corrupt;
    if (!(b = w3dc_buf_new((size_t)size)) || w3dc_read_full(fd, b->data, b->size) != 0 ||
        crc(b->data, b->size) != get32(h + 20))
        goto corrupt;
    futimens(fd, NULL);  /* recently used: the bound evicts by mtime */
    close(fd);
    return b;
corrupt:
    w3dc_buf_unref(b);
    close(fd);
    unlink(path);
    return NULL;
}

static int write_all(int fd, const unsigned char *p, size_t n)
{
    while (n) {
        ssize_t put = write(fd, p, n);
        if (put < 0 && errno == EINTR)
            continue;
        if (put <= 0) {
            if (put == 0)
                errno = EIO;  /* write(2) gave no reason */
            return -1;
        }
        p += put;
        n -= (size_t)put;
    }
    return 0;
}

static void grew(const char *dir, uint64_t bytes);

int w3dc_disk_cache_write(const char *dir, const char *key, const struct w3dc_buf *b)
{
    char path[2048], tmp[2100];
    if (!dir || !*dir || key_path(path, sizeof path, dir, key, "")) {
        errno = ENAMETOOLONG;
        return -1;
    }
    /* The temporary name is unique per process and thread so that two
     * instances sharing the folder never write the same file. */
    static _Atomic unsigned counter;
    char suffix[64];
    snprintf(suffix, sizeof suffix, ".tmp.%ld.%u", (long)getpid(), counter++);
    if (key_path(tmp, sizeof tmp, dir, key, suffix)) {
        errno = ENAMETOOLONG;
        return -1;
    }
    unsigned char h[DISK_HEADER] = DISK_MAGIC;
    put32(h + 8, 1);
    put32(h + 12, (uint32_t)b->size);
    put32(h + 16, (uint32_t)((uint64_t)b->size >> 32));
    put32(h + 20, crc(b->data, b->size));
    put32(h + 24, crc(h, 24));
    int fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0)
        return -1;
    int ok = write_all(fd, h, sizeof h) == 0 && write_all(fd, b->data, b->size) == 0;
    if (ok)
        ok = close(fd) == 0 && rename(tmp, path) == 0;
    else {
        int write_errno = errno;
        close(fd);
        errno = write_errno;
    }
    if (ok) {
        grew(dir, DISK_HEADER + b->size);
        return 0;
    }
    int why = errno;
    unlink(tmp);
    errno = why;  /* the reason of the write, close or rename (ENOSPC, EROFS...) */
    return -1;
}

/* ---- the folder's bound ------------------------------------------------------- */

/* One bound per process: the server has one disk cache folder. */
static pthread_mutex_t bound_lock = PTHREAD_MUTEX_INITIALIZER;
static char bound_dir[1024];
static uint64_t bound_bytes;              /* 0 = none */
static _Atomic uint64_t known_bytes;      /* the folder's size, as of the last trim plus writes */

struct file_entry {
    char *name;
    uint64_t bytes;
    struct timespec used;
};

static int older_first(const void *a, const void *b)
{
    const struct timespec *x = &((const struct file_entry *)a)->used;
    const struct timespec *y = &((const struct file_entry *)b)->used;
    return x->tv_sec != y->tv_sec ? (x->tv_sec < y->tv_sec ? -1 : 1)
                                  : (x->tv_nsec > y->tv_nsec) - (x->tv_nsec < y->tv_nsec);
}

/* A temporary file that no writer will rename: its process is gone (the
 * name says which, ".tmp.PID.N"), or it is older than any write takes. */
static int stale_temporary(const char *name, const struct stat *st, time_t now)
{
    const char *t = strstr(name, ".tmp.");
    if (!t)
        return 0;
    char *end;
    long pid = strtol(t + 5, &end, 10);
    if (now - st->st_mtime > 60)
        return 1;
    return pid > 0 && *end == '.' && kill((pid_t)pid, 0) != 0 && errno == ESRCH;
}

/* Lists dir, removes the stale temporary files, then, when the entries
 * are over max (0: none), the oldest until the rest is within 90 % of it
 * (so that the writes that follow do not each list the folder again).
 * bound_lock held. */
static int trim(const char *dir, uint64_t max, struct w3dc_disk_cache_stats *st)
{
    memset(st, 0, sizeof *st);
    DIR *d = opendir(dir);
    if (!d)
        return -1;
    struct file_entry *files = NULL;
    size_t n = 0, cap = 0;
    time_t now = time(NULL);
    struct dirent *e;
    while ((e = readdir(d))) {
        struct stat fs;
        if (e->d_name[0] == '.' || fstatat(dirfd(d), e->d_name, &fs, AT_SYMLINK_NOFOLLOW) != 0 ||
            !S_ISREG(fs.st_mode))
            continue;
        if (stale_temporary(e->d_name, &fs, now)) {
            st->stale += unlinkat(dirfd(d), e->d_name, 0) == 0;
            continue;
        }
        if (strstr(e->d_name, ".tmp."))
            continue;  /* being written */
        if (n == cap) {
            size_t grown_cap = cap ? 2 * cap : 256;
            struct file_entry *grown = realloc(files, grown_cap * sizeof *grown);
            if (!grown)
                break;
            files = grown;
            cap = grown_cap;
        }
        if (!(files[n].name = strdup(e->d_name)))
            break;
        files[n].bytes = (uint64_t)fs.st_size;
        files[n].used = fs.st_mtim;
        st->bytes += files[n].bytes;
        n++;
    }
    if (n)
        qsort(files, n, sizeof *files, older_first);
    uint64_t target = max && st->bytes > max ? max - max / 10 : UINT64_MAX;
    for (size_t i = 0; i < n; i++) {
        if (st->bytes > target && unlinkat(dirfd(d), files[i].name, 0) == 0) {
            st->bytes -= files[i].bytes;
            st->evicted++;
        } else {
            st->files++;
        }
        free(files[i].name);
    }
    free(files);
    closedir(d);
    atomic_store(&known_bytes, st->bytes);
    return 0;
}

int w3dc_disk_cache_bound(const char *dir, uint64_t max_bytes, struct w3dc_disk_cache_stats *out)
{
    struct w3dc_disk_cache_stats st;
    pthread_mutex_lock(&bound_lock);
    snprintf(bound_dir, sizeof bound_dir, "%s", dir);
    bound_bytes = max_bytes;
    int rc = trim(dir, max_bytes, &st);
    pthread_mutex_unlock(&bound_lock);
    if (out)
        *out = st;
    return rc;
}

/* After a write of bytes into dir: trims the folder once its known size is
 * over the bound.  A thread that finds another trimming leaves it to it. */
static void grew(const char *dir, uint64_t bytes)
{
    uint64_t now = atomic_fetch_add(&known_bytes, bytes) + bytes;
    if (pthread_mutex_trylock(&bound_lock) != 0)
        return;
    struct w3dc_disk_cache_stats st;
    if (bound_bytes && now > bound_bytes && strcmp(dir, bound_dir) == 0)
        trim(dir, bound_bytes, &st);
    pthread_mutex_unlock(&bound_lock);
}

#include "buf.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

struct w3dc_buf *w3dc_buf_new(size_t size)
{
    if (size > SIZE_MAX - sizeof(struct w3dc_buf))
        return NULL;
    struct w3dc_buf *b = malloc(sizeof *b + size);
    if (!b)
        return NULL;
    atomic_init(&b->refs, 1);
    b->size = size;
    return b;
}

struct w3dc_buf *w3dc_buf_copy(const void *data, size_t size)
{
    struct w3dc_buf *b = w3dc_buf_new(size);
    if (b && size)
        memcpy(b->data, data, size);
    return b;
}

struct w3dc_buf *w3dc_buf_ref(struct w3dc_buf *b)
{
    if (b)
        atomic_fetch_add_explicit(&b->refs, 1, memory_order_relaxed);
    return b;
}

void w3dc_buf_unref(struct w3dc_buf *b)
{
    if (b && atomic_fetch_sub_explicit(&b->refs, 1, memory_order_acq_rel) == 1)
        free(b);
}

struct w3dc_buf *w3dc_buf_gzip(const struct w3dc_buf *b)
{
    z_stream z = {0};
    /* windowBits 15 + 16 asks zlib for the gzip wrapper instead of zlib's.
     * zlib's default level, not the best: on decoded forms (floats) level 9
     * gained 0.6 % for 5x the time (a 6 MB W3DA: 3.18 against 3.20 MB, 2.7
     * against 0.54 s), time that a job's waiters spend waiting. */
    if (b->size > UINT32_MAX ||
        deflateInit2(&z, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 9,
                     Z_DEFAULT_STRATEGY) != Z_OK)
        return NULL;
    struct w3dc_buf *out = w3dc_buf_new(deflateBound(&z, (uLong)b->size) + 18);
    if (!out)
        goto fail;
    z.next_in = (Bytef *)b->data;
    z.avail_in = (uInt)b->size;
    z.next_out = out->data;
    z.avail_out = (uInt)out->size;
    if (deflate(&z, Z_FINISH) != Z_STREAM_END || z.total_out >= b->size)
        goto fail;
    out->size = z.total_out;
    deflateEnd(&z);
    return out;
fail:
    deflateEnd(&z);
    w3dc_buf_unref(out);
    return NULL;
}

int w3dc_read_full(int fd, void *p, size_t n)
{
    unsigned char *at = p;
    while (n) {
        ssize_t got = read(fd, at, n);
        if (got < 0 && errno == EINTR)
            continue;
        if (got <= 0)
            return -1;
        at += got;
        n -= (size_t)got;
    }
    return 0;
}

int w3dc_open_regular(const char *path, struct stat *st)
{
    /* O_NONBLOCK: opening a FIFO without it waits for a writer (forever on
     * the loop thread); on a regular file it changes nothing. */
    int fd = open(path, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return -1;
    if (fstat(fd, st) != 0 || !S_ISREG(st->st_mode)) {
        int why = errno;
        close(fd);
        errno = S_ISREG(st->st_mode) ? why : EINVAL;
        return -1;
    }
    return fd;
}

/* Shared, reference-counted byte buffers: a decoded representation, a gzip
 * variant, a JSON document.  One buffer is made once and handed to every
 * response that serves it; nothing copies it per request (STYLE.md §8).
 *
 * The count is atomic because a buffer is made on a worker thread and then
 * held by the loop thread's caches and responses. */
#ifndef W3DC_BUF_H
#define W3DC_BUF_H

#include <stdatomic.h>
#include <stddef.h>

struct w3dc_buf {
    atomic_size_t refs;
    size_t size;
    unsigned char data[];
};

/* A buffer of size bytes (contents undefined) with one reference, or NULL
 * when size overflows or memory is out. */
struct w3dc_buf *w3dc_buf_new(size_t size);
/* A new buffer holding a copy of [data, data + size). */
struct w3dc_buf *w3dc_buf_copy(const void *data, size_t size);
/* Takes one more reference; returns b.  NULL-safe. */
struct w3dc_buf *w3dc_buf_ref(struct w3dc_buf *b);
/* Drops one reference and frees the buffer with the last.  NULL-safe. */
void w3dc_buf_unref(struct w3dc_buf *b);
/* The gzip (RFC 1952) form of b at zlib's default level, or NULL when zlib fails
 * or the result is not smaller than b (then the identity is served). */
struct w3dc_buf *w3dc_buf_gzip(const struct w3dc_buf *b);

/* Reads exactly n bytes from fd into p, retrying on EINTR: 0, or -1 on a
 * read error or an early end of file. */
int w3dc_read_full(int fd, void *p, size_t n);

struct stat;
/* Opens path read-only, not following a final symbolic link, and fills
 * *st: the descriptor of a regular file, else -1 (errno: open's or fstat's,
 * EINVAL for a FIFO, device, socket or folder).  The open does not block:
 * a FIFO's open would wait for a writer, and content folders are read on
 * the loop thread. */
int w3dc_open_regular(const char *path, struct stat *st);

#endif

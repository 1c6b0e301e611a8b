#include "stream.h"

#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

struct w3dc_stream {
    int refs;  /* loop thread only: the filler works under the job's reference */
    /* written by the filler, read by w3dc_stream_poll */
    _Atomic(struct w3dc_buf *) published;
    atomic_size_t made;
    /* the loop's view */
    struct w3dc_buf *body;
    size_t ready;
    int failed;
    struct w3dc_waiters readers;  /* waiting for more */
};

struct w3dc_stream *w3dc_stream_new(void)
{
    struct w3dc_stream *st = calloc(1, sizeof *st);
    if (st) {
        st->refs = 1;
        atomic_init(&st->published, NULL);
        atomic_init(&st->made, 0);
    }
    return st;
}

struct w3dc_stream *w3dc_stream_ref(struct w3dc_stream *st)
{
    if (st)
        st->refs++;
    return st;
}

void w3dc_stream_unref(struct w3dc_stream *st)
{
    if (st && --st->refs == 0) {
        /* The filler may have started the stream after the loop last
         * polled it: the buffer is the published one. */
        w3dc_buf_unref(atomic_load(&st->published));
        free(st->readers.list);
        free(st);
    }
}

void w3dc_stream_start(struct w3dc_stream *st, struct w3dc_buf *buf, size_t made)
{
    atomic_store_explicit(&st->made, made, memory_order_relaxed);
    atomic_store_explicit(&st->published, buf, memory_order_release);
}

void w3dc_stream_fill(struct w3dc_stream *st, size_t made)
{
    atomic_store_explicit(&st->made, made, memory_order_release);
}

int w3dc_stream_poll(struct w3dc_stream *st)
{
    if (!st->body)
        st->body = atomic_load_explicit(&st->published, memory_order_acquire);
    if (!st->body)
        return 0;
    size_t made = atomic_load_explicit(&st->made, memory_order_acquire);
    if (made > st->ready) {
        st->ready = made;
        w3dc_waiters_wake(&st->readers);
    }
    return 1;
}

void w3dc_stream_end(struct w3dc_stream *st, int failed)
{
    w3dc_stream_poll(st);
    st->failed = failed || !st->body || st->ready < st->body->size;
    w3dc_waiters_wake(&st->readers);
}

struct w3dc_buf *w3dc_stream_body(const struct w3dc_stream *st)
{
    return st->body;
}

size_t w3dc_stream_ready(const struct w3dc_stream *st, int *failed)
{
    *failed = st->failed;
    return st->ready;
}

int w3dc_stream_wait(struct w3dc_stream *st, const struct w3dc_waiter *w)
{
    return w3dc_waiters_add(&st->readers, w);
}

void w3dc_stream_cancel(struct w3dc_stream *st, void *arg)
{
    w3dc_waiters_cancel(&st->readers, arg);
}

/* A reader of a stream's body from `offset` on: it holds a reference of
 * the stream and remembers its waiter, to forget it when it goes away. */
struct stream_reader {
    struct w3dc_stream *st;
    uint64_t offset;
    void *waiter;
};

static long stream_read(void *arg, uint64_t at, void *out, size_t max,
                        const struct w3dc_waiter *w)
{
    struct stream_reader *sr = arg;
    at += sr->offset;
    if (at < sr->st->ready) {
        size_t n = sr->st->ready - at < max ? (size_t)(sr->st->ready - at) : max;
        memcpy(out, sr->st->body->data + at, n);
        return (long)n;
    }
    if (sr->st->failed || w3dc_stream_wait(sr->st, w) != 0)
        return W3DC_PRODUCED_FAILED;
    sr->waiter = w->arg;
    return 0;
}

static void stream_reader_free(void *arg)
{
    struct stream_reader *sr = arg;
    w3dc_stream_cancel(sr->st, sr->waiter);
    w3dc_stream_unref(sr->st);
    free(sr);
}

int w3dc_stream_producer(struct w3dc_stream *st, uint64_t offset, struct w3dc_producer *out)
{
    struct stream_reader *sr = malloc(sizeof *sr);
    if (!sr)
        return -1;
    *sr = (struct stream_reader){w3dc_stream_ref(st), offset, NULL};
    *out = (struct w3dc_producer){stream_read, stream_reader_free, sr};
    return 0;
}

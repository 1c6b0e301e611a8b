/* Response bodies made while they are sent (docs/HTTP.md "Streaming").
 *
 * A producer is what the loop's one body reader reads from: a decoded
 * form a job is still making (below) and a live stream's viewer (live.h)
 * are producers.
 *
 * A w3dc_stream is a body that a job is still making: a buffer of its
 * final size, filled from the front on a pool thread, whose final part the
 * loop sends while the rest is made.  A decoded animation (W3DA) is sent
 * this way, frame by frame, instead of after its last frame.
 *
 * Threads: the filling thread calls w3dc_stream_start and
 * w3dc_stream_fill, which publish with one atomic store; everything else
 * is for the loop thread, which takes the filler's progress up with
 * w3dc_stream_poll (so readers see it at a moment of the loop's
 * choosing), and ends the stream with w3dc_stream_end. */
#ifndef W3DC_STREAM_H
#define W3DC_STREAM_H

#include <stddef.h>
#include <stdint.h>

#include "buf.h"
#include "jobs.h"

/* A body made while it is sent (a decoded form a job is making, a live
 * stream): the loop's one reader asks it for bytes and, when there are none
 * yet, suspends the connection until the producer wakes the waiter. */
#define W3DC_PRODUCED_END (-1)    /* the body is whole (one of unknown length) */
#define W3DC_PRODUCED_FAILED (-2) /* it never will be: the connection closes */
#define W3DC_LENGTH_UNKNOWN UINT64_MAX
struct w3dc_producer {
    /* Copies up to max bytes of the body from offset at (0 = the reply's
     * first byte) into out and returns their count; 0 when none is made
     * yet, after arranging that w wakes once when more is (or at the end);
     * or W3DC_PRODUCED_END / W3DC_PRODUCED_FAILED. */
    long (*read)(void *arg, uint64_t at, void *out, size_t max, const struct w3dc_waiter *w);
    /* Frees arg and forgets the waiter it was given. */
    void (*free)(void *arg);
    void *arg;
};

struct w3dc_stream;

/* An empty stream with one reference; NULL when memory is out. */
struct w3dc_stream *w3dc_stream_new(void);
struct w3dc_stream *w3dc_stream_ref(struct w3dc_stream *st);
/* NULL-safe.  The last reference frees the stream and its buffer. */
void w3dc_stream_unref(struct w3dc_stream *st);

/* Filling thread: buf (its size final, the stream takes the reference) is
 * the body; its first `made` bytes are final. */
void w3dc_stream_start(struct w3dc_stream *st, struct w3dc_buf *buf, size_t made);
/* Filling thread: the first `made` bytes of the body are final. */
void w3dc_stream_fill(struct w3dc_stream *st, size_t made);

/* Loop thread: takes up the filler's progress and wakes the waiting
 * readers when there is more to send.  Returns 1 when the stream has a
 * body to send (it was started), else 0. */
int w3dc_stream_poll(struct w3dc_stream *st);
/* Loop thread: the job is over; failed = the body will never be whole.
 * Wakes the readers. */
void w3dc_stream_end(struct w3dc_stream *st, int failed);

/* Loop thread: the body (NULL before start; its size is final). */
struct w3dc_buf *w3dc_stream_body(const struct w3dc_stream *st);
/* Loop thread: how much of the body a reader may send; *failed when it
 * will not get more. */
size_t w3dc_stream_ready(const struct w3dc_stream *st, int *failed);
/* Loop thread: wakes w once, at the next progress or at the end (only
 * for a reader that has sent all that is ready of a stream that has not
 * failed).  -1 when memory is out. */
int w3dc_stream_wait(struct w3dc_stream *st, const struct w3dc_waiter *w);
/* Loop thread: forgets the waiters whose arg is arg (a reader that went
 * away). */
void w3dc_stream_cancel(struct w3dc_stream *st, void *arg);
/* Loop thread: a producer of st's body from byte offset on (it holds a
 * reference of st); -1 when memory is out. */
int w3dc_stream_producer(struct w3dc_stream *st, uint64_t offset, struct w3dc_producer *out);

#endif

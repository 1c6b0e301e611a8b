/* A response body that a job is still making (docs/HTTP.md "Streaming"):
 * a buffer of its final size, filled from the front on a pool thread,
 * whose final part the loop sends while the rest is made.  A decoded
 * animation (W3DA) is sent this way, frame by frame, instead of after
 * its last frame.
 *
 * Threads: the filling thread calls w3dc_stream_start and
 * w3dc_stream_fill, which publish with one atomic store; everything else
 * is for the loop thread, which takes the filler's progress up with
 * w3dc_stream_poll (so readers see it at a moment of the loop's
 * choosing), and ends the stream with w3dc_stream_end. */
#ifndef W3DC_STREAM_H
#define W3DC_STREAM_H

#include <stddef.h>

#include "buf.h"
#include "jobs.h"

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

#endif

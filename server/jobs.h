/* Slow work off the loop: decode and poster jobs on the libuv thread pool.
 *
 * At most `max_running` jobs run at once, so that the pool (of `threads`
 * workers, config.h) always has a thread for file-system requests; more
 * wait in a FIFO on the loop thread.  Jobs have a key (the representation's
 * cache key): a request for a key that is already queued or running joins
 * that job instead of starting another, and every joined waiter is woken
 * once the job is done.
 *
 * Threading: every function here is called on the loop thread; `work` runs
 * on a pool thread and must touch only its own argument; `done` and the
 * waiters' wake callbacks run on the loop thread. */
#ifndef W3DC_JOBS_H
#define W3DC_JOBS_H

#include <stddef.h>

struct uv_loop_s;
struct w3dc_jobs;

/* Who waits for a job: the loop's connection, to be resumed. */
struct w3dc_waiter {
    void (*wake)(void *arg);
    void *arg;
};

/* A list of waiters, each woken once (jobs and streams keep one). */
struct w3dc_waiters {
    struct w3dc_waiter *list;
    size_t count, capacity;
};
/* Appends w; -1 when memory is out. */
int w3dc_waiters_add(struct w3dc_waiters *ws, const struct w3dc_waiter *w);
/* Wakes every waiter and empties the list (a woken one may add itself
 * again: it joins the next wake). */
void w3dc_waiters_wake(struct w3dc_waiters *ws);
/* Removes the waiters whose arg is arg. */
void w3dc_waiters_cancel(struct w3dc_waiters *ws, void *arg);

struct w3dc_job_spec {
    const char *key;           /* copied */
    void (*work)(void *arg);   /* on a pool thread */
    void (*done)(void *arg);   /* on the loop thread, before the waiters wake */
    void *arg;
    /* Optional, on the loop thread while the job runs (w3dc_jobs_poll): a
     * look at what work has published so far; nonzero = wake the waiters
     * now (a result they can start on) rather than at the end. */
    int (*progress)(void *arg);
};

/* A job queue on loop; NULL when memory is out. */
struct w3dc_jobs *w3dc_jobs_new(struct uv_loop_s *loop, unsigned max_running);
/* Frees the queue; every job must be done (w3dc_jobs_pending == 0). */
void w3dc_jobs_free(struct w3dc_jobs *j);
/* The arg of the job with this key that is queued or running, or NULL. */
void *w3dc_jobs_find(const struct w3dc_jobs *j, const char *key);
/* Adds waiter (may be NULL: nobody waits, as for a warm-up) to the job of spec->key, starting the job (spec copied) when
 * there is none.  Returns 1 when a new job was made, 0 when the waiter
 * joined a job, -1 when memory is out (nothing changed; spec->arg is the
 * caller's). */
int w3dc_jobs_submit(struct w3dc_jobs *j, const struct w3dc_job_spec *spec,
                     const struct w3dc_waiter *waiter);
/* Calls the progress of every running job that has one, waking the
 * waiters of those that ask; the caller polls while jobs are pending
 * (loop.c: every 10 ms).  Returns w3dc_jobs_pending. */
size_t w3dc_jobs_poll(struct w3dc_jobs *j);
/* Jobs queued or running. */
size_t w3dc_jobs_pending(const struct w3dc_jobs *j);

#endif

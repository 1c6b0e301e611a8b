/* Slow work off the loop: decode and poster jobs on the libuv thread pool.
 *
 * At most `max_running` jobs run at once, so that the pool (of `threads`
 * workers, config.h) always has a thread for file-system requests; more
 * wait on the loop thread.  Jobs have a key (the representation's cache
 * key): a request for a key that is already queued or running joins that
 * job instead of starting another, and every joined waiter is woken once
 * the job is done.
 *
 * Public servers get more requests than they can work off, so the queue
 * has a policy (w3dc_jobs_set_policy):
 * - bounded: at most max_queued jobs wait per cost class; past that a new
 *   job is refused (W3DC_JOBS_FULL: the caller answers 503 + Retry-After);
 * - fair: cheap jobs (a small decode) and expensive ones (a poster, a large
 *   decode) wait in two FIFOs, a cheap job starts first, and expensive ones
 *   take at most max_running - 1 slots, so a cheap job never waits behind
 *   queued expensive ones, nor behind running ones when max_running > 1;
 * - abandoned work is dropped: a queued job whose waiters have all left
 *   (w3dc_jobs_leave) is taken out before it runs, and the policy's cancel
 *   is called instead of work and done.  A job submitted without a waiter
 *   (a warm-up) always runs.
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

/* What submit returns past the bound of the job's class. */
#define W3DC_JOBS_FULL (-2)
/* The default bound of each class (a job waits for its turn, not for
 * minutes). */
#define W3DC_JOBS_QUEUE_DEFAULT 64

struct w3dc_jobs_policy {
    size_t max_queued;              /* per class, >= 1 */
    /* The class of a job, from its arg: nonzero = expensive.  NULL: every
     * job is cheap. */
    int (*expensive)(void *arg);
    /* Called on the loop thread with the arg of a queued job dropped for
     * want of waiters (the job's reference to arg is the callee's).  NULL:
     * jobs are never dropped. */
    void (*cancel)(void *arg);
};

/* A job queue on loop, with max_queued W3DC_JOBS_QUEUE_DEFAULT and no
 * classes nor cancellation; NULL when memory is out. */
struct w3dc_jobs *w3dc_jobs_new(struct uv_loop_s *loop, unsigned max_running);
/* Sets the policy for the jobs submitted from now on (copied). */
void w3dc_jobs_set_policy(struct w3dc_jobs *j, const struct w3dc_jobs_policy *policy);
/* Frees the queue; every job must be done (w3dc_jobs_pending == 0). */
void w3dc_jobs_free(struct w3dc_jobs *j);
/* The arg of the job with this key that is queued or running, or NULL. */
void *w3dc_jobs_find(const struct w3dc_jobs *j, const char *key);
/* Adds waiter (may be NULL: nobody waits, as for a warm-up) to the job of
 * spec->key, starting the job (spec copied) when there is none.  Returns 1
 * when a new job was made, 0 when the waiter joined a job, -1 when memory
 * is out, W3DC_JOBS_FULL when the job's class has max_queued jobs waiting
 * (in both cases nothing changed; spec->arg is the caller's). */
int w3dc_jobs_submit(struct w3dc_jobs *j, const struct w3dc_job_spec *spec,
                     const struct w3dc_waiter *waiter);
/* The waiter whose arg is arg no longer waits for the job of key (its
 * client went away): it is removed and will not be woken.  A queued job
 * left without waiters is dropped (the policy's cancel); a running one
 * finishes, for the caches.  Returns 1 when arg was among its waiters,
 * 0 when it was not (or there is no such job). */
int w3dc_jobs_leave(struct w3dc_jobs *j, const char *key, void *arg);
/* Jobs waiting to start, of the cheap (0) or expensive (1) class. */
size_t w3dc_jobs_queued(const struct w3dc_jobs *j, int expensive);
/* Calls the progress of every running job that has one, waking the
 * waiters of those that ask; the caller polls while jobs are pending
 * (loop.c: every 10 ms).  Returns w3dc_jobs_pending. */
size_t w3dc_jobs_poll(struct w3dc_jobs *j);
/* Jobs queued or running. */
size_t w3dc_jobs_pending(const struct w3dc_jobs *j);

#endif

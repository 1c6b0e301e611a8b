#include "jobs.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

struct job {
    uv_work_t work;          /* first: the pool hands back &work */
    struct w3dc_jobs *owner;
    struct job *next;        /* in its queue or the running list */
    struct w3dc_job_spec spec;
    char *key;
    struct w3dc_waiters waiters;
    int expensive;
    int keep;                /* a submit without a waiter: never dropped */
};

/* A FIFO of jobs waiting to start. */
struct queue {
    struct job *head, *tail;
    size_t count;
};

struct w3dc_jobs {
    uv_loop_t *loop;
    unsigned max_running, running, running_expensive;
    struct w3dc_jobs_policy policy;
    struct queue queues[2];  /* [0] cheap, [1] expensive */
    struct job *active;      /* running */
    size_t pending;
};

struct w3dc_jobs *w3dc_jobs_new(struct uv_loop_s *loop, unsigned max_running)
{
    struct w3dc_jobs *j = calloc(1, sizeof *j);
    if (j) {
        j->loop = loop;
        j->max_running = max_running ? max_running : 1;
        j->policy.max_queued = W3DC_JOBS_QUEUE_DEFAULT;
    }
    return j;
}

void w3dc_jobs_set_policy(struct w3dc_jobs *j, const struct w3dc_jobs_policy *policy)
{
    j->policy = *policy;
    if (!j->policy.max_queued)
        j->policy.max_queued = 1;
}

void w3dc_jobs_free(struct w3dc_jobs *j)
{
    free(j);
}

static struct job *find(const struct w3dc_jobs *j, const char *key)
{
    for (int q = 0; q < 2; q++)
        for (struct job *list = j->queues[q].head; list; list = list->next)
            if (strcmp(list->key, key) == 0)
                return list;
    for (struct job *list = j->active; list; list = list->next)
        if (strcmp(list->key, key) == 0)
            return list;
    return NULL;
}

void *w3dc_jobs_find(const struct w3dc_jobs *j, const char *key)
{
    struct job *job = find(j, key);
    return job ? job->spec.arg : NULL;
}

size_t w3dc_jobs_pending(const struct w3dc_jobs *j)
{
    return j->pending;
}

size_t w3dc_jobs_queued(const struct w3dc_jobs *j, int expensive)
{
    return j->queues[expensive != 0].count;
}

int w3dc_waiters_add(struct w3dc_waiters *ws, const struct w3dc_waiter *w)
{
    if (ws->count == ws->capacity) {
        size_t cap = ws->capacity ? ws->capacity * 2 : 4;
        struct w3dc_waiter *grown = realloc(ws->list, cap * sizeof *grown);
        if (!grown)
            return -1;
        ws->list = grown;
        ws->capacity = cap;
    }
    ws->list[ws->count++] = *w;
    return 0;
}

void w3dc_waiters_wake(struct w3dc_waiters *ws)
{
    struct w3dc_waiters woken = *ws;
    *ws = (struct w3dc_waiters){0};
    for (size_t i = 0; i < woken.count; i++)
        woken.list[i].wake(woken.list[i].arg);
    free(woken.list);
}

void w3dc_waiters_cancel(struct w3dc_waiters *ws, void *arg)
{
    size_t kept = 0;
    for (size_t i = 0; i < ws->count; i++)
        if (ws->list[i].arg != arg)
            ws->list[kept++] = ws->list[i];
    ws->count = kept;
}

static void run_work(uv_work_t *req)
{
    struct job *job = (struct job *)req;
    job->spec.work(job->spec.arg);
}

static void start_next(struct w3dc_jobs *j);

/* Takes job out of the singly linked list at *head (tail, when given,
 * follows).  Returns 1 when it was there. */
static int unlink_job(struct job **head, struct job **tail, struct job *job)
{
    struct job *prev = NULL;
    for (struct job **p = head; *p; prev = *p, p = &(*p)->next)
        if (*p == job) {
            *p = job->next;
            if (tail && *tail == job)
                *tail = prev;
            job->next = NULL;
            return 1;
        }
    return 0;
}

static void job_free(struct job *job)
{
    free(job->waiters.list);
    free(job->key);
    free(job);
}

size_t w3dc_jobs_poll(struct w3dc_jobs *j)
{
    for (struct job *job = j->active; job; job = job->next)
        if (job->spec.progress && job->spec.progress(job->spec.arg))
            w3dc_waiters_wake(&job->waiters);
    return j->pending;
}

static void after_work(uv_work_t *req, int status)
{
    (void)status;  /* started jobs are never cancelled */
    struct job *job = (struct job *)req;
    struct w3dc_jobs *j = job->owner;
    unlink_job(&j->active, NULL, job);
    j->running--;
    j->running_expensive -= (unsigned)job->expensive;
    j->pending--;
    job->spec.done(job->spec.arg);
    w3dc_waiters_wake(&job->waiters);
    job_free(job);
    start_next(j);
}

/* The queue whose head starts next: cheap first; expensive while they
 * leave a slot for cheap work (all slots when there is only one). */
static struct queue *next_queue(struct w3dc_jobs *j)
{
    if (j->queues[0].head)
        return &j->queues[0];
    if (j->queues[1].head &&
        (j->max_running == 1 || j->running_expensive + 1 < j->max_running))
        return &j->queues[1];
    return NULL;
}

static void start_next(struct w3dc_jobs *j)
{
    struct queue *q;
    while (j->running < j->max_running && (q = next_queue(j))) {
        struct job *job = q->head;
        unlink_job(&q->head, &q->tail, job);
        q->count--;
        job->next = j->active;
        j->active = job;
        j->running++;
        j->running_expensive += (unsigned)job->expensive;
        /* uv_queue_work fails only on invalid arguments. */
        uv_queue_work(j->loop, &job->work, run_work, after_work);
    }
}

int w3dc_jobs_submit(struct w3dc_jobs *j, const struct w3dc_job_spec *spec,
                     const struct w3dc_waiter *waiter)
{
    struct job *job = find(j, spec->key);
    if (job) {
        if (waiter && w3dc_waiters_add(&job->waiters, waiter))
            return -1;
        job->keep |= !waiter;
        return 0;
    }
    int expensive = j->policy.expensive && j->policy.expensive(spec->arg);
    struct queue *q = &j->queues[expensive];
    if (q->count >= j->policy.max_queued)
        return W3DC_JOBS_FULL;
    job = calloc(1, sizeof *job);
    if (!job || !(job->key = strdup(spec->key)) || (waiter && w3dc_waiters_add(&job->waiters, waiter))) {
        if (job)
            job_free(job);
        return -1;
    }
    job->owner = j;
    job->spec = *spec;
    job->spec.key = job->key;
    job->expensive = expensive;
    job->keep = !waiter;
    if (q->tail)
        q->tail->next = job;
    else
        q->head = job;
    q->tail = job;
    q->count++;
    j->pending++;
    start_next(j);
    return 1;
}

int w3dc_jobs_leave(struct w3dc_jobs *j, const char *key, void *arg)
{
    struct job *job = find(j, key);
    if (!job)
        return 0;
    size_t before = job->waiters.count;
    w3dc_waiters_cancel(&job->waiters, arg);
    int left = job->waiters.count < before;
    struct queue *q = &j->queues[job->expensive];
    if (job->waiters.count || job->keep || !j->policy.cancel ||
        !unlink_job(&q->head, &q->tail, job))
        return left;  /* still wanted, or running */
    q->count--;
    j->pending--;
    void *job_arg = job->spec.arg;
    job_free(job);
    j->policy.cancel(job_arg);
    return left;
}

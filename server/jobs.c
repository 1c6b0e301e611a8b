#include "jobs.h"

#include <stdlib.h>
#include <string.h>
#include <uv.h>

struct job {
    uv_work_t work;          /* first: the pool hands back &work */
    struct w3dc_jobs *owner;
    struct job *next;        /* in the FIFO or the running list */
    struct w3dc_job_spec spec;
    char *key;
    struct w3dc_waiters waiters;
};

struct w3dc_jobs {
    uv_loop_t *loop;
    unsigned max_running, running;
    struct job *queue_head, *queue_tail;  /* waiting to start */
    struct job *active;                   /* running */
    size_t pending;
};

struct w3dc_jobs *w3dc_jobs_new(struct uv_loop_s *loop, unsigned max_running)
{
    struct w3dc_jobs *j = calloc(1, sizeof *j);
    if (j) {
        j->loop = loop;
        j->max_running = max_running ? max_running : 1;
    }
    return j;
}

void w3dc_jobs_free(struct w3dc_jobs *j)
{
    free(j);
}

static struct job *find(const struct w3dc_jobs *j, const char *key)
{
    for (struct job *list = j->queue_head; list; list = list->next)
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

static void unlink_active(struct w3dc_jobs *j, struct job *job)
{
    for (struct job **p = &j->active; *p; p = &(*p)->next)
        if (*p == job) {
            *p = job->next;
            return;
        }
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
    (void)status;  /* jobs are never cancelled */
    struct job *job = (struct job *)req;
    struct w3dc_jobs *j = job->owner;
    unlink_active(j, job);
    j->running--;
    j->pending--;
    job->spec.done(job->spec.arg);
    w3dc_waiters_wake(&job->waiters);
    free(job->key);
    free(job);
    start_next(j);
}

static void start_next(struct w3dc_jobs *j)
{
    while (j->running < j->max_running && j->queue_head) {
        struct job *job = j->queue_head;
        j->queue_head = job->next;
        if (!j->queue_head)
            j->queue_tail = NULL;
        job->next = j->active;
        j->active = job;
        j->running++;
        /* uv_queue_work fails only on invalid arguments. */
        uv_queue_work(j->loop, &job->work, run_work, after_work);
    }
}

int w3dc_jobs_submit(struct w3dc_jobs *j, const struct w3dc_job_spec *spec,
                     const struct w3dc_waiter *waiter)
{
    struct job *job = find(j, spec->key);
    if (job)
        return waiter && w3dc_waiters_add(&job->waiters, waiter) ? -1 : 0;
    job = calloc(1, sizeof *job);
    if (!job || !(job->key = strdup(spec->key)) || (waiter && w3dc_waiters_add(&job->waiters, waiter)))
        goto fail;
    job->owner = j;
    job->spec = *spec;
    job->spec.key = job->key;
    if (j->queue_tail)
        j->queue_tail->next = job;
    else
        j->queue_head = job;
    j->queue_tail = job;
    j->pending++;
    start_next(j);
    return 1;
fail:
    if (job) {
        free(job->key);
        free(job->waiters.list);
    }
    free(job);
    return -1;
}

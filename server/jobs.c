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
    struct w3dc_waiter *waiters;
    size_t nwaiters, capacity;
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

static int add_waiter(struct job *job, const struct w3dc_waiter *w)
{
    if (job->nwaiters == job->capacity) {
        size_t cap = job->capacity ? job->capacity * 2 : 4;
        struct w3dc_waiter *grown = realloc(job->waiters, cap * sizeof *grown);
        if (!grown)
            return -1;
        job->waiters = grown;
        job->capacity = cap;
    }
    job->waiters[job->nwaiters++] = *w;
    return 0;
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

static void after_work(uv_work_t *req, int status)
{
    (void)status;  /* jobs are never cancelled */
    struct job *job = (struct job *)req;
    struct w3dc_jobs *j = job->owner;
    unlink_active(j, job);
    j->running--;
    j->pending--;
    job->spec.done(job->spec.arg);
    for (size_t i = 0; i < job->nwaiters; i++)
        job->waiters[i].wake(job->waiters[i].arg);
    free(job->waiters);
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
        return waiter && add_waiter(job, waiter) ? -1 : 0;
    job = calloc(1, sizeof *job);
    if (!job || !(job->key = strdup(spec->key)) || (waiter && add_waiter(job, waiter)))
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
        free(job->waiters);
    }
    free(job);
    return -1;
}

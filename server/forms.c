/* Representations: jobs, caches, known sizes, remembered failures (forms.h). */
#include "forms.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "file.h"
#include "jobs.h"
#include "log.h"
#include "repr.h"
#include "stream.h"

#define MAX_FAILURES 64
#define KEY_MAX W3DC_FORM_KEY_MAX

/* A decode job's inputs and result, shared by the job and every request
 * that waits for it (loop thread only, hence a plain count). */
struct outcome {
    int refs;
    struct w3dc_forms *forms;
    char key[KEY_MAX];
    /* inputs, copied so that the worker touches nothing shared */
    char *path, *skeleton_path, *cache_dir;
    uint64_t size, skeleton_size;
    time_t mtime, skeleton_mtime;
    enum w3dc_kind kind;
    uint32_t nbones, nmaterials;
    struct w3dc_repr_limits limits;
    int poster;                          /* a poster of the package at path */
    struct w3dc_poster_params poster_params;
    /* results */
    int status;  /* 0 = ok, else the HTTP status of the failure */
    char message[256];
    struct w3dc_buf *identity, *gzip;
    struct w3dc_stream *stream;  /* an animation's container as it is made */
    int done;
    double seconds;
    int disk_hit, disk_written;
    int disk_error;  /* errno of a failed disk cache write, else 0 */
};

/* What a decoded form weighs, remembered after it left the memory cache so
 * that manifests and the catalog can give exact sizes. */
struct known_size {
    char key[KEY_MAX];
    uint64_t identity, gzip;
};

struct failure {
    char key[KEY_MAX];
    int status;
    char message[256];
};

struct w3dc_forms {
    const struct w3dc_config *cfg;
    struct w3dc_metrics *metrics;
    struct w3dc_cache *cache;
    struct w3dc_jobs *jobs;
    struct known_size *sizes;  /* sizes_cap once the first is known */
    size_t sizes_cap, nsizes;
    size_t oldest;             /* the next to go once the table is full */
    uint32_t *slots;           /* the sizes by key: open addressing, an
                                  entry's index + 1 (0: free), nslots a
                                  power of two over twice sizes_cap */
    size_t nslots;
    uint64_t sizes_changed;
    struct failure failures[MAX_FAILURES];
    size_t nfailures;
    int disk_error_logged;  /* the last disk cache write error logged */
};

/* ---- small helpers -------------------------------------------------------- */

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* The file index of the skeleton that an animation (clip file index
 * `file`) is sampled with, or -1. */
static int skeleton_of(const struct w3dc_object *obj, const struct w3dc_file *f)
{
    for (size_t i = 0; i < obj->nshapes; i++)
        for (size_t k = 0; k < obj->shapes[i].nclips; k++)
            if (&obj->files[obj->shapes[i].clips[k].file] == f)
                return obj->shapes[i].skeleton;
    return -1;
}

/* W3DA holds matrices of the animation and of its skeleton. */
uint64_t w3dc_forms_decoded_hash(const struct w3dc_object *obj, const struct w3dc_file *f)
{
    int sk = f->kind == W3DC_KIND_ANIMATION ? skeleton_of(obj, f) : -1;
    uint64_t h = f->hash;
    if (sk >= 0)
        h = (h ^ (obj->files[sk].hash << 1 | obj->files[sk].hash >> 63)) * 0x100000001b3u;
    return h;
}

static void decoded_key(char *out, size_t size, const struct w3dc_object *obj,
                        const struct w3dc_file *f)
{
    snprintf(out, size, "%016" PRIx64 "-%s", w3dc_forms_decoded_hash(obj, f), w3dc_repr_tag(f->kind));
}

/* The slot where key's probe sequence starts. */
static size_t home_of(const struct w3dc_forms *s, const char *key)
{
    return w3dc_catalog_hash(key, strlen(key)) & (s->nslots - 1);
}

/* The slot of key in s->slots: its entry's, or the free one it would take. */
static size_t slot_of(const struct w3dc_forms *s, const char *key)
{
    size_t mask = s->nslots - 1, i = home_of(s, key);
    while (s->slots[i] && strcmp(s->sizes[s->slots[i] - 1].key, key) != 0)
        i = (i + 1) & mask;
    return i;
}

/* The index of key's known size, or s->nsizes. */
static size_t known_at(const struct w3dc_forms *s, const char *key)
{
    uint32_t e = s->nsizes ? s->slots[slot_of(s, key)] : 0;
    return e ? e - 1 : s->nsizes;
}

/* Frees slot i, moving back the entries after it that probed past it
 * (linear probing's deletion without tombstones): an entry at j moves into
 * the hole when the hole lies between its home and j. */
static void unindex(struct w3dc_forms *s, size_t i)
{
    size_t mask = s->nslots - 1;
    for (size_t j = (i + 1) & mask; s->slots[j]; j = (j + 1) & mask) {
        size_t home = home_of(s, s->sizes[s->slots[j] - 1].key);
        if (((j - home) & mask) >= ((j - i) & mask)) {
            s->slots[i] = s->slots[j];
            i = j;
        }
    }
    s->slots[i] = 0;
}

static const struct known_size *known(const struct w3dc_forms *s, const char *key)
{
    size_t i = known_at(s, key);
    return i < s->nsizes ? &s->sizes[i] : NULL;
}

static const struct failure *failed(const struct w3dc_forms *s, const char *key)
{
    for (size_t i = 0; i < s->nfailures; i++)
        if (strcmp(s->failures[i].key, key) == 0)
            return &s->failures[i];
    return NULL;
}

/* ---- the decode job -------------------------------------------------------- */

static void outcome_unref(struct outcome *o)
{
    if (o && --o->refs == 0) {
        w3dc_buf_unref(o->identity);
        w3dc_buf_unref(o->gzip);
        w3dc_stream_unref(o->stream);
        free(o->path);
        free(o->skeleton_path);
        free(o->cache_dir);
        free(o);
    }
}

/* A file of the catalog into a struct a decode reads, if it is still the
 * one the catalog saw (a replaced file waits for the catalog to see it). */
struct input {
    unsigned char *data;
    size_t size;
};

static int read_input(struct input *in, const char *path, uint64_t size, time_t mtime)
{
    struct stat st;
    const char *why;
    in->data = NULL;
    in->size = 0;
    if (!path)
        return 0;
    if (size > SIZE_MAX ||
        w3dc_file_read(path, (size_t)size, W3DC_FILE_NOFOLLOW, &in->data, &in->size, &st, &why))
        return -1;
    if ((uint64_t)st.st_size == size && st.st_mtime == mtime)
        return 0;
    free(in->data);
    in->data = NULL;
    return -1;
}

/* On a pool thread: b into the disk cache under key.  A failure's errno is
 * kept for decode_done, which logs it. */
static int disk_store(struct outcome *o, const char *key, const struct w3dc_buf *b)
{
    if (w3dc_disk_cache_write(o->cache_dir, key, b) == 0)
        return 0;
    o->disk_error = errno ? errno : EIO;
    return -1;
}

/* On a pool thread: the disk cache, else read, decode, compress, store. */
static void decode_work(void *arg)
{
    struct outcome *o = arg;
    double t0 = now_seconds();
    char gz_key[KEY_MAX + 4];
    struct input mesh = {0}, skeleton = {0};
    snprintf(gz_key, sizeof gz_key, "%s.gz", o->key);
    if ((o->identity = w3dc_disk_cache_read(o->cache_dir, o->key))) {
        o->disk_hit = 1;
        if (!o->poster && !(o->gzip = w3dc_disk_cache_read(o->cache_dir, gz_key)))
            o->gzip = w3dc_buf_gzip(o->identity);
        goto done;
    }
    if (o->poster) {
        /* PNG does not shrink with gzip: no variant. */
        o->status = w3dc_poster_render(o->path, &o->poster_params, &o->identity, o->message,
                                       sizeof o->message);
        if (o->status == 0 && o->cache_dir && disk_store(o, o->key, o->identity) == 0)
            o->disk_written = 1;
        goto done;
    }
    if (read_input(&mesh, o->path, o->size, o->mtime) != 0 ||
        read_input(&skeleton, o->skeleton_path, o->skeleton_size, o->skeleton_mtime) != 0) {
        o->status = 503;
        snprintf(o->message, sizeof o->message, "the file is being replaced; retry");
        goto done;
    }
    struct w3dc_repr_input in = {o->kind, mesh.data, mesh.size, skeleton.data, skeleton.size,
                                 o->nbones, o->nmaterials, o->stream};
    o->status = w3dc_repr_build(&in, &o->limits, &o->identity, o->message, sizeof o->message);
    if (o->status == 0) {
        o->gzip = w3dc_buf_gzip(o->identity);
        if (o->cache_dir && disk_store(o, o->key, o->identity) == 0 &&
            (!o->gzip || disk_store(o, gz_key, o->gzip) == 0))
            o->disk_written = 1;
    }
done:
    free(mesh.data);
    free(skeleton.data);
    o->seconds = now_seconds() - t0;
}

static void drop_sizes(struct w3dc_forms *s)
{
    free(s->sizes);
    free(s->slots);
    s->sizes = NULL;
    s->slots = NULL;
    s->nsizes = s->oldest = 0;
}

/* Known sizes are kept up to limits.known_sizes (4096 entries of 96
 * bytes, 384 KiB, by default).  Every distinct form made adds one (a poster
 * size, a decoded file), so without a bound the table grew by a key per
 * distinct request; past it the oldest goes, which costs a manifest only
 * its exact size for that form until it is made again. */
static void remember_size(struct w3dc_forms *s, const char *key, uint64_t identity, uint64_t gzip)
{
    size_t at = known_at(s, key);
    struct known_size *k = at < s->nsizes ? &s->sizes[at] : NULL;
    if (!k) {
        size_t cap = s->cfg->limits.known_sizes;
        if (s->sizes && s->sizes_cap != cap)  /* a reload changed the bound: start again */
            drop_sizes(s);
        if (!s->sizes) {
            size_t nslots = 2;
            while (nslots < 2 * cap)
                nslots *= 2;
            s->sizes = malloc(cap * sizeof *s->sizes);
            s->slots = calloc(nslots, sizeof *s->slots);
            if (!s->sizes || !s->slots) {
                drop_sizes(s);
                return;
            }
            s->sizes_cap = cap;
            s->nslots = nslots;
        }
        if (s->nsizes < cap) {
            k = &s->sizes[s->nsizes];
            snprintf(k->key, sizeof k->key, "%s", key);
            s->slots[slot_of(s, key)] = (uint32_t)++s->nsizes;
        } else {  /* full: the oldest entry makes room (insertion order is a ring) */
            k = &s->sizes[s->oldest];
            unindex(s, slot_of(s, k->key));
            snprintf(k->key, sizeof k->key, "%s", key);
            s->slots[slot_of(s, key)] = (uint32_t)s->oldest + 1;
            s->oldest = (s->oldest + 1) % cap;
        }
        s->sizes_changed++;  /* the catalog's decoded_bytes changed */
    }
    k->identity = identity;
    k->gzip = gzip;
}

/* On the loop thread while the job runs: once its stream has a body, its
 * size is known (for manifests) and the waiting requests start sending
 * it. */
static int decode_progress(void *arg)
{
    struct outcome *o = arg;
    if (!o->stream || !w3dc_stream_poll(o->stream))
        return 0;
    if (!known(o->forms, o->key))
        remember_size(o->forms, o->key, w3dc_stream_body(o->stream)->size, 0);
    return 1;
}

/* On the loop thread: record the result where the next dispatch looks. */
static void decode_done(void *arg)
{
    struct outcome *o = arg;
    struct w3dc_forms *s = o->forms;
    o->done = 1;
    if (o->stream)
        w3dc_stream_end(o->stream, o->status != 0);
    w3dc_metrics_job(s->metrics, o->seconds, o->status != 0);
    s->metrics->disk_hits += (uint64_t)o->disk_hit;
    s->metrics->disk_writes += (uint64_t)o->disk_written;
    /* Once per distinct error, not per request: every write fails alike
     * while the folder is full or unwritable. */
    if (o->disk_error && o->disk_error != s->disk_error_logged) {
        s->disk_error_logged = o->disk_error;
        w3dc_log(W3DC_LOG_WARN,
                 "disk cache %s: cannot write (%s); decoded forms and posters are kept in "
                 "memory only and made again after a restart",
                 o->cache_dir, strerror(o->disk_error));
    }
    if (o->status == 0) {
        w3dc_cache_put(s->cache, o->key, o->identity, o->gzip);
        remember_size(s, o->key, o->identity->size, o->gzip ? o->gzip->size : 0);
    } else if (o->status != 503) {
        /* Remembered (oldest out first) so that a corrupt stream is not
         * decoded again for every request. */
        if (s->nfailures == MAX_FAILURES)
            memmove(s->failures, s->failures + 1, --s->nfailures * sizeof *s->failures);
        struct failure *f = &s->failures[s->nfailures++];
        snprintf(f->key, sizeof f->key, "%s", o->key);
        f->status = o->status;
        snprintf(f->message, sizeof f->message, "%s", o->message);
        w3dc_log(W3DC_LOG_WARN, "decode %s: %s", o->key, o->message);
    }
    outcome_unref(o);
}

/* The shape that uses file index `file` (as mesh or skeleton): it says how
 * many bones and materials bound the mesh's indices. */
static void mesh_bounds(const struct w3dc_object *obj, int file, uint32_t *nbones,
                        uint32_t *nmaterials)
{
    *nbones = *nmaterials = 0;
    for (size_t i = 0; i < obj->nshapes; i++)
        if (obj->shapes[i].mesh == file) {
            const struct w3dc_shape *sh = &obj->shapes[i];
            *nmaterials = (uint32_t)sh->nmaterials;
            *nbones = sh->skeleton >= 0 ? obj->files[sh->skeleton].bones : 0;
            return;
        }
}

/* A new outcome for key (the request's and the job's references). */
static struct outcome *outcome_new(struct w3dc_forms *s, const char *key)
{
    struct outcome *o = calloc(1, sizeof *o);
    if (!o)
        return NULL;
    o->refs = 2;
    o->forms = s;
    snprintf(o->key, sizeof o->key, "%s", key);
    o->cache_dir = s->cfg->cache_dir[0] ? strdup(s->cfg->cache_dir) : NULL;
    o->limits.max_vertices = s->cfg->limits.decode_vertices;
    o->limits.max_bytes = s->cfg->limits.decode_bytes;
    return o;
}

/* Joins the job of key, or starts fresh (made by outcome_new, NULL when
 * that failed) as that job; the request holds the outcome.  Returns
 * W3DC_PENDING, or W3DC_DONE with an error reply. */
static enum w3dc_outcome submit(struct w3dc_forms *s, const char *key, struct outcome *fresh,
                                void **held, struct w3dc_reply *r, const struct w3dc_waiter *w)
{
    struct outcome *o = w3dc_jobs_find(s->jobs, key);
    struct w3dc_job_spec spec = {key, decode_work, decode_done, o ? o : fresh, decode_progress};
    enum w3dc_outcome out = W3DC_PENDING;
    if (!o && (!fresh || !fresh->path || (s->cfg->cache_dir[0] && !fresh->cache_dir)))
        goto no_memory;  /* fresh could not be made whole */
    int submitted = w3dc_jobs_submit(s->jobs, &spec, w);  /* starts fresh, or joins o's job */
    if (submitted == W3DC_JOBS_FULL) {
        out = w3dc_reply_error(r, 503, "too many jobs waiting; retry shortly");
        w3dc_reply_header(r, "Retry-After", "1");
        goto done;
    }
    if (submitted < 0)
        goto no_memory;
    if (o)
        o->refs++;  /* the request's */
    else
        o = fresh, fresh = NULL;
    outcome_unref(*held);
    *held = o;
    goto done;
no_memory:
    out = w3dc_reply_error(r, 503, "server out of memory");
done:
    if (fresh) {  /* not the job: its only reference is ours */
        fresh->refs = 1;
        outcome_unref(fresh);
    }
    return out;
}

void w3dc_form_release(struct w3dc_form *f)
{
    w3dc_buf_unref(f->identity);
    w3dc_buf_unref(f->gzip);
    w3dc_stream_unref(f->stream);
}

/* A job's stream, when it has a body to send. */
static struct w3dc_stream *sending(struct outcome *o)
{
    return o && !o->done && o->stream && w3dc_stream_poll(o->stream) ? o->stream : NULL;
}

/* The form stored under key: W3DC_FOUND with *out (references),
 * W3DC_DONE with an error reply (name prefixes its message), or
 * W3DC_ABSENT when a job has to make it.  A job that is still making it
 * may be streaming it: the request then holds that job and sends the
 * stream. */
static enum w3dc_outcome find_form(struct w3dc_forms *s, const char *key, const char *name,
                     void **held, struct w3dc_reply *r, struct w3dc_form *out)
{
    struct outcome *mine = *held, *running;
    const struct failure *bad;
    *out = (struct w3dc_form){.decode_ms = -1};
    if (mine && strcmp(mine->key, key) == 0) {
        /* The job this request waited for: its stream, or its result even
         * when the memory cache could not keep it. */
        if ((out->stream = w3dc_stream_ref(sending(mine))))
            return W3DC_FOUND;
        if (mine->status)
            return w3dc_reply_error(r, mine->status, "%s: %s", name, mine->message);
        out->identity = w3dc_buf_ref(mine->identity);
        out->gzip = w3dc_buf_ref(mine->gzip);
        if (!mine->disk_hit)
            out->decode_ms = mine->seconds * 1000;
        return W3DC_FOUND;
    }
    if (w3dc_cache_get(s->cache, key, &out->identity, &out->gzip) == 0)
        return W3DC_FOUND;
    if ((bad = failed(s, key)))
        return w3dc_reply_error(r, bad->status, "%s: %s", name, bad->message);
    running = w3dc_jobs_find(s->jobs, key);
    if ((out->stream = w3dc_stream_ref(sending(running)))) {
        running->refs++;
        outcome_unref(*held);
        *held = running;
        return W3DC_FOUND;
    }
    return W3DC_ABSENT;
}

enum w3dc_outcome w3dc_forms_decoded(struct w3dc_forms *s, const struct w3dc_object *obj,
                                     const struct w3dc_file *f, void **held,
                                     struct w3dc_reply *r, const struct w3dc_waiter *w,
                                     struct w3dc_form *form)
{
    char key[KEY_MAX];
    decoded_key(key, sizeof key, obj, f);
    enum w3dc_outcome found = find_form(s, key, f->name, held, r, form);
    if (found != W3DC_ABSENT)
        return found;
    struct outcome *o = outcome_new(s, key);
    if (o && f->kind == W3DC_KIND_ANIMATION && !(o->stream = w3dc_stream_new())) {
        o->refs = 1;
        outcome_unref(o);
        o = NULL;
    }
    if (o) {
        o->path = strdup(f->path);
        o->size = f->size;
        o->mtime = f->mtime;
        o->kind = f->kind;
        mesh_bounds(obj, (int)(f - obj->files), &o->nbones, &o->nmaterials);
        int sk = f->kind == W3DC_KIND_ANIMATION ? skeleton_of(obj, f) : -1;
        if (sk >= 0) {
            o->skeleton_path = strdup(obj->files[sk].path);
            o->skeleton_size = obj->files[sk].size;
            o->skeleton_mtime = obj->files[sk].mtime;
            if (!o->skeleton_path) {
                free(o->path);  /* submit treats a missing path as no memory */
                o->path = NULL;
            }
        }
    }
    return submit(s, key, o, held, r, w);
}


enum w3dc_outcome w3dc_forms_poster(struct w3dc_forms *s, const char *key, const char *path,
                                    const struct w3dc_poster_params *p, void **held,
                                    struct w3dc_reply *r, const struct w3dc_waiter *w,
                                    struct w3dc_form *form)
{
    enum w3dc_outcome found = find_form(s, key, "poster.png", held, r, form);
    if (found != W3DC_ABSENT)
        return found;
    struct outcome *job = outcome_new(s, key);
    if (job) {
        job->poster = 1;
        job->path = strdup(path);
        job->poster_params = *p;
    }
    return submit(s, key, job, held, r, w);
}

int w3dc_forms_decoded_size(const struct w3dc_forms *s, const struct w3dc_object *obj,
                            const struct w3dc_file *file, uint64_t *size)
{
    char key[KEY_MAX];
    decoded_key(key, sizeof key, obj, file);
    const struct known_size *k = known(s, key);
    if (!k)
        return -1;
    *size = k->identity;
    return 0;
}

/* ---- life cycle ------------------------------------------------------------ */

/* A stream of at least this many bytes (SC3DMC: ~500k triangles) is an
 * expensive decode, like every poster: such jobs queue apart from the
 * cheap ones, which never wait behind them (jobs.h). */
#define EXPENSIVE_STREAM_BYTES (1u << 20)

static int job_expensive(void *arg)
{
    const struct outcome *o = arg;
    return o->poster || o->size >= EXPENSIVE_STREAM_BYTES;
}

static void job_cancel(void *arg)
{
    outcome_unref(arg);
}

static void set_job_policy(struct w3dc_forms *s)
{
    struct w3dc_jobs_policy p = {s->cfg->limits.queued_jobs, job_expensive, job_cancel};
    w3dc_jobs_set_policy(s->jobs, &p);
}

struct w3dc_forms *w3dc_forms_new(const struct w3dc_config *cfg, struct uv_loop_s *loop,
                                  struct w3dc_metrics *m)
{
    struct w3dc_forms *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->cfg = cfg;
    s->metrics = m;
    if (!(s->cache = w3dc_cache_new(cfg->limits.memory_cache_bytes)) ||
        !(s->jobs = w3dc_jobs_new(loop, cfg->decode_jobs))) {
        w3dc_forms_free(s);
        return NULL;
    }
    set_job_policy(s);
    return s;
}

void w3dc_forms_free(struct w3dc_forms *s)
{
    if (!s)
        return;
    w3dc_cache_free(s->cache);
    w3dc_jobs_free(s->jobs);
    drop_sizes(s);
    free(s);
}

int w3dc_forms_configure(struct w3dc_forms *s)
{
    struct w3dc_cache *cache = w3dc_cache_new(s->cfg->limits.memory_cache_bytes);
    if (!cache)
        return -1;
    w3dc_cache_free(s->cache);
    s->cache = cache;
    set_job_policy(s);
    return 0;
}

void w3dc_forms_drop(struct w3dc_forms *s, uint64_t hash)
{
    char prefix[20];
    snprintf(prefix, sizeof prefix, "%016" PRIx64 "-", hash);
    w3dc_cache_drop(s->cache, prefix);
}

void w3dc_forms_forget_failures(struct w3dc_forms *s)
{
    s->nfailures = 0;
}

size_t w3dc_forms_busy(const struct w3dc_forms *s)
{
    return w3dc_jobs_pending(s->jobs);
}

size_t w3dc_forms_poll(struct w3dc_forms *s)
{
    return w3dc_jobs_poll(s->jobs);
}

void w3dc_forms_stats(const struct w3dc_forms *s, struct w3dc_cache_stats *out)
{
    w3dc_cache_stats(s->cache, out);
}

uint64_t w3dc_forms_sizes_changed(const struct w3dc_forms *s)
{
    return s->sizes_changed;
}

int w3dc_forms_leave(struct w3dc_forms *s, void *held, void *waiter_arg)
{
    const struct outcome *o = held;
    return o && w3dc_jobs_leave(s->jobs, o->key, waiter_arg);
}

void w3dc_forms_release(void **held)
{
    outcome_unref(*held);
    *held = NULL;
}

#include "site.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cache.h"
#include "catalog.h"
#include "log.h"
#include "policy.h"
#include "poster.h"
#include "render.h"
#include "repr.h"
#include "stream.h"

#define MAX_FAILURES 64
#define KEY_MAX 80  /* cache keys: 16 hex digits, '-', a variant */

/* A decode job's inputs and result, shared by the job and every request
 * that waits for it (loop thread only, hence a plain count). */
struct outcome {
    int refs;
    struct w3dc_site *site;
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

struct w3dc_site {
    struct w3dc_config cfg;
    struct w3dc_catalog catalog;
    time_t built;  /* Last-Modified of the API documents */
    struct w3dc_cache *cache;
    struct w3dc_jobs *jobs;
    struct w3dc_metrics metrics;
    char www_root[PATH_MAX];
    struct known_size *sizes;
    size_t nsizes;
    struct failure failures[MAX_FAILURES];
    size_t nfailures;
    int disk_error_logged;  /* the last disk cache write error logged */
    /* /api/objects without and with ?all=1; rebuilt when stale */
    struct w3dc_buf *listing[2], *listing_gz[2];
    char listing_etag[2][48];
    w3dc_site_live_clips live_clips;  /* NULL: no live streams */
    const void *live;
    uint64_t listing_live;            /* live_clips' change counter when the listings were made */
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

/* The hash of what a decoded form is made of: the file, and for an
 * animation also its skeleton (W3DA holds matrices of both). */
static uint64_t decoded_hash(const struct w3dc_object *obj, const struct w3dc_file *f)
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
    snprintf(out, size, "%016" PRIx64 "-%s", decoded_hash(obj, f), w3dc_repr_tag(f->kind));
}

/* The index of key's known size, or s->nsizes. */
static size_t known_at(const struct w3dc_site *s, const char *key)
{
    size_t i = 0;
    while (i < s->nsizes && strcmp(s->sizes[i].key, key) != 0)
        i++;
    return i;
}

static const struct known_size *known(const struct w3dc_site *s, const char *key)
{
    size_t i = known_at(s, key);
    return i < s->nsizes ? &s->sizes[i] : NULL;
}

static const struct failure *failed(const struct w3dc_site *s, const char *key)
{
    for (size_t i = 0; i < s->nfailures; i++)
        if (strcmp(s->failures[i].key, key) == 0)
            return &s->failures[i];
    return NULL;
}

static void drop_listings(struct w3dc_site *s)
{
    for (int i = 0; i < 2; i++) {
        w3dc_buf_unref(s->listing[i]);
        w3dc_buf_unref(s->listing_gz[i]);
        s->listing[i] = s->listing_gz[i] = NULL;
    }
}

/* The JSON text of doc as a buffer (the document is freed). */
static struct w3dc_buf *json_buf(cJSON *doc)
{
    char *text = doc ? cJSON_PrintUnformatted(doc) : NULL;
    cJSON_Delete(doc);
    if (!text)
        return NULL;
    size_t n = strlen(text);
    text[n] = '\n';  /* replaces the NUL: the buffer is not a C string */
    struct w3dc_buf *b = w3dc_buf_copy(text, n + 1);
    free(text);
    return b;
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

/* Reads a file of the catalog, if it is still the one the catalog saw. */
static struct w3dc_buf *read_file(const char *path, uint64_t size, time_t mtime)
{
    int fd = open(path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    struct stat st;
    struct w3dc_buf *b = NULL;
    if (fd >= 0 && fstat(fd, &st) == 0 && (uint64_t)st.st_size == size &&
        st.st_mtime == mtime && (b = w3dc_buf_new((size_t)size))) {
        size_t done = 0;
        while (done < b->size) {
            ssize_t n = read(fd, b->data + done, b->size - done);
            if (n < 0 && errno == EINTR)
                continue;
            if (n <= 0)
                break;
            done += (size_t)n;
        }
        if (done != b->size) {
            w3dc_buf_unref(b);
            b = NULL;
        }
    }
    if (fd >= 0)
        close(fd);
    return b;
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
    snprintf(gz_key, sizeof gz_key, "%s.gz", o->key);
    if ((o->identity = w3dc_disk_cache_read(o->cache_dir, o->key))) {
        o->disk_hit = 1;
        if (!o->poster && !(o->gzip = w3dc_disk_cache_read(o->cache_dir, gz_key)))
            o->gzip = w3dc_buf_gzip(o->identity);
        o->seconds = now_seconds() - t0;
        return;
    }
    if (o->poster) {
        /* PNG does not shrink with gzip: no variant. */
        o->status = w3dc_poster_render(o->path, &o->poster_params, &o->identity, o->message,
                                       sizeof o->message);
        if (o->status == 0 && o->cache_dir && disk_store(o, o->key, o->identity) == 0)
            o->disk_written = 1;
        o->seconds = now_seconds() - t0;
        return;
    }
    struct w3dc_buf *input = read_file(o->path, o->size, o->mtime), *skeleton = NULL;
    if (input && o->skeleton_path)
        skeleton = read_file(o->skeleton_path, o->skeleton_size, o->skeleton_mtime);
    if (!input || (o->skeleton_path && !skeleton)) {
        w3dc_buf_unref(input);
        o->status = 503;
        snprintf(o->message, sizeof o->message, "the file is being replaced; retry");
        return;
    }
    struct w3dc_repr_input in = {o->kind, input->data, input->size,
                                 skeleton ? skeleton->data : NULL, skeleton ? skeleton->size : 0,
                                 o->nbones, o->nmaterials, o->stream};
    o->status = w3dc_repr_build(&in, &o->limits, &o->identity, o->message, sizeof o->message);
    w3dc_buf_unref(input);
    w3dc_buf_unref(skeleton);
    if (o->status == 0) {
        o->gzip = w3dc_buf_gzip(o->identity);
        if (o->cache_dir && disk_store(o, o->key, o->identity) == 0 &&
            (!o->gzip || disk_store(o, gz_key, o->gzip) == 0))
            o->disk_written = 1;
    }
    o->seconds = now_seconds() - t0;
}

static void remember_size(struct w3dc_site *s, const char *key, uint64_t identity, uint64_t gzip)
{
    size_t at = known_at(s, key);
    struct known_size *k = at < s->nsizes ? &s->sizes[at] : NULL;
    if (!k) {
        struct known_size *grown = realloc(s->sizes, (s->nsizes + 1) * sizeof *grown);
        if (!grown)
            return;
        s->sizes = grown;
        k = &s->sizes[s->nsizes++];
        snprintf(k->key, sizeof k->key, "%s", key);
        drop_listings(s);  /* the catalog's decoded_bytes changed */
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
    if (!known(o->site, o->key))
        remember_size(o->site, o->key, w3dc_stream_body(o->stream)->size, 0);
    return 1;
}

/* On the loop thread: record the result where the next dispatch looks. */
static void decode_done(void *arg)
{
    struct outcome *o = arg;
    struct w3dc_site *s = o->site;
    o->done = 1;
    if (o->stream)
        w3dc_stream_end(o->stream, o->status != 0);
    w3dc_metrics_job(&s->metrics, o->seconds, o->status != 0);
    s->metrics.disk_hits += (uint64_t)o->disk_hit;
    s->metrics.disk_writes += (uint64_t)o->disk_written;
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
static struct outcome *outcome_new(struct w3dc_site *s, const char *key)
{
    struct outcome *o = calloc(1, sizeof *o);
    if (!o)
        return NULL;
    o->refs = 2;
    o->site = s;
    snprintf(o->key, sizeof o->key, "%s", key);
    o->cache_dir = s->cfg.cache_dir[0] ? strdup(s->cfg.cache_dir) : NULL;
    o->limits.max_vertices = s->cfg.limits.decode_vertices;
    o->limits.max_bytes = s->cfg.limits.decode_bytes;
    return o;
}

/* Joins the job of key, or starts fresh (made by outcome_new, NULL when
 * that failed) as that job; the request holds the outcome.  Returns
 * W3DC_PENDING or an error status. */
static int submit(struct w3dc_site *s, const char *key, struct outcome *fresh,
                  struct w3dc_request_state *state, struct w3dc_reply *r,
                  const struct w3dc_waiter *w)
{
    struct outcome *o = w3dc_jobs_find(s->jobs, key);
    struct w3dc_job_spec spec = {key, decode_work, decode_done, o ? o : fresh, decode_progress};
    if (o) {
        if (fresh) {
            fresh->refs = 1;
            outcome_unref(fresh);
        }
        if (w3dc_jobs_submit(s->jobs, &spec, w) < 0)  /* joins o's job */
            return w3dc_reply_error(r, 503, "server out of memory");
        o->refs++;
    } else {
        if (!fresh || !fresh->path || (s->cfg.cache_dir[0] && !fresh->cache_dir) ||
            w3dc_jobs_submit(s->jobs, &spec, w) < 0) {
            if (fresh) {
                fresh->refs = 1;
                outcome_unref(fresh);
            }
            return w3dc_reply_error(r, 503, "server out of memory");
        }
        o = fresh;
    }
    outcome_unref(state->held);
    state->held = o;
    return W3DC_PENDING;
}

/* A representation to serve: whole (identity and its gzip variant), or a
 * stream still being made. */
struct form {
    struct w3dc_buf *identity, *gzip;
    struct w3dc_stream *stream;
};

static void form_release(struct form *f)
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

/* The form stored under key: 0 with *out (references), the status of an
 * error reply (name prefixes its message), or 1 when a job has to make
 * it.  A job that is still making it may be streaming it: the request
 * then holds that job and sends the stream. */
static int find_form(struct w3dc_site *s, const char *key, const char *name,
                     struct w3dc_request_state *state, struct w3dc_reply *r, struct form *out)
{
    struct outcome *held = state->held, *running;
    const struct failure *bad;
    memset(out, 0, sizeof *out);
    if (held && strcmp(held->key, key) == 0) {
        /* The job this request waited for: its stream, or its result even
         * when the memory cache could not keep it. */
        if ((out->stream = w3dc_stream_ref(sending(held))))
            return 0;
        if (held->status)
            return w3dc_reply_error(r, held->status, "%s: %s", name, held->message);
        out->identity = w3dc_buf_ref(held->identity);
        out->gzip = w3dc_buf_ref(held->gzip);
        return 0;
    }
    if (w3dc_cache_get(s->cache, key, &out->identity, &out->gzip) == 0)
        return 0;
    if ((bad = failed(s, key)))
        return w3dc_reply_error(r, bad->status, "%s: %s", name, bad->message);
    running = w3dc_jobs_find(s->jobs, key);
    if ((out->stream = w3dc_stream_ref(sending(running)))) {
        running->refs++;
        outcome_unref(state->held);
        state->held = running;
        return 0;
    }
    return 1;
}

/* The decoded form of f: 0 with *identity and *gzip (references), or the
 * status of an error reply, or W3DC_PENDING when a job has to make it. */
static int decoded_form(struct w3dc_site *s, const struct w3dc_object *obj,
                        const struct w3dc_file *f, struct w3dc_request_state *state,
                        struct w3dc_reply *r, const struct w3dc_waiter *w, struct form *form)
{
    char key[KEY_MAX];
    decoded_key(key, sizeof key, obj, f);
    int status = find_form(s, key, f->name, state, r, form);
    if (status != 1)
        return status;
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
    return submit(s, key, o, state, r, w);
}

/* ---- handlers -------------------------------------------------------------- */

struct ctx {
    struct w3dc_site *s;
    struct w3dc_request *req;
    struct w3dc_request_state *state;
    struct w3dc_reply *r;
    const struct w3dc_waiter *waiter;
    const char *rest;  /* the path after the route's prefix */
};

static int serve_www_file(struct ctx *c, const char *relative)
{
    char joined[PATH_MAX], real[PATH_MAX];
    size_t rlen = strlen(c->s->www_root);
    struct stat st;
    if (!c->s->www_root[0] ||
        (size_t)snprintf(joined, sizeof joined, "%s/%s", c->s->www_root, relative) >= sizeof joined ||
        !realpath(joined, real) || strncmp(real, c->s->www_root, rlen) != 0 || real[rlen] != '/' ||
        stat(real, &st) != 0 || !S_ISREG(st.st_mode))
        return w3dc_reply_error(c->r, 404, "no such file in the viewer");
    struct w3dc_entity e = {.type = w3dc_http_mime(real),
                            .cache_control = w3dc_http_content_named(relative)
                                                 ? W3DC_HTTP_IMMUTABLE : c->s->cfg.cache_control.www,
                            .mtime = st.st_mtime,
                            .size = (uint64_t)st.st_size,
                            .path = real,
                            .fd = -1};
    /* nginx's ETag for static files: modification time and size. */
    w3dc_http_etag(e.etag, sizeof e.etag, (uint64_t)st.st_mtime ^ ((uint64_t)st.st_ino << 32),
                   e.size, "");
    return w3dc_http_serve(c->req, &e, c->r);
}

static int handle_index(struct ctx *c)
{
    return serve_www_file(c, "index.html");
}

static int handle_www(struct ctx *c)
{
    return serve_www_file(c, c->rest);
}

static int handle_healthz(struct ctx *c)
{
    char body[128];
    int n = snprintf(body, sizeof body, "{\"status\": \"ok\", \"objects\": %zu, \"invalid\": %zu}\n",
                     c->s->catalog.nobjects, c->s->catalog.ninvalid);
    struct w3dc_buf *b = w3dc_buf_copy(body, (size_t)n);
    if (!b)
        return w3dc_reply_error(c->r, 503, "server out of memory");
    w3dc_reply_buf(c->r, 200, "application/json", b);
    w3dc_buf_unref(b);
    w3dc_reply_header(c->r, "Cache-Control", "no-store");
    return 200;
}

static int handle_metrics(struct ctx *c)
{
    struct w3dc_cache_stats cs;
    w3dc_cache_stats(c->s->cache, &cs);
    struct w3dc_buf *b = w3dc_metrics_render(&c->s->metrics, &cs, c->s->catalog.nobjects,
                                             c->s->catalog.ninvalid);
    if (!b)
        return w3dc_reply_error(c->r, 503, "server out of memory");
    w3dc_reply_buf(c->r, 200, "text/plain; version=0.0.4; charset=utf-8", b);
    w3dc_buf_unref(b);
    w3dc_reply_header(c->r, "Cache-Control", "no-store");
    return 200;
}

/* Adds key: "/objects/ID/NAME" + suffix, NAME percent-encoded (a package
 * may name "my texture.png"; the target parser decodes it back). */
static void add_url(cJSON *obj, const char *key, const char *id, const char *name,
                    const char *suffix)
{
    char url[4 * W3DC_CATALOG_NAME_MAX];
    size_t n = (size_t)snprintf(url, sizeof url, "/objects/%s/", id);
    for (const unsigned char *p = (const unsigned char *)name; *p && n + 4 < sizeof url; p++) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
            strchr("-._~/", *p))
            url[n++] = (char)*p;
        else
            n += (size_t)snprintf(url + n, sizeof url - n, "%%%02X", *p);
    }
    snprintf(url + n, sizeof url - n, "%s", suffix);
    cJSON_AddStringToObject(obj, key, url);
}

/* Sum of the decoded sizes of obj's decodable files, or -1 while one is
 * not known yet. */
static double decoded_bytes(const struct w3dc_site *s, const struct w3dc_object *obj)
{
    double total = 0;
    for (size_t i = 1; i < obj->nfiles; i++) {
        const struct w3dc_file *f = &obj->files[i];
        char key[KEY_MAX];
        if (!w3dc_repr_available(f->kind)) {
            total += (double)f->size;  /* served as stored either way */
            continue;
        }
        decoded_key(key, sizeof key, obj, f);
        const struct known_size *k = known(s, key);
        if (!k)
            return -1;
        total += (double)k->identity;
    }
    return total;
}

static void add_live_name(void *array, const char *clip)
{
    cJSON_AddItemToArray(array, cJSON_CreateString(clip));
}

/* "live": the clips of object o being published now (docs/HTTP.md
 * "Streaming"), played from /live/{id}/{clip}. */
static void add_live(const struct w3dc_site *s, cJSON *j, const struct w3dc_object *o)
{
    cJSON *names = cJSON_AddArrayToObject(j, "live");
    if (s->live_clips)
        s->live_clips(s->live, o->id, add_live_name, names);
}

static struct w3dc_buf *build_listing(const struct w3dc_site *s, int all)
{
    cJSON *doc = cJSON_CreateObject(), *list = cJSON_AddArrayToObject(doc, "objects");
    for (size_t i = 0; i < s->catalog.nobjects; i++) {
        const struct w3dc_object *o = &s->catalog.objects[i];
        cJSON *j = cJSON_CreateObject();
        cJSON_AddItemToArray(list, j);
        cJSON_AddStringToObject(j, "id", o->id);
        cJSON_AddStringToObject(j, "name", o->name);
        add_url(j, "package", o->id, o->files[0].name, "");
        add_url(j, "poster", o->id, "poster.png", "");
        cJSON_AddNumberToObject(j, "shapes", (double)o->nshapes);
        cJSON_AddNumberToObject(j, "vertices", o->vertices);
        cJSON_AddNumberToObject(j, "triangles", o->triangles);
        cJSON_AddNumberToObject(j, "bones", o->bones);
        cJSON *clips = cJSON_AddArrayToObject(j, "clips");
        for (size_t k = 0; k < o->nshapes; k++)
            for (size_t m = 0; m < o->shapes[k].nclips; m++)
                cJSON_AddItemToArray(clips, cJSON_CreateString(o->shapes[k].clips[m].name));
        add_live(s, j, o);
        cJSON_AddNumberToObject(j, "raw_bytes", (double)o->raw_bytes);
        double d = decoded_bytes(s, o);
        if (d < 0)
            cJSON_AddNullToObject(j, "decoded_bytes");  /* not decoded yet */
        else
            cJSON_AddNumberToObject(j, "decoded_bytes", d);
    }
    if (all) {
        cJSON *bad = cJSON_AddArrayToObject(doc, "invalid");
        for (size_t i = 0; i < s->catalog.ninvalid; i++) {
            cJSON *j = cJSON_CreateObject();
            cJSON_AddItemToArray(bad, j);
            cJSON_AddStringToObject(j, "id", s->catalog.invalid[i].id);
            cJSON_AddStringToObject(j, "error", s->catalog.invalid[i].error);
        }
    }
    return json_buf(doc);
}

/* Serves a JSON document of the API with its gzip variant. */
static int serve_json(struct ctx *c, struct w3dc_buf *b, struct w3dc_buf *gz, const char *etag)
{
    struct w3dc_entity e = {.type = "application/json",
                            .cache_control = c->s->cfg.cache_control.api,
                            .mtime = c->s->built,
                            .size = b->size,
                            .buf = b,
                            .gzip = gz,
                            .fd = -1};
    snprintf(e.etag, sizeof e.etag, "%s", etag);
    return w3dc_http_serve(c->req, &e, c->r);
}

static int handle_catalog(struct ctx *c)
{
    struct w3dc_site *s = c->s;
    const char *all_arg = w3dc_request_arg(c->req, "all");
    int all = all_arg && strcmp(all_arg, "1") == 0;
    uint64_t live = s->live_clips ? s->live_clips(s->live, NULL, NULL, NULL) : 0;
    if (live != s->listing_live) {  /* a live stream started or ended */
        drop_listings(s);
        s->listing_live = live;
    }
    if (!s->listing[all]) {
        if (!(s->listing[all] = build_listing(s, all)))
            return w3dc_reply_error(c->r, 503, "server out of memory");
        s->listing_gz[all] = w3dc_buf_gzip(s->listing[all]);
        w3dc_http_etag(s->listing_etag[all], sizeof s->listing_etag[all],
                       w3dc_catalog_hash(s->listing[all]->data, s->listing[all]->size),
                       s->listing[all]->size, "");
    }
    return serve_json(c, s->listing[all], s->listing_gz[all], s->listing_etag[all]);
}

/* A resource of the manifest: {format, url, bytes, etag}, raw or decoded.
 * Returns 1 when the decoded size is not known yet. */
static int add_resource(const struct w3dc_site *s, cJSON *parent, const char *key,
                        const struct w3dc_object *o, int file, int decoded, double *total)
{
    static const char *const raw_formats[] = {"json", "sc3dmc", "anm", "bba", NULL};
    const struct w3dc_file *f = &o->files[file];
    decoded = decoded && w3dc_repr_available(f->kind);
    uint64_t bytes = f->size;
    char etag[48];
    snprintf(etag, sizeof etag, "%s", f->etag);
    if (decoded) {
        char k[KEY_MAX];
        decoded_key(k, sizeof k, o, f);
        const struct known_size *ks = known(s, k);
        if (!ks)
            return 1;
        bytes = ks->identity;
        w3dc_http_etag(etag, sizeof etag, decoded_hash(o, f), bytes, w3dc_repr_tag(f->kind));
    }
    cJSON *j = key ? cJSON_AddObjectToObject(parent, key) : cJSON_CreateObject();
    if (!key)
        cJSON_AddItemToArray(parent, j);
    if (f->kind != W3DC_KIND_TEXTURE)
        cJSON_AddStringToObject(j, "format", decoded ? w3dc_repr_format(f->kind) : raw_formats[f->kind]);
    add_url(j, "url", o->id, f->name, decoded ? "?repr=decoded" : "");
    cJSON_AddNumberToObject(j, "bytes", (double)bytes);
    cJSON_AddStringToObject(j, "etag", etag);
    *total += (double)bytes;
    return 0;
}

static void add_floats(cJSON *j, const char *key, const float *v, int n)
{
    cJSON *a = cJSON_AddArrayToObject(j, key);
    for (int i = 0; i < n; i++)
        cJSON_AddItemToArray(a, cJSON_CreateNumber(v[i]));
}

/* The manifest's document, or NULL with *missing set to the first file
 * whose decoded size is still unknown. */
static cJSON *build_manifest(const struct w3dc_site *s, const struct w3dc_object *o,
                             enum w3dc_decision d, const char *reason, int *missing)
{
    cJSON *doc = cJSON_CreateObject();
    double total = 0;
    int decoded = d == W3DC_DECIDE_SERVER;
    cJSON_AddStringToObject(doc, "id", o->id);
    cJSON_AddStringToObject(doc, "name", o->name);
    cJSON_AddStringToObject(doc, "decode", w3dc_decision_name(d));
    cJSON_AddStringToObject(doc, "reason", reason);
    add_live(s, doc, o);
    cJSON *poster = cJSON_AddObjectToObject(doc, "poster");
    add_url(poster, "url", o->id, "poster.png", "?w=512&h=512");
    cJSON_AddStringToObject(poster, "type", "image/png");
    cJSON *shapes = cJSON_AddArrayToObject(doc, "shapes");
    *missing = -1;
    for (size_t i = 0; i < o->nshapes && *missing < 0; i++) {
        const struct w3dc_shape *sh = &o->shapes[i];
        cJSON *js = cJSON_CreateObject();
        cJSON_AddItemToArray(shapes, js);
        add_floats(js, "transform", sh->transform, 16);
        cJSON *mats = cJSON_AddArrayToObject(js, "materials");
        for (size_t m = 0; m < sh->nmaterials; m++) {
            const struct w3dc_material *mat = &sh->materials[m];
            cJSON *jm = cJSON_CreateObject();
            cJSON_AddItemToArray(mats, jm);
            if (mat->texture < 0)
                cJSON_AddNullToObject(jm, "texture");
            else
                add_resource(s, jm, "texture", o, mat->texture, 0, &total);
            add_floats(jm, "diffuse", mat->diffuse, 3);
            add_floats(jm, "emissive", mat->emissive, 3);
            add_floats(jm, "specular", mat->specular, 3);
            cJSON_AddNumberToObject(jm, "ambient", mat->ambient);
            cJSON_AddNumberToObject(jm, "shininess", mat->shininess);
            cJSON_AddNumberToObject(jm, "transparency", mat->transparency);
        }
        if (add_resource(s, js, "mesh", o, sh->mesh, decoded, &total)) {
            *missing = sh->mesh;
            break;
        }
        if (sh->skeleton >= 0 && add_resource(s, js, "skeleton", o, sh->skeleton, decoded, &total)) {
            *missing = sh->skeleton;
            break;
        }
        cJSON *clips = cJSON_AddArrayToObject(js, "clips");
        for (size_t k = 0; k < sh->nclips; k++) {
            size_t before = (size_t)cJSON_GetArraySize(clips);
            if (add_resource(s, clips, NULL, o, sh->clips[k].file, decoded, &total)) {
                *missing = sh->clips[k].file;
                break;
            }
            cJSON *jc = cJSON_GetArrayItem(clips, (int)before);
            cJSON_AddStringToObject(jc, "name", sh->clips[k].name);
        }
    }
    if (*missing >= 0) {
        cJSON_Delete(doc);
        return NULL;
    }
    cJSON_AddNumberToObject(doc, "total_bytes", total);
    return doc;
}

/* What an object needs on the client to decode it there. */
static unsigned needed_decoders(const struct w3dc_object *o)
{
    unsigned needs = W3DC_DECODER_SC3DMC;
    for (size_t i = 0; i < o->nshapes; i++) {
        if (o->shapes[i].skeleton >= 0)
            needs |= W3DC_DECODER_ANM;
        if (o->shapes[i].nclips)
            needs |= W3DC_DECODER_BBA;
    }
    return needs;
}

/* rest = "{id}/manifest" */
static int handle_manifest(struct ctx *c)
{
    char id[128];
    const char *slash = strchr(c->rest, '/');
    if (!slash || strcmp(slash, "/manifest") != 0 || (size_t)(slash - c->rest) >= sizeof id)
        return w3dc_reply_error(c->r, 404, "no such resource (expected /api/objects/ID/manifest)");
    snprintf(id, sizeof id, "%.*s", (int)(slash - c->rest), c->rest);
    const struct w3dc_object *o = w3dc_catalog_find(&c->s->catalog, id);
    if (!o)
        return w3dc_reply_error(c->r, 404, "no object '%s'", id);
    struct w3dc_profile p;
    char reason[200];
    if (w3dc_profile_parse(c->req, &p, reason, sizeof reason))
        return w3dc_reply_error(c->r, 400, "%s", reason);
    enum w3dc_decision d = w3dc_policy_choose(&c->s->cfg, &p, needed_decoders(o), o->triangles,
                                              reason, sizeof reason);
    /* A decoded size is known once the file has been decoded: each missing
     * one is decoded in turn (the request waits for one job at a time). */
    int missing, before = -1;
    cJSON *doc;
    while (!(doc = build_manifest(c->s, o, d, reason, &missing))) {
        if (missing == before)  /* decoded, yet its size was not recorded */
            return w3dc_reply_error(c->r, 503, "server out of memory");
        struct form form;
        int status = decoded_form(c->s, o, &o->files[missing], c->state, c->r, c->waiter, &form);
        form_release(&form);
        if (status == 422 && d == W3DC_DECIDE_SERVER) {
            /* The server refuses to decode it (a limit, a corrupt stream):
             * the client may still manage, or at least show the poster. */
            d = (p.decoders & needed_decoders(o)) == needed_decoders(o) ? W3DC_DECIDE_CLIENT
                                                                      : W3DC_DECIDE_POSTER;
            snprintf(reason, sizeof reason, "the server cannot decode %.100s; %s", o->files[missing].name,
                     d == W3DC_DECIDE_CLIENT ? "the client decodes it" : "the poster is shown");
            continue;
        }
        if (status != 0)
            return status;
        before = missing;
    }
    struct w3dc_buf *b = json_buf(doc);
    if (!b)
        return w3dc_reply_error(c->r, 503, "server out of memory");
    char etag[48];
    w3dc_http_etag(etag, sizeof etag, w3dc_catalog_hash(b->data, b->size), b->size, "");
    int status = serve_json(c, b, NULL, etag);
    w3dc_buf_unref(b);
    return status;
}

static int serve_decoded(struct ctx *c, const struct w3dc_object *o, const struct w3dc_file *f)
{
    struct w3dc_site *s = c->s;
    if (!w3dc_repr_available(f->kind))
        return w3dc_reply_error(c->r, 400, "'%s' has no decoded representation (.s3d, .anm and .bba have)",
                                f->name);
    c->state->route = "decoded";
    struct form form;
    int status = decoded_form(s, o, f, c->state, c->r, c->waiter, &form);
    if (status != 0)
        return status;
    struct w3dc_buf *whole = form.stream ? w3dc_stream_body(form.stream) : form.identity;
    struct w3dc_entity e = {.type = w3dc_repr_type(f->kind),
                            .cache_control = s->cfg.cache_control.decoded,
                            .mtime = f->mtime,
                            .size = whole->size,
                            .buf = form.identity,
                            .gzip = form.gzip,
                            .stream = form.stream,
                            .fd = -1};
    w3dc_http_etag(e.etag, sizeof e.etag, decoded_hash(o, f), whole->size, w3dc_repr_tag(f->kind));
    status = w3dc_http_serve(c->req, &e, c->r);
    if (form.stream && c->r->body == W3DC_BODY_STREAM && c->req->method != W3DC_METHOD_HEAD)
        s->metrics.streamed++;
    form_release(&form);
    return status;
}

/* A query argument that is an integer in lo..hi (def when absent);
 * -1 with a 400 reply naming it otherwise. */
static long arg_integer(struct ctx *c, const char *name, long def, long lo, long hi)
{
    const char *v = w3dc_request_arg(c->req, name);
    if (!v)
        return def;
    char *end;
    long n = strtol(v, &end, 10);
    if (end == v || *end || n < lo || n > hi) {
        w3dc_reply_error(c->r, 400, "%s: expected an integer in %ld..%ld", name, lo, hi);
        return -1;
    }
    return n;
}

/* GET /objects/{id}/poster.png?w=&h=&t= : rendered by a job, then cached
 * like the decoded forms.  t is in milliseconds of the first clip. */
static int serve_poster(struct ctx *c, const struct w3dc_object *o)
{
    struct w3dc_site *s = c->s;
    c->state->route = "poster";
    long w = arg_integer(c, "w", 512, 16, s->cfg.limits.poster_max);
    long h = w < 0 ? -1 : arg_integer(c, "h", w, 16, s->cfg.limits.poster_max);
    long t = h < 0 ? -1 : arg_integer(c, "t", 0, 0, 86400000);
    if (t < 0)
        return c->r->status;
    /* A poster depends on every file of the package. */
    uint64_t hash = 0;
    time_t mtime = 0;
    for (size_t i = 0; i < o->nfiles; i++) {
        hash = (hash ^ o->files[i].hash) * 0x100000001b3u;
        if (o->files[i].mtime > mtime)
            mtime = o->files[i].mtime;
    }
    char key[KEY_MAX], variant[48];
    snprintf(variant, sizeof variant, "png%d-%dx%d-%d", W3DC_RENDER_VERSION, (int)w, (int)h, (int)t);
    snprintf(key, sizeof key, "%016" PRIx64 "-%.40s", hash, variant);
    struct form form;
    int status = find_form(s, key, "poster.png", c->state, c->r, &form);
    if (status == 1) {
        struct outcome *job = outcome_new(s, key);
        if (job) {
            job->poster = 1;
            job->path = strdup(o->files[0].path);
            job->poster_params.width = (uint32_t)w;
            job->poster_params.height = (uint32_t)h;
            job->poster_params.time = (double)t / 1000;
            job->poster_params.max_vertices = s->cfg.limits.decode_vertices;
        }
        return submit(s, key, job, c->state, c->r, c->waiter);
    }
    if (status != 0)
        return status;
    struct w3dc_entity e = {.type = "image/png",
                            .cache_control = s->cfg.cache_control.decoded,
                            .mtime = mtime,
                            .size = form.identity->size,
                            .buf = form.identity,
                            .fd = -1};
    w3dc_http_etag(e.etag, sizeof e.etag, hash, form.identity->size, variant);
    status = w3dc_http_serve(c->req, &e, c->r);
    form_release(&form);
    return status;
}

/* rest = "{id}/{file}" */
static int handle_object(struct ctx *c)
{
    char id[128];
    const char *slash = strchr(c->rest, '/');
    if (!slash || (size_t)(slash - c->rest) >= sizeof id)
        return w3dc_reply_error(c->r, 404, "no such resource (expected /objects/ID/FILE)");
    snprintf(id, sizeof id, "%.*s", (int)(slash - c->rest), c->rest);
    const char *name = slash + 1;
    const struct w3dc_object *o = w3dc_catalog_find(&c->s->catalog, id);
    if (!o)
        return w3dc_reply_error(c->r, 404, "no object '%s'", id);
    const struct w3dc_file *f = w3dc_object_file(o, name);
    if (!f && strcmp(name, "poster.png") == 0)
        return serve_poster(c, o);
    if (!f)
        return w3dc_reply_error(c->r, 404, "object '%s' has no file '%.200s'", id, name);
    const char *repr = w3dc_request_arg(c->req, "repr");
    if (repr && strcmp(repr, "decoded") != 0)
        return w3dc_reply_error(c->r, 400, "repr: expected 'decoded'");
    if (repr)
        return serve_decoded(c, o, f);
    struct w3dc_entity e = {.type = w3dc_http_mime(f->name),
                            .cache_control = c->s->cfg.cache_control.raw,
                            .mtime = f->mtime,
                            .size = f->size,
                            .buf = f->body,
                            .gzip = f->gzip,
                            .path = f->body ? NULL : f->path,
                            .fd = -1};
    snprintf(e.etag, sizeof e.etag, "%s", f->etag);
    return w3dc_http_serve(c->req, &e, c->r);
}

/* ---- the route table and dispatch ----------------------------------------- */

struct route {
    const char *name;    /* metrics label */
    const char *path;    /* exact path, or a prefix when it ends in '/' */
    int viewer;          /* gets the viewer's security headers */
    int (*handle)(struct ctx *);
};

static const struct route routes[] = {
    {"viewer", "/", 1, handle_index},
    {"viewer", "/www/", 1, handle_www},
    {"catalog", "/api/objects", 0, handle_catalog},
    {"manifest", "/api/objects/", 0, handle_manifest},
    {"raw", "/objects/", 0, handle_object},
    {"healthz", "/healthz", 0, handle_healthz},
    {"metrics", "/metrics", 0, handle_metrics},
};

static const struct route *find_route(const char *path, const char **rest)
{
    for (size_t i = 0; i < sizeof routes / sizeof *routes; i++) {
        const char *p = routes[i].path;
        size_t n = strlen(p);
        int prefix = n > 1 && p[n - 1] == '/';
        if (prefix ? strncmp(path, p, n) == 0 && path[n] : strcmp(path, p) == 0) {
            *rest = path + (prefix ? n : strlen(path));
            return &routes[i];
        }
    }
    return NULL;
}

/* What every route takes (the live routes, live.c, take more). */
#define SITE_METHODS "GET, HEAD, OPTIONS"

/* OPTIONS on a route or on the server ("*"): 204 with Allow, no body
 * (RFC 9110 §9.3.7). */
static int answer_options(struct w3dc_reply *r)
{
    r->status = 204;
    if (w3dc_reply_header(r, "Allow", SITE_METHODS))
        return w3dc_reply_error(r, 500, "internal error (reply headers)");
    return 204;
}

static int origin_allowed(const struct w3dc_config *cfg, const char *origin)
{
    for (size_t i = 0; i < cfg->cors.norigins; i++)
        if (strcmp(cfg->cors.origins[i], "*") == 0 || strcmp(cfg->cors.origins[i], origin) == 0)
            return 1;
    return 0;
}

/* Headers every answer gets: nosniff, CORS, and on the viewer a CSP that
 * allows only our own scripts (no eval, no blob: workers) and the
 * compilation of WebAssembly ('wasm-unsafe-eval': the decoders, fetched
 * from 'self'; it allows no JS eval). */
static int finish_headers(const struct w3dc_site *s, const struct route *route,
                          const struct w3dc_request *req, struct w3dc_reply *r)
{
    int bad = w3dc_reply_header(r, "X-Content-Type-Options", "nosniff");
    if (route && route->viewer)
        bad |= w3dc_reply_header(r, "Content-Security-Policy",
                                 "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; worker-src 'self'; "
                                 "img-src 'self' data:; style-src 'self'; connect-src 'self'; "
                                 "object-src 'none'; base-uri 'none'; frame-ancestors 'none'") |
               w3dc_reply_header(r, "Referrer-Policy", "no-referrer");
    if (s->cfg.cors.norigins) {
        bad |= w3dc_reply_header(r, "Vary", "Origin");
        if (req->origin && origin_allowed(&s->cfg, req->origin)) {
            bad |= w3dc_reply_header(r, "Access-Control-Allow-Origin", "%s", req->origin) |
                   w3dc_reply_header(r, "Access-Control-Expose-Headers",
                                     "ETag, Content-Length, Content-Range, Accept-Ranges");
            /* A preflight: the methods and the request headers the server reads. */
            if (req->method == W3DC_METHOD_OPTIONS)
                bad |= w3dc_reply_header(r, "Access-Control-Allow-Methods", "GET, HEAD") |
                       w3dc_reply_header(r, "Access-Control-Allow-Headers",
                                         "Range, If-Range, If-None-Match, If-Modified-Since");
        }
    }
    return bad;
}

int w3dc_site_dispatch(struct w3dc_site *s, struct w3dc_request *req, const char *target,
                       struct w3dc_request_state *state, struct w3dc_reply *r,
                       const struct w3dc_waiter *waiter)
{
    struct ctx c = {s, req, state, r, waiter, ""};
    const struct route *route = NULL;
    int status;
    /* "*" is a target of OPTIONS only (RFC 9112 §3.2.4). */
    int server_wide = req->method == W3DC_METHOD_OPTIONS && strcmp(target, "*") == 0;
    enum w3dc_target_result t = server_wide ? W3DC_TARGET_OK : w3dc_http_parse_target(req, target);
    if (req->lacks_host) {  /* RFC 9112 §3.2: a server MUST answer 400 */
        status = w3dc_reply_error(r, 400, "an HTTP/1.1 request needs a Host header");
        w3dc_reply_header(r, "Connection", "close");  /* a client that broken gets no more */
    } else if (server_wide)
        status = answer_options(r);
    else if (t != W3DC_TARGET_OK)
        status = w3dc_reply_error(r, w3dc_target_status(t), "%s", w3dc_target_strerror(t));
    else if (!(route = find_route(req->path, &c.rest)))
        status = w3dc_reply_error(r, 404, "no such resource");
    else if (req->method == W3DC_METHOD_OTHER) {
        status = w3dc_reply_error(r, 405, "method %.20s not allowed", req->method_name);
        w3dc_reply_header(r, "Allow", SITE_METHODS);
    } else if (req->method == W3DC_METHOD_OPTIONS) {
        state->route = route->name;
        status = answer_options(r);
    } else {
        state->route = route->name;
        status = route->handle(&c);
    }
    if (!state->route)
        state->route = "none";
    if (status != W3DC_PENDING && finish_headers(s, route, req, r))
        status = w3dc_reply_error(r, 500, "internal error (reply headers)");
    return status;
}

void w3dc_site_release(struct w3dc_site *s, struct w3dc_request_state *state)
{
    (void)s;
    outcome_unref(state->held);
    state->held = NULL;
}

/* ---- life cycle ------------------------------------------------------------ */

static void set_www_root(struct w3dc_site *s)
{
    if (!realpath(s->cfg.www, s->www_root)) {
        w3dc_log(W3DC_LOG_WARN, "viewer folder %s: %s (the viewer routes answer 404)", s->cfg.www,
                 strerror(errno));
        s->www_root[0] = '\0';
    }
}

int w3dc_site_rescan(struct w3dc_site *s, char *err, size_t errsize)
{
    struct w3dc_catalog_limits lim = {s->cfg.limits.file_bytes};
    struct w3dc_catalog next;
    if (w3dc_catalog_build(s->cfg.content, &lim, &s->catalog, &next, err, errsize))
        return -1;
    /* Drop the cached forms of files that changed or went away. */
    for (size_t i = 0; i < s->catalog.nobjects; i++) {
        const struct w3dc_object *o = &s->catalog.objects[i];
        const struct w3dc_object *n = w3dc_catalog_find(&next, o->id);
        for (size_t k = 1; k < o->nfiles; k++) {
            const struct w3dc_file *f = &o->files[k], *g = n ? w3dc_object_file(n, f->name) : NULL;
            if (!g || g->hash != f->hash) {
                char prefix[20];
                snprintf(prefix, sizeof prefix, "%016" PRIx64 "-", f->hash);
                w3dc_cache_drop(s->cache, prefix);
            }
        }
    }
    for (size_t i = 0; i < next.ninvalid; i++)
        w3dc_log(W3DC_LOG_WARN, "package %s left out: %s", next.invalid[i].id, next.invalid[i].error);
    w3dc_catalog_free(&s->catalog);
    s->catalog = next;
    s->built = time(NULL);
    s->nfailures = 0;
    drop_listings(s);
    return 0;
}

/* mkdir -p */
static int make_folders(const char *path)
{
    char p[PATH_MAX];
    if (snprintf(p, sizeof p, "%s", path) >= (int)sizeof p) {
        errno = ENAMETOOLONG;
        return -1;
    }
    for (char *slash = strchr(p + 1, '/');; slash = strchr(slash + 1, '/')) {
        if (slash)
            *slash = '\0';
        if (mkdir(p, 0755) != 0 && errno != EEXIST)
            return -1;
        if (!slash)
            return 0;
        *slash = '/';
    }
}

struct w3dc_site *w3dc_site_new(const struct w3dc_config *cfg, struct uv_loop_s *loop,
                                char *err, size_t errsize)
{
    struct w3dc_site *s = calloc(1, sizeof *s);
    if (!s) {
        snprintf(err, errsize, "out of memory");
        return NULL;
    }
    s->cfg = *cfg;
    if (!(s->cache = w3dc_cache_new(cfg->limits.memory_cache_bytes)) ||
        !(s->jobs = w3dc_jobs_new(loop, cfg->decode_jobs))) {
        snprintf(err, errsize, "out of memory");
        goto fail;
    }
    if (cfg->cache_dir[0] && make_folders(cfg->cache_dir) != 0) {
        snprintf(err, errsize, "cache_dir %s: %s", cfg->cache_dir, strerror(errno));
        goto fail;
    }
    set_www_root(s);
    if (w3dc_site_rescan(s, err, errsize))
        goto fail;
    return s;
fail:
    w3dc_site_free(s);
    return NULL;
}

int w3dc_site_configure(struct w3dc_site *s, const struct w3dc_config *cfg, char *err,
                        size_t errsize)
{
    struct w3dc_cache *cache = w3dc_cache_new(cfg->limits.memory_cache_bytes);
    if (!cache) {
        snprintf(err, errsize, "out of memory");
        return -1;
    }
    struct w3dc_config old = s->cfg;
    s->cfg = *cfg;
    /* What the loop set up at start stays. */
    memcpy(s->cfg.listen, old.listen, sizeof old.listen);
    s->cfg.threads = old.threads;
    s->cfg.decode_jobs = old.decode_jobs;
    w3dc_cache_free(s->cache);
    s->cache = cache;
    set_www_root(s);
    return w3dc_site_rescan(s, err, errsize);
}

void w3dc_site_free(struct w3dc_site *s)
{
    if (!s)
        return;
    drop_listings(s);
    w3dc_catalog_free(&s->catalog);
    w3dc_cache_free(s->cache);
    w3dc_jobs_free(s->jobs);
    w3dc_poster_shutdown();
    free(s->sizes);
    free(s);
}

char *const *w3dc_site_folders(const struct w3dc_site *s, size_t *count)
{
    *count = s->catalog.nfolders;
    return s->catalog.folders;
}

const struct w3dc_config *w3dc_site_config(const struct w3dc_site *s)
{
    return &s->cfg;
}

struct w3dc_metrics *w3dc_site_metrics(struct w3dc_site *s)
{
    return &s->metrics;
}

void w3dc_site_set_live(struct w3dc_site *s, w3dc_site_live_clips clips, const void *live)
{
    s->live_clips = clips;
    s->live = live;
}

size_t w3dc_site_busy(const struct w3dc_site *s)
{
    return w3dc_jobs_pending(s->jobs);
}

size_t w3dc_site_poll(struct w3dc_site *s)
{
    return w3dc_jobs_poll(s->jobs);
}

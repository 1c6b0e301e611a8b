/* The site: routes, handlers, dispatch and life cycle (site.h). */
#include "site.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "api.h"
#include "catalog.h"
#include "forms.h"
#include "live.h"
#include "log.h"
#include "policy.h"
#include "render.h"
#include "repr.h"
#include "www.h"

/* A manifest is a function of its object and of the choice made for the
 * client (decision and reason; the profile counts only through them),
 * besides the staleness rules of w3dc_site's documents. */
#define MANIFESTS 16
#define REASON_MAX 200  /* a choice's reason, with its NUL */

struct manifest {
    char id[sizeof ((struct w3dc_object *)0)->id];  /* the object's; "" for a free slot */
    enum w3dc_decision d;
    char reason[REASON_MAX];
    struct w3dc_buf *doc, *gz;
    char etag[48];
};

struct w3dc_site {
    struct w3dc_config cfg;
    struct w3dc_catalog catalog;
    time_t built;  /* Last-Modified of the API documents */
    struct w3dc_forms *forms;
    struct w3dc_metrics metrics;
    char www_root[PATH_MAX];
    struct w3dc_live *live;  /* the /live/ routes */
    /* The API documents, made once and served until stale: when a live
     * stream started or ended, a decoded size became known (documents_live
     * and documents_sizes are the counts they were made with) or the
     * catalog was rebuilt.  /api/objects without and with ?all=1, and the
     * last MANIFESTS manifests. */
    struct w3dc_buf *listing[2], *listing_gz[2];
    char listing_etag[2][48];
    struct manifest manifests[MANIFESTS];
    size_t manifest_next;  /* the slot the next new manifest takes */
    uint64_t documents_live, documents_sizes;
    struct w3dc_buf *health;  /* /healthz's body, NULL until asked for after a rescan */
    int live_up;              /* w3dc_live_available, as /healthz says it */
    struct w3dc_www *www;     /* the viewer's files that go gzipped */
};

static void drop_documents(struct w3dc_site *s)
{
    for (int i = 0; i < 2; i++) {
        w3dc_buf_unref(s->listing[i]);
        w3dc_buf_unref(s->listing_gz[i]);
        s->listing[i] = s->listing_gz[i] = NULL;
    }
    for (struct manifest *m = s->manifests; m < s->manifests + MANIFESTS; m++) {
        w3dc_buf_unref(m->doc);
        w3dc_buf_unref(m->gz);
        *m = (struct manifest){0};
    }
}

/* The documents go when what they were made of has changed since. */
static void drop_stale_documents(struct w3dc_site *s)
{
    uint64_t live = w3dc_live_clips(s->live, NULL, NULL, NULL);
    uint64_t sizes = w3dc_forms_sizes_changed(s->forms);
    if (live != s->documents_live || sizes != s->documents_sizes) {
        drop_documents(s);
        s->documents_live = live;
        s->documents_sizes = sizes;
    }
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

static enum w3dc_outcome serve_www_file(struct ctx *c, const char *relative)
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
    /* Scripts, styles and WebAssembly from memory with their gzip form. */
    if (w3dc_www_get(c->s->www, real, &st, &e.buf, &e.gzip) == 0)
        e.path = NULL;
    /* nginx's ETag for static files: modification time and size. */
    w3dc_http_etag(e.etag, sizeof e.etag, (uint64_t)st.st_mtime ^ ((uint64_t)st.st_ino << 32),
                   e.size, "");
    enum w3dc_outcome out = w3dc_http_serve(c->req, &e, c->r);
    w3dc_buf_unref(e.buf);
    w3dc_buf_unref(e.gzip);
    return out;
}

static enum w3dc_outcome handle_index(struct ctx *c)
{
    return serve_www_file(c, "index.html");
}

static enum w3dc_outcome handle_www(struct ctx *c)
{
    return serve_www_file(c, c->rest);
}

/* /healthz's body, made when the catalog is (its figures change with it)
 * and when live streams become available or unavailable (Redis). */
static struct w3dc_buf *health_doc(const struct w3dc_catalog *catalog, int live_up)
{
    cJSON *doc = cJSON_CreateObject();
    cJSON_AddStringToObject(doc, "status", "ok");
    cJSON_AddStringToObject(doc, "live", live_up ? "ok" : "unavailable");
    cJSON_AddNumberToObject(doc, "objects", (double)catalog->nobjects);
    cJSON_AddNumberToObject(doc, "invalid", (double)catalog->ninvalid);
    return w3dc_json_buf(doc);
}

/* Live streams became available or unavailable (Redis): /healthz changes. */
static void health_live(struct w3dc_site *s)
{
    int up = w3dc_live_available(s->live);
    if (up != s->live_up) {
        s->live_up = up;
        w3dc_buf_unref(s->health);
        s->health = NULL;
    }
}

static enum w3dc_outcome handle_healthz(struct ctx *c)
{
    health_live(c->s);
    if (!c->s->health && !(c->s->health = health_doc(&c->s->catalog, c->s->live_up)))
        return w3dc_reply_error(c->r, 503, "server out of memory");
    w3dc_reply_buf(c->r, 200, "application/json", c->s->health);
    return w3dc_reply_no_store(c->r);
}

static enum w3dc_outcome handle_metrics(struct ctx *c)
{
    struct w3dc_cache_stats cs;
    w3dc_forms_stats(c->s->forms, &cs);
    struct w3dc_buf *b = w3dc_metrics_render(&c->s->metrics, &cs, c->s->catalog.nobjects,
                                             c->s->catalog.ninvalid);
    if (!b)
        return w3dc_reply_error(c->r, 503, "server out of memory");
    w3dc_reply_buf(c->r, 200, "text/plain; version=0.0.4; charset=utf-8", b);
    w3dc_buf_unref(b);
    return w3dc_reply_no_store(c->r);
}

/* Serves a JSON document of the API with its gzip variant. */
static enum w3dc_outcome serve_json(struct ctx *c, struct w3dc_buf *b, struct w3dc_buf *gz, const char *etag)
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

static enum w3dc_outcome handle_catalog(struct ctx *c)
{
    struct w3dc_site *s = c->s;
    const char *all_arg = w3dc_request_arg(c->req, "all");
    int all = all_arg && strcmp(all_arg, "1") == 0;
    drop_stale_documents(s);
    if (!s->listing[all]) {
        struct w3dc_api_sources src = {&s->catalog, s->forms, s->live};
        if (!(s->listing[all] = w3dc_api_catalog(&src, all)))
            return w3dc_reply_error(c->r, 503, "server out of memory");
        s->listing_gz[all] = w3dc_buf_gzip(s->listing[all]);
        w3dc_http_etag(s->listing_etag[all], sizeof s->listing_etag[all],
                       w3dc_catalog_hash(s->listing[all]->data, s->listing[all]->size),
                       s->listing[all]->size, "");
    }
    return serve_json(c, s->listing[all], s->listing_gz[all], s->listing_etag[all]);
}

/* The manifest kept for (o, d, reason), or NULL. */
static struct manifest *find_manifest(struct w3dc_site *s, const struct w3dc_object *o,
                                      enum w3dc_decision d, const char *reason)
{
    for (struct manifest *m = s->manifests; m < s->manifests + MANIFESTS; m++)
        if (m->d == d && strcmp(m->id, o->id) == 0 && strcmp(m->reason, reason) == 0)
            return m;
    return NULL;
}

/* Keeps doc and gz (references of their own) as the manifest of (o, d,
 * reason), in the place of the oldest one kept. */
static void keep_manifest(struct w3dc_site *s, const struct w3dc_object *o, enum w3dc_decision d,
                          const char *reason, struct w3dc_buf *doc, struct w3dc_buf *gz,
                          const char *etag)
{
    struct manifest *m = &s->manifests[s->manifest_next++ % MANIFESTS];
    w3dc_buf_unref(m->doc);
    w3dc_buf_unref(m->gz);
    *m = (struct manifest){.d = d, .doc = w3dc_buf_ref(doc), .gz = w3dc_buf_ref(gz)};
    snprintf(m->id, sizeof m->id, "%s", o->id);
    snprintf(m->reason, sizeof m->reason, "%s", reason);
    snprintf(m->etag, sizeof m->etag, "%s", etag);
}

/* rest = "{id}/manifest" */
static enum w3dc_outcome handle_manifest(struct ctx *c)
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
    char reason[REASON_MAX];
    if (w3dc_profile_parse(c->req, &p, reason, sizeof reason))
        return w3dc_reply_error(c->r, 400, "%s", reason);
    struct w3dc_policy_object po = w3dc_policy_object(o);
    enum w3dc_decision d = w3dc_policy_choose(&c->s->cfg, &p, &po, reason, sizeof reason);
    drop_stale_documents(c->s);
    const struct manifest *kept = find_manifest(c->s, o, d, reason);
    if (kept)
        return serve_json(c, kept->doc, kept->gz, kept->etag);
    struct w3dc_api_sources src = {&c->s->catalog, c->s->forms, c->s->live};
    /* A decoded size is known once the file has been decoded: each missing
     * one is decoded in turn (the request waits for one job at a time). */
    int missing, before = -1, fell_back = 0;
    cJSON *doc;
    while (!(doc = w3dc_api_manifest(&src, o, d, reason, &missing))) {
        if (missing == before)  /* decoded, yet its size was not recorded */
            return w3dc_reply_error(c->r, 503, "server out of memory");
        struct w3dc_form form;
        enum w3dc_outcome made = w3dc_forms_decoded(c->s->forms, o, &o->files[missing],
                                                    &c->state->held, c->r, c->waiter, &form);
        w3dc_form_release(&form);
        if (made == W3DC_DONE && c->r->status == 422 && d == W3DC_DECIDE_SERVER) {
            /* The server refuses to decode it (a limit, a corrupt stream):
             * the client may still manage, or at least show the poster.
             * That choice is not kept: the next request asks again. */
            d = (p.decoders & po.needs) == po.needs ? W3DC_DECIDE_CLIENT : W3DC_DECIDE_POSTER;
            snprintf(reason, sizeof reason, "the server cannot decode %.100s; %s", o->files[missing].name,
                     d == W3DC_DECIDE_CLIENT ? "the client decodes it" : "the poster is shown");
            fell_back = 1;
            continue;
        }
        if (made != W3DC_FOUND)
            return made;
        before = missing;
    }
    struct w3dc_buf *b = w3dc_json_buf(doc);
    if (!b)
        return w3dc_reply_error(c->r, 503, "server out of memory");
    char etag[48];
    w3dc_http_etag(etag, sizeof etag, w3dc_catalog_hash(b->data, b->size), b->size, "");
    struct w3dc_buf *gz = w3dc_buf_gzip(b);
    if (!fell_back)
        keep_manifest(c->s, o, d, reason, b, gz, etag);
    enum w3dc_outcome out = serve_json(c, b, gz, etag);
    w3dc_buf_unref(gz);
    w3dc_buf_unref(b);
    return out;
}

static enum w3dc_outcome serve_decoded(struct ctx *c, const struct w3dc_object *o, const struct w3dc_file *f)
{
    struct w3dc_site *s = c->s;
    if (!w3dc_repr_available(f->kind))
        return w3dc_reply_error(c->r, 400, "'%s' has no decoded representation (.s3d, .anm and .bba have)",
                                f->name);
    c->state->route = "decoded";
    struct w3dc_form form;
    enum w3dc_outcome found = w3dc_forms_decoded(s->forms, o, f, &c->state->held, c->r,
                                                 c->waiter, &form);
    if (found != W3DC_FOUND)
        return found;
    struct w3dc_buf *whole = form.stream ? w3dc_stream_body(form.stream) : form.identity;
    struct w3dc_entity e = {.type = w3dc_repr_type(f->kind),
                            .cache_control = s->cfg.cache_control.decoded,
                            .mtime = f->mtime,
                            .size = whole->size,
                            .buf = form.identity,
                            .gzip = form.gzip,
                            .stream = form.stream,
                            .fd = -1};
    w3dc_http_etag(e.etag, sizeof e.etag, w3dc_forms_decoded_hash(o, f), whole->size,
                   w3dc_repr_tag(f->kind));
    w3dc_http_serve(c->req, &e, c->r);
    /* The decode this request waited for, for the viewer's stats (W3C
     * Server Timing); a failed header only loses that figure. */
    if (form.decode_ms >= 0 && (c->r->status == 200 || c->r->status == 206))
        w3dc_reply_header(c->r, "Server-Timing", "decode;dur=%.1f", form.decode_ms);
    if (form.stream && c->r->body == W3DC_BODY_PRODUCED && c->req->method != W3DC_METHOD_HEAD)
        s->metrics.streamed++;
    w3dc_form_release(&form);
    return W3DC_DONE;
}

/* A query argument that is an integer in lo..hi (def when absent):
 * W3DC_FOUND with *out, or W3DC_DONE with a 400 reply naming it. */
static enum w3dc_outcome arg_integer(struct ctx *c, const char *name, long def, long lo, long hi,
                                     long *out)
{
    const char *v = w3dc_request_arg(c->req, name);
    char *end = NULL;
    *out = v ? strtol(v, &end, 10) : def;
    if (v && (end == v || *end || *out < lo || *out > hi))
        return w3dc_reply_error(c->r, 400, "%s: expected an integer in %ld..%ld", name, lo, hi);
    return W3DC_FOUND;
}

/* The seconds after which the first clips of o's shapes (what a poster
 * plays) all repeat: their length when they have the same, else 0 (none
 * known, or a live one).  A clip loops (pose.h, w3dc_pose_clip_frame_at). */
static double loop_period(const struct w3dc_object *o)
{
    double period = 0;
    for (size_t i = 0; i < o->nshapes; i++) {
        if (!o->shapes[i].nclips)
            continue;
        const struct w3dc_file *f = &o->files[o->shapes[i].clips[0].file];
        double length = f->fps_num ? (double)f->frames * f->fps_den / f->fps_num : 0;
        if (!(length > 0) || (period && length != period))
            return 0;
        period = length;
    }
    return period;
}

/* GET /objects/{id}/poster.png?w=&h=&t= : rendered by a job, then cached
 * like the decoded forms.  t is in milliseconds of the first clip. */
static enum w3dc_outcome serve_poster(struct ctx *c, const struct w3dc_object *o)
{
    struct w3dc_site *s = c->s;
    c->state->route = "poster";
    long w, h, t;
    if (arg_integer(c, "w", 512, 16, s->cfg.limits.poster_max, &w) != W3DC_FOUND ||
        arg_integer(c, "h", w, 16, s->cfg.limits.poster_max, &h) != W3DC_FOUND ||
        arg_integer(c, "t", 0, 0, 86400000, &t) != W3DC_FOUND)
        return W3DC_DONE;
    /* A poster depends on every file of the package. */
    uint64_t hash = 0;
    time_t mtime = 0;
    for (size_t i = 0; i < o->nfiles; i++) {
        hash = (hash ^ o->files[i].hash) * 0x100000001b3u;
        if (o->files[i].mtime > mtime)
            mtime = o->files[i].mtime;
    }
    /* A few sizes and, for an animated object only, times: each is a job
     * and a cache entry (poster.h). */
    int animated = 0;
    for (size_t i = 0; i < o->nshapes; i++)
        animated |= o->shapes[i].nclips > 0;
    struct w3dc_poster_params params = {.width = (uint32_t)w,
                                        .height = (uint32_t)h,
                                        .time = (double)t / 1000,
                                        .max_vertices = s->cfg.limits.decode_vertices,
                                        .max_bytes = s->cfg.limits.decode_bytes};
    w3dc_poster_normalise(&params, s->cfg.limits.poster_max, animated, loop_period(o));
    char key[W3DC_FORM_KEY_MAX], variant[48];
    snprintf(variant, sizeof variant, "png%d-%ux%u-%ld", W3DC_RENDER_VERSION, params.width,
             params.height, lround(params.time * 1000));
    snprintf(key, sizeof key, "%016" PRIx64 "-%.40s", hash, variant);
    struct w3dc_form form;
    enum w3dc_outcome found = w3dc_forms_poster(s->forms, key, o->files[0].path, &params,
                                                &c->state->held, c->r, c->waiter, &form);
    if (found != W3DC_FOUND)
        return found;
    struct w3dc_entity e = {.type = "image/png",
                            .cache_control = s->cfg.cache_control.decoded,
                            .mtime = mtime,
                            .size = form.identity->size,
                            .buf = form.identity,
                            .fd = -1};
    w3dc_http_etag(e.etag, sizeof e.etag, hash, form.identity->size, variant);
    w3dc_http_serve(c->req, &e, c->r);
    w3dc_form_release(&form);
    return W3DC_DONE;
}

/* rest = "{id}/{file}" */
static enum w3dc_outcome handle_object(struct ctx *c)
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

static enum w3dc_outcome handle_live_list(struct ctx *c)
{
    return w3dc_live_list(c->s->live, c->r);
}

static enum w3dc_outcome handle_live_stream(struct ctx *c)
{
    return w3dc_live_stream(c->s->live, c->req, c->rest, c->r);
}

/* ---- the route table and dispatch ----------------------------------------- */

#define READ_METHODS (W3DC_METHOD_GET | W3DC_METHOD_HEAD | W3DC_METHOD_OPTIONS)

struct route {
    const char *name;    /* metrics label */
    const char *path;    /* the path, or its prefix */
    int prefix;          /* path is a prefix, followed by at least one byte */
    unsigned methods;    /* the methods it takes (enum w3dc_method bits) */
    int viewer;          /* gets the viewer's security headers */
    enum w3dc_outcome (*handle)(struct ctx *);
};

static const struct route routes[] = {
    {"viewer", "/", 0, READ_METHODS, 1, handle_index},
    {"viewer", "/www/", 1, READ_METHODS, 1, handle_www},
    {"catalog", "/api/objects", 0, READ_METHODS, 0, handle_catalog},
    {"manifest", "/api/objects/", 1, READ_METHODS, 0, handle_manifest},
    {"raw", "/objects/", 1, READ_METHODS, 0, handle_object},
    {"healthz", "/healthz", 0, READ_METHODS, 0, handle_healthz},
    {"metrics", "/metrics", 0, READ_METHODS, 0, handle_metrics},
    {"live", "/live/", 0, READ_METHODS, 0, handle_live_list},
    {"live", "/live/", 1, READ_METHODS | W3DC_METHOD_POST | W3DC_METHOD_DELETE, 0,
     handle_live_stream},
};

static const struct route *find_route(const char *path, const char **rest)
{
    for (size_t i = 0; i < sizeof routes / sizeof *routes; i++) {
        const char *p = routes[i].path;
        size_t n = strlen(p);
        if (routes[i].prefix ? strncmp(path, p, n) == 0 && path[n] : strcmp(path, p) == 0) {
            *rest = path + n;
            return &routes[i];
        }
    }
    return NULL;
}

/* OPTIONS on a route or on the server ("*"): 204 with Allow, no body
 * (RFC 9110 §9.3.7). */
static enum w3dc_outcome answer_options(struct w3dc_reply *r, unsigned methods)
{
    char allow[64];
    w3dc_http_methods(methods, allow, sizeof allow);
    w3dc_reply_release(r);
    r->status = 204;
    if (w3dc_reply_header(r, "Allow", "%s", allow))
        return w3dc_reply_error(r, 500, "internal error (reply headers)");
    return W3DC_DONE;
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
                                     "ETag, Content-Length, Content-Range, Accept-Ranges, Server-Timing");
            /* A preflight: the route's methods and the request headers the
             * server reads. */
            if (req->method == W3DC_METHOD_OPTIONS) {
                char allow[64];
                w3dc_http_methods((route ? route->methods : READ_METHODS) &
                                      ~(unsigned)W3DC_METHOD_OPTIONS,
                                  allow, sizeof allow);
                bad |= w3dc_reply_header(r, "Access-Control-Allow-Methods", "%s", allow) |
                       w3dc_reply_header(r, "Access-Control-Allow-Headers", "%s",
                                         route && route->methods & W3DC_METHOD_POST
                                             ? "Authorization, Content-Type"
                                             : "Range, If-Range, If-None-Match, If-Modified-Since");
            }
        }
    }
    return bad;
}

/* Parse → look up → handle, into r; route is the route found (or NULL). */
static enum w3dc_outcome route_request(struct ctx *c, const char *target,
                                       const struct route **route)
{
    struct w3dc_request *req = c->req;
    if (req->refusal) {  /* e.g. RFC 9112 §3.2: a server MUST answer 400 */
        w3dc_reply_error(c->r, req->refusal_status, "%s", req->refusal);
        if (w3dc_reply_header(c->r, "Connection", "close"))  /* a client that broken gets no more */
            return w3dc_reply_error(c->r, 500, "internal error (reply headers)");
        return W3DC_DONE;
    }
    /* "*" is a target of OPTIONS only (RFC 9112 §3.2.4). */
    if (req->method == W3DC_METHOD_OPTIONS && strcmp(target, "*") == 0)
        return answer_options(c->r, READ_METHODS);
    enum w3dc_target_result t = w3dc_http_parse_target(req, target);
    if (t != W3DC_TARGET_OK)
        return w3dc_reply_error(c->r, w3dc_target_status(t), "%s", w3dc_target_strerror(t));
    if (!(*route = find_route(req->path, &c->rest)))
        return w3dc_reply_error(c->r, 404, "no such resource");
    c->state->route = (*route)->name;
    if (!((*route)->methods & req->method)) {
        char allow[64];
        w3dc_http_methods((*route)->methods, allow, sizeof allow);
        w3dc_reply_error(c->r, 405, "method %.20s not allowed", req->method_name);
        if (w3dc_reply_header(c->r, "Allow", "%s", allow))
            return w3dc_reply_error(c->r, 500, "internal error (reply headers)");
        return W3DC_DONE;
    }
    if (req->method == W3DC_METHOD_OPTIONS)
        return answer_options(c->r, (*route)->methods);
    /* Only a route that takes a body (POST) sees a request before it. */
    if (!req->body_read && !((*route)->methods & W3DC_METHOD_POST)) {
        req->body_limit = 0;
        return W3DC_BODY;
    }
    return (*route)->handle(c);
}

enum w3dc_outcome w3dc_site_dispatch(struct w3dc_site *s, struct w3dc_request *req,
                                     const char *target, struct w3dc_request_state *state,
                                     struct w3dc_reply *r, const struct w3dc_waiter *waiter)
{
    struct ctx c = {s, req, state, r, waiter, ""};
    const struct route *route = NULL;
    enum w3dc_outcome out = route_request(&c, target, &route);
    if (!state->route)
        state->route = "none";
    if (out == W3DC_DONE && finish_headers(s, route, req, r))
        out = w3dc_reply_error(r, 500, "internal error (reply headers)");
    return out;
}

int w3dc_site_leave(struct w3dc_site *s, struct w3dc_request_state *state, void *waiter_arg)
{
    return w3dc_forms_leave(s->forms, state->held, waiter_arg);
}

void w3dc_site_release(struct w3dc_site *s, struct w3dc_request_state *state)
{
    (void)s;
    w3dc_forms_release(&state->held);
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
    if (w3dc_catalog_build(s->cfg.content, s->cfg.live.record_dir, &lim, &s->catalog, &next, err,
                           errsize))
        return -1;
    /* Drop the cached forms of files that changed or went away. */
    for (size_t i = 0; i < s->catalog.nobjects; i++) {
        const struct w3dc_object *o = &s->catalog.objects[i];
        const struct w3dc_object *n = w3dc_catalog_find(&next, o->id);
        for (size_t k = 1; k < o->nfiles; k++) {
            const struct w3dc_file *f = &o->files[k], *g = n ? w3dc_object_file(n, f->name) : NULL;
            if (!g || g->hash != f->hash)
                w3dc_forms_drop(s->forms, f->hash);
        }
    }
    for (size_t i = 0; i < next.ninvalid; i++)
        w3dc_log(W3DC_LOG_WARN, "package %s left out: %s", next.invalid[i].id, next.invalid[i].error);
    w3dc_catalog_free(&s->catalog);
    s->catalog = next;
    s->built = time(NULL);
    w3dc_buf_unref(s->health);
    s->health = NULL;
    w3dc_forms_forget_failures(s->forms);
    drop_documents(s);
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

static size_t live_metrics(const void *live, char *out, size_t size)
{
    return w3dc_live_metrics(live, out, size);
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
    if (!(s->forms = w3dc_forms_new(&s->cfg, loop, &s->metrics)) || !(s->www = w3dc_www_new())) {
        snprintf(err, errsize, "out of memory");
        goto fail;
    }
    if (!(s->live = w3dc_live_new(cfg, loop, err, errsize)))
        goto fail;
    s->live_up = 1;
    if (cfg->cache_dir[0] && make_folders(cfg->cache_dir) != 0) {
        snprintf(err, errsize, "cache_dir %s: %s", cfg->cache_dir, strerror(errno));
        goto fail;
    }
    /* Made now when publishing is on, so that the catalog watches it from
     * the start (a token given later by SIGHUP: the folder is made with
     * the first stream, and its recording listed at the next rescan). */
    if (cfg->live.token[0] && cfg->live.record_dir[0] && make_folders(cfg->live.record_dir) != 0)
        w3dc_log(W3DC_LOG_WARN, "live.record_dir %s: %s (live streams cannot start)",
                 cfg->live.record_dir, strerror(errno));
    s->metrics.extra = live_metrics;
    s->metrics.extra_arg = s->live;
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
    struct w3dc_config old = s->cfg;
    s->cfg = *cfg;
    /* What the loop set up at start stays. */
    memcpy(s->cfg.listen, old.listen, sizeof old.listen);
    s->cfg.threads = old.threads;
    s->cfg.decode_jobs = old.decode_jobs;
    if (w3dc_forms_configure(s->forms) != 0) {
        snprintf(err, errsize, "out of memory");
        return -1;
    }
    w3dc_live_configure(s->live, cfg);
    set_www_root(s);
    if (w3dc_site_rescan(s, err, errsize) == 0)
        return 0;
    /* A configuration whose content cannot be read is not taken: the
     * previous one stays whole (its catalog too), for the next reload. */
    s->cfg = old;
    w3dc_forms_configure(s->forms);
    w3dc_live_configure(s->live, &s->cfg);
    set_www_root(s);
    return -1;
}

void w3dc_site_free(struct w3dc_site *s)
{
    if (!s)
        return;
    drop_documents(s);
    w3dc_catalog_free(&s->catalog);
    w3dc_buf_unref(s->health);
    w3dc_forms_free(s->forms);
    w3dc_live_free(s->live);
    w3dc_www_free(s->www);
    w3dc_poster_shutdown();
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

void w3dc_site_stop(struct w3dc_site *s)
{
    w3dc_live_stop(s->live);
}

void w3dc_site_tick(struct w3dc_site *s)
{
    w3dc_live_expire(s->live);
}

size_t w3dc_site_busy(const struct w3dc_site *s)
{
    return w3dc_forms_busy(s->forms);
}

size_t w3dc_site_poll(struct w3dc_site *s)
{
    return w3dc_forms_poll(s->forms);
}

/* Unit tests of the site's one dispatch, with requests and no socket: the
 * routes, every error status the site answers itself, the common headers
 * (CORS, nosniff) on every route family, live publishing through the
 * same path (the token checked before the body), and the JSON of every
 * error. */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <uv.h>

#include "log.h"
#include "site.h"
#include "test.h"

#define ORIGIN "https://viewer.example"
#define TOKEN "unit-token"

/* A site on an empty content folder (but for the folder of package "pkg",
 * which a live stream needs) and a viewer folder with index.html. */
struct fixture {
    char dir[64];
    uv_loop_t loop;
    struct w3dc_site *site;
    char err[256];  /* why w3dc_site_new failed */
};

/* With live.redis = redis ("" = live streams in memory). */
static int fixture_open_with(struct fixture *f, const char *redis)
{
    char path[128];
    struct w3dc_config cfg;
    snprintf(f->dir, sizeof f->dir, "/tmp/w3dc-site-XXXXXX");
    if (!mkdtemp(f->dir) || uv_loop_init(&f->loop) != 0)
        return -1;
    snprintf(path, sizeof path, "%s/content", f->dir);
    mkdir(path, 0755);
    snprintf(path, sizeof path, "%s/content/pkg", f->dir);
    mkdir(path, 0755);
    snprintf(path, sizeof path, "%s/www", f->dir);
    mkdir(path, 0755);
    snprintf(path, sizeof path, "%s/www/index.html", f->dir);
    FILE *html = fopen(path, "w");
    if (!html)
        return -1;
    fputs("<!doctype html>\n", html);
    fclose(html);
    w3dc_config_defaults(&cfg);
    snprintf(cfg.content, sizeof cfg.content, "%s/content", f->dir);
    snprintf(cfg.www, sizeof cfg.www, "%s/www", f->dir);
    snprintf(cfg.live.record_dir, sizeof cfg.live.record_dir, "%s/recordings", f->dir);
    snprintf(cfg.cors.origins[0], sizeof cfg.cors.origins[0], "%s", ORIGIN);
    cfg.cors.norigins = 1;
    snprintf(cfg.live.token, sizeof cfg.live.token, "%s", TOKEN);
    snprintf(cfg.live.redis, sizeof cfg.live.redis, "%s", redis);
    w3dc_log_set_level(W3DC_LOG_ERROR);  /* the empty package folder is warned about */
    f->site = w3dc_site_new(&cfg, &f->loop, f->err, sizeof f->err);
    return f->site ? 0 : -1;
}

static int fixture_open(struct fixture *f)
{
    return fixture_open_with(f, "");
}

static void fixture_close(struct fixture *f)
{
    char cmd[128];
    w3dc_site_stop(f->site);
    w3dc_site_free(f->site);
    w3dc_log_set_level(W3DC_LOG_INFO);  /* the log's own default */
    uv_run(&f->loop, UV_RUN_DEFAULT);
    uv_loop_close(&f->loop);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", f->dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", f->dir);
}

/* One request: its fields, its state between dispatches, its reply. */
struct call {
    struct w3dc_request req;
    struct w3dc_request_state state;
    struct w3dc_reply r;
};

static void nothing(void *arg)
{
    (void)arg;
}

static const struct w3dc_waiter no_waiter = {nothing, NULL};

/* A new request of method (its body, if any, not read yet for a POST). */
static void begin(struct call *c, const char *method)
{
    memset(&c->req, 0, sizeof c->req);
    memset(&c->state, 0, sizeof c->state);
    w3dc_reply_init(&c->r);
    c->req.method_name = method;
    c->req.method = w3dc_http_method(method);
    c->req.body_read = c->req.method != W3DC_METHOD_POST;
}

static enum w3dc_outcome dispatch(struct fixture *f, struct call *c, const char *target)
{
    w3dc_reply_release(&c->r);
    w3dc_reply_init(&c->r);
    return w3dc_site_dispatch(f->site, &c->req, target, &c->state, &c->r, &no_waiter);
}

static void end(struct fixture *f, struct call *c)
{
    w3dc_reply_release(&c->r);
    w3dc_site_release(f->site, &c->state);
}

/* The reply's body as parsed JSON (NULL when it is not JSON). */
static cJSON *body_json(const struct w3dc_reply *r)
{
    if (r->body != W3DC_BODY_BUF)
        return NULL;
    return cJSON_ParseWithLength((const char *)r->buf->data + r->offset, (size_t)r->length);
}

/* The message of r's JSON error, copied into out ("" when it has none). */
static const char *error_message(const struct w3dc_reply *r, char *out, size_t size)
{
    cJSON *doc = body_json(r);
    const char *m = cJSON_GetStringValue(cJSON_GetObjectItem(cJSON_GetObjectItem(doc, "error"), "message"));
    snprintf(out, size, "%s", m ? m : "");
    cJSON_Delete(doc);
    return out;
}

/* True when r is the JSON error of status. */
static int is_error(const struct w3dc_reply *r, int status)
{
    cJSON *doc = body_json(r), *e = cJSON_GetObjectItem(doc, "error");
    int ok = r->status == status && e &&
             cJSON_GetNumberValue(cJSON_GetObjectItem(e, "status")) == status &&
             cJSON_IsString(cJSON_GetObjectItem(e, "message")) &&
             strcmp(w3dc_reply_get(r, "Content-Type"), "application/json") == 0;
    cJSON_Delete(doc);
    return ok;
}

TEST(site_routes_answer_through_one_dispatch)
{
    static const struct { const char *target, *route, *type; } cases[] = {
        {"/", "viewer", "text/html; charset=utf-8"},
        {"/www/index.html", "viewer", "text/html; charset=utf-8"},
        {"/api/objects", "catalog", "application/json"},
        {"/healthz", "healthz", "application/json"},
        {"/metrics", "metrics", "text/plain; version=0.0.4; charset=utf-8"},
        {"/live/", "live", "application/json"},
    };
    struct fixture f;
    struct call c;
    ASSERT_EQ_INT(fixture_open(&f), 0);
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        begin(&c, "GET");
        ASSERT_EQ_INT(dispatch(&f, &c, cases[i].target), W3DC_DONE);
        ASSERT_EQ_INT(c.r.status, 200);
        ASSERT_EQ_STR(c.state.route, cases[i].route);
        ASSERT_EQ_STR(w3dc_reply_get(&c.r, "Content-Type"), cases[i].type);
        ASSERT_EQ_STR(w3dc_reply_get(&c.r, "X-Content-Type-Options"), "nosniff");
        ASSERT((w3dc_reply_get(&c.r, "Content-Security-Policy") != NULL) ==
               (strcmp(cases[i].route, "viewer") == 0));
        end(&f, &c);
    }
    begin(&c, "GET");
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/"), W3DC_DONE);
    cJSON *doc = body_json(&c.r);
    ASSERT(cJSON_IsArray(cJSON_GetObjectItem(doc, "streams")));
    cJSON_Delete(doc);
    end(&f, &c);
    fixture_close(&f);
}

TEST(site_every_error_is_json_with_its_status)
{
    static const struct { const char *method, *target; int status; } cases[] = {
        {"GET", "objects/x", 400},
        {"GET", "/objects/../x", 400},
        {"GET", "/api/objects?a%zz", 400},
        {"GET", "/nowhere", 404},
        {"GET", "/objects/nothing/x.s3d", 404},
        {"GET", "/api/objects/nothing/manifest", 404},
        {"GET", "/www/none.js", 404},
        {"GET", "/live/pkg/clip", 404},
        {"GET", "/live/pkg", 404},
        {"PUT", "/healthz", 405},
        {"POST", "/api/objects", 405},
        {"DELETE", "/objects/x/y", 405},
        {"TRACE", "/live/pkg/clip", 405},
        {"POST", "/live/pkg/clip", 401},
        {"DELETE", "/live/pkg/clip", 401},
    };
    struct fixture f;
    struct call c;
    ASSERT_EQ_INT(fixture_open(&f), 0);
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        begin(&c, cases[i].method);
        ASSERT_EQ_INT(dispatch(&f, &c, cases[i].target), W3DC_DONE);
        if (!is_error(&c.r, cases[i].status))
            test__fail(__FILE__, __LINE__, "%s %s: got %d, want the JSON error %d",
                       cases[i].method, cases[i].target, c.r.status, cases[i].status);
        ASSERT(!test__failed);
        ASSERT((w3dc_reply_get(&c.r, "Allow") != NULL) == (cases[i].status == 405));
        ASSERT_EQ_STR(w3dc_reply_get(&c.r, "X-Content-Type-Options"), "nosniff");
        end(&f, &c);
    }
    /* 414: a target over the limit. */
    char longer[W3DC_HTTP_MAX_PATH + 8];
    memset(longer, 'a', sizeof longer - 1);
    longer[0] = '/';
    longer[sizeof longer - 1] = '\0';
    begin(&c, "GET");
    ASSERT_EQ_INT(dispatch(&f, &c, longer), W3DC_DONE);
    ASSERT(is_error(&c.r, 414));
    end(&f, &c);
    /* A refusal of the loop's (HTTP/1.1 without Host: 400; a transfer
     * coding not implemented: 501), on every route family alike, before
     * the route, and the connection closed. */
    static const struct { const char *method, *target, *why; int status; } refusals[] = {
        {"GET", "/live/", "an HTTP/1.1 request needs a Host header", 400},
        {"POST", "/live/grid/clip", "only Transfer-Encoding: chunked is implemented", 501},
    };
    for (size_t i = 0; i < sizeof refusals / sizeof *refusals; i++) {
        begin(&c, refusals[i].method);
        c.req.refusal = refusals[i].why;
        c.req.refusal_status = refusals[i].status;
        ASSERT_EQ_INT(dispatch(&f, &c, refusals[i].target), W3DC_DONE);
        ASSERT(is_error(&c.r, refusals[i].status));
        ASSERT_EQ_STR(w3dc_reply_get(&c.r, "Connection"), "close");
        end(&f, &c);
    }
    /* 416: a range past the end. */
    begin(&c, "GET");
    c.req.range = "bytes=1000-";
    ASSERT_EQ_INT(dispatch(&f, &c, "/"), W3DC_DONE);
    ASSERT(is_error(&c.r, 416));
    end(&f, &c);
    fixture_close(&f);
}

TEST(site_cors_on_every_route_family)
{
    static const char *const targets[] = {
        "/", "/www/index.html", "/api/objects", "/api/objects/x/manifest", "/objects/x/y",
        "/healthz", "/metrics", "/live/", "/live/pkg/clip", "/nowhere",
    };
    struct fixture f;
    struct call c;
    ASSERT_EQ_INT(fixture_open(&f), 0);
    for (size_t i = 0; i < sizeof targets / sizeof *targets; i++) {
        for (int granted = 0; granted < 2; granted++) {
            begin(&c, "GET");
            c.req.origin = granted ? ORIGIN : "https://other.example";
            ASSERT_EQ_INT(dispatch(&f, &c, targets[i]), W3DC_DONE);
            ASSERT_EQ_STR(w3dc_reply_get(&c.r, "Vary"), "Origin");
            const char *allowed = w3dc_reply_get(&c.r, "Access-Control-Allow-Origin");
            if (granted)
                ASSERT_EQ_STR(allowed, ORIGIN);
            else
                ASSERT(allowed == NULL);
            end(&f, &c);
        }
    }
    /* A preflight names the route's methods. */
    begin(&c, "OPTIONS");
    c.req.origin = ORIGIN;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT_EQ_INT(c.r.status, 204);
    ASSERT_EQ_STR(w3dc_reply_get(&c.r, "Allow"), "GET, HEAD, POST, DELETE, OPTIONS");
    ASSERT_EQ_STR(w3dc_reply_get(&c.r, "Access-Control-Allow-Methods"), "GET, HEAD, POST, DELETE");
    end(&f, &c);
    begin(&c, "OPTIONS");
    c.req.origin = ORIGIN;
    ASSERT_EQ_INT(dispatch(&f, &c, "/api/objects"), W3DC_DONE);
    ASSERT_EQ_STR(w3dc_reply_get(&c.r, "Allow"), "GET, HEAD, OPTIONS");
    ASSERT_EQ_STR(w3dc_reply_get(&c.r, "Access-Control-Allow-Methods"), "GET, HEAD");
    end(&f, &c);
    fixture_close(&f);
}

/* Reads what a produced body has now into out: the count, 0 (it waits) or
 * W3DC_PRODUCED_END. */
static long produced(struct w3dc_reply *r, void *out, size_t max)
{
    return r->producer.read(r->producer.arg, 0, out, max, &no_waiter);
}

TEST(site_live_publishing_is_an_ordinary_route)
{
    /* BBA.md §5.2: magic, version 1, flags, 25/1 fps, numOutputFrames 0
     * (live), one bone. */
    static const unsigned char header[] = {'B', 'B', 'A', '1', 1, 0, 0, 0, 0, 0, 0, 25,
                                           0,   0,   0,   1,   0, 0, 0, 0, 0, 1, 0, 0, 0};
    struct fixture f;
    struct call c, v;
    unsigned char got[64];
    ASSERT_EQ_INT(fixture_open(&f), 0);
    /* The token is checked with the headers alone: no body is asked for. */
    begin(&c, "POST");
    c.req.authorization = "Bearer wrong";
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT(is_error(&c.r, 401));
    ASSERT(w3dc_reply_get(&c.r, "WWW-Authenticate") != NULL);
    char msg[256];
    ASSERT_EQ_STR(error_message(&c.r, msg, sizeof msg), "the bearer token does not match");
    end(&f, &c);
    begin(&c, "POST");
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT_EQ_STR(error_message(&c.r, msg, sizeof msg), "a publisher's bearer token is needed");
    end(&f, &c);
    /* With the token the route asks for the body, bounded. */
    begin(&c, "POST");
    c.req.authorization = "Bearer " TOKEN;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_BODY);
    ASSERT(c.req.body_limit >= sizeof header);
    c.req.body_read = 1;
    c.req.body = header;
    c.req.body_size = sizeof header;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT_EQ_INT(c.r.status, 201);
    cJSON *doc = body_json(&c.r);
    ASSERT_EQ_STR(cJSON_GetStringValue(cJSON_GetObjectItem(doc, "url")), "/live/pkg/clip");
    cJSON_Delete(doc);
    end(&f, &c);
    /* A body over the limit is a 413, the stream unchanged. */
    begin(&c, "POST");
    c.req.authorization = "Bearer " TOKEN;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_BODY);
    c.req.body_read = c.req.body_over = 1;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT(is_error(&c.r, 413));
    end(&f, &c);
    /* A viewer's reply is produced, of unknown length: the header, then it
     * waits; the end of the stream ends it. */
    begin(&v, "GET");
    ASSERT_EQ_INT(dispatch(&f, &v, "/live/pkg/clip"), W3DC_DONE);
    ASSERT_EQ_INT(v.r.status, 200);
    ASSERT(v.r.body == W3DC_BODY_PRODUCED && v.r.length == W3DC_LENGTH_UNKNOWN && v.r.push);
    ASSERT_EQ_STR(w3dc_reply_get(&v.r, "Cache-Control"), "no-store");
    ASSERT_EQ_INT(produced(&v.r, got, sizeof got), (long)sizeof header);
    ASSERT_MEM_EQ(got, header, sizeof header);
    ASSERT_EQ_INT(produced(&v.r, got, sizeof got), 0);
    begin(&c, "GET");
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/"), W3DC_DONE);
    doc = body_json(&c.r);
    cJSON *st = cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "streams"), 0);
    ASSERT_EQ_STR(cJSON_GetStringValue(cJSON_GetObjectItem(st, "clip")), "clip");
    ASSERT_EQ_INT(cJSON_GetNumberValue(cJSON_GetObjectItem(st, "viewers")), 1);
    cJSON_Delete(doc);
    end(&f, &c);
    begin(&c, "DELETE");
    c.req.authorization = "Bearer " TOKEN;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT_EQ_INT(c.r.status, 200);
    doc = body_json(&c.r);
    ASSERT_EQ_INT(cJSON_GetNumberValue(cJSON_GetObjectItem(doc, "frames")), 0);
    ASSERT(cJSON_IsNull(cJSON_GetObjectItem(doc, "file")));  /* no frame: nothing recorded */
    cJSON_Delete(doc);
    end(&f, &c);
    ASSERT_EQ_INT(produced(&v.r, got, sizeof got), W3DC_PRODUCED_END);
    end(&f, &v);
    fixture_close(&f);
}

/* live.redis that cannot be reached (port 1 refuses at once): the site
 * starts, /healthz says live is unavailable, a publisher (past the token,
 * checked first) and a viewer get 503 with the reason; a live.redis that
 * is no Redis address is a configuration error. */
TEST(site_live_without_its_redis_says_so)
{
    static const unsigned char header[] = {'B', 'B', 'A', '1', 1, 0, 0, 0, 0, 0, 0, 25,
                                           0,   0,   0,   1,   0, 0, 0, 0, 0, 1, 0, 0, 0};
    struct fixture f;
    struct call c;
    ASSERT_EQ_INT(fixture_open_with(&f, "redis://127.0.0.1:1"), 0);
    begin(&c, "GET");
    ASSERT_EQ_INT(dispatch(&f, &c, "/healthz"), W3DC_DONE);
    cJSON *doc = body_json(&c.r);
    ASSERT_EQ_INT(c.r.status, 200);
    ASSERT_EQ_STR(cJSON_GetStringValue(cJSON_GetObjectItem(doc, "live")), "unavailable");
    cJSON_Delete(doc);
    end(&f, &c);
    begin(&c, "POST");
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT(is_error(&c.r, 401));
    end(&f, &c);
    begin(&c, "POST");
    c.req.authorization = "Bearer " TOKEN;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_BODY);
    c.req.body_read = 1;
    c.req.body = header;
    c.req.body_size = sizeof header;
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT(is_error(&c.r, 503));
    char msg[256];
    ASSERT_EQ_STR(error_message(&c.r, msg, sizeof msg),
                  "live streams are unavailable: the live backend (Redis) cannot be reached");
    end(&f, &c);
    begin(&c, "GET");
    ASSERT_EQ_INT(dispatch(&f, &c, "/live/pkg/clip"), W3DC_DONE);
    ASSERT(is_error(&c.r, 503));
    end(&f, &c);
    begin(&c, "GET");
    ASSERT_EQ_INT(dispatch(&f, &c, "/objects/none/x.s3d"), W3DC_DONE);
    ASSERT(is_error(&c.r, 404));  /* everything else is served as ever */
    end(&f, &c);
    fixture_close(&f);

    ASSERT_EQ_INT(fixture_open_with(&f, "http://127.0.0.1:6379"), -1);
    ASSERT(strstr(f.err, "is not redis://HOST:PORT[/DB] nor unix:PATH") != NULL);
    uv_loop_close(&f.loop);
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", f.dir);
    ASSERT_EQ_INT(system(cmd), 0);
}

/* Unit tests of the server's pure parts: request targets, HTTP semantics,
 * the configuration, the capability choice, the caches and the job queue
 * (on a real libuv loop, which must close cleanly). */
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <uv.h>

#include "cache.h"
#include "config.h"
#include "http.h"
#include "jobs.h"
#include "policy.h"
#include "poster.h"
#include "repr.h"
#include "sc3dmc.h"
#include "stream.h"
#include "test.h"

static enum w3dc_target_result parse(struct w3dc_request *req, const char *target)
{
    memset(req, 0, sizeof *req);
    return w3dc_http_parse_target(req, target);
}

TEST(server_target_parses_path_and_query)
{
    struct w3dc_request req;
    ASSERT_EQ_INT(parse(&req, "/objects/a/my%20file.s3d?repr=decoded&w=5&flag&x=a+b%21"),
                  W3DC_TARGET_OK);
    ASSERT_EQ_STR(req.path, "/objects/a/my file.s3d");
    ASSERT_EQ_INT(req.nargs, 4);
    ASSERT_EQ_STR(w3dc_request_arg(&req, "repr"), "decoded");
    ASSERT_EQ_STR(w3dc_request_arg(&req, "w"), "5");
    ASSERT_EQ_STR(w3dc_request_arg(&req, "flag"), "");
    ASSERT_EQ_STR(w3dc_request_arg(&req, "x"), "a b!");
    ASSERT(w3dc_request_arg(&req, "h") == NULL);
    ASSERT_EQ_INT(parse(&req, "/"), W3DC_TARGET_OK);
    ASSERT_EQ_STR(req.path, "/");
}

TEST(server_target_refuses_traversal)
{
    static const struct { const char *target; enum w3dc_target_result r; } cases[] = {
        {"/objects/../etc/passwd", W3DC_TARGET_DOT_SEGMENT},
        {"/objects/%2e%2e/etc", W3DC_TARGET_DOT_SEGMENT},
        {"/objects/.%2E/etc", W3DC_TARGET_DOT_SEGMENT},
        {"/objects/./a", W3DC_TARGET_DOT_SEGMENT},
        {"/objects//a", W3DC_TARGET_DOT_SEGMENT},
        {"/objects/a//", W3DC_TARGET_DOT_SEGMENT},
        {"/objects/..%2fetc", W3DC_TARGET_FORBIDDEN_CHAR},
        {"/objects/a%2Fb", W3DC_TARGET_FORBIDDEN_CHAR},
        {"/objects/a%00b", W3DC_TARGET_FORBIDDEN_CHAR},
        {"/objects/a%5cb", W3DC_TARGET_FORBIDDEN_CHAR},
        {"/objects/a\\b", W3DC_TARGET_FORBIDDEN_CHAR},
        {"/objects/a%0ab", W3DC_TARGET_FORBIDDEN_CHAR},
        {"/objects/a%zz", W3DC_TARGET_BAD_ESCAPE},
        {"/objects/a%2", W3DC_TARGET_BAD_ESCAPE},
        {"objects/a", W3DC_TARGET_NOT_ABSOLUTE},
        {"http://host/a", W3DC_TARGET_NOT_ABSOLUTE},
        {"/a?x=%00", W3DC_TARGET_FORBIDDEN_CHAR},
    };
    struct w3dc_request req;
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        enum w3dc_target_result r = parse(&req, cases[i].target);
        if (r != cases[i].r)
            printf("    %s\n", cases[i].target);
        ASSERT_EQ_INT(r, cases[i].r);
        ASSERT(w3dc_target_status(r) == 400);
    }
    char long_target[W3DC_HTTP_MAX_PATH + 2];
    memset(long_target, 'a', sizeof long_target - 1);
    long_target[0] = '/';
    long_target[sizeof long_target - 1] = '\0';
    ASSERT_EQ_INT(parse(&req, long_target), W3DC_TARGET_TOO_LONG);
    ASSERT_EQ_INT(w3dc_target_status(W3DC_TARGET_TOO_LONG), 414);
    char many[512] = "/a?";
    for (int i = 0; i <= W3DC_HTTP_MAX_ARGS; i++)
        strcat(many, "k=v&");
    ASSERT_EQ_INT(parse(&req, many), W3DC_TARGET_TOO_MANY_ARGS);
}

TEST(server_range_parsing)
{
    uint64_t first = 0, len = 0;
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=0-9", 100, &first, &len), 1);
    ASSERT_EQ_INT(first, 0);
    ASSERT_EQ_INT(len, 10);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=90-", 100, &first, &len), 1);
    ASSERT_EQ_INT(first, 90);
    ASSERT_EQ_INT(len, 10);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=95-200", 100, &first, &len), 1);
    ASSERT_EQ_INT(len, 5);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=-30", 100, &first, &len), 1);
    ASSERT_EQ_INT(first, 70);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=-300", 100, &first, &len), 1);
    ASSERT_EQ_INT(first, 0);
    ASSERT_EQ_INT(len, 100);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=100-", 100, &first, &len), 0);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=-0", 100, &first, &len), 0);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=0-1,5-6", 100, &first, &len), -1);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=9-2", 100, &first, &len), -1);
    ASSERT_EQ_INT(w3dc_http_parse_range("items=0-1", 100, &first, &len), -1);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=a-b", 100, &first, &len), -1);
    ASSERT_EQ_INT(w3dc_http_parse_range("bytes=-", 100, &first, &len), -1);
    ASSERT_EQ_INT(w3dc_http_parse_range(NULL, 100, &first, &len), -1);
}

TEST(server_validators_and_encoding)
{
    ASSERT(w3dc_http_etag_match("\"abc\"", "\"abc\""));
    ASSERT(w3dc_http_etag_match("\"x\", W/\"abc\"", "\"abc\""));
    ASSERT(w3dc_http_etag_match("*", "\"abc\""));
    ASSERT(!w3dc_http_etag_match("\"abcd\"", "\"abc\""));
    ASSERT(!w3dc_http_etag_match(NULL, "\"abc\""));
    ASSERT(w3dc_http_accepts_gzip("gzip, deflate, br"));
    ASSERT(w3dc_http_accepts_gzip("br;q=1.0, gzip;q=0.5"));
    ASSERT(!w3dc_http_accepts_gzip("gzip;q=0"));
    ASSERT(!w3dc_http_accepts_gzip("deflate, gzipx"));
    ASSERT(!w3dc_http_accepts_gzip(NULL));
    char date[40];
    w3dc_http_date(784111777, date, sizeof date);
    ASSERT_EQ_STR(date, "Sun, 06 Nov 1994 08:49:37 GMT");
    ASSERT_EQ_INT(w3dc_http_parse_date(date), 784111777);
    ASSERT_EQ_INT(w3dc_http_parse_date("Sunday, 06-Nov-94 08:49:37 GMT"), -1);
    /* A leap second is the next second, up to the last date there is. */
    ASSERT_EQ_INT(w3dc_http_parse_date("Sat, 31 Dec 2016 23:59:60 GMT"), 1483228800);
    ASSERT_EQ_INT(w3dc_http_parse_date("Fri, 31 Dec 9999 23:59:59 GMT"), 253402300799);
    ASSERT_EQ_INT(w3dc_http_parse_date("Fri, 31 Dec 9999 23:59:60 GMT"), -1);
    ASSERT_EQ_STR(w3dc_http_mime("a/b.JSON"), "application/json");
    ASSERT_EQ_STR(w3dc_http_mime("x.s3d"), "application/octet-stream");
    ASSERT_EQ_STR(w3dc_http_mime("noext"), "application/octet-stream");
    ASSERT(w3dc_http_content_named("wasm/w3dc.0123456789abcdef.wasm"));
    ASSERT(w3dc_http_content_named("a.0123456789ABCDEF.js"));
    ASSERT(!w3dc_http_content_named("w3dc.0123456789abcde.wasm"));    /* 15 digits */
    ASSERT(!w3dc_http_content_named("w3dc.0123456789abcdefg.wasm"));  /* not hex */
    ASSERT(!w3dc_http_content_named("w3dc-0123456789abcdef.wasm"));   /* no dot */
    ASSERT(!w3dc_http_content_named(".0123456789abcdef.wasm"));       /* no name */
    ASSERT(!w3dc_http_content_named("js/viewer.js"));
    char etag[48];
    w3dc_http_etag(etag, sizeof etag, 0xabcu, 16, "w3dv1");
    ASSERT_EQ_STR(etag, "\"0000000000000abc-10-w3dv1\"");
}

/* Serves a 1000-byte buffer entity (with a gzip variant) to req. */
static int serve(struct w3dc_request *req, struct w3dc_reply *r, struct w3dc_buf *b,
                 struct w3dc_buf *gz)
{
    struct w3dc_entity e = {.type = "application/json", .cache_control = "no-cache",
                            .mtime = 784111777, .size = b->size, .buf = b, .gzip = gz, .fd = -1};
    snprintf(e.etag, sizeof e.etag, "\"e\"");
    w3dc_reply_release(r);
    w3dc_reply_init(r);
    return w3dc_http_serve(req, &e, r) == W3DC_DONE ? r->status : -1;
}

TEST(server_serve_follows_nginx)
{
    struct w3dc_buf *b = w3dc_buf_new(1000);
    ASSERT(b);
    memset(b->data, 'a', b->size);
    struct w3dc_buf *gz = w3dc_buf_gzip(b);
    ASSERT(gz && gz->size < 100);
    struct w3dc_request req;
    struct w3dc_reply r;
    w3dc_reply_init(&r);
    parse(&req, "/x");
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 200);
    ASSERT_EQ_INT(r.length, 1000);
    ASSERT_EQ_STR(w3dc_reply_get(&r, "ETag"), "\"e\"");
    ASSERT_EQ_STR(w3dc_reply_get(&r, "Vary"), "Accept-Encoding");
    ASSERT_EQ_STR(w3dc_reply_get(&r, "Last-Modified"), "Sun, 06 Nov 1994 08:49:37 GMT");
    req.accept_encoding = "gzip";
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 200);
    ASSERT(r.buf == gz && r.length == gz->size);
    ASSERT_EQ_STR(w3dc_reply_get(&r, "ETag"), "\"e-gz\"");
    ASSERT_EQ_STR(w3dc_reply_get(&r, "Content-Encoding"), "gzip");
    req.if_none_match = "\"e-gz\"";
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 304);
    ASSERT(r.body == W3DC_BODY_NONE);
    ASSERT_EQ_INT(r.length, gz->size);  /* the Content-Length a 200 has */
    req.accept_encoding = NULL;
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 200);  /* "e-gz" is not the identity's */
    req.if_none_match = NULL;
    req.if_modified_since = "Sun, 06 Nov 1994 08:49:37 GMT";
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 304);
    req.if_modified_since = "Sun, 06 Nov 1994 08:49:36 GMT";
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 200);
    req.if_modified_since = NULL;
    req.accept_encoding = "gzip";
    req.range = "bytes=10-19";
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 206);  /* a range is of the identity */
    ASSERT(r.buf == b && r.offset == 10 && r.length == 10);
    ASSERT_EQ_STR(w3dc_reply_get(&r, "Content-Range"), "bytes 10-19/1000");
    req.if_range = "\"other\"";
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 200);
    req.if_range = NULL;
    req.range = "bytes=5000-";
    ASSERT_EQ_INT(serve(&req, &r, b, gz), 416);
    ASSERT_EQ_STR(w3dc_reply_get(&r, "Content-Range"), "bytes */1000");
    ASSERT(w3dc_reply_get(&r, "ETag") == NULL);
    w3dc_reply_release(&r);
    w3dc_buf_unref(gz);
    w3dc_buf_unref(b);
}

TEST(server_error_replies_are_json)
{
    struct w3dc_reply r;
    w3dc_reply_init(&r);
    w3dc_reply_header(&r, "X-Before", "1");
    ASSERT_EQ_INT(w3dc_reply_error(&r, 404, "no object '%s'", "a\"b\\\n"), W3DC_DONE);
    ASSERT_EQ_INT(r.status, 404);
    ASSERT(w3dc_reply_get(&r, "X-Before") == NULL);
    ASSERT_EQ_STR(w3dc_reply_get(&r, "Content-Type"), "application/json");
    ASSERT(r.length > 0 && r.buf->data[r.length - 1] == '\n');
    cJSON *doc = cJSON_ParseWithLength((const char *)r.buf->data, r.length);
    ASSERT(doc);
    cJSON *error = cJSON_GetObjectItem(doc, "error");
    ASSERT_EQ_INT(cJSON_GetNumberValue(cJSON_GetObjectItem(error, "status")), 404);
    ASSERT_EQ_STR(cJSON_GetStringValue(cJSON_GetObjectItem(error, "message")), "no object 'a\"b\\\n'");
    cJSON_Delete(doc);
    w3dc_reply_release(&r);
}

TEST(server_error_json_is_valid_utf8)
{
    /* A target's bytes echoed in a message: a lone continuation byte, an
     * overlong '/', a surrogate, a sequence cut at the end; kept: é, 😀. */
    struct w3dc_reply r;
    w3dc_reply_init(&r);
    w3dc_reply_error(&r, 404, "x\x80y\xc0\xafz\xed\xa0\x80\xc3\xa9\xf0\x9f\x98\x80\xe2\x82");
#define R "\xef\xbf\xbd"  /* U+FFFD */
    const char want[] = "{\"error\":{\"status\":404,\"message\":\"x" R "y" R R "z" R R R
                        "\xc3\xa9\xf0\x9f\x98\x80" R R "\"}}\n";
#undef R
    ASSERT_EQ_INT(r.length, strlen(want));
    ASSERT_MEM_EQ(r.buf->data, want, strlen(want));
    w3dc_reply_release(&r);
}

TEST(server_secret_compare)
{
    ASSERT(w3dc_http_secret_equal("token", "token"));
    ASSERT(!w3dc_http_secret_equal("tokem", "token"));
    ASSERT(!w3dc_http_secret_equal("toke", "token"));
    ASSERT(!w3dc_http_secret_equal("tokentoken", "token"));  /* the secret repeated */
    ASSERT(!w3dc_http_secret_equal("", "token"));
    ASSERT(!w3dc_http_secret_equal("", ""));  /* no secret, no access */
}

TEST(server_config_names_the_option)
{
    static const struct { const char *json, *error; } cases[] = {
        {"{\"limits\": {\"connections\": \"many\"}}",
         "limits.connections: expected an integer in 1..1000000"},
        {"{\"limits\": {\"connections\": 0}}", "limits.connections: expected an integer in 1..1000000"},
        {"{\"limits\": 3}", "limits: expected an object"},
        {"{\"policy\": {\"mode\": \"always\"}}",
         "policy.mode: expected one of \"auto\" \"client\" \"server\""},
        {"{\"cors\": {\"origins\": [1]}}", "cors.origins: expected an array of at most 8 strings"},
        {"{\"listen\": 8080}", "listen: expected a string of at most 255 bytes"},
        {"{\"lisen\": \"x\"}", "lisen: unknown option"},
        {"{\"threads\": 2, \"decode_jobs\": 2}", "decode_jobs: expected fewer than threads (2)"},
        {"[1]", "(top level): expected an object"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        struct w3dc_config c;
        char err[256] = "";
        w3dc_config_defaults(&c);
        ASSERT_EQ_INT(w3dc_config_parse(&c, cases[i].json, strlen(cases[i].json), err, sizeof err), -1);
        ASSERT_EQ_STR(err, cases[i].error);
    }
    struct w3dc_config c;
    char err[256];
    w3dc_config_defaults(&c);
    const char ok[] = "{\"limits\": {\"decode_bytes\": 4096}, \"policy\": {\"weak_memory_gb\": 0.5},"
                      " \"cors\": {\"origins\": [\"*\"]}, \"log_level\": \"debug\"}";
    ASSERT_EQ_INT(w3dc_config_parse(&c, ok, strlen(ok), err, sizeof err), 0);
    ASSERT_EQ_INT(c.limits.decode_bytes, 4096);
    ASSERT_NEAR(c.policy.weak_memory_gb, 0.5, 0);
    ASSERT_EQ_INT(c.cors.norigins, 1);
    ASSERT_EQ_INT(c.log_level, W3DC_LOG_DEBUG);
    ASSERT_EQ_INT(c.limits.connections, 1024);  /* defaults stay */
}

TEST(server_flags_override_the_file)
{
    char *argv[] = {"w3dc-server", "--listen", "unix:/tmp/s", "--threads", "3", "--log-level",
                    "warn", "--content", "c", NULL};
    struct w3dc_config_flags f;
    struct w3dc_config c;
    char err[256];
    ASSERT_EQ_INT(w3dc_config_parse_flags(&f, 9, argv, err, sizeof err), 0);
    ASSERT_EQ_INT(w3dc_config_load(&c, &f, err, sizeof err), 0);
    ASSERT_EQ_STR(c.listen, "unix:/tmp/s");
    ASSERT_EQ_STR(c.content, "c");
    ASSERT_EQ_INT(c.threads, 3);
    ASSERT_EQ_INT(c.decode_jobs, 2);
    ASSERT_EQ_INT(c.log_level, W3DC_LOG_WARN);
    char *bad[] = {"w3dc-server", "--threads", "1", NULL};
    ASSERT_EQ_INT(w3dc_config_parse_flags(&f, 3, bad, err, sizeof err), -1);
    ASSERT_EQ_STR(err, "--threads: expected an integer in 2..128");
    char *unknown[] = {"w3dc-server", "--port", "1", NULL};
    ASSERT_EQ_INT(w3dc_config_parse_flags(&f, 3, unknown, err, sizeof err), -1);
    ASSERT_EQ_STR(err, "--port: unknown flag");
}

/* The decision for a query, or -1 when the profile is refused, for an
 * object of `triangles` triangles, half as many vertices and a byte of
 * mesh stream per triangle. */
static int choose(const char *query, uint32_t triangles, unsigned needs)
{
    struct w3dc_config c;
    struct w3dc_request req;
    struct w3dc_profile p;
    char target[256], err[128], reason[200];
    w3dc_config_defaults(&c);
    snprintf(target, sizeof target, "/api/objects/x/manifest%s%s", *query ? "?" : "", query);
    if (parse(&req, target) != W3DC_TARGET_OK || w3dc_profile_parse(&req, &p, err, sizeof err))
        return -1;
    struct w3dc_policy_object o = {needs, triangles / 2, triangles, triangles};
    return (int)w3dc_policy_choose(&c, &p, &o, reason, sizeof reason);
}

TEST(server_policy_serves_each_client_best)
{
    unsigned mesh = W3DC_DECODER_SC3DMC, skinned = mesh | W3DC_DECODER_ANM | W3DC_DECODER_BBA;
    ASSERT_EQ_INT(choose("", 100, mesh), W3DC_DECIDE_SERVER);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&webgl=2&cores=8&memory=8", 100, mesh), W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&webgl=2&cores=8", 100, skinned), W3DC_DECIDE_SERVER);
    ASSERT_EQ_INT(choose("decoders=sc3dmc,anm,bba,future&webgl=1", 100, skinned), W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&webgl=0", 100, mesh), W3DC_DECIDE_POSTER);
    /* 100k triangles: JavaScript on a weak device ~200 ms, WebAssembly ~80
     * ms, a strong one ~50 ms; at least 1.7 MB more decoded, ~136 ms at
     * 100 Mbit/s and ~1.4 s at the default 10. */
    ASSERT_EQ_INT(choose("decoders=sc3dmc&cores=2&downlink=100", 100000, mesh), W3DC_DECIDE_SERVER);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&memory=1&downlink=100", 100000, mesh), W3DC_DECIDE_SERVER);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&engine=wasm&cores=2&downlink=100", 100000, mesh),
                  W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&cores=16&memory=16&downlink=100", 100000, mesh),
                  W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&cores=2", 100000, mesh), W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&cores=2&downlink=10", 1000, mesh), W3DC_DECIDE_CLIENT);
    /* Within a frame: 2 ms against 1.4 ms for the extra bytes. */
    ASSERT_EQ_INT(choose("decoders=sc3dmc&cores=2&downlink=100", 1000, mesh), W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&cores=2&downlink=100&save_data=1", 100000, mesh),
                  W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("webgl=3", 100, mesh), -1);
    ASSERT_EQ_INT(choose("cores=0", 100, mesh), -1);
    /* Integers are digits: strtod's forms are refused. */
    ASSERT_EQ_INT(choose("cores=1e3", 100, mesh), -1);
    ASSERT_EQ_INT(choose("cores=0x10", 100, mesh), -1);
    ASSERT_EQ_INT(choose("cores=%208", 100, mesh), -1);
    ASSERT_EQ_INT(choose("cores=", 100, mesh), -1);
    ASSERT_EQ_INT(choose("decoders=sc3dmc&cores=0008", 100, mesh), W3DC_DECIDE_CLIENT);
    ASSERT_EQ_INT(choose("memory=x", 100, mesh), -1);
    ASSERT_EQ_INT(choose("save_data=yes", 100, mesh), -1);
    ASSERT_EQ_INT(choose("engine=asm", 100, mesh), -1);
    ASSERT_EQ_INT(choose("downlink=0", 100, mesh), -1);
}

static struct w3dc_buf *filled(size_t n, int c)
{
    struct w3dc_buf *b = w3dc_buf_new(n);
    if (b)
        memset(b->data, c, n);
    return b;
}

TEST(server_cache_is_an_lru_in_bytes)
{
    struct w3dc_cache *c = w3dc_cache_new(250);
    struct w3dc_buf *a = filled(100, 'a'), *b = filled(100, 'b'), *d = filled(100, 'd');
    struct w3dc_buf *big = filled(300, 'x'), *got = NULL, *gz = NULL;
    ASSERT(c && a && b && d && big);
    ASSERT_EQ_INT(w3dc_cache_put(c, "1-a", a, NULL), 0);
    ASSERT_EQ_INT(w3dc_cache_put(c, "2-b", b, NULL), 0);
    ASSERT_EQ_INT(w3dc_cache_get(c, "1-a", &got, &gz), 0);  /* a is now the most recent */
    ASSERT(got == a && gz == NULL);
    w3dc_buf_unref(got);
    ASSERT_EQ_INT(w3dc_cache_put(c, "3-d", d, NULL), 0);   /* evicts b */
    ASSERT_EQ_INT(w3dc_cache_get(c, "2-b", &got, &gz), -1);
    ASSERT_EQ_INT(w3dc_cache_put(c, "4-x", big, NULL), 0);  /* larger than the bound */
    ASSERT_EQ_INT(w3dc_cache_get(c, "4-x", &got, &gz), -1);
    struct w3dc_cache_stats st;
    w3dc_cache_stats(c, &st);
    ASSERT_EQ_INT(st.bytes, 200);
    ASSERT_EQ_INT(st.entries, 2);
    ASSERT_EQ_INT(st.evictions, 1);
    ASSERT_EQ_INT(st.hits, 1);
    ASSERT_EQ_INT(st.misses, 2);
    w3dc_cache_drop(c, "1-");
    ASSERT_EQ_INT(w3dc_cache_get(c, "1-a", &got, &gz), -1);
    /* The cache's references go; the callers' stay valid. */
    w3dc_cache_free(c);
    ASSERT(a->data[99] == 'a' && d->data[0] == 'd');
    w3dc_buf_unref(a);
    w3dc_buf_unref(b);
    w3dc_buf_unref(d);
    w3dc_buf_unref(big);
}

TEST(server_disk_cache_detects_damage)
{
    char dir[] = "/tmp/w3dc-unit-cache.XXXXXX", path[128];
    ASSERT(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/k", dir);
    struct w3dc_buf *b = filled(5000, 'q'), *back;
    ASSERT(b);
    ASSERT_EQ_INT(w3dc_disk_cache_write(dir, "k", b), 0);
    ASSERT((back = w3dc_disk_cache_read(dir, "k")) != NULL);
    ASSERT_EQ_INT(back->size, 5000);
    ASSERT_MEM_EQ(back->data, b->data, 5000);
    w3dc_buf_unref(back);
    /* One flipped payload byte: refused and removed. */
    FILE *f = fopen(path, "r+b");
    ASSERT(f);
    fseek(f, 32 + 1234, SEEK_SET);
    fputc('r', f);
    fclose(f);
    ASSERT(w3dc_disk_cache_read(dir, "k") == NULL);
    struct stat st;
    ASSERT(stat(path, &st) != 0);
    /* Truncated: refused. */
    ASSERT_EQ_INT(w3dc_disk_cache_write(dir, "k", b), 0);
    ASSERT_EQ_INT(truncate(path, 2000), 0);
    ASSERT(w3dc_disk_cache_read(dir, "k") == NULL);
    /* A damaged header: refused. */
    ASSERT_EQ_INT(w3dc_disk_cache_write(dir, "k", b), 0);
    f = fopen(path, "r+b");
    ASSERT(f);
    fseek(f, 13, SEEK_SET);
    fputc(0x7f, f);
    fclose(f);
    ASSERT(w3dc_disk_cache_read(dir, "k") == NULL);
    ASSERT(w3dc_disk_cache_read(dir, "absent") == NULL);
    ASSERT(w3dc_disk_cache_read("", "k") == NULL);
    w3dc_buf_unref(b);
    ASSERT_EQ_INT(rmdir(dir), 0);  /* no temporary file was left behind */
}

struct job_probe {
    int works, dones, wakes;
};

static void probe_work(void *arg)
{
    struct job_probe *p = arg;
    __atomic_add_fetch(&p->works, 1, __ATOMIC_RELAXED);
}

static void probe_done(void *arg)
{
    ((struct job_probe *)arg)->dones++;
}

static void probe_wake(void *arg)
{
    ((struct job_probe *)arg)->wakes++;
}

static void count_handle(uv_handle_t *h, void *arg)
{
    (void)h;
    (*(int *)arg)++;
}

/* A job whose work publishes a first result, then waits for the test's
 * go before it ends: the waiters must wake at the poll that sees it. */
struct staged_job {
    uv_sem_t published, go;
    int ready;  /* set by the work before it posts `published` */
    int wakes, dones;
};

static void staged_work(void *arg)
{
    struct staged_job *p = arg;
    __atomic_store_n(&p->ready, 1, __ATOMIC_RELEASE);
    uv_sem_post(&p->published);
    uv_sem_wait(&p->go);
}

static int staged_progress(void *arg)
{
    return __atomic_load_n(&((struct staged_job *)arg)->ready, __ATOMIC_ACQUIRE);
}

static void staged_done(void *arg)
{
    ((struct staged_job *)arg)->dones++;
}

static void staged_wake(void *arg)
{
    ((struct staged_job *)arg)->wakes++;
}

TEST(server_jobs_poll_wakes_waiters_at_progress)
{
    uv_loop_t loop;
    ASSERT_EQ_INT(uv_loop_init(&loop), 0);
    struct w3dc_jobs *j = w3dc_jobs_new(&loop, 1);
    ASSERT(j);
    struct staged_job p = {0};
    ASSERT_EQ_INT(uv_sem_init(&p.published, 0), 0);
    ASSERT_EQ_INT(uv_sem_init(&p.go, 0), 0);
    struct w3dc_job_spec spec = {"s", staged_work, staged_done, &p, staged_progress};
    struct w3dc_waiter w = {staged_wake, &p};
    ASSERT_EQ_INT(w3dc_jobs_submit(j, &spec, &w), 1);
    uv_sem_wait(&p.published);
    ASSERT_EQ_INT(w3dc_jobs_poll(j), 1);
    ASSERT_EQ_INT(p.wakes, 1);  /* at the progress, before the end */
    ASSERT_EQ_INT(p.dones, 0);
    ASSERT_EQ_INT(w3dc_jobs_submit(j, &spec, &w), 0);  /* a later waiter joins */
    uv_sem_post(&p.go);
    uv_run(&loop, UV_RUN_DEFAULT);
    ASSERT_EQ_INT(p.dones, 1);
    ASSERT_EQ_INT(p.wakes, 2);  /* the first waiter is not woken again */
    ASSERT_EQ_INT(w3dc_jobs_poll(j), 0);
    w3dc_jobs_free(j);
    uv_sem_destroy(&p.published);
    uv_sem_destroy(&p.go);
    ASSERT_EQ_INT(uv_loop_close(&loop), 0);
}

static void count_wake(void *arg)
{
    (*(int *)arg)++;
}

TEST(server_stream_readers_see_only_what_is_final)
{
    struct w3dc_stream *st = w3dc_stream_new();
    ASSERT(st);
    int failed, a = 0, b = 0;
    struct w3dc_waiter wa = {count_wake, &a}, wb = {count_wake, &b};
    ASSERT_EQ_INT(w3dc_stream_poll(st), 0);  /* not started: nothing to send */
    ASSERT(w3dc_stream_body(st) == NULL);
    struct w3dc_buf *buf = w3dc_buf_new(100);
    ASSERT(buf);
    memset(buf->data, 7, buf->size);
    w3dc_stream_start(st, buf, 10);
    ASSERT_EQ_INT(w3dc_stream_wait(st, &wa), 0);
    ASSERT_EQ_INT(w3dc_stream_poll(st), 1);
    ASSERT(w3dc_stream_body(st) == buf);
    ASSERT_EQ_INT(w3dc_stream_ready(st, &failed), 10);
    ASSERT_EQ_INT(a, 1);
    w3dc_stream_fill(st, 50);
    ASSERT_EQ_INT(w3dc_stream_wait(st, &wa), 0);
    ASSERT_EQ_INT(w3dc_stream_wait(st, &wb), 0);
    ASSERT_EQ_INT(w3dc_stream_ready(st, &failed), 10);  /* the loop sees progress only when it polls */
    ASSERT_EQ_INT(a, 1);
    w3dc_stream_poll(st);
    ASSERT_EQ_INT(w3dc_stream_ready(st, &failed), 50);
    ASSERT_EQ_INT(a, 2);
    ASSERT_EQ_INT(b, 1);
    ASSERT_EQ_INT(w3dc_stream_wait(st, &wa), 0);
    w3dc_stream_cancel(st, &a);  /* that reader went away */
    ASSERT_EQ_INT(w3dc_stream_wait(st, &wb), 0);
    w3dc_stream_fill(st, 100);
    w3dc_stream_end(st, 0);
    ASSERT(w3dc_stream_body(st) == buf);
    ASSERT_EQ_INT(w3dc_stream_ready(st, &failed), 100);
    ASSERT_EQ_INT(failed, 0);
    ASSERT_EQ_INT(a, 2);
    ASSERT_EQ_INT(b, 2);
    w3dc_stream_unref(st);

    /* A stream that ends before its body is whole has failed. */
    st = w3dc_stream_new();
    ASSERT(st);
    struct w3dc_buf *part = w3dc_buf_new(64);
    ASSERT(part);
    w3dc_stream_start(st, part, 32);
    w3dc_stream_end(st, 0);
    ASSERT_EQ_INT(w3dc_stream_ready(st, &failed), 32);
    ASSERT_EQ_INT(failed, 1);
    w3dc_stream_unref(st);
}

TEST(server_jobs_share_one_key)
{
    uv_loop_t loop;
    ASSERT_EQ_INT(uv_loop_init(&loop), 0);
    struct w3dc_jobs *j = w3dc_jobs_new(&loop, 1);
    ASSERT(j);
    struct job_probe a = {0}, b = {0}, waiters = {0};
    struct w3dc_job_spec sa = {"a", probe_work, probe_done, &a, NULL};
    struct w3dc_job_spec sb = {"b", probe_work, probe_done, &b, NULL};
    struct w3dc_waiter w = {probe_wake, &waiters};
    ASSERT_EQ_INT(w3dc_jobs_submit(j, &sa, &w), 1);
    ASSERT_EQ_INT(w3dc_jobs_submit(j, &sa, &w), 0);  /* joins */
    ASSERT_EQ_INT(w3dc_jobs_submit(j, &sb, &w), 1);  /* queued behind a (max 1) */
    ASSERT_EQ_INT(w3dc_jobs_submit(j, &sb, NULL), 0);
    ASSERT(w3dc_jobs_find(j, "a") == &a && w3dc_jobs_find(j, "b") == &b);
    ASSERT_EQ_INT(w3dc_jobs_pending(j), 2);
    uv_run(&loop, UV_RUN_DEFAULT);
    ASSERT_EQ_INT(a.works, 1);
    ASSERT_EQ_INT(b.works, 1);
    ASSERT_EQ_INT(a.dones + b.dones, 2);
    ASSERT_EQ_INT(waiters.wakes, 3);
    ASSERT_EQ_INT(w3dc_jobs_pending(j), 0);
    ASSERT(w3dc_jobs_find(j, "a") == NULL);
    w3dc_jobs_free(j);
    int open_handles = 0;
    uv_walk(&loop, count_handle, &open_handles);
    ASSERT_EQ_INT(open_handles, 0);
    ASSERT_EQ_INT(uv_loop_close(&loop), 0);
}

/* A unit cube (8 vertices, 12 triangles), encoded: *s3d is malloc'd. */
static int cube_stream(unsigned char **s3d, size_t *size)
{
    float coords[8 * 3];
    static const uint32_t tri[12 * 3] = {0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1,
                                         2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3};
    for (int v = 0; v < 8; v++)
        for (int c = 0; c < 3; c++)
            coords[3 * v + c] = (float)(v >> (2 - c) & 1);
    struct w3dc_sc3dmc_mesh mesh = {0};
    struct w3dc_sc3dmc_encode_params params = W3DC_SC3DMC_ENCODE_DEFAULTS;
    mesh.ncoord = 8;
    mesh.ntriangles = 12;
    mesh.coords = coords;
    mesh.triangles = (uint32_t *)tri;
    return w3dc_sc3dmc_encode(&mesh, &params, s3d, size, NULL, NULL);
}

static int write_text(const char *path, const void *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    int ok = f && fwrite(data, 1, size, f) == size;
    return (f && fclose(f) == 0 && ok) ? 0 : -1;
}

TEST(server_poster_sizes_are_few)
{
    static const struct { uint32_t w, h; double t; int animated; uint32_t want_w, want_h; double want_t; } cases[] = {
        {16, 16, 0, 0, 16, 16, 0},       {17, 16, 0, 0, 32, 30, 0},
        {512, 300, 1.25, 1, 512, 288, 1.2}, {513, 512, 1.25, 0, 1024, 1024, 0},
        {2000, 2048, 0.05, 1, 2048, 2048, 0}, {1500, 16, 7.0, 1, 1024, 16, 7.0},
        /* the aspect kept in sixteenths of the long side */
        {800, 600, 0, 0, 1024, 768, 0},  {600, 800, 0, 0, 768, 1024, 0},
        {1920, 1080, 0, 0, 2048, 1152, 0}, {50, 33, 0, 0, 64, 44, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        struct w3dc_poster_params p = {cases[i].w, cases[i].h, cases[i].t, 0, 0};
        w3dc_poster_normalise(&p, i == 5 ? 1024 : 2048, cases[i].animated, 0);
        ASSERT_EQ_INT(p.width, cases[i].want_w);
        ASSERT_EQ_INT(p.height, cases[i].want_h);
        ASSERT(p.time == cases[i].want_t);
    }
    struct w3dc_poster_params odd = {1000, 1000, 0, 0, 0};
    w3dc_poster_normalise(&odd, 1000, 0, 0);  /* a maximum that is no power of two */
    ASSERT_EQ_INT(odd.width, 1000);
    ASSERT_EQ_INT(odd.height, 1000);
    struct w3dc_poster_params oddwide = {1000, 563, 0, 0, 0};
    w3dc_poster_normalise(&oddwide, 1000, 0, 0);  /* 9/16 of 1000 */
    ASSERT_EQ_INT(oddwide.width, 1000);
    ASSERT_EQ_INT(oddwide.height, 562);
    /* Clips that loop every 2.5 s: 86399.3 s in is 1.8 s in (about). */
    struct w3dc_poster_params late = {64, 64, 86399.3, 0, 0};
    w3dc_poster_normalise(&late, 2048, 1, 2.5);
    ASSERT(fabs(late.time - 1.8) < 1e-9);
    struct w3dc_poster_params loop = {64, 64, 2.5, 0, 0};
    w3dc_poster_normalise(&loop, 2048, 1, 2.5);
    ASSERT(loop.time == 0);
}

/* A mesh whose decoded form is refused for its memory is refused as a
 * poster too, with the same reason; with room, both are made. */
TEST(server_posters_obey_the_decode_limits)
{
    static const char package[] =
        "{\"object\": {\"name\": \"cube\", \"shapes\": [{\"filename\": \"cube.s3d\", "
        "\"transform\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], \"materials\": [{}]}]}}";
    char dir[] = "/tmp/w3dc-unit-poster.XXXXXX", path[128], json[128], repr_msg[256], poster_msg[256];
    unsigned char *s3d = NULL;
    size_t size = 0;
    ASSERT(mkdtemp(dir));
    ASSERT_EQ_INT(cube_stream(&s3d, &size), 0);
    snprintf(path, sizeof path, "%s/cube.s3d", dir);
    snprintf(json, sizeof json, "%s/cube.json", dir);
    ASSERT_EQ_INT(write_text(path, s3d, size), 0);
    ASSERT_EQ_INT(write_text(json, package, sizeof package - 1), 0);

    struct w3dc_repr_limits tight = {1000, 1024};
    struct w3dc_repr_input in = {W3DC_KIND_MESH, s3d, size, NULL, 0, 0, 1, NULL};
    struct w3dc_buf *out = NULL;
    ASSERT_EQ_INT(w3dc_repr_build(&in, &tight, &out, repr_msg, sizeof repr_msg), 422);
    ASSERT(strstr(repr_msg, "over the server's limit of 1024") != NULL);
    struct w3dc_poster_params p = {64, 64, 0, tight.max_vertices, tight.max_bytes};
    ASSERT_EQ_INT(w3dc_poster_render(json, &p, &out, poster_msg, sizeof poster_msg), 422);
    ASSERT(out == NULL);
    ASSERT(strstr(poster_msg, repr_msg) != NULL);  /* the same reason */
    p.max_vertices = 7;                             /* a cube has 8 */
    p.max_bytes = 1 << 30;
    ASSERT_EQ_INT(w3dc_poster_render(json, &p, &out, poster_msg, sizeof poster_msg), 422);
    ASSERT(strstr(poster_msg, "8 vertices, over the server's limit of 7") != NULL);

    struct w3dc_repr_limits room = {1000, 1 << 30};
    ASSERT_EQ_INT(w3dc_repr_build(&in, &room, &out, repr_msg, sizeof repr_msg), 0);
    w3dc_buf_unref(out);
    p.max_vertices = room.max_vertices;
    ASSERT_EQ_INT(w3dc_poster_render(json, &p, &out, poster_msg, sizeof poster_msg), 0);
    ASSERT(out && out->size > 8 && memcmp(out->data, "\x89PNG", 4) == 0);
    w3dc_buf_unref(out);
    w3dc_poster_shutdown();
    free(s3d);
    unlink(path);
    unlink(json);
    rmdir(dir);
}

/* Jobs held at a gate: each work says it started (in order) and waits for
 * the test's go, so that the test sees which jobs run and which wait. */
struct gated {
    uv_sem_t started, go;
    int order;                 /* works started so far */
};

struct gated_job {
    struct gated *gate;
    int expensive;
    int started_as;            /* 1-based start order, 0 = never ran */
    int dones, wakes, cancels;
};

static void gated_work(void *arg)
{
    struct gated_job *g = arg;
    g->started_as = __atomic_add_fetch(&g->gate->order, 1, __ATOMIC_RELAXED);
    uv_sem_post(&g->gate->started);
    uv_sem_wait(&g->gate->go);
}

static void gated_done(void *arg)
{
    ((struct gated_job *)arg)->dones++;
}

static void gated_wake(void *arg)
{
    ((struct gated_job *)arg)->wakes++;
}

static int gated_expensive(void *arg)
{
    return ((struct gated_job *)arg)->expensive;
}

static void gated_cancel(void *arg)
{
    ((struct gated_job *)arg)->cancels++;
}

static int submit_gated(struct w3dc_jobs *j, const char *key, struct gated_job *g, int wait)
{
    struct w3dc_job_spec spec = {key, gated_work, gated_done, g, NULL};
    struct w3dc_waiter w = {gated_wake, g};
    return w3dc_jobs_submit(j, &spec, wait ? &w : NULL);
}

/* Lets every job through and runs the loop until they are done. */
static void open_gate(uv_loop_t *loop, struct gated *gate, int jobs)
{
    for (int i = 0; i < jobs; i++)
        uv_sem_post(&gate->go);
    uv_run(loop, UV_RUN_DEFAULT);
}

TEST(server_jobs_are_bounded_fair_and_dropped_when_abandoned)
{
    uv_loop_t loop;
    ASSERT_EQ_INT(uv_loop_init(&loop), 0);
    struct gated gate = {.order = 0};
    ASSERT_EQ_INT(uv_sem_init(&gate.started, 0), 0);
    ASSERT_EQ_INT(uv_sem_init(&gate.go, 0), 0);
    struct w3dc_jobs *j = w3dc_jobs_new(&loop, 2);
    ASSERT(j);
    struct w3dc_jobs_policy policy = {2, gated_expensive, gated_cancel};
    w3dc_jobs_set_policy(j, &policy);
    struct gated_job e1 = {.gate = &gate, .expensive = 1}, e2 = e1, e3 = e1, e4 = e1;
    struct gated_job c1 = {.gate = &gate}, c2 = c1;

    /* Fair: one expensive job runs, the others wait; a cheap one submitted
     * after them takes the other slot at once. */
    ASSERT_EQ_INT(submit_gated(j, "e1", &e1, 1), 1);
    ASSERT_EQ_INT(submit_gated(j, "e2", &e2, 1), 1);
    ASSERT_EQ_INT(submit_gated(j, "e3", &e3, 1), 1);
    ASSERT_EQ_INT(submit_gated(j, "c1", &c1, 1), 1);
    uv_sem_wait(&gate.started);
    uv_sem_wait(&gate.started);
    ASSERT(e1.started_as && c1.started_as && !e2.started_as && !e3.started_as);
    ASSERT_EQ_INT(w3dc_jobs_queued(j, 1), 2);
    ASSERT_EQ_INT(w3dc_jobs_queued(j, 0), 0);

    /* Bounded per class: a third expensive job waiting is refused, a
     * waiter may still join a queued one, and cheap jobs have their own
     * bound. */
    ASSERT_EQ_INT(submit_gated(j, "e4", &e4, 1), W3DC_JOBS_FULL);
    ASSERT_EQ_INT(submit_gated(j, "e2", &e2, 1), 0);
    ASSERT_EQ_INT(submit_gated(j, "c2", &c2, 1), 1);
    ASSERT_EQ_INT(w3dc_jobs_queued(j, 0), 1);  /* both slots are taken */

    /* Abandoned: e2's two waiters leave, it is dropped without running;
     * e3 was also submitted by a warm-up (no waiter): it stays; a running
     * job's waiter leaves: the job finishes, nobody is woken. */
    w3dc_jobs_leave(j, "e2", &e2);
    ASSERT_EQ_INT(e2.cancels, 1);
    ASSERT(w3dc_jobs_find(j, "e2") == NULL);
    ASSERT_EQ_INT(submit_gated(j, "e3", &e3, 0), 0);
    w3dc_jobs_leave(j, "e3", &e3);
    ASSERT_EQ_INT(e3.cancels, 0);
    ASSERT(w3dc_jobs_find(j, "e3") == &e3);
    w3dc_jobs_leave(j, "e1", &e1);
    w3dc_jobs_leave(j, "none", &e1);  /* no such job: nothing */
    ASSERT_EQ_INT(w3dc_jobs_pending(j), 4);  /* e1, c1 running; c2, e3 queued */

    open_gate(&loop, &gate, 4);
    ASSERT_EQ_INT(e1.dones, 1);
    ASSERT_EQ_INT(e1.wakes, 0);
    ASSERT_EQ_INT(e2.started_as, 0);
    ASSERT_EQ_INT(e2.dones + e2.wakes, 0);
    ASSERT(c2.started_as && e3.started_as);
    ASSERT_EQ_INT(c1.wakes + c2.wakes, 2);
    ASSERT_EQ_INT(e3.dones, 1);
    ASSERT_EQ_INT(w3dc_jobs_pending(j), 0);
    w3dc_jobs_free(j);
    uv_sem_destroy(&gate.started);
    uv_sem_destroy(&gate.go);
    ASSERT_EQ_INT(uv_loop_close(&loop), 0);
}

#include "config.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "file.h"

enum opt_type { OPT_STRING, OPT_UINT, OPT_U64, OPT_DOUBLE, OPT_ENUM, OPT_LIST };

/* One row per option: its JSON path, where it lives, what it accepts.
 * The parser, the error messages and docs/SERVER.md follow this table. */
struct option {
    const char *path;
    enum opt_type type;
    size_t offset, size;     /* size: of the string, or of one list item */
    double min, max;         /* numbers */
    const char *const *names;  /* OPT_ENUM, NULL-terminated */
    size_t count_offset, max_items;  /* OPT_LIST */
};

static const char *const policy_names[] = {"auto", "client", "server", NULL};
static const char *const level_names[] = {"error", "warn", "info", "debug", NULL};

#define F(field) offsetof(struct w3dc_config, field), sizeof(((struct w3dc_config *)0)->field)
#define STR(p, field) {p, OPT_STRING, F(field), 0, 0, NULL, 0, 0}
#define NUM(p, t, field, lo, hi) {p, t, F(field), lo, hi, NULL, 0, 0}
#define ENUM(p, field, names) {p, OPT_ENUM, F(field), 0, 0, names, 0, 0}
#define LIST(p, field, count) \
    {p, OPT_LIST, offsetof(struct w3dc_config, field), \
     sizeof(((struct w3dc_config *)0)->field[0]), 0, 0, NULL, \
     offsetof(struct w3dc_config, count), \
     sizeof(((struct w3dc_config *)0)->field) / sizeof(((struct w3dc_config *)0)->field[0])}

static const struct option options[] = {
    STR("listen", listen),
    STR("content", content),
    STR("www", www),
    STR("cache_dir", cache_dir),
    NUM("threads", OPT_UINT, threads, 2, 128),
    NUM("decode_jobs", OPT_UINT, decode_jobs, 1, 127),
    ENUM("log_level", log_level, level_names),
    STR("access_log", access_log),
    NUM("limits.connections", OPT_UINT, limits.connections, 1, 1000000),
    NUM("limits.timeout_s", OPT_UINT, limits.timeout_s, 1, 86400),
    NUM("limits.header_timeout_s", OPT_UINT, limits.header_timeout_s, 1, 86400),
    NUM("limits.header_bytes", OPT_U64, limits.header_bytes, 1024, 1 << 20),
    NUM("limits.file_bytes", OPT_U64, limits.file_bytes, 1024, 68719476736.0),
    NUM("limits.decode_vertices", OPT_UINT, limits.decode_vertices, 1, 1 << 28),
    NUM("limits.decode_bytes", OPT_U64, limits.decode_bytes, 1024, 68719476736.0),
    NUM("limits.memory_cache_bytes", OPT_U64, limits.memory_cache_bytes, 0, 1099511627776.0),
    NUM("limits.disk_cache_bytes", OPT_U64, limits.disk_cache_bytes, 1048576, 17592186044416.0),
    NUM("limits.queued_jobs", OPT_UINT, limits.queued_jobs, 1, 65536),
    NUM("limits.known_sizes", OPT_UINT, limits.known_sizes, 1, 1 << 20),
    NUM("limits.poster_max", OPT_UINT, limits.poster_max, 16, 4096),
    NUM("limits.shutdown_s", OPT_UINT, limits.shutdown_s, 0, 3600),
    STR("cache_control.raw", cache_control.raw),
    STR("cache_control.decoded", cache_control.decoded),
    STR("cache_control.api", cache_control.api),
    STR("cache_control.www", cache_control.www),
    LIST("cors.origins", cors.origins, cors.norigins),
    ENUM("policy.mode", policy.mode, policy_names),
    NUM("policy.wasm_triangles_per_s", OPT_DOUBLE, policy.wasm_triangles_per_s, 1000, 1e12),
    NUM("policy.js_triangles_per_s", OPT_DOUBLE, policy.js_triangles_per_s, 1000, 1e12),
    NUM("policy.weak_slowdown", OPT_DOUBLE, policy.weak_slowdown, 1, 1000),
    NUM("policy.downlink_mbps", OPT_DOUBLE, policy.downlink_mbps, 0.01, 1e6),
    NUM("policy.weak_cores", OPT_UINT, policy.weak_cores, 0, 1024),
    NUM("policy.weak_memory_gb", OPT_DOUBLE, policy.weak_memory_gb, 0, 1024),
    STR("live.token", live.token),
    NUM("live.streams", OPT_UINT, live.streams, 1, 1024),
    NUM("live.viewers", OPT_UINT, live.viewers, 1, 1000000),
    NUM("live.frame_bytes", OPT_UINT, live.frame_bytes, 5, 16 << 20),
    NUM("live.fps", OPT_UINT, live.fps, 1, 10000),
    NUM("live.window", OPT_UINT, live.window, 1, 65536),
    NUM("live.idle_s", OPT_UINT, live.idle_s, 1, 86400),
    STR("live.redis", live.redis),
    STR("live.redis_password", live.redis_password),
    STR("live.record_dir", live.record_dir),
    NUM("live.record_bytes", OPT_U64, live.record_bytes, 1024, 1099511627776.0),
    LIST("trusted_proxies", proxies, nproxies),
    NUM("watch_debounce_ms", OPT_UINT, watch_debounce_ms, 0, 10000),
};

void w3dc_config_defaults(struct w3dc_config *c)
{
    memset(c, 0, sizeof *c);
    snprintf(c->listen, sizeof c->listen, "127.0.0.1:8080");
    snprintf(c->content, sizeof c->content, "content");
    snprintf(c->www, sizeof c->www, "www");
    c->threads = 4;
    c->decode_jobs = 2;
    c->log_level = W3DC_LOG_INFO;
    snprintf(c->access_log, sizeof c->access_log, "-");
    c->limits.connections = 1024;
    c->limits.timeout_s = 30;
    c->limits.header_timeout_s = 10;
    c->limits.header_bytes = 16384;
    c->limits.file_bytes = (uint64_t)1 << 30;
    c->limits.decode_vertices = 4u << 20;
    c->limits.decode_bytes = (uint64_t)1 << 30;
    c->limits.memory_cache_bytes = (uint64_t)256 << 20;
    c->limits.disk_cache_bytes = (uint64_t)2 << 30;
    c->limits.queued_jobs = 64;  /* jobs.h: W3DC_JOBS_QUEUE_DEFAULT */
    c->limits.known_sizes = 4096;  /* of 96 bytes: 384 KiB (forms.c) */
    c->limits.poster_max = 2048;
    c->limits.shutdown_s = 10;
    /* Raw files and decoded forms are revalidated by ETag after an hour;
     * the API and the viewer always (they change with the catalog). */
    snprintf(c->cache_control.raw, sizeof c->cache_control.raw, "public, max-age=3600");
    snprintf(c->cache_control.decoded, sizeof c->cache_control.decoded, "public, max-age=3600");
    snprintf(c->cache_control.api, sizeof c->cache_control.api, "no-cache");
    snprintf(c->cache_control.www, sizeof c->cache_control.www, "no-cache");
    c->policy.mode = W3DC_POLICY_AUTO;
    /* Cold first decodes on one desktop core, as bench/wasm.sh and
     * bench/js.sh measure them (the dragon's 871k triangles: ~150 ms in
     * WebAssembly, ~430 ms in JavaScript), rounded down. */
    c->policy.wasm_triangles_per_s = 5e6;
    c->policy.js_triangles_per_s = 2e6;
    c->policy.weak_slowdown = 4;
    c->policy.downlink_mbps = 10;
    c->policy.weak_cores = 2;
    c->policy.weak_memory_gb = 2;
    c->nproxies = 1;
    snprintf(c->proxies[0], sizeof c->proxies[0], "127.0.0.1");
    /* 256 KiB frames: a raw frame of 1024 bones is < 70 KiB (bba.h). */
    c->live.streams = 16;
    c->live.viewers = 1000;
    c->live.frame_bytes = 256u << 10;
    c->live.fps = 240;
    c->live.window = 256;
    c->live.idle_s = 10;
    /* Beside the content folder, never in it: it may be read-only, and it
     * is watched (a recording written there held hot reload back). */
    snprintf(c->live.record_dir, sizeof c->live.record_dir, "recordings");
    c->live.record_bytes = (uint64_t)256 << 20;  /* 30 min at 30 fps of 4 KiB frames: 216 MiB */
    c->watch_debounce_ms = 100;
}

static const struct option *find_option(const char *path)
{
    for (size_t i = 0; i < sizeof options / sizeof *options; i++)
        if (strcmp(options[i].path, path) == 0)
            return &options[i];
    return NULL;
}

static int is_section(const char *path)
{
    size_t n = strlen(path);
    for (size_t i = 0; i < sizeof options / sizeof *options; i++)
        if (strncmp(options[i].path, path, n) == 0 && options[i].path[n] == '.')
            return 1;
    return 0;
}

static const char *expected(const struct option *o, char *buf, size_t size)
{
    switch (o->type) {
    case OPT_STRING: snprintf(buf, size, "a string of at most %zu bytes", o->size - 1); break;
    case OPT_LIST: snprintf(buf, size, "an array of at most %zu strings", o->max_items); break;
    case OPT_DOUBLE: snprintf(buf, size, "a number in %g..%g", o->min, o->max); break;
    case OPT_ENUM: {
        size_t n = (size_t)snprintf(buf, size, "one of");
        for (const char *const *p = o->names; *p && n < size; p++)
            n += (size_t)snprintf(buf + n, size - n, " \"%s\"", *p);
        break;
    }
    default: snprintf(buf, size, "an integer in %.0f..%.0f", o->min, o->max); break;
    }
    return buf;
}

static int set_string(char *dst, size_t size, const cJSON *v)
{
    if (!cJSON_IsString(v) || strlen(v->valuestring) >= size)
        return -1;
    memcpy(dst, v->valuestring, strlen(v->valuestring) + 1);
    return 0;
}

static int set_option(struct w3dc_config *c, const struct option *o, const cJSON *v)
{
    char *field = (char *)c + o->offset;
    switch (o->type) {
    case OPT_STRING:
        return set_string(field, o->size, v);
    case OPT_ENUM:
        if (!cJSON_IsString(v))
            return -1;
        for (int i = 0; o->names[i]; i++)
            if (strcmp(o->names[i], v->valuestring) == 0) {
                *(int *)field = i;  /* every enum option is int-sized */
                return 0;
            }
        return -1;
    case OPT_LIST: {
        int n = cJSON_GetArraySize(v);
        if (!cJSON_IsArray(v) || (size_t)n > o->max_items)
            return -1;
        for (int i = 0; i < n; i++)
            if (set_string(field + (size_t)i * o->size, o->size, cJSON_GetArrayItem(v, i)))
                return -1;
        *(size_t *)((char *)c + o->count_offset) = (size_t)n;
        return 0;
    }
    default: {
        if (!cJSON_IsNumber(v))
            return -1;
        double d = v->valuedouble;
        if (!(d >= o->min && d <= o->max) || (o->type != OPT_DOUBLE && d != floor(d)))
            return -1;
        if (o->type == OPT_DOUBLE)
            *(double *)field = d;
        else if (o->size == sizeof(uint64_t))
            *(uint64_t *)field = (uint64_t)d;
        else
            *(unsigned *)field = (unsigned)d;
        return 0;
    }
    }
}

static int parse_object(struct w3dc_config *c, const cJSON *obj, const char *prefix,
                        char *err, size_t errsize)
{
    const cJSON *item;
    cJSON_ArrayForEach(item, obj) {
        char path[128], what[160];
        snprintf(path, sizeof path, "%s%s%s", prefix, *prefix ? "." : "", item->string);
        const struct option *o = find_option(path);
        if (!o && is_section(path)) {
            if (!cJSON_IsObject(item)) {
                snprintf(err, errsize, "%s: expected an object", path);
                return -1;
            }
            if (parse_object(c, item, path, err, errsize))
                return -1;
            continue;
        }
        if (!o) {
            snprintf(err, errsize, "%s: unknown option", path);
            return -1;
        }
        if (set_option(c, o, item)) {
            snprintf(err, errsize, "%s: expected %s", path, expected(o, what, sizeof what));
            return -1;
        }
    }
    return 0;
}

static int check(const struct w3dc_config *c, char *err, size_t errsize)
{
    if (c->decode_jobs >= c->threads) {
        /* At least one pool thread stays free for file-system work. */
        snprintf(err, errsize, "decode_jobs: expected fewer than threads (%u)", c->threads);
        return -1;
    }
    return 0;
}

int w3dc_config_parse(struct w3dc_config *c, const char *json, size_t len,
                      char *err, size_t errsize)
{
    const char *end = NULL;
    cJSON *root = cJSON_ParseWithLengthOpts(json, len, &end, 0);
    if (!root) {
        snprintf(err, errsize, "not JSON (at byte %td)", end ? end - json : (ptrdiff_t)0);
        return -1;
    }
    int rc = -1;
    if (!cJSON_IsObject(root))
        snprintf(err, errsize, "(top level): expected an object");
    else
        rc = parse_object(c, root, "", err, errsize);
    cJSON_Delete(root);
    return rc ? rc : check(c, err, errsize);
}

static int load_file(struct w3dc_config *c, const char *path, char *err, size_t errsize)
{
    unsigned char *text;
    size_t n;
    const char *why;
    char msg[400];
    if (w3dc_file_read(path, 1 << 20, 0, &text, &n, NULL, &why) != 0) {
        snprintf(err, errsize, "%s: cannot read: %s (the limit is 1 MiB)", path, why);
        return -1;
    }
    int rc = w3dc_config_parse(c, (const char *)text, n, msg, sizeof msg);
    if (rc)
        snprintf(err, errsize, "%s: %s", path, msg);
    free(text);
    return rc;
}

int w3dc_config_load(struct w3dc_config *c, const struct w3dc_config_flags *flags,
                     char *err, size_t errsize)
{
    w3dc_config_defaults(c);
    if (flags->config && load_file(c, flags->config, err, errsize))
        return -1;
    const struct { const char *value; char *dst; size_t size; const char *flag; } strings[] = {
        {flags->listen, c->listen, sizeof c->listen, "--listen"},
        {flags->content, c->content, sizeof c->content, "--content"},
        {flags->cache, c->cache_dir, sizeof c->cache_dir, "--cache"},
    };
    for (size_t i = 0; i < sizeof strings / sizeof *strings; i++) {
        if (!strings[i].value)
            continue;
        if (strlen(strings[i].value) >= strings[i].size) {
            snprintf(err, errsize, "%s: too long", strings[i].flag);
            return -1;
        }
        memcpy(strings[i].dst, strings[i].value, strlen(strings[i].value) + 1);
    }
    if (flags->threads) {
        c->threads = flags->threads;
        if (c->decode_jobs >= c->threads)
            c->decode_jobs = c->threads - 1;
    }
    if (flags->log_level) {
        int found = 0;
        for (int i = 0; level_names[i]; i++)
            if (strcmp(level_names[i], flags->log_level) == 0)
                c->log_level = (enum w3dc_log_level)i, found = 1;
        if (!found) {
            snprintf(err, errsize, "--log-level: expected error, warn, info or debug");
            return -1;
        }
    }
    return check(c, err, errsize);
}

const char w3dc_config_usage[] =
    "usage: w3dc-server [--config FILE] [--listen ADDR:PORT|unix:PATH]\n"
    "                   [--content DIR] [--cache DIR] [--threads N]\n"
    "                   [--log-level error|warn|info|debug]\n"
    "Flags override the configuration file (docs/SERVER.md lists its options).\n";

int w3dc_config_parse_flags(struct w3dc_config_flags *f, int argc, char **argv,
                            char *err, size_t errsize)
{
    memset(f, 0, sizeof *f);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0)
            return 1;
        const char **dst = strcmp(a, "--config") == 0    ? &f->config
                           : strcmp(a, "--listen") == 0  ? &f->listen
                           : strcmp(a, "--content") == 0 ? &f->content
                           : strcmp(a, "--cache") == 0   ? &f->cache
                           : strcmp(a, "--log-level") == 0 ? &f->log_level
                                                           : NULL;
        int is_threads = strcmp(a, "--threads") == 0;
        if (!dst && !is_threads) {
            snprintf(err, errsize, "%s: unknown flag", a);
            return -1;
        }
        if (i + 1 >= argc) {
            snprintf(err, errsize, "%s: expected a value", a);
            return -1;
        }
        const char *v = argv[++i];
        if (dst) {
            *dst = v;
            continue;
        }
        char *end;
        unsigned long n = strtoul(v, &end, 10);
        if (*end || n < 2 || n > 128) {
            snprintf(err, errsize, "--threads: expected an integer in 2..128");
            return -1;
        }
        f->threads = (unsigned)n;
    }
    return 0;
}

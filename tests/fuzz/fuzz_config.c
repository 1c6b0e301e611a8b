/* Fuzz target of the server's configuration (server/config.h): the JSON
 * of config/w3dc.json and the command line flags.  The input is the JSON
 * text, then optionally a NUL byte and the flags, one per line.
 *
 * Properties:
 * - a refused configuration comes with a message;
 * - an accepted one holds every option in its documented range (the rest
 *   of the server relies on it: thread pool sizes, table sizes);
 * - parsing is idempotent: the same text applied over its own result
 *   changes nothing;
 * - flags that parse apply exactly as given (config file aside), or are
 *   refused with a message. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"

#define MAX_FLAGS 16

static int terminated(const char *s, size_t size)
{
    return memchr(s, 0, size) != NULL;
}

static void check_ranges(const struct w3dc_config *c)
{
    if (!terminated(c->listen, sizeof c->listen) || !terminated(c->content, sizeof c->content) ||
        !terminated(c->www, sizeof c->www) || !terminated(c->cache_dir, sizeof c->cache_dir) ||
        !terminated(c->access_log, sizeof c->access_log) ||
        !terminated(c->cache_control.raw, sizeof c->cache_control.raw) ||
        !terminated(c->cache_control.decoded, sizeof c->cache_control.decoded) ||
        !terminated(c->cache_control.api, sizeof c->cache_control.api) ||
        !terminated(c->cache_control.www, sizeof c->cache_control.www) ||
        !terminated(c->live.token, sizeof c->live.token))
        abort();
    if (c->threads < 2 || c->threads > 128 || c->decode_jobs < 1 || c->decode_jobs >= c->threads ||
        c->log_level > W3DC_LOG_DEBUG || c->policy.mode > W3DC_POLICY_SERVER)
        abort();
    if (c->limits.connections < 1 || c->limits.connections > 1000000 || c->limits.timeout_s < 1 ||
        c->limits.header_timeout_s < 1 ||
        c->limits.header_bytes < 1024 || c->limits.header_bytes > (1 << 20) ||
        c->limits.decode_vertices < 1 || c->limits.poster_max < 16 || c->limits.poster_max > 4096)
        abort();
    if (c->cors.norigins > W3DC_CONFIG_MAX_ORIGINS || c->nproxies > W3DC_CONFIG_MAX_PROXIES)
        abort();
    for (size_t i = 0; i < c->cors.norigins; i++)
        if (!terminated(c->cors.origins[i], sizeof c->cors.origins[i]))
            abort();
    for (size_t i = 0; i < c->nproxies; i++)
        if (!terminated(c->proxies[i], sizeof c->proxies[i]))
            abort();
    if (!(c->policy.weak_memory_gb >= 0 && c->policy.weak_memory_gb <= 1024))
        abort();
    if (c->live.streams < 1 || c->live.streams > 1024 || c->live.viewers < 1 ||
        c->live.frame_bytes < 5 || c->live.frame_bytes > (16u << 20) || c->live.fps < 1 ||
        c->live.window < 1 || c->live.idle_s < 1)
        abort();
}

static void check_json(const char *json, size_t len)
{
    static struct w3dc_config c, again;
    char err[256] = "";
    w3dc_config_defaults(&c);
    if (w3dc_config_parse(&c, json, len, err, sizeof err) != 0) {
        if (!err[0] || !terminated(err, sizeof err))
            abort();
        return;
    }
    check_ranges(&c);
    again = c;
    if (w3dc_config_parse(&again, json, len, err, sizeof err) != 0 || memcmp(&c, &again, sizeof c))
        abort();
}

static void check_flags(char *text)
{
    char *argv[MAX_FLAGS + 2] = {"w3dc-server"};
    int argc = 1;
    for (char *line = text; line && argc <= MAX_FLAGS; argc++) {
        argv[argc] = line;
        if ((line = strchr(line, '\n')))
            *line++ = '\0';
    }
    struct w3dc_config_flags f;
    static struct w3dc_config c;
    char err[256] = "";
    int rc = w3dc_config_parse_flags(&f, argc, argv, err, sizeof err);
    if (rc < -1 || rc > 1 || (rc == -1 && !err[0]))
        abort();
    if (rc != 0)
        return;
    f.config = NULL;  /* no file reads while fuzzing */
    if (w3dc_config_load(&c, &f, err, sizeof err) != 0) {
        if (!err[0])
            abort();
        return;
    }
    check_ranges(&c);
    if ((f.listen && strcmp(c.listen, f.listen)) || (f.content && strcmp(c.content, f.content)) ||
        (f.cache && strcmp(c.cache_dir, f.cache)) || (f.threads && c.threads != f.threads))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    size_t json_len = strlen(text);
    check_json(text, json_len);
    if (json_len < size)
        check_flags(text + json_len + 1);
    free(text);
    return 0;
}

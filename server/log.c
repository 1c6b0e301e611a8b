#include "log.h"

#include <inttypes.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

/* Atomic: pool threads log (poster warnings) while a reload may set it. */
static atomic_int threshold = W3DC_LOG_INFO;
static FILE *access_file;

void w3dc_log_set_level(enum w3dc_log_level level)
{
    atomic_store(&threshold, (int)level);
}

void w3dc_log(enum w3dc_log_level level, const char *fmt, ...)
{
    static const char *const names[] = {"error", "warn", "info", "debug"};
    if ((int)level > atomic_load(&threshold))
        return;
    char stamp[32];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", &tm);
    char line[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    fprintf(stderr, "%s w3dc-server %s: %s\n", stamp, names[level], line);
}

void w3dc_access_close(void)
{
    if (access_file && access_file != stdout)
        fclose(access_file);
    access_file = NULL;
}

int w3dc_access_open(const char *path)
{
    w3dc_access_close();
    if (!*path)
        return 0;
    access_file = strcmp(path, "-") == 0 ? stdout : fopen(path, "a");
    if (!access_file)
        return -1;
    setvbuf(access_file, NULL, _IOLBF, 0);
    return 0;
}

/* A field from the client: '"', '\\', spaces and controls escaped as
 * nginx does (\xHH), so that a field can neither end its quotes nor add a
 * line or a field.  Spaces are kept inside quotes only. */
static void escaped(FILE *f, const char *s, int keep_spaces)
{
    for (; s && *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\' || c < 0x20 || c >= 0x7f || (c == ' ' && !keep_spaces))
            fprintf(f, "\\x%02X", c);
        else
            fputc(c, f);
    }
}

static void quoted(FILE *f, const char *s)
{
    fputc('"', f);
    escaped(f, s, 1);
    fputc('"', f);
}

int w3dc_access_enabled(void)
{
    return access_file != NULL;
}

void w3dc_access_write(const struct w3dc_access *a)
{
    if (!access_file)
        return;
    char stamp[40];
    time_t now = time(NULL);
    struct tm tm;
    gmtime_r(&now, &tm);
    strftime(stamp, sizeof stamp, "%d/%b/%Y:%H:%M:%S +0000", &tm);
    /* The address may come from a trusted proxy's X-Forwarded-For: text. */
    escaped(access_file, a->addr, 0);
    fprintf(access_file, " - - [%s] ", stamp);
    char request[1200];
    snprintf(request, sizeof request, "%s %s %s", a->method, a->target, a->version);
    quoted(access_file, request);
    fprintf(access_file, " %d %" PRIu64 " ", a->status, a->bytes);
    quoted(access_file, a->referer ? a->referer : "-");
    fputc(' ', access_file);
    quoted(access_file, a->agent ? a->agent : "-");
    fprintf(access_file, " %.3f\n", a->seconds);
}

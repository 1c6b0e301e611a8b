/* Logs: errors and notices to stderr (with a level), and the access log,
 * one line per request in nginx's combined format plus the request time:
 *
 *   ADDR - - [14/Dec/2026:05:00:00 +0000] "GET /x HTTP/1.1" 200 123 "REF" "UA" 0.001
 *
 * w3dc_log is safe on any thread (one fprintf per line); the access log is
 * loop thread only (line-buffered stdio). */
#ifndef W3DC_LOG_H
#define W3DC_LOG_H

#include <stdint.h>

#include "config.h"

void w3dc_log_set_level(enum w3dc_log_level level);
void w3dc_log(enum w3dc_log_level level, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* Opens the access log: "-" = stdout, "" = none, else a file appended to.
 * Returns 0 or -1 (errno).  Reopening (SIGHUP) closes the previous file. */
int w3dc_access_open(const char *path);
void w3dc_access_close(void);

struct w3dc_access {
    const char *addr, *method, *target, *version, *referer, *agent;
    int status;
    uint64_t bytes;
    double seconds;
};
void w3dc_access_write(const struct w3dc_access *a);
/* True when an access log is open: without one, a request's line need not
 * be gathered. */
int w3dc_access_enabled(void);

#endif

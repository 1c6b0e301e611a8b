/* Counters for /metrics, rendered as Prometheus text (exposition format
 * 0.0.4).  Loop thread only: workers report through their job's done
 * callback. */
#ifndef W3DC_METRICS_H
#define W3DC_METRICS_H

#include <stddef.h>
#include <stdint.h>

#include "buf.h"
#include "cache.h"

#define W3DC_METRICS_MAX_SERIES 128
#define W3DC_METRICS_BUCKETS 6

struct w3dc_metrics {
    struct { const char *route; int status; uint64_t count; } requests[W3DC_METRICS_MAX_SERIES];
    size_t nrequests;
    uint64_t bytes_out;
    uint64_t decode_jobs, decode_failures;
    double decode_seconds;
    uint64_t decode_buckets[W3DC_METRICS_BUCKETS]; /* cumulative counts at bounds */
    uint64_t disk_hits, disk_writes;
    uint64_t streamed;  /* decoded responses sent while their job made them */
    int64_t connections;
    uint64_t header_timeouts;  /* connections closed by limits.header_timeout_s */
    /* More series that another module keeps (the live streams, live.h):
     * extra writes them to out[0..size) and returns the length they need,
     * like snprintf.  NULL: none. */
    size_t (*extra)(const void *arg, char *out, size_t size);
    const void *extra_arg;
};

/* Counts one request of route (a static string) answered with status. */
void w3dc_metrics_request(struct w3dc_metrics *m, const char *route, int status,
                          uint64_t bytes_out);
/* Counts one finished decode or poster job. */
void w3dc_metrics_job(struct w3dc_metrics *m, double seconds, int failed);
/* The text of /metrics, with the memory cache's figures; NULL if out of
 * memory. */
struct w3dc_buf *w3dc_metrics_render(const struct w3dc_metrics *m,
                                     const struct w3dc_cache_stats *cache,
                                     size_t objects, size_t invalid);

#endif

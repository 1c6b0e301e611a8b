#include "metrics.h"

#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Upper bounds of the decode-duration buckets, in seconds. */
static const double bucket_bounds[W3DC_METRICS_BUCKETS] = {0.005, 0.025, 0.1, 0.5, 2.5, 10};

void w3dc_metrics_request(struct w3dc_metrics *m, const char *route, int status,
                          uint64_t bytes_out)
{
    m->bytes_out += bytes_out;
    for (size_t i = 0; i < m->nrequests; i++)
        if (m->requests[i].route == route && m->requests[i].status == status) {
            m->requests[i].count++;
            return;
        }
    /* Routes and statuses are few; the table never fills in practice, and
     * if it does the last series absorbs the rest rather than grow. */
    size_t i = m->nrequests < W3DC_METRICS_MAX_SERIES ? m->nrequests++ : W3DC_METRICS_MAX_SERIES - 1;
    m->requests[i].route = route;
    m->requests[i].status = status;
    m->requests[i].count++;
}

void w3dc_metrics_job(struct w3dc_metrics *m, double seconds, int failed)
{
    m->decode_jobs++;
    m->decode_failures += failed != 0;
    m->decode_seconds += seconds;
    for (int i = 0; i < W3DC_METRICS_BUCKETS; i++)
        if (seconds <= bucket_bounds[i])
            m->decode_buckets[i]++;
}

struct out {
    char *p;
    size_t n, cap;
    int failed;
};

static void emit(struct out *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void emit(struct out *o, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int k = o->failed ? 0 : vsnprintf(o->p + o->n, o->cap - o->n, fmt, ap);
        va_end(ap);
        if (o->failed || k < 0)
            return;
        if ((size_t)k < o->cap - o->n) {
            o->n += (size_t)k;
            return;
        }
        char *grown = realloc(o->p, o->cap * 2 + (size_t)k);
        if (!grown) {
            o->failed = 1;
            return;
        }
        o->p = grown;
        o->cap = o->cap * 2 + (size_t)k;
    }
}

struct w3dc_buf *w3dc_metrics_render(const struct w3dc_metrics *m,
                                     const struct w3dc_cache_stats *c,
                                     size_t objects, size_t invalid)
{
    struct out o = {malloc(4096), 0, 4096, 0};
    if (!o.p)
        return NULL;
    emit(&o, "# HELP w3dc_requests_total Requests answered, by route and status.\n"
             "# TYPE w3dc_requests_total counter\n");
    for (size_t i = 0; i < m->nrequests; i++)
        emit(&o, "w3dc_requests_total{route=\"%s\",status=\"%d\"} %" PRIu64 "\n",
             m->requests[i].route, m->requests[i].status, m->requests[i].count);
    emit(&o, "# HELP w3dc_response_bytes_total Body bytes sent.\n"
             "# TYPE w3dc_response_bytes_total counter\n"
             "w3dc_response_bytes_total %" PRIu64 "\n", m->bytes_out);
    emit(&o, "# HELP w3dc_connections Open client connections.\n"
             "# TYPE w3dc_connections gauge\nw3dc_connections %" PRId64 "\n", m->connections);
    emit(&o, "# HELP w3dc_header_timeouts_total Connections closed for not sending a request's "
             "headers in time.\n"
             "# TYPE w3dc_header_timeouts_total counter\nw3dc_header_timeouts_total %" PRIu64 "\n",
         m->header_timeouts);
    emit(&o, "# HELP w3dc_decode_seconds Decode and poster jobs and their duration.\n"
             "# TYPE w3dc_decode_seconds histogram\n");
    for (int i = 0; i < W3DC_METRICS_BUCKETS; i++)
        emit(&o, "w3dc_decode_seconds_bucket{le=\"%g\"} %" PRIu64 "\n", bucket_bounds[i],
             m->decode_buckets[i]);
    emit(&o, "w3dc_decode_seconds_bucket{le=\"+Inf\"} %" PRIu64 "\n"
             "w3dc_decode_seconds_sum %.6f\nw3dc_decode_seconds_count %" PRIu64 "\n",
         m->decode_jobs, m->decode_seconds, m->decode_jobs);
    emit(&o, "# HELP w3dc_streamed_responses_total Decoded forms sent while their job was "
             "still making them.\n"
             "# TYPE w3dc_streamed_responses_total counter\n"
             "w3dc_streamed_responses_total %" PRIu64 "\n", m->streamed);
    emit(&o, "# HELP w3dc_decode_failures_total Jobs that refused their input.\n"
             "# TYPE w3dc_decode_failures_total counter\n"
             "w3dc_decode_failures_total %" PRIu64 "\n", m->decode_failures);
    emit(&o, "# HELP w3dc_cache_hits_total Memory cache hits.\n"
             "# TYPE w3dc_cache_hits_total counter\nw3dc_cache_hits_total %" PRIu64 "\n"
             "# HELP w3dc_cache_misses_total Memory cache misses.\n"
             "# TYPE w3dc_cache_misses_total counter\nw3dc_cache_misses_total %" PRIu64 "\n"
             "# HELP w3dc_cache_evictions_total Memory cache evictions.\n"
             "# TYPE w3dc_cache_evictions_total counter\nw3dc_cache_evictions_total %" PRIu64 "\n"
             "# HELP w3dc_cache_bytes Bytes held by the memory cache.\n"
             "# TYPE w3dc_cache_bytes gauge\nw3dc_cache_bytes %" PRIu64 "\n"
             "# HELP w3dc_cache_entries Entries of the memory cache.\n"
             "# TYPE w3dc_cache_entries gauge\nw3dc_cache_entries %" PRIu64 "\n",
         c->hits, c->misses, c->evictions, c->bytes, c->entries);
    emit(&o, "# HELP w3dc_disk_cache_hits_total Decoded forms read from the disk cache.\n"
             "# TYPE w3dc_disk_cache_hits_total counter\nw3dc_disk_cache_hits_total %" PRIu64 "\n"
             "# HELP w3dc_disk_cache_writes_total Decoded forms written to the disk cache.\n"
             "# TYPE w3dc_disk_cache_writes_total counter\nw3dc_disk_cache_writes_total %" PRIu64 "\n",
         m->disk_hits, m->disk_writes);
    emit(&o, "# HELP w3dc_objects Valid packages in the catalog.\n"
             "# TYPE w3dc_objects gauge\nw3dc_objects %zu\n"
             "# HELP w3dc_invalid_objects Packages left out of the catalog.\n"
             "# TYPE w3dc_invalid_objects gauge\nw3dc_invalid_objects %zu\n",
         objects, invalid);
    char extra[4096];
    if (m->extra && m->extra(m->extra_arg, extra, sizeof extra) < sizeof extra)
        emit(&o, "%s", extra);
    struct w3dc_buf *b = o.failed ? NULL : w3dc_buf_copy(o.p, o.n);
    free(o.p);
    return b;
}

/* Live streams shared by every instance through Redis (live.redis,
 * docs/SERVER.md "Live streams on several instances"): the one place that
 * speaks to Redis, for live.c, which keeps its per-instance mirror of each
 * stream (window, viewers, recording) and is unchanged without Redis.
 *
 * What Redis holds (PREFIX = "w3dc:live:", NAME = "{id}/{clip}"):
 *   w3dc:live             hash NAME -> generation: the streams being published
 *   w3dc:live:gen         counter of generations (a stream started again is new)
 *   PREFIX NAME:G:header  the BBA header of generation G
 *   PREFIX NAME:G         a Redis Stream: entries {f: frame} and last {e: ""},
 *                         trimmed with MAXLEN ~ window
 *   PREFIX NAME:lease     G, expiring idle_s after the publisher's last request
 *   PREFIX NAME:rate:S    frames taken in second S (Redis's clock), per stream
 * Every change is one Lua script, atomic across instances: starting a stream
 * (HSETNX-like: only one instance takes a header, and that instance alone
 * writes the recording: the hash field is its lock), adding frames (the
 * per-stream rate limit, XADD, the lease), ending it.
 *
 * Two connections: a synchronous one for the short commands of publishers
 * and the once-a-second tick (a timeout of W3DC_LIVEREDIS_TIMEOUT_MS bounds
 * each; Redis is local or near), and one asynchronous one on the libuv loop
 * (hiredis/adapters/libuv.h) with a single blocking XREAD for all the
 * streams this instance mirrors, whatever their number of viewers, whose
 * entries go to hooks.entry.  A lost connection calls hooks.lost once, and
 * later calls reconnect, at most once a second.  Loop thread only. */
#ifndef W3DC_LIVE_REDIS_H
#define W3DC_LIVE_REDIS_H

#include <stddef.h>
#include <stdint.h>

struct uv_loop_s;
struct w3dc_liveredis;

#define W3DC_LIVEREDIS_TIMEOUT_MS 250
#define W3DC_LIVEREDIS_ID_MAX 48  /* "ms-seq" of a stream entry, with its NUL */

/* Results besides >= 0. */
#define W3DC_LIVEREDIS_DOWN (-1)    /* Redis cannot be reached */
#define W3DC_LIVEREDIS_EXISTS (-2)  /* start: the stream is live already */
#define W3DC_LIVEREDIS_FULL (-3)    /* start: live.streams streams are live */
#define W3DC_LIVEREDIS_ENDED (-4)   /* add: the generation is no longer live */
#define W3DC_LIVEREDIS_RATE (-5)    /* add: over fps frames in this second */

/* One entry of a stream: a frame (end = 0) or its end. */
struct w3dc_liveredis_entry {
    const char *id;
    int end;
    const unsigned char *data;
    size_t size;
};

struct w3dc_liveredis_hooks {
    /* An entry the reader got, of the stream of key skey (stream_key). */
    void (*entry)(void *arg, const char *skey, const struct w3dc_liveredis_entry *e);
    /* The streams to read: calls add(ctx, skey, after) for each, after =
     * the id of the last entry it has. */
    void (*streams)(void *arg, void (*add)(void *ctx, const char *skey, const char *after),
                    void *ctx);
    /* The connection to Redis was lost. */
    void (*lost)(void *arg);
    void *arg;
};

/* A client of url ("redis://HOST:PORT[/DB]" or "unix:PATH"), authenticated
 * with password when it is not empty.  It connects now and says so in the
 * log; Redis down is no error (it reconnects later).  NULL with a message
 * in err when url is not one of those or memory is out. */
struct w3dc_liveredis *w3dc_liveredis_new(struct uv_loop_s *loop, const char *url,
                                          const char *password,
                                          const struct w3dc_liveredis_hooks *hooks, char *err,
                                          size_t errsize);
/* Disconnects (its libuv handle closes with the loop's next turn). */
void w3dc_liveredis_free(struct w3dc_liveredis *rd);
/* 1 when both connections are up; reconnects what is down, at most once a
 * second. */
int w3dc_liveredis_ready(struct w3dc_liveredis *rd);
/* The set of streams to read changed (hooks.streams): the reader's XREAD
 * is interrupted and sent again. */
void w3dc_liveredis_wake(struct w3dc_liveredis *rd);

/* The stream key of NAME's generation gen. */
void w3dc_liveredis_stream_key(char *out, size_t size, const char *name, uint64_t gen);

/* The live generation of NAME into *gen: 1, or 0 when it is not live. */
int w3dc_liveredis_gen(struct w3dc_liveredis *rd, const char *name, uint64_t *gen);
/* Starts NAME with header (its lease idle_s): its generation (> 0), or
 * EXISTS, FULL (max_streams live) or DOWN. */
int64_t w3dc_liveredis_start(struct w3dc_liveredis *rd, const char *name,
                             const unsigned char *header, size_t size, unsigned idle_s,
                             unsigned max_streams);
/* The header of NAME's generation gen into *header (malloc'd): 0, ENDED
 * (no such generation) or DOWN. */
int w3dc_liveredis_header(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                          unsigned char **header, size_t *size);
/* The entries of NAME's generation gen after id after ("0-0": all that the
 * window kept), each to each(arg, skey, entry), as the reader gives them.
 * 0 or DOWN. */
int w3dc_liveredis_entries(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                           const char *after,
                           void (*each)(void *arg, const char *skey,
                                        const struct w3dc_liveredis_entry *e),
                           void *arg);
/* Appends n frames to gen, renews the lease, counts them in the stream's
 * rate of this second: their ids into ids, and 0; or ENDED, RATE (nothing
 * taken; the lease is renewed) or DOWN. */
int w3dc_liveredis_add(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                       const unsigned char *const *frames, const size_t *sizes, unsigned n,
                       unsigned window, unsigned idle_s, unsigned fps,
                       char (*ids)[W3DC_LIVEREDIS_ID_MAX]);
/* Renews gen's lease (a publisher's request that was refused). */
void w3dc_liveredis_renew(struct w3dc_liveredis *rd, const char *name, uint64_t gen,
                          unsigned idle_s);
/* Ends gen (its last entry, the end, wakes every instance's readers): 1, or
 * 0 when it was not live, or DOWN. */
int w3dc_liveredis_end(struct w3dc_liveredis *rd, const char *name, uint64_t gen);
/* Once a second: ends the streams whose lease expired, then calls
 * each(arg, name, gen, expired) for each stream live or just expired.
 * 0 or DOWN. */
int w3dc_liveredis_tick(struct w3dc_liveredis *rd,
                        void (*each)(void *arg, const char *name, uint64_t gen, int expired),
                        void *arg);

#endif

/* Live bone animation over HTTP (docs/HTTP.md "Streaming"): a publisher
 * POSTs a W3DC-BBA v1 header, then frames, to /live/{id}/{clip}; viewers
 * GET the same path and receive one long chunked response: the header, the
 * frames from the latest I-frame on (BBA.md §5.4: an I-frame is a random
 * access point), then every new frame as it arrives.  DELETE ends the
 * stream: viewers' responses end, and the frames become the file
 * {record_dir}/{id}/{clip}-live.bba (live.record_dir, never the content
 * folder: written in {record_dir}/{id}/.tmp/, renamed at the end; at most
 * live.record_bytes, past which it stops with a log line).
 *
 * Fan-out: a frame is stored once, reference counted, in a window of the
 * last `window` frames per stream; every viewer holds a position in it.  A
 * viewer whose next frame left the window (it reads too slowly) skips to
 * the latest I-frame, so no per-viewer buffer grows.
 *
 * The routes /live/ and /live/{id}/{clip} of the site's table (site.c)
 * call in here with a parsed request and fill a reply: a viewer's reply
 * is produced (stream.h) of unknown length, and a viewer that has sent all
 * there is waits through a w3dc_waiter, as a request waits for a job.  No
 * socket code.  Loop thread only.  Safe on untrusted input: a publisher's
 * token is checked before its body is read, every body is bounded and
 * every header and frame goes through the bba decoder before it is
 * stored. */
#ifndef W3DC_LIVE_H
#define W3DC_LIVE_H

#include <stddef.h>
#include <stdint.h>

#include "config.h"
#include "http.h"

struct w3dc_live;

struct uv_loop_s;

/* A live service writing recordings under cfg->live.record_dir (packages
 * are cfg->content's folders), with cfg->live's
 * token and limits.  An empty token = publishing is off (POST/DELETE
 * answer 403).  With cfg->live.redis, streams are shared by every
 * instance through Redis on loop (live_redis.h): any instance takes any
 * publisher's request and serves any viewer, each keeping a mirror of
 * every stream (the window, its viewers); the instance that took a
 * stream's header records it.  Redis down is no error: live requests
 * answer 503 until it is back.  NULL with a message in err when memory is
 * out or live.redis is not a Redis address. */
struct w3dc_live *w3dc_live_new(const struct w3dc_config *cfg, struct uv_loop_s *loop, char *err,
                                size_t errsize);
/* 0 when live streams are shared through Redis and Redis cannot be
 * reached (/healthz says so), else 1. */
int w3dc_live_available(struct w3dc_live *lv);
/* A reloaded configuration (SIGHUP): its token applies from now on; the
 * limits stay those of the start (streams and their windows are sized). */
void w3dc_live_configure(struct w3dc_live *lv, const struct w3dc_config *cfg);
/* Ends every stream (as DELETE does) so that no viewer stays suspended:
 * call before the loop stops its HTTP daemon. */
void w3dc_live_stop(struct w3dc_live *lv);
/* Frees the service; no viewer may be left (their replies are gone). */
void w3dc_live_free(struct w3dc_live *lv);

/* GET /live/: the streams being published, as JSON. */
enum w3dc_outcome w3dc_live_list(struct w3dc_live *lv, struct w3dc_reply *r);
/* /live/{id}/{clip}, rest = "{id}/{clip}": GET or HEAD views it, POST
 * publishes (the header first, then frames), DELETE ends it (the site has
 * checked the method).  A POST's first call, with only the headers in
 * (req->body_read = 0), checks the token and answers W3DC_BODY with the
 * body's limit; the second has the body. */
enum w3dc_outcome w3dc_live_stream(struct w3dc_live *lv, struct w3dc_request *req,
                                   const char *rest, struct w3dc_reply *r);

/* Calls each(arg, clip) for every live stream of object id (none when id
 * is NULL); returns how many streams have started and ended so far, which
 * changes whenever the set of live streams does (w3dc_site_set_live). */
uint64_t w3dc_live_clips(const struct w3dc_live *lv, const char *id,
                         void (*each)(void *arg, const char *clip), void *arg);

/* Ends, as DELETE does, every stream whose publisher has sent no request
 * for idle_s seconds (it went away: its connection dropped, or it hangs):
 * viewers get the end of their responses, the recording its place.  Call
 * about once a second. */
void w3dc_live_expire(struct w3dc_live *lv);

/* Appends the live series (Prometheus text) to out; returns the length it
 * needs, like snprintf. */
size_t w3dc_live_metrics(const struct w3dc_live *lv, char *out, size_t size);

#endif

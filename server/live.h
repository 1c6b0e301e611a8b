/* Live bone animation over HTTP (docs/HTTP.md "Streaming"): a publisher
 * POSTs a W3DC-BBA v1 header, then frames, to /live/{id}/{clip}; viewers
 * GET the same path and receive one long chunked response: the header, the
 * frames from the latest I-frame on (BBA.md §5.4: an I-frame is a random
 * access point), then every new frame as it arrives.  DELETE ends the
 * stream: viewers' responses end, and the frames become the file
 * {content}/{id}/{clip}-live.bba (temp file + rename).
 *
 * Fan-out: a frame is stored once, reference counted, in a window of the
 * last `window` frames per stream; every viewer holds a position in it.  A
 * viewer whose next frame left the window (it reads too slowly) skips to
 * the latest I-frame, so no per-viewer buffer grows.
 *
 * This module speaks libmicrohttpd (it creates the callback responses and
 * suspends and resumes the viewers' connections) but not libuv: loop.c
 * gives it the connections and a `kick` that makes the loop run MHD soon.
 * Loop thread only.  Safe on untrusted input: every body is bounded and
 * every header and frame goes through the bba decoder before it is
 * stored. */
#ifndef W3DC_LIVE_H
#define W3DC_LIVE_H

#include <stddef.h>
#include <stdint.h>
#include <microhttpd.h>

struct w3dc_live_limits {
    unsigned streams;      /* live streams at a time */
    unsigned viewers;      /* viewers per stream */
    uint32_t frame_bytes;  /* one frame (4 + frameSize) */
    size_t body_bytes;     /* one POST body (one or more whole frames) */
    unsigned fps;          /* frames accepted per stream per second */
    unsigned window;       /* frames kept per stream for viewers */
    unsigned idle_s;       /* a publisher silent this long has gone: its stream ends */
};
/* 16 streams, 1000 viewers each, 256 KiB frames (a raw frame of 1024
 * bones is < 70 KiB, bba.h), 1 MiB bodies, 240 frames/s, 256 frames,
 * 10 s of silence. */
#define W3DC_LIVE_LIMITS_DEFAULT { 16, 1000, 256u << 10, 1u << 20, 240, 256, 10 }

/* Overrides limits from the environment: W3DC_LIVE_VIEWERS, _FPS,
 * _FRAME_BYTES, _WINDOW, _IDLE (positive integers; others are ignored). */
void w3dc_live_limits_from_env(struct w3dc_live_limits *l);

struct w3dc_live;
struct w3dc_live_call;  /* the state of one /live/ request */

/* A live service writing recordings under content.  token NULL or "" =
 * publishing is off (POST/DELETE answer 403).  kick(arg) is called when
 * suspended connections were resumed.  NULL when memory is out. */
struct w3dc_live *w3dc_live_new(const char *content, const char *token,
                                const struct w3dc_live_limits *limits,
                                void (*kick)(void *), void *arg);
/* Ends every stream (as DELETE does) so that no viewer stays suspended:
 * call before MHD_stop_daemon. */
void w3dc_live_stop(struct w3dc_live *lv);
/* Frees the service; MHD must be stopped (no viewer left). */
void w3dc_live_free(struct w3dc_live *lv);

/* True for the paths this module answers ("/live/..."). */
int w3dc_live_owns(const char *target);
/* The access handler for a /live/ target: the same contract as
 * libmicrohttpd's (called once with the headers, once per body chunk, once
 * at the end); *call is the request's state (NULL at first, freed with
 * w3dc_live_call_free), *status the status answered (for the log). */
enum MHD_Result w3dc_live_request(struct w3dc_live *lv, struct MHD_Connection *conn,
                                  const char *method, const char *target,
                                  const char *upload_data, size_t *upload_size,
                                  struct w3dc_live_call **call, int *status);
void w3dc_live_call_free(struct w3dc_live_call *call);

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

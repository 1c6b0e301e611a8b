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

#include "config.h"

struct w3dc_live;
struct w3dc_live_call;  /* the state of one /live/ request */

/* A live service writing recordings under cfg->content, with cfg->live's
 * token and limits.  An empty token = publishing is off (POST/DELETE
 * answer 403).  kick(arg) is called when suspended connections were
 * resumed.  NULL when memory is out. */
struct w3dc_live *w3dc_live_new(const struct w3dc_config *cfg, void (*kick)(void *), void *arg);
/* A reloaded configuration (SIGHUP): its token applies from now on; the
 * limits stay those of the start (streams and their windows are sized). */
void w3dc_live_configure(struct w3dc_live *lv, const struct w3dc_config *cfg);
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

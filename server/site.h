/* The site: the route table, the one dispatch function and the handlers,
 * with what they share (configuration, catalog, caches, jobs, metrics).
 *
 * Dispatch goes parse → look up → handle → common headers, with a single
 * exit (lwan's process_request); each handler returns an HTTP status.  A
 * handler that needs slow work (a decode) registers the caller's waiter
 * with a job and returns W3DC_PENDING: the caller suspends the connection,
 * and when the waiter wakes it dispatches the same request again, which
 * then finds the result.  A request waits for one job at a time, so a
 * waiter is woken at most once per suspension.
 *
 * No socket code and no libmicrohttpd here (loop.c does that); the site
 * runs on the loop thread only. */
#ifndef W3DC_SITE_H
#define W3DC_SITE_H

#include <stddef.h>
#include <stdint.h>

#include "config.h"
#include "http.h"
#include "jobs.h"
#include "metrics.h"

#define W3DC_PENDING (-1) /* not an HTTP status */

struct uv_loop_s;
struct w3dc_site;

/* A site serving cfg (copied), with its catalog built; NULL with a message
 * in err when the content folder cannot be read or memory is out. */
struct w3dc_site *w3dc_site_new(const struct w3dc_config *cfg, struct uv_loop_s *loop,
                                char *err, size_t errsize);
/* Frees the site; no job may be pending (w3dc_site_busy). */
void w3dc_site_free(struct w3dc_site *s);
/* Takes a new configuration (SIGHUP) and rebuilds the catalog.  The
 * listen address and the thread count take effect on restart only. */
int w3dc_site_configure(struct w3dc_site *s, const struct w3dc_config *cfg, char *err,
                        size_t errsize);
/* Rebuilds the catalog from the content folder (a file changed); caches
 * of files that changed or went away are dropped. */
int w3dc_site_rescan(struct w3dc_site *s, char *err, size_t errsize);
/* The folders to watch for changes (valid until the next rescan). */
char *const *w3dc_site_folders(const struct w3dc_site *s, size_t *count);
const struct w3dc_config *w3dc_site_config(const struct w3dc_site *s);
struct w3dc_metrics *w3dc_site_metrics(struct w3dc_site *s);
/* Jobs queued or running. */
size_t w3dc_site_busy(const struct w3dc_site *s);
/* Looks at the running jobs' progress (a stream that has more to send
 * wakes its readers); the caller polls while jobs are pending.  Returns
 * w3dc_site_busy. */
size_t w3dc_site_poll(struct w3dc_site *s);
/* The live clips the catalog and the manifests list (live.h):
 * clips(live, id, each, arg) calls each(arg, clip) for every live stream
 * of object id (none when id is NULL) and returns a count that changes
 * whenever a stream starts or ends. */
typedef uint64_t (*w3dc_site_live_clips)(const void *live, const char *id,
                                         void (*each)(void *arg, const char *clip), void *arg);
void w3dc_site_set_live(struct w3dc_site *s, w3dc_site_live_clips clips, const void *live);

/* Per-request state that the site keeps between two dispatches of one
 * request; zero it before the first dispatch, release it when the request
 * is done. */
struct w3dc_request_state {
    void *held;          /* the job outcome this request waited for */
    const char *route;   /* the route's name, for metrics and logs */
};

/* Answers req (its method and headers filled, target the raw request
 * target) into r: returns the status, or W3DC_PENDING after registering
 * waiter with a job. */
int w3dc_site_dispatch(struct w3dc_site *s, struct w3dc_request *req, const char *target,
                       struct w3dc_request_state *state, struct w3dc_reply *r,
                       const struct w3dc_waiter *waiter);
void w3dc_site_release(struct w3dc_site *s, struct w3dc_request_state *state);

#endif

/* The site: the route table, the one dispatch function and the handlers,
 * with what they share (configuration, catalog, caches, jobs, live
 * streams, metrics).
 *
 * Dispatch goes parse → look up → handle → common headers, with a single
 * exit (lwan's process_request); each handler returns a w3dc_outcome
 * (http.h).  A handler that needs slow work (a decode) registers the
 * caller's waiter with a job and returns W3DC_PENDING: the caller suspends
 * the connection, and when the waiter wakes it dispatches the same request
 * again, which then finds the result.  A request waits for one job at a
 * time, so a waiter is woken at most once per suspension.
 *
 * Bodies: the caller dispatches a POST as soon as its headers are in
 * (req->body_read = 0); its route answers, or says W3DC_BODY with the most
 * it takes (req->body_limit), and the caller dispatches it again with the
 * body read.  Every other request is dispatched once it is whole (its body,
 * if any, dropped).
 *
 * No socket code and no HTTP library here (loop.c does that); the site
 * runs on the loop thread only. */
#ifndef W3DC_SITE_H
#define W3DC_SITE_H

#include <stddef.h>
#include <stdint.h>

#include "config.h"
#include "http.h"
#include "jobs.h"
#include "metrics.h"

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
/* Ends the live streams, so that no viewer's reply waits any more (the
 * loop stops; call before the HTTP daemon is stopped). */
void w3dc_site_stop(struct w3dc_site *s);
/* Once a second: ends the live streams whose publisher went silent. */
void w3dc_site_tick(struct w3dc_site *s);

/* Per-request state that the site keeps between two dispatches of one
 * request; zero it before the first dispatch, release it when the request
 * is done. */
struct w3dc_request_state {
    void *held;          /* the job outcome this request waited for */
    const char *route;   /* the route's name, for metrics and logs */
};

/* Answers req (its method and headers filled, target the raw request
 * target) into r: W3DC_DONE (the reply is r), W3DC_PENDING after
 * registering waiter with a job, or W3DC_BODY (the request's body is
 * wanted, at most req->body_limit bytes: 0 = read and drop it). */
enum w3dc_outcome w3dc_site_dispatch(struct w3dc_site *s, struct w3dc_request *req,
                                     const char *target, struct w3dc_request_state *state,
                                     struct w3dc_reply *r, const struct w3dc_waiter *waiter);
void w3dc_site_release(struct w3dc_site *s, struct w3dc_request_state *state);
/* A request that waits (W3DC_PENDING) went away: 1 when it waited for a
 * job and no longer does (its waiter, arg waiter_arg, is gone and will not
 * be woken), 0 when something else may still wake it. */
int w3dc_site_leave(struct w3dc_site *s, struct w3dc_request_state *state, void *waiter_arg);

#endif

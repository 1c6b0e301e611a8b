/* Representations: what the server makes from the catalog's files and
 * keeps.  It owns the decode and poster jobs (jobs.h, on the pool), the
 * memory cache and the disk cache (cache.h), the decoded sizes it has seen
 * (so that manifests and the catalog give exact sizes after a form left
 * the memory cache; the last 4096 forms made, oldest out first) and the failures it remembers (so that a corrupt
 * stream is not decoded again for every request).
 *
 * A form is looked up by key (its content hash and variant): found in the
 * memory cache, being made by a job (which a request joins, and may send
 * while it is made: a stream), or made by a new job.  A request holds the
 * outcome of the job it waited for in its `held` slot (w3dc_request_state),
 * so that it finds the result when it is dispatched again even when the
 * memory cache could not keep it.
 *
 * Loop thread only; the jobs' work runs on the pool and touches nothing
 * shared. */
#ifndef W3DC_FORMS_H
#define W3DC_FORMS_H

#include <stddef.h>
#include <stdint.h>

#include "cache.h"
#include "catalog.h"
#include "config.h"
#include "http.h"
#include "metrics.h"
#include "poster.h"

#define W3DC_FORM_KEY_MAX 80  /* 16 hex digits, '-', a variant */

struct uv_loop_s;
struct w3dc_forms;

/* Representations made with cfg (the caller's: it must outlive them, and
 * may change before w3dc_forms_configure), counted in m; NULL when memory
 * is out. */
struct w3dc_forms *w3dc_forms_new(const struct w3dc_config *cfg, struct uv_loop_s *loop,
                                  struct w3dc_metrics *m);
/* Frees them; no job may be pending (w3dc_forms_busy). */
void w3dc_forms_free(struct w3dc_forms *f);
/* cfg changed (SIGHUP): a new memory cache of its size; -1 when memory is
 * out (then the old one stays). */
int w3dc_forms_configure(struct w3dc_forms *f);
/* A file of this content hash changed or went away: its cached forms go. */
void w3dc_forms_drop(struct w3dc_forms *f, uint64_t hash);
/* The catalog was rebuilt: the remembered failures are forgotten. */
void w3dc_forms_forget_failures(struct w3dc_forms *f);
/* Jobs queued or running. */
size_t w3dc_forms_busy(const struct w3dc_forms *f);
/* Looks at the running jobs' progress (w3dc_jobs_poll); returns
 * w3dc_forms_busy. */
size_t w3dc_forms_poll(struct w3dc_forms *f);
/* The memory cache's figures, for /metrics. */
void w3dc_forms_stats(const struct w3dc_forms *f, struct w3dc_cache_stats *out);
/* A count that changes whenever a new decoded size becomes known (the
 * catalog's decoded_bytes change with it). */
uint64_t w3dc_forms_sizes_changed(const struct w3dc_forms *f);
/* The request whose waiter arg is waiter_arg, holding `held`, went away
 * while it waited for that job: it no longer waits (a queued job nobody
 * waits for is dropped).  Returns 1 when it was the job's waiter. */
int w3dc_forms_leave(struct w3dc_forms *f, void *held, void *waiter_arg);
/* Gives back what a request held (its `held` slot, then NULL). */
void w3dc_forms_release(void **held);

/* A form to serve: whole (identity and its gzip variant), or a stream
 * still being made.  References; w3dc_form_release gives them back.
 * decode_ms: how long the decode that this request waited for took, or
 * -1 when there was none (a cache hit, a form still being made). */
struct w3dc_form {
    struct w3dc_buf *identity, *gzip;
    struct w3dc_stream *stream;
    double decode_ms;
};
void w3dc_form_release(struct w3dc_form *form);

/* The hash a decoded form of file is made of: the file's, and for an
 * animation its skeleton's too. */
uint64_t w3dc_forms_decoded_hash(const struct w3dc_object *obj, const struct w3dc_file *file);
/* The decoded size of file: 0 with *size when known, else -1. */
int w3dc_forms_decoded_size(const struct w3dc_forms *f, const struct w3dc_object *obj,
                            const struct w3dc_file *file, uint64_t *size);
/* The decoded form of file: W3DC_FOUND with *form, W3DC_DONE with an error
 * reply in r, or W3DC_PENDING after giving waiter to the job making it. */
enum w3dc_outcome w3dc_forms_decoded(struct w3dc_forms *f, const struct w3dc_object *obj,
                                     const struct w3dc_file *file, void **held,
                                     struct w3dc_reply *r, const struct w3dc_waiter *waiter,
                                     struct w3dc_form *form);
/* The poster of key, rendered from the package at path with p: as
 * w3dc_forms_decoded. */
enum w3dc_outcome w3dc_forms_poster(struct w3dc_forms *f, const char *key, const char *path,
                                    const struct w3dc_poster_params *p, void **held,
                                    struct w3dc_reply *r, const struct w3dc_waiter *waiter,
                                    struct w3dc_form *form);

#endif

/* Posters: a package rendered off-screen (render/render.h, OSMesa) into a
 * PNG, on a pool thread.  GL contexts are expensive to make (a second or
 * two with llvmpipe's shader compiles), so finished contexts are kept in a
 * pool and reused by the next poster job, whichever thread runs it; a
 * context is used by one job at a time.  Thread safe. */
#ifndef W3DC_POSTER_H
#define W3DC_POSTER_H

#include <stddef.h>
#include <stdint.h>

#include "buf.h"

struct w3dc_poster_params {
    uint32_t width, height;  /* pixels, checked by the caller */
    double time;             /* seconds into the first clip */
    uint32_t max_vertices;   /* decode limits of the scene's meshes, the */
    uint64_t max_bytes;      /* same as for their decoded forms (repr.h) */
};

/* Brings a requested poster to one of the few the server makes, so that
 * every size and time is not a new job and a new cache entry: the long
 * side rounds up to a power of two from 16 (16, 32, ..., 2048), at most
 * max_side, and the short one keeps the asked aspect in sixteenths of it
 * (800x600 -> 1024x768; at least 16 pixels); the time stays only for an
 * animated object (a still one looks the same at every t), within the loop
 * of its clips when they repeat together every `period` seconds (0: not
 * known; the poster at t + period is the one at t), rounded down to a step
 * of 100 ms.  The cache key and the job are made from the result (site.c,
 * serve_poster). */
void w3dc_poster_normalise(struct w3dc_poster_params *p, uint32_t max_side, int animated,
                           double period);

/* Renders the package at package_path.  Returns 0 with *out (one
 * reference), or the HTTP status of the failure (422: the package's
 * content does not load, or a mesh is over the limits, refused with the
 * reason its ?repr=decoded gets, w3dc_repr_mesh_check; 500: no GL context
 * or memory) with a message for the client in msg. */
int w3dc_poster_render(const char *package_path, const struct w3dc_poster_params *p,
                       struct w3dc_buf **out, char *msg, size_t msgsize);
/* Destroys the pooled contexts (at exit, when no poster job runs). */
void w3dc_poster_shutdown(void);

#endif

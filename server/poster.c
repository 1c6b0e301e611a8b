#include "poster.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>

#include "log.h"
#include "render.h"
#include "repr.h"

/* Idle contexts; at most one per pool thread ever exists, since each job
 * holds one while it renders. */
#define POOL_MAX 128
static pthread_mutex_t pool_lock = PTHREAD_MUTEX_INITIALIZER;
static struct w3dc_render_context *pool[POOL_MAX];
static size_t pool_count;

static struct w3dc_render_context *take_context(struct w3dc_render_error *err)
{
    struct w3dc_render_context *ctx = NULL;
    pthread_mutex_lock(&pool_lock);
    if (pool_count)
        ctx = pool[--pool_count];
    pthread_mutex_unlock(&pool_lock);
    if (!ctx && w3dc_render_context_create(&ctx, err) != 0)
        ctx = NULL;
    return ctx;
}

static void give_context(struct w3dc_render_context *ctx)
{
    pthread_mutex_lock(&pool_lock);
    if (pool_count < POOL_MAX) {
        pool[pool_count++] = ctx;
        ctx = NULL;
    }
    pthread_mutex_unlock(&pool_lock);
    w3dc_render_context_destroy(ctx);
}

void w3dc_poster_shutdown(void)
{
    pthread_mutex_lock(&pool_lock);
    while (pool_count)
        w3dc_render_context_destroy(pool[--pool_count]);
    pthread_mutex_unlock(&pool_lock);
}

/* A scene loader warning (a texture that does not decode, ...): the poster
 * is still drawn, without what failed, and the operator learns why. */
static void warn_poster(void *package_path, const char *message)
{
    w3dc_log(W3DC_LOG_WARN, "poster of %s: %s", (const char *)package_path, message);
}

static uint32_t bucket(uint32_t side, uint32_t max_side)
{
    uint32_t b = 16;
    while (b < side && b < max_side)
        b *= 2;
    return b < max_side ? b : max_side;
}

/* Sixteenths: 16:9 and 4:3 exactly, any aspect within 1/32 of the long
 * side. */
#define ASPECT_STEPS 16

void w3dc_poster_normalise(struct w3dc_poster_params *p, uint32_t max_side, int animated,
                           double period)
{
    double t = period > 0 ? fmod(p->time, period) : p->time;
    int wide = p->width >= p->height;
    uint64_t along = wide ? p->width : p->height, across = wide ? p->height : p->width;
    uint32_t side = bucket((uint32_t)along, max_side);
    /* across / along in steps, rounded; both sides are 16 or more (the
     * caller checks), the 1 only keeps a zero from dividing */
    uint64_t steps = (2 * ASPECT_STEPS * across + along) / (2 * along + !along);
    uint32_t other = (uint32_t)((uint64_t)side * steps / ASPECT_STEPS);
    other = other < 16 ? 16 : other > side ? side : other;
    p->width = wide ? side : other;
    p->height = wide ? other : side;
    p->time = animated && t > 0 ? floor(t * 10) / 10 : 0;
}

/* A mesh is refused as a poster for what refuses its decoded form: a
 * scene holds the same arrays. */
static int check_mesh(void *limits, const uint8_t *data, size_t size, char *msg, size_t msgsize)
{
    return w3dc_repr_mesh_check(data, size, limits, msg, msgsize);
}

int w3dc_poster_render(const char *package_path, const struct w3dc_poster_params *p,
                       struct w3dc_buf **out, char *msg, size_t msgsize)
{
    struct w3dc_render_error err = {0};
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_sc3dmc_limits limits = W3DC_SC3DMC_LIMITS_DEFAULT;
    limits.max_vertices = p->max_vertices;
    struct w3dc_repr_limits repr = {p->max_vertices, p->max_bytes ? p->max_bytes : limits.max_bytes};
    limits.max_bytes = (size_t)repr.max_bytes;
    struct w3dc_render_load_options opt = {warn_poster, (void *)package_path, &limits, 0,
                                           check_mesh, &repr};
    *out = NULL;
    if (w3dc_render_scene_load_file(package_path, &opt, &scene, &err) != 0) {
        snprintf(msg, msgsize, "poster: %s", err.message[0] ? err.message : w3dc_render_strerror(err.result));
        return 422;
    }
    struct w3dc_render_context *ctx = take_context(&err);
    int status = 500;
    if (!ctx) {
        snprintf(msg, msgsize, "poster: %s", w3dc_render_strerror(err.result));
        goto done;
    }
    struct w3dc_render_params params = W3DC_RENDER_PARAMS_DEFAULT;
    params.width = p->width;
    params.height = p->height;
    params.time = p->time;
    uint8_t *png = NULL;
    size_t size = 0;
    int rc = w3dc_render_poster(ctx, scene, &params, &png, &size, &err);
    give_context(ctx);
    if (rc != 0) {
        snprintf(msg, msgsize, "poster: %s", w3dc_render_strerror(rc));
        status = rc == W3DC_RENDER_BAD_SIZE || rc == W3DC_RENDER_BAD_PARAMS ? 400 : 500;
        goto done;
    }
    *out = w3dc_buf_copy(png, size);
    free(png);
    status = *out ? 0 : 500;
    if (status)
        snprintf(msg, msgsize, "out of memory");
done:
    w3dc_render_scene_free(scene);
    return status;
}

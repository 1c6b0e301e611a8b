/* Off-screen poster renderer: a Web3DCoding package drawn into a PNG.
 *
 * Three objects:
 *   scene    a package loaded into memory: every shape's decoded mesh, its
 *            sub-meshes and materials, decoded textures, and the skeleton and
 *            first clip of an animated shape.  Immutable once loaded, so any
 *            number of threads may render one scene at the same time.
 *   context  a GL context with its framebuffer and scratch memory (OSMesa
 *            today, one file: context_osmesa.c).  One context per thread:
 *            a context is used by one thread at a time (any thread; it is
 *            made current at each call), and different contexts render in
 *            parallel.
 *   params   what to draw: the image size, the time in the clip, the orbit
 *            angles.
 *
 * The picture: the scene at time `time` of the first clip of the animated
 * shape (CPU skinning with 4 weights, pose.h, BBA.md §6.5; t = 0 is the
 * clip's first frame, the clip loops), placed by each shape's transform,
 * seen by a perspective camera that orbits the centre of the posed bounding
 * box at yaw/pitch (the viewer's convention) from where the box's corners
 * just fit (the viewer's home view: www/js/camera.js); lit like the viewer
 * (www/js/shaders.js: key and fill lights that follow the camera, a
 * sky/ground hemisphere as ambient light, a rim of sky light, a filmic
 * curve) with the VRML material of each sub-mesh (ISO/IEC 14772-1 §4.14:
 * diffuse, emissive, specular, ambientIntensity, shininess, transparency;
 * an RGB texture replaces the diffuse colour), transparent sub-meshes
 * blended after the opaque ones; over the viewer's gradient backdrop with a
 * soft contact shadow and its ground grid; 3x3 supersampled up to 512 px,
 * 2x2 above, then box-filtered.  Deterministic: the same scene and params
 * give the same pixels on the same Mesa build.
 *
 * Server use (a libuv thread pool):
 *   at startup or first use       w3dc_render_scene_load_file() per object
 *   per worker thread (lazily)    w3dc_render_context_create()
 *   per request, in the worker    w3dc_render_poster(ctx, scene, &params,
 *                                                   &png, &size) ... free(png)
 *   at exit                       w3dc_render_context_destroy(),
 *                                 w3dc_render_scene_free()
 *
 * Untrusted input: the loader is safe on untrusted packages (the decoders'
 * contracts; texture sizes are capped before decoding; file names that leave
 * the package folder are refused).  A texture that does not decode is a
 * warning, and its sub-mesh is drawn untextured. */
#ifndef W3DC_RENDER_H
#define W3DC_RENDER_H

#include <stddef.h>
#include <stdint.h>

#include "sc3dmc.h"

/* Result codes, 0 = ok.  X(NAME, message). */
#define W3DC_RENDER_RESULTS(X)                                                 \
    X(OK, "ok")                                                                \
    X(BAD_SIZE, "image size out of range")                                     \
    X(BAD_PARAMS, "invalid render parameters")                                 \
    X(NO_CONTEXT, "no GL context could be created")                            \
    X(GL_ERROR, "GL error while rendering")                                    \
    X(NO_MEMORY, "out of memory")                                              \
    X(IO, "a package file could not be read")                                  \
    X(BAD_PACKAGE, "the package is invalid")                                   \
    X(BAD_MESH, "a mesh stream is invalid")                                    \
    X(BAD_SKELETON, "a skeleton stream is invalid")                            \
    X(BAD_ANIMATION, "an animation stream is invalid")                         \
    X(OVER_LIMIT, "the scene exceeds a limit")                                 \
    X(BAD_IMAGE, "an image could not be decoded")                              \
    X(ENCODE_FAILED, "the PNG could not be encoded")

enum w3dc_render_result {
#define W3DC_RENDER__ENUM(name, msg) W3DC_RENDER_##name,
    W3DC_RENDER_RESULTS(W3DC_RENDER__ENUM)
#undef W3DC_RENDER__ENUM
    W3DC_RENDER_RESULT_COUNT
};

/* The message of a result code (static; "unknown result" outside the enum). */
const char *w3dc_render_strerror(int result);

/* Details of a failure: the result and a message naming the file or field. */
struct w3dc_render_error {
    int result;
    char message[256];
};

/* The version of the pictures: bumped whenever the same scene and params
 * give other pixels, since the server's poster cache key holds it
 * (server/site.c).  2: the viewer's rim light and ground grid. */
#define W3DC_RENDER_VERSION 2

/* Image sizes, each side (pixels). */
#define W3DC_RENDER_MIN_SIZE 16
#define W3DC_RENDER_MAX_SIZE 2048

/* Test-only faults: deliberately wrong renderings that the golden-image
 * suite must tell from the right ones (tests/render/run.sh). */
enum w3dc_render_fault {
    W3DC_RENDER_FAULT_NO_SKINNING = 1 << 0,  /* draw the bind pose */
    W3DC_RENDER_FAULT_FLIP_V = 1 << 1,       /* texture upside down */
    W3DC_RENDER_FAULT_NO_TEXTURE = 1 << 2,   /* ignore textures */
    W3DC_RENDER_FAULT_FLIP_NORMALS = 1 << 3  /* normals reversed */
};

struct w3dc_render_params {
    uint32_t width, height;  /* W3DC_RENDER_MIN_SIZE..W3DC_RENDER_MAX_SIZE */
    double time;             /* seconds into the first clip, >= 0 (looped) */
    float yaw, pitch;        /* degrees: orbit about the up axis (+Y), and
                                elevation, -89..89 */
    unsigned faults;         /* enum w3dc_render_fault bits; 0 */
};
#define W3DC_RENDER_PARAMS_DEFAULT { 512, 512, 0.0, 30.0f, 12.0f, 0 }

/* ---- scene ---------------------------------------------------------------- */

struct w3dc_render_scene;

/* Reads the package file `name` (as written in the package, relative to the
 * package's folder) into a malloc'd buffer.  Returns 0, or -1 with a message
 * in msg (size msg_size). */
typedef int (*w3dc_render_read_fn)(void *user, const char *name,
                                   uint8_t **data, size_t *size,
                                   char *msg, size_t msg_size);

struct w3dc_render_load_options {
    /* Called once per warning (a texture that does not decode, ...); may be
     * NULL. */
    void (*warn)(void *user, const char *message);
    void *warn_user;
    /* Caps on the mesh decodes; NULL = W3DC_SC3DMC_LIMITS_DEFAULT. */
    const struct w3dc_sc3dmc_limits *limits;
    uint32_t max_texture_side;  /* larger textures are skipped (warning);
                                   0 = 8192 */
    /* May be NULL: called with each mesh stream before it is decoded;
     * nonzero refuses it (W3DC_RENDER_OVER_LIMIT, "NAME: msg"), so that a
     * caller can apply its own memory rules (the server's decode limits). */
    int (*check_mesh)(void *user, const uint8_t *data, size_t size, char *msg,
                      size_t msg_size);
    void *check_user;
};

/* Loads a package: `package` is the JSON document's bytes; every file it
 * names is fetched with read(read_user, name, ...).  The package is parsed
 * and validated, every shape's mesh decoded (normals computed when the
 * stream has none), textures decoded to RGBA, and an animated shape's
 * skeleton and first clip decoded for skinning.  options may be NULL.  On
 * success *scene is set (free it with w3dc_render_scene_free); on failure
 * *scene is NULL and err (may be NULL) tells why. */
int w3dc_render_scene_load(const void *package, size_t size,
                           w3dc_render_read_fn read, void *read_user,
                           const struct w3dc_render_load_options *options,
                           struct w3dc_render_scene **scene,
                           struct w3dc_render_error *err);

/* The same for the package file at `path`, whose files are read from its
 * folder; a name that w3dc_package_url_problem refuses (absolute, "..",
 * a scheme, ...) never reaches the file system.  err->message names the
 * file that failed, except the package itself (the caller has its path).
 * This and its reader are the only file I/O of the module. */
int w3dc_render_scene_load_file(const char *path,
                                const struct w3dc_render_load_options *options,
                                struct w3dc_render_scene **scene,
                                struct w3dc_render_error *err);

/* Frees a scene; NULL is fine. */
void w3dc_render_scene_free(struct w3dc_render_scene *scene);

/* What a scene holds (for logs, the catalog and tests). */
struct w3dc_render_scene_info {
    uint32_t shapes, vertices, triangles, submeshes, textures, bones;
    double clip_seconds;    /* duration of the first clip, 0 if static */
    float bbox_min[3], bbox_max[3];  /* bind pose, shape transforms applied */
};
void w3dc_render_scene_info(const struct w3dc_render_scene *scene,
                            struct w3dc_render_scene_info *info);

/* ---- context and rendering ------------------------------------------------ */

struct w3dc_render_context;

/* Creates a context (GL context, shaders, framebuffer object).  Returns 0
 * or W3DC_RENDER_NO_CONTEXT / NO_MEMORY; err may be NULL.  Creating one
 * takes well under a second, and llvmpipe compiles its shader variants at a
 * context's first render (about a second more), so keep contexts for the
 * life of the worker.  Between renders a context holds the framebuffer of
 * its last render while that was at most 1024 px (about 50 MiB; larger
 * renders give it back) and the GL textures of the scene it drew last
 * (reused when the next poster is of the same scene). */
int w3dc_render_context_create(struct w3dc_render_context **ctx,
                               struct w3dc_render_error *err);

/* Destroys a context; NULL is fine.  Call it on any thread, not while the
 * context renders. */
void w3dc_render_context_destroy(struct w3dc_render_context *ctx);

/* Renders the scene into rgb, width * height * 3 bytes, rows top to bottom.
 * Returns 0, W3DC_RENDER_BAD_SIZE / BAD_PARAMS for out-of-range params
 * (checked before any work), NO_MEMORY, NO_CONTEXT (the context cannot be
 * made current) or GL_ERROR.  err may be NULL.  Peak memory: about 12
 * bytes per sample (3x3 or 2x2 samples a pixel): 7 MiB at 256 px, 48 MiB
 * at 1024, 192 MiB at 2048. */
int w3dc_render_pixels(struct w3dc_render_context *ctx,
                       const struct w3dc_render_scene *scene,
                       const struct w3dc_render_params *params, uint8_t *rgb,
                       struct w3dc_render_error *err);

/* The same, encoded as an RGB PNG: *png is malloc'd (free() it), *size its
 * length.  Also returns ENCODE_FAILED. */
int w3dc_render_poster(struct w3dc_render_context *ctx,
                       const struct w3dc_render_scene *scene,
                       const struct w3dc_render_params *params, uint8_t **png,
                       size_t *size, struct w3dc_render_error *err);

/* ---- image comparison (golden-image tests) -------------------------------- */

struct w3dc_render_diff {
    uint32_t width, height;
    uint64_t pixels_over;  /* pixels whose largest channel difference
                              exceeds the tolerance */
    uint32_t max_delta;    /* largest channel difference, 0..255 */
    double mean_delta;     /* mean absolute channel difference */
};

/* Compares two PNG images of the same size, channel by channel (both read
 * as RGB).  When diff_png is not NULL, writes a malloc'd PNG of the
 * differences there (*diff_size its length): black where equal, the
 * difference amplified, red where it exceeds the tolerance.  Returns 0,
 * BAD_IMAGE (a PNG does not decode), BAD_SIZE (the sizes differ; diff->width
 * and height are those of a), NO_MEMORY or ENCODE_FAILED. */
int w3dc_render_compare_png(const void *a, size_t a_size, const void *b,
                            size_t b_size, unsigned tolerance,
                            struct w3dc_render_diff *diff, uint8_t **diff_png,
                            size_t *diff_size, struct w3dc_render_error *err);

#endif

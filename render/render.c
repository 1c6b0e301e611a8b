/* Drawing a scene: pose, camera, lights, GL calls, supersampling.  The GL
 * context comes from context.h; PNG encoding from image.c. */
#include "render.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "context.h"
#include "image.h"
#include "scene.h"

static const char *const messages[] = {
#define W3DC_RENDER__MSG(name, msg) msg,
    W3DC_RENDER_RESULTS(W3DC_RENDER__MSG)
#undef W3DC_RENDER__MSG
};

const char *w3dc_render_strerror(int result)
{
    if (result < 0 || result >= W3DC_RENDER_RESULT_COUNT)
        return "unknown result";
    return messages[result];
}

int w3dc__render_fail(struct w3dc_render_error *err, int result, const char *fmt, ...)
{
    /* err may be NULL: the result alone then tells the caller. */
    if (err) {
        va_list ap;
        err->result = result;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return result;
}

/* Supersampling factor: 3x3 samples a pixel up to 512 px, 2x2 above, so
 * that the largest poster (2048) needs 4096 x 4096 samples (192 MiB with
 * depth and the read-back) and not 6144 x 6144. */
static uint32_t supersampling(uint32_t width, uint32_t height)
{
    return (width > 512 || height > 512) ? 2 : 3;
}

/* A context keeps its framebuffer and read-back memory between renders up
 * to posters of 1024 px (2048 x 2048 samples, 48 MiB); a larger render
 * gives its memory back when it is done, so that a pool of server workers
 * does not hold 192 MiB each after one large poster. */
#define KEEP_SAMPLES ((size_t)2048 * 2048)

/* ---- shaders -------------------------------------------------------------- */

/* The look is the viewer's (www/js/shaders.js, renderer.js), so that a
 * poster and the first frame of the viewer agree: the same lights, colour
 * handling, backdrop and ground shadow, in GLSL 1.20. */

static const char model_vs[] =
    "#version 120\n"
    "attribute vec3 a_position;\n"
    "attribute vec3 a_normal;\n"
    "attribute vec2 a_texcoord;\n"
    "uniform mat4 u_model, u_view_projection;\n"
    "uniform mat3 u_normal_matrix;\n"
    "uniform bool u_flip_v;\n"
    "varying vec3 v_world, v_normal;\n"
    "varying vec2 v_texcoord;\n"
    "void main() {\n"
    "    vec4 world = u_model * vec4(a_position, 1.0);\n"
    "    v_world = world.xyz;\n"
    "    v_normal = u_normal_matrix * a_normal;\n"
    "    v_texcoord = u_flip_v ? vec2(a_texcoord.x, 1.0 - a_texcoord.y) : a_texcoord;\n"
    "    gl_Position = u_view_projection * world;\n"
    "}\n";

/* The VRML lighting equation (ISO/IEC 14772-1 §4.14.4): emissive +
 * ambientIntensity * diffuse * ambient light + per light (diffuse * N.L +
 * specular * (N.H)^(shininess * 128)); an RGB texture replaces the diffuse
 * colour (§4.14.3); alpha = 1 - transparency, times the texture's.  Lit in
 * linear space with a key and a fill light that follow the camera, a
 * sky/ground hemisphere as the ambient light and the viewer's faint rim of
 * sky light, then a filmic curve and the sRGB gamma.  Unlike the viewer, back faces are told by their winding (the
 * packer keeps glTF's counter-clockwise fronts), not by the normal, so a
 * reversed normal shows. */
static const char model_fs[] =
    "#version 120\n"
    "uniform vec3 u_eye, u_key_dir, u_fill_dir;\n"
    "uniform vec3 u_diffuse, u_emissive, u_specular;\n"
    "uniform float u_ambient, u_shininess, u_alpha;\n"
    "uniform bool u_textured;\n"
    "uniform sampler2D u_texture;\n"
    "varying vec3 v_world, v_normal;\n"
    "varying vec2 v_texcoord;\n"
    "const vec3 KEY = vec3(1.00, 0.96, 0.90) * 2.4;\n"
    "const vec3 FILL = vec3(0.55, 0.65, 0.85) * 0.9;\n"
    "const vec3 SKY = vec3(0.70, 0.78, 0.95) * 1.6;\n"
    "const vec3 GROUND = vec3(0.30, 0.26, 0.22) * 1.6;\n"
    "vec3 linear(vec3 c) { return pow(c, vec3(2.2)); }\n"
    "vec3 tonemap(vec3 c) {\n"
    "    c *= 0.8;\n"
    "    c = (c * (2.51 * c + 0.03)) / (c * (2.43 * c + 0.59) + 0.14);\n"
    "    return pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2));\n"
    "}\n"
    "vec3 light(vec3 n, vec3 v, vec3 l, vec3 color, vec3 kd) {\n"
    "    float nl = max(dot(n, l), 0.0);\n"
    "    float nh = max(dot(n, normalize(l + v)), 0.0);\n"
    "    float spec = nl > 0.0 ? pow(nh, max(u_shininess * 128.0, 1.0)) : 0.0;\n"
    "    return color * (kd * nl + linear(u_specular) * spec);\n"
    "}\n"
    "void main() {\n"
    "    vec3 n = normalize(v_normal);\n"
    "    if (!gl_FrontFacing) n = -n;\n"
    "    vec3 v = normalize(u_eye - v_world);\n"
    "    vec3 kd = linear(u_diffuse);\n"
    "    float alpha = u_alpha;\n"
    "    if (u_textured) {\n"
    "        vec4 t = texture2D(u_texture, v_texcoord);\n"
    "        kd = linear(t.rgb);\n"
    "        alpha *= t.a;\n"
    "    }\n"
    "    if (alpha < 0.01) discard;\n"
    "    vec3 hemi = mix(GROUND, SKY, 0.5 + 0.5 * n.y);\n"
    "    float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.35;\n"
    "    vec3 c = linear(u_emissive) + kd * hemi * max(u_ambient, 0.05)\n"
    "           + light(n, v, u_key_dir, KEY, kd) + light(n, v, u_fill_dir, FILL, kd)\n"
    "           + SKY * rim * (0.25 + 0.75 * kd);\n"
    "    gl_FragColor = vec4(tonemap(c), alpha);\n"
    "}\n";

/* A full-screen quad: a vertical gradient with a soft glow behind the
 * model. */
static const char backdrop_vs[] =
    "#version 120\n"
    "attribute vec2 a_corner;\n"
    "varying vec2 v_pos;\n"
    "void main() { v_pos = a_corner; gl_Position = vec4(a_corner, 0.0, 1.0); }\n";
static const char backdrop_fs[] =
    "#version 120\n"
    "uniform float u_aspect;\n"
    "varying vec2 v_pos;\n"
    "void main() {\n"
    "    vec3 top = vec3(0.145, 0.170, 0.225), bottom = vec3(0.040, 0.047, 0.066);\n"
    "    vec3 c = mix(bottom, top, smoothstep(0.0, 1.0, clamp(v_pos.y * 0.5 + 0.5, 0.0, 1.0)));\n"
    "    float r = length(vec2(v_pos.x * u_aspect, v_pos.y + 0.25)) * 0.55;\n"
    "    c += vec3(0.05, 0.06, 0.08) * (1.0 - smoothstep(0.0, 1.0, r));\n"
    "    gl_FragColor = vec4(c, 1.0);\n"
    "}\n";

/* The ground under the model: a disc at the bottom of the box, fading out,
 * with a soft contact shadow the size of the model's footprint and the
 * viewer's grid, its lines one output pixel wide (u_samples samples a
 * pixel side), premultiplied: shadow darkens, lines lighten. */
static const char ground_vs[] =
    "#version 120\n"
    "attribute vec2 a_corner;\n"
    "uniform mat4 u_view_projection;\n"
    "uniform vec3 u_centre;\n"
    "uniform float u_extent;\n"
    "varying vec2 v_plane;\n"
    "void main() {\n"
    "    v_plane = a_corner * u_extent;\n"
    "    gl_Position = u_view_projection\n"
    "                * vec4(u_centre.x + v_plane.x, u_centre.y, u_centre.z + v_plane.y, 1.0);\n"
    "}\n";
static const char ground_fs[] =
    "#version 120\n"
    "uniform float u_extent, u_cell, u_samples;\n"
    "uniform vec2 u_shadow;\n"
    "varying vec2 v_plane;\n"
    "void main() {\n"
    "    float fade = 1.0 - smoothstep(0.25, 1.0, length(v_plane) / u_extent);\n"
    "    vec2 q = v_plane / max(u_shadow * 1.35, vec2(1e-6));\n"
    "    float shadow = exp(-2.2 * dot(q, q)) * 0.55;\n"
    "    vec2 g = abs(fract(v_plane / u_cell - 0.5) - 0.5) / (fwidth(v_plane / u_cell) * u_samples);\n"
    "    float a = (1.0 - clamp(min(g.x, g.y), 0.0, 1.0)) * 0.10 * fade;\n"
    "    gl_FragColor = vec4(vec3(0.62, 0.70, 0.85) * a, clamp(a + shadow * fade, 0.0, 1.0));\n"
    "}\n";

enum { ATTR_POSITION, ATTR_NORMAL, ATTR_TEXCOORD };

/* Uniform locations, by program. */
struct model_program {
    GLuint id;
    GLint model, view_projection, normal_matrix, flip_v, eye, key_dir, fill_dir, diffuse,
        emissive, specular, ambient, shininess, alpha, textured, texture;
};
struct backdrop_program {
    GLuint id;
    GLint aspect;
};
struct ground_program {
    GLuint id;
    GLint view_projection, centre, extent, shadow, cell, samples;
};

struct w3dc_render_context {
    struct w3dc__gl *gl;
    /* The framebuffer object drawn into: colour and depth renderbuffers of
     * target_width x target_height, resized when a render needs another
     * size. */
    GLuint framebuffer, color, depth;
    uint32_t target_width, target_height, max_side;
    /* The textures of the scene drawn last (its serial; 0 = none), kept
     * for the next poster of the same object. */
    uint64_t texture_serial;
    GLuint textures[W3DC__MAX_TEXTURES];
    uint32_t ntextures;
    struct model_program model;
    struct backdrop_program backdrop;
    struct ground_program ground;
    /* Scratch, grown as needed: posed positions and normals of every
     * shape, the skinning's pose and matrices, the supersampled read-back. */
    float *posed;
    size_t posed_cap;    /* floats */
    void *skin_scratch;
    size_t skin_scratch_cap;  /* bytes */
    uint8_t *samples;
    size_t samples_cap;  /* bytes */
};

static GLuint compile(GLenum type, const char *source, char *msg, size_t msg_size)
{
    GLuint shader = glCreateShader(type);
    GLint ok = 0;
    glShaderSource(shader, 1, &source, NULL);
    glCompileShader(shader);
    glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[200] = "";
        glGetShaderInfoLog(shader, sizeof log, NULL, log);
        snprintf(msg, msg_size, "shader does not compile: %s", log);
        glDeleteShader(shader);
        return 0;
    }
    return shader;
}

/* Links a program whose attributes are `attributes` (NULL-terminated) at
 * locations 0, 1, ...; 0 on failure, with a message. */
static GLuint link(const char *vs_source, const char *fs_source, const char *const *attributes,
                   char *msg, size_t msg_size)
{
    GLuint vs = compile(GL_VERTEX_SHADER, vs_source, msg, msg_size);
    GLuint fs = vs ? compile(GL_FRAGMENT_SHADER, fs_source, msg, msg_size) : 0;
    GLuint id;
    GLint ok = 0;
    if (!fs) {
        glDeleteShader(vs);
        return 0;
    }
    id = glCreateProgram();
    glAttachShader(id, vs);
    glAttachShader(id, fs);
    for (GLuint i = 0; attributes[i]; i++)
        glBindAttribLocation(id, i, attributes[i]);
    glLinkProgram(id);
    glDeleteShader(vs);
    glDeleteShader(fs);
    glGetProgramiv(id, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[200] = "";
        glGetProgramInfoLog(id, sizeof log, NULL, log);
        snprintf(msg, msg_size, "shaders do not link: %s", log);
        glDeleteProgram(id);
        return 0;
    }
    return id;
}

static int build_programs(struct w3dc_render_context *ctx, char *msg, size_t msg_size)
{
    static const char *const model_attributes[] = {"a_position", "a_normal", "a_texcoord", NULL};
    static const char *const corner[] = {"a_corner", NULL};
    struct model_program *m = &ctx->model;
    m->id = link(model_vs, model_fs, model_attributes, msg, msg_size);
    ctx->backdrop.id = m->id ? link(backdrop_vs, backdrop_fs, corner, msg, msg_size) : 0;
    ctx->ground.id = ctx->backdrop.id ? link(ground_vs, ground_fs, corner, msg, msg_size) : 0;
    if (!ctx->ground.id)
        return -1;  /* the context's destruction frees the others */
#define LOCATE(prog, field, name) (prog)->field = glGetUniformLocation((prog)->id, name)
    LOCATE(m, model, "u_model");
    LOCATE(m, view_projection, "u_view_projection");
    LOCATE(m, normal_matrix, "u_normal_matrix");
    LOCATE(m, flip_v, "u_flip_v");
    LOCATE(m, eye, "u_eye");
    LOCATE(m, key_dir, "u_key_dir");
    LOCATE(m, fill_dir, "u_fill_dir");
    LOCATE(m, diffuse, "u_diffuse");
    LOCATE(m, emissive, "u_emissive");
    LOCATE(m, specular, "u_specular");
    LOCATE(m, ambient, "u_ambient");
    LOCATE(m, shininess, "u_shininess");
    LOCATE(m, alpha, "u_alpha");
    LOCATE(m, textured, "u_textured");
    LOCATE(m, texture, "u_texture");
    LOCATE(&ctx->backdrop, aspect, "u_aspect");
    LOCATE(&ctx->ground, view_projection, "u_view_projection");
    LOCATE(&ctx->ground, centre, "u_centre");
    LOCATE(&ctx->ground, extent, "u_extent");
    LOCATE(&ctx->ground, shadow, "u_shadow");
    LOCATE(&ctx->ground, cell, "u_cell");
    LOCATE(&ctx->ground, samples, "u_samples");
#undef LOCATE
    return 0;
}

/* The framebuffer object, its storage made by set_target_size. */
static void create_target(struct w3dc_render_context *ctx)
{
    GLint renderbuffer = 0, viewport[2] = {0, 0};
    glGenFramebuffers(1, &ctx->framebuffer);
    glGenRenderbuffers(1, &ctx->color);
    glGenRenderbuffers(1, &ctx->depth);
    /* Names become objects when first bound; only objects can be attached. */
    glBindRenderbuffer(GL_RENDERBUFFER, ctx->color);
    glBindRenderbuffer(GL_RENDERBUFFER, ctx->depth);
    glBindFramebuffer(GL_FRAMEBUFFER, ctx->framebuffer);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, ctx->color);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, ctx->depth);
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &renderbuffer);
    glGetIntegerv(GL_MAX_VIEWPORT_DIMS, viewport);
    ctx->max_side = (uint32_t)(renderbuffer < viewport[0] ? renderbuffer : viewport[0]);
    if (viewport[1] < (GLint)ctx->max_side)
        ctx->max_side = (uint32_t)viewport[1];
}

/* Binds the framebuffer object with storage of width x height (the sizes
 * are at most ctx->max_side; 0 x 0 releases the storage).  Returns 0, or -1
 * when the framebuffer is not complete (no GL memory for it, or 0 x 0). */
static int set_target_size(struct w3dc_render_context *ctx, uint32_t width, uint32_t height)
{
    glBindFramebuffer(GL_FRAMEBUFFER, ctx->framebuffer);
    if (width != ctx->target_width || height != ctx->target_height) {
        glBindRenderbuffer(GL_RENDERBUFFER, ctx->color);
        glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, (GLsizei)width, (GLsizei)height);
        glBindRenderbuffer(GL_RENDERBUFFER, ctx->depth);
        glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, (GLsizei)width,
                              (GLsizei)height);
        ctx->target_width = width;
        ctx->target_height = height;
    }
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        ctx->target_width = ctx->target_height = 0;  /* respecify next time */
        return -1;
    }
    return 0;
}

int w3dc_render_context_create(struct w3dc_render_context **out,
                               struct w3dc_render_error *err)
{
    char msg[240];
    struct w3dc_render_context *ctx = calloc(1, sizeof *ctx);
    *out = NULL;
    if (!ctx)
        return w3dc__render_fail(err, W3DC_RENDER_NO_MEMORY, "out of memory");
    ctx->gl = w3dc__gl_create(msg, sizeof msg);
    if (!ctx->gl)
        goto fail;
    if (w3dc__gl_bind(ctx->gl, msg, sizeof msg) != 0)
        goto fail_gl;
    if (build_programs(ctx, msg, sizeof msg) != 0)
        goto fail_bound;
    create_target(ctx);
    w3dc__gl_unbind(ctx->gl);
    *out = ctx;
    return 0;
fail_bound:
    w3dc__gl_unbind(ctx->gl);
fail_gl:
    w3dc__gl_destroy(ctx->gl);
fail:
    free(ctx);
    return w3dc__render_fail(err, W3DC_RENDER_NO_CONTEXT, "%s", msg);
}

void w3dc_render_context_destroy(struct w3dc_render_context *ctx)
{
    if (!ctx)
        return;
    /* Destroying the GL context frees its programs and framebuffer. */
    w3dc__gl_destroy(ctx->gl);
    free(ctx->posed);
    free(ctx->skin_scratch);
    free(ctx->samples);
    free(ctx);
}

/* buf grown to hold n elements of `size` bytes (cap counts them): buf
 * itself, a larger block (buf is then freed), or NULL (overflow, no memory;
 * buf stays). */
static void *reserve(void *buf, size_t *cap, size_t n, size_t size)
{
    void *p;
    if (n <= *cap)
        return buf;
    if (n > SIZE_MAX / size || !(p = realloc(buf, n * size)))
        return NULL;
    *cap = n;
    return p;
}

/* ---- pose and framing ----------------------------------------------------- */

/* Poses every shape at `time` into ctx->posed (positions then normals, per
 * shape) and returns the bounding box of the posed, placed vertices. */
static int pose_scene(struct w3dc_render_context *ctx, const struct w3dc_render_scene *scene,
                      double time, int skinning, float lo[3], float hi[3])
{
    size_t total = 0;
    float *out;
    for (uint32_t i = 0; i < scene->nshapes; i++)
        total += (size_t)scene->shapes[i].mesh.vertex_count * 6;  /* loader-capped */
    if (!(out = reserve(ctx->posed, &ctx->posed_cap, total, sizeof *out)))
        return -1;
    ctx->posed = out;
    for (int c = 0; c < 3; c++) {
        lo[c] = INFINITY;
        hi[c] = -INFINITY;
    }
    for (uint32_t i = 0; i < scene->nshapes; i++) {
        const struct w3dc__shape *s = &scene->shapes[i];
        const struct w3dc_vbuf_mesh *m = &s->mesh;
        size_t n3 = (size_t)m->vertex_count * 3;
        if (s->skin && skinning) {
            void *scratch = reserve(ctx->skin_scratch, &ctx->skin_scratch_cap,
                                    w3dc__skin_scratch(s->skin), 1);
            if (!scratch)
                return -1;
            ctx->skin_scratch = scratch;
            w3dc__skin_apply(s, time, ctx->skin_scratch, out, out + n3);
        } else {
            memcpy(out, m->positions, n3 * sizeof(float));
            memcpy(out + n3, m->normals, n3 * sizeof(float));
        }
        for (uint32_t v = 0; v < m->vertex_count; v++) {
            float w[3];
            w3dc_mat4_transform_point(&s->transform, out + 3 * v, w);
            for (int c = 0; c < 3; c++) {
                lo[c] = fminf(lo[c], w[c]);
                hi[c] = fmaxf(hi[c], w[c]);
            }
        }
        out += 2 * n3;
    }
    /* No vertex, or an infinite one: frame the unit cube about the origin. */
    for (int c = 0; c < 3; c++)
        if (!(isfinite(lo[c]) && isfinite(hi[c]))) {
            for (int k = 0; k < 3; k++) {
                lo[k] = -1;
                hi[k] = 1;
            }
            break;
        }
    return 0;
}

struct camera {
    w3dc_mat4 view_projection;
    float eye[3];
    float right[3], up[3], back[3];  /* camera axes in world space */
};

static void normalize3(float v[3])
{
    float len = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (len > 0)
        for (int c = 0; c < 3; c++)
            v[c] /= len;
}

static void cross3(const float a[3], const float b[3], float out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* A perspective camera orbiting the box centre (vertical field of view 30°)
 * at the nearest distance where all eight corners of the box fit in the
 * image with a 12% margin: a product shot, not a bounding-sphere fit.  The
 * viewer frames its home view the same way (www/js/camera.js
 * posterDistance; tests/browser/viewer.mjs compares the two pictures). */
static struct camera frame(const float lo[3], const float hi[3], float yaw_deg, float pitch_deg,
                           float aspect)
{
    const double pi = 3.14159265358979323846, fovy = 30.0 * pi / 180.0, margin = 1.12;
    double yaw = yaw_deg * pi / 180.0, pitch = pitch_deg * pi / 180.0;
    double ty = tan(fovy / 2), tx = ty * aspect, dist = 0, radius = 0, near, far;
    float centre[3];
    struct camera cam;
    w3dc_mat4 view = w3dc_mat4_identity(), proj = {{0}};
    for (int c = 0; c < 3; c++) {
        centre[c] = (lo[c] + hi[c]) / 2;
        radius += (double)(hi[c] - lo[c]) * (hi[c] - lo[c]) / 4;
    }
    radius = sqrt(radius);
    if (!(radius > 0))
        radius = 1;
    cam.back[0] = (float)(cos(pitch) * sin(yaw));
    cam.back[1] = (float)sin(pitch);
    cam.back[2] = (float)(cos(pitch) * cos(yaw));
    cross3((const float[3]){0, 1, 0}, cam.back, cam.right);
    normalize3(cam.right);
    cross3(cam.back, cam.right, cam.up);
    /* A corner at (x, y, z) in camera axes about the centre is inside when
     * |x| <= tx (dist - z) and |y| <= ty (dist - z). */
    for (int i = 0; i < 8; i++) {
        double p[3], x = 0, y = 0, z = 0;
        for (int c = 0; c < 3; c++) {
            p[c] = ((i >> c) & 1 ? hi[c] : lo[c]) - centre[c];
            x += p[c] * cam.right[c];
            y += p[c] * cam.up[c];
            z += p[c] * cam.back[c];
        }
        dist = fmax(dist, z + margin * fabs(x) / tx);
        dist = fmax(dist, z + margin * fabs(y) / ty);
    }
    dist = fmax(dist, 1.01 * radius);  /* the eye stays out of the box */
    for (int c = 0; c < 3; c++)
        cam.eye[c] = centre[c] + (float)dist * cam.back[c];
    for (int c = 0; c < 3; c++) {
        view.m[4 * c + 0] = cam.right[c];
        view.m[4 * c + 1] = cam.up[c];
        view.m[4 * c + 2] = cam.back[c];
    }
    for (int r = 0; r < 3; r++) {
        const float *axis = r == 0 ? cam.right : r == 1 ? cam.up : cam.back;
        view.m[12 + r] = -(axis[0] * cam.eye[0] + axis[1] * cam.eye[1] + axis[2] * cam.eye[2]);
    }
    /* Far enough for the ground, which reaches 2.5 box sides out. */
    near = fmax(dist - 1.01 * radius, dist * 0.01);
    far = dist + 6 * radius;
    proj.m[0] = (float)(1 / tx);
    proj.m[5] = (float)(1 / ty);
    proj.m[10] = (float)(-(far + near) / (far - near));
    proj.m[11] = -1;
    proj.m[14] = (float)(-2 * far * near / (far - near));
    cam.view_projection = w3dc_mat4_mul(&proj, &view);
    return cam;
}

/* ---- drawing -------------------------------------------------------------- */

static const float quad[8] = {-1, -1, 1, -1, -1, 1, 1, 1};  /* a triangle strip */

static void draw_backdrop(const struct backdrop_program *p, float aspect)
{
    glDisable(GL_DEPTH_TEST);
    glUseProgram(p->id);
    glUniform1f(p->aspect, aspect);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, quad);
    glEnableVertexAttribArray(0);
    glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
}

/* The ground at the bottom of the posed box, 2.5 times the model's largest
 * side across, grid cells of the power of ten nearest an eighth of that
 * (www/js/renderer.js drawGround); blended over the backdrop, under the
 * model, without depth. */
static void draw_ground(const struct ground_program *p, const struct camera *cam,
                        const float lo[3], const float hi[3], uint32_t samples)
{
    float size[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
    float extent = 2.5f * fmaxf(size[0], fmaxf(size[1], size[2]));
    glUseProgram(p->id);
    glUniformMatrix4fv(p->view_projection, 1, GL_FALSE, cam->view_projection.m);
    glUniform3f(p->centre, (lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2);
    glUniform1f(p->extent, extent);
    glUniform2f(p->shadow, size[0] / 2, size[2] / 2);
    glUniform1f(p->cell, powf(10.0f, roundf(log10f(extent / 8))));
    glUniform1f(p->samples, (float)samples);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, quad);
    glEnableVertexAttribArray(0);
    glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
    glDisable(GL_BLEND);
    glDisableVertexAttribArray(0);
}

/* The key light from the camera's upper right, the fill from its left (the
 * viewer's directions, towards the light, in camera axes). */
static void set_lights(const struct model_program *p, const struct camera *cam)
{
    static const float local[2][3] = {{0.55f, 0.75f, 0.45f}, {-0.7f, 0.1f, 0.5f}};
    float dir[2][3];
    for (int i = 0; i < 2; i++) {
        for (int c = 0; c < 3; c++)
            dir[i][c] = local[i][0] * cam->right[c] + local[i][1] * cam->up[c] +
                        local[i][2] * cam->back[c];
        normalize3(dir[i]);
    }
    glUniform3fv(p->key_dir, 1, dir[0]);
    glUniform3fv(p->fill_dir, 1, dir[1]);
    glUniform3fv(p->eye, 1, cam->eye);
}

static GLuint upload_texture(const struct w3dc__texture *t)
{
    GLuint id;
    glGenTextures(1, &id);
    glBindTexture(GL_TEXTURE_2D, id);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
    glTexParameteri(GL_TEXTURE_2D, GL_GENERATE_MIPMAP, GL_TRUE);
    /* Row 0 of the image (its top) at t = 0: the glTF and WebGL
     * (UNPACK_FLIP_Y false) convention, which the viewer follows too. */
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, (GLsizei)t->width, (GLsizei)t->height, 0, GL_RGBA,
                 GL_UNSIGNED_BYTE, t->rgba);
    return id;
}

/* The 3x3 inverse transpose of m's upper 3x3 (normals), column-major. */
static void normal_matrix(const w3dc_mat4 *m, int flip, float out[9])
{
    w3dc_mat4 inv;
    float sign = flip ? -1.0f : 1.0f;
    if (w3dc_mat4_invert(m, &inv) != 0)
        inv = w3dc_mat4_identity();
    for (int c = 0; c < 3; c++)
        for (int r = 0; r < 3; r++)
            out[3 * c + r] = sign * inv.m[4 * r + c];
}

static void draw_shape(const struct model_program *p, const struct w3dc__shape *s,
                       const float *posed, const GLuint *textures, unsigned faults,
                       int transparent_pass)
{
    const struct w3dc_vbuf_mesh *m = &s->mesh;
    GLenum index_type = m->index_size == 2 ? GL_UNSIGNED_SHORT : GL_UNSIGNED_INT;
    const uint8_t *indices = m->index_size == 2 ? (const void *)m->indices16
                                                : (const void *)m->indices32;
    float nm[9];
    normal_matrix(&s->transform, faults & W3DC_RENDER_FAULT_FLIP_NORMALS, nm);
    glUniformMatrix4fv(p->model, 1, GL_FALSE, s->transform.m);
    glUniformMatrix3fv(p->normal_matrix, 1, GL_FALSE, nm);
    glVertexAttribPointer(ATTR_POSITION, 3, GL_FLOAT, GL_FALSE, 0, posed);
    glVertexAttribPointer(ATTR_NORMAL, 3, GL_FLOAT, GL_FALSE, 0,
                          posed + (size_t)m->vertex_count * 3);
    glEnableVertexAttribArray(ATTR_POSITION);
    glEnableVertexAttribArray(ATTR_NORMAL);
    if (m->texcoords) {
        glVertexAttribPointer(ATTR_TEXCOORD, 2, GL_FLOAT, GL_FALSE, 0, m->texcoords);
        glEnableVertexAttribArray(ATTR_TEXCOORD);
    } else {
        glDisableVertexAttribArray(ATTR_TEXCOORD);
        glVertexAttrib2f(ATTR_TEXCOORD, 0, 0);
    }
    for (uint32_t i = 0; i < m->submesh_count; i++) {
        const struct w3dc_vbuf_submesh *sm = &m->submeshes[i];
        const struct w3dc__material *mat = &s->materials[sm->material];
        int textured = mat->texture >= 0 && m->texcoords &&
                       !(faults & W3DC_RENDER_FAULT_NO_TEXTURE);
        if ((mat->transparency > 0) != transparent_pass || sm->index_count == 0)
            continue;
        glUniform3fv(p->diffuse, 1, mat->diffuse);
        glUniform3fv(p->emissive, 1, mat->emissive);
        glUniform3fv(p->specular, 1, mat->specular);
        glUniform1f(p->ambient, mat->ambient);
        glUniform1f(p->shininess, mat->shininess);
        glUniform1f(p->alpha, 1.0f - mat->transparency);
        glUniform1i(p->textured, textured);
        if (textured)
            glBindTexture(GL_TEXTURE_2D, textures[mat->texture]);
        glDrawElements(GL_TRIANGLES, (GLsizei)sm->index_count, index_type,
                       indices + (size_t)sm->first_index * m->index_size);
    }
}

/* The mean of each ss x ss block of the RGBA samples (rows bottom to top, as
 * GL reads them) into RGB rows top to bottom. */
static void downsample(const uint8_t *samples, uint32_t ss, uint32_t width, uint32_t height,
                       uint8_t *rgb)
{
    size_t stride = (size_t)width * ss * 4;
    uint32_t area = ss * ss;
    for (uint32_t y = 0; y < height; y++) {
        const uint8_t *block_row = samples + (size_t)(height - 1 - y) * ss * stride;
        uint8_t *out = rgb + (size_t)y * width * 3;
        for (uint32_t x = 0; x < width; x++) {
            uint32_t sum[3] = {0, 0, 0};
            for (uint32_t sy = 0; sy < ss; sy++) {
                const uint8_t *s = block_row + sy * stride + (size_t)x * ss * 4;
                for (uint32_t sx = 0; sx < ss; sx++, s += 4)
                    for (int c = 0; c < 3; c++)
                        sum[c] += s[c];
            }
            for (int c = 0; c < 3; c++)
                out[3 * x + c] = (uint8_t)((sum[c] + area / 2) / area);
        }
    }
}

static int check_params(const struct w3dc_render_params *p, struct w3dc_render_error *err)
{
    if (p->width < W3DC_RENDER_MIN_SIZE || p->width > W3DC_RENDER_MAX_SIZE ||
        p->height < W3DC_RENDER_MIN_SIZE || p->height > W3DC_RENDER_MAX_SIZE)
        return w3dc__render_fail(err, W3DC_RENDER_BAD_SIZE, "image size %ux%u is outside %u..%u",
                                 (unsigned)p->width, (unsigned)p->height, W3DC_RENDER_MIN_SIZE,
                                 W3DC_RENDER_MAX_SIZE);
    if (!(p->time >= 0) || !isfinite(p->time))
        return w3dc__render_fail(err, W3DC_RENDER_BAD_PARAMS, "time %g is not a finite t >= 0",
                                 p->time);
    if (!isfinite(p->yaw) || !(p->pitch >= -89.0f && p->pitch <= 89.0f))
        return w3dc__render_fail(err, W3DC_RENDER_BAD_PARAMS,
                                 "yaw %g must be finite and pitch %g within -89..89",
                                 (double)p->yaw, (double)p->pitch);
    return 0;
}

int w3dc_render_pixels(struct w3dc_render_context *ctx, const struct w3dc_render_scene *scene,
                       const struct w3dc_render_params *params, uint8_t *rgb,
                       struct w3dc_render_error *err)
{
    char msg[240];
    uint32_t ss, sw, sh;
    float lo[3], hi[3];
    struct camera cam;
    const float *posed;
    uint8_t *samples;
    GLenum gl_error;
    int keep;
    int rc = check_params(params, err);
    if (rc != 0)
        return rc;
    ss = supersampling(params->width, params->height);
    sw = params->width * ss;
    sh = params->height * ss;
    if (sw > ctx->max_side || sh > ctx->max_side)
        return w3dc__render_fail(err, W3DC_RENDER_BAD_SIZE,
                                 "%ux%u samples exceed the GL limit %u", (unsigned)sw,
                                 (unsigned)sh, (unsigned)ctx->max_side);
    samples = reserve(ctx->samples, &ctx->samples_cap, (size_t)sw * sh, 4);
    if (samples)
        ctx->samples = samples;
    if (!samples || pose_scene(ctx, scene, params->time,
                               !(params->faults & W3DC_RENDER_FAULT_NO_SKINNING), lo, hi) != 0)
        return w3dc__render_fail(err, W3DC_RENDER_NO_MEMORY, "out of memory for %ux%u",
                                 (unsigned)sw, (unsigned)sh);
    if (w3dc__gl_bind(ctx->gl, msg, sizeof msg) != 0)
        return w3dc__render_fail(err, W3DC_RENDER_NO_CONTEXT, "%s", msg);
    while (glGetError() != GL_NO_ERROR)
        ;
    if (set_target_size(ctx, sw, sh) != 0) {
        w3dc__gl_unbind(ctx->gl);
        return w3dc__render_fail(err, W3DC_RENDER_NO_MEMORY, "no GL memory for %ux%u samples",
                                 (unsigned)sw, (unsigned)sh);
    }
    cam = frame(lo, hi, params->yaw, params->pitch, (float)params->width / (float)params->height);
    glViewport(0, 0, (GLsizei)sw, (GLsizei)sh);
    glClear(GL_DEPTH_BUFFER_BIT);
    draw_backdrop(&ctx->backdrop, (float)params->width / (float)params->height);
    draw_ground(&ctx->ground, &cam, lo, hi, ss);

    glEnable(GL_DEPTH_TEST);
    glUseProgram(ctx->model.id);
    glUniformMatrix4fv(ctx->model.view_projection, 1, GL_FALSE, cam.view_projection.m);
    glUniform1i(ctx->model.texture, 0);
    glUniform1i(ctx->model.flip_v, (params->faults & W3DC_RENDER_FAULT_FLIP_V) != 0);
    set_lights(&ctx->model, &cam);
    if (ctx->texture_serial != scene->serial) {
        glDeleteTextures((GLsizei)ctx->ntextures, ctx->textures);
        for (uint32_t i = 0; i < scene->ntextures; i++)
            ctx->textures[i] = scene->textures[i].rgba ? upload_texture(&scene->textures[i]) : 0;
        ctx->ntextures = scene->ntextures;
        ctx->texture_serial = scene->serial;
    }
    glDepthFunc(GL_LEQUAL);
    /* Opaque sub-meshes first; then transparent ones blended over them,
     * testing depth without writing it. */
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) {
            glEnable(GL_BLEND);
            glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
            glDepthMask(GL_FALSE);
        }
        posed = ctx->posed;
        for (uint32_t i = 0; i < scene->nshapes; i++) {
            draw_shape(&ctx->model, &scene->shapes[i], posed, ctx->textures, params->faults,
                       pass);
            posed += (size_t)scene->shapes[i].mesh.vertex_count * 6;
        }
    }
    glDisable(GL_BLEND);
    glDepthMask(GL_TRUE);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, (GLsizei)sw, (GLsizei)sh, GL_RGBA, GL_UNSIGNED_BYTE, ctx->samples);
    keep = (size_t)sw * sh <= KEEP_SAMPLES;
    if (!keep)
        set_target_size(ctx, 0, 0);
    gl_error = glGetError();
    w3dc__gl_unbind(ctx->gl);
    if (gl_error == GL_NO_ERROR)
        downsample(ctx->samples, ss, params->width, params->height, rgb);
    if (!keep) {
        free(ctx->samples);
        ctx->samples = NULL;
        ctx->samples_cap = 0;
    }
    if (gl_error != GL_NO_ERROR)
        return w3dc__render_fail(err, W3DC_RENDER_GL_ERROR, "GL error 0x%04x", gl_error);
    return 0;
}

int w3dc_render_poster(struct w3dc_render_context *ctx, const struct w3dc_render_scene *scene,
                       const struct w3dc_render_params *params, uint8_t **png, size_t *size,
                       struct w3dc_render_error *err)
{
    uint8_t *rgb;
    int rc = check_params(params, err);
    *png = NULL;
    *size = 0;
    if (rc != 0)
        return rc;
    rgb = malloc((size_t)params->width * params->height * 3);
    if (!rgb)
        return w3dc__render_fail(err, W3DC_RENDER_NO_MEMORY, "out of memory");
    rc = w3dc_render_pixels(ctx, scene, params, rgb, err);
    if (rc == 0 && w3dc__png_encode(rgb, params->width, params->height, 3, png, size) != 0)
        rc = w3dc__render_fail(err, W3DC_RENDER_ENCODE_FAILED, "PNG encoding failed");
    free(rgb);
    return rc;
}

/* Loading a scene: the package, its meshes, textures, skeleton and clip.
 * All decoding is the decoders' (package.h, sc3dmc.h, vbuf.h, anm.h,
 * pose.h); this file strings them together, and holds the module's only
 * file I/O (the folder reader at the end). */
#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "image.h"
#include "package.h"
#include "file.h"
#include "pose.h"
#include "render.h"
#include "scene.h"
#include "vbuf.h"

#define DEFAULT_MAX_TEXTURE_SIDE 8192

struct loader {
    w3dc_render_read_fn read;
    void *read_user;
    const struct w3dc_render_load_options *opt;
    struct w3dc_render_error *err;
    struct w3dc_render_scene *scene;
    char (*texture_names)[256];  /* W3DC__MAX_TEXTURES, to share a texture */
};

static void warnf(const struct loader *l, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static void warnf(const struct loader *l, const char *fmt, ...)
{
    char msg[320];
    va_list ap;
    if (!l->opt || !l->opt->warn)
        return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    l->opt->warn(l->opt->warn_user, msg);
}

static int read_file(struct loader *l, const char *name, uint8_t **data, size_t *size)
{
    char msg[200] = "read failed";
    if (l->read(l->read_user, name, data, size, msg, sizeof msg) != 0)
        return w3dc__render_fail(l->err, W3DC_RENDER_IO, "%s: %s", name, msg);
    return 0;
}

/* Smooth vertex normals for a stream without any: the area-weighted sum of
 * the normals of the triangles around each vertex. */
static float *compute_normals(const struct w3dc_vbuf_mesh *m)
{
    float *n = calloc((size_t)m->vertex_count * 3 + 1, sizeof *n);
    if (!n)
        return NULL;
    for (uint32_t t = 0; t + 2 < m->index_count; t += 3) {
        uint32_t v[3];
        float e1[3], e2[3], f[3];
        for (int k = 0; k < 3; k++)
            v[k] = m->index_size == 2 ? m->indices16[t + k] : m->indices32[t + k];
        for (int c = 0; c < 3; c++) {
            e1[c] = m->positions[3 * v[1] + c] - m->positions[3 * v[0] + c];
            e2[c] = m->positions[3 * v[2] + c] - m->positions[3 * v[0] + c];
        }
        f[0] = e1[1] * e2[2] - e1[2] * e2[1];
        f[1] = e1[2] * e2[0] - e1[0] * e2[2];
        f[2] = e1[0] * e2[1] - e1[1] * e2[0];
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++)
                n[3 * v[k] + c] += f[c];
    }
    for (uint32_t i = 0; i < m->vertex_count; i++) {
        float *p = n + 3 * i, len = sqrtf(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        if (len > 0)
            for (int c = 0; c < 3; c++)
                p[c] /= len;
        else
            p[2] = 1;  /* an unused vertex: any unit vector */
    }
    return n;
}

/* Decodes shape->mesh from an SC3DMC stream.  nbones and nmaterials bound
 * the Table 1 indices. */
static int load_mesh(struct loader *l, struct w3dc__shape *shape, const char *name,
                     uint32_t nbones, uint32_t nmaterials)
{
    struct w3dc_sc3dmc_mesh mesh = {0};
    struct w3dc_sc3dmc_error serr = {0};
    uint8_t *data = NULL;
    size_t size, vsize;
    int rc = read_file(l, name, &data, &size);
    if (rc != 0)
        return rc;
    char why[200] = "";
    if (l->opt && l->opt->check_mesh &&
        l->opt->check_mesh(l->opt->check_user, data, size, why, sizeof why) != 0) {
        free(data);
        return w3dc__render_fail(l->err, W3DC_RENDER_OVER_LIMIT, "%s: %s", name, why);
    }
    rc = w3dc_sc3dmc_decode(data, size, l->opt ? l->opt->limits : NULL, NULL, &mesh, &serr);
    if (rc == W3DC_SC3DMC_OK)
        rc = w3dc_vbuf_from_sc3dmc(&mesh, nbones, nmaterials, &shape->vbuf, &vsize, &serr);
    free(data);
    w3dc_sc3dmc_mesh_free(&mesh);
    if (rc != W3DC_SC3DMC_OK)
        return w3dc__render_fail(l->err,
                                 rc == W3DC_SC3DMC_NO_MEMORY  ? W3DC_RENDER_NO_MEMORY
                                 : rc == W3DC_SC3DMC_OVER_LIMIT ? W3DC_RENDER_OVER_LIMIT
                                                                : W3DC_RENDER_BAD_MESH,
                                 "%s: %s", name, serr.message[0] ? serr.message
                                                                 : w3dc_sc3dmc_strerror(rc));
    if (w3dc_vbuf_mesh_read(shape->vbuf, vsize, &shape->mesh) != W3DC_VBUF_OK)
        return w3dc__render_fail(l->err, W3DC_RENDER_BAD_MESH, "%s: W3DV does not read back",
                                 name);
    if (!shape->mesh.normals) {
        shape->normals = compute_normals(&shape->mesh);
        if (!shape->normals)
            return w3dc__render_fail(l->err, W3DC_RENDER_NO_MEMORY, "%s: out of memory", name);
        shape->mesh.normals = shape->normals;
    }
    return 0;
}

/* The index of the texture file `name` in the scene, loading it on first
 * use; -1 (with a warning) when it cannot be read or decoded, whatever the
 * reason, so that the sub-mesh is drawn with its diffuse colour. */
static int texture_index(struct loader *l, const char *name)
{
    struct w3dc_render_scene *s = l->scene;
    struct w3dc__texture *t;
    uint32_t max_side = l->opt && l->opt->max_texture_side ? l->opt->max_texture_side
                                                            : DEFAULT_MAX_TEXTURE_SIDE;
    uint8_t *data;
    size_t size;
    char msg[200] = "read failed";
    int index = -1;
    for (uint32_t i = 0; i < s->ntextures; i++)
        if (strcmp(l->texture_names[i], name) == 0)
            return s->textures[i].rgba ? (int)i : -1;
    if (s->ntextures == W3DC__MAX_TEXTURES || strlen(name) >= sizeof l->texture_names[0]) {
        warnf(l, "texture %s: skipped (more than %d textures, or a long name)", name,
              W3DC__MAX_TEXTURES);
        return -1;
    }
    t = &s->textures[s->ntextures];
    snprintf(l->texture_names[s->ntextures], sizeof l->texture_names[0], "%s", name);
    s->ntextures++;
    if (l->read(l->read_user, name, &data, &size, msg, sizeof msg) != 0) {
        warnf(l, "texture %s: %s; drawn without it", name, msg);
        return -1;
    }
    if (w3dc__image_decode(data, size, 4, max_side, &t->rgba, &t->width, &t->height, msg,
                           sizeof msg) != 0)
        warnf(l, "texture %s: %s; drawn without it", name, msg);
    else
        index = (int)(s->ntextures - 1);
    free(data);
    return index;
}

/* ---- skeleton and clip ---------------------------------------------------- */

struct w3dc__skin {
    struct w3dc_anm_bone *bones;         /* anm's, which skeleton points to */
    struct w3dc_anm anm;
    struct w3dc_pose_skeleton skeleton;
    struct w3dc_pose_clip clip;          /* the first stream; no keys = the
                                            initial pose */
    uint16_t *joints;                    /* 4 per vertex: boneIDs, widened
                                            when the W3DV holds bytes */
};

static void skin_free(struct w3dc__skin *skin)
{
    if (!skin)
        return;
    w3dc_pose_clip_free(&skin->clip);
    w3dc_pose_skeleton_free(&skin->skeleton);
    free(skin->bones);
    free(skin->joints);
    free(skin);
}

static double skin_duration(const struct w3dc__skin *skin)
{
    const struct w3dc_pose_clip *c = &skin->clip;
    return c->fps_num ? (double)c->num_frames * c->fps_den / c->fps_num : 0;
}

/* The skeleton of `a` and the clip of its first stream. */
static int load_skin(struct loader *l, const struct w3dc_package_animation *a,
                     struct w3dc__skin **out)
{
    struct w3dc__skin *skin = calloc(1, sizeof *skin);
    struct w3dc_anm_error aerr = {0};
    struct w3dc_pose_error perr = {0};
    uint8_t *data = NULL;
    size_t size, nbones = 0;
    int rc;
    *out = NULL;
    if (!skin)
        return w3dc__render_fail(l->err, W3DC_RENDER_NO_MEMORY, "out of memory");
    rc = read_file(l, a->anm_filename, &data, &size);
    if (rc != 0)
        goto fail;
    if (w3dc_anm_probe(data, size, NULL, &nbones, &aerr) != 0 ||
        !(skin->bones = calloc(nbones, sizeof *skin->bones)) ||
        w3dc_anm_parse(data, size, NULL, skin->bones, nbones, &skin->anm, &aerr) != 0 ||
        w3dc_pose_skeleton_init(&skin->skeleton, &skin->anm, &perr) != 0) {
        rc = w3dc__render_fail(l->err, skin->bones || aerr.result ? W3DC_RENDER_BAD_SKELETON
                                                                  : W3DC_RENDER_NO_MEMORY,
                               "%s: %s", a->anm_filename,
                               aerr.result ? aerr.message : w3dc_pose_strerror(perr.result));
        goto fail;
    }
    free(data);
    data = NULL;
    if (a->stream_count > 0) {
        const char *name = a->streams[0].file_name;
        rc = read_file(l, name, &data, &size);
        if (rc != 0)
            goto fail;
        if (w3dc_pose_clip_decode(&skin->clip, &skin->skeleton, data, size, NULL, &perr) != 0) {
            rc = w3dc__render_fail(l->err, W3DC_RENDER_BAD_ANIMATION, "%s: %s%s%s", name,
                                   w3dc_pose_strerror(perr.result),
                                   perr.bba_result ? ": " : "",
                                   perr.bba_result ? w3dc_bba_strerror(perr.bba_result) : "");
            goto fail;
        }
        free(data);
    } else {
        /* No stream: the initial pose (a clip without keys). */
        skin->clip.skeleton = &skin->skeleton;
    }
    *out = skin;
    return 0;
fail:
    free(data);
    skin_free(skin);
    return rc;
}

/* The boneIDs of the shape's vertices as pose.h takes them (uint16). */
static int widen_joints(struct loader *l, struct w3dc__shape *shape)
{
    const struct w3dc_vbuf_mesh *m = &shape->mesh;
    size_t n = (size_t)m->vertex_count * 4;
    if (!m->weights) {
        warnf(l, "an animated shape's mesh has no bone weights; drawn unskinned");
        skin_free(shape->skin);
        shape->skin = NULL;
        return 0;
    }
    if (m->joints16)
        return 0;
    shape->skin->joints = malloc(n * sizeof *shape->skin->joints + 1);
    if (!shape->skin->joints)
        return w3dc__render_fail(l->err, W3DC_RENDER_NO_MEMORY, "out of memory");
    for (size_t i = 0; i < n; i++)
        shape->skin->joints[i] = m->joints8[i];
    return 0;
}

/* Scratch of w3dc__skin_apply: a pose, then global, skinning and normal
 * matrices, per bone. */
size_t w3dc__skin_scratch(const struct w3dc__skin *skin)
{
    return skin->skeleton.bone_count * (sizeof(struct w3dc_pose_trs) + 3 * sizeof(w3dc_mat4));
}

void w3dc__skin_apply(const struct w3dc__shape *shape, double time, void *scratch, float *pos,
                      float *nrm)
{
    const struct w3dc__skin *skin = shape->skin;
    const struct w3dc_vbuf_mesh *m = &shape->mesh;
    size_t n = skin->skeleton.bone_count;
    struct w3dc_pose_trs *pose = scratch;
    w3dc_mat4 *global = (w3dc_mat4 *)(pose + n), *k = global + n, *normal = k + n;
    w3dc_pose_clip_sample(&skin->clip, w3dc_pose_clip_frame_at(&skin->clip, time, 1), pose);
    w3dc_pose_matrices(&skin->skeleton, pose, global, k);
    w3dc_pose_normal_matrices(k, n, normal);
    w3dc_pose_skin(&skin->skeleton, k, normal, m->vertex_count, m->positions, m->normals,
                   skin->joints ? skin->joints : m->joints16, m->weights, pos, nrm);
}

static void material_from_package(const struct w3dc_package_material *pm,
                                  struct w3dc__material *m)
{
    for (int c = 0; c < 3; c++) {
        m->diffuse[c] = (float)pm->diffuse[c];
        m->emissive[c] = (float)pm->emissive[c];
        m->specular[c] = (float)pm->specular[c];
    }
    m->ambient = (float)pm->ambient;
    m->shininess = (float)pm->shininess;
    m->transparency = (float)pm->transparency;
    m->texture = -1;
}

static int load_shape(struct loader *l, const struct w3dc_package_shape *ps,
                      struct w3dc__shape *shape)
{
    /* Joints are boneIDs (BBA.md §6.5), so they are bounded by the ID
     * range, not by the bone count. */
    uint32_t nbones = W3DC_ANM_MAX_BONE_ID + 1;
    int rc;
    for (int k = 0; k < 16; k++)
        shape->transform.m[k] = (float)ps->transform[k];
    shape->materials = calloc(ps->material_count, sizeof *shape->materials);
    if (!shape->materials)
        return w3dc__render_fail(l->err, W3DC_RENDER_NO_MEMORY, "out of memory");
    shape->nmaterials = (uint32_t)ps->material_count;  /* <= package max_materials */
    for (size_t i = 0; i < ps->material_count; i++) {
        material_from_package(&ps->materials[i], &shape->materials[i]);
        if (ps->materials[i].texture)
            shape->materials[i].texture = texture_index(l, ps->materials[i].texture);
    }
    rc = load_mesh(l, shape, ps->filename, ps->animation ? nbones : 0, shape->nmaterials);
    if (rc != 0 || !ps->animation)
        return rc;
    rc = load_skin(l, ps->animation, &shape->skin);
    return rc != 0 ? rc : widen_joints(l, shape);
}

int w3dc_render_scene_load(const void *package, size_t size, w3dc_render_read_fn read,
                           void *read_user, const struct w3dc_render_load_options *options,
                           struct w3dc_render_scene **out, struct w3dc_render_error *err)
{
    struct w3dc_package pkg = {0};
    struct w3dc_package_report report;
    char (*names)[256] = NULL;
    struct loader l = {read, read_user, options, err, NULL, NULL};
    int rc = w3dc_package_parse(package, size, NULL, &pkg, &report);
    *out = NULL;
    if (rc != W3DC_PACKAGE_OK) {
        rc = w3dc__render_fail(err,
                               rc == W3DC_PACKAGE_NO_MEMORY ? W3DC_RENDER_NO_MEMORY
                                                            : W3DC_RENDER_BAD_PACKAGE,
                               "package: %s%s%s%s%s", w3dc_package_strerror(rc),
                               report.count ? ": " : "", report.count ? report.items[0].path : "",
                               report.count && report.items[0].path[0] ? ": " : "",
                               report.count ? report.items[0].message : "");
        goto done;
    }
    l.scene = calloc(1, sizeof *l.scene);
    names = calloc(W3DC__MAX_TEXTURES, sizeof *names);
    if (l.scene)
        l.scene->shapes = calloc(pkg.shape_count, sizeof *l.scene->shapes);
    if (l.scene)
        l.scene->textures = calloc(W3DC__MAX_TEXTURES, sizeof *l.scene->textures);
    if (!l.scene || !names || !l.scene->shapes || !l.scene->textures) {
        rc = w3dc__render_fail(err, W3DC_RENDER_NO_MEMORY, "out of memory");
        goto done;
    }
    l.texture_names = names;
    for (size_t i = 0; i < pkg.shape_count; i++) {
        l.scene->nshapes++;
        rc = load_shape(&l, &pkg.shapes[i], &l.scene->shapes[i]);
        if (rc != 0)
            goto done;
    }
    {
        static atomic_uint_least64_t serials;
        l.scene->serial = atomic_fetch_add(&serials, 1) + 1;  /* 0: no scene */
    }
    *out = l.scene;
    l.scene = NULL;
done:
    w3dc_render_scene_free(l.scene);
    free(names);
    w3dc_package_free(&pkg);
    return rc;
}

void w3dc_render_scene_free(struct w3dc_render_scene *scene)
{
    if (!scene)
        return;
    for (uint32_t i = 0; i < scene->nshapes; i++) {
        struct w3dc__shape *s = &scene->shapes[i];
        free(s->vbuf);
        free(s->normals);
        free(s->materials);
        skin_free(s->skin);
    }
    for (uint32_t i = 0; i < scene->ntextures; i++)
        free(scene->textures[i].rgba);  /* stb_image allocates with malloc */
    free(scene->shapes);
    free(scene->textures);
    free(scene);
}

void w3dc_render_scene_info(const struct w3dc_render_scene *scene,
                            struct w3dc_render_scene_info *info)
{
    memset(info, 0, sizeof *info);
    info->shapes = scene->nshapes;
    for (int c = 0; c < 3; c++) {
        info->bbox_min[c] = INFINITY;
        info->bbox_max[c] = -INFINITY;
    }
    for (uint32_t i = 0; i < scene->ntextures; i++)
        info->textures += scene->textures[i].rgba != NULL;
    for (uint32_t i = 0; i < scene->nshapes; i++) {
        const struct w3dc__shape *s = &scene->shapes[i];
        info->vertices += s->mesh.vertex_count;
        info->triangles += s->mesh.index_count / 3;
        info->submeshes += s->mesh.submesh_count;
        if (s->skin) {
            info->bones += (uint32_t)s->skin->skeleton.bone_count;
            info->clip_seconds = fmax(info->clip_seconds, skin_duration(s->skin));
        }
        for (int k = 0; k < 8; k++) {
            float corner[3], w[3];
            for (int c = 0; c < 3; c++)
                corner[c] = (k >> c) & 1 ? s->mesh.bbox_max[c] : s->mesh.bbox_min[c];
            w3dc_mat4_transform_point(&s->transform, corner, w);
            for (int c = 0; c < 3; c++) {
                info->bbox_min[c] = fminf(info->bbox_min[c], w[c]);
                info->bbox_max[c] = fmaxf(info->bbox_max[c], w[c]);
            }
        }
    }
}

/* ---- the package folder: the module's only file I/O ----------------------- */

static int read_path(const char *path, uint8_t **data, size_t *size, char *msg, size_t msg_size)
{
    const char *why;
    if (w3dc_file_read(path, SIZE_MAX - 1, 0, data, size, NULL, &why) == 0)
        return 0;
    snprintf(msg, msg_size, "%s", why);
    return -1;
}

/* Reads the files a package names from its folder; names that the package
 * rules refuse (absolute, "..", schemes, ...) never reach the file system. */
static int folder_read(void *user, const char *name, uint8_t **data, size_t *size, char *msg,
                       size_t msg_size)
{
    const char *dir = user, *problem = w3dc_package_url_problem(name);
    char path[4096];
    if (problem) {
        snprintf(msg, msg_size, "refused file name: %s", problem);
        return -1;
    }
    if (w3dc_package_resolve(dir, name, path, sizeof path) != W3DC_PACKAGE_OK) {
        snprintf(msg, msg_size, "path too long");
        return -1;
    }
    return read_path(path, data, size, msg, msg_size);
}

int w3dc_render_scene_load_file(const char *path, const struct w3dc_render_load_options *options,
                                struct w3dc_render_scene **scene, struct w3dc_render_error *err)
{
    char dir[4096], msg[200];
    const char *slash = strrchr(path, '/');
    size_t dir_len = slash ? (size_t)(slash - path) + (slash == path) : 0;  /* "/x.json" */
    uint8_t *json;
    size_t size;
    int rc;
    *scene = NULL;
    if (dir_len >= sizeof dir)
        return w3dc__render_fail(err, W3DC_RENDER_IO, "%s: path too long", path);
    memcpy(dir, path, dir_len);
    dir[dir_len] = '\0';
    if (read_path(path, &json, &size, msg, sizeof msg) != 0)
        return w3dc__render_fail(err, W3DC_RENDER_IO, "%s", msg);  /* the caller has the path */
    rc = w3dc_render_scene_load(json, size, folder_read, dir, options, scene, err);
    free(json);
    return rc;
}

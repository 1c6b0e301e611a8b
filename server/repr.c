#include "repr.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anm.h"
#include "sc3dmc.h"
#include "vbuf.h"

int w3dc_repr_available(enum w3dc_kind kind)
{
    return kind == W3DC_KIND_MESH || kind == W3DC_KIND_SKELETON;
}

const char *w3dc_repr_format(enum w3dc_kind kind)
{
    return kind == W3DC_KIND_MESH ? "w3dv" : "w3ds";
}

const char *w3dc_repr_type(enum w3dc_kind kind)
{
    /* docs/VBUF.md */
    return kind == W3DC_KIND_MESH ? "application/vnd.w3dc.vbuf" : "application/vnd.w3dc.skeleton";
}

#define W3DC_REPR__STR(x) #x
#define W3DC_REPR__XSTR(x) W3DC_REPR__STR(x)

const char *w3dc_repr_tag(enum w3dc_kind kind)
{
    /* The container version is part of every cache key and ETag, so a new
     * container version never meets an old cached form. */
    return kind == W3DC_KIND_MESH ? "w3dv" W3DC_REPR__XSTR(W3DC_VBUF_VERSION)
                                  : "w3ds" W3DC_REPR__XSTR(W3DC_VBUF_VERSION);
}

static int build_mesh(const unsigned char *data, size_t size, uint32_t nbones,
                      uint32_t nmaterials, const struct w3dc_repr_limits *limits,
                      struct w3dc_buf **out, char *msg, size_t msgsize)
{
    struct w3dc_sc3dmc_limits lim = W3DC_SC3DMC_LIMITS_DEFAULT;
    lim.max_vertices = limits->max_vertices;
    lim.max_bytes = limits->max_bytes;
    struct w3dc_sc3dmc_info info;
    struct w3dc_sc3dmc_error e = {0};
    int rc = w3dc_sc3dmc_probe(data, size, &lim, &info, &e);
    if (rc == W3DC_SC3DMC_OK && info.output_bytes + info.scratch_bytes > limits->max_bytes) {
        snprintf(msg, msgsize, "decoding needs %zu bytes, over the server's limit of %llu",
                 info.output_bytes + info.scratch_bytes, (unsigned long long)limits->max_bytes);
        return 422;
    }
    struct w3dc_sc3dmc_mesh mesh = {0};
    if (rc == W3DC_SC3DMC_OK)
        rc = w3dc_sc3dmc_decode(data, size, &lim, NULL, &mesh, &e);
    unsigned char *bytes = NULL;
    size_t n = 0;
    if (rc == W3DC_SC3DMC_OK)
        rc = w3dc_vbuf_from_sc3dmc(&mesh, nbones, nmaterials, &bytes, &n, &e);
    w3dc_sc3dmc_mesh_free(&mesh);
    if (rc != W3DC_SC3DMC_OK) {
        if (rc == W3DC_SC3DMC_OVER_LIMIT && info.ncoord > limits->max_vertices)
            snprintf(msg, msgsize, "the mesh has %u vertices, over the server's limit of %u",
                     info.ncoord, limits->max_vertices);
        else
            snprintf(msg, msgsize, "mesh: %s", e.message[0] ? e.message : w3dc_sc3dmc_strerror(rc));
        return rc == W3DC_SC3DMC_NO_MEMORY ? 500 : 422;
    }
    *out = w3dc_buf_copy(bytes, n);
    free(bytes);
    if (!*out) {
        snprintf(msg, msgsize, "out of memory");
        return 500;
    }
    return 0;
}

static int build_skeleton(const unsigned char *data, size_t size, struct w3dc_buf **out,
                          char *msg, size_t msgsize)
{
    struct w3dc_anm_error e = {0};
    struct w3dc_anm anm = {0};
    size_t nbones = 0;
    struct w3dc_anm_bone *bones = NULL;
    int32_t *parents = NULL;
    w3dc_mat4 *local = NULL, *inverse = NULL;
    int status = 422;
    int rc = w3dc_anm_probe(data, size, NULL, &nbones, &e);
    if (rc == 0) {
        bones = calloc(nbones, sizeof *bones);
        parents = calloc(nbones, sizeof *parents);
        local = calloc(nbones, sizeof *local);
        inverse = calloc(nbones, sizeof *inverse);
        if (!bones || !parents || !local || !inverse) {
            snprintf(msg, msgsize, "out of memory");
            status = 500;
            goto done;
        }
        rc = w3dc_anm_parse(data, size, NULL, bones, nbones, &anm, &e);
    }
    if (rc == 0)
        rc = w3dc_anm_hierarchy(&anm, parents, NULL, &e);
    if (rc == 0)
        rc = w3dc_anm_bind(&anm, local, NULL, inverse, &e);
    if (rc != 0) {
        snprintf(msg, msgsize, "skeleton: %s", e.message[0] ? e.message : w3dc_anm_strerror(rc));
        goto done;
    }
    /* w3dc_mat4 is exactly 16 floats, column-major, as W3DS stores them. */
    struct w3dc_vbuf_skeleton sk = {(uint32_t)nbones, parents, local[0].m, inverse[0].m};
    size_t n = 0;
    if ((rc = w3dc_vbuf_skeleton_size(&sk, &n)) != 0 || !(*out = w3dc_buf_new(n)) ||
        (rc = w3dc_vbuf_skeleton_write(&sk, (*out)->data, n)) != 0) {
        snprintf(msg, msgsize, "skeleton: %s", rc ? w3dc_vbuf_strerror(rc) : "out of memory");
        status = rc ? 422 : 500;
        w3dc_buf_unref(*out);
        *out = NULL;
        goto done;
    }
    status = 0;
done:
    free(bones);
    free(parents);
    free(local);
    free(inverse);
    return status;
}

int w3dc_repr_build(enum w3dc_kind kind, const unsigned char *data, size_t size,
                    uint32_t nbones, uint32_t nmaterials,
                    const struct w3dc_repr_limits *limits, struct w3dc_buf **out,
                    char *msg, size_t msgsize)
{
    *out = NULL;
    switch (kind) {
    case W3DC_KIND_MESH:
        return build_mesh(data, size, nbones, nmaterials, limits, out, msg, msgsize);
    case W3DC_KIND_SKELETON:
        return build_skeleton(data, size, out, msg, msgsize);
    default:
        snprintf(msg, msgsize, "this file has no decoded representation");
        return 400;
    }
}

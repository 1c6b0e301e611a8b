#include "repr.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anm.h"
#include "bba.h"
#include "pose.h"
#include "sc3dmc.h"
#include "stream.h"
#include "vbuf.h"

int w3dc_repr_available(enum w3dc_kind kind)
{
    return kind == W3DC_KIND_MESH || kind == W3DC_KIND_SKELETON || kind == W3DC_KIND_ANIMATION;
}

const char *w3dc_repr_format(enum w3dc_kind kind)
{
    return kind == W3DC_KIND_MESH ? "w3dv" : kind == W3DC_KIND_SKELETON ? "w3ds" : "w3da";
}

const char *w3dc_repr_type(enum w3dc_kind kind)
{
    /* docs/VBUF.md */
    return kind == W3DC_KIND_MESH       ? "application/vnd.w3dc.vbuf"
           : kind == W3DC_KIND_SKELETON ? "application/vnd.w3dc.skeleton"
                                        : "application/vnd.w3dc.animation";
}

#define W3DC_REPR__STR(x) #x
#define W3DC_REPR__XSTR(x) W3DC_REPR__STR(x)

const char *w3dc_repr_tag(enum w3dc_kind kind)
{
    /* The container version is part of every cache key and ETag, so a new
     * container version never meets an old cached form. */
    return kind == W3DC_KIND_MESH       ? "w3dv" W3DC_REPR__XSTR(W3DC_VBUF_VERSION)
           : kind == W3DC_KIND_SKELETON ? "w3ds" W3DC_REPR__XSTR(W3DC_VBUF_VERSION)
                                        : "w3da" W3DC_REPR__XSTR(W3DC_VBUF_VERSION);
}

/* What a mesh's decoded form holds at once, from the probe (before any
 * allocation), at the worst of its three stages: the decoder's output and
 * scratch; then the output, the W3DV conversion's scratch (vbuf_sc3dmc.c:
 * per vertex a sub-mesh index, 4 joints as u16 and u8, 4 weights; per
 * triangle its sorted u32 and u16 indices) and the W3DV; then the W3DV and
 * its copy into a shared buffer, or the W3DV and its gzip variant (never
 * larger: a larger one is not kept).  The W3DV is no larger than the
 * decoder's output (the same arrays or narrower ones, docs/VBUF.md) plus
 * its header and sub-mesh table, one entry per vertex at most. */
static uint64_t mesh_peak(const struct w3dc_sc3dmc_info *info)
{
    uint64_t v = info->ncoord, t = info->ntriangles;
    uint64_t w3dv = info->output_bytes + 4096 + 16 * v;
    uint64_t convert = v * (4 + 8 + 4 + 16) + t * 3 * (4 + 2);
    uint64_t decode = info->output_bytes + info->scratch_bytes;
    uint64_t peak = info->output_bytes + convert + w3dv;
    if (decode > peak)
        peak = decode;
    return 2 * w3dv > peak ? 2 * w3dv : peak;
}

int w3dc_repr_mesh_check(const unsigned char *data, size_t size,
                         const struct w3dc_repr_limits *limits, char *msg, size_t msgsize)
{
    struct w3dc_sc3dmc_limits lim = W3DC_SC3DMC_LIMITS_DEFAULT;
    lim.max_vertices = limits->max_vertices;
    lim.max_bytes = SIZE_MAX;  /* the bytes are checked below, with all that is held */
    struct w3dc_sc3dmc_info info;
    struct w3dc_sc3dmc_error e = {0};
    int rc = w3dc_sc3dmc_probe(data, size, &lim, &info, &e);
    if (rc == W3DC_SC3DMC_OVER_LIMIT && info.ncoord > limits->max_vertices) {
        snprintf(msg, msgsize, "the mesh has %u vertices, over the server's limit of %u",
                 info.ncoord, limits->max_vertices);
        return 422;
    }
    if (rc != W3DC_SC3DMC_OK) {
        snprintf(msg, msgsize, "mesh: %s", e.message[0] ? e.message : w3dc_sc3dmc_strerror(rc));
        return 422;
    }
    uint64_t peak = mesh_peak(&info);
    if (peak > limits->max_bytes) {
        snprintf(msg, msgsize,
                 "decoding holds %llu bytes at once (decoder output and scratch, the W3DV, its "
                 "copy and gzip variant), over the server's limit of %llu",
                 (unsigned long long)peak, (unsigned long long)limits->max_bytes);
        return 422;
    }
    return 0;
}

static int build_mesh(const unsigned char *data, size_t size, uint32_t nbones,
                      uint32_t nmaterials, const struct w3dc_repr_limits *limits,
                      struct w3dc_buf **out, char *msg, size_t msgsize)
{
    int status = w3dc_repr_mesh_check(data, size, limits, msg, msgsize);
    if (status)
        return status;
    struct w3dc_sc3dmc_limits lim = W3DC_SC3DMC_LIMITS_DEFAULT;
    lim.max_vertices = limits->max_vertices;
    lim.max_bytes = limits->max_bytes;
    struct w3dc_sc3dmc_error e = {0};
    struct w3dc_sc3dmc_mesh mesh = {0};
    int rc = w3dc_sc3dmc_decode(data, size, &lim, NULL, &mesh, &e);
    unsigned char *bytes = NULL;
    size_t n = 0;
    if (rc == W3DC_SC3DMC_OK)
        rc = w3dc_vbuf_from_sc3dmc(&mesh, nbones, nmaterials, &bytes, &n, &e);
    w3dc_sc3dmc_mesh_free(&mesh);
    if (rc != W3DC_SC3DMC_OK) {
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

/* A parsed skeleton: the ANM file's bones (what w3dc_anm keeps pointers to). */
struct skeleton {
    struct w3dc_anm anm;
    struct w3dc_anm_bone *bones;
};

static int parse_skeleton(const unsigned char *data, size_t size, struct skeleton *sk,
                          char *msg, size_t msgsize)
{
    struct w3dc_anm_error e = {0};
    size_t nbones = 0;
    memset(sk, 0, sizeof *sk);
    int rc = w3dc_anm_probe(data, size, NULL, &nbones, &e);
    if (rc == 0 && !(sk->bones = calloc(nbones, sizeof *sk->bones))) {
        snprintf(msg, msgsize, "out of memory");
        return 500;
    }
    if (rc == 0)
        rc = w3dc_anm_parse(data, size, NULL, sk->bones, nbones, &sk->anm, &e);
    if (rc != 0) {
        snprintf(msg, msgsize, "skeleton: %s", e.message[0] ? e.message : w3dc_anm_strerror(rc));
        free(sk->bones);
        sk->bones = NULL;
        return 422;
    }
    return 0;
}

static int build_skeleton(const unsigned char *data, size_t size, struct w3dc_buf **out,
                          char *msg, size_t msgsize)
{
    struct skeleton sk;
    int32_t *parents = NULL;
    w3dc_mat4 *local = NULL, *global = NULL, *inverse = NULL;
    int status = parse_skeleton(data, size, &sk, msg, msgsize);
    if (status)
        return status;
    size_t n = sk.anm.bone_count;
    status = 500;
    snprintf(msg, msgsize, "out of memory");
    /* w3dc_anm_bind asserts that every array is given. */
    if (!(parents = calloc(n, sizeof *parents)) || !(local = calloc(n, sizeof *local)) ||
        !(global = calloc(n, sizeof *global)) || !(inverse = calloc(n, sizeof *inverse)))
        goto done;
    struct w3dc_anm_error e = {0};
    int rc = w3dc_anm_hierarchy(&sk.anm, parents, NULL, &e);
    if (rc == 0)
        rc = w3dc_anm_bind(&sk.anm, local, global, inverse, &e);
    if (rc != 0) {
        snprintf(msg, msgsize, "skeleton: %s", e.message[0] ? e.message : w3dc_anm_strerror(rc));
        status = 422;
        goto done;
    }
    /* w3dc_mat4 is exactly 16 floats, column-major, as W3DS stores them. */
    struct w3dc_vbuf_skeleton vs = {(uint32_t)n, parents, local[0].m, inverse[0].m};
    size_t total = 0;
    rc = w3dc_vbuf_skeleton_size(&vs, &total);
    if (rc == 0 && !(*out = w3dc_buf_new(total)))
        goto done;  /* out of memory */
    if (rc == 0)
        rc = w3dc_vbuf_skeleton_write(&vs, (*out)->data, total);
    if (rc != 0) {
        snprintf(msg, msgsize, "skeleton: %s", w3dc_vbuf_strerror(rc));
        w3dc_buf_unref(*out);
        *out = NULL;
        status = 422;
        goto done;
    }
    status = 0;
done:
    free(sk.bones);
    free(parents);
    free(local);
    free(global);
    free(inverse);
    return status;
}

/* W3DA: the clip sampled at every output frame (BBA.md §5.6), local
 * matrices in the skeleton's order, written straight into the container
 * and, with a stream, published frame by frame.  The whole BBA stream is
 * decoded first, so every error is known before a byte is sent. */
static int build_animation(const struct w3dc_repr_input *in, const struct w3dc_repr_limits *limits,
                           struct w3dc_buf **out, char *msg, size_t msgsize)
{
    struct skeleton sk;
    struct w3dc_pose_skeleton ps = {0};
    struct w3dc_pose_clip clip = {0};
    struct w3dc_pose_trs *pose = NULL;
    struct w3dc_pose_error e = {0};
    if (!in->skeleton) {
        snprintf(msg, msgsize, "animation: the shape has no skeleton");
        return 422;
    }
    int status = parse_skeleton(in->skeleton, in->skeleton_size, &sk, msg, msgsize);
    if (status)
        return status;
    status = 422;
    if (w3dc_pose_skeleton_init(&ps, &sk.anm, &e) != 0) {
        snprintf(msg, msgsize, "animation: skeleton: %s", w3dc_pose_strerror(e.result));
        goto done;
    }
    /* Each output frame is bones x 64 bytes: cap the frames by the bytes. */
    struct w3dc_bba_limits bl = W3DC_BBA_LIMITS_DEFAULT;
    uint64_t per_frame = (uint64_t)ps.bone_count * 64u;
    if (limits->max_bytes / per_frame < bl.max_output_frames)
        bl.max_output_frames = (uint32_t)(limits->max_bytes / per_frame);
    if (w3dc_pose_clip_decode(&clip, &ps, in->data, in->size, &bl, &e) != 0) {
        snprintf(msg, msgsize, "animation: %s%s%s", w3dc_pose_strerror(e.result),
                 e.bba_result ? ": " : "", e.bba_result ? w3dc_bba_strerror(e.bba_result) : "");
        goto done;
    }
    size_t nb = ps.bone_count, nf = clip.num_frames, total = 0;
    struct w3dc_vbuf_animation va = {(uint32_t)nf, (uint32_t)nb, clip.fps_num, clip.fps_den, NULL};
    float *local = NULL;
    int rc = w3dc_vbuf_animation_size(&va, &total);
    if (rc != 0) {
        snprintf(msg, msgsize, "animation: %s", w3dc_vbuf_strerror(rc));
        goto done;
    }
    status = 500;
    snprintf(msg, msgsize, "out of memory");
    if (!(pose = calloc(nb, sizeof *pose)) || !(*out = w3dc_buf_new(total)))
        goto done;
    w3dc_vbuf_animation_begin(&va, (*out)->data, total, &local);  /* sized just above */
    size_t at = (size_t)((unsigned char *)local - (*out)->data);
    if (in->stream)
        w3dc_stream_start(in->stream, w3dc_buf_ref(*out), at);
    for (size_t f = 0; f < nf; f++) {
        w3dc_pose_clip_sample(&clip, (double)f, pose);
        for (size_t b = 0; b < nb; b++) {
            w3dc_mat4 m = w3dc_pose_local_matrix(&pose[b]);
            memcpy(local + (f * nb + b) * 16, m.m, sizeof m.m);
        }
        if (in->stream)
            w3dc_stream_fill(in->stream, f + 1 < nf ? at + (f + 1) * nb * 64 : total);
    }
    status = 0;
done:
    free(pose);
    w3dc_pose_clip_free(&clip);
    w3dc_pose_skeleton_free(&ps);
    free(sk.bones);
    return status;
}

int w3dc_repr_build(const struct w3dc_repr_input *in, const struct w3dc_repr_limits *limits,
                    struct w3dc_buf **out, char *msg, size_t msgsize)
{
    *out = NULL;
    switch (in->kind) {
    case W3DC_KIND_MESH:
        return build_mesh(in->data, in->size, in->nbones, in->nmaterials, limits, out, msg, msgsize);
    case W3DC_KIND_SKELETON:
        return build_skeleton(in->data, in->size, out, msg, msgsize);
    case W3DC_KIND_ANIMATION:
        return build_animation(in, limits, out, msg, msgsize);
    default:
        snprintf(msg, msgsize, "this file has no decoded representation");
        return 400;
    }
}

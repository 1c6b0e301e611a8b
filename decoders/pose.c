/* Poses from ANM + BBA (BBA.md §5.4-5.6, §6): see pose.h for the contract. */
#include "pose.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const messages[] = {
#define W3DC_POSE__MSG(name, msg) msg,
    W3DC_POSE_RESULTS(W3DC_POSE__MSG)
#undef W3DC_POSE__MSG
};

const char *w3dc_pose_strerror(int result)
{
    if (result < 0 || result >= W3DC_POSE_RESULT_COUNT)
        return "unknown result";
    return messages[result];
}

static int fail(struct w3dc_pose_error *err, int result, int anm_result, int bba_result,
                uint32_t frame)
{
    if (err) {
        err->result = result;
        err->anm_result = anm_result;
        err->bba_result = bba_result;
        err->frame = frame;
    }
    return result;
}

/* ------------------------------------------------------------- rotations */

static void quat_of_axis_angle(const float aa[4], double q[4])
{
    w3dc_quat r = w3dc_quat_from_axis_angle(aa[0], aa[1], aa[2], aa[3]);
    q[0] = r.x, q[1] = r.y, q[2] = r.z, q[3] = r.w;
}

/* Unit quaternion -> SFRotation (axis, angle); the identity is (0 0 1, 0). */
static void axis_angle_of_quat(const double q[4], double aa[4])
{
    double s = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    if (!(s > 0)) {
        aa[0] = 0, aa[1] = 0, aa[2] = 1, aa[3] = 0;
        return;
    }
    aa[0] = q[0] / s, aa[1] = q[1] / s, aa[2] = q[2] / s;
    aa[3] = 2 * atan2(s, q[3]);
}

/* The rotation of the upper 3x3 of m, whose columns are orthonormal
 * (Shepperd: divide by the largest of the four candidate terms). */
static void quat_of_rotation(const w3dc_mat4 *m, double q[4])
{
#define R(row, col) ((double)m->m[4 * (col) + (row)])
    double tr = R(0, 0) + R(1, 1) + R(2, 2), s, n;
    if (tr > 0) {
        s = 2 * sqrt(tr + 1);
        q[3] = s / 4;
        q[0] = (R(2, 1) - R(1, 2)) / s;
        q[1] = (R(0, 2) - R(2, 0)) / s;
        q[2] = (R(1, 0) - R(0, 1)) / s;
    } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
        s = 2 * sqrt(1 + R(0, 0) - R(1, 1) - R(2, 2));
        q[3] = (R(2, 1) - R(1, 2)) / s;
        q[0] = s / 4;
        q[1] = (R(0, 1) + R(1, 0)) / s;
        q[2] = (R(0, 2) + R(2, 0)) / s;
    } else if (R(1, 1) > R(2, 2)) {
        s = 2 * sqrt(1 + R(1, 1) - R(0, 0) - R(2, 2));
        q[3] = (R(0, 2) - R(2, 0)) / s;
        q[0] = (R(0, 1) + R(1, 0)) / s;
        q[1] = s / 4;
        q[2] = (R(1, 2) + R(2, 1)) / s;
    } else {
        s = 2 * sqrt(1 + R(2, 2) - R(0, 0) - R(1, 1));
        q[3] = (R(1, 0) - R(0, 1)) / s;
        q[0] = (R(0, 2) + R(2, 0)) / s;
        q[1] = (R(1, 2) + R(2, 1)) / s;
        q[2] = s / 4;
    }
#undef R
    n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int i = 0; i < 4; i++)
        q[i] /= n;
}

void w3dc_pose_interpolate(const struct w3dc_pose_trs *a, const struct w3dc_pose_trs *b,
                           double alpha, struct w3dc_pose_trs *out)
{
    for (int i = 0; i < 3; i++) {
        out->translation[i] = a->translation[i] + alpha * (b->translation[i] - a->translation[i]);
        out->scale[i] = a->scale[i] + alpha * (b->scale[i] - a->scale[i]);
        out->center[i] = a->center[i] + alpha * (b->center[i] - a->center[i]);
    }
    w3dc_bba_slerp(a->rotation, b->rotation, alpha, out->rotation);
    w3dc_bba_slerp(a->scale_orientation, b->scale_orientation, alpha, out->scale_orientation);
}

/* -------------------------------------------------- BBA component fields */

/* A bone's 16 BBA components (§5.3 canonical order) <-> interpolation form. */
static void fields_of_trs(const struct w3dc_pose_trs *t, unsigned order, double *v)
{
    double aa[4];
    for (int i = 0; i < 3; i++) {
        v[W3DC_BBA_TX + i] = t->translation[i];
        v[W3DC_BBA_SX + i] = t->scale[i];
        v[W3DC_BBA_CX + i] = t->center[i];
    }
    w3dc_bba_euler_from_quat(order, t->rotation, v + W3DC_BBA_R1);
    axis_angle_of_quat(t->scale_orientation, aa);
    memcpy(v + W3DC_BBA_SOX, aa, sizeof aa);
}

static void trs_of_fields(const double *v, unsigned order, struct w3dc_pose_trs *t)
{
    const float so[4] = {(float)v[W3DC_BBA_SOX], (float)v[W3DC_BBA_SOY],
                         (float)v[W3DC_BBA_SOZ], (float)v[W3DC_BBA_SOA]};
    for (int i = 0; i < 3; i++) {
        t->translation[i] = v[W3DC_BBA_TX + i];
        t->scale[i] = v[W3DC_BBA_SX + i];
        t->center[i] = v[W3DC_BBA_CX + i];
    }
    w3dc_bba_euler_to_quat(order, v + W3DC_BBA_R1, t->rotation);
    quat_of_axis_angle(so, t->scale_orientation);
}

/* ---------------------------------------------------------------- skeleton */

/* §6.3: a shear-free local matrix as translation, rotation, scale (a mirror
 * goes into a negative x scale). */
static void trs_of_matrix(const w3dc_mat4 *m, struct w3dc_pose_trs *t)
{
    w3dc_mat4 r = *m;
    double det;
    for (int c = 0; c < 3; c++) {
        const float *col = m->m + 4 * c;
        t->scale[c] = sqrt((double)col[0] * col[0] + (double)col[1] * col[1] +
                           (double)col[2] * col[2]);
        t->translation[c] = m->m[12 + c];
        t->center[c] = 0;
    }
    det = m->m[0] * ((double)m->m[5] * m->m[10] - (double)m->m[9] * m->m[6]) -
          m->m[4] * ((double)m->m[1] * m->m[10] - (double)m->m[9] * m->m[2]) +
          m->m[8] * ((double)m->m[1] * m->m[6] - (double)m->m[5] * m->m[2]);
    if (det < 0)
        t->scale[0] = -t->scale[0];
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++)
            r.m[4 * c + row] = (float)(m->m[4 * c + row] / t->scale[c]);
    quat_of_rotation(&r, t->rotation);
    t->scale_orientation[0] = t->scale_orientation[1] = t->scale_orientation[2] = 0;
    t->scale_orientation[3] = 1;
}

void w3dc_pose_skeleton_free(struct w3dc_pose_skeleton *s)
{
    free(s->parent);
    free(s->order);
    free(s->initial);
    free(s->inverse_bind);
    memset(s, 0, sizeof *s);
}

int w3dc_pose_skeleton_init(struct w3dc_pose_skeleton *s, const struct w3dc_anm *anm,
                            struct w3dc_pose_error *err)
{
    struct w3dc_anm_error aerr;
    w3dc_mat4 *local = NULL;
    size_t n = anm->bone_count;
    int r;
    memset(s, 0, sizeof *s);
    r = w3dc_anm_validate(anm, &aerr);
    if (r != W3DC_ANM_OK)
        return fail(err, W3DC_POSE_BAD_SKELETON, r, 0, 0);
    s->anm = anm;
    s->bone_count = n;
    s->parent = malloc(n * sizeof *s->parent);
    s->order = malloc(n * sizeof *s->order);
    s->initial = malloc(n * sizeof *s->initial);
    s->inverse_bind = malloc(n * sizeof *s->inverse_bind);
    local = malloc(2 * n * sizeof *local); /* local, then global matrices */
    if (!s->parent || !s->order || !s->initial || !s->inverse_bind || !local) {
        r = fail(err, W3DC_POSE_NO_MEMORY, 0, 0, 0);
        goto fail;
    }
    r = w3dc_anm_hierarchy(anm, s->parent, s->order, &aerr);
    if (r == W3DC_ANM_OK)
        r = w3dc_anm_bind(anm, local, local + n, s->inverse_bind, &aerr);
    if (r != W3DC_ANM_OK) {
        r = fail(err, W3DC_POSE_BAD_SKELETON, r, 0, 0);
        goto fail;
    }
    for (size_t i = 0; i <= W3DC_ANM_MAX_BONE_ID; i++)
        s->by_id[i] = W3DC_POSE_NO_BONE;
    for (size_t i = 0; i < n; i++) {
        const struct w3dc_xform *x = &anm->bones[i].xform;
        struct w3dc_pose_trs *t = &s->initial[i];
        s->by_id[anm->bones[i].id] = (uint16_t)i;
        if (!anm->local_coordinates) {
            trs_of_matrix(&local[i], t);
            continue;
        }
        for (int k = 0; k < 3; k++) {
            t->translation[k] = x->translation[k];
            t->scale[k] = x->scale[k];
            t->center[k] = x->center[k];
        }
        quat_of_axis_angle(x->rotation, t->rotation);
        quat_of_axis_angle(x->scale_orientation, t->scale_orientation);
    }
    free(local);
    return W3DC_POSE_OK;
fail:
    free(local);
    w3dc_pose_skeleton_free(s);
    return r;
}

/* -------------------------------------------------------------------- clip */

void w3dc_pose_clip_free(struct w3dc_pose_clip *c)
{
    free(c->key_frame);
    free(c->keys);
    free(c->bone_of);
    free(c->order_of);
    free(c->fields);
    free(c->initial_fields);
    memset(c, 0, sizeof *c);
}

int w3dc_pose_clip_init(struct w3dc_pose_clip *c, const struct w3dc_pose_skeleton *s,
                        const struct w3dc_bba_header *h, uint32_t max_keys,
                        struct w3dc_pose_error *err)
{
    size_t n = s->bone_count;
    memset(c, 0, sizeof *c);
    c->skeleton = s;
    c->fps_num = h->fps_num;
    c->fps_den = h->fps_den;
    c->max_keys = max_keys ? max_keys : UINT32_MAX;
    c->bone_of = malloc(h->num_bones * sizeof *c->bone_of);
    c->order_of = calloc(n, sizeof *c->order_of);
    c->fields = malloc(n * sizeof *c->fields);
    c->initial_fields = malloc(n * sizeof *c->initial_fields);
    if (!c->bone_of || !c->order_of || !c->fields || !c->initial_fields) {
        w3dc_pose_clip_free(c);
        return fail(err, W3DC_POSE_NO_MEMORY, 0, 0, 0);
    }
    for (unsigned i = 0; i < h->num_bones; i++) {
        unsigned id = h->bones[i].id;
        c->bone_of[i] = id <= W3DC_ANM_MAX_BONE_ID ? s->by_id[id] : W3DC_POSE_NO_BONE;
        if (c->bone_of[i] == W3DC_POSE_NO_BONE)
            c->unknown_bones++;
        else
            c->order_of[c->bone_of[i]] = h->bones[i].rotation_order;
    }
    /* §5.4: the Euler triple of the initial pose comes from the ANM
     * rotation in the bone's rotationOrder. */
    for (size_t b = 0; b < n; b++)
        fields_of_trs(&s->initial[b], c->order_of[b], c->initial_fields[b]);
    memcpy(c->fields, c->initial_fields, n * sizeof *c->fields);
    return W3DC_POSE_OK;
}

static int grow(struct w3dc_pose_clip *c)
{
    size_t n = c->skeleton->bone_count;
    uint32_t cap = c->capacity ? c->capacity : 16;
    uint32_t *kf;
    struct w3dc_pose_trs *keys;
    while (cap <= c->num_keys) {
        if (cap > UINT32_MAX / 2)
            return -1;
        cap *= 2;
    }
    if (cap > SIZE_MAX / sizeof *keys / (n ? n : 1))
        return -1;
    kf = realloc(c->key_frame, cap * sizeof *kf);
    if (!kf)
        return -1;
    c->key_frame = kf;
    keys = realloc(c->keys, (size_t)cap * n * sizeof *keys);
    if (!keys)
        return -1;
    c->keys = keys;
    c->capacity = cap;
    return 0;
}

int w3dc_pose_clip_add_frame(struct w3dc_pose_clip *c, const struct w3dc_bba_frame *f,
                             struct w3dc_pose_error *err)
{
    size_t n = c->skeleton->bone_count;
    uint64_t frame;
    if (f->skipped)
        return W3DC_POSE_OK;
    frame = (c->num_keys ? (uint64_t)c->key_frame[c->num_keys - 1] + 1 : 0) + f->key_frame_index;
    if (c->num_keys >= c->max_keys || frame >= UINT32_MAX)
        return fail(err, W3DC_POSE_OVER_LIMIT, 0, 0, c->num_keys + 1);
    if (c->num_keys == c->capacity && grow(c) != 0)
        return fail(err, W3DC_POSE_NO_MEMORY, 0, 0, c->num_keys + 1);
    if (f->type == W3DC_BBA_FRAME_I)
        memcpy(c->fields, c->initial_fields, n * sizeof *c->fields);
    for (unsigned k = 0; k < f->num_updates; k++) {
        const struct w3dc_bba_update *u = &f->updates[k];
        uint16_t b = c->bone_of[u->bone];
        if (b == W3DC_POSE_NO_BONE)
            continue;
        for (unsigned comp = 0; comp < W3DC_BBA_NUM_COMPONENTS; comp++)
            if (u->mask >> comp & 1u)
                c->fields[b][comp] = u->value[comp];
    }
    for (size_t b = 0; b < n; b++)
        trs_of_fields(c->fields[b], c->order_of[b], &c->keys[(size_t)c->num_keys * n + b]);
    c->key_frame[c->num_keys++] = (uint32_t)frame;
    c->num_frames = (uint32_t)frame + 1;
    return W3DC_POSE_OK;
}

int w3dc_pose_clip_decode(struct w3dc_pose_clip *c, const struct w3dc_pose_skeleton *s,
                          const void *data, size_t size, const struct w3dc_bba_limits *limits,
                          struct w3dc_pose_error *err)
{
    static const struct w3dc_bba_limits defaults = W3DC_BBA_LIMITS_DEFAULT;
    const unsigned char *p = data;
    struct w3dc_bba_decoder *dec = malloc(sizeof *dec);
    struct w3dc_bba_frame f;
    size_t pos = 0, used;
    int r;
    memset(c, 0, sizeof *c);
    if (!dec)
        return fail(err, W3DC_POSE_NO_MEMORY, 0, 0, 0);
    if (!limits)
        limits = &defaults;
    r = w3dc_bba_decoder_init(dec, p, size, limits, &pos);
    if (r != W3DC_BBA_OK) {
        free(dec);
        return fail(err, W3DC_POSE_BAD_STREAM, 0,
                    r == W3DC_BBA_NEED_MORE ? W3DC_BBA_TRUNCATED : r, 0);
    }
    r = w3dc_pose_clip_init(c, s, &dec->header, limits->max_output_frames, err);
    while (r == W3DC_POSE_OK && pos < size) {
        int br = w3dc_bba_decode_frame(dec, p + pos, size - pos, &used, &f);
        if (br != W3DC_BBA_OK) {
            r = fail(err, W3DC_POSE_BAD_STREAM, 0,
                     br == W3DC_BBA_NEED_MORE ? W3DC_BBA_TRUNCATED : br, dec->frames + 1);
            break;
        }
        pos += used;
        r = w3dc_pose_clip_add_frame(c, &f, err);
    }
    if (r == W3DC_POSE_OK) {
        int br = w3dc_bba_decoder_finish(dec);
        if (br != W3DC_BBA_OK)
            r = fail(err, W3DC_POSE_BAD_STREAM, 0, br, dec->frames);
    }
    w3dc_bba_decoder_free(dec);
    free(dec);
    if (r != W3DC_POSE_OK)
        w3dc_pose_clip_free(c);
    return r;
}

double w3dc_pose_clip_frame_at(const struct w3dc_pose_clip *c, double t, int loop)
{
    double f, last;
    if (c->num_frames == 0 || !isfinite(t))
        return 0;
    f = t * c->fps_num / c->fps_den;
    last = c->num_frames - 1.0;
    if (loop) {
        f = fmod(f, (double)c->num_frames);
        if (f < 0)
            f += c->num_frames;
        /* from the last frame straight back to frame 0 (§5.6) */
        return f > last ? last : f;
    }
    return f < 0 ? 0 : f > last ? last : f;
}

void w3dc_pose_clip_sample(const struct w3dc_pose_clip *c, double frame,
                           struct w3dc_pose_trs *pose)
{
    size_t n = c->skeleton->bone_count;
    const struct w3dc_pose_trs *prev;
    double prev_frame, alpha;
    uint32_t lo = 0, hi;
    if (c->num_keys == 0) {
        memcpy(pose, c->skeleton->initial, n * sizeof *pose);
        return;
    }
    if (!(frame > 0))
        frame = 0;
    if (frame > c->num_frames - 1.0)
        frame = c->num_frames - 1.0;
    /* the first key at or after `frame` */
    hi = c->num_keys - 1;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (c->key_frame[mid] < frame)
            lo = mid + 1;
        else
            hi = mid;
    }
    if (c->key_frame[lo] == frame) {
        memcpy(pose, c->keys + (size_t)lo * n, n * sizeof *pose);
        return;
    }
    /* keys before the first one: the initial pose, one frame before frame 0 */
    prev = lo ? c->keys + (size_t)(lo - 1) * n : c->skeleton->initial;
    prev_frame = lo ? c->key_frame[lo - 1] : -1.0;
    alpha = (frame - prev_frame) / (c->key_frame[lo] - prev_frame);
    for (size_t b = 0; b < n; b++)
        w3dc_pose_interpolate(&prev[b], &c->keys[(size_t)lo * n + b], alpha, &pose[b]);
}

/* ---------------------------------------------------------------- matrices */

w3dc_mat4 w3dc_pose_local_matrix(const struct w3dc_pose_trs *t)
{
    struct w3dc_xform x;
    w3dc_quat q = {(float)t->rotation[0], (float)t->rotation[1], (float)t->rotation[2],
                   (float)t->rotation[3]};
    w3dc_mat4 rot = w3dc_quat_to_mat4(q);
    double so[4];
    axis_angle_of_quat(t->scale_orientation, so);
    for (int i = 0; i < 3; i++) {
        x.translation[i] = (float)t->translation[i];
        x.center[i] = (float)t->center[i];
        x.scale[i] = (float)t->scale[i];
    }
    for (int i = 0; i < 4; i++) {
        x.scale_orientation[i] = (float)so[i];
        x.rotation[i] = 0; /* not read by compose */
    }
    return w3dc_xform_compose(&x, &rot);
}

void w3dc_pose_matrices(const struct w3dc_pose_skeleton *s, const struct w3dc_pose_trs *pose,
                        w3dc_mat4 *global, w3dc_mat4 *skin)
{
    for (size_t i = 0; i < s->bone_count; i++) {
        uint32_t b = s->order[i];
        w3dc_mat4 local = w3dc_pose_local_matrix(&pose[b]);
        /* parents come first in order[], so global[parent] is final */
        global[b] = s->parent[b] < 0 ? local : w3dc_mat4_mul(&global[s->parent[b]], &local);
        if (skin)
            skin[b] = w3dc_mat4_mul(&global[b], &s->inverse_bind[b]);
    }
}

void w3dc_pose_normal_matrices(const w3dc_mat4 *skin, size_t n, w3dc_mat4 *normal)
{
    for (size_t i = 0; i < n; i++) {
        w3dc_mat4 inv, out = w3dc_mat4_identity();
        int ok = w3dc_mat4_invert(&skin[i], &inv) == 0;
        for (int c = 0; c < 3; c++)
            for (int r = 0; r < 3; r++)
                out.m[4 * c + r] = ok ? inv.m[4 * r + c] : skin[i].m[4 * c + r];
        normal[i] = out;
    }
}

size_t w3dc_pose_skin(const struct w3dc_pose_skeleton *s, const w3dc_mat4 *skin,
                      const w3dc_mat4 *normal, size_t count, const float *positions,
                      const float *normals, const uint16_t *joints, const float *weights,
                      float *out_positions, float *out_normals)
{
    size_t dropped = 0;
    int do_normals = normals && out_normals && normal;
    for (size_t v = 0; v < count; v++) {
        const float *p = positions + 3 * v, *nv = do_normals ? normals + 3 * v : NULL;
        double sp[3] = {0, 0, 0}, sn[3] = {0, 0, 0}, total = 0;
        uint16_t bone[4];
        float w[4];
        for (int k = 0; k < 4; k++) {
            uint16_t id = joints[4 * v + k];
            w[k] = weights[4 * v + k];
            bone[k] = id <= W3DC_ANM_MAX_BONE_ID ? s->by_id[id] : W3DC_POSE_NO_BONE;
            if (w[k] != 0 && bone[k] == W3DC_POSE_NO_BONE) {
                dropped++;
                w[k] = 0;
            }
            total += w[k];
        }
        if (total == 0) {
            memmove(out_positions + 3 * v, p, 3 * sizeof *p);
            if (do_normals)
                memmove(out_normals + 3 * v, nv, 3 * sizeof *nv);
            continue;
        }
        for (int k = 0; k < 4; k++) {
            float tp[3], tn[3];
            if (w[k] == 0)
                continue;
            w3dc_mat4_transform_point(&skin[bone[k]], p, tp);
            for (int i = 0; i < 3; i++)
                sp[i] += w[k] / total * tp[i];
            if (do_normals) {
                w3dc_mat4_transform_direction(&normal[bone[k]], nv, tn);
                for (int i = 0; i < 3; i++)
                    sn[i] += w[k] / total * tn[i];
            }
        }
        for (int i = 0; i < 3; i++)
            out_positions[3 * v + i] = (float)sp[i];
        if (do_normals) {
            double len = sqrt(sn[0] * sn[0] + sn[1] * sn[1] + sn[2] * sn[2]);
            for (int i = 0; i < 3; i++)
                out_normals[3 * v + i] = (float)(len > 0 ? sn[i] / len : sn[i]);
        }
    }
    return dropped;
}

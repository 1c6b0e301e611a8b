/* Unit tests of decoders/pose: key-frame interpolation (BBA.md §5.6), the
 * initial pose and I-frames (§5.4), bone matrices (§6.1-6.4), skinning
 * (§6.5), and CesiumMan end to end (glTF clip -> ANM + BBA -> pose). */
#include <stdlib.h>

#include <cJSON.h>

#include "pose.h"
#include "test.h"

static const double pi = 3.14159265358979323846;

/* ---------------------------------------------------------------- helpers */

static struct w3dc_anm_bone make_bone(int32_t id, int32_t parent, float tx, float ty, float tz)
{
    struct w3dc_anm_bone b;
    memset(&b, 0, sizeof b);
    b.id = id;
    b.parent = parent;
    b.xform = w3dc_xform_identity();
    b.xform.translation[0] = tx, b.xform.translation[1] = ty, b.xform.translation[2] = tz;
    return b;
}

static struct w3dc_anm make_anm(struct w3dc_anm_bone *bones, size_t n)
{
    struct w3dc_anm a = {bones, n, 1, 1, 0};
    return a;
}

/* A raw (mode 0) stream of `n` frames over bones with ids 0..nb-1. */
static void encode_raw(const struct w3dc_bba_frame *frames, unsigned n, unsigned nb,
                       const uint8_t *orders, struct w3dc_bba_buffer *out)
{
    static struct w3dc_bba_header h;
    struct w3dc_bba_encoder enc;
    memset(&h, 0, sizeof h);
    h.coding_mode = W3DC_BBA_RAW;
    h.fps_num = 10;
    h.fps_den = 1;
    h.num_bones = (uint16_t)nb;
    for (unsigned b = 0; b < nb; b++) {
        h.bones[b].id = (uint16_t)b;
        h.bones[b].rotation_order = orders ? orders[b] : 0;
    }
    memset(out, 0, sizeof *out);
    w3dc_bba_encoder_init(&enc, &h, out);
    for (unsigned i = 0; i < n; i++)
        w3dc_bba_encode_frame(&enc, &frames[i], out);
    w3dc_bba_encoder_free(&enc);
}

static double qangle(const double a[4], const double b[4])
{
    double d = fabs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
    return 2 * acos(d > 1 ? 1 : d);
}

/* ------------------------------------------------------------------ tests */

TEST(pose_strerror)
{
    ASSERT_EQ_STR(w3dc_pose_strerror(W3DC_POSE_OK), "ok");
    ASSERT_EQ_STR(w3dc_pose_strerror(W3DC_POSE_RESULT_COUNT), "unknown result");
}

TEST(pose_interpolate_hand_values)
{
    const double h = sqrt(0.5);
    struct w3dc_pose_trs a = {{0, 0, 0}, {0, 0, 0, 1}, {1, 1, 1}, {0, 0, 0, 1}, {0, 0, 0}};
    struct w3dc_pose_trs b = {{2, 4, 6}, {0, 0, h, h}, {3, 1, 1}, {h, 0, 0, h}, {1, 0, 0}};
    struct w3dc_pose_trs out;
    w3dc_pose_interpolate(&a, &b, 0.25, &out);
    ASSERT_NEAR(out.translation[0], 0.5, 1e-15);
    ASSERT_NEAR(out.translation[2], 1.5, 1e-15);
    ASSERT_NEAR(out.scale[0], 1.5, 1e-15);
    ASSERT_NEAR(out.center[0], 0.25, 1e-15);
    /* a quarter of 90 degrees about Z: 22.5 degrees */
    ASSERT_NEAR(out.rotation[2], sin(pi / 16), 1e-15);
    ASSERT_NEAR(out.rotation[3], cos(pi / 16), 1e-15);
    ASSERT_NEAR(out.scale_orientation[0], sin(pi / 16), 1e-15);
    /* shortest arc: -b is the same rotation, and gives the same blend */
    for (int i = 0; i < 4; i++)
        b.rotation[i] = -b.rotation[i];
    w3dc_pose_interpolate(&a, &b, 0.25, &out);
    ASSERT_NEAR(out.rotation[2], sin(pi / 16), 1e-15);
    ASSERT_NEAR(out.rotation[3], cos(pi / 16), 1e-15);
    /* 270 degrees about Z one way is 90 the other way: halfway is -45 */
    b.rotation[2] = sin(3 * pi / 4), b.rotation[3] = cos(3 * pi / 4);
    w3dc_pose_interpolate(&a, &b, 0.5, &out);
    ASSERT_NEAR(out.rotation[2] * (out.rotation[3] < 0 ? -1 : 1), -sin(pi / 8), 1e-15);
    /* nearly equal rotations: the normalised lerp, still unit length */
    b.rotation[2] = 1e-9, b.rotation[3] = 1;
    w3dc_pose_interpolate(&a, &b, 0.5, &out);
    ASSERT_NEAR(out.rotation[3], 1, 1e-15);
    ASSERT_NEAR(out.rotation[2], 5e-10, 1e-16);
}

/* keyFrameIndex: 3 frames interpolated before a key, so keys at 0 and 4;
 * the rotation angle a3 (XYZs: about Z) goes from 0 to 80 degrees. */
TEST(pose_keyframe_interpolation)
{
    struct w3dc_anm_bone bones[2] = {make_bone(0, -1, 0, 0, 0), make_bone(1, 0, 0, 1, 0)};
    struct w3dc_anm anm = make_anm(bones, 2);
    struct w3dc_bba_update u0 = {1, 1 << W3DC_BBA_TX | 7 << W3DC_BBA_R1, {1, 0, 0, 0, 0, 0}};
    struct w3dc_bba_update u1 = {1, 1 << W3DC_BBA_TX | 1 << W3DC_BBA_R3,
                                 {5, 0, 0, 0, 0, 80 * pi / 180}};
    struct w3dc_bba_frame frames[2] = {{W3DC_BBA_FRAME_I, 0, 0, 1, &u0},
                                       {W3DC_BBA_FRAME_P, 0, 3, 1, &u1}};
    struct w3dc_bba_buffer bytes;
    struct w3dc_pose_skeleton s;
    struct w3dc_pose_clip clip;
    struct w3dc_pose_trs pose[2];
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    encode_raw(frames, 2, 2, NULL, &bytes);
    ASSERT_EQ_INT(w3dc_pose_clip_decode(&clip, &s, bytes.data, bytes.size, NULL, NULL), 0);
    ASSERT_EQ_INT(clip.num_keys, 2);
    ASSERT_EQ_INT(clip.num_frames, 5);
    ASSERT_EQ_INT(clip.key_frame[1], 4);
    for (int j = 0; j <= 4; j++) {
        w3dc_pose_clip_sample(&clip, j, pose);
        ASSERT_NEAR(pose[1].translation[0], 1 + j, 1e-6);
        ASSERT_NEAR(pose[1].translation[1], 1, 0); /* from the ANM */
        ASSERT_NEAR(pose[1].rotation[2], sin(j * 10 * pi / 180), 1e-7);
        ASSERT_NEAR(pose[1].rotation[3], cos(j * 10 * pi / 180), 1e-7);
        ASSERT_NEAR(pose[0].translation[0], 0, 0);
    }
    /* between output frames: the same rule (2.5 -> alpha 3.5/4) */
    w3dc_pose_clip_sample(&clip, 2.5, pose);
    ASSERT_NEAR(pose[1].translation[0], 3.5, 1e-6);
    ASSERT_NEAR(pose[1].rotation[2], sin(25 * pi / 180), 1e-7);
    /* clamped outside [0, 4] */
    w3dc_pose_clip_sample(&clip, 9, pose);
    ASSERT_NEAR(pose[1].translation[0], 5, 1e-6);
    w3dc_pose_clip_sample(&clip, -3, pose);
    ASSERT_NEAR(pose[1].translation[0], 1, 1e-6);
    w3dc_pose_clip_free(&clip);
    w3dc_pose_skeleton_free(&s);
    w3dc_bba_buffer_free(&bytes);
}

/* t -> frame at 10 fps over 5 frames: looping wraps, the last frame holds
 * until the wrap. */
TEST(pose_time_and_loop)
{
    struct w3dc_pose_clip clip;
    memset(&clip, 0, sizeof clip);
    clip.fps_num = 10, clip.fps_den = 1, clip.num_frames = 5;
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, 0.25, 0), 2.5, 1e-12);
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, 0.45, 0), 4, 0);
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, 7, 0), 4, 0);
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, -1, 0), 0, 0);
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, 0.45, 1), 4, 0);
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, 0.5, 1), 0, 0);
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, 0.72, 1), 2.2, 1e-9);
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, -0.1, 1), 4, 1e-12);
    clip.fps_num = 30000, clip.fps_den = 1001;
    ASSERT_NEAR(w3dc_pose_clip_frame_at(&clip, 1001.0 / 30000 * 3, 0), 3, 1e-12);
}

/* The first key interpolates from the initial pose; an I-frame returns
 * every component it does not list to the initial pose; an ANM rotation
 * survives the Euler round trip in a non-default order. */
TEST(pose_initial_pose_and_intra)
{
    struct w3dc_anm_bone bones[1] = {make_bone(7, -1, 2, 0, 0)};
    struct w3dc_anm anm = make_anm(bones, 1);
    struct w3dc_bba_update ua = {0, 1 << W3DC_BBA_TY, {0, 4}};
    struct w3dc_bba_update ub = {0, 1 << W3DC_BBA_TZ, {0, 0, 6}};
    struct w3dc_bba_frame frames[3] = {{W3DC_BBA_FRAME_I, 0, 1, 1, &ua},
                                       {W3DC_BBA_FRAME_P, 0, 0, 1, &ub},
                                       {W3DC_BBA_FRAME_I, 0, 0, 1, &ub}};
    const uint8_t orders[1] = {13};
    static struct w3dc_bba_header h;
    struct w3dc_bba_encoder enc;
    struct w3dc_bba_buffer bytes = {0};
    struct w3dc_pose_skeleton s;
    struct w3dc_pose_clip clip;
    struct w3dc_pose_trs pose[1];
    double q[4];
    bones[0].xform.rotation[0] = 1, bones[0].xform.rotation[1] = 2;
    bones[0].xform.rotation[2] = -2, bones[0].xform.rotation[3] = 2.5f;
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    h.coding_mode = W3DC_BBA_CODED;
    h.fps_num = 25, h.fps_den = 1, h.num_bones = 1;
    h.bones[0].id = 7, h.bones[0].rotation_order = orders[0];
    h.quant.nbits[W3DC_BBA_CLASS_T] = 16;
    for (int a = 0; a < 3; a++)
        h.quant.min[0][a] = -8, h.quant.max[0][a] = 8;
    ASSERT_EQ_INT(w3dc_bba_encoder_init(&enc, &h, &bytes), 0);
    for (int i = 0; i < 3; i++)
        ASSERT_EQ_INT(w3dc_bba_encode_frame(&enc, &frames[i], &bytes), 0);
    w3dc_bba_encoder_free(&enc);
    ASSERT_EQ_INT(w3dc_pose_clip_decode(&clip, &s, bytes.data, bytes.size, NULL, NULL), 0);
    ASSERT_EQ_INT(clip.num_frames, 4);
    /* frame 0: halfway from the initial pose (ty 0) to key 0 (ty 4) */
    w3dc_pose_clip_sample(&clip, 0, pose);
    ASSERT_NEAR(pose[0].translation[0], 2, 1e-6);
    ASSERT_NEAR(pose[0].translation[1], 2, 1e-3);
    w3dc_pose_clip_sample(&clip, 2, pose);
    ASSERT_NEAR(pose[0].translation[1], 4, 1e-3);
    ASSERT_NEAR(pose[0].translation[2], 6, 1e-3);
    /* the I-frame: ty back to 0, tz 6 */
    w3dc_pose_clip_sample(&clip, 3, pose);
    ASSERT_NEAR(pose[0].translation[0], 2, 1e-6);
    ASSERT_NEAR(pose[0].translation[1], 0, 0);
    ASSERT_NEAR(pose[0].translation[2], 6, 1e-3);
    /* the rotation, never sent, is the ANM's: 2.5 rad about (1, 2, -2)/3 */
    q[0] = sin(1.25) / 3, q[1] = 2 * sin(1.25) / 3, q[2] = -2 * sin(1.25) / 3, q[3] = cos(1.25);
    ASSERT_NEAR(qangle(pose[0].rotation, q), 0, 1e-6);
    w3dc_pose_clip_free(&clip);
    w3dc_pose_skeleton_free(&s);
    w3dc_bba_buffer_free(&bytes);
}

/* A stream naming a bone the skeleton lacks, streamed frame by frame. */
TEST(pose_streamed_clip)
{
    struct w3dc_anm_bone bones[1] = {make_bone(0, -1, 0, 0, 0)};
    struct w3dc_anm anm = make_anm(bones, 1);
    struct w3dc_bba_update u[2] = {{0, 1 << W3DC_BBA_TX, {3}}, {1, 1 << W3DC_BBA_TX, {9}}};
    struct w3dc_bba_frame frames[2] = {{W3DC_BBA_FRAME_I, 0, 0, 2, u},
                                       {W3DC_BBA_FRAME_P, 0, 0, 1, u + 1}};
    struct w3dc_bba_buffer bytes;
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame f;
    struct w3dc_pose_skeleton s;
    struct w3dc_pose_clip clip;
    struct w3dc_pose_trs pose[1];
    size_t pos, used;
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    encode_raw(frames, 2, 2, NULL, &bytes);
    ASSERT_EQ_INT(w3dc_bba_decoder_init(&dec, bytes.data, bytes.size, NULL, &pos), 0);
    ASSERT_EQ_INT(w3dc_pose_clip_init(&clip, &s, &dec.header, 0, NULL), 0);
    ASSERT_EQ_INT(clip.unknown_bones, 1);
    while (pos < bytes.size) {
        ASSERT_EQ_INT(w3dc_bba_decode_frame(&dec, bytes.data + pos, bytes.size - pos, &used, &f), 0);
        pos += used;
        ASSERT_EQ_INT(w3dc_pose_clip_add_frame(&clip, &f, NULL), 0);
    }
    ASSERT_EQ_INT(clip.num_frames, 2);
    w3dc_pose_clip_sample(&clip, 1, pose);
    ASSERT_NEAR(pose[0].translation[0], 3, 0);
    w3dc_bba_decoder_free(&dec);
    w3dc_pose_clip_free(&clip);
    w3dc_pose_skeleton_free(&s);
    w3dc_bba_buffer_free(&bytes);
}

TEST(pose_clip_errors)
{
    struct w3dc_anm_bone bones[2] = {make_bone(0, -1, 0, 0, 0), make_bone(1, 0, 0, 1, 0)};
    struct w3dc_anm anm = make_anm(bones, 2);
    struct w3dc_bba_update u = {0, 1 << W3DC_BBA_TX, {3}};
    struct w3dc_bba_frame frames[3] = {{W3DC_BBA_FRAME_I, 0, 0, 1, &u},
                                       {W3DC_BBA_FRAME_P, 0, 0, 1, &u},
                                       {W3DC_BBA_FRAME_P, 0, 0, 1, &u}};
    struct w3dc_bba_limits lim = W3DC_BBA_LIMITS_DEFAULT;
    struct w3dc_bba_buffer bytes;
    struct w3dc_pose_skeleton s;
    struct w3dc_pose_clip clip;
    struct w3dc_pose_error err;
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    encode_raw(frames, 3, 2, NULL, &bytes);
    ASSERT_EQ_INT(w3dc_pose_clip_decode(&clip, &s, bytes.data, bytes.size - 1, NULL, &err),
                  W3DC_POSE_BAD_STREAM);
    ASSERT_EQ_INT(err.bba_result, W3DC_BBA_TRUNCATED);
    ASSERT_EQ_INT(err.frame, 3);
    ASSERT(clip.keys == NULL);
    lim.max_output_frames = 2;
    ASSERT_EQ_INT(w3dc_pose_clip_decode(&clip, &s, bytes.data, bytes.size, &lim, &err),
                  W3DC_POSE_BAD_STREAM);
    ASSERT_EQ_INT(err.bba_result, W3DC_BBA_OVER_FRAME_LIMIT);
    w3dc_pose_skeleton_free(&s);
    w3dc_bba_buffer_free(&bytes);
    bones[1].parent = 5;
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, &err), W3DC_POSE_BAD_SKELETON);
    ASSERT_EQ_INT(err.anm_result, W3DC_ANM_BAD_PARENT);
}

/* A chain root -> child -> grandchild, listed children first: global
 * matrices by hand, identity skinning matrices at the initial pose. */
TEST(pose_matrices_hand_values)
{
    struct w3dc_anm_bone bones[3] = {make_bone(2, 1, 0, 1, 0), make_bone(1, 0, 0, 2, 0),
                                     make_bone(0, -1, 5, 0, 0)};
    struct w3dc_anm anm = make_anm(bones, 3);
    struct w3dc_pose_skeleton s;
    struct w3dc_pose_trs pose[3];
    w3dc_mat4 global[3], skin[3];
    bones[2].xform.rotation[3] = (float)(pi / 2); /* root: 90 degrees about Z */
    bones[1].xform.scale[1] = 2;
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    memcpy(pose, s.initial, sizeof pose);
    w3dc_pose_matrices(&s, pose, global, skin);
    for (int b = 0; b < 3; b++)
        for (int i = 0; i < 16; i++)
            ASSERT_NEAR(skin[b].m[i], i % 5 == 0, 1e-6);
    /* child origin: root translation + Rz(90)·(0,2,0) = (5-2, 0, 0) */
    ASSERT_NEAR(global[1].m[12], 3, 1e-6);
    ASSERT_NEAR(global[1].m[13], 0, 1e-6);
    /* grandchild: + Rz(90)·S(1,2,1)·(0,1,0) = (-2, 0, 0) more */
    ASSERT_NEAR(global[0].m[12], 1, 1e-6);
    ASSERT_NEAR(global[0].m[13], 0, 1e-6);
    /* its y axis (column 1) is the root's -x scaled by 2 */
    ASSERT_NEAR(global[0].m[4], -2, 1e-6);
    ASSERT_NEAR(global[0].m[5], 0, 1e-6);
    /* rotate the child by 90 degrees about Z: the grandchild moves */
    pose[1].rotation[2] = sqrt(0.5), pose[1].rotation[3] = sqrt(0.5);
    w3dc_pose_matrices(&s, pose, global, skin);
    /* the grandchild origin: (5,0,0) + Rz(90)·[(0,2,0) + Rz(90)·S·(0,1,0)]
     * = (5,0,0) + Rz(90)·(-2,2,0) = (3,-2,0) */
    ASSERT_NEAR(global[0].m[12], 3, 1e-6);
    ASSERT_NEAR(global[0].m[13], -2, 1e-6);
    w3dc_pose_skeleton_free(&s);
}

/* localCoordinates = 0: the file holds global transforms; the initial
 * local pose is recovered from them. */
TEST(pose_global_coordinates)
{
    struct w3dc_anm_bone bones[2] = {make_bone(0, -1, 1, 0, 0), make_bone(1, 0, 1, 3, 0)};
    struct w3dc_anm anm = make_anm(bones, 2);
    struct w3dc_pose_skeleton s;
    anm.local_coordinates = 0;
    bones[0].xform.rotation[3] = (float)(pi / 2);
    bones[1].xform.rotation[3] = (float)(pi / 2);
    bones[1].xform.scale[0] = 2;
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    /* local = G0^-1 · G1: translation Rz(-90)·(0, 3, 0) = (3, 0, 0), no
     * rotation, scale (2, 1, 1) */
    ASSERT_NEAR(s.initial[1].translation[0], 3, 1e-6);
    ASSERT_NEAR(s.initial[1].translation[1], 0, 1e-6);
    ASSERT_NEAR(s.initial[1].rotation[3], 1, 1e-6);
    ASSERT_NEAR(s.initial[1].scale[0], 2, 1e-6);
    ASSERT_NEAR(s.initial[1].scale[1], 1, 1e-6);
    ASSERT_NEAR(s.initial[0].rotation[2], sqrt(0.5), 1e-6);
    w3dc_pose_skeleton_free(&s);
}

/* Two bones, a vertex weighted 0.25/0.75 (given as 1/3 sums), one with an
 * unknown boneID, one with no weight. */
TEST(pose_skinning_hand_values)
{
    struct w3dc_anm_bone bones[2] = {make_bone(4, -1, 0, 0, 0), make_bone(9, 4, 0, 1, 0)};
    struct w3dc_anm anm = make_anm(bones, 2);
    struct w3dc_pose_skeleton s;
    struct w3dc_pose_trs pose[2];
    w3dc_mat4 global[2], skin[2], normal[2];
    const float pos[9] = {1, 1, 0, 0, 2, 0, 3, 3, 3};
    const float nrm[9] = {1, 0, 0, 1, 0, 0, 0, 0, 1};
    const uint16_t joints[12] = {4, 9, 0, 0, 9, 77, 0, 0, 4, 9, 0, 0};
    const float weights[12] = {0.5f, 1.5f, 0, 0, 1, 0.5f, 0, 0, 0, 0, 0, 0};
    float out[9], outn[9];
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    memcpy(pose, s.initial, sizeof pose);
    /* bone 9 turns 90 degrees about Z around its origin (0, 1, 0) */
    pose[1].rotation[2] = sqrt(0.5), pose[1].rotation[3] = sqrt(0.5);
    w3dc_pose_matrices(&s, pose, global, skin);
    w3dc_pose_normal_matrices(skin, 2, normal);
    ASSERT_EQ_INT(w3dc_pose_skin(&s, skin, normal, 3, pos, nrm, joints, weights, out, outn), 1);
    /* vertex 0: 0.25·(1,1,0) + 0.75·(0,2,0) [(1,1) about (0,1) -> (0,2)] */
    ASSERT_NEAR(out[0], 0.25, 1e-6);
    ASSERT_NEAR(out[1], 1.75, 1e-6);
    /* normal: 0.25·(1,0,0) + 0.75·(0,1,0), normalised */
    ASSERT_NEAR(outn[0], 0.25 / sqrt(0.625), 1e-6);
    ASSERT_NEAR(outn[1], 0.75 / sqrt(0.625), 1e-6);
    /* vertex 1: bone 9 alone (77 is no bone): (0,2) about (0,1) -> (-1,1) */
    ASSERT_NEAR(out[3], -1, 1e-6);
    ASSERT_NEAR(out[4], 1, 1e-6);
    /* vertex 2: no weight, unchanged */
    ASSERT_NEAR(out[6], 3, 0);
    ASSERT_NEAR(outn[8], 1, 0);
    /* in place */
    memcpy(out, pos, sizeof out);
    w3dc_pose_skin(&s, skin, NULL, 3, out, NULL, joints, weights, out, NULL);
    ASSERT_NEAR(out[1], 1.75, 1e-6);
    w3dc_pose_skeleton_free(&s);
}

/* ------------------------------------------- CesiumMan, glTF end to end */

/* A test-only glTF reader: the node tree, float accessors, the first skin
 * and the first animation (LINEAR channels of translation, rotation and
 * scale).  Poses are evaluated here in double, independently of xform and
 * pose. */
struct gltf_channel {
    int node, path;          /* path 0 translation, 1 rotation, 2 scale */
    const float *times, *values;
    int count;
};

struct gltf {
    cJSON *json;
    unsigned char *bin;
    size_t bin_size;
    int num_nodes;
    int parent[64];
    double trs[64][10];      /* t xyz, q xyzw, s xyz: the rest pose */
    int joints[64], num_joints;
    struct gltf_channel channels[256];
    int num_channels;
};

static int read_file(const char *path, unsigned char **data, size_t *size)
{
    FILE *f = fopen(path, "rb");
    long n;
    if (!f)
        return -1;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    rewind(f);
    *data = malloc((size_t)n + 1);
    *size = fread(*data, 1, (size_t)n, f);
    (*data)[*size] = 0;
    fclose(f);
    return *size == (size_t)n ? 0 : -1;
}

static int json_int(const cJSON *o, const char *key, int dflt)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsNumber(v) ? v->valueint : dflt;
}

/* Float accessor `index` with `comps` components; NULL unless it fits. */
static const float *gltf_floats(const struct gltf *g, int index, int comps, int *count)
{
    const cJSON *acc = cJSON_GetArrayItem(cJSON_GetObjectItem(g->json, "accessors"), index);
    const cJSON *bv;
    size_t off;
    if (!acc || json_int(acc, "componentType", 0) != 5126)
        return NULL;
    bv = cJSON_GetArrayItem(cJSON_GetObjectItem(g->json, "bufferViews"),
                            json_int(acc, "bufferView", -1));
    if (!bv || json_int(bv, "byteStride", comps * 4) != comps * 4)
        return NULL;
    *count = json_int(acc, "count", 0);
    off = (size_t)json_int(bv, "byteOffset", 0) + (size_t)json_int(acc, "byteOffset", 0);
    if (off % 4 || off + (size_t)*count * comps * 4 > g->bin_size)
        return NULL;
    return (const float *)(g->bin + off);
}

static void gltf_free(struct gltf *g)
{
    cJSON_Delete(g->json);
    free(g->bin);
}

static int gltf_load(struct gltf *g, const char *dir, const char *name)
{
    char path[8192];
    unsigned char *text;
    size_t size;
    const cJSON *nodes, *node, *anim, *ch;
    memset(g, 0, sizeof *g);
    snprintf(path, sizeof path, "%s/%s.gltf", dir, name);
    if (read_file(path, &text, &size) != 0)
        return -1;
    g->json = cJSON_Parse((const char *)text);
    free(text);
    snprintf(path, sizeof path, "%s/%s", dir,
             cJSON_GetStringValue(cJSON_GetObjectItem(
                 cJSON_GetArrayItem(cJSON_GetObjectItem(g->json, "buffers"), 0), "uri")));
    if (!g->json || read_file(path, &g->bin, &g->bin_size) != 0)
        return -1;
    nodes = cJSON_GetObjectItem(g->json, "nodes");
    g->num_nodes = cJSON_GetArraySize(nodes);
    if (g->num_nodes > 64)
        return -1;
    for (int i = 0; i < g->num_nodes; i++)
        g->parent[i] = -1;
    for (int i = 0; i < g->num_nodes; i++) {
        const cJSON *c;
        const double dflt[10] = {0, 0, 0, 0, 0, 0, 1, 1, 1, 1};
        node = cJSON_GetArrayItem(nodes, i);
        memcpy(g->trs[i], dflt, sizeof dflt);
        cJSON_ArrayForEach(c, cJSON_GetObjectItem(node, "children")) g->parent[c->valueint] = i;
        for (int k = 0; k < 3; k++) {
            const char *key[3] = {"translation", "rotation", "scale"};
            const cJSON *v = cJSON_GetObjectItem(node, key[k]);
            for (int e = 0; v && e < cJSON_GetArraySize(v); e++)
                g->trs[i][(k == 0 ? 0 : k == 1 ? 3 : 7) + e] = cJSON_GetArrayItem(v, e)->valuedouble;
        }
    }
    cJSON_ArrayForEach(node, cJSON_GetObjectItem(
                                 cJSON_GetArrayItem(cJSON_GetObjectItem(g->json, "skins"), 0),
                                 "joints")) g->joints[g->num_joints++] = node->valueint;
    anim = cJSON_GetArrayItem(cJSON_GetObjectItem(g->json, "animations"), 0);
    cJSON_ArrayForEach(ch, cJSON_GetObjectItem(anim, "channels"))
    {
        const cJSON *target = cJSON_GetObjectItem(ch, "target");
        const cJSON *sampler = cJSON_GetArrayItem(cJSON_GetObjectItem(anim, "samplers"),
                                                  json_int(ch, "sampler", -1));
        const char *p = cJSON_GetStringValue(cJSON_GetObjectItem(target, "path"));
        struct gltf_channel *c = &g->channels[g->num_channels++];
        int nt, nv;
        c->node = json_int(target, "node", -1);
        c->path = strcmp(p, "translation") == 0 ? 0 : strcmp(p, "rotation") == 0 ? 1 : 2;
        c->times = gltf_floats(g, json_int(sampler, "input", -1), 1, &nt);
        c->values = gltf_floats(g, json_int(sampler, "output", -1), c->path == 1 ? 4 : 3, &nv);
        c->count = nt;
        if (!c->times || !c->values || nt != nv || nt < 1 || c->node < 0 ||
            c->node >= g->num_nodes || g->num_channels == 256)
            return -1;
    }
    return 0;
}

/* The node TRS of the animation at time t (glTF LINEAR: lerp, and slerp
 * for rotations, clamped at both ends). */
static void gltf_node_trs(const struct gltf *g, int node, double t, double out[10])
{
    memcpy(out, g->trs[node], sizeof g->trs[node]);
    for (int i = 0; i < g->num_channels; i++) {
        const struct gltf_channel *c = &g->channels[i];
        int n = c->path == 1 ? 4 : 3, k = 0;
        double u = 0, *dst = out + (c->path == 0 ? 0 : c->path == 1 ? 3 : 7);
        const float *a, *b;
        if (c->node != node)
            continue;
        while (k + 1 < c->count && c->times[k + 1] <= t)
            k++;
        if (k + 1 < c->count && t > c->times[k])
            u = (t - c->times[k]) / (c->times[k + 1] - c->times[k]);
        a = c->values + n * k;
        b = c->values + n * (k + 1 < c->count ? k + 1 : k);
        if (c->path != 1) {
            for (int e = 0; e < n; e++)
                dst[e] = a[e] + u * (b[e] - a[e]);
        } else {
            double d = 0, s = 1, wa = 1 - u, wb = u, len = 0;
            for (int e = 0; e < 4; e++)
                d += (double)a[e] * b[e];
            if (d < 0)
                s = -1, d = -d;
            if (d < 1 - 1e-12) {
                double th = acos(d);
                wa = sin((1 - u) * th) / sin(th), wb = sin(u * th) / sin(th);
            }
            for (int e = 0; e < 4; e++)
                dst[e] = wa * a[e] + s * wb * b[e], len += dst[e] * dst[e];
            for (int e = 0; e < 4; e++)
                dst[e] /= sqrt(len);
        }
    }
}

/* Row-major 3x4 affine of a TRS, and products, in double. */
static void trs_affine(const double trs[10], double m[3][4])
{
    double x = trs[3], y = trs[4], z = trs[5], w = trs[6];
    double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                      {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                      {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            m[i][j] = r[i][j] * trs[7 + j];
        m[i][3] = trs[i];
    }
}

static void affine_mul(double a[3][4], double b[3][4], double out[3][4])
{
    double t[3][4];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++)
            t[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] + (j == 3 ? a[i][3] : 0);
    memcpy(out, t, sizeof t);
}

/* Joint j's global matrix at time t, relative to the skeleton root's
 * parent (the frame the ANM root's transform is expressed in). */
static void gltf_joint_global(const struct gltf *g, const int *joint_parent, int j, double t,
                              double out[3][4])
{
    double trs[10], local[3][4];
    gltf_node_trs(g, g->joints[j], t, trs);
    trs_affine(trs, local);
    if (joint_parent[j] < 0) {
        memcpy(out, local, sizeof local);
        return;
    }
    gltf_joint_global(g, joint_parent, joint_parent[j], t, out);
    affine_mul(out, local, out);
}

static void sample_of_trs(const double trs[10], struct w3dc_bba_trs *s)
{
    for (int k = 0; k < 3; k++) {
        s->translation[k] = trs[k];
        s->scale[k] = trs[7 + k];
    }
    for (int k = 0; k < 4; k++)
        s->rotation[k] = trs[3 + k];
}

/* CesiumMan's clip sampled at the glTF key rate (24 fps), encoded in both
 * modes, decoded, posed: every joint's global matrix at every key time is
 * within the error the encoder promises, propagated down the chain. */
TEST(pose_cesium_man_end_to_end)
{
    static struct gltf g;
    static struct w3dc_anm_bone bones[64], parsed[64];
    static struct w3dc_bba_trs initial[64], *samples;
    static unsigned char anm_bytes[64 * 87 + 64];
    int joint_parent[64], depth[64];
    const struct gltf_channel *clock;
    struct w3dc_anm anm, anm2;
    uint16_t ids[64];
    size_t written;
    double extent = 0;
    char dir[4096];
    TEST_NEED_SHARED();
    snprintf(dir, sizeof dir, "%s", test_shared_path("content/CesiumMan/glTF"));
    ASSERT_EQ_INT(gltf_load(&g, dir, "CesiumMan"), 0);
    ASSERT_EQ_INT(g.num_joints, 19);
    /* the ANM of the skin: boneIDs = joint indices, the rest pose */
    for (int j = 0; j < g.num_joints; j++) {
        const double *trs = g.trs[g.joints[j]];
        double s = sqrt(trs[3] * trs[3] + trs[4] * trs[4] + trs[5] * trs[5]);
        joint_parent[j] = -1;
        for (int k = 0; k < g.num_joints; k++)
            if (g.joints[k] == g.parent[g.joints[j]])
                joint_parent[j] = k;
        bones[j] = make_bone(j, joint_parent[j], (float)trs[0], (float)trs[1], (float)trs[2]);
        for (int k = 0; k < 3; k++) {
            bones[j].xform.scale[k] = (float)trs[7 + k];
            if (s > 0)
                bones[j].xform.rotation[k] = (float)(trs[3 + k] / s);
        }
        bones[j].xform.rotation[3] = (float)(2 * atan2(s, trs[6]));
        ids[j] = (uint16_t)j;
        sample_of_trs(trs, &initial[j]);
    }
    for (int j = 0; j < g.num_joints; j++) {
        depth[j] = 1;
        for (int p = joint_parent[j]; p >= 0; p = joint_parent[p])
            depth[j]++;
        extent = fmax(extent, sqrt(g.trs[g.joints[j]][0] * g.trs[g.joints[j]][0] +
                                   g.trs[g.joints[j]][1] * g.trs[g.joints[j]][1] +
                                   g.trs[g.joints[j]][2] * g.trs[g.joints[j]][2]));
    }
    anm = make_anm(bones, (size_t)g.num_joints);
    ASSERT_EQ_INT(w3dc_anm_write(&anm, anm_bytes, sizeof anm_bytes, &written, NULL), 0);
    ASSERT_EQ_INT(w3dc_anm_parse(anm_bytes, written, NULL, parsed, 64, &anm2, NULL), 0);

    clock = &g.channels[0];
    samples = malloc((size_t)clock->count * g.num_joints * sizeof *samples);
    for (int k = 0; k < clock->count; k++)
        for (int j = 0; j < g.num_joints; j++) {
            double trs[10];
            gltf_node_trs(&g, g.joints[j], k / 24.0, trs);
            sample_of_trs(trs, &samples[k * g.num_joints + j]);
        }
    /* modes 0 and 1, then mode 1 with key-frame reduction */
    for (unsigned run = 0; run < 3; run++) {
        unsigned mode = run > 0;
        struct w3dc_bba_animation an = {(uint16_t)g.num_joints, ids, NULL, initial,
                                        (uint32_t)clock->count, samples, 24, 1};
        struct w3dc_bba_encode_options o = {(uint8_t)mode, 24, {1e-5, 1e-4, 1e-5}, {0, 0, 0},
                                            (uint16_t)(run == 2 ? 6 : 0)};
        struct w3dc_bba_buffer bytes = {0};
        struct w3dc_pose_skeleton s;
        struct w3dc_pose_clip clip;
        struct w3dc_pose_trs pose[64];
        w3dc_mat4 global[64];
        ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &bytes, NULL), 0);
        ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm2, NULL), 0);
        ASSERT_EQ_INT(w3dc_pose_clip_decode(&clip, &s, bytes.data, bytes.size, NULL, NULL), 0);
        ASSERT_EQ_INT(clip.num_frames, clock->count);
        for (int k = 0; k < clock->count; k++) {
            double t = clock->times[k];
            w3dc_pose_clip_sample(&clip, w3dc_pose_clip_frame_at(&clip, t, 0), pose);
            w3dc_pose_matrices(&s, pose, global, NULL);
            for (int j = 0; j < g.num_joints; j++) {
                double ref[3][4];
                /* per level: each Euler angle within 1e-4 (3e-4 for the
                 * rotation; an interpolated rotation within 1e-4),
                 * translation 1e-5 per axis, scale 1e-5; the
                 * rotation error swings everything below by up to
                 * `extent` per level; 1e-5 for float matrices */
                double tol_r = depth[j] * (3 * o.max_error[1] + 3 * o.max_error[2]) + 1e-5;
                double tol_t = depth[j] * (sqrt(3) * o.max_error[0] +
                                           extent * (3 * o.max_error[1] + 3 * o.max_error[2])) +
                               1e-5;
                gltf_joint_global(&g, joint_parent, j, t, ref);
                for (int r = 0; r < 3; r++)
                    for (int c = 0; c < 4; c++)
                        ASSERT_NEAR(global[j].m[4 * c + r], ref[r][c], c == 3 ? tol_t : tol_r);
            }
        }
        w3dc_pose_clip_free(&clip);
        w3dc_pose_skeleton_free(&s);
        w3dc_bba_buffer_free(&bytes);
    }
    free(samples);
    gltf_free(&g);
}

/* The VRML Transform order of a pose entry (BBA.md §6.1), by hand: a
 * rotation about a center, and a scale along a scaleOrientation axis. */
TEST(pose_local_matrix_hand_values)
{
    const double h = sqrt(0.5);
    struct w3dc_pose_trs t = {{0, 0, 5}, {0, 0, h, h}, {1, 1, 1}, {0, 0, 0, 1}, {1, 0, 0}};
    const float p[3] = {2, 0, 0}, y[3] = {0, 1, 0}, x[3] = {1, 0, 0};
    float out[3];
    w3dc_mat4 m = w3dc_pose_local_matrix(&t);
    /* (2,0,0) turns 90 degrees about (1,0,0): (1,1,0), then up by 5 */
    w3dc_mat4_transform_point(&m, p, out);
    ASSERT_NEAR(out[0], 1, 1e-6);
    ASSERT_NEAR(out[1], 1, 1e-6);
    ASSERT_NEAR(out[2], 5, 1e-6);
    /* scale 2 along the scaleOrientation's x axis, turned 90 degrees about
     * Z: it stretches y and leaves x alone */
    t = (struct w3dc_pose_trs){{0, 0, 0}, {0, 0, 0, 1}, {2, 1, 1}, {0, 0, h, h}, {0, 0, 0}};
    m = w3dc_pose_local_matrix(&t);
    w3dc_mat4_transform_point(&m, y, out);
    ASSERT_NEAR(out[0], 0, 1e-6);
    ASSERT_NEAR(out[1], 2, 1e-6);
    w3dc_mat4_transform_point(&m, x, out);
    ASSERT_NEAR(out[0], 1, 1e-6);
    ASSERT_NEAR(out[1], 0, 1e-6);
}

/* Normals under a non-uniform scale use (K^-1)^T: scale x by 2 and the
 * normal (1,1,0)/sqrt2 of the plane x + y = c becomes (1/2, 1, 0), normalised. */
TEST(pose_normal_matrix_scale)
{
    struct w3dc_anm_bone bones[1] = {make_bone(0, -1, 0, 0, 0)};
    struct w3dc_anm anm = make_anm(bones, 1);
    struct w3dc_pose_skeleton s;
    struct w3dc_pose_trs pose[1];
    w3dc_mat4 global[1], skin[1], normal[1];
    const float pos[3] = {1, 0, 0}, nrm[3] = {(float)sqrt(0.5), (float)sqrt(0.5), 0};
    const uint16_t joints[4] = {0, 0, 0, 0};
    const float weights[4] = {1, 0, 0, 0};
    float out[3], outn[3];
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    pose[0] = s.initial[0];
    pose[0].scale[0] = 2;
    w3dc_pose_matrices(&s, pose, global, skin);
    w3dc_pose_normal_matrices(skin, 1, normal);
    ASSERT_EQ_INT(w3dc_pose_skin(&s, skin, normal, 1, pos, nrm, joints, weights, out, outn), 0);
    ASSERT_NEAR(out[0], 2, 1e-6);
    ASSERT_NEAR(outn[0], 0.5 / sqrt(1.25), 1e-6);
    ASSERT_NEAR(outn[1], 1 / sqrt(1.25), 1e-6);
    w3dc_pose_skeleton_free(&s);
}

/* Key-frame reduction: smooth motion at 30 fps, up to 10 frames left to
 * interpolation.  Fewer keys, keys at every I-frame position and at the
 * last frame, and every output frame within the promised error. */
TEST(pose_encoder_key_reduction)
{
    enum { NB = 3, NF = 90 };
    struct w3dc_anm_bone bones[NB] = {make_bone(0, -1, 0, 0, 0), make_bone(1, 0, 0, 1, 0),
                                      make_bone(2, 1, 0, 1, 0)};
    struct w3dc_anm anm = make_anm(bones, NB);
    static struct w3dc_bba_trs initial[NB], samples[NF * NB];
    const uint16_t ids[NB] = {0, 1, 2};
    struct w3dc_bba_animation an = {NB, ids, NULL, initial, NF, samples, 30, 1};
    struct w3dc_pose_skeleton s;
    ASSERT_EQ_INT(w3dc_pose_skeleton_init(&s, &anm, NULL), 0);
    for (unsigned b = 0; b < NB; b++)
        initial[b] = (struct w3dc_bba_trs){{0, b ? 1 : 0, 0}, {0, 0, 0, 1}, {1, 1, 1}};
    for (unsigned f = 0; f < NF; f++)
        for (unsigned b = 0; b < NB; b++) {
            struct w3dc_bba_trs *t = &samples[f * NB + b];
            double a = 0.5 * sin(0.02 * f + b);
            *t = initial[b];
            t->rotation[0] = sin(a / 2), t->rotation[3] = cos(a / 2);
            t->translation[2] = b ? 0 : 0.2 * f / NF;
        }
    for (unsigned mode = 0; mode < 2; mode++) {
        struct w3dc_bba_encode_options o = W3DC_BBA_ENCODE_DEFAULTS;
        struct w3dc_bba_encode_stats st, full;
        struct w3dc_bba_buffer bytes = {0};
        struct w3dc_pose_clip clip;
        struct w3dc_pose_trs pose[NB];
        o.coding_mode = (uint8_t)mode;
        ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &bytes, &full), 0);
        w3dc_bba_buffer_free(&bytes);
        o.max_interpolated = 10;
        ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &bytes, &st), 0);
        ASSERT(st.bytes < full.bytes);
        ASSERT_EQ_INT(st.i_frames, 3);
        ASSERT(st.interpolated > NF / 2);
        ASSERT_EQ_INT(st.i_frames + st.p_frames + st.interpolated, NF);
        ASSERT_EQ_INT(w3dc_pose_clip_decode(&clip, &s, bytes.data, bytes.size, NULL, NULL), 0);
        ASSERT_EQ_INT(clip.num_frames, NF);
        ASSERT_EQ_INT(clip.num_keys, st.i_frames + st.p_frames);
        for (uint32_t k = 0, i = 0; k < clip.num_keys; k++) {
            ASSERT(k == 0 || clip.key_frame[k] - clip.key_frame[k - 1] <= 11);
            if (clip.key_frame[k] % 30 == 0)
                ASSERT_EQ_INT(clip.key_frame[k], 30 * i++);
        }
        ASSERT_EQ_INT(clip.key_frame[clip.num_keys - 1], NF - 1);
        for (unsigned f = 0; f < NF; f++) {
            w3dc_pose_clip_sample(&clip, f, pose);
            for (unsigned b = 0; b < NB; b++) {
                const struct w3dc_bba_trs *t = &samples[f * NB + b];
                for (int k = 0; k < 3; k++)
                    ASSERT_NEAR(pose[b].translation[k], t->translation[k], o.max_error[0] + 1e-7);
                ASSERT_NEAR(qangle(pose[b].rotation, t->rotation), 0, 3 * o.max_error[1] + 1e-6);
            }
        }
        w3dc_pose_clip_free(&clip);
        w3dc_bba_buffer_free(&bytes);
    }
    w3dc_pose_skeleton_free(&s);
}

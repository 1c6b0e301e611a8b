/* Unit tests of the BBA codec (decoders/bba.h). */
#include <stdlib.h>
#include <unistd.h>

#include "bba.h"
#include "test.h"

static const double pi = 3.14159265358979323846;

/* ---------------------------------------------------------------- helpers */

static uint64_t rng_state;

static uint32_t rng(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 16);
}

static double rng_uniform(double lo, double hi)
{
    return lo + (hi - lo) * (rng() / 4294967296.0);
}

enum { MAX_FRAMES = 24, MAX_BONES = 40 };

/* A stream as frames of updates, and its encoding. */
struct stream {
    struct w3dc_bba_header h;
    uint32_t num_frames;
    struct w3dc_bba_frame frames[MAX_FRAMES];
    struct w3dc_bba_update updates[MAX_FRAMES][MAX_BONES];
    struct w3dc_bba_buffer bytes;
};

static const struct w3dc_bba_quant test_quant = {
    {10, 12, 8, 9, 11, 7},
    {{-2, -2, -2}, {0}, {0.5f, 0.5f, 0.5f}, {0}, {0}, {-1, -1, -1}},
    {{2, 2, 2}, {0}, {1.5f, 1.5f, 1.5f}, {0}, {0}, {1, 1, 1}},
};

static double random_value(unsigned c)
{
    switch (w3dc_bba_component_class((enum w3dc_bba_component)c)) {
    case W3DC_BBA_CLASS_T: return rng_uniform(-2, 2);
    case W3DC_BBA_CLASS_S: return rng_uniform(0.5, 1.5);
    case W3DC_BBA_CLASS_SOA:
    case W3DC_BBA_CLASS_C: return rng_uniform(-1, 1);
    default: return rng_uniform(-pi, pi);
    }
}

/* A random stream (like bba_ref.py's self-test), encoded; 0 or a code. */
static int random_stream(struct stream *s, unsigned mode, uint64_t seed, int count_frames)
{
    struct w3dc_bba_encoder enc;
    int r;
    rng_state = seed * 0x9E3779B97F4A7C15ull + 1;
    memset(s, 0, sizeof *s);
    s->h.coding_mode = (uint8_t)mode;
    s->h.fps_num = 30;
    s->h.fps_den = 1;
    s->h.num_bones = (uint16_t)(1 + rng() % MAX_BONES);
    for (unsigned b = 0; b < s->h.num_bones; b++) {
        s->h.bones[b].id = (uint16_t)(b * 7 % 1024);
        s->h.bones[b].rotation_order = (uint8_t)(rng() % 24);
    }
    s->h.quant = test_quant;
    s->num_frames = 1 + rng() % MAX_FRAMES;
    for (uint32_t f = 0; f < s->num_frames; f++) {
        struct w3dc_bba_frame *fr = &s->frames[f];
        fr->type = f == 0 || rng() % 8 == 0 ? W3DC_BBA_FRAME_I : W3DC_BBA_FRAME_P;
        fr->key_frame_index = (uint16_t)(f == 0 ? 0 : rng() % 4);
        fr->updates = s->updates[f];
        for (unsigned b = 0; b < s->h.num_bones; b++) {
            struct w3dc_bba_update *u = &fr->updates[fr->num_updates];
            if (rng() % 3 == 0)
                continue;
            u->bone = (uint16_t)b;
            u->mask = (uint16_t)(rng() & 0xFFFF);
            for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++)
                u->value[c] = random_value(c);
            fr->num_updates++;
        }
        /* list order is the writer's choice: reverse every other frame */
        for (unsigned k = 0; f % 2 && k < fr->num_updates / 2; k++) {
            struct w3dc_bba_update t = fr->updates[k];
            fr->updates[k] = fr->updates[fr->num_updates - 1 - k];
            fr->updates[fr->num_updates - 1 - k] = t;
        }
        if (count_frames)
            s->h.num_output_frames += fr->key_frame_index + 1u;
    }
    r = w3dc_bba_encoder_init(&enc, &s->h, &s->bytes);
    for (uint32_t f = 0; r == W3DC_BBA_OK && f < s->num_frames; f++)
        r = w3dc_bba_encode_frame(&enc, &s->frames[f], &s->bytes);
    w3dc_bba_encoder_free(&enc);
    return r;
}

/* What the decoder must return for an encoded value. */
static double expected_value(const struct w3dc_bba_header *h, unsigned c, double v)
{
    enum w3dc_bba_class cls = w3dc_bba_component_class((enum w3dc_bba_component)c);
    static const int axis[16] = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 0, 1, 2};
    if (h->coding_mode == W3DC_BBA_RAW)
        return (float)v;
    return w3dc_bba_dequantize(&h->quant, cls, axis[c],
                               w3dc_bba_quantize(&h->quant, cls, axis[c], v));
}

/* Decodes s->bytes and compares every frame with what was encoded. */
static int check_decodes(const struct stream *s)
{
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame f;
    size_t pos, used;
    int r = w3dc_bba_decoder_init(&dec, s->bytes.data, s->bytes.size, NULL, &pos);
    if (r != W3DC_BBA_OK)
        return r;
    for (uint32_t i = 0; r == W3DC_BBA_OK && i < s->num_frames; i++) {
        const struct w3dc_bba_frame *e = &s->frames[i];
        r = w3dc_bba_decode_frame(&dec, s->bytes.data + pos, s->bytes.size - pos, &used, &f);
        if (r != W3DC_BBA_OK)
            break;
        pos += used;
        if (f.type != e->type || f.key_frame_index != e->key_frame_index ||
            f.num_updates != e->num_updates || f.skipped)
            r = -1;
        for (unsigned k = 0; r == 0 && k < f.num_updates; k++) {
            if (f.updates[k].bone != e->updates[k].bone || f.updates[k].mask != e->updates[k].mask)
                r = -2;
            for (unsigned c = 0; r == 0 && c < 16; c++)
                if (f.updates[k].mask >> c & 1 &&
                    f.updates[k].value[c] != expected_value(&s->h, c, e->updates[k].value[c]))
                    r = -3;
        }
    }
    if (r == W3DC_BBA_OK && pos != s->bytes.size)
        r = -4;
    if (r == W3DC_BBA_OK)
        r = w3dc_bba_decoder_finish(&dec);
    w3dc_bba_decoder_free(&dec);
    return r;
}

/* ------------------------------------------------------------------ tests */

TEST(bba_strerror)
{
    ASSERT_EQ_STR(w3dc_bba_strerror(W3DC_BBA_OK), "ok");
    ASSERT_EQ_STR(w3dc_bba_strerror(W3DC_BBA_RESIDUAL),
                  "a predictive residual leaves the quantiser range");
    ASSERT_EQ_STR(w3dc_bba_strerror(W3DC_BBA_RESULT_COUNT), "unknown result");
    ASSERT_EQ_STR(w3dc_bba_strerror(-1), "unknown result");
}

TEST(bba_roundtrip_raw)
{
    static struct stream s;
    for (uint64_t seed = 1; seed <= 100; seed++) {
        ASSERT_EQ_INT(random_stream(&s, W3DC_BBA_RAW, seed, seed % 2), 0);
        ASSERT_EQ_INT(check_decodes(&s), 0);
        w3dc_bba_buffer_free(&s.bytes);
    }
}

TEST(bba_roundtrip_coded)
{
    static struct stream s;
    for (uint64_t seed = 1; seed <= 100; seed++) {
        ASSERT_EQ_INT(random_stream(&s, W3DC_BBA_CODED, seed, seed % 2), 0);
        ASSERT_EQ_INT(check_decodes(&s), 0);
        w3dc_bba_buffer_free(&s.bytes);
    }
}

TEST(bba_header_layout)
{
    static struct stream s;
    struct w3dc_bba_header h;
    ASSERT_EQ_INT(random_stream(&s, W3DC_BBA_CODED, 7, 1), 0);
    ASSERT_EQ_INT(w3dc_bba_probe(s.bytes.data, s.bytes.size, NULL, &h), 0);
    /* 22 + 3 numBones + 78 in mode 1 (BBA.md §5.2) */
    ASSERT_EQ_INT(h.size, 22 + 3 * s.h.num_bones + 78);
    ASSERT_MEM_EQ(s.bytes.data, "BBA1\x01\x01\x00\x00\x00\x00\x00\x1e\x00\x00\x00\x01", 16);
    ASSERT_EQ_INT(h.num_output_frames, s.h.num_output_frames);
    ASSERT_EQ_INT(h.bones[1].id, 7);
    ASSERT_EQ_INT(h.quant.nbits[W3DC_BBA_CLASS_SOR], 11);
    ASSERT_NEAR(h.quant.min[W3DC_BBA_CLASS_S][2], 0.5, 0);
    w3dc_bba_buffer_free(&s.bytes);
    ASSERT_EQ_INT(random_stream(&s, W3DC_BBA_RAW, 7, 1), 0);
    ASSERT_EQ_INT(w3dc_bba_probe(s.bytes.data, s.bytes.size, NULL, &h), 0);
    ASSERT_EQ_INT(h.size, 22 + 3 * s.h.num_bones);
    w3dc_bba_buffer_free(&s.bytes);
}

/* A hand-made mode 0 frame: 2 bones (1 index bit), bone 1 with tx and r2:
 * index 1, mask 11000 100 010 = 12 bits -> 2 bytes, then 2 floats. */
TEST(bba_raw_frame_bytes)
{
    static const unsigned char stream[] = {
        'B', 'B', 'A', '1', 1, 0, 0, 0, 0, 0, 0, 25, 0, 0, 0, 1, 0, 0, 0, 1, 0, 2,
        0, 5, 0, 0, 6, 21,
        0, 0, 0, 15, 0, 0, 0, 0, 1,
        0xE2, 0x20,                /* 1 11000 100 010 0000 */
        0x3F, 0x80, 0x00, 0x00,    /* tx = 1 */
        0xBF, 0x00, 0x00, 0x00};   /* r2 = -0.5 */
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame f;
    size_t pos, used;
    ASSERT_EQ_INT(w3dc_bba_decoder_init(&dec, stream, sizeof stream, NULL, &pos), 0);
    ASSERT_EQ_INT(pos, 28);
    ASSERT_EQ_INT(dec.header.bones[1].id, 6);
    ASSERT_EQ_INT(dec.header.bones[1].rotation_order, 21);
    ASSERT_EQ_INT(w3dc_bba_decode_frame(&dec, stream + pos, sizeof stream - pos, &used, &f), 0);
    ASSERT_EQ_INT(used, sizeof stream - pos);
    ASSERT_EQ_INT(f.num_updates, 1);
    ASSERT_EQ_INT(f.updates[0].bone, 1);
    ASSERT_EQ_INT(f.updates[0].mask, 1 << W3DC_BBA_TX | 1 << W3DC_BBA_R2);
    ASSERT_NEAR(f.updates[0].value[W3DC_BBA_TX], 1.0, 0);
    ASSERT_NEAR(f.updates[0].value[W3DC_BBA_R2], -0.5, 0);
    ASSERT_EQ_INT(w3dc_bba_decoder_finish(&dec), 0);
    w3dc_bba_decoder_free(&dec);
    ASSERT_EQ_INT(w3dc_bba_validate(stream, sizeof stream, NULL, NULL), 0);
}

TEST(bba_quantizers)
{
    struct w3dc_bba_quant q = test_quant;
    /* T x: 10 bits over [-2, 2]: step 4/1023 */
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_T, 0, -2.0), 0);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_T, 0, 2.0), 1023);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_T, 0, 9.0), 1023);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_T, 0, -9.0), 0);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_T, 0, 0.0), 512); /* 511.5 rounds up */
    ASSERT_NEAR(w3dc_bba_dequantize(&q, W3DC_BBA_CLASS_T, 0, 512), -2 + 512 * (4.0 / 1023), 0);
    /* R: 12 bits, periodic: -pi -> 0, 0 -> 2048, +pi wraps to 0 */
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_R, 0, -pi), 0);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_R, 0, 0.0), 2048);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_R, 0, pi), 0);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_R, 0, 3 * pi), 0);
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_R, 0, pi / 2), 3072);
    ASSERT_NEAR(w3dc_bba_dequantize(&q, W3DC_BBA_CLASS_R, 0, 1024), -pi / 2, 1e-15);
    /* SOA: fixed range [-1, 1] with 9 bits */
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_SOA, 0, 1.0), 511);
    ASSERT_NEAR(w3dc_bba_dequantize(&q, W3DC_BBA_CLASS_SOA, 0, 0), -1, 0);
    /* empty range: q = 0, v = min */
    q.max[W3DC_BBA_CLASS_C][1] = -1;
    ASSERT_EQ_INT(w3dc_bba_quantize(&q, W3DC_BBA_CLASS_C, 1, 0.3), 0);
    ASSERT_NEAR(w3dc_bba_dequantize(&q, W3DC_BBA_CLASS_C, 1, 5), -1, 0);
}

/* Elementary rotations, column vectors, m[row][column]. */
static void rot(int axis, double a, double m[3][3])
{
    int i = (axis + 1) % 3, j = (axis + 2) % 3;
    memset(m, 0, 9 * sizeof(double));
    m[axis][axis] = 1;
    m[i][i] = cos(a), m[i][j] = -sin(a);
    m[j][i] = sin(a), m[j][j] = cos(a);
}

static void mul3(double a[3][3], double b[3][3], double out[3][3])
{
    double t[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            t[r][c] = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
    memcpy(out, t, sizeof t);
}

static void quat_matrix(const double q[4], double m[3][3])
{
    double x = q[0], y = q[1], z = q[2], w = q[3];
    m[0][0] = 1 - 2 * (y * y + z * z), m[0][1] = 2 * (x * y - w * z), m[0][2] = 2 * (x * z + w * y);
    m[1][0] = 2 * (x * y + w * z), m[1][1] = 1 - 2 * (x * x + z * z), m[1][2] = 2 * (y * z - w * x);
    m[2][0] = 2 * (x * z - w * y), m[2][1] = 2 * (y * z + w * x), m[2][2] = 1 - 2 * (x * x + y * y);
}

/* BBA.md §6.2 table: for code o, the matrix is R_A(a_p)·R_B(a_q)·R_C(a_r)
 * with the axes and angle slots below (left factor first). */
static const struct {
    const char *axes;
    int slots[3];
} euler_table[24] = {
    {"ZYX", {2, 1, 0}}, {"ZYX", {0, 1, 2}}, {"XYX", {2, 1, 0}}, {"XYX", {0, 1, 2}},
    {"YZX", {2, 1, 0}}, {"YZX", {0, 1, 2}}, {"XZX", {2, 1, 0}}, {"XZX", {0, 1, 2}},
    {"XZY", {2, 1, 0}}, {"XZY", {0, 1, 2}}, {"YZY", {2, 1, 0}}, {"YZY", {0, 1, 2}},
    {"ZXY", {2, 1, 0}}, {"ZXY", {0, 1, 2}}, {"YXY", {2, 1, 0}}, {"YXY", {0, 1, 2}},
    {"YXZ", {2, 1, 0}}, {"YXZ", {0, 1, 2}}, {"ZXZ", {2, 1, 0}}, {"ZXZ", {0, 1, 2}},
    {"XYZ", {2, 1, 0}}, {"XYZ", {0, 1, 2}}, {"ZYZ", {2, 1, 0}}, {"ZYZ", {0, 1, 2}},
};

TEST(bba_euler_orders)
{
    const double angles[3] = {0.3, -0.7, 1.1};
    for (unsigned o = 0; o < 24; o++) {
        double expect[3][3], e[3][3], got[3][3], q[4], back[3], qb[4], mb[3][3];
        rot(euler_table[o].axes[0] - 'X', angles[euler_table[o].slots[0]], expect);
        rot(euler_table[o].axes[1] - 'X', angles[euler_table[o].slots[1]], e);
        mul3(expect, e, expect);
        rot(euler_table[o].axes[2] - 'X', angles[euler_table[o].slots[2]], e);
        mul3(expect, e, expect);
        w3dc_bba_euler_to_quat(o, angles, q);
        ASSERT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1, 1e-12);
        quat_matrix(q, got);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                ASSERT_NEAR(got[r][c], expect[r][c], 1e-12);
        /* and back: the same rotation (the triple itself may differ) */
        w3dc_bba_euler_from_quat(o, q, back);
        w3dc_bba_euler_to_quat(o, back, qb);
        quat_matrix(qb, mb);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                ASSERT_NEAR(mb[r][c], expect[r][c], 1e-12);
    }
}

TEST(bba_euler_hand_values)
{
    /* XYZs (0) = Rz(a3)·Ry(a2)·Rx(a1): (pi/2, 0, 0) is a quarter turn about
     * X, q = (sin(pi/4), 0, 0, cos(pi/4)). */
    double a[3] = {pi / 2, 0, 0}, q[4], back[3];
    const double h = sqrt(0.5);
    w3dc_bba_euler_to_quat(0, a, q);
    ASSERT_NEAR(q[0], h, 1e-15);
    ASSERT_NEAR(q[1], 0, 1e-15);
    ASSERT_NEAR(q[2], 0, 1e-15);
    ASSERT_NEAR(q[3], h, 1e-15);
    /* ZYXr (1) composes left to right: a1 about Z, so (pi/2, 0, 0) turns
     * about Z. */
    w3dc_bba_euler_to_quat(1, a, q);
    ASSERT_NEAR(q[2], h, 1e-15);
    ASSERT_NEAR(q[3], h, 1e-15);
    /* the identity has angles 0 in every order */
    for (unsigned o = 0; o < 24; o++) {
        const double id[4] = {0, 0, 0, 1};
        w3dc_bba_euler_from_quat(o, id, back);
        ASSERT_NEAR(fabs(back[0]) + fabs(back[1]) + fabs(back[2]), 0, 1e-15);
    }
    /* a quaternion that is not normalised gives the same angles */
    {
        const double q2[4] = {0, 0, 2 * sin(0.2), 2 * cos(0.2)};
        w3dc_bba_euler_from_quat(0, q2, back);
        ASSERT_NEAR(back[2], 0.4, 1e-15);
    }
}

/* Every prefix, each in its own exact-size allocation, fails cleanly. */
TEST(bba_truncation_sweep)
{
    static struct stream s;
    for (unsigned mode = 0; mode < 2; mode++) {
        ASSERT_EQ_INT(random_stream(&s, mode, 11 + mode, 1), 0);
        for (size_t n = 0; n < s.bytes.size; n++) {
            unsigned char *p = malloc(n ? n : 1);
            struct w3dc_bba_header h;
            int r;
            memcpy(p, s.bytes.data, n);
            r = w3dc_bba_validate(p, n, NULL, NULL);
            /* a cut at a frame boundary leaves a shorter, well-formed stream
             * whose numOutputFrames no longer matches */
            if (r != W3DC_BBA_TRUNCATED && r != W3DC_BBA_OUTPUT_FRAMES &&
                r != W3DC_BBA_NO_FRAMES) {
                free(p);
                ASSERT_EQ_INT(r, W3DC_BBA_TRUNCATED);
            }
            r = w3dc_bba_probe(p, n, NULL, &h);
            free(p);
            ASSERT(r == W3DC_BBA_OK || r == W3DC_BBA_NEED_MORE);
        }
        ASSERT_EQ_INT(w3dc_bba_validate(s.bytes.data, s.bytes.size, NULL, NULL), 0);
        w3dc_bba_buffer_free(&s.bytes);
    }
}

/* Bytes arriving a few at a time: NEED_MORE until a frame is complete, and
 * the same frames as from the whole buffer. */
TEST(bba_streaming)
{
    static struct stream s;
    for (unsigned mode = 0; mode < 2; mode++) {
        struct w3dc_bba_decoder dec;
        struct w3dc_bba_frame f;
        size_t arrived = 0, pos = 0, used;
        uint32_t frames = 0;
        int r;
        ASSERT_EQ_INT(random_stream(&s, mode, 21 + mode, 1), 0);
        rng_state = 99;
        for (;;) {
            arrived += 1 + rng() % 7;
            if (arrived > s.bytes.size)
                arrived = s.bytes.size;
            r = w3dc_bba_decoder_init(&dec, s.bytes.data, arrived, NULL, &pos);
            if (r != W3DC_BBA_NEED_MORE)
                break;
            ASSERT(arrived < s.bytes.size);
        }
        ASSERT_EQ_INT(r, 0);
        while (pos < s.bytes.size) {
            r = w3dc_bba_decode_frame(&dec, s.bytes.data + pos, arrived - pos, &used, &f);
            if (r == W3DC_BBA_NEED_MORE) {
                ASSERT(arrived < s.bytes.size);
                arrived += 1 + rng() % 7;
                if (arrived > s.bytes.size)
                    arrived = s.bytes.size;
                continue;
            }
            ASSERT_EQ_INT(r, 0);
            ASSERT_EQ_INT(f.num_updates, s.frames[frames].num_updates);
            ASSERT_EQ_INT(f.key_frame_index, s.frames[frames].key_frame_index);
            frames++;
            pos += used;
        }
        ASSERT_EQ_INT(frames, s.num_frames);
        ASSERT_EQ_INT(w3dc_bba_decoder_finish(&dec), 0);
        w3dc_bba_decoder_free(&dec);
        w3dc_bba_buffer_free(&s.bytes);
    }
}

/* ----------------------------------------------- §5.7 checks, one by one */

/* A small valid stream: 3 bones, 2 frames (I then P), every class used. */
static void small_stream(struct stream *s, unsigned mode)
{
    struct w3dc_bba_encoder enc;
    memset(s, 0, sizeof *s);
    s->h.coding_mode = (uint8_t)mode;
    s->h.fps_num = 25;
    s->h.fps_den = 1;
    s->h.num_output_frames = 3;
    s->h.num_bones = 3;
    for (unsigned b = 0; b < 3; b++)
        s->h.bones[b].id = (uint16_t)(10 + b);
    s->h.quant = test_quant;
    s->num_frames = 2;
    for (unsigned f = 0; f < 2; f++) {
        s->frames[f].type = f ? W3DC_BBA_FRAME_P : W3DC_BBA_FRAME_I;
        s->frames[f].key_frame_index = (uint16_t)f;
        s->frames[f].num_updates = 2;
        s->frames[f].updates = s->updates[f];
        for (unsigned k = 0; k < 2; k++) {
            s->updates[f][k].bone = (uint16_t)(2 - k);
            s->updates[f][k].mask = 0xFFFF;
            for (unsigned c = 0; c < 16; c++)
                s->updates[f][k].value[c] = 0.1 * (c % 5) + 0.3 * f + 0.05 * k;
        }
    }
    w3dc_bba_encoder_init(&enc, &s->h, &s->bytes);
    w3dc_bba_encode_frame(&enc, &s->frames[0], &s->bytes);
    w3dc_bba_encode_frame(&enc, &s->frames[1], &s->bytes);
    w3dc_bba_encoder_free(&enc);
}

/* Validate a copy of s with byte `at` set to `value` (at < 0: unchanged). */
static int patched(const struct stream *s, long at, unsigned char value,
                   const struct w3dc_bba_limits *limits)
{
    unsigned char *p = malloc(s->bytes.size);
    int r;
    memcpy(p, s->bytes.data, s->bytes.size);
    if (at >= 0)
        p[at] = value;
    r = w3dc_bba_validate(p, s->bytes.size, limits, NULL);
    free(p);
    return r;
}

TEST(bba_header_checks)
{
    static struct stream s;
    struct w3dc_bba_limits lim = W3DC_BBA_LIMITS_DEFAULT;
    small_stream(&s, W3DC_BBA_CODED);
    ASSERT_EQ_INT(patched(&s, -1, 0, NULL), W3DC_BBA_OK);
    ASSERT_EQ_INT(patched(&s, 3, '2', NULL), W3DC_BBA_BAD_MAGIC);
    ASSERT_EQ_INT(patched(&s, 4, 2, NULL), W3DC_BBA_BAD_VERSION);
    ASSERT_EQ_INT(patched(&s, 5, 2, NULL), W3DC_BBA_BAD_CODING_MODE);
    ASSERT_EQ_INT(patched(&s, 11, 0, NULL), W3DC_BBA_BAD_FRAME_RATE);
    ASSERT_EQ_INT(patched(&s, 21, 0, NULL), W3DC_BBA_NO_BONES);
    ASSERT_EQ_INT(patched(&s, 20, 4, NULL), W3DC_BBA_TOO_MANY_BONES); /* 1027 */
    ASSERT_EQ_INT(patched(&s, 22 + 3, 4, NULL), W3DC_BBA_BONE_ID_RANGE); /* 1035 */
    ASSERT_EQ_INT(patched(&s, 22 + 4, 10, NULL), W3DC_BBA_DUPLICATE_BONE_ID);
    ASSERT_EQ_INT(patched(&s, 22 + 8, 24, NULL), W3DC_BBA_ROTATION_ORDER);
    ASSERT_EQ_INT(patched(&s, 22 + 9, 25, NULL), W3DC_BBA_NBITS_RANGE);
    ASSERT_EQ_INT(patched(&s, 22 + 9 + 1, 0x7F, NULL), W3DC_BBA_OK); /* -2 -> 1.7e38 */
    {
        unsigned char *p = malloc(s.bytes.size);
        memcpy(p, s.bytes.data, s.bytes.size);
        memcpy(p + 22 + 9 + 1, "\xff\x80\x00\x01", 4); /* minT x = NaN */
        ASSERT_EQ_INT(w3dc_bba_validate(p, s.bytes.size, NULL, NULL), W3DC_BBA_NOT_FINITE);
        free(p);
    }
    ASSERT_EQ_INT(patched(&s, 19, 4, NULL), W3DC_BBA_OUTPUT_FRAMES);
    lim.max_bones = 2;
    ASSERT_EQ_INT(patched(&s, -1, 0, &lim), W3DC_BBA_OVER_BONE_LIMIT);
    lim.max_bones = 3;
    lim.max_output_frames = 2;
    ASSERT_EQ_INT(patched(&s, -1, 0, &lim), W3DC_BBA_OVER_FRAME_LIMIT);
    /* numOutputFrames unknown: the running count hits the limit */
    ASSERT_EQ_INT(patched(&s, 19, 0, &lim), W3DC_BBA_OVER_FRAME_LIMIT);
    lim.max_output_frames = 3;
    lim.max_frame_bytes = 20;
    ASSERT_EQ_INT(patched(&s, -1, 0, &lim), W3DC_BBA_OVER_BYTE_LIMIT);
    ASSERT_EQ_INT(w3dc_bba_validate(s.bytes.data, 0, NULL, NULL), W3DC_BBA_TRUNCATED);
    /* header only */
    ASSERT_EQ_INT(w3dc_bba_validate(s.bytes.data, 22 + 9 + 78, NULL, NULL), W3DC_BBA_NO_FRAMES);
    w3dc_bba_buffer_free(&s.bytes);
}

TEST(bba_frame_checks)
{
    static struct stream s;
    long f0, f1;
    small_stream(&s, W3DC_BBA_RAW);
    f0 = 22 + 9;
    f1 = f0 + 4 + ((long)s.bytes.data[f0 + 2] << 8 | s.bytes.data[f0 + 3]);
    ASSERT_EQ_INT(patched(&s, -1, 0, NULL), W3DC_BBA_OK);
    ASSERT_EQ_INT(patched(&s, f0 + 4, 1, NULL), W3DC_BBA_FIRST_NOT_INTRA);
    ASSERT_EQ_INT(patched(&s, f0 + 8, 4, NULL), W3DC_BBA_TOO_MANY_UPDATES);
    /* first listed bone index (2 bits) 10 -> 11 */
    ASSERT_EQ_INT(patched(&s, f0 + 9, s.bytes.data[f0 + 9] | 0x40, NULL),
                  W3DC_BBA_BONE_INDEX_RANGE);
    /* 3 bones listed, but the bits of the third are the values: the mask
     * section's size no longer matches */
    ASSERT_EQ_INT(patched(&s, f0 + 8, 3, NULL), W3DC_BBA_FRAME_SIZE);
    /* frameSize one byte short / reduced below 5 / past the end */
    ASSERT_EQ_INT(patched(&s, f0 + 3, s.bytes.data[f0 + 3] - 1, NULL), W3DC_BBA_FRAME_SIZE);
    ASSERT_EQ_INT(patched(&s, f0 + 3, 3, NULL), W3DC_BBA_FRAME_SIZE);
    ASSERT_EQ_INT(patched(&s, f1 + 2, 9, NULL), W3DC_BBA_TRUNCATED);
    {
        unsigned char *p = malloc(s.bytes.size);
        memcpy(p, s.bytes.data, s.bytes.size);
        memcpy(p + s.bytes.size - 4, "\x7f\x80\x00\x00", 4); /* +inf */
        ASSERT_EQ_INT(w3dc_bba_validate(p, s.bytes.size, NULL, NULL), W3DC_BBA_NOT_FINITE);
        /* an unknown frameType is skipped; then numOutputFrames disagrees */
        memcpy(p, s.bytes.data, s.bytes.size);
        p[f1 + 4] = 7;
        ASSERT_EQ_INT(w3dc_bba_validate(p, s.bytes.size, NULL, NULL), W3DC_BBA_OUTPUT_FRAMES);
        p[19] = 1;
        ASSERT_EQ_INT(w3dc_bba_validate(p, s.bytes.size, NULL, NULL), W3DC_BBA_OK);
        free(p);
    }
    w3dc_bba_buffer_free(&s.bytes);
}

TEST(bba_duplicate_bone_index)
{
    /* 2 bones (1 index bit); frame lists bone 0 twice, tx only:
     * 0 10000 100 | 0 10000 100 -> 18 bits, 3 bytes; two floats. */
    static const unsigned char stream[] = {
        'B', 'B', 'A', '1', 1, 0, 0, 0, 0, 0, 0, 25, 0, 0, 0, 1, 0, 0, 0, 0, 0, 2,
        0, 0, 0, 0, 1, 0,
        0, 0, 0, 16, 0, 0, 0, 0, 2,
        0x42, 0x21, 0x00,
        0, 0, 0, 0, 0, 0, 0, 0};
    ASSERT_EQ_INT(w3dc_bba_validate(stream, sizeof stream, NULL, NULL),
                  W3DC_BBA_DUPLICATE_BONE_INDEX);
}

TEST(bba_coded_checks)
{
    static struct stream s;
    struct w3dc_bba_encoder enc;
    struct w3dc_bba_update u = {0, 1 << W3DC_BBA_TX, {2.0}};
    struct w3dc_bba_frame f = {W3DC_BBA_FRAME_I, 0, 0, 1, &u};
    struct w3dc_bba_buffer out = {0};
    /* a class with nbits = 0: the encoder refuses it, and so does the
     * decoder when the header is patched (nbitsC is the last nbits byte) */
    small_stream(&s, W3DC_BBA_CODED);
    ASSERT_EQ_INT(patched(&s, 22 + 9 + 78 - 25, 0, NULL), W3DC_BBA_DISABLED_CLASS);
    s.h.quant.nbits[W3DC_BBA_CLASS_C] = 0;
    ASSERT_EQ_INT(w3dc_bba_encoder_init(&enc, &s.h, &out), 0);
    ASSERT_EQ_INT(w3dc_bba_encode_frame(&enc, &s.frames[0], &out), W3DC_BBA_DISABLED_CLASS);
    /* a P-frame first */
    f.type = W3DC_BBA_FRAME_P;
    ASSERT_EQ_INT(w3dc_bba_encode_frame(&enc, &f, &out), W3DC_BBA_FIRST_NOT_INTRA);
    u.value[0] = NAN;
    f.type = W3DC_BBA_FRAME_I;
    ASSERT_EQ_INT(w3dc_bba_encode_frame(&enc, &f, &out), W3DC_BBA_NOT_FINITE);
    w3dc_bba_encoder_free(&enc);
    w3dc_bba_buffer_free(&out);
    w3dc_bba_buffer_free(&s.bytes);

    /* A linear residual that leaves [0, 2^n): tx at the top of its range in
     * the I-frame, then an encoder that believes the reference is one lower
     * sends +1 (the test pokes the encoder's private reference). */
    small_stream(&s, W3DC_BBA_CODED);
    s.h.num_output_frames = 2;
    ASSERT_EQ_INT(w3dc_bba_encoder_init(&enc, &s.h, &out), 0);
    u.value[0] = 2.0;
    ASSERT_EQ_INT(w3dc_bba_encode_frame(&enc, &f, &out), 0);
    ASSERT_EQ_INT(enc.state.qref[W3DC_BBA_TX], 1023);
    enc.state.qref[W3DC_BBA_TX] = 1022;
    f.type = W3DC_BBA_FRAME_P;
    ASSERT_EQ_INT(w3dc_bba_encode_frame(&enc, &f, &out), 0);
    ASSERT_EQ_INT(w3dc_bba_validate(out.data, out.size, NULL, NULL), W3DC_BBA_RESIDUAL);
    w3dc_bba_encoder_free(&enc);
    w3dc_bba_buffer_free(&out);
    w3dc_bba_buffer_free(&s.bytes);
}

TEST(bba_decoder_sticky_error)
{
    static struct stream s;
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame f;
    size_t pos, used;
    unsigned char *p;
    small_stream(&s, W3DC_BBA_RAW);
    p = malloc(s.bytes.size);
    memcpy(p, s.bytes.data, s.bytes.size);
    p[22 + 9 + 4] = 1; /* first frame P */
    ASSERT_EQ_INT(w3dc_bba_decoder_init(&dec, p, s.bytes.size, NULL, &pos), 0);
    ASSERT_EQ_INT(w3dc_bba_decode_frame(&dec, p + pos, s.bytes.size - pos, &used, &f),
                  W3DC_BBA_FIRST_NOT_INTRA);
    p[22 + 9 + 4] = 0;
    ASSERT_EQ_INT(w3dc_bba_decode_frame(&dec, p + pos, s.bytes.size - pos, &used, &f),
                  W3DC_BBA_BAD_ARGUMENT);
    w3dc_bba_decoder_free(&dec);
    free(p);
    w3dc_bba_buffer_free(&s.bytes);
}

/* ---------------------------------------------- sampled animation encoder */

/* 5 bones, 90 frames of smooth motion, with bone 4 still. */
static void smooth_samples(struct w3dc_bba_trs *initial, struct w3dc_bba_trs *samples,
                           unsigned nb, unsigned nf)
{
    for (unsigned b = 0; b < nb; b++) {
        struct w3dc_bba_trs t = {{0, 0.5 * b, 0}, {0, 0, 0, 1}, {1, 1, 1}};
        initial[b] = t;
    }
    for (unsigned f = 0; f < nf; f++)
        for (unsigned b = 0; b < nb; b++) {
            struct w3dc_bba_trs *s = &samples[f * nb + b];
            double a = b == nb - 1 ? 0 : 0.8 * sin(0.07 * f + b);
            double ax[3] = {0.6, 0.0, 0.8};
            *s = initial[b];
            for (int k = 0; k < 3; k++)
                s->rotation[k] = ax[k] * sin(a / 2);
            s->rotation[3] = cos(a / 2);
            if (b == 0) {
                s->translation[0] = 0.3 * sin(0.05 * f);
                s->translation[2] = 0.01 * f;
                s->scale[1] = 1 + 0.1 * sin(0.1 * f);
            }
        }
}

static int decode_to_poses(const struct w3dc_bba_buffer *bytes, const double (*initial)[9],
                           unsigned nb, double (*poses)[9], uint32_t *types)
{
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame f;
    size_t pos, used;
    double (*cur)[9] = malloc(nb * sizeof *cur);
    uint32_t n = 0;
    int r = w3dc_bba_decoder_init(&dec, bytes->data, bytes->size, NULL, &pos);
    while (r == 0 && pos < bytes->size) {
        r = w3dc_bba_decode_frame(&dec, bytes->data + pos, bytes->size - pos, &used, &f);
        if (r)
            break;
        pos += used;
        if (f.type == W3DC_BBA_FRAME_I)
            memcpy(cur, initial, nb * sizeof *cur);
        for (unsigned k = 0; k < f.num_updates; k++)
            for (unsigned c = 0; c < 9; c++)
                if (f.updates[k].mask >> c & 1)
                    cur[f.updates[k].bone][c] = f.updates[k].value[c];
        memcpy(poses + (size_t)n * nb, cur, nb * sizeof *cur);
        types[n++] = f.type;
    }
    if (r == 0)
        r = w3dc_bba_decoder_finish(&dec);
    w3dc_bba_decoder_free(&dec);
    free(cur);
    return r;
}

static double angle_distance(double a, double b)
{
    double d = fmod(fabs(a - b), 2 * pi);
    return d > pi ? 2 * pi - d : d;
}

TEST(bba_encode_animation)
{
    enum { NB = 5, NF = 90 };
    static struct w3dc_bba_trs initial[NB], samples[NF * NB];
    static double init9[NB][9], poses[NF * NB][9];
    static uint32_t types[NF];
    const uint16_t ids[NB] = {0, 1, 2, 3, 4};
    const uint8_t orders[NB] = {0, 1, 13, 22, 5};
    struct w3dc_bba_animation an = {NB, ids, orders, initial, NF, samples, 30, 1};
    smooth_samples(initial, samples, NB, NF);
    for (unsigned b = 0; b < NB; b++) {
        for (int a = 0; a < 3; a++) {
            init9[b][a] = initial[b].translation[a];
            init9[b][6 + a] = initial[b].scale[a];
        }
        w3dc_bba_euler_from_quat(orders[b], initial[b].rotation, init9[b] + 3);
    }
    for (unsigned mode = 0; mode < 2; mode++) {
        struct w3dc_bba_encode_options o = W3DC_BBA_ENCODE_DEFAULTS;
        struct w3dc_bba_encode_stats st;
        struct w3dc_bba_buffer out = {0};
        double worst[3] = {0, 0, 0};
        o.coding_mode = (uint8_t)mode;
        ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &out, &st), 0);
        ASSERT_EQ_INT(st.bytes, out.size);
        ASSERT_EQ_INT(st.i_frames, 3);
        ASSERT_EQ_INT(st.p_frames, NF - 3);
        if (mode)
            ASSERT_EQ_INT(st.nbits[W3DC_BBA_R], 13); /* pi/2^13 <= 0.0005 < pi/2^12 */
        ASSERT_NEAR(st.kbit_per_s, out.size * 8.0 / 3 / 1000, 1e-9);
        ASSERT_EQ_INT(decode_to_poses(&out, (const double (*)[9])init9, NB, poses, types), 0);
        for (unsigned f = 0; f < NF; f++) {
            ASSERT_EQ_INT(types[f], f % 30 ? W3DC_BBA_FRAME_P : W3DC_BBA_FRAME_I);
            for (unsigned b = 0; b < NB; b++) {
                double v[9];
                for (int a = 0; a < 3; a++) {
                    v[a] = samples[f * NB + b].translation[a];
                    v[6 + a] = samples[f * NB + b].scale[a];
                }
                w3dc_bba_euler_from_quat(orders[b], samples[f * NB + b].rotation, v + 3);
                for (unsigned c = 0; c < 9; c++) {
                    double d = c / 3 == 1 ? angle_distance(v[c], poses[f * NB + b][c])
                                          : fabs(v[c] - poses[f * NB + b][c]);
                    worst[c / 3] = fmax(worst[c / 3], d);
                }
            }
        }
        for (int k = 0; k < 3; k++) {
            ASSERT(worst[k] <= o.max_error[k] * (1 + 1e-9));
            ASSERT_NEAR(worst[k], st.max_error[k], 1e-12);
        }
        w3dc_bba_buffer_free(&out);
    }
}

TEST(bba_encode_animation_arguments)
{
    struct w3dc_bba_trs t = {{0, 0, 0}, {0, 0, 0, 1}, {1, 1, 1}};
    const uint16_t id = 3;
    struct w3dc_bba_animation an = {1, &id, NULL, &t, 1, &t, 30, 1};
    struct w3dc_bba_encode_options o = W3DC_BBA_ENCODE_DEFAULTS;
    struct w3dc_bba_buffer out = {0};
    struct w3dc_bba_trs bad = t;
    ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &out, NULL), 0);
    /* nothing moves: one I-frame without updates */
    ASSERT_EQ_INT(out.size, 22 + 3 + 78 + 4 + 5 + 1); /* flush: 2 bits */
    w3dc_bba_buffer_free(&out);
    o.max_error[1] = 0;
    ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &out, NULL), W3DC_BBA_BAD_ARGUMENT);
    o.max_error[1] = 1e-3;
    an.fps_den = 0;
    ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &out, NULL), W3DC_BBA_BAD_FRAME_RATE);
    an.fps_den = 1;
    bad.rotation[3] = 0; /* a zero quaternion */
    an.samples = &bad;
    ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &out, NULL), W3DC_BBA_NOT_FINITE);
    bad = t;
    bad.scale[2] = INFINITY;
    ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &out, NULL), W3DC_BBA_NOT_FINITE);
    ASSERT_EQ_INT(out.size, 0);
}

/* ------------------------------------------------- bba_ref.py cross-check */

/* The canonical text of tests/anim/bba_ref_dump.py, from our decoder. */
static int c_dump(const unsigned char *data, size_t size, FILE *out)
{
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame f;
    size_t pos, used;
    uint32_t n = 0;
    int r = w3dc_bba_decoder_init(&dec, data, size, NULL, &pos);
    while (r == 0 && pos < size) {
        r = w3dc_bba_decode_frame(&dec, data + pos, size - pos, &used, &f);
        if (r)
            break;
        pos += used;
        fprintf(out, "F %u %u %u\n", f.type, f.key_frame_index, f.num_updates);
        for (unsigned k = 0; k < f.num_updates; k++) {
            fprintf(out, "B %u", f.updates[k].bone);
            for (unsigned c = 0; c < 16; c++)
                if (f.updates[k].mask >> c & 1)
                    fprintf(out, " %u:%.17g", c, f.updates[k].value[c]);
            fputc('\n', out);
        }
        n++;
    }
    fprintf(out, "E %u\n", n);
    w3dc_bba_decoder_free(&dec);
    return r;
}

static char *slurp_command(const char *cmd)
{
    FILE *p = popen(cmd, "r");
    char *text = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&text, &len);
    int ch;
    while (p && (ch = fgetc(p)) != EOF)
        fputc(ch, mem);
    fclose(mem);
    if (!p || pclose(p) != 0) {
        free(text);
        return NULL;
    }
    return text;
}

static int read_whole(const char *path, unsigned char **data, size_t *size)
{
    FILE *f = fopen(path, "rb");
    long n;
    if (!f)
        return -1;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    rewind(f);
    *data = malloc(n > 0 ? (size_t)n : 1);
    *size = fread(*data, 1, (size_t)n, f);
    fclose(f);
    return *size == (size_t)n ? 0 : -1;
}

static const char cross_script[] = "tests/anim/bba_ref_dump.py";

static int have_python_ref(void)
{
    char ref[4096];
    if (!test_shared_dir())
        return 0;
    snprintf(ref, sizeof ref, "%s/tools/bba_ref.py", test_shared_dir());
    return access(ref, R_OK) == 0 && access(cross_script, R_OK) == 0 &&
           system("python3 -c pass >/dev/null 2>&1") == 0;
}

/* Streams written here decode identically in bba_ref.py, and streams
 * written by bba_ref.py decode identically here (same text, values as
 * %.17g: the same doubles). */
TEST(bba_python_cross)
{
    static struct stream s;
    char dir[] = "/tmp/w3dc-bba-XXXXXX", path[256], cmd[1024];
    TEST_NEED_SHARED();
    if (!have_python_ref()) {
        test__skip("python3, bba_ref.py or tests/anim/bba_ref_dump.py missing");
        return;
    }
    ASSERT(mkdtemp(dir) != NULL);
    for (unsigned t = 0; t < 16; t++) {
        unsigned mode = t % 2;
        char *ours = NULL, *theirs;
        size_t len = 0, size;
        unsigned char *data;
        FILE *mem = open_memstream(&ours, &len);
        FILE *f;
        snprintf(path, sizeof path, "%s/c%u.bba", dir, t);
        if (t < 8) { /* ours -> bba_ref */
            ASSERT_EQ_INT(random_stream(&s, mode, 100 + t, t % 4 < 2), 0);
            f = fopen(path, "wb");
            fwrite(s.bytes.data, 1, s.bytes.size, f);
            fclose(f);
            ASSERT_EQ_INT(c_dump(s.bytes.data, s.bytes.size, mem), 0);
            w3dc_bba_buffer_free(&s.bytes);
        } else { /* bba_ref -> ours */
            snprintf(cmd, sizeof cmd, "W3DC_SHARED='%s' python3 %s gen %u %u %s",
                     test_shared_dir(), cross_script, t, mode, path);
            ASSERT_EQ_INT(system(cmd), 0);
            ASSERT_EQ_INT(read_whole(path, &data, &size), 0);
            ASSERT_EQ_INT(w3dc_bba_validate(data, size, NULL, NULL), 0);
            ASSERT_EQ_INT(c_dump(data, size, mem), 0);
            free(data);
        }
        fclose(mem);
        snprintf(cmd, sizeof cmd, "W3DC_SHARED='%s' python3 %s dump %s", test_shared_dir(),
                 cross_script, path);
        theirs = slurp_command(cmd);
        unlink(path);
        ASSERT(theirs != NULL);
        if (strcmp(ours, theirs) != 0) {
            size_t i = 0;
            while (ours[i] == theirs[i])
                i++;
            test__fail(__FILE__, __LINE__, "stream %u differs at char %zu: ...%.60s vs ...%.60s",
                       t, i, ours + (i > 20 ? i - 20 : 0), theirs + (i > 20 ? i - 20 : 0));
        }
        free(ours);
        free(theirs);
        if (test__failed)
            break;
    }
    rmdir(dir);
}

/* I-frames are random access points: the stream cut before its second
 * I-frame (header + the frames from there on, numOutputFrames 0) decodes
 * to the same poses as the whole stream from that frame on. */
TEST(bba_encode_random_access)
{
    enum { NB = 5, NF = 90 };
    static struct w3dc_bba_trs initial[NB], samples[NF * NB];
    static double init9[NB][9], whole[NF * NB][9], part[NF * NB][9];
    static uint32_t types[NF];
    const uint16_t ids[NB] = {0, 1, 2, 3, 4};
    struct w3dc_bba_animation an = {NB, ids, NULL, initial, NF, samples, 30, 1};
    smooth_samples(initial, samples, NB, NF);
    for (unsigned b = 0; b < NB; b++) {
        for (int a = 0; a < 3; a++) {
            init9[b][a] = initial[b].translation[a];
            init9[b][6 + a] = initial[b].scale[a];
        }
        w3dc_bba_euler_from_quat(0, initial[b].rotation, init9[b] + 3);
    }
    for (unsigned mode = 0; mode < 2; mode++) {
        struct w3dc_bba_encode_options o = W3DC_BBA_ENCODE_DEFAULTS;
        struct w3dc_bba_buffer out = {0}, cut = {0};
        struct w3dc_bba_header h;
        size_t pos;
        o.coding_mode = (uint8_t)mode;
        o.intra_interval = 40;
        ASSERT_EQ_INT(w3dc_bba_encode_animation(&an, &o, &out, NULL), 0);
        ASSERT_EQ_INT(decode_to_poses(&out, (const double (*)[9])init9, NB, whole, types), 0);
        ASSERT_EQ_INT(w3dc_bba_probe(out.data, out.size, NULL, &h), 0);
        pos = h.size;
        for (int f = 0; f < 40; f++) /* skip 40 frames by their frameSize */
            pos += 4 + ((size_t)out.data[pos] << 24 | (size_t)out.data[pos + 1] << 16 |
                        (size_t)out.data[pos + 2] << 8 | out.data[pos + 3]);
        ASSERT_EQ_INT(out.data[pos + 4], W3DC_BBA_FRAME_I);
        cut.data = malloc(h.size + out.size - pos);
        cut.size = h.size + out.size - pos;
        memcpy(cut.data, out.data, h.size);
        memset(cut.data + 16, 0, 4); /* numOutputFrames: unknown */
        memcpy(cut.data + h.size, out.data + pos, out.size - pos);
        ASSERT_EQ_INT(decode_to_poses(&cut, (const double (*)[9])init9, NB, part, types), 0);
        ASSERT_MEM_EQ(part, whole[40 * NB], (NF - 40) * NB * sizeof part[0]);
        free(cut.data);
        w3dc_bba_buffer_free(&out);
    }
}

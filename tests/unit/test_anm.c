/* Unit tests of decoders/anm: the ANM.md §4.1 example byte for byte, a
 * truncation sweep, strict and lenient readers, validation, bind matrices
 * and a cross-check with ../shared/tools/anm_ref.py. */
#include <stdlib.h>
#include <unistd.h>

#include "anm.h"
#include "test.h"

/* ---- building files byte by byte ---- */

struct bytes {
    unsigned char b[8192];
    size_t n;
};

static void put_u8(struct bytes *o, unsigned v) { o->b[o->n++] = (unsigned char)v; }
static void put_u24(struct bytes *o, uint32_t v)
{
    put_u8(o, v >> 16), put_u8(o, (v >> 8) & 255), put_u8(o, v & 255);
}
static void put_u32(struct bytes *o, uint32_t v) { put_u24(o, v >> 8), put_u8(o, v & 255); }
static void put_f32(struct bytes *o, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    put_u32(o, u);
}
static void patch_u32(struct bytes *o, size_t at, uint32_t v)
{
    size_t n = o->n;
    o->n = at;
    put_u32(o, v);
    o->n = n;
}
/* Starts an atom; end_atom writes its size. */
static size_t begin_atom(struct bytes *o, uint32_t tag, uint32_t id)
{
    size_t at = o->n;
    put_u24(o, tag), put_u32(o, id), put_u32(o, 0);
    return at;
}
static void end_atom(struct bytes *o, size_t at) { patch_u32(o, at + 7, (uint32_t)(o->n - at)); }

/* A bone record: identity rotation and scale, translation (0, ty, 0), and
 * `extra` bytes of TransformAtom extension data. */
static void put_bone(struct bytes *o, int32_t id, int32_t parent, float ty, uint32_t tag,
                     size_t extra)
{
    const float f[17] = {0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, ty, 0, 1, 1, 1};
    size_t at;
    put_u32(o, (uint32_t)id), put_u32(o, (uint32_t)parent);
    at = begin_atom(o, tag, 100);
    for (int k = 0; k < 17; k++)
        put_f32(o, f[k]);
    while (extra--)
        put_u8(o, 0xEE);
    end_atom(o, at);
}

/* A whole file: one skeleton of `n` bones with the given ids and parents. */
static void put_file(struct bytes *o, size_t n, const int32_t *ids, const int32_t *parents)
{
    size_t top, skl;
    o->n = 0;
    top = begin_atom(o, W3DC_ANM_TAG_ANIMATION, 1);
    put_u32(o, 1), put_u8(o, 1);
    skl = begin_atom(o, W3DC_ANM_TAG_SKELETON, 2);
    put_u32(o, (uint32_t)n);
    for (size_t i = 0; i < n; i++)
        put_bone(o, ids[i], parents[i], 0.5f, W3DC_ANM_TAG_TRANSFORM, 0);
    end_atom(o, skl);
    end_atom(o, top);
}

/* Parses data[0..size) from an exact-size copy, so ASan sees overreads. */
static int parse_copy(const void *data, size_t size, int lenient, struct w3dc_anm_bone *bones,
                      size_t capacity, struct w3dc_anm *anm, struct w3dc_anm_error *err)
{
    struct w3dc_anm_options opt = {0, lenient};
    unsigned char *copy = malloc(size ? size : 1);
    int rc;
    memcpy(copy, data, size);
    rc = w3dc_anm_parse(copy, size, &opt, bones, capacity, anm, err);
    free(copy);
    return rc;
}

/* ---- the ANM.md §4.1 example ---- */

static const unsigned char example_head[] = {
    /* 0000 */ 0x41, 0x4E, 0x4D, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0xCD, 0x00, 0x00, 0x00, 0x01, 0x01,
    /* 0010 */ 0x53, 0x4B, 0x4C, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0xBD, 0x00, 0x00, 0x00, 0x02, 0x00,
    /* 0020 */ 0x00, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0x54, 0x52, 0x46, 0x00, 0x00, 0x00, 0x03, 0x00, 0x00,
    /* 0030 */ 0x00, 0x4F, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3F, 0x80, 0x00, 0x00, 0x00, 0x00,
    /* 0040 */ 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3F, 0x80, 0x00, 0x00, 0x00, 0x00,
    /* 0050 */ 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    /* 0060 */ 0x00, 0x00, 0x3F, 0x80, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3F, 0x80, 0x00, 0x00, 0x3F, 0x80,
    /* 0070 */ 0x00, 0x00, 0x3F, 0x80, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x54, 0x52,
    /* 0080 */ 0x46, 0x00, 0x00, 0x00, 0x04, 0x00, 0x00, 0x00, 0x4F,
};

/* The example of ANM.md §4.1 from its fields: two bones, translations
 * (0,1,0) and (0,0.5,0). */
static void example_skeleton(struct w3dc_anm_bone bones[2], struct w3dc_anm *anm)
{
    memset(bones, 0, 2 * sizeof *bones);
    bones[0].id = 0, bones[0].parent = W3DC_ANM_NO_PARENT;
    bones[1].id = 1, bones[1].parent = 0;
    bones[0].xform = bones[1].xform = w3dc_xform_identity();
    bones[0].xform.translation[1] = 1.0f;
    bones[1].xform.translation[1] = 0.5f;
    *anm = (struct w3dc_anm){.bones = bones, .bone_count = 2, .skeleton_count = 1,
                             .local_coordinates = 1};
}

static size_t example_bytes(unsigned char out[205])
{
    struct w3dc_anm_bone bones[2];
    struct w3dc_anm anm;
    size_t n = 0;
    example_skeleton(bones, &anm);
    if (w3dc_anm_write(&anm, out, 205, &n, NULL))
        return 0;
    return n;
}

TEST(anm_example_205_bytes)
{
    unsigned char out[205], again[205];
    /* The rest of bone 1's TransformAtom: rotation and scaleOrientation
     * (0,0,1,0), center 0, translation (0,0.5,0), scale 1 1 1. */
    static const unsigned char tail[68] = {
        0, 0, 0, 0, 0, 0, 0, 0, 0x3F, 0x80, 0, 0, 0, 0, 0, 0,
        0, 0, 0, 0, 0, 0, 0, 0, 0x3F, 0x80, 0, 0, 0, 0, 0, 0,
        0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
        0, 0, 0, 0, 0x3F, 0, 0, 0, 0, 0, 0, 0,
        0x3F, 0x80, 0, 0, 0x3F, 0x80, 0, 0, 0x3F, 0x80, 0, 0,
    };
    struct w3dc_anm_bone bones[2], expect[2];
    struct w3dc_anm anm, ref;
    struct w3dc_anm_error err;
    size_t n = 0;
    ASSERT_EQ_INT(example_bytes(out), 205);
    ASSERT_MEM_EQ(out, example_head, sizeof example_head);
    ASSERT_MEM_EQ(out + sizeof example_head, tail, sizeof tail);
    ASSERT_EQ_INT(sizeof example_head + sizeof tail, 205);
    ASSERT_EQ_INT(w3dc_anm_probe(out, 205, NULL, &n, &err), 0);
    ASSERT_EQ_INT(n, 2);
    ASSERT_EQ_INT(parse_copy(out, 205, 0, bones, 2, &anm, &err), 0);
    example_skeleton(expect, &ref);
    ASSERT_EQ_INT(anm.bone_count, 2);
    ASSERT_EQ_INT(anm.skeleton_count, 1);
    ASSERT_EQ_INT(anm.local_coordinates, 1);
    ASSERT_EQ_INT(anm.tolerated, 0);
    ASSERT_MEM_EQ(bones, expect, sizeof bones);
    ASSERT_EQ_INT(w3dc_anm_write(&anm, again, sizeof again, &n, &err), 0);
    ASSERT_MEM_EQ(again, out, 205);
}

/* Every proper prefix fails cleanly, strict or lenient. */
TEST(anm_truncation_sweep)
{
    unsigned char file[205];
    struct w3dc_anm_bone bones[2];
    struct w3dc_anm anm;
    struct w3dc_anm_error err;
    ASSERT_EQ_INT(example_bytes(file), 205);
    for (size_t len = 0; len < 205; len++)
        for (int lenient = 0; lenient < 2; lenient++) {
            int rc = parse_copy(file, len, lenient, bones, 2, &anm, &err);
            if (rc == 0)
                test__fail(__FILE__, __LINE__, "prefix %zu parsed (lenient %d)", len, lenient);
            ASSERT(rc != 0);
            ASSERT_EQ_INT(anm.bone_count, 0);
        }
    ASSERT_EQ_INT(parse_copy(file, 205, 0, bones, 2, &anm, &err), 0);
}

/* The same prefixes with the AnimationAtom size set to the prefix length,
 * so that the inner atoms are what runs past the end: each must fail. */
TEST(anm_inner_truncation_sweep)
{
    struct bytes o;
    struct w3dc_anm_bone bones[3];
    struct w3dc_anm anm;
    struct w3dc_anm_error err;
    put_file(&o, 3, (const int32_t[]){0, 1, 2}, (const int32_t[]){-1, 0, 1});
    for (size_t len = 16; len < o.n; len++) {
        struct bytes cut = o;
        cut.n = len;
        patch_u32(&cut, 7, (uint32_t)len);
        for (int lenient = 0; lenient < 2; lenient++)
            if (parse_copy(cut.b, cut.n, lenient, bones, 3, &anm, &err) == 0) {
                test__fail(__FILE__, __LINE__, "prefix %zu parsed (lenient %d)", len, lenient);
                return;
            }
    }
}

/* Every byte of a valid file flipped, one at a time: any result but a
 * crash (ASan) or a half-filled output. */
TEST(anm_byte_flip_sweep)
{
    struct bytes o;
    struct w3dc_anm_bone bones[3];
    struct w3dc_anm anm;
    w3dc_mat4 m[9];
    size_t parsed = 0;
    put_file(&o, 3, (const int32_t[]){0, 1, 2}, (const int32_t[]){-1, 0, 1});
    for (size_t i = 0; i < o.n; i++) {
        struct bytes flip = o;
        flip.b[i] ^= 0xFF;
        for (int lenient = 0; lenient < 2; lenient++) {
            if (parse_copy(flip.b, flip.n, lenient, bones, 3, &anm, NULL) != 0) {
                ASSERT_EQ_INT(anm.bone_count, 0);
                continue;
            }
            parsed++;
            ASSERT_EQ_INT(anm.bone_count, 3);
            (void)w3dc_anm_bind(&anm, m, m + 3, m + 6, NULL);
        }
    }
    /* The atom ids and float bytes are free: many flips still parse. */
    ASSERT(parsed > 0);
}

/* Every field of the example is byte-swapped: strict refuses the file
 * (the tag reads 'MNA'); lenient reads the same skeleton. */
static void swap(unsigned char *p, size_t n)
{
    for (size_t i = 0; i < n / 2; i++) {
        unsigned char t = p[i];
        p[i] = p[n - 1 - i], p[n - 1 - i] = t;
    }
}
static void swap_header(unsigned char *p) { swap(p, 3), swap(p + 3, 4), swap(p + 7, 4); }

TEST(anm_lenient_little_endian)
{
    unsigned char file[205];
    struct w3dc_anm_bone bones[2], expect[2];
    struct w3dc_anm anm, ref;
    struct w3dc_anm_error err;
    ASSERT_EQ_INT(example_bytes(file), 205);
    swap_header(file), swap(file + 11, 4);
    swap_header(file + 16), swap(file + 27, 4);
    for (size_t b = 0; b < 2; b++) {
        unsigned char *r = file + 31 + 87 * b;
        swap(r, 4), swap(r + 4, 4), swap_header(r + 8);
        for (int k = 0; k < 17; k++)
            swap(r + 19 + 4 * k, 4);
    }
    ASSERT_EQ_INT(parse_copy(file, 205, 0, bones, 2, &anm, &err), W3DC_ANM_BAD_TAG);
    ASSERT_EQ_STR(err.message, "offset 0: AnimationAtom type is 0x4D4E41, expected 0x414E4D");
    ASSERT_EQ_INT(parse_copy(file, 205, 1, bones, 2, &anm, &err), 0);
    ASSERT_EQ_INT(anm.tolerated, W3DC_ANM_TOLERATED_LITTLE_ENDIAN);
    example_skeleton(expect, &ref);
    ASSERT_MEM_EQ(bones, expect, sizeof bones);
}

/* One malformed file: the strict result, its message, and the lenient result. */
static void expect_parse(const struct bytes *o, int strict_rc, const char *message,
                         int lenient_rc, unsigned tolerated)
{
    struct w3dc_anm_bone bones[8];
    struct w3dc_anm anm;
    struct w3dc_anm_error err = {0};
    int rc = parse_copy(o->b, o->n, 0, bones, 8, &anm, &err);
    if (rc != strict_rc || (strict_rc && strcmp(err.message, message) != 0)) {
        test__fail(__FILE__, __LINE__, "strict: %d \"%s\", expected %d \"%s\"", rc,
                   rc ? err.message : "", strict_rc, message);
        return;
    }
    rc = parse_copy(o->b, o->n, 1, bones, 8, &anm, &err);
    if (rc != lenient_rc || (!rc && anm.tolerated != tolerated))
        test__fail(__FILE__, __LINE__, "lenient: %d (tolerated %u), expected %d (%u): %s",
                   rc, rc ? 0 : anm.tolerated, lenient_rc, tolerated,
                   rc ? err.message : "");
}

static const int32_t ids2[] = {0, 1}, parents2[] = {-1, 0};

TEST(anm_strict_and_lenient)
{
    struct bytes o;
    /* Bytes after the AnimationAtom. */
    put_file(&o, 2, ids2, parents2);
    put_u8(&o, 0);
    expect_parse(&o, W3DC_ANM_TRAILING_BYTES, "offset 205: 1 bytes after the AnimationAtom",
                 0, W3DC_ANM_TOLERATED_TRAILING_BYTES);
    /* A SkeletonAtom with another tag: strict skips it as unknown and then
     * misses the skeleton; lenient takes it by position. */
    put_file(&o, 2, ids2, parents2);
    o.b[16] = 'X';
    expect_parse(&o, W3DC_ANM_BAD_SKELETON_COUNT,
                 "offset 11: numSkeletons is 1, but 0 SkeletonAtoms follow", 0,
                 W3DC_ANM_TOLERATED_TAGS);
    /* A TransformAtom with another tag. */
    put_file(&o, 2, ids2, parents2);
    o.b[39] = 'X';
    expect_parse(&o, W3DC_ANM_BAD_TAG, "offset 39: TransformAtom type is 0x585246, expected 0x545246",
                 0, W3DC_ANM_TOLERATED_TAGS);
    /* numSkeletons 2 with one skeleton. */
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 11, 2);
    expect_parse(&o, W3DC_ANM_BAD_SKELETON_COUNT,
                 "offset 11: numSkeletons is 2, but 1 SkeletonAtoms follow", 0,
                 W3DC_ANM_TOLERATED_SKELETON_COUNT);
    /* A parent that is not in the file, and a bone that is its own parent. */
    put_file(&o, 2, ids2, (const int32_t[]){-1, 7});
    expect_parse(&o, W3DC_ANM_BAD_PARENT, "bone 1: boneID 1 has parentID 7", 0,
                 W3DC_ANM_TOLERATED_PARENTS);
    put_file(&o, 2, ids2, (const int32_t[]){0, 0});
    expect_parse(&o, W3DC_ANM_BAD_PARENT, "bone 0: boneID 0 has parentID 0", 0,
                 W3DC_ANM_TOLERATED_PARENTS);
}

TEST(anm_extension_and_unknown_atoms)
{
    struct bytes o;
    size_t top, skl, unk;
    /* A TransformAtom 4 bytes longer than 79, and an unknown atom after the
     * skeleton, are skipped by both readers (A17). */
    o.n = 0;
    top = begin_atom(&o, W3DC_ANM_TAG_ANIMATION, 1);
    put_u32(&o, 1), put_u8(&o, 1);
    skl = begin_atom(&o, W3DC_ANM_TAG_SKELETON, 2);
    put_u32(&o, 1);
    put_bone(&o, 0, -1, 1, W3DC_ANM_TAG_TRANSFORM, 4);
    end_atom(&o, skl);
    unk = begin_atom(&o, 0x585858, 9);
    put_u32(&o, 0xDEADBEEF);
    end_atom(&o, unk);
    end_atom(&o, top);
    expect_parse(&o, 0, "", 0, 0);
}

TEST(anm_structure_errors)
{
    struct bytes o;
    put_file(&o, 2, ids2, parents2);
    o.b[15] = 2;
    expect_parse(&o, W3DC_ANM_BAD_LOCAL_COORDINATES, "offset 15: localCoordinates is 2",
                 W3DC_ANM_BAD_LOCAL_COORDINATES, 0);
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 11, 0);
    expect_parse(&o, W3DC_ANM_BAD_SKELETON_COUNT, "offset 11: numSkeletons is 0",
                 W3DC_ANM_BAD_SKELETON_COUNT, 0);
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 27, 0);
    expect_parse(&o, W3DC_ANM_NO_BONES, "offset 27: SkeletonAtom.numBones is 0",
                 W3DC_ANM_NO_BONES, 0);
    /* A huge numBones is refused from the atom size, before any loop. */
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 27, 0xFFFFFFFF);
    expect_parse(&o, W3DC_ANM_BAD_SIZE,
                 "offset 27: SkeletonAtom.numBones is 4294967295, but 174 bytes hold at most 2 bones",
                 W3DC_ANM_BAD_SIZE, 0);
    /* A TransformAtom shorter than 79 bytes, and one longer than its skeleton. */
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 46, 78);
    expect_parse(&o, W3DC_ANM_BAD_SIZE, "offset 46: TransformAtom.size is 78, below 79",
                 W3DC_ANM_BAD_SIZE, 0);
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 133, 80);
    expect_parse(&o, W3DC_ANM_BAD_SIZE, "offset 133: TransformAtom.size is 80, outside 11..79",
                 W3DC_ANM_BAD_SIZE, 0);
    /* A skeleton larger than its bones: strict refuses, lenient skips. */
    put_file(&o, 2, ids2, parents2);
    put_u32(&o, 0);
    patch_u32(&o, 23, 193), patch_u32(&o, 7, 209);
    expect_parse(&o, W3DC_ANM_BAD_SIZE,
                 "offset 23: SkeletonAtom.size is 193, but its bones end after 189 bytes", 0,
                 W3DC_ANM_TOLERATED_TRAILING_BYTES);
    /* An AnimationAtom size beyond the data. */
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 7, 206);
    expect_parse(&o, W3DC_ANM_TRUNCATED, "offset 7: AnimationAtom.size is 206, the data has 205 bytes",
                 W3DC_ANM_TRUNCATED, 0);
}

TEST(anm_validation_errors)
{
    struct bytes o;
    put_file(&o, 3, (const int32_t[]){0, 1, 2}, (const int32_t[]){1, 2, 0});
    expect_parse(&o, W3DC_ANM_CYCLE, "bone 0: the ancestors of boneID 0 form a cycle", W3DC_ANM_CYCLE, 0);
    /* A cycle below a valid root. */
    put_file(&o, 3, (const int32_t[]){0, 1, 2}, (const int32_t[]){-1, 2, 1});
    expect_parse(&o, W3DC_ANM_CYCLE, "bone 1: the ancestors of boneID 1 form a cycle", W3DC_ANM_CYCLE, 0);
    put_file(&o, 2, (const int32_t[]){3, 3}, parents2);
    expect_parse(&o, W3DC_ANM_DUPLICATE_BONE_ID, "bone 1: boneID 3 is also bone 0",
                 W3DC_ANM_DUPLICATE_BONE_ID, 0);
    put_file(&o, 2, (const int32_t[]){0, 1024}, parents2);
    expect_parse(&o, W3DC_ANM_BAD_BONE_ID, "bone 1: boneID 1024", W3DC_ANM_BAD_BONE_ID, 0);
    put_file(&o, 2, (const int32_t[]){-2, 1}, parents2);
    expect_parse(&o, W3DC_ANM_BAD_BONE_ID, "bone 0: boneID -2", W3DC_ANM_BAD_BONE_ID, 0);
    /* A NaN translation. */
    put_file(&o, 2, ids2, parents2);
    patch_u32(&o, 31 + 8 + 11 + 48, 0x7FC00000);
    expect_parse(&o, W3DC_ANM_BAD_VALUE, "bone 0: boneID 0: transform field 12 is nan",
                 W3DC_ANM_BAD_VALUE, 0);
}

TEST(anm_bone_limit)
{
    struct bytes o;
    struct w3dc_anm_options opt = {1, 0};
    struct w3dc_anm_bone bones[2];
    struct w3dc_anm anm;
    struct w3dc_anm_error err;
    size_t n = 99;
    put_file(&o, 2, ids2, parents2);
    ASSERT_EQ_INT(w3dc_anm_probe(o.b, o.n, &opt, &n, &err), W3DC_ANM_OVER_LIMIT);
    ASSERT_EQ_STR(err.message, "offset 27: 2 bones, over the limit of 1");
    ASSERT_EQ_INT(n, 0);
    /* A capacity below the bone count is the same limit. */
    ASSERT_EQ_INT(w3dc_anm_parse(o.b, o.n, NULL, bones, 1, &anm, &err), W3DC_ANM_OVER_LIMIT);
    ASSERT_EQ_INT(w3dc_anm_parse(o.b, o.n, NULL, bones, 2, &anm, &err), 0);
    ASSERT_EQ_STR(w3dc_anm_strerror(W3DC_ANM_CYCLE), "the parent links form a cycle");
    ASSERT_EQ_STR(w3dc_anm_strerror(W3DC_ANM_RESULT_COUNT), "unknown result");
}

/* Children stored before their parents: the order puts parents first. */
TEST(anm_hierarchy_order)
{
    struct bytes o;
    struct w3dc_anm_bone bones[4];
    struct w3dc_anm anm;
    int32_t parent[4];
    uint32_t order[4];
    put_file(&o, 4, (const int32_t[]){3, 2, 1, 0}, (const int32_t[]){2, 0, 0, -1});
    ASSERT_EQ_INT(parse_copy(o.b, o.n, 0, bones, 4, &anm, NULL), 0);
    ASSERT_EQ_INT(w3dc_anm_hierarchy(&anm, parent, order, NULL), 0);
    ASSERT_EQ_INT(parent[0], 1);
    ASSERT_EQ_INT(parent[1], 3);
    ASSERT_EQ_INT(parent[2], 3);
    ASSERT_EQ_INT(parent[3], -1);
    /* Each pass walks the file in order: pass 1 places the root (3),
     * pass 2 its children (1, 2), pass 3 bone 0, the child of 1. */
    ASSERT_EQ_INT(order[0], 3);
    ASSERT_EQ_INT(order[1], 1);
    ASSERT_EQ_INT(order[2], 2);
    ASSERT_EQ_INT(order[3], 0);
}

/* Bone 1 (translation 0.5 under bone 0 at 1) sits at y = 1.5 in the bind
 * pose; its inverse bind matrix moves it back by 1.5. */
TEST(anm_bind_example)
{
    struct w3dc_anm_bone bones[2];
    struct w3dc_anm anm;
    w3dc_mat4 local[2], global[2], inverse[2];
    example_skeleton(bones, &anm);
    ASSERT_EQ_INT(w3dc_anm_bind(&anm, local, global, inverse, NULL), 0);
    ASSERT_NEAR(local[1].m[13], 0.5, 0);
    ASSERT_NEAR(global[1].m[13], 1.5, 0);
    ASSERT_NEAR(inverse[1].m[13], -1.5, 0);
    ASSERT_NEAR(inverse[0].m[13], -1.0, 0);
    /* localCoordinates 0: the same file now holds global transforms, so
     * bone 1's local translation is 0.5 - 1 = -0.5. */
    anm.local_coordinates = 0;
    ASSERT_EQ_INT(w3dc_anm_bind(&anm, local, global, inverse, NULL), 0);
    ASSERT_NEAR(global[1].m[13], 0.5, 0);
    ASSERT_NEAR(local[1].m[13], -0.5, 0);
    /* A zero scale has no inverse. */
    bones[1].xform.scale[2] = 0;
    anm.local_coordinates = 1;
    {
        struct w3dc_anm_error err;
        ASSERT_EQ_INT(w3dc_anm_bind(&anm, local, global, inverse, &err), W3DC_ANM_SINGULAR);
        ASSERT_EQ_INT(err.bone, 1);
    }
}

/* A small deterministic generator (64-bit LCG) for random skeletons. */
static uint64_t rng_state;
static double rng_unit(void)
{
    rng_state = rng_state * 6364136223846793005u + 1442695040888963407u;
    return (double)(rng_state >> 11) / 9007199254740992.0;
}
static float rng_range(double lo, double hi) { return (float)(lo + (hi - lo) * rng_unit()); }

/* Bone i's parent is a random earlier bone (or none); the ids are a
 * shuffled 0..n-1 so that file order and id order differ. */
static void random_skeleton(struct w3dc_anm_bone *bones, size_t n, struct w3dc_anm *anm)
{
    for (size_t i = 0; i < n; i++) {
        struct w3dc_xform *x = &bones[i].xform;
        bones[i].id = (int32_t)i;
        bones[i].skeleton = 0;
        for (int k = 0; k < 3; k++) {
            x->rotation[k] = rng_range(-1, 1);
            x->scale_orientation[k] = rng_range(-1, 1);
            x->center[k] = rng_range(-0.5, 0.5);
            x->translation[k] = rng_range(-1, 1);
            x->scale[k] = rng_range(0.8, 1.25);
        }
        x->rotation[3] = rng_range(-3.14159, 3.14159);
        x->scale_orientation[3] = rng_range(-3.14159, 3.14159);
    }
    for (size_t i = n - 1; i > 0; i--) {
        size_t j = (size_t)(rng_unit() * (double)(i + 1));
        int32_t t = bones[i].id;
        bones[i].id = bones[j].id, bones[j].id = t;
    }
    for (size_t i = 0; i < n; i++)
        bones[i].parent = i == 0 || rng_unit() < 0.1
                              ? W3DC_ANM_NO_PARENT
                              : bones[(size_t)(rng_unit() * (double)i)].id;
    *anm = (struct w3dc_anm){.bones = bones, .bone_count = n, .skeleton_count = 1,
                             .local_coordinates = 1};
}

TEST(anm_inverse_bind_identity)
{
    enum { N = 64 };
    static struct w3dc_anm_bone bones[N];
    static w3dc_mat4 local[N], global[N], inverse[N];
    struct w3dc_anm anm;
    rng_state = 12345;
    for (int round = 0; round < 20; round++) {
        random_skeleton(bones, N, &anm);
        ASSERT_EQ_INT(w3dc_anm_bind(&anm, local, global, inverse, NULL), 0);
        for (size_t i = 0; i < N; i++) {
            w3dc_mat4 k = w3dc_mat4_mul(&inverse[i], &global[i]);
            w3dc_mat4 id = w3dc_mat4_identity();
            for (int e = 0; e < 16; e++)
                ASSERT_NEAR(k.m[e], id.m[e], 1e-5);
        }
    }
}

/* A random skeleton written, parsed, written again: the same bytes. */
TEST(anm_random_round_trip)
{
    enum { N = 40 };
    static struct w3dc_anm_bone bones[N], back[N];
    static unsigned char file[16 + 15 + N * 87], again[sizeof file];
    struct w3dc_anm anm, parsed;
    size_t n = 0;
    rng_state = 99;
    random_skeleton(bones, N, &anm);
    ASSERT_EQ_INT(w3dc_anm_write_size(&anm), sizeof file);
    ASSERT_EQ_INT(w3dc_anm_write(&anm, file, sizeof file - 1, &n, NULL),
                  W3DC_ANM_BUFFER_TOO_SMALL);
    ASSERT_EQ_INT(w3dc_anm_write(&anm, file, sizeof file, &n, NULL), 0);
    ASSERT_EQ_INT(parse_copy(file, n, 0, back, N, &parsed, NULL), 0);
    ASSERT_MEM_EQ(back, bones, sizeof bones);
    ASSERT_EQ_INT(w3dc_anm_write(&parsed, again, sizeof again, &n, NULL), 0);
    ASSERT_MEM_EQ(again, file, sizeof file);
}

/* ---- cross-check with the independent Python codec ---- */

static int have_python(void)
{
    return system("python3 -c 'import struct' >/dev/null 2>&1") == 0;
}

/* Runs python3 with anm_ref importable; the script's stdout goes to `out`. */
static int run_python(const char *script, char *out, size_t size)
{
    char cmd[8192];
    FILE *p;
    size_t n;
    snprintf(cmd, sizeof cmd, "python3 -c '%s' '%s'", script, test_shared_path("tools"));
    if (!(p = popen(cmd, "r")))
        return -1;
    n = fread(out, 1, size - 1, p);
    out[n] = 0;
    return pclose(p) == 0 ? 0 : -1;
}

/* The fields of every bone, one line each: "id parent f0 ... f16" with
 * floats as %.9g (exact for float32). */
static void dump_bones(const struct w3dc_anm *anm, char *out, size_t size)
{
    size_t n = 0;
    for (size_t i = 0; i < anm->bone_count; i++) {
        const struct w3dc_xform *x = &anm->bones[i].xform;
        const float *groups[5] = {x->rotation, x->scale_orientation, x->center,
                                  x->translation, x->scale};
        static const int lens[5] = {4, 4, 3, 3, 3};
        n += (size_t)snprintf(out + n, size - n, "%d %d", (int)anm->bones[i].id,
                              (int)anm->bones[i].parent);
        for (int g = 0; g < 5; g++)
            for (int k = 0; k < lens[g]; k++)
                n += (size_t)snprintf(out + n, size - n, " %.9g", (double)groups[g][k]);
        n += (size_t)snprintf(out + n, size - n, "\n");
    }
}

/* Python prints the bones of a file the way dump_bones does. */
#define PY_DUMP                                                                      \
    "def dump(d):\n"                                                                  \
    "    for b in d[\"skeletons\"][0]:\n"                                             \
    "        v = list(b[\"rotation\"]) + list(b[\"scaleOrientation\"]) + "            \
    "list(b[\"center\"]) + list(b[\"translation\"]) + list(b[\"scale\"])\n"           \
    "        print(\" \".join([str(b[\"boneID\"]), str(b[\"parentID\"])] + "          \
    "[\"%%.9g\" %% f for f in v]))\n"

TEST(anm_python_cross_check)
{
    enum { N = 30 };
    static struct w3dc_anm_bone bones[N], back[N];
    static unsigned char file[16 + 15 + N * 87];
    static char c_dump[16384], py_dump[16384], script[4096];
    char path[] = "/tmp/w3dc-anm-XXXXXX";
    struct w3dc_anm anm, parsed;
    size_t n = 0;
    FILE *f;
    int fd;
    TEST_NEED_SHARED();
    if (!have_python()) {
        test__skip("python3 is missing");
        return;
    }
    /* C writes, Python reads. */
    rng_state = 7;
    random_skeleton(bones, N, &anm);
    ASSERT_EQ_INT(w3dc_anm_write(&anm, file, sizeof file, &n, NULL), 0);
    ASSERT((fd = mkstemp(path)) >= 0);
    f = fdopen(fd, "wb");
    ASSERT(f && fwrite(file, 1, n, f) == n);
    fclose(f);
    dump_bones(&anm, c_dump, sizeof c_dump);
    snprintf(script, sizeof script,
             "import sys\nsys.path.insert(0, sys.argv[1])\nimport anm_ref\n" PY_DUMP
             "dump(anm_ref.read_anm(open(\"%s\", \"rb\").read()))\n",
             path);
    ASSERT_EQ_INT(run_python(script, py_dump, sizeof py_dump), 0);
    unlink(path);
    ASSERT_EQ_STR(py_dump, c_dump);
    /* Python writes (its example and a chain of 5 bones), C reads. */
    snprintf(script, sizeof script,
             "import sys\nsys.path.insert(0, sys.argv[1])\nimport anm_ref\n" PY_DUMP
             "bones = [dict(boneID=i, parentID=i - 1, rotation=(0.6, 0, 0.8, 0.1 * i),\n"
             "    scaleOrientation=(0, 1, 0, -0.3), center=(0.25, 0, 0),\n"
             "    translation=(0, 1.0 / (i + 3), i), scale=(1, 2, 0.5)) for i in range(5)]\n"
             "bones[0][\"parentID\"] = -1\n"
             "open(\"%s\", \"wb\").write(anm_ref.write_anm([bones]))\n"
             "dump(anm_ref.read_anm(open(\"%s\", \"rb\").read()))\n",
             path, path);
    ASSERT_EQ_INT(run_python(script, py_dump, sizeof py_dump), 0);
    {
        unsigned char *data = NULL;
        long len;
        f = fopen(path, "rb");
        ASSERT(f);
        fseek(f, 0, SEEK_END);
        len = ftell(f);
        rewind(f);
        data = malloc((size_t)len);
        ASSERT(data && fread(data, 1, (size_t)len, f) == (size_t)len);
        fclose(f);
        unlink(path);
        n = (size_t)len;
        ASSERT_EQ_INT(parse_copy(data, n, 0, back, N, &parsed, NULL), 0);
        free(data);
    }
    ASSERT_EQ_INT(parsed.bone_count, 5);
    dump_bones(&parsed, c_dump, sizeof c_dump);
    ASSERT_EQ_STR(c_dump, py_dump);
}

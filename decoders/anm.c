/* ANM skeleton files (spec/ANM.md §4): reader, validation, bind pose, writer. */
#include "anm.h"

#include <assert.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static const char *const messages[] = {
#define W3DC_ANM__MSG(name, msg) msg,
    W3DC_ANM_RESULTS(W3DC_ANM__MSG)
#undef W3DC_ANM__MSG
};

const char *w3dc_anm_strerror(int result)
{
    if (result < 0 || result >= W3DC_ANM_RESULT_COUNT)
        return "unknown result";
    return messages[result];
}

/* Records a failure: the message is "offset N: detail" or "bone N: detail". */
__attribute__((format(printf, 5, 6)))
static int fail(struct w3dc_anm_error *err, int result, size_t offset, long bone,
                const char *fmt, ...)
{
    va_list ap;
    int n = 0;
    if (!err)
        return result;
    err->result = result;
    err->offset = offset;
    err->bone = bone;
    if (offset != W3DC_ANM_NO_OFFSET)
        n = snprintf(err->message, sizeof err->message, "offset %zu: ", offset);
    else if (bone >= 0)
        n = snprintf(err->message, sizeof err->message, "bone %ld: ", bone);
    va_start(ap, fmt);
    vsnprintf(err->message + n, sizeof err->message - (size_t)n, fmt, ap);
    va_end(ap);
    return result;
}

/* The 17 floats of a TransformAtom, in file order (ANM.md §4). */
#define FIELD_COUNT 17
static void xform_to_fields(const struct w3dc_xform *x, float f[FIELD_COUNT])
{
    memcpy(f, x->rotation, 4 * sizeof *f);
    memcpy(f + 4, x->scale_orientation, 4 * sizeof *f);
    memcpy(f + 8, x->center, 3 * sizeof *f);
    memcpy(f + 11, x->translation, 3 * sizeof *f);
    memcpy(f + 14, x->scale, 3 * sizeof *f);
}

static void xform_from_fields(struct w3dc_xform *x, const float f[FIELD_COUNT])
{
    memcpy(x->rotation, f, 4 * sizeof *f);
    memcpy(x->scale_orientation, f + 4, 4 * sizeof *f);
    memcpy(x->center, f + 8, 3 * sizeof *f);
    memcpy(x->translation, f + 11, 3 * sizeof *f);
    memcpy(x->scale, f + 14, 3 * sizeof *f);
}

/* ---- reader ---- */

struct reader {
    const unsigned char *data;
    size_t size;      /* of the data */
    int little;       /* a lenient parse found a little-endian file */
    int lenient;
    size_t max_bones; /* the caller's limit, capped by the output capacity */
    unsigned tolerated;
    struct w3dc_anm *out; /* NULL when probing */
    size_t bone_count;
    uint32_t skeleton_count;
};

static uint32_t get_u32(const struct reader *r, size_t off)
{
    const unsigned char *p = r->data + off;
    if (r->little)
        return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
               (uint32_t)p[3] << 24;
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static uint32_t get_u24(const struct reader *r, size_t off)
{
    const unsigned char *p = r->data + off;
    if (r->little)
        return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16;
    return (uint32_t)p[0] << 16 | (uint32_t)p[1] << 8 | p[2];
}

static float get_f32(const struct reader *r, size_t off)
{
    uint32_t u = get_u32(r, off);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

struct atom {
    size_t offset;
    uint32_t tag;
    size_t size;
};

/* Reads the header of the atom at `off` inside a parent that ends at `end`;
 * its size must fit in the parent. */
static int read_atom(struct reader *r, size_t off, size_t end, const char *what,
                     struct atom *a, struct w3dc_anm_error *err)
{
    if (end - off < W3DC_ANM_HEADER_SIZE)
        return fail(err, W3DC_ANM_TRUNCATED, off, -1,
                    "%s header needs 11 bytes, %zu left", what, end - off);
    a->offset = off;
    a->tag = get_u24(r, off);
    a->size = get_u32(r, off + 7);
    if (a->size < W3DC_ANM_HEADER_SIZE || a->size > end - off)
        return fail(err, W3DC_ANM_BAD_SIZE, off + 7, -1,
                    "%s.size is %zu, outside 11..%zu", what, a->size, end - off);
    return W3DC_ANM_OK;
}

/* Strict mode refuses another tag; lenient mode notes it (§4.2 step 2). */
static int expect_tag(struct reader *r, const struct atom *a, uint32_t tag,
                      const char *what, struct w3dc_anm_error *err)
{
    if (a->tag == tag)
        return W3DC_ANM_OK;
    if (!r->lenient)
        return fail(err, W3DC_ANM_BAD_TAG, a->offset, -1,
                    "%s type is 0x%06X, expected 0x%06X", what, (unsigned)a->tag,
                    (unsigned)tag);
    r->tolerated |= W3DC_ANM_TOLERATED_TAGS;
    return W3DC_ANM_OK;
}

static int read_skeleton(struct reader *r, const struct atom *skl, struct w3dc_anm_error *err)
{
    size_t end = skl->offset + skl->size, p = skl->offset + W3DC_ANM_HEADER_SIZE;
    uint32_t count;
    int rc;
    if (skl->size < W3DC_ANM_HEADER_SIZE + 4)
        return fail(err, W3DC_ANM_BAD_SIZE, skl->offset + 7, -1,
                    "SkeletonAtom.size is %zu, below 15", skl->size);
    count = get_u32(r, p);
    if (count == 0)
        return fail(err, W3DC_ANM_NO_BONES, p, -1, "SkeletonAtom.numBones is 0");
    /* A bone record is at least 87 bytes: this bounds the loop by the data. */
    if (count > (end - p - 4) / W3DC_ANM_BONE_RECORD_SIZE)
        return fail(err, W3DC_ANM_BAD_SIZE, p, -1,
                    "SkeletonAtom.numBones is %u, but %zu bytes hold at most %zu bones",
                    (unsigned)count, end - p - 4,
                    (end - p - 4) / W3DC_ANM_BONE_RECORD_SIZE);
    if (count > r->max_bones - r->bone_count)
        return fail(err, W3DC_ANM_OVER_LIMIT, p, -1,
                    "%zu bones, over the limit of %zu", r->bone_count + count,
                    r->max_bones);
    p += 4;
    for (uint32_t i = 0; i < count; i++) {
        struct atom trf;
        float f[FIELD_COUNT];
        if (end - p < 8)
            return fail(err, W3DC_ANM_TRUNCATED, p, -1,
                        "bone record needs 8 bytes before its TransformAtom, %zu left",
                        end - p);
        if ((rc = read_atom(r, p + 8, end, "TransformAtom", &trf, err)) ||
            (rc = expect_tag(r, &trf, W3DC_ANM_TAG_TRANSFORM, "TransformAtom", err)))
            return rc;
        /* A longer TransformAtom carries extension data, skipped (A17). */
        if (trf.size < W3DC_ANM_TRANSFORM_SIZE)
            return fail(err, W3DC_ANM_BAD_SIZE, trf.offset + 7, -1,
                        "TransformAtom.size is %zu, below 79", trf.size);
        if (r->out) {
            struct w3dc_anm_bone *b = &r->out->bones[r->bone_count];
            b->id = (int32_t)get_u32(r, p);
            b->parent = (int32_t)get_u32(r, p + 4);
            b->skeleton = r->skeleton_count;
            for (int k = 0; k < FIELD_COUNT; k++)
                f[k] = get_f32(r, trf.offset + W3DC_ANM_HEADER_SIZE + 4 * (size_t)k);
            xform_from_fields(&b->xform, f);
        }
        r->bone_count++;
        p = trf.offset + trf.size;
    }
    if (p != end) {
        if (!r->lenient)
            return fail(err, W3DC_ANM_BAD_SIZE, skl->offset + 7, -1,
                        "SkeletonAtom.size is %zu, but its bones end after %zu bytes",
                        skl->size, p - skl->offset);
        r->tolerated |= W3DC_ANM_TOLERATED_TRAILING_BYTES;
    }
    return W3DC_ANM_OK;
}

/* Steps 1-3 of ANM.md §4.2. */
static int read_file(struct reader *r, struct w3dc_anm_error *err)
{
    struct atom top, a;
    size_t off, end, little_size;
    uint32_t declared, found = 0;
    uint8_t local;
    int rc;
    if (r->size < W3DC_ANM_HEADER_SIZE)
        return fail(err, W3DC_ANM_TRUNCATED, 0, -1,
                    "AnimationAtom header needs 11 bytes, the data has %zu", r->size);
    /* Lenient step 1: a size that is right only when read little-endian
     * makes the whole file little-endian. */
    r->little = 1;
    little_size = get_u32(r, 7);
    r->little = 0;
    if (r->lenient && get_u32(r, 7) != r->size && little_size == r->size) {
        r->little = 1;
        r->tolerated |= W3DC_ANM_TOLERATED_LITTLE_ENDIAN;
    }
    top.offset = 0;
    top.size = get_u32(r, 7);
    top.tag = get_u24(r, 0);
    if ((rc = expect_tag(r, &top, W3DC_ANM_TAG_ANIMATION, "AnimationAtom", err)))
        return rc;
    if (top.size > r->size)
        return fail(err, W3DC_ANM_TRUNCATED, 7, -1,
                    "AnimationAtom.size is %zu, the data has %zu bytes", top.size, r->size);
    if (top.size < W3DC_ANM_HEADER_SIZE + 5)
        return fail(err, W3DC_ANM_BAD_SIZE, 7, -1, "AnimationAtom.size is %zu, below 16",
                    top.size);
    if (top.size < r->size) {
        if (!r->lenient)
            return fail(err, W3DC_ANM_TRAILING_BYTES, top.size, -1,
                        "%zu bytes after the AnimationAtom", r->size - top.size);
        r->tolerated |= W3DC_ANM_TOLERATED_TRAILING_BYTES;
    }
    end = top.size;
    declared = get_u32(r, 11);
    local = r->data[15];
    if (declared == 0)
        return fail(err, W3DC_ANM_BAD_SKELETON_COUNT, 11, -1, "numSkeletons is 0");
    if (local > 1)
        return fail(err, W3DC_ANM_BAD_LOCAL_COORDINATES, 15, -1,
                    "localCoordinates is %u", (unsigned)local);
    for (off = 16; off < end; off += a.size) {
        int skeleton;
        if ((rc = read_atom(r, off, end, "atom", &a, err)))
            return rc;
        /* Strict: skeletons are SkeletonAtoms, other atoms are skipped (A17).
         * Lenient: the first numSkeletons atoms are skeletons (§4.2 step 2). */
        skeleton = r->lenient ? found < declared : a.tag == W3DC_ANM_TAG_SKELETON;
        if (!skeleton)
            continue;
        if (found == declared)
            return fail(err, W3DC_ANM_BAD_SKELETON_COUNT, off, -1,
                        "SkeletonAtom %u, but numSkeletons is %u", (unsigned)found + 1,
                        (unsigned)declared);
        if ((rc = expect_tag(r, &a, W3DC_ANM_TAG_SKELETON, "SkeletonAtom", err)) ||
            (rc = read_skeleton(r, &a, err)))
            return rc;
        r->skeleton_count = ++found;
    }
    if (found < declared) {
        if (!r->lenient || found == 0)
            return fail(err, W3DC_ANM_BAD_SKELETON_COUNT, 11, -1,
                        "numSkeletons is %u, but %u SkeletonAtoms follow",
                        (unsigned)declared, (unsigned)found);
        r->tolerated |= W3DC_ANM_TOLERATED_SKELETON_COUNT;
    }
    if (r->out)
        r->out->local_coordinates = local;
    return W3DC_ANM_OK;
}

static size_t limit_of(const struct w3dc_anm_options *opt)
{
    if (opt && opt->max_bones && opt->max_bones < W3DC_ANM_MAX_BONES)
        return opt->max_bones;
    return W3DC_ANM_MAX_BONES;
}

int w3dc_anm_probe(const void *data, size_t size, const struct w3dc_anm_options *opt,
                   size_t *bone_count, struct w3dc_anm_error *err)
{
    struct reader r = {.data = data, .size = size, .lenient = opt && opt->lenient,
                       .max_bones = limit_of(opt)};
    int rc = read_file(&r, err);
    if (bone_count)
        *bone_count = rc ? 0 : r.bone_count;
    return rc;
}

/* A9, lenient: a parentID naming the bone itself or no bone of its skeleton
 * makes the bone a root. */
static void make_orphans_roots(struct w3dc_anm *anm)
{
    int32_t index_of[W3DC_ANM_MAX_BONE_ID + 1];
    for (size_t i = 0; i <= W3DC_ANM_MAX_BONE_ID; i++)
        index_of[i] = -1;
    for (size_t i = 0; i < anm->bone_count; i++) {
        int32_t id = anm->bones[i].id;
        if (id >= 0 && id <= W3DC_ANM_MAX_BONE_ID && index_of[id] < 0)
            index_of[id] = (int32_t)i;
    }
    for (size_t i = 0; i < anm->bone_count; i++) {
        struct w3dc_anm_bone *b = &anm->bones[i];
        int32_t p = b->parent;
        if (p == W3DC_ANM_NO_PARENT)
            continue;
        if (p == b->id || p < 0 || p > W3DC_ANM_MAX_BONE_ID || index_of[p] < 0 ||
            anm->bones[index_of[p]].skeleton != b->skeleton) {
            b->parent = W3DC_ANM_NO_PARENT;
            anm->tolerated |= W3DC_ANM_TOLERATED_PARENTS;
        }
    }
}

int w3dc_anm_parse(const void *data, size_t size, const struct w3dc_anm_options *opt,
                   struct w3dc_anm_bone *bones, size_t capacity, struct w3dc_anm *anm,
                   struct w3dc_anm_error *err)
{
    size_t limit = limit_of(opt);
    struct reader r = {.data = data, .size = size, .lenient = opt && opt->lenient,
                       .max_bones = capacity < limit ? capacity : limit, .out = anm};
    int rc;
    memset(anm, 0, sizeof *anm);
    anm->bones = bones;
    if ((rc = read_file(&r, err)))
        goto fail;
    anm->bone_count = r.bone_count;
    anm->skeleton_count = r.skeleton_count;
    anm->tolerated = r.tolerated;
    if (r.lenient)
        make_orphans_roots(anm);
    if ((rc = w3dc_anm_validate(anm, err)))
        goto fail;
    return W3DC_ANM_OK;
fail:
    memset(anm, 0, sizeof *anm);
    return rc;
}

/* ---- validation and hierarchy (§4.2 step 4) ---- */

/* Checks anm; fills parent[] and order[] (bone_count entries each). */
static int check(const struct w3dc_anm *anm, int32_t *parent, uint32_t *order,
                 struct w3dc_anm_error *err)
{
    int32_t index_of[W3DC_ANM_MAX_BONE_ID + 1];
    unsigned char placed[W3DC_ANM_MAX_BONES] = {0};
    size_t n = anm->bone_count, placed_count = 0;
    if (anm->local_coordinates > 1)
        return fail(err, W3DC_ANM_BAD_LOCAL_COORDINATES, W3DC_ANM_NO_OFFSET, -1,
                    "localCoordinates is %u", (unsigned)anm->local_coordinates);
    if (n == 0 || anm->skeleton_count == 0)
        return fail(err, W3DC_ANM_NO_BONES, W3DC_ANM_NO_OFFSET, -1,
                    "%zu bones in %u skeletons", n, (unsigned)anm->skeleton_count);
    if (n > W3DC_ANM_MAX_BONES)
        return fail(err, W3DC_ANM_OVER_LIMIT, W3DC_ANM_NO_OFFSET, -1,
                    "%zu bones, over %u", n, W3DC_ANM_MAX_BONES);
    for (size_t i = 0; i <= W3DC_ANM_MAX_BONE_ID; i++)
        index_of[i] = -1;
    for (size_t i = 0; i < n; i++) {
        const struct w3dc_anm_bone *b = &anm->bones[i];
        uint32_t previous = i ? anm->bones[i - 1].skeleton : 0;
        float f[FIELD_COUNT];
        if (b->skeleton != previous && (i == 0 || b->skeleton != previous + 1))
            return fail(err, W3DC_ANM_BAD_SKELETON_COUNT, W3DC_ANM_NO_OFFSET, (long)i,
                        "in skeleton %u after a bone of skeleton %u",
                        (unsigned)b->skeleton, (unsigned)previous);
        if (b->id < 0 || b->id > W3DC_ANM_MAX_BONE_ID)
            return fail(err, W3DC_ANM_BAD_BONE_ID, W3DC_ANM_NO_OFFSET, (long)i,
                        "boneID %ld", (long)b->id);
        if (index_of[b->id] >= 0)
            return fail(err, W3DC_ANM_DUPLICATE_BONE_ID, W3DC_ANM_NO_OFFSET, (long)i,
                        "boneID %ld is also bone %ld", (long)b->id, (long)index_of[b->id]);
        index_of[b->id] = (int32_t)i;
        xform_to_fields(&b->xform, f);
        for (int k = 0; k < FIELD_COUNT; k++)
            if (!isfinite(f[k]))
                return fail(err, W3DC_ANM_BAD_VALUE, W3DC_ANM_NO_OFFSET, (long)i,
                            "boneID %ld: transform field %d is %g", (long)b->id, k,
                            (double)f[k]);
    }
    if (anm->bones[n - 1].skeleton + 1 != anm->skeleton_count)
        return fail(err, W3DC_ANM_BAD_SKELETON_COUNT, W3DC_ANM_NO_OFFSET, -1,
                    "the bones fill %u skeletons, skeleton_count is %u",
                    (unsigned)anm->bones[n - 1].skeleton + 1,
                    (unsigned)anm->skeleton_count);
    for (size_t i = 0; i < n; i++) {
        const struct w3dc_anm_bone *b = &anm->bones[i];
        int32_t p = b->parent;
        parent[i] = -1;
        if (p == W3DC_ANM_NO_PARENT)
            continue;
        if (p < 0 || p > W3DC_ANM_MAX_BONE_ID || index_of[p] < 0 || p == b->id ||
            anm->bones[index_of[p]].skeleton != b->skeleton)
            return fail(err, W3DC_ANM_BAD_PARENT, W3DC_ANM_NO_OFFSET, (long)i,
                        "boneID %ld has parentID %ld", (long)b->id, (long)p);
        parent[i] = index_of[p];
    }
    /* Parents first: each pass places the bones whose parent is placed; a
     * pass that places nothing leaves only bones on a cycle (n <= 1024
     * bounds the passes). */
    while (placed_count < n) {
        size_t before = placed_count, first = n;
        for (size_t i = 0; i < n; i++) {
            if (placed[i])
                continue;
            if (parent[i] < 0 || placed[parent[i]]) {
                placed[i] = 1;
                order[placed_count++] = (uint32_t)i;
            } else if (first == n) {
                first = i;
            }
        }
        if (placed_count == before)
            return fail(err, W3DC_ANM_CYCLE, W3DC_ANM_NO_OFFSET, (long)first,
                        "the ancestors of boneID %ld form a cycle",
                        (long)anm->bones[first].id);
    }
    return W3DC_ANM_OK;
}

int w3dc_anm_hierarchy(const struct w3dc_anm *anm, int32_t *parent_index, uint32_t *order,
                       struct w3dc_anm_error *err)
{
    int32_t parent[W3DC_ANM_MAX_BONES];
    uint32_t o[W3DC_ANM_MAX_BONES];
    int rc = check(anm, parent, o, err);
    if (rc)
        return rc;
    if (parent_index)
        memcpy(parent_index, parent, anm->bone_count * sizeof *parent);
    if (order)
        memcpy(order, o, anm->bone_count * sizeof *o);
    return W3DC_ANM_OK;
}

int w3dc_anm_validate(const struct w3dc_anm *anm, struct w3dc_anm_error *err)
{
    return w3dc_anm_hierarchy(anm, NULL, NULL, err);
}

/* ---- bind pose (BBA.md §6.3-6.4) ---- */

int w3dc_anm_bind(const struct w3dc_anm *anm, w3dc_mat4 *local, w3dc_mat4 *global,
                  w3dc_mat4 *inverse_bind, struct w3dc_anm_error *err)
{
    int32_t parent[W3DC_ANM_MAX_BONES];
    uint32_t order[W3DC_ANM_MAX_BONES];
    int rc = check(anm, parent, order, err);
    assert(local && global && inverse_bind);
    if (rc)
        return rc;
    for (size_t k = 0; k < anm->bone_count; k++) {
        uint32_t i = order[k];
        int32_t p = parent[i];
        w3dc_mat4 m = w3dc_xform_local_matrix(&anm->bones[i].xform);
        if (p < 0) {
            local[i] = global[i] = m;
        } else if (anm->local_coordinates) {
            local[i] = m;
            global[i] = w3dc_mat4_mul(&global[p], &m);
        } else {
            /* The parent comes first, so its inverse is ready. */
            global[i] = m;
            local[i] = w3dc_mat4_mul(&inverse_bind[p], &m);
        }
        if (w3dc_mat4_invert(&global[i], &inverse_bind[i]))
            return fail(err, W3DC_ANM_SINGULAR, W3DC_ANM_NO_OFFSET, (long)i,
                        "boneID %ld: the bind matrix is singular (a zero scale?)",
                        (long)anm->bones[i].id);
    }
    return W3DC_ANM_OK;
}

/* ---- writer (§4.3) ---- */

size_t w3dc_anm_write_size(const struct w3dc_anm *anm)
{
    return W3DC_ANM_HEADER_SIZE + 5 +
           (size_t)anm->skeleton_count * (W3DC_ANM_HEADER_SIZE + 4) +
           anm->bone_count * W3DC_ANM_BONE_RECORD_SIZE;
}

static unsigned char *put_u32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24), p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8), p[3] = (unsigned char)v;
    return p + 4;
}

static unsigned char *put_header(unsigned char *p, uint32_t tag, uint32_t id, size_t size)
{
    p[0] = (unsigned char)(tag >> 16), p[1] = (unsigned char)(tag >> 8);
    p[2] = (unsigned char)tag;
    return put_u32(put_u32(p + 3, id), (uint32_t)size);
}

int w3dc_anm_write(const struct w3dc_anm *anm, void *out, size_t capacity, size_t *written,
                   struct w3dc_anm_error *err)
{
    unsigned char *p = out;
    uint32_t atom_id = 1;
    size_t size, i = 0;
    int rc = w3dc_anm_validate(anm, err);
    if (rc)
        return rc;
    /* At most 1024 bones: the size is far below 2^32. */
    size = w3dc_anm_write_size(anm);
    if (capacity < size)
        return fail(err, W3DC_ANM_BUFFER_TOO_SMALL, W3DC_ANM_NO_OFFSET, -1,
                    "%zu bytes needed, %zu given", size, capacity);
    p = put_header(p, W3DC_ANM_TAG_ANIMATION, atom_id++, size);
    p = put_u32(p, anm->skeleton_count);
    *p++ = anm->local_coordinates;
    for (uint32_t s = 0; s < anm->skeleton_count; s++) {
        size_t first = i;
        while (i < anm->bone_count && anm->bones[i].skeleton == s)
            i++;
        p = put_header(p, W3DC_ANM_TAG_SKELETON, atom_id++,
                       W3DC_ANM_HEADER_SIZE + 4 + (i - first) * W3DC_ANM_BONE_RECORD_SIZE);
        p = put_u32(p, (uint32_t)(i - first));
        for (size_t b = first; b < i; b++) {
            float f[FIELD_COUNT];
            p = put_u32(p, (uint32_t)anm->bones[b].id);
            p = put_u32(p, (uint32_t)anm->bones[b].parent);
            p = put_header(p, W3DC_ANM_TAG_TRANSFORM, atom_id++, W3DC_ANM_TRANSFORM_SIZE);
            xform_to_fields(&anm->bones[b].xform, f);
            for (int k = 0; k < FIELD_COUNT; k++) {
                uint32_t u;
                memcpy(&u, &f[k], sizeof u);
                p = put_u32(p, u);
            }
        }
    }
    assert((size_t)(p - (unsigned char *)out) == size);
    if (written)
        *written = size;
    return W3DC_ANM_OK;
}

/* The WebAssembly exports (wasm.h): thin wrappers of the decoders that keep
 * their last result and flatten it into 32-bit records for wasm.js. */
#include "wasm.h"

#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "anm.h"
#include "bba.h"
#include "sc3dmc.h"

#define EXPORT(name) __attribute__((export_name(#name)))

_Static_assert(sizeof(void *) == 4, "the records are laid out for wasm32");
_Static_assert(sizeof(struct w3dc_wasm_mesh) == 35 * 4, "mesh record: 4-byte fields only");
_Static_assert(sizeof(struct w3dc_wasm_float_attr) == 68 * 4, "float record: 4-byte fields only");
_Static_assert(sizeof(struct w3dc_wasm_int_attr) == 5 * 4, "int record: 4-byte fields only");
_Static_assert(sizeof(struct w3dc_vbuf_mesh) == 20 * 4 && offsetof(struct w3dc_vbuf_mesh, bbox_min) == 14 * 4,
               "vbuf mesh record: 4-byte fields only");
_Static_assert(sizeof(struct w3dc_wasm_bone) == 20 * 4, "bone record: 4-byte fields only");
_Static_assert(sizeof(struct w3dc_xform) == 17 * sizeof(float), "xform: 17 floats");
_Static_assert(sizeof(struct w3dc_wasm_bba_frame) == 6 * 4, "frame record: 4-byte fields only");
_Static_assert(sizeof(struct w3dc_wasm_bba_header) == 50 * 4, "header record: 4-byte fields only");
_Static_assert(offsetof(struct w3dc_bba_update, mask) == 2 && offsetof(struct w3dc_bba_update, value) == 8 &&
               sizeof(struct w3dc_bba_update) == 136, "updates are read in place (wasm.h)");
_Static_assert(offsetof(struct w3dc_bba_bone, rotation_order) == 2 && sizeof(struct w3dc_bba_bone) == 4,
               "bones are read in place (wasm.h)");

/* The result names of each module, from its X-macro table. */
#define NAME(name, msg) #name,
static const char *const sc3dmc_names[] = {W3DC_SC3DMC_RESULTS(NAME)};
static const char *const anm_names[] = {W3DC_ANM_RESULTS(NAME)};
static const char *const bba_names[] = {W3DC_BBA_RESULTS(NAME)};
#undef NAME

static struct w3dc_wasm_error last_error;

static void fail(const char *name, int code, size_t offset, long item, const char *message)
{
    last_error.code = code;
    last_error.offset = (int32_t)offset;
    last_error.item = (int32_t)item;
    strncpy(last_error.name, name, sizeof last_error.name - 1);
    strncpy(last_error.message, message, sizeof last_error.message - 1);
}

EXPORT(w3dc_wasm_error) const struct w3dc_wasm_error *w3dc_wasm_error(void)
{
    return &last_error;
}

EXPORT(w3dc_wasm_alloc) void *w3dc_wasm_alloc(size_t size)
{
    return malloc(size);
}

EXPORT(w3dc_wasm_free) void w3dc_wasm_free(void *p)
{
    free(p);
}

/* ---- SC3DMC ------------------------------------------------------------ */

static struct {
    struct w3dc_sc3dmc_mesh mesh;
    struct w3dc_wasm_mesh out;
    struct w3dc_wasm_float_attr *floats;
    struct w3dc_wasm_int_attr *ints;
    struct w3dc_vbuf_layout layout;
} kept;

EXPORT(w3dc_wasm_sc3dmc_release) void w3dc_wasm_sc3dmc_release(void)
{
    w3dc_sc3dmc_mesh_free(&kept.mesh);
    free(kept.floats);
    free(kept.ints);
    w3dc_vbuf_layout_free(&kept.layout);
    memset(&kept, 0, sizeof kept);
}

static void fail_sc3dmc(const struct w3dc_sc3dmc_error *err)
{
    fail(sc3dmc_names[err->result], err->result, err->offset, err->item, err->message);
}

EXPORT(w3dc_wasm_sc3dmc_decode)
const struct w3dc_wasm_mesh *w3dc_wasm_sc3dmc_decode(const void *data, size_t size,
                                                     const uint32_t *limits)
{
    const struct w3dc_sc3dmc_limits lim = {limits[0], limits[1], limits[2], limits[3], limits[4]};
    struct w3dc_sc3dmc_mesh *m = &kept.mesh;
    struct w3dc_wasm_mesh *o = &kept.out;
    struct w3dc_sc3dmc_error err;
    w3dc_wasm_sc3dmc_release();
    if (w3dc_sc3dmc_decode(data, size, &lim, NULL, m, &err) != 0) {
        fail_sc3dmc(&err);
        return NULL;
    }
    kept.floats = calloc(m->nfloat ? m->nfloat : 1, sizeof *kept.floats);
    kept.ints = calloc(m->nint ? m->nint : 1, sizeof *kept.ints);
    if (!kept.floats || !kept.ints) {
        w3dc_wasm_sc3dmc_release();
        fail(sc3dmc_names[W3DC_SC3DMC_NO_MEMORY], W3DC_SC3DMC_NO_MEMORY, 0, 0,
             w3dc_sc3dmc_strerror(W3DC_SC3DMC_NO_MEMORY));
        return NULL;
    }
    for (uint32_t a = 0; a < m->nfloat; a++) {
        const struct w3dc_sc3dmc_float_attr *fa = &m->floats[a];
        struct w3dc_wasm_float_attr *f = &kept.floats[a];
        *f = (struct w3dc_wasm_float_attr){fa->dim, fa->type, fa->qbits, fa->pred,
                                           fa->section_bytes, fa->data, {0}, {0}};
        memcpy(f->min, fa->min, sizeof f->min);
        memcpy(f->max, fa->max, sizeof f->max);
    }
    for (uint32_t a = 0; a < m->nint; a++) {
        const struct w3dc_sc3dmc_int_attr *ia = &m->ints[a];
        kept.ints[a] = (struct w3dc_wasm_int_attr){ia->dim, ia->type, ia->pred,
                                                   ia->section_bytes, ia->data};
    }
    *o = (struct w3dc_wasm_mesh){
        .ncoord = m->ncoord, .nnormal = m->nnormal, .ntriangles = m->ntriangles,
        .nfloat = m->nfloat, .nint = m->nint,
        .coords = m->coords, .normals = m->normals, .triangles = m->triangles,
        .floats = kept.floats, .ints = kept.ints,
        .stream_type = m->stream_type, .stream_size = m->stream_size,
        .encode_mode = m->encode_mode, .crease_angle = m->crease_angle, .flags = m->flags,
        .triangle_order_coded = (uint32_t)m->triangle_order_coded,
        .coord_qbits = m->coord_qbits, .coord_pred = m->coord_pred,
        .normal_qbits = m->normal_qbits, .normal_pred = m->normal_pred,
        .connectivity_bytes = m->connectivity_bytes, .coord_bytes = m->coord_bytes,
        .normal_bytes = m->normal_bytes,
    };
    memcpy(o->coord_min, m->coord_min, sizeof o->coord_min);
    memcpy(o->coord_max, m->coord_max, sizeof o->coord_max);
    memcpy(o->normal_min, m->normal_min, sizeof o->normal_min);
    memcpy(o->normal_max, m->normal_max, sizeof o->normal_max);
    return o;
}

EXPORT(w3dc_wasm_sc3dmc_webgl)
const struct w3dc_vbuf_mesh *w3dc_wasm_sc3dmc_webgl(const void *data, size_t size,
                                                   const uint32_t *limits, uint32_t nbones,
                                                   uint32_t nmaterials)
{
    const struct w3dc_sc3dmc_limits lim = {limits[0], limits[1], limits[2], limits[3], limits[4]};
    struct w3dc_sc3dmc_error err = {0};
    w3dc_wasm_sc3dmc_release();
    if (w3dc_sc3dmc_decode(data, size, &lim, NULL, &kept.mesh, &err) != 0 ||
        w3dc_vbuf_layout_sc3dmc(&kept.mesh, nbones, nmaterials, &kept.layout, &err) != 0) {
        w3dc_wasm_sc3dmc_release();
        fail_sc3dmc(&err);
        return NULL;
    }
    return &kept.layout.mesh;
}

/* ---- ANM --------------------------------------------------------------- */

/* A skeleton has at most W3DC_ANM_MAX_BONES bones (ANM.md §4.2): static
 * room for them (170 KiB of zeroed memory, not in the module's file). */
static struct w3dc_anm_bone anm_bones[W3DC_ANM_MAX_BONES];
static struct w3dc_wasm_bone anm_out[W3DC_ANM_MAX_BONES];
static struct w3dc_wasm_anm kept_anm;

EXPORT(w3dc_wasm_anm_parse)
const struct w3dc_wasm_anm *w3dc_wasm_anm_parse(const void *data, size_t size,
                                                uint32_t max_bones, int lenient)
{
    const struct w3dc_anm_options opt = {max_bones, lenient};
    struct w3dc_anm_error err;
    struct w3dc_anm anm;
    if (w3dc_anm_parse(data, size, &opt, anm_bones, W3DC_ANM_MAX_BONES, &anm, &err) != 0) {
        fail(anm_names[err.result], err.result, err.offset, err.bone, err.message);
        return NULL;
    }
    for (size_t i = 0; i < anm.bone_count; i++) {
        const struct w3dc_anm_bone *b = &anm_bones[i];
        anm_out[i] = (struct w3dc_wasm_bone){b->id, b->parent, b->skeleton, {0}};
        memcpy(anm_out[i].xform, &b->xform, sizeof anm_out[i].xform);
    }
    kept_anm = (struct w3dc_wasm_anm){(uint32_t)anm.bone_count, anm.skeleton_count,
                                      anm.local_coordinates, anm.tolerated, anm_out};
    return &kept_anm;
}

/* ---- BBA --------------------------------------------------------------- */

struct w3dc_wasm_bba {
    struct w3dc_wasm_bba_frame frame;    /* the records JS reads: first */
    struct w3dc_wasm_bba_header header;
    struct w3dc_bba_limits limits;
    struct w3dc_bba_decoder dec;
    int has_header, result;              /* result: the first error, sticky */
    unsigned char *buf;                  /* bytes [start, end) not decoded */
    size_t start, end, capacity;
};

static int bba_fail(struct w3dc_wasm_bba *s, int r)
{
    s->result = r;
    fail(bba_names[r], r, s->start, 0, w3dc_bba_strerror(r));
    return r;
}

EXPORT(w3dc_wasm_bba_open) struct w3dc_wasm_bba *w3dc_wasm_bba_open(const uint32_t *limits)
{
    struct w3dc_wasm_bba *s = calloc(1, sizeof *s);
    if (!s) {
        fail(bba_names[W3DC_BBA_NO_MEMORY], W3DC_BBA_NO_MEMORY, 0, 0,
             w3dc_bba_strerror(W3DC_BBA_NO_MEMORY));
        return NULL;
    }
    s->limits = (struct w3dc_bba_limits){limits[0], limits[1], limits[2]};
    return s;
}

EXPORT(w3dc_wasm_bba_close) void w3dc_wasm_bba_close(struct w3dc_wasm_bba *s)
{
    if (!s)
        return;
    if (s->has_header)
        w3dc_bba_decoder_free(&s->dec);
    free(s->buf);
    free(s);
}

EXPORT(w3dc_wasm_bba_pending) uint32_t w3dc_wasm_bba_pending(const struct w3dc_wasm_bba *s)
{
    return (uint32_t)(s->end - s->start);
}

EXPORT(w3dc_wasm_bba_push) void *w3dc_wasm_bba_push(struct w3dc_wasm_bba *s, size_t size)
{
    size_t live = s->end - s->start;
    if (s->end + size > s->capacity) {
        /* Drop what was decoded; grow only when the live bytes need it. */
        size_t cap = s->capacity ? s->capacity : 1024;
        while (cap < live + size)
            cap *= 2;
        if (cap == s->capacity) {
            memmove(s->buf, s->buf + s->start, live);
        } else {
            unsigned char *grown = malloc(cap);
            if (!grown) {
                bba_fail(s, W3DC_BBA_NO_MEMORY);
                return NULL;
            }
            if (live)
                memcpy(grown, s->buf + s->start, live);
            free(s->buf);
            s->buf = grown;
            s->capacity = cap;
        }
        s->start = 0;
        s->end = live;
    }
    s->end += size;
    return s->buf + s->end - size;
}

/* The header record of the decoder's header (bba.js probe's fields). */
static void bba_header_record(struct w3dc_wasm_bba *s)
{
    const struct w3dc_bba_header *h = &s->dec.header;
    struct w3dc_wasm_bba_header *o = &s->header;
    *o = (struct w3dc_wasm_bba_header){h->coding_mode, h->flags, h->fps_num, h->fps_den,
                                       h->num_output_frames, h->num_bones, (uint32_t)h->size,
                                       h->bones, {0}, {{0}}, {{0}}};
    for (int c = 0; h->coding_mode == W3DC_BBA_CODED && c < W3DC_BBA_NUM_CLASSES; c++)
        o->nbits[c] = h->quant.nbits[c];
    memcpy(o->min, h->quant.min, sizeof o->min);
    memcpy(o->max, h->quant.max, sizeof o->max);
}

EXPORT(w3dc_wasm_bba_next) int w3dc_wasm_bba_next(struct w3dc_wasm_bba *s)
{
    const unsigned char *p = s->buf + s->start;
    size_t avail = s->end - s->start, used;
    struct w3dc_bba_frame f;
    int r;
    if (s->result)
        return bba_fail(s, s->result);
    if (!s->has_header) {
        r = w3dc_bba_decoder_init(&s->dec, p, avail, &s->limits, &used);
        if (r == W3DC_BBA_NEED_MORE)
            return W3DC_BBA_NEED_MORE;
        if (r != W3DC_BBA_OK)
            return bba_fail(s, r);
        s->has_header = 1;
        bba_header_record(s);
        s->start += used;
        p += used;
        avail -= used;
    }
    r = w3dc_bba_decode_frame(&s->dec, p, avail, &used, &f);
    if (r == W3DC_BBA_NEED_MORE)
        return r;
    if (r != W3DC_BBA_OK)
        return bba_fail(s, r);
    s->start += used;
    /* Components outside the mask read 0, as in bba.js (bba.h leaves them
     * unspecified). */
    for (unsigned k = 0; k < f.num_updates; k++)
        for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++)
            if (!(f.updates[k].mask >> c & 1))
                f.updates[k].value[c] = 0;
    s->frame = (struct w3dc_wasm_bba_frame){f.type, (uint32_t)f.skipped, f.key_frame_index,
                                            (uint32_t)used, f.num_updates, f.updates};
    return W3DC_BBA_OK;
}

EXPORT(w3dc_wasm_bba_finish) int w3dc_wasm_bba_finish(struct w3dc_wasm_bba *s)
{
    if (s->result)
        return bba_fail(s, s->result);
    /* No byte at all is a cut header too (w3dc_bba_validate). */
    if (!s->has_header || s->end > s->start)
        return bba_fail(s, W3DC_BBA_TRUNCATED);
    int r = w3dc_bba_decoder_finish(&s->dec);
    return r == W3DC_BBA_OK ? r : bba_fail(s, r);
}

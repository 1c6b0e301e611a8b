/* SC3DMC decoder: header and probe (SC3DMC.md §4), the arrays' output
 * (dequantisation, surface normals: §8, §9), and the decode driver that
 * puts the sections together (§3).
 *
 * Memory: the output arrays are one block of info.output_bytes.  While an
 * array is decoded, its quantized integers live in its own output array
 * (floats are dequantized in place afterwards: positions last, because the
 * surface-normal predictor needs them); the coordinate array first holds
 * each vertex's prediction candidates, gathered while the connectivity is
 * decoded, and each vertex's coordinates replace them alongside.  Scratch
 * holds the coder models, the visited list and the focus's spokes, the
 * triangle lists of the connectivity's front (which grow as it does,
 * struct w3dc__conn), and the full vertex to triangle lists only for
 * streams with arrays besides the coordinates or a triangle order. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sc3dmc_internal.h"

/* Coder models: the connectivity's, then the coordinates' 2 (decoded
 * alongside it; not normals, so no cube faces); the later arrays reuse the
 * first ones. */
#define NMODELS (W3DC__CONN_MODELS + 2)
#define ALIGN 16

static const struct w3dc_sc3dmc_limits default_limits = W3DC_SC3DMC_LIMITS_DEFAULT;

static void *lib_alloc(void *user, size_t size)
{
    (void)user;
    return malloc(size);
}

static void lib_release(void *user, void *ptr)
{
    (void)user;
    free(ptr);
}

static const struct w3dc_sc3dmc_allocator lib_allocator = {lib_alloc, lib_release, NULL};

/* total += align(bytes); 0, or -1 on overflow. */
static int add_size(size_t *total, uint64_t bytes)
{
    uint64_t aligned = (bytes + ALIGN - 1) / ALIGN * ALIGN;
    if (bytes > SIZE_MAX - ALIGN || aligned > SIZE_MAX - *total)
        return -1;
    *total += (size_t)aligned;
    return 0;
}

/* ---- header ------------------------------------------------------------- */

struct header_reader {
    struct w3dc__in in;
    const uint8_t *base;
    struct w3dc_sc3dmc_error *err;
    int rc;        /* first failure */
};

static size_t hr_offset(const struct header_reader *h)
{
    return (size_t)(h->in.p - h->base);
}

static uint32_t hr_u32(struct header_reader *h, const char *field)
{
    uint32_t v = 0;
    if (!h->rc && w3dc__in_u32(&h->in, &v) != 0)
        h->rc = w3dc__fail(h->err, W3DC_SC3DMC_TRUNCATED, hr_offset(h), 0, "header %s", field);
    return v;
}

static uint32_t hr_u8(struct header_reader *h, const char *field)
{
    uint32_t v = 0;
    if (!h->rc && w3dc__in_u8(&h->in, &v) != 0)
        h->rc = w3dc__fail(h->err, W3DC_SC3DMC_TRUNCATED, hr_offset(h), 0, "header %s", field);
    return v;
}

static float hr_f32(struct header_reader *h, const char *field)
{
    float v = 0;
    if (!h->rc && w3dc__in_f32(&h->in, &v) != 0)
        h->rc = w3dc__fail(h->err, W3DC_SC3DMC_TRUNCATED, hr_offset(h), 0, "header %s", field);
    return v;
}

/* Fails with BAD_HEADER unless cond. */
static void hr_check(struct header_reader *h, int cond, int code, const char *what,
                     uint32_t value)
{
    if (!h->rc && !cond)
        h->rc = w3dc__fail(h->err, code, hr_offset(h), 0, "%s (%u)", what, (unsigned)value);
}

static void hr_minmax(struct header_reader *h, uint32_t dim, float *min, float *max)
{
    for (uint32_t d = 0; d < dim; d++) {
        float lo = hr_f32(h, "min"), hi = hr_f32(h, "max");
        if (min) {
            min[d] = lo;
            max[d] = hi;
        }
    }
}

static void hr_qbits(struct header_reader *h, uint32_t q)
{
    hr_check(h, q >= 1 && q <= 30, W3DC_SC3DMC_BAD_QBITS, "quantisation bits", q);
}

/* The start code (which says binary or ASCII) and the stream size, which
 * must be the size given; returns h->rc. */
static int parse_start(struct header_reader *h, const uint8_t *data, size_t size,
                       struct w3dc_sc3dmc_info *info)
{
    uint32_t start;
    if (size >= 4 && w3dc__in_u32(&h->in, &start) == 0 && start == W3DC__START_CODE) {
        info->stream_type = W3DC_SC3DMC_BINARY;
    } else {
        h->in.p = data;
        h->in.ascii = 1;
        if (w3dc__in_u32(&h->in, &start) != 0 || start != W3DC__START_CODE)
            return h->rc = w3dc__fail(h->err, W3DC_SC3DMC_BAD_START_CODE, 0, 0, "expected 0x1F1");
        info->stream_type = W3DC_SC3DMC_ASCII;
    }
    info->stream_size = hr_u32(h, "stream size");
    if (!h->rc && info->stream_size > size)
        h->rc = w3dc__fail(h->err, W3DC_SC3DMC_TRUNCATED, size, 0,
                           "header says %u bytes, %zu present", (unsigned)info->stream_size, size);
    if (!h->rc && info->stream_size < size)
        h->rc = w3dc__fail(h->err, W3DC_SC3DMC_BAD_STREAM_SIZE, info->stream_size, 0,
                           "header says %u bytes, %zu present", (unsigned)info->stream_size, size);
    return h->rc;
}

/* Encode mode, crease angle, flags and the element counts, bounded by lim
 * before anything is allocated, into info and m's header fields. */
static void parse_counts(struct header_reader *h, size_t size,
                         const struct w3dc_sc3dmc_limits *lim, struct w3dc_sc3dmc_info *info,
                         struct w3dc_sc3dmc_mesh *m)
{
    uint32_t v = hr_u8(h, "encode mode"), flags;
    hr_check(h, v == W3DC__TFAN, W3DC_SC3DMC_BAD_ENCODE_MODE, "encode mode", v);
    float crease = hr_f32(h, "crease angle");
    flags = hr_u8(h, "flags");
    hr_check(h, (flags & 0xF0) == 0, W3DC_SC3DMC_BAD_HEADER, "reserved flag bits", flags);
    info->ncoord = hr_u32(h, "ncoord");
    info->nnormal = hr_u32(h, "nnormal");
    info->nfloat = hr_u32(h, "nfloatattr");
    info->nint = hr_u32(h, "nintattr");
    hr_check(h, info->ncoord > 0, W3DC_SC3DMC_BAD_HEADER, "no vertices", 0);
    hr_check(h, info->ncoord <= lim->max_vertices, W3DC_SC3DMC_OVER_LIMIT, "ncoord",
             info->ncoord);
    /* Each vertex costs >= 3 symbols of a 258-symbol model, >= 0.0113
     * bits each (binary), or >= 3 bytes (ASCII): a bound before any
     * allocation that real streams are far from. */
    hr_check(h, info->ncoord <= (uint64_t)size * (info->stream_type == W3DC_SC3DMC_ASCII ? 1 : 256),
             W3DC_SC3DMC_BAD_HEADER, "ncoord too large for the stream size", info->ncoord);
    hr_check(h, info->nnormal == 0 || info->nnormal == info->ncoord, W3DC_SC3DMC_BAD_HEADER,
             "nnormal must be 0 or ncoord", info->nnormal);
    hr_check(h, info->nfloat <= W3DC_SC3DMC_MAX_ATTRIBUTES &&
                    info->nint <= W3DC_SC3DMC_MAX_ATTRIBUTES,
             W3DC_SC3DMC_BAD_HEADER, "attribute count", info->nfloat + info->nint);
    hr_check(h, (uint64_t)info->nfloat + info->nint <= lim->max_attributes,
             W3DC_SC3DMC_OVER_LIMIT, "attribute count", info->nfloat + info->nint);
    info->ntriangles = hr_u32(h, "ntriangles");
    hr_check(h, info->ntriangles <= lim->max_triangles, W3DC_SC3DMC_OVER_LIMIT, "ntriangles",
             info->ntriangles);
    m->stream_type = info->stream_type;
    m->stream_size = info->stream_size;
    m->encode_mode = W3DC__TFAN;
    m->crease_angle = crease;
    m->flags = flags;
    m->ncoord = info->ncoord;
    m->nnormal = info->nnormal;
    m->ntriangles = info->ntriangles;
    m->nfloat = info->nfloat;
    m->nint = info->nint;
}

/* The coordinates' and the normals' ranges and quantisation. */
static void parse_geometry(struct header_reader *h, struct w3dc_sc3dmc_info *info,
                           struct w3dc_sc3dmc_mesh *m)
{
    for (int d = 0; d < 3; d++) {
        m->coord_min[d] = hr_f32(h, "coord min");
        m->coord_max[d] = hr_f32(h, "coord max");
    }
    info->coord_qbits = m->coord_qbits = hr_u8(h, "coord qbits");
    hr_qbits(h, info->coord_qbits);
    if (info->nnormal) {
        hr_check(h, hr_u32(h, "normal index count") == 0, W3DC_SC3DMC_BAD_HEADER,
                 "normal index count", 0);
        hr_minmax(h, 3, m->normal_min, m->normal_max);
        hr_check(h, hr_u8(h, "normal per-vertex") == 1, W3DC_SC3DMC_BAD_HEADER,
                 "normals not per vertex", 0);
        info->normal_qbits = m->normal_qbits = hr_u8(h, "normal qbits");
        hr_qbits(h, info->normal_qbits);
    }
}

/* The float and integer attributes' descriptions, into info and, when m
 * has them (a decode), m's descriptors (the probe drops the ranges). */
static void parse_attributes(struct header_reader *h, struct w3dc_sc3dmc_info *info,
                             struct w3dc_sc3dmc_mesh *m)
{
    uint32_t v;
    for (uint32_t a = 0; a < info->nfloat && !h->rc; a++) {
        struct w3dc_sc3dmc_float_attr *fa = m->floats ? &m->floats[a] : NULL;
        uint32_t dim;
        v = hr_u32(h, "float attribute count");
        hr_check(h, v == info->ncoord, W3DC_SC3DMC_BAD_HEADER,
                 "float attribute count differs from ncoord", v);
        hr_check(h, hr_u32(h, "float attribute index count") == 0, W3DC_SC3DMC_BAD_HEADER,
                 "float attribute index count", 0);
        dim = hr_u8(h, "float attribute dim");
        hr_check(h, dim >= 1 && dim <= W3DC_SC3DMC_MAX_DIM, W3DC_SC3DMC_BAD_HEADER,
                 "float attribute dim", dim);
        if (h->rc)
            break;
        hr_minmax(h, dim, fa ? fa->min : NULL, fa ? fa->max : NULL);
        hr_check(h, hr_u8(h, "float attribute per-vertex") == 1, W3DC_SC3DMC_BAD_HEADER,
                 "float attribute not per vertex", a);
        info->floats[a].dim = (uint8_t)dim;
        info->floats[a].type = (uint8_t)hr_u8(h, "float attribute type");
        info->floats[a].qbits = (uint8_t)hr_u8(h, "float attribute qbits");
        hr_qbits(h, info->floats[a].qbits);
        if (fa) {
            fa->dim = dim;
            fa->type = info->floats[a].type;
            fa->qbits = info->floats[a].qbits;
            fa->qmode = W3DC_SC3DMC_QMODE_DEFAULT;
        }
    }
    for (uint32_t a = 0; a < info->nint && !h->rc; a++) {
        uint32_t dim;
        v = hr_u32(h, "int attribute count");
        hr_check(h, v == info->ncoord, W3DC_SC3DMC_BAD_HEADER,
                 "int attribute count differs from ncoord", v);
        hr_check(h, hr_u32(h, "int attribute index count") == 0, W3DC_SC3DMC_BAD_HEADER,
                 "int attribute index count", 0);
        dim = hr_u8(h, "int attribute dim");
        hr_check(h, dim >= 1 && dim <= W3DC_SC3DMC_MAX_DIM, W3DC_SC3DMC_BAD_HEADER,
                 "int attribute dim", dim);
        hr_check(h, hr_u8(h, "int attribute per-vertex") == 1, W3DC_SC3DMC_BAD_HEADER,
                 "int attribute not per vertex", a);
        info->ints[a].dim = (uint8_t)dim;
        info->ints[a].type = (uint8_t)hr_u8(h, "int attribute type");
        if (m->ints) {
            m->ints[a].dim = dim;
            m->ints[a].type = info->ints[a].type;
        }
    }
}

/* The connectivity's mask and maxV2T, bounded by lim. */
static void parse_connectivity(struct header_reader *h, const struct w3dc_sc3dmc_limits *lim,
                               struct w3dc_sc3dmc_info *info, uint32_t *maxv2t)
{
    uint32_t mask = hr_u8(h, "connectivity mask");
    hr_check(h, (mask & ~2u) == 0, W3DC_SC3DMC_BAD_HEADER,
             "connectivity mask (vertex order coding is not supported)", mask);
    info->triangle_order_coded = (mask & 2) != 0;
    *maxv2t = hr_u32(h, "maxV2T");
    hr_check(h, *maxv2t <= info->ntriangles && (info->ntriangles == 0 || *maxv2t > 0),
             W3DC_SC3DMC_BAD_HEADER, "maxV2T", *maxv2t);
    hr_check(h, *maxv2t <= lim->max_valence, W3DC_SC3DMC_OVER_LIMIT,
             "maxV2T (triangles around a vertex)", *maxv2t);
    hr_check(h, *maxv2t < W3DC__REC_TOP_MAX, W3DC_SC3DMC_OVER_LIMIT,
             "maxV2T (the decoder counts up to 2^24 - 2)", *maxv2t);
    hr_check(h, 3 * (uint64_t)info->ntriangles <= (uint64_t)info->ncoord * *maxv2t,
             W3DC_SC3DMC_BAD_HEADER, "more triangles than ncoord x maxV2T allows",
             info->ntriangles);
}

/* The header as parsed, once per probe or decode: what the probe reports,
 * the header fields of the mesh a decode returns (its floats and ints: the
 * attributes' descriptors while they are parsed, or NULL in a probe), and
 * where the connectivity begins. */
struct header {
    struct w3dc_sc3dmc_info info;
    struct w3dc_sc3dmc_mesh mesh;
    uint32_t maxv2t;
    size_t conn_offset;
};

/* Parses the header, connectivity mask and maxV2T in the order of the
 * stream, in two steps: up to the attributes (the counts, bounded before
 * anything is allocated), then the attributes (into descriptors from
 * `descriptors` when not NULL, which a decode releases) and the
 * connectivity's fields.  Returns 0 or the first failure. */
static int parse_header(const uint8_t *data, size_t size, const struct w3dc_sc3dmc_limits *lim,
                        const struct w3dc_sc3dmc_allocator *descriptors, struct header *hdr,
                        struct w3dc_sc3dmc_error *err)
{
    struct header_reader h = {{data, data + size, 0}, data, err, 0};
    struct w3dc_sc3dmc_info *info = &hdr->info;
    struct w3dc_sc3dmc_mesh *m = &hdr->mesh;
    memset(hdr, 0, sizeof *hdr);
    if (parse_start(&h, data, size, info) != 0)
        return h.rc;
    parse_counts(&h, size, lim, info, m);
    parse_geometry(&h, info, m);
    if (h.rc)
        return h.rc;
    if (descriptors && (info->nfloat || info->nint)) {
        size_t floats = info->nfloat * sizeof *m->floats;
        uint8_t *p = descriptors->alloc(descriptors->user, floats + info->nint * sizeof *m->ints);
        if (!p)
            return w3dc__fail(err, W3DC_SC3DMC_NO_MEMORY, 0, 0, "attribute descriptors");
        memset(p, 0, floats + info->nint * sizeof *m->ints);
        m->floats = (struct w3dc_sc3dmc_float_attr *)(void *)p;
        m->ints = (struct w3dc_sc3dmc_int_attr *)(void *)(p + floats);
    }
    parse_attributes(&h, info, m);
    hdr->conn_offset = hr_offset(&h);
    parse_connectivity(&h, lim, info, &hdr->maxv2t);
    m->triangle_order_coded = info->triangle_order_coded;
    return h.rc;
}

/* Releases what parse_header allocated. */
static void header_release(struct header *hdr, const struct w3dc_sc3dmc_allocator *descriptors)
{
    if (hdr->mesh.floats)  /* the ints follow in the same allocation */
        descriptors->release(descriptors->user, hdr->mesh.floats);
    hdr->mesh.floats = NULL;
    hdr->mesh.ints = NULL;
}

/* Whether the full vertex -> triangle lists are needed: by the arrays
 * besides the coordinates, or as the triangle order's scratch. */
static int needs_v2t(const struct w3dc_sc3dmc_info *info)
{
    return info->nnormal || info->nfloat || info->nint || info->triangle_order_coded;
}

/* Output and scratch sizes of a decode. */
static int decode_sizes(struct w3dc_sc3dmc_info *info, uint32_t maxv2t)
{
    size_t out = 0, scratch = 0;
    uint64_t n = info->ncoord;
    int bad = add_size(&out, (uint64_t)info->nfloat * sizeof(struct w3dc_sc3dmc_float_attr)) |
              add_size(&out, (uint64_t)info->nint * sizeof(struct w3dc_sc3dmc_int_attr)) |
              add_size(&out, 12 * n) | add_size(&out, 12 * (uint64_t)info->nnormal) |
              add_size(&out, 12 * (uint64_t)info->ntriangles);
    for (uint32_t a = 0; a < info->nfloat; a++)
        bad |= add_size(&out, 4 * n * info->floats[a].dim);
    for (uint32_t a = 0; a < info->nint; a++)
        bad |= add_size(&out, 4 * n * info->ints[a].dim);
    bad |= add_size(&scratch, NMODELS * sizeof(struct w3dc__data_model)) |
           add_size(&scratch, needs_v2t(info) ? 4 * (n + 2 * (uint64_t)info->ntriangles) : 0) |
           add_size(&scratch, W3DC__FRONT_BYTES) |
           add_size(&scratch, 2 * 4 * (2 * (uint64_t)maxv2t + 2)) |
           add_size(&scratch, (2 * (uint64_t)maxv2t + 2) * sizeof(struct w3dc__spoke));
    info->output_bytes = out;
    info->scratch_bytes = scratch;
    return bad;
}

/* The header, and whether a decode fits the limits: its sizes. */
static int probe(const void *data, size_t size, const struct w3dc_sc3dmc_limits *limits,
                 const struct w3dc_sc3dmc_allocator *descriptors, struct header *hdr,
                 struct w3dc_sc3dmc_error *err)
{
    struct w3dc_sc3dmc_info *info = &hdr->info;
    int rc = parse_header(data, size, limits, descriptors, hdr, err);
    if (rc == 0 && (decode_sizes(info, hdr->maxv2t) != 0 || info->output_bytes > limits->max_bytes ||
                    info->scratch_bytes > limits->max_bytes - info->output_bytes))
        rc = w3dc__fail(err, W3DC_SC3DMC_OVER_LIMIT, 0, 0, "decode needs %zu + %zu bytes",
                        info->output_bytes, info->scratch_bytes);
    if (rc != 0 && descriptors)
        header_release(hdr, descriptors);
    return rc;
}

int w3dc_sc3dmc_probe(const void *data, size_t size, const struct w3dc_sc3dmc_limits *limits,
                      struct w3dc_sc3dmc_info *info, struct w3dc_sc3dmc_error *err)
{
    struct header hdr;
    int rc = probe(data, size, limits ? limits : &default_limits, NULL, &hdr, err);
    *info = hdr.info;
    return rc;
}

struct decoder {
    const uint8_t *base, *end;
    struct w3dc__conn conn;
    struct w3dc_sc3dmc_error *err;
};

/* In place: quantized int32 -> float (§8.2). */
static void dequantize(void *buf, uint32_t n, uint32_t dim, const float *min, const float *max,
                       uint32_t qbits)
{
    /* Blocks of 4 vertices: 4 * dim values, whole SIMD vectors that each
     * meet the components in the same order. */
    float step[4 * W3DC_SC3DMC_MAX_DIM], base[4 * W3DC_SC3DMC_MAX_DIM];
    size_t block = 4 * (size_t)dim, total = (size_t)n * dim, k = 0;
    int32_t *q = buf;
    float *out = buf;
    for (uint32_t d = 0; d < dim; d++)
        step[d] = w3dc__idelta(min[d], max[d], qbits);
    for (size_t j = 0; j < block; j++) {
        step[j] = step[j % dim];
        base[j] = min[j % dim];
    }
    for (; k + block <= total; k += block)
        for (size_t j = 0; j < block; j++)
            out[k + j] = (float)q[k + j] * step[j] + base[j];
    for (size_t j = 0; k < total; k++, j++)
        out[k] = (float)q[k] * step[j] + base[j];
}

/* Mode-6 normals (§9): q holds (Q0, Q1, face symbol) per vertex. */
static int surface_normals(struct decoder *d, float *normals, const int32_t *qcoord,
                           uint32_t n, uint32_t qbits)
{
    float idelta = w3dc__idelta(-2.0f, 2.0f, qbits + 1);
    int32_t *q = (int32_t *)normals;
    for (uint32_t v = 0; v < n; v++) {
        int64_t sum[3];
        float pa, pb, a, b;
        int face0, face1;
        int32_t q0 = q[3 * (size_t)v], q1 = q[3 * (size_t)v + 1];
        w3dc__normal_sum(v, &d->conn.v2t, qcoord, sum);
        w3dc__normal_predictor(sum, &pa, &pb, &face0);
        face1 = face0 + q[3 * (size_t)v + 2];
        if (face1 < 0 || face1 > 5)
            return w3dc__fail(d->err, W3DC_SC3DMC_BAD_VALUE, 0, v,
                              "normal array: cube face of vertex %u", (unsigned)v);
        if ((face1 >> 1) != (face0 >> 1))
            pa = pb = 0.0f;
        a = ((float)q0 * idelta + -2.0f) + pa;
        b = ((float)q1 * idelta + -2.0f) + pb;
        w3dc__cube_to_sphere(a, b, face1, normals + 3 * (size_t)v);
    }
    return 0;
}

/* ---- driver ------------------------------------------------------------- */

/* An array of the stream (struct w3dc__array): its fields of the decode. */
static void array_init(struct w3dc__array *a, const struct decoder *d,
                       struct w3dc__data_model *models, const char *name, uint32_t n,
                       uint32_t dim, void *q)
{
    memset(a, 0, sizeof *a);
    a->name = name;
    a->n = n;
    a->dim = dim;
    a->stride = dim;
    a->q = q;
    a->tris = d->conn.tris;
    a->v2t = &d->conn.v2t;
    a->models = models;
    a->base = d->base;
    a->err = d->err;
}

static uint32_t array_bytes(const struct w3dc__array *a)
{
    return (uint32_t)(a->next - (a->base + a->offset));
}

static uint8_t *carve(uint8_t **p, uint64_t bytes)
{
    uint8_t *r = *p;
    *p += (bytes + ALIGN - 1) / ALIGN * ALIGN;
    return r;
}

/* The mesh's output arrays carved from block, in the order of
 * info->output_bytes: the attribute descriptors first (copied from the
 * header's), then coordinates, normals, triangles and the attributes. */
static void carve_output(struct w3dc_sc3dmc_mesh *mesh, uint8_t *block, const struct header *hdr)
{
    const struct w3dc_sc3dmc_info *info = &hdr->info;
    const uint64_t n = info->ncoord;
    uint8_t *p = block;

    *mesh = hdr->mesh;
    mesh->floats = (struct w3dc_sc3dmc_float_attr *)(void *)carve(
        &p, (uint64_t)info->nfloat * sizeof *mesh->floats);
    mesh->ints = (struct w3dc_sc3dmc_int_attr *)(void *)carve(
        &p, (uint64_t)info->nint * sizeof *mesh->ints);
    if (info->nfloat)
        memcpy(mesh->floats, hdr->mesh.floats, info->nfloat * sizeof *mesh->floats);
    if (info->nint)
        memcpy(mesh->ints, hdr->mesh.ints, info->nint * sizeof *mesh->ints);
    mesh->coords = (float *)(void *)carve(&p, 12 * n);
    mesh->normals = info->nnormal ? (float *)(void *)carve(&p, 12 * n) : NULL;
    mesh->triangles = (uint32_t *)(void *)carve(&p, 12 * (uint64_t)info->ntriangles);
    for (uint32_t a = 0; a < info->nfloat; a++)
        mesh->floats[a].data = (float *)(void *)carve(&p, 4 * n * mesh->floats[a].dim);
    for (uint32_t a = 0; a < info->nint; a++)
        mesh->ints[a].data = (int32_t *)(void *)carve(&p, 4 * n * mesh->ints[a].dim);
}

/* The connectivity decoder's state, its tables carved from scratch (the
 * front's lists, which grow, are allocated apart, up to front_limit). */
static void conn_init(struct decoder *d, uint8_t *scratch, const struct header *hdr,
                      const struct w3dc_sc3dmc_allocator *allocator, size_t front_limit,
                      struct w3dc_sc3dmc_mesh *mesh)
{
    const struct w3dc_sc3dmc_info *info = &hdr->info;
    struct w3dc__conn *c = &d->conn;
    uint8_t *p = scratch;

    c->models = (struct w3dc__data_model *)(void *)carve(
        &p, NMODELS * sizeof(struct w3dc__data_model));
    if (needs_v2t(info)) {
        c->v2t.head = (uint32_t *)(void *)carve(&p, 4 * (uint64_t)info->ncoord);
        c->v2t.next = (uint32_t *)(void *)carve(&p, 8 * (uint64_t)info->ntriangles);
    }
    c->alloc = allocator;
    c->front_limit = front_limit;
    c->visited_cap = 2 * hdr->maxv2t + 2;
    c->visited = (uint32_t *)(void *)carve(&p, 2 * 4 * (uint64_t)c->visited_cap);
    c->spokes = (struct w3dc__spoke *)(void *)carve(
        &p, (2 * (uint64_t)hdr->maxv2t + 2) * sizeof(struct w3dc__spoke));
    /* The coordinates are not decoded yet: their slots hold the records. */
    c->cand = (uint32_t *)(void *)mesh->coords;
    c->ncoord = info->ncoord;
    c->ntri = info->ntriangles;
    c->maxv2t = hdr->maxv2t;
    c->ascii = info->stream_type == W3DC_SC3DMC_ASCII;
    c->order_coded = info->triangle_order_coded;
    c->tris = mesh->triangles;
}

/* The normals' section, dequantized or made from the (still quantized)
 * coordinates. */
static int decode_normals(struct decoder *d, struct w3dc__in *in, const struct w3dc_sc3dmc_info *info,
                          struct w3dc_sc3dmc_mesh *mesh)
{
    struct w3dc__array arr;
    int rc;

    array_init(&arr, d, d->conn.models, "normal", info->nnormal, 3, mesh->normals);
    arr.is_normal = 1;
    if ((rc = w3dc__array_decode(&arr, in)) != 0)
        return rc;
    mesh->normal_pred = arr.mode;
    mesh->normal_bytes = array_bytes(&arr);
    if (arr.mode == W3DC_SC3DMC_PRED_SURF_NORMALS)
        return surface_normals(d, mesh->normals, (const int32_t *)(void *)mesh->coords,
                               info->nnormal, info->normal_qbits);
    dequantize(mesh->normals, info->nnormal, 3, mesh->normal_min, mesh->normal_max,
               info->normal_qbits);
    return 0;
}

/* The other attributes' sections, floats then integers. */
static int decode_attributes(struct decoder *d, struct w3dc__in *in,
                             const struct w3dc_sc3dmc_info *info, struct w3dc_sc3dmc_mesh *mesh)
{
    struct w3dc__array arr;
    char name[32];
    int rc;

    for (uint32_t a = 0; a < info->nfloat; a++) {
        struct w3dc_sc3dmc_float_attr *fa = &mesh->floats[a];
        snprintf(name, sizeof name, "float attribute %u", (unsigned)a);
        array_init(&arr, d, d->conn.models, name, info->ncoord, fa->dim, fa->data);
        if ((rc = w3dc__array_decode(&arr, in)) != 0)
            return rc;
        fa->pred = arr.mode;
        fa->section_bytes = array_bytes(&arr);
        dequantize(fa->data, info->ncoord, fa->dim, fa->min, fa->max, fa->qbits);
    }
    for (uint32_t a = 0; a < info->nint; a++) {
        struct w3dc_sc3dmc_int_attr *ia = &mesh->ints[a];
        snprintf(name, sizeof name, "int attribute %u", (unsigned)a);
        array_init(&arr, d, d->conn.models, name, info->ncoord, ia->dim, ia->data);
        arr.is_int = 1;
        if ((rc = w3dc__array_decode(&arr, in)) != 0)
            return rc;
        ia->pred = arr.mode;
        ia->section_bytes = array_bytes(&arr);
    }
    return 0;
}

int w3dc_sc3dmc_decode(const void *data, size_t size, const struct w3dc_sc3dmc_limits *limits,
                       const struct w3dc_sc3dmc_allocator *allocator,
                       struct w3dc_sc3dmc_mesh *mesh, struct w3dc_sc3dmc_error *err)
{
    struct header hdr;
    struct decoder d;
    struct w3dc__in in;
    struct w3dc__array arr;
    uint8_t *block = NULL, *scratch = NULL;
    int rc;

    memset(mesh, 0, sizeof *mesh);
    if (!allocator || !allocator->alloc)
        allocator = &lib_allocator;
    if (!limits)
        limits = &default_limits;
    if ((rc = probe(data, size, limits, allocator, &hdr, err)) != 0)
        return rc;
    const struct w3dc_sc3dmc_info *info = &hdr.info;
    block = allocator->alloc(allocator->user, info->output_bytes);
    /* The front's lists come apart: they grow into what the limit leaves. */
    scratch = allocator->alloc(allocator->user, info->scratch_bytes - W3DC__FRONT_BYTES);
    if (!block || !scratch) {
        rc = w3dc__fail(err, W3DC_SC3DMC_NO_MEMORY, 0, 0, "%zu + %zu bytes",
                        info->output_bytes, info->scratch_bytes);
        goto fail;
    }
    carve_output(mesh, block, &hdr);
    header_release(&hdr, allocator);
    memset(&d, 0, sizeof d);
    d.base = data;
    d.end = d.base + size;
    d.err = err;
    conn_init(&d, scratch, &hdr, allocator,
              limits->max_bytes - info->output_bytes - info->scratch_bytes + W3DC__FRONT_BYTES,
              mesh);

    in.p = d.base + hdr.conn_offset + (d.conn.ascii ? 6 : 5);  /* after mask and maxV2T */
    in.end = d.end;
    in.ascii = d.conn.ascii;
    /* The coordinates are decoded with the connectivity (struct w3dc__conn). */
    array_init(&arr, &d, d.conn.models + W3DC__CONN_MODELS, "coord", info->ncoord, 3,
               mesh->coords);
    arr.records = 1;
    d.conn.coords = &arr;
    if ((rc = w3dc__conn_decode(&d.conn, &in, d.base, err)) != 0)
        goto fail;
    mesh->connectivity_bytes = (uint32_t)(in.p - (d.base + hdr.conn_offset));
    if ((rc = w3dc__array_close(&arr, &in)) != 0)
        goto fail;
    mesh->coord_pred = arr.mode;
    mesh->coord_bytes = array_bytes(&arr);
    if (info->nnormal || info->nfloat || info->nint)
        w3dc__conn_v2t(&d.conn);  /* the other arrays search the mesh */
    if (info->nnormal && (rc = decode_normals(&d, &in, info, mesh)) != 0)
        goto fail;
    dequantize(mesh->coords, info->ncoord, 3, mesh->coord_min, mesh->coord_max, info->coord_qbits);
    if ((rc = decode_attributes(&d, &in, info, mesh)) != 0)
        goto fail;
    if (in.p != d.end) {
        rc = w3dc__fail(err, W3DC_SC3DMC_TRAILING_BYTES, (size_t)(in.p - d.base), 0,
                        "%zu bytes after the last array", (size_t)(d.end - in.p));
        goto fail;
    }
    if (info->triangle_order_coded &&
        (rc = w3dc__conn_order(&d.conn, d.base, d.end, d.conn.v2t.next, err)) != 0)
        goto fail;
    allocator->release(allocator->user, scratch);
    mesh->block = block;
    mesh->allocator = *allocator;
    return 0;
fail:
    header_release(&hdr, allocator);
    if (block)
        allocator->release(allocator->user, block);
    if (scratch)
        allocator->release(allocator->user, scratch);
    memset(mesh, 0, sizeof *mesh);
    return rc;
}

void w3dc_sc3dmc_mesh_free(struct w3dc_sc3dmc_mesh *mesh)
{
    if (!mesh)
        return;
    if (mesh->block)
        mesh->allocator.release(mesh->allocator.user, mesh->block);
    memset(mesh, 0, sizeof *mesh);
}

/* SC3DMC encoder: input checks, min/max and quantisation (SC3DMC.md §8.2),
 * header (§4), connectivity blocks (§6.1) from the TFAN encoder, and the
 * attribute arrays with the reference's predictor choice (§8.3, §9), so
 * that the stream is byte-identical to the reference encoder's. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sc3dmc_internal.h"

/* Escape limits M of the connectivity blocks, SC3DMC.md §6.1. */
#define M_NUMFANS 4u
#define M_DEGREES 16u
#define M_INDICES 8u
#define M_ORDER 16u
#define CONFIG_SYMBOLS 11u
#define MAX_WARNINGS 8u
/* Integer attribute values stay within +-2^30 so that every residual
 * fits the 32-bit escape coding. */
#define INT_ATTR_LIMIT (1 << 30)

struct writer {
    struct w3dc__buf *b;
    int ascii;
    struct w3dc__data_model *dm;   /* scratch models: 3 */
};

/* ---- connectivity blocks ------------------------------------------------ */

static void escape_block(struct writer *w, const int32_t *data, uint32_t n, uint32_t M,
                         int is_signed)
{
    size_t start = w->b->size;
    w3dc__out_u32(w->b, w->ascii, 0);
    w3dc__out_u32(w->b, w->ascii, n);
    if (w->ascii) {
        for (uint32_t i = 0; i < n; i++)
            w3dc__out_uv(w->b, is_signed ? w3dc__zz(data[i]) : (uint32_t)data[i]);
    } else if (n) {
        int64_t minv = 0;
        struct w3dc__ac_enc ac;
        struct w3dc__bit_model b1;
        for (uint32_t i = 0; i < n; i++)
            if (data[i] < minv)
                minv = data[i];
        w3dc__out_u32(w->b, 0, (uint32_t)(minv + W3DC__MAXLONG));
        w3dc__ac_enc_init(&ac, w->b);
        w3dc__data_model_init(w->dm, M + 2, 0);
        w3dc__bit_model_init(&b1);
        for (uint32_t i = 0; i < n; i++)
            w3dc__ac_enc_escaped(&ac, (uint32_t)(data[i] - minv), w->dm, M, &b1);
        w3dc__ac_enc_finish(&ac);
    }
    w3dc__out_u32_at(w->b, w->ascii, start, (uint32_t)(w->b->size - start));
}

static void config_block(struct writer *w, const int32_t *data, uint32_t n)
{
    size_t start = w->b->size;
    w3dc__out_u32(w->b, w->ascii, 0);
    w3dc__out_u32(w->b, w->ascii, n);
    if (w->ascii) {
        for (uint32_t i = 0; i < n; i++)
            w3dc__out_uv(w->b, (uint32_t)data[i]);
    } else if (n) {
        int32_t minv = data[0];
        struct w3dc__ac_enc ac;
        for (uint32_t i = 1; i < n; i++)
            if (data[i] < minv)
                minv = data[i];
        w3dc__out_u32(w->b, 0, (uint32_t)minv);
        w3dc__ac_enc_init(&ac, w->b);
        w3dc__data_model_init(w->dm, CONFIG_SYMBOLS, 0);
        for (uint32_t i = 0; i < n; i++)
            w3dc__ac_enc_symbol(&ac, (uint32_t)(data[i] - minv), w->dm);
        w3dc__ac_enc_finish(&ac);
    }
    w3dc__out_u32_at(w->b, w->ascii, start, (uint32_t)(w->b->size - start));
}

static void bit_block(struct writer *w, const int32_t *data, uint32_t n)
{
    size_t start = w->b->size;
    w3dc__out_u32(w->b, w->ascii, 0);
    w3dc__out_u32(w->b, w->ascii, n);
    if (w->ascii) {
        for (uint32_t i = 0; i < n; i += 7) {  /* 7 bits a byte, first in bit 0 */
            uint32_t byte = 0;
            for (uint32_t h = 0; h < 7 && i + h < n; h++)
                byte |= (uint32_t)data[i + h] << h;
            w3dc__buf_byte(w->b, (uint8_t)byte);
        }
    } else if (n) {
        struct w3dc__ac_enc ac;
        struct w3dc__bit_model bm;
        w3dc__ac_enc_init(&ac, w->b);
        w3dc__bit_model_init(&bm);
        for (uint32_t i = 0; i < n; i++)
            w3dc__ac_enc_bit(&ac, (unsigned)data[i], &bm);
        w3dc__ac_enc_finish(&ac);
    }
    w3dc__out_u32_at(w->b, w->ascii, start, (uint32_t)(w->b->size - start));
}

/* ---- arrays ------------------------------------------------------------- */

struct enc_array {
    uint32_t n, dim;
    const int32_t *q;       /* decoded order, dim apart */
    unsigned mode;          /* the mode byte */
    int is_int;
    const int32_t *faces;   /* mode 6: face differences, or NULL */
};

static double lg(double x)
{
    return x > 0 ? log(x) / log(2.0) : -INFINITY;
}

static void put_value(struct writer *w, struct w3dc__ac_enc *ac, struct w3dc__bit_model *b1,
                      uint32_t u)
{
    if (w->ascii)
        w3dc__out_uv(w->b, u);
    else
        w3dc__ac_enc_escaped(ac, u, &w->dm[0], W3DC__ARRAY_M, b1);
}

/* 0, or -1 when a raw-coded integer is negative. */
static int encode_array(struct writer *w, const struct enc_array *a, const struct w3dc__v2t *v2t,
                        struct w3dc__buf *choices)
{
    size_t start = w->b->size;
    struct w3dc__ac_enc ac;
    struct w3dc__bit_model b1;
    uint32_t freq_s[W3DC__ARRAY_M + 1] = {0}, freq_p[2] = {0};
    uint64_t ns = W3DC__ARRAY_M + 1, np = 2;
    unsigned cmode = a->mode == W3DC_SC3DMC_PRED_NONE ? W3DC_SC3DMC_PRED_NONE
                     : a->mode == W3DC_SC3DMC_PRED_PARALLELOGRAM && !a->is_int
                         ? W3DC_SC3DMC_PRED_PARALLELOGRAM
                         : W3DC_SC3DMC_PRED_DIFFERENTIAL;
    w3dc__out_u32(w->b, w->ascii, 0);
    w3dc__out_u8(w->b, w->ascii,
                 (a->mode & 7) | ((w->ascii ? W3DC__BIN_ASCII : W3DC__BIN_AC) << 4));
    choices->size = 0;
    if (!w->ascii) {
        w3dc__ac_enc_init(&ac, w->b);
        w3dc__bit_model_init(&b1);
        w3dc__ac_enc_expgolomb(&ac, 0, 0, &b1);             /* exp_k */
        w3dc__ac_enc_expgolomb(&ac, W3DC__ARRAY_M, 0, &b1); /* M */
        w3dc__data_model_init(&w->dm[0], W3DC__ARRAY_M + 2, 0);
        w3dc__data_model_init(&w->dm[1], 3, 0);
    }
    if (a->faces) {
        if (!w->ascii)
            w3dc__data_model_init(&w->dm[2], 12, 0);
        for (uint32_t v = 0; v < a->n; v++) {
            if (w->ascii)
                w3dc__out_uv(w->b, w3dc__zz(a->faces[v]));
            else
                w3dc__ac_enc_symbol(&ac, w3dc__zz(a->faces[v]), &w->dm[2]);
        }
    }
    for (uint32_t v = 0; v < a->n; v++) {
        const int32_t *q = a->q + (size_t)v * a->dim;
        struct w3dc__cand cand[2];
        int64_t pred[2][W3DC_SC3DMC_MAX_DIM];
        unsigned nc = w3dc__candidates(v, cmode, v2t, cand);
        if (nc >= 2) {
            unsigned best = 0;
            double best_cost = INFINITY;
            for (unsigned p = 0; p < 2; p++) {
                double cost = -lg((freq_p[p] + 1.0) / (double)np);
                w3dc__predict(&cand[p], a->q, a->dim, a->dim, pred[p]);
                for (uint32_t i = 0; i < a->dim; i++) {
                    uint32_t u = w3dc__zz(q[i] - pred[p][i]);
                    if (u < W3DC__ARRAY_M)
                        cost += -lg((freq_s[u] + 1.0) / (double)ns);
                    else
                        cost += -lg((freq_s[W3DC__ARRAY_M] + 1.0) / (double)ns) +
                                lg((double)(u - W3DC__ARRAY_M));
                }
                if (cost < best_cost) {
                    best_cost = cost;
                    best = p;
                }
            }
            if (w->ascii)
                w3dc__buf_byte(choices, (uint8_t)best);
            else
                w3dc__ac_enc_symbol(&ac, best, &w->dm[1]);
            for (uint32_t i = 0; i < a->dim; i++) {
                uint32_t u = w3dc__zz(q[i] - pred[best][i]);
                freq_s[u < W3DC__ARRAY_M ? u : W3DC__ARRAY_M]++;
                put_value(w, &ac, &b1, u);
            }
            freq_p[best]++;
            ns += a->dim;
            np++;
        } else if (v > 0 && cmode != W3DC_SC3DMC_PRED_NONE) {
            for (uint32_t i = 0; i < a->dim; i++)
                put_value(w, &ac, &b1, w3dc__zz((int64_t)q[i] - q[(ptrdiff_t)i - (ptrdiff_t)a->dim]));
        } else {
            for (uint32_t i = 0; i < a->dim; i++) {
                if (q[i] < 0)
                    return -1;
                put_value(w, &ac, &b1, (uint32_t)q[i]);
            }
        }
    }
    if (!w->ascii)
        w3dc__ac_enc_finish(&ac);
    w3dc__out_u32_at(w->b, w->ascii, start, (uint32_t)(w->b->size - start));
    if (w->ascii) {
        size_t pstart = w->b->size;
        w3dc__out_u32(w->b, 1, 0);
        if (w3dc__buf_reserve(w->b, choices->size) == 0) {
            memcpy(w->b->data + w->b->size, choices->data, choices->size);
            w->b->size += choices->size;
        }
        w3dc__out_u32_at(w->b, 1, pstart, (uint32_t)(w->b->size - pstart));
    }
    return 0;
}

/* ---- quantisation (§8.2) ------------------------------------------------ */

/* Component min/max over the original-order values, then the widening of
 * the min/max mode; all in float. */
static void min_max(const float *v, uint32_t n, uint32_t dim, int qmode, float *min, float *max)
{
    for (uint32_t d = 0; d < dim; d++)
        min[d] = max[d] = v[d];
    for (size_t i = 1; i < n; i++) {
        for (uint32_t d = 0; d < dim; d++) {
            float x = v[i * dim + d];
            if (max[d] < x)
                max[d] = x;
            if (min[d] > x)
                min[d] = x;
        }
    }
    if (qmode == W3DC_SC3DMC_QMODE_DIAG_BB) {
        float diag = 0;
        for (uint32_t d = 0; d < dim; d++) {
            float r = max[d] - min[d];
            diag = diag + r * r;
        }
        diag = sqrtf(diag);
        for (uint32_t d = 0; d < dim; d++)
            max[d] = min[d] + diag;
    } else if (qmode == W3DC_SC3DMC_QMODE_MAX_ALL) {
        float r = max[0] - min[0];
        for (uint32_t d = 1; d < dim; d++)
            if (max[d] - min[d] > r)
                r = max[d] - min[d];
        for (uint32_t d = 0; d < dim; d++)
            max[d] = min[d] + r;
    }
}

/* trunc(x) for the quantizer, clamped to [0, top].  Real data stays below
 * top (the reference's own results, 2^q included, which float rounding can
 * reach above 24 bits); only a degenerate range (a step that overflows to
 * infinity, e.g. denormal extents) is clamped, so that every residual,
 * parallelograms included, fits the 32 bits of the escape code. */
static int32_t to_int(float x, uint32_t top)
{
    if (!(x >= 0.0f))
        return 0;
    return x >= (float)top ? (int32_t)top : (int32_t)x;
}

/* out[v] = Q(values[inv[v]]): decoded order. */
static void quantize(const float *values, const uint32_t *inv, uint32_t n, uint32_t dim,
                     const float *min, const float *max, uint32_t qbits, int32_t *out)
{
    float delta[W3DC_SC3DMC_MAX_DIM];
    uint32_t qmax = (1u << qbits) - 1, top = qbits >= 30 ? (1u << 30) - 1 : 1u << qbits;
    for (uint32_t d = 0; d < dim; d++) {
        float r = max[d] - min[d];
        delta[d] = r > 0 ? (float)qmax / r : 1.0f;
    }
    for (uint32_t v = 0; v < n; v++) {
        const float *x = values + (size_t)inv[v] * dim;
        for (uint32_t d = 0; d < dim; d++)
            out[(size_t)v * dim + d] = to_int((x[d] - min[d]) * delta[d] + 0.5f, top);
    }
}

/* Mode-6 residuals and face differences (§9), decoded order. */
static void normal_residuals(const float *normals, const uint32_t *inv, uint32_t n,
                             const struct w3dc__v2t *v2t,
                             const int32_t *qcoord, float *resid, int32_t *faces)
{
    for (uint32_t v = 0; v < n; v++) {
        const float *nv = normals + 3 * (size_t)inv[v];
        float x = nv[0], y = nv[1], z = nv[2], pa, pb, a, b, norm;
        int face0, face1;
        int64_t sum[3];
        w3dc__normal_sum(v, v2t, qcoord, sum);
        w3dc__normal_predictor(sum, &pa, &pb, &face0);
        norm = (float)sqrt((double)x * x + (double)y * y + (double)z * z);
        if (norm != 0.0f) {
            x /= norm;
            y /= norm;
            z /= norm;
        }
        w3dc__sphere_to_cube(x, y, z, &a, &b, &face1);
        faces[v] = face1 - face0;
        if ((face1 >> 1) != (face0 >> 1))
            pa = pb = 0.0f;
        resid[2 * (size_t)v] = a - pa;
        resid[2 * (size_t)v + 1] = b - pb;
    }
}

/* ---- checks ------------------------------------------------------------- */

static int finite_all(const float *v, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static int valid_pred(uint32_t mode, int normal)
{
    return mode == W3DC_SC3DMC_PRED_NONE || mode == W3DC_SC3DMC_PRED_DIFFERENTIAL ||
           mode == W3DC_SC3DMC_PRED_PARALLELOGRAM ||
           (normal && mode == W3DC_SC3DMC_PRED_SURF_NORMALS);
}

static int check_input(const struct w3dc_sc3dmc_mesh *m, const struct w3dc_sc3dmc_encode_params *p,
                       struct w3dc_sc3dmc_error *err)
{
    if (p->coord_qbits < 1 || p->coord_qbits > 30 || p->normal_qbits < 1 ||
        p->normal_qbits > 30 || !valid_pred(p->coord_pred, 0) ||
        !valid_pred(p->normal_pred, 1) || p->qmode < 0 || p->qmode > 2 ||
        (p->stream_type != W3DC_SC3DMC_BINARY && p->stream_type != W3DC_SC3DMC_ASCII) ||
        p->flags > 0x0F || !isfinite(p->crease_angle))
        return w3dc__fail(err, W3DC_SC3DMC_BAD_PARAMS, 0, 0,
                          "qbits 1..30, modes 0/1/5 (normals also 6), qmode 0..2, flags <= 0x0F");
    if (m->ncoord == 0 || !m->coords || !finite_all(m->coords, 3 * (size_t)m->ncoord))
        return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, 0, "no vertices, or a coordinate is not finite");
    if ((m->nnormal && m->nnormal != m->ncoord) || (m->nnormal && !m->normals) ||
        (m->nnormal && !finite_all(m->normals, 3 * (size_t)m->nnormal)))
        return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, 0,
                          "nnormal must be 0 or ncoord, with finite normals");
    if (m->ntriangles && !m->triangles)
        return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, 0, "no triangle array");
    for (size_t k = 0; k < 3 * (size_t)m->ntriangles; k++)
        if (m->triangles[k] >= m->ncoord)
            return w3dc__fail(err, W3DC_SC3DMC_INDEX_OUT_OF_RANGE, 0, (uint32_t)(k / 3),
                              "triangle %zu uses vertex %u of %u", k / 3,
                              (unsigned)m->triangles[k], (unsigned)m->ncoord);
    if (m->nfloat > W3DC_SC3DMC_MAX_ATTRIBUTES || m->nint > W3DC_SC3DMC_MAX_ATTRIBUTES ||
        (m->nfloat && !m->floats) || (m->nint && !m->ints))
        return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, 0, "attribute count over 256");
    for (uint32_t a = 0; a < m->nfloat; a++) {
        const struct w3dc_sc3dmc_float_attr *fa = &m->floats[a];
        if (fa->dim < 1 || fa->dim > W3DC_SC3DMC_MAX_DIM || fa->qbits < 1 || fa->qbits > 30 ||
            fa->type > 127 || !valid_pred(fa->pred, 0) || fa->qmode < -1 || fa->qmode > 2 ||
            !fa->data || !finite_all(fa->data, (size_t)m->ncoord * fa->dim))
            return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, a,
                              "float attribute %u: dim 1..31, qbits 1..30, pred 0/1/5, "
                              "qmode -1..2, finite data", (unsigned)a);
    }
    for (uint32_t a = 0; a < m->nint; a++) {
        const struct w3dc_sc3dmc_int_attr *ia = &m->ints[a];
        if (ia->dim < 1 || ia->dim > W3DC_SC3DMC_MAX_DIM || ia->type > 127 ||
            !valid_pred(ia->pred, 0) || !ia->data)
            return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, a,
                              "int attribute %u: dim 1..31, pred 0/1/5", (unsigned)a);
        for (size_t k = 0; k < (size_t)m->ncoord * ia->dim; k++)
            if (ia->data[k] < -INT_ATTR_LIMIT || ia->data[k] >= INT_ATTR_LIMIT)
                return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, a,
                                  "int attribute %u: value %d outside +-2^30", (unsigned)a,
                                  (int)ia->data[k]);
    }
    return 0;
}

/* ---- driver ------------------------------------------------------------- */

static void warn(const struct w3dc_sc3dmc_encode_params *p, const char *fmt, unsigned a,
                 unsigned b)
{
    char msg[160];
    if (!p->warn)
        return;
    snprintf(msg, sizeof msg, fmt, a, b);
    p->warn(p->warn_user, msg);
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* Triangle order symbols (§7 step 6): output position = rank by (id, fan
 * order). */
static int triangle_order(const struct w3dc__tfan *t, const uint32_t *ibids, int32_t *order)
{
    uint64_t *key = malloc(((size_t)t->nt + 1) * sizeof *key);
    int64_t prev = 0;
    if (!key)
        return -1;
    for (uint32_t i = 0; i < t->nt; i++)
        key[i] = (uint64_t)ibids[t->tinv[i]] << 32 | i;
    qsort(key, t->nt, sizeof *key, cmp_u64);
    for (uint32_t r = 0; r < t->nt; r++)
        order[(uint32_t)key[r]] = (int32_t)r;  /* fan position -> output position */
    for (uint32_t i = 0; i < t->nt; i++) {
        int64_t pos = order[i];
        order[i] = (int32_t)w3dc__zz(pos - prev);
        prev = pos + 1;
    }
    free(key);
    return 0;
}

/* Keeps the triangles that do not repeat a vertex in tris (and their ids
 * in ibids, when the mesh has them); returns how many.  Triangles repeating
 * a vertex make the reference encoder fail (§12): they cover no area, so
 * they are dropped. */
static uint32_t keep_triangles(const struct w3dc_sc3dmc_mesh *mesh,
                               const struct w3dc_sc3dmc_encode_params *p, uint32_t *tris,
                               uint32_t *ibids, struct w3dc_sc3dmc_encode_report *report)
{
    uint32_t nt = 0, dropped = 0;
    for (uint32_t t = 0; t < mesh->ntriangles; t++) {
        const uint32_t *v = mesh->triangles + 3 * (size_t)t;
        if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) {
            if (++dropped <= MAX_WARNINGS)
                warn(p, "triangle %u repeats vertex %u: dropped", (unsigned)t,
                     (unsigned)(v[0] == v[1] || v[0] == v[2] ? v[0] : v[1]));
            continue;
        }
        memcpy(tris + 3 * (size_t)nt, v, 3 * sizeof *v);
        if (ibids)
            ibids[nt] = mesh->ibids[t];
        nt++;
    }
    if (dropped > MAX_WARNINGS)
        warn(p, "%u triangles repeating a vertex dropped in all (%u shown)", dropped,
             MAX_WARNINGS);
    if (report)
        report->dropped_triangles = dropped;
    return nt;
}

/* The decoder's view of the nt triangles: decoded indices in dtris, fan
 * order, smallest first (which sorts them by first vertex, as w3dc__v2t
 * wants), and the vertex -> triangle lists of them in v2t. */
static void decoder_view(const struct w3dc__tfan *tf, const uint32_t *tris, uint32_t n,
                         uint32_t nt, uint32_t *dtris, struct w3dc__v2t *v2t)
{
    for (uint32_t v = 0; v < n; v++)
        v2t->head[v] = W3DC__NONE;
    v2t->tris = dtris;
    v2t->ntri = nt;
    for (uint32_t i = 0; i < nt; i++) {
        const uint32_t *o = tris + 3 * (size_t)tf->tinv[i];
        uint32_t d[3] = {tf->vmap[o[0]], tf->vmap[o[1]], tf->vmap[o[2]]};
        int r = d[1] < d[0] && d[1] < d[2] ? 1 : d[2] < d[0] && d[2] < d[1] ? 2 : 0;
        for (int k = 0; k < 3; k++)
            dtris[3 * (size_t)i + k] = d[(k + r) % 3];
        w3dc__v2t_add(v2t, i);
    }
}

/* The header (§4), with the coordinates' range in cmin and cmax; returns
 * where its stream size goes, written once the stream is whole. */
static size_t write_header(struct w3dc__buf *buf, const struct w3dc_sc3dmc_mesh *mesh,
                           const struct w3dc_sc3dmc_encode_params *p, uint32_t nt, float *cmin,
                           float *cmax)
{
    int ascii = p->stream_type == W3DC_SC3DMC_ASCII;
    uint32_t n = mesh->ncoord;
    float mn[W3DC_SC3DMC_MAX_DIM], mx[W3DC_SC3DMC_MAX_DIM];
    min_max(mesh->coords, n, 3, p->qmode, cmin, cmax);
    w3dc__out_u32(buf, ascii, W3DC__START_CODE);
    size_t size_pos = buf->size;
    w3dc__out_u32(buf, ascii, 0);
    w3dc__out_u8(buf, ascii, W3DC__TFAN);
    w3dc__out_f32(buf, ascii, p->crease_angle);
    w3dc__out_u8(buf, ascii, p->flags);
    w3dc__out_u32(buf, ascii, n);
    w3dc__out_u32(buf, ascii, mesh->nnormal);
    w3dc__out_u32(buf, ascii, mesh->nfloat);
    w3dc__out_u32(buf, ascii, mesh->nint);
    w3dc__out_u32(buf, ascii, nt);
    for (int d = 0; d < 3; d++) {
        w3dc__out_f32(buf, ascii, cmin[d]);
        w3dc__out_f32(buf, ascii, cmax[d]);
    }
    w3dc__out_u8(buf, ascii, p->coord_qbits);
    if (mesh->nnormal) {
        min_max(mesh->normals, n, 3, p->qmode, mn, mx);
        w3dc__out_u32(buf, ascii, 0);
        for (int d = 0; d < 3; d++) {
            w3dc__out_f32(buf, ascii, mn[d]);
            w3dc__out_f32(buf, ascii, mx[d]);
        }
        w3dc__out_u8(buf, ascii, 1);
        w3dc__out_u8(buf, ascii, p->normal_qbits);
    }
    for (uint32_t a = 0; a < mesh->nfloat; a++) {
        const struct w3dc_sc3dmc_float_attr *fa = &mesh->floats[a];
        min_max(fa->data, n, fa->dim, fa->qmode < 0 ? p->qmode : fa->qmode, mn, mx);
        w3dc__out_u32(buf, ascii, n);
        w3dc__out_u32(buf, ascii, 0);
        w3dc__out_u8(buf, ascii, fa->dim);
        for (uint32_t d = 0; d < fa->dim; d++) {
            w3dc__out_f32(buf, ascii, mn[d]);
            w3dc__out_f32(buf, ascii, mx[d]);
        }
        w3dc__out_u8(buf, ascii, 1);
        w3dc__out_u8(buf, ascii, fa->type);
        w3dc__out_u8(buf, ascii, fa->qbits);
    }
    for (uint32_t a = 0; a < mesh->nint; a++) {
        w3dc__out_u32(buf, ascii, n);
        w3dc__out_u32(buf, ascii, 0);
        w3dc__out_u8(buf, ascii, mesh->ints[a].dim);
        w3dc__out_u8(buf, ascii, 1);
        w3dc__out_u8(buf, ascii, mesh->ints[a].type);
    }

    return size_pos;
}

/* The normals (§9.2): residuals of the surface normals, or the normals
 * themselves, quantised and coded.  0, or -1 when memory is out. */
static int encode_normals(struct writer *w, const struct w3dc_sc3dmc_mesh *mesh,
                          const struct w3dc_sc3dmc_encode_params *p, const struct w3dc__tfan *tf,
                          const struct w3dc__v2t *v2t, const int32_t *qcoord,
                          struct w3dc__buf *choices)
{
    static const float lo[2] = {-2.0f, -2.0f}, hi[2] = {2.0f, 2.0f};
    uint32_t n = mesh->ncoord, *ident = NULL;
    int32_t *q = malloc(3 * (size_t)n * sizeof *q), *faces = NULL;
    float *resid = NULL, mn[3], mx[3];
    int rc = -1;
    if (!q)
        goto done;
    if (p->normal_pred == W3DC_SC3DMC_PRED_SURF_NORMALS) {
        ident = malloc((size_t)n * sizeof *ident);
        resid = malloc(2 * (size_t)n * sizeof *resid);
        faces = malloc((size_t)n * sizeof *faces);
        if (!ident || !resid || !faces)
            goto done;
        normal_residuals(mesh->normals, tf->inv, n, v2t, qcoord, resid, faces);
        for (uint32_t v = 0; v < n; v++)
            ident[v] = v;  /* residuals are already in decoded order */
        quantize(resid, ident, n, 2, lo, hi, p->normal_qbits + 1, q);
        encode_array(w, &(struct enc_array){n, 2, q, W3DC_SC3DMC_PRED_SURF_NORMALS, 0, faces},
                     v2t, choices);
    } else {
        min_max(mesh->normals, n, 3, p->qmode, mn, mx);
        quantize(mesh->normals, tf->inv, n, 3, mn, mx, p->normal_qbits, q);
        encode_array(w, &(struct enc_array){n, 3, q, p->normal_pred, 0, NULL}, v2t, choices);
    }
    rc = 0;
done:
    free(q);
    free(ident);
    free(resid);
    free(faces);
    return rc;
}

/* The float and integer attributes (§9.3): 0, W3DC_SC3DMC_NO_MEMORY, or
 * W3DC_SC3DMC_BAD_MESH (with err) for an integer that cannot be coded. */
static int encode_attributes(struct writer *w, const struct w3dc_sc3dmc_mesh *mesh,
                             const struct w3dc_sc3dmc_encode_params *p,
                             const struct w3dc__tfan *tf, const struct w3dc__v2t *v2t,
                             struct w3dc__buf *choices, struct w3dc_sc3dmc_error *err)
{
    uint32_t n = mesh->ncoord;
    float mn[W3DC_SC3DMC_MAX_DIM], mx[W3DC_SC3DMC_MAX_DIM];
    int32_t *q;
    for (uint32_t a = 0; a < mesh->nfloat; a++) {
        const struct w3dc_sc3dmc_float_attr *fa = &mesh->floats[a];
        q = malloc((size_t)n * fa->dim * sizeof *q);
        if (!q)
            return W3DC_SC3DMC_NO_MEMORY;
        min_max(fa->data, n, fa->dim, fa->qmode < 0 ? p->qmode : fa->qmode, mn, mx);
        quantize(fa->data, tf->inv, n, fa->dim, mn, mx, fa->qbits, q);
        encode_array(w, &(struct enc_array){n, fa->dim, q, fa->pred, 0, NULL}, v2t,
                     choices);
        free(q);
    }
    for (uint32_t a = 0; a < mesh->nint; a++) {
        const struct w3dc_sc3dmc_int_attr *ia = &mesh->ints[a];
        q = malloc((size_t)n * ia->dim * sizeof *q);
        if (!q)
            return W3DC_SC3DMC_NO_MEMORY;
        for (uint32_t v = 0; v < n; v++)
            memcpy(q + (size_t)v * ia->dim, ia->data + (size_t)tf->inv[v] * ia->dim,
                   ia->dim * sizeof *q);
        if (encode_array(w, &(struct enc_array){n, ia->dim, q, ia->pred, 1, NULL}, v2t,
                         choices) != 0) {
            free(q);
            return w3dc__fail(err, W3DC_SC3DMC_BAD_MESH, 0, a,
                              "int attribute %u: negative value where it is coded without "
                              "prediction", (unsigned)a);
        }
        free(q);
    }
    return 0;
}

int w3dc_sc3dmc_encode(const struct w3dc_sc3dmc_mesh *mesh,
                       const struct w3dc_sc3dmc_encode_params *params, unsigned char **out,
                       size_t *out_size, struct w3dc_sc3dmc_encode_report *report,
                       struct w3dc_sc3dmc_error *err)
{
    static const struct w3dc_sc3dmc_encode_params defaults = W3DC_SC3DMC_ENCODE_DEFAULTS;
    const struct w3dc_sc3dmc_encode_params *p = params ? params : &defaults;
    struct w3dc__buf buf = {0}, choices = {0};
    struct w3dc__tfan tf = {0};
    struct w3dc__data_model *models = NULL;
    struct writer w;
    struct w3dc__v2t v2t = {NULL, NULL, NULL, 0};
    uint32_t *tris = NULL, *ibids = NULL, *dtris = NULL, nt = 0, n = mesh->ncoord;
    int32_t *order = NULL, *qcoord = NULL;
    float cmin[3], cmax[3];
    size_t size_pos;
    int rc;
    int ascii = p->stream_type == W3DC_SC3DMC_ASCII;

    *out = NULL;
    *out_size = 0;
    if (report)
        memset(report, 0, sizeof *report);
    if ((rc = check_input(mesh, p, err)) != 0)
        return rc;
    rc = W3DC_SC3DMC_NO_MEMORY;
    tris = malloc((3 * (size_t)mesh->ntriangles + 1) * sizeof *tris);
    ibids = mesh->ibids ? malloc(((size_t)mesh->ntriangles + 1) * sizeof *ibids) : NULL;
    models = malloc(3 * sizeof *models);
    if (!tris || (mesh->ibids && !ibids) || !models)
        goto fail;
    nt = keep_triangles(mesh, p, tris, ibids, report);
    if (w3dc__tfan_encode(&tf, tris, n, nt) != 0)
        goto fail;
    if (tf.large_fans) {
        if (report)
            report->large_fans = tf.large_fans;
        warn(p, "%u fans of more than %u vertices (coded correctly; the reference encoder "
                "corrupts these)", tf.large_fans, 256);
    }

    dtris = malloc((3 * (size_t)nt + 1) * sizeof *dtris);
    v2t.head = malloc((size_t)n * sizeof *v2t.head);
    v2t.next = malloc((2 * (size_t)nt + 1) * sizeof *v2t.next);
    qcoord = malloc(3 * (size_t)n * sizeof *qcoord);
    if (!dtris || !v2t.head || !v2t.next || !qcoord)
        goto fail;
    decoder_view(&tf, tris, n, nt, dtris, &v2t);

    w.b = &buf;
    w.ascii = ascii;
    w.dm = models;
    size_pos = write_header(&buf, mesh, p, nt, cmin, cmax);
    /* Connectivity (§6.1). */
    w3dc__out_u8(&buf, ascii, ibids ? 2 : 0);
    w3dc__out_u32(&buf, ascii, tf.maxv2t);
    escape_block(&w, tf.numfans, n, M_NUMFANS, 0);
    escape_block(&w, tf.degrees, tf.nfans, M_DEGREES, 0);
    config_block(&w, tf.configs, tf.nfans);
    bit_block(&w, tf.ops, tf.nops);
    escape_block(&w, tf.ind, tf.nind, M_INDICES, 1);
    if (ibids) {
        order = malloc(((size_t)nt + 1) * sizeof *order);
        if (!order || triangle_order(&tf, ibids, order) != 0)
            goto fail;
        escape_block(&w, order, nt, M_ORDER, 0);
    }

    /* Arrays (§8, §9). */
    quantize(mesh->coords, tf.inv, n, 3, cmin, cmax, p->coord_qbits, qcoord);
    encode_array(&w, &(struct enc_array){n, 3, qcoord, p->coord_pred, 0, NULL}, &v2t,
                 &choices);
    if (mesh->nnormal && encode_normals(&w, mesh, p, &tf, &v2t, qcoord, &choices) != 0)
        goto fail;
    if ((rc = encode_attributes(&w, mesh, p, &tf, &v2t, &choices, err)) != 0)
        goto fail;
    rc = W3DC_SC3DMC_NO_MEMORY;
    if (buf.failed || buf.size > UINT32_MAX)
        goto fail;
    w3dc__out_u32_at(&buf, ascii, size_pos, (uint32_t)buf.size);
    *out = buf.data;
    *out_size = buf.size;
    buf.data = NULL;
    rc = 0;
fail:
    if (rc == W3DC_SC3DMC_NO_MEMORY)
        w3dc__fail(err, rc, 0, 0, "encoding %u vertices", (unsigned)n);
    free(buf.data);
    free(choices.data);
    w3dc__tfan_free(&tf);
    free(models);
    free(tris);
    free(ibids);
    free(dtris);
    free(v2t.head);
    free(v2t.next);
    free(qcoord);
    free(order);
    return rc;
}

/* What the SC3DMC array decoder and encoder share: the prediction
 * candidates of SC3DMC.md §8.3, the surface-normal predictor and cube
 * mapping of §9, and dequantisation (§8.2).  Float expressions follow the
 * spec's rounding rules: every operation in binary32 unless a double is
 * named. */
#include <math.h>

#include "sc3dmc_internal.h"

/* The two lists of SC3DMC.md §8.3 kept apart: every parallelogram key
 * (-c-1, b, a) ranks before every neighbour key (w, -1, -1).  Parallelograms
 * rank by larger c, then smaller b = max(a, b), then smaller a; neighbours
 * by smaller w.  Each list keeps its 2 best distinct entries; empty slots
 * hold a key that ranks after every real one and equals none (vertex
 * indices are below UINT32_MAX), so inserting needs no count. */
struct para {
    uint32_t c, b, a;
};

#define PARA_EMPTY ((struct para){0, UINT32_MAX, UINT32_MAX})

static inline int para_before(struct para x, struct para y)
{
    return x.c != y.c ? x.c > y.c : x.b != y.b ? x.b < y.b : x.a < y.a;
}

static inline int para_same(struct para x, struct para y)
{
    return x.c == y.c && x.b == y.b && x.a == y.a;
}

static inline void para_insert(struct para list[2], struct para k)
{
    if (para_same(k, list[0]) || para_same(k, list[1]))
        return;
    if (para_before(k, list[0])) {
        list[1] = list[0];
        list[0] = k;
    } else if (para_before(k, list[1])) {
        list[1] = k;
    }
}

static inline void neighbour_insert(uint32_t list[2], uint32_t w)
{
    if (w == list[0] || w == list[1])
        return;
    if (w < list[0]) {
        list[1] = list[0];
        list[0] = w;
    } else if (w < list[1]) {
        list[1] = w;
    }
}

unsigned w3dc__candidates(uint32_t v, unsigned mode, const struct w3dc__v2t *v2t,
                          struct w3dc__cand out[2])
{
    struct para para[2] = {PARA_EMPTY, PARA_EMPTY};
    uint32_t nb[2] = {UINT32_MAX, UINT32_MAX};
    unsigned n = 0;
    if (mode == W3DC_SC3DMC_PRED_NONE)
        return 0;
    /* Triangles with v first have no vertex below v: only the listed
     * corners (v at position 1 or 2) give candidates. */
    for (uint32_t c = v2t->head[v]; c != W3DC__NONE; c = v2t->next[c]) {
        const uint32_t *t = v2t->tris + 3 * (size_t)(c >> 1);
        uint32_t a = t[0], b = t[2 - (c & 1)];  /* the other two; a < v */
        neighbour_insert(nb, a);
        if (b > v)
            continue;
        neighbour_insert(nb, b);
        if (mode != W3DC_SC3DMC_PRED_PARALLELOGRAM)
            continue;
        /* Triangles across edge (a, b): a < b, so b is never their first
         * vertex and they are all in b's list. */
        for (uint32_t c2 = v2t->head[b]; c2 != W3DC__NONE; c2 = v2t->next[c2]) {
            const uint32_t *u = v2t->tris + 3 * (size_t)(c2 >> 1);
            uint32_t third;
            if (u[0] == a)
                third = u[2 - (c2 & 1)];
            else if (u[1] == a || u[2] == a)
                third = u[0];
            else
                continue;
            if (third < v)
                para_insert(para, (struct para){third, b, a});
        }
    }
    for (unsigned i = 0; i < 2 && para[i].b != UINT32_MAX; i++, n++)
        out[n] = (struct w3dc__cand){-(int64_t)para[i].c - 1, para[i].b, para[i].a};
    for (unsigned i = 0; i < 2 && nb[i] != UINT32_MAX && n < 2; i++, n++)
        out[n] = (struct w3dc__cand){nb[i], -1, -1};
    return n;
}

/* Records: the layout of struct w3dc__conn's record meta word is in
 * sc3dmc_internal.h (W3DC__REC_*). */
static inline struct para rec_key(const uint32_t *tris, uint32_t tb, uint32_t pos)
{
    const uint32_t *t = tris + 3 * (size_t)tb;
    uint32_t x = t[pos == 2 ? 0 : pos + 1], y = t[pos == 0 ? 2 : pos - 1];
    return (struct para){t[pos], x > y ? x : y, x > y ? y : x};
}

/* Where k ranks against parallelogram entry i: -1 before, 0 the same, 1
 * after.  The c's decide but for a tie: the rest of the entry's key is
 * read only then. */
static inline int rec_rank(const uint32_t *rec, const uint32_t *tris, unsigned i, struct para k)
{
    uint32_t pos = (rec[2] >> W3DC__REC_POS_SHIFT(i)) & 3, c = tris[3 * (size_t)rec[i] + pos];
    struct para e;
    if (k.c != c)
        return k.c > c ? -1 : 1;
    e = rec_key(tris, rec[i], pos);
    return para_same(k, e) ? 0 : para_before(k, e) ? -1 : 1;
}

/* Entry i := parallelogram (tb, pos); count >= i + 1. */
static inline void rec_set_para(uint32_t *rec, unsigned i, uint32_t tb, uint32_t pos)
{
    rec[i] = tb;
    rec[2] = (rec[2] & ~(3u << W3DC__REC_POS_SHIFT(i))) | W3DC__REC_PARA(i) |
             pos << W3DC__REC_POS_SHIFT(i);
}

/* Entry 1 := entry 0. */
static inline void rec_shift(uint32_t *rec)
{
    uint32_t m = rec[2] & ~(W3DC__REC_PARA(1) | 3u << W3DC__REC_POS_SHIFT(1));
    rec[1] = rec[0];
    if (m & W3DC__REC_PARA(0))
        m |= W3DC__REC_PARA(1) | ((m >> W3DC__REC_POS_SHIFT(0)) & 3) << W3DC__REC_POS_SHIFT(1);
    rec[2] = m;
}

/* Adds parallelogram k, held by triangle tb with c at position pos.  Only
 * the 2 first candidates matter: 2 parallelograms, or 1 and the
 * smallest neighbour, or the 2 smallest neighbours. */
static void rec_para(uint32_t *rec, const uint32_t *tris, uint32_t tb, uint32_t pos,
                     struct para k)
{
    unsigned n = rec[2] & W3DC__REC_COUNT;
    int rank0;
    if (!(rec[2] & W3DC__REC_PARA(0))) {
        if (n > 0)
            rec_shift(rec);
        rec[2] = (rec[2] & ~W3DC__REC_COUNT) | (n < 2 ? n + 1 : 2);
        rec_set_para(rec, 0, tb, pos);
        return;
    }
    rank0 = rec_rank(rec, tris, 0, k);
    if (rank0 == 0)
        return;
    /* After entry 0: it must rank before a parallelogram entry 1. */
    if (rank0 > 0 && (rec[2] & W3DC__REC_PARA(1)) && rec_rank(rec, tris, 1, k) >= 0)
        return;
    rec[2] = (rec[2] & ~W3DC__REC_COUNT) | 2;
    if (rank0 < 0) {
        rec_shift(rec);
        rec_set_para(rec, 0, tb, pos);
    } else {
        rec_set_para(rec, 1, tb, pos);
    }
}

/* Neighbours come in increasing order (foci do) and a focus may repeat
 * one: the first 2 distinct are the smallest. */
static inline void rec_neighbour(uint32_t *rec, uint32_t w)
{
    unsigned n = rec[2] & W3DC__REC_COUNT;
    if (n == 2 || (n == 1 && !(rec[2] & W3DC__REC_PARA(0)) && rec[0] == w))
        return;
    rec[n] = w;
    rec[2] += 1;
}

W3DC__HOT void w3dc__cand_spokes(uint32_t *records, const uint32_t *tris, uint32_t f,
                                 const struct w3dc__spoke *spokes, uint32_t n, unsigned mode)
{
    for (uint32_t i = 0; i < n; i++) {
        const struct w3dc__spoke *s = &spokes[i];
        rec_neighbour(records + 3 * (size_t)s->y, f);
        if (mode != W3DC_SC3DMC_PRED_PARALLELOGRAM || s->c < s->y)
            continue;
        /* Triangle (f, y, v = s->c), v > y: every other triangle on edge
         * (f, y) whose third c is below v gives v the parallelogram
         * (c, y, f). */
        for (uint32_t j = 0; j < n; j++)
            if (spokes[j].y == s->y && spokes[j].c < s->c)
                rec_para(records + 3 * (size_t)s->c, tris, spokes[j].t, spokes[j].k,
                         (struct para){spokes[j].c, s->y, f});
    }
}

void w3dc__predict(const struct w3dc__cand *c, const int32_t *q, size_t stride,
                   unsigned dim, int64_t *pred)
{
    if (c->k0 >= 0) {
        const int32_t *w = q + (size_t)c->k0 * stride;
        for (unsigned i = 0; i < dim; i++)
            pred[i] = w[i];
    } else {
        const int32_t *pa = q + (size_t)c->k2 * stride;
        const int32_t *pb = q + (size_t)c->k1 * stride;
        const int32_t *pc = q + (size_t)(-c->k0 - 1) * stride;
        for (unsigned i = 0; i < dim; i++)
            pred[i] = (int64_t)pa[i] + pb[i] - pc[i];
    }
}

/* Adds the cross product of triangle t to s. */
static void add_cross(const uint32_t *t, const int32_t *q, uint64_t s[3])
{
    const int32_t *p1 = q + 3 * (size_t)t[0], *p2 = q + 3 * (size_t)t[1];
    const int32_t *p3 = q + 3 * (size_t)t[2];
    int64_t e1[3], e2[3];
    for (int i = 0; i < 3; i++) {
        e1[i] = (int64_t)p2[i] - p1[i];
        e2[i] = (int64_t)p3[i] - p1[i];
    }
    /* Unsigned so that absurd coordinates wrap instead of overflowing; the
     * reference's 64-bit longs wrap the same way. */
    s[0] += (uint64_t)e1[1] * (uint64_t)e2[2] - (uint64_t)e1[2] * (uint64_t)e2[1];
    s[1] += (uint64_t)e1[2] * (uint64_t)e2[0] - (uint64_t)e1[0] * (uint64_t)e2[2];
    s[2] += (uint64_t)e1[0] * (uint64_t)e2[1] - (uint64_t)e1[1] * (uint64_t)e2[0];
}

void w3dc__normal_sum(uint32_t v, const struct w3dc__v2t *v2t, const int32_t *qcoord,
                      int64_t n[3])
{
    uint64_t s[3] = {0, 0, 0};
    uint32_t lo = 0, hi = v2t->ntri;
    for (uint32_t c = v2t->head[v]; c != W3DC__NONE; c = v2t->next[c])
        add_cross(v2t->tris + 3 * (size_t)(c >> 1), qcoord, s);
    while (lo < hi) {  /* first triangle whose first vertex is >= v */
        uint32_t mid = lo + (hi - lo) / 2;
        if (v2t->tris[3 * (size_t)mid] < v)
            lo = mid + 1;
        else
            hi = mid;
    }
    for (; lo < v2t->ntri && v2t->tris[3 * (size_t)lo] == v; lo++)
        add_cross(v2t->tris + 3 * (size_t)lo, qcoord, s);
    for (int i = 0; i < 3; i++)
        n[i] = (int64_t)s[i];
}

static uint64_t uabs(int64_t x)
{
    return x < 0 ? 0 - (uint64_t)x : (uint64_t)x;
}

void w3dc__normal_predictor(const int64_t n[3], float *pa, float *pb, int *face)
{
    double sq = (double)n[0] * (double)n[0] + (double)n[1] * (double)n[1] +
                (double)n[2] * (double)n[2];
    float norm = (float)sqrt(sq);
    uint64_t ax = uabs(n[0]), ay = uabs(n[1]), az = uabs(n[2]);
    int64_t a, b;
    int neg;
    if (norm == 0.0f)
        norm = 1.0f;
    if (az >= ax && az >= ay) {
        neg = n[2] < 0;
        a = n[0];
        b = n[1];
        *face = neg;
    } else if (ay >= ax && ay >= az) {
        neg = n[1] < 0;
        a = n[2];
        b = n[0];
        *face = 2 + neg;
    } else {
        neg = n[0] < 0;
        a = n[1];
        b = n[2];
        *face = 4 + neg;
    }
    /* float(-x) = -float(x): negate after the conversion (no overflow). */
    *pa = (neg ? -(float)a : (float)a) / norm;
    *pb = (neg ? -(float)b : (float)b) / norm;
}

void w3dc__sphere_to_cube(float x, float y, float z, float *a, float *b, int *face)
{
    float ax = fabsf(x), ay = fabsf(y), az = fabsf(z);
    if (az >= ax && az >= ay) {
        *face = z >= 0 ? 0 : 1;
        *a = z >= 0 ? x : -x;
        *b = z >= 0 ? y : -y;
    } else if (ay >= ax && ay >= az) {
        *face = y >= 0 ? 2 : 3;
        *a = y >= 0 ? z : -z;
        *b = y >= 0 ? x : -x;
    } else {
        *face = x >= 0 ? 4 : 5;
        *a = x >= 0 ? y : -y;
        *b = x >= 0 ? z : -z;
    }
}

/* sqrt(max(0, 1 - p^2 - q^2)): squares in float, the rest in double. */
static float third(float p, float q)
{
    float pp = p * p, qq = q * q;
    double t = 1.0 - (double)pp - (double)qq;
    return (float)sqrt(t > 0.0 ? t : 0.0);
}

void w3dc__cube_to_sphere(float a, float b, int face, float out[3])
{
    float s = (face & 1) ? -1.0f : 1.0f;
    float p = s * a, q = s * b;  /* exact negation */
    switch (face >> 1) {
    case 0:
        out[0] = p; out[1] = q; out[2] = s * third(p, q);
        break;
    case 1:
        out[2] = p; out[0] = q; out[1] = s * third(q, p);
        break;
    default:
        out[1] = p; out[2] = q; out[0] = s * third(p, q);
        break;
    }
}

float w3dc__idelta(float min, float max, unsigned qbits)
{
    float r = max - min;
    /* The divisor in double: exact also above 24 bits (§8.2). */
    return r > 0 ? (float)((double)r / (double)((1u << qbits) - 1)) : 1.0f;
}

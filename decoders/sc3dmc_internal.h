/* Internals of the SC3DMC codec shared by its files (not a public API):
 * the FastAC arithmetic coder and its models (sc3dmc_ac.c), stream
 * primitives (sc3dmc_io.c), the prediction candidates shared by the array
 * decoder and encoder (sc3dmc_pred.c), the normal cube mapping. */
#ifndef W3DC_SC3DMC_INTERNAL_H
#define W3DC_SC3DMC_INTERNAL_H

#include <assert.h>
#include <stddef.h>
#include <stdint.h>

#include "sc3dmc.h"

#define W3DC__START_CODE 0x1F1u   /* SC3DMC.md §4 */
#define W3DC__TFAN 2u             /* encode mode, §4 */
#define W3DC__BIN_AC 4u           /* array binarization, §8.1 */
#define W3DC__BIN_ASCII 5u
#define W3DC__MAXLONG 2147483647  /* connectivity minv bias, §6.1 */
#define W3DC__ARRAY_M 256u        /* attribute escape limit, §8.1 */
#define W3DC__NONE UINT32_MAX

/* ---- arithmetic coder (SC3DMC.md §5) ------------------------------------ */

#define W3DC__AC_MIN_LEN 0x01000000u /* 2^24, SC3DMC.md §5.1 */
#define W3DC__AC_MAX_LEN 0xFFFFFFFFu /* §5.1 */
#define W3DC__BM_SHIFT 13u
#define W3DC__DM_SHIFT 15u
#define W3DC__DM_MAX_SYMBOLS 2048u   /* FastAC limit, §5.1 */
#define W3DC__DM_TABLE_BITS 10u      /* at most 2^10 lookup entries */
#define W3DC__DM_SMALL 4u            /* up to 4 symbols: counted, no lookup */
#define W3DC__DM_TABLE_MAX ((1u << W3DC__DM_TABLE_BITS) + 2)
/* Slots a table rebuild writes from each symbol's first one (past the end too). */
#define W3DC__DM_TABLE_BLOCK 16u

struct w3dc__bit_model {
    uint32_t c0, n, p0, cycle, left;
};

struct w3dc__data_model {
    uint32_t nsym, total, cycle, left;
    uint32_t table_shift, table_size;  /* lookup table; table_size 0 = none */
    uint32_t dist[W3DC__DM_MAX_SYMBOLS + 1];  /* dist[nsym]: above any value */
    uint32_t count[W3DC__DM_MAX_SYMBOLS];
    uint16_t table[W3DC__DM_TABLE_MAX + W3DC__DM_TABLE_BLOCK];
};

void w3dc__bit_model_init(struct w3dc__bit_model *m);
/* lookup: with the decoder's lookup table (an encoder needs none). */
void w3dc__data_model_init(struct w3dc__data_model *m, uint32_t nsym, int lookup);

/* Decoder over [p, end); bytes past end read as 0 (SC3DMC.md §5.1). */
struct w3dc__ac_dec {
    const uint8_t *p, *end;
    uintptr_t last4;  /* the last p with 4 bytes before end (0: none) */
    uint32_t value, length;
};

void w3dc__bit_model_update(struct w3dc__bit_model *m);
void w3dc__data_model_update(struct w3dc__data_model *m);

/* The per-symbol decoder steps are inline: they are the inner loop.  gcc's
 * flatten (the hot functions') inlines them at any depth; clang 14's only
 * one level down, which left the symbol decoder out of line, its decoder
 * state in memory: the WebAssembly build (clang) forces the steps that
 * other steps call inline (dragon 871k, node: 69 -> 63.5 ms).  Forced in
 * the gcc build, they made it slower (39.8 -> 43.9 ms). */
#ifdef __wasm__
#define W3DC__AC_INLINE static inline __attribute__((always_inline))
#else
#define W3DC__AC_INLINE static inline
#endif

static inline uint32_t w3dc__ac_next_byte(struct w3dc__ac_dec *d)
{
    return d->p < d->end ? *d->p++ : 0;
}

/* Inline, as every decoder step is: a decoder whose address no other
 * file sees stays in registers. */
W3DC__AC_INLINE void w3dc__ac_dec_init(struct w3dc__ac_dec *d, const uint8_t *p,
                                      const uint8_t *end)
{
    d->p = p;
    d->end = end;
    d->last4 = end - p >= 4 ? (uintptr_t)(end - 4) : 0;
    d->length = W3DC__AC_MAX_LEN;
    d->value = 0;
    for (int i = 0; i < 4; i++)
        d->value = (d->value << 8) | w3dc__ac_next_byte(d);
}

/* Renormalisation within 4 bytes of the end (bytes past it read as 0). */
static inline void w3dc__ac_dec_renorm_tail(struct w3dc__ac_dec *d)
{
    while (d->length < W3DC__AC_MIN_LEN) {
        d->value = (d->value << 8) | w3dc__ac_next_byte(d);
        d->length <<= 8;
    }
}

/* Shifts in the bytes that bring length back to 2^24 or more (FastAC's
 * renormalisation loop, §5.1) without a data-dependent branch: the number
 * of bits, 0 to 24, is the leading zeros of length rounded down to whole
 * bytes.  Length is never 0: from a length of 2^24 or more, a symbol keeps
 * at least length >> 15 (its dist width is at least 1: counts are at least
 * 1, their total at most 2^15) and a bit at least length >> 13. */
static inline void w3dc__ac_dec_renorm(struct w3dc__ac_dec *d)
{
    uint32_t bits = (uint32_t)__builtin_clz(d->length) & 24, word;
    if ((uintptr_t)d->p > d->last4) {
        w3dc__ac_dec_renorm_tail(d);
        return;
    }
    word = (uint32_t)d->p[0] << 24 | (uint32_t)d->p[1] << 16 | (uint32_t)d->p[2] << 8 | d->p[3];
    d->value = (uint32_t)((((uint64_t)d->value << 32 | word) << bits) >> 32);
    d->length <<= bits;
    d->p += bits >> 3;
}

static inline void w3dc__data_model_count(struct w3dc__data_model *m, uint32_t s)
{
    m->count[s]++;
    if (--m->left == 0)
        w3dc__data_model_update(m);
}

static inline unsigned w3dc__ac_dec_bit_p0(struct w3dc__ac_dec *d, uint32_t p0)
{
    uint32_t x = p0 * (d->length >> W3DC__BM_SHIFT);
    unsigned bit = d->value >= x;
    uint32_t ones = 0u - bit;  /* masks instead of a branch on the bit */
    d->value -= x & ones;
    d->length = ((d->length - x) & ones) | (x & ~ones);
    w3dc__ac_dec_renorm(d);
    return bit;
}

/* k static bits (probability 1/2, §5.2), the first the most significant.
 * Their split point x = 2^12 (length >> 13) is a whole number of units of
 * 2^12, so a bit needs only the units of length and value: it halves the
 * length's units u (the upper part keeps the odd one and the length's low
 * 12 bits) and compares the value's units w.  The length is below 2^24
 * exactly when u is below 2^12: only then is the whole state rebuilt and
 * renormalised. */
static inline uint64_t w3dc__ac_dec_bits_static(struct w3dc__ac_dec *d, uint32_t k)
{
    uint32_t u = d->length >> 12, f = d->length & 0xFFF;
    uint32_t w = d->value >> 12, low = d->value & 0xFFF;  /* value - x never borrows */
    uint64_t r = 0;
    while (k-- > 0) {
        uint32_t h = u >> 1, bit = w >= h, ones = 0u - bit;
        w -= h & ones;
        u = ((u - h) & ones) | (h & ~ones);
        f &= ones;
        r = r << 1 | bit;
        if (u < 0x1000) {
            d->length = u << 12 | f;
            d->value = w << 12 | low;
            w3dc__ac_dec_renorm(d);
            u = d->length >> 12;
            f = d->length & 0xFFF;
            w = d->value >> 12;
            low = d->value & 0xFFF;
        }
    }
    d->length = u << 12 | f;
    d->value = w << 12 | low;
    return r;
}

static inline unsigned w3dc__ac_dec_bit(struct w3dc__ac_dec *d, struct w3dc__bit_model *m)
{
    unsigned bit = w3dc__ac_dec_bit_p0(d, m->p0);
    m->c0 += !bit;
    if (--m->left == 0)
        w3dc__bit_model_update(m);
    return bit;
}

W3DC__AC_INLINE uint32_t w3dc__ac_dec_symbol(struct w3dc__ac_dec *d, struct w3dc__data_model *m)
{
    uint32_t s, hi, x, y, L = d->length >> W3DC__DM_SHIFT;
    if (m->nsym <= W3DC__DM_SMALL) {
        /* Counts the boundaries at or below value: no division, and no
         * branch on the value. */
        s = 0;
        for (uint32_t k = 1; k < m->nsym; k++)
            s += m->dist[k] * L <= d->value;
    } else if (m->table_size) {
        uint32_t dv = d->value / L, t = dv >> m->table_shift;
        if (t >= m->table_size) {
            /* Only in a corrupt stream (value >= length): every dist is
             * below 2^15, so the last symbol is the exact answer. */
            s = m->nsym - 1;
        } else {
            s = m->table[t];
            hi = m->table[t + 1] + 1;
            if (hi - s <= 2) {
                /* At most one boundary in the slot, dist[s + 1]: tested
                 * without a branch (a misprediction here discards the work
                 * that overlaps the coder). */
                s += m->dist[s + 1] <= dv;
            } else {
                while (hi - s > 1) {  /* largest s with dist[s] <= dv */
                    uint32_t mid = (s + hi) >> 1;
                    if (m->dist[mid] > dv)
                        hi = mid;
                    else
                        s = mid;
                }
            }
        }
    } else {
        s = 0;
        hi = m->nsym;
        while (hi - s > 1) {  /* largest s with dist[s] * L <= value */
            uint32_t mid = (s + hi) >> 1;
            if (m->dist[mid] * L > d->value)
                hi = mid;
            else
                s = mid;
        }
    }
    x = m->dist[s] * L;
    y = s == m->nsym - 1 ? d->length : m->dist[s + 1] * L;
    d->value -= x;
    d->length = y - x;
    w3dc__ac_dec_renorm(d);
    w3dc__data_model_count(m, s);
    return s;
}

/* Exp-Golomb of order k (§5.2); -1 when the value would exceed 2^32 - 1. */
W3DC__AC_INLINE int64_t w3dc__ac_dec_expgolomb(struct w3dc__ac_dec *d, uint32_t k,
                                              struct w3dc__bit_model *b1)
{
    uint64_t v = 0;
    while (w3dc__ac_dec_bit(d, b1)) {
        v += (uint64_t)1 << k;
        if (++k > 32)
            return -1;
    }
    v += w3dc__ac_dec_bits_static(d, k);
    return v > UINT32_MAX ? -1 : (int64_t)v;
}

/* Escape coding (§5.3): symbol < M, or M followed by Exp-Golomb; -1 when
 * the value exceeds 2^32 - 1. */
W3DC__AC_INLINE int64_t w3dc__ac_dec_escaped(struct w3dc__ac_dec *d, struct w3dc__data_model *m,
                                            uint32_t M, uint32_t k, struct w3dc__bit_model *b1)
{
    int64_t u = w3dc__ac_dec_symbol(d, m), e;
    if (u != (int64_t)M)
        return u;
    e = w3dc__ac_dec_expgolomb(d, k, b1);
    return e < 0 ? -1 : u + e;
}


/* Growable byte buffer of the encoder; `failed` sticks after an allocation
 * failure so that writers need not check every call. */
struct w3dc__buf {
    uint8_t *data;
    size_t size, cap;
    int failed;
};

int w3dc__buf_reserve(struct w3dc__buf *b, size_t extra);
void w3dc__buf_byte(struct w3dc__buf *b, uint8_t byte);

struct w3dc__ac_enc {
    struct w3dc__buf *out;
    size_t start;        /* first byte of this code string in out */
    uint32_t base, length;
};

void w3dc__ac_enc_init(struct w3dc__ac_enc *e, struct w3dc__buf *out);
void w3dc__ac_enc_bit_static(struct w3dc__ac_enc *e, unsigned bit);
void w3dc__ac_enc_bit(struct w3dc__ac_enc *e, unsigned bit, struct w3dc__bit_model *m);
void w3dc__ac_enc_symbol(struct w3dc__ac_enc *e, uint32_t s, struct w3dc__data_model *m);
void w3dc__ac_enc_expgolomb(struct w3dc__ac_enc *e, uint32_t v, uint32_t k,
                            struct w3dc__bit_model *b1);
void w3dc__ac_enc_escaped(struct w3dc__ac_enc *e, uint32_t u, struct w3dc__data_model *m,
                          uint32_t M, struct w3dc__bit_model *b1);
void w3dc__ac_enc_finish(struct w3dc__ac_enc *e);

/* ---- stream primitives (SC3DMC.md §2) ----------------------------------- */

struct w3dc__in {
    const uint8_t *p, *end;
    int ascii;
};

/* Each returns 0, or -1 when the data ends first. */
int w3dc__in_u8(struct w3dc__in *in, uint32_t *v);
int w3dc__in_u32(struct w3dc__in *in, uint32_t *v);
int w3dc__in_f32(struct w3dc__in *in, float *v);
/* ASCII var-uint; also -1 when the value exceeds 2^32 - 1. */
int w3dc__in_uv(struct w3dc__in *in, uint32_t *v);

void w3dc__out_u8(struct w3dc__buf *b, int ascii, uint32_t v);
void w3dc__out_u32(struct w3dc__buf *b, int ascii, uint32_t v);
void w3dc__out_u32_at(struct w3dc__buf *b, int ascii, size_t pos, uint32_t v);
void w3dc__out_f32(struct w3dc__buf *b, int ascii, float v);
void w3dc__out_uv(struct w3dc__buf *b, uint32_t v);

static inline uint32_t w3dc__zz(int64_t v)
{
    assert(v >= -((int64_t)1 << 31) && v < ((int64_t)1 << 31));
    return v >= 0 ? (uint32_t)(2 * v) : (uint32_t)(-2 * v - 1);
}

static inline int64_t w3dc__unzz(uint64_t u)
{
    return (int64_t)(u >> 1) ^ -(int64_t)(u & 1);  /* odd u: -(u + 1) / 2 */
}

/* ---- connectivity (SC3DMC.md §6) ---------------------------------------- */

/* Vertex -> incident triangles.  Every decoded triangle (t0, t1, t2) starts
 * with its smallest vertex (SC3DMC.md §10) and triangles come in fan order,
 * i.e. sorted by t0; so only the corners at positions 1 and 2 are listed:
 * head[v] is a corner 2t + (k - 1) of triangle t with v at position k (or
 * W3DC__NONE), next[corner] the following one.  The triangles with v at
 * position 0 are the run tris[3i] == v, found by bisection. */
struct w3dc__v2t {
    uint32_t *head, *next;   /* ncoord, 2 ntri */
    const uint32_t *tris;    /* 3 ntri, sorted by first vertex */
    uint32_t ntri;
};

/* Adds triangle t (already in tris) to the lists. */
static inline void w3dc__v2t_add(struct w3dc__v2t *v2t, uint32_t t)
{
    for (uint32_t k = 1; k < 3; k++) {
        uint32_t v = v2t->tris[3 * (size_t)t + k], corner = 2 * t + k - 1;
        v2t->next[corner] = v2t->head[v];
        v2t->head[v] = corner;
    }
}

/* One triangle around a spoke (f, y) of the focus f, y > f: its third
 * vertex c = tris[3t + k]. */
struct w3dc__spoke {
    uint32_t y, c, t, k;
};

struct w3dc__array;

#define W3DC__CONN_MODELS 5        /* the connectivity's coder models */

struct w3dc__conn {
    uint32_t ncoord, ntri, maxv2t;
    int ascii, order_coded;
    uint32_t *tris;             /* 3 ntri, fan order */
    /* While decoding, a triangle (f, a, b) is listed only for its middle
     * vertex min(a, b) and counted for its top vertex max(a, b) in that
     * vertex's record: at a focus, the listed triangles give the visited
     * list and the spokes (the others have no vertex above the focus), the
     * count completes the conquered count.  Only the front has lists: the
     * vertices made but not yet focused, a small part of a mesh (at most
     * 2,010 of the Stanford dragon's 437,645 vertices), and the triangles
     * listed for them.  Their memory comes from alloc and grows as the
     * front does, up to front_limit bytes. */
    const struct w3dc_sc3dmc_allocator *alloc;
    size_t front_limit;
    struct w3dc__v2t v2t;       /* w3dc__conn_v2t fills head (ncoord), next (2 ntri) */
    uint32_t *cand;             /* 3 ncoord: the vertices' records */
    unsigned cand_mode;         /* set by w3dc__conn_decode: the coord array's */
    /* The coordinate array (q = cand), which follows the section (§3): its
     * decoding waits on no more than each vertex's record, so it runs
     * alongside, each focus's vertex in three steps spread over the
     * focus's work, which its arithmetic decoder then overlaps (the
     * coordinates' symbols depend only on each other). */
    struct w3dc__array *coords;
    struct w3dc__spoke *spokes; /* 2 maxv2t + 2 */
    uint32_t *visited;          /* 2 visited_cap entries (list + scratch) */
    uint32_t visited_cap;       /* >= 2 maxv2t */
    struct w3dc__data_model *models;  /* W3DC__CONN_MODELS */
    const uint8_t *order_block; /* set by w3dc__conn_decode */
};

#define W3DC__FRONT_HEADS 64u      /* first sizes of the front's lists: small, so */
#define W3DC__FRONT_ENTRIES 256u   /* that every real mesh grows them */
#define W3DC__FRONT_BYTES (4 * W3DC__FRONT_HEADS + 8 * W3DC__FRONT_ENTRIES)

/* Decodes the connectivity blocks after the mask and maxV2T fields; in->p
 * ends after the section.  Opens c->coords there and decodes it alongside
 * (its errors come after the connectivity's: the caller's
 * w3dc__array_close returns them), with the candidate records of its
 * prediction mode. */
int w3dc__conn_decode(struct w3dc__conn *c, struct w3dc__in *in, const uint8_t *base,
                      struct w3dc_sc3dmc_error *err);
/* The full vertex -> triangle lists of the decoded triangles into
 * v2t.head (ncoord entries) and v2t.next (2 ntri). */
void w3dc__conn_v2t(struct w3dc__conn *c);
/* Applies the triangle-order block (after the arrays); tmp: 2 ntri. */
int w3dc__conn_order(struct w3dc__conn *c, const uint8_t *base, const uint8_t *end,
                     uint32_t *tmp, struct w3dc_sc3dmc_error *err);
/* Visited list from its n raw entries (vertices > focus of the conquered
 * triangles, repeated): ascending, unique, valence-1 entries first when
 * more than 2 (§6.2 step 2).  tmp: n entries.  Returns the length. */
uint32_t w3dc__visited_list(uint32_t *vis, uint32_t *tmp, uint32_t n);

/* TFAN encoder (SC3DMC.md §7) over triangles without repeated vertices. */
struct w3dc__tfan {
    uint32_t nv, nt, maxv2t, vcount;
    uint32_t *vmap, *inv;       /* original <-> decoded vertex */
    uint32_t *tmap, *tinv;      /* original <-> fan-order triangle */
    int32_t *numfans;           /* nv entries */
    int32_t *degrees, *configs; /* nfans entries */
    int32_t *ops, *ind;
    uint32_t nfans, nops, nind;
    uint32_t large_fans;        /* fans of > 256 vertices besides the focus */
};

/* 0, or -1 when out of memory. */
int w3dc__tfan_encode(struct w3dc__tfan *t, const uint32_t *tris, uint32_t nv, uint32_t nt);
void w3dc__tfan_free(struct w3dc__tfan *t);

/* ---- prediction (SC3DMC.md §8.3) ---------------------------------------- */

/* A candidate key (c, b, a), compared lexicographically: parallelograms
 * (-c-1, max(a,b), min(a,b)), neighbours (w, -1, -1). */
struct w3dc__cand {
    int64_t k0, k1, k2;
};

/* The (up to) 2 smallest candidate keys of vertex v; returns their count. */
unsigned w3dc__candidates(uint32_t v, unsigned mode, const struct w3dc__v2t *v2t,
                          struct w3dc__cand out[2]);
/* Candidate records.  The candidates of vertex v come from the edges (x, y)
 * with x < y < v, and every triangle on such an edge exists when focus x
 * ends (its first vertex is x or below); so the connectivity decoder hands
 * each ending focus's spokes to w3dc__cand_spokes, which merges what they
 * give into the records of the vertices concerned, and the array decoder
 * reads a record instead of searching the mesh.  A record is 3 words (the
 * vertex's own coordinate slot, overwritten once read): 2 entries and their
 * count and kinds, zeroed when the vertex is made; the connectivity decoder
 * keeps a count in the top bits (struct w3dc__conn).
 * Spokes: the n triangles around the spokes of focus f (any order); mode:
 * a prediction mode (PARALLELOGRAM, or neighbours only). */
void w3dc__cand_spokes(uint32_t *records, const uint32_t *tris, uint32_t f,
                       const struct w3dc__spoke *spokes, uint32_t n, unsigned mode);
/* Record meta word, record[2]: bits 0-1 the entry count; for entry i, bit
 * 2 + i set if it is a parallelogram (then record[i] is a triangle tb
 * holding its vertices and bits 4 + 2i the position of c in tb), else
 * record[i] is a neighbour.  Parallelograms come first, as in the candidate
 * list.  Bits 8-31: the triangles with the vertex on top. */
#define W3DC__REC_COUNT 3u
#define W3DC__REC_PARA(i) (4u << (i))
#define W3DC__REC_POS_SHIFT(i) (4u + 2u * (i))
#define W3DC__REC_TOP_SHIFT 8u
#define W3DC__REC_TOP_MAX 0xFFFFFFu /* counts saturate there: maxV2T is below */
static inline unsigned w3dc__cand_record_count(const uint32_t record[3])
{
    return record[2] & W3DC__REC_COUNT;
}
/* The vertices (x, y, z) of candidate i < count of a record, which
 * predicts Q(x) + Q(y) - Q(z): a parallelogram's (a, b, c), a neighbour w
 * as (w, w, w).  Selected by masks: a mispredicted branch here would stall
 * the coordinates' arithmetic decoder, whose symbols do not depend on it. */
static inline void w3dc__cand_record_vertices(const uint32_t record[3], const uint32_t *tris,
                                              unsigned i, uint32_t v[3])
{
    uint32_t e = record[i], para = 0u - !!(record[2] & W3DC__REC_PARA(i));
    uint32_t pos = (record[2] >> W3DC__REC_POS_SHIFT(i)) & 3 & para;
    const uint32_t *t = tris + 3 * (size_t)(e & para);  /* triangle 0 for a neighbour */
    uint32_t after = (0x09u >> 2 * pos) & 3, before = (0x12u >> 2 * pos) & 3;
    v[0] = (t[after] & para) | (e & ~para);
    v[1] = (t[before] & para) | (e & ~para);
    v[2] = (t[pos] & para) | (e & ~para);
}
/* Prediction of candidate c for vertex components q (stride: ints apart). */
void w3dc__predict(const struct w3dc__cand *c, const int32_t *q, size_t stride,
                   unsigned dim, int64_t *pred);

/* ---- attribute arrays (SC3DMC.md §8) ------------------------------------ */

/* An attribute array being decoded (sc3dmc_array.c).  The caller sets the
 * first group and opens it; each vertex then takes w3dc__array_begin and
 * one w3dc__array_value per component, in vertex order; w3dc__array_close
 * ends it.  The steps take the binary coder apart from the array: the
 * caller copies `ac` into a local of its loop, which so stays in
 * registers.  The first error is kept (failed) and ends the steps. */
struct w3dc__array {
    const char *name;
    uint32_t n, dim;        /* dim = coded components (open: 2 for mode-6 normals) */
    size_t stride;          /* int32 elements between vertices in q */
    int32_t *q;             /* out: the quantized values */
    int is_int, is_normal;
    int records;            /* q holds the candidate records (coordinates) */
    const uint32_t *tris;   /* the triangles, for the records */
    const struct w3dc__v2t *v2t;      /* the mesh, for the other arrays' candidates */
    struct w3dc__data_model *models;  /* values, choices, normals' cube faces */
    const uint8_t *base;    /* of the stream, for error offsets */
    struct w3dc_sc3dmc_error *err;

    /* Read by w3dc__array_open: */
    size_t offset;          /* of the array in the stream */
    const uint8_t *next;    /* the stream after it */
    uint32_t mode;          /* its prediction mode byte */
    unsigned cmode;         /* the mode its candidates are gathered for */
    int ascii;
    struct w3dc__ac_dec ac;
    struct w3dc__bit_model b1;
    struct w3dc__data_model *vals, *choice;
    uint32_t M, exp_k;
    struct w3dc__in in, choices;  /* ASCII: the values, the predictor choices */

    int64_t pred[W3DC_SC3DMC_MAX_DIM];  /* of the vertex being decoded */
    int raw;                /* its values are not predicted */
    int failed;
};

/* Each returns 0 or the array's first error (set in err and failed). */
int w3dc__array_open(struct w3dc__array *a, const struct w3dc__in *at);
/* After the last vertex: also moves in past the array. */
int w3dc__array_close(struct w3dc__array *a, struct w3dc__in *in);
/* Opens, decodes every vertex, closes. */
int w3dc__array_decode(struct w3dc__array *a, struct w3dc__in *in);
int w3dc__array_fail(struct w3dc__array *a, int code, uint32_t v, const char *what)
    __attribute__((cold));

/* Vertex v's prediction (§8.3): from its candidates, with the predictor
 * choice when it has two; else from vertex v - 1, or none. */
static inline int w3dc__array_begin(struct w3dc__array *a, struct w3dc__ac_dec *ac, uint32_t v)
{
    const int32_t *q = a->q + v * a->stride;
    const uint32_t *record = (const uint32_t *)q;  /* read before q is written */
    struct w3dc__cand cand[2];
    unsigned nc = a->records ? w3dc__cand_record_count(record)
                             : w3dc__candidates(v, a->cmode, a->v2t, cand);
    a->raw = 0;
    if (nc >= 2) {
        uint32_t p;
        if (a->ascii) {
            if (w3dc__in_u8(&a->choices, &p) != 0)
                return w3dc__array_fail(a, W3DC_SC3DMC_TRUNCATED, v, "predictor choices");
        } else {
            p = w3dc__ac_dec_symbol(ac, a->choice);
        }
        if (p > 1)
            return w3dc__array_fail(a, W3DC_SC3DMC_BAD_VALUE, v, "predictor choice");
        if (a->records) {  /* the coordinates: 3 components */
            uint32_t w[3];
            w3dc__cand_record_vertices(record, a->tris, p, w);
            for (uint32_t i = 0; i < 3; i++)
                a->pred[i] = (int64_t)a->q[3 * (size_t)w[0] + i] + a->q[3 * (size_t)w[1] + i] -
                             a->q[3 * (size_t)w[2] + i];
        } else {
            w3dc__predict(&cand[p], a->q, a->stride, a->dim, a->pred);
        }
    } else if (v > 0 && a->cmode != W3DC_SC3DMC_PRED_NONE) {
        for (uint32_t i = 0; i < a->dim; i++)
            a->pred[i] = q[(ptrdiff_t)i - (ptrdiff_t)a->stride];
    } else {
        a->raw = 1;
    }
    return 0;
}

/* Component i of vertex v, after w3dc__array_begin (§8.1). */
static inline int w3dc__array_value(struct w3dc__array *a, struct w3dc__ac_dec *ac, uint32_t v,
                                    uint32_t i)
{
    uint64_t u;
    int64_t x;
    if (a->ascii) {
        uint32_t t;
        if (w3dc__in_uv(&a->in, &t) != 0)
            return w3dc__array_fail(a, W3DC_SC3DMC_TRUNCATED, v, "value");
        u = t;
    } else {
        int64_t e = w3dc__ac_dec_escaped(ac, a->vals, a->M, a->exp_k, &a->b1);
        if (e < 0)
            return w3dc__array_fail(a, W3DC_SC3DMC_BAD_VALUE, v, "value");
        u = (uint64_t)e;
    }
    x = a->raw ? (int64_t)u : a->pred[i] + w3dc__unzz(u);
    if (x < INT32_MIN || x > INT32_MAX)
        return w3dc__array_fail(a, W3DC_SC3DMC_BAD_VALUE, v, "value outside 32 bits");
    a->q[v * a->stride + i] = (int32_t)x;
    return 0;
}

/* ---- normals (SC3DMC.md §9) --------------------------------------------- */

/* Sum of the cross products of the triangles around v (quantized coords). */
void w3dc__normal_sum(uint32_t v, const struct w3dc__v2t *v2t, const int32_t *qcoord,
                      int64_t n[3]);
/* Geometric predictor: (pa, pb) and cube face of the sum n. */
void w3dc__normal_predictor(const int64_t n[3], float *pa, float *pb, int *face);
/* Cube mapping of a float vector. */
void w3dc__sphere_to_cube(float x, float y, float z, float *a, float *b, int *face);
void w3dc__cube_to_sphere(float a, float b, int face, float out[3]);

/* Dequantisation step (SC3DMC.md §8.2): range / (2^q - 1), 1 if range <= 0. */
float w3dc__idelta(float min, float max, unsigned qbits);

/* The decoders' hot functions start on a 64-byte boundary: their speed
 * depends on how their loops fall in the instruction fetch blocks (by up
 * to 8 % in the bench when a link moved them by 48 bytes), so this makes
 * it the same wherever the linker puts them. */
#define W3DC__HOT __attribute__((aligned(64)))

/* Vertices per call of the decoders' per-vertex loops.  A WebAssembly
 * engine swaps a function's baseline code for its optimised code only on
 * a later call (V8 has no on-stack replacement for WebAssembly): a loop
 * over the whole mesh in one call would run a first decode in the
 * baseline tier throughout (bench/wasm.sh, docs/HACKING.md). */
#define W3DC__VERTICES_PER_CALL 1024u

/* Sets err (if any) and returns code.  Cold: the paths to it leave the
 * decoders' inner loops. */
int w3dc__fail(struct w3dc_sc3dmc_error *err, int code, size_t offset, uint32_t item,
               const char *fmt, ...) __attribute__((format(printf, 5, 6), cold));

#endif

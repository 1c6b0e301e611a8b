/* The FastAC arithmetic coder of SC3DMC (A. Said), its adaptive models,
 * Exp-Golomb and escape coding: SC3DMC.md §5.  All state is 32-bit
 * unsigned; the constants below are the ones of §5.1. */
#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "sc3dmc_internal.h"

#define AC_MIN_LEN W3DC__AC_MIN_LEN
#define AC_MAX_LEN W3DC__AC_MAX_LEN
#define BM_SHIFT W3DC__BM_SHIFT
#define BM_MAX (1u << BM_SHIFT)
#define DM_SHIFT W3DC__DM_SHIFT
#define DM_MAX (1u << DM_SHIFT)
/* Lookup entries per symbol: enough that a slot rarely holds a symbol
 * boundary, so the search after the lookup rarely runs. */
#define TABLE_PER_SYMBOL 4u
/* The block of lookup slots a table rebuild writes at once (vector stores). */
typedef uint16_t slot_block __attribute__((vector_size(2 * W3DC__DM_TABLE_BLOCK)));

/* ---- models ------------------------------------------------------------- */

void w3dc__bit_model_init(struct w3dc__bit_model *m)
{
    m->c0 = 1;
    m->n = 2;
    m->p0 = BM_MAX / 2;
    m->cycle = m->left = 4;
}

void w3dc__bit_model_update(struct w3dc__bit_model *m)
{
    m->n += m->cycle;
    if (m->n > BM_MAX) {
        m->n = (m->n + 1) >> 1;
        m->c0 = (m->c0 + 1) >> 1;
        if (m->c0 == m->n)
            m->n++;
    }
    m->p0 = (m->c0 * (0x80000000u / m->n)) >> (31 - BM_SHIFT);
    m->cycle = (5 * m->cycle) >> 2;
    if (m->cycle > 64)
        m->cycle = 64;
    m->left = m->cycle;
}

void w3dc__data_model_update(struct w3dc__data_model *m)
{
    uint32_t scale, sum = 0, max_cycle = (m->nsym + 6) << 3;
    m->total += m->cycle;
    if (m->total > DM_MAX) {
        m->total = 0;
        for (uint32_t k = 0; k < m->nsym; k++)
            m->total += (m->count[k] = (m->count[k] + 1) >> 1);
    }
    scale = 0x80000000u / m->total;
    for (uint32_t k = 0; k < m->nsym; k++) {
        m->dist[k] = (scale * sum) >> (31 - DM_SHIFT);
        sum += m->count[k];
    }
    if (m->table_size) {
        /* table[t] = largest symbol s with dist[s] <= t << table_shift.
         * Symbol k owns the slots from its first, the first that starts at
         * or above dist[k], to the next symbol's.  It writes whole blocks
         * from its first slot, at least one (the next symbols overwrite
         * what is not its own): no branch on the distribution but for the
         * symbols that own more than a block. */
        uint32_t round = (1u << m->table_shift) - 1, end = m->table_size + 2;
        for (uint32_t k = 0, first = 0; k < m->nsym; k++) {
            uint32_t next = k + 1 < m->nsym ? (m->dist[k + 1] + round) >> m->table_shift : end;
            slot_block block = (slot_block){0} + (uint16_t)k;
            uint32_t t = first;
            do {
                memcpy(m->table + t, &block, sizeof block);
                t += W3DC__DM_TABLE_BLOCK;
            } while (t < next);
            first = next;
        }
    }
    m->cycle = (5 * m->cycle) >> 2;
    if (m->cycle > max_cycle)
        m->cycle = max_cycle;
    m->left = m->cycle;
}

void w3dc__data_model_init(struct w3dc__data_model *m, uint32_t nsym, int lookup)
{
    assert(nsym >= 2 && nsym <= W3DC__DM_MAX_SYMBOLS);
    m->nsym = nsym;
    m->table_size = 0;
    m->table_shift = 0;
    if (lookup && nsym > W3DC__DM_SMALL) {
        /* The lookup accelerates decoding only; it does not change the
         * symbols (any exact search finds the same one, §5.1). */
        uint32_t bits = 3;
        while (bits < W3DC__DM_TABLE_BITS && (1u << bits) < TABLE_PER_SYMBOL * nsym)
            bits++;
        m->table_size = 1u << bits;
        m->table_shift = DM_SHIFT - bits;
    }
    for (uint32_t k = 0; k < nsym; k++)
        m->count[k] = 1;
    m->dist[nsym] = UINT32_MAX;
    m->total = 0;
    m->cycle = nsym;
    w3dc__data_model_update(m);
    m->cycle = m->left = (nsym + 6) >> 1;
}

/* ---- encoder ------------------------------------------------------------ */

int w3dc__buf_reserve(struct w3dc__buf *b, size_t extra)
{
    size_t cap;
    uint8_t *p;
    if (b->failed)
        return -1;
    if (b->cap - b->size >= extra)
        return 0;
    cap = b->cap ? b->cap : 4096;
    while (cap - b->size < extra) {
        if (cap > SIZE_MAX / 2)
            goto fail;
        cap *= 2;
    }
    p = realloc(b->data, cap);
    if (!p)
        goto fail;
    b->data = p;
    b->cap = cap;
    return 0;
fail:
    b->failed = 1;
    return -1;
}

void w3dc__buf_byte(struct w3dc__buf *b, uint8_t byte)
{
    if (w3dc__buf_reserve(b, 1) == 0)
        b->data[b->size++] = byte;
}

void w3dc__ac_enc_init(struct w3dc__ac_enc *e, struct w3dc__buf *out)
{
    e->out = out;
    e->start = out->size;
    e->base = 0;
    e->length = AC_MAX_LEN;
}

/* base + x overflowed: add one to the bytes already written. */
static void enc_carry(struct w3dc__ac_enc *e)
{
    size_t i = e->out->size;
    if (e->out->failed)
        return;
    /* The code value stays below 1, so the carry stops inside this block. */
    while (i > e->start && e->out->data[i - 1] == 0xFF)
        e->out->data[--i] = 0;
    assert(i > e->start);
    e->out->data[i - 1]++;
}

static inline void enc_add(struct w3dc__ac_enc *e, uint32_t x)
{
    uint32_t prev = e->base;
    e->base += x;
    if (e->base < prev)
        enc_carry(e);
}

static inline void enc_renorm(struct w3dc__ac_enc *e)
{
    do {
        w3dc__buf_byte(e->out, (uint8_t)(e->base >> 24));
        e->base <<= 8;
        e->length <<= 8;
    } while (e->length < AC_MIN_LEN);
}

static void enc_bit_p0(struct w3dc__ac_enc *e, unsigned bit, uint32_t p0)
{
    uint32_t x = p0 * (e->length >> BM_SHIFT);
    if (bit) {
        enc_add(e, x);
        e->length -= x;
    } else {
        e->length = x;
    }
    if (e->length < AC_MIN_LEN)
        enc_renorm(e);
}

void w3dc__ac_enc_bit_static(struct w3dc__ac_enc *e, unsigned bit)
{
    enc_bit_p0(e, bit, BM_MAX / 2);
}

void w3dc__ac_enc_bit(struct w3dc__ac_enc *e, unsigned bit, struct w3dc__bit_model *m)
{
    enc_bit_p0(e, bit, m->p0);
    if (!bit)
        m->c0++;
    if (--m->left == 0)
        w3dc__bit_model_update(m);
}

void w3dc__ac_enc_symbol(struct w3dc__ac_enc *e, uint32_t s, struct w3dc__data_model *m)
{
    uint32_t L = e->length >> DM_SHIFT, x = m->dist[s] * L;
    assert(s < m->nsym);
    enc_add(e, x);
    if (s == m->nsym - 1)
        e->length -= x;
    else
        e->length = m->dist[s + 1] * L - x;
    if (e->length < AC_MIN_LEN)
        enc_renorm(e);
    w3dc__data_model_count(m, s);
}

void w3dc__ac_enc_expgolomb(struct w3dc__ac_enc *e, uint32_t v, uint32_t k,
                            struct w3dc__bit_model *b1)
{
    uint64_t u = v;
    while (u >= ((uint64_t)1 << k)) {
        w3dc__ac_enc_bit(e, 1, b1);
        u -= (uint64_t)1 << k;
        k++;
    }
    w3dc__ac_enc_bit(e, 0, b1);
    while (k > 0)
        w3dc__ac_enc_bit_static(e, (unsigned)(u >> --k) & 1);
}

void w3dc__ac_enc_escaped(struct w3dc__ac_enc *e, uint32_t u, struct w3dc__data_model *m,
                          uint32_t M, struct w3dc__bit_model *b1)
{
    if (u < M) {
        w3dc__ac_enc_symbol(e, u, m);
    } else {
        w3dc__ac_enc_symbol(e, M, m);
        w3dc__ac_enc_expgolomb(e, u - M, 0, b1);
    }
}

void w3dc__ac_enc_finish(struct w3dc__ac_enc *e)
{
    if (e->length > 2 * AC_MIN_LEN) {
        enc_add(e, AC_MIN_LEN);
        e->length = AC_MIN_LEN >> 1;
    } else {
        enc_add(e, AC_MIN_LEN >> 1);
        e->length = AC_MIN_LEN >> 9;
    }
    enc_renorm(e);
}

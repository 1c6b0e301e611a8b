/* BBA stream codec, W3DC-BBA v1 (BBA.md §5): see bba.h for the contract.
 * The encoder of sampled animations is bba_anim.c. */
#include "bba.h"
#include "bba_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const messages[] = {
#define W3DC_BBA__MSG(name, msg) msg,
    W3DC_BBA_RESULTS(W3DC_BBA__MSG)
#undef W3DC_BBA__MSG
};

const char *w3dc_bba_strerror(int result)
{
    if (result < 0 || result >= W3DC_BBA_RESULT_COUNT)
        return "unknown result";
    return messages[result];
}

/* ------------------------------------------------------------ components */

enum w3dc_bba_class w3dc_bba_component_class(enum w3dc_bba_component c)
{
    return (enum w3dc_bba_class)w3dc__bba_component_class[c];
}


/* b = max(1, ceil(log2(numBones))) (§5.3). */
static unsigned index_bits(unsigned num_bones)
{
    unsigned b = 1;
    while ((1u << b) < num_bones)
        b++;
    return b;
}

/* ------------------------------------------------------------ quantisers */

static void axis_range(const struct w3dc_bba_quant *q, unsigned c, int axis,
                       double *lo, double *hi)
{
    if (c == W3DC_BBA_CLASS_SOA) {
        *lo = -1.0, *hi = 1.0;
    } else {
        *lo = q->min[c][axis], *hi = q->max[c][axis];
    }
}

/* §5.3: linear q = clamp(floor((v - min)/step + 0.5), 0, 2^n - 1) with
 * step = (max - min)/(2^n - 1); periodic q = floor(wrap(v + pi)/step + 0.5)
 * mod 2^n with step = 2pi/2^n.  Binary64, in the order written (§5.1). */
uint32_t w3dc_bba_quantize(const struct w3dc_bba_quant *q,
                           enum w3dc_bba_class c, int axis, double v)
{
    unsigned n = q->nbits[c];
    double lo, hi, x;
    uint32_t top;
    if (w3dc__bba_periodic(c)) {
        uint32_t count = 1u << n;
        double w = fmod(v + W3DC__BBA_PI, 2 * W3DC__BBA_PI);
        if (w < 0)
            w += 2 * W3DC__BBA_PI;
        x = floor(w / (2 * W3DC__BBA_PI / count) + 0.5);
        return (uint32_t)x % count;
    }
    axis_range(q, c, axis, &lo, &hi);
    if (hi <= lo)
        return 0;
    top = (1u << n) - 1;
    x = floor((v - lo) / ((hi - lo) / top) + 0.5);
    if (!(x > 0))  /* also NaN: callers pass finite values, stay defined */
        return 0;
    return x >= top ? top : (uint32_t)x;
}

double w3dc_bba_dequantize(const struct w3dc_bba_quant *q,
                           enum w3dc_bba_class c, int axis, uint32_t index)
{
    unsigned n = q->nbits[c];
    double lo, hi;
    if (w3dc__bba_periodic(c))
        return -W3DC__BBA_PI + index * (2 * W3DC__BBA_PI / (1u << n));
    axis_range(q, c, axis, &lo, &hi);
    if (hi <= lo)
        return lo;
    return lo + index * ((hi - lo) / ((1u << n) - 1));
}

/* ------------------------------------------------------------ bytes, bits */

static uint32_t be16(const unsigned char *p)
{
    return (uint32_t)p[0] << 8 | p[1];
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static float bef32(const unsigned char *p)
{
    uint32_t u = be32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* MSB-first bit reader over [0, end) bits of p; past the end it reads zeros
 * (what the arithmetic decoder wants, §5.3) and notes the overrun (what the
 * bone list must not do). */
struct bit_reader {
    const unsigned char *p;
    size_t pos, end;
    int overrun;
};

static uint32_t bits_get(struct bit_reader *b, unsigned n)
{
    uint32_t v = 0;
    while (n--) {
        unsigned bit = 0;
        if (b->pos < b->end)
            bit = (b->p[b->pos >> 3] >> (7 - (b->pos & 7))) & 1u;
        else
            b->overrun = 1;
        b->pos++;
        v = v << 1 | bit;
    }
    return v;
}

void w3dc_bba_buffer_free(struct w3dc_bba_buffer *buf)
{
    free(buf->data);
    buf->data = NULL;
    buf->size = buf->capacity = 0;
}

static int buffer_reserve(struct w3dc_bba_buffer *buf, size_t extra)
{
    size_t cap = buf->capacity ? buf->capacity : 256;
    unsigned char *p;
    if (extra > SIZE_MAX - buf->size)
        return -1;
    if (buf->size + extra <= buf->capacity)
        return 0;
    while (cap < buf->size + extra) {
        if (cap > SIZE_MAX / 2)
            return -1;
        cap *= 2;
    }
    p = realloc(buf->data, cap);
    if (!p)
        return -1;
    buf->data = p;
    buf->capacity = cap;
    return 0;
}

/* MSB-first bit writer appending to a buffer; `failed` after an allocation
 * failure (later writes are dropped). */
struct bit_writer {
    struct w3dc_bba_buffer *buf;
    unsigned acc, n;
    int failed;
};

static void bits_put(struct bit_writer *w, uint32_t v, unsigned n)
{
    while (n--) {
        w->acc = w->acc << 1 | ((v >> n) & 1u);
        if (++w->n == 8) {
            if (!w->failed && buffer_reserve(w->buf, 1) == 0)
                w->buf->data[w->buf->size++] = (unsigned char)w->acc;
            else
                w->failed = 1;
            w->acc = w->n = 0;
        }
    }
}

static void bits_align(struct bit_writer *w)
{
    if (w->n)
        bits_put(w, 0, 8 - w->n);
}

static int put_bytes(struct w3dc_bba_buffer *buf, const void *p, size_t n)
{
    if (buffer_reserve(buf, n) != 0)
        return -1;
    memcpy(buf->data + buf->size, p, n);
    buf->size += n;
    return 0;
}

static void put_be16(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 8), p[1] = (unsigned char)v;
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24), p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8), p[3] = (unsigned char)v;
}

static void put_bef32(unsigned char *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put_be32(p, u);
}

/* ------------------------------------------------------ arithmetic coder */

/* BBA.md §5.5: 16-bit registers, adaptive models with +1 updates halved at
 * MAXF, no marker bits, explicit flush. */
enum { AC_TOP = 65535, AC_Q1 = 16384, AC_HALF = 32768, AC_Q3 = 49152,
       AC_MAXF = 16383, CLASS_SYMBOLS = 25 };

/* Equiprobable bit: cum = {2, 1, 0}, never updated. */
static const uint16_t bypass_cum[3] = {2, 1, 0};

static void model_reset(struct w3dc_bba_model *m)
{
    for (unsigned i = 0; i < CLASS_SYMBOLS; i++)
        m->freq[i] = 1;
    for (unsigned i = 0; i <= CLASS_SYMBOLS; i++)
        m->cum[i] = (uint16_t)(CLASS_SYMBOLS - i);
}

static void model_update(struct w3dc_bba_model *m, unsigned s)
{
    if (m->cum[0] == AC_MAXF) {
        unsigned acc = 0;
        for (unsigned i = CLASS_SYMBOLS; i-- > 0;) {
            m->freq[i] = (uint16_t)((m->freq[i] + 1) >> 1);
            acc += m->freq[i];
            m->cum[i] = (uint16_t)acc;
        }
        m->cum[CLASS_SYMBOLS] = 0;
    }
    m->freq[s]++;
    for (unsigned i = 0; i <= s; i++)
        m->cum[i]++;
}

struct ac_decoder {
    struct bit_reader *in;
    uint32_t low, high, value;
};

static void ac_decoder_init(struct ac_decoder *d, struct bit_reader *in)
{
    d->in = in;
    d->low = 0;
    d->high = AC_TOP;
    d->value = bits_get(in, 16);
}

/* The symbol of [cum[s+1], cum[s]) containing the value.  low <= value <=
 * high holds whatever the input bits, so cnt < cum[0] and s < nsym. */
static unsigned ac_decode(struct ac_decoder *d, const uint16_t *cum, unsigned nsym)
{
    uint32_t range = d->high - d->low + 1;
    uint32_t cnt = ((d->value - d->low + 1) * cum[0] - 1) / range;
    unsigned s = 0;
    while (s + 1 < nsym && cum[s + 1] > cnt)
        s++;
    d->high = d->low + range * cum[s] / cum[0] - 1;
    d->low = d->low + range * cum[s + 1] / cum[0];
    for (;;) {
        if (d->high < AC_HALF) {
            /* nothing to subtract */
        } else if (d->low >= AC_HALF) {
            d->value -= AC_HALF, d->low -= AC_HALF, d->high -= AC_HALF;
        } else if (d->low >= AC_Q1 && d->high < AC_Q3) {
            d->value -= AC_Q1, d->low -= AC_Q1, d->high -= AC_Q1;
        } else {
            break;
        }
        d->low = 2 * d->low;
        d->high = 2 * d->high + 1;
        d->value = 2 * d->value + bits_get(d->in, 1);
    }
    return s;
}

static uint32_t ac_decode_bits(struct ac_decoder *d, unsigned n)
{
    uint32_t v = 0;
    while (n--)
        v = v << 1 | ac_decode(d, bypass_cum, 2);
    return v;
}

struct ac_encoder {
    struct bit_writer *out;
    uint32_t low, high, pending;
};

static void ac_encoder_init(struct ac_encoder *e, struct bit_writer *out)
{
    e->out = out;
    e->low = 0;
    e->high = AC_TOP;
    e->pending = 0;
}

static void ac_emit(struct ac_encoder *e, unsigned bit)
{
    bits_put(e->out, bit, 1);
    for (; e->pending; e->pending--)
        bits_put(e->out, !bit, 1);
}

static void ac_encode(struct ac_encoder *e, const uint16_t *cum, unsigned s)
{
    uint32_t range = e->high - e->low + 1;
    e->high = e->low + range * cum[s] / cum[0] - 1;
    e->low = e->low + range * cum[s + 1] / cum[0];
    for (;;) {
        if (e->high < AC_HALF) {
            ac_emit(e, 0);
        } else if (e->low >= AC_HALF) {
            ac_emit(e, 1);
            e->low -= AC_HALF, e->high -= AC_HALF;
        } else if (e->low >= AC_Q1 && e->high < AC_Q3) {
            e->pending++;
            e->low -= AC_Q1, e->high -= AC_Q1;
        } else {
            break;
        }
        e->low = 2 * e->low;
        e->high = 2 * e->high + 1;
    }
}

static void ac_encode_bits(struct ac_encoder *e, uint32_t v, unsigned n)
{
    while (n--)
        ac_encode(e, bypass_cum, (v >> n) & 1u);
}

static void ac_flush(struct ac_encoder *e)
{
    e->pending++;
    ac_emit(e, e->low < AC_Q1 ? 0 : 1);
}

/* ------------------------------------------------------------------ header */

static const struct w3dc_bba_limits default_limits = W3DC_BBA_LIMITS_DEFAULT;

static size_t header_size(unsigned coding_mode, unsigned num_bones)
{
    /* 22 + 3 * numBones, plus 78 in mode 1 (§5.2) */
    return 22 + 3 * (size_t)num_bones + (coding_mode == W3DC_BBA_CODED ? 78 : 0);
}

/* The header checks shared by the decoder and the encoder (§5.7), in two
 * parts: the fixed fields, checked before the decoder waits for the bone
 * table, and the bone table and quantisers. */
static int check_fixed(const struct w3dc_bba_header *h,
                       const struct w3dc_bba_limits *limits)
{
    if (h->coding_mode > W3DC_BBA_CODED)
        return W3DC_BBA_BAD_CODING_MODE;
    if (h->fps_num == 0 || h->fps_den == 0)
        return W3DC_BBA_BAD_FRAME_RATE;
    if (h->num_bones == 0)
        return W3DC_BBA_NO_BONES;
    if (h->num_bones > W3DC_BBA_MAX_BONES)
        return W3DC_BBA_TOO_MANY_BONES;
    if (h->num_bones > limits->max_bones)
        return W3DC_BBA_OVER_BONE_LIMIT;
    if (h->num_output_frames > limits->max_output_frames)
        return W3DC_BBA_OVER_FRAME_LIMIT;
    return W3DC_BBA_OK;
}

static int check_table(const struct w3dc_bba_header *h)
{
    uint32_t ids[(W3DC_BBA_MAX_BONE_ID + 1) / 32] = {0};
    for (unsigned i = 0; i < h->num_bones; i++) {
        unsigned id = h->bones[i].id;
        if (id > W3DC_BBA_MAX_BONE_ID)
            return W3DC_BBA_BONE_ID_RANGE;
        if (ids[id / 32] >> (id % 32) & 1u)
            return W3DC_BBA_DUPLICATE_BONE_ID;
        ids[id / 32] |= 1u << (id % 32);
        if (h->bones[i].rotation_order >= W3DC_BBA_NUM_ORDERS)
            return W3DC_BBA_ROTATION_ORDER;
    }
    if (h->coding_mode != W3DC_BBA_CODED)
        return W3DC_BBA_OK;
    for (unsigned c = 0; c < W3DC_BBA_NUM_CLASSES; c++) {
        if (h->quant.nbits[c] > W3DC_BBA_MAX_NBITS)
            return W3DC_BBA_NBITS_RANGE;
        for (int a = 0; w3dc__bba_has_range(c) && a < 3; a++)
            if (!isfinite(h->quant.min[c][a]) || !isfinite(h->quant.max[c][a]))
                return W3DC_BBA_NOT_FINITE;
    }
    return W3DC_BBA_OK;
}

int w3dc_bba_probe(const void *data, size_t size,
                   const struct w3dc_bba_limits *limits,
                   struct w3dc_bba_header *h)
{
    static const unsigned char magic[4] = {'B', 'B', 'A', '1'};
    const unsigned char *p = data;
    size_t need;
    int r;
    if (!limits)
        limits = &default_limits;
    if (size == 0)
        return W3DC_BBA_NEED_MORE;
    if (memcmp(p, magic, size < 4 ? size : 4) != 0)
        return W3DC_BBA_BAD_MAGIC;
    if (size < 22)
        return W3DC_BBA_NEED_MORE;
    if (p[4] != 1)
        return W3DC_BBA_BAD_VERSION;
    memset(h, 0, sizeof *h);
    h->coding_mode = p[5];
    h->flags = (uint16_t)be16(p + 6);
    h->fps_num = be32(p + 8);
    h->fps_den = be32(p + 12);
    h->num_output_frames = be32(p + 16);
    h->num_bones = (uint16_t)be16(p + 20);
    r = check_fixed(h, limits);
    if (r != W3DC_BBA_OK)
        return r;
    need = header_size(h->coding_mode, h->num_bones);
    if (size < need)
        return W3DC_BBA_NEED_MORE;
    p += 22;
    for (unsigned i = 0; i < h->num_bones; i++, p += 3) {
        h->bones[i].id = (uint16_t)be16(p);
        h->bones[i].rotation_order = p[2];
    }
    for (unsigned c = 0; h->coding_mode == W3DC_BBA_CODED && c < W3DC_BBA_NUM_CLASSES; c++) {
        h->quant.nbits[c] = *p++;
        for (int a = 0; w3dc__bba_has_range(c) && a < 3; a++, p += 4)
            h->quant.min[c][a] = bef32(p);
        for (int a = 0; w3dc__bba_has_range(c) && a < 3; a++, p += 4)
            h->quant.max[c][a] = bef32(p);
    }
    r = check_table(h);
    if (r == W3DC_BBA_OK)
        h->size = need;
    return r;
}

/* ------------------------------------------------------------------ decoder */

static void state_reset(struct w3dc_bba_decoder *d)
{
    memset(d->has_ref, 0, d->header.num_bones * sizeof *d->has_ref);
    for (unsigned c = 0; c < W3DC_BBA_NUM_CLASSES; c++)
        model_reset(&d->models[c]);
}

/* Allocates the per-bone state of a checked header. */
static int state_init(struct w3dc_bba_decoder *d, const struct w3dc_bba_header *h,
                      const struct w3dc_bba_limits *limits)
{
    size_t nb = h->num_bones;
    memset(d, 0, sizeof *d);
    d->header = *h;
    d->limits = *limits;
    d->qref = malloc(nb * W3DC_BBA_NUM_COMPONENTS * sizeof *d->qref);
    d->has_ref = malloc(nb * sizeof *d->has_ref);
    d->seen = calloc(nb, sizeof *d->seen);
    d->updates = malloc(nb * sizeof *d->updates);
    if (!d->qref || !d->has_ref || !d->seen || !d->updates) {
        w3dc_bba_decoder_free(d);
        return W3DC_BBA_NO_MEMORY;
    }
    state_reset(d);
    return W3DC_BBA_OK;
}

void w3dc_bba_decoder_free(struct w3dc_bba_decoder *d)
{
    free(d->qref);
    free(d->has_ref);
    free(d->seen);
    free(d->updates);
    d->qref = NULL;
    d->has_ref = NULL;
    d->seen = NULL;
    d->updates = NULL;
}

int w3dc_bba_decoder_init(struct w3dc_bba_decoder *dec, const void *data,
                          size_t size, const struct w3dc_bba_limits *limits,
                          size_t *consumed)
{
    struct w3dc_bba_header h;
    int r;
    if (!limits)
        limits = &default_limits;
    memset(dec, 0, sizeof *dec);
    r = w3dc_bba_probe(data, size, limits, &h);
    if (r != W3DC_BBA_OK)
        return r;
    r = state_init(dec, &h, limits);
    if (r == W3DC_BBA_OK)
        *consumed = h.size;
    return r;
}

/* Frame checks common to decoder and encoder, before any value is coded. */
static int check_frame_start(const struct w3dc_bba_decoder *d, unsigned type,
                             unsigned key_frame_index, unsigned num_updates)
{
    if (type == W3DC_BBA_FRAME_P && d->frames == 0)
        return W3DC_BBA_FIRST_NOT_INTRA;
    if (num_updates > d->header.num_bones)
        return W3DC_BBA_TOO_MANY_UPDATES;
    if ((uint64_t)d->output_frames + key_frame_index + 1 > d->limits.max_output_frames)
        return W3DC_BBA_OVER_FRAME_LIMIT;
    return W3DC_BBA_OK;
}

/* One listed bone: index range, duplicates (seen[] holds the number of the
 * frame that last listed the bone), and, in mode 1, enabled classes. */
static int check_update(struct w3dc_bba_decoder *d, unsigned bone, uint16_t mask)
{
    uint32_t stamp = d->frames + 1;
    if (bone >= d->header.num_bones)
        return W3DC_BBA_BONE_INDEX_RANGE;
    if (d->seen[bone] == stamp)
        return W3DC_BBA_DUPLICATE_BONE_INDEX;
    d->seen[bone] = stamp;
    if (d->header.coding_mode == W3DC_BBA_CODED)
        for (unsigned c = 0; c < W3DC_BBA_NUM_CLASSES; c++)
            if (d->header.quant.nbits[c] == 0 && (mask & w3dc__bba_class_mask[c]))
                return W3DC_BBA_DISABLED_CLASS;
    return W3DC_BBA_OK;
}

static uint16_t read_mask(struct bit_reader *b)
{
    unsigned groups = bits_get(b, 5);
    uint16_t mask = 0;
    for (unsigned g = 0; g < 5; g++)
        if (groups >> (4 - g) & 1u)
            for (unsigned c = w3dc__bba_group_first[g]; c < w3dc__bba_group_first[g + 1]; c++)
                if (bits_get(b, 1))
                    mask |= (uint16_t)(1u << c);
    return mask;
}

static void write_mask(struct bit_writer *w, uint16_t mask)
{
    for (unsigned g = 0; g < 5; g++) {
        uint16_t gm = 0;
        for (unsigned c = w3dc__bba_group_first[g]; c < w3dc__bba_group_first[g + 1]; c++)
            gm |= (uint16_t)(1u << c);
        bits_put(w, (mask & gm) != 0, 1);
    }
    for (unsigned g = 0; g < 5; g++) {
        unsigned any = 0;
        for (unsigned c = w3dc__bba_group_first[g]; c < w3dc__bba_group_first[g + 1]; c++)
            any |= mask >> c & 1u;
        for (unsigned c = w3dc__bba_group_first[g]; any && c < w3dc__bba_group_first[g + 1]; c++)
            bits_put(w, mask >> c & 1u, 1);
    }
}

/* Mode 1 values of one frame (§5.3). */
static int decode_coded_values(struct w3dc_bba_decoder *d, unsigned type,
                               struct bit_reader *in, struct w3dc_bba_frame *f)
{
    const struct w3dc_bba_quant *q = &d->header.quant;
    struct ac_decoder ac;
    ac_decoder_init(&ac, in);
    for (unsigned k = 0; k < f->num_updates; k++) {
        struct w3dc_bba_update *u = &f->updates[k];
        for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++) {
            unsigned cls = w3dc__bba_component_class[c], n = q->nbits[cls];
            int32_t *ref = &d->qref[(size_t)u->bone * W3DC_BBA_NUM_COMPONENTS + c];
            int32_t value;
            if (!(u->mask >> c & 1u))
                continue;
            if (type == W3DC_BBA_FRAME_I || !(d->has_ref[u->bone] >> c & 1u)) {
                value = (int32_t)ac_decode_bits(&ac, n);
            } else {
                unsigned mag = ac_decode(&ac, d->models[cls].cum, CLASS_SYMBOLS);
                int32_t r = 0;
                model_update(&d->models[cls], mag);
                if (mag) {
                    unsigned neg = ac_decode_bits(&ac, 1);
                    r = (int32_t)((1u << (mag - 1)) + ac_decode_bits(&ac, mag - 1));
                    if (neg)
                        r = -r;
                }
                value = *ref + r;
                if (w3dc__bba_periodic(cls)) {
                    int32_t count = (int32_t)1 << n;
                    value = ((value % count) + count) % count;
                } else if (value < 0 || value >= (int32_t)1 << n) {
                    return W3DC_BBA_RESIDUAL;
                }
            }
            *ref = value;
            d->has_ref[u->bone] |= (uint16_t)(1u << c);
            u->value[c] = w3dc_bba_dequantize(q, (enum w3dc_bba_class)cls,
                                              w3dc__bba_component_axis[c], (uint32_t)value);
        }
    }
    return W3DC_BBA_OK;
}

/* Frame body (after frameSize): p[0, size). */
static int decode_frame_body(struct w3dc_bba_decoder *d, const unsigned char *p,
                             size_t size, struct w3dc_bba_frame *f)
{
    struct bit_reader in = {p, 40, size * 8, 0};
    unsigned type, ib = index_bits(d->header.num_bones);
    size_t nvalues = 0, start;
    int r;
    if (size < 5)
        return W3DC_BBA_FRAME_SIZE;
    type = p[0];
    f->type = (uint8_t)type;
    f->key_frame_index = (uint16_t)be16(p + 1);
    f->num_updates = (uint16_t)be16(p + 3);
    f->updates = d->updates;
    f->skipped = type > W3DC_BBA_FRAME_P;
    if (f->skipped) {
        f->num_updates = 0;  /* reserved type: skipped by its size (§5.7) */
        return W3DC_BBA_OK;
    }
    r = check_frame_start(d, type, f->key_frame_index, f->num_updates);
    if (r != W3DC_BBA_OK)
        return r;
    for (unsigned k = 0; k < f->num_updates; k++) {
        struct w3dc_bba_update *u = &f->updates[k];
        u->bone = (uint16_t)bits_get(&in, ib);
        u->mask = read_mask(&in);
        if (in.overrun)
            return W3DC_BBA_FRAME_SIZE;
        r = check_update(d, u->bone, u->mask);
        if (r != W3DC_BBA_OK)
            return r;
        nvalues += w3dc__bba_popcount16(u->mask);
    }
    start = (in.pos + 7) / 8;
    if (d->header.coding_mode == W3DC_BBA_RAW) {
        /* frameSize = 5 + ceil(B/8) + 4 nvalues exactly (§5.7) */
        const unsigned char *v = p + start;
        if (size != start + 4 * nvalues)
            return W3DC_BBA_FRAME_SIZE;
        for (unsigned k = 0; k < f->num_updates; k++)
            for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++)
                if (f->updates[k].mask >> c & 1u) {
                    float x = bef32(v);
                    v += 4;
                    if (!isfinite(x))
                        return W3DC_BBA_NOT_FINITE;
                    f->updates[k].value[c] = x;
                }
    } else {
        struct bit_reader values = {p, start * 8, size * 8, 0};
        if (type == W3DC_BBA_FRAME_I)
            state_reset(d);
        r = decode_coded_values(d, type, &values, f);
        if (r != W3DC_BBA_OK)
            return r;
    }
    d->frames++;
    d->output_frames += f->key_frame_index + 1u;
    return W3DC_BBA_OK;
}

int w3dc_bba_decode_frame(struct w3dc_bba_decoder *dec, const void *data,
                          size_t size, size_t *consumed,
                          struct w3dc_bba_frame *frame)
{
    const unsigned char *p = data;
    uint32_t frame_size;
    int r;
    if (dec->failed || !dec->qref)
        return W3DC_BBA_BAD_ARGUMENT;
    if (size < 4)
        return W3DC_BBA_NEED_MORE;
    frame_size = be32(p);
    if (frame_size > dec->limits.max_frame_bytes) {
        dec->failed = 1;
        return W3DC_BBA_OVER_BYTE_LIMIT;
    }
    if (size - 4 < frame_size)
        return W3DC_BBA_NEED_MORE;
    r = decode_frame_body(dec, p + 4, frame_size, frame);
    if (r != W3DC_BBA_OK) {
        dec->failed = 1;
        return r;
    }
    *consumed = 4 + (size_t)frame_size;
    return W3DC_BBA_OK;
}

int w3dc_bba_decoder_finish(const struct w3dc_bba_decoder *dec)
{
    if (dec->frames == 0)
        return W3DC_BBA_NO_FRAMES;
    if (dec->header.num_output_frames != 0 &&
        dec->header.num_output_frames != dec->output_frames)
        return W3DC_BBA_OUTPUT_FRAMES;
    return W3DC_BBA_OK;
}

int w3dc_bba_validate(const void *data, size_t size,
                      const struct w3dc_bba_limits *limits, uint32_t *frames)
{
    const unsigned char *p = data;
    struct w3dc_bba_decoder dec;
    struct w3dc_bba_frame f;
    size_t pos, used;
    int r = w3dc_bba_decoder_init(&dec, p, size, limits, &pos);
    if (r != W3DC_BBA_OK)
        return r == W3DC_BBA_NEED_MORE ? W3DC_BBA_TRUNCATED : r;
    while (pos < size) {
        r = w3dc_bba_decode_frame(&dec, p + pos, size - pos, &used, &f);
        if (r != W3DC_BBA_OK)
            break;
        pos += used;
    }
    if (r == W3DC_BBA_OK)
        r = w3dc_bba_decoder_finish(&dec);
    else if (r == W3DC_BBA_NEED_MORE)
        r = W3DC_BBA_TRUNCATED;
    if (frames)
        *frames = dec.frames;
    w3dc_bba_decoder_free(&dec);
    return r;
}

/* ------------------------------------------------------------------ encoder */

int w3dc_bba_encoder_init(struct w3dc_bba_encoder *enc,
                          const struct w3dc_bba_header *header,
                          struct w3dc_bba_buffer *out)
{
    struct w3dc_bba_header h = *header;
    unsigned char *p;
    int r;
    memset(enc, 0, sizeof *enc);
    r = check_fixed(&h, &default_limits);
    if (r == W3DC_BBA_OK)
        r = check_table(&h);
    if (r != W3DC_BBA_OK)
        return r;
    h.flags = 0;
    h.size = header_size(h.coding_mode, h.num_bones);
    if (buffer_reserve(out, h.size) != 0)
        return W3DC_BBA_NO_MEMORY;
    p = out->data + out->size;
    memcpy(p, "BBA1", 4);
    p[4] = 1;
    p[5] = h.coding_mode;
    put_be16(p + 6, 0);
    put_be32(p + 8, h.fps_num);
    put_be32(p + 12, h.fps_den);
    put_be32(p + 16, h.num_output_frames);
    put_be16(p + 20, h.num_bones);
    p += 22;
    for (unsigned i = 0; i < h.num_bones; i++, p += 3) {
        put_be16(p, h.bones[i].id);
        p[2] = h.bones[i].rotation_order;
    }
    for (unsigned c = 0; h.coding_mode == W3DC_BBA_CODED && c < W3DC_BBA_NUM_CLASSES; c++) {
        *p++ = h.quant.nbits[c];
        for (int a = 0; w3dc__bba_has_range(c) && a < 3; a++, p += 4)
            put_bef32(p, h.quant.min[c][a]);
        for (int a = 0; w3dc__bba_has_range(c) && a < 3; a++, p += 4)
            put_bef32(p, h.quant.max[c][a]);
    }
    r = state_init(&enc->state, &h, &default_limits);
    if (r == W3DC_BBA_OK)
        out->size += h.size;
    return r;
}

void w3dc_bba_encoder_free(struct w3dc_bba_encoder *enc)
{
    w3dc_bba_decoder_free(&enc->state);
}

/* Mode 1 values of one frame, the mirror of decode_coded_values. */
static void encode_coded_values(struct w3dc_bba_decoder *d, const struct w3dc_bba_frame *f,
                                struct bit_writer *w)
{
    const struct w3dc_bba_quant *q = &d->header.quant;
    struct ac_encoder ac;
    ac_encoder_init(&ac, w);
    for (unsigned k = 0; k < f->num_updates; k++) {
        const struct w3dc_bba_update *u = &f->updates[k];
        for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++) {
            unsigned cls = w3dc__bba_component_class[c], n = q->nbits[cls];
            int32_t *ref = &d->qref[(size_t)u->bone * W3DC_BBA_NUM_COMPONENTS + c];
            int32_t value;
            if (!(u->mask >> c & 1u))
                continue;
            value = (int32_t)w3dc_bba_quantize(q, (enum w3dc_bba_class)cls,
                                               w3dc__bba_component_axis[c], u->value[c]);
            if (f->type == W3DC_BBA_FRAME_I || !(d->has_ref[u->bone] >> c & 1u)) {
                ac_encode_bits(&ac, (uint32_t)value, n);
            } else {
                int32_t r = value - *ref, mag;
                unsigned bitlen = 0;
                if (w3dc__bba_periodic(cls)) {
                    /* shortest way round: r in [-2^(n-1), 2^(n-1)) */
                    int32_t count = (int32_t)1 << n;
                    r = ((r + count / 2) % count + count) % count - count / 2;
                }
                mag = r < 0 ? -r : r;
                while (bitlen < 24 && (mag >> bitlen))
                    bitlen++;
                ac_encode(&ac, d->models[cls].cum, bitlen);
                model_update(&d->models[cls], bitlen);
                if (bitlen) {
                    ac_encode_bits(&ac, r < 0, 1);
                    ac_encode_bits(&ac, (uint32_t)mag - (1u << (bitlen - 1)), bitlen - 1);
                }
            }
            *ref = value;
            d->has_ref[u->bone] |= (uint16_t)(1u << c);
        }
    }
    ac_flush(&ac);
}

int w3dc_bba_encode_frame(struct w3dc_bba_encoder *enc,
                          const struct w3dc_bba_frame *f,
                          struct w3dc_bba_buffer *out)
{
    struct w3dc_bba_decoder *d = &enc->state;
    struct bit_writer w = {out, 0, 0, 0};
    size_t start = out->size;
    unsigned ib = index_bits(d->header.num_bones);
    int r;
    if (!d->qref || d->failed || f->type > W3DC_BBA_FRAME_P)
        return W3DC_BBA_BAD_ARGUMENT;
    r = check_frame_start(d, f->type, f->key_frame_index, f->num_updates);
    for (unsigned k = 0; r == W3DC_BBA_OK && k < f->num_updates; k++) {
        const struct w3dc_bba_update *u = &f->updates[k];
        r = check_update(d, u->bone, u->mask);
        for (unsigned c = 0; r == W3DC_BBA_OK && c < W3DC_BBA_NUM_COMPONENTS; c++)
            if (u->mask >> c & 1u &&
                !(d->header.coding_mode == W3DC_BBA_RAW ? isfinite((float)u->value[c])
                                                        : isfinite(u->value[c])))
                r = W3DC_BBA_NOT_FINITE;
    }
    if (r != W3DC_BBA_OK) {
        /* forget the stamps of this frame: the encoder stays usable */
        for (unsigned k = 0; k < f->num_updates; k++)
            if (f->updates[k].bone < d->header.num_bones &&
                d->seen[f->updates[k].bone] == d->frames + 1)
                d->seen[f->updates[k].bone] = 0;
        return r;
    }
    if (buffer_reserve(out, 4) != 0)
        return W3DC_BBA_NO_MEMORY;
    out->size += 4;
    bits_put(&w, f->type, 8);
    bits_put(&w, f->key_frame_index, 16);
    bits_put(&w, f->num_updates, 16);
    for (unsigned k = 0; k < f->num_updates; k++) {
        bits_put(&w, f->updates[k].bone, ib);
        write_mask(&w, f->updates[k].mask);
    }
    bits_align(&w);
    if (d->header.coding_mode == W3DC_BBA_RAW) {
        for (unsigned k = 0; k < f->num_updates && !w.failed; k++)
            for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++)
                if (f->updates[k].mask >> c & 1u) {
                    unsigned char b[4];
                    put_bef32(b, (float)f->updates[k].value[c]);
                    if (put_bytes(out, b, 4) != 0)
                        w.failed = 1;
                }
    } else {
        if (f->type == W3DC_BBA_FRAME_I)
            state_reset(d);
        encode_coded_values(d, f, &w);
        bits_align(&w);
    }
    if (w.failed || out->size - start - 4 > UINT32_MAX) {
        out->size = start;
        d->failed = 1;  /* the models moved on: the encoder is lost */
        return W3DC_BBA_NO_MEMORY;
    }
    put_be32(out->data + start, (uint32_t)(out->size - start - 4));
    d->frames++;
    d->output_frames += f->key_frame_index + 1u;
    return W3DC_BBA_OK;
}

/* ------------------------------------------------------------------- Euler */

/* Shoemake's EulOrd code o = 8i + 4n + 2s + f (BBA.md §6.2, Graphics Gems IV
 * "Euler Angle Conversion"): inner axis i, parity n, repetition s, frame f
 * (1 = rotating axes: the triple is reversed). */
struct euler_order {
    int i, j, k, n, s, f;
};

static struct euler_order euler_order(unsigned o)
{
    static const int safe[4] = {0, 1, 2, 0}, next[4] = {1, 2, 0, 1};
    struct euler_order e;
    e.f = o & 1u;
    e.s = o >> 1 & 1u;
    e.n = o >> 2 & 1u;
    e.i = safe[o >> 3 & 3u];
    e.j = next[e.i + e.n];
    e.k = next[e.i + 1 - e.n];
    return e;
}

void w3dc_bba_euler_to_quat(unsigned order, const double angles[3], double q[4])
{
    struct euler_order e = euler_order(order);
    double x = angles[0], y = angles[1], z = angles[2], a[3];
    double ci, cj, ch, si, sj, sh, cc, cs, sc, ss;
    if (e.f) {
        double t = x;
        x = z, z = t;
    }
    if (e.n)
        y = -y;
    ci = cos(x / 2), cj = cos(y / 2), ch = cos(z / 2);
    si = sin(x / 2), sj = sin(y / 2), sh = sin(z / 2);
    cc = ci * ch, cs = ci * sh, sc = si * ch, ss = si * sh;
    if (e.s) {
        a[e.i] = cj * (cs + sc);
        a[e.j] = sj * (cc + ss);
        a[e.k] = sj * (cs - sc);
        q[3] = cj * (cc - ss);
    } else {
        a[e.i] = cj * sc - sj * cs;
        a[e.j] = cj * ss + sj * cc;
        a[e.k] = cj * cs - sj * sc;
        q[3] = cj * cc + sj * ss;
    }
    if (e.n)
        a[e.j] = -a[e.j];
    q[0] = a[0], q[1] = a[1], q[2] = a[2];
}

void w3dc_bba_euler_from_quat(unsigned order, const double q[4], double angles[3])
{
    struct euler_order e = euler_order(order);
    double n = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    double s = n > 0 ? 2 / n : 0;
    double xs = q[0] * s, ys = q[1] * s, zs = q[2] * s;
    double wx = q[3] * xs, wy = q[3] * ys, wz = q[3] * zs;
    double xx = q[0] * xs, xy = q[0] * ys, xz = q[0] * zs;
    double yy = q[1] * ys, yz = q[1] * zs, zz = q[2] * zs;
    /* m[row][column] of the rotation, column vectors */
    double m[3][3] = {{1 - (yy + zz), xy - wz, xz + wy},
                      {xy + wz, 1 - (xx + zz), yz - wx},
                      {xz - wy, yz + wx, 1 - (xx + yy)}};
    int i = e.i, j = e.j, k = e.k;
    double x, y, z;
    /* Shoemake's threshold for the gimbal-lock branch. */
    const double eps = 16 * FLT_EPSILON;
    if (e.s) {
        double sy = sqrt(m[i][j] * m[i][j] + m[i][k] * m[i][k]);
        y = atan2(sy, m[i][i]);
        if (sy > eps) {
            x = atan2(m[i][j], m[i][k]);
            z = atan2(m[j][i], -m[k][i]);
        } else {
            x = atan2(-m[j][k], m[j][j]);
            z = 0;
        }
    } else {
        double cy = sqrt(m[i][i] * m[i][i] + m[j][i] * m[j][i]);
        y = atan2(-m[k][i], cy);
        if (cy > eps) {
            x = atan2(m[k][j], m[k][k]);
            z = atan2(m[j][i], m[i][i]);
        } else {
            x = atan2(-m[j][k], m[j][j]);
            z = 0;
        }
    }
    if (e.n)
        x = -x, y = -y, z = -z;
    if (e.f) {
        double t = x;
        x = z, z = t;
    }
    angles[0] = x, angles[1] = y, angles[2] = z;
}

/* §5.6: shortest arc, slerp; normalised lerp below 1e-6 rad. */
void w3dc_bba_slerp(const double a[4], const double b[4], double t, double out[4])
{
    double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    double sign = 1, wa = 1 - t, wb = t, n;
    if (dot < 0)
        sign = -1, dot = -dot;
    if (dot > 1)
        dot = 1;
    if (acos(dot) >= 1e-6) {
        double theta = acos(dot), s = sin(theta);
        wa = sin((1 - t) * theta) / s;
        wb = sin(t * theta) / s;
    }
    wb *= sign;
    for (int i = 0; i < 4; i++)
        out[i] = wa * a[i] + wb * b[i];
    n = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
    for (int i = 0; i < 4; i++)
        out[i] /= n;
}

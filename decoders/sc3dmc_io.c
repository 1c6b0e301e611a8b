/* SC3DMC stream primitives (SC3DMC.md §2), result messages, error reports. */
#include <assert.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "sc3dmc_internal.h"

static const char *const messages[] = {
#define MESSAGE(name, msg) msg,
    W3DC_SC3DMC_RESULTS(MESSAGE)
#undef MESSAGE
};

const char *w3dc_sc3dmc_strerror(int result)
{
    if (result < 0 || result >= W3DC_SC3DMC_RESULT_COUNT)
        return "unknown result";
    return messages[result];
}

int w3dc__fail(struct w3dc_sc3dmc_error *err, int code, size_t offset, uint32_t item,
               const char *fmt, ...)
{
    if (err) {
        va_list ap;
        int n;
        err->result = code;
        err->offset = offset;
        err->item = item;
        n = snprintf(err->message, sizeof err->message, "%s: ",
                     w3dc_sc3dmc_strerror(code));
        va_start(ap, fmt);
        if (n >= 0 && (size_t)n < sizeof err->message)
            vsnprintf(err->message + n, sizeof err->message - (size_t)n, fmt, ap);
        va_end(ap);
    }
    return code;
}

/* ---- reading ------------------------------------------------------------ */

int w3dc__in_u8(struct w3dc__in *in, uint32_t *v)
{
    if (in->p == in->end)
        return -1;
    *v = *in->p++;
    return 0;
}

int w3dc__in_u32(struct w3dc__in *in, uint32_t *v)
{
    const uint8_t *p = in->p;
    if (!in->ascii) {
        if (in->end - p < 4)
            return -1;
        *v = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
             (uint32_t)p[3] << 24;
        in->p += 4;
        return 0;
    }
    if (in->end - p < 5)
        return -1;
    /* 5 groups of 7 bits; bits 32-34 are ignored (§2). */
    *v = (uint32_t)(p[0] & 0x7F) | (uint32_t)(p[1] & 0x7F) << 7 |
         (uint32_t)(p[2] & 0x7F) << 14 | (uint32_t)(p[3] & 0x7F) << 21 |
         (uint32_t)(p[4] & 0x7F) << 28;
    in->p += 5;
    return 0;
}

int w3dc__in_f32(struct w3dc__in *in, float *v)
{
    uint32_t bits;
    if (w3dc__in_u32(in, &bits) != 0)
        return -1;
    memcpy(v, &bits, sizeof *v);
    return 0;
}

int w3dc__in_uv(struct w3dc__in *in, uint32_t *v)
{
    uint64_t value;
    uint32_t shift = 0, b;
    if (w3dc__in_u8(in, &b) != 0)
        return -1;
    value = b;
    if (b == 127) {
        do {
            if (w3dc__in_u8(in, &b) != 0 || shift > 30)
                return -1;
            value += (uint64_t)(b >> 1) << shift;
            shift += 6;
        } while (b & 1);
    }
    if (value > UINT32_MAX)
        return -1;
    *v = (uint32_t)value;
    return 0;
}

/* ---- writing ------------------------------------------------------------ */

void w3dc__out_u8(struct w3dc__buf *b, int ascii, uint32_t v)
{
    assert(v < (ascii ? 128u : 256u));  /* the encoder checks its fields */
    w3dc__buf_byte(b, (uint8_t)v);
}

void w3dc__out_u32(struct w3dc__buf *b, int ascii, uint32_t v)
{
    if (w3dc__buf_reserve(b, 5) != 0)
        return;
    b->size += ascii ? 5 : 4;
    w3dc__out_u32_at(b, ascii, b->size - (ascii ? 5 : 4), v);
}

void w3dc__out_u32_at(struct w3dc__buf *b, int ascii, size_t pos, uint32_t v)
{
    if (b->failed)
        return;
    for (int i = 0; i < (ascii ? 5 : 4); i++)
        b->data[pos + (size_t)i] =
            ascii ? (uint8_t)((v >> (7 * i)) & 0x7F) : (uint8_t)(v >> (8 * i));
}

void w3dc__out_f32(struct w3dc__buf *b, int ascii, float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    w3dc__out_u32(b, ascii, bits);
}

void w3dc__out_uv(struct w3dc__buf *b, uint32_t v)
{
    if (v < 127) {
        w3dc__buf_byte(b, (uint8_t)v);
        return;
    }
    w3dc__buf_byte(b, 127);
    v -= 127;
    do {
        uint8_t byte = (uint8_t)((v & 63) << 1);
        v >>= 6;
        if (v)
            byte |= 1;
        w3dc__buf_byte(b, byte);
    } while (v);
}

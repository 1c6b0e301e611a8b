/* SC3DMC attribute arrays (SC3DMC.md §8): the array header, its value
 * sources (one code string, or ASCII's residual and predictor-choice
 * blocks) and the whole-array decode.  The per-vertex steps are inline in
 * sc3dmc_internal.h: the connectivity decoder runs the coordinates' steps
 * alongside its own work. */
#include <string.h>

#include "sc3dmc_internal.h"

static int fail_at(struct w3dc__array *a, int code, size_t offset, uint32_t v, const char *what)
{
    if (!a->failed)
        a->failed = w3dc__fail(a->err, code, offset, v, "%s array: %s", a->name, what);
    return a->failed;
}

int w3dc__array_fail(struct w3dc__array *a, int code, uint32_t v, const char *what)
{
    return fail_at(a, code, a->offset, v, what);
}

int w3dc__array_open(struct w3dc__array *a, const struct w3dc__in *at)
{
    struct w3dc__in in = *at;
    const uint8_t *start = in.p, *block_end;
    uint32_t size, mask, binar;

    a->offset = (size_t)(start - a->base);
    a->ascii = in.ascii;
    a->failed = 0;
    if (w3dc__in_u32(&in, &size) != 0 || w3dc__in_u8(&in, &mask) != 0)
        return w3dc__array_fail(a, W3DC_SC3DMC_TRUNCATED, 0, "header");
    if (size > (size_t)(in.end - start))
        return w3dc__array_fail(a, W3DC_SC3DMC_TRUNCATED, 0, "size past the stream end");
    if (size < (size_t)(in.p - start))
        return w3dc__array_fail(a, W3DC_SC3DMC_BAD_SECTION_SIZE, 0, "size");
    block_end = start + size;
    a->mode = mask & 7;
    binar = (mask >> 4) & 7;
    if (a->is_normal && a->mode == W3DC_SC3DMC_PRED_SURF_NORMALS)
        a->dim = 2;  /* cube-face coordinates (§9) */
    if ((mask & 0x88) || binar != (a->ascii ? W3DC__BIN_ASCII : W3DC__BIN_AC))
        return w3dc__array_fail(a, W3DC_SC3DMC_BAD_BINARIZATION, 0, "mask");
    if (!a->is_int && a->mode != W3DC_SC3DMC_PRED_NONE &&
        a->mode != W3DC_SC3DMC_PRED_DIFFERENTIAL && a->mode != W3DC_SC3DMC_PRED_PARALLELOGRAM &&
        !(a->is_normal && a->mode == W3DC_SC3DMC_PRED_SURF_NORMALS))
        return w3dc__array_fail(a, W3DC_SC3DMC_BAD_PREDICTION, 0, "prediction mode");
    /* Integer arrays: every mode but 0 predicts from neighbours (§8.4). */
    a->cmode = a->mode == W3DC_SC3DMC_PRED_PARALLELOGRAM && !a->is_int ? a->mode
               : a->mode ? W3DC_SC3DMC_PRED_DIFFERENTIAL : W3DC_SC3DMC_PRED_NONE;

    if (a->ascii) {
        uint32_t psize;
        a->in.p = in.p;
        a->in.end = block_end;
        a->in.ascii = 1;
        in.p = block_end;
        /* Its errors are at its own offset. */
        if (w3dc__in_u32(&in, &psize) != 0)
            return fail_at(a, W3DC_SC3DMC_TRUNCATED, (size_t)(block_end - a->base), 0,
                           "predictor block");
        if (psize < 5 || psize > (size_t)(in.end - block_end))
            return fail_at(a, psize < 5 ? W3DC_SC3DMC_BAD_SECTION_SIZE : W3DC_SC3DMC_TRUNCATED,
                           (size_t)(block_end - a->base), 0, "predictor block size");
        a->choices.p = in.p;  /* a byte per choice */
        a->choices.end = block_end + psize;
        a->next = a->choices.end;
        return 0;
    }
    {
        int64_t k, M;
        w3dc__ac_dec_init(&a->ac, in.p, block_end);
        a->next = block_end;
        w3dc__bit_model_init(&a->b1);
        k = w3dc__ac_dec_expgolomb(&a->ac, 0, &a->b1);
        M = w3dc__ac_dec_expgolomb(&a->ac, 0, &a->b1);
        if (k < 0 || k > 31 || M < 0 || M > W3DC__DM_MAX_SYMBOLS - 2)
            return w3dc__array_fail(a, W3DC_SC3DMC_BAD_VALUE, 0, "escape parameters");
        a->exp_k = (uint32_t)k;
        a->M = (uint32_t)M;
        a->vals = &a->models[0];
        a->choice = &a->models[1];
        w3dc__data_model_init(a->vals, a->M + 2, 1);
        w3dc__data_model_init(a->choice, 3, 1);
    }
    return 0;
}

int w3dc__array_close(struct w3dc__array *a, struct w3dc__in *in)
{
    if (a->failed)
        return a->failed;
    if (a->ascii && (a->in.p != a->in.end || a->choices.p != a->choices.end))
        return w3dc__array_fail(a, W3DC_SC3DMC_BAD_SECTION_SIZE, 0,
                                "size differs from the values");
    in->p = a->next;
    return 0;
}

/* Cube-face symbols of mode-6 normals (§9), before the values: in the
 * third slot of each normal. */
static int decode_faces(struct w3dc__array *a, struct w3dc__ac_dec *ac)
{
    struct w3dc__data_model *faces = &a->models[2];
    if (!a->ascii)
        w3dc__data_model_init(faces, 12, 1);
    for (uint32_t v = 0; v < a->n; v++) {
        uint32_t u;
        if (a->ascii) {
            if (w3dc__in_uv(&a->in, &u) != 0)
                return w3dc__array_fail(a, W3DC_SC3DMC_TRUNCATED, v, "face symbols");
        } else {
            u = w3dc__ac_dec_symbol(ac, faces);
        }
        if (u > 11)
            return w3dc__array_fail(a, W3DC_SC3DMC_BAD_VALUE, v, "face symbol");
        a->q[v * a->stride + 2] = (int32_t)w3dc__unzz(u);
    }
    return 0;
}

/* The values of vertices from to end, flattened: with the coder inlined,
 * its state (ac, copied in and out) stays in registers across the
 * symbols. */
W3DC__HOT __attribute__((flatten, noinline)) static int
decode_values(struct w3dc__array *a, uint32_t from, uint32_t end)
{
    struct w3dc__ac_dec ac = a->ac;
    int rc;
    for (uint32_t v = from; v < end; v++) {
        if ((rc = w3dc__array_begin(a, &ac, v)) != 0)
            return rc;
        for (uint32_t i = 0; i < a->dim; i++)
            if ((rc = w3dc__array_value(a, &ac, v, i)) != 0)
                return rc;
    }
    a->ac = ac;
    return 0;
}

int w3dc__array_decode(struct w3dc__array *a, struct w3dc__in *in)
{
    int rc = w3dc__array_open(a, in);
    if (rc)
        return rc;
    if (a->is_normal && a->mode == W3DC_SC3DMC_PRED_SURF_NORMALS) {
        struct w3dc__ac_dec ac = a->ac;
        if ((rc = decode_faces(a, &ac)) != 0)
            return rc;
        a->ac = ac;
    }
    for (uint32_t v = 0; v < a->n; v += W3DC__VERTICES_PER_CALL) {
        uint32_t end = a->n - v < W3DC__VERTICES_PER_CALL ? a->n : v + W3DC__VERTICES_PER_CALL;
        if ((rc = decode_values(a, v, end)) != 0)
            return rc;
    }
    return w3dc__array_close(a, in);
}

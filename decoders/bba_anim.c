/* BBA encoder of sampled animations (w3dc_bba_encode_animation, bba.h):
 * the quantiser ranges from the samples, key-frame planning against the
 * error targets, then frames through w3dc_bba_encode_frame. */
#include "bba.h"
#include "bba_internal.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* -------------------------------------------------------- sampled animation */

/* Component values of a sample: T, Euler angles, S in canonical positions
 * 0..8 (the classes T, R, S). */
static void sample_components(const struct w3dc_bba_trs *s, unsigned order, double v[9])
{
    for (int a = 0; a < 3; a++) {
        v[a] = s->translation[a];
        v[6 + a] = s->scale[a];
    }
    w3dc_bba_euler_from_quat(order, s->rotation, v + 3);
}

/* |a - b|, the short way round for angles. */
static double component_distance(unsigned c, double a, double b)
{
    double d = fabs(a - b);
    if (w3dc__bba_periodic(w3dc__bba_component_class[c])) {
        d = fmod(d, 2 * W3DC__BBA_PI);
        if (d > W3DC__BBA_PI)
            d = 2 * W3DC__BBA_PI - d;
    }
    return d;
}

/* The fewest bits n (1..24) for which the rounding error of a class is at
 * most e: linear step/2 = range/(2(2^n - 1)), periodic step/2 = pi/2^n. */
static uint8_t bits_for_error(unsigned c, double range, double e)
{
    uint8_t n = 1;
    for (; n < W3DC_BBA_MAX_NBITS; n++) {
        double half_step = w3dc__bba_periodic(c) ? W3DC__BBA_PI / (1u << n) : range / (2.0 * ((1u << n) - 1));
        if (half_step <= e)
            break;
    }
    return n;
}

static int trs_finite(const struct w3dc_bba_trs *s)
{
    for (int a = 0; a < 3; a++)
        if (!isfinite(s->translation[a]) || !isfinite(s->scale[a]) ||
            !isfinite(s->rotation[a]))
            return 0;
    return isfinite(s->rotation[3]) &&
           s->rotation[0] * s->rotation[0] + s->rotation[1] * s->rotation[1] +
                   s->rotation[2] * s->rotation[2] + s->rotation[3] * s->rotation[3] > 0;
}

/* Per-axis ranges of T (class 0) and S (class 2) over every sample and the
 * initial pose, widened to floats that enclose them. */
static void sample_ranges(const struct w3dc_bba_animation *an, struct w3dc_bba_quant *q)
{
    size_t count = (size_t)an->num_frames * an->num_bones;
    for (int a = 0; a < 3; a++) {
        double lo[2] = {an->initial[0].translation[a], an->initial[0].scale[a]};
        double hi[2] = {lo[0], lo[1]};
        for (size_t i = 0; i < count + an->num_bones; i++) {
            const struct w3dc_bba_trs *s = i < count ? &an->samples[i] : &an->initial[i - count];
            lo[0] = fmin(lo[0], s->translation[a]), hi[0] = fmax(hi[0], s->translation[a]);
            lo[1] = fmin(lo[1], s->scale[a]), hi[1] = fmax(hi[1], s->scale[a]);
        }
        for (int k = 0; k < 2; k++) {
            unsigned c = k ? W3DC_BBA_CLASS_S : W3DC_BBA_CLASS_T;
            float flo = (float)lo[k], fhi = (float)hi[k];
            if (flo > lo[k])
                flo = nextafterf(flo, -INFINITY);
            if (fhi < hi[k])
                fhi = nextafterf(fhi, INFINITY);
            q->min[c][a] = flo;
            q->max[c][a] = fhi;
        }
    }
}

static int check_animation(const struct w3dc_bba_animation *an,
                           const struct w3dc_bba_encode_options *o)
{
    size_t count;
    if (!an->bone_ids || !an->initial || !an->samples || an->num_bones == 0 ||
        an->num_bones > W3DC_BBA_MAX_BONES || an->num_frames == 0 ||
        o->coding_mode > W3DC_BBA_CODED)
        return W3DC_BBA_BAD_ARGUMENT;
    for (int c = 0; c < 3; c++)
        if (!(o->max_error[c] > 0) || !isfinite(o->max_error[c]) ||
            o->nbits[c] > W3DC_BBA_MAX_NBITS)
            return W3DC_BBA_BAD_ARGUMENT;
    if (an->num_frames > SIZE_MAX / sizeof *an->samples / an->num_bones)
        return W3DC_BBA_BAD_ARGUMENT;
    count = (size_t)an->num_frames * an->num_bones;
    for (size_t i = 0; i < count; i++)
        if (!trs_finite(&an->samples[i]))
            return W3DC_BBA_NOT_FINITE;
    for (size_t i = 0; i < an->num_bones; i++)
        if (!trs_finite(&an->initial[i]))
            return W3DC_BBA_NOT_FINITE;
    return W3DC_BBA_OK;
}

/* The sampled-animation encoder's state: what the decoder holds. */
struct anim_encoder {
    const struct w3dc_bba_animation *an;
    const struct w3dc_bba_encode_options *o;
    const struct w3dc_bba_header *h;
    double (*initial)[9];  /* the fields an I-frame starts from (§5.4) */
    double (*held)[9];     /* the fields after the last key */
};

static const struct w3dc_bba_trs *sample_at(const struct anim_encoder *e, uint32_t f,
                                            unsigned b)
{
    return &e->an->samples[(size_t)f * e->an->num_bones + b];
}

/* The key at frame f: the components to send (the updates; returns their
 * count) and the fields the decoder then holds (next). */
static uint16_t plan_key(const struct anim_encoder *e, uint32_t f, int intra,
                         struct w3dc_bba_update *updates, double (*next)[9])
{
    const struct w3dc_bba_quant *q = &e->h->quant;
    uint16_t n = 0;
    memcpy(next, intra ? e->initial : e->held, e->an->num_bones * sizeof *next);
    for (unsigned b = 0; b < e->an->num_bones; b++) {
        struct w3dc_bba_update *u = &updates[n];
        double v[9];
        sample_components(sample_at(e, f, b), e->h->bones[b].rotation_order, v);
        u->bone = (uint16_t)b;
        u->mask = 0;
        for (unsigned c = 0; c < 9; c++)
            if (component_distance(c, v[c], next[b][c]) > e->o->max_error[c / 3])
                u->mask |= (uint16_t)(1u << c);
        /* all three angles of a rotation in an I-frame (§5.4) */
        if (intra && (u->mask & w3dc__bba_class_mask[W3DC_BBA_CLASS_R]))
            u->mask |= w3dc__bba_class_mask[W3DC_BBA_CLASS_R];
        for (unsigned c = 0; c < 9; c++) {
            enum w3dc_bba_class cls = (enum w3dc_bba_class)w3dc__bba_component_class[c];
            if (!(u->mask >> c & 1u))
                continue;
            u->value[c] = v[c];
            next[b][c] = e->o->coding_mode == W3DC_BBA_RAW
                             ? (double)(float)v[c]
                             : w3dc_bba_dequantize(q, cls, w3dc__bba_component_axis[c],
                                                   w3dc_bba_quantize(q, cls, w3dc__bba_component_axis[c], v[c]));
        }
        if (u->mask)
            n++;
    }
    return n;
}

/* The largest errors (T, R as a rotation angle, S) of the frames strictly
 * between keys at frames a and b when the decoder interpolates them from
 * the fields from[] to to[] (§5.6, as pose.h does). */
static void interpolation_error(const struct anim_encoder *e, uint32_t a, uint32_t b,
                                double (*from)[9], double (*to)[9], double err[3])
{
    for (unsigned bone = 0; bone < e->an->num_bones; bone++) {
        unsigned order = e->h->bones[bone].rotation_order;
        double qa[4], qb[4];
        w3dc_bba_euler_to_quat(order, from[bone] + 3, qa);
        w3dc_bba_euler_to_quat(order, to[bone] + 3, qb);
        for (uint32_t f = a + 1; f < b; f++) {
            const struct w3dc_bba_trs *s = sample_at(e, f, bone);
            double alpha = (double)(f - a) / (b - a), q[4], dot = 0, n = 0;
            for (int k = 0; k < 3; k++) {
                double t = from[bone][k] + alpha * (to[bone][k] - from[bone][k]);
                double sc = from[bone][6 + k] + alpha * (to[bone][6 + k] - from[bone][6 + k]);
                err[0] = fmax(err[0], fabs(t - s->translation[k]));
                err[2] = fmax(err[2], fabs(sc - s->scale[k]));
            }
            w3dc_bba_slerp(qa, qb, alpha, q);
            for (int k = 0; k < 4; k++) {
                dot += q[k] * s->rotation[k];
                n += s->rotation[k] * s->rotation[k];
            }
            dot = fabs(dot) / sqrt(n);
            err[1] = fmax(err[1], 2 * acos(dot < 1 ? dot : 1));
        }
    }
}

static int interpolation_fits(const struct anim_encoder *e, uint32_t a, uint32_t b,
                              double (*from)[9], double (*to)[9])
{
    double err[3] = {0, 0, 0};
    interpolation_error(e, a, b, from, to, err);
    return err[0] <= e->o->max_error[0] && err[1] <= e->o->max_error[1] &&
           err[2] <= e->o->max_error[2];
}

/* The last frame that the key after `last`, now at frame key, may move to:
 * the animation's end, at most max_interpolated frames interpolated, never
 * past the next I-frame position. */
static uint32_t key_limit(const struct w3dc_bba_animation *an, const struct w3dc_bba_encode_options *o,
                          uint32_t key, uint32_t last)
{
    uint32_t limit = an->num_frames - 1;
    if (key > 0 && limit - key > o->max_interpolated)
        limit = key + o->max_interpolated;
    if (key > 0 && o->intra_interval) {
        uint32_t intra = (last / o->intra_interval + 1) * o->intra_interval;
        limit = limit < intra ? limit : intra;
    }
    return limit;
}

/* Adds the frame just written, the key at frame key after the one at
 * `last`, to the stats: its errors (the key's components as decoded,
 * next[], then the frames interpolated from e->held), values and kind. */
static void count_frame(const struct anim_encoder *e, const struct w3dc_bba_frame *frame,
                        uint32_t key, uint32_t last, double (*next)[9],
                        struct w3dc_bba_encode_stats *st)
{
    double err[3] = {0, 0, 0};
    for (unsigned b = 0; b < e->an->num_bones; b++) {
        double v[9];
        sample_components(sample_at(e, key, b), e->h->bones[b].rotation_order, v);
        for (unsigned c = 0; c < 9; c++)
            err[c / 3] = fmax(err[c / 3], component_distance(c, v[c], next[b][c]));
    }
    if (key > 0)
        interpolation_error(e, last, key, e->held, next, err);
    for (int k = 0; k < 3; k++)
        st->max_error[k] = fmax(st->max_error[k], err[k]);
    for (unsigned k = 0; k < frame->num_updates; k++)
        st->values += w3dc__bba_popcount16(frame->updates[k].mask);
    st->interpolated += frame->key_frame_index;
    if (frame->type == W3DC_BBA_FRAME_I)
        st->i_frames++;
    else
        st->p_frames++;
}

/* The header of the stream: bone table, frame count and quantisers. */
static int animation_header(const struct w3dc_bba_animation *an,
                            const struct w3dc_bba_encode_options *o, struct w3dc_bba_header *h)
{
    static const unsigned classes[3] = {W3DC_BBA_CLASS_T, W3DC_BBA_CLASS_R, W3DC_BBA_CLASS_S};
    h->coding_mode = o->coding_mode;
    h->fps_num = an->fps_num;
    h->fps_den = an->fps_den;
    h->num_output_frames = an->num_frames;
    h->num_bones = an->num_bones;
    for (unsigned b = 0; b < an->num_bones; b++) {
        h->bones[b].id = an->bone_ids[b];
        h->bones[b].rotation_order = an->rotation_orders ? an->rotation_orders[b] : 0;
        if (h->bones[b].rotation_order >= W3DC_BBA_NUM_ORDERS)
            return W3DC_BBA_ROTATION_ORDER;
    }
    if (o->coding_mode != W3DC_BBA_CODED)
        return W3DC_BBA_OK;
    sample_ranges(an, &h->quant);
    for (int k = 0; k < 3; k++) {
        unsigned c = classes[k];
        double range = 0;
        for (int a = 0; w3dc__bba_has_range(c) && a < 3; a++)
            range = fmax(range, (double)h->quant.max[c][a] - h->quant.min[c][a]);
        h->quant.nbits[c] = o->nbits[k] ? o->nbits[k] : bits_for_error(c, range, o->max_error[k] / 2);
    }
    return W3DC_BBA_OK;
}

int w3dc_bba_encode_animation(const struct w3dc_bba_animation *an,
                              const struct w3dc_bba_encode_options *o,
                              struct w3dc_bba_buffer *out,
                              struct w3dc_bba_encode_stats *stats)
{
    struct w3dc_bba_header *h = NULL;
    struct w3dc_bba_encoder enc;
    struct w3dc_bba_encode_stats st;
    struct anim_encoder e;
    struct w3dc_bba_update *best = NULL, *trial = NULL;
    double (*best_next)[9] = NULL, (*trial_next)[9] = NULL;
    size_t start = out->size, nb = an->num_bones;
    uint32_t last = 0;
    int r = check_animation(an, o);
    memset(&enc, 0, sizeof enc);
    memset(&st, 0, sizeof st);
    memset(&e, 0, sizeof e);
    if (r != W3DC_BBA_OK)
        return r;
    if (an->fps_num == 0 || an->fps_den == 0)
        return W3DC_BBA_BAD_FRAME_RATE;
    h = calloc(1, sizeof *h);
    best = malloc(nb * sizeof *best);
    trial = malloc(nb * sizeof *trial);
    e.initial = malloc(nb * sizeof *e.initial);
    e.held = malloc(nb * sizeof *e.held);
    best_next = malloc(nb * sizeof *best_next);
    trial_next = malloc(nb * sizeof *trial_next);
    if (!h || !best || !trial || !e.initial || !e.held || !best_next || !trial_next) {
        r = W3DC_BBA_NO_MEMORY;
        goto done;
    }
    e.an = an, e.o = o, e.h = h;
    r = animation_header(an, o, h);
    if (r == W3DC_BBA_OK)
        r = w3dc_bba_encoder_init(&enc, h, out);
    if (r != W3DC_BBA_OK)
        goto done;
    for (unsigned b = 0; b < nb; b++)
        sample_components(&an->initial[b], h->bones[b].rotation_order, e.initial[b]);
    memcpy(e.held, e.initial, nb * sizeof *e.held);
    st.nbits[0] = h->quant.nbits[W3DC_BBA_CLASS_T];
    st.nbits[1] = h->quant.nbits[W3DC_BBA_CLASS_R];
    st.nbits[2] = h->quant.nbits[W3DC_BBA_CLASS_S];
    /* Frame 0, then each key as far as interpolation reproduces the frames
     * before it, never past an I-frame position or max_interpolated. */
    for (uint32_t key = 0; key < an->num_frames; last = key++) {
        uint32_t limit = key_limit(an, o, key, last);
        int intra = key == 0 || (o->intra_interval && key % o->intra_interval == 0);
        uint16_t n = plan_key(&e, key, intra, best, best_next);
        struct w3dc_bba_frame frame;
        while (key > 0 && key < limit) {
            int next_intra = o->intra_interval && (key + 1) % o->intra_interval == 0;
            uint16_t tn = plan_key(&e, key + 1, next_intra, trial, trial_next);
            struct w3dc_bba_update *tu = best;
            double (*tv)[9] = best_next;
            if (!interpolation_fits(&e, last, key + 1, e.held, trial_next))
                break;
            key++, intra = next_intra, n = tn;
            best = trial, trial = tu;
            best_next = trial_next, trial_next = tv;
        }
        frame = (struct w3dc_bba_frame){intra ? W3DC_BBA_FRAME_I : W3DC_BBA_FRAME_P, 0,
                                        (uint16_t)(key ? key - last - 1 : 0), n, best};
        r = w3dc_bba_encode_frame(&enc, &frame, out);
        if (r != W3DC_BBA_OK)
            goto done;
        count_frame(&e, &frame, key, last, best_next, &st);
        memcpy(e.held, best_next, nb * sizeof *e.held);
    }
    st.bytes = out->size - start;
    st.kbit_per_s = st.bytes * 8.0 * an->fps_num / ((double)an->num_frames * an->fps_den) / 1000;
done:
    if (r != W3DC_BBA_OK)
        out->size = start;
    if (stats)
        *stats = st;
    w3dc_bba_encoder_free(&enc);
    free(h);
    free(best);
    free(trial);
    free(e.initial);
    free(e.held);
    free(best_next);
    free(trial_next);
    return r;
}

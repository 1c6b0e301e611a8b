/* Fuzz target of decoders/bba and decoders/pose: decode frame by frame into
 * a pose clip (on a flat skeleton of the stream's bones) and pose it; when
 * the whole stream is valid, re-encode its frames in coding mode 0 and
 * decode that: the same frames, the values rounded to float32. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "bba.h"
#include "pose.h"

struct frames {
    struct w3dc_bba_frame *f;
    struct w3dc_bba_update *u;
    size_t nf, nu;
};

static void frames_free(struct frames *s)
{
    free(s->f);
    free(s->u);
}

/* Decodes data into s (updates copied; f[i].updates are indices into u
 * until fix_pointers).  Returns the bba result of the whole stream. */
static int decode_all(const uint8_t *data, size_t size, struct w3dc_bba_header *h,
                      struct frames *s, struct w3dc_pose_clip *clip,
                      struct w3dc_pose_skeleton *skel)
{
    static const struct w3dc_bba_limits limits = {64, 4096, 1u << 16};
    struct w3dc_bba_decoder *dec = malloc(sizeof *dec);
    struct w3dc_bba_frame f;
    size_t pos, used;
    int r;
    memset(s, 0, sizeof *s);
    if (!dec)
        return W3DC_BBA_NO_MEMORY;
    r = w3dc_bba_decoder_init(dec, data, size, &limits, &pos);
    if (r == W3DC_BBA_OK && skel && w3dc_pose_clip_init(clip, skel, &dec->header, 0, NULL) != 0)
        abort();
    while (r == W3DC_BBA_OK && pos < size) {
        struct w3dc_bba_frame *nf;
        struct w3dc_bba_update *nu;
        r = w3dc_bba_decode_frame(dec, data + pos, size - pos, &used, &f);
        if (r != W3DC_BBA_OK)
            break;
        pos += used;
        if (skel && w3dc_pose_clip_add_frame(clip, &f, NULL) != 0)
            abort();
        if (f.skipped)
            continue;
        nf = realloc(s->f, (s->nf + 1) * sizeof *nf);
        nu = realloc(s->u, (s->nu + f.num_updates + 1) * sizeof *nu);
        if (!nf || !nu)
            abort();
        s->f = nf, s->u = nu;
        memcpy(s->u + s->nu, f.updates, f.num_updates * sizeof *nu);
        f.updates = (struct w3dc_bba_update *)(uintptr_t)s->nu;
        s->f[s->nf++] = f;
        s->nu += f.num_updates;
    }
    if (r == W3DC_BBA_OK)
        r = w3dc_bba_decoder_finish(dec);
    *h = dec->header;
    w3dc_bba_decoder_free(dec);
    free(dec);
    for (size_t i = 0; i < s->nf; i++)
        s->f[i].updates = s->u + (uintptr_t)s->f[i].updates;
    return r;
}

static void pose_some(const struct w3dc_pose_clip *clip, const struct w3dc_pose_skeleton *skel)
{
    struct w3dc_pose_trs *pose = malloc(skel->bone_count * sizeof *pose);
    w3dc_mat4 *m = malloc(2 * skel->bone_count * sizeof *m);
    if (!pose || !m)
        abort();
    for (int k = 0; k < 3; k++) {
        double t = (k - 0.5) * (clip->num_frames + 1.0) * clip->fps_den / clip->fps_num;
        w3dc_pose_clip_sample(clip, w3dc_pose_clip_frame_at(clip, t, k & 1), pose);
        w3dc_pose_matrices(skel, pose, m, m + skel->bone_count);
    }
    free(pose);
    free(m);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static struct w3dc_bba_header h, h2;
    struct frames s, again;
    struct w3dc_anm_bone *bones = NULL;
    struct w3dc_anm anm;
    struct w3dc_pose_skeleton skel;
    struct w3dc_pose_clip clip = {0};
    struct w3dc_bba_encoder enc;
    struct w3dc_bba_buffer out = {0};
    int r;
    /* a flat skeleton of the stream's bones, all at the identity */
    if (w3dc_bba_probe(data, size, NULL, &h) != W3DC_BBA_OK || h.num_bones > 64)
        return 0;
    bones = calloc(h.num_bones, sizeof *bones);
    if (!bones)
        abort();
    for (unsigned i = 0; i < h.num_bones; i++) {
        bones[i].id = h.bones[i].id;
        bones[i].parent = W3DC_ANM_NO_PARENT;
        bones[i].xform = w3dc_xform_identity();
    }
    anm = (struct w3dc_anm){bones, h.num_bones, 1, 1, 0};
    if (w3dc_pose_skeleton_init(&skel, &anm, NULL) != W3DC_POSE_OK)
        abort();
    r = decode_all(data, size, &h, &s, &clip, &skel);
    if (clip.skeleton)
        pose_some(&clip, &skel);
    if (r == W3DC_BBA_OK) {
        h.coding_mode = W3DC_BBA_RAW;
        if (w3dc_bba_encoder_init(&enc, &h, &out) != W3DC_BBA_OK)
            abort();
        for (size_t i = 0; i < s.nf; i++)
            if (w3dc_bba_encode_frame(&enc, &s.f[i], &out) != W3DC_BBA_OK)
                abort();
        w3dc_bba_encoder_free(&enc);
        if (decode_all(out.data, out.size, &h2, &again, NULL, NULL) != W3DC_BBA_OK ||
            again.nf != s.nf || again.nu != s.nu)
            abort();
        for (size_t i = 0; i < s.nf; i++) {
            const struct w3dc_bba_frame *a = &s.f[i], *b = &again.f[i];
            if (a->type != b->type || a->key_frame_index != b->key_frame_index ||
                a->num_updates != b->num_updates)
                abort();
            for (unsigned k = 0; k < a->num_updates; k++) {
                if (a->updates[k].bone != b->updates[k].bone ||
                    a->updates[k].mask != b->updates[k].mask)
                    abort();
                for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++)
                    if (a->updates[k].mask >> c & 1u &&
                        (double)(float)a->updates[k].value[c] != b->updates[k].value[c])
                        abort();
            }
        }
        frames_free(&again);
        w3dc_bba_buffer_free(&out);
    }
    frames_free(&s);
    w3dc_pose_clip_free(&clip);
    w3dc_pose_skeleton_free(&skel);
    free(bones);
    return 0;
}

/* BBA + pose benchmark (bench/bba.sh).
 *
 *   bba_bench speed BONES FRAMES RUNS
 *       a synthetic skeleton (a tree, 3 children per bone) with smooth motion
 *       on every bone, coded in mode 1 (defaults); prints the stream decode
 *       rate (BBA frames into a pose clip per second) and the pose rate
 *       (sample between two frames + local, global and skinning matrices per
 *       second), as key=value pairs
 *   bba_bench rate SAMPLES MODE INTERVAL ERR_T ERR_R ERR_S KEYGAP
 *       encodes sampled bone transforms (bench/bba_samples.py's text) with
 *       w3dc_bba_encode_animation (KEYGAP = max_interpolated) and prints
 *       bytes, kbit/s, frame counts and the errors
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bba.h"
#include "pose.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void quat(double ax, double ay, double az, double angle, double q[4])
{
    double n = sqrt(ax * ax + ay * ay + az * az), s = sin(angle / 2) / n;
    q[0] = ax * s, q[1] = ay * s, q[2] = az * s, q[3] = cos(angle / 2);
}

static int speed(unsigned nb, unsigned nf, unsigned runs)
{
    struct w3dc_anm_bone *bones = calloc(nb, sizeof *bones);
    struct w3dc_bba_trs *initial = calloc(nb, sizeof *initial);
    struct w3dc_bba_trs *samples = calloc((size_t)nf * nb, sizeof *samples);
    uint16_t *ids = calloc(nb, sizeof *ids);
    struct w3dc_pose_trs *pose = calloc(nb, sizeof *pose);
    w3dc_mat4 *mats = calloc(2 * nb, sizeof *mats);
    struct w3dc_bba_encode_options o = W3DC_BBA_ENCODE_DEFAULTS;
    struct w3dc_bba_buffer bytes = {0};
    struct w3dc_bba_encode_stats st;
    struct w3dc_anm anm;
    struct w3dc_pose_skeleton skel;
    struct w3dc_pose_clip clip;
    double t0, decode_s = 1e30, pose_s = 1e30, sink = 0;
    for (unsigned b = 0; b < nb; b++) {
        bones[b].id = (int32_t)b;
        bones[b].parent = b ? (int32_t)((b - 1) / 3) : W3DC_ANM_NO_PARENT;
        bones[b].xform = w3dc_xform_identity();
        bones[b].xform.translation[1] = b ? 0.2f : 1.0f;
        ids[b] = (uint16_t)b;
        initial[b] = (struct w3dc_bba_trs){{0, b ? 0.2 : 1.0, 0}, {0, 0, 0, 1}, {1, 1, 1}};
    }
    for (unsigned f = 0; f < nf; f++)
        for (unsigned b = 0; b < nb; b++) {
            struct w3dc_bba_trs *s = &samples[(size_t)f * nb + b];
            *s = initial[b];
            quat(1 + b % 3, 2, 0.5 + b % 2, 0.6 * sin(0.1 * f + b), s->rotation);
            if (b == 0)
                s->translation[0] = 0.5 * sin(0.03 * f);
        }
    anm = (struct w3dc_anm){bones, nb, 1, 1, 0};
    if (w3dc_pose_skeleton_init(&skel, &anm, NULL) != 0)
        return 1;
    {
        struct w3dc_bba_animation an = {(uint16_t)nb, ids, NULL, initial, nf, samples, 30, 1};
        if (w3dc_bba_encode_animation(&an, &o, &bytes, &st) != 0)
            return 1;
    }
    for (unsigned r = 0; r < runs; r++) {
        t0 = now();
        if (w3dc_pose_clip_decode(&clip, &skel, bytes.data, bytes.size, NULL, NULL) != 0)
            return 1;
        t0 = now() - t0;
        decode_s = t0 < decode_s ? t0 : decode_s;
        t0 = now();
        for (unsigned f = 0; f + 1 < nf; f++) {
            w3dc_pose_clip_sample(&clip, f + 0.5, pose);
            w3dc_pose_matrices(&skel, pose, mats, mats + nb);
            sink += mats[nb + nb - 1].m[12];
        }
        t0 = now() - t0;
        pose_s = t0 < pose_s ? t0 : pose_s;
        w3dc_pose_clip_free(&clip);
    }
    printf("bones=%u frames=%u bytes=%zu kbit_per_s=%.2f decode_fps=%.0f pose_fps=%.0f "
           "sink=%g\n",
           nb, nf, bytes.size, st.kbit_per_s, nf / decode_s, (nf - 1) / pose_s, sink);
    w3dc_bba_buffer_free(&bytes);
    w3dc_pose_skeleton_free(&skel);
    free(bones), free(initial), free(samples), free(ids), free(pose), free(mats);
    return 0;
}

/* bench/bba_samples.py: "bones N frames F fps P", N lines of the rest pose
 * "tx ty tz qx qy qz qw sx sy sz", then F*N lines of samples. */
static int read_trs(FILE *f, struct w3dc_bba_trs *t)
{
    return fscanf(f, "%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &t->translation[0],
                  &t->translation[1], &t->translation[2], &t->rotation[0], &t->rotation[1],
                  &t->rotation[2], &t->rotation[3], &t->scale[0], &t->scale[1],
                  &t->scale[2]) == 10
               ? 0
               : -1;
}

static int rate(char **argv)
{
    FILE *f = fopen(argv[0], "r");
    unsigned nb, nf, fps;
    struct w3dc_bba_trs *initial, *samples;
    uint16_t *ids;
    struct w3dc_bba_encode_options o = W3DC_BBA_ENCODE_DEFAULTS;
    struct w3dc_bba_buffer bytes = {0};
    struct w3dc_bba_encode_stats st;
    int r;
    if (!f || fscanf(f, "bones %u frames %u fps %u", &nb, &nf, &fps) != 3 || nb > 1024)
        return 1;
    initial = calloc(nb, sizeof *initial);
    samples = calloc((size_t)nf * nb, sizeof *samples);
    ids = calloc(nb, sizeof *ids);
    for (unsigned i = 0; i < nb; i++) {
        ids[i] = (uint16_t)i;
        if (read_trs(f, &initial[i]))
            return 1;
    }
    for (size_t i = 0; i < (size_t)nf * nb; i++)
        if (read_trs(f, &samples[i]))
            return 1;
    fclose(f);
    o.coding_mode = (uint8_t)atoi(argv[1]);
    o.intra_interval = (uint32_t)atoi(argv[2]);
    for (int k = 0; k < 3; k++)
        o.max_error[k] = atof(argv[3 + k]);
    o.max_interpolated = (uint16_t)atoi(argv[6]);
    {
        struct w3dc_bba_animation an = {(uint16_t)nb, ids, NULL, initial, nf, samples, fps, 1};
        r = w3dc_bba_encode_animation(&an, &o, &bytes, &st);
    }
    if (r != 0) {
        fprintf(stderr, "bba_bench: %s\n", w3dc_bba_strerror(r));
        return 1;
    }
    printf("bytes=%zu kbit_per_s=%.2f i_frames=%u p_frames=%u interpolated=%u values=%llu "
           "bits_t=%u bits_r=%u bits_s=%u err_t=%.2g err_r=%.2g err_s=%.2g\n",
           st.bytes, st.kbit_per_s, st.i_frames, st.p_frames, st.interpolated,
           (unsigned long long)st.values,
           st.nbits[0], st.nbits[1], st.nbits[2], st.max_error[0], st.max_error[1],
           st.max_error[2]);
    w3dc_bba_buffer_free(&bytes);
    free(initial), free(samples), free(ids);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 5 && strcmp(argv[1], "speed") == 0)
        return speed((unsigned)atoi(argv[2]), (unsigned)atoi(argv[3]), (unsigned)atoi(argv[4]));
    if (argc == 9 && strcmp(argv[1], "rate") == 0)
        return rate(argv + 2);
    fputs("usage: bba_bench speed BONES FRAMES RUNS | rate SAMPLES MODE INTERVAL ET ER ES KEYGAP\n",
          stderr);
    return 2;
}

/* w3dc decode FILE.bba [--anm FILE.anm] [-o OUT]: the BBA stream dump of
 * docs/DUMPS.md: the header, every frame as coded (type, key index, the
 * values it sets), then every output frame's pose (local fields of each bone
 * and, with --anm, its global matrix). */
#include <stdlib.h>
#include <string.h>

#include "anm.h"
#include "bba.h"
#include "cli.h"
#include "commands.h"
#include "pose.h"

static void usage(FILE *out)
{
    fputs("usage: w3dc decode FILE.bba [--anm FILE.anm] [-o OUT]\n\n"
          "Reads a BBA stream (BBA.md §5, W3DC-BBA v1) and prints it as text\n"
          "(docs/DUMPS.md):\n"
          "  file_size, coding_mode, frame_rate NUM DEN, output_frames (header), bones N,\n"
          "  bone INDEX id ID rotation_order O (the bone table),\n"
          "  quant CLASS nbits N [min X Y Z max X Y Z]   (coding mode 1),\n"
          "  then per coded frame:\n"
          "    frame K offset BYTES size BYTES type I|P key_frame_index N updates N\n"
          "    set ID NAME=VALUE ...    (one line per listed bone, BBA.md §5.3 names)\n"
          "  (a reserved frame type prints 'frame K ... skipped TYPE'), then per output\n"
          "  frame J shown at time T seconds:\n"
          "    pose J time T\n"
          "    bone ID translation X Y Z rotation X Y Z W scale X Y Z\n"
          "         scale_orientation X Y Z W center X Y Z   (one line; quaternions)\n"
          "    global M0 ... M15        (with --anm: model matrix, column-major)\n"
          "  and a last line 'end'.  Floats are %.9g.\n\n"
          "  --anm FILE  the skeleton: its initial pose is where the stream starts and\n"
          "              what I-frames return to (BBA.md §5.4); bones are listed in\n"
          "              ANM order.  Without it every bone starts from the identity.\n"
          "  -o OUT      write the dump to OUT instead of standard output\n",
          out);
}

static const char *const component_names[W3DC_BBA_NUM_COMPONENTS] = {
    "tx", "ty", "tz", "r1", "r2", "r3", "sx", "sy", "sz",
    "sox", "soy", "soz", "soa", "cx", "cy", "cz"};
static const char *const class_names[W3DC_BBA_NUM_CLASSES] = {"T", "R", "S", "SOA", "SOR", "C"};

static void print_doubles(FILE *out, const char *label, const double *v, int n)
{
    fprintf(out, " %s", label);
    for (int i = 0; i < n; i++)
        fprintf(out, " %.9g", v[i]);
}

static void print_header(FILE *out, const struct w3dc_bba_header *h, size_t file_size)
{
    fputs("# w3dc BBA dump (docs/DUMPS.md; floats %.9g)\n", out);
    fprintf(out, "file_size %zu\ncoding_mode %u\nframe_rate %u %u\noutput_frames %u\nbones %u\n",
            file_size, (unsigned)h->coding_mode, (unsigned)h->fps_num, (unsigned)h->fps_den,
            (unsigned)h->num_output_frames, (unsigned)h->num_bones);
    for (unsigned i = 0; i < h->num_bones; i++)
        fprintf(out, "bone %u id %u rotation_order %u\n", i, (unsigned)h->bones[i].id,
                (unsigned)h->bones[i].rotation_order);
    for (unsigned c = 0; h->coding_mode == W3DC_BBA_CODED && c < W3DC_BBA_NUM_CLASSES; c++) {
        fprintf(out, "quant %s nbits %u", class_names[c], (unsigned)h->quant.nbits[c]);
        if (c == W3DC_BBA_CLASS_T || c == W3DC_BBA_CLASS_S || c == W3DC_BBA_CLASS_C)
            fprintf(out, " min %.9g %.9g %.9g max %.9g %.9g %.9g", (double)h->quant.min[c][0],
                    (double)h->quant.min[c][1], (double)h->quant.min[c][2],
                    (double)h->quant.max[c][0], (double)h->quant.max[c][1],
                    (double)h->quant.max[c][2]);
        fputc('\n', out);
    }
}

static void print_frame(FILE *out, const struct w3dc_bba_header *h, const struct w3dc_bba_frame *f,
                        uint32_t k, size_t offset, size_t size)
{
    fprintf(out, "frame %u offset %zu size %zu", (unsigned)k, offset, size);
    if (f->skipped) {
        fprintf(out, " skipped %u\n", (unsigned)f->type);
        return;
    }
    fprintf(out, " type %s key_frame_index %u updates %u\n",
            f->type == W3DC_BBA_FRAME_I ? "I" : "P", (unsigned)f->key_frame_index,
            (unsigned)f->num_updates);
    for (unsigned i = 0; i < f->num_updates; i++) {
        const struct w3dc_bba_update *u = &f->updates[i];
        fprintf(out, "set %u", (unsigned)h->bones[u->bone].id);
        for (unsigned c = 0; c < W3DC_BBA_NUM_COMPONENTS; c++)
            if (u->mask >> c & 1u)
                fprintf(out, " %s=%.9g", component_names[c], u->value[c]);
        fputc('\n', out);
    }
}

static int print_poses(FILE *out, const struct w3dc_pose_clip *clip, int with_global)
{
    const struct w3dc_pose_skeleton *s = clip->skeleton;
    struct w3dc_pose_trs *pose = malloc(s->bone_count * sizeof *pose);
    w3dc_mat4 *global = malloc(s->bone_count * sizeof *global);
    int rc = -1;
    if (!pose || !global)
        goto done;
    for (uint32_t j = 0; j < clip->num_frames; j++) {
        w3dc_pose_clip_sample(clip, j, pose);
        w3dc_pose_matrices(s, pose, global, NULL);
        fprintf(out, "pose %u time %.9g\n", (unsigned)j,
                (double)j * clip->fps_den / clip->fps_num);
        for (size_t b = 0; b < s->bone_count; b++) {
            const struct w3dc_pose_trs *t = &pose[b];
            fprintf(out, "bone %d", (int)s->anm->bones[b].id);
            print_doubles(out, "translation", t->translation, 3);
            print_doubles(out, "rotation", t->rotation, 4);
            print_doubles(out, "scale", t->scale, 3);
            print_doubles(out, "scale_orientation", t->scale_orientation, 4);
            print_doubles(out, "center", t->center, 3);
            fputc('\n', out);
            if (with_global) {
                fputs("global", out);
                for (int i = 0; i < 16; i++)
                    fprintf(out, " %.9g", (double)global[b].m[i]);
                fputc('\n', out);
            }
        }
    }
    rc = 0;
done:
    free(pose);
    free(global);
    return rc;
}

/* Reads and validates the skeleton; bones is the caller's to free. */
static int load_anm(const char *path, struct w3dc_anm *anm, struct w3dc_anm_bone **bones)
{
    struct w3dc_anm_error err;
    unsigned char *data;
    size_t size, count;
    int r;
    if (w3dc_cli_read_file(path, &data, &size) != 0)
        return -1;
    r = w3dc_anm_probe(data, size, NULL, &count, &err);
    if (r == W3DC_ANM_OK) {
        *bones = calloc(count, sizeof **bones);
        r = *bones ? w3dc_anm_parse(data, size, NULL, *bones, count, anm, &err)
                   : W3DC_ANM_BUFFER_TOO_SMALL;
    }
    free(data);
    if (r != W3DC_ANM_OK) {
        fprintf(stderr, "w3dc decode: %s: %s: %s\n", path, w3dc_anm_strerror(r), err.message);
        return -1;
    }
    return 0;
}

/* Without --anm: one root bone per table entry, at the identity. */
static int flat_anm(const struct w3dc_bba_header *h, struct w3dc_anm *anm,
                    struct w3dc_anm_bone **bones)
{
    *bones = calloc(h->num_bones, sizeof **bones);
    if (!*bones)
        return -1;
    for (unsigned i = 0; i < h->num_bones; i++) {
        (*bones)[i].id = h->bones[i].id;
        (*bones)[i].parent = W3DC_ANM_NO_PARENT;
        (*bones)[i].xform = w3dc_xform_identity();
    }
    memset(anm, 0, sizeof *anm);
    anm->bones = *bones;
    anm->bone_count = h->num_bones;
    anm->skeleton_count = 1;
    anm->local_coordinates = 1;
    return 0;
}

/* The frames of the stream from data + pos on, each decoded, printed to
 * mem and added to clip, then the end checked: 0, or -1 (said why). */
static int dump_frames(FILE *mem, const char *path, struct w3dc_bba_decoder *dec,
                       const unsigned char *data, size_t size, size_t pos,
                       struct w3dc_pose_clip *clip)
{
    struct w3dc_pose_error perr;
    struct w3dc_bba_frame f;
    size_t used;
    int r;
    for (uint32_t k = 0; pos < size; pos += used, k++) {
        r = w3dc_bba_decode_frame(dec, data + pos, size - pos, &used, &f);
        if (r != W3DC_BBA_OK) {
            fprintf(stderr, "w3dc decode: %s: frame %u at offset %zu: %s\n", path, (unsigned)k,
                    pos, w3dc_bba_strerror(r == W3DC_BBA_NEED_MORE ? W3DC_BBA_TRUNCATED : r));
            return -1;
        }
        if (f.skipped)
            fprintf(stderr, "w3dc decode: %s: warning: frame %u has the reserved type %u: "
                    "skipped\n", path, (unsigned)k, (unsigned)f.type);
        print_frame(mem, &dec->header, &f, k, pos, used);
        if (w3dc_pose_clip_add_frame(clip, &f, &perr) != W3DC_POSE_OK) {
            fprintf(stderr, "w3dc decode: %s: frame %u: %s\n", path, (unsigned)k,
                    w3dc_pose_strerror(perr.result));
            return -1;
        }
    }
    r = w3dc_bba_decoder_finish(dec);
    if (r != W3DC_BBA_OK) {
        fprintf(stderr, "w3dc decode: %s: %s\n", path, w3dc_bba_strerror(r));
        return -1;
    }
    return 0;
}

int w3dc_decode_bba(int argc, char **argv)
{
    const char *path = argv[1], *out_path = NULL, *anm_path = NULL;
    struct w3dc_bba_decoder *dec = calloc(1, sizeof *dec);
    struct w3dc_anm anm;
    struct w3dc_anm_bone *bones = NULL;
    struct w3dc_pose_skeleton skel = {0};
    struct w3dc_pose_clip clip = {0};
    struct w3dc_pose_error perr;
    unsigned char *data = NULL;
    size_t size, pos = 0;
    char *text = NULL;
    size_t text_size = 0;
    FILE *mem = NULL, *out = NULL;
    int rc = 1, r;

    for (int i = 2; i < argc; i++) {
        if (w3dc_cli_is_help(argv[i])) {
            usage(stdout);
            free(dec);
            return 0;
        } else if (strcmp(argv[i], "--anm") == 0 && i + 1 < argc) {
            anm_path = argv[++i];
        } else if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
            out_path = argv[++i];
        } else {
            usage(stderr);
            free(dec);
            return 2;
        }
    }
    if (!dec || w3dc_cli_read_file(path, &data, &size) != 0)
        goto done;
    r = w3dc_bba_decoder_init(dec, data, size, NULL, &pos);
    if (r != W3DC_BBA_OK) {
        fprintf(stderr, "w3dc decode: %s: header: %s\n", path,
                w3dc_bba_strerror(r == W3DC_BBA_NEED_MORE ? W3DC_BBA_TRUNCATED : r));
        goto done;
    }
    if (anm_path ? load_anm(anm_path, &anm, &bones) != 0 : flat_anm(&dec->header, &anm, &bones) != 0)
        goto done;
    if (w3dc_pose_skeleton_init(&skel, &anm, &perr) != W3DC_POSE_OK ||
        w3dc_pose_clip_init(&clip, &skel, &dec->header, 0, &perr) != W3DC_POSE_OK) {
        fprintf(stderr, "w3dc decode: %s: %s (%s)\n", anm_path ? anm_path : path,
                w3dc_pose_strerror(perr.result), w3dc_anm_strerror(perr.anm_result));
        goto done;
    }
    if (clip.unknown_bones)
        fprintf(stderr, "w3dc decode: %s: warning: %u bones of the stream are not in %s\n",
                path, (unsigned)clip.unknown_bones, anm_path);
    /* the dump goes to memory first: a refused stream prints nothing */
    if (!(mem = open_memstream(&text, &text_size)))
        goto done;
    print_header(mem, &dec->header, size);
    if (dump_frames(mem, path, dec, data, size, pos, &clip) != 0)
        goto done;
    r = print_poses(mem, &clip, anm_path != NULL);
    fputs("end\n", mem);
    if (fclose(mem) != 0 || r != 0) {
        mem = NULL;
        fprintf(stderr, "w3dc decode: %s: out of memory\n", path);
        goto done;
    }
    mem = NULL;
    if (!(out = w3dc_cli_open_output(out_path)))
        goto done;
    rc = fwrite(text, 1, text_size, out) == text_size && fflush(out) == 0 ? 0 : 1;
done:
    if (mem)
        fclose(mem);
    if (out && out != stdout && fclose(out) != 0)
        rc = 1;
    free(text);
    w3dc_pose_clip_free(&clip);
    w3dc_pose_skeleton_free(&skel);
    if (dec)
        w3dc_bba_decoder_free(dec);
    free(dec);
    free(bones);
    free(data);
    return rc;
}

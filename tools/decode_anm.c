/* w3dc decode FILE.anm [--lenient] [-o OUT]: the ANM skeleton dump of
 * docs/DUMPS.md: a header, then each bone in file order with its 17
 * transform fields and its global bind matrix. */
#include <stdlib.h>
#include <string.h>

#include "anm.h"
#include "cli.h"
#include "commands.h"

static void usage(FILE *out)
{
    fputs("usage: w3dc decode FILE.anm [--lenient] [-o OUT]\n\n"
          "Reads an ANM skeleton (ANM.md §4) and prints it as text (docs/DUMPS.md):\n"
          "  file_size N, byte_order big|little, local_coordinates 0|1, skeletons N,\n"
          "  bones N, tolerated (what --lenient let through, or none), then per bone in\n"
          "  file order:\n"
          "    bone INDEX id BONEID parent PARENTID skeleton S\n"
          "    rotation X Y Z ANGLE / scale_orientation X Y Z ANGLE / center X Y Z /\n"
          "    translation X Y Z / scale X Y Z      (the TransformAtom's 17 floats)\n"
          "    global M0 ... M15   (bind-pose model matrix, column-major as WebGL)\n"
          "  and a last line 'end'.  Floats are %.9g (exact float32 round trip).\n\n"
          "  --lenient  read legacy files as ANM.md §4.2 allows (little-endian, other\n"
          "             tags, trailing bytes, orphan bones as roots)\n"
          "  -o OUT     write the dump to OUT instead of standard output\n",
          out);
}

static void print_floats(FILE *out, const char *label, const float *v, int n)
{
    fputs(label, out);
    for (int i = 0; i < n; i++)
        fprintf(out, " %.9g", (double)v[i]);
    fputc('\n', out);
}

static void dump(FILE *out, const struct w3dc_anm *anm, const w3dc_mat4 *global,
                 size_t file_size)
{
    static const struct {
        unsigned bit;
        const char *name;
    } tolerated[] = {
        {W3DC_ANM_TOLERATED_LITTLE_ENDIAN, "little_endian"},
        {W3DC_ANM_TOLERATED_TAGS, "tags"},
        {W3DC_ANM_TOLERATED_TRAILING_BYTES, "trailing_bytes"},
        {W3DC_ANM_TOLERATED_SKELETON_COUNT, "skeleton_count"},
        {W3DC_ANM_TOLERATED_PARENTS, "parents"},
    };
    fputs("# w3dc ANM dump (docs/DUMPS.md; floats %.9g)\n", out);
    fprintf(out, "file_size %zu\nbyte_order %s\nlocal_coordinates %u\nskeletons %u\nbones %zu\n",
            file_size, anm->tolerated & W3DC_ANM_TOLERATED_LITTLE_ENDIAN ? "little" : "big",
            (unsigned)anm->local_coordinates, (unsigned)anm->skeleton_count, anm->bone_count);
    fputs("tolerated", out);
    if (!anm->tolerated)
        fputs(" none", out);
    for (size_t i = 0; i < sizeof tolerated / sizeof *tolerated; i++)
        if (anm->tolerated & tolerated[i].bit)
            fprintf(out, " %s", tolerated[i].name);
    fputc('\n', out);
    for (size_t i = 0; i < anm->bone_count; i++) {
        const struct w3dc_anm_bone *b = &anm->bones[i];
        fprintf(out, "bone %zu id %d parent %d skeleton %u\n", i, (int)b->id, (int)b->parent,
                (unsigned)b->skeleton);
        print_floats(out, "rotation", b->xform.rotation, 4);
        print_floats(out, "scale_orientation", b->xform.scale_orientation, 4);
        print_floats(out, "center", b->xform.center, 3);
        print_floats(out, "translation", b->xform.translation, 3);
        print_floats(out, "scale", b->xform.scale, 3);
        print_floats(out, "global", global[i].m, 16);
    }
    fputs("end\n", out);
}

int w3dc_decode_anm(int argc, char **argv)
{
    const char *path = argv[1], *out_path = NULL;
    struct w3dc_anm_options opt = {0};
    struct w3dc_anm_error err;
    struct w3dc_anm anm;
    struct w3dc_anm_bone *bones = NULL;
    w3dc_mat4 *mats = NULL;
    unsigned char *data = NULL;
    size_t size, count;
    FILE *out = NULL;
    int rc = 1;

    for (int i = 2; i < argc; i++) {
        if (w3dc_cli_is_help(argv[i])) {
            usage(stdout);
            return 0;
        } else if (strcmp(argv[i], "--lenient") == 0) {
            opt.lenient = 1;
        } else if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
            out_path = argv[++i];
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (w3dc_cli_read_file(path, &data, &size) != 0)
        return 1;
    if (w3dc_anm_probe(data, size, &opt, &count, &err))
        goto bad;
    /* local, global and inverse bind: three matrices per bone. */
    bones = calloc(count, sizeof *bones);
    mats = calloc(3 * count, sizeof *mats);
    if (!bones || !mats) {
        fprintf(stderr, "w3dc decode: %s: out of memory\n", path);
        goto done;
    }
    if (w3dc_anm_parse(data, size, &opt, bones, count, &anm, &err) ||
        w3dc_anm_bind(&anm, mats, mats + count, mats + 2 * count, &err))
        goto bad;
    if (!(out = w3dc_cli_open_output(out_path)))
        goto done;
    dump(out, &anm, mats + count, size);
    rc = ferror(out) ? 1 : 0;
    if (out != stdout && fclose(out) != 0)
        rc = 1;
    goto done;
bad:
    fprintf(stderr, "w3dc decode: %s: %s: %s\n", path, w3dc_anm_strerror(err.result),
            err.message);
done:
    free(mats);
    free(bones);
    free(data);
    return rc;
}

/* w3dc pose PACKAGE.json --time T [--shape N] [--clamp] [-o OUT]: the
 * skinned vertex positions of one shape at time T, in object space.  The
 * ground truth the server's and the viewer's skinning are compared with:
 * everything goes through the C decoders (sc3dmc, anm, bba) and pose.h. */
#include <errno.h>
#include <libgen.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "anm.h"
#include "bba.h"
#include "cli.h"
#include "commands.h"
#include "package.h"
#include "pose.h"
#include "sc3dmc.h"

static void usage(FILE *out)
{
    fputs("usage: w3dc pose PACKAGE.json --time T [--shape N] [--clamp] [-o OUT]\n\n"
          "Decodes shape N (default 0) of the package: its mesh (.s3d), and when it is\n"
          "animated its skeleton (.anm) and first animation stream (bba_streams[0]);\n"
          "poses the skeleton at T seconds (BBA.md §5.6: the clip loops, the last\n"
          "frame holds until the wrap to frame 0; --clamp stops at the last frame\n"
          "instead), skins the vertices with their Table 1 bone weights (BBA.md §6.5)\n"
          "and applies the shape's transform.  Prints one line 'x y z' (%.9g) per\n"
          "vertex, in decoded vertex order.  A shape without animation prints its\n"
          "bind pose.\n\n"
          "  --time T   seconds from the start of the clip (required)\n"
          "  --shape N  the shape index in object.shapes\n"
          "  --clamp    do not loop: times past the end show the last frame\n"
          "  -o OUT     write to OUT instead of standard output\n",
          out);
}

/* The skeleton and first clip of an animated shape. */
struct rig {
    struct w3dc_anm anm;
    struct w3dc_anm_bone *bones;
    struct w3dc_pose_skeleton skeleton;
    struct w3dc_pose_clip clip;
};

static void rig_free(struct rig *r)
{
    w3dc_pose_clip_free(&r->clip);
    w3dc_pose_skeleton_free(&r->skeleton);
    free(r->bones);
}

static int read_named(const char *dir, const char *url, unsigned char **data, size_t *size)
{
    char path[4096];
    if (w3dc_package_resolve(dir, url, path, sizeof path) != W3DC_PACKAGE_OK) {
        fprintf(stderr, "w3dc pose: %s: not a file name the package may use\n", url);
        return -1;
    }
    return w3dc_cli_read_file(path, data, size);
}

static int rig_load(struct rig *r, const char *dir, const struct w3dc_package_animation *a)
{
    struct w3dc_anm_error aerr = {0};
    struct w3dc_pose_error perr = {0};
    unsigned char *data = NULL;
    size_t size, count;
    int rc = -1;
    if (read_named(dir, a->anm_filename, &data, &size) != 0)
        return -1;
    if (w3dc_anm_probe(data, size, NULL, &count, &aerr) != W3DC_ANM_OK ||
        !(r->bones = calloc(count, sizeof *r->bones)) ||
        w3dc_anm_parse(data, size, NULL, r->bones, count, &r->anm, &aerr) != W3DC_ANM_OK) {
        fprintf(stderr, "w3dc pose: %s: %s\n", a->anm_filename,
                aerr.result ? aerr.message : "out of memory");
        goto done;
    }
    if (w3dc_pose_skeleton_init(&r->skeleton, &r->anm, &perr) != W3DC_POSE_OK) {
        fprintf(stderr, "w3dc pose: %s: %s (%s)\n", a->anm_filename,
                w3dc_pose_strerror(perr.result), w3dc_anm_strerror(perr.anm_result));
        goto done;
    }
    free(data);
    data = NULL;
    if (a->stream_count == 0) {
        rc = 0; /* a skeleton without clips: the initial pose */
        goto done;
    }
    if (read_named(dir, a->streams[0].file_name, &data, &size) != 0)
        goto done;
    if (w3dc_pose_clip_decode(&r->clip, &r->skeleton, data, size, NULL, &perr) != W3DC_POSE_OK) {
        fprintf(stderr, "w3dc pose: %s: %s: frame %u: %s\n", a->streams[0].file_name,
                w3dc_pose_strerror(perr.result), (unsigned)perr.frame,
                w3dc_bba_strerror(perr.bba_result));
        goto done;
    }
    if (r->clip.unknown_bones)
        fprintf(stderr, "w3dc pose: warning: %u bones of %s are not in %s\n",
                (unsigned)r->clip.unknown_bones, a->streams[0].file_name, a->anm_filename);
    rc = 0;
done:
    free(data);
    return rc;
}

/* Skins mesh positions in place at time t. */
static int skin_mesh(struct rig *r, const struct w3dc_sc3dmc_mesh *mesh, float *pos, double t,
                     int loop)
{
    size_t n = r->skeleton.bone_count, nv = mesh->ncoord, dropped;
    struct w3dc_sc3dmc_error err;
    struct w3dc_pose_trs *pose = malloc(n * sizeof *pose);
    w3dc_mat4 *mats = malloc(2 * n * sizeof *mats);
    uint16_t *joints = malloc(4 * nv * sizeof *joints + 1);
    float *weights = malloc(4 * nv * sizeof *weights + 1);
    int rc = -1;
    if (!pose || !mats || !joints || !weights) {
        fputs("w3dc pose: out of memory\n", stderr);
        goto done;
    }
    /* joints are boneIDs (BBA.md §6.5): not checked against a count here */
    if (w3dc_sc3dmc_vertex_layout(mesh, NULL, 0, 0, NULL, joints, weights, &err) != 0) {
        fprintf(stderr, "w3dc pose: bone weights: %s\n", err.message);
        goto done;
    }
    if (r->clip.skeleton)
        w3dc_pose_clip_sample(&r->clip, w3dc_pose_clip_frame_at(&r->clip, t, loop), pose);
    else /* no clip: the initial pose */
        memcpy(pose, r->skeleton.initial, n * sizeof *pose);
    w3dc_pose_matrices(&r->skeleton, pose, mats, mats + n);
    dropped = w3dc_pose_skin(&r->skeleton, mats + n, NULL, nv, pos, NULL, joints, weights, pos,
                             NULL);
    if (dropped)
        fprintf(stderr, "w3dc pose: warning: %zu bone weights name no bone of the skeleton\n",
                dropped);
    rc = 0;
done:
    free(pose);
    free(mats);
    free(joints);
    free(weights);
    return rc;
}

/* Each vertex of mesh placed by the shape's transform (column-major 4x4),
 * a line "x y z" each. */
static void print_placed(FILE *out, const double *m, const struct w3dc_sc3dmc_mesh *mesh)
{
    for (uint32_t v = 0; v < mesh->ncoord; v++) {
        const float *p = mesh->coords + 3 * (size_t)v;
        double q[3];
        for (int r = 0; r < 3; r++)
            q[r] = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r];
        fprintf(out, "%.9g %.9g %.9g\n", q[0], q[1], q[2]);
    }
}

int w3dc_cmd_pose(int argc, char **argv)
{
    const char *pkg_path = NULL, *out_path = NULL;
    struct w3dc_package pkg = {0};
    struct w3dc_package_report report;
    struct w3dc_sc3dmc_mesh mesh = {0};
    struct w3dc_sc3dmc_error serr;
    struct rig rig;
    const struct w3dc_package_shape *shape;
    unsigned char *data = NULL;
    char *dir_copy = NULL, *end;
    size_t size;
    double t = NAN;
    long shape_index = 0;
    int loop = 1, rc = 1, pr, have_rig = 0;
    FILE *out = NULL;

    memset(&rig, 0, sizeof rig);
    for (int i = 1; i < argc; i++) {
        if (w3dc_cli_is_help(argv[i])) {
            usage(stdout);
            return 0;
        } else if (strcmp(argv[i], "--time") == 0 && i + 1 < argc) {
            errno = 0;
            t = strtod(argv[++i], &end);
            if (errno || *end || end == argv[i] || !isfinite(t))
                t = NAN;
        } else if (strcmp(argv[i], "--shape") == 0 && i + 1 < argc) {
            shape_index = strtol(argv[++i], &end, 10);
            if (*end || end == argv[i] || shape_index < 0)
                shape_index = -1;
        } else if (strcmp(argv[i], "--clamp") == 0) {
            loop = 0;
        } else if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
            out_path = argv[++i];
        } else if (!pkg_path && argv[i][0] != '-') {
            pkg_path = argv[i];
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (!pkg_path || isnan(t) || shape_index < 0) {
        usage(stderr);
        return 2;
    }
    if (w3dc_cli_read_file(pkg_path, &data, &size) != 0)
        return 1;
    pr = w3dc_package_parse((const char *)data, size, NULL, &pkg, &report);
    if (pr != W3DC_PACKAGE_OK) {
        fprintf(stderr, "w3dc pose: %s: %s", pkg_path, w3dc_package_strerror(pr));
        if (report.count)
            fprintf(stderr, ": %s%s%s", report.items[0].path, *report.items[0].path ? ": " : "",
                    report.items[0].message);
        fputc('\n', stderr);
        goto done;
    }
    free(data);
    data = NULL;
    if ((size_t)shape_index >= pkg.shape_count) {
        fprintf(stderr, "w3dc pose: %s: no shape %ld (%zu shapes)\n", pkg_path, shape_index,
                pkg.shape_count);
        goto done;
    }
    shape = &pkg.shapes[shape_index];
    if (!(dir_copy = strdup(pkg_path)))
        goto done;
    if (read_named(dirname(dir_copy), shape->filename, &data, &size) != 0)
        goto done;
    if (w3dc_sc3dmc_decode(data, size, NULL, NULL, &mesh, &serr) != W3DC_SC3DMC_OK) {
        fprintf(stderr, "w3dc pose: %s: %s\n", shape->filename, serr.message);
        goto done;
    }
    if (shape->animation) {
        free(dir_copy);
        if (!(dir_copy = strdup(pkg_path)))
            goto done;
        have_rig = 1;
        if (rig_load(&rig, dirname(dir_copy), shape->animation) != 0 ||
            skin_mesh(&rig, &mesh, mesh.coords, t, loop) != 0)
            goto done;
    }
    if (!(out = w3dc_cli_open_output(out_path)))
        goto done;
    print_placed(out, shape->transform, &mesh);
    rc = ferror(out) ? 1 : 0;
done:
    if (out && out != stdout && fclose(out) != 0)
        rc = 1;
    if (have_rig)
        rig_free(&rig);
    w3dc_sc3dmc_mesh_free(&mesh);
    w3dc_package_free(&pkg);
    free(dir_copy);
    free(data);
    return rc;
}

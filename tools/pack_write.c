/* w3dc pack, step 2: the scene -> the package's files, through the codecs
 * of decoders/ (SC3DMC, ANM, BBA, the JSON package).
 *
 * Nothing half-made is ever visible: every file goes into a folder beside
 * OUTDIR ("OUTDIR.tmp<pid>"), which replaces OUTDIR in one rename at the end
 * (RENAME_EXCHANGE when OUTDIR exists, then the old files are removed).  On
 * any failure the temporary folder is removed and OUTDIR is untouched. */
#include "pack.h"

#include <errno.h>
#include <dirent.h>
#include <fcntl.h>
#include <ftw.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "anm.h"
#include "bba.h"
#include "cli.h"
#include "package.h"
#include "sc3dmc.h"

/* SC3DMC.md §11, the literal Table 1 layout: one float attribute of the
 * Table 1 count, each component with its own range, differential
 * prediction, 12 bits (bone indices round exactly while 2^12 - 1 >= the
 * index range; weights keep 1/4095). */
#define TABLE1_QBITS 12

struct writer {
    const struct w3dc_pack_options *opt;
    struct w3dc_pack_scene *scene;
    struct w3dc_pack_output *out;
    struct w3dc_pack_log *log;
    char *dir;        /* the temporary folder */
};

static char *file_name(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static char *file_name(const char *fmt, ...)
{
    va_list ap;
    char *s = NULL;
    va_start(ap, fmt);
    if (vasprintf(&s, fmt, ap) < 0)
        s = NULL;
    va_end(ap);
    return s;
}

/* Writes name into the temporary folder and adds its size to *total. */
static int put_file(struct writer *w, const char *name, const void *data, size_t size,
                    size_t *total)
{
    char *path = file_name("%s/%s", w->dir, name);
    int rc;
    if (!path) {
        w3dc_pack_error(w->log, "out of memory");
        return -1;
    }
    rc = w3dc_cli_write_file(path, data, size);
    free(path);
    if (rc < 0) {
        w->log->errors++;  /* w3dc_cli_write_file said why */
        return -1;
    }
    *total += size;
    return 0;
}


/* The Table 1 count of a shape (seed, Table 1): 0 one sub-mesh, no
 * weights; 1 sub-meshes; 8 weights; 9 both. */
static uint32_t table1_count(const struct w3dc_pack_shape *s)
{
    return (s->joints ? 8 : 0) + (s->nsubmeshes > 1 ? 1 : 0);
}

static int write_mesh(struct writer *w, struct w3dc_pack_shape *s, uint32_t index)
{
    const struct w3dc_pack_options *opt = w->opt;
    struct w3dc_sc3dmc_float_attr floats[2];
    struct w3dc_sc3dmc_mesh mesh = {0};
    struct w3dc_sc3dmc_encode_params params = W3DC_SC3DMC_ENCODE_DEFAULTS;
    struct w3dc_sc3dmc_encode_report report = {0};
    struct w3dc_sc3dmc_error err = {0};
    unsigned char *stream = NULL;
    size_t size = 0;
    uint32_t count = table1_count(s);
    float *table1 = NULL;
    int rc = -1;

    memset(floats, 0, sizeof floats);
    mesh.ncoord = mesh.nnormal = s->nvertices;
    mesh.ntriangles = s->ntriangles;
    mesh.coords = s->positions;
    mesh.normals = s->normals;
    mesh.triangles = s->triangles;
    mesh.floats = floats;
    if (s->texcoords)
        floats[mesh.nfloat++] = (struct w3dc_sc3dmc_float_attr){
            .dim = 2, .type = W3DC_SC3DMC_FLOAT_TEXCOORD, .qbits = opt->texcoord_qbits,
            .pred = W3DC_SC3DMC_PRED_PARALLELOGRAM, .qmode = W3DC_SC3DMC_QMODE_DEFAULT,
            .data = s->texcoords};
    if (count) {
        table1 = w3dc_pack_calloc(s->nvertices, count * sizeof(float));
        if (!table1) {
            w3dc_pack_error(w->log, "out of memory");
            return -1;
        }
        for (uint32_t v = 0; v < s->nvertices; v++) {
            float *t = table1 + (size_t)count * v;
            if (s->joints)
                for (int k = 0; k < 4; k++) {
                    t[k] = s->joints[4 * (size_t)v + k];
                    t[4 + k] = s->weights[4 * (size_t)v + k];
                }
            if (count & 1)
                t[count - 1] = (float)s->submesh[v];
        }
        floats[mesh.nfloat++] = (struct w3dc_sc3dmc_float_attr){
            .dim = count, .type = W3DC_SC3DMC_FLOAT_UNKNOWN, .qbits = TABLE1_QBITS,
            .pred = W3DC_SC3DMC_PRED_DIFFERENTIAL, .qmode = W3DC_SC3DMC_QMODE_SEPARATE,
            .data = table1};
    }
    params.coord_qbits = opt->coord_qbits;
    params.normal_qbits = opt->normal_qbits;
    int r = w3dc_sc3dmc_encode(&mesh, &params, &stream, &size, &report, &err);
    if (r != W3DC_SC3DMC_OK) {
        w3dc_pack_error(w->log, "shape '%s': SC3DMC encoder: %s", s->name,
                        err.message[0] ? err.message : w3dc_sc3dmc_strerror(r));
        goto out;
    }
    if (report.dropped_triangles) {
        w->scene->stats.dropped_triangles += report.dropped_triangles;
        w3dc_pack_warn(w->log, "shape '%s': %u triangles repeating a vertex dropped", s->name,
                       report.dropped_triangles);
    }
    s->file = file_name("%s_%u.s3d", w->scene->name, index);
    if (!s->file) {
        w3dc_pack_error(w->log, "out of memory");
        goto out;
    }
    rc = put_file(w, s->file, stream, size, &w->out->mesh_bytes);
out:
    free(stream);
    free(table1);
    return rc;
}

/* ANM.md §4.3: an SFRotation with the axis normalised, the angle in (-pi, pi]. */
static void axis_angle(const float q[4], float out[4])
{
    double s = sqrt((double)q[0] * q[0] + (double)q[1] * q[1] + (double)q[2] * q[2]);
    if (s < 1e-12) {
        out[0] = 0, out[1] = 0, out[2] = 1, out[3] = 0;
        return;
    }
    double angle = 2 * atan2(s, q[3]);
    if (angle > M_PI)
        angle -= 2 * M_PI;
    out[0] = (float)(q[0] / s), out[1] = (float)(q[1] / s), out[2] = (float)(q[2] / s);
    out[3] = (float)angle;
}

static int write_skeleton(struct writer *w, uint32_t index, char **file)
{
    struct w3dc_pack_scene *sc = w->scene;
    struct w3dc_anm_bone *bones = w3dc_pack_calloc(sc->nbones, sizeof *bones);
    struct w3dc_anm anm = {bones, sc->nbones, 1, 1, 0};
    struct w3dc_anm_error err = {0};
    unsigned char *data = NULL;
    size_t size;
    int rc = -1;
    if (!bones)
        goto no_memory;
    for (uint32_t i = 0; i < sc->nbones; i++) {
        const struct w3dc_pack_trs *x = &sc->bones[i].initial;
        bones[i].id = (int32_t)i;  /* dense, parents first (ANM.md §4.3) */
        bones[i].parent = sc->bones[i].parent < 0 ? W3DC_ANM_NO_PARENT : sc->bones[i].parent;
        bones[i].xform = w3dc_xform_identity();
        axis_angle(x->r, bones[i].xform.rotation);
        memcpy(bones[i].xform.translation, x->t, sizeof x->t);
        memcpy(bones[i].xform.scale, x->s, sizeof x->s);
    }
    size = w3dc_anm_write_size(&anm);
    data = malloc(size);
    if (!data)
        goto no_memory;
    int r = w3dc_anm_write(&anm, data, size, NULL, &err);
    if (r != W3DC_ANM_OK) {
        w3dc_pack_error(w->log, "skeleton: ANM writer: %s",
                        err.message[0] ? err.message : w3dc_anm_strerror(r));
        goto out;
    }
    *file = file_name("%s_%u.anm", sc->name, index);
    if (!*file)
        goto no_memory;
    rc = put_file(w, *file, data, size, &w->out->skeleton_bytes);
    goto out;
no_memory:
    w3dc_pack_error(w->log, "out of memory");
out:
    free(data);
    free(bones);
    return rc;
}

static struct w3dc_bba_trs bba_trs(const struct w3dc_pack_trs *x)
{
    struct w3dc_bba_trs b;
    for (int k = 0; k < 3; k++) {
        b.translation[k] = x->t[k];
        b.scale[k] = x->s[k];
    }
    for (int k = 0; k < 4; k++)
        b.rotation[k] = x->r[k];
    return b;
}

static int write_clip(struct writer *w, struct w3dc_pack_clip *clip, uint32_t shape, uint32_t k)
{
    struct w3dc_pack_scene *sc = w->scene;
    uint16_t *ids = w3dc_pack_calloc(sc->nbones, sizeof *ids);
    struct w3dc_bba_trs *initial = w3dc_pack_calloc(sc->nbones, sizeof *initial);
    struct w3dc_bba_trs *samples = w3dc_pack_calloc((size_t)clip->nframes * sc->nbones,
                                                    sizeof *samples);
    struct w3dc_bba_buffer buf = {0};
    struct w3dc_bba_encode_options eo = W3DC_BBA_ENCODE_DEFAULTS;
    int rc = -1;
    if (!ids || !initial || !samples) {
        w3dc_pack_error(w->log, "out of memory");
        goto out;
    }
    for (uint32_t b = 0; b < sc->nbones; b++) {
        ids[b] = (uint16_t)b;
        initial[b] = bba_trs(&sc->bones[b].initial);
    }
    for (size_t i = 0; i < (size_t)clip->nframes * sc->nbones; i++)
        samples[i] = bba_trs(&clip->frames[i]);
    struct w3dc_bba_animation anim = {(uint16_t)sc->nbones, ids, NULL, initial,
                                      clip->nframes, samples, clip->fps, 1};
    eo.intra_interval = clip->fps;  /* a random-access point every second */
    int r = w3dc_bba_encode_animation(&anim, &eo, &buf, NULL);
    if (r != W3DC_BBA_OK) {
        w3dc_pack_error(w->log, "clip '%s': BBA encoder: %s", clip->name, w3dc_bba_strerror(r));
        goto out;
    }
    clip->file = file_name("%s_%u_%u.bba", sc->name, shape, k);
    if (!clip->file) {
        w3dc_pack_error(w->log, "out of memory");
        goto out;
    }
    rc = put_file(w, clip->file, buf.data, buf.size, &w->out->animation_bytes);
out:
    w3dc_bba_buffer_free(&buf);
    free(samples);
    free(initial);
    free(ids);
    return rc;
}

/* A float as the shortest decimal that reads back as the same float, so
 * that 0.2f is written 0.2, not 0.20000000298023224. */
static double tidy(float v)
{
    char text[32];
    for (int digits = 6; digits < 9; digits++) {
        snprintf(text, sizeof text, "%.*g", digits, (double)v);
        if ((float)strtod(text, NULL) == v)
            break;
    }
    return strtod(text, NULL);
}

/* The JSON package (seed §3) through decoders/package.h, validated as a
 * reader will validate it. */
static int write_json(struct writer *w, char *anm_file)
{
    struct w3dc_pack_scene *sc = w->scene;
    struct w3dc_package pkg = {0};
    struct w3dc_package_options po = {0};
    struct w3dc_package_report report = {0};
    struct w3dc_package_animation anim = {anm_file, NULL, 0, NULL};
    char *text = NULL, *file = NULL;
    size_t size = 0;
    int rc = -1;
    pkg.name = sc->name;
    pkg.shape_count = sc->nshapes;
    pkg.shapes = w3dc_pack_calloc(sc->nshapes, sizeof *pkg.shapes);
    anim.stream_count = sc->nclips;
    anim.streams = w3dc_pack_calloc(sc->nclips, sizeof *anim.streams);
    if (!pkg.shapes || !anim.streams)
        goto no_memory;
    for (uint32_t k = 0; k < sc->nclips; k++)
        anim.streams[k] = (struct w3dc_package_stream){sc->clips[k].name, sc->clips[k].file, NULL};
    for (uint32_t i = 0; i < sc->nshapes; i++) {
        const struct w3dc_pack_shape *s = &sc->shapes[i];
        const struct w3dc_pack_shape *src = s->instance >= 0 ? &sc->shapes[s->instance] : s;
        struct w3dc_package_shape *ps = &pkg.shapes[i];
        ps->filename = src->file;
        for (int k = 0; k < 16; k++)
            ps->transform[k] = tidy(s->transform[k]);
        ps->material_count = src->nsubmeshes;
        ps->materials = w3dc_pack_calloc(src->nsubmeshes, sizeof *ps->materials);
        if (!ps->materials)
            goto no_memory;
        for (uint32_t m = 0; m < src->nsubmeshes; m++) {
            const struct w3dc_pack_material *pm = &src->materials[m];
            struct w3dc_package_material *mm = &ps->materials[m];
            *mm = w3dc_package_material_default();
            mm->texture = pm->texture >= 0 ? sc->textures[pm->texture].name : NULL;
            for (int c = 0; c < 3; c++) {
                mm->diffuse[c] = tidy(pm->diffuse[c]);
                mm->emissive[c] = tidy(pm->emissive[c]);
                mm->specular[c] = tidy(pm->specular[c]);
            }
            mm->ambient = tidy(pm->ambient);
            mm->shininess = tidy(pm->shininess);
            mm->transparency = tidy(pm->transparency);
        }
        if ((int)i == sc->animated && anm_file)
            ps->animation = &anim;
    }
    po.strict = w->opt->strict;
    if (w3dc_package_validate(&pkg, &po, &report) != W3DC_PACKAGE_OK) {
        w3dc_pack_error(w->log, "package: %s: %s", report.count ? report.items[0].path : "",
                        report.count ? report.items[0].message : "invalid");
        goto out;
    }
    if (w3dc_package_write(&pkg, &text, &size) != W3DC_PACKAGE_OK)
        goto no_memory;
    file = file_name("%s.json", sc->name);
    if (!file)
        goto no_memory;
    rc = put_file(w, file, text, size, &w->out->json_bytes);
    goto out;
no_memory:
    w3dc_pack_error(w->log, "out of memory");
out:
    for (uint32_t i = 0; pkg.shapes && i < sc->nshapes; i++)
        free(pkg.shapes[i].materials);
    free(pkg.shapes);
    free(anim.streams);
    free(text);
    free(file);
    return rc;
}

/* ---- the package folder ---- */

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st, (void)flag, (void)ftw;
    return remove(path);
}

static void remove_tree(const char *path)
{
    nftw(path, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
}

/* mkdir -p of the folder that holds path. */
static int make_parents(char *path)
{
    for (char *p = strchr(path + 1, '/'); p; p = strchr(p + 1, '/')) {
        *p = 0;
        int rc = mkdir(path, 0755);
        *p = '/';
        if (rc != 0 && errno != EEXIST)
            return -1;
    }
    return 0;
}

/* OUTDIR may be replaced when it is empty or holds a package (a .json). */
static int replaceable(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int empty = 1, package = 0;
    if (!d)
        return 0;
    while ((e = readdir(d)) != NULL) {
        size_t n = strlen(e->d_name);
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        empty = 0;
        if (n > 5 && strcmp(e->d_name + n - 5, ".json") == 0)
            package = 1;
    }
    closedir(d);
    return empty || package;
}

static int publish(struct writer *w, const char *outdir)
{
    struct stat st;
    if (lstat(outdir, &st) != 0) {
        if (rename(w->dir, outdir) == 0)
            return 0;
        w3dc_pack_error(w->log, "%s: %s", outdir, strerror(errno));
        return -1;
    }
    if (!S_ISDIR(st.st_mode) || !replaceable(outdir)) {
        w3dc_pack_error(w->log, "%s exists and is not a package folder: not replacing it", outdir);
        return -1;
    }
    if (renameat2(AT_FDCWD, w->dir, AT_FDCWD, outdir, RENAME_EXCHANGE) == 0) {
        remove_tree(w->dir);  /* now the old package */
        return 0;
    }
    if (errno != EINVAL && errno != ENOSYS) {
        w3dc_pack_error(w->log, "%s: %s", outdir, strerror(errno));
        return -1;
    }
    /* A file system without RENAME_EXCHANGE: the old package goes aside
     * first, so OUTDIR is missing (never half-made) for an instant. */
    char *old = file_name("%s.old%ld", outdir, (long)getpid());
    if (!old || rename(outdir, old) != 0 || rename(w->dir, outdir) != 0) {
        w3dc_pack_error(w->log, "%s: %s", outdir, old ? strerror(errno) : "out of memory");
        if (old && access(outdir, F_OK) != 0)
            rename(old, outdir);
        free(old);
        return -1;
    }
    remove_tree(old);
    free(old);
    return 0;
}

int w3dc_pack_write(const struct w3dc_pack_options *opt, struct w3dc_pack_scene *sc,
                    struct w3dc_pack_output *out, struct w3dc_pack_log *log)
{
    struct writer w = {opt, sc, out, log, NULL};
    char *outdir = w3dc_pack_strdup(opt->outdir), *anm_file = NULL;
    int rc = -1, made = 0;
    if (!outdir)
        goto no_memory;
    for (size_t n = strlen(outdir); n > 1 && outdir[n - 1] == '/'; n--)
        outdir[n - 1] = 0;
    size_t n = strlen(outdir) + 32;
    w.dir = malloc(n);
    if (!w.dir)
        goto no_memory;
    snprintf(w.dir, n, "%s.tmp%ld", outdir, (long)getpid());
    remove_tree(w.dir);  /* a leftover of a killed run with our pid */
    if (make_parents(w.dir) < 0 || mkdir(w.dir, 0755) != 0) {
        w3dc_pack_error(log, "%s: %s", w.dir, strerror(errno));
        goto out;
    }
    made = 1;
    for (uint32_t i = 0; i < sc->nshapes; i++)
        if (sc->shapes[i].instance < 0 && write_mesh(&w, &sc->shapes[i], i) < 0)
            goto out;
    if (sc->animated >= 0 && sc->nbones > 0) {
        if (write_skeleton(&w, (uint32_t)sc->animated, &anm_file) < 0)
            goto out;
        for (uint32_t k = 0; k < sc->nclips; k++)
            if (write_clip(&w, &sc->clips[k], (uint32_t)sc->animated, k) < 0)
                goto out;
    }
    for (uint32_t i = 0; i < sc->ntextures; i++)
        if (put_file(&w, sc->textures[i].name, sc->textures[i].data, sc->textures[i].size,
                     &out->texture_bytes) < 0)
            goto out;
    if (write_json(&w, anm_file) < 0 || log->errors)
        goto out;
    if (publish(&w, outdir) < 0)
        goto out;
    made = 0;
    rc = 0;
    goto out;
no_memory:
    w3dc_pack_error(log, "out of memory");
out:
    if (made)
        remove_tree(w.dir);
    free(anm_file);
    free(w.dir);
    free(outdir);
    return rc;
}

/* w3dc check [--strict] PACKAGE.json...: validates packages and every file
 * they name, printing one line per problem ("FILE: PATH: message", PATH
 * being the JSON path of the field that names the file). */
#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "anm.h"
#include "bba.h"
#include "cli.h"
#include "commands.h"
#include "file.h"
#include "package.h"
#include "sc3dmc.h"

/* No stream a package names should be larger (the decoders' own limits
 * apply after this). */
#define MAX_FILE_BYTES ((size_t)512 << 20)

struct checker {
    const char *package;   /* the package's path, as given */
    char dir[PATH_MAX];    /* its folder, as given */
    char real_dir[PATH_MAX]; /* its folder, symlinks resolved */
    int problems;
    int files;
    /* The skeleton of the animated shape, for the mesh and BBA checks. */
    struct w3dc_anm anm;
    struct w3dc_anm_bone bones[W3DC_ANM_MAX_BONES];
    int has_skeleton;
};

__attribute__((format(printf, 3, 4)))
static void problem(struct checker *c, const char *path, const char *fmt, ...)
{
    va_list ap;
    printf("%s: %s%s", c->package, path, path[0] ? ": " : "");
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    putchar('\n');
    c->problems++;
}

/* Reads a regular file of at most MAX_FILE_BYTES; NULL with *why set. */
static unsigned char *read_regular(const char *path, size_t *size, const char **why)
{
    unsigned char *data;
    return w3dc_file_read(path, MAX_FILE_BYTES, 0, &data, size, NULL, why) == 0 ? data : NULL;
}

/* The bytes of the file that `url` names, if it exists, is a regular file
 * and stays inside the package folder once symlinks are resolved.  NULL
 * (with the problem reported) otherwise; a URL the package validation
 * refused is skipped silently, as it has its own line already. */
static unsigned char *load(struct checker *c, const char *path, const char *url, size_t *size)
{
    char joined[PATH_MAX], real[PATH_MAX];
    size_t n = strlen(c->real_dir);
    const char *why;
    unsigned char *data;
    if (!url || w3dc_package_url_problem(url))
        return NULL;
    if (w3dc_package_resolve(c->dir, url, joined, sizeof joined) != W3DC_PACKAGE_OK) {
        problem(c, path, "%s: the path is too long", url);
        return NULL;
    }
    if (!realpath(joined, real)) {
        problem(c, path, "%s: %s", url, strerror(errno));
        return NULL;
    }
    if (strncmp(real, c->real_dir, n) != 0 || (real[n] != '/' && c->real_dir[n - 1] != '/')) {
        problem(c, path, "%s: resolves to %s, outside the package folder %s", url, real,
                c->real_dir);
        return NULL;
    }
    if (!(data = read_regular(real, size, &why)))
        problem(c, path, "%s: %s", url, why);
    else
        c->files++;
    return data;
}

/* The ANM of the animated shape: parsed strictly and kept for later checks. */
static void check_skeleton(struct checker *c, const char *path, const char *url)
{
    static w3dc_mat4 local[W3DC_ANM_MAX_BONES], global[W3DC_ANM_MAX_BONES],
        inverse[W3DC_ANM_MAX_BONES];
    struct w3dc_anm_error err;
    size_t size;
    unsigned char *data = load(c, path, url, &size);
    if (!data)
        return;
    if (w3dc_anm_parse(data, size, NULL, c->bones, W3DC_ANM_MAX_BONES, &c->anm, &err) ||
        w3dc_anm_bind(&c->anm, local, global, inverse, &err))
        problem(c, path, "%s: %s", url, err.message);
    else
        c->has_skeleton = 1;
    free(data);
}

static int skeleton_has(const struct checker *c, unsigned id)
{
    for (size_t i = 0; i < c->anm.bone_count; i++)
        if ((unsigned)c->anm.bones[i].id == id)
            return 1;
    return 0;
}

/* A BBA stream: every check of the decoder, and its bones in the skeleton. */
static void check_stream(struct checker *c, const char *path, const char *url)
{
    static struct w3dc_bba_header header;
    size_t size;
    unsigned char *data = load(c, path, url, &size);
    int rc;
    if (!data)
        return;
    if ((rc = w3dc_bba_validate(data, size, NULL, NULL)) != W3DC_BBA_OK) {
        problem(c, path, "%s: %s", url, w3dc_bba_strerror(rc));
    } else if (c->has_skeleton && w3dc_bba_probe(data, size, NULL, &header) == W3DC_BBA_OK) {
        for (unsigned i = 0; i < header.num_bones; i++)
            if (!skeleton_has(c, header.bones[i].id)) {
                problem(c, path, "%s: animates boneID %u, which the skeleton does not have",
                        url, (unsigned)header.bones[i].id);
                break;
            }
    }
    free(data);
}

/* An SC3DMC mesh: decodes, and its Table 1 sub-mesh and bone indices name
 * existing materials and bones. */
static void check_mesh(struct checker *c, const char *path, const char *url, uint32_t materials,
                       int animated)
{
    struct w3dc_sc3dmc_mesh mesh;
    struct w3dc_sc3dmc_error err;
    uint32_t nbones = 0;
    size_t size;
    unsigned char *data = load(c, path, url, &size);
    if (!data)
        return;
    if (w3dc_sc3dmc_decode(data, size, NULL, NULL, &mesh, &err) != 0) {
        problem(c, path, "%s: %s (offset %zu)", url, err.message, err.offset);
        free(data);
        return;
    }
    free(data);
    /* Bone indices are boneIDs (BBA.md §6.5), so the bound is the top id. */
    for (size_t i = 0; animated && c->has_skeleton && i < c->anm.bone_count; i++)
        if ((uint32_t)c->anm.bones[i].id + 1 > nbones)
            nbones = (uint32_t)c->anm.bones[i].id + 1;
    if (w3dc_sc3dmc_vertex_layout(&mesh, NULL, nbones, materials, NULL, NULL, NULL, &err) != 0)
        problem(c, path, "%s: vertex %u: %s", url, (unsigned)err.item, err.message);
    w3dc_sc3dmc_mesh_free(&mesh);
}

/* A texture: one a browser shows, by its signature. */
static void check_texture(struct checker *c, const char *path, const char *url)
{
    static const struct {
        const char *magic;
        size_t size;
    } images[] = {
        {"\x89PNG\r\n\x1a\n", 8}, {"\xff\xd8\xff", 3}, {"GIF8", 4}, {"BM", 2}, {"RIFF", 4},
    };
    size_t size;
    unsigned char *data = load(c, path, url, &size);
    int known = 0;
    if (!data)
        return;
    for (size_t i = 0; i < sizeof images / sizeof *images; i++)
        known |= size >= images[i].size && memcmp(data, images[i].magic, images[i].size) == 0;
    /* "RIFF" is WebP only with "WEBP" at byte 8. */
    if (known && data[0] == 'R' && (size < 12 || memcmp(data + 8, "WEBP", 4) != 0))
        known = 0;
    if (!known)
        problem(c, path, "%s: not a PNG, JPEG, GIF, BMP or WebP image", url);
    free(data);
}

static void check_files(struct checker *c, const struct w3dc_package *pkg)
{
    char path[160];
    for (size_t i = 0; i < pkg->shape_count; i++) {
        const struct w3dc_package_shape *s = &pkg->shapes[i];
        /* The skeleton first: the mesh and the streams are checked against
         * it.  (A package has one animated shape; with more, validation has
         * already said so, and each is checked with its own skeleton.) */
        c->has_skeleton = 0;
        if (s->animation) {
            snprintf(path, sizeof path, "object.shapes[%zu].animation.anm_filename", i);
            check_skeleton(c, path, s->animation->anm_filename);
        }
        snprintf(path, sizeof path, "object.shapes[%zu].filename", i);
        check_mesh(c, path, s->filename, (uint32_t)s->material_count, s->animation != NULL);
        for (size_t k = 0; k < s->material_count; k++)
            if (s->materials[k].texture) {
                snprintf(path, sizeof path, "object.shapes[%zu].materials[%zu].texture", i, k);
                check_texture(c, path, s->materials[k].texture);
            }
        for (size_t k = 0; s->animation && k < s->animation->stream_count; k++) {
            snprintf(path, sizeof path, "object.shapes[%zu].animation.bba_streams[%zu].fileName",
                     i, k);
            check_stream(c, path, s->animation->streams[k].file_name);
        }
    }
}

/* Checks one package; returns its number of problems. */
static int check_package(struct checker *c, const char *file, int strict)
{
    static struct w3dc_package_report report;
    struct w3dc_package_options opt = {.strict = strict};
    struct w3dc_package pkg;
    const char *slash = strrchr(file, '/'), *why;
    size_t size;
    char *text;
    int rc;
    memset(c, 0, sizeof *c);
    c->package = file;
    snprintf(c->dir, sizeof c->dir, "%.*s", slash ? (int)(slash - file + 1) : 1,
             slash ? file : ".");
    if (!realpath(c->dir, c->real_dir)) {
        problem(c, "", "%s", strerror(errno));
        return c->problems;
    }
    if (!(text = (char *)read_regular(file, &size, &why))) {
        problem(c, "", "%s", why);
        return c->problems;
    }
    rc = w3dc_package_parse(text, size, &opt, &pkg, &report);
    free(text);
    for (size_t i = 0; i < report.count && i < W3DC_PACKAGE_MAX_PROBLEMS; i++)
        problem(c, report.items[i].path, "%s", report.items[i].message);
    if (report.count > W3DC_PACKAGE_MAX_PROBLEMS)
        problem(c, "", "%zu more problems", report.count - W3DC_PACKAGE_MAX_PROBLEMS);
    if (rc == W3DC_PACKAGE_OK || rc == W3DC_PACKAGE_INVALID)
        check_files(c, &pkg);
    else if (!report.count)
        problem(c, "", "%s", w3dc_package_strerror(rc));
    w3dc_package_free(&pkg);
    if (!c->problems)
        printf("%s: ok (%d files)\n", file, c->files);
    return c->problems;
}

static void usage(FILE *out)
{
    fputs("usage: w3dc check [--strict] PACKAGE.json...\n\n"
          "Validates each package (web3dcoding-seed.txt §3) and every file it names: the\n"
          "file exists, is a regular file inside the package folder once symlinks are\n"
          "resolved, and decodes (.s3d: SC3DMC with its sub-mesh and bone indices in\n"
          "range; .anm: strict ANM with invertible bind matrices; .bba: every BBA check,\n"
          "bones in the skeleton; textures: PNG, JPEG, GIF, BMP or WebP).\n"
          "Prints 'FILE: JSON.PATH: message' per problem, or 'FILE: ok (N files)'.\n\n"
          "  --strict  also apply the seed's one-animation-stream rule\n\n"
          "Exit status: 0 all valid, 1 a problem, 2 usage.\n",
          out);
}

int w3dc_cmd_check(int argc, char **argv)
{
    static struct checker checker;
    int strict = 0, first = 1, problems = 0;
    for (; first < argc && argv[first][0] == '-'; first++) {
        if (w3dc_cli_is_help(argv[first])) {
            usage(stdout);
            return 0;
        }
        if (strcmp(argv[first], "--strict") != 0) {
            usage(stderr);
            return 2;
        }
        strict = 1;
    }
    if (first == argc) {
        usage(stderr);
        return 2;
    }
    for (int i = first; i < argc; i++)
        problems += check_package(&checker, argv[i], strict);
    return problems ? 1 : 0;
}

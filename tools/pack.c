/* w3dc pack INPUT -o OUTDIR: a model from a modelling tool -> a Web3DCoding
 * package.  This file is the command: options, the warnings that show how
 * the seed's content limits were applied, the summary, the exit code.  The
 * work is in pack_import.c, pack_texture.c and pack_write.c (pack.h). */
#include <cjson/cJSON.h>
#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "pack.h"

static void usage(FILE *out)
{
    fputs("usage: w3dc pack INPUT -o OUTDIR [OPTIONS]\n\n"
          "Converts a model (glTF/GLB, FBX, COLLADA, OBJ, .X, .b3d, ... whatever assimp\n"
          "reads) into a Web3DCoding package: OUTDIR/NAME.json, one .s3d per shape, the\n"
          ".anm and one .bba per clip for the animated shape, and the textures.\n"
          "OUTDIR is written as a whole (beside it, then renamed): an existing OUTDIR\n"
          "must be empty or hold a package, which is replaced.\n\n"
          "  -o, --output OUTDIR  the package folder\n"
          "  --name NAME          the object's name and file prefix (default: INPUT's)\n"
          "  -qc N, -qn N, -qt N  quantisation bits of positions (12), normals (10),\n"
          "                       texture coordinates (10); 1..30\n"
          "  --clip NAME          only this clip\n"
          "  --all-clips          every clip, one BBA stream each (the default)\n"
          "  --fps N              clip sampling rate, 1..60 (default: the clip's key\n"
          "                       rate, at most 60)\n"
          "  --strict             the seed's content limits are errors, not warnings\n"
          "                       (and one animation stream per package)\n"
          "  --summary-json       print the summary as one JSON object\n\n"
          "Exit status: 0 done, 1 the input cannot be packed (one line says why), 2 usage.\n",
          out);
}

static void log_line(struct w3dc_pack_log *log, int error, const char *fmt, va_list ap)
{
    char line[sizeof log->first_error];
    vsnprintf(line, sizeof line, fmt, ap);
    if (error && log->errors == 0)
        snprintf(log->first_error, sizeof log->first_error, "%s", line);
    if (!log->quiet)
        fprintf(stderr, "w3dc pack: %s%s\n", error ? "" : "warning: ", line);
}

void w3dc_pack_warn(struct w3dc_pack_log *log, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    if (log->strict) {
        log_line(log, 1, fmt, ap);
        log->errors++;
    } else {
        log_line(log, 0, fmt, ap);
        log->warnings++;
    }
    va_end(ap);
}

void w3dc_pack_error(struct w3dc_pack_log *log, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    log_line(log, 1, fmt, ap);
    log->errors++;
    va_end(ap);
}

static int parse_uint(const char *s, uint32_t lo, uint32_t hi, uint32_t *out)
{
    char *end;
    unsigned long v;
    errno = 0;
    v = strtoul(s, &end, 10);
    if (end == s || *end || errno || s[0] == '-' || v < lo || v > hi)
        return -1;
    *out = (uint32_t)v;
    return 0;
}

/* A name is the prefix of every file of the package, so it must make plain
 * file names and URLs (package.h, w3dc_package_url_problem). */
static int name_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '-' || c == '_' || c == '.';
}

static int name_ok(const char *name)
{
    if (!name[0] || name[0] == '.')
        return 0;
    for (const char *c = name; *c; c++)
        if (!name_char(*c))
            return 0;
    return 1;
}

/* The default name: INPUT's base name without its extension (both of
 * "MODEL.ply.gz"), with any other character than [A-Za-z0-9._-] made '_'. */
static char *default_name(const char *input)
{
    const char *base = strrchr(input, '/') ? strrchr(input, '/') + 1 : input;
    char *name = w3dc_pack_strdup(base[0] && base[0] != '.' ? base : "object");
    char *dot = name ? strrchr(name, '.') : NULL;
    if (dot && dot != name && strcmp(dot, ".gz") == 0) {
        *dot = 0;
        dot = strrchr(name, '.');
    }
    if (dot && dot != name)
        *dot = 0;
    for (char *c = name; c && *c; c++)
        if (!name_char(*c))
            *c = '_';
    return name;
}

static int parse_args(int argc, char **argv, struct w3dc_pack_options *opt)
{
    *opt = (struct w3dc_pack_options){NULL, NULL, NULL, 12, 10, 10, NULL, 0, 0, 0, 0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v;
        if (strcmp(a, "--all-clips") == 0) {
            opt->all_clips = 1;
        } else if (strcmp(a, "--strict") == 0) {
            opt->strict = 1;
        } else if (strcmp(a, "--summary-json") == 0) {
            opt->summary_json = 1;
        } else if (a[0] != '-') {
            if (opt->input) {
                fprintf(stderr, "w3dc pack: one INPUT only ('%s')\n", a);
                return -1;
            }
            opt->input = a;
        } else if (i + 1 == argc) {
            fprintf(stderr, "w3dc pack: %s needs a value\n", a);
            return -1;
        } else if (v = argv[++i], strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            opt->outdir = v;
        } else if (strcmp(a, "--name") == 0) {
            opt->name = v;
        } else if (strcmp(a, "--clip") == 0) {
            opt->clip = v;
        } else if (!((strcmp(a, "-qc") == 0 && parse_uint(v, 1, 30, &opt->coord_qbits) == 0) ||
                     (strcmp(a, "-qn") == 0 && parse_uint(v, 1, 30, &opt->normal_qbits) == 0) ||
                     (strcmp(a, "-qt") == 0 && parse_uint(v, 1, 30, &opt->texcoord_qbits) == 0) ||
                     (strcmp(a, "--fps") == 0 &&
                      parse_uint(v, 1, W3DC_PACK_MAX_FPS, &opt->fps) == 0))) {
            fprintf(stderr, "w3dc pack: bad option or value: %s %s\n", a, v);
            return -1;
        }
    }
    if (!opt->input || !opt->outdir) {
        fprintf(stderr, "w3dc pack: %s\n", opt->input ? "-o OUTDIR is required" : "no INPUT");
        return -1;
    }
    if (opt->name && !name_ok(opt->name)) {
        fprintf(stderr, "w3dc pack: --name '%s': use letters, digits, '-', '_' and '.' "
                        "(not first)\n", opt->name);
        return -1;
    }
    if (opt->clip && opt->all_clips) {
        fputs("w3dc pack: --clip and --all-clips exclude each other\n", stderr);
        return -1;
    }
    if (!opt->clip)
        opt->all_clips = 1;
    return 0;
}

/* One warning per limit that changed the content (seed, "Content
 * Preparation"); --strict makes each an error. */
static void report_limits(const struct w3dc_pack_scene *sc, struct w3dc_pack_log *log)
{
    const struct w3dc_pack_stats *st = &sc->stats;
    if (st->weights_cut)
        w3dc_pack_warn(log, "%u vertices have more than 4 bone weights: kept the 4 largest, "
                       "renormalised", st->weights_cut);
    if (st->unweighted)
        w3dc_pack_warn(log, "%u skinned vertices have no bone weight: weighted 1 to the "
                       "root bone", st->unweighted);
    if (st->skinned_meshes > 1)
        w3dc_pack_warn(log, "%u skinned meshes merged into one animated mesh (one per "
                       "package)", st->skinned_meshes);
    if (st->animated_nodes)
        w3dc_pack_warn(log, "%u animated nodes outside the skins made bones of the skeleton",
                       st->animated_nodes);
    if (st->animated_nodes_cut)
        w3dc_pack_warn(log, "%u animated nodes left out: as bones they would make the skeleton "
                       "larger than the %u bones of ANM", st->animated_nodes_cut, W3DC_PACK_MAX_BONES);
    if (st->rigid_merged)
        w3dc_pack_warn(log, "%u rigid meshes under bones merged into the animated mesh, "
                       "weighted 1 to their bone", st->rigid_merged);
    if (sc->nclips > 1)
        w3dc_pack_warn(log, log->strict ? "%u clips, but the seed allows one animation stream "
                                          "per file: choose one with --clip NAME"
                                        : "%u clips, one BBA stream each (the seed allows one "
                                          "animation stream per file; --clip NAME picks one)",
                       sc->nclips);
    if (st->morph_meshes)
        w3dc_pack_warn(log, "morph targets of %u meshes left out", st->morph_meshes);
    if (st->morph_channels + st->mesh_channels)
        w3dc_pack_warn(log, "%u morph or vertex animation channels left out",
                       st->morph_channels + st->mesh_channels);
    if (st->outside_channels)
        w3dc_pack_warn(log, "%u animation channels move nodes that move no mesh: left out",
                       st->outside_channels);
    if (st->cameras)
        w3dc_pack_warn(log, "%u cameras left out", st->cameras);
    if (st->lights)
        w3dc_pack_warn(log, "%u lights left out", st->lights);
    if (st->non_triangle_meshes)
        w3dc_pack_warn(log, "%u meshes of points or lines left out", st->non_triangle_meshes);
    if (st->extra_texture_layers)
        w3dc_pack_warn(log, "%u texture layers beyond one per sub-mesh left out",
                       st->extra_texture_layers);
    if (st->untextured_uvs)
        w3dc_pack_warn(log, "%u textured meshes have no texture coordinates",
                       st->untextured_uvs);
}

struct totals {
    uint32_t streams, submeshes, vertices, triangles;
};

static struct totals scene_totals(const struct w3dc_pack_scene *sc)
{
    struct totals t = {0};
    for (uint32_t i = 0; i < sc->nshapes; i++) {
        const struct w3dc_pack_shape *s = &sc->shapes[i];
        if (s->instance >= 0)
            continue;
        t.streams++;
        t.submeshes += s->nsubmeshes;
        t.vertices += s->nvertices;
        t.triangles += s->ntriangles;
    }
    return t;
}

static void print_text(const struct w3dc_pack_options *opt, const struct w3dc_pack_scene *sc,
                       const struct w3dc_pack_output *out)
{
    const struct w3dc_pack_stats *st = &sc->stats;
    struct totals t = scene_totals(sc);
    printf("%s -> %s/%s.json\n", opt->input, opt->outdir, sc->name);
    printf("  shapes     %u (%u streams), %u sub-meshes, %u vertices, %u triangles\n",
           sc->nshapes, t.streams, t.submeshes, t.vertices, t.triangles);
    if (sc->animated >= 0)
        printf("  animated   %u skinned + %u rigid meshes, %u bones (%u animated nodes made "
               "bones)\n", st->skinned_meshes, st->rigid_merged, sc->nbones, st->animated_nodes);
    for (uint32_t i = 0; i < st->rigid_merged; i++)
        printf("    %-20s merged, weighted 1 to bone %s\n", sc->merged[i].mesh,
               sc->bones[sc->merged[i].bone].name);
    printf("  weights    %u vertices cut to 4, %u renormalised, %u unweighted\n",
           st->weights_cut, st->weights_renormalised, st->unweighted);
    printf("  clips      %u of %u\n", sc->nclips, st->source_clips);
    for (uint32_t i = 0; i < sc->nclips; i++)
        printf("    %-20s %.3f s, %u fps, %u frames -> %s\n", sc->clips[i].name,
               sc->clips[i].duration, sc->clips[i].fps, sc->clips[i].nframes,
               sc->clips[i].file ? sc->clips[i].file : "-");
    printf("  textures   %u\n", sc->ntextures);
    for (uint32_t i = 0; i < sc->ntextures; i++)
        printf("    %-20s %dx%d, %s\n", sc->textures[i].name, sc->textures[i].width,
               sc->textures[i].height, sc->textures[i].converted ? "converted to PNG" : "copied");
    printf("  left out   %u morph-target meshes, %u cameras, %u lights, %u point/line meshes,"
           " %u extra texture layers, %u channels of nodes that move no mesh\n",
           st->morph_meshes, st->cameras, st->lights, st->non_triangle_meshes,
           st->extra_texture_layers, st->outside_channels);
    if (st->dropped_triangles)
        printf("  dropped    %u triangles repeating a vertex\n", st->dropped_triangles);
    printf("  bytes      json %zu, meshes %zu, skeleton %zu, animation %zu, textures %zu\n",
           out->json_bytes, out->mesh_bytes, out->skeleton_bytes, out->animation_bytes,
           out->texture_bytes);
}

static void print_json(const struct w3dc_pack_options *opt, const struct w3dc_pack_scene *sc,
                       const struct w3dc_pack_output *out, const struct w3dc_pack_log *log,
                       int ok)
{
    const struct w3dc_pack_stats *st = &sc->stats;
    struct totals t = scene_totals(sc);
    cJSON *j = cJSON_CreateObject();
    char *text;
    if (!j)
        return;
    cJSON_AddStringToObject(j, "input", opt->input);
    cJSON_AddBoolToObject(j, "ok", ok);
    if (!ok) {
        cJSON_AddStringToObject(j, "error", log->first_error);
    } else {
        const struct {
            const char *key;
            double value;
        } fields[] = {
            {"shapes", sc->nshapes}, {"streams", t.streams}, {"submeshes", t.submeshes},
            {"vertices", t.vertices}, {"triangles", t.triangles}, {"bones", sc->nbones},
            {"clips", sc->nclips}, {"source_clips", st->source_clips},
            {"skinned_meshes", st->skinned_meshes}, {"rigid_merged", st->rigid_merged},
            {"animated_nodes", st->animated_nodes}, {"animated_nodes_cut", st->animated_nodes_cut},
            {"static_meshes", st->static_meshes}, {"weights_cut", st->weights_cut},
            {"weights_renormalised", st->weights_renormalised}, {"unweighted", st->unweighted},
            {"textures", sc->ntextures}, {"morph_meshes", st->morph_meshes},
            {"cameras", st->cameras}, {"lights", st->lights},
            {"non_triangle_meshes", st->non_triangle_meshes},
            {"extra_texture_layers", st->extra_texture_layers},
            {"outside_channels", st->outside_channels},
            {"dropped_triangles", st->dropped_triangles}, {"warnings", log->warnings},
            {"json_bytes", (double)out->json_bytes}, {"mesh_bytes", (double)out->mesh_bytes},
            {"skeleton_bytes", (double)out->skeleton_bytes},
            {"animation_bytes", (double)out->animation_bytes},
            {"texture_bytes", (double)out->texture_bytes},
        };
        for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++)
            cJSON_AddNumberToObject(j, fields[i].key, fields[i].value);
    }
    text = cJSON_PrintUnformatted(j);
    if (text)
        puts(text);
    free(text);
    cJSON_Delete(j);
}

int w3dc_cmd_pack(int argc, char **argv)
{
    struct w3dc_pack_options opt;
    struct w3dc_pack_scene scene = {0};
    struct w3dc_pack_output out = {0};
    struct w3dc_pack_log log = {0};
    char *name = NULL;
    int ok = 0;
    if (argc > 1 && w3dc_cli_is_help(argv[1])) {
        usage(stdout);
        return 0;
    }
    if (parse_args(argc, argv, &opt) < 0) {
        usage(stderr);
        return 2;
    }
    log.strict = opt.strict;
    name = opt.name ? w3dc_pack_strdup(opt.name) : default_name(opt.input);
    if (!name) {
        w3dc_pack_error(&log, "out of memory");
        goto done;
    }
    opt.name = name;
    if (w3dc_pack_import(&opt, &scene, &log) < 0)
        goto done;
    scene.name = name;
    name = NULL;
    report_limits(&scene, &log);
    if (log.errors)
        goto done;
    if (w3dc_pack_write(&opt, &scene, &out, &log) < 0)
        goto done;
    ok = 1;
done:
    if (opt.summary_json)
        print_json(&opt, &scene, &out, &log, ok);
    else if (ok)
        print_text(&opt, &scene, &out);
    w3dc_pack_scene_free(&scene);
    free(name);
    return ok ? 0 : 1;
}

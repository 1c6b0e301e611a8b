/* The Web3DCoding JSON package (spec/web3dcoding-seed.txt §3): parse,
 * validate, write.
 *
 *   {"object": {"name": "rabbit",
 *               "shapes": [{"filename": "rabbit_0.s3d",
 *                           "transform": [16 numbers, column-major as WebGL takes them],
 *                           "materials": [{"texture": "rabbit_0_0.jpg", ...}],
 *                           "animation": {"anm_filename": "rabbit_0.anm",
 *                                         "bba_streams": [{"name": ..., "fileName": ...}]}}]}}
 *
 * w3dc_package_parse reads the JSON text (bytes and a size: no file I/O
 * here) into plain structs and reports every problem it finds, each with its
 * JSON path (`object.shapes[2].transform`) and what was expected, not only the
 * first.  Fields the seed does not define are kept, so that
 * w3dc_package_write reproduces them after the seed's fields, and are
 * otherwise ignored.
 *
 * URLs in a package are relative to the package's folder and name files in
 * it (DESIGN.md §4); w3dc_package_url_problem says which ones are refused and
 * w3dc_package_resolve joins a folder and a URL.  The server and `w3dc check`
 * use both, so they agree on what a package may name.
 *
 * Safety contract: parse is safe on untrusted input: the text size and the
 * array lengths are capped by the options before the structs are allocated,
 * and cJSON bounds the nesting depth.  Memory comes from malloc; free a
 * parsed package with w3dc_package_free. */
#ifndef W3DC_PACKAGE_H
#define W3DC_PACKAGE_H

#include <stddef.h>

/* Result codes, 0 = ok.  X(NAME, message). */
#define W3DC_PACKAGE_RESULTS(X)                                                \
    X(OK, "ok")                                                                \
    X(BAD_JSON, "not valid JSON")                                              \
    X(INVALID, "the package does not follow the seed's structure (§3)")        \
    X(TOO_LARGE, "the package is larger than the limit")                       \
    X(NO_MEMORY, "out of memory")                                              \
    X(BAD_URL, "the URL is not a plain relative file name")                    \
    X(TOO_LONG, "the path does not fit in the buffer")

enum w3dc_package_result {
#define W3DC_PACKAGE__ENUM(name, msg) W3DC_PACKAGE_##name,
    W3DC_PACKAGE_RESULTS(W3DC_PACKAGE__ENUM)
#undef W3DC_PACKAGE__ENUM
    W3DC_PACKAGE_RESULT_COUNT
};

/* The message of a result code ("unknown result" outside the enum). */
const char *w3dc_package_strerror(int result);

/* One problem: where (a JSON path, "" for the document itself) and what. */
struct w3dc_package_problem {
    char path[96];
    char message[160];
};

/* Every problem of a parse or validation: `count` were found, the first
 * W3DC_PACKAGE_MAX_PROBLEMS of them are in items[] in the order found (the
 * types while reading, then the values).  One problem per path, and none
 * below a path that has one: a field of the wrong type is not also reported
 * as missing, nor the fields of an object that is not an object.  Past the
 * stored problems that rule cannot be applied, so a count above
 * W3DC_PACKAGE_MAX_PROBLEMS is an upper bound. */
#define W3DC_PACKAGE_MAX_PROBLEMS 32
struct w3dc_package_report {
    size_t count;
    struct w3dc_package_problem items[W3DC_PACKAGE_MAX_PROBLEMS];
};

struct w3dc_package_options {
    /* The seed's "only one animation stream per file" (§2): with strict,
     * more than one bba_streams entry is a problem.  By default several are
     * allowed, since the viewer lets users pick a clip. */
    int strict;
    /* Caps, 0 = the default: 1 MiB of text, 256 shapes, 256 materials per
     * shape, 64 streams per animation. */
    size_t max_bytes;
    size_t max_shapes;
    size_t max_materials;
    size_t max_streams;
};

struct cJSON;

/* Seed §3.4; absent fields take the seed's defaults (VRML97 Material). */
struct w3dc_package_material {
    char *texture; /* the one texture of the sub-mesh (seed §2), or NULL
                      (absent, null or "", as in the seed's template) */
    double diffuse[3], emissive[3], specular[3];
    double ambient, shininess, transparency;
    struct cJSON *unknown; /* fields the seed does not define, or NULL */
};

/* Seed §3.6: one animation sequence. */
struct w3dc_package_stream {
    char *name;
    char *file_name; /* JSON "fileName" */
    struct cJSON *unknown;
};

/* Seed §3.5. */
struct w3dc_package_animation {
    char *anm_filename;
    struct w3dc_package_stream *streams; /* JSON "bba_streams" */
    size_t stream_count;
    struct cJSON *unknown;
};

/* Seed §3.3. */
struct w3dc_package_shape {
    char *filename;      /* the .s3d mesh */
    double transform[16]; /* column-major: translation in [12], [13], [14] */
    struct w3dc_package_material *materials; /* one per sub-mesh, at least one */
    size_t material_count;
    struct w3dc_package_animation *animation; /* NULL: not animated */
    struct cJSON *unknown;
};

/* Seed §3.1-3.2: the root object and its "object". */
struct w3dc_package {
    char *name;
    struct w3dc_package_shape *shapes;
    size_t shape_count;
    struct cJSON *unknown;      /* unknown fields of "object" */
    struct cJSON *root_unknown; /* unknown fields of the root */
};

/* The seed's material defaults: no texture, diffuse 0.8 0.8 0.8, emissive
 * and specular 0, ambient 0.2, shininess 0.2, transparency 0. */
struct w3dc_package_material w3dc_package_material_default(void);

/* Parses and validates the JSON text text[0..size) (no NUL needed).  opt
 * may be NULL (defaults); report may be NULL.  Returns W3DC_PACKAGE_OK,
 * W3DC_PACKAGE_BAD_JSON (report: the line and column), W3DC_PACKAGE_INVALID
 * (report: every problem; *pkg is still filled as far as the fields allow,
 * with defaults elsewhere, and must be freed), W3DC_PACKAGE_TOO_LARGE or
 * W3DC_PACKAGE_NO_MEMORY.  On the last three *pkg is empty. */
int w3dc_package_parse(const char *text, size_t size, const struct w3dc_package_options *opt,
                       struct w3dc_package *pkg, struct w3dc_package_report *report);

/* The checks on values that parse applies after reading the fields, for a
 * package built in memory: at least one shape and one material per shape,
 * every URL acceptable (w3dc_package_url_problem), colours and intensities
 * in 0..1, finite transforms, at most one animated shape, and with strict at
 * most one stream.  Returns W3DC_PACKAGE_OK or W3DC_PACKAGE_INVALID; the
 * problems are added to report (which may be NULL). */
int w3dc_package_validate(const struct w3dc_package *pkg, const struct w3dc_package_options *opt,
                          struct w3dc_package_report *report);

/* The JSON text of pkg, pretty-printed with two-space indents: the seed's
 * fields in the seed's order, then the unknown ones in their original order.
 * *text is malloc'd and NUL-terminated; *size (may be NULL) excludes the NUL.
 * Returns W3DC_PACKAGE_OK or W3DC_PACKAGE_NO_MEMORY. */
int w3dc_package_write(const struct w3dc_package *pkg, char **text, size_t *size);

/* Releases what parse allocated; *pkg is zeroed.  Safe on a zeroed struct. */
void w3dc_package_free(struct w3dc_package *pkg);

/* NULL when url may be named by a package, else why not: a static phrase
 * that completes "the URL ..." ("has a '..' segment (...)").
 * Accepted: a relative path of '/'-separated segments, none of them empty,
 * "." or "..".  Refused: the empty string, a scheme or drive (any ':'), a
 * leading '/', backslashes, control characters, and '%', '?' and '#', which
 * would make the URL and the file name differ. */
const char *w3dc_package_url_problem(const char *url);

/* Writes "dir/url" (just url when dir is "" or NULL) to out[0..size).
 * Returns W3DC_PACKAGE_OK, W3DC_PACKAGE_BAD_URL or W3DC_PACKAGE_TOO_LONG. */
int w3dc_package_resolve(const char *dir, const char *url, char *out, size_t size);

#endif

/* w3dc encode INPUT.raw.txt -o OUT.s3d [options]: SC3DMC encoder front end
 * reading the SC3DMC-RAW text mesh of the reference vectors
 * (../shared/vectors/sc3dmc/README.md). */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "sc3dmc.h"

struct tokens {
    char *p;
    const char *path;
    int failed;
};

static const char *next_token(struct tokens *t)
{
    char *s = t->p, *e;
    while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r')
        s++;
    if (!*s)
        return NULL;
    for (e = s; *e && *e != ' ' && *e != '\t' && *e != '\n' && *e != '\r'; e++)
        ;
    if (*e)
        *e++ = 0;
    t->p = e;
    return s;
}

static void bad(struct tokens *t, const char *what)
{
    if (!t->failed)
        fprintf(stderr, "w3dc encode: %s: %s\n", t->path, what);
    t->failed = 1;
}

static void expect(struct tokens *t, const char *word)
{
    const char *s = next_token(t);
    if (!s || strcmp(s, word) != 0)
        bad(t, word);
}

static long number(struct tokens *t, long lo, long hi, const char *what)
{
    const char *s = next_token(t);
    char *end;
    long v;
    if (!s) {
        bad(t, what);
        return lo;
    }
    errno = 0;
    v = strtol(s, &end, 10);
    if (*end || errno || v < lo || v > hi) {
        bad(t, what);
        return lo;
    }
    return v;
}

static void floats(struct tokens *t, float *out, size_t n)
{
    for (size_t i = 0; i < n && !t->failed; i++) {
        const char *s = next_token(t);
        char *end;
        if (!s) {
            bad(t, "missing values");
            return;
        }
        out[i] = strtof(s, &end);
        if (*end)
            bad(t, "not a number");
    }
}

static void *array(struct tokens *t, size_t count, size_t elem, size_t file_size)
{
    void *p;
    /* Each value takes at least two characters of the file. */
    if (t->failed || count > file_size / 2 + 1) {
        bad(t, "counts larger than the file");
        return NULL;
    }
    p = calloc(count ? count : 1, elem);
    if (!p)
        bad(t, "out of memory");
    return p;
}

static void mesh_release(struct w3dc_sc3dmc_mesh *m)
{
    free(m->coords);
    free(m->normals);
    free(m->triangles);
    free(m->ibids);
    for (uint32_t a = 0; m->floats && a < m->nfloat; a++)
        free(m->floats[a].data);
    for (uint32_t a = 0; m->ints && a < m->nint; a++)
        free(m->ints[a].data);
    free(m->floats);
    free(m->ints);
}

/* Parses SC3DMC-RAW 1; 0 or -1 (message printed). */
static int parse_raw(char *text, size_t size, const char *path, struct w3dc_sc3dmc_mesh *m)
{
    struct tokens t = {text, path, 0};
    long ibuf;
    memset(m, 0, sizeof *m);
    expect(&t, "SC3DMC-RAW");
    expect(&t, "1");
    expect(&t, "ncoord");
    m->ncoord = (uint32_t)number(&t, 1, UINT32_MAX, "ncoord");
    expect(&t, "nnormal");
    m->nnormal = (uint32_t)number(&t, 0, UINT32_MAX, "nnormal");
    expect(&t, "ntri");
    m->ntriangles = (uint32_t)number(&t, 0, UINT32_MAX, "ntri");
    expect(&t, "nfloat");
    m->nfloat = (uint32_t)number(&t, 0, W3DC_SC3DMC_MAX_ATTRIBUTES, "nfloat");
    expect(&t, "nint");
    m->nint = (uint32_t)number(&t, 0, W3DC_SC3DMC_MAX_ATTRIBUTES, "nint");
    expect(&t, "indexbuffer");
    ibuf = number(&t, 0, 1, "indexbuffer");
    m->floats = array(&t, m->nfloat, sizeof *m->floats, size);
    m->ints = array(&t, m->nint, sizeof *m->ints, size);
    for (uint32_t a = 0; a < m->nfloat && !t.failed; a++) {
        struct w3dc_sc3dmc_float_attr *fa = &m->floats[a];
        expect(&t, "float");
        number(&t, a, a, "float attribute number");
        fa->dim = (uint32_t)number(&t, 1, W3DC_SC3DMC_MAX_DIM, "float dim");
        fa->type = (uint32_t)number(&t, 0, 127, "float type");
        fa->qbits = (uint32_t)number(&t, 1, 30, "float qbits");
        fa->pred = (uint32_t)number(&t, 0, 7, "float predmode");
        fa->qmode = (int)number(&t, -1, 2, "float qmode");
    }
    for (uint32_t a = 0; a < m->nint && !t.failed; a++) {
        struct w3dc_sc3dmc_int_attr *ia = &m->ints[a];
        expect(&t, "int");
        number(&t, a, a, "int attribute number");
        ia->dim = (uint32_t)number(&t, 1, W3DC_SC3DMC_MAX_DIM, "int dim");
        ia->type = (uint32_t)number(&t, 0, 127, "int type");
        ia->pred = (uint32_t)number(&t, 0, 7, "int predmode");
    }
    expect(&t, "coords");
    m->coords = array(&t, 3 * (size_t)m->ncoord, sizeof *m->coords, size);
    floats(&t, m->coords, 3 * (size_t)m->ncoord);
    if (m->nnormal) {
        expect(&t, "normals");
        m->normals = array(&t, 3 * (size_t)m->nnormal, sizeof *m->normals, size);
        floats(&t, m->normals, 3 * (size_t)m->nnormal);
    }
    for (uint32_t a = 0; a < m->nfloat && !t.failed; a++) {
        struct w3dc_sc3dmc_float_attr *fa = &m->floats[a];
        expect(&t, "floatdata");
        number(&t, a, a, "floatdata number");
        fa->data = array(&t, (size_t)m->ncoord * fa->dim, sizeof *fa->data, size);
        floats(&t, fa->data, (size_t)m->ncoord * fa->dim);
    }
    for (uint32_t a = 0; a < m->nint && !t.failed; a++) {
        struct w3dc_sc3dmc_int_attr *ia = &m->ints[a];
        expect(&t, "intdata");
        number(&t, a, a, "intdata number");
        ia->data = array(&t, (size_t)m->ncoord * ia->dim, sizeof *ia->data, size);
        for (size_t k = 0; ia->data && k < (size_t)m->ncoord * ia->dim; k++)
            ia->data[k] = (int32_t)number(&t, INT32_MIN, INT32_MAX, "integer value");
    }
    expect(&t, "triangles");
    m->triangles = array(&t, 3 * (size_t)m->ntriangles, sizeof *m->triangles, size);
    for (size_t k = 0; m->triangles && k < 3 * (size_t)m->ntriangles; k++)
        m->triangles[k] = (uint32_t)number(&t, 0, UINT32_MAX, "triangle index");
    if (ibuf) {
        expect(&t, "indexbufferids");
        m->ibids = array(&t, m->ntriangles, sizeof *m->ibids, size);
        for (size_t k = 0; m->ibids && k < m->ntriangles; k++)
            m->ibids[k] = (uint32_t)number(&t, 0, UINT32_MAX, "index-buffer id");
    }
    expect(&t, "end");
    return t.failed ? -1 : 0;
}

static void usage(FILE *out)
{
    fputs("usage: w3dc encode INPUT.raw.txt -o OUT.s3d [options]\n\n"
          "Encodes a mesh in the SC3DMC-RAW text format (see the reference vectors'\n"
          "README) as an SC3DMC (Open3DGC) stream, byte-identical to the reference\n"
          "encoder for the same input and options.  Defaults are the reference's.\n\n"
          "  -o OUT          output .s3d file (required)\n"
          "  -qc N           position quantisation bits, 1..30 (12)\n"
          "  -qn N           normal quantisation bits, 1..30 (10)\n"
          "  -pc M           position prediction: 0 none, 1 differential, 5 parallelogram (5)\n"
          "  -pn M           normal prediction: 0, 1, 5 or 6 surface normals (6)\n"
          "  -qm 0|1|2       min/max mode: 0 bounding-box diagonal, 1 max of all dims,\n"
          "                  2 per component (1); float attributes may set their own\n"
          "  -st binary|ascii  stream type (binary)\n\n"
          "Float attributes take their bits, prediction and min/max mode from the input.\n"
          "Triangles that repeat a vertex are dropped with a warning.\n", out);
}

static void print_warning(void *user, const char *message)
{
    fprintf(stderr, "w3dc encode: %s: warning: %s\n", (const char *)user, message);
}

int w3dc_cmd_encode(int argc, char **argv)
{
    struct w3dc_sc3dmc_encode_params params = W3DC_SC3DMC_ENCODE_DEFAULTS;
    const char *in_path = NULL, *out_path = NULL;
    struct w3dc_sc3dmc_mesh mesh;
    struct w3dc_sc3dmc_error err;
    unsigned char *text, *stream;
    size_t size, stream_size;
    int rc;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        uint32_t *field = NULL;
        if (w3dc_cli_is_help(a)) {
            usage(stdout);
            return 0;
        }
        if (a[0] != '-') {
            if (in_path) {
                usage(stderr);
                return 2;
            }
            in_path = a;
            continue;
        }
        if (!v) {
            fprintf(stderr, "w3dc encode: %s needs a value\n", a);
            return 2;
        }
        i++;
        if (strcmp(a, "-o") == 0) {
            out_path = v;
        } else if (strcmp(a, "-st") == 0) {
            if (strcmp(v, "binary") != 0 && strcmp(v, "ascii") != 0) {
                fprintf(stderr, "w3dc encode: -st binary|ascii\n");
                return 2;
            }
            params.stream_type = v[0] == 'a' ? W3DC_SC3DMC_ASCII : W3DC_SC3DMC_BINARY;
        } else {
            char *end;
            long n = strtol(v, &end, 10);
            if (*end || n < 0 || n > 30) {
                fprintf(stderr, "w3dc encode: %s %s: not a small number\n", a, v);
                return 2;
            }
            if (strcmp(a, "-qm") == 0) {
                params.qmode = (int)n;
                continue;
            }
            field = strcmp(a, "-qc") == 0   ? &params.coord_qbits
                    : strcmp(a, "-qn") == 0 ? &params.normal_qbits
                    : strcmp(a, "-pc") == 0 ? &params.coord_pred
                    : strcmp(a, "-pn") == 0 ? &params.normal_pred
                                            : NULL;
            if (!field) {
                fprintf(stderr, "w3dc encode: unknown option %s\n", a);
                usage(stderr);
                return 2;
            }
            *field = (uint32_t)n;
        }
    }
    if (!in_path || !out_path) {
        usage(stderr);
        return 2;
    }
    if (w3dc_cli_read_file(in_path, &text, &size) != 0)
        return 1;
    rc = parse_raw((char *)text, size, in_path, &mesh);
    free(text);
    if (rc != 0) {
        mesh_release(&mesh);
        return 1;
    }
    params.warn = print_warning;
    params.warn_user = (void *)in_path;
    rc = w3dc_sc3dmc_encode(&mesh, &params, &stream, &stream_size, NULL, &err);
    mesh_release(&mesh);
    if (rc != 0) {
        fprintf(stderr, "w3dc encode: %s: %s\n", in_path, err.message);
        return rc == W3DC_SC3DMC_BAD_PARAMS ? 2 : 1;
    }
    rc = w3dc_cli_write_file(out_path, stream, stream_size) != 0;
    free(stream);
    return rc;
}

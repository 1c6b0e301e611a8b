/* w3dc decode FILE.s3d [-o OUT] [--time N]: the SC3DMC dump, in the text
 * format of the reference vectors' decoded.txt (../shared/vectors/sc3dmc/
 * README.md), or the median decode time. */
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "commands.h"
#include "sc3dmc.h"

static const char *pred_name(uint32_t mode)
{
    switch (mode) {
    case W3DC_SC3DMC_PRED_NONE: return "none";
    case W3DC_SC3DMC_PRED_DIFFERENTIAL: return "differential";
    case W3DC_SC3DMC_PRED_PARALLELOGRAM: return "parallelogram";
    case W3DC_SC3DMC_PRED_SURF_NORMALS: return "surf_normals";
    default: return "unknown";
    }
}

static void print_floats(FILE *out, const float *v, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++)
        fprintf(out, " %.9g", (double)v[i]);
}

static void print_rows(FILE *out, const float *v, uint32_t n, uint32_t dim)
{
    for (uint32_t i = 0; i < n; i++) {
        fprintf(out, "%u", (unsigned)i);
        print_floats(out, v + (size_t)i * dim, dim);
        fputc('\n', out);
    }
}

static void dump(FILE *out, const struct w3dc_sc3dmc_mesh *m, size_t file_size)
{
    fputs("# w3dc SC3DMC decoder dump (floats printed with %.9g: exact float32 round-trip)\n",
          out);
    fprintf(out, "file_size %zu\nstream_type %s\nstream_size %u\nencode_mode %u\n", file_size,
            m->stream_type == W3DC_SC3DMC_ASCII ? "ascii" : "binary", (unsigned)m->stream_size,
            (unsigned)m->encode_mode);
    fprintf(out, "crease_angle %.9g\n", (double)m->crease_angle);
    fprintf(out, "ncoord %u\nnnormal %u\nnfloatattr %u\nnintattr %u\nntriangles %u\n",
            (unsigned)m->ncoord, (unsigned)m->nnormal, (unsigned)m->nfloat, (unsigned)m->nint,
            (unsigned)m->ntriangles);
    fprintf(out, "triangle_order_coded %d\n", m->triangle_order_coded);
    fputs("coord_min", out);
    print_floats(out, m->coord_min, 3);
    fputs("\ncoord_max", out);
    print_floats(out, m->coord_max, 3);
    fprintf(out, "\ncoord_qbits %u\ncoord_pred %u %s\n", (unsigned)m->coord_qbits,
            (unsigned)m->coord_pred, pred_name(m->coord_pred));
    if (m->nnormal) {
        fputs("normal_min", out);
        print_floats(out, m->normal_min, 3);
        fputs("\nnormal_max", out);
        print_floats(out, m->normal_max, 3);
        fprintf(out, "\nnormal_qbits %u\nnormal_pred %u %s\n", (unsigned)m->normal_qbits,
                (unsigned)m->normal_pred, pred_name(m->normal_pred));
    }
    for (uint32_t a = 0; a < m->nfloat; a++) {
        const struct w3dc_sc3dmc_float_attr *fa = &m->floats[a];
        fprintf(out, "floatattr %u n %u dim %u type %u qbits %u pred %u %s\n", (unsigned)a,
                (unsigned)m->ncoord, (unsigned)fa->dim, (unsigned)fa->type,
                (unsigned)fa->qbits, (unsigned)fa->pred, pred_name(fa->pred));
        fprintf(out, "floatattr %u min", (unsigned)a);
        print_floats(out, fa->min, fa->dim);
        fprintf(out, "\nfloatattr %u max", (unsigned)a);
        print_floats(out, fa->max, fa->dim);
        fputc('\n', out);
    }
    for (uint32_t a = 0; a < m->nint; a++) {
        const struct w3dc_sc3dmc_int_attr *ia = &m->ints[a];
        fprintf(out, "intattr %u n %u dim %u type %u pred %u %s\n", (unsigned)a,
                (unsigned)m->ncoord, (unsigned)ia->dim, (unsigned)ia->type, (unsigned)ia->pred,
                pred_name(ia->pred));
    }
    fprintf(out, "section_bytes connectivity %u coord %u normal %u", (unsigned)m->connectivity_bytes,
            (unsigned)m->coord_bytes, (unsigned)m->normal_bytes);
    for (uint32_t a = 0; a < m->nfloat; a++)
        fprintf(out, " float%u %u", (unsigned)a, (unsigned)m->floats[a].section_bytes);
    for (uint32_t a = 0; a < m->nint; a++)
        fprintf(out, " int%u %u", (unsigned)a, (unsigned)m->ints[a].section_bytes);
    fprintf(out, "\npositions %u\n", (unsigned)m->ncoord);
    print_rows(out, m->coords, m->ncoord, 3);
    fprintf(out, "normals %u\n", (unsigned)m->nnormal);
    print_rows(out, m->normals, m->nnormal, 3);
    for (uint32_t a = 0; a < m->nfloat; a++) {
        fprintf(out, "floatattr_data %u %u %u\n", (unsigned)a, (unsigned)m->ncoord,
                (unsigned)m->floats[a].dim);
        print_rows(out, m->floats[a].data, m->ncoord, m->floats[a].dim);
    }
    for (uint32_t a = 0; a < m->nint; a++) {
        const struct w3dc_sc3dmc_int_attr *ia = &m->ints[a];
        fprintf(out, "intattr_data %u %u %u\n", (unsigned)a, (unsigned)m->ncoord,
                (unsigned)ia->dim);
        for (uint32_t i = 0; i < m->ncoord; i++) {
            fprintf(out, "%u", (unsigned)i);
            for (uint32_t d = 0; d < ia->dim; d++)
                fprintf(out, " %d", (int)ia->data[(size_t)i * ia->dim + d]);
            fputc('\n', out);
        }
    }
    fprintf(out, "triangles %u\n", (unsigned)m->ntriangles);
    for (uint32_t t = 0; t < m->ntriangles; t++)
        fprintf(out, "%u %u %u %u\n", (unsigned)t, (unsigned)m->triangles[3 * (size_t)t],
                (unsigned)m->triangles[3 * (size_t)t + 1],
                (unsigned)m->triangles[3 * (size_t)t + 2]);
    fputs("end\n", out);
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Decodes n times; prints the median time of one decode. */
static int time_decode(const unsigned char *data, size_t size, long n)
{
    double *ms = malloc((size_t)n * sizeof *ms);
    if (!ms)
        return 1;
    for (long i = 0; i < n; i++) {
        struct w3dc_sc3dmc_mesh m;
        struct w3dc_sc3dmc_error err;
        double t0 = now_ms();
        if (w3dc_sc3dmc_decode(data, size, NULL, NULL, &m, &err) != 0) {
            fprintf(stderr, "w3dc decode: %s\n", err.message);
            free(ms);
            return 1;
        }
        ms[i] = now_ms() - t0;
        w3dc_sc3dmc_mesh_free(&m);
    }
    qsort(ms, (size_t)n, sizeof *ms, cmp_double);
    printf("decodes %ld\ndecode_ms_median %.4f\n", n,
           n % 2 ? ms[n / 2] : (ms[n / 2 - 1] + ms[n / 2]) / 2);
    free(ms);
    return 0;
}

static void usage(FILE *out)
{
    fputs("usage: w3dc decode FILE.s3d [-o OUT] [--time N]\n\n"
          "Decodes an SC3DMC (Open3DGC) mesh stream and prints it as text: the header,\n"
          "then positions, normals, float and integer attributes and triangles in decoded\n"
          "order (the decoded.txt format of the reference vectors; '#' lines are comments).\n\n"
          "  -o OUT     write the dump to OUT instead of standard output\n"
          "  --time N   decode N times without printing; print decode_ms_median\n", out);
}

int w3dc_decode_s3d(int argc, char **argv)
{
    const char *path = argv[1], *out_path = NULL;
    long times = 0;
    unsigned char *data;
    size_t size;
    struct w3dc_sc3dmc_mesh m;
    struct w3dc_sc3dmc_error err;
    FILE *out;
    int rc;

    for (int i = 2; i < argc; i++) {
        if (w3dc_cli_is_help(argv[i])) {
            usage(stdout);
            return 0;
        } else if (strcmp(argv[i], "-o") == 0 && i + 1 < argc) {
            out_path = argv[++i];
        } else if (strcmp(argv[i], "--time") == 0 && i + 1 < argc) {
            char *end;
            times = strtol(argv[++i], &end, 10);
            if (*end || times < 1 || times > 1000000) {
                fprintf(stderr, "w3dc decode: --time wants a count from 1 to 1000000\n");
                return 2;
            }
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (w3dc_cli_read_file(path, &data, &size) != 0)
        return 1;
    if (times) {
        rc = time_decode(data, size, times);
        free(data);
        return rc;
    }
    if (w3dc_sc3dmc_decode(data, size, NULL, NULL, &m, &err) != 0) {
        fprintf(stderr, "w3dc decode: %s: %s (offset %zu)\n", path, err.message, err.offset);
        free(data);
        return 1;
    }
    free(data);
    out = w3dc_cli_open_output(out_path);
    if (!out) {
        w3dc_sc3dmc_mesh_free(&m);
        return 1;
    }
    dump(out, &m, size);
    rc = ferror(out) ? 1 : 0;
    if (out != stdout)
        rc |= fclose(out) != 0;
    w3dc_sc3dmc_mesh_free(&m);
    return rc;
}

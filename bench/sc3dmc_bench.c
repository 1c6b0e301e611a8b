/* SC3DMC codec benchmark: sc3dmc_bench MESH.ply[.gz] QBITS RUNS [RAW_OUT [S3D_OUT]]
 *
 * Reads a triangle mesh (ASCII PLY, gzip or not), encodes it with the
 * reference parameters at QBITS position bits (parallelogram prediction,
 * binary), decodes it RUNS times, and prints one line of key=value figures:
 * median encode/decode ms (thread CPU time), median decode wall time, bytes,
 * bits per vertex, decoded triangles per second (CPU time), and the peak memory of one decode (output arrays + scratch, from a
 * counting allocator) against the output arrays alone.  RAW_OUT gets the
 * mesh as "n t" + float32 xyz + uint32 indices for the Draco side; S3D_OUT
 * the encoded stream (for profiling `w3dc decode --time`). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <zlib.h>

#include "sc3dmc.h"

/* CPU time of this thread: the bench machine is shared, and CPU time is
 * far less disturbed by other processes than wall time (also reported, as
 * it includes what CPU time hides: waiting for page faults to be served). */
static double clock_ms(clockid_t clock)
{
    struct timespec ts;
    clock_gettime(clock, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

static double now_ms(void)
{
    return clock_ms(CLOCK_THREAD_CPUTIME_ID);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

/* ASCII PLY: vertex x y z first (other properties ignored), faces as lists. */
static int read_ply(const char *path, struct w3dc_sc3dmc_mesh *m)
{
    gzFile f = gzopen(path, "rb");
    char line[1024];
    unsigned nprop = 0, nv = 0, nf = 0;
    if (!f)
        return -1;
    while (gzgets(f, line, sizeof line)) {
        if (sscanf(line, "element vertex %u", &nv) == 1)
            continue;
        if (sscanf(line, "element face %u", &nf) == 1)
            continue;
        if (strncmp(line, "property float", 14) == 0 && nf == 0)
            nprop++;
        if (strncmp(line, "end_header", 10) == 0)
            break;
    }
    memset(m, 0, sizeof *m);
    m->ncoord = nv;
    m->coords = malloc(12 * (size_t)nv);
    m->triangles = malloc(12 * (size_t)nf);
    if (!m->coords || !m->triangles)
        return -1;
    for (unsigned v = 0; v < nv; v++) {
        char *p = gzgets(f, line, sizeof line), *e;
        for (unsigned k = 0; p && k < 3; k++, p = e)
            m->coords[3 * v + k] = strtof(p, &e);
        if (!p)
            return -1;
    }
    for (unsigned t = 0; t < nf; t++) {
        unsigned c, a, b, d;
        if (!gzgets(f, line, sizeof line) || sscanf(line, "%u %u %u %u", &c, &a, &b, &d) != 4 || c != 3)
            return -1;
        if (a == b || b == d || a == d)
            continue;  /* the codec would drop them anyway */
        m->triangles[3 * m->ntriangles] = a;
        m->triangles[3 * m->ntriangles + 1] = b;
        m->triangles[3 * m->ntriangles + 2] = d;
        m->ntriangles++;
    }
    gzclose(f);
    return 0;
}

struct counting {
    size_t live, peak;
};

static void *count_alloc(void *user, size_t size)
{
    struct counting *c = user;
    size_t *p = malloc(size + sizeof *p);
    if (!p)
        return NULL;
    *p = size;
    c->live += size;
    if (c->live > c->peak)
        c->peak = c->live;
    return p + 1;
}

static void count_release(void *user, void *ptr)
{
    struct counting *c = user;
    size_t *p = (size_t *)ptr - 1;
    c->live -= *p;
    free(p);
}

int main(int argc, char **argv)
{
    struct w3dc_sc3dmc_mesh m, d;
    struct w3dc_sc3dmc_encode_params p = W3DC_SC3DMC_ENCODE_DEFAULTS;
    struct w3dc_sc3dmc_error err;
    struct counting cnt = {0, 0};
    struct w3dc_sc3dmc_allocator al = {count_alloc, count_release, &cnt};
    unsigned char *s = NULL;
    size_t size = 0, arrays;
    int runs;
    double *enc, *dec, *wall;
    if (argc < 4 || read_ply(argv[1], &m) != 0) {
        fprintf(stderr, "usage: sc3dmc_bench MESH.ply[.gz] QBITS RUNS [RAW_OUT [S3D_OUT]]\n");
        return 2;
    }
    p.coord_qbits = (uint32_t)atoi(argv[2]);
    runs = atoi(argv[3]);
    if (runs < 1)
        runs = 1;
    enc = malloc(sizeof *enc * (size_t)runs);
    dec = malloc(sizeof *dec * (size_t)runs);
    wall = malloc(sizeof *wall * (size_t)runs);
    for (int i = 0; i < runs; i++) {
        double t0 = now_ms();
        free(s);
        if (w3dc_sc3dmc_encode(&m, &p, &s, &size, NULL, &err) != 0) {
            fprintf(stderr, "encode: %s\n", err.message);
            return 1;
        }
        enc[i] = now_ms() - t0;
    }
    for (int i = 0; i < runs; i++) {
        double t0 = now_ms(), w0 = clock_ms(CLOCK_MONOTONIC);
        if (w3dc_sc3dmc_decode(s, size, NULL, i == 0 ? &al : NULL, &d, &err) != 0) {
            fprintf(stderr, "decode: %s\n", err.message);
            return 1;
        }
        dec[i] = now_ms() - t0;
        wall[i] = clock_ms(CLOCK_MONOTONIC) - w0;
        w3dc_sc3dmc_mesh_free(&d);
    }
    arrays = 12 * (size_t)m.ncoord + 12 * (size_t)m.ntriangles;
    {
        double dms = median(dec, runs);
        printf("vertices=%u triangles=%u bytes=%zu bpv=%.2f encode_ms=%.2f decode_ms=%.2f "
               "decode_wall_ms=%.2f mtri_per_s=%.2f peak_bytes=%zu arrays_bytes=%zu\n",
               (unsigned)m.ncoord, (unsigned)m.ntriangles, size, 8.0 * (double)size / m.ncoord,
               median(enc, runs), dms, median(wall, runs), m.ntriangles / dms / 1e3, cnt.peak, arrays);
    }
    if (argc > 4) {
        FILE *f = fopen(argv[4], "wb");
        uint32_t hdr[2] = {m.ncoord, m.ntriangles};
        if (!f || fwrite(hdr, sizeof hdr, 1, f) != 1 ||
            fwrite(m.coords, 12, m.ncoord, f) != m.ncoord ||
            fwrite(m.triangles, 12, m.ntriangles, f) != m.ntriangles || fclose(f) != 0)
            return 1;
    }
    if (argc > 5) {
        FILE *f = fopen(argv[5], "wb");
        if (!f || fwrite(s, 1, size, f) != size || fclose(f) != 0)
            return 1;
    }
    free(s);
    free(enc);
    free(dec);
    free(wall);
    free(m.coords);
    free(m.triangles);
    return 0;
}

/* SC3DMC codec: the coder pieces (arithmetic coder, models, Exp-Golomb,
 * escapes, ASCII primitives), the worked example of SC3DMC.md §13,
 * encode/decode round trips of synthetic meshes, hostile streams (distinct
 * result codes, truncation and bit-flip sweeps), limits and allocators. */
#include <stdlib.h>

#include "sc3dmc.h"
#include "sc3dmc_internal.h"
#include "test.h"

/* Deterministic pseudo-random numbers (xorshift32). */
static uint32_t rng_state = 2463534242u;
static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return rng_state;
}

/* ---- coder pieces -------------------------------------------------------- */

TEST(sc3dmc_ac_bits_round_trip)
{
    enum { N = 20000 };
    static unsigned bits[N];
    struct w3dc__buf buf = {0};
    struct w3dc__ac_enc e;
    struct w3dc__ac_dec d;
    struct w3dc__bit_model em, dm;
    for (int i = 0; i < N; i++)  /* skewed: mostly zeros, runs of ones */
        bits[i] = (rnd() % 100) < (i % 1000 < 500 ? 10u : 70u);
    w3dc__ac_enc_init(&e, &buf);
    w3dc__bit_model_init(&em);
    for (int i = 0; i < N; i++) {
        if (i % 3 == 0)
            w3dc__ac_enc_bit_static(&e, bits[i]);
        else
            w3dc__ac_enc_bit(&e, bits[i], &em);
    }
    w3dc__ac_enc_finish(&e);
    ASSERT(!buf.failed);
    ASSERT(buf.size < N / 8);  /* adaptive coding compresses the skewed bits */
    w3dc__ac_dec_init(&d, buf.data, buf.data + buf.size);
    w3dc__bit_model_init(&dm);
    for (int i = 0; i < N; i++) {
        unsigned b = i % 3 == 0 ? (unsigned)w3dc__ac_dec_bits_static(&d, 1)
                                : w3dc__ac_dec_bit(&d, &dm);
        ASSERT_EQ_INT(b, bits[i]);
    }
    free(buf.data);
}

TEST(sc3dmc_ac_static_bit_runs)
{
    /* Runs of 1 to 32 static bits between adaptive bits, which move the
     * length to every range a run can start from; the whole decoder state
     * must match that of the one-bit step of §5.2 (probability 2^12 of
     * 2^13, the adaptive bits' step) after every run. */
    enum { RUNS = 4000 };
    static uint32_t len[RUNS], val[RUNS];
    struct w3dc__buf buf = {0};
    struct w3dc__ac_enc e;
    struct w3dc__ac_dec d, ref;
    struct w3dc__bit_model em, dm, rm;
    w3dc__ac_enc_init(&e, &buf);
    w3dc__bit_model_init(&em);
    for (int i = 0; i < RUNS; i++) {
        len[i] = 1 + rnd() % 32;
        val[i] = rnd() >> (32 - len[i]);
        w3dc__ac_enc_bit(&e, i % 5 == 0, &em);
        for (uint32_t k = len[i]; k-- > 0;)
            w3dc__ac_enc_bit_static(&e, (val[i] >> k) & 1);
    }
    w3dc__ac_enc_finish(&e);
    ASSERT(!buf.failed);
    w3dc__ac_dec_init(&d, buf.data, buf.data + buf.size);
    ref = d;
    w3dc__bit_model_init(&dm);
    w3dc__bit_model_init(&rm);
    for (int i = 0; i < RUNS; i++) {
        uint64_t r = 0;
        ASSERT_EQ_INT(w3dc__ac_dec_bit(&d, &dm), i % 5 == 0);
        ASSERT_EQ_INT(w3dc__ac_dec_bit(&ref, &rm), i % 5 == 0);
        for (uint32_t k = 0; k < len[i]; k++)
            r = r << 1 | w3dc__ac_dec_bit_p0(&ref, 1u << (W3DC__BM_SHIFT - 1));
        ASSERT_EQ_INT(r, val[i]);
        ASSERT_EQ_INT(w3dc__ac_dec_bits_static(&d, len[i]), val[i]);
        ASSERT_EQ_INT(d.value, ref.value);
        ASSERT_EQ_INT(d.length, ref.length);
        ASSERT(d.p == ref.p);
    }
    free(buf.data);
}

TEST(sc3dmc_ac_symbols_round_trip)
{
    /* Model sizes: up to W3DC__DM_SMALL symbols decoded by counting, the
     * larger ones both with the lookup table and with the plain search. */
    static const uint32_t sizes[] = {2, 3, 4, 5, 11, 12, 17, 258, 2048};
    static struct w3dc__data_model em, dm;
    enum { N = 30000 };
    static uint32_t sym[N];
    for (size_t z = 0; z < sizeof sizes / sizeof sizes[0]; z++) {
        uint32_t n = sizes[z];
        struct w3dc__buf buf = {0};
        struct w3dc__ac_enc e;
        struct w3dc__ac_dec d;
        for (int i = 0; i < N; i++) {  /* geometric-ish, with the last symbol too */
            uint32_t s = 0;
            while (s + 1 < n && rnd() % 4 != 0)
                s++;
            sym[i] = i % 97 == 0 ? n - 1 : s;
        }
        w3dc__ac_enc_init(&e, &buf);
        w3dc__data_model_init(&em, n, 0);
        for (int i = 0; i < N; i++)
            w3dc__ac_enc_symbol(&e, sym[i], &em);
        w3dc__ac_enc_finish(&e);
        for (int lookup = 0; lookup < 2; lookup++) {  /* both searches */
            w3dc__ac_dec_init(&d, buf.data, buf.data + buf.size);
            w3dc__data_model_init(&dm, n, lookup);
            for (int i = 0; i < N; i++)
                ASSERT_EQ_INT(w3dc__ac_dec_symbol(&d, &dm), sym[i]);
        }
        free(buf.data);
    }
}

TEST(sc3dmc_lookup_table_matches_distribution)
{
    /* After each update, every slot holds the largest symbol whose dist
     * is at or below the slot's start: skewed counts (one symbol owning
     * many slots) and flat ones (many owning none). */
    static const uint32_t sizes[] = {5, 17, 258, 300, 2048};
    static struct w3dc__data_model m;
    for (size_t z = 0; z < sizeof sizes / sizeof sizes[0]; z++) {
        uint32_t n = sizes[z], updates = 0;
        w3dc__data_model_init(&m, n, 1);
        ASSERT(m.table_size > 0);
        for (int i = 0; updates < 40 && i < 4000000; i++) {
            uint32_t s = i % 2 ? rnd() % n : (rnd() % 8 ? rnd() % 3 : rnd() % n);
            uint32_t left = m.left;
            w3dc__data_model_count(&m, s);
            if (left != 1)
                continue;
            updates++;
            for (uint32_t t = 0; t < m.table_size + 2; t++) {
                uint32_t want = 0;
                while (want + 1 < n && m.dist[want + 1] <= t << m.table_shift)
                    want++;
                ASSERT_EQ_INT(m.table[t], want);
            }
        }
        ASSERT_EQ_INT(updates, 40);
    }
}

TEST(sc3dmc_expgolomb_and_escapes)
{
    static const uint32_t values[] = {0, 1, 2, 3, 7, 8, 255, 256, 257, 1000, 65535, 1u << 20,
                                      0x7FFFFFFFu, 0xFFFFFFFEu, 0xFFFFFFFFu};
    enum { NV = sizeof values / sizeof values[0] };
    static struct w3dc__data_model em, dm;
    struct w3dc__buf buf = {0};
    struct w3dc__ac_enc e;
    struct w3dc__ac_dec d;
    struct w3dc__bit_model eb, db;
    w3dc__ac_enc_init(&e, &buf);
    w3dc__bit_model_init(&eb);
    w3dc__data_model_init(&em, 258, 0);
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < NV; i++)
            w3dc__ac_enc_expgolomb(&e, values[i] >> k, (uint32_t)k, &eb);
    for (int i = 0; i < NV; i++)
        w3dc__ac_enc_escaped(&e, values[i], &em, 256, &eb);
    w3dc__ac_enc_finish(&e);
    w3dc__ac_dec_init(&d, buf.data, buf.data + buf.size);
    w3dc__bit_model_init(&db);
    w3dc__data_model_init(&dm, 258, 1);
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < NV; i++)
            ASSERT_EQ_INT(w3dc__ac_dec_expgolomb(&d, (uint32_t)k, &db), values[i] >> k);
    for (int i = 0; i < NV; i++)
        ASSERT_EQ_INT(w3dc__ac_dec_escaped(&d, &dm, 256, 0, &db), values[i]);
    free(buf.data);
}

TEST(sc3dmc_expgolomb_refuses_endless_unary)
{
    /* All-ones code bytes decode as ones forever: the decoder must stop. */
    uint8_t ff[64];
    struct w3dc__ac_dec d;
    struct w3dc__bit_model b;
    memset(ff, 0xFF, sizeof ff);
    w3dc__ac_dec_init(&d, ff, ff + sizeof ff);
    w3dc__bit_model_init(&b);
    ASSERT_EQ_INT(w3dc__ac_dec_expgolomb(&d, 0, &b), -1);
}

TEST(sc3dmc_ascii_primitives)
{
    static const uint32_t values[] = {0, 1, 126, 127, 128, 190, 191, 4222, 1u << 20, 0xFFFFFFFFu};
    struct w3dc__buf buf = {0};
    struct w3dc__in in;
    uint32_t v;
    w3dc__out_u32(&buf, 1, W3DC__START_CODE);
    ASSERT_EQ_INT(buf.size, 5);
    ASSERT_MEM_EQ(buf.data, "\x71\x03\x00\x00\x00", 5);  /* SC3DMC.md §2 */
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++)
        w3dc__out_uv(&buf, values[i]);
    ASSERT_EQ_INT(buf.data[5 + 3], 127);  /* 127 is escaped: 127, then 0 */
    ASSERT_EQ_INT(buf.data[5 + 4], 0);
    for (size_t i = 0; i < buf.size; i++)
        ASSERT(buf.data[i] < 128);
    in = (struct w3dc__in){buf.data, buf.data + buf.size, 1};
    ASSERT_EQ_INT(w3dc__in_u32(&in, &v), 0);
    ASSERT_EQ_INT(v, W3DC__START_CODE);
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++) {
        ASSERT_EQ_INT(w3dc__in_uv(&in, &v), 0);
        ASSERT_EQ_INT(v, values[i]);
    }
    ASSERT_EQ_INT(w3dc__in_uv(&in, &v), -1);  /* end of data */
    free(buf.data);
}

TEST(sc3dmc_zigzag)
{
    static const int64_t v[] = {0, -1, 1, -2, 2, 1000, -1000, INT32_MAX, INT32_MIN};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        ASSERT_EQ_INT(w3dc__unzz(w3dc__zz(v[i])), v[i]);
    ASSERT_EQ_INT(w3dc__zz(-1), 1);
    ASSERT_EQ_INT(w3dc__zz(2), 4);
}

TEST(sc3dmc_strerror_distinct)
{
    for (int a = 0; a < W3DC_SC3DMC_RESULT_COUNT; a++)
        for (int b = a + 1; b < W3DC_SC3DMC_RESULT_COUNT; b++)
            ASSERT(strcmp(w3dc_sc3dmc_strerror(a), w3dc_sc3dmc_strerror(b)) != 0);
    ASSERT_EQ_STR(w3dc_sc3dmc_strerror(W3DC_SC3DMC_RESULT_COUNT), "unknown result");
}

/* ---- synthetic meshes ---------------------------------------------------- */

/* A W x H grid (a wavy sheet) with normals, texcoords, a sub-mesh int
 * attribute and index-buffer ids, as the encoder takes it. */
struct grid {
    struct w3dc_sc3dmc_mesh m;
    struct w3dc_sc3dmc_float_attr fa;
    struct w3dc_sc3dmc_int_attr ia;
};

static void grid_make(struct grid *g, uint32_t w, uint32_t h)
{
    uint32_t n = w * h, t = 0;
    memset(g, 0, sizeof *g);
    g->m.ncoord = g->m.nnormal = n;
    g->m.coords = malloc(12 * (size_t)n);
    g->m.normals = malloc(12 * (size_t)n);
    g->m.ntriangles = 2 * (w - 1) * (h - 1);
    g->m.triangles = malloc(12 * (size_t)g->m.ntriangles);
    g->m.ibids = malloc(4 * (size_t)g->m.ntriangles);
    g->fa = (struct w3dc_sc3dmc_float_attr){.dim = 2, .type = W3DC_SC3DMC_FLOAT_TEXCOORD,
                                            .qbits = 10, .pred = 5, .qmode = -1};
    g->fa.data = malloc(8 * (size_t)n);
    g->ia = (struct w3dc_sc3dmc_int_attr){.dim = 1, .type = 0, .pred = 1};
    g->ia.data = malloc(4 * (size_t)n);
    g->m.nfloat = g->m.nint = 1;
    g->m.floats = &g->fa;
    g->m.ints = &g->ia;
    for (uint32_t y = 0; y < h; y++) {
        for (uint32_t x = 0; x < w; x++) {
            uint32_t v = y * w + x;
            float z = 0.1f * (float)((x * 7 + y * 3) % 5);
            g->m.coords[3 * v] = (float)x;
            g->m.coords[3 * v + 1] = (float)y;
            g->m.coords[3 * v + 2] = z;
            g->m.normals[3 * v] = 0.1f * (float)(x % 3);
            g->m.normals[3 * v + 1] = -0.2f;
            g->m.normals[3 * v + 2] = 1.0f;
            g->fa.data[2 * v] = (float)x / (float)w;
            g->fa.data[2 * v + 1] = (float)y / (float)h;
            g->ia.data[v] = (int32_t)(x * 2 / w);
        }
    }
    for (uint32_t y = 0; y + 1 < h; y++) {
        for (uint32_t x = 0; x + 1 < w; x++) {
            uint32_t v = y * w + x, *tri = g->m.triangles + 3 * (size_t)t;
            tri[0] = v; tri[1] = v + 1; tri[2] = v + w;
            tri[3] = v + 1; tri[4] = v + w + 1; tri[5] = v + w;
            g->m.ibids[t] = g->m.ibids[t + 1] = (x * 2 / w);
            t += 2;
        }
    }
}

static void grid_free(struct grid *g)
{
    free(g->m.coords);
    free(g->m.normals);
    free(g->m.triangles);
    free(g->m.ibids);
    free(g->fa.data);
    free(g->ia.data);
}

/* Encodes the grid with the given stream type; NULL on failure. */
static unsigned char *grid_stream(uint32_t w, uint32_t h, int ascii, size_t *size)
{
    struct grid g;
    struct w3dc_sc3dmc_encode_params p = W3DC_SC3DMC_ENCODE_DEFAULTS;
    unsigned char *s = NULL;
    grid_make(&g, w, h);
    p.stream_type = ascii ? W3DC_SC3DMC_ASCII : W3DC_SC3DMC_BINARY;
    if (w3dc_sc3dmc_encode(&g.m, &p, &s, size, NULL, NULL) != 0)
        s = NULL;
    grid_free(&g);
    return s;
}

static void canon(const uint32_t *t, uint32_t out[3])
{
    int k = t[1] < t[0] && t[1] < t[2] ? 1 : t[2] < t[0] && t[2] < t[1] ? 2 : 0;
    for (int i = 0; i < 3; i++)
        out[i] = t[(i + k) % 3];
}

static int cmp_tri(const void *a, const void *b)
{
    return memcmp(a, b, 3 * sizeof(uint32_t));
}

/* The decoded triangles of d, through vmap (decoded -> input vertex), are
 * the input's, each rotated, in any order. */
static void check_triangles(const struct w3dc_sc3dmc_mesh *d, const uint32_t *vmap,
                            const uint32_t *input)
{
    uint32_t *want = malloc(12 * (size_t)d->ntriangles), *got = malloc(12 * (size_t)d->ntriangles);
    int same;
    for (uint32_t t = 0; t < d->ntriangles; t++) {
        uint32_t m3[3] = {vmap[d->triangles[3 * t]], vmap[d->triangles[3 * t + 1]],
                          vmap[d->triangles[3 * t + 2]]};
        canon(m3, got + 3 * t);
        canon(input + 3 * t, want + 3 * t);
    }
    qsort(want, d->ntriangles, 12, cmp_tri);
    qsort(got, d->ntriangles, 12, cmp_tri);
    same = memcmp(want, got, 12 * (size_t)d->ntriangles) == 0;
    free(want);
    free(got);
    ASSERT(same);
}

/* Index-buffer id of a grid triangle: its cell's half of the grid. */
static uint32_t cell_id(const uint32_t v[3], uint32_t w)
{
    uint32_t x = v[0] % w;
    for (int i = 1; i < 3; i++)
        x = v[i] % w < x ? v[i] % w : x;
    return x * 2 / w;
}

TEST(sc3dmc_round_trip_grid)
{
    for (int ascii = 0; ascii < 2; ascii++) {
        struct grid g;
        struct w3dc_sc3dmc_encode_params p = W3DC_SC3DMC_ENCODE_DEFAULTS;
        struct w3dc_sc3dmc_mesh d;
        struct w3dc_sc3dmc_error err;
        unsigned char *s;
        size_t size;
        uint32_t *vmap, nid0 = 0;
        grid_make(&g, 12, 9);
        for (uint32_t t = 0; t < g.m.ntriangles; t++)
            nid0 += g.m.ibids[t] == 0;
        p.stream_type = ascii ? W3DC_SC3DMC_ASCII : W3DC_SC3DMC_BINARY;
        ASSERT_EQ_INT(w3dc_sc3dmc_encode(&g.m, &p, &s, &size, NULL, &err), 0);
        ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, NULL, &d, &err), 0);
        ASSERT_EQ_INT(d.stream_type, p.stream_type);
        ASSERT_EQ_INT(d.ncoord, g.m.ncoord);
        ASSERT_EQ_INT(d.ntriangles, g.m.ntriangles);
        ASSERT(d.triangle_order_coded);
        /* Decoded vertex -> grid vertex, from the (exact, integer) coords. */
        vmap = malloc(4 * (size_t)d.ncoord);
        for (uint32_t v = 0; v < d.ncoord; v++) {
            uint32_t x = (uint32_t)(d.coords[3 * v] + 0.5f), y = (uint32_t)(d.coords[3 * v + 1] + 0.5f);
            vmap[v] = y * 12 + x;
            ASSERT_NEAR(d.coords[3 * v + 2], g.m.coords[3 * vmap[v] + 2], 11.0 / 4095);
            ASSERT_NEAR(d.floats[0].data[2 * v], g.fa.data[2 * vmap[v]], 1.0 / 1023);
            ASSERT_EQ_INT(d.ints[0].data[v], g.ia.data[vmap[v]]);
            ASSERT(d.normals[3 * v + 2] > 0.9f);
        }
        /* Triangles: the input's, rotated; grouped by index-buffer id (the
         * cells of the left half of the grid first). */
        check_triangles(&d, vmap, g.m.triangles);
        for (uint32_t t = 0; t < d.ntriangles; t++) {
            uint32_t m3[3] = {vmap[d.triangles[3 * t]], vmap[d.triangles[3 * t + 1]],
                              vmap[d.triangles[3 * t + 2]]};
            ASSERT_EQ_INT(cell_id(m3, 12), t >= nid0);
        }
        free(vmap);
        w3dc_sc3dmc_mesh_free(&d);
        free(s);
        grid_free(&g);
    }
}

/* Random triangle soups (edges shared by up to many triangles, repeated
 * triangles, several components): the decoder gathers each vertex's
 * prediction candidates while it decodes the connectivity, the encoder
 * searches the mesh for them (w3dc__candidates); any disagreement would
 * decode other coordinates.  Vertex i sits at (i % 8, i / 8, 0), so the
 * decoded coordinates name their input vertex. */
TEST(sc3dmc_round_trip_soups)
{
    for (int round = 0; round < 24; round++) {
        struct w3dc_sc3dmc_mesh m, d;
        struct w3dc_sc3dmc_encode_params p = W3DC_SC3DMC_ENCODE_DEFAULTS;
        struct w3dc_sc3dmc_error err;
        unsigned char *s;
        size_t size;
        uint32_t nv = 3 + rnd() % 62, nt = 1 + rnd() % 150, *vmap;
        memset(&m, 0, sizeof m);
        m.ncoord = nv;
        m.coords = calloc(3 * (size_t)nv, sizeof *m.coords);
        m.triangles = malloc(12 * (size_t)nt);
        for (uint32_t v = 0; v < nv; v++) {
            m.coords[3 * v] = (float)(v % 8);
            m.coords[3 * v + 1] = (float)(v / 8);
        }
        while (m.ntriangles < nt) {
            uint32_t *t = m.triangles + 3 * (size_t)m.ntriangles;
            if (m.ntriangles > 0 && rnd() % 2) {  /* on an edge already used */
                memcpy(t, m.triangles + 3 * (size_t)(rnd() % m.ntriangles), 2 * sizeof *t);
            } else {
                t[0] = rnd() % nv;
                t[1] = rnd() % nv;
            }
            t[2] = rnd() % nv;
            if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
                m.ntriangles++;
        }
        p.coord_pred = round % 3 == 2 ? W3DC_SC3DMC_PRED_DIFFERENTIAL
                                      : W3DC_SC3DMC_PRED_PARALLELOGRAM;
        p.stream_type = round % 4 == 3 ? W3DC_SC3DMC_ASCII : W3DC_SC3DMC_BINARY;
        ASSERT_EQ_INT(w3dc_sc3dmc_encode(&m, &p, &s, &size, NULL, &err), 0);
        ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, NULL, &d, &err), 0);
        ASSERT_EQ_INT(d.ntriangles, m.ntriangles);
        vmap = malloc(4 * (size_t)d.ncoord);
        for (uint32_t v = 0; v < d.ncoord; v++) {
            float x = d.coords[3 * v], y = d.coords[3 * v + 1];
            vmap[v] = (uint32_t)(y + 0.5f) * 8 + (uint32_t)(x + 0.5f);
            ASSERT(vmap[v] < nv);
            ASSERT_NEAR(x, m.coords[3 * vmap[v]], 1e-3);
            ASSERT_NEAR(y, m.coords[3 * vmap[v] + 1], 1e-3);
        }
        check_triangles(&d, vmap, m.triangles);
        free(vmap);
        w3dc_sc3dmc_mesh_free(&d);
        free(s);
        free(m.coords);
        free(m.triangles);
    }
}

/* The tetrahedron of SC3DMC.md §13: 152 bytes, known fields. */
TEST(sc3dmc_worked_example_tetra)
{
    static float coords[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    static uint32_t tris[] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    struct w3dc_sc3dmc_mesh m = {.ncoord = 4, .ntriangles = 4, .coords = coords, .triangles = tris};
    struct w3dc_sc3dmc_mesh d;
    unsigned char *s;
    size_t size;
    ASSERT_EQ_INT(w3dc_sc3dmc_encode(&m, NULL, &s, &size, NULL, NULL), 0);
    ASSERT_EQ_INT(size, 152);
    ASSERT_MEM_EQ(s, "\xf1\x01\x00\x00\x98\x00\x00\x00\x02\x00\x00\xf0\x41\x0f", 14);
    ASSERT_MEM_EQ(s + 0x40, "\x0e\x00\x00\x00\x04\x00\x00\x00\xff\xff\xff\x7f\x31\xc7", 14);
    ASSERT_MEM_EQ(s + 0x79, "\x1f\x00\x00\x00\x45", 5);
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, NULL, &d, NULL), 0);
    ASSERT_EQ_INT(d.coord_bytes, 31);
    ASSERT_EQ_INT(d.connectivity_bytes, 62);
    /* decoded order (0,0,0) (0,1,0) (1,0,0) (0,0,1); triangles (0,1,2) (0,2,3) (0,3,1) (1,3,2) */
    ASSERT_EQ_INT(d.coords[4], 1.0f);
    ASSERT_EQ_INT(d.coords[6], 1.0f);
    ASSERT_EQ_INT(d.triangles[9], 1);
    ASSERT_EQ_INT(d.triangles[10], 3);
    ASSERT_EQ_INT(d.triangles[11], 2);
    w3dc_sc3dmc_mesh_free(&d);
    free(s);
}

TEST(sc3dmc_encoder_drops_degenerate_and_codes_large_fans)
{
    enum { FAN = 300 };
    static float coords[3 * (FAN + 2)];
    static uint32_t tris[3 * (FAN + 1)];
    struct w3dc_sc3dmc_mesh m = {.ncoord = FAN + 2, .ntriangles = FAN + 1, .coords = coords,
                                 .triangles = tris};
    struct w3dc_sc3dmc_encode_report report;
    struct w3dc_sc3dmc_mesh d;
    unsigned char *s;
    size_t size;
    for (int i = 0; i <= FAN; i++) {  /* a closed fan around vertex 0 ... */
        coords[3 * (i + 1)] = (float)i;
        coords[3 * (i + 1) + 1] = (float)(i * i % 17);
        tris[3 * i] = 0;
        tris[3 * i + 1] = 1 + (uint32_t)i;
        tris[3 * i + 2] = 1 + (uint32_t)(i + 1) % FAN;
    }
    tris[3 * FAN + 1] = tris[3 * FAN + 2] = 5;  /* ... and one triangle (0, 5, 5) */
    ASSERT_EQ_INT(w3dc_sc3dmc_encode(&m, NULL, &s, &size, &report, NULL), 0);
    ASSERT_EQ_INT(report.dropped_triangles, 1);
    ASSERT_EQ_INT(report.large_fans, 1);
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, NULL, &d, NULL), 0);
    ASSERT_EQ_INT(d.ntriangles, FAN);
    for (uint32_t t = 0; t < FAN; t++)
        ASSERT_EQ_INT(d.triangles[3 * t], 0);
    w3dc_sc3dmc_mesh_free(&d);
    free(s);
}

TEST(sc3dmc_encoder_refuses_bad_input)
{
    static float coords[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    static uint32_t bad_tri[] = {0, 1, 3};
    struct w3dc_sc3dmc_mesh m = {.ncoord = 3, .ntriangles = 1, .coords = coords, .triangles = bad_tri};
    struct w3dc_sc3dmc_encode_params p = W3DC_SC3DMC_ENCODE_DEFAULTS;
    struct w3dc_sc3dmc_error err;
    unsigned char *s;
    size_t size;
    ASSERT_EQ_INT(w3dc_sc3dmc_encode(&m, NULL, &s, &size, NULL, &err), W3DC_SC3DMC_INDEX_OUT_OF_RANGE);
    ASSERT(s == NULL);
    bad_tri[2] = 2;
    p.coord_qbits = 31;
    ASSERT_EQ_INT(w3dc_sc3dmc_encode(&m, &p, &s, &size, NULL, &err), W3DC_SC3DMC_BAD_PARAMS);
    p = (struct w3dc_sc3dmc_encode_params)W3DC_SC3DMC_ENCODE_DEFAULTS;
    p.coord_pred = 3;  /* not implemented by SC3DMC's reference */
    ASSERT_EQ_INT(w3dc_sc3dmc_encode(&m, &p, &s, &size, NULL, &err), W3DC_SC3DMC_BAD_PARAMS);
    coords[4] = INFINITY;
    ASSERT_EQ_INT(w3dc_sc3dmc_encode(&m, NULL, &s, &size, NULL, &err), W3DC_SC3DMC_BAD_MESH);
    coords[4] = 0;
}

/* ---- hostile streams ------------------------------------------------------ */

static void put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

static int decode_code(const unsigned char *s, size_t size, const struct w3dc_sc3dmc_limits *lim)
{
    struct w3dc_sc3dmc_mesh d;
    struct w3dc_sc3dmc_error err;
    int rc = w3dc_sc3dmc_decode(s, size, lim, NULL, &d, &err);
    if (rc == 0)
        w3dc_sc3dmc_mesh_free(&d);
    else if (err.result != rc || !err.message[0])
        return -1;  /* the error struct must tell the same code */
    return rc;
}

TEST(sc3dmc_hostile_distinct_codes)
{
    size_t size;
    unsigned char *s = grid_stream(6, 5, 0, &size), *c = malloc(size + 1);
    struct w3dc_sc3dmc_limits lim = W3DC_SC3DMC_LIMITS_DEFAULT;
    ASSERT(s && c);
    ASSERT_EQ_INT(decode_code(s, size, NULL), 0);
    memcpy(c, s, size);
    c[0] ^= 1;
    ASSERT_EQ_INT(decode_code(c, size, NULL), W3DC_SC3DMC_BAD_START_CODE);
    ASSERT_EQ_INT(decode_code(s, size - 1, NULL), W3DC_SC3DMC_TRUNCATED);
    memcpy(c, s, size);
    c[size] = 0;
    ASSERT_EQ_INT(decode_code(c, size + 1, NULL), W3DC_SC3DMC_BAD_STREAM_SIZE);
    put_u32(c + 4, (uint32_t)size + 1);  /* the stream says so too: bytes after the arrays */
    ASSERT_EQ_INT(decode_code(c, size + 1, NULL), W3DC_SC3DMC_TRAILING_BYTES);
    memcpy(c, s, size);
    c[8] = 1;  /* encode mode SVA */
    ASSERT_EQ_INT(decode_code(c, size, NULL), W3DC_SC3DMC_BAD_ENCODE_MODE);
    memcpy(c, s, size);
    c[0x3a] = 0;  /* coord qbits */
    ASSERT_EQ_INT(decode_code(c, size, NULL), W3DC_SC3DMC_BAD_QBITS);
    memcpy(c, s, size);
    put_u32(c + 0x12, 29);  /* nnormal != ncoord */
    ASSERT_EQ_INT(decode_code(c, size, NULL), W3DC_SC3DMC_BAD_HEADER);
    lim.max_vertices = 29;
    ASSERT_EQ_INT(decode_code(s, size, &lim), W3DC_SC3DMC_OVER_LIMIT);
    lim = (struct w3dc_sc3dmc_limits)W3DC_SC3DMC_LIMITS_DEFAULT;
    lim.max_bytes = 1000;
    ASSERT_EQ_INT(decode_code(s, size, &lim), W3DC_SC3DMC_OVER_LIMIT);
    lim = (struct w3dc_sc3dmc_limits)W3DC_SC3DMC_LIMITS_DEFAULT;
    lim.max_valence = 5;  /* the grid has vertices with 6 triangles */
    ASSERT_EQ_INT(decode_code(s, size, &lim), W3DC_SC3DMC_OVER_LIMIT);
    memcpy(c, s, size);
    put_u32(c + 0x0e, 0x7FFFFFFF);  /* ncoord far beyond what the bytes can hold */
    lim.max_vertices = UINT32_MAX;
    lim.max_bytes = SIZE_MAX;
    ASSERT_EQ_INT(decode_code(c, size, &lim), W3DC_SC3DMC_BAD_HEADER);
    free(s);
    free(c);
}

/* The coordinates are decoded alongside the connectivity, but their errors
 * come after its own, as the stream orders them: an error in the coordinate
 * array shows only when the connectivity decodes. */
TEST(sc3dmc_coord_errors_after_connectivity)
{
    size_t size, start;
    unsigned char *s = grid_stream(6, 5, 0, &size), *c = malloc(size);
    struct w3dc_sc3dmc_mesh d;
    struct w3dc_sc3dmc_error err;
    uint32_t arrays, coord_bytes;
    ASSERT(s && c);
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, NULL, &d, &err), 0);
    arrays = d.coord_bytes + d.normal_bytes;
    for (uint32_t a = 0; a < d.nfloat; a++)
        arrays += d.floats[a].section_bytes;
    for (uint32_t a = 0; a < d.nint; a++)
        arrays += d.ints[a].section_bytes;
    start = size - arrays;  /* the arrays end the stream */
    coord_bytes = d.coord_bytes;
    w3dc_sc3dmc_mesh_free(&d);

    memcpy(c, s, size);
    c[start + 4] |= 0x08;  /* a reserved bit of the coordinates' mask */
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(c, size, NULL, NULL, &d, &err), W3DC_SC3DMC_BAD_BINARIZATION);
    ASSERT_EQ_INT((int)err.offset, (int)start);
    ASSERT(strstr(err.message, "coord array") != NULL);
    memcpy(c, s, size);
    /* All ones after the code string's first bytes (the escape parameters):
     * the coded values go out of range at a vertex past the first. */
    memset(c + start + 9, 0xFF, coord_bytes - 9);
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(c, size, NULL, NULL, &d, &err), W3DC_SC3DMC_BAD_VALUE);
    ASSERT(strstr(err.message, "coord array") != NULL && err.item > 0);

    /* With one triangle fewer in the header, the connectivity fails at its
     * end, and its error is the one told, whatever the coordinates hold. */
    for (int bad_coords = 0; bad_coords < 3; bad_coords++) {
        memcpy(c, s, size);
        put_u32(c + 0x1e, 2 * 5 * 4 - 1);  /* ntriangles */
        if (bad_coords == 1)
            c[start + 4] |= 0x08;
        if (bad_coords == 2)
            memset(c + start + 9, 0xFF, coord_bytes - 9);
        ASSERT_EQ_INT(w3dc_sc3dmc_decode(c, size, NULL, NULL, &d, &err),
                      W3DC_SC3DMC_BAD_CONNECTIVITY);
        ASSERT(strstr(err.message, "more triangles than ntriangles") != NULL);
    }
    free(s);
    free(c);
}

/* Every prefix, each in its own exact-size allocation (so that ASan sees
 * a read past it), fails cleanly: as it is (the size field), and with the
 * size field patched so that the sections themselves run short. */
TEST(sc3dmc_truncation_sweep)
{
    for (int ascii = 0; ascii < 2; ascii++) {
        size_t size;
        unsigned char *s = grid_stream(7, 6, ascii, &size);
        ASSERT(s);
        for (size_t n = 0; n < size; n++) {
            struct w3dc__buf fix = {0};
            unsigned char *c = malloc(n ? n : 1);
            ASSERT(c);
            memcpy(c, s, n);
            int cut = decode_code(c, n, NULL), patched = 1;
            if (n >= (ascii ? 10u : 8u)) {
                w3dc__out_u32(&fix, ascii, (uint32_t)n);
                memcpy(c + (ascii ? 5 : 4), fix.data, ascii ? 5 : 4);
                free(fix.data);
                patched = decode_code(c, n, NULL);
            }
            free(c);
            ASSERT(cut > 0 && patched > 0);
        }
        free(s);
    }
}

/* Every single-bit flip: no crash, no sanitizer report; a stream that still
 * decodes gives indices in range. */
TEST(sc3dmc_bit_flip_sweep)
{
    for (int ascii = 0; ascii < 2; ascii++) {
        size_t size;
        unsigned char *s = grid_stream(5, 4, ascii, &size), *c = malloc(size);
        ASSERT(s && c);
        for (size_t bit = 0; bit < 8 * size; bit++) {
            struct w3dc_sc3dmc_mesh d;
            int rc;
            memcpy(c, s, size);
            c[bit / 8] ^= (unsigned char)(1u << (bit % 8));
            rc = w3dc_sc3dmc_decode(c, size, NULL, NULL, &d, NULL);
            ASSERT(rc >= 0 && rc < W3DC_SC3DMC_RESULT_COUNT);
            if (rc == 0) {
                for (size_t k = 0; k < 3 * (size_t)d.ntriangles; k++)
                    ASSERT(d.triangles[k] < d.ncoord);
                w3dc_sc3dmc_mesh_free(&d);
            }
        }
        free(s);
        free(c);
    }
}

/* ---- probe and allocators ------------------------------------------------- */

struct counting {
    size_t live, peak, fail_after;
    int calls;
};

static void *count_alloc(void *user, size_t size)
{
    struct counting *c = user;
    size_t *p;
    if (c->fail_after && ++c->calls >= (int)c->fail_after)
        return NULL;
    p = malloc(size + sizeof *p);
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

TEST(sc3dmc_probe_and_allocator)
{
    size_t size;
    unsigned char *s = grid_stream(8, 8, 0, &size);
    struct w3dc_sc3dmc_info info;
    struct counting cnt = {0};
    struct w3dc_sc3dmc_allocator al = {count_alloc, count_release, &cnt};
    struct w3dc_sc3dmc_mesh d;
    ASSERT(s);
    ASSERT_EQ_INT(w3dc_sc3dmc_probe(s, size, NULL, &info, NULL), 0);
    ASSERT_EQ_INT(info.ncoord, 64);
    ASSERT_EQ_INT(info.nnormal, 64);
    ASSERT_EQ_INT(info.ntriangles, 98);
    ASSERT_EQ_INT(info.nfloat, 1);
    ASSERT_EQ_INT(info.floats[0].dim, 2);
    ASSERT_EQ_INT(info.floats[0].type, W3DC_SC3DMC_FLOAT_TEXCOORD);
    ASSERT_EQ_INT(info.ints[0].dim, 1);
    ASSERT_EQ_INT(info.coord_qbits, 12);
    ASSERT(info.triangle_order_coded);
    ASSERT(info.output_bytes >= 64 * (12 + 12 + 8 + 4) + 98 * 12);
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, &al, &d, NULL), 0);
    ASSERT_EQ_INT(cnt.live, info.output_bytes);  /* the scratch is released */
    ASSERT_EQ_INT(cnt.peak, info.output_bytes + info.scratch_bytes);
    w3dc_sc3dmc_mesh_free(&d);
    ASSERT_EQ_INT(cnt.live, 0);
    for (size_t k = 1; k <= 2; k++) {  /* a failing allocator leaks nothing */
        cnt = (struct counting){0, 0, k, 0};
        ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, &al, &d, NULL), W3DC_SC3DMC_NO_MEMORY);
        ASSERT_EQ_INT(cnt.live, 0);
    }
    free(s);
}

/* The front's lists start small and grow through the caller's allocator:
 * a 120 x 120 grid outgrows their first sizes, decodes the
 * same as through libc, and takes less than the per-vertex and
 * per-triangle lists would; the growth stays within limits->max_bytes and
 * fails cleanly when memory runs out. */
TEST(sc3dmc_front_grows_within_limits)
{
    size_t size;
    unsigned char *s = grid_stream(120, 120, 0, &size);
    struct w3dc_sc3dmc_info info;
    struct counting cnt = {0};
    struct w3dc_sc3dmc_allocator al = {count_alloc, count_release, &cnt};
    struct w3dc_sc3dmc_limits lim = W3DC_SC3DMC_LIMITS_DEFAULT;
    struct w3dc_sc3dmc_mesh d, ref;
    struct w3dc_sc3dmc_error err;
    size_t lists;
    ASSERT(s);
    ASSERT_EQ_INT(w3dc_sc3dmc_probe(s, size, NULL, &info, NULL), 0);
    lists = 4 * (size_t)info.ncoord + 4 * (size_t)info.ntriangles;
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, NULL, &ref, NULL), 0);
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, &al, &d, NULL), 0);
    ASSERT(cnt.peak > info.output_bytes + info.scratch_bytes);  /* it grew */
    ASSERT(cnt.peak < info.output_bytes + info.scratch_bytes + lists / 4);
    ASSERT(memcmp(d.coords, ref.coords, 12 * (size_t)d.ncoord) == 0);
    ASSERT(memcmp(d.triangles, ref.triangles, 12 * (size_t)d.ntriangles) == 0);
    w3dc_sc3dmc_mesh_free(&d);
    w3dc_sc3dmc_mesh_free(&ref);
    ASSERT_EQ_INT(cnt.live, 0);
    /* No room to grow: the limit is the probe's own figure. */
    lim.max_bytes = info.output_bytes + info.scratch_bytes;
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, &lim, &al, &d, &err), W3DC_SC3DMC_OVER_LIMIT);
    ASSERT(strstr(err.message, "front") != NULL);
    ASSERT_EQ_INT(cnt.live, 0);
    /* Out of memory at the first growth (allocations 1-2: output and
     * scratch, 3-4: the front's first lists). */
    cnt = (struct counting){0, 0, 5, 0};
    ASSERT_EQ_INT(w3dc_sc3dmc_decode(s, size, NULL, &al, &d, &err), W3DC_SC3DMC_NO_MEMORY);
    ASSERT(strstr(err.message, "front") != NULL);
    ASSERT_EQ_INT(cnt.live, 0);
    free(s);
}

/* Table 1 ("OtherAttributes") reading of SC3DMC attributes: the reference
 * vectors of both layouts (count 1, 8, 9; literal float and native), and
 * synthetic meshes that break the rules (shared vertex, bone out of range,
 * too many weights, zero weights). */
#include <stdlib.h>

#include "sc3dmc.h"
#include "test.h"

static int load(const char *vector, struct w3dc_sc3dmc_mesh *m)
{
    char rel[256];
    const char *name = strrchr(vector, '/') ? strrchr(vector, '/') + 1 : vector;
    FILE *f;
    long len;
    unsigned char *buf;
    int rc = -1;
    snprintf(rel, sizeof rel, "vectors/%s/%s.s3d", vector, name);
    f = fopen(test_shared_path(rel), "rb");
    if (!f)
        return -1;
    if (fseek(f, 0, SEEK_END) == 0 && (len = ftell(f)) > 0 && fseek(f, 0, SEEK_SET) == 0 &&
        (buf = malloc((size_t)len))) {
        if (fread(buf, 1, (size_t)len, f) == (size_t)len)
            rc = w3dc_sc3dmc_decode(buf, (size_t)len, NULL, NULL, m, NULL);
        free(buf);
    }
    fclose(f);
    return rc;
}

/* Per-vertex values of a vector; the arrays are malloc'd. */
struct skin {
    struct w3dc_sc3dmc_mesh m;
    struct w3dc_sc3dmc_layout l;
    uint32_t *sub;
    uint16_t *joints;
    float *weights;
};

/* per_vertex: check the vertices only (no triangle sub-mesh check). */
static int skin_load(const char *vector, uint32_t nbones, int per_vertex, struct skin *s)
{
    uint32_t ntri;
    int rc;
    memset(s, 0, sizeof *s);
    if (load(vector, &s->m) != 0 || w3dc_sc3dmc_layout_find(&s->m, &s->l, NULL) != 0)
        return -1;
    s->sub = malloc(4 * (size_t)s->m.ncoord);
    s->joints = malloc(8 * (size_t)s->m.ncoord);
    s->weights = malloc(16 * (size_t)s->m.ncoord);
    ntri = s->m.ntriangles;
    if (per_vertex)
        s->m.ntriangles = 0;
    rc = w3dc_sc3dmc_vertex_layout(&s->m, &s->l, nbones, 0, s->sub, s->joints, s->weights, NULL);
    s->m.ntriangles = ntri;
    return rc;
}

static void skin_free(struct skin *s)
{
    w3dc_sc3dmc_mesh_free(&s->m);
    free(s->sub);
    free(s->joints);
    free(s->weights);
}

/* Weights sum to 1; zero weights have bone 0; bones < nbones. */
static int skin_valid(const struct skin *s, uint32_t nbones)
{
    for (uint32_t v = 0; v < s->m.ncoord; v++) {
        float sum = 0;
        for (int k = 0; k < 4; k++) {
            float w = s->weights[4 * v + k];
            sum += w;
            if (w < 0 || (w == 0 && s->joints[4 * v + k] != 0) || s->joints[4 * v + k] >= nbones)
                return 0;
        }
        if (fabsf(sum - 1.0f) > 1e-5f)
            return 0;
    }
    return 1;
}

/* The literal (one float attribute) and native (int + float) layouts of the
 * same skinned bunny give the same bones and nearly the same weights. */
static void same_skin(const char *literal, const char *native, uint32_t count)
{
    struct skin a, b;
    if (skin_load(literal, 24, 1, &a) != 0 || skin_load(native, 24, 1, &b) != 0) {
        test__fail(__FILE__, __LINE__, "%s or %s does not load", literal, native);
        return;
    }
    ASSERT_EQ_INT(a.l.count, count);
    ASSERT_EQ_INT(b.l.count, count);
    ASSERT_EQ_INT(a.l.skin_float, 0);
    ASSERT(a.l.joints_int < 0 && b.l.skin_float < 0);
    ASSERT_EQ_INT(b.l.joints_int, 0);
    ASSERT_EQ_INT(b.l.weights_float, 0);
    ASSERT(skin_valid(&a, 24) && skin_valid(&b, 24));
    ASSERT_EQ_INT(a.m.ncoord, b.m.ncoord);
    for (uint32_t v = 0; v < a.m.ncoord; v++) {
        ASSERT_EQ_INT(a.sub[v], b.sub[v]);
        for (int k = 0; k < 4; k++) {
            ASSERT_NEAR(a.weights[4 * v + k], b.weights[4 * v + k], 2e-3);
            if (a.weights[4 * v + k] > 0 && b.weights[4 * v + k] > 0)
                ASSERT_EQ_INT(a.joints[4 * v + k], b.joints[4 * v + k]);
        }
    }
    skin_free(&a);
    skin_free(&b);
}

TEST(sc3dmc_table1_skin8_both_layouts)
{
    TEST_NEED_SHARED();
    same_skin("sc3dmc/e1_skin8_floatattr", "sc3dmc/e2_skin8_native", 8);
}

TEST(sc3dmc_table1_skin9_both_layouts)
{
    struct skin s;
    TEST_NEED_SHARED();
    same_skin("sc3dmc/f1_skin9_floatattr", "sc3dmc/f2_skin9_native", 9);
    /* The synthetic sub-mesh split of the bunny cuts through triangles:
     * Table 1 forbids that, and the vertex is named. */
    ASSERT_EQ_INT(load("sc3dmc/f1_skin9_floatattr", &s.m), 0);
    {
        struct w3dc_sc3dmc_error err;
        uint32_t *sub = malloc(4 * (size_t)s.m.ncoord);
        ASSERT_EQ_INT(w3dc_sc3dmc_vertex_layout(&s.m, NULL, 24, 0, sub, NULL, NULL, &err),
                      W3DC_SC3DMC_SHARED_VERTEX);
        ASSERT(err.item < s.m.ncoord);
        free(sub);
        /* too few bones for the content */
        ASSERT_EQ_INT(w3dc_sc3dmc_vertex_layout(&s.m, NULL, 12, 0, NULL, NULL, NULL, &err),
                      W3DC_SC3DMC_BONE_OUT_OF_RANGE);
        ASSERT(strstr(err.message, "vertex") != NULL);
        ASSERT(err.item < s.m.ncoord);
    }
    w3dc_sc3dmc_mesh_free(&s.m);
}

TEST(sc3dmc_table1_submesh_count1)
{
    static const char *const cases[] = {"sc3dmc/d1_submesh_int1", "sc3dmc/d2_submesh_int1_diff",
                                        "sc3dmc/d3_submesh_float1"};
    struct skin first, s;
    struct w3dc_sc3dmc_error err;
    TEST_NEED_SHARED();
    ASSERT_EQ_INT(skin_load(cases[0], 0, 0, &first), 0);
    for (int c = 0; c < 3; c++) {
        ASSERT_EQ_INT(skin_load(cases[c], 0, 0, &s), 0);
        ASSERT_EQ_INT(s.l.count, 1);
        for (uint32_t v = 0; v < s.m.ncoord; v++) {
            ASSERT(s.sub[v] <= 2);
            ASSERT_EQ_INT(s.sub[v], first.sub[v]);
            ASSERT_EQ_INT(s.joints[4 * v], 0);
            ASSERT_EQ_INT(s.weights[4 * v], 1.0f);
        }
        ASSERT_EQ_INT(w3dc_sc3dmc_vertex_layout(&s.m, &s.l, 0, 2, NULL, NULL, NULL, &err),
                      W3DC_SC3DMC_SUBMESH_OUT_OF_RANGE);
        ASSERT_EQ_INT(first.sub[err.item], 2);
        skin_free(&s);
    }
    skin_free(&first);
    /* native per-triangle index buffers: no per-vertex Table 1 data */
    ASSERT_EQ_INT(skin_load("sc3dmc/d4_submesh_ibid", 0, 0, &s), 0);
    ASSERT_EQ_INT(s.l.count, 0);
    ASSERT_EQ_INT(s.sub[0], 0);
    skin_free(&s);
}

TEST(sc3dmc_table1_real_characters)
{
    static const struct {
        const char *name;
        uint32_t count;
        int texcoord;
    } cases[] = {
        {"sc3dmc-real/cm1_cesiumman_skin8", 8, 0},   {"sc3dmc-real/fx1_fox_skin8", 8, 0},
        {"sc3dmc-real/fx2_fox_skin8_native", 8, 0},  {"sc3dmc-real/gl1_girl_skin9", 9, 0},
        {"sc3dmc-real/wz1_wizard_skin9", 9, 0},      {"sc3dmc/c1_sphere_nuv", 0, 0},
        {"sc3dmc-real/tr2_milktruck_submesh_int1", 1, -1},
    };
    TEST_NEED_SHARED();
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        struct skin s;
        int rc = skin_load(cases[c].name, 0, 0, &s);
        if (rc != 0)
            test__fail(__FILE__, __LINE__, "%s: %s", cases[c].name, w3dc_sc3dmc_strerror(rc));
        ASSERT_EQ_INT(rc, 0);
        ASSERT_EQ_INT(s.l.count, cases[c].count);
        ASSERT_EQ_INT(s.l.texcoord, cases[c].texcoord);
        ASSERT(skin_valid(&s, 65536));
        skin_free(&s);
    }
}

/* A decoded-like mesh: 4 vertices, 2 triangles, one float attribute. */
struct tiny {
    struct w3dc_sc3dmc_mesh m;
    struct w3dc_sc3dmc_float_attr fa;
    float coords[12], data[4 * 9];
    uint32_t tris[6];
};

static void tiny_make(struct tiny *t, uint32_t dim)
{
    static const uint32_t tris[6] = {0, 1, 2, 0, 2, 3};
    memset(t, 0, sizeof *t);
    memcpy(t->tris, tris, sizeof tris);
    t->fa.dim = dim;
    t->fa.data = t->data;
    t->m = (struct w3dc_sc3dmc_mesh){.ncoord = 4, .ntriangles = 2, .nfloat = 1,
                                     .coords = t->coords, .triangles = t->tris, .floats = &t->fa};
    for (uint32_t v = 0; v < 4 && dim >= 8; v++) {
        float *x = t->data + v * dim;
        x[0] = 1.0009f;  /* a dequantized bone index: rounds to 1 */
        x[1] = 2.9991f;
        x[4] = 0.25f;
        x[5] = 0.5f;     /* weights 0.25 0.5 0 0: renormalised to 1/3 2/3 */
        x[2] = 40;       /* weight 0: this index is invalid, not out of range */
    }
}

TEST(sc3dmc_table1_synthetic)
{
    struct tiny t;
    struct w3dc_sc3dmc_layout l;
    struct w3dc_sc3dmc_error err;
    uint32_t sub[4];
    uint16_t joints[16];
    float weights[16];

    tiny_make(&t, 9);  /* all in sub-mesh 0 */
    ASSERT_EQ_INT(w3dc_sc3dmc_layout_find(&t.m, &l, &err), 0);
    ASSERT_EQ_INT(l.count, 9);
    ASSERT_EQ_INT(w3dc_sc3dmc_vertex_layout(&t.m, &l, 4, 1, sub, joints, weights, &err), 0);
    ASSERT_EQ_INT(joints[0], 1);
    ASSERT_EQ_INT(joints[1], 3);
    ASSERT_EQ_INT(joints[2], 0);
    ASSERT_NEAR(weights[0], 1.0 / 3, 1e-6);
    ASSERT_NEAR(weights[1], 2.0 / 3, 1e-6);
    ASSERT_EQ_INT(weights[2], 0.0f);

    t.data[3 * 9 + 8] = 1;  /* vertex 3 in sub-mesh 1, shares triangle (0,2,3) */
    ASSERT_EQ_INT(w3dc_sc3dmc_vertex_layout(&t.m, &l, 4, 2, sub, joints, weights, &err),
                  W3DC_SC3DMC_SHARED_VERTEX);
    ASSERT_EQ_INT(err.item, 3);
    t.data[3 * 9 + 8] = 0;

    ASSERT_EQ_INT(w3dc_sc3dmc_vertex_layout(&t.m, &l, 3, 1, sub, joints, weights, &err),
                  W3DC_SC3DMC_BONE_OUT_OF_RANGE);
    ASSERT_EQ_INT(err.item, 0);

    t.data[2 * 9 + 4] = t.data[2 * 9 + 5] = 0;
    ASSERT_EQ_INT(w3dc_sc3dmc_vertex_layout(&t.m, &l, 4, 1, sub, joints, weights, &err),
                  W3DC_SC3DMC_BAD_WEIGHTS);
    ASSERT_EQ_INT(err.item, 2);

    tiny_make(&t, 5);  /* a native weight attribute of 5 weights */
    t.fa.type = W3DC_SC3DMC_FLOAT_WEIGHT;
    ASSERT_EQ_INT(w3dc_sc3dmc_layout_find(&t.m, &l, &err), W3DC_SC3DMC_TOO_MANY_WEIGHTS);
    t.fa.dim = 4;  /* weights without joint ids */
    ASSERT_EQ_INT(w3dc_sc3dmc_layout_find(&t.m, &l, &err), W3DC_SC3DMC_NO_LAYOUT);
    tiny_make(&t, 2);  /* a texcoord and nothing else: count 0 */
    ASSERT_EQ_INT(w3dc_sc3dmc_layout_find(&t.m, &l, &err), 0);
    ASSERT_EQ_INT(l.count, 0);
    ASSERT_EQ_INT(l.texcoord, 0);
}

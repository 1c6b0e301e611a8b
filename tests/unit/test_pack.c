/* Unit tests of `w3dc pack` below the command line (tools/pack.h): the
 * import of small models written by the tests themselves, so that every
 * expected value follows from the file.
 *
 *  - a glTF skin with a rigid mesh under a joint: bind pose, merge, weights,
 *    renormalisation, skeleton, clip sampling;
 *  - glTF node animation without a skin: animated nodes made bones, one
 *    mesh placed on two of them and on a still node; more animated nodes
 *    than ANM's bones: left out;
 *  - a COLLADA skin with 6 weights on a vertex: the 4 largest, renormalised;
 *  - an OBJ whose texture is a TGA named with a Windows path in another
 *    case: found, decoded, converted to PNG;
 *  - a missing texture: an error, nothing imported. */
#include <assert.h>
#include <stdlib.h>
#include <unistd.h>

#include "pack.h"
#include "test.h"

/* A temporary folder for the files of one test, removed by dir_remove. */
struct dir {
    char path[64];
};

static int dir_make(struct dir *d)
{
    snprintf(d->path, sizeof d->path, "/tmp/w3dc-test-pack.XXXXXX");
    return mkdtemp(d->path) ? 0 : -1;
}

static void dir_file(const struct dir *d, const char *name, const void *data, size_t size,
                     char *path, size_t path_size)
{
    snprintf(path, path_size, "%s/%s", d->path, name);
    FILE *f = fopen(path, "wb");
    if (f) {
        fwrite(data, 1, size, f);
        fclose(f);
    }
}

static void dir_remove(const struct dir *d, const char *const *names, size_t n)
{
    char path[128];
    for (size_t i = 0; i < n; i++) {
        snprintf(path, sizeof path, "%s/%s", d->path, names[i]);
        unlink(path);
    }
    rmdir(d->path);
}

static struct w3dc_pack_options options(const char *input)
{
    struct w3dc_pack_options o = {0};
    o.input = input;
    o.outdir = "unused";
    o.name = "t";
    o.coord_qbits = 12, o.normal_qbits = 10, o.texcoord_qbits = 10;
    o.all_clips = 1;
    return o;
}

/* Imports `text`, written as NAME into a temporary folder removed after;
 * returns w3dc_pack_import's result (-1 also when the folder fails). */
static int import_text(const char *name, const char *text, struct w3dc_pack_scene *sc)
{
    struct dir d;
    char path[128];
    struct w3dc_pack_log log = {.quiet = 1};
    if (dir_make(&d) != 0)
        return -1;
    dir_file(&d, name, text, strlen(text), path, sizeof path);
    struct w3dc_pack_options o = options(path);
    int rc = w3dc_pack_import(&o, sc, &log);
    const char *names[] = {name};
    dir_remove(&d, names, 1);
    return rc;
}

/* ---- the glTF skin ---- */

static size_t base64(const unsigned char *in, size_t n, char *out)
{
    static const char abc[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t o = 0;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)in[i] << 16 | (i + 1 < n ? (uint32_t)in[i + 1] << 8 : 0) |
                     (i + 2 < n ? in[i + 2] : 0);
        out[o++] = abc[v >> 18];
        out[o++] = abc[(v >> 12) & 63];
        out[o++] = i + 1 < n ? abc[(v >> 6) & 63] : '=';
        out[o++] = i + 2 < n ? abc[v & 63] : '=';
    }
    out[o] = 0;
    return o;
}

/* A glTF buffer's data: URI (one static buffer: use it before the next call). */
static const char *data_uri(const unsigned char *buf, size_t n)
{
    static char uri[1024];
    size_t k = (size_t)snprintf(uri, sizeof uri, "data:application/octet-stream;base64,");
    assert(k + 4 * ((n + 2) / 3) < sizeof uri);
    base64(buf, n, uri + k);
    return uri;
}

/* Two joints (joint1 one unit above joint0), a skinned triangle, a rigid
 * triangle under joint1, and a clip turning joint1 with keys every 0.25 s
 * for 1.25 s.  Buffer layout (bytes): positions 0, joints 36, weights 48,
 * rigid positions 96, inverse bind matrices 132, key times 260, rotations
 * 284, end 380. */
static const char *gltf_skin(void)
{
    unsigned char buf[380];
    static char json[6000];
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 2, 0};
    const unsigned char joints[12] = {0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0};
    /* Vertex 1 sums to 0.8: renormalised to 0.625 / 0.375. */
    const float weights[12] = {1, 0, 0, 0, 0.5f, 0.3f, 0, 0, 0.6f, 0.4f, 0, 0};
    const float rigid[9] = {0, 0, 0, 0.5f, 0, 0, 0, 0.5f, 0};
    float ibm[32] = {0};
    float times[6], rot[24] = {0};
    for (int k = 0; k < 4; k++)
        ibm[5 * k] = ibm[16 + 5 * k] = 1;
    ibm[16 + 13] = -1;  /* joint1 bound at y = 1: column-major translation */
    for (int k = 0; k < 6; k++) {
        times[k] = 0.25f * k;
        rot[4 * k + 2] = sinf(0.1f * k);  /* about z */
        rot[4 * k + 3] = cosf(0.1f * k);
    }
    memcpy(buf, pos, 36);
    memcpy(buf + 36, joints, 12);
    memcpy(buf + 48, weights, 48);
    memcpy(buf + 96, rigid, 36);
    memcpy(buf + 132, ibm, 128);
    memcpy(buf + 260, times, 24);
    memcpy(buf + 284, rot, 96);
    snprintf(json, sizeof json,
             "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
             "\"nodes\":[{\"name\":\"root\",\"children\":[1,3]},"
             "{\"name\":\"joint0\",\"children\":[2]},"
             "{\"name\":\"joint1\",\"translation\":[0,1,0],\"children\":[4]},"
             "{\"name\":\"skinned\",\"mesh\":0,\"skin\":0},"
             "{\"name\":\"prop\",\"mesh\":1}],"
             "\"skins\":[{\"joints\":[1,2],\"inverseBindMatrices\":4}],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,\"JOINTS_0\":1,"
             "\"WEIGHTS_0\":2}}]},{\"primitives\":[{\"attributes\":{\"POSITION\":3}}]}],"
             "\"animations\":[{\"name\":\"turn\",\"channels\":[{\"sampler\":0,"
             "\"target\":{\"node\":2,\"path\":\"rotation\"}}],"
             "\"samplers\":[{\"input\":5,\"output\":6}]}],"
             "\"accessors\":["
             "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
             "\"min\":[0,0,0],\"max\":[1,2,0]},"
             "{\"bufferView\":1,\"componentType\":5121,\"count\":3,\"type\":\"VEC4\"},"
             "{\"bufferView\":2,\"componentType\":5126,\"count\":3,\"type\":\"VEC4\"},"
             "{\"bufferView\":3,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
             "\"min\":[0,0,0],\"max\":[0.5,0.5,0]},"
             "{\"bufferView\":4,\"componentType\":5126,\"count\":2,\"type\":\"MAT4\"},"
             "{\"bufferView\":5,\"componentType\":5126,\"count\":6,\"type\":\"SCALAR\","
             "\"min\":[0],\"max\":[1.25]},"
             "{\"bufferView\":6,\"componentType\":5126,\"count\":6,\"type\":\"VEC4\"}],"
             "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
             "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":12},"
             "{\"buffer\":0,\"byteOffset\":48,\"byteLength\":48},"
             "{\"buffer\":0,\"byteOffset\":96,\"byteLength\":36},"
             "{\"buffer\":0,\"byteOffset\":132,\"byteLength\":128},"
             "{\"buffer\":0,\"byteOffset\":260,\"byteLength\":24},"
             "{\"buffer\":0,\"byteOffset\":284,\"byteLength\":96}],"
             "\"buffers\":[{\"byteLength\":380,\"uri\":\"%s\"}]}",
             data_uri(buf, sizeof buf));
    return json;
}

/* The vertex of the shape at position p, or -1. */
static int find_vertex(const struct w3dc_pack_shape *s, float x, float y, float z)
{
    for (uint32_t v = 0; v < s->nvertices; v++) {
        const float *p = s->positions + 3 * (size_t)v;
        if (fabsf(p[0] - x) < 1e-5f && fabsf(p[1] - y) < 1e-5f && fabsf(p[2] - z) < 1e-5f)
            return (int)v;
    }
    return -1;
}

TEST(pack_skin_rigid_merge_and_weights)
{
    struct w3dc_pack_scene sc;
    ASSERT_EQ_INT(import_text("skin.gltf", gltf_skin(), &sc), 0);
    /* One animated shape holding the skin and the prop. */
    ASSERT_EQ_INT(sc.nshapes, 1);
    ASSERT_EQ_INT(sc.animated, 0);
    ASSERT_EQ_INT(sc.stats.skinned_meshes, 1);
    ASSERT_EQ_INT(sc.stats.rigid_merged, 1);
    const struct w3dc_pack_shape *s = &sc.shapes[0];
    ASSERT_EQ_INT(s->ntriangles, 2);
    ASSERT(s->joints && s->weights);
    /* The skeleton: joint0 (the joints' common ancestor, not animated
     * above), then joint1. */
    ASSERT_EQ_INT(sc.nbones, 2);
    ASSERT_EQ_STR(sc.bones[0].name, "joint0");
    ASSERT_EQ_STR(sc.bones[1].name, "joint1");
    ASSERT_EQ_INT(sc.bones[1].parent, 0);
    ASSERT_NEAR(sc.bones[1].initial.t[1], 1, 1e-6);
    /* Vertex (1,0,0): 0.5 / 0.3 renormalised, largest first. */
    int v = find_vertex(s, 1, 0, 0);
    ASSERT(v >= 0);
    ASSERT_EQ_INT(s->joints[4 * v], 0);
    ASSERT_EQ_INT(s->joints[4 * v + 1], 1);
    ASSERT_NEAR(s->weights[4 * v], 0.625, 1e-6);
    ASSERT_NEAR(s->weights[4 * v + 1], 0.375, 1e-6);
    ASSERT_NEAR(s->weights[4 * v + 2], 0, 0);
    ASSERT_EQ_INT(sc.stats.weights_renormalised, 1);
    ASSERT_EQ_INT(sc.stats.weights_cut, 0);
    /* The prop's corner (0.5,0,0) sits at (0.5,1,0) under joint1 in the
     * bind pose, weighted 1 to it. */
    v = find_vertex(s, 0.5f, 1, 0);
    ASSERT(v >= 0);
    ASSERT_EQ_INT(s->joints[4 * v], 1);
    ASSERT_NEAR(s->weights[4 * v], 1, 0);
    /* Keys every 0.25 s: 4 fps, frames at 0 .. 1.25 s. */
    ASSERT_EQ_INT(sc.nclips, 1);
    ASSERT_EQ_STR(sc.clips[0].name, "turn");
    ASSERT_EQ_INT(sc.clips[0].fps, 4);
    ASSERT_EQ_INT(sc.clips[0].nframes, 6);
    /* The last frame is the last key: 1 rad about z. */
    const struct w3dc_pack_trs *last = &sc.clips[0].frames[5 * sc.nbones + 1];
    ASSERT_NEAR(fabs(last->r[2]), sin(0.5), 1e-5);
    w3dc_pack_scene_free(&sc);
}

/* ---- node animation without a skin ---- */

/* A static body at the root, one triangle mesh placed three times: under
 * hubA (2 units along x) on the animated node wheelA, on the animated node
 * wheelB (-2 along x), and on the still node 5 units up; an animated node
 * with no mesh (empty).  The clip turns the three animated nodes by 90
 * degrees about z in 1 s.  Buffer layout (bytes): body positions 0, wheel
 * positions 36, key times 72, rotations 80, end 112. */
static const char *gltf_wheels(void)
{
    unsigned char buf[112];
    static char json[4000];
    const float body[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const float wheel[9] = {0, 0, 0, 1, 0, 0, 0, 0, 1};
    const float times[2] = {0, 1};
    const float rot[8] = {0, 0, 0, 1, 0, 0, (float)sin(M_PI / 4), (float)cos(M_PI / 4)};
    memcpy(buf, body, 36);
    memcpy(buf + 36, wheel, 36);
    memcpy(buf + 72, times, 8);
    memcpy(buf + 80, rot, 32);
    snprintf(json, sizeof json,
             "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
             "\"nodes\":[{\"name\":\"root\",\"mesh\":0,\"children\":[1,2,3,4]},"
             "{\"name\":\"hubA\",\"translation\":[2,0,0],\"children\":[5]},"
             "{\"name\":\"wheelB\",\"translation\":[-2,0,0],\"mesh\":1},"
             "{\"name\":\"empty\"},"
             "{\"name\":\"still\",\"translation\":[0,5,0],\"mesh\":1},"
             "{\"name\":\"wheelA\",\"mesh\":1}],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]},"
             "{\"primitives\":[{\"attributes\":{\"POSITION\":1}}]}],"
             "\"animations\":[{\"name\":\"roll\",\"channels\":["
             "{\"sampler\":0,\"target\":{\"node\":5,\"path\":\"rotation\"}},"
             "{\"sampler\":0,\"target\":{\"node\":2,\"path\":\"rotation\"}},"
             "{\"sampler\":0,\"target\":{\"node\":3,\"path\":\"rotation\"}}],"
             "\"samplers\":[{\"input\":2,\"output\":3}]}],"
             "\"accessors\":["
             "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
             "\"min\":[0,0,0],\"max\":[1,1,0]},"
             "{\"bufferView\":1,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
             "\"min\":[0,0,0],\"max\":[1,0,1]},"
             "{\"bufferView\":2,\"componentType\":5126,\"count\":2,\"type\":\"SCALAR\","
             "\"min\":[0],\"max\":[1]},"
             "{\"bufferView\":3,\"componentType\":5126,\"count\":2,\"type\":\"VEC4\"}],"
             "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
             "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":36},"
             "{\"buffer\":0,\"byteOffset\":72,\"byteLength\":8},"
             "{\"buffer\":0,\"byteOffset\":80,\"byteLength\":32}],"
             "\"buffers\":[{\"byteLength\":112,\"uri\":\"%s\"}]}",
             data_uri(buf, sizeof buf));
    return json;
}

static int bone_named(const struct w3dc_pack_scene *sc, const char *name)
{
    for (uint32_t b = 0; b < sc->nbones; b++)
        if (strcmp(sc->bones[b].name, name) == 0)
            return (int)b;
    return -1;
}

TEST(pack_node_animation_becomes_bones)
{
    struct w3dc_pack_scene sc;
    ASSERT_EQ_INT(import_text("wheels.gltf", gltf_wheels(), &sc), 0);
    /* The skeleton: the wheels' common ancestor (root) down to each wheel;
     * empty moves no mesh and stays out, its channel counted. */
    ASSERT_EQ_INT(sc.nbones, 4);
    int root = bone_named(&sc, "root"), hub = bone_named(&sc, "hubA");
    int a = bone_named(&sc, "wheelA"), b = bone_named(&sc, "wheelB");
    ASSERT(root >= 0 && hub >= 0 && a >= 0 && b >= 0);
    ASSERT_EQ_INT(sc.bones[root].parent, -1);
    ASSERT_EQ_INT(sc.bones[a].parent, hub);
    ASSERT_EQ_INT(sc.bones[b].parent, root);
    ASSERT_EQ_INT(sc.stats.animated_nodes, 2);
    ASSERT_EQ_INT(sc.stats.outside_channels, 1);
    /* Shape 0 holds both wheels, weighted 1 to their own bone, where they
     * sit in the rest pose; the body and the still placement of the wheel
     * mesh stay static shapes. */
    ASSERT_EQ_INT(sc.animated, 0);
    ASSERT_EQ_INT(sc.stats.rigid_merged, 2);
    ASSERT_EQ_INT(sc.nshapes, 3);
    const struct w3dc_pack_shape *s = &sc.shapes[0];
    ASSERT_EQ_INT(s->ntriangles, 2);
    int v = find_vertex(s, 3, 0, 0);
    ASSERT(v >= 0);
    ASSERT_EQ_INT(s->joints[4 * v], a);
    ASSERT_NEAR(s->weights[4 * v], 1, 0);
    v = find_vertex(s, -1, 0, 0);
    ASSERT(v >= 0);
    ASSERT_EQ_INT(s->joints[4 * v], b);
    ASSERT_NEAR(s->weights[4 * v], 1, 0);
    ASSERT_EQ_STR(sc.shapes[1].name, "root");
    ASSERT_EQ_STR(sc.shapes[2].name, "still");
    ASSERT_EQ_INT(sc.shapes[2].ntriangles, 1);
    ASSERT_NEAR(sc.shapes[2].transform[13], 5, 0);
    ASSERT_EQ_STR(sc.bones[sc.merged[0].bone].name, "wheelB");  /* table order */
    /* One key a second: frames at 0 and 1 s, wheelA turned by 90 degrees. */
    ASSERT_EQ_INT(sc.nclips, 1);
    ASSERT_EQ_INT(sc.clips[0].nframes, 2);
    const struct w3dc_pack_trs *last = &sc.clips[0].frames[1 * sc.nbones + (uint32_t)a];
    ASSERT_NEAR(fabs(last->r[2]), sin(M_PI / 4), 1e-6);
    w3dc_pack_scene_free(&sc);
}

/* 1030 animated nodes, each with the same triangle, under one root: as
 * bones with the root they would be 1031, more than ANM's 1024 (ANM.md
 * §4): left out, the nodes stay static shapes sharing one stream. */
TEST(pack_node_animation_over_the_bone_limit)
{
    enum { N = 1030 };
    unsigned char buf[36 + 8 + 32];
    const float tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0}, times[2] = {0, 1};
    const float rot[8] = {0, 0, 0, 1, 0, 0, 1, 0};
    memcpy(buf, tri, 36);
    memcpy(buf + 36, times, 8);
    memcpy(buf + 44, rot, 32);
    size_t cap = 128 * N + 4096, n = 0;
    char *json = malloc(cap);
    ASSERT(json != NULL);
#define PUT(...) (n += (size_t)snprintf(json + n, cap - n, __VA_ARGS__))
    PUT("{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
        "\"nodes\":[{\"name\":\"root\",\"children\":[");
    for (int i = 1; i <= N; i++)
        PUT("%s%d", i > 1 ? "," : "", i);
    PUT("]}");
    for (int i = 1; i <= N; i++)
        PUT(",{\"name\":\"n%d\",\"translation\":[%d,0,0],\"mesh\":0}", i, i);
    PUT("],\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}],"
        "\"animations\":[{\"name\":\"spin\",\"channels\":[");
    for (int i = 1; i <= N; i++)
        PUT("%s{\"sampler\":0,\"target\":{\"node\":%d,\"path\":\"rotation\"}}", i > 1 ? "," : "", i);
    PUT("],\"samplers\":[{\"input\":1,\"output\":2}]}],\"accessors\":["
        "{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\","
        "\"min\":[0,0,0],\"max\":[1,1,0]},"
        "{\"bufferView\":1,\"componentType\":5126,\"count\":2,\"type\":\"SCALAR\",\"min\":[0],\"max\":[1]},"
        "{\"bufferView\":2,\"componentType\":5126,\"count\":2,\"type\":\"VEC4\"}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},"
        "{\"buffer\":0,\"byteOffset\":36,\"byteLength\":8},"
        "{\"buffer\":0,\"byteOffset\":44,\"byteLength\":32}],"
        "\"buffers\":[{\"byteLength\":76,\"uri\":\"%s\"}]}", data_uri(buf, sizeof buf));
#undef PUT
    ASSERT(n < cap);
    struct w3dc_pack_scene sc;
    int rc = import_text("many.gltf", json, &sc);
    free(json);
    ASSERT_EQ_INT(rc, 0);
    ASSERT_EQ_INT(sc.nbones, 0);
    ASSERT_EQ_INT(sc.animated, -1);
    ASSERT_EQ_INT(sc.stats.animated_nodes, 0);
    ASSERT_EQ_INT(sc.stats.animated_nodes_cut, N);
    ASSERT_EQ_INT(sc.stats.outside_channels, N);
    ASSERT_EQ_INT(sc.nshapes, N);
    ASSERT_EQ_INT(sc.shapes[N - 1].instance, 0);
    w3dc_pack_scene_free(&sc);
}

/* ---- more than 4 weights ---- */

/* Six chained joints (identity bind), one triangle; vertex (0,0,0) has the
 * weights 0.3 0.25 0.2 0.1 0.1 0.05 on joints b0..b5, the others 1 on b1. */
static const char six_weights_dae[] =
    "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
    "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">\n"
    "<asset><unit name=\"meter\" meter=\"1\"/><up_axis>Y_UP</up_axis></asset>\n"
    "<library_geometries><geometry id=\"g\" name=\"tri\"><mesh>\n"
    "<source id=\"p\"><float_array id=\"pa\" count=\"9\">0 0 0 1 0 0 0 1 0</float_array>\n"
    "<technique_common><accessor source=\"#pa\" count=\"3\" stride=\"3\"><param name=\"X\" type=\"float\"/><param name=\"Y\" type=\"float\"/><param name=\"Z\" type=\"float\"/></accessor></technique_common></source>\n"
    "<vertices id=\"v\"><input semantic=\"POSITION\" source=\"#p\"/></vertices>\n"
    "<triangles count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/><p>0 1 2</p></triangles>\n"
    "</mesh></geometry></library_geometries>\n"
    "<library_controllers><controller id=\"c\"><skin source=\"#g\">\n"
    "<bind_shape_matrix>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</bind_shape_matrix>\n"
    "<source id=\"j\"><Name_array id=\"ja\" count=\"6\">b0 b1 b2 b3 b4 b5</Name_array>\n"
    "<technique_common><accessor source=\"#ja\" count=\"6\" stride=\"1\"><param name=\"JOINT\" type=\"name\"/></accessor></technique_common></source>\n"
    "<source id=\"m\"><float_array id=\"ma\" count=\"96\">1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</float_array>\n"
    "<technique_common><accessor source=\"#ma\" count=\"6\" stride=\"16\"><param name=\"TRANSFORM\" type=\"float4x4\"/></accessor></technique_common></source>\n"
    "<source id=\"w\"><float_array id=\"wa\" count=\"7\">1 0.3 0.25 0.2 0.1 0.1 0.05</float_array>\n"
    "<technique_common><accessor source=\"#wa\" count=\"7\" stride=\"1\"><param name=\"WEIGHT\" type=\"float\"/></accessor></technique_common></source>\n"
    "<joints><input semantic=\"JOINT\" source=\"#j\"/><input semantic=\"INV_BIND_MATRIX\" source=\"#m\"/></joints>\n"
    "<vertex_weights count=\"3\"><input semantic=\"JOINT\" source=\"#j\" offset=\"0\"/><input semantic=\"WEIGHT\" source=\"#w\" offset=\"1\"/>\n"
    "<vcount>6 1 1</vcount><v>0 1 1 2 2 3 3 4 4 5 5 6 0 0 1 0</v></vertex_weights>\n"
    "</skin></controller></library_controllers>\n"
    "<library_visual_scenes><visual_scene id=\"s\">\n"
    "<node id=\"b0\" sid=\"b0\" name=\"b0\" type=\"JOINT\"><node id=\"b1\" sid=\"b1\" name=\"b1\" type=\"JOINT\"><node id=\"b2\" sid=\"b2\" name=\"b2\" type=\"JOINT\"><node id=\"b3\" sid=\"b3\" name=\"b3\" type=\"JOINT\"><node id=\"b4\" sid=\"b4\" name=\"b4\" type=\"JOINT\"><node id=\"b5\" sid=\"b5\" name=\"b5\" type=\"JOINT\"/></node></node></node></node></node>\n"
    "<node id=\"mesh\" name=\"mesh\"><instance_controller url=\"#c\"><skeleton>#b0</skeleton></instance_controller></node>\n"
    "</visual_scene></library_visual_scenes>\n"
    "<scene><instance_visual_scene url=\"#s\"/></scene>\n"
    "</COLLADA>\n";

TEST(pack_six_weights_keep_four_largest)
{
    struct w3dc_pack_scene sc;
    ASSERT_EQ_INT(import_text("six.dae", six_weights_dae, &sc), 0);
    ASSERT_EQ_INT(sc.nbones, 6);
    ASSERT_EQ_INT(sc.stats.weights_cut, 1);
    ASSERT_EQ_INT(sc.stats.weights_renormalised, 0);
    const struct w3dc_pack_shape *s = &sc.shapes[0];
    int v = find_vertex(s, 0, 0, 0);
    ASSERT(v >= 0);
    /* b3 and b4 tie at 0.1: the lower bone index stays. */
    static const char *const bones[4] = {"b0", "b1", "b2", "b3"};
    static const float kept[4] = {0.3f, 0.25f, 0.2f, 0.1f};
    for (int k = 0; k < 4; k++) {
        ASSERT_EQ_STR(sc.bones[s->joints[4 * v + k]].name, bones[k]);
        ASSERT_NEAR(s->weights[4 * v + k], kept[k] / 0.85, 1e-6);
    }
    w3dc_pack_scene_free(&sc);
}

/* ---- textures ---- */

/* A 2x2 uncompressed true-colour TGA (TGA 2.0 image type 2). */
static const unsigned char tga[18 + 12] = {
    0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 2, 0, 24, 0,
    255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255,
};

static const char quad_obj[] = "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                               "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3 4/4\n";

TEST(pack_texture_windows_path_converted)
{
    struct dir d;
    char obj[128], other[128];
    static const char mtl[] = "newmtl m\nKd 1 1 1\nmap_Kd C:\\Art\\Checker.TGA\n";
    struct w3dc_pack_scene sc;
    struct w3dc_pack_log log = {.quiet = 1};
    ASSERT(dir_make(&d) == 0);
    dir_file(&d, "checker.tga", tga, sizeof tga, other, sizeof other);
    dir_file(&d, "quad.mtl", mtl, strlen(mtl), other, sizeof other);
    dir_file(&d, "quad.obj", quad_obj, strlen(quad_obj), obj, sizeof obj);
    struct w3dc_pack_options o = options(obj);
    int rc = w3dc_pack_import(&o, &sc, &log);
    const char *names[] = {"checker.tga", "quad.mtl", "quad.obj"};
    dir_remove(&d, names, 3);
    ASSERT_EQ_INT(rc, 0);
    ASSERT_EQ_INT(sc.nshapes, 1);
    ASSERT_EQ_INT(sc.shapes[0].ntriangles, 2);
    ASSERT_EQ_INT(sc.ntextures, 1);
    ASSERT_EQ_INT(sc.shapes[0].materials[0].texture, 0);
    const struct w3dc_pack_texture *t = &sc.textures[0];
    ASSERT_EQ_STR(t->name, "checker.png");
    ASSERT_EQ_INT(t->converted, 1);
    ASSERT_EQ_INT(t->width, 2);
    ASSERT_EQ_INT(t->height, 2);
    ASSERT(t->size > 8);
    ASSERT_MEM_EQ(t->data, "\x89PNG\r\n\x1a\n", 8);
    w3dc_pack_scene_free(&sc);
}

TEST(pack_texture_missing_is_an_error)
{
    struct dir d;
    char obj[128], other[128];
    static const char mtl[] = "newmtl m\nKd 1 0 0\nmap_Kd nowhere.png\n";
    struct w3dc_pack_scene sc;
    struct w3dc_pack_log log = {.quiet = 1};
    ASSERT(dir_make(&d) == 0);
    dir_file(&d, "quad.mtl", mtl, strlen(mtl), other, sizeof other);
    dir_file(&d, "quad.obj", quad_obj, strlen(quad_obj), obj, sizeof obj);
    struct w3dc_pack_options o = options(obj);
    int rc = w3dc_pack_import(&o, &sc, &log);
    const char *names[] = {"quad.mtl", "quad.obj"};
    dir_remove(&d, names, 2);
    ASSERT_EQ_INT(rc, -1);
    ASSERT_EQ_INT(log.errors, 1);
    ASSERT(strstr(log.first_error, "nowhere.png") != NULL);
    w3dc_pack_scene_free(&sc);
}

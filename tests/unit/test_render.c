/* Unit tests of render/: a synthetic package (two quads side by side facing
 * +Z, the left one red, the right one textured blue, as sub-meshes 0 and 1
 * of one SC3DMC stream made by our encoder) loaded from memory and drawn.
 * The expectations are colours at known places of a front view (yaw 0,
 * pitch 0: x to the right, y up), not stored images: the golden images live
 * in tests/render/. */
#include <pthread.h>
#include <stdlib.h>
#include <unistd.h>

#include "anm.h"
#include "bba.h"
#include "render.h"
#include "sc3dmc.h"
#include "test.h"

#define SIDE 64

/* Under LeakSanitizer (config=sanitize): Mesa's own small records, kept
 * until exit, are not our leaks.  The same list as tests/render/lsan.supp;
 * only allocations made inside libOSMesa match. */
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void)
{
    return "leak:libOSMesa.so\n";
}

/* An in-memory package folder. */
struct file {
    const char *name;
    const uint8_t *data;
    size_t size;
};
struct folder {
    struct file files[4];
    int reads;
};

static int folder_read(void *user, const char *name, uint8_t **data, size_t *size, char *msg,
                       size_t msg_size)
{
    struct folder *f = user;
    f->reads++;
    for (int i = 0; i < 4 && f->files[i].name; i++)
        if (strcmp(f->files[i].name, name) == 0) {
            *data = malloc(f->files[i].size + 1);
            if (!*data)
                return -1;
            memcpy(*data, f->files[i].data, f->files[i].size);
            *size = f->files[i].size;
            return 0;
        }
    snprintf(msg, msg_size, "no such file");
    return -1;
}

/* A 2x2 24-bit BMP, every pixel (r, g, b): the smallest image the texture
 * decoder takes that a test can write by hand. */
static void make_bmp(uint8_t bmp[70], uint8_t r, uint8_t g, uint8_t b)
{
    static const uint8_t header[54] = {
        'B', 'M', 70, 0, 0, 0, 0, 0, 0, 0, 54, 0, 0, 0,  /* file header */
        40, 0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 0, 1, 0, 24, 0, 0, 0, 0, 0,
        16, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    memcpy(bmp, header, sizeof header);
    for (int row = 0; row < 2; row++) {  /* rows padded to 4 bytes */
        uint8_t *p = bmp + 54 + 8 * row;
        for (int x = 0; x < 2; x++) {
            p[3 * x] = b;
            p[3 * x + 1] = g;
            p[3 * x + 2] = r;
        }
        p[6] = p[7] = 0;
    }
}

/* Two quads of 4 vertices each (sub-meshes do not share vertices, seed §2):
 * x in [-1, 0] and [0, 1], y in [-0.5, 0.5], z = 0, counter-clockwise seen
 * from +Z, with an int attribute of dimension 1 = the sub-mesh index
 * (Table 1).  Skinned: every vertex also bound with weight 1 to boneID 0
 * (Table 1 native layout: int JOINT_ID and float WEIGHT, dimension 4). */
static int make_stream(int skinned, unsigned char **s3d, size_t *size)
{
    float coords[8 * 3], normals[8 * 3], uv[8 * 2], weights[8 * 4] = {0};
    int32_t submesh[8], joints[8 * 4] = {0};
    uint32_t triangles[4 * 3];
    struct w3dc_sc3dmc_float_attr floats[2] = {{0}};
    struct w3dc_sc3dmc_int_attr ints[2] = {{0}};
    struct w3dc_sc3dmc_mesh mesh = {0};
    struct w3dc_sc3dmc_encode_params params = W3DC_SC3DMC_ENCODE_DEFAULTS;
    for (int q = 0; q < 2; q++) {
        static const float corner[4][2] = {{0, -0.5f}, {1, -0.5f}, {1, 0.5f}, {0, 0.5f}};
        static const uint32_t tri[6] = {0, 1, 2, 0, 2, 3};
        for (int k = 0; k < 4; k++) {
            int v = 4 * q + k;
            coords[3 * v] = corner[k][0] + (float)q - 1;
            coords[3 * v + 1] = corner[k][1];
            coords[3 * v + 2] = 0;
            normals[3 * v] = normals[3 * v + 1] = 0;
            normals[3 * v + 2] = 1;
            uv[2 * v] = corner[k][0];
            uv[2 * v + 1] = corner[k][1] + 0.5f;
            submesh[v] = q;
            weights[4 * v] = 1;
        }
        for (int k = 0; k < 6; k++)
            triangles[6 * q + k] = 4 * (uint32_t)q + tri[k];
    }
    floats[0] = (struct w3dc_sc3dmc_float_attr){.dim = 2, .type = W3DC_SC3DMC_FLOAT_TEXCOORD,
                                                .qbits = 10, .pred = W3DC_SC3DMC_PRED_PARALLELOGRAM,
                                                .qmode = W3DC_SC3DMC_QMODE_DEFAULT, .data = uv};
    floats[1] = (struct w3dc_sc3dmc_float_attr){.dim = 4, .type = W3DC_SC3DMC_FLOAT_WEIGHT,
                                                .qbits = 10, .pred = W3DC_SC3DMC_PRED_DIFFERENTIAL,
                                                .qmode = W3DC_SC3DMC_QMODE_DEFAULT, .data = weights};
    ints[0] = (struct w3dc_sc3dmc_int_attr){.dim = 1, .type = W3DC_SC3DMC_INT_UNKNOWN,
                                            .pred = W3DC_SC3DMC_PRED_NONE, .data = submesh};
    ints[1] = (struct w3dc_sc3dmc_int_attr){.dim = 4, .type = W3DC_SC3DMC_INT_JOINT_ID,
                                            .pred = W3DC_SC3DMC_PRED_NONE, .data = joints};
    mesh.ncoord = mesh.nnormal = 8;
    mesh.ntriangles = 4;
    mesh.nfloat = mesh.nint = skinned ? 2 : 1;
    mesh.coords = coords;
    mesh.normals = normals;
    mesh.triangles = triangles;
    mesh.floats = floats;
    mesh.ints = ints;
    return w3dc_sc3dmc_encode(&mesh, &params, s3d, size, NULL, NULL);
}

#define PACKAGE_HEAD                                                              \
    "{\"object\": {\"name\": \"quads\", \"shapes\": [{\"filename\": \"quads.s3d\",\n"         \
    "  \"transform\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1],\n"                          \
    "  \"materials\": [{\"diffuse\": [1, 0, 0]}, {\"texture\": \"blue.bmp\"}]"
static const char package_json[] = PACKAGE_HEAD "}]}}";
static const char animated_json[] =
    PACKAGE_HEAD ",\n  \"animation\": {\"anm_filename\": \"quads.anm\",\n"
    "    \"bba_streams\": [{\"name\": \"turn\", \"fileName\": \"quads.bba\"}]}}]}}";

struct fixture {
    const char *json;
    unsigned char *s3d;
    size_t s3d_size;
    uint8_t bmp[70];
    uint8_t anm[256];
    struct w3dc_bba_buffer bba;
    struct folder folder;
    int warnings;
    char last_warning[320];
};

static void count_warning(void *user, const char *message)
{
    struct fixture *fx = user;
    fx->warnings++;
    snprintf(fx->last_warning, sizeof fx->last_warning, "%s", message);
}

/* Sets up the files; returns 0 when the encoder made the stream. */
static int fixture_init(struct fixture *fx, const uint8_t *texture, size_t texture_size)
{
    memset(fx, 0, sizeof *fx);
    fx->json = package_json;
    if (make_stream(0, &fx->s3d, &fx->s3d_size) != 0)
        return -1;
    make_bmp(fx->bmp, 0, 0, 255);
    fx->folder.files[0] = (struct file){"quads.s3d", fx->s3d, fx->s3d_size};
    fx->folder.files[1] = (struct file){"blue.bmp", texture ? texture : fx->bmp,
                                        texture ? texture_size : sizeof fx->bmp};
    return 0;
}

/* Makes the package animated: the skinned stream, a skeleton of one bone
 * (boneID 0, at the origin) and a clip of two frames at 1 fps, the second
 * turning the bone by 90° about +Z.  Returns 0 when the encoders made the
 * streams. */
static int fixture_animate(struct fixture *fx)
{
    static const uint16_t ids[1] = {0};
    static const struct w3dc_bba_trs rest = {{0, 0, 0}, {0, 0, 0, 1}, {1, 1, 1}};
    struct w3dc_bba_trs frames[2] = {rest, rest};
    struct w3dc_bba_animation clip = {1, ids, NULL, &rest, 2, frames, 1, 1};
    struct w3dc_bba_encode_options bba_opt = W3DC_BBA_ENCODE_DEFAULTS;
    struct w3dc_anm_bone bone = {0, W3DC_ANM_NO_PARENT, 0, w3dc_xform_identity()};
    struct w3dc_anm anm = {&bone, 1, 1, 1, 0};
    size_t anm_size = 0;
    frames[1].rotation[2] = frames[1].rotation[3] = sqrt(0.5);
    free(fx->s3d);
    fx->json = animated_json;
    if (make_stream(1, &fx->s3d, &fx->s3d_size) != 0 ||
        w3dc_anm_write(&anm, fx->anm, sizeof fx->anm, &anm_size, NULL) != 0 ||
        w3dc_bba_encode_animation(&clip, &bba_opt, &fx->bba, NULL) != 0)
        return -1;
    fx->folder.files[0] = (struct file){"quads.s3d", fx->s3d, fx->s3d_size};
    fx->folder.files[2] = (struct file){"quads.anm", fx->anm, anm_size};
    fx->folder.files[3] = (struct file){"quads.bba", fx->bba.data, fx->bba.size};
    return 0;
}

static void fixture_free(struct fixture *fx)
{
    free(fx->s3d);
    w3dc_bba_buffer_free(&fx->bba);
}

static int fixture_load(struct fixture *fx, struct w3dc_render_scene **scene,
                        struct w3dc_render_error *err)
{
    struct w3dc_render_load_options opt = {count_warning, fx, NULL, 0, NULL, NULL};
    return w3dc_render_scene_load(fx->json, strlen(fx->json), folder_read, &fx->folder, &opt,
                                  scene, err);
}

static const struct w3dc_render_params front = {SIDE, SIDE, 0.0, 0.0f, 0.0f, 0};

static const uint8_t *pixel(const uint8_t *rgb, int x, int y)
{
    return rgb + 3 * ((size_t)y * SIDE + (size_t)x);
}

TEST(render_strerror_covers_every_result)
{
    for (int i = 0; i < W3DC_RENDER_RESULT_COUNT; i++) {
        ASSERT(w3dc_render_strerror(i)[0] != '\0');
        for (int j = 0; j < i; j++)
            ASSERT(strcmp(w3dc_render_strerror(i), w3dc_render_strerror(j)) != 0);
    }
    ASSERT_EQ_STR(w3dc_render_strerror(-1), "unknown result");
    ASSERT_EQ_STR(w3dc_render_strerror(W3DC_RENDER_RESULT_COUNT), "unknown result");
}

/* The package's counts, and the box of the two quads. */
TEST(render_scene_loads_from_memory)
{
    struct fixture fx;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_scene_info info;
    struct w3dc_render_error err;
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_OK);
    w3dc_render_scene_info(scene, &info);
    w3dc_render_scene_free(scene);
    fixture_free(&fx);
    ASSERT_EQ_INT(info.shapes, 1);
    ASSERT_EQ_INT(info.vertices, 8);
    ASSERT_EQ_INT(info.triangles, 4);
    ASSERT_EQ_INT(info.submeshes, 2);
    ASSERT_EQ_INT(info.textures, 1);
    ASSERT_EQ_INT(info.bones, 0);
    ASSERT_EQ_INT(fx.warnings, 0);
    ASSERT_NEAR(info.bbox_min[0], -1, 1e-3);
    ASSERT_NEAR(info.bbox_max[0], 1, 1e-3);
    ASSERT_NEAR(info.bbox_min[1], -0.5, 1e-3);
    ASSERT_NEAR(info.bbox_max[1], 0.5, 1e-3);
}

/* Left quad red (its diffuse colour), right quad blue (the texture replaces
 * the diffuse colour), the corner is the backdrop; without the texture the
 * right quad takes the default diffuse grey; with reversed normals the lit
 * quads face away: they lose the key light and take the rim's sky colour
 * (here red 235 -> 198, blue 0 -> 103). */
TEST(render_draws_materials_and_texture)
{
    struct fixture fx;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_params p = front;
    struct w3dc_render_error err;
    static uint8_t rgb[SIDE * SIDE * 3], plain[SIDE * SIDE * 3], flipped[SIDE * SIDE * 3];
    const uint8_t *left, *right, *corner, *grey;
    int rc;
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_OK);
    ASSERT_EQ_INT(w3dc_render_context_create(&ctx, &err), W3DC_RENDER_OK);
    rc = w3dc_render_pixels(ctx, scene, &p, rgb, &err);
    p.faults = W3DC_RENDER_FAULT_NO_TEXTURE;
    rc |= w3dc_render_pixels(ctx, scene, &p, plain, &err);
    p.faults = W3DC_RENDER_FAULT_FLIP_NORMALS;
    rc |= w3dc_render_pixels(ctx, scene, &p, flipped, &err);
    w3dc_render_context_destroy(ctx);
    w3dc_render_scene_free(scene);
    fixture_free(&fx);
    ASSERT_EQ_INT(rc, 0);
    left = pixel(rgb, SIDE / 4, SIDE / 2);
    right = pixel(rgb, 3 * SIDE / 4, SIDE / 2);
    corner = pixel(rgb, 1, 1);
    ASSERT(left[0] > 100 && left[1] < left[0] / 3 && left[2] < left[0] / 3);
    ASSERT(right[2] > 100 && right[0] < right[2] / 3 && right[1] < right[2] / 3);
    ASSERT(corner[0] < 80 && corner[1] < 80 && corner[2] < 90);  /* dark backdrop */
    grey = pixel(plain, 3 * SIDE / 4, SIDE / 2);
    ASSERT(grey[0] > 100 && abs(grey[0] - grey[2]) < 30 && abs(grey[1] - grey[2]) < 30);
    const uint8_t *away = pixel(flipped, SIDE / 4, SIDE / 2);
    ASSERT(away[0] + 20 < left[0] && away[2] > left[2] + 60);
}

/* A texture that does not decode: a warning naming it, and the sub-mesh
 * drawn with its diffuse colour (the default grey). */
TEST(render_corrupt_texture_is_a_warning)
{
    static const uint8_t junk[] = "BM this is not a bitmap";
    struct fixture fx;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_scene_info info;
    struct w3dc_render_error err;
    static uint8_t rgb[SIDE * SIDE * 3];
    const uint8_t *right;
    int rc;
    ASSERT_EQ_INT(fixture_init(&fx, junk, sizeof junk - 1), 0);
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_OK);
    w3dc_render_scene_info(scene, &info);
    ASSERT_EQ_INT(w3dc_render_context_create(&ctx, &err), W3DC_RENDER_OK);
    rc = w3dc_render_pixels(ctx, scene, &front, rgb, &err);
    w3dc_render_context_destroy(ctx);
    w3dc_render_scene_free(scene);
    fixture_free(&fx);
    ASSERT_EQ_INT(rc, 0);
    ASSERT_EQ_INT(info.textures, 0);
    ASSERT_EQ_INT(fx.warnings, 1);
    ASSERT(strstr(fx.last_warning, "blue.bmp") != NULL);
    right = pixel(rgb, 3 * SIDE / 4, SIDE / 2);
    ASSERT(right[0] > 100 && abs(right[0] - right[2]) < 30);
}

/* A file the package names that cannot be read fails the load with its
 * name; a package naming a file outside its folder is refused before any
 * read. */
TEST(render_load_errors_name_the_file)
{
    static const char escaping[] =
        "{\"object\": {\"name\": \"x\", \"shapes\": [{\"filename\": \"../secret.s3d\","
        " \"transform\": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], \"materials\": [{}]}]}}";
    struct fixture fx;
    struct w3dc_render_scene *scene = (void *)&fx;
    struct w3dc_render_error err;
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    fx.folder.files[0].name = "other.s3d";
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_IO);
    ASSERT(scene == NULL);
    ASSERT(strstr(err.message, "quads.s3d") != NULL);
    fx.folder.reads = 0;
    ASSERT_EQ_INT(w3dc_render_scene_load(escaping, sizeof escaping - 1, folder_read, &fx.folder,
                                         NULL, &scene, &err),
                  W3DC_RENDER_BAD_PACKAGE);
    ASSERT_EQ_INT(fx.folder.reads, 0);
    ASSERT(strstr(err.message, "filename") != NULL);
    fixture_free(&fx);
}

/* Sizes outside 16..2048, a negative or non-finite time and a pitch beyond
 * ±89° are refused before anything is drawn. */
TEST(render_params_are_checked)
{
    static const struct {
        uint32_t w, h;
        double t;
        float pitch;
        int result;
    } cases[] = {
        {15, 64, 0, 0, W3DC_RENDER_BAD_SIZE},   {64, 2049, 0, 0, W3DC_RENDER_BAD_SIZE},
        {0, 0, 0, 0, W3DC_RENDER_BAD_SIZE},     {64, 64, -1, 0, W3DC_RENDER_BAD_PARAMS},
        {64, 64, NAN, 0, W3DC_RENDER_BAD_PARAMS}, {64, 64, 0, 90, W3DC_RENDER_BAD_PARAMS},
        {16, 16, 0, -89, W3DC_RENDER_OK},
    };
    struct fixture fx;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_error err;
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_OK);
    ASSERT_EQ_INT(w3dc_render_context_create(&ctx, &err), W3DC_RENDER_OK);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct w3dc_render_params p = {cases[i].w, cases[i].h, cases[i].t, 0, cases[i].pitch, 0};
        uint8_t *png = NULL;
        size_t size = 0;
        int rc = w3dc_render_poster(ctx, scene, &p, &png, &size, &err);
        free(png);
        if (rc != cases[i].result) {
            test__fail(__FILE__, __LINE__, "case %zu: %d != %d", i, rc, cases[i].result);
            break;
        }
        if (rc == W3DC_RENDER_BAD_SIZE && !strstr(err.message, "16..2048")) {
            test__fail(__FILE__, __LINE__, "case %zu: message '%s'", i, err.message);
            break;
        }
    }
    w3dc_render_context_destroy(ctx);
    w3dc_render_scene_free(scene);
    fixture_free(&fx);
}

struct job {
    const struct w3dc_render_scene *scene;
    uint8_t rgb[SIDE * SIDE * 3];
    int rc;
};

static void *render_job(void *arg)
{
    struct job *j = arg;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_params p = front;
    p.yaw = 35;
    p.pitch = 20;
    j->rc = w3dc_render_context_create(&ctx, NULL);
    for (int i = 0; i < 3 && j->rc == 0; i++)
        j->rc = w3dc_render_pixels(ctx, j->scene, &p, j->rgb, NULL);
    w3dc_render_context_destroy(ctx);
    return NULL;
}

/* One context per thread, one shared scene: threads render at the same
 * time and get the same pixels as a render on this thread. */
TEST(render_threads_share_a_scene)
{
    struct fixture fx;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_error err;
    static struct job jobs[3];
    pthread_t threads[2];
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_OK);
    for (int i = 0; i < 3; i++)
        jobs[i].scene = scene;
    for (int i = 0; i < 2; i++)
        ASSERT_EQ_INT(pthread_create(&threads[i], NULL, render_job, &jobs[i]), 0);
    render_job(&jobs[2]);
    for (int i = 0; i < 2; i++)
        pthread_join(threads[i], NULL);
    w3dc_render_scene_free(scene);
    fixture_free(&fx);
    for (int i = 0; i < 3; i++)
        ASSERT_EQ_INT(jobs[i].rc, 0);
    ASSERT_MEM_EQ(jobs[0].rgb, jobs[2].rgb, sizeof jobs[0].rgb);
    ASSERT_MEM_EQ(jobs[1].rgb, jobs[2].rgb, sizeof jobs[1].rgb);
}

/* Posters are PNGs: one compares equal to itself, differs from a view from
 * elsewhere (and the difference image is a PNG of the same size), and
 * images of other sizes or non-images are refused. */
TEST(render_compare_png)
{
    struct fixture fx;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_params p = front;
    struct w3dc_render_error err;
    struct w3dc_render_diff same, other, diff_of_diff, wrong_size;
    uint8_t *a = NULL, *b = NULL, *small = NULL, *diff = NULL;
    size_t na = 0, nb = 0, nsmall = 0, ndiff = 0;
    int rc;
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_OK);
    ASSERT_EQ_INT(w3dc_render_context_create(&ctx, &err), W3DC_RENDER_OK);
    rc = w3dc_render_poster(ctx, scene, &p, &a, &na, &err);
    p.yaw = 60;
    rc |= w3dc_render_poster(ctx, scene, &p, &b, &nb, &err);
    p.height = SIDE / 2;
    rc |= w3dc_render_poster(ctx, scene, &p, &small, &nsmall, &err);
    w3dc_render_context_destroy(ctx);
    w3dc_render_scene_free(scene);
    fixture_free(&fx);
    if (rc == 0)
        rc = w3dc_render_compare_png(a, na, a, na, 0, &same, NULL, NULL, &err) |
             w3dc_render_compare_png(a, na, b, nb, 24, &other, &diff, &ndiff, &err);
    if (rc == 0)
        rc = w3dc_render_compare_png(diff, ndiff, diff, ndiff, 0, &diff_of_diff, NULL, NULL, &err);
    if (rc == 0) {
        ASSERT_EQ_INT(w3dc_render_compare_png(a, na, small, nsmall, 24, &wrong_size, NULL, NULL,
                                              &err),
                      W3DC_RENDER_BAD_SIZE);
        ASSERT_EQ_INT(w3dc_render_compare_png(a, na, "junk", 4, 24, &wrong_size, NULL, NULL, &err),
                      W3DC_RENDER_BAD_IMAGE);
    }
    free(a);
    free(b);
    free(small);
    free(diff);
    ASSERT_EQ_INT(rc, 0);
    ASSERT_EQ_INT(same.width, SIDE);
    ASSERT_EQ_INT(same.pixels_over, 0);
    ASSERT_EQ_INT(same.max_delta, 0);
    ASSERT(other.pixels_over > SIDE * SIDE / 20);
    ASSERT(other.max_delta > 100);
    ASSERT_EQ_INT(diff_of_diff.width, SIDE);
    ASSERT_EQ_INT(diff_of_diff.height, SIDE);
}

/* The clip turns the quads by 90° about the view axis at t = 1 s: the strip
 * stands upright (red below, blue above) where it lay across at t = 0; the
 * clip loops after its 2 s, so t = 3 is t = 1 again; without skinning t = 1
 * is the bind pose. */
TEST(render_skins_at_the_clip_time)
{
    struct fixture fx;
    struct w3dc_render_scene *scene = NULL;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_scene_info info;
    struct w3dc_render_params p = front;
    struct w3dc_render_error err;
    static uint8_t t0[SIDE * SIDE * 3], t1[SIDE * SIDE * 3], t3[SIDE * SIDE * 3],
        bind[SIDE * SIDE * 3];
    const uint8_t *top, *bottom, *left;
    int rc;
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_animate(&fx), 0);
    ASSERT_EQ_INT(fixture_load(&fx, &scene, &err), W3DC_RENDER_OK);
    w3dc_render_scene_info(scene, &info);
    ASSERT_EQ_INT(w3dc_render_context_create(&ctx, &err), W3DC_RENDER_OK);
    rc = w3dc_render_pixels(ctx, scene, &p, t0, &err);
    p.time = 1;
    rc |= w3dc_render_pixels(ctx, scene, &p, t1, &err);
    p.faults = W3DC_RENDER_FAULT_NO_SKINNING;
    rc |= w3dc_render_pixels(ctx, scene, &p, bind, &err);
    p.faults = 0;
    p.time = 3;
    rc |= w3dc_render_pixels(ctx, scene, &p, t3, &err);
    w3dc_render_context_destroy(ctx);
    w3dc_render_scene_free(scene);
    fixture_free(&fx);
    ASSERT_EQ_INT(rc, 0);
    ASSERT_EQ_INT(info.bones, 1);
    ASSERT_NEAR(info.clip_seconds, 2, 1e-9);
    ASSERT_EQ_INT(fx.warnings, 0);
    left = pixel(t0, SIDE / 4, SIDE / 2);
    ASSERT(left[0] > 100 && left[2] < left[0] / 3);
    left = pixel(t1, SIDE / 4, SIDE / 2);
    ASSERT(left[0] < 80 && left[1] < 80 && left[2] < 90);  /* the backdrop */
    top = pixel(t1, SIDE / 2, SIDE / 4);
    bottom = pixel(t1, SIDE / 2, 3 * SIDE / 4);
    ASSERT(top[2] > 100 && top[0] < top[2] / 3);
    ASSERT(bottom[0] > 100 && bottom[2] < bottom[0] / 3);
    ASSERT_MEM_EQ(t3, t1, sizeof t1);
    ASSERT_MEM_EQ(bind, t0, sizeof t0);
}

/* A stream cut short fails the load with the code of its kind and its file
 * name, and leaves no scene (every prefix, so that ASan sees each edge). */
TEST(render_truncated_streams_fail_cleanly)
{
    static const struct {
        int file, result;
        const char *name;
    } cases[] = {
        {0, W3DC_RENDER_BAD_MESH, "quads.s3d"},
        {2, W3DC_RENDER_BAD_SKELETON, "quads.anm"},
        {3, W3DC_RENDER_BAD_ANIMATION, "quads.bba"},
    };
    struct fixture fx;
    struct w3dc_render_error err;
    ASSERT_EQ_INT(fixture_init(&fx, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_animate(&fx), 0);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0] && !test__failed; c++) {
        struct file *f = &fx.folder.files[cases[c].file];
        size_t full = f->size;
        for (size_t n = 0; n < full && !test__failed; n++) {
            struct w3dc_render_scene *scene = (void *)&fx;
            int rc;
            f->size = n;
            rc = fixture_load(&fx, &scene, &err);
            if (rc != cases[c].result || scene || !strstr(err.message, cases[c].name))
                test__fail(__FILE__, __LINE__, "%s cut to %zu bytes: %d (%s)", cases[c].name, n,
                           rc, err.message);
        }
        f->size = full;
    }
    fixture_free(&fx);
}

/* A context keeps the textures of the scene it drew last: a second scene
 * (a red texture under the same file name) drawn on the same context shows
 * its own texture, and the first scene drawn again shows blue again. */
TEST(render_context_textures_follow_the_scene)
{
    struct fixture blue, red;
    struct w3dc_render_scene *a = NULL, *b = NULL;
    struct w3dc_render_context *ctx = NULL;
    struct w3dc_render_error err;
    static uint8_t first[SIDE * SIDE * 3], second[SIDE * SIDE * 3], again[SIDE * SIDE * 3];
    uint8_t red_bmp[70];
    const uint8_t *p1, *p2;
    int rc;
    make_bmp(red_bmp, 255, 0, 0);
    ASSERT_EQ_INT(fixture_init(&blue, NULL, 0), 0);
    ASSERT_EQ_INT(fixture_init(&red, red_bmp, sizeof red_bmp), 0);
    rc = fixture_load(&blue, &a, &err) | fixture_load(&red, &b, &err) |
         w3dc_render_context_create(&ctx, &err);
    if (rc == 0)
        rc = w3dc_render_pixels(ctx, a, &front, first, &err) |
             w3dc_render_pixels(ctx, b, &front, second, &err) |
             w3dc_render_pixels(ctx, a, &front, again, &err);
    w3dc_render_context_destroy(ctx);
    w3dc_render_scene_free(a);
    w3dc_render_scene_free(b);
    fixture_free(&blue);
    fixture_free(&red);
    ASSERT_EQ_INT(rc, 0);
    p1 = pixel(first, 3 * SIDE / 4, SIDE / 2);
    p2 = pixel(second, 3 * SIDE / 4, SIDE / 2);
    ASSERT(p1[2] > 100 && p1[0] < p1[2] / 3);
    ASSERT(p2[0] > 100 && p2[2] < p2[0] / 3);
    ASSERT_MEM_EQ(again, first, sizeof first);
}

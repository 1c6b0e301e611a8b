/* The decoded containers of docs/VBUF.md: write, read back, refuse damage. */
#include <stdlib.h>

#include "test.h"
#include "vbuf.h"

/* A quad of two triangles in two sub-meshes, with every attribute. */
static const float quad_positions[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
static const float quad_normals[] = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
static const float quad_uv[] = {0, 0, 1, 0, 1, 1, 0, 1};
static const float quad_weights[] = {1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 1, 0, 0, 0, 0.25f, 0.75f, 0, 0};
static const uint16_t quad_joints[] = {0, 0, 0, 0, 1, 300, 0, 0, 2, 0, 0, 0, 3, 1, 0, 0};
static const uint16_t quad_indices[] = {0, 1, 2, 0, 2, 3};
static const struct w3dc_vbuf_submesh quad_submeshes[] = {{0, 0, 3, 0}, {2, 3, 3, 0}};

static struct w3dc_vbuf_mesh quad(void)
{
    struct w3dc_vbuf_mesh m = {
        .vertex_count = 4, .index_count = 6, .positions = quad_positions,
        .normals = quad_normals, .texcoords = quad_uv, .weights = quad_weights,
        .joints_type = W3DC_VBUF_GL_UNSIGNED_SHORT, .joints16 = quad_joints,
        .index_size = 2, .indices16 = quad_indices, .submesh_count = 2,
        .submeshes = quad_submeshes, .bbox_min = {0, 0, 0}, .bbox_max = {1, 1, 0},
    };
    return m;
}

static unsigned char *write_quad(size_t *size)
{
    struct w3dc_vbuf_mesh m = quad();
    unsigned char *buf;
    if (w3dc_vbuf_mesh_size(&m, size) != W3DC_VBUF_OK || !(buf = malloc(*size)))
        return NULL;
    if (w3dc_vbuf_mesh_write(&m, buf, *size) != W3DC_VBUF_OK) {
        free(buf);
        return NULL;
    }
    return buf;
}

TEST(vbuf_mesh_round_trip)
{
    size_t size;
    unsigned char *buf = write_quad(&size);
    struct w3dc_vbuf_mesh r;
    ASSERT(buf != NULL);
    ASSERT_EQ_INT(size % 16, 0);
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_OK);
    ASSERT_EQ_INT(r.vertex_count, 4);
    ASSERT_EQ_INT(r.index_count, 6);
    ASSERT_EQ_INT(r.index_size, 2);
    ASSERT_EQ_INT(r.joints_type, W3DC_VBUF_GL_UNSIGNED_SHORT);
    ASSERT_MEM_EQ(r.positions, quad_positions, sizeof quad_positions);
    ASSERT_MEM_EQ(r.normals, quad_normals, sizeof quad_normals);
    ASSERT_MEM_EQ(r.texcoords, quad_uv, sizeof quad_uv);
    ASSERT_MEM_EQ(r.weights, quad_weights, sizeof quad_weights);
    ASSERT_MEM_EQ(r.joints16, quad_joints, sizeof quad_joints);
    ASSERT_MEM_EQ(r.indices16, quad_indices, sizeof quad_indices);
    ASSERT_EQ_INT(r.submesh_count, 2);
    ASSERT_EQ_INT(r.submeshes[1].material, 2);
    ASSERT_EQ_INT(r.submeshes[1].first_index, 3);
    ASSERT_NEAR(r.bbox_max[1], 1, 0);
    /* Every array is 16-byte aligned in the container. */
    ASSERT_EQ_INT(((const unsigned char *)r.normals - buf) % 16, 0);
    ASSERT_EQ_INT(((const unsigned char *)r.joints16 - buf) % 16, 0);
    ASSERT_EQ_INT(((const unsigned char *)r.indices16 - buf) % 16, 0);
    free(buf);
}

TEST(vbuf_mesh_positions_only)
{
    struct w3dc_vbuf_mesh m = quad(), r;
    unsigned char *buf;
    size_t size;
    m.normals = m.texcoords = m.weights = NULL;
    m.joints16 = NULL;
    m.joints_type = 0;
    ASSERT_EQ_INT(w3dc_vbuf_mesh_size(&m, &size), W3DC_VBUF_OK);
    /* header + 1 attribute + 2 sub-meshes, 48 bytes of positions, 16 of indices */
    ASSERT_EQ_INT(size, 64 + 16 + 32 + 48 + 16);
    buf = malloc(size);
    ASSERT_EQ_INT(w3dc_vbuf_mesh_write(&m, buf, size), W3DC_VBUF_OK);
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_OK);
    ASSERT(r.normals == NULL && r.weights == NULL && r.joints_type == 0);
    free(buf);
}

TEST(vbuf_mesh_refuses_bad_input)
{
    struct w3dc_vbuf_mesh m = quad();
    size_t size;
    m.index_count = 5;
    ASSERT_EQ_INT(w3dc_vbuf_mesh_size(&m, &size), W3DC_VBUF_BAD_INPUT);
    m = quad();
    m.submeshes = (const struct w3dc_vbuf_submesh[]){{0, 3, 6, 0}};
    m.submesh_count = 1;
    ASSERT_EQ_INT(w3dc_vbuf_mesh_size(&m, &size), W3DC_VBUF_BAD_INPUT);
    m = quad();
    m.joints16 = NULL;
    ASSERT_EQ_INT(w3dc_vbuf_mesh_size(&m, &size), W3DC_VBUF_BAD_INPUT);
}

/* Every prefix fails, each in an exact-size allocation so ASan sees overreads. */
TEST(vbuf_mesh_truncation_sweep)
{
    size_t size;
    unsigned char *buf = write_quad(&size);
    ASSERT(buf != NULL);
    for (size_t n = 0; n < size; n++) {
        unsigned char *prefix = malloc(n ? n : 1);
        struct w3dc_vbuf_mesh r;
        memcpy(prefix, buf, n);
        int rc = w3dc_vbuf_mesh_read(prefix, n, &r);
        free(prefix);
        if (rc == W3DC_VBUF_OK) {
            free(buf);
            ASSERT_EQ_INT(n, -1); /* a prefix was accepted */
        }
    }
    free(buf);
}

/* Damaged fields give their own codes, and no flip of a header or table byte
 * makes the reader look outside the buffer. */
TEST(vbuf_mesh_damage)
{
    size_t size;
    unsigned char *buf = write_quad(&size);
    struct w3dc_vbuf_mesh r;
    ASSERT(buf != NULL);
    buf[0] = 'X';
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_BAD_MAGIC);
    buf[0] = 'W';
    buf[4] = 2;
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_BAD_VERSION);
    buf[4] = 1;
    buf[8] ^= 0x10; /* total size */
    ASSERT(w3dc_vbuf_mesh_read(buf, size, &r) != W3DC_VBUF_OK);
    buf[8] ^= 0x10;
    buf[20] = 3; /* index size */
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_BAD_FIELD);
    buf[20] = 2;
    unsigned char offset = buf[64 + 4];
    buf[64 + 4] = 8; /* the position array's offset, misaligned */
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_BAD_LAYOUT);
    buf[64 + 4] = offset;
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_OK);
    buf[64 + 12] = 1; /* the position entry's reserved word */
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_BAD_FIELD);
    buf[64 + 12] = 0;
    buf[64 + 16 * 5 + 12] = 1; /* the first sub-mesh's reserved word (docs/RELIABILITY.md, V1) */
    ASSERT_EQ_INT(w3dc_vbuf_mesh_read(buf, size, &r), W3DC_VBUF_BAD_FIELD);
    buf[64 + 16 * 5 + 12] = 0;
    for (size_t i = 0; i < 64 + 16 * 7; i++)
        for (int bit = 0; bit < 8; bit++) {
            unsigned char *copy = malloc(size);
            memcpy(copy, buf, size);
            copy[i] ^= (unsigned char)(1u << bit);
            if (w3dc_vbuf_mesh_read(copy, size, &r) == W3DC_VBUF_OK && r.index_size == 2)
                for (uint32_t k = 0; k < r.index_count; k++)
                    (void)r.indices16[k]; /* a view past the end would trip ASan */
            free(copy);
        }
    free(buf);
}

TEST(vbuf_skeleton_round_trip)
{
    const int32_t parents[] = {-1, 0, 1};
    float local[48], inverse[48];
    struct w3dc_vbuf_skeleton s = {3, parents, local, inverse}, r;
    unsigned char *buf;
    size_t size;
    for (int i = 0; i < 48; i++) {
        local[i] = (float)i;
        inverse[i] = (float)-i;
    }
    ASSERT_EQ_INT(w3dc_vbuf_skeleton_size(&s, &size), W3DC_VBUF_OK);
    ASSERT_EQ_INT(size, 32 + 16 + 192 + 192);
    buf = malloc(size);
    ASSERT_EQ_INT(w3dc_vbuf_skeleton_write(&s, buf, size), W3DC_VBUF_OK);
    ASSERT_EQ_INT(w3dc_vbuf_skeleton_read(buf, size, &r), W3DC_VBUF_OK);
    ASSERT_EQ_INT(r.bone_count, 3);
    ASSERT_MEM_EQ(r.parents, parents, sizeof parents);
    ASSERT_MEM_EQ(r.bind_local, local, sizeof local);
    ASSERT_MEM_EQ(r.inverse_bind, inverse, sizeof inverse);
    memcpy(buf + 32 + 8, &(int32_t){2}, 4); /* bone 2 its own parent */
    ASSERT_EQ_INT(w3dc_vbuf_skeleton_read(buf, size, &r), W3DC_VBUF_BAD_FIELD);
    ASSERT_EQ_INT(w3dc_vbuf_skeleton_read(buf, size - 16, &r), W3DC_VBUF_TRUNCATED);
    free(buf);
}

TEST(vbuf_animation_round_trip)
{
    float local[2 * 3 * 16];
    struct w3dc_vbuf_animation a = {2, 3, 30, 1, local}, r;
    unsigned char *buf;
    size_t size;
    for (int i = 0; i < 96; i++)
        local[i] = (float)i * 0.5f;
    ASSERT_EQ_INT(w3dc_vbuf_animation_size(&a, &size), W3DC_VBUF_OK);
    buf = malloc(size);
    ASSERT_EQ_INT(w3dc_vbuf_animation_write(&a, buf, size), W3DC_VBUF_OK);
    ASSERT_EQ_INT(w3dc_vbuf_animation_read(buf, size, &r), W3DC_VBUF_OK);
    ASSERT_EQ_INT(r.frame_count, 2);
    ASSERT_EQ_INT(r.bone_count, 3);
    ASSERT_EQ_INT(r.fps_num, 30);
    ASSERT_MEM_EQ(r.local, local, sizeof local);
    ASSERT_EQ_INT(w3dc_vbuf_skeleton_read(buf, size, &(struct w3dc_vbuf_skeleton){0}),
                  W3DC_VBUF_BAD_MAGIC);
    memcpy(buf + 16, &(uint32_t){1000}, 4); /* more bones than the data holds */
    ASSERT_EQ_INT(w3dc_vbuf_animation_read(buf, size, &r), W3DC_VBUF_BAD_LAYOUT);
    /* frames x bones x 64 bytes is 2^70: it wrapped to 0 and passed (fuzz_vbuf) */
    memcpy(buf + 12, &(uint32_t){0xa0000000u}, 4);
    memcpy(buf + 16, &(uint32_t){0xa0000000u}, 4);
    ASSERT_EQ_INT(w3dc_vbuf_animation_read(buf, size, &r), W3DC_VBUF_BAD_LAYOUT);
    free(buf);
}

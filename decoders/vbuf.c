/* The decoded containers of docs/VBUF.md. */
#include "vbuf.h"

#include <stdlib.h>
#include <string.h>

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the vbuf views assume a little-endian host"
#endif

const char *w3dc_vbuf_strerror(int result)
{
    static const char *const messages[] = {
#define W3DC_VBUF__MSG(name, msg) msg,
        W3DC_VBUF_RESULTS(W3DC_VBUF__MSG)
#undef W3DC_VBUF__MSG
    };
    if (result < 0 || result >= W3DC_VBUF_RESULT_COUNT)
        return "unknown result";
    return messages[result];
}

/* Header sizes and semantics: docs/VBUF.md. */
enum { MESH_HEADER = 64, SKELETON_HEADER = 32, ANIMATION_HEADER = 32, ENTRY = 16 };
enum { SEM_POSITION = 1, SEM_NORMAL, SEM_TEXCOORD, SEM_JOINTS, SEM_WEIGHTS, SEM_COUNT };
static const uint8_t components[SEM_COUNT] = {0, 3, 3, 2, 4, 4};

static size_t align16(size_t n) { return (n + 15) & ~(size_t)15; }

static void put_u16(unsigned char *p, uint16_t v) { memcpy(p, &v, 2); }
static void put_u32(unsigned char *p, uint32_t v) { memcpy(p, &v, 4); }
static uint16_t get_u16(const unsigned char *p) { uint16_t v; memcpy(&v, p, 2); return v; }
static uint32_t get_u32(const unsigned char *p) { uint32_t v; memcpy(&v, p, 4); return v; }

/* Byte counts below are products of u32 counts and small constants, done in
 * size_t (64-bit); the 4 GiB check on the total keeps every offset a u32. */

/* The arrays of a container, in file order, with their offsets. */
struct region {
    const void *src;
    size_t length;
    size_t offset;
};

struct plan {
    struct region regions[SEM_COUNT + 3];
    unsigned count;
    size_t total;
};

/* Places the arrays one after the other from `start`, 16-byte aligned. */
static int plan_place(struct plan *plan, size_t start)
{
    size_t at = align16(start);
    for (unsigned i = 0; i < plan->count; i++) {
        plan->regions[i].offset = at;
        at = align16(at + plan->regions[i].length);
    }
    if (at > UINT32_MAX)
        return W3DC_VBUF_TOO_LARGE;
    plan->total = at;
    return W3DC_VBUF_OK;
}

static void plan_add(struct plan *plan, const void *src, size_t length)
{
    plan->regions[plan->count].src = src;
    plan->regions[plan->count].length = length;
    plan->count++;
}

/* Copies the arrays into out and zeroes the padding. */
static void plan_fill(const struct plan *plan, unsigned char *out, size_t header_end)
{
    size_t at = header_end;
    for (unsigned i = 0; i < plan->count; i++) {
        const struct region *r = &plan->regions[i];
        memset(out + at, 0, r->offset - at);
        memcpy(out + r->offset, r->src, r->length);
        at = r->offset + r->length;
    }
    memset(out + at, 0, plan->total - at);
}

/* A region of a container being read: inside it, 16-byte aligned. */
static int region_ok(size_t size, uint32_t offset, uint64_t length)
{
    return offset % 16 == 0 && offset <= size && length <= size - offset;
}

/* The magic, version, header size and total size of any container. */
static int header_check(const unsigned char *p, size_t size, const char magic[4],
                        size_t header)
{
    if (size < 4)
        return W3DC_VBUF_TRUNCATED;
    if (memcmp(p, magic, 4) != 0)
        return W3DC_VBUF_BAD_MAGIC;
    if (size < header)
        return W3DC_VBUF_TRUNCATED;
    if (get_u16(p + 4) != W3DC_VBUF_VERSION)
        return W3DC_VBUF_BAD_VERSION;
    if (get_u16(p + 6) < header || get_u16(p + 6) > size)
        return W3DC_VBUF_BAD_FIELD;
    if (get_u32(p + 8) != size)
        return get_u32(p + 8) > size ? W3DC_VBUF_TRUNCATED : W3DC_VBUF_BAD_SIZE;
    return W3DC_VBUF_OK;
}

static void header_put(unsigned char *p, const char magic[4], size_t header, size_t total)
{
    memcpy(p, magic, 4);
    put_u16(p + 4, W3DC_VBUF_VERSION);
    put_u16(p + 6, (uint16_t)header);
    put_u32(p + 8, (uint32_t)total);
}

/* ---- W3DV ---- */

struct mesh_attr {
    uint8_t semantic;
    uint16_t gl_type;
    const void *data;
    size_t length;
};

static unsigned mesh_attrs(const struct w3dc_vbuf_mesh *m, struct mesh_attr *out)
{
    size_t n = m->vertex_count;
    unsigned count = 0;
    out[count++] = (struct mesh_attr){SEM_POSITION, W3DC_VBUF_GL_FLOAT, m->positions, n * 12};
    if (m->normals)
        out[count++] = (struct mesh_attr){SEM_NORMAL, W3DC_VBUF_GL_FLOAT, m->normals, n * 12};
    if (m->texcoords)
        out[count++] = (struct mesh_attr){SEM_TEXCOORD, W3DC_VBUF_GL_FLOAT, m->texcoords, n * 8};
    if (m->weights) {
        int wide = m->joints_type == W3DC_VBUF_GL_UNSIGNED_SHORT;
        out[count++] = (struct mesh_attr){SEM_JOINTS, (uint16_t)m->joints_type,
                                          wide ? (const void *)m->joints16 : m->joints8,
                                          n * 4 * (wide ? 2 : 1)};
        out[count++] = (struct mesh_attr){SEM_WEIGHTS, W3DC_VBUF_GL_FLOAT, m->weights, n * 16};
    }
    return count;
}

static int mesh_plan(const struct w3dc_vbuf_mesh *m, struct mesh_attr *attrs,
                     unsigned *nattrs, struct plan *plan)
{
    const void *indices = m->index_size == 2 ? (const void *)m->indices16 : m->indices32;
    int joints_ok = m->joints_type == W3DC_VBUF_GL_UNSIGNED_SHORT ? m->joints16 != NULL
                    : m->joints_type == W3DC_VBUF_GL_UNSIGNED_BYTE ? m->joints8 != NULL
                                                                   : 0;
    if (!m->positions || !indices || (m->index_size != 2 && m->index_size != 4) ||
        m->index_count % 3 != 0 || m->submesh_count == 0 || m->submesh_count > UINT16_MAX ||
        !m->submeshes || (m->weights && !joints_ok) ||
        (m->index_size == 2 && m->vertex_count > 65536))
        return W3DC_VBUF_BAD_INPUT;
    for (uint32_t i = 0; i < m->submesh_count; i++) {
        const struct w3dc_vbuf_submesh *s = &m->submeshes[i];
        if (s->first_index > m->index_count || s->index_count > m->index_count - s->first_index)
            return W3DC_VBUF_BAD_INPUT;
    }
    *nattrs = mesh_attrs(m, attrs);
    plan->count = 0;
    for (unsigned i = 0; i < *nattrs; i++)
        plan_add(plan, attrs[i].data, attrs[i].length);
    plan_add(plan, indices, (size_t)m->index_count * m->index_size);
    return plan_place(plan, MESH_HEADER + ENTRY * (size_t)(*nattrs + m->submesh_count));
}

int w3dc_vbuf_mesh_size(const struct w3dc_vbuf_mesh *mesh, size_t *size)
{
    struct mesh_attr attrs[SEM_COUNT];
    unsigned nattrs;
    struct plan plan;
    int rc = mesh_plan(mesh, attrs, &nattrs, &plan);
    if (rc == W3DC_VBUF_OK)
        *size = plan.total;
    return rc;
}

int w3dc_vbuf_mesh_write(const struct w3dc_vbuf_mesh *mesh, void *out, size_t size)
{
    struct mesh_attr attrs[SEM_COUNT];
    unsigned nattrs;
    struct plan plan;
    unsigned char *p = out, *e;
    int rc = mesh_plan(mesh, attrs, &nattrs, &plan);
    if (rc != W3DC_VBUF_OK)
        return rc;
    if (size != plan.total)
        return W3DC_VBUF_BAD_SIZE;
    memset(p, 0, MESH_HEADER);
    header_put(p, "W3DV", MESH_HEADER, plan.total);
    put_u32(p + 12, mesh->vertex_count);
    put_u32(p + 16, mesh->index_count);
    p[20] = (unsigned char)mesh->index_size;
    p[21] = (unsigned char)nattrs;
    put_u16(p + 22, (uint16_t)mesh->submesh_count);
    put_u32(p + 24, MESH_HEADER);
    put_u32(p + 28, MESH_HEADER + ENTRY * nattrs);
    put_u32(p + 32, (uint32_t)plan.regions[nattrs].offset);
    put_u32(p + 36, (uint32_t)plan.regions[nattrs].length);
    memcpy(p + 40, mesh->bbox_min, 12);
    memcpy(p + 52, mesh->bbox_max, 12);
    e = p + MESH_HEADER;
    for (unsigned i = 0; i < nattrs; i++, e += ENTRY) {
        e[0] = attrs[i].semantic;
        e[1] = components[attrs[i].semantic];
        put_u16(e + 2, attrs[i].gl_type);
        put_u32(e + 4, (uint32_t)plan.regions[i].offset);
        put_u32(e + 8, (uint32_t)plan.regions[i].length);
        put_u32(e + 12, 0);
    }
    for (uint32_t i = 0; i < mesh->submesh_count; i++, e += ENTRY) {
        put_u32(e, mesh->submeshes[i].material);
        put_u32(e + 4, mesh->submeshes[i].first_index);
        put_u32(e + 8, mesh->submeshes[i].index_count);
        put_u32(e + 12, 0);
    }
    plan_fill(&plan, p, (size_t)(e - p));
    return W3DC_VBUF_OK;
}

/* Checks one attribute table entry and points the mesh's array at it. */
static int mesh_read_attr(const unsigned char *p, size_t size, const unsigned char *e,
                          uint8_t *last, struct w3dc_vbuf_mesh *m)
{
    uint8_t sem = e[0];
    uint16_t type = get_u16(e + 2);
    uint32_t offset = get_u32(e + 4), length = get_u32(e + 8);
    uint64_t unit = type == W3DC_VBUF_GL_FLOAT ? 4 : type == W3DC_VBUF_GL_UNSIGNED_SHORT ? 2 : 1;
    const void *at = p + offset;
    if (sem <= *last || sem >= SEM_COUNT || e[1] != components[sem] || get_u32(e + 12) != 0)
        return W3DC_VBUF_BAD_FIELD;
    if ((sem == SEM_JOINTS) != (type != W3DC_VBUF_GL_FLOAT) ||
        (sem == SEM_JOINTS && type != W3DC_VBUF_GL_UNSIGNED_BYTE &&
         type != W3DC_VBUF_GL_UNSIGNED_SHORT))
        return W3DC_VBUF_BAD_FIELD;
    if (length != (uint64_t)m->vertex_count * components[sem] * unit)
        return W3DC_VBUF_BAD_FIELD;
    if (!region_ok(size, offset, length))
        return W3DC_VBUF_BAD_LAYOUT;
    *last = sem;
    switch (sem) {
    case SEM_POSITION: m->positions = at; break;
    case SEM_NORMAL: m->normals = at; break;
    case SEM_TEXCOORD: m->texcoords = at; break;
    case SEM_WEIGHTS: m->weights = at; break;
    default:
        m->joints_type = type;
        if (type == W3DC_VBUF_GL_UNSIGNED_SHORT)
            m->joints16 = at;
        else
            m->joints8 = at;
    }
    return W3DC_VBUF_OK;
}

int w3dc_vbuf_mesh_read(const void *data, size_t size, struct w3dc_vbuf_mesh *m)
{
    const unsigned char *p = data;
    uint32_t nattrs, attr_at, sub_at, idx_at, idx_len;
    uint8_t last = 0;
    int rc = header_check(p, size, "W3DV", MESH_HEADER);
    if (rc != W3DC_VBUF_OK)
        return rc;
    memset(m, 0, sizeof *m);
    m->vertex_count = get_u32(p + 12);
    m->index_count = get_u32(p + 16);
    m->index_size = p[20];
    nattrs = p[21];
    m->submesh_count = get_u16(p + 22);
    attr_at = get_u32(p + 24);
    sub_at = get_u32(p + 28);
    idx_at = get_u32(p + 32);
    idx_len = get_u32(p + 36);
    memcpy(m->bbox_min, p + 40, 12);
    memcpy(m->bbox_max, p + 52, 12);
    if ((m->index_size != 2 && m->index_size != 4) || m->index_count % 3 != 0 ||
        m->submesh_count == 0 || idx_len != (uint64_t)m->index_count * m->index_size ||
        (m->index_size == 2 && m->vertex_count > 65536))
        return W3DC_VBUF_BAD_FIELD;
    if (attr_at < get_u16(p + 6) || !region_ok(size, attr_at, (uint64_t)ENTRY * nattrs) ||
        sub_at < attr_at + ENTRY * nattrs ||
        !region_ok(size, sub_at, (uint64_t)ENTRY * m->submesh_count) ||
        !region_ok(size, idx_at, idx_len))
        return W3DC_VBUF_BAD_LAYOUT;
    for (uint32_t i = 0; i < nattrs; i++)
        if ((rc = mesh_read_attr(p, size, p + attr_at + ENTRY * i, &last, m)) != W3DC_VBUF_OK)
            return rc;
    if (!m->positions || (m->weights == NULL) != (m->joints_type == 0))
        return W3DC_VBUF_BAD_FIELD;
    m->submeshes = (const void *)(p + sub_at);
    for (uint32_t i = 0; i < m->submesh_count; i++) {
        const struct w3dc_vbuf_submesh *s = &m->submeshes[i];
        if (s->first_index > m->index_count || s->index_count > m->index_count - s->first_index ||
            s->reserved != 0)
            return W3DC_VBUF_BAD_FIELD;
    }
    if (m->index_size == 2)
        m->indices16 = (const void *)(p + idx_at);
    else
        m->indices32 = (const void *)(p + idx_at);
    return W3DC_VBUF_OK;
}

/* ---- W3DS ---- */

static int skeleton_plan(const struct w3dc_vbuf_skeleton *s, struct plan *plan)
{
    size_t b = s->bone_count;
    if (!s->parents || !s->bind_local || !s->inverse_bind)
        return W3DC_VBUF_BAD_INPUT;
    plan->count = 0;
    plan_add(plan, s->parents, b * 4);
    plan_add(plan, s->bind_local, b * 64);
    plan_add(plan, s->inverse_bind, b * 64);
    return plan_place(plan, SKELETON_HEADER);
}

int w3dc_vbuf_skeleton_size(const struct w3dc_vbuf_skeleton *skeleton, size_t *size)
{
    struct plan plan;
    int rc = skeleton_plan(skeleton, &plan);
    if (rc == W3DC_VBUF_OK)
        *size = plan.total;
    return rc;
}

int w3dc_vbuf_skeleton_write(const struct w3dc_vbuf_skeleton *skeleton, void *out,
                             size_t size)
{
    struct plan plan;
    unsigned char *p = out;
    int rc = skeleton_plan(skeleton, &plan);
    if (rc != W3DC_VBUF_OK)
        return rc;
    if (size != plan.total)
        return W3DC_VBUF_BAD_SIZE;
    header_put(p, "W3DS", SKELETON_HEADER, plan.total);
    put_u32(p + 12, skeleton->bone_count);
    for (unsigned i = 0; i < 3; i++)
        put_u32(p + 16 + 4 * i, (uint32_t)plan.regions[i].offset);
    put_u32(p + 28, 0);
    plan_fill(&plan, p, SKELETON_HEADER);
    return W3DC_VBUF_OK;
}

int w3dc_vbuf_skeleton_read(const void *data, size_t size, struct w3dc_vbuf_skeleton *s)
{
    const unsigned char *p = data;
    uint32_t at[3];
    int rc = header_check(p, size, "W3DS", SKELETON_HEADER);
    if (rc != W3DC_VBUF_OK)
        return rc;
    s->bone_count = get_u32(p + 12);
    for (unsigned i = 0; i < 3; i++) {
        at[i] = get_u32(p + 16 + 4 * i);
        if (!region_ok(size, at[i], (uint64_t)s->bone_count * (i ? 64 : 4)))
            return W3DC_VBUF_BAD_LAYOUT;
    }
    s->parents = (const void *)(p + at[0]);
    s->bind_local = (const void *)(p + at[1]);
    s->inverse_bind = (const void *)(p + at[2]);
    for (uint32_t i = 0; i < s->bone_count; i++)
        if (s->parents[i] < -1 || s->parents[i] >= (int64_t)s->bone_count ||
            s->parents[i] == (int32_t)i)
            return W3DC_VBUF_BAD_FIELD;
    return W3DC_VBUF_OK;
}

/* ---- W3DA ---- */

/* The plan of an animation's container; a->local may be NULL (begin
 * places the matrices without copying them). */
static int animation_plan(const struct w3dc_vbuf_animation *a, struct plan *plan)
{
    if (a->fps_num == 0 || a->fps_den == 0)
        return W3DC_VBUF_BAD_INPUT;
    if ((uint64_t)a->frame_count * a->bone_count > UINT32_MAX / 64)
        return W3DC_VBUF_TOO_LARGE;
    plan->count = 0;
    plan_add(plan, a->local, (size_t)a->frame_count * a->bone_count * 64);
    return plan_place(plan, ANIMATION_HEADER);
}

int w3dc_vbuf_animation_size(const struct w3dc_vbuf_animation *animation, size_t *size)
{
    struct plan plan;
    int rc = animation_plan(animation, &plan);
    if (rc == W3DC_VBUF_OK)
        *size = plan.total;
    return rc;
}

int w3dc_vbuf_animation_begin(const struct w3dc_vbuf_animation *animation, void *out,
                              size_t size, float **local)
{
    struct plan plan;
    unsigned char *p = out;
    int rc = animation_plan(animation, &plan);
    if (rc != W3DC_VBUF_OK)
        return rc;
    if (size != plan.total)
        return W3DC_VBUF_BAD_SIZE;
    header_put(p, "W3DA", ANIMATION_HEADER, plan.total);
    put_u32(p + 12, animation->frame_count);
    put_u32(p + 16, animation->bone_count);
    put_u32(p + 20, animation->fps_num);
    put_u32(p + 24, animation->fps_den);
    const struct region *r = &plan.regions[0];
    put_u32(p + 28, (uint32_t)r->offset);
    memset(p + ANIMATION_HEADER, 0, r->offset - ANIMATION_HEADER);
    memset(p + r->offset + r->length, 0, plan.total - r->offset - r->length);
    *local = (float *)(void *)(p + r->offset);  /* 16-byte aligned in an aligned buffer */
    return W3DC_VBUF_OK;
}

int w3dc_vbuf_animation_write(const struct w3dc_vbuf_animation *animation, void *out,
                              size_t size)
{
    float *local;
    if (!animation->local)
        return W3DC_VBUF_BAD_INPUT;
    int rc = w3dc_vbuf_animation_begin(animation, out, size, &local);
    if (rc == W3DC_VBUF_OK)
        memcpy(local, animation->local, (size_t)animation->frame_count * animation->bone_count * 64);
    return rc;
}

int w3dc_vbuf_animation_read(const void *data, size_t size, struct w3dc_vbuf_animation *a)
{
    const unsigned char *p = data;
    uint32_t at;
    int rc = header_check(p, size, "W3DA", ANIMATION_HEADER);
    if (rc != W3DC_VBUF_OK)
        return rc;
    a->frame_count = get_u32(p + 12);
    a->bone_count = get_u32(p + 16);
    a->fps_num = get_u32(p + 20);
    a->fps_den = get_u32(p + 24);
    at = get_u32(p + 28);
    if (a->fps_num == 0 || a->fps_den == 0)
        return W3DC_VBUF_BAD_FIELD;
    /* Two u32 counts: their product fits in 64 bits, times 64 it may not. */
    uint64_t matrices = (uint64_t)a->frame_count * a->bone_count;
    if (matrices > size / 64 || !region_ok(size, at, matrices * 64))
        return W3DC_VBUF_BAD_LAYOUT;
    a->local = (const void *)(p + at);
    return W3DC_VBUF_OK;
}

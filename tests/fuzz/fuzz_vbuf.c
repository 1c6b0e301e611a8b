/* Fuzz target of the decoded containers (decoders/vbuf.h): W3DV, W3DS and
 * W3DA readers on any bytes.  A container that reads must have every view
 * inside the input, and must round-trip: written again from its views
 * (*_size, *_write) it reads back to the same counts and the same array
 * bytes.  (The bytes themselves need not be equal: a reader accepts larger
 * header sizes and other array orders that the writer does not make.) */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "vbuf.h"

/* The input, copied to 16-byte aligned memory as the readers require. */
static const unsigned char *lo, *hi;

static void inside(const void *p, size_t count, size_t elem)
{
    const unsigned char *b = p;
    if (count == 0)
        return;
    if (!b || b < lo || b > hi || elem == 0 || count > (size_t)(hi - b) / elem)
        abort();
}

static int same(const void *a, const void *b, size_t count, size_t elem)
{
    return count == 0 || (a && b && memcmp(a, b, count * elem) == 0);
}

/* 16-byte aligned room for size bytes, as the readers require (ASan then
 * sees reads past the size rounded up to 16). */
static void *room(size_t size)
{
    void *out = aligned_alloc(16, (size + 16) & ~(size_t)15);
    if (!out)
        abort();
    return out;
}


static void check_mesh(const void *data, size_t size)
{
    struct w3dc_vbuf_mesh m, m2;
    if (w3dc_vbuf_mesh_read(data, size, &m) != W3DC_VBUF_OK)
        return;
    size_t nv = m.vertex_count, ni = m.index_count, isz = m.index_size;
    inside(m.positions, nv, 12);
    inside(m.normals, m.normals ? nv : 0, 12);
    inside(m.texcoords, m.texcoords ? nv : 0, 8);
    inside(m.weights, m.weights ? nv : 0, 16);
    inside(m.joints8, m.joints8 ? nv : 0, 4);
    inside(m.joints16, m.joints16 ? nv : 0, 8);
    inside(isz == 2 ? (const void *)m.indices16 : (const void *)m.indices32, ni, isz);
    inside(m.submeshes, m.submesh_count, sizeof *m.submeshes);
    if (m.submesh_count < 1 || !m.positions || (isz != 2 && isz != 4) || !m.weights != (!m.joints8 && !m.joints16))
        abort();

    size_t n2;
    void *out = NULL;
    if (w3dc_vbuf_mesh_size(&m, &n2) != W3DC_VBUF_OK ||
        w3dc_vbuf_mesh_write(&m, out = room(n2), n2) != W3DC_VBUF_OK)
        abort();
    if (w3dc_vbuf_mesh_read(out, n2, &m2) != W3DC_VBUF_OK || m2.vertex_count != nv ||
        m2.index_count != ni || m2.index_size != isz || m2.joints_type != m.joints_type ||
        m2.submesh_count != m.submesh_count || memcmp(m.bbox_min, m2.bbox_min, sizeof m.bbox_min) ||
        memcmp(m.bbox_max, m2.bbox_max, sizeof m.bbox_max) || !m.normals != !m2.normals ||
        !m.texcoords != !m2.texcoords || !m.weights != !m2.weights ||
        !same(m.positions, m2.positions, nv, 12) || !same(m.normals, m2.normals, m.normals ? nv : 0, 12) ||
        !same(m.texcoords, m2.texcoords, m.texcoords ? nv : 0, 8) ||
        !same(m.weights, m2.weights, m.weights ? nv : 0, 16) ||
        !same(m.joints8, m2.joints8, m.joints8 ? nv : 0, 4) ||
        !same(m.joints16, m2.joints16, m.joints16 ? nv : 0, 8) ||
        !same(isz == 2 ? (const void *)m.indices16 : (const void *)m.indices32,
              isz == 2 ? (const void *)m2.indices16 : (const void *)m2.indices32, ni, isz) ||
        !same(m.submeshes, m2.submeshes, m.submesh_count, sizeof *m.submeshes))
        abort();
    free(out);
}

static void check_skeleton(const void *data, size_t size)
{
    struct w3dc_vbuf_skeleton s, s2;
    if (w3dc_vbuf_skeleton_read(data, size, &s) != W3DC_VBUF_OK)
        return;
    size_t nb = s.bone_count;
    inside(s.parents, nb, 4);
    inside(s.bind_local, nb, 64);
    inside(s.inverse_bind, nb, 64);
    for (size_t i = 0; i < nb; i++)
        if (s.parents[i] < -1 || s.parents[i] >= (int32_t)nb || s.parents[i] == (int32_t)i)
            abort();
    size_t n2;
    void *out = NULL;
    if (w3dc_vbuf_skeleton_size(&s, &n2) != W3DC_VBUF_OK ||
        w3dc_vbuf_skeleton_write(&s, out = room(n2), n2) != W3DC_VBUF_OK)
        abort();
    if (w3dc_vbuf_skeleton_read(out, n2, &s2) != W3DC_VBUF_OK || s2.bone_count != nb ||
        !same(s.parents, s2.parents, nb, 4) || !same(s.bind_local, s2.bind_local, nb, 64) ||
        !same(s.inverse_bind, s2.inverse_bind, nb, 64))
        abort();
    free(out);
}

static void check_animation(const void *data, size_t size)
{
    struct w3dc_vbuf_animation a, a2;
    if (w3dc_vbuf_animation_read(data, size, &a) != W3DC_VBUF_OK)
        return;
    /* frames x bones matrices; the reader checked the product fits. */
    size_t n = (size_t)a.frame_count * a.bone_count;
    inside(a.local, n, 64);
    size_t n2;
    void *out = NULL;
    if (w3dc_vbuf_animation_size(&a, &n2) != W3DC_VBUF_OK ||
        w3dc_vbuf_animation_write(&a, out = room(n2), n2) != W3DC_VBUF_OK)
        abort();
    if (w3dc_vbuf_animation_read(out, n2, &a2) != W3DC_VBUF_OK || a2.frame_count != a.frame_count ||
        a2.bone_count != a.bone_count || a2.fps_num != a.fps_num || a2.fps_den != a.fps_den ||
        !same(a.local, a2.local, n, 64))
        abort();
    free(out);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    unsigned char *copy = room(size);
    memcpy(copy, data, size);
    lo = copy;
    hi = copy + size;
    check_mesh(copy, size);
    check_skeleton(copy, size);
    check_animation(copy, size);
    free(copy);
    return 0;
}

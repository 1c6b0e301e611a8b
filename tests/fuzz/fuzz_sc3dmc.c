/* Fuzz target of the SC3DMC codec: probe and decode any input; what decodes
 * is re-encoded (with the parameters read from its header) and decoded
 * again, and the two decodes must give the same triangles and integer
 * attributes: decoded order is the traversal order, which re-encoding keeps.
 * Streams with index-buffer order are not re-encoded (the ids are not
 * transmitted). */
#include <stdlib.h>
#include <string.h>

#include "sc3dmc.h"

#define CHECK(cond)      \
    do {                 \
        if (!(cond))     \
            abort();     \
    } while (0)

/* Small limits keep each run fast. */
static const struct w3dc_sc3dmc_limits limits = {1u << 16, 1u << 17, 16, 64u << 20, 1024};

static unsigned char *reencode(const struct w3dc_sc3dmc_mesh *m, size_t *size)
{
    struct w3dc_sc3dmc_encode_params p = W3DC_SC3DMC_ENCODE_DEFAULTS;
    struct w3dc_sc3dmc_mesh in = *m;
    struct w3dc_sc3dmc_float_attr floats[16];
    unsigned char *out = NULL;
    p.stream_type = m->stream_type;
    p.coord_qbits = m->coord_qbits;
    p.coord_pred = m->coord_pred;
    p.normal_qbits = m->nnormal ? m->normal_qbits : 10;
    p.normal_pred = m->nnormal ? m->normal_pred : 6;
    p.qmode = W3DC_SC3DMC_QMODE_SEPARATE;
    p.crease_angle = m->crease_angle;
    p.flags = m->flags & 0x0F;
    for (uint32_t a = 0; a < m->nfloat; a++) {
        floats[a] = m->floats[a];
        floats[a].qmode = W3DC_SC3DMC_QMODE_SEPARATE;
    }
    in.floats = floats;
    if (w3dc_sc3dmc_encode(&in, &p, &out, size, NULL, NULL) != 0)
        return NULL;  /* e.g. non-finite decoded floats, unsupported modes */
    return out;
}

static void same_integers(const struct w3dc_sc3dmc_mesh *a, const struct w3dc_sc3dmc_mesh *b)
{
    CHECK(a->ncoord == b->ncoord && a->ntriangles == b->ntriangles && a->nint == b->nint);
    CHECK(memcmp(a->triangles, b->triangles, 12 * (size_t)a->ntriangles) == 0);
    for (uint32_t i = 0; i < a->nint; i++)
        CHECK(memcmp(a->ints[i].data, b->ints[i].data,
                     4 * (size_t)a->ncoord * a->ints[i].dim) == 0);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct w3dc_sc3dmc_info info;
    struct w3dc_sc3dmc_mesh m, m2;
    unsigned char *s2;
    size_t n2;
    int probed = w3dc_sc3dmc_probe(data, size, &limits, &info, NULL);
    if (w3dc_sc3dmc_decode(data, size, &limits, NULL, &m, NULL) != 0)
        return 0;
    CHECK(probed == 0);
    for (size_t k = 0; k < 3 * (size_t)m.ntriangles; k++)
        CHECK(m.triangles[k] < m.ncoord);
    /* Index-buffer order is not re-encodable without the ids. */
    if (m.triangle_order_coded || !(s2 = reencode(&m, &n2))) {
        w3dc_sc3dmc_mesh_free(&m);
        return 0;
    }
    CHECK(w3dc_sc3dmc_decode(s2, n2, NULL, NULL, &m2, NULL) == 0);
    same_integers(&m, &m2);
    w3dc_sc3dmc_mesh_free(&m);
    w3dc_sc3dmc_mesh_free(&m2);
    free(s2);
    return 0;
}

/* Web3DCoding Table 1 ("OtherAttributes", spec/web3dcoding-seed.txt) read
 * from the attributes of a decoded SC3DMC mesh, in either layout of
 * SC3DMC.md §11: one literal float attribute of dimension 1, 8 or 9, or the
 * native Open3DGC attributes (int JOINT_ID dim 4, float WEIGHT dim 4, int
 * dim 1 sub-mesh index). */
#include <math.h>
#include <string.h>

#include "sc3dmc_internal.h"

#define TABLE1_WEIGHTS 4  /* bone indices and weights per vertex, Table 1 */

static int layout_error(struct w3dc_sc3dmc_error *err, int code, const char *what)
{
    return w3dc__fail(err, code, 0, 0, "Table 1: %s", what);
}

/* Picks the single attribute matching, or fails when several do. */
static int pick(int *slot, int a, struct w3dc_sc3dmc_error *err, const char *what)
{
    if (*slot >= 0)
        return layout_error(err, W3DC_SC3DMC_NO_LAYOUT, what);
    *slot = a;
    return 0;
}

int w3dc_sc3dmc_layout_find(const struct w3dc_sc3dmc_mesh *m, struct w3dc_sc3dmc_layout *l,
                            struct w3dc_sc3dmc_error *err)
{
    int guess_uv = -1, rc;
    l->count = 0;
    l->texcoord = l->skin_float = l->joints_int = l->weights_float = l->submesh_int = -1;
    for (uint32_t a = 0; a < m->nfloat; a++) {
        const struct w3dc_sc3dmc_float_attr *fa = &m->floats[a];
        if (fa->dim == 2 && fa->type == W3DC_SC3DMC_FLOAT_TEXCOORD) {
            if (l->texcoord < 0)
                l->texcoord = (int)a;
        } else if (fa->dim == 2 && fa->type == W3DC_SC3DMC_FLOAT_UNKNOWN) {
            if (guess_uv < 0)
                guess_uv = (int)a;
        } else if (fa->type == W3DC_SC3DMC_FLOAT_WEIGHT) {
            if (fa->dim > TABLE1_WEIGHTS)
                return layout_error(err, W3DC_SC3DMC_TOO_MANY_WEIGHTS, "weight attribute dim > 4");
            if (fa->dim == TABLE1_WEIGHTS &&
                (rc = pick(&l->weights_float, (int)a, err, "two weight attributes")) != 0)
                return rc;
        } else if (fa->type == W3DC_SC3DMC_FLOAT_UNKNOWN &&
                   (fa->dim == 1 || fa->dim == 8 || fa->dim == 9)) {
            if ((rc = pick(&l->skin_float, (int)a, err, "two Table 1 float attributes")) != 0)
                return rc;
        }
    }
    if (l->texcoord < 0)
        l->texcoord = guess_uv;
    for (uint32_t a = 0; a < m->nint; a++) {
        const struct w3dc_sc3dmc_int_attr *ia = &m->ints[a];
        if (ia->type == W3DC_SC3DMC_INT_JOINT_ID) {
            if (ia->dim > TABLE1_WEIGHTS)
                return layout_error(err, W3DC_SC3DMC_TOO_MANY_WEIGHTS, "joint attribute dim > 4");
            if (ia->dim == TABLE1_WEIGHTS &&
                (rc = pick(&l->joints_int, (int)a, err, "two joint attributes")) != 0)
                return rc;
        } else if (ia->dim == 1 && (ia->type == W3DC_SC3DMC_INT_UNKNOWN ||
                                    ia->type == W3DC_SC3DMC_INT_INDEX)) {
            if ((rc = pick(&l->submesh_int, (int)a, err, "two sub-mesh attributes")) != 0)
                return rc;
        }
    }
    if ((l->joints_int >= 0) != (l->weights_float >= 0))
        return layout_error(err, W3DC_SC3DMC_NO_LAYOUT, "joint ids without weights or weights "
                                                        "without joint ids");
    if (l->skin_float >= 0) {
        uint32_t dim = m->floats[l->skin_float].dim;
        if (l->joints_int >= 0 || (l->submesh_int >= 0 && dim != 8))
            return layout_error(err, W3DC_SC3DMC_NO_LAYOUT, "literal and native layouts mixed");
        l->count = dim + (l->submesh_int >= 0);
    } else {
        l->count = (l->joints_int >= 0 ? 8 : 0) + (l->submesh_int >= 0);
    }
    return 0;
}

/* Nearest integer of a decoded index component (the dequantized value is
 * within half a step of it). */
static int64_t round_index(float x)
{
    if (!(x > -1e9f && x < 1e9f))
        return -1;  /* reported as out of range */
    return (int64_t)floorf(x + 0.5f);
}

/* Sub-mesh index of vertex v, or -1 when the layout has none. */
static int64_t submesh_of(const struct w3dc_sc3dmc_mesh *m, const struct w3dc_sc3dmc_layout *l,
                          uint32_t v)
{
    if (l->submesh_int >= 0)
        return m->ints[l->submesh_int].data[v];
    if (l->skin_float >= 0 && (l->count == 1 || l->count == 9)) {
        const struct w3dc_sc3dmc_float_attr *fa = &m->floats[l->skin_float];
        return round_index(fa->data[(size_t)v * fa->dim + fa->dim - 1]);
    }
    return -1;
}

static int vertex_skin(const struct w3dc_sc3dmc_mesh *m, const struct w3dc_sc3dmc_layout *l,
                       uint32_t v, uint32_t nbones, uint16_t *joints, float *weights,
                       struct w3dc_sc3dmc_error *err)
{
    int64_t idx[TABLE1_WEIGHTS];
    float w[TABLE1_WEIGHTS], sum = 0;
    if (l->count < 8) {
        for (int k = 0; k < TABLE1_WEIGHTS; k++) {
            joints[k] = 0;
            weights[k] = k == 0 ? 1.0f : 0.0f;
        }
        return 0;
    }
    for (int k = 0; k < TABLE1_WEIGHTS; k++) {
        if (l->skin_float >= 0) {
            const float *x = m->floats[l->skin_float].data +
                             (size_t)v * m->floats[l->skin_float].dim;
            idx[k] = round_index(x[k]);
            w[k] = x[TABLE1_WEIGHTS + k];
        } else {
            idx[k] = m->ints[l->joints_int].data[(size_t)v * TABLE1_WEIGHTS + k];
            w[k] = m->floats[l->weights_float].data[(size_t)v * TABLE1_WEIGHTS + k];
        }
        if (!(w[k] >= 0.0f) || isinf(w[k]))
            return w3dc__fail(err, W3DC_SC3DMC_BAD_WEIGHTS, 0, v,
                              "Table 1: vertex %u: weight %d is %g", (unsigned)v, k, (double)w[k]);
        sum += w[k];
    }
    if (sum == 0.0f)
        return w3dc__fail(err, W3DC_SC3DMC_BAD_WEIGHTS, 0, v,
                          "Table 1: vertex %u: all weights are zero", (unsigned)v);
    for (int k = 0; k < TABLE1_WEIGHTS; k++) {
        /* A zero weight makes its bone index invalid (Table 1). */
        if (w[k] == 0.0f) {
            joints[k] = 0;
            weights[k] = 0.0f;
            continue;
        }
        if (idx[k] < 0 || idx[k] > UINT16_MAX || (nbones && idx[k] >= nbones))
            return w3dc__fail(err, W3DC_SC3DMC_BONE_OUT_OF_RANGE, 0, v,
                              "Table 1: vertex %u: bone index %lld of %u bones", (unsigned)v,
                              (long long)idx[k], (unsigned)nbones);
        joints[k] = (uint16_t)idx[k];
        weights[k] = w[k] / sum;
    }
    return 0;
}

int w3dc_sc3dmc_vertex_layout(const struct w3dc_sc3dmc_mesh *m,
                              const struct w3dc_sc3dmc_layout *layout, uint32_t nbones,
                              uint32_t nsubmeshes, uint32_t *submesh, uint16_t *joints,
                              float *weights, struct w3dc_sc3dmc_error *err)
{
    struct w3dc_sc3dmc_layout found;
    uint16_t j[TABLE1_WEIGHTS];
    float w[TABLE1_WEIGHTS];
    int rc;
    if (!layout) {
        if ((rc = w3dc_sc3dmc_layout_find(m, &found, err)) != 0)
            return rc;
        layout = &found;
    }
    for (uint32_t v = 0; v < m->ncoord; v++) {
        int64_t s = submesh_of(m, layout, v);
        if (s < -1 || (s >= 0 && nsubmeshes && s >= nsubmeshes) || s > UINT32_MAX)
            return w3dc__fail(err, W3DC_SC3DMC_SUBMESH_OUT_OF_RANGE, 0, v,
                              "Table 1: vertex %u: sub-mesh index %lld of %u", (unsigned)v,
                              (long long)s, (unsigned)nsubmeshes);
        if (submesh)
            submesh[v] = s < 0 ? 0 : (uint32_t)s;
        if ((rc = vertex_skin(m, layout, v, nbones, joints ? joints + 4 * (size_t)v : j,
                              weights ? weights + 4 * (size_t)v : w, err)) != 0)
            return rc;
    }
    /* One sub-mesh per vertex (Table 1, count 1 and 9). */
    for (uint32_t t = 0; t < m->ntriangles && (layout->count == 1 || layout->count == 9); t++) {
        const uint32_t *tri = m->triangles + 3 * (size_t)t;
        int64_t s0 = submesh_of(m, layout, tri[0]);
        for (int k = 1; k < 3; k++)
            if (submesh_of(m, layout, tri[k]) != s0)
                return w3dc__fail(err, W3DC_SC3DMC_SHARED_VERTEX, 0, tri[k],
                                  "Table 1: vertex %u of triangle %u is in sub-mesh %lld, "
                                  "vertex %u in %lld", (unsigned)tri[k], (unsigned)t,
                                  (long long)submesh_of(m, layout, tri[k]), (unsigned)tri[0],
                                  (long long)s0);
    }
    return 0;
}

/* W3DV from a decoded SC3DMC mesh: the Table 1 reading, triangles grouped by
 * sub-mesh, the narrowest index and joint types. */
#include <float.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "vbuf.h"

/* Sorts the triangles by sub-mesh (stable: decoded order within one) and
 * fills the sub-mesh table; returns the number of non-empty sub-meshes. */
static uint32_t group_triangles(const struct w3dc_sc3dmc_mesh *mesh, const uint32_t *submesh,
                                uint32_t nsub, uint32_t *sorted,
                                struct w3dc_vbuf_submesh *table, uint32_t *first)
{
    uint32_t count = 0;
    memset(first, 0, sizeof *first * (nsub + 1));
    for (uint32_t t = 0; t < mesh->ntriangles; t++)
        first[submesh[mesh->triangles[3 * t]] + 1]++;
    for (uint32_t s = 0; s < nsub; s++) {
        uint32_t n = first[s + 1];
        first[s + 1] += first[s];
        if (n)
            table[count++] = (struct w3dc_vbuf_submesh){s, 3 * first[s], 3 * n, 0};
    }
    for (uint32_t t = 0; t < mesh->ntriangles; t++) {
        const uint32_t *tri = &mesh->triangles[3 * t];
        memcpy(&sorted[3 * first[submesh[tri[0]]]++], tri, 3 * sizeof *tri);
    }
    return count;
}

static void bounding_box(const float *p, uint32_t n, float *lo, float *hi)
{
    for (int k = 0; k < 3; k++) {
        lo[k] = n ? FLT_MAX : 0;
        hi[k] = n ? -FLT_MAX : 0;
    }
    for (uint32_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            float v = p[3 * i + k];
            lo[k] = v < lo[k] ? v : lo[k];
            hi[k] = v > hi[k] ? v : hi[k];
        }
}

int w3dc_vbuf_from_sc3dmc(const struct w3dc_sc3dmc_mesh *mesh, uint32_t nbones,
                          uint32_t nmaterials, unsigned char **out, size_t *out_size,
                          struct w3dc_sc3dmc_error *err)
{
    struct w3dc_sc3dmc_layout layout;
    struct w3dc_vbuf_mesh v = {0};
    size_t n = mesh->ncoord, size;
    uint32_t nsub = 1, *submesh = NULL, *sorted = NULL, *first = NULL;
    struct w3dc_vbuf_submesh *table = NULL;
    uint16_t *joints = NULL, *indices16 = NULL;
    uint8_t *joints8 = NULL;
    float *weights = NULL;
    unsigned char *buf = NULL;
    int rc = w3dc_sc3dmc_layout_find(mesh, &layout, err);
    if (rc != W3DC_SC3DMC_OK)
        return rc;
    rc = W3DC_SC3DMC_NO_MEMORY;
    submesh = malloc(n ? n * sizeof *submesh : 1);
    if (layout.count >= 8) {
        joints = malloc(n * 4 * sizeof *joints);
        weights = malloc(n * 4 * sizeof *weights);
        if (!joints || !weights)
            goto done;
    }
    if (!submesh)
        goto done;
    rc = w3dc_sc3dmc_vertex_layout(mesh, &layout, nbones, nmaterials, submesh, joints,
                                   weights, err);
    if (rc != W3DC_SC3DMC_OK)
        goto done;
    rc = W3DC_SC3DMC_NO_MEMORY;
    for (size_t i = 0; i < n; i++)
        nsub = submesh[i] >= nsub ? submesh[i] + 1 : nsub;
    sorted = malloc(mesh->ntriangles ? (size_t)mesh->ntriangles * 3 * sizeof *sorted : 1);
    table = malloc(nsub * sizeof *table);
    first = malloc((nsub + 1) * sizeof *first);
    if (!sorted || !table || !first)
        goto done;
    v.vertex_count = mesh->ncoord;
    v.index_count = mesh->ntriangles * 3;
    v.positions = mesh->coords;
    v.normals = mesh->nnormal == mesh->ncoord && mesh->nnormal ? mesh->normals : NULL;
    v.texcoords = layout.texcoord >= 0 ? mesh->floats[layout.texcoord].data : NULL;
    v.submeshes = table;
    v.submesh_count = group_triangles(mesh, submesh, nsub, sorted, table, first);
    if (v.submesh_count == 0) /* no triangles: one empty sub-mesh */
        table[v.submesh_count++] = (struct w3dc_vbuf_submesh){0, 0, 0, 0};
    if (weights) {
        uint16_t top = 0;
        for (size_t i = 0; i < 4 * n; i++)
            top = joints[i] > top ? joints[i] : top;
        v.weights = weights;
        v.joints_type = top < 256 ? W3DC_VBUF_GL_UNSIGNED_BYTE : W3DC_VBUF_GL_UNSIGNED_SHORT;
        v.joints16 = joints;
        if (top < 256) {
            if (!(joints8 = malloc(4 * n)))
                goto done;
            for (size_t i = 0; i < 4 * n; i++)
                joints8[i] = (uint8_t)joints[i];
            v.joints8 = joints8;
        }
    }
    v.index_size = n <= 65536 ? 2 : 4;
    v.indices32 = sorted;
    if (v.index_size == 2) {
        if (!(indices16 = malloc(v.index_count ? v.index_count * sizeof *indices16 : 1)))
            goto done;
        for (uint32_t i = 0; i < v.index_count; i++)
            indices16[i] = (uint16_t)sorted[i];
        v.indices16 = indices16;
    }
    bounding_box(mesh->coords, mesh->ncoord, v.bbox_min, v.bbox_max);
    if (w3dc_vbuf_mesh_size(&v, &size) != W3DC_VBUF_OK || !(buf = malloc(size)))
        goto done;
    w3dc_vbuf_mesh_write(&v, buf, size);
    *out = buf;
    *out_size = size;
    rc = W3DC_SC3DMC_OK;
done:
    if (rc == W3DC_SC3DMC_NO_MEMORY && err) {
        err->result = rc;
        snprintf(err->message, sizeof err->message, "vbuf: %s", w3dc_sc3dmc_strerror(rc));
    }
    free(submesh);
    free(sorted);
    free(table);
    free(first);
    free(joints);
    free(joints8);
    free(weights);
    free(indices16);
    return rc;
}

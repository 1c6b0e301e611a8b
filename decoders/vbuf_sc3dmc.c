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

static int no_memory(struct w3dc_sc3dmc_error *err)
{
    if (err) {
        err->result = W3DC_SC3DMC_NO_MEMORY;
        snprintf(err->message, sizeof err->message, "vbuf: %s",
                 w3dc_sc3dmc_strerror(W3DC_SC3DMC_NO_MEMORY));
    }
    return W3DC_SC3DMC_NO_MEMORY;
}

void w3dc_vbuf_layout_free(struct w3dc_vbuf_layout *l)
{
    free(l->sorted);
    free(l->table);
    free(l->joints16);
    free(l->joints8);
    free(l->weights);
    free(l->indices16);
    memset(l, 0, sizeof *l);
}

int w3dc_vbuf_layout_sc3dmc(const struct w3dc_sc3dmc_mesh *mesh, uint32_t nbones,
                            uint32_t nmaterials, struct w3dc_vbuf_layout *l,
                            struct w3dc_sc3dmc_error *err)
{
    struct w3dc_sc3dmc_layout layout;
    struct w3dc_vbuf_mesh *v = &l->mesh;
    size_t n = mesh->ncoord;
    uint32_t nsub = 1, *submesh = NULL, *first = NULL;
    int rc;
    memset(l, 0, sizeof *l);
    rc = w3dc_sc3dmc_layout_find(mesh, &layout, err);
    if (rc != W3DC_SC3DMC_OK)
        return rc;
    rc = W3DC_SC3DMC_NO_MEMORY;
    submesh = malloc(n ? n * sizeof *submesh : 1);
    if (layout.count >= 8) {
        l->joints16 = malloc(n * 4 * sizeof *l->joints16);
        l->weights = malloc(n * 4 * sizeof *l->weights);
        if (!l->joints16 || !l->weights)
            goto done;
    }
    if (!submesh)
        goto done;
    rc = w3dc_sc3dmc_vertex_layout(mesh, &layout, nbones, nmaterials, submesh, l->joints16,
                                   l->weights, err);
    if (rc != W3DC_SC3DMC_OK)
        goto done;
    rc = W3DC_SC3DMC_NO_MEMORY;
    for (size_t i = 0; i < n; i++)
        nsub = submesh[i] >= nsub ? submesh[i] + 1 : nsub;
    l->sorted = malloc(mesh->ntriangles ? (size_t)mesh->ntriangles * 3 * sizeof *l->sorted : 1);
    l->table = malloc(nsub * sizeof *l->table);
    first = malloc((nsub + 1) * sizeof *first);
    if (!l->sorted || !l->table || !first)
        goto done;
    v->vertex_count = mesh->ncoord;
    v->index_count = mesh->ntriangles * 3;
    v->positions = mesh->coords;
    v->normals = mesh->nnormal == mesh->ncoord && mesh->nnormal ? mesh->normals : NULL;
    v->texcoords = layout.texcoord >= 0 ? mesh->floats[layout.texcoord].data : NULL;
    v->submeshes = l->table;
    v->submesh_count = group_triangles(mesh, submesh, nsub, l->sorted, l->table, first);
    if (v->submesh_count == 0) /* no triangles: one empty sub-mesh */
        l->table[v->submesh_count++] = (struct w3dc_vbuf_submesh){0, 0, 0, 0};
    if (l->weights) {
        uint16_t top = 0;
        for (size_t i = 0; i < 4 * n; i++)
            top = l->joints16[i] > top ? l->joints16[i] : top;
        v->weights = l->weights;
        v->joints_type = top < 256 ? W3DC_VBUF_GL_UNSIGNED_BYTE : W3DC_VBUF_GL_UNSIGNED_SHORT;
        v->joints16 = l->joints16;
        if (top < 256) {
            if (!(l->joints8 = malloc(4 * n)))
                goto done;
            for (size_t i = 0; i < 4 * n; i++)
                l->joints8[i] = (uint8_t)l->joints16[i];
            v->joints8 = l->joints8;
        }
    }
    v->index_size = n <= 65536 ? 2 : 4;
    v->indices32 = l->sorted;
    if (v->index_size == 2) {
        if (!(l->indices16 = malloc(v->index_count ? v->index_count * sizeof *l->indices16 : 1)))
            goto done;
        for (uint32_t i = 0; i < v->index_count; i++)
            l->indices16[i] = (uint16_t)l->sorted[i];
        v->indices16 = l->indices16;
    }
    bounding_box(mesh->coords, mesh->ncoord, v->bbox_min, v->bbox_max);
    rc = W3DC_SC3DMC_OK;
done:
    if (rc == W3DC_SC3DMC_NO_MEMORY)
        no_memory(err);
    if (rc != W3DC_SC3DMC_OK)
        w3dc_vbuf_layout_free(l);
    free(submesh);
    free(first);
    return rc;
}

int w3dc_vbuf_from_sc3dmc(const struct w3dc_sc3dmc_mesh *mesh, uint32_t nbones,
                          uint32_t nmaterials, unsigned char **out, size_t *out_size,
                          struct w3dc_sc3dmc_error *err)
{
    struct w3dc_vbuf_layout l;
    unsigned char *buf = NULL;
    size_t size;
    int rc = w3dc_vbuf_layout_sc3dmc(mesh, nbones, nmaterials, &l, err);
    if (rc != W3DC_SC3DMC_OK)
        return rc;
    if (w3dc_vbuf_mesh_size(&l.mesh, &size) != W3DC_VBUF_OK || !(buf = malloc(size))) {
        w3dc_vbuf_layout_free(&l);
        return no_memory(err);
    }
    w3dc_vbuf_mesh_write(&l.mesh, buf, size);
    w3dc_vbuf_layout_free(&l);
    *out = buf;
    *out_size = size;
    return W3DC_SC3DMC_OK;
}

/* TFAN connectivity encoder: traversal, fan decomposition and symbols
 * exactly as the reference encoder makes them (SC3DMC.md §7), so that the
 * output is byte-identical.  Unlike the reference, fans of any size are
 * coded correctly (its 256-entry buffers overflow, §12). */
#include <stdlib.h>
#include <string.h>

#include "sc3dmc_internal.h"

#define REFERENCE_FAN_MAX 256  /* O3DGC_MAX_TFAN_SIZE of the reference */

/* Per-focus work arrays, grown on demand. */
struct local {
    uint32_t cap;                 /* entries of the per-triangle arrays */
    uint32_t *tri, *ea, *eb, *cnt, *icnt, *succ_off, *succ_len;
    uint32_t *succ;
    size_t succ_cap;
    uint32_t *vis, *tmp, vis_cap;
    uint32_t *fan;                /* original vertices, cap + 2 */
    int32_t *ops, *ind;           /* cap + 2 */
};

static int grow_u32(uint32_t **p, size_t n)
{
    void *q = realloc(*p, (n ? n : 1) * sizeof **p);
    if (!q)
        return -1;
    *p = q;
    return 0;
}

static int local_reserve(struct local *l, uint32_t n)
{
    uint32_t cap;
    if (n <= l->cap)
        return 0;
    cap = n < 16 ? 16 : n;
    if (grow_u32(&l->tri, cap) || grow_u32(&l->ea, cap) || grow_u32(&l->eb, cap) ||
        grow_u32(&l->cnt, cap) || grow_u32(&l->icnt, cap) || grow_u32(&l->succ_off, cap) ||
        grow_u32(&l->succ_len, cap) || grow_u32(&l->fan, (size_t)cap + 2) ||
        grow_u32((uint32_t **)(void *)&l->ops, (size_t)cap + 2) ||
        grow_u32((uint32_t **)(void *)&l->ind, (size_t)cap + 2) ||
        grow_u32(&l->vis, 2 * (size_t)cap + 2) || grow_u32(&l->tmp, 2 * (size_t)cap + 2))
        return -1;
    l->cap = cap;
    l->vis_cap = 2 * cap + 2;
    return 0;
}

static void local_free(struct local *l)
{
    free(l->tri); free(l->ea); free(l->eb); free(l->cnt); free(l->icnt);
    free(l->succ_off); free(l->succ_len); free(l->succ); free(l->vis); free(l->tmp);
    free(l->fan); free(l->ops); free(l->ind);
}

struct enc {
    struct w3dc__tfan *t;
    const uint32_t *tris;
    uint32_t *v2t_off, *v2t;      /* original vertex -> triangles, ascending */
    uint32_t *fifo, fifo_len;
    uint32_t tcount;
    struct local l;
};

static void tag_vertex(struct enc *e, uint32_t w)
{
    struct w3dc__tfan *t = e->t;
    t->vmap[w] = t->vcount;
    t->inv[t->vcount++] = w;
    e->fifo[e->fifo_len++] = w;
}

static void tag_triangle(struct enc *e, uint32_t tri)
{
    e->t->tmap[tri] = e->tcount;
    e->t->tinv[e->tcount++] = tri;
}

/* Config of a fan (§7 step 5): first match in the order 0..9. */
static int classify(uint32_t d, const int32_t *ops, const int32_t *ind, uint32_t ni)
{
    int mid_new = 1, all_but_last = 1, all_but_first = 1;
    for (uint32_t k = 1; k + 1 < d; k++)
        mid_new &= ops[k] == 0;
    for (uint32_t k = 0; k + 1 < d; k++)
        all_but_last &= ops[k] == 0;
    for (uint32_t k = 1; k < d; k++)
        all_but_first &= ops[k] == 0;
    if (d >= 2) {
        int ends = ops[0] == 1 && ops[d - 1] == 1;
        if (ni == 2 && ind[0] == -1 && ind[1] == -2 && ends && mid_new)
            return 0;
        if (ni >= 1 && ind[0] == -1 && ind[ni - 1] == -2 && ends)
            return 1;
        if (ni == 1 && ind[0] == -1 && ops[d - 1] == 1 && all_but_last)
            return 2;
        if (ni == 1 && ind[0] == -2 && ops[d - 1] == 1 && all_but_last)
            return 3;
        if (ni == 1 && ind[0] == -1 && ops[0] == 1 && all_but_first)
            return 4;
        if (ni == 1 && ind[0] == -2 && ops[0] == 1 && all_but_first)
            return 5;
    }
    if (ni == 0)
        return 6;  /* every op is 0 when no index was coded */
    if (d >= 2) {
        int ends = ops[0] == 1 && ops[d - 1] == 1;
        if (ni == 2 && ind[0] == -2 && ind[1] == -1 && ends && mid_new)
            return 7;
        if (ni >= 1 && ind[0] == -2 && ind[ni - 1] == -1 && ends)
            return 8;
    }
    return 9;
}

/* Symbols of one fan (original vertices fan[0] = focus, fan[1..d]). */
static void code_fan(struct enc *e, uint32_t f, uint32_t d, uint32_t conquered, uint32_t *nvis)
{
    struct w3dc__tfan *t = e->t;
    struct local *l = &e->l;
    uint32_t ni = 0, fd = t->vmap[f];
    int config;
    if (d > REFERENCE_FAN_MAX)
        t->large_fans++;
    t->degrees[t->nfans] = (int32_t)(d - 2 + conquered);
    for (uint32_t k = 0; k < d; k++) {
        uint32_t w = l->fan[k + 1], j;
        if (t->vmap[w] == W3DC__NONE) {
            l->ops[k] = 0;
            tag_vertex(e, w);
            l->vis[(*nvis)++] = t->vmap[w];
            continue;
        }
        l->ops[k] = 1;
        for (j = 0; j < *nvis && l->vis[j] != t->vmap[w]; j++)
            ;
        l->ind[ni++] = j < *nvis ? -(int32_t)(j + 1) : (int32_t)(t->vmap[w] - fd);
    }
    config = classify(d, l->ops, l->ind, ni);
    t->configs[t->nfans++] = config;
    if (config == 1 || config == 8) {
        for (uint32_t k = 1; k + 1 < d; k++)
            t->ops[t->nops++] = l->ops[k];
        for (uint32_t k = 1; k + 1 < ni; k++)
            t->ind[t->nind++] = l->ind[k];
    } else if (config == 9) {
        for (uint32_t k = 0; k < d; k++)
            t->ops[t->nops++] = l->ops[k];
        for (uint32_t k = 0; k < ni; k++)
            t->ind[t->nind++] = l->ind[k];
    }
}

/* The n free triangles around the focus as a graph (§7 step 4): cnt[i]
 * triangles follow triangle i (its edge eb is their ea), icnt[i] precede
 * it, succ lists the followers of each.  Returns 0, or -1 without memory. */
static int link_triangles(struct local *l, uint32_t n)
{
    size_t nsucc = 0;
    for (uint32_t i = 0; i < n; i++)
        l->cnt[i] = l->icnt[i] = 0;
    for (uint32_t i = 0; i < n; i++) {
        for (uint32_t j = i + 1; j < n; j++) {
            if (l->eb[i] == l->ea[j]) {
                l->cnt[i]++;
                l->icnt[j]++;
            }
            if (l->ea[i] == l->eb[j]) {
                l->cnt[j]++;
                l->icnt[i]++;
            }
        }
    }
    for (uint32_t i = 0; i < n; i++) {
        l->succ_off[i] = (uint32_t)nsucc;
        l->succ_len[i] = 0;
        nsucc += l->cnt[i];
    }
    if (nsucc > l->succ_cap) {
        if (grow_u32(&l->succ, nsucc) != 0)
            return -1;
        l->succ_cap = nsucc;
    }
    for (uint32_t i = 0; i < n; i++) {
        for (uint32_t j = 1; j < n; j++) {  /* j from 1, not i + 1: the reference's loop */
            if (l->eb[i] == l->ea[j] && l->succ_len[i] < l->cnt[i])
                l->succ[l->succ_off[i] + l->succ_len[i]++] = j;
            if (l->ea[i] == l->eb[j] && l->succ_len[j] < l->cnt[j])
                l->succ[l->succ_off[j] + l->succ_len[j]++] = i;
        }
    }
    return 0;
}

static int process(struct enc *e, uint32_t f)
{
    struct w3dc__tfan *t = e->t;
    struct local *l = &e->l;
    uint32_t deg = e->v2t_off[f + 1] - e->v2t_off[f], n = 0, conquered = 0, nraw = 0, nvis;
    uint32_t done = 0, fd = t->vmap[f];
    if (local_reserve(l, deg) != 0)
        return -1;
    /* Local state (§7 step 3). */
    for (uint32_t k = e->v2t_off[f]; k < e->v2t_off[f + 1]; k++) {
        uint32_t tri = e->v2t[k];
        const uint32_t *v = e->tris + 3 * (size_t)tri;
        if (t->tmap[tri] == W3DC__NONE) {
            l->tri[n] = tri;
            if (v[0] == f) {
                l->ea[n] = v[1]; l->eb[n] = v[2];
            } else if (v[1] == f) {
                l->ea[n] = v[2]; l->eb[n] = v[0];
            } else {
                l->ea[n] = v[0]; l->eb[n] = v[1];
            }
            n++;
        } else {
            conquered++;
            for (int i = 0; i < 3; i++)
                if (t->vmap[v[i]] != W3DC__NONE && t->vmap[v[i]] > fd)
                    l->vis[nraw++] = t->vmap[v[i]];
        }
    }
    nvis = w3dc__visited_list(l->vis, l->tmp, nraw);

    /* Fan decomposition (§7 step 4). */
    if (link_triangles(l, n) != 0)
        return -1;
    t->numfans[fd] = 0;
    while (done < n) {
        uint32_t best = W3DC__NONE, bestc = UINT32_MAX, cur, d = 2;
        for (uint32_t i = 0; i < n; i++) {
            if (t->tmap[l->tri[i]] == W3DC__NONE && l->icnt[i] < bestc) {
                bestc = l->icnt[i];
                best = i;
                if (bestc == 0)
                    break;
            }
        }
        l->fan[0] = f;
        l->fan[1] = l->ea[best];
        l->fan[2] = l->eb[best];
        tag_triangle(e, l->tri[best]);
        done++;
        cur = best;
        for (;;) {
            uint32_t next = W3DC__NONE;
            for (uint32_t s = 0; s < l->succ_len[cur]; s++) {
                uint32_t j = l->succ[l->succ_off[cur] + s];
                if (t->tmap[l->tri[j]] == W3DC__NONE) {
                    next = j;
                    break;
                }
            }
            if (next == W3DC__NONE)
                break;
            l->fan[++d] = l->eb[next];
            tag_triangle(e, l->tri[next]);
            done++;
            cur = next;
        }
        t->numfans[fd]++;
        code_fan(e, f, d, conquered, &nvis);
    }
    return 0;
}

int w3dc__tfan_encode(struct w3dc__tfan *t, const uint32_t *tris, uint32_t nv, uint32_t nt)
{
    struct enc e;
    int rc = -1;
    memset(t, 0, sizeof *t);
    memset(&e, 0, sizeof e);
    e.t = t;
    e.tris = tris;
    t->nv = nv;
    t->nt = nt;
    t->vmap = malloc((size_t)nv * sizeof *t->vmap);
    t->inv = malloc((size_t)nv * sizeof *t->inv);
    t->numfans = malloc((size_t)nv * sizeof *t->numfans);
    t->tmap = malloc(((size_t)nt + 1) * sizeof *t->tmap);
    t->tinv = malloc(((size_t)nt + 1) * sizeof *t->tinv);
    /* fans <= triangles; ops and indices <= fan vertices <= 2 triangles */
    t->degrees = malloc(((size_t)nt + 1) * sizeof *t->degrees);
    t->configs = malloc(((size_t)nt + 1) * sizeof *t->configs);
    t->ops = malloc((2 * (size_t)nt + 1) * sizeof *t->ops);
    t->ind = malloc((2 * (size_t)nt + 1) * sizeof *t->ind);
    e.v2t_off = calloc((size_t)nv + 1, sizeof *e.v2t_off);
    e.v2t = malloc((3 * (size_t)nt + 1) * sizeof *e.v2t);
    e.fifo = malloc((size_t)nv * sizeof *e.fifo);
    if (!t->vmap || !t->inv || !t->numfans || !t->tmap || !t->tinv || !t->degrees ||
        !t->configs || !t->ops || !t->ind || !e.v2t_off || !e.v2t || !e.fifo)
        goto done;
    /* Adjacency in increasing triangle order (§7 step 1). */
    for (size_t k = 0; k < 3 * (size_t)nt; k++)
        e.v2t_off[tris[k] + 1]++;
    for (uint32_t v = 0; v < nv; v++) {
        uint32_t deg = e.v2t_off[v + 1];
        if (deg > t->maxv2t)
            t->maxv2t = deg;
        e.v2t_off[v + 1] += e.v2t_off[v];
    }
    for (uint32_t v = 0; v < nv; v++)
        t->vmap[v] = W3DC__NONE;
    for (uint32_t k = 0; k < nt; k++)
        t->tmap[k] = W3DC__NONE;
    {
        uint32_t *fill = t->inv;  /* borrowed as a cursor array until traversal */
        memcpy(fill, e.v2t_off, (size_t)nv * sizeof *fill);
        for (uint32_t k = 0; k < nt; k++)
            for (int i = 0; i < 3; i++)
                e.v2t[fill[tris[3 * (size_t)k + i]]++] = k;
    }
    /* Traversal (§7 step 2): FIFO order = decoded order. */
    for (uint32_t v = 0; v < nv; v++) {
        if (t->vmap[v] != W3DC__NONE)
            continue;
        e.fifo_len = 0;
        tag_vertex(&e, v);
        for (uint32_t head = 0; head < e.fifo_len; head++)
            if (process(&e, e.fifo[head]) != 0)
                goto done;
    }
    rc = 0;
done:
    local_free(&e.l);
    free(e.v2t_off);
    free(e.v2t);
    free(e.fifo);
    if (rc)
        w3dc__tfan_free(t);
    return rc;
}

void w3dc__tfan_free(struct w3dc__tfan *t)
{
    free(t->vmap); free(t->inv); free(t->numfans); free(t->tmap); free(t->tinv);
    free(t->degrees); free(t->configs); free(t->ops); free(t->ind);
    memset(t, 0, sizeof *t);
}

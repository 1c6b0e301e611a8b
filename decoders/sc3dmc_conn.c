/* SC3DMC connectivity decoder: the TFAN symbol blocks (SC3DMC.md §6.1) and
 * the reconstruction of vertices and triangles (§6.2).  Every symbol block
 * is read lazily by its own reader, so no symbol is buffered; every count,
 * index and list position is checked before use. */
#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "sc3dmc_internal.h"

/* Escape limits M of the blocks, SC3DMC.md §6.1. */
#define M_NUMFANS 4u
#define M_DEGREES 16u
#define M_INDICES 8u
#define M_ORDER 16u
#define CONFIG_SYMBOLS 11u

enum sym_kind { SYM_ESCAPE, SYM_PLAIN, SYM_BIT };

struct syms {
    const char *name;
    enum sym_kind kind;
    int ascii;
    uint32_t count, used;
    int64_t minv;
    uint32_t M;
    int is_signed;                   /* ASCII: SV entries (indices) */
    size_t offset;                   /* of the block, for error reports */
    struct w3dc__in in;              /* ASCII: the entries */
    uint32_t bits, nbits;            /* ASCII operations: current byte */
    struct w3dc__ac_dec ac;
    struct w3dc__bit_model bm;       /* B1 of escapes, or the operations */
    struct w3dc__data_model *dm;
};

static int block_error(struct w3dc_sc3dmc_error *err, int code, const struct syms *s,
                       const char *what)
{
    return w3dc__fail(err, code, s->offset, 0, "connectivity %s block: %s", s->name, what);
}

/* Opens a block at in->p and moves in->p past it. */
static int syms_open(struct syms *s, struct w3dc__in *in, const uint8_t *base,
                     struct w3dc_sc3dmc_error *err)
{
    const uint8_t *start = in->p;
    uint32_t size, stored;
    size_t head = in->ascii ? 10 : 8;
    s->offset = (size_t)(start - base);
    s->used = 0;
    s->ascii = in->ascii;
    if (w3dc__in_u32(in, &size) != 0 || w3dc__in_u32(in, &s->count) != 0)
        return block_error(err, W3DC_SC3DMC_TRUNCATED, s, "header");
    if (size < head || size > (size_t)(in->end - start))
        return block_error(err, size < head ? W3DC_SC3DMC_BAD_SECTION_SIZE
                                            : W3DC_SC3DMC_TRUNCATED, s, "size");
    if (s->ascii) {
        s->in.p = in->p;
        s->in.end = start + size;
        s->in.ascii = 1;
        s->nbits = 0;
        s->minv = 0;
        in->p = start + size;
        return 0;
    }
    if (s->count == 0) {
        if (size != head)
            return block_error(err, W3DC_SC3DMC_BAD_SECTION_SIZE, s, "empty block size");
        return 0;
    }
    s->minv = 0;
    if (s->kind != SYM_BIT) {
        if (w3dc__in_u32(in, &stored) != 0 || size < head + 4)
            return block_error(err, W3DC_SC3DMC_BAD_SECTION_SIZE, s, "no minimum");
        s->minv = s->kind == SYM_ESCAPE ? (int64_t)stored - W3DC__MAXLONG : stored;
    }
    w3dc__ac_dec_init(&s->ac, in->p, start + size);
    w3dc__bit_model_init(&s->bm);
    if (s->kind != SYM_BIT)
        w3dc__data_model_init(s->dm, s->kind == SYM_ESCAPE ? s->M + 2 : CONFIG_SYMBOLS, 1);
    in->p = start + size;
    return 0;
}

/* The next entry of an ASCII block (s->used already counts it). */
static int syms_next_ascii(struct syms *s, int64_t *value, struct w3dc_sc3dmc_error *err)
{
    uint32_t x;
    if (s->kind == SYM_BIT) {
        if (s->nbits == 0) {
            if (w3dc__in_u8(&s->in, &s->bits) != 0)
                return block_error(err, W3DC_SC3DMC_TRUNCATED, s, "entries");
            s->nbits = 7;
        }
        *value = s->bits & 1;
        s->bits >>= 1;
        s->nbits--;
        return 0;
    }
    if (w3dc__in_uv(&s->in, &x) != 0)
        return block_error(err, W3DC_SC3DMC_TRUNCATED, s, "entries");
    *value = s->is_signed ? w3dc__unzz(x) : (int64_t)x;
    return 0;
}

/* The next entry of a block of the given kind (s->kind).  This is the inner
 * loop of the connectivity decoder: forced inline with the kind a constant
 * of the caller, each call site keeps only its own arithmetic decoder and no
 * dispatch; the ASCII form stays out of line. */
static inline __attribute__((always_inline)) int
syms_next(struct syms *s, enum sym_kind kind, int64_t *value, struct w3dc_sc3dmc_error *err)
{
    int64_t u;
    assert(kind == s->kind);
    if (s->used == s->count)
        return block_error(err, W3DC_SC3DMC_BAD_CONNECTIVITY, s, "more entries used than coded");
    s->used++;
    if (s->ascii)
        return syms_next_ascii(s, value, err);
    switch (kind) {
    case SYM_BIT:
        *value = w3dc__ac_dec_bit(&s->ac, &s->bm);
        return 0;
    case SYM_PLAIN:
        *value = (int64_t)w3dc__ac_dec_symbol(&s->ac, s->dm) + s->minv;
        return 0;
    case SYM_ESCAPE:
        u = w3dc__ac_dec_escaped(&s->ac, s->dm, s->M, 0, &s->bm);
        if (u < 0)
            return block_error(err, W3DC_SC3DMC_BAD_VALUE, s, "escape value too large");
        *value = u + s->minv;
        return 0;
    }
    return 0;
}

/* All entries used, and an ASCII block's bytes exactly. */
static int syms_close(struct syms *s, struct w3dc_sc3dmc_error *err)
{
    if (s->used != s->count)
        return block_error(err, W3DC_SC3DMC_BAD_CONNECTIVITY, s, "entries left unused");
    if (s->ascii && s->in.p != s->in.end)
        return block_error(err, W3DC_SC3DMC_BAD_SECTION_SIZE, s, "size differs from entries");
    return 0;
}

static void syms_setup(struct syms *s, const char *name, enum sym_kind kind, uint32_t M,
                       struct w3dc__data_model *dm)
{
    memset(s, 0, sizeof *s);
    s->name = name;
    s->kind = kind;
    s->M = M;
    s->dm = dm;
}

/* The triangle lists of the front (struct w3dc__conn): list heads in a
 * ring indexed by vertex, list entries in a pool with a free list; both
 * double when full, within the caller's memory limit. */
struct entry {
    uint32_t t, next;
};

struct front {
    uint32_t *head;        /* list of vertex v at head[v & head_mask] */
    uint32_t head_mask;
    struct entry *entry;
    uint32_t nentries;
    uint32_t free, nfree;  /* unused entries, chained by next */
    size_t held;           /* bytes allocated */
};

/* Reconstruction state of §6.2. */
struct rec {
    struct w3dc__conn *c;
    struct syms *ops, *ind;
    uint32_t focus, next, ntri;
    uint32_t *vis, nvis;   /* the visited list */
    uint32_t nspokes;      /* of c->spokes */
    struct front front;
    struct w3dc_sc3dmc_error *err;
    size_t offset;
};

static int rec_error(struct rec *r, int code, const char *what)
{
    return w3dc__fail(r->err, code, r->offset, r->focus, "connectivity, focus vertex %u: %s",
                      (unsigned)r->focus, what);
}

/* A front array of `bytes` more, or an error when over the limit or out
 * of memory. */
static int front_alloc(struct rec *r, size_t bytes, void **p)
{
    const struct w3dc_sc3dmc_allocator *a = r->c->alloc;
    if (bytes > r->c->front_limit - r->front.held)
        return rec_error(r, W3DC_SC3DMC_OVER_LIMIT, "the front's lists need more memory");
    if (!(*p = a->alloc(a->user, bytes)))
        return rec_error(r, W3DC_SC3DMC_NO_MEMORY, "the front's lists");
    r->front.held += bytes;
    return 0;
}

static void front_release(struct rec *r, void *p, size_t bytes)
{
    if (p) {
        r->c->alloc->release(r->c->alloc->user, p);
        r->front.held -= bytes;
    }
}

/* Entries first .. count - 1 are added to the free list. */
static void front_chain_free(struct front *f, uint32_t first, uint32_t count)
{
    for (uint32_t i = first; i < count; i++)
        f->entry[i].next = i + 1 < count ? i + 1 : f->free;
    if (first < count)
        f->free = first;
    f->nfree += count - first;
}

static int front_init(struct rec *r)
{
    struct front *f = &r->front;
    int rc;
    memset(f, 0, sizeof *f);
    f->free = W3DC__NONE;
    if ((rc = front_alloc(r, W3DC__FRONT_HEADS * sizeof *f->head, (void **)&f->head)) != 0)
        return rc;
    f->head_mask = W3DC__FRONT_HEADS - 1;
    if ((rc = front_alloc(r, W3DC__FRONT_ENTRIES * sizeof *f->entry, (void **)&f->entry)) != 0)
        return rc;
    f->nentries = W3DC__FRONT_ENTRIES;
    front_chain_free(f, 0, f->nentries);
    return 0;
}

static void front_free(struct rec *r)
{
    front_release(r, r->front.head, ((size_t)r->front.head_mask + 1) * sizeof *r->front.head);
    front_release(r, r->front.entry, (size_t)r->front.nentries * sizeof *r->front.entry);
}

/* Room for a fan of `degree` vertices, which makes at most as many
 * vertices and triangles (but no more than the header's counts allow): the
 * ring then holds focus .. r->next - 1 and the new ones, the pool has as
 * many free entries as new triangles. */
static int front_room(struct rec *r, uint32_t degree)
{
    struct front *f = &r->front;
    uint32_t nv = degree < r->c->ncoord - r->next ? degree : r->c->ncoord - r->next;
    uint32_t nt = degree < r->c->ntri - r->ntri ? degree : r->c->ntri - r->ntri;
    int rc;
    while (r->next - r->focus + nv > f->head_mask) {
        uint32_t size = f->head_mask + 1, *head;
        if ((rc = front_alloc(r, 2 * (size_t)size * sizeof *head, (void **)&head)) != 0)
            return rc;
        for (uint32_t v = r->focus; v != r->next; v++)
            head[v & (2 * size - 1)] = f->head[v & f->head_mask];
        front_release(r, f->head, (size_t)size * sizeof *head);
        f->head = head;
        f->head_mask = 2 * size - 1;
    }
    while (f->nfree < nt) {
        struct entry *entry;
        if ((rc = front_alloc(r, 2 * (size_t)f->nentries * sizeof *entry, (void **)&entry)) != 0)
            return rc;
        memcpy(entry, f->entry, (size_t)f->nentries * sizeof *entry);
        front_release(r, f->entry, (size_t)f->nentries * sizeof *entry);
        f->entry = entry;
        front_chain_free(f, f->nentries, 2 * f->nentries);
        f->nentries *= 2;
    }
    return 0;
}

/* Vertex r->next is made: its record and its list start empty. */
static uint32_t make_vertex(struct rec *r)
{
    memset(r->c->cand + 3 * (size_t)r->next, 0, 3 * sizeof *r->c->cand);
    r->front.head[r->next & r->front.head_mask] = W3DC__NONE;
    return r->next++;
}

static int new_vertex(struct rec *r, uint32_t *w)
{
    if (r->next == r->c->ncoord)
        return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "more vertices than ncoord");
    if (r->nvis == r->c->visited_cap)
        return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "visited list over maxV2T");
    *w = make_vertex(r);
    r->vis[r->nvis++] = *w;
    return 0;
}

static int coded_vertex(struct rec *r, uint32_t *w)
{
    int64_t op = 0, i = 0;
    int rc = syms_next(r->ops, SYM_BIT, &op, r->err);
    if (rc || op == 0)
        return rc ? rc : new_vertex(r, w);
    if ((rc = syms_next(r->ind, SYM_ESCAPE, &i, r->err)) != 0)
        return rc;
    if (i < 0) {
        if (-i - 1 >= (int64_t)r->nvis)
            return rec_error(r, W3DC_SC3DMC_INDEX_OUT_OF_RANGE, "visited-list index");
        *w = r->vis[-i - 1];
        return 0;
    }
    if (i >= (int64_t)r->next - r->focus)
        return rec_error(r, W3DC_SC3DMC_INDEX_OUT_OF_RANGE, "vertex index");
    *w = r->focus + (uint32_t)i;
    return 0;
}

static int visited_vertex(struct rec *r, uint32_t k, uint32_t *w)
{
    if (k >= r->nvis)
        return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "fan needs a visited vertex");
    *w = r->vis[k];
    return 0;
}

/* Triangle t (focus, mid, top) made, mid < top (struct w3dc__conn). */
static inline void list_triangle(struct rec *r, uint32_t t, uint32_t mid, uint32_t top)
{
    struct front *f = &r->front;
    uint32_t *meta = &r->c->cand[3 * (size_t)top + 2];
    uint32_t *head = &f->head[mid & f->head_mask], e = f->free;  /* front_room made one */
    f->free = f->entry[e].next;
    f->nfree--;
    f->entry[e] = (struct entry){t, *head};
    *head = e;
    if (*meta >> W3DC__REC_TOP_SHIFT < W3DC__REC_TOP_MAX)
        *meta += 1u << W3DC__REC_TOP_SHIFT;
}

/* The fan's k-th vertex is w: emits triangle (focus, prev, w) from k = 1. */
static int fan_vertex(struct rec *r, uint32_t k, uint32_t *prev, uint32_t w)
{
    uint32_t t, *tri;
    if (k > 0) {
        if (r->ntri == r->c->ntri)
            return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "more triangles than ntriangles");
        if (w == *prev || w == r->focus || *prev == r->focus)
            return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "triangle repeats a vertex");
        t = r->ntri++;
        tri = r->c->tris + 3 * (size_t)t;
        tri[0] = r->focus;
        tri[1] = *prev;
        tri[2] = w;
        list_triangle(r, t, *prev < w ? *prev : w, *prev < w ? w : *prev);
    }
    *prev = w;
    return 0;
}

/* Fan vertex lists of the 10 configurations (§6.2 table): the first and
 * last vertex ('0'/'1' = V[0]/V[1], '-' none) around the middle run of
 * new ('n') or coded ('c') vertices, whose length is degree minus ends. */
static const char fan_shapes[10][4] = {
    "0n1", "0c1", "-n0", "-n1", "0n-", "1n-", "-n-", "1n0", "1c0", "-c-",
};

/* Out of line (and flattened itself): inlined, its many values would take
 * the registers of the reconstruction loop, whose coordinate coder then
 * went to the stack (+3 to 5 % decode time). */
static __attribute__((noinline, flatten)) int decode_fan(struct rec *r, uint32_t degree,
                                                         uint32_t config)
{
    const char *shape = fan_shapes[config];
    uint32_t ends = (shape[0] != '-') + (shape[2] != '-'), k = 0, prev = 0, w = 0;
    int rc;
    if (degree < ends)
        return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "fan degree too small");
    if (shape[0] != '-') {
        if ((rc = visited_vertex(r, (uint32_t)(shape[0] - '0'), &w)) != 0 ||
            (rc = fan_vertex(r, k++, &prev, w)) != 0)
            return rc;
    }
    for (uint32_t j = 0; j < degree - ends; j++) {
        rc = shape[1] == 'n' ? new_vertex(r, &w) : coded_vertex(r, &w);
        if (rc || (rc = fan_vertex(r, k++, &prev, w)) != 0)
            return rc;
    }
    if (shape[2] != '-') {
        if ((rc = visited_vertex(r, (uint32_t)(shape[2] - '0'), &w)) != 0 ||
            (rc = fan_vertex(r, k++, &prev, w)) != 0)
            return rc;
    }
    return 0;
}

static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

uint32_t w3dc__visited_list(uint32_t *vis, uint32_t *tmp, uint32_t n)
{
    uint32_t m = 0, ones = 0, others = 0;
    if (n == 2) {
        /* Most foci (over 9 in 10 in the Stanford meshes): without a
         * branch, whose outcome follows the mesh. */
        uint32_t a = vis[0], b = vis[1];
        vis[0] = a < b ? a : b;
        vis[1] = a < b ? b : a;
        return 1 + (a != b);
    }
    if (n <= 32) {
        for (uint32_t i = 1; i < n; i++) {
            uint32_t w = vis[i], j = i;
            for (; j > 0 && vis[j - 1] > w; j--)
                vis[j] = vis[j - 1];
            vis[j] = w;
        }
    } else {
        qsort(vis, n, sizeof *vis, cmp_u32);
    }
    for (uint32_t i = 0; i < n; i++) {  /* unique entries, tmp = valence */
        if (m > 0 && vis[m - 1] == vis[i]) {
            tmp[m - 1]++;
        } else {
            vis[m] = vis[i];
            tmp[m++] = 1;
        }
    }
    if (m <= 2)
        return m;
    /* Bubbling each valence-1 entry forward past larger valences (§6.2)
     * is a stable partition: valence-1 entries first. */
    for (uint32_t i = 0; i < m; i++) {
        uint32_t w = vis[i];
        if (tmp[i] == 1)
            vis[ones++] = w;
        else
            tmp[others++] = w;
    }
    memcpy(vis + ones, tmp, others * sizeof *vis);
    return m;
}

/* Visited list and conquered count of the focus (§6.2 step 2); the
 * conquered triangles' spokes of the focus (y > f) start r->nspokes. */
static int build_visited(struct rec *r, uint32_t *tmp, uint32_t *conquered)
{
    const struct w3dc__conn *c = r->c;
    struct front *fr = &r->front;
    uint32_t n = 0, f = r->focus, *head = &fr->head[f & fr->head_mask], last = W3DC__NONE;
    /* The conquered triangles were made by earlier foci: f is one of their
     * two other vertices, the middle (listed) or the top one (counted). */
    *conquered = c->cand[3 * (size_t)f + 2] >> W3DC__REC_TOP_SHIFT;
    r->nspokes = 0;
    if (*conquered > c->maxv2t)
        return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "more triangles than maxV2T");
    for (uint32_t e = *head; e != W3DC__NONE; last = e, e = fr->entry[e].next) {
        uint32_t t = fr->entry[e].t;
        const uint32_t *tri = c->tris + 3 * (size_t)t;
        uint32_t y = tri[1] == f ? tri[2] : tri[1];  /* the top vertex */
        if (++*conquered > c->maxv2t)
            return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "more triangles than maxV2T");
        r->vis[n++] = y;  /* n <= maxV2T <= visited_cap */
        c->spokes[r->nspokes++] = (struct w3dc__spoke){y, tri[0], t, 0};
    }
    if (last != W3DC__NONE) {  /* f's list is done with */
        fr->entry[last].next = fr->free;
        fr->free = *head;
        fr->nfree += n;
    }
    r->nvis = w3dc__visited_list(r->vis, tmp, n);
    return 0;
}

/* The focus's fans are done: its spokes are complete (conquered + own
 * triangles <= maxV2T, so at most 2 maxV2T entries). */
static void gather_candidates(struct rec *r, uint32_t first_own)
{
    struct w3dc__conn *c = r->c;
    for (uint32_t t = first_own; t < r->ntri; t++) {
        const uint32_t *tri = c->tris + 3 * (size_t)t;
        c->spokes[r->nspokes++] = (struct w3dc__spoke){tri[1], tri[2], t, 2};
        c->spokes[r->nspokes++] = (struct w3dc__spoke){tri[2], tri[1], t, 1};
    }
    w3dc__cand_spokes(c->cand, c->tris, r->focus, c->spokes, r->nspokes, c->cand_mode);
}

/* Step i of the coordinates of the focus vertex (struct w3dc__conn), with
 * their coder ac; an error ends the steps, and the array keeps it.  The
 * focus's record is final: its candidates come from the triangles of
 * earlier foci (those on an edge (x, y), x < y < focus, and its neighbours
 * x < focus), and the count in it is read (build_visited). */
static inline void coord_step(struct rec *r, struct w3dc__ac_dec *ac, uint32_t i)
{
    struct w3dc__array *a = r->c->coords;
    if (!a->failed && (i > 0 || w3dc__array_begin(a, ac, r->focus) == 0))
        w3dc__array_value(a, ac, r->focus, i);
}

/* The reconstruction loop of §6.2 over the opened blocks, for the foci
 * from r->focus to end (the next call goes on from there; see
 * W3DC__VERTICES_PER_CALL): flattened, so that each symbol reader and fan
 * step is inlined into it. */
W3DC__HOT __attribute__((flatten, noinline)) static int
reconstruct(struct rec *r, uint32_t end, struct syms *numfans, struct syms *degrees,
            struct syms *configs)
{
    struct w3dc__conn *c = r->c;
    uint32_t *valence = c->visited + c->visited_cap;
    struct w3dc__ac_dec ac = c->coords->ac;  /* the coordinates' coder */
    int rc;
    for (; r->focus < end; r->focus++) {
        uint32_t conquered, before = r->ntri;
        int64_t nf = 0;
        if (r->focus == r->next)
            make_vertex(r);  /* the ring has room for one: it holds none */
        if ((rc = build_visited(r, valence, &conquered)) != 0 ||
            (rc = syms_next(numfans, SYM_ESCAPE, &nf, r->err)) != 0)
            return rc;
        coord_step(r, &ac, 0);
        if (nf < 0 || nf > (int64_t)c->ntri)
            return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "fan count");
        for (int64_t k = 0; k < nf; k++) {
            int64_t deg = 0, config = 0;
            if ((rc = syms_next(degrees, SYM_ESCAPE, &deg, r->err)) != 0 ||
                (rc = syms_next(configs, SYM_PLAIN, &config, r->err)) != 0)
                return rc;
            deg += 2 - (int64_t)conquered;
            if (config < 0 || config > 9)
                return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "fan configuration");
            if (deg < 2 || deg > (int64_t)c->ntri + 1)
                return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "fan degree");
            if ((rc = front_room(r, (uint32_t)deg)) != 0 ||
                (rc = decode_fan(r, (uint32_t)deg, (uint32_t)config)) != 0)
                return rc;
            if (conquered + (r->ntri - before) > c->maxv2t)
                return rec_error(r, W3DC_SC3DMC_BAD_CONNECTIVITY, "more triangles than maxV2T");
        }
        coord_step(r, &ac, 1);
        if (c->cand_mode != W3DC_SC3DMC_PRED_NONE)
            gather_candidates(r, before);
        coord_step(r, &ac, 2);
    }
    c->coords->ac = ac;
    return 0;
}

int w3dc__conn_decode(struct w3dc__conn *c, struct w3dc__in *in, const uint8_t *base,
                      struct w3dc_sc3dmc_error *err)
{
    struct syms numfans, degrees, configs, ops, ind;
    struct rec r = {c, &ops, &ind, 0, 0, 0, c->visited, 0, 0, {0}, err, (size_t)(in->p - base)};
    int rc;

    syms_setup(&numfans, "numTFANs", SYM_ESCAPE, M_NUMFANS, &c->models[0]);
    syms_setup(&degrees, "degrees", SYM_ESCAPE, M_DEGREES, &c->models[1]);
    syms_setup(&configs, "configs", SYM_PLAIN, 0, &c->models[2]);
    syms_setup(&ops, "operations", SYM_BIT, 0, NULL);
    syms_setup(&ind, "indices", SYM_ESCAPE, M_INDICES, &c->models[3]);
    ind.is_signed = 1;
    if ((rc = syms_open(&numfans, in, base, err)) || (rc = syms_open(&degrees, in, base, err)) ||
        (rc = syms_open(&configs, in, base, err)) || (rc = syms_open(&ops, in, base, err)) ||
        (rc = syms_open(&ind, in, base, err)))
        return rc;
    c->order_block = in->p;
    if (c->order_coded) {
        /* Applied after the attribute arrays (w3dc__conn_order); skip it. */
        struct syms order;
        syms_setup(&order, "triangle order", SYM_ESCAPE, M_ORDER, &c->models[4]);
        if ((rc = syms_open(&order, in, base, err)) != 0)
            return rc;
    }
    /* A coordinate array that does not open gets no records; its error is
     * returned if the connectivity has none (w3dc__array_close). */
    c->cand_mode = w3dc__array_open(c->coords, in) == 0 ? c->coords->cmode
                                                        : W3DC_SC3DMC_PRED_NONE;
    rc = front_init(&r);
    while (!rc && r.focus < c->ncoord) {
        uint32_t left = c->ncoord - r.focus;
        uint32_t end = left < W3DC__VERTICES_PER_CALL ? c->ncoord
                                                      : r.focus + W3DC__VERTICES_PER_CALL;
        rc = reconstruct(&r, end, &numfans, &degrees, &configs);
    }
    front_free(&r);
    if (rc)
        return rc;
    if (r.ntri != c->ntri || r.next != c->ncoord)
        return w3dc__fail(err, W3DC_SC3DMC_BAD_CONNECTIVITY, r.offset, 0,
                          "connectivity builds %u vertices and %u triangles, header says %u and %u",
                          (unsigned)r.next, (unsigned)r.ntri, (unsigned)c->ncoord,
                          (unsigned)c->ntri);
    if ((rc = syms_close(&numfans, err)) || (rc = syms_close(&degrees, err)) ||
        (rc = syms_close(&configs, err)) || (rc = syms_close(&ops, err)) ||
        (rc = syms_close(&ind, err)))
        return rc;
    return 0;
}

void w3dc__conn_v2t(struct w3dc__conn *c)
{
    c->v2t.tris = c->tris;
    c->v2t.ntri = c->ntri;
    for (uint32_t v = 0; v < c->ncoord; v++)
        c->v2t.head[v] = W3DC__NONE;
    for (uint32_t t = 0; t < c->ntri; t++)
        w3dc__v2t_add(&c->v2t, t);
}

int w3dc__conn_order(struct w3dc__conn *c, const uint8_t *base, const uint8_t *end,
                     uint32_t *tmp, struct w3dc_sc3dmc_error *err)
{
    struct syms order;
    struct w3dc__in in = {c->order_block, end, c->ascii};
    uint32_t *dest = tmp, *done = tmp + c->ntri, *tris = c->tris;
    int64_t prev = 0;
    int rc;
    syms_setup(&order, "triangle order", SYM_ESCAPE, M_ORDER, &c->models[4]);
    if ((rc = syms_open(&order, &in, base, err)) != 0)
        return rc;
    memset(done, 0, (size_t)c->ntri * sizeof *done);  /* here: positions taken */
    for (uint32_t i = 0; i < c->ntri; i++) {
        int64_t u = 0, t;
        if ((rc = syms_next(&order, SYM_ESCAPE, &u, err)) != 0)
            return rc;
        if (u < 0)
            return block_error(err, W3DC_SC3DMC_BAD_VALUE, &order, "negative entry");
        t = w3dc__unzz((uint64_t)u) + prev;
        if (t < 0 || t >= (int64_t)c->ntri || done[t])
            return block_error(err, W3DC_SC3DMC_INDEX_OUT_OF_RANGE, &order,
                               "not a permutation of the triangles");
        done[t] = 1;
        dest[i] = (uint32_t)t;
        prev = t + 1;
    }
    if ((rc = syms_close(&order, err)) != 0)
        return rc;
    /* Triangle i goes to dest[i]: follow each cycle of the permutation. */
    memset(done, 0, (size_t)c->ntri * sizeof *done);
    for (uint32_t start = 0; start < c->ntri; start++) {
        uint32_t cur[3], j = start;
        if (done[start])
            continue;
        memcpy(cur, tris + 3 * (size_t)start, sizeof cur);
        do {
            uint32_t d = dest[j], next[3];
            memcpy(next, tris + 3 * (size_t)d, sizeof next);
            memcpy(tris + 3 * (size_t)d, cur, sizeof cur);
            memcpy(cur, next, sizeof cur);
            done[j] = 1;
            j = d;
        } while (j != start);
    }
    return 0;
}

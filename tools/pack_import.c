/* w3dc pack, step 1: an assimp scene -> struct w3dc_pack_scene (pack.h).
 *
 * The seed's content limits (web3dcoding-seed.txt, "Content Preparation")
 * decide the shape of the result:
 *  - one skeleton and one bone-animated shape: every skinned mesh is merged
 *    into it, and every rigid mesh below a moving skeleton node too, weighted
 *    1 to that node ("merging that mesh with the animated one, and weighting
 *    it accordingly");
 *  - the other meshes become static shapes, one per node, placed by the
 *    node's transform; nodes with the same meshes share one stream;
 *  - a shape's meshes are grouped into one sub-mesh per material; sub-meshes
 *    never share vertices (assimp keeps each mesh's vertices apart);
 *  - at most 4 weights per vertex: the 4 largest, renormalised;
 *  - node animation outside the skins (a prop's own motion, the wheels of a
 *    static model) goes the same way: an animated node with a rigid mesh
 *    below it becomes a bone, and its meshes are merged and weighted 1 to it;
 *  - what the package cannot carry (morph targets, cameras, lights, points
 *    and lines, animation of nodes that move no mesh) is counted and left out.
 *
 * The skeleton is the smallest subtree holding every joint and every animated
 * node that moves a rigid mesh: from their lowest common ancestor (raised to
 * the highest animated ancestor, so no motion is lost) down to each of them.
 * The static transform above it is folded into the root bone.  The initial pose is the bind pose: a joint's
 * global initial matrix is the inverse of its offset (inverse bind) matrix,
 * so the mesh keeps its source coordinates and K = G(t) * offset exactly as
 * assimp defines skinning.  Other skeleton nodes take their rest transform.
 * A model without skins whose animation moves meshes (the milk truck's
 * wheels) gets a skeleton this way too. */
#include "pack.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <zlib.h>

#define MAX_NODES (1u << 20)
#define MAX_CLIP_SECONDS 3600.0
/* Samples (frames x bones) of one clip: 320 MB here, twice that for the BBA
 * encoder's input, before a long clip makes the machine swap. */
#define MAX_CLIP_SAMPLES (1u << 23)
#define FALLBACK_FPS 30   /* a clip with no key rate (a single pose) */
/* Inflated bytes of a gzip-compressed model (the Stanford dragon's PLY is
 * 30 MB), so that a gzip bomb stops here. */
#define MAX_INFLATED ((size_t)1 << 30)
/* Weight sums off by more than half a 12-bit step (SC3DMC.md §11, the
 * literal layout's weights) are counted as renormalised. */
#define WEIGHT_SUM_TOLERANCE (0.5 / 4095.0)

#define UNREAD (-2)  /* importer.material_texture: not looked at yet */

struct node {
    const struct aiNode *ai;
    int parent;
    struct aiMatrix4x4 global;   /* rest pose, scene space */
    struct aiMatrix4x4 initial;  /* skeleton nodes: global initial pose */
    int joint;                   /* an offset matrix was found */
    int animated;                /* a channel of any clip moves it */
    int rigid_below;             /* it or a descendant holds a rigid mesh */
    int bone;                    /* index in scene->bones, -1 */
    int depth;
};

struct importer {
    const struct w3dc_pack_options *opt;
    struct w3dc_pack_log *log;
    const struct aiScene *ai;
    struct w3dc_pack_scene *scene;
    char *dir;                    /* the model's folder, for textures */
    struct node *nodes;
    uint32_t nnodes;
    int root;                     /* skeleton root node, -1 */
    int *skin_merged;             /* per skinned aiMesh: in the animated shape */
    int *material_texture;        /* per aiMaterial: texture index, -1, UNREAD */
    uint32_t *shape_node;         /* per static shape: its node */
};

void *w3dc_pack_calloc(size_t n, size_t size)
{
    if (n == 0 || size == 0)
        return calloc(1, 1);
    if (n > SIZE_MAX / size)
        return NULL;
    return calloc(n, size);
}

char *w3dc_pack_strdup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d)
        memcpy(d, s, n);
    return d;
}

static struct aiMatrix4x4 mat_mul(const struct aiMatrix4x4 *a, const struct aiMatrix4x4 *b)
{
    struct aiMatrix4x4 r = *a;
    aiMultiplyMatrix4(&r, b);  /* r = r * b */
    return r;
}

static struct aiMatrix4x4 mat_inverse(const struct aiMatrix4x4 *a)
{
    struct aiMatrix4x4 r = *a;
    aiMatrix4Inverse(&r);
    return r;
}

static struct w3dc_pack_trs trs_from_matrix(const struct aiMatrix4x4 *m)
{
    struct aiVector3D s, t;
    struct aiQuaternion q;
    struct w3dc_pack_trs r;
    aiDecomposeMatrix(m, &s, &q, &t);
    aiQuaternionNormalize(&q);
    r = (struct w3dc_pack_trs){{t.x, t.y, t.z}, {q.x, q.y, q.z, q.w}, {s.x, s.y, s.z}};
    return r;
}

static struct aiMatrix4x4 matrix_from_trs(const struct w3dc_pack_trs *x)
{
    struct aiMatrix4x4 m;
    struct aiVector3D s = {x->s[0], x->s[1], x->s[2]}, t = {x->t[0], x->t[1], x->t[2]};
    struct aiQuaternion q = {x->r[3], x->r[0], x->r[1], x->r[2]};
    aiMatrix4FromScalingQuaternionPosition(&m, &s, &q, &t);
    return m;
}

/* assimp matrices are row-major; the package's are column-major. */
static void matrix_store(const struct aiMatrix4x4 *m, float out[16])
{
    const float *a = &m->a1;
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++)
            out[4 * c + r] = a[4 * r + c];
}

static int node_find(const struct importer *im, const struct aiString *name)
{
    for (uint32_t i = 0; i < im->nnodes; i++)
        if (strcmp(im->nodes[i].ai->mName.data, name->data) == 0)
            return (int)i;
    return -1;
}

/* The node table in breadth-first order (parents before children), without
 * recursion: a hostile file may nest deeply. */
static int collect_nodes(struct importer *im)
{
    uint32_t n = 1;
    if (!im->ai->mRootNode) {
        w3dc_pack_error(im->log, "%s: the scene has no nodes", im->opt->input);
        return -1;
    }
    size_t cap = 1024;
    im->nodes = w3dc_pack_calloc(cap, sizeof *im->nodes);
    if (!im->nodes)
        goto no_memory;
    im->nodes[0] = (struct node){.ai = im->ai->mRootNode, .parent = -1,
                                 .global = im->ai->mRootNode->mTransformation, .bone = -1};
    for (uint32_t i = 0; i < n; i++) {
        const struct aiNode *p = im->nodes[i].ai;
        for (unsigned c = 0; c < p->mNumChildren; c++) {
            if (n == MAX_NODES) {
                w3dc_pack_error(im->log, "%s: more than %u nodes", im->opt->input, MAX_NODES);
                return -1;
            }
            if (n == cap) {
                struct node *grown = realloc(im->nodes, 2 * cap * sizeof *grown);
                if (!grown)
                    goto no_memory;
                im->nodes = grown;
                cap *= 2;
            }
            const struct aiNode *ch = p->mChildren[c];
            im->nodes[n] = (struct node){.ai = ch, .parent = (int)i,
                                         .global = mat_mul(&im->nodes[i].global, &ch->mTransformation),
                                         .bone = -1, .depth = im->nodes[i].depth + 1};
            n++;
        }
    }
    im->nnodes = n;
    return 0;
no_memory:
    w3dc_pack_error(im->log, "out of memory");
    return -1;
}

/* After aiProcess_SortByPType a mesh holds one primitive type (FBX meshes
 * also carry the NGON encoding flag). */
static int mesh_usable(const struct aiMesh *m)
{
    unsigned other = aiPrimitiveType_POINT | aiPrimitiveType_LINE | aiPrimitiveType_POLYGON;
    return (m->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) && !(m->mPrimitiveTypes & other) &&
           m->mNumFaces > 0 && m->mNumVertices > 0;
}

static int common_ancestor(const struct importer *im, int a, int b)
{
    if (b < 0)
        return a;
    while (a != b) {
        if (im->nodes[a].depth >= im->nodes[b].depth)
            a = im->nodes[a].parent;
        else
            b = im->nodes[b].parent;
    }
    return a;
}

/* A node the skeleton must hold: a joint of a skin, or (with `rigid`) an
 * animated node that moves a rigid mesh (its own or a descendant's). */
static int needs_bone(const struct node *nd, int rigid)
{
    return nd->joint || (rigid && nd->animated && nd->rigid_below);
}

/* Marks the path from node n up to the skeleton root as skeleton nodes
 * (bone = 0 for "in the skeleton", numbered later). */
static void mark_path(struct importer *im, int n)
{
    for (int a = n; a >= 0 && im->nodes[a].bone < 0; a = im->nodes[a].parent) {
        im->nodes[a].bone = 0;
        if (a == im->root)
            break;
    }
}

/* Chooses the skeleton: its root (im->root, -1 for none) and its nodes
 * (bone = 0), the skins' joints and, with `rigid`, the animated nodes that
 * move a rigid mesh.  Returns how many nodes it holds. */
static uint32_t mark_skeleton(struct importer *im, int rigid)
{
    int root = -1;
    uint32_t n = 0;
    im->scene->stats.animated_nodes = 0;
    for (uint32_t i = 0; i < im->nnodes; i++) {
        im->nodes[i].bone = -1;
        if (needs_bone(&im->nodes[i], rigid))
            root = common_ancestor(im, (int)i, root);
    }
    im->root = -1;
    if (root < 0)
        return 0;
    for (int a = im->nodes[root].parent; a >= 0; a = im->nodes[a].parent)
        if (im->nodes[a].animated)
            root = a;
    im->root = root;
    /* The skins' joints first, so that the count below is of the animated
     * nodes that only their rigid meshes bring in. */
    for (uint32_t i = 0; i < im->nnodes; i++)
        if (im->nodes[i].joint)
            mark_path(im, (int)i);
    for (uint32_t i = 0; i < im->nnodes; i++)
        if (needs_bone(&im->nodes[i], rigid) && im->nodes[i].bone < 0) {
            im->scene->stats.animated_nodes++;
            mark_path(im, (int)i);
        }
    for (uint32_t i = 0; i < im->nnodes; i++)
        n += im->nodes[i].bone >= 0;
    return n;
}

/* Marks joints, animated nodes and the nodes above rigid meshes, finds the
 * skeleton root, orders the skeleton's nodes as bones (parents first) and
 * computes the initial pose. */
static int build_skeleton(struct importer *im)
{
    const struct aiScene *ai = im->ai;
    for (unsigned i = 0; i < ai->mNumMeshes; i++) {
        const struct aiMesh *m = ai->mMeshes[i];
        if (!mesh_usable(m) || m->mNumBones == 0)
            continue;
        for (unsigned b = 0; b < m->mNumBones; b++) {
            int n = node_find(im, &m->mBones[b]->mName);
            if (n < 0) {
                w3dc_pack_error(im->log, "%s: bone '%s' of mesh '%s' names no node",
                                im->opt->input, m->mBones[b]->mName.data, m->mName.data);
                return -1;
            }
            if (!im->nodes[n].joint) {
                im->nodes[n].joint = 1;
                im->nodes[n].initial = mat_inverse(&m->mBones[b]->mOffsetMatrix);
            }
        }
    }
    for (unsigned k = 0; k < ai->mNumAnimations; k++)
        for (unsigned c = 0; c < ai->mAnimations[k]->mNumChannels; c++) {
            int n = node_find(im, &ai->mAnimations[k]->mChannels[c]->mNodeName);
            if (n >= 0)
                im->nodes[n].animated = 1;
        }
    /* A skinned mesh ignores its node (glTF 2.0 §3.7.3.1); a rigid one
     * moves with every ancestor.  Children follow their parents in the
     * table, so one pass from the end reaches every ancestor. */
    for (uint32_t i = 0; i < im->nnodes; i++) {
        const struct aiNode *an = im->nodes[i].ai;
        for (unsigned k = 0; k < an->mNumMeshes; k++) {
            unsigned mi = an->mMeshes[k];
            if (mi < ai->mNumMeshes && mesh_usable(ai->mMeshes[mi]) && ai->mMeshes[mi]->mNumBones == 0)
                im->nodes[i].rigid_below = 1;
        }
    }
    for (uint32_t i = im->nnodes; i-- > 1;)
        if (im->nodes[i].rigid_below)
            im->nodes[im->nodes[i].parent].rigid_below = 1;
    uint32_t nbones = mark_skeleton(im, 1);
    if (nbones > W3DC_PACK_MAX_BONES) {
        /* The seed's limit: rather the skins without the moving rigid
         * parts than no package. */
        uint32_t moving = im->scene->stats.animated_nodes, skins = mark_skeleton(im, 0);
        if (skins <= W3DC_PACK_MAX_BONES) {
            im->scene->stats.animated_nodes_cut = moving;
            nbones = skins;
        }
    }
    if (nbones > W3DC_PACK_MAX_BONES) {
        w3dc_pack_error(im->log, "%s: %u bones, more than the %u an ANM skeleton holds",
                        im->opt->input, nbones, W3DC_PACK_MAX_BONES);
        return -1;
    }
    if (im->root < 0)
        return 0;
    struct w3dc_pack_scene *sc = im->scene;
    sc->bones = w3dc_pack_calloc(nbones, sizeof *sc->bones);
    if (!sc->bones) {
        w3dc_pack_error(im->log, "out of memory");
        return -1;
    }
    for (uint32_t i = 0; i < im->nnodes; i++) {
        struct node *nd = &im->nodes[i];
        if (nd->bone < 0)
            continue;
        struct w3dc_pack_bone *b = &sc->bones[sc->nbones];
        nd->bone = (int)sc->nbones++;
        b->name = w3dc_pack_strdup(nd->ai->mName.data);
        if (!b->name) {
            w3dc_pack_error(im->log, "out of memory");
            return -1;
        }
        if ((int)i == im->root) {
            b->parent = -1;
            if (!nd->joint)
                nd->initial = nd->global;
            b->initial = trs_from_matrix(&nd->initial);
        } else {
            const struct node *p = &im->nodes[nd->parent];
            b->parent = p->bone;
            if (!nd->joint)
                nd->initial = mat_mul(&p->initial, &nd->ai->mTransformation);
            struct aiMatrix4x4 inv = mat_inverse(&p->initial);
            struct aiMatrix4x4 local = mat_mul(&inv, &nd->initial);
            b->initial = trs_from_matrix(&local);
        }
    }
    return 0;
}

/* The skeleton node a rigid mesh on node n moves with, or -1 when n is not
 * below a moving part of the skeleton: a bone moves when it, or a bone
 * above it, is a joint or animated. */
static int rigid_parent(const struct importer *im, int n)
{
    int a = n;
    while (a >= 0 && im->nodes[a].bone < 0)
        a = im->nodes[a].parent;
    for (int b = a; b >= 0 && im->nodes[b].bone >= 0; b = im->nodes[b].parent)
        if (im->nodes[b].joint || im->nodes[b].animated)
            return a;
    return -1;
}

/* ---- materials ---- */

static float clamp01(float v)
{
    return v < 0 ? 0 : v > 1 ? 1 : v;
}

/* The material's one texture: *texture = its index in scene->textures, or
 * -1 for none.  Returns -1 when the texture cannot be used (reported). */
static int material_texture(struct importer *im, unsigned index, int *texture)
{
    const struct aiMaterial *mat = im->ai->mMaterials[index];
    struct aiString path, other;
    enum aiTextureType type = aiTextureType_DIFFUSE;
    *texture = im->material_texture[index];
    if (*texture != UNREAD)
        return 0;
    *texture = im->material_texture[index] = -1;
    if (aiGetMaterialTextureCount(mat, type) == 0)
        type = aiTextureType_BASE_COLOR;
    if (aiGetMaterialTextureCount(mat, type) == 0 ||
        aiGetMaterialTexture(mat, type, 0, &path, NULL, NULL, NULL, NULL, NULL, NULL) != aiReturn_SUCCESS)
        return 0;
    /* One layer of texture per mesh (seed): count the others. */
    for (int t = aiTextureType_NONE + 1; t <= AI_TEXTURE_TYPE_MAX; t++)
        for (unsigned k = 0; k < aiGetMaterialTextureCount(mat, (enum aiTextureType)t); k++)
            if (aiGetMaterialTexture(mat, (enum aiTextureType)t, k, &other, NULL, NULL, NULL, NULL,
                                     NULL, NULL) == aiReturn_SUCCESS &&
                strcmp(other.data, path.data) != 0)
                im->scene->stats.extra_texture_layers++;

    struct w3dc_pack_embedded emb = {0};
    const struct aiTexture *tex = NULL;
    if (path.data[0] == '*') {
        char *end;
        unsigned long k = strtoul(path.data + 1, &end, 10);
        if (*end == 0 && k < im->ai->mNumTextures)
            tex = im->ai->mTextures[k];
    } else {
        const char *base = strrchr(path.data, '/');
        base = base ? base + 1 : path.data;
        for (unsigned k = 0; !tex && k < im->ai->mNumTextures; k++) {
            const char *f = im->ai->mTextures[k]->mFilename.data;
            const char *fb = strrchr(f, '/');
            if (f[0] && strcmp(fb ? fb + 1 : f, base) == 0)
                tex = im->ai->mTextures[k];
        }
    }
    if (tex) {
        emb.data = (const unsigned char *)tex->pcData;
        emb.size = tex->mHeight == 0 ? tex->mWidth : 0;
        emb.width = tex->mHeight == 0 ? 0 : (int)tex->mWidth;
        emb.height = (int)tex->mHeight;
        emb.hint = tex->mFilename.data[0] ? tex->mFilename.data : tex->achFormatHint;
    }
    *texture = w3dc_pack_texture_add(im->scene, im->dir, path.data, tex ? &emb : NULL, im->log);
    im->material_texture[index] = *texture;
    return *texture < 0 ? -1 : 0;
}

/* True for the material assimp makes up for a PLY file without one: an
 * unnamed white diffuse, specular and ambient, meant to be multiplied by
 * a scene's ambient light.  As a package material (ambientIntensity 1,
 * specular 1) it would wash the model out. */
static int ply_placeholder(const struct importer *im, const struct aiMaterial *mat)
{
    const char *in = im->opt->input;
    size_t n = strlen(in);
    struct aiString name;
    int ply = (n >= 4 && strcasecmp(in + n - 4, ".ply") == 0) ||
              (n >= 7 && strcasecmp(in + n - 7, ".ply.gz") == 0);
    return ply && (aiGetMaterialString(mat, AI_MATKEY_NAME, &name) != aiReturn_SUCCESS || !name.length);
}

static int material_read(struct importer *im, unsigned index, struct w3dc_pack_material *out)
{
    const struct aiMaterial *mat = im->ai->mMaterials[index];
    struct aiColor4D c;
    float f;
    /* VRML97 §6.27's default material. */
    *out = (struct w3dc_pack_material){{0.8f, 0.8f, 0.8f}, {0}, {0}, 0.2f, 0.2f, 0, -1};
    if (ply_placeholder(im, mat))
        return material_texture(im, index, &out->texture);
    if (aiGetMaterialColor(mat, AI_MATKEY_COLOR_DIFFUSE, &c) == aiReturn_SUCCESS)
        out->diffuse[0] = clamp01(c.r), out->diffuse[1] = clamp01(c.g), out->diffuse[2] = clamp01(c.b);
    if (aiGetMaterialColor(mat, AI_MATKEY_COLOR_EMISSIVE, &c) == aiReturn_SUCCESS)
        out->emissive[0] = clamp01(c.r), out->emissive[1] = clamp01(c.g), out->emissive[2] = clamp01(c.b);
    if (aiGetMaterialColor(mat, AI_MATKEY_COLOR_SPECULAR, &c) == aiReturn_SUCCESS)
        out->specular[0] = clamp01(c.r), out->specular[1] = clamp01(c.g), out->specular[2] = clamp01(c.b);
    /* VRML97 §6.27: ambientIntensity is a scalar, the ambient colour's mean;
     * shininess is the Phong exponent / 128. */
    if (aiGetMaterialColor(mat, AI_MATKEY_COLOR_AMBIENT, &c) == aiReturn_SUCCESS)
        out->ambient = clamp01((c.r + c.g + c.b) / 3);
    if (aiGetMaterialFloatArray(mat, AI_MATKEY_SHININESS, &f, NULL) == aiReturn_SUCCESS)
        out->shininess = clamp01(f / 128);
    if (aiGetMaterialFloatArray(mat, AI_MATKEY_OPACITY, &f, NULL) == aiReturn_SUCCESS)
        out->transparency = clamp01(1 - f);
    return material_texture(im, index, &out->texture);
}

/* ---- shapes ---- */

/* A mesh placed into a shape: the matrix taking its vertices into the
 * shape's space, and the bone it is rigidly weighted to (-1: skinned by its
 * own bones, or static). */
struct part {
    const struct aiMesh *mesh;
    struct aiMatrix4x4 to_shape;
    int identity;
    int rigid_bone;
};

struct influence {
    uint32_t bone;
    float weight;
};

static int influence_cmp(const void *pa, const void *pb)
{
    const struct influence *a = pa, *b = pb;
    if (a->weight != b->weight)
        return a->weight < b->weight ? 1 : -1;
    return a->bone < b->bone ? -1 : a->bone > b->bone;
}

/* The 4 largest weights of each vertex of a skinned mesh, renormalised. */
static int skin_weights(struct importer *im, const struct aiMesh *m, uint16_t *joints, float *weights)
{
    struct w3dc_pack_stats *st = &im->scene->stats;
    uint32_t nv = m->mNumVertices;
    uint32_t *count = w3dc_pack_calloc((size_t)nv + 1, sizeof *count);
    size_t total = 0;
    struct influence *inf = NULL;
    int rc = -1;
    if (!count)
        goto no_memory;
    for (unsigned b = 0; b < m->mNumBones; b++)
        for (unsigned k = 0; k < m->mBones[b]->mNumWeights; k++) {
            const struct aiVertexWeight *w = &m->mBones[b]->mWeights[k];
            if (w->mVertexId >= nv) {
                w3dc_pack_error(im->log, "%s: mesh '%s': bone weight for vertex %u of %u",
                                im->opt->input, m->mName.data, w->mVertexId, nv);
                goto out;
            }
            if (w->mWeight > 0) {
                count[w->mVertexId + 1]++;
                total++;
            }
        }
    for (uint32_t v = 0; v < nv; v++)
        count[v + 1] += count[v];
    inf = w3dc_pack_calloc(total, sizeof *inf);
    uint32_t *fill = w3dc_pack_calloc(nv, sizeof *fill);
    if (!inf || !fill) {
        free(fill);
        goto no_memory;
    }
    for (unsigned b = 0; b < m->mNumBones; b++) {
        int n = node_find(im, &m->mBones[b]->mName);
        for (unsigned k = 0; k < m->mBones[b]->mNumWeights; k++) {
            const struct aiVertexWeight *w = &m->mBones[b]->mWeights[k];
            if (w->mWeight > 0)
                inf[count[w->mVertexId] + fill[w->mVertexId]++] =
                    (struct influence){(uint32_t)im->nodes[n].bone, w->mWeight};
        }
    }
    free(fill);
    for (uint32_t v = 0; v < nv; v++) {
        struct influence *vi = inf + count[v];
        uint32_t n = count[v + 1] - count[v], kept = 0;
        double sum = 0, all = 0;
        qsort(vi, n, sizeof *vi, influence_cmp);
        /* The same bone twice (some FBX files): add the weights up. */
        for (uint32_t i = 0; i < n; i++) {
            all += vi[i].weight;
            uint32_t j = 0;
            while (j < kept && vi[j].bone != vi[i].bone)
                j++;
            if (j < kept)
                vi[j].weight += vi[i].weight;
            else
                vi[kept++] = vi[i];
        }
        qsort(vi, kept, sizeof *vi, influence_cmp);  /* sums may reorder */
        if (kept > W3DC_PACK_MAX_WEIGHTS) {
            st->weights_cut++;
            kept = W3DC_PACK_MAX_WEIGHTS;
        } else if (n > 0 && fabs(all - 1) > WEIGHT_SUM_TOLERANCE) {
            st->weights_renormalised++;
        }
        for (uint32_t i = 0; i < kept; i++)
            sum += vi[i].weight;
        for (uint32_t i = 0; i < W3DC_PACK_MAX_WEIGHTS; i++) {
            joints[4 * v + i] = i < kept ? (uint16_t)vi[i].bone : 0;
            weights[4 * v + i] = i < kept ? (float)(vi[i].weight / sum) : 0;
        }
        if (kept == 0) {
            /* No influence: follow the skeleton root, as the mesh would
             * if it were not skinned. */
            st->unweighted++;
            weights[4 * v] = 1;
        }
    }
    rc = 0;
    goto out;
no_memory:
    w3dc_pack_error(im->log, "out of memory");
out:
    free(inf);
    free(count);
    return rc;
}

static void transform_normal(const struct aiMatrix3x3 *nm, struct aiVector3D *n)
{
    aiTransformVecByMatrix3(n, nm);
    float l = sqrtf(n->x * n->x + n->y * n->y + n->z * n->z);
    if (l > 0)
        n->x /= l, n->y /= l, n->z /= l;
}

/* The vertices of part into sh from vertex v0 on, in the shape's frame and
 * in its sub-mesh s (a rigid part's bone as their one joint when skinned). */
static void copy_vertices(struct w3dc_pack_shape *sh, const struct part *part, uint32_t s,
                          uint32_t v0, int skinned)
{
    const struct aiMesh *m = part->mesh;
    struct aiMatrix4x4 inv = mat_inverse(&part->to_shape);
    struct aiMatrix3x3 nm;
    aiMatrix3FromMatrix4(&nm, &inv);
    aiTransposeMatrix3(&nm);
    for (uint32_t v = 0; v < m->mNumVertices; v++) {
        struct aiVector3D pos = m->mVertices[v];
        struct aiVector3D n = m->mNormals ? m->mNormals[v] : (struct aiVector3D){0, 0, 1};
        if (!part->identity) {
            aiTransformVecByMatrix4(&pos, &part->to_shape);
            transform_normal(&nm, &n);
        }
        memcpy(sh->positions + 3 * (size_t)(v0 + v), &pos, 3 * sizeof(float));
        memcpy(sh->normals + 3 * (size_t)(v0 + v), &n, 3 * sizeof(float));
        if (sh->texcoords && m->mTextureCoords[0]) {
            sh->texcoords[2 * (size_t)(v0 + v)] = m->mTextureCoords[0][v].x;
            sh->texcoords[2 * (size_t)(v0 + v) + 1] = m->mTextureCoords[0][v].y;
        }
        sh->submesh[v0 + v] = s;
        if (skinned && part->rigid_bone >= 0) {
            sh->joints[4 * (size_t)(v0 + v)] = (uint16_t)part->rigid_bone;
            sh->weights[4 * (size_t)(v0 + v)] = 1;
        }
    }
}

/* Builds a shape from its parts: vertices concatenated (so sub-meshes never
 * share one), one sub-mesh per distinct material in order of appearance. */
static int shape_build(struct importer *im, struct w3dc_pack_shape *sh, const struct part *parts,
                       uint32_t nparts, int skinned)
{
    uint64_t nv = 0, nt = 0;
    unsigned *mat_of = NULL;
    int has_uv = 0, rc = -1;
    for (uint32_t p = 0; p < nparts; p++) {
        nv += parts[p].mesh->mNumVertices;
        nt += parts[p].mesh->mNumFaces;
        has_uv |= parts[p].mesh->mTextureCoords[0] != NULL;
    }
    if (nv > UINT32_MAX / 4 || nt > UINT32_MAX / 4) {
        w3dc_pack_error(im->log, "%s: shape '%s' is too large (%llu vertices, %llu triangles)",
                        im->opt->input, sh->name, (unsigned long long)nv, (unsigned long long)nt);
        return -1;
    }
    sh->instance = -1;
    sh->positions = w3dc_pack_calloc(nv, 3 * sizeof(float));
    sh->normals = w3dc_pack_calloc(nv, 3 * sizeof(float));
    sh->texcoords = has_uv ? w3dc_pack_calloc(nv, 2 * sizeof(float)) : NULL;
    sh->submesh = w3dc_pack_calloc(nv, sizeof(uint32_t));
    sh->triangles = w3dc_pack_calloc(nt, 3 * sizeof(uint32_t));
    sh->materials = w3dc_pack_calloc(nparts, sizeof *sh->materials);
    mat_of = w3dc_pack_calloc(nparts, sizeof *mat_of);
    if (skinned) {
        sh->joints = w3dc_pack_calloc(nv, 4 * sizeof(uint16_t));
        sh->weights = w3dc_pack_calloc(nv, 4 * sizeof(float));
    }
    if (!sh->positions || !sh->normals || (has_uv && !sh->texcoords) || !sh->submesh ||
        !sh->triangles || !sh->materials || !mat_of || (skinned && (!sh->joints || !sh->weights))) {
        w3dc_pack_error(im->log, "out of memory");
        goto out;
    }
    uint32_t v0 = 0, t0 = 0;
    for (uint32_t p = 0; p < nparts; p++) {
        const struct aiMesh *m = parts[p].mesh;
        uint32_t s = 0;
        while (s < sh->nsubmeshes && mat_of[s] != m->mMaterialIndex)
            s++;
        if (s == sh->nsubmeshes) {
            mat_of[s] = m->mMaterialIndex;
            sh->nsubmeshes++;
            if (m->mMaterialIndex >= im->ai->mNumMaterials) {
                sh->materials[s] = (struct w3dc_pack_material){
                    {0.8f, 0.8f, 0.8f}, {0}, {0}, 0.2f, 0.2f, 0, -1};
            } else if (material_read(im, m->mMaterialIndex, &sh->materials[s]) < 0) {
                goto out;
            }
        }
        if (sh->materials[s].texture >= 0 && !m->mTextureCoords[0])
            im->scene->stats.untextured_uvs++;
        copy_vertices(sh, &parts[p], s, v0, skinned);
        if (skinned && parts[p].rigid_bone < 0 &&
            skin_weights(im, m, sh->joints + 4 * (size_t)v0, sh->weights + 4 * (size_t)v0) < 0)
            goto out;
        for (uint32_t f = 0; f < m->mNumFaces; f++) {
            const struct aiFace *face = &m->mFaces[f];
            if (face->mNumIndices != 3)
                continue;
            for (int k = 0; k < 3; k++) {
                if (face->mIndices[k] >= m->mNumVertices) {
                    w3dc_pack_error(im->log, "%s: mesh '%s': face %u indexes vertex %u of %u",
                                    im->opt->input, m->mName.data, f, face->mIndices[k],
                                    m->mNumVertices);
                    goto out;
                }
                sh->triangles[3 * (size_t)t0 + k] = v0 + face->mIndices[k];
            }
            t0++;
        }
        v0 += m->mNumVertices;
    }
    sh->nvertices = v0;
    sh->ntriangles = t0;
    rc = 0;
out:
    free(mat_of);
    return rc;
}

static struct w3dc_pack_shape *shape_add(struct importer *im, const char *name)
{
    struct w3dc_pack_scene *sc = im->scene;
    struct w3dc_pack_shape *sh = &sc->shapes[sc->nshapes];
    memset(sh, 0, sizeof *sh);
    sh->instance = -1;
    sh->name = w3dc_pack_strdup(name[0] ? name : "shape");
    if (!sh->name) {
        w3dc_pack_error(im->log, "out of memory");
        return NULL;
    }
    sc->nshapes++;
    return sh;
}

/* The animated shape: skinned meshes in the coordinates of the first skin's
 * bind space, rigid meshes below skeleton nodes carried into it. */
static int build_animated(struct importer *im, struct part *parts)
{
    const struct aiScene *ai = im->ai;
    uint32_t np = 0;
    const char *name = NULL;
    for (uint32_t i = 0; i < im->nnodes; i++) {
        const struct node *nd = &im->nodes[i];
        for (unsigned k = 0; k < nd->ai->mNumMeshes; k++) {
            unsigned mi = nd->ai->mMeshes[k];
            const struct aiMesh *m = mi < ai->mNumMeshes ? ai->mMeshes[mi] : NULL;
            /* A skinned mesh ignores its node: once, wherever it is placed. */
            if (!m || !mesh_usable(m) || (m->mNumBones > 0 && im->skin_merged[mi]))
                continue;
            struct part *pt = &parts[np];
            *pt = (struct part){.mesh = m, .identity = 1, .rigid_bone = -1};
            aiIdentityMatrix4(&pt->to_shape);
            if (m->mNumBones > 0) {
                /* A skin whose offset of its first bone differs from the
                 * initial pose: carry its vertices into the shared space
                 * (initial * offset = that mesh's space -> bind space). */
                int n = node_find(im, &m->mBones[0]->mName);
                pt->to_shape = mat_mul(&im->nodes[n].initial, &m->mBones[0]->mOffsetMatrix);
                pt->identity = aiMatrix4IsIdentity(&pt->to_shape);
                im->scene->stats.skinned_meshes++;
                im->skin_merged[mi] = 1;
            } else {
                int a = rigid_parent(im, (int)i);
                if (a < 0)
                    continue;
                /* initial(a) * rest(a)^-1 * rest(node): the mesh where it
                 * sits in the initial pose. */
                struct aiMatrix4x4 inv = mat_inverse(&im->nodes[a].global);
                struct aiMatrix4x4 chain = mat_mul(&inv, &nd->global);
                pt->to_shape = mat_mul(&im->nodes[a].initial, &chain);
                pt->identity = 0;
                pt->rigid_bone = im->nodes[a].bone;
                struct w3dc_pack_merge *mg = &im->scene->merged[im->scene->stats.rigid_merged++];
                mg->bone = (uint32_t)pt->rigid_bone;
                mg->mesh = w3dc_pack_strdup(m->mName.data[0] ? m->mName.data : nd->ai->mName.data);
                if (!mg->mesh) {
                    w3dc_pack_error(im->log, "out of memory");
                    return -1;
                }
            }
            if (!name)
                name = m->mName.data[0] ? m->mName.data : nd->ai->mName.data;
            np++;
        }
    }
    if (np == 0)
        return 0;
    struct w3dc_pack_shape *sh = shape_add(im, name ? name : "animated");
    if (!sh)
        return -1;
    memset(sh->transform, 0, sizeof sh->transform);
    for (int d = 0; d < 4; d++)
        sh->transform[5 * d] = 1;
    im->scene->animated = (int)(sh - im->scene->shapes);
    return shape_build(im, sh, parts, np, 1);
}

static int same_meshes(const struct aiNode *a, const struct aiNode *b)
{
    return a->mNumMeshes == b->mNumMeshes &&
           memcmp(a->mMeshes, b->mMeshes, a->mNumMeshes * sizeof *a->mMeshes) == 0;
}

static int build_static(struct importer *im, struct part *parts)
{
    const struct aiScene *ai = im->ai;
    for (uint32_t i = 0; i < im->nnodes; i++) {
        const struct node *nd = &im->nodes[i];
        uint32_t np = 0;
        /* Skinned meshes, and the rigid ones of moving nodes, are in the
         * animated shape. */
        if (rigid_parent(im, (int)i) >= 0)
            continue;
        for (unsigned k = 0; k < nd->ai->mNumMeshes; k++) {
            unsigned mi = nd->ai->mMeshes[k];
            if (mi >= ai->mNumMeshes || ai->mMeshes[mi]->mNumBones > 0 || !mesh_usable(ai->mMeshes[mi]))
                continue;
            parts[np] = (struct part){.mesh = ai->mMeshes[mi], .identity = 1, .rigid_bone = -1};
            aiIdentityMatrix4(&parts[np].to_shape);
            np++;
        }
        if (np == 0)
            continue;
        im->scene->stats.static_meshes += np;
        struct w3dc_pack_shape *sh = shape_add(im, nd->ai->mName.data);
        if (!sh)
            return -1;
        matrix_store(&nd->global, sh->transform);
        uint32_t self = im->scene->nshapes - 1;
        im->shape_node[self] = i;
        /* Another node with the same meshes: place its stream again. */
        for (uint32_t s = 0; s < self; s++)
            if ((int)s != im->scene->animated && im->scene->shapes[s].instance < 0 &&
                same_meshes(im->nodes[im->shape_node[s]].ai, nd->ai)) {
                sh->instance = (int)s;
                break;
            }
        if (sh->instance < 0 && shape_build(im, sh, parts, np, 0) < 0)
            return -1;
    }
    return 0;
}

/* ---- clips ---- */

/* Where tick falls in a track: keys lo and hi (equal at the ends) and the
 * blend factor between them.  `keys` is an array of aiVectorKey or
 * aiQuatKey, read through mTime, the first member of both, at offset 0. */
struct span {
    unsigned lo, hi;
    float a;
};

static struct span span_find(const void *keys, size_t stride, unsigned n, double tick)
{
#define KEY_TIME(i) (*(const double *)((const char *)keys + (size_t)(i) * stride))
    struct span sp = {0, 0, 0};
    if (n == 1 || tick <= KEY_TIME(0))
        return sp;
    if (tick >= KEY_TIME(n - 1)) {
        sp.lo = sp.hi = n - 1;
        return sp;
    }
    sp.hi = n - 1;
    while (sp.hi - sp.lo > 1) {
        unsigned mid = (sp.lo + sp.hi) / 2;
        if (KEY_TIME(mid) <= tick)
            sp.lo = mid;
        else
            sp.hi = mid;
    }
    double span = KEY_TIME(sp.hi) - KEY_TIME(sp.lo);
    sp.a = span > 0 ? (float)((tick - KEY_TIME(sp.lo)) / span) : 0;
    return sp;
#undef KEY_TIME
}

static void lerp3(const struct aiVectorKey *k, unsigned n, double tick, float out[3])
{
    struct span sp = span_find(k, sizeof *k, n, tick);
    const struct aiVector3D *p = &k[sp.lo].mValue, *q = &k[sp.hi].mValue;
    out[0] = p->x + sp.a * (q->x - p->x);
    out[1] = p->y + sp.a * (q->y - p->y);
    out[2] = p->z + sp.a * (q->z - p->z);
}

static void slerp(const struct aiQuatKey *k, unsigned n, double tick, float out[4])
{
    struct span sp = span_find(k, sizeof *k, n, tick);
    struct aiQuaternion q;
    aiQuaternionInterpolate(&q, &k[sp.lo].mValue, &k[sp.hi].mValue, sp.a);
    aiQuaternionNormalize(&q);
    out[0] = q.x, out[1] = q.y, out[2] = q.z, out[3] = q.w;
}

/* The key rate of a clip, in keys per second: the inverse of the shortest
 * interval between two keys of any track (0 when no track has two keys). */
static double rate_between(double t0, double t1, double tps)
{
    return t1 > t0 ? tps / (t1 - t0) : 0;
}

static double key_rate(const struct aiAnimation *a, double tps)
{
    double best = 0;
    for (unsigned c = 0; c < a->mNumChannels; c++) {
        const struct aiNodeAnim *ch = a->mChannels[c];
        for (unsigned k = 1; k < ch->mNumPositionKeys; k++)
            best = fmax(best, rate_between(ch->mPositionKeys[k - 1].mTime,
                                           ch->mPositionKeys[k].mTime, tps));
        for (unsigned k = 1; k < ch->mNumRotationKeys; k++)
            best = fmax(best, rate_between(ch->mRotationKeys[k - 1].mTime,
                                           ch->mRotationKeys[k].mTime, tps));
        for (unsigned k = 1; k < ch->mNumScalingKeys; k++)
            best = fmax(best, rate_between(ch->mScalingKeys[k - 1].mTime,
                                           ch->mScalingKeys[k].mTime, tps));
    }
    return best;
}

static int sample_clip(struct importer *im, const struct aiAnimation *a, struct w3dc_pack_clip *clip)
{
    struct w3dc_pack_scene *sc = im->scene;
    /* assimp: 0 ticks per second means "not given", its own default is 25. */
    double tps = a->mTicksPerSecond > 0 ? a->mTicksPerSecond : 25.0;
    double duration = a->mDuration > 0 ? a->mDuration / tps : 0;
    const struct aiNodeAnim **chan = NULL;
    if (!(duration <= MAX_CLIP_SECONDS)) {
        w3dc_pack_error(im->log, "%s: clip '%s' lasts %g s, more than %g s", im->opt->input,
                        a->mName.data, duration, MAX_CLIP_SECONDS);
        return -1;
    }
    if (im->opt->fps) {
        clip->fps = im->opt->fps;
    } else {
        double rate = key_rate(a, tps);
        clip->fps = rate <= 0 ? FALLBACK_FPS
                    : rate >= W3DC_PACK_MAX_FPS ? W3DC_PACK_MAX_FPS
                    : (uint32_t)fmax(1, floor(rate + 0.5));
    }
    clip->duration = duration;
    /* Frames at j / fps up to the one that reaches the end (sampled at the
     * end itself), so the last key is never cut off. */
    clip->nframes = (uint32_t)ceil(duration * clip->fps - 1e-6) + 1;
    if ((uint64_t)clip->nframes * sc->nbones > MAX_CLIP_SAMPLES) {
        w3dc_pack_error(im->log, "%s: clip '%s': %u frames of %u bones is too long (lower --fps)",
                        im->opt->input, a->mName.data, clip->nframes, sc->nbones);
        return -1;
    }
    clip->frames = w3dc_pack_calloc((size_t)clip->nframes * sc->nbones, sizeof *clip->frames);
    chan = w3dc_pack_calloc(sc->nbones, sizeof *chan);
    if (!clip->frames || !chan) {
        free(chan);
        w3dc_pack_error(im->log, "out of memory");
        return -1;
    }
    for (unsigned c = 0; c < a->mNumChannels; c++) {
        int n = node_find(im, &a->mChannels[c]->mNodeName);
        if (n >= 0 && im->nodes[n].bone >= 0)
            chan[im->nodes[n].bone] = a->mChannels[c];
        else
            sc->stats.outside_channels++;
    }
    /* The static transform above the root bone is folded into it. */
    struct aiMatrix4x4 above;
    int rp = im->nodes[im->root].parent;
    if (rp >= 0)
        above = im->nodes[rp].global;
    else
        aiIdentityMatrix4(&above);
    for (uint32_t f = 0; f < clip->nframes; f++) {
        double tick = fmin(f / (double)clip->fps, duration) * tps;
        for (uint32_t i = 0, b = 0; i < im->nnodes; i++) {
            const struct node *nd = &im->nodes[i];
            if (nd->bone < 0)
                continue;
            struct w3dc_pack_trs x = trs_from_matrix(&nd->ai->mTransformation);
            const struct aiNodeAnim *ch = chan[b];
            if (ch && ch->mNumPositionKeys)
                lerp3(ch->mPositionKeys, ch->mNumPositionKeys, tick, x.t);
            if (ch && ch->mNumRotationKeys)
                slerp(ch->mRotationKeys, ch->mNumRotationKeys, tick, x.r);
            if (ch && ch->mNumScalingKeys)
                lerp3(ch->mScalingKeys, ch->mNumScalingKeys, tick, x.s);
            if ((int)i == im->root && rp >= 0) {
                struct aiMatrix4x4 local = matrix_from_trs(&x);
                local = mat_mul(&above, &local);
                x = trs_from_matrix(&local);
            }
            clip->frames[(size_t)f * sc->nbones + b] = x;
            b++;
        }
    }
    free(chan);
    return 0;
}

static int build_clips(struct importer *im)
{
    const struct aiScene *ai = im->ai;
    struct w3dc_pack_scene *sc = im->scene;
    sc->stats.source_clips = ai->mNumAnimations;
    for (unsigned k = 0; k < ai->mNumAnimations; k++) {
        sc->stats.mesh_channels += ai->mAnimations[k]->mNumMeshChannels;
        sc->stats.morph_channels += ai->mAnimations[k]->mNumMorphMeshChannels;
    }
    if (sc->nbones == 0 || ai->mNumAnimations == 0) {
        for (unsigned k = 0; k < ai->mNumAnimations; k++)
            sc->stats.outside_channels += ai->mAnimations[k]->mNumChannels;
        if (im->opt->clip)
            w3dc_pack_error(im->log, "%s: no clip named '%s' (the model has no skeletal animation)",
                            im->opt->input, im->opt->clip);
        return im->opt->clip ? -1 : 0;
    }
    sc->clips = w3dc_pack_calloc(ai->mNumAnimations, sizeof *sc->clips);
    if (!sc->clips) {
        w3dc_pack_error(im->log, "out of memory");
        return -1;
    }
    for (unsigned k = 0; k < ai->mNumAnimations; k++) {
        const struct aiAnimation *a = ai->mAnimations[k];
        char fallback[32];
        const char *name = a->mName.data;
        if (!name[0]) {
            snprintf(fallback, sizeof fallback, "clip%u", k);
            name = fallback;
        }
        if (im->opt->clip && strcmp(im->opt->clip, name) != 0)
            continue;
        struct w3dc_pack_clip *clip = &sc->clips[sc->nclips++];
        clip->name = w3dc_pack_strdup(name);
        if (!clip->name) {
            w3dc_pack_error(im->log, "out of memory");
            return -1;
        }
        if (sample_clip(im, a, clip) < 0)
            return -1;
        if (!im->opt->all_clips && !im->opt->clip)
            break;
    }
    if (im->opt->clip && sc->nclips == 0) {
        w3dc_pack_error(im->log, "%s: no clip named '%s'", im->opt->input, im->opt->clip);
        return -1;
    }
    return 0;
}

/* ---- the whole import ---- */

static void count_unsupported(struct importer *im)
{
    const struct aiScene *ai = im->ai;
    struct w3dc_pack_stats *st = &im->scene->stats;
    st->source_meshes = ai->mNumMeshes;
    st->cameras = ai->mNumCameras;
    st->lights = ai->mNumLights;
    for (unsigned i = 0; i < ai->mNumMeshes; i++) {
        if (ai->mMeshes[i]->mNumAnimMeshes)
            st->morph_meshes++;
        if (!mesh_usable(ai->mMeshes[i]))
            st->non_triangle_meshes++;
    }
}

static char *model_dir(const char *path)
{
    const char *slash = strrchr(path, '/');
    size_t n = slash ? (size_t)(slash - path) : 1;
    char *d = malloc(n + 1);
    if (!d)
        return NULL;
    memcpy(d, slash ? path : ".", n);
    d[n] = 0;
    return d;
}

/* The inflated bytes of a gzip file into *data (malloc'd); 0, or -1 after
 * w3dc_pack_error. */
static int inflate_file(const char *path, unsigned char **data, size_t *size,
                        struct w3dc_pack_log *log)
{
    gzFile gz = gzopen(path, "rb");
    size_t capacity = 0;
    int got = 0, errnum = Z_OK;
    *data = NULL;
    *size = 0;
    while (gz) {
        if (*size == capacity) {
            size_t grow = capacity ? 2 * capacity : (size_t)1 << 20;
            unsigned char *grown = capacity < MAX_INFLATED ? realloc(*data, grow) : NULL;
            if (!grown)
                break;
            *data = grown;
            capacity = grow;
        }
        size_t room = capacity - *size < ((size_t)1 << 30) ? capacity - *size : (size_t)1 << 30;
        if ((got = gzread(gz, *data + *size, (unsigned)room)) <= 0)
            break;
        *size += (size_t)got;
    }
    const char *why = gz ? gzerror(gz, &errnum) : "cannot open the file";
    if (why && strncmp(why, path, strlen(path)) == 0 && why[strlen(path)] == ':')
        why += strlen(path) + 1 + (why[strlen(path) + 1] == ' ');  /* zlib names the file too */
    int rc = -1;
    if (!gz || got < 0 || errnum != Z_OK)
        w3dc_pack_error(log, "%s: gzip: %s", path, why && why[0] ? why : "read error");
    else if (got > 0)
        w3dc_pack_error(log, "%s: over %zu MiB inflated, refused", path, MAX_INFLATED >> 20);
    else
        rc = 0;
    if (gz)
        gzclose(gz);
    if (rc) {
        free(*data);
        *data = NULL;
    }
    return rc;
}

/* The scene of a model file, or NULL after w3dc_pack_error.  assimp reads
 * no compressed file: a "NAME.EXT.gz" (as the Stanford models are
 * distributed) is inflated in memory and read by EXT's importer. */
static const struct aiScene *import_file(const char *path, unsigned flags,
                                         struct w3dc_pack_log *log)
{
    size_t n = strlen(path);
    const struct aiScene *ai;
    if (n > 3 && strcmp(path + n - 3, ".gz") == 0) {
        const char *ext = path + n - 3;
        while (ext > path && ext[-1] != '.' && ext[-1] != '/')
            ext--;
        int extlen = (int)(path + n - 3 - ext);
        unsigned char *data;
        size_t size;
        char hint[16];
        if (ext == path || ext[-1] != '.' || extlen == 0 || extlen >= (int)sizeof hint) {
            w3dc_pack_error(log, "%s: name a gzip-compressed model MODEL.EXT.gz (EXT: its format)", path);
            return NULL;
        }
        if (inflate_file(path, &data, &size, log) != 0)
            return NULL;
        snprintf(hint, sizeof hint, "%.*s", extlen, ext);
        ai = size <= UINT32_MAX ? aiImportFileFromMemory((const char *)data, (unsigned)size, flags, hint) : NULL;
        free(data);
    } else {
        ai = aiImportFile(path, flags);
    }
    if (!ai) {
        const char *why = aiGetErrorString();
        w3dc_pack_error(log, "%s: assimp: %s", path, why && why[0] ? why : "cannot import");
    }
    return ai;
}

int w3dc_pack_import(const struct w3dc_pack_options *opt, struct w3dc_pack_scene *scene,
                     struct w3dc_pack_log *log)
{
    struct importer im = {opt, log, NULL, scene, NULL, NULL, 0, -1, NULL, NULL, NULL};
    struct part *parts = NULL;
    int rc = -1;
    memset(scene, 0, sizeof *scene);
    scene->animated = -1;
    /* Triangles only, indexed, with normals; texture coordinates with v = 0
     * on the first image row (assimp's own convention is the opposite).
     * Bone weights are limited here, not by assimp, so that they are counted. */
    im.ai = import_file(opt->input, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                        aiProcess_SortByPType | aiProcess_GenSmoothNormals |
                                        aiProcess_FlipUVs | aiProcess_ValidateDataStructure, log);
    if (!im.ai)
        return -1;
    if ((im.ai->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || im.ai->mNumMeshes == 0) {
        w3dc_pack_error(log, "%s: no mesh in the file", opt->input);
        goto out;
    }
    im.dir = model_dir(opt->input);
    im.skin_merged = w3dc_pack_calloc(im.ai->mNumMeshes, sizeof *im.skin_merged);
    im.material_texture = w3dc_pack_calloc(im.ai->mNumMaterials, sizeof *im.material_texture);
    if (!im.dir || !im.skin_merged || !im.material_texture) {
        w3dc_pack_error(log, "out of memory");
        goto out;
    }
    for (unsigned i = 0; i < im.ai->mNumMaterials; i++)
        im.material_texture[i] = UNREAD;
    count_unsupported(&im);
    if (collect_nodes(&im) < 0 || build_skeleton(&im) < 0)
        goto out;
    /* Shapes: at most the animated one plus one per node.  Parts and merges:
     * at most one per placement of a mesh on a node (a mesh may be placed
     * on several, as the milk truck's wheel). */
    size_t placements = 0;
    for (uint32_t i = 0; i < im.nnodes; i++)
        placements += im.nodes[i].ai->mNumMeshes;
    scene->shapes = w3dc_pack_calloc((size_t)im.nnodes + 1, sizeof *scene->shapes);
    im.shape_node = w3dc_pack_calloc((size_t)im.nnodes + 1, sizeof *im.shape_node);
    parts = w3dc_pack_calloc(placements, sizeof *parts);
    scene->merged = w3dc_pack_calloc(placements, sizeof *scene->merged);
    if (!scene->shapes || !im.shape_node || !parts || !scene->merged) {
        w3dc_pack_error(log, "out of memory");
        goto out;
    }
    if (build_animated(&im, parts) < 0 || build_static(&im, parts) < 0 || build_clips(&im) < 0)
        goto out;
    if (scene->nshapes == 0) {
        w3dc_pack_error(log, "%s: no triangle mesh in the file", opt->input);
        goto out;
    }
    rc = 0;
out:
    free(parts);
    free(im.shape_node);
    free(im.material_texture);
    free(im.skin_merged);
    free(im.nodes);
    free(im.dir);
    aiReleaseImport(im.ai);
    return rc;
}

void w3dc_pack_scene_free(struct w3dc_pack_scene *scene)
{
    for (uint32_t i = 0; i < scene->nshapes; i++) {
        struct w3dc_pack_shape *s = &scene->shapes[i];
        free(s->name);
        free(s->positions);
        free(s->normals);
        free(s->texcoords);
        free(s->submesh);
        free(s->joints);
        free(s->weights);
        free(s->triangles);
        free(s->materials);
        free(s->file);
    }
    for (uint32_t i = 0; i < scene->nbones; i++)
        free(scene->bones[i].name);
    for (uint32_t i = 0; i < scene->nclips; i++) {
        free(scene->clips[i].name);
        free(scene->clips[i].file);
        free(scene->clips[i].frames);
    }
    for (uint32_t i = 0; i < scene->ntextures; i++) {
        free(scene->textures[i].name);
        free(scene->textures[i].source);
        free(scene->textures[i].data);
    }
    free(scene->shapes);
    free(scene->bones);
    free(scene->clips);
    for (uint32_t i = 0; i < scene->stats.rigid_merged; i++)
        free(scene->merged[i].mesh);
    free(scene->merged);
    free(scene->textures);
    free(scene->name);
    memset(scene, 0, sizeof *scene);
}

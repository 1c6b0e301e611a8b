/* Internal interface of `w3dc pack` (tools/pack*.c): the scene as the
 * package needs it, between the assimp import and the stream encoders.
 *
 * pack_import.c   assimp scene -> struct w3dc_pack_scene: shapes with their
 *                 sub-meshes and materials, one skeleton, clips sampled at a
 *                 frame rate, the seed's content limits applied and counted
 * pack_texture.c  texture references -> files a browser can show
 * pack_write.c    scene -> SC3DMC, ANM, BBA streams and the JSON package, in
 *                 a temporary folder renamed over OUTDIR at the end
 * pack.c          the command: options, the summary, the exit code
 *
 * Conventions of the representation: matrices are column-major (xform.h);
 * a shape's vertices are in the shape's space and its transform places it in
 * the object; texture coordinates have v = 0 on the first image row (glTF,
 * and WebGL without UNPACK_FLIP_Y).  The animated shape's vertices are in
 * object space in the skeleton's initial pose (ANM.md A13): skinning
 * matrices K = G(t) * G_initial^-1 give the source's skinned vertices. */
#ifndef W3DC_PACK_H
#define W3DC_PACK_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define W3DC_PACK_MAX_WEIGHTS 4   /* seed: "maximum of 4 weights per vertex" */
#define W3DC_PACK_MAX_BONES 1024  /* ANM.md §4: boneID 0..1023 */
#define W3DC_PACK_MAX_FPS 60

/* A bone transform as translation, rotation quaternion (x, y, z, w), scale. */
struct w3dc_pack_trs {
    float t[3], r[4], s[3];
};

struct w3dc_pack_material {
    float diffuse[3], emissive[3], specular[3];
    float ambient, shininess, transparency;  /* VRML97 §6.27 ranges, 0..1 */
    int texture;                             /* index in scene->textures, -1 */
};

struct w3dc_pack_texture {
    char *name;            /* file name in the package */
    char *source;          /* where it came from (path or "embedded #N") */
    unsigned char *data;   /* the bytes to write */
    size_t size;
    int width, height;
    int converted;         /* 1 when re-encoded as PNG */
};

/* One SC3DMC stream's worth of geometry, or a second placement of an
 * earlier shape's stream (instance >= 0: the arrays are then empty). */
struct w3dc_pack_shape {
    char *name;
    float transform[16];
    int instance;                 /* index of the shape whose stream is reused */
    uint32_t nvertices, ntriangles, nsubmeshes;
    float *positions, *normals;   /* 3 per vertex */
    float *texcoords;             /* 2 per vertex, NULL when nothing is textured */
    uint32_t *submesh;            /* per vertex */
    uint16_t *joints;             /* 4 per vertex, NULL for a static shape */
    float *weights;               /* 4 per vertex, sum 1, largest first */
    uint32_t *triangles;          /* 3 per triangle */
    struct w3dc_pack_material *materials;  /* nsubmeshes */
    char *file;                   /* stream name in the package (pack_write) */
};

struct w3dc_pack_bone {
    char *name;
    int parent;                   /* index of an earlier bone, -1 for the root */
    struct w3dc_pack_trs initial; /* local, in the pose the skin is bound to */
};

struct w3dc_pack_clip {
    char *name;
    char *file;                   /* stream name in the package (pack_write) */
    uint32_t fps, nframes;
    double duration;              /* seconds */
    struct w3dc_pack_trs *frames; /* nframes * nbones, frame-major */
};

/* What the import did to fit the seed's limits; the summary prints it. */
struct w3dc_pack_stats {
    uint32_t source_meshes, skinned_meshes, rigid_merged, static_meshes;
    uint32_t weights_cut;         /* vertices with > 4 influences */
    uint32_t weights_renormalised;/* vertices whose weights did not sum to 1 */
    uint32_t unweighted;          /* skinned vertices without any weight */
    uint32_t source_clips;
    uint32_t morph_meshes, morph_channels, mesh_channels;
    uint32_t cameras, lights, non_triangle_meshes;
    uint32_t extra_texture_layers;/* texture slots beyond one per sub-mesh */
    uint32_t untextured_uvs;      /* textured sub-meshes without texcoords */
    uint32_t animated_nodes;      /* animated nodes made bones for their rigid meshes */
    uint32_t animated_nodes_cut;  /* ... left out: the skeleton would pass 1024 bones */
    uint32_t outside_channels;    /* channels of nodes that move no mesh */
    uint32_t dropped_triangles;   /* repeated-vertex triangles (encoder) */
};

/* A rigid mesh merged into the animated shape, weighted 1 to one bone. */
struct w3dc_pack_merge {
    char *mesh;                   /* its name, or its node's */
    uint32_t bone;                /* index in scene->bones */
};

struct w3dc_pack_scene {
    char *name;
    struct w3dc_pack_shape *shapes;
    uint32_t nshapes;
    int animated;                 /* index of the skinned shape, or -1 */
    struct w3dc_pack_bone *bones;
    uint32_t nbones;
    struct w3dc_pack_clip *clips;
    uint32_t nclips;
    struct w3dc_pack_texture *textures;
    uint32_t ntextures;
    struct w3dc_pack_merge *merged;  /* stats.rigid_merged */
    struct w3dc_pack_stats stats;
};

struct w3dc_pack_options {
    const char *input, *outdir, *name;
    uint32_t coord_qbits, normal_qbits, texcoord_qbits;
    const char *clip;             /* one clip by name, or NULL */
    int all_clips;
    uint32_t fps;                 /* 0 = the clip's key rate (at most 60) */
    int strict;                   /* warnings are errors */
    int summary_json;
};

/* Collects warnings (the seed's limits applied) and errors.  Every message
 * is one line on stderr ("w3dc pack: ..."), none with quiet; in --strict
 * mode a warning counts as an error. */
struct w3dc_pack_log {
    int strict, quiet;
    unsigned warnings, errors;
    char first_error[512];        /* for the JSON summary */
};
void w3dc_pack_warn(struct w3dc_pack_log *log, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
void w3dc_pack_error(struct w3dc_pack_log *log, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* Imports opt->input into *scene (zeroed first).  Returns 0, or -1 after
 * w3dc_pack_error. */
int w3dc_pack_import(const struct w3dc_pack_options *opt, struct w3dc_pack_scene *scene,
                     struct w3dc_pack_log *log);
void w3dc_pack_scene_free(struct w3dc_pack_scene *scene);

/* Texture reference `ref` of a material (a path relative to the model's
 * folder, or "*N" for the scene's N-th embedded texture) -> index in
 * scene->textures (the same source gives the same index).  `embedded` is
 * the matching embedded texture's bytes (compressed; size 0 = none) or RGBA
 * pixels (width, height > 0).  Returns the index, or -1 after
 * w3dc_pack_error. */
struct w3dc_pack_embedded {
    const unsigned char *data;
    size_t size;                  /* compressed size, 0 for raw pixels */
    int width, height;            /* raw RGBA8 pixels when size == 0 */
    const char *hint;             /* file name or format hint */
};
int w3dc_pack_texture_add(struct w3dc_pack_scene *scene, const char *model_dir,
                          const char *ref, const struct w3dc_pack_embedded *embedded,
                          struct w3dc_pack_log *log);

/* Encodes every stream and the package into a folder beside opt->outdir,
 * then renames it to opt->outdir.  Fills the file names and sizes.  Returns
 * 0, or -1 after w3dc_pack_error (nothing is left behind). */
struct w3dc_pack_output {
    size_t json_bytes, mesh_bytes, skeleton_bytes, animation_bytes, texture_bytes;
};
int w3dc_pack_write(const struct w3dc_pack_options *opt, struct w3dc_pack_scene *scene,
                    struct w3dc_pack_output *out, struct w3dc_pack_log *log);

/* Helpers shared by the pack files. */
void *w3dc_pack_calloc(size_t n, size_t size);  /* overflow-checked */
char *w3dc_pack_strdup(const char *s);

#endif

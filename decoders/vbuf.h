/* The decoded containers that the server sends to clients that do not
 * decode by themselves (docs/VBUF.md): W3DV (a mesh ready for WebGL), W3DS
 * (a skeleton's bind pose) and W3DA (an animation sampled per output frame).
 *
 * Writing is two steps so that the caller owns the memory: *_size says how
 * many bytes the container takes, *_write fills caller memory of that size.
 * Reading makes views: the returned struct points into the caller's bytes,
 * which must stay alive and be 16-byte aligned for the typed arrays to be
 * aligned (malloc'd buffers are).  The readers are safe on untrusted input:
 * every offset and length is checked against the size before a view is made.
 *
 * The containers are little-endian; the views assume a little-endian host
 * (checked at compile time). */
#ifndef W3DC_VBUF_H
#define W3DC_VBUF_H

#include <stddef.h>
#include <stdint.h>

#include "sc3dmc.h"

#define W3DC_VBUF_RESULTS(X)                                                  \
    X(OK, "ok")                                                               \
    X(BAD_MAGIC, "not a decoded container of this kind (bad magic)")          \
    X(BAD_VERSION, "unknown container version")                               \
    X(TRUNCATED, "container truncated")                                       \
    X(BAD_SIZE, "total size field differs from the data size")                \
    X(BAD_LAYOUT, "an array lies outside the container or is misaligned")    \
    X(BAD_FIELD, "a header or table field has an invalid value")              \
    X(TOO_LARGE, "the container would exceed 4 GiB")                          \
    X(BAD_INPUT, "inconsistent input arrays")

enum w3dc_vbuf_result {
#define W3DC_VBUF__ENUM(name, msg) W3DC_VBUF_##name,
    W3DC_VBUF_RESULTS(W3DC_VBUF__ENUM)
#undef W3DC_VBUF__ENUM
    W3DC_VBUF_RESULT_COUNT
};

/* The message of a result code (static; "unknown result" outside the enum). */
const char *w3dc_vbuf_strerror(int result);

#define W3DC_VBUF_VERSION 1

/* WebGL component types (docs/VBUF.md, attribute table). */
#define W3DC_VBUF_GL_UNSIGNED_BYTE 0x1401
#define W3DC_VBUF_GL_UNSIGNED_SHORT 0x1403
#define W3DC_VBUF_GL_FLOAT 0x1406

struct w3dc_vbuf_submesh {
    uint32_t material;     /* index into the shape's materials[] */
    uint32_t first_index;  /* in indices, not bytes */
    uint32_t index_count;
    uint32_t reserved;     /* 0 */
};

/* A mesh for WebGL.  Optional arrays are NULL when absent; joints and
 * weights come together.  joints_type says how joints are stored:
 * W3DC_VBUF_GL_UNSIGNED_BYTE (joints8) or _SHORT (joints16).  index_size is 2
 * (indices16) or 4 (indices32). */
struct w3dc_vbuf_mesh {
    uint32_t vertex_count, index_count;
    const float *positions;  /* 3 per vertex, required */
    const float *normals;    /* 3 per vertex */
    const float *texcoords;  /* 2 per vertex */
    const float *weights;    /* 4 per vertex */
    unsigned joints_type;
    const uint8_t *joints8;  /* 4 per vertex */
    const uint16_t *joints16;
    unsigned index_size;
    const uint16_t *indices16;
    const uint32_t *indices32;
    uint32_t submesh_count;  /* >= 1 */
    const struct w3dc_vbuf_submesh *submeshes;
    float bbox_min[3], bbox_max[3];
};

/* Bytes that w3dc_vbuf_mesh_write needs for *mesh. */
int w3dc_vbuf_mesh_size(const struct w3dc_vbuf_mesh *mesh, size_t *size);
/* Writes the W3DV container of *mesh into out (size from w3dc_vbuf_mesh_size;
 * the bounding box is written as given). */
int w3dc_vbuf_mesh_write(const struct w3dc_vbuf_mesh *mesh, void *out,
                         size_t size);
/* Checks a W3DV container and points *mesh into it. */
int w3dc_vbuf_mesh_read(const void *data, size_t size,
                        struct w3dc_vbuf_mesh *mesh);

/* The W3DV container of a decoded SC3DMC mesh, malloc'd (*out, *out_size;
 * free() it): Table 1 interpretation (w3dc_sc3dmc_vertex_layout), triangles
 * grouped by sub-mesh in increasing material index, u16 indices when they
 * fit, u8 joints when every bone index is < 256, the bounding box of the
 * positions.  nbones and nmaterials bound the indices (0 = unchecked).
 * Returns a W3DC_SC3DMC_* code (the errors of the Table 1 reading, with the
 * vertex number in err->item) or W3DC_SC3DMC_NO_MEMORY. */
int w3dc_vbuf_from_sc3dmc(const struct w3dc_sc3dmc_mesh *mesh, uint32_t nbones,
                          uint32_t nmaterials, unsigned char **out,
                          size_t *out_size, struct w3dc_sc3dmc_error *err);

/* The same reading without the container: l->mesh points into *mesh (which
 * must outlive it) and into arrays of its own (the sorted indices, joints,
 * weights, sub-mesh table), freed by w3dc_vbuf_layout_free.  The
 * WebAssembly decoders hand these arrays to JS as they are. */
struct w3dc_vbuf_layout {
    struct w3dc_vbuf_mesh mesh;
    uint32_t *sorted;
    uint16_t *indices16, *joints16;
    uint8_t *joints8;
    float *weights;
    struct w3dc_vbuf_submesh *table;
};
int w3dc_vbuf_layout_sc3dmc(const struct w3dc_sc3dmc_mesh *mesh, uint32_t nbones,
                            uint32_t nmaterials, struct w3dc_vbuf_layout *l,
                            struct w3dc_sc3dmc_error *err);
void w3dc_vbuf_layout_free(struct w3dc_vbuf_layout *l);

/* A skeleton's bind pose: bones in ANM file order, parent indices in that
 * order (-1 for a root), local and inverse bind matrices (16 floats each,
 * column-major). */
struct w3dc_vbuf_skeleton {
    uint32_t bone_count;
    const int32_t *parents;
    const float *bind_local;
    const float *inverse_bind;
};

int w3dc_vbuf_skeleton_size(const struct w3dc_vbuf_skeleton *skeleton,
                            size_t *size);
int w3dc_vbuf_skeleton_write(const struct w3dc_vbuf_skeleton *skeleton,
                             void *out, size_t size);
/* Checks a W3DS container (parents in range and before their children
 * are not required; a parent index must be -1 or < bone_count and not the
 * bone itself) and points *skeleton into it. */
int w3dc_vbuf_skeleton_read(const void *data, size_t size,
                            struct w3dc_vbuf_skeleton *skeleton);

/* An animation sampled per output frame: local bone matrices, frame-major
 * (frame_count x bone_count x 16 floats); frame j is shown at
 * j * fps_den / fps_num seconds. */
struct w3dc_vbuf_animation {
    uint32_t frame_count, bone_count;
    uint32_t fps_num, fps_den;
    const float *local;
};

int w3dc_vbuf_animation_size(const struct w3dc_vbuf_animation *animation,
                             size_t *size);
int w3dc_vbuf_animation_write(const struct w3dc_vbuf_animation *animation,
                              void *out, size_t size);
/* Writes the header of the container (animation->local is not read) and
 * points *local at its matrices, for the caller to write frame by frame:
 * a container sent while it is made (server/stream.h). */
int w3dc_vbuf_animation_begin(const struct w3dc_vbuf_animation *animation,
                              void *out, size_t size, float **local);
int w3dc_vbuf_animation_read(const void *data, size_t size,
                             struct w3dc_vbuf_animation *animation);

#endif

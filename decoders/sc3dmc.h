/* SC3DMC (Open3DGC, `.s3d`) mesh codec: probe, decode, encode, and the
 * Web3DCoding Table 1 reading of the per-vertex attributes.
 *
 * The bitstream is the one of ../shared/spec/SC3DMC.md (final Open3DGC,
 * 2013-10-11): binary (arithmetic coded) and ASCII (7-bit) stream types,
 * TFAN connectivity, prediction modes none/differential/parallelogram/
 * surface normals, float and integer attributes, triangle order coding.
 *
 * Safety contract: w3dc_sc3dmc_probe and w3dc_sc3dmc_decode are safe on
 * untrusted input.  They never read outside [data, data + size), check every
 * declared count against the stream size and the caller's limits before any
 * allocation, bound the work by the stream's counts, and return a distinct
 * result code (and a message and byte offset in the error struct) for every
 * malformed, truncated, oversized or inconsistent stream.  Decoding is
 * bit-exact with the reference decoder (float dequantisation included).
 *
 * The encoder reproduces the reference encoder byte for byte for the same
 * mesh and parameters; where the reference fails it does better: triangles
 * repeating a vertex are dropped (with a warning) and fans of more than 256
 * triangles are coded correctly.
 *
 * Thread safety: no global state; every call is reentrant. */
#ifndef W3DC_SC3DMC_H
#define W3DC_SC3DMC_H

#include <stddef.h>
#include <stdint.h>

/* Result codes, 0 = ok.  X(NAME, message). */
#define W3DC_SC3DMC_RESULTS(X)                                                  \
    X(OK, "ok")                                                                 \
    X(BAD_START_CODE, "not an SC3DMC stream (bad start code)")                  \
    X(TRUNCATED, "stream truncated")                                            \
    X(BAD_STREAM_SIZE, "header stream size differs from the data size")         \
    X(TRAILING_BYTES, "bytes after the last section")                           \
    X(BAD_ENCODE_MODE, "encode mode is not TFAN (2)")                           \
    X(BAD_HEADER, "inconsistent header (counts, dimension or flags)")           \
    X(BAD_QBITS, "quantisation bits out of range (1..30)")                      \
    X(OVER_LIMIT, "a count exceeds the caller's limit")                         \
    X(BAD_SECTION_SIZE, "a section size field is inconsistent")                 \
    X(BAD_CONNECTIVITY, "connectivity symbols do not build a valid mesh")       \
    X(INDEX_OUT_OF_RANGE, "a vertex or triangle index is out of range")         \
    X(BAD_PREDICTION, "unsupported prediction mode")                            \
    X(BAD_BINARIZATION, "unsupported binarization")                             \
    X(BAD_VALUE, "a coded value is out of range")                               \
    X(NO_MEMORY, "out of memory")                                               \
    X(BAD_MESH, "invalid encoder input mesh")                                   \
    X(BAD_PARAMS, "invalid encoder parameters")                                 \
    X(NO_LAYOUT, "the attributes match no Table 1 layout")                      \
    X(TOO_MANY_WEIGHTS, "more than 4 bone weights per vertex")                  \
    X(SHARED_VERTEX, "a vertex is shared between sub-meshes")                   \
    X(BONE_OUT_OF_RANGE, "a bone index is out of range")                        \
    X(SUBMESH_OUT_OF_RANGE, "a sub-mesh index is out of range")                 \
    X(BAD_WEIGHTS, "a vertex has negative or all-zero weights")

enum w3dc_sc3dmc_result {
#define W3DC_SC3DMC__ENUM(name, msg) W3DC_SC3DMC_##name,
    W3DC_SC3DMC_RESULTS(W3DC_SC3DMC__ENUM)
#undef W3DC_SC3DMC__ENUM
    W3DC_SC3DMC_RESULT_COUNT
};

/* The message of a result code (a static string; "unknown result" for
 * codes outside the enum). */
const char *w3dc_sc3dmc_strerror(int result);

/* Details of a failure: where in the stream (byte offset of the section or
 * field) or which vertex/triangle, and a message naming the field. */
struct w3dc_sc3dmc_error {
    int result;            /* the returned code */
    size_t offset;         /* byte offset in the stream, when decoding */
    uint32_t item;         /* vertex or triangle number, when relevant */
    char message[160];     /* "connectivity: degrees: ..." */
};

/* Caps on what a decode may create, checked before allocation. */
struct w3dc_sc3dmc_limits {
    uint32_t max_vertices;
    uint32_t max_triangles;
    uint32_t max_attributes;  /* float + integer attribute arrays */
    size_t max_bytes;         /* output arrays + scratch of one decode */
    /* Triangles around one vertex (the header's maxV2T).  Prediction visits
     * the neighbourhoods of neighbours, so decode work is bounded by
     * O(ntriangles x max_valence); a hostile stream cannot make it
     * quadratic in the mesh size.  Whatever the limit, the decoder refuses
     * a maxV2T of 2^24 - 1 or more (it counts triangles in 24 bits). */
    uint32_t max_valence;
};
/* Generous defaults for content served by w3dc (16M vertices, 32M
 * triangles, 64 attributes, 2 GiB, valence 4096). */
#define W3DC_SC3DMC_LIMITS_DEFAULT                                              \
    { 16u << 20, 32u << 20, 64, (size_t)2 << 30, 4096 }

/* Caller allocator; NULL (or a NULL struct pointer) = libc malloc/free.
 * alloc returns NULL on failure. */
struct w3dc_sc3dmc_allocator {
    void *(*alloc)(void *user, size_t size);
    void (*release)(void *user, void *ptr);
    void *user;
};

enum w3dc_sc3dmc_stream_type { W3DC_SC3DMC_BINARY = 0, W3DC_SC3DMC_ASCII = 1 };

/* Prediction modes (SC3DMC.md §8.1). */
enum w3dc_sc3dmc_pred {
    W3DC_SC3DMC_PRED_NONE = 0,
    W3DC_SC3DMC_PRED_DIFFERENTIAL = 1,
    W3DC_SC3DMC_PRED_PARALLELOGRAM = 5,
    W3DC_SC3DMC_PRED_SURF_NORMALS = 6
};

/* Min/max modes of the encoder (SC3DMC.md §8.2). */
enum w3dc_sc3dmc_qmode {
    W3DC_SC3DMC_QMODE_DEFAULT = -1,  /* float attribute: use the global mode */
    W3DC_SC3DMC_QMODE_DIAG_BB = 0,
    W3DC_SC3DMC_QMODE_MAX_ALL = 1,
    W3DC_SC3DMC_QMODE_SEPARATE = 2
};

/* Attribute type bytes (SC3DMC.md §11; informative only). */
enum w3dc_sc3dmc_float_type {
    W3DC_SC3DMC_FLOAT_UNKNOWN = 0,
    W3DC_SC3DMC_FLOAT_POSITION = 1,
    W3DC_SC3DMC_FLOAT_NORMAL = 2,
    W3DC_SC3DMC_FLOAT_COLOR = 3,
    W3DC_SC3DMC_FLOAT_TEXCOORD = 4,
    W3DC_SC3DMC_FLOAT_WEIGHT = 5
};
enum w3dc_sc3dmc_int_type {
    W3DC_SC3DMC_INT_UNKNOWN = 0,
    W3DC_SC3DMC_INT_INDEX = 1,
    W3DC_SC3DMC_INT_JOINT_ID = 2,
    W3DC_SC3DMC_INT_INDEX_BUFFER_ID = 3
};

#define W3DC_SC3DMC_MAX_ATTRIBUTES 256  /* of each kind, SC3DMC.md §4 */
#define W3DC_SC3DMC_MAX_DIM 31          /* components per element, §4 */

/* Probe result: the header, and the memory a decode needs. */
struct w3dc_sc3dmc_info {
    enum w3dc_sc3dmc_stream_type stream_type;
    uint32_t stream_size;
    uint32_t ncoord, nnormal, ntriangles, nfloat, nint;
    int triangle_order_coded;         /* per-triangle index-buffer order */
    uint32_t coord_qbits, normal_qbits;
    struct {
        uint8_t dim, type, qbits;
    } floats[W3DC_SC3DMC_MAX_ATTRIBUTES];
    struct {
        uint8_t dim, type;
    } ints[W3DC_SC3DMC_MAX_ATTRIBUTES];
    size_t output_bytes;   /* output arrays of w3dc_sc3dmc_decode */
    /* Temporary memory of the decode: all of it but what the
     * connectivity's front lists grow by (they reach 56 KiB for the
     * 871k-triangle Stanford dragon), which a decode keeps within
     * limits->max_bytes. */
    size_t scratch_bytes;
};

struct w3dc_sc3dmc_float_attr {
    uint32_t dim;     /* 1..31 */
    uint32_t type;    /* enum w3dc_sc3dmc_float_type */
    uint32_t qbits;   /* 1..30 */
    uint32_t pred;    /* enum w3dc_sc3dmc_pred: 0, 1 or 5 */
    int qmode;        /* encoder: enum w3dc_sc3dmc_qmode; decoder: -1 */
    float min[W3DC_SC3DMC_MAX_DIM], max[W3DC_SC3DMC_MAX_DIM];  /* header */
    uint32_t section_bytes;  /* decoder: size of its array in the stream */
    float *data;      /* ncoord * dim, interleaved */
};

struct w3dc_sc3dmc_int_attr {
    uint32_t dim;     /* 1..31 */
    uint32_t type;    /* enum w3dc_sc3dmc_int_type */
    uint32_t pred;    /* 0 none, 1 differential (others behave as 1) */
    uint32_t section_bytes;
    int32_t *data;    /* ncoord * dim */
};

/* An indexed triangle set.  The decoder fills every field; vertices and
 * every per-vertex array are in decoded order (SC3DMC.md §10).  The encoder
 * reads the counts, arrays and attribute descriptions (dim, type, qbits,
 * pred, qmode) and ignores the header fields. */
struct w3dc_sc3dmc_mesh {
    uint32_t ncoord, nnormal, ntriangles, nfloat, nint;
    float *coords;              /* 3 * ncoord */
    float *normals;             /* 3 * nnormal (nnormal = 0 or ncoord) */
    uint32_t *triangles;        /* 3 * ntriangles */
    /* Encoder: per-triangle index-buffer (sub-mesh) ids 0..K-1, or NULL.
     * Decoder: always NULL (the ids are not transmitted, only the grouped
     * order; see triangle_order_coded). */
    uint32_t *ibids;
    struct w3dc_sc3dmc_float_attr *floats;  /* nfloat */
    struct w3dc_sc3dmc_int_attr *ints;      /* nint */

    /* Header, filled by the decoder. */
    enum w3dc_sc3dmc_stream_type stream_type;
    uint32_t stream_size;
    uint32_t encode_mode;       /* 2 */
    float crease_angle;
    uint32_t flags;
    int triangle_order_coded;
    float coord_min[3], coord_max[3];
    uint32_t coord_qbits, coord_pred;
    float normal_min[3], normal_max[3];
    uint32_t normal_qbits, normal_pred;
    uint32_t connectivity_bytes, coord_bytes, normal_bytes;

    /* Decoder bookkeeping for w3dc_sc3dmc_mesh_free. */
    void *block;
    struct w3dc_sc3dmc_allocator allocator;
};

/* Reads the header (and the connectivity mask byte) only.  Checks the start
 * code, the stream size against `size`, the counts against `limits` (NULL =
 * W3DC_SC3DMC_LIMITS_DEFAULT) and the stream size (a vertex or triangle
 * costs at least one bit), and computes the memory a decode needs.
 * err may be NULL. */
int w3dc_sc3dmc_probe(const void *data, size_t size,
                      const struct w3dc_sc3dmc_limits *limits,
                      struct w3dc_sc3dmc_info *info,
                      struct w3dc_sc3dmc_error *err);

/* Decodes a whole stream into *mesh.  The output arrays are one block from
 * `allocator` (NULL = libc) of info.output_bytes; scratch memory (also from
 * the allocator) is released before returning.  On failure *mesh holds no
 * memory.  Free a decoded mesh with w3dc_sc3dmc_mesh_free. */
int w3dc_sc3dmc_decode(const void *data, size_t size,
                       const struct w3dc_sc3dmc_limits *limits,
                       const struct w3dc_sc3dmc_allocator *allocator,
                       struct w3dc_sc3dmc_mesh *mesh,
                       struct w3dc_sc3dmc_error *err);

/* Releases what w3dc_sc3dmc_decode allocated; the struct is zeroed.
 * NULL or an already freed mesh is fine. */
void w3dc_sc3dmc_mesh_free(struct w3dc_sc3dmc_mesh *mesh);

/* Encoder parameters; W3DC_SC3DMC_ENCODE_DEFAULTS = the reference test app
 * (-qc 12 -qn 10 -pc 5 -pn 6 -qm 1, binary). */
struct w3dc_sc3dmc_encode_params {
    uint32_t coord_qbits;       /* 1..30 */
    uint32_t normal_qbits;      /* 1..30 (mode 6 codes qbits + 1 bits) */
    uint32_t coord_pred;        /* 0, 1 or 5 */
    uint32_t normal_pred;       /* 0, 1, 5 or 6 */
    int qmode;                  /* enum w3dc_sc3dmc_qmode (0..2) */
    enum w3dc_sc3dmc_stream_type stream_type;
    float crease_angle;         /* 30 */
    uint32_t flags;             /* 0x0F */
    /* Called once per warning (dropped triangle, oversized fan); may be
     * NULL. */
    void (*warn)(void *user, const char *message);
    void *warn_user;
};
#define W3DC_SC3DMC_ENCODE_DEFAULTS                                             \
    { 12, 10, 5, 6, W3DC_SC3DMC_QMODE_MAX_ALL, W3DC_SC3DMC_BINARY, 30.0f, 0x0F, \
      NULL, NULL }

/* What the encoder changed in its input. */
struct w3dc_sc3dmc_encode_report {
    uint32_t dropped_triangles;  /* triangles repeating a vertex index */
    uint32_t large_fans;         /* fans of > 256 triangles (the reference
                                    encoder corrupts these) */
};

/* Encodes mesh into a malloc'd stream (*out, *out_size; free() it).
 * Checks the input (counts, indices < ncoord, dims, qbits, modes) and
 * returns W3DC_SC3DMC_BAD_MESH / BAD_PARAMS with err->message on bad input.
 * report and err may be NULL. */
int w3dc_sc3dmc_encode(const struct w3dc_sc3dmc_mesh *mesh,
                       const struct w3dc_sc3dmc_encode_params *params,
                       unsigned char **out, size_t *out_size,
                       struct w3dc_sc3dmc_encode_report *report,
                       struct w3dc_sc3dmc_error *err);

/* Web3DCoding Table 1 (spec/web3dcoding-seed.txt, SC3DMC.md §11): which
 * attributes carry the sub-mesh index and the bone indices/weights.
 * Either layout is recognised:
 *   literal: one float attribute (not a texcoord) of dim 1, 8 or 9;
 *   native:  int JOINT_ID dim 4 + float WEIGHT dim 4 [+ int dim 1 sub-mesh],
 *            or an int dim 1 alone (sub-mesh index).
 * -1 = absent. */
struct w3dc_sc3dmc_layout {
    uint32_t count;       /* Table 1 count: 0, 1, 8 or 9 */
    int texcoord;         /* float attribute of dim 2 used as texcoord */
    int skin_float;       /* literal layout: the float attribute */
    int joints_int;       /* native: int JOINT_ID dim 4 */
    int weights_float;    /* native: float WEIGHT dim 4 */
    int submesh_int;      /* native: int dim 1 */
};

/* Identifies the layout of a decoded mesh's attributes.  Returns
 * W3DC_SC3DMC_TOO_MANY_WEIGHTS for joint/weight attributes wider than 4,
 * W3DC_SC3DMC_NO_LAYOUT when the attributes are ambiguous. */
int w3dc_sc3dmc_layout_find(const struct w3dc_sc3dmc_mesh *mesh,
                            struct w3dc_sc3dmc_layout *layout,
                            struct w3dc_sc3dmc_error *err);

/* Per-vertex Table 1 values of a decoded mesh (layout from
 * w3dc_sc3dmc_layout_find, or NULL to find it here).  Any output array may be
 * NULL; submesh has ncoord entries, joints and weights 4 * ncoord.  Bone
 * indices are rounded to integers; weights are renormalised to sum 1; a
 * zero weight makes its bone index invalid (set to 0).  A mesh without
 * weights gets joints 0 and weights (1, 0, 0, 0); one without sub-mesh
 * index gets 0.  Errors carry the vertex number in err->item:
 * BONE_OUT_OF_RANGE (index >= nbones, nbones 0 = unchecked; or > 65535),
 * SUBMESH_OUT_OF_RANGE (index >= nsubmeshes; 0 = unchecked),
 * SHARED_VERTEX (a triangle whose vertices carry different sub-mesh indices),
 * BAD_WEIGHTS (a negative weight or all weights zero). */
int w3dc_sc3dmc_vertex_layout(const struct w3dc_sc3dmc_mesh *mesh,
                              const struct w3dc_sc3dmc_layout *layout,
                              uint32_t nbones, uint32_t nsubmeshes,
                              uint32_t *submesh, uint16_t *joints,
                              float *weights,
                              struct w3dc_sc3dmc_error *err);

#endif

/* The WebAssembly exports of the decoders: the ABI www/js/decoders/wasm.js
 * calls.  This file and wasm.c are compiled only for wasm32-wasi (make
 * builds them with the decoders' own sources into www/wasm/, see
 * docs/HACKING.md); the native library never sees them.
 *
 * Memory: JS asks for an input buffer (w3dc_wasm_alloc), writes the stream
 * into it and calls a decode.  A decode keeps its result in the module
 * until the next decode of the same kind (or the matching release), so JS
 * reads it through views of the module's memory and copies out only the
 * arrays it returns.  One call at a time: an instance is single-threaded,
 * like the JS that drives it.
 *
 * Records are structs of 32-bit fields only (pointers are 32-bit in wasm32),
 * so JS reads field k as word k of the record through one Uint32Array,
 * Int32Array or Float32Array of the memory; wasm.js names the indices.
 *
 * A failed decode returns NULL and fills the error record: the module's
 * result code and its name, the byte offset and item (vertex, triangle or
 * bone) of the C error struct, and its message ("stream truncated: ..."),
 * strings NUL-terminated. */
#ifndef W3DC_WASM_H
#define W3DC_WASM_H

#include <stddef.h>
#include <stdint.h>

#include "vbuf.h"

struct w3dc_wasm_error {
    int32_t code, offset, item;
    char name[32];      /* the code's name in its X-macro table: "TRUNCATED" */
    char message[160];  /* the C error message */
};

/* The error record of the last failure. */
const struct w3dc_wasm_error *w3dc_wasm_error(void);

void *w3dc_wasm_alloc(size_t size);
void w3dc_wasm_free(void *p);

/* ---- SC3DMC ------------------------------------------------------------ */

/* The decoded mesh (struct w3dc_sc3dmc_mesh without the encoder's and the
 * allocator's fields).  Every field of these records is 4 bytes, so field k
 * is word k; wasm.js reads them by index. */
struct w3dc_wasm_float_attr {
    uint32_t dim, type, qbits, pred, section_bytes;
    const float *data;
    float min[31], max[31];  /* dim used */
};
struct w3dc_wasm_int_attr {
    uint32_t dim, type, pred, section_bytes;
    const int32_t *data;
};
struct w3dc_wasm_mesh {
    uint32_t ncoord, nnormal, ntriangles, nfloat, nint;
    const float *coords, *normals;
    const uint32_t *triangles;
    const struct w3dc_wasm_float_attr *floats;
    const struct w3dc_wasm_int_attr *ints;
    uint32_t stream_type, stream_size, encode_mode;
    float crease_angle;
    uint32_t flags, triangle_order_coded;
    float coord_min[3], coord_max[3];
    uint32_t coord_qbits, coord_pred;
    float normal_min[3], normal_max[3];
    uint32_t normal_qbits, normal_pred;
    uint32_t connectivity_bytes, coord_bytes, normal_bytes;
};

/* Decodes data[0..size) (w3dc_sc3dmc_decode) under limits (the five fields
 * of struct w3dc_sc3dmc_limits, in order, as 32-bit words) and keeps the
 * mesh, releasing the previous one first.  Returns the mesh, or NULL with
 * the error record filled. */
const struct w3dc_wasm_mesh *w3dc_wasm_sc3dmc_decode(const void *data, size_t size,
                                                     const uint32_t *limits);
/* Releases the kept mesh (also done by the next decode). */
void w3dc_wasm_sc3dmc_release(void);

/* The mesh of a stream laid out for WebGL: decoded as above, then read by
 * the server's own code for its W3DV containers (w3dc_vbuf_layout_sc3dmc:
 * the Table 1 reading, triangles grouped by sub-mesh, the narrowest index
 * and joint types), nbones and nmaterials bounding the indices (0 =
 * unchecked).  Returns struct w3dc_vbuf_mesh (vbuf.h; 4-byte fields, read
 * by index like the records above), kept with the mesh until the next
 * decode or release, or NULL with the error record filled. */
const struct w3dc_vbuf_mesh *w3dc_wasm_sc3dmc_webgl(const void *data, size_t size,
                                                   const uint32_t *limits, uint32_t nbones,
                                                   uint32_t nmaterials);

/* ---- ANM --------------------------------------------------------------- */

struct w3dc_wasm_bone {
    int32_t id, parent;
    uint32_t skeleton;
    float xform[17];  /* struct w3dc_xform, in the TransformAtom's order */
};
struct w3dc_wasm_anm {
    uint32_t bone_count, skeleton_count, local_coordinates, tolerated;
    const struct w3dc_wasm_bone *bones;
};

/* w3dc_anm_parse(data, size, {max_bones, lenient}) into the kept skeleton
 * (replacing the previous one).  Returns it, or NULL with the error record
 * filled. */
const struct w3dc_wasm_anm *w3dc_wasm_anm_parse(const void *data, size_t size,
                                                uint32_t max_bones, int lenient);

/* ---- BBA --------------------------------------------------------------- */

/* A BBA stream decoded as its bytes arrive (bba.h's decoder behind a byte
 * buffer of its own, as bba.js Decoder does it).  The records JS reads come
 * first; `frame.updates` points at the decoder's struct w3dc_bba_update
 * array, read in place (bone and mask at bytes 0 and 2, the 16 doubles at
 * byte 8: wasm.c asserts that layout), the header's `bones` at its struct
 * w3dc_bba_bone table (id at byte 0, rotation order at byte 2, 4 bytes
 * each). */
struct w3dc_wasm_bba_frame {
    uint32_t type, skipped, key_frame_index, size, num_updates;
    const void *updates;
};
struct w3dc_wasm_bba_header {
    uint32_t coding_mode, flags, fps_num, fps_den, num_output_frames, num_bones, size;
    const void *bones;
    uint32_t nbits[6];
    float min[6][3], max[6][3];
};
struct w3dc_wasm_bba;

/* A decoder under limits (the three fields of struct w3dc_bba_limits), or
 * NULL (out of memory, error record filled). */
struct w3dc_wasm_bba *w3dc_wasm_bba_open(const uint32_t *limits);
/* Room for size more bytes after the undecoded ones: JS writes the chunk
 * there.  NULL = out of memory (error record filled). */
void *w3dc_wasm_bba_push(struct w3dc_wasm_bba *s, size_t size);
/* Decodes the next frame: 0 = a frame (s->frame; the header record is set
 * from the first call that completes it), 1 = more bytes are needed, else
 * the bba.h result code, with the error record filled; after an error every
 * call returns that code again. */
int w3dc_wasm_bba_next(struct w3dc_wasm_bba *s);
/* The end-of-stream checks of bba.js Decoder.finish: 0, or the result code
 * (TRUNCATED for a cut header or frame), with the error record filled. */
int w3dc_wasm_bba_finish(struct w3dc_wasm_bba *s);
/* Bytes pushed and not yet decoded. */
uint32_t w3dc_wasm_bba_pending(const struct w3dc_wasm_bba *s);
void w3dc_wasm_bba_close(struct w3dc_wasm_bba *s);

#endif

/* Decoded representations (docs/VBUF.md): a stream of the catalog turned
 * into the container a client maps without decoding.  .s3d → W3DV, .anm →
 * W3DS, .bba → W3DA (sampled with the shape's skeleton).  Runs on a pool
 * thread: no shared state.
 *
 * Safe on untrusted input: the stream is probed first and the decode is
 * refused, before any allocation, when it would create more vertices or
 * need more bytes than the limits allow (the reason says which, for the
 * client's 422); a stream that does not decode gives its decoder's
 * message. */
#ifndef W3DC_REPR_H
#define W3DC_REPR_H

#include <stddef.h>
#include <stdint.h>

#include "buf.h"
#include "catalog.h"
#include "stream.h"

struct w3dc_repr_limits {
    uint32_t max_vertices;
    /* Memory held at once by one decode: decoder output and scratch, the
     * container, its copy and its gzip variant (limits.decode_bytes). */
    uint64_t max_bytes;
};

/* True when files of this kind have a decoded representation here. */
int w3dc_repr_available(enum w3dc_kind kind);
/* The representation's format name ("w3dv", "w3ds"), content type and
 * cache tag (format and container version: "w3dv1"). */
const char *w3dc_repr_format(enum w3dc_kind kind);
const char *w3dc_repr_type(enum w3dc_kind kind);
const char *w3dc_repr_tag(enum w3dc_kind kind);

/* Probes an SC3DMC stream and checks that decoding it (into W3DV, or into
 * a poster's scene: the same arrays) stays within limits.  Returns 0, or
 * 422 with the reason for the client in msg ("the mesh has N vertices,
 * over the server's limit", "decoding holds N bytes at once, over ...", or
 * the decoder's message for a stream that does not probe). */
int w3dc_repr_mesh_check(const unsigned char *data, size_t size,
                         const struct w3dc_repr_limits *limits, char *msg, size_t msgsize);

/* What a representation is made from. */
struct w3dc_repr_input {
    enum w3dc_kind kind;
    const unsigned char *data;       /* the stream */
    size_t size;
    const unsigned char *skeleton;   /* an animation's .anm */
    size_t skeleton_size;
    uint32_t nbones, nmaterials;     /* bound a mesh's joint and sub-mesh
                                        indices (0 = unchecked) */
    struct w3dc_stream *stream;      /* NULL, or where an animation's
                                        container is published as its
                                        frames are made (stream.h) */
};

/* Builds the representation of in.  Returns 0 with *out (one reference),
 * or the HTTP status of the failure (422: the stream is corrupt or over a
 * limit; 500: memory) with a message for the client in msg. */
int w3dc_repr_build(const struct w3dc_repr_input *in, const struct w3dc_repr_limits *limits,
                    struct w3dc_buf **out, char *msg, size_t msgsize);

#endif

/* ANM, the Web3DCoding skeleton file (spec/ANM.md §4): the bone hierarchy
 * and its initial (bind) pose, as big-endian atoms.
 *
 *   w3dc_anm_probe      counts the bones, so the caller can allocate them
 *   w3dc_anm_parse      reads the atoms into caller memory and validates them
 *   w3dc_anm_validate   the checks of ANM.md §4.2 step 4 on any w3dc_anm
 *   w3dc_anm_hierarchy  parent indices and a parents-first order
 *   w3dc_anm_bind       local, global and inverse bind matrices (BBA.md §6.3-6.4)
 *   w3dc_anm_write      the bytes of ANM.md §4.3
 *
 * Safety contract: probe and parse are safe on untrusted input.  They never
 * read outside [data, data + size), check each atom's size against its
 * parent's before reading it, cap the bone count by the caller's limit before
 * the caller allocates, and return a distinct result code with a message
 * naming the byte offset and the field.  Nothing here allocates.
 *
 * Thread safety: no global state; every call is reentrant. */
#ifndef W3DC_ANM_H
#define W3DC_ANM_H

#include <stddef.h>
#include <stdint.h>

#include "xform.h"

/* Result codes, 0 = ok.  X(NAME, message). */
#define W3DC_ANM_RESULTS(X)                                                    \
    X(OK, "ok")                                                                \
    X(TRUNCATED, "the data ends inside an atom")                               \
    X(BAD_TAG, "unexpected atom type")                                         \
    X(BAD_SIZE, "an atom size disagrees with its parent or its content")       \
    X(TRAILING_BYTES, "bytes after the AnimationAtom")                         \
    X(BAD_LOCAL_COORDINATES, "localCoordinates is neither 0 nor 1")            \
    X(BAD_SKELETON_COUNT, "numSkeletons disagrees with the SkeletonAtoms")     \
    X(NO_BONES, "a skeleton has no bones")                                     \
    X(OVER_LIMIT, "more bones than the caller's limit")                        \
    X(BAD_BONE_ID, "a boneID is outside 0..1023")                              \
    X(DUPLICATE_BONE_ID, "two bones have the same boneID")                     \
    X(BAD_PARENT, "a parentID names no other bone of the skeleton")            \
    X(CYCLE, "the parent links form a cycle")                                  \
    X(BAD_VALUE, "a transform field is not finite")                            \
    X(SINGULAR, "a bone matrix cannot be inverted")                            \
    X(BUFFER_TOO_SMALL, "the output buffer is too small")

enum w3dc_anm_result {
#define W3DC_ANM__ENUM(name, msg) W3DC_ANM_##name,
    W3DC_ANM_RESULTS(W3DC_ANM__ENUM)
#undef W3DC_ANM__ENUM
    W3DC_ANM_RESULT_COUNT
};

/* The message of a result code (a static string; "unknown result" for codes
 * outside the enum). */
const char *w3dc_anm_strerror(int result);

/* Details of a failure. */
struct w3dc_anm_error {
    int result;        /* the returned code */
    size_t offset;     /* byte offset of the field (parse), or W3DC_ANM_NO_OFFSET */
    long bone;         /* index of the bone concerned, or -1 */
    char message[160]; /* "SkeletonAtom.numBones at offset 27: 0 ..." */
};
#define W3DC_ANM_NO_OFFSET ((size_t)-1)

/* ANM.md §4: the tags are three ASCII bytes; the header is 11 bytes; a
 * TransformAtom is 11 + 17 * 4 bytes; a bone record adds boneID and parentID. */
#define W3DC_ANM_TAG_ANIMATION 0x414E4Du /* 'ANM' */
#define W3DC_ANM_TAG_SKELETON 0x534B4Cu  /* 'SKL' */
#define W3DC_ANM_TAG_TRANSFORM 0x545246u /* 'TRF' */
#define W3DC_ANM_HEADER_SIZE 11u
#define W3DC_ANM_TRANSFORM_SIZE 79u
#define W3DC_ANM_BONE_RECORD_SIZE 87u
/* boneIDs are unique in 0..1023 (BIFS 10-bit quantiser, ANM.md §1), so no
 * file holds more bones than this. */
#define W3DC_ANM_MAX_BONE_ID 1023
#define W3DC_ANM_MAX_BONES 1024u
#define W3DC_ANM_NO_PARENT (-1)

struct w3dc_anm_options {
    /* Cap on the number of bones; 0 = W3DC_ANM_MAX_BONES. */
    uint32_t max_bones;
    /* 0 = strict (ANM.md §4.2 as written for our writers).  1 = the lenient
     * reader of §4.2 for legacy files: little-endian files are recognised by
     * their size field, tags are not checked (atoms are identified by
     * position), bytes after the AnimationAtom or after a skeleton's bones
     * are skipped, fewer skeletons than numSkeletons are accepted, and a
     * parentID naming the bone itself or no bone of its skeleton makes the
     * bone a root (A9).  Each leniency used sets a bit in w3dc_anm.tolerated. */
    int lenient;
};

/* What a lenient parse let through (bits of w3dc_anm.tolerated). */
enum {
    W3DC_ANM_TOLERATED_LITTLE_ENDIAN = 1 << 0,
    W3DC_ANM_TOLERATED_TAGS = 1 << 1,           /* an atom had another tag */
    W3DC_ANM_TOLERATED_TRAILING_BYTES = 1 << 2, /* after an atom's content */
    W3DC_ANM_TOLERATED_SKELETON_COUNT = 1 << 3, /* fewer than numSkeletons */
    W3DC_ANM_TOLERATED_PARENTS = 1 << 4,        /* a bad parent became a root */
};

struct w3dc_anm_bone {
    int32_t id;      /* boneID, 0..1023, unique in the file */
    int32_t parent;  /* parentID: a boneID of the same skeleton, or -1 (root) */
    uint32_t skeleton; /* index of the SkeletonAtom the bone is in */
    struct w3dc_xform xform; /* the TransformAtom's 17 fields */
};

/* A skeleton file.  Bones are in file order, so `skeleton` never decreases
 * and every skeleton 0..skeleton_count-1 has at least one bone. */
struct w3dc_anm {
    struct w3dc_anm_bone *bones;
    size_t bone_count;
    uint32_t skeleton_count;
    uint8_t local_coordinates; /* 1: transforms relative to the parent; 0: to the root */
    unsigned tolerated;        /* W3DC_ANM_TOLERATED_* (lenient parse only) */
};

/* Walks the atoms and counts the bones (*bone_count; may be NULL) without
 * storing them: every check of w3dc_anm_parse on the structure, including
 * the limit, but not the validation of ids and parents.  opt may be NULL
 * (strict, W3DC_ANM_MAX_BONES); err may be NULL. */
int w3dc_anm_probe(const void *data, size_t size, const struct w3dc_anm_options *opt,
                   size_t *bone_count, struct w3dc_anm_error *err);

/* Reads the file into *anm with its bones in bones[0..capacity) (capacity
 * from w3dc_anm_probe; a smaller one gives W3DC_ANM_OVER_LIMIT), then
 * validates it (w3dc_anm_validate).  On failure *anm is zeroed. */
int w3dc_anm_parse(const void *data, size_t size, const struct w3dc_anm_options *opt,
                   struct w3dc_anm_bone *bones, size_t capacity, struct w3dc_anm *anm,
                   struct w3dc_anm_error *err);

/* Checks any skeleton (parsed or built by a tool): localCoordinates 0 or 1;
 * 1..W3DC_ANM_MAX_BONES bones; skeleton indices as w3dc_anm describes;
 * boneIDs in 0..1023 and unique; each parent a different bone of the same
 * skeleton or -1; no cycles; finite transform fields.  err may be NULL. */
int w3dc_anm_validate(const struct w3dc_anm *anm, struct w3dc_anm_error *err);

/* Validates, then fills parent_index[i] (the index in bones[] of bone i's
 * parent, -1 for a root) and order[] (every bone index once, parents before
 * children, otherwise in file order).  Each array holds bone_count entries;
 * either may be NULL. */
int w3dc_anm_hierarchy(const struct w3dc_anm *anm, int32_t *parent_index, uint32_t *order,
                       struct w3dc_anm_error *err);

/* The bind pose (BBA.md §6.3-6.4), each array indexed like bones[]:
 * local[i] the bone's matrix relative to its parent, global[i] relative to
 * the model, inverse_bind[i] = global[i]^-1.  With local_coordinates = 1 the
 * file holds local transforms (global = global[parent] · local); with 0 it
 * holds global ones (local = global[parent]^-1 · global).  Validates first;
 * W3DC_ANM_SINGULAR names a bone whose matrix has no inverse (a zero scale).
 * All three arrays are needed (local coordinates 0 uses the inverses). */
int w3dc_anm_bind(const struct w3dc_anm *anm, w3dc_mat4 *local, w3dc_mat4 *global,
                  w3dc_mat4 *inverse_bind, struct w3dc_anm_error *err);

/* The size of the file w3dc_anm_write produces (anm must be valid). */
size_t w3dc_anm_write_size(const struct w3dc_anm *anm);

/* Writes a valid skeleton as ANM.md §4.3 says: big-endian, tags 'ANM' 'SKL'
 * 'TRF', atom ids 1, 2, 3... in file order, bones in array order.  The
 * fields are written as given (writers should give localCoordinates 1, roots
 * -1 and parents first; w3dc_anm_validate does not demand the order).
 * Returns W3DC_ANM_BUFFER_TOO_SMALL when capacity < w3dc_anm_write_size, or
 * the w3dc_anm_validate code of an invalid skeleton; *written may be NULL. */
int w3dc_anm_write(const struct w3dc_anm *anm, void *out, size_t capacity, size_t *written,
                   struct w3dc_anm_error *err);

#endif

/* Poses: what a BBA stream does to an ANM skeleton (BBA.md §5.4-5.6, §6).
 *
 *   w3dc_pose_skeleton   an ANM skeleton ready for posing: hierarchy order,
 *                        boneID map, initial pose, inverse bind matrices
 *   w3dc_pose_clip       the key poses of one BBA stream, built frame by
 *                        frame (streaming) or from a whole stream
 *   w3dc_pose_clip_sample    the pose at any (fractional) output frame:
 *                        key-frame interpolation of §5.6
 *   w3dc_pose_matrices   local -> global -> skinning matrices (§6.1-6.4)
 *   w3dc_pose_skin       CPU linear blend skinning, 4 weights (§6.5)
 *
 * Timing (§5.6): output frame j is shown at t = j * fps_den / fps_num.  The
 * pose between two output frames (a fractional frame position) follows the
 * same rule as the frames a keyFrameIndex interpolates: positions are
 * located on the key timeline and the two surrounding keys are blended with
 * linear interpolation of translation, scale and center and shortest-arc
 * slerp of rotation and scaleOrientation.  So sampling frame 2.5 between
 * two keys 0 and 5 gives alpha = 0.5, exactly like keyFrameIndex = 4 would.
 * Looping (w3dc_pose_clip_frame_at): the clip repeats every numOutputFrames
 * frames; from the last frame it jumps back to frame 0 without
 * interpolation (§5.6's recommended wrap).  Without looping the time is
 * clamped to [0, last frame].
 *
 * Initial pose (§5.4): every bone starts from its ANM TransformAtom, with
 * the Euler triple derived from the axis-angle rotation in the bone's
 * rotationOrder; every I-frame returns to it.  The first key of a stream is
 * interpolated from the initial pose when its keyFrameIndex is not 0.
 * Bones of the BBA table missing from the ANM are ignored (counted in
 * clip->unknown_bones); ANM bones the stream never names keep their
 * initial pose.
 *
 * Safety: a clip is built from decoded frames (bba.h checks the bytes);
 * the pose functions never fail on any finite input.  Thread safety: a
 * skeleton and a finished clip are read-only and may be shared; building a
 * clip is one thread's business. */
#ifndef W3DC_POSE_H
#define W3DC_POSE_H

#include <stddef.h>
#include <stdint.h>

#include "anm.h"
#include "bba.h"
#include "xform.h"

/* Result codes, 0 = ok.  X(NAME, message). */
#define W3DC_POSE_RESULTS(X)                                                   \
    X(OK, "ok")                                                                \
    X(BAD_SKELETON, "the skeleton is invalid (see anm_result)")                \
    X(BAD_STREAM, "the BBA stream is invalid (see bba_result)")                \
    X(OVER_LIMIT, "the clip has more key frames than the caller's limit")      \
    X(NO_MEMORY, "out of memory")

enum w3dc_pose_result {
#define W3DC_POSE__ENUM(name, msg) W3DC_POSE_##name,
    W3DC_POSE_RESULTS(W3DC_POSE__ENUM)
#undef W3DC_POSE__ENUM
    W3DC_POSE_RESULT_COUNT
};

/* The message of a result code (static; "unknown result" outside the enum). */
const char *w3dc_pose_strerror(int result);

/* Details of a failure: the underlying module's code. */
struct w3dc_pose_error {
    int result;       /* the returned code */
    int anm_result;   /* BAD_SKELETON: enum w3dc_anm_result */
    int bba_result;   /* BAD_STREAM: enum w3dc_bba_result */
    uint32_t frame;   /* BAD_STREAM: number of the frame (0 = the header) */
};

/* A bone's local transform fields in interpolation form: rotation and
 * scaleOrientation as unit quaternions (x, y, z, w). */
struct w3dc_pose_trs {
    double translation[3];
    double rotation[4];
    double scale[3];
    double scale_orientation[4];
    double center[3];
};

struct w3dc_pose_skeleton {
    const struct w3dc_anm *anm;     /* not owned; must outlive the skeleton */
    size_t bone_count;              /* anm->bone_count */
    int32_t *parent;                /* parent index per bone, -1 = root */
    uint32_t *order;                /* parents before children */
    struct w3dc_pose_trs *initial;  /* the ANM pose (local fields) */
    w3dc_mat4 *inverse_bind;        /* (global initial)^-1 */
    uint16_t by_id[W3DC_ANM_MAX_BONE_ID + 1];  /* boneID -> index, or
                                                  W3DC_POSE_NO_BONE */
};
#define W3DC_POSE_NO_BONE 0xFFFFu

/* Prepares anm (which must stay alive).  With localCoordinates = 0 the
 * global transforms are turned into local ones (§6.3: translation, rotation
 * and scale of local = global[parent]^-1 · global; center 0,
 * scaleOrientation identity).  err may be NULL. */
int w3dc_pose_skeleton_init(struct w3dc_pose_skeleton *s, const struct w3dc_anm *anm,
                            struct w3dc_pose_error *err);
void w3dc_pose_skeleton_free(struct w3dc_pose_skeleton *s);

/* One BBA stream's key poses.  The caller allocates the struct; fields are
 * read-only for the caller. */
struct w3dc_pose_clip {
    const struct w3dc_pose_skeleton *skeleton;  /* not owned */
    uint32_t fps_num, fps_den;
    uint32_t num_keys;           /* decoded I/P frames */
    uint32_t num_frames;         /* output frames: last key frame + 1 */
    uint32_t *key_frame;         /* num_keys: output frame of each key */
    struct w3dc_pose_trs *keys;  /* num_keys x bone_count */
    uint32_t unknown_bones;      /* BBA bones with no ANM bone */
    /* private: the decoder's running state */
    uint32_t capacity;
    uint32_t max_keys;
    uint16_t *bone_of;           /* BBA bone index -> skeleton bone */
    uint8_t *order_of;           /* skeleton bone -> Euler order */
    double (*fields)[W3DC_BBA_NUM_COMPONENTS];  /* bone_count, current key */
    double (*initial_fields)[W3DC_BBA_NUM_COMPONENTS];
};

/* Starts an empty clip for the stream of `header` (bone table, frame rate).
 * max_keys caps the key frames (0 = no cap but memory).  err may be NULL. */
int w3dc_pose_clip_init(struct w3dc_pose_clip *clip, const struct w3dc_pose_skeleton *s,
                        const struct w3dc_bba_header *header, uint32_t max_keys,
                        struct w3dc_pose_error *err);

/* Applies a decoded frame (w3dc_bba_decode_frame) and appends its key.
 * Skipped frames are ignored. */
int w3dc_pose_clip_add_frame(struct w3dc_pose_clip *clip, const struct w3dc_bba_frame *frame,
                             struct w3dc_pose_error *err);

/* Decodes a whole stream (w3dc_bba_validate's checks) into a new clip.
 * limits NULL = W3DC_BBA_LIMITS_DEFAULT; max_output_frames also caps the
 * keys.  On failure the clip holds no memory. */
int w3dc_pose_clip_decode(struct w3dc_pose_clip *clip, const struct w3dc_pose_skeleton *s,
                          const void *data, size_t size, const struct w3dc_bba_limits *limits,
                          struct w3dc_pose_error *err);

void w3dc_pose_clip_free(struct w3dc_pose_clip *clip);

/* The output-frame position of time t seconds: t * fps_num / fps_den, then
 * wrapped into [0, num_frames) when loop (a position past the last frame
 * holds it: no interpolation back to frame 0), else clamped to
 * [0, num_frames - 1]. */
double w3dc_pose_clip_frame_at(const struct w3dc_pose_clip *clip, double t, int loop);

/* The pose (bone_count entries, skeleton order) at output-frame position
 * `frame` (clamped to [0, num_frames - 1]; integer positions are the output
 * frames of §5.6).  A clip without keys gives the initial pose. */
void w3dc_pose_clip_sample(const struct w3dc_pose_clip *clip, double frame,
                           struct w3dc_pose_trs *pose);

/* Blend between two poses: linear for translation, scale and center,
 * shortest-arc slerp (normalised lerp below 1e-6 rad) for the rotations. */
void w3dc_pose_interpolate(const struct w3dc_pose_trs *a, const struct w3dc_pose_trs *b,
                           double alpha, struct w3dc_pose_trs *out);

/* The local matrix of a pose entry: T·C·R·SO·S·SO^-1·C^-1 (§6.1). */
w3dc_mat4 w3dc_pose_local_matrix(const struct w3dc_pose_trs *bone);

/* Matrices of a pose: global[i] (model space, G = G[parent] · L) and, if
 * skin is not NULL, skin[i] = global[i] · inverse_bind[i] (identity at the
 * initial pose).  Arrays of bone_count entries. */
void w3dc_pose_matrices(const struct w3dc_pose_skeleton *s, const struct w3dc_pose_trs *pose,
                        w3dc_mat4 *global, w3dc_mat4 *skin);

/* Normal matrices of skinning matrices: (K^-1)^T, upper 3x3 (a singular K
 * gives its own 3x3).  n entries. */
void w3dc_pose_normal_matrices(const w3dc_mat4 *skin, size_t n, w3dc_mat4 *normal);

/* Linear blend skinning (§6.5) of `count` vertices: position and (when both
 * normal arrays are given) normal, 3 floats each.  joints/weights: 4 per
 * vertex; joints are boneIDs (looked up in s->by_id); a zero weight or a
 * boneID the skeleton lacks drops its slot; the others are divided by their
 * sum; a vertex with no valid slot is copied unchanged.  Normals are
 * normalised.  skin and normal as from w3dc_pose_matrices and
 * w3dc_pose_normal_matrices.  Returns the number of dropped slots with a
 * non-zero weight (unknown boneIDs, for a warning).  Outputs may alias
 * inputs. */
size_t w3dc_pose_skin(const struct w3dc_pose_skeleton *s, const w3dc_mat4 *skin,
                      const w3dc_mat4 *normal, size_t count, const float *positions,
                      const float *normals, const uint16_t *joints, const float *weights,
                      float *out_positions, float *out_normals);

#endif

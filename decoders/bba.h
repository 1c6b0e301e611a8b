/* BBA bone-animation stream codec: "W3DC-BBA v1" (../shared/spec/BBA.md §5).
 *
 * A stream is a header (frame rate, bone table with boneIDs and Euler
 * rotation orders, quantisers) followed by frames.  A frame is a list of
 * (bone, mask, values): the mask says which of the 16 elementary components
 * of the bone's local transform the frame sets (BBA.md §5.3).  This module is
 * the bitstream layer only: it turns bytes into such frames and back, in both
 * coding modes (0: raw float32; 1: quantised + predictive + adaptive
 * arithmetic coded, §5.3-5.5).  What the values mean for a skeleton (initial
 * pose, key-frame interpolation, matrices, skinning) is pose.h.
 *
 * Decoding is incremental: w3dc_bba_decoder_init reads the header, then each
 * w3dc_bba_decode_frame call decodes the next frame from the bytes it is
 * given and says how many it used.  W3DC_BBA_NEED_MORE means "the frame is
 * not complete yet, call again with more bytes" (a streaming client feeds
 * what has arrived); every other non-zero result means the stream is
 * corrupt or over a limit.  At the end of the data, w3dc_bba_decoder_finish
 * runs the end-of-stream checks (at least one frame, numOutputFrames).
 *
 * Safety contract: w3dc_bba_probe, w3dc_bba_decoder_init,
 * w3dc_bba_decode_frame, w3dc_bba_decoder_finish and w3dc_bba_validate are
 * safe on untrusted input: they never read outside [data, data + size),
 * check the bone count against the caller's limits before allocating, check
 * a frame's size against the limits before waiting for its bytes, and return
 * a distinct result code for every check of BBA.md §5.7.  Decoded values
 * are always finite (non-finite floats are refused, W3DC_BBA_NOT_FINITE).
 *
 * The encoder (w3dc_bba_encoder_*) checks its input with the same rules, so
 * it never writes a stream this decoder refuses.  w3dc_bba_encode_animation
 * on top of it turns sampled bone transforms into a stream (the path of
 * `w3dc pack`).
 *
 * Thread safety: no global state; a decoder or encoder is used by one thread
 * at a time. */
#ifndef W3DC_BBA_H
#define W3DC_BBA_H

#include <stddef.h>
#include <stdint.h>

/* Result codes, 0 = ok.  X(NAME, message). */
#define W3DC_BBA_RESULTS(X)                                                     \
    X(OK, "ok")                                                                 \
    X(NEED_MORE, "more bytes are needed to complete the header or frame")       \
    X(BAD_MAGIC, "not a BBA stream (magic is not 'BBA1')")                      \
    X(BAD_VERSION, "unsupported BBA version (not 1)")                           \
    X(BAD_CODING_MODE, "unsupported coding mode (not 0 or 1)")                  \
    X(BAD_FRAME_RATE, "frame rate numerator or denominator is 0")               \
    X(NO_BONES, "the bone table is empty (numBones = 0)")                       \
    X(TOO_MANY_BONES, "more than 1024 bones")                                   \
    X(BONE_ID_RANGE, "a boneID is above 1023")                                  \
    X(DUPLICATE_BONE_ID, "a boneID appears twice in the bone table")            \
    X(ROTATION_ORDER, "a rotationOrder is above 23")                            \
    X(NBITS_RANGE, "a quantiser has more than 24 bits")                         \
    X(DISABLED_CLASS, "a mask bit is set for a class with nbits = 0")           \
    X(TOO_MANY_UPDATES, "numUpdatedBones is above numBones")                    \
    X(BONE_INDEX_RANGE, "a boneIndex is not in the bone table")                 \
    X(DUPLICATE_BONE_INDEX, "a boneIndex appears twice in one frame")           \
    X(TRUNCATED, "a frame runs past the end of the stream")                     \
    X(FRAME_SIZE, "frameSize disagrees with the frame's contents")              \
    X(RESIDUAL, "a predictive residual leaves the quantiser range")             \
    X(FIRST_NOT_INTRA, "the first frame is not an I-frame")                     \
    X(NO_FRAMES, "the stream has no frame")                                     \
    X(OUTPUT_FRAMES, "numOutputFrames differs from the frames decoded")         \
    X(NOT_FINITE, "a value or quantiser bound is not a finite number")          \
    X(OVER_BONE_LIMIT, "more bones than the caller's limit")                    \
    X(OVER_FRAME_LIMIT, "more output frames than the caller's limit")           \
    X(OVER_BYTE_LIMIT, "a frame is larger than the caller's limit")             \
    X(BAD_ARGUMENT, "invalid encoder input")                                    \
    X(NO_MEMORY, "out of memory")

enum w3dc_bba_result {
#define W3DC_BBA__ENUM(name, msg) W3DC_BBA_##name,
    W3DC_BBA_RESULTS(W3DC_BBA__ENUM)
#undef W3DC_BBA__ENUM
    W3DC_BBA_RESULT_COUNT
};

/* The message of a result code (static; "unknown result" outside the enum). */
const char *w3dc_bba_strerror(int result);

#define W3DC_BBA_MAX_BONES 1024    /* numBones, BBA.md §5.7 */
#define W3DC_BBA_MAX_BONE_ID 1023  /* SBBone.boneID range, §1.2 */
#define W3DC_BBA_MAX_NBITS 24      /* §5.2 */
#define W3DC_BBA_NUM_ORDERS 24     /* Shoemake EulOrd codes 0..23, §6.2 */

/* The 16 elementary components in canonical order (BBA.md §5.3); a mask has
 * bit (1 << W3DC_BBA_<component>) set for each component a frame carries. */
enum w3dc_bba_component {
    W3DC_BBA_TX, W3DC_BBA_TY, W3DC_BBA_TZ,     /* translation */
    W3DC_BBA_R1, W3DC_BBA_R2, W3DC_BBA_R3,     /* Euler angles (radians) */
    W3DC_BBA_SX, W3DC_BBA_SY, W3DC_BBA_SZ,     /* scale */
    W3DC_BBA_SOX, W3DC_BBA_SOY, W3DC_BBA_SOZ,  /* scaleOrientation axis */
    W3DC_BBA_SOA,                              /* scaleOrientation angle */
    W3DC_BBA_CX, W3DC_BBA_CY, W3DC_BBA_CZ,     /* center */
    W3DC_BBA_NUM_COMPONENTS
};

/* Component classes, each with one quantiser in mode 1 (§5.2). */
enum w3dc_bba_class {
    W3DC_BBA_CLASS_T,    /* translation, linear per axis */
    W3DC_BBA_CLASS_R,    /* Euler angles, periodic over [-pi, pi) */
    W3DC_BBA_CLASS_S,    /* scale, linear per axis */
    W3DC_BBA_CLASS_SOA,  /* scaleOrientation axis, linear over [-1, 1] */
    W3DC_BBA_CLASS_SOR,  /* scaleOrientation angle, periodic */
    W3DC_BBA_CLASS_C,    /* center, linear per axis */
    W3DC_BBA_NUM_CLASSES
};

/* The class of a component (enum w3dc_bba_component -> w3dc_bba_class). */
enum w3dc_bba_class w3dc_bba_component_class(enum w3dc_bba_component c);

enum w3dc_bba_coding_mode { W3DC_BBA_RAW = 0, W3DC_BBA_CODED = 1 };
enum w3dc_bba_frame_type { W3DC_BBA_FRAME_I = 0, W3DC_BBA_FRAME_P = 1 };

struct w3dc_bba_bone {
    uint16_t id;              /* boneID, 0..1023, as in the ANM */
    uint8_t rotation_order;   /* Shoemake EulOrd code 0..23 (§6.2) */
};

/* Mode 1 quantisers.  min/max are read for the linear classes with per-axis
 * ranges (T, S, C) and ignored for the others; nbits 0 = class unused. */
struct w3dc_bba_quant {
    uint8_t nbits[W3DC_BBA_NUM_CLASSES];
    float min[W3DC_BBA_NUM_CLASSES][3];
    float max[W3DC_BBA_NUM_CLASSES][3];
};

struct w3dc_bba_header {
    uint8_t coding_mode;        /* enum w3dc_bba_coding_mode */
    uint16_t flags;             /* reserved: written 0, ignored on read */
    uint32_t fps_num, fps_den;  /* output frame rate fps_num / fps_den */
    uint32_t num_output_frames; /* after interpolation; 0 = unknown (live) */
    uint16_t num_bones;         /* 1..1024 */
    struct w3dc_bba_bone bones[W3DC_BBA_MAX_BONES];
    struct w3dc_bba_quant quant; /* coding_mode 1 only */
    size_t size;                /* bytes of the header in the stream */
};

/* Caps checked before allocation or before waiting for bytes. */
struct w3dc_bba_limits {
    uint32_t max_bones;          /* numBones */
    uint32_t max_output_frames;  /* numOutputFrames and the running count */
    uint32_t max_frame_bytes;    /* frameSize of one frame */
};
/* Defaults: every legal bone table, 2^24 output frames (over 6 days at
 * 30 fps), 16 MiB per frame (a raw frame of 1024 bones is < 70 KiB). */
#define W3DC_BBA_LIMITS_DEFAULT { W3DC_BBA_MAX_BONES, 1u << 24, 16u << 20 }

/* One bone's part of a frame: the components of `mask` are set to
 * value[component] (absolute values of the local SBBone fields, §4.3); the
 * other entries of value[] are unspecified. */
struct w3dc_bba_update {
    uint16_t bone;   /* index in the header's bone table */
    uint16_t mask;   /* bit c set = component c present */
    double value[W3DC_BBA_NUM_COMPONENTS];
};

struct w3dc_bba_frame {
    uint8_t type;                /* enum w3dc_bba_frame_type, or a reserved
                                    type when `skipped` */
    int skipped;                 /* unknown frameType: skipped by its size
                                    (§5.7 says warn); no updates */
    uint16_t key_frame_index;    /* frames interpolated before this key */
    uint16_t num_updates;
    struct w3dc_bba_update *updates;  /* decoder: owned by the decoder, valid
                                         until its next call */
};

/* Reads the header only; no allocation.  W3DC_BBA_NEED_MORE when `size`
 * ends inside the header (header->size is then not set).  limits NULL =
 * W3DC_BBA_LIMITS_DEFAULT. */
int w3dc_bba_probe(const void *data, size_t size,
                   const struct w3dc_bba_limits *limits,
                   struct w3dc_bba_header *header);

/* Decoder state.  The caller allocates the struct (it is large: the header
 * holds the whole bone table); its fields are private except `header`. */
struct w3dc_bba_model {
    uint16_t freq[25];
    uint16_t cum[26];
};
struct w3dc_bba_decoder {
    struct w3dc_bba_header header;
    struct w3dc_bba_limits limits;
    /* private */
    struct w3dc_bba_model models[W3DC_BBA_NUM_CLASSES];
    int32_t *qref;               /* num_bones x 16 quantised references */
    uint16_t *has_ref;           /* num_bones masks of valid qref */
    uint32_t *seen;              /* num_bones: frame number of last listing */
    struct w3dc_bba_update *updates;  /* num_bones */
    uint32_t frames;             /* I and P frames decoded */
    uint32_t output_frames;      /* sum of key_frame_index + 1 */
    int failed;                  /* a decode error: the state is lost */
};

/* Parses the header from data (the start of the stream) and allocates the
 * per-bone state with malloc: 206 bytes per bone of the table (references,
 * masks and one update each), after the bone count passed the limits.
 * *consumed = header bytes on success.  NEED_MORE when the header is
 * incomplete (nothing allocated; call again with more bytes).  On any
 * failure the decoder holds no memory. */
int w3dc_bba_decoder_init(struct w3dc_bba_decoder *dec, const void *data,
                          size_t size, const struct w3dc_bba_limits *limits,
                          size_t *consumed);

/* Decodes the frame that starts at data.  On success *consumed is the size
 * of the frame (4 + frameSize) and *frame describes it (frame->updates
 * points into the decoder).  NEED_MORE: data holds less than a whole frame;
 * nothing changed, call again when more bytes have arrived.  Any other error
 * is final: later calls return W3DC_BBA_BAD_ARGUMENT. */
int w3dc_bba_decode_frame(struct w3dc_bba_decoder *dec, const void *data,
                          size_t size, size_t *consumed,
                          struct w3dc_bba_frame *frame);

/* End-of-stream checks: NO_FRAMES, OUTPUT_FRAMES (numOutputFrames != 0 and
 * not the sum of key_frame_index + 1). */
int w3dc_bba_decoder_finish(const struct w3dc_bba_decoder *dec);

/* Releases the per-bone state; the struct may be initialised again. */
void w3dc_bba_decoder_free(struct w3dc_bba_decoder *dec);

/* Decodes a whole stream and runs every check; a frame cut by the end of
 * data is W3DC_BBA_TRUNCATED.  *frames (may be NULL) = frames decoded. */
int w3dc_bba_validate(const void *data, size_t size,
                      const struct w3dc_bba_limits *limits, uint32_t *frames);

/* A growable byte buffer for the encoder; zero-initialise it, free it with
 * w3dc_bba_buffer_free. */
struct w3dc_bba_buffer {
    unsigned char *data;
    size_t size, capacity;
};
void w3dc_bba_buffer_free(struct w3dc_bba_buffer *buf);

/* Frame-level encoder: the mirror of the decoder.  init checks the header
 * (the checks of w3dc_bba_probe; header->size is computed) and appends it to
 * out; each encode_frame appends one frame, checking it as the decoder would
 * (FIRST_NOT_INTRA, BONE_INDEX_RANGE, DUPLICATE_BONE_INDEX, TOO_MANY_UPDATES,
 * DISABLED_CLASS, NOT_FINITE).  In mode 1, values are quantised; a linear
 * value outside [min, max] is clamped.  enc->frames and enc->output_frames
 * count what was written. */
struct w3dc_bba_encoder {
    struct w3dc_bba_decoder state;  /* the same state the decoder keeps */
};
int w3dc_bba_encoder_init(struct w3dc_bba_encoder *enc,
                          const struct w3dc_bba_header *header,
                          struct w3dc_bba_buffer *out);
int w3dc_bba_encode_frame(struct w3dc_bba_encoder *enc,
                          const struct w3dc_bba_frame *frame,
                          struct w3dc_bba_buffer *out);
void w3dc_bba_encoder_free(struct w3dc_bba_encoder *enc);

/* Mode 1 (de)quantisers of §5.3, exposed for encoders that track the
 * decoder's reconstruction and for tests.  `axis` is 0..2 for T, S and C,
 * ignored for the other classes. */
uint32_t w3dc_bba_quantize(const struct w3dc_bba_quant *q,
                           enum w3dc_bba_class c, int axis, double v);
double w3dc_bba_dequantize(const struct w3dc_bba_quant *q,
                           enum w3dc_bba_class c, int axis, uint32_t index);

/* Euler angles (BBA.md §6.2): the rotation of the triple (a1, a2, a3) in
 * Shoemake order `order` (0..23), as a unit quaternion q = (x, y, z, w), and
 * back (w3dc_bba_euler_from_quat accepts any non-zero q; it returns angles
 * in [-pi, pi]). */
void w3dc_bba_euler_to_quat(unsigned order, const double angles[3],
                            double q[4]);
void w3dc_bba_euler_from_quat(unsigned order, const double q[4],
                              double angles[3]);

/* The rotation interpolation of key frames (§5.6, normative): unit
 * quaternions a and b, the shorter arc (b negated when a·b < 0), spherical
 * linear interpolation at t in [0, 1], normalised lerp when the angle
 * between them is below 1e-6 rad; out is unit length.  pose.h uses it. */
void w3dc_bba_slerp(const double a[4], const double b[4], double t, double out[4]);

/* ----------------------------------------------------------------------
 * Sampled animation -> stream (for `w3dc pack`).
 *
 * Input: for every output frame and every bone, the bone's local
 * translation, rotation (a quaternion, any sign, need not be normalised) and
 * scale, i.e. the SBBone fields a BBA frame sets.  Center and
 * scaleOrientation are never sent: they keep their ANM values, so sample
 * bones whose ANM center is 0 and scaleOrientation the identity (what
 * ANM.md §4.3 writers emit).  `initial` is the ANM pose of each bone (what a
 * decoder starts from at every I-frame, §5.4): components within tolerance
 * of it are left out of I-frames.
 *
 * Output: one output frame per sample (numOutputFrames = num_frames).
 * Frame 0 and every `intra_interval`-th frame after it are I-frames (random
 * access points); in P-frames only the components that moved by more than
 * the tolerance since the value the decoder holds are sent.  The encoder
 * follows the decoder's reconstruction (closed loop), so quantisation
 * errors do not accumulate: every decoded component of a key frame is
 * within max_error of its sample (for rotations: each Euler angle, so the
 * rotation itself is within 3 * max_error radians).
 *
 * Key-frame reduction (max_interpolated > 0): a key may leave up to that
 * many frames before it to the decoder's interpolation (keyFrameIndex,
 * §5.6) when every one of them is reproduced within max_error (translation
 * and scale per component, rotation as the angle between the interpolated
 * and the sampled rotation).  Keys are chosen greedily, as far ahead as
 * that holds, and always at frame 0, at the I-frame positions and at the
 * last frame.  0 = every frame is a key (keyFrameIndex 0).
 *
 * Mode 1 quantisers: translation and scale ranges are the per-axis min/max
 * over the samples and the initial pose; nbits per class (T, R, S) as given,
 * or, when 0, the fewest bits (at most 24) whose rounding error is at most
 * max_error / 2, so that a value sent once stays within the send tolerance
 * (max_error) while the motion drifts by another half.  With nbits given,
 * the error is max(max_error, step / 2). */
struct w3dc_bba_trs {
    double translation[3];
    double rotation[4];      /* quaternion x, y, z, w */
    double scale[3];
};

struct w3dc_bba_animation {
    uint16_t num_bones;
    const uint16_t *bone_ids;        /* num_bones boneIDs (unique, <= 1023) */
    const uint8_t *rotation_orders;  /* num_bones Euler orders, NULL = all 0 */
    const struct w3dc_bba_trs *initial;  /* num_bones (the ANM pose) */
    uint32_t num_frames;             /* >= 1 */
    const struct w3dc_bba_trs *samples;  /* num_frames x num_bones, frame
                                            after frame */
    uint32_t fps_num, fps_den;
};

enum { W3DC_BBA_T, W3DC_BBA_R, W3DC_BBA_S };  /* index of max_error, nbits */

struct w3dc_bba_encode_options {
    uint8_t coding_mode;      /* enum w3dc_bba_coding_mode */
    uint32_t intra_interval;  /* frames from one I-frame to the next; 0 = only
                                 frame 0 */
    double max_error[3];      /* T (length units), R (radians), S; > 0 */
    uint8_t nbits[3];         /* mode 1: T, R, S bits 1..24, 0 = from
                                 max_error */
    uint16_t max_interpolated; /* key-frame reduction: frames a key may leave
                                  to interpolation, 0 = none */
};
/* 1 s random access at 30 fps; 0.1 mm at metre scale, 0.001 rad, 1e-4;
 * every frame a key. */
#define W3DC_BBA_ENCODE_DEFAULTS { W3DC_BBA_CODED, 30, { 1e-4, 1e-3, 1e-4 }, { 0, 0, 0 }, 0 }

struct w3dc_bba_encode_stats {
    size_t bytes;              /* stream size */
    uint32_t i_frames, p_frames;   /* key frames of each type */
    uint32_t interpolated;         /* output frames left to interpolation */
    uint64_t values;           /* components sent */
    uint8_t nbits[3];          /* the bits used (mode 1) */
    double kbit_per_s;         /* bytes * 8 / duration / 1000 */
    double max_error[3];       /* largest decoded-minus-sample difference per
                                  class (R: Euler angle at keys, rotation
                                  angle at interpolated frames) */
};

/* Encodes anim into out (appended).  stats may be NULL.  BAD_ARGUMENT for
 * invalid options or counts; NOT_FINITE for a non-finite sample; the header
 * checks of w3dc_bba_encoder_init apply. */
int w3dc_bba_encode_animation(const struct w3dc_bba_animation *anim,
                              const struct w3dc_bba_encode_options *options,
                              struct w3dc_bba_buffer *out,
                              struct w3dc_bba_encode_stats *stats);

#endif

// The result codes of the three decoders (the C result names, with their
// messages), their error classes and their default limits: what the JS
// decoders (sc3dmc.js, anm.js, bba.js, which export them) and the
// WebAssembly ones (wasm.js) both throw and take, in a module of its own so
// that the WebAssembly path loads this instead of the JS decoders.

// The message of a result code ("unknown result" for others) in a table.
const strerrorOf = (table) => (code) => table[code] ?? 'unknown result';

// A decoder's failure: `code` (the C result name), and a message that is
// the code's, then what the decoder adds.
class DecoderError extends Error {
  constructor(strerror, code, detail) {
    super(detail ? `${strerror(code)}: ${detail}` : strerror(code));
    this.name = new.target.name;
    this.code = code;
  }
}

// ---- SC3DMC (decoders/sc3dmc.h) -------------------------------------------

const SC3DMC_RESULTS = {
  OK: 'ok',
  BAD_START_CODE: 'not an SC3DMC stream (bad start code)',
  TRUNCATED: 'stream truncated',
  BAD_STREAM_SIZE: 'header stream size differs from the data size',
  TRAILING_BYTES: 'bytes after the last section',
  BAD_ENCODE_MODE: 'encode mode is not TFAN (2)',
  BAD_HEADER: 'inconsistent header (counts, dimension or flags)',
  BAD_QBITS: 'quantisation bits out of range (1..30)',
  OVER_LIMIT: "a count exceeds the caller's limit",
  BAD_SECTION_SIZE: 'a section size field is inconsistent',
  BAD_CONNECTIVITY: 'connectivity symbols do not build a valid mesh',
  INDEX_OUT_OF_RANGE: 'a vertex or triangle index is out of range',
  BAD_PREDICTION: 'unsupported prediction mode',
  BAD_BINARIZATION: 'unsupported binarization',
  BAD_VALUE: 'a coded value is out of range',
  NO_MEMORY: 'out of memory',
  NO_LAYOUT: 'the attributes match no Table 1 layout',
  TOO_MANY_WEIGHTS: 'more than 4 bone weights per vertex',
  SHARED_VERTEX: 'a vertex is shared between sub-meshes',
  BONE_OUT_OF_RANGE: 'a bone index is out of range',
  SUBMESH_OUT_OF_RANGE: 'a sub-mesh index is out of range',
  BAD_WEIGHTS: 'a vertex has negative or all-zero weights',
};

const sc3dmcStrerror = strerrorOf(SC3DMC_RESULTS);

/** A decode failure: `code` (C result name), `offset` (byte offset in the
 * stream, or -1), `item` (vertex or triangle number, or -1). */
class Sc3dmcError extends DecoderError {
  constructor(code, detail, offset = -1, item = -1) {
    super(sc3dmcStrerror, code, detail);
    this.offset = offset;
    this.item = item;
  }
}

/** Caps on what a decode may create (W3DC_SC3DMC_LIMITS_DEFAULT); fields
 * missing from the limits given to probe or decode take these values. */
const SC3DMC_LIMITS = Object.freeze({
  maxVertices: 16 << 20,
  maxTriangles: 32 << 20,
  maxAttributes: 64,
  maxBytes: 2 * 1024 * 1024 * 1024,
  // Triangles around one vertex (the header's maxV2T): bounds the
  // prediction work to O(ntriangles x maxValence).
  maxValence: 4096,
});

// ---- ANM (decoders/anm.h) -------------------------------------------------

const ANM_RESULTS = {
  OK: 'ok',
  TRUNCATED: 'the data ends inside an atom',
  BAD_TAG: 'unexpected atom type',
  BAD_SIZE: 'an atom size disagrees with its parent or its content',
  TRAILING_BYTES: 'bytes after the AnimationAtom',
  BAD_LOCAL_COORDINATES: 'localCoordinates is neither 0 nor 1',
  BAD_SKELETON_COUNT: 'numSkeletons disagrees with the SkeletonAtoms',
  NO_BONES: 'a skeleton has no bones',
  OVER_LIMIT: "more bones than the caller's limit",
  BAD_BONE_ID: 'a boneID is outside 0..1023',
  DUPLICATE_BONE_ID: 'two bones have the same boneID',
  BAD_PARENT: 'a parentID names no other bone of the skeleton',
  CYCLE: 'the parent links form a cycle',
  BAD_VALUE: 'a transform field is not finite',
  SINGULAR: 'a bone matrix cannot be inverted',
  BUFFER_TOO_SMALL: 'the output buffer is too small',
};

const anmStrerror = strerrorOf(ANM_RESULTS);

class AnmError extends DecoderError {
  constructor(code, detail, offset = -1, bone = -1) {
    super(anmStrerror, code, detail);
    this.offset = offset;
    this.bone = bone;
  }
}

const ANM_MAX_BONES = 1024;  // ANM.md §4.2

// ---- BBA (decoders/bba.h) -------------------------------------------------

const BBA_RESULTS = {
  OK: 'ok',
  NEED_MORE: 'more bytes are needed to complete the header or frame',
  BAD_MAGIC: "not a BBA stream (magic is not 'BBA1')",
  BAD_VERSION: 'unsupported BBA version (not 1)',
  BAD_CODING_MODE: 'unsupported coding mode (not 0 or 1)',
  BAD_FRAME_RATE: 'frame rate numerator or denominator is 0',
  NO_BONES: 'the bone table is empty (numBones = 0)',
  TOO_MANY_BONES: 'more than 1024 bones',
  BONE_ID_RANGE: 'a boneID is above 1023',
  DUPLICATE_BONE_ID: 'a boneID appears twice in the bone table',
  ROTATION_ORDER: 'a rotationOrder is above 23',
  NBITS_RANGE: 'a quantiser has more than 24 bits',
  DISABLED_CLASS: 'a mask bit is set for a class with nbits = 0',
  TOO_MANY_UPDATES: 'numUpdatedBones is above numBones',
  BONE_INDEX_RANGE: 'a boneIndex is not in the bone table',
  DUPLICATE_BONE_INDEX: 'a boneIndex appears twice in one frame',
  TRUNCATED: 'a frame runs past the end of the stream',
  FRAME_SIZE: "frameSize disagrees with the frame's contents",
  RESIDUAL: 'a predictive residual leaves the quantiser range',
  FIRST_NOT_INTRA: 'the first frame is not an I-frame',
  NO_FRAMES: 'the stream has no frame',
  OUTPUT_FRAMES: 'numOutputFrames differs from the frames decoded',
  NOT_FINITE: 'a value or quantiser bound is not a finite number',
  OVER_BONE_LIMIT: "more bones than the caller's limit",
  OVER_FRAME_LIMIT: "more output frames than the caller's limit",
  OVER_BYTE_LIMIT: "a frame is larger than the caller's limit",
  BAD_ARGUMENT: 'invalid encoder input',
  NO_MEMORY: 'out of memory',
};

const bbaStrerror = strerrorOf(BBA_RESULTS);

class BbaError extends DecoderError {
  constructor(code, detail) {
    super(bbaStrerror, code, detail);
  }
}

const BBA_MAX_BONES = 1024;  // BBA.md §5.7
/** Defaults: every legal bone table, 2^24 output frames, 16 MiB a frame. */
const BBA_LIMITS = Object.freeze({ maxBones: BBA_MAX_BONES, maxOutputFrames: 2 ** 24, maxFrameBytes: 16 << 20 });

export const sc3dmc = Object.freeze({ strerror: sc3dmcStrerror, Sc3dmcError, LIMITS_DEFAULT: SC3DMC_LIMITS });
export const anm = Object.freeze({ strerror: anmStrerror, AnmError, MAX_BONES: ANM_MAX_BONES });
export const bba = Object.freeze({ strerror: bbaStrerror, BbaError, MAX_BONES: BBA_MAX_BONES, LIMITS_DEFAULT: BBA_LIMITS });

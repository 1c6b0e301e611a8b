// Readers of the decoded containers the server sends (docs/VBUF.md): W3DV
// (a mesh ready for WebGL), W3DS (a skeleton's bind pose), W3DA (an
// animation sampled per output frame).  Mirrors the read side of
// decoders/vbuf.h: readMesh, readSkeleton, readAnimation return typed-array
// views into the caller's bytes, without copying, after checking every
// offset and length against the size, the same checks in the same order as
// w3dc_vbuf_*_read.  Failures throw a VbufError whose `code` is the C result
// name ('BAD_MAGIC', 'TRUNCATED', 'BAD_LAYOUT', ...).
//
// The containers are little-endian; typed arrays use the host's order, so
// the readers refuse a big-endian host.  A Uint8Array that does not start on
// a 16-byte boundary of its buffer is copied once, so that the views are
// aligned (fetch().arrayBuffer() results always are).

const RESULTS = {
  OK: 'ok',
  BAD_MAGIC: 'not a decoded container of this kind (bad magic)',
  BAD_VERSION: 'unknown container version',
  TRUNCATED: 'container truncated',
  BAD_SIZE: 'total size field differs from the data size',
  BAD_LAYOUT: 'an array lies outside the container or is misaligned',
  BAD_FIELD: 'a header or table field has an invalid value',
  TOO_LARGE: 'the container would exceed 4 GiB',
  BAD_INPUT: 'inconsistent input arrays',
};

export function strerror(code) {
  return RESULTS[code] ?? 'unknown result';
}

export class VbufError extends Error {
  constructor(code, detail) {
    super(detail ? `${strerror(code)}: ${detail}` : strerror(code));
    this.name = 'VbufError';
    this.code = code;
  }
}

const fail = (code, detail) => { throw new VbufError(code, detail); };

export const VERSION = 1;
export const GL_UNSIGNED_BYTE = 0x1401;
export const GL_UNSIGNED_SHORT = 0x1403;
export const GL_FLOAT = 0x1406;

/** Attribute semantics of the W3DV attribute table. */
export const POSITION = 1, NORMAL = 2, TEXCOORD_0 = 3, JOINTS_0 = 4, WEIGHTS_0 = 5;
const COMPONENTS = [0, 3, 3, 2, 4, 4];
const NAMES = [null, 'positions', 'normals', 'texcoords', 'joints', 'weights'];

const MESH_HEADER = 64, SKELETON_HEADER = 32, ANIMATION_HEADER = 32, ENTRY = 16;
const LITTLE_ENDIAN = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;

// The bytes as an aligned view, and a little-endian DataView on them.
function prepare(bytes) {
  if (!(bytes instanceof Uint8Array)) {
    if (bytes instanceof ArrayBuffer) bytes = new Uint8Array(bytes);
    else throw new TypeError('vbuf: expected a Uint8Array or an ArrayBuffer');
  }
  if (!LITTLE_ENDIAN) throw new Error('vbuf: typed-array views need a little-endian host');
  if (bytes.byteOffset % 16 !== 0) bytes = bytes.slice();
  return { bytes, dv: new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength) };
}

// A region being read: 16-byte aligned and inside the container.
const regionOk = (size, offset, length) => offset % 16 === 0 && offset <= size && length <= size - offset;

// size: the container's, which is all of bytes unless only its start has
// arrived (readAnimationHeader).
function checkHeader(bytes, dv, magic, header, size = bytes.length) {
  if (bytes.length < 4) fail('TRUNCATED', `${size} bytes`);
  for (let i = 0; i < 4; i++) if (bytes[i] !== magic.charCodeAt(i)) fail('BAD_MAGIC', `expected ${magic}`);
  if (bytes.length < header) fail('TRUNCATED', `header of ${header} bytes, have ${bytes.length}`);
  const version = dv.getUint16(4, true), hsize = dv.getUint16(6, true), total = dv.getUint32(8, true);
  if (version !== VERSION) fail('BAD_VERSION', `version ${version}`);
  if (hsize < header || hsize > size) fail('BAD_FIELD', `header size ${hsize}`);
  if (total !== size) fail(total > size ? 'TRUNCATED' : 'BAD_SIZE', `total size ${total}, have ${size}`);
}

const view = (T, bytes, offset, count) => new T(bytes.buffer, bytes.byteOffset + offset, count);

/**
 * Reads a W3DV container.  Returns
 *   { vertexCount, indexCount, positions: Float32Array, normals, texcoords,
 *     weights: Float32Array | null, joints: Uint8Array | Uint16Array | null,
 *     jointsType, indices: Uint16Array | Uint32Array, indexSize,
 *     submeshes: [{ material, firstIndex, indexCount }], bboxMin, bboxMax }
 * `attributes` lists the table entries ({semantic, components, glType,
 * offset, length}) for direct upload with bufferData.
 */
export function readMesh(input) {
  const { bytes, dv } = prepare(input);
  const size = bytes.length;
  checkHeader(bytes, dv, 'W3DV', MESH_HEADER);
  const m = {
    vertexCount: dv.getUint32(12, true), indexCount: dv.getUint32(16, true),
    indexSize: bytes[20], positions: null, normals: null, texcoords: null, weights: null,
    joints: null, jointsType: 0, indices: null, submeshes: [], attributes: [],
    bboxMin: view(Float32Array, bytes, 40, 3), bboxMax: view(Float32Array, bytes, 52, 3),
  };
  const nattrs = bytes[21], nsub = dv.getUint16(22, true);
  const attrAt = dv.getUint32(24, true), subAt = dv.getUint32(28, true);
  const idxAt = dv.getUint32(32, true), idxLen = dv.getUint32(36, true);
  if ((m.indexSize !== 2 && m.indexSize !== 4) || m.indexCount % 3 !== 0 || nsub === 0 ||
      idxLen !== m.indexCount * m.indexSize || (m.indexSize === 2 && m.vertexCount > 65536))
    fail('BAD_FIELD', 'index count, index size or sub-mesh count');
  if (attrAt < dv.getUint16(6, true) || !regionOk(size, attrAt, ENTRY * nattrs) ||
      subAt < attrAt + ENTRY * nattrs || !regionOk(size, subAt, ENTRY * nsub) ||
      !regionOk(size, idxAt, idxLen))
    fail('BAD_LAYOUT', 'attribute table, sub-mesh table or index array');
  let last = 0;
  for (let i = 0; i < nattrs; i++) {
    const e = attrAt + ENTRY * i;
    const sem = bytes[e], comps = bytes[e + 1], type = dv.getUint16(e + 2, true);
    const offset = dv.getUint32(e + 4, true), length = dv.getUint32(e + 8, true);
    const unit = type === GL_FLOAT ? 4 : type === GL_UNSIGNED_SHORT ? 2 : 1;
    if (sem <= last || sem >= COMPONENTS.length || comps !== COMPONENTS[sem])
      fail('BAD_FIELD', `attribute ${i}: semantic ${sem}, ${comps} components`);
    if ((sem === JOINTS_0) !== (type !== GL_FLOAT) ||
        (sem === JOINTS_0 && type !== GL_UNSIGNED_BYTE && type !== GL_UNSIGNED_SHORT))
      fail('BAD_FIELD', `attribute ${i}: component type 0x${type.toString(16)}`);
    if (length !== m.vertexCount * comps * unit) fail('BAD_FIELD', `attribute ${i}: length ${length}`);
    if (dv.getUint32(e + 12, true) !== 0) fail('BAD_FIELD', `attribute ${i}: reserved word is not 0`);
    if (!regionOk(size, offset, length)) fail('BAD_LAYOUT', `attribute ${i} at ${offset}`);
    last = sem;
    const count = m.vertexCount * comps;
    if (sem === JOINTS_0) {
      m.jointsType = type;
      m.joints = view(type === GL_UNSIGNED_SHORT ? Uint16Array : Uint8Array, bytes, offset, count);
    } else {
      m[NAMES[sem]] = view(Float32Array, bytes, offset, count);
    }
    m.attributes.push({ semantic: sem, components: comps, glType: type, offset, length });
  }
  if (!m.positions || (m.weights === null) !== (m.jointsType === 0))
    fail('BAD_FIELD', 'no POSITION, or JOINTS_0 without WEIGHTS_0');
  for (let i = 0; i < nsub; i++) {
    const e = subAt + ENTRY * i;
    const s = { material: dv.getUint32(e, true), firstIndex: dv.getUint32(e + 4, true), indexCount: dv.getUint32(e + 8, true) };
    if (s.firstIndex > m.indexCount || s.indexCount > m.indexCount - s.firstIndex)
      fail('BAD_FIELD', `sub-mesh ${i}: indices ${s.firstIndex}+${s.indexCount}`);
    if (dv.getUint32(e + 12, true) !== 0) fail('BAD_FIELD', `sub-mesh ${i}: reserved word is not 0`);
    m.submeshes.push(s);
  }
  m.indices = view(m.indexSize === 2 ? Uint16Array : Uint32Array, bytes, idxAt, m.indexCount);
  return m;
}

/**
 * Reads a W3DS container: { boneCount, parents: Int32Array (−1 = root),
 * bindLocal: Float32Array (16 per bone), inverseBind: Float32Array }.
 */
export function readSkeleton(input) {
  const { bytes, dv } = prepare(input);
  checkHeader(bytes, dv, 'W3DS', SKELETON_HEADER);
  const n = dv.getUint32(12, true);
  const at = [0, 1, 2].map((i) => {
    const offset = dv.getUint32(16 + 4 * i, true);
    if (!regionOk(bytes.length, offset, n * (i ? 64 : 4))) fail('BAD_LAYOUT', `array ${i} at ${offset}`);
    return offset;
  });
  const parents = view(Int32Array, bytes, at[0], n);
  for (let i = 0; i < n; i++)
    if (parents[i] < -1 || parents[i] >= n || parents[i] === i) fail('BAD_FIELD', `bone ${i}: parent ${parents[i]}`);
  return { boneCount: n, parents, bindLocal: view(Float32Array, bytes, at[1], 16 * n), inverseBind: view(Float32Array, bytes, at[2], 16 * n) };
}

/**
 * Reads a W3DA container: { frameCount, boneCount, fpsNum, fpsDen,
 * local: Float32Array (frame-major, 16 floats per bone) }.
 */
export function readAnimation(input) {
  const { bytes, dv } = prepare(input);
  checkHeader(bytes, dv, 'W3DA', ANIMATION_HEADER);
  const a = animationFields(dv, bytes.length);
  a.local = view(Float32Array, bytes, a.offset, a.frameCount * a.boneCount * 16);
  return a;
}

/**
 * Reads the header of a W3DA container of which only the first bytes (the
 * 32 of the header at least) have arrived, with the checks of
 * readAnimation that the header allows, against the size it declares.
 * Returns { frameCount, boneCount, fpsNum, fpsDen, offset, size }: the
 * matrices of frame j are the 16·boneCount floats at offset + 64·boneCount·j.
 * For a container read as it arrives (decode.js W3daClip).
 */
export function readAnimationHeader(input) {
  const { bytes, dv } = prepare(input);
  if (bytes.length < ANIMATION_HEADER) fail('TRUNCATED', `header of ${ANIMATION_HEADER} bytes, have ${bytes.length}`);
  const size = dv.getUint32(8, true);
  checkHeader(bytes, dv, 'W3DA', ANIMATION_HEADER, size);
  return { ...animationFields(dv, size), size };
}

function animationFields(dv, size) {
  const a = {
    frameCount: dv.getUint32(12, true), boneCount: dv.getUint32(16, true),
    fpsNum: dv.getUint32(20, true), fpsDen: dv.getUint32(24, true), local: null,
    offset: dv.getUint32(28, true),
  };
  if (a.fpsNum === 0 || a.fpsDen === 0) fail('BAD_FIELD', `frame rate ${a.fpsNum}/${a.fpsDen}`);
  if (!regionOk(size, a.offset, a.frameCount * a.boneCount * 64)) fail('BAD_LAYOUT', `matrices at ${a.offset}`);
  return a;
}

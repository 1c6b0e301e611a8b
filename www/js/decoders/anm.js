// ANM, the Web3DCoding skeleton file (../shared/spec/ANM.md §4): the bone
// hierarchy and its initial (bind) pose, as big-endian atoms.  Mirrors
// decoders/anm.h:
//   probe(bytes, options)      -> bone count (every structural check)
//   parse(bytes, options)      -> { bones, skeletonCount, localCoordinates, tolerated }
//   validate(anm)              -> the checks of ANM.md §4.2 step 4 (throws)
//   hierarchy(anm)             -> { parentIndex: Int32Array, order: Uint32Array }
//   bind(anm)                  -> { local, global, inverseBind } (Float32Array, 16 per bone)
// A bone is { id, parent, skeleton, xform } with xform the TransformAtom's
// 17 fields as xform.js describes them.  Safe on untrusted input: every atom
// size is checked against its parent before it is read; failures throw an
// AnmError whose `code` is the C result name ('TRUNCATED', 'BAD_SIZE', ...),
// with `offset` (byte offset or -1) and `bone` (bone index or -1).

import { mat4Invert, mat4Mul, xformLocalMatrix } from './xform.js';
import * as results from './results.js';

export const { strerror, AnmError, MAX_BONES } = results.anm;

const fail = (code, detail, offset = -1, bone = -1) => { throw new AnmError(code, detail, offset, bone); };

// ANM.md §4.
export const TAG_ANIMATION = 0x414e4d;  // 'ANM'
export const TAG_SKELETON = 0x534b4c;   // 'SKL'
export const TAG_TRANSFORM = 0x545246;  // 'TRF'
export const HEADER_SIZE = 11;
export const TRANSFORM_SIZE = 79;
export const BONE_RECORD_SIZE = 87;
export const MAX_BONE_ID = 1023;
export const NO_PARENT = -1;

/** Bits of `tolerated` (lenient parse only). */
export const TOLERATED_LITTLE_ENDIAN = 1, TOLERATED_TAGS = 2, TOLERATED_TRAILING_BYTES = 4,
  TOLERATED_SKELETON_COUNT = 8, TOLERATED_PARENTS = 16;

class Reader {
  constructor(bytes, lenient, maxBones, store) {
    if (!(bytes instanceof Uint8Array)) throw new TypeError('anm: bytes must be a Uint8Array');
    this.b = bytes;
    this.dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    this.little = false;
    this.lenient = lenient;
    this.maxBones = maxBones;
    this.tolerated = 0;
    this.bones = store ? [] : null;
    this.boneCount = 0;
    this.skeletonCount = 0;
  }

  u32(off) { return this.dv.getUint32(off, this.little); }
  i32(off) { return this.dv.getInt32(off, this.little); }
  f32(off) { return this.dv.getFloat32(off, this.little); }
  u24(off) {
    const b = this.b;
    return this.little ? b[off] | (b[off + 1] << 8) | (b[off + 2] << 16) : (b[off] << 16) | (b[off + 1] << 8) | b[off + 2];
  }

  // The header of the atom at off inside a parent ending at end.
  atom(off, end, what) {
    if (end - off < HEADER_SIZE) fail('TRUNCATED', `${what} header needs 11 bytes, ${end - off} left`, off);
    const a = { offset: off, tag: this.u24(off), size: this.u32(off + 7) };
    if (a.size < HEADER_SIZE || a.size > end - off) fail('BAD_SIZE', `${what}.size is ${a.size}, outside 11..${end - off}`, off + 7);
    return a;
  }

  // Strict mode refuses another tag; lenient mode notes it (§4.2 step 2).
  expectTag(a, tag, what) {
    if (a.tag === tag) return;
    if (!this.lenient) fail('BAD_TAG', `${what} type is 0x${a.tag.toString(16)}, expected 0x${tag.toString(16)}`, a.offset);
    this.tolerated |= TOLERATED_TAGS;
  }

  skeleton(skl) {
    const end = skl.offset + skl.size;
    let p = skl.offset + HEADER_SIZE;
    if (skl.size < HEADER_SIZE + 4) fail('BAD_SIZE', `SkeletonAtom.size is ${skl.size}, below 15`, skl.offset + 7);
    const count = this.u32(p);
    if (count === 0) fail('NO_BONES', 'SkeletonAtom.numBones is 0', p);
    // A bone record is at least 87 bytes: this bounds the loop by the data.
    const room = Math.floor((end - p - 4) / BONE_RECORD_SIZE);
    if (count > room) fail('BAD_SIZE', `SkeletonAtom.numBones is ${count}, but the atom holds at most ${room} bones`, p);
    if (count > this.maxBones - this.boneCount) fail('OVER_LIMIT', `${this.boneCount + count} bones, over the limit of ${this.maxBones}`, p);
    p += 4;
    for (let i = 0; i < count; i++) {
      if (end - p < 8) fail('TRUNCATED', `bone record needs 8 bytes before its TransformAtom, ${end - p} left`, p);
      const trf = this.atom(p + 8, end, 'TransformAtom');
      this.expectTag(trf, TAG_TRANSFORM, 'TransformAtom');
      // A longer TransformAtom carries extension data, skipped (A17).
      if (trf.size < TRANSFORM_SIZE) fail('BAD_SIZE', `TransformAtom.size is ${trf.size}, below 79`, trf.offset + 7);
      if (this.bones) {
        const f = (k) => this.f32(trf.offset + HEADER_SIZE + 4 * k);
        this.bones.push({
          id: this.i32(p), parent: this.i32(p + 4), skeleton: this.skeletonCount,
          xform: {
            rotation: [f(0), f(1), f(2), f(3)], scaleOrientation: [f(4), f(5), f(6), f(7)],
            center: [f(8), f(9), f(10)], translation: [f(11), f(12), f(13)], scale: [f(14), f(15), f(16)],
          },
        });
      }
      this.boneCount++;
      p = trf.offset + trf.size;
    }
    if (p !== end) {
      if (!this.lenient) fail('BAD_SIZE', `SkeletonAtom.size is ${skl.size}, but its bones end after ${p - skl.offset} bytes`, skl.offset + 7);
      this.tolerated |= TOLERATED_TRAILING_BYTES;
    }
  }

  // Steps 1-3 of ANM.md §4.2.
  file() {
    const size = this.b.length;
    if (size < HEADER_SIZE) fail('TRUNCATED', `AnimationAtom header needs 11 bytes, the data has ${size}`, 0);
    // Lenient step 1: a size right only when read little-endian makes the
    // whole file little-endian.
    if (this.lenient && this.dv.getUint32(7, false) !== size && this.dv.getUint32(7, true) === size) {
      this.little = true;
      this.tolerated |= TOLERATED_LITTLE_ENDIAN;
    }
    const top = { offset: 0, tag: this.u24(0), size: this.u32(7) };
    this.expectTag(top, TAG_ANIMATION, 'AnimationAtom');
    if (top.size > size) fail('TRUNCATED', `AnimationAtom.size is ${top.size}, the data has ${size} bytes`, 7);
    if (top.size < HEADER_SIZE + 5) fail('BAD_SIZE', `AnimationAtom.size is ${top.size}, below 16`, 7);
    if (top.size < size) {
      if (!this.lenient) fail('TRAILING_BYTES', `${size - top.size} bytes after the AnimationAtom`, top.size);
      this.tolerated |= TOLERATED_TRAILING_BYTES;
    }
    const end = top.size, declared = this.u32(11), local = this.b[15];
    if (declared === 0) fail('BAD_SKELETON_COUNT', 'numSkeletons is 0', 11);
    if (local > 1) fail('BAD_LOCAL_COORDINATES', `localCoordinates is ${local}`, 15);
    let found = 0;
    for (let off = 16; off < end;) {
      const a = this.atom(off, end, 'atom');
      // Strict: skeletons are SkeletonAtoms, other atoms are skipped (A17).
      // Lenient: the first numSkeletons atoms are skeletons (§4.2 step 2).
      const isSkeleton = this.lenient ? found < declared : a.tag === TAG_SKELETON;
      if (isSkeleton) {
        if (found === declared) fail('BAD_SKELETON_COUNT', `SkeletonAtom ${found + 1}, but numSkeletons is ${declared}`, off);
        this.expectTag(a, TAG_SKELETON, 'SkeletonAtom');
        this.skeleton(a);
        this.skeletonCount = ++found;
      }
      off += a.size;
    }
    if (found < declared) {
      if (!this.lenient || found === 0) fail('BAD_SKELETON_COUNT', `numSkeletons is ${declared}, but ${found} SkeletonAtoms follow`, 11);
      this.tolerated |= TOLERATED_SKELETON_COUNT;
    }
    return local;
  }
}

const limitOf = (opt) => (opt.maxBones && opt.maxBones < MAX_BONES ? opt.maxBones : MAX_BONES);

/** Walks the atoms and counts the bones.  options: { maxBones, lenient }. */
export function probe(bytes, options = {}) {
  const r = new Reader(bytes, !!options.lenient, limitOf(options), false);
  r.file();
  return r.boneCount;
}

/** Reads and validates a skeleton file.  options: { maxBones, lenient }
 * (lenient = the legacy reader of ANM.md §4.2, see decoders/anm.h). */
export function parse(bytes, options = {}) {
  const r = new Reader(bytes, !!options.lenient, limitOf(options), true);
  const localCoordinates = r.file();
  const anm = { bones: r.bones, skeletonCount: r.skeletonCount, localCoordinates, tolerated: r.tolerated };
  if (r.lenient) makeOrphansRoots(anm);
  validate(anm);
  return anm;
}

// A9, lenient: a parentID naming the bone itself or no bone of its
// skeleton makes the bone a root.
function makeOrphansRoots(anm) {
  const indexOf = new Map();
  anm.bones.forEach((b, i) => { if (!indexOf.has(b.id)) indexOf.set(b.id, i); });
  for (const b of anm.bones) {
    const p = b.parent;
    if (p === NO_PARENT) continue;
    if (p === b.id || !indexOf.has(p) || anm.bones[indexOf.get(p)].skeleton !== b.skeleton) {
      b.parent = NO_PARENT;
      anm.tolerated |= TOLERATED_PARENTS;
    }
  }
}

/** Validates; returns parent indices and a parents-first order. */
export function hierarchy(anm) {
  const bones = anm.bones, n = bones.length;
  if (anm.localCoordinates !== 0 && anm.localCoordinates !== 1) fail('BAD_LOCAL_COORDINATES', `localCoordinates is ${anm.localCoordinates}`);
  if (n === 0 || anm.skeletonCount === 0) fail('NO_BONES', `${n} bones in ${anm.skeletonCount} skeletons`);
  if (n > MAX_BONES) fail('OVER_LIMIT', `${n} bones, over ${MAX_BONES}`);
  const indexOf = new Int32Array(MAX_BONE_ID + 1).fill(-1);
  for (let i = 0; i < n; i++) {
    const b = bones[i], previous = i ? bones[i - 1].skeleton : 0;
    if (b.skeleton !== previous && (i === 0 || b.skeleton !== previous + 1))
      fail('BAD_SKELETON_COUNT', `in skeleton ${b.skeleton} after a bone of skeleton ${previous}`, -1, i);
    if (!Number.isInteger(b.id) || b.id < 0 || b.id > MAX_BONE_ID) fail('BAD_BONE_ID', `boneID ${b.id}`, -1, i);
    if (indexOf[b.id] >= 0) fail('DUPLICATE_BONE_ID', `boneID ${b.id} is also bone ${indexOf[b.id]}`, -1, i);
    indexOf[b.id] = i;
    const x = b.xform;
    const fields = [...x.rotation, ...x.scaleOrientation, ...x.center, ...x.translation, ...x.scale];
    const k = fields.findIndex((v) => !Number.isFinite(v));
    if (fields.length !== 17 || k >= 0) fail('BAD_VALUE', `boneID ${b.id}: transform field ${k} is ${fields[k]}`, -1, i);
  }
  if (bones[n - 1].skeleton + 1 !== anm.skeletonCount)
    fail('BAD_SKELETON_COUNT', `the bones fill ${bones[n - 1].skeleton + 1} skeletons, skeletonCount is ${anm.skeletonCount}`);
  const parentIndex = new Int32Array(n).fill(-1);
  for (let i = 0; i < n; i++) {
    const b = bones[i], p = b.parent;
    if (p === NO_PARENT) continue;
    if (!Number.isInteger(p) || p < 0 || p > MAX_BONE_ID || indexOf[p] < 0 || p === b.id || bones[indexOf[p]].skeleton !== b.skeleton)
      fail('BAD_PARENT', `boneID ${b.id} has parentID ${p}`, -1, i);
    parentIndex[i] = indexOf[p];
  }
  // Parents first: each pass places the bones whose parent is placed; a
  // pass that places nothing leaves only bones on a cycle.
  const order = new Uint32Array(n), placed = new Uint8Array(n);
  let count = 0;
  while (count < n) {
    const before = count;
    let first = -1;
    for (let i = 0; i < n; i++) {
      if (placed[i]) continue;
      if (parentIndex[i] < 0 || placed[parentIndex[i]]) {
        placed[i] = 1;
        order[count++] = i;
      } else if (first < 0) {
        first = i;
      }
    }
    if (count === before) fail('CYCLE', `the ancestors of boneID ${bones[first].id} form a cycle`, -1, first);
  }
  return { parentIndex, order };
}

/** Throws the first failed check of ANM.md §4.2 step 4. */
export function validate(anm) {
  hierarchy(anm);
}

/** The bind pose (BBA.md §6.3-6.4), 16 floats per bone indexed like
 * anm.bones: local (relative to the parent), global (to the model) and
 * inverseBind = global⁻¹. */
export function bind(anm) {
  const { parentIndex, order } = hierarchy(anm);
  const n = anm.bones.length;
  const local = new Float32Array(16 * n), global = new Float32Array(16 * n), inverseBind = new Float32Array(16 * n);
  const at = (a, i) => a.subarray(16 * i, 16 * i + 16);
  const m = new Float32Array(16);
  for (const i of order) {
    const p = parentIndex[i];
    xformLocalMatrix(anm.bones[i].xform, m);
    if (p < 0) {
      at(local, i).set(m);
      at(global, i).set(m);
    } else if (anm.localCoordinates) {
      at(local, i).set(m);
      mat4Mul(at(global, p), m, at(global, i));
    } else {
      // The file holds global transforms; the parent's inverse is ready.
      at(global, i).set(m);
      mat4Mul(at(inverseBind, p), m, at(local, i));
    }
    if (!mat4Invert(at(global, i), at(inverseBind, i)))
      fail('SINGULAR', `boneID ${anm.bones[i].id}: the bind matrix is singular (a zero scale?)`, -1, i);
  }
  return { local, global, inverseBind, parentIndex, order };
}

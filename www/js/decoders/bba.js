// BBA bone-animation stream decoder, "W3DC-BBA v1" (../shared/spec/BBA.md
// §5); mirrors the decoding side of decoders/bba.h.  The bitstream layer
// only: bytes -> frames of (bone, mask, values).  What the values mean for a
// skeleton (initial pose, key-frame interpolation, matrices) is pose.js.
//
//   probe(bytes, limits)      -> header, or null while the header is incomplete
//   new Decoder(limits)       -> incremental decoder:
//       dec.push(chunk)           append bytes as they arrive (copied)
//       dec.next()                the next complete frame, or null when more
//                                 bytes are needed; throws BbaError when the
//                                 stream is corrupt (later calls throw too)
//       dec.finish()              end-of-stream checks (TRUNCATED for a cut
//                                 header or frame, NO_FRAMES, OUTPUT_FRAMES)
//       dec.header                null until the header is complete
//   decodeAll(bytes, limits)  -> { header, frames } for a whole stream
//   validate(bytes, limits)   -> number of frames (every check)
//   eulerToQuat / eulerFromQuat (BBA.md §6.2), quantize / dequantize (§5.3)
//
// A frame is { type, skipped, keyFrameIndex, size (bytes in the stream,
// frameSize field included), updates: [{ bone, mask, value:
// Float64Array(16) }] }: bone indexes header.bones, mask bit c set =
// component c (canonical order, TX..CZ) present in value[c].  Values are
// binary64 as the C decoder computes them (§5.1).  Failures throw a BbaError
// whose `code` is the C result name ('BAD_MAGIC', 'RESIDUAL', ...).

import * as results from './results.js';

export const { strerror, BbaError, MAX_BONES, LIMITS_DEFAULT } = results.bba;

const fail = (code, detail) => { throw new BbaError(code, detail); };

export const MAX_BONE_ID = 1023;
export const MAX_NBITS = 24;         // §5.2
export const NUM_ORDERS = 24;        // Shoemake EulOrd codes, §6.2
export const RAW = 0, CODED = 1;
export const FRAME_I = 0, FRAME_P = 1;

/** Canonical components (§5.3) and their classes. */
export const TX = 0, TY = 1, TZ = 2, R1 = 3, R2 = 4, R3 = 5, SX = 6, SY = 7, SZ = 8,
  SOX = 9, SOY = 10, SOZ = 11, SOA = 12, CX = 13, CY = 14, CZ = 15, NUM_COMPONENTS = 16;
export const CLASS_T = 0, CLASS_R = 1, CLASS_S = 2, CLASS_SOA = 3, CLASS_SOR = 4, CLASS_C = 5, NUM_CLASSES = 6;
const COMPONENT_CLASS = [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 5, 5, 5];
const COMPONENT_AXIS = [0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 0, 1, 2];
const GROUP_FIRST = [0, 3, 6, 9, 13, 16];   // first-level groups T, R, S, SO, C

export const componentClass = (c) => COMPONENT_CLASS[c];
const isPeriodic = (c) => c === CLASS_R || c === CLASS_SOR;
const hasRange = (c) => c === CLASS_T || c === CLASS_S || c === CLASS_C;
const CLASS_MASK = [0, 1, 2, 3, 4, 5].map((k) => COMPONENT_CLASS.reduce((m, c, i) => (c === k ? m | (1 << i) : m), 0));


// ---------------------------------------------------------------------------
// Quantisers (§5.3), binary64 in the order written (§5.1).

function axisRange(q, c, axis) {
  return c === CLASS_SOA ? [-1, 1] : [q.min[c][axis], q.max[c][axis]];
}

/** The quantised index of v (w3dc_bba_quantize). */
export function quantize(q, c, axis, v) {
  const n = q.nbits[c];
  if (isPeriodic(c)) {
    const count = 2 ** n;
    let w = (v + Math.PI) % (2 * Math.PI);
    if (w < 0) w += 2 * Math.PI;
    return Math.floor(w / ((2 * Math.PI) / count) + 0.5) % count;
  }
  const [lo, hi] = axisRange(q, c, axis);
  if (hi <= lo) return 0;
  const top = 2 ** n - 1;
  const x = Math.floor((v - lo) / ((hi - lo) / top) + 0.5);
  if (!(x > 0)) return 0;
  return x >= top ? top : x;
}

/** The value of quantised index i (w3dc_bba_dequantize). */
export function dequantize(q, c, axis, i) {
  const n = q.nbits[c];
  if (isPeriodic(c)) return -Math.PI + i * ((2 * Math.PI) / 2 ** n);
  const [lo, hi] = axisRange(q, c, axis);
  if (hi <= lo) return lo;
  return lo + i * ((hi - lo) / (2 ** n - 1));
}

// ---------------------------------------------------------------------------
// Bits and the 16-bit arithmetic decoder (§5.5)

// MSB-first bits of [pos, end) bits of b; past the end it reads zeros (what
// the arithmetic decoder wants) and notes the overrun (what the bone list
// must not do).
class BitReader {
  constructor(b, pos, end) {
    this.b = b;
    this.pos = pos;
    this.end = end;
    this.overrun = false;
  }

  get(n) {
    let v = 0;
    while (n-- > 0) {
      let bit = 0;
      if (this.pos < this.end) bit = (this.b[this.pos >> 3] >> (7 - (this.pos & 7))) & 1;
      else this.overrun = true;
      this.pos++;
      v = v * 2 + bit;
    }
    return v;
  }
}

const AC_TOP = 65535, AC_Q1 = 16384, AC_HALF = 32768, AC_Q3 = 49152, AC_MAXF = 16383, CLASS_SYMBOLS = 25;
const BYPASS_CUM = Uint16Array.of(2, 1, 0);   // equiprobable bit, never updated

class Model {
  constructor() {
    this.freq = new Uint16Array(CLASS_SYMBOLS);
    this.cum = new Uint16Array(CLASS_SYMBOLS + 1);
    this.reset();
  }

  reset() {
    this.freq.fill(1);
    for (let i = 0; i <= CLASS_SYMBOLS; i++) this.cum[i] = CLASS_SYMBOLS - i;
  }

  update(s) {
    const freq = this.freq, cum = this.cum;
    if (cum[0] === AC_MAXF) {
      let acc = 0;
      for (let i = CLASS_SYMBOLS - 1; i >= 0; i--) {
        freq[i] = (freq[i] + 1) >> 1;
        acc += freq[i];
        cum[i] = acc;
      }
      cum[CLASS_SYMBOLS] = 0;
    }
    freq[s]++;
    for (let i = 0; i <= s; i++) cum[i]++;
  }
}

class ArithDecoder {
  constructor(bits) {
    this.in = bits;
    this.low = 0;
    this.high = AC_TOP;
    this.value = bits.get(16);
  }

  // Products stay below 65536·16383 < 2^31: Numbers are exact.
  decode(cum, nsym) {
    const range = this.high - this.low + 1;
    const cnt = Math.floor(((this.value - this.low + 1) * cum[0] - 1) / range);
    let s = 0;
    while (s + 1 < nsym && cum[s + 1] > cnt) s++;
    this.high = this.low + Math.floor((range * cum[s]) / cum[0]) - 1;
    this.low = this.low + Math.floor((range * cum[s + 1]) / cum[0]);
    for (;;) {
      if (this.high < AC_HALF) {
        // nothing to subtract
      } else if (this.low >= AC_HALF) {
        this.value -= AC_HALF; this.low -= AC_HALF; this.high -= AC_HALF;
      } else if (this.low >= AC_Q1 && this.high < AC_Q3) {
        this.value -= AC_Q1; this.low -= AC_Q1; this.high -= AC_Q1;
      } else {
        break;
      }
      this.low = 2 * this.low;
      this.high = 2 * this.high + 1;
      this.value = 2 * this.value + this.in.get(1);
    }
    return s;
  }

  bits(n) {
    let v = 0;
    while (n-- > 0) v = v * 2 + this.decode(BYPASS_CUM, 2);
    return v;
  }
}

// ---------------------------------------------------------------------------
// Header (§5.2)

const MAGIC = [0x42, 0x42, 0x41, 0x31];   // 'BBA1'
const FIXED_HEADER = 22;

const headerSize = (mode, numBones) => FIXED_HEADER + 3 * numBones + (mode === CODED ? 78 : 0);

/**
 * Reads the header: { codingMode, flags, fpsNum, fpsDen, numOutputFrames,
 * numBones, bones: [{ id, rotationOrder }], quant: { nbits[6], min[6][3],
 * max[6][3] } | null, size }.  Returns null when bytes end inside the
 * header; throws BbaError for a bad one.
 */
export function probe(bytes, limits = LIMITS_DEFAULT) {
  if (!(bytes instanceof Uint8Array)) throw new TypeError('bba: bytes must be a Uint8Array');
  const size = bytes.length;
  if (size === 0) return null;
  for (let i = 0; i < Math.min(size, 4); i++) if (bytes[i] !== MAGIC[i]) fail('BAD_MAGIC');
  if (size < FIXED_HEADER) return null;
  if (bytes[4] !== 1) fail('BAD_VERSION', `version ${bytes[4]}`);
  const dv = new DataView(bytes.buffer, bytes.byteOffset, size);
  const h = {
    codingMode: bytes[5], flags: dv.getUint16(6), fpsNum: dv.getUint32(8), fpsDen: dv.getUint32(12),
    numOutputFrames: dv.getUint32(16), numBones: dv.getUint16(20), bones: [], quant: null, size: 0,
  };
  if (h.codingMode > CODED) fail('BAD_CODING_MODE', `coding mode ${h.codingMode}`);
  if (h.fpsNum === 0 || h.fpsDen === 0) fail('BAD_FRAME_RATE', `${h.fpsNum}/${h.fpsDen}`);
  if (h.numBones === 0) fail('NO_BONES');
  if (h.numBones > MAX_BONES) fail('TOO_MANY_BONES', `${h.numBones} bones`);
  if (h.numBones > limits.maxBones) fail('OVER_BONE_LIMIT', `${h.numBones} bones`);
  if (h.numOutputFrames > limits.maxOutputFrames) fail('OVER_FRAME_LIMIT', `${h.numOutputFrames} output frames`);
  const need = headerSize(h.codingMode, h.numBones);
  if (size < need) return null;
  let p = FIXED_HEADER;
  for (let i = 0; i < h.numBones; i++, p += 3) h.bones.push({ id: dv.getUint16(p), rotationOrder: bytes[p + 2] });
  if (h.codingMode === CODED) {
    const q = { nbits: new Uint8Array(NUM_CLASSES), min: [], max: [] };
    for (let c = 0; c < NUM_CLASSES; c++) {
      q.nbits[c] = bytes[p++];
      q.min.push([0, 0, 0]);
      q.max.push([0, 0, 0]);
      if (!hasRange(c)) continue;
      for (let a = 0; a < 3; a++, p += 4) q.min[c][a] = dv.getFloat32(p);
      for (let a = 0; a < 3; a++, p += 4) q.max[c][a] = dv.getFloat32(p);
    }
    h.quant = q;
  }
  const seen = new Uint8Array(MAX_BONE_ID + 1);
  for (const b of h.bones) {
    if (b.id > MAX_BONE_ID) fail('BONE_ID_RANGE', `boneID ${b.id}`);
    if (seen[b.id]) fail('DUPLICATE_BONE_ID', `boneID ${b.id}`);
    seen[b.id] = 1;
    if (b.rotationOrder >= NUM_ORDERS) fail('ROTATION_ORDER', `rotationOrder ${b.rotationOrder}`);
  }
  if (h.quant) {
    for (let c = 0; c < NUM_CLASSES; c++) {
      if (h.quant.nbits[c] > MAX_NBITS) fail('NBITS_RANGE', `class ${c}: ${h.quant.nbits[c]} bits`);
      for (let a = 0; hasRange(c) && a < 3; a++)
        if (!Number.isFinite(h.quant.min[c][a]) || !Number.isFinite(h.quant.max[c][a])) fail('NOT_FINITE', `class ${c} range`);
    }
  }
  h.size = need;
  return h;
}

// ---------------------------------------------------------------------------
// Frames (§5.3-5.4)

const indexBits = (numBones) => {
  let b = 1;
  while (2 ** b < numBones) b++;
  return b;
};

function readMask(bits) {
  const groups = bits.get(5);
  let mask = 0;
  for (let g = 0; g < 5; g++) {
    if (!((groups >> (4 - g)) & 1)) continue;
    for (let c = GROUP_FIRST[g]; c < GROUP_FIRST[g + 1]; c++) if (bits.get(1)) mask |= 1 << c;
  }
  return mask;
}

const popcount = (m) => { let n = 0; for (; m; m &= m - 1) n++; return n; };

/** The decoding state of one stream: header, quantised references and
 * adaptive models (§5.4), and the bytes received but not yet decoded. */
export class Decoder {
  constructor(limits = LIMITS_DEFAULT) {
    this.limits = limits;
    this.header = null;
    this.frames = 0;           // I and P frames decoded
    this.outputFrames = 0;     // sum of keyFrameIndex + 1
    this.failed = null;
    this.buf = new Uint8Array(1024);
    this.start = 0;
    this.end = 0;
  }

  /** Appends bytes (copied; the caller may reuse its buffer). */
  push(chunk) {
    if (!(chunk instanceof Uint8Array)) throw new TypeError('bba: chunk must be a Uint8Array');
    if (this.end + chunk.length > this.buf.length) {
      // Drop what was decoded; grow only when the live bytes need it.
      const live = this.end - this.start;
      let cap = this.buf.length;
      while (cap < live + chunk.length) cap *= 2;
      if (cap === this.buf.length) {
        this.buf.copyWithin(0, this.start, this.end);
      } else {
        const grown = new Uint8Array(cap);
        grown.set(this.buf.subarray(this.start, this.end));
        this.buf = grown;
      }
      this.start = 0;
      this.end = live;
    }
    this.buf.set(chunk, this.end);
    this.end += chunk.length;
  }

  /** Bytes received and not yet decoded. */
  get pending() {
    return this.end - this.start;
  }

  /** The next complete frame, or null when more bytes are needed. */
  next() {
    if (this.failed) throw this.failed;
    try {
      if (!this.header && !this.readHeader()) return null;
      return this.readFrame();
    } catch (e) {
      if (e instanceof BbaError) this.failed = e;
      throw e;
    }
  }

  /** End-of-stream checks; throws BbaError. */
  finish() {
    if (this.failed) throw this.failed;
    // No byte at all is a cut header too (w3dc_bba_validate).
    if (!this.header) fail('TRUNCATED', 'the header is incomplete');
    if (this.pending) fail('TRUNCATED', `${this.pending} bytes of an incomplete frame`);
    if (this.frames === 0) fail('NO_FRAMES');
    const n = this.header.numOutputFrames;
    if (n !== 0 && n !== this.outputFrames) fail('OUTPUT_FRAMES', `numOutputFrames ${n}, decoded ${this.outputFrames}`);
  }

  readHeader() {
    const h = probe(this.buf.subarray(this.start, this.end), this.limits);
    if (!h) return false;
    this.header = h;
    this.start += h.size;
    const nb = h.numBones;
    this.qref = new Int32Array(nb * NUM_COMPONENTS);
    this.hasRef = new Uint16Array(nb);
    this.seen = new Uint32Array(nb);
    this.models = Array.from({ length: NUM_CLASSES }, () => new Model());
    return true;
  }

  resetState() {
    this.hasRef.fill(0);
    for (const m of this.models) m.reset();
  }

  readFrame() {
    const avail = this.end - this.start;
    if (avail < 4) return null;
    const b = this.buf, p0 = this.start;
    const frameSize = ((b[p0] << 24) | (b[p0 + 1] << 16) | (b[p0 + 2] << 8) | b[p0 + 3]) >>> 0;
    if (frameSize > this.limits.maxFrameBytes) fail('OVER_BYTE_LIMIT', `frameSize ${frameSize}`);
    if (avail - 4 < frameSize) return null;
    const frame = this.frameBody(b.subarray(p0 + 4, p0 + 4 + frameSize));
    frame.size = 4 + frameSize;
    this.start += 4 + frameSize;
    if (this.start === this.end) this.start = this.end = 0;
    return frame;
  }

  frameBody(p) {
    const h = this.header, size = p.length;
    if (size < 5) fail('FRAME_SIZE', `frameSize ${size}`);
    const type = p[0];
    const frame = { type, skipped: type > FRAME_P, keyFrameIndex: (p[1] << 8) | p[2], updates: [] };
    if (frame.skipped) return frame;   // reserved type: skipped by its size (§5.7)
    const numUpdates = (p[3] << 8) | p[4];
    if (type === FRAME_P && this.frames === 0) fail('FIRST_NOT_INTRA');
    if (numUpdates > h.numBones) fail('TOO_MANY_UPDATES', `${numUpdates} updates, ${h.numBones} bones`);
    if (this.outputFrames + frame.keyFrameIndex + 1 > this.limits.maxOutputFrames) fail('OVER_FRAME_LIMIT');
    const bits = new BitReader(p, 40, size * 8), ib = indexBits(h.numBones), stamp = this.frames + 1;
    let nvalues = 0;
    for (let k = 0; k < numUpdates; k++) {
      const bone = bits.get(ib), mask = readMask(bits);
      if (bits.overrun) fail('FRAME_SIZE', 'the bone list runs past the frame');
      if (bone >= h.numBones) fail('BONE_INDEX_RANGE', `boneIndex ${bone}`);
      if (this.seen[bone] === stamp) fail('DUPLICATE_BONE_INDEX', `boneIndex ${bone}`);
      this.seen[bone] = stamp;
      if (h.quant) {
        for (let c = 0; c < NUM_CLASSES; c++)
          if (h.quant.nbits[c] === 0 && (mask & CLASS_MASK[c])) fail('DISABLED_CLASS', `class ${c}, boneIndex ${bone}`);
      }
      nvalues += popcount(mask);
      frame.updates.push({ bone, mask, value: new Float64Array(NUM_COMPONENTS) });
    }
    const start = (bits.pos + 7) >> 3;
    if (h.codingMode === RAW) {
      // frameSize = 5 + ceil(B/8) + 4·nvalues exactly (§5.7).
      if (size !== start + 4 * nvalues) fail('FRAME_SIZE', `frameSize ${size}, contents ${start + 4 * nvalues}`);
      const dv = new DataView(p.buffer, p.byteOffset + start, 4 * nvalues);
      let o = 0;
      for (const u of frame.updates) {
        for (let c = 0; c < NUM_COMPONENTS; c++) {
          if (!((u.mask >> c) & 1)) continue;
          const x = dv.getFloat32(o);
          o += 4;
          if (!Number.isFinite(x)) fail('NOT_FINITE', `boneIndex ${u.bone} component ${c}`);
          u.value[c] = x;
        }
      }
    } else {
      if (type === FRAME_I) this.resetState();
      this.codedValues(type, new BitReader(p, start * 8, size * 8), frame);
    }
    this.frames++;
    this.outputFrames += frame.keyFrameIndex + 1;
    return frame;
  }

  // Mode 1 values of one frame (§5.3).
  codedValues(type, bits, frame) {
    const q = this.header.quant, ac = new ArithDecoder(bits);
    for (const u of frame.updates) {
      for (let c = 0; c < NUM_COMPONENTS; c++) {
        if (!((u.mask >> c) & 1)) continue;
        const cls = COMPONENT_CLASS[c], n = q.nbits[cls], at = u.bone * NUM_COMPONENTS + c;
        let value;
        if (type === FRAME_I || !((this.hasRef[u.bone] >> c) & 1)) {
          value = ac.bits(n);
        } else {
          const model = this.models[cls];
          const mag = ac.decode(model.cum, CLASS_SYMBOLS);
          model.update(mag);
          let r = 0;
          if (mag) {
            const neg = ac.bits(1);
            r = 2 ** (mag - 1) + ac.bits(mag - 1);
            if (neg) r = -r;
          }
          value = this.qref[at] + r;
          const count = 2 ** n;
          if (isPeriodic(cls)) value = ((value % count) + count) % count;
          else if (value < 0 || value >= count) fail('RESIDUAL', `boneIndex ${u.bone} component ${c}: index ${value}`);
        }
        this.qref[at] = value;
        this.hasRef[u.bone] |= 1 << c;
        u.value[c] = dequantize(q, cls, COMPONENT_AXIS[c], value);
      }
    }
  }
}

/** Decodes a whole stream: { header, frames }.  Throws BbaError (a frame
 * cut by the end of the data is TRUNCATED). */
export function decodeAll(bytes, limits = LIMITS_DEFAULT) {
  const dec = new Decoder(limits);
  dec.push(bytes);
  const frames = [];
  for (let f; (f = dec.next());) frames.push(f);
  dec.finish();
  return { header: dec.header, frames };
}

/** Runs every check on a whole stream; returns the number of frames. */
export function validate(bytes, limits = LIMITS_DEFAULT) {
  return decodeAll(bytes, limits).frames.length;
}

// ---------------------------------------------------------------------------
// Euler angles (BBA.md §6.2): Shoemake's EulOrd code o = 8i + 4n + 2s + f.

function eulerOrder(o) {
  const safe = [0, 1, 2, 0], next = [1, 2, 0, 1];
  const f = o & 1, s = (o >> 1) & 1, n = (o >> 2) & 1, i = safe[(o >> 3) & 3];
  return { f, s, n, i, j: next[i + n], k: next[i + 1 - n] };
}

/** The unit quaternion [x, y, z, w] of the triple (a1, a2, a3) in order o. */
export function eulerToQuat(order, angles, q = new Float64Array(4)) {
  const e = eulerOrder(order);
  let x = angles[0], y = angles[1], z = angles[2];
  if (e.f) { const t = x; x = z; z = t; }
  if (e.n) y = -y;
  const ci = Math.cos(x / 2), cj = Math.cos(y / 2), ch = Math.cos(z / 2);
  const si = Math.sin(x / 2), sj = Math.sin(y / 2), sh = Math.sin(z / 2);
  const cc = ci * ch, cs = ci * sh, sc = si * ch, ss = si * sh;
  const a = [0, 0, 0];
  if (e.s) {
    a[e.i] = cj * (cs + sc);
    a[e.j] = sj * (cc + ss);
    a[e.k] = sj * (cs - sc);
    q[3] = cj * (cc - ss);
  } else {
    a[e.i] = cj * sc - sj * cs;
    a[e.j] = cj * ss + sj * cc;
    a[e.k] = cj * cs - sj * sc;
    q[3] = cj * cc + sj * ss;
  }
  if (e.n) a[e.j] = -a[e.j];
  q[0] = a[0]; q[1] = a[1]; q[2] = a[2];
  return q;
}

const FLT_EPSILON = 2 ** -23;

/** The Euler triple (in [-pi, pi]) of any non-zero quaternion, order o. */
export function eulerFromQuat(order, q, angles = new Float64Array(3)) {
  const e = eulerOrder(order);
  const n = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  const s = n > 0 ? 2 / n : 0;
  const xs = q[0] * s, ys = q[1] * s, zs = q[2] * s;
  const wx = q[3] * xs, wy = q[3] * ys, wz = q[3] * zs;
  const xx = q[0] * xs, xy = q[0] * ys, xz = q[0] * zs;
  const yy = q[1] * ys, yz = q[1] * zs, zz = q[2] * zs;
  const m = [[1 - (yy + zz), xy - wz, xz + wy], [xy + wz, 1 - (xx + zz), yz - wx], [xz - wy, yz + wx, 1 - (xx + yy)]];
  const { i, j, k } = e;
  const eps = 16 * FLT_EPSILON;   // Shoemake's gimbal-lock threshold
  let x, y, z;
  if (e.s) {
    const sy = Math.sqrt(m[i][j] * m[i][j] + m[i][k] * m[i][k]);
    y = Math.atan2(sy, m[i][i]);
    if (sy > eps) { x = Math.atan2(m[i][j], m[i][k]); z = Math.atan2(m[j][i], -m[k][i]); }
    else { x = Math.atan2(-m[j][k], m[j][j]); z = 0; }
  } else {
    const cy = Math.sqrt(m[i][i] * m[i][i] + m[j][i] * m[j][i]);
    y = Math.atan2(-m[k][i], cy);
    if (cy > eps) { x = Math.atan2(m[k][j], m[k][k]); z = Math.atan2(m[j][i], m[i][i]); }
    else { x = Math.atan2(-m[j][k], m[j][j]); z = 0; }
  }
  if (e.n) { x = -x; y = -y; z = -z; }
  if (e.f) { const t = x; x = z; z = t; }
  angles[0] = x; angles[1] = y; angles[2] = z;
  return angles;
}

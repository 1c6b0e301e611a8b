// SC3DMC (Open3DGC, `.s3d`) mesh decoder: probe, decode, and the Web3DCoding
// Table 1 reading of the per-vertex attributes.  Mirrors decoders/sc3dmc.h
// (w3dc_sc3dmc_probe, _decode, _layout_find, _vertex_layout) function for
// function; C snake_case fields are camelCase here (coord_min -> coordMin).
//
// The bitstream is the one of ../shared/spec/SC3DMC.md: binary (arithmetic
// coded) and ASCII stream types, TFAN connectivity, prediction modes none /
// differential / parallelogram / surface normals, float and integer
// attributes, triangle order coding.  Floats are bit-identical with the C
// decoder: every float32 operation of the spec is rounded with Math.fround
// (SC3DMC.md §1), integers stay exact (|values| < 2^53, BigInt only for the
// normal predictor's cross products of very finely quantised positions).
//
// Safe on untrusted input: every read is bounds-checked, declared counts are
// checked against the stream and the caller's limits before allocation, the
// work is bounded by the counts, and every failure throws an Sc3dmcError
// whose `code` is the C result name ('TRUNCATED', 'BAD_CONNECTIVITY', ...).
// No DOM and no node API: runs in a page, a module Worker and node.

import * as results from './results.js';

// The result codes' messages, the error class and the default limits
// (W3DC_SC3DMC_LIMITS_DEFAULT) are results.js's.
export const { strerror, Sc3dmcError, LIMITS_DEFAULT } = results.sc3dmc;

function fail(code, detail, offset, item) {
  throw new Sc3dmcError(code, detail, offset, item);
}

export const BINARY = 0;
export const ASCII = 1;
export const PRED_NONE = 0;
export const PRED_DIFFERENTIAL = 1;
export const PRED_PARALLELOGRAM = 5;
export const PRED_SURF_NORMALS = 6;
export const FLOAT_UNKNOWN = 0, FLOAT_POSITION = 1, FLOAT_NORMAL = 2, FLOAT_COLOR = 3,
  FLOAT_TEXCOORD = 4, FLOAT_WEIGHT = 5;
export const INT_UNKNOWN = 0, INT_INDEX = 1, INT_JOINT_ID = 2, INT_INDEX_BUFFER_ID = 3;

const START_CODE = 0x1f1;          // SC3DMC.md §4
const TFAN = 2;
const MAX_ATTRIBUTES = 256;        // of each kind, §4
const MAX_DIM = 31;                // §4
const MAX_QBITS = 30;              // §8.2
const MINV_BIAS = 2147483647;      // connectivity minv bias, §6.1
const BIN_AC_EGC = 4, BIN_ASCII = 5;  // array binarization field, §8.1
const NEIGH = 2;                   // prediction candidates kept, §8.3
const Q_LIMIT = 2147483647;        // decoded quantised values fit int32
const MAX_V2T = 0xffffff;          // maxV2T must be below (W3DC__REC_TOP_MAX)

// ---------------------------------------------------------------------------
// Primitive reader (§2).  One class for both stream types; `ascii` picks the
// 5-byte 7-bit U32 (the var-ints are readUv's, below).

const f32scratch = new Float32Array(1);
const u32scratch = new Uint32Array(f32scratch.buffer);

class Reader {
  constructor(bytes, pos, end, ascii) {
    this.b = bytes;
    this.pos = pos;
    this.end = end;
    this.ascii = ascii;
  }

  need(n, what) {
    if (this.end - this.pos < n) fail('TRUNCATED', what, this.pos);
  }

  u8(what) {
    this.need(1, what);
    return this.b[this.pos++];
  }

  u32(what) {
    const b = this.b;
    let p = this.pos;
    if (this.ascii) {
      this.need(5, what);
      // Only the low 32 of the 35 bits count (§2).
      const v = (b[p] & 0x7f) | ((b[p + 1] & 0x7f) << 7) | ((b[p + 2] & 0x7f) << 14) |
        ((b[p + 3] & 0x7f) << 21) | ((b[p + 4] & 0x0f) << 28);
      this.pos = p + 5;
      return v >>> 0;
    }
    this.need(4, what);
    this.pos = p + 4;
    return (b[p] | (b[p + 1] << 8) | (b[p + 2] << 16) | (b[p + 3] << 24)) >>> 0;
  }

  f32(what) {
    u32scratch[0] = this.u32(what);
    return f32scratch[0];
  }
}

function unzz(u) {
  return u % 2 === 1 ? -(u + 1) / 2 : u / 2;
}

// ---------------------------------------------------------------------------
// Arithmetic decoder (FastAC, §5.1).  All state is uint32; products stay
// below 2^32, so plain Numbers are exact.

const MIN_LEN = 2 ** 24;
const BM_SHIFT = 13, BM_MAX = 1 << BM_SHIFT;
const DM_SHIFT = 15, DM_MAX = 1 << DM_SHIFT;
const EG_MAX_BITS = 32;            // longer Exp-Golomb prefixes only come from corrupt data
// Data models of more than DM_SMALL symbols decode through a lookup table
// of 2^bits slots, bits the least from 3 giving TABLE_PER_SYMBOL slots a
// symbol, at most 2^DM_TABLE_BITS (as decoders/sc3dmc_ac.c): a slot then
// rarely holds a symbol boundary, so the search after the lookup rarely
// runs.  It speeds decoding only: any exact search finds the same symbol.
const DM_SMALL = 4, DM_TABLE_BITS = 10, TABLE_PER_SYMBOL = 4;

class BitModel {
  constructor() {
    this.c0 = 1;
    this.n = 2;
    this.p0 = 1 << (BM_SHIFT - 1);
    this.cycle = 4;
    this.left = 4;
  }

  update() {
    this.n += this.cycle;
    if (this.n > BM_MAX) {
      this.n = (this.n + 1) >>> 1;
      this.c0 = (this.c0 + 1) >>> 1;
      if (this.c0 === this.n) this.n++;
    }
    this.p0 = (this.c0 * Math.floor(0x80000000 / this.n)) >>> (31 - BM_SHIFT);
    this.cycle = Math.min((5 * this.cycle) >>> 2, 64);
    this.left = this.cycle;
  }
}

class DataModel {
  constructor(n) {
    this.n = n;
    this.count = new Uint32Array(n).fill(1);
    // dist[n] is above any value: the search needs no bound check.
    this.dist = new Uint32Array(n + 1);
    this.dist[n] = 0xffffffff;
    let bits = 0;
    if (n > DM_SMALL) for (bits = 3; bits < DM_TABLE_BITS && 1 << bits < TABLE_PER_SYMBOL * n; bits++);
    this.tableSize = n > DM_SMALL ? 1 << bits : 0;
    this.tableShift = DM_SHIFT - bits;
    // table[t]: the largest symbol s with dist[s] <= t << tableShift.
    this.table = new Uint16Array(this.tableSize + 2);
    this.total = 0;
    this.cycle = n;
    this.update();
    this.cycle = this.left = (n + 6) >>> 1;
  }

  update() {
    const n = this.n, count = this.count, dist = this.dist;
    this.total += this.cycle;
    // Past DM_MAX the counts are halved (§5.1); the loop runs every time
    // (h = 0: unchanged), so that its optimised code is there when needed.
    const h = this.total > DM_MAX ? 1 : 0;
    let t = 0;
    for (let k = 0; k < n; k++) t += (count[k] = (count[k] + h) >>> h);
    this.total = t;
    const scale = Math.floor(0x80000000 / this.total);
    let sum = 0;
    for (let k = 0; k < n; k++) {
      dist[k] = (scale * sum) >>> (31 - DM_SHIFT);
      sum += count[k];
    }
    if (this.tableSize) {
      // Symbol k owns the slots from the first at or above dist[k] to
      // the next symbol's first.
      const table = this.table, shift = this.tableShift, round = (1 << shift) - 1, end = this.tableSize + 2;
      for (let k = 0, first = 0; k < n; k++) {
        const next = k + 1 < n ? (dist[k + 1] + round) >>> shift : end;
        for (let t = first; t < next; t++) table[t] = k;
        first = next;
      }
    }
    this.cycle = Math.min((5 * this.cycle) >>> 2, (n + 6) << 3);
    this.left = this.cycle;
  }
}

class ArithDecoder {
  // Code bytes are b[start, end); bytes past the end read as 0 (§5.1).
  constructor(b, start, end) {
    this.b = b;
    this.pos = start;
    this.end = end;
    this.length = 0xffffffff;
    this.value = 0;
    for (let i = 0; i < 4; i++) this.value = this.value * 256 + this.byte();
  }

  byte() {
    return this.pos < this.end ? this.b[this.pos++] : 0;
  }

  // Shifts in the bytes that bring length back to 2^24 or more: as many
  // as its leading zero bytes (FastAC's loop, §5.1, in one step).
  // One path for the last bytes too (each read checked): a path that runs
  // rarely would throw V8's optimised code away the first time it does.
  renorm() {
    const b = this.b, p = this.pos, end = this.end, bits = Math.clz32(this.length) & 24;
    const word = ((p < end ? b[p] : 0) << 24) | ((p + 1 < end ? b[p + 1] : 0) << 16) |
      ((p + 2 < end ? b[p + 2] : 0) << 8) | (p + 3 < end ? b[p + 3] : 0);
    this.value = ((this.value << bits) | (word >>> (32 - bits))) >>> 0;
    this.length = (this.length << bits) >>> 0;
    this.pos = p + (bits >>> 3);
  }

  // k static bits (probability 1/2, §5.2), the first the most significant,
  // as the C's w3dc__ac_dec_bits_static: the split point of a bit is a whole
  // number of units of 2^12 (length >>> 13 of them), so a bit needs only
  // the units of length (u) and value (w); the state is rebuilt and
  // renormalised only when the length falls below 2^24 (u below 2^12).
  bitsStatic(k) {
    let u = this.length >>> 12, f = this.length & 0xfff, r = 0;
    let w = this.value >>> 12, low = this.value & 0xfff;   // value - x never borrows
    while (k-- > 0) {
      const h = u >>> 1;
      if (w >= h) {
        w -= h;
        u -= h;
        r = r * 2 + 1;
      } else {
        u = h;
        f = 0;
        r *= 2;
      }
      if (u < 0x1000) {
        this.length = u * 0x1000 + f;
        this.value = w * 0x1000 + low;
        this.renorm();
        u = this.length >>> 12;
        f = this.length & 0xfff;
        w = this.value >>> 12;
        low = this.value & 0xfff;
      }
    }
    this.length = u * 0x1000 + f;
    this.value = w * 0x1000 + low;
    return r;
  }

  bit(m) {
    const x = m.p0 * (this.length >>> BM_SHIFT);
    let bit = 0;
    if (this.value >= x) {
      bit = 1;
      this.value -= x;
      this.length -= x;
    } else {
      this.length = x;
      m.c0++;
    }
    if (this.length < MIN_LEN) this.renorm();
    if (--m.left === 0) m.update();
    return bit;
  }

  symbol(m) {
    const dist = m.dist, n = m.n, L = this.length >>> DM_SHIFT, value = this.value;
    // The largest s with dist[s]·L <= value (dist[0] = 0).
    let s = 0;
    if (n <= DM_SMALL) {
      for (let k = 1; k < n; k++) if (dist[k] * L <= value) s++;
    } else {
      // dist[s]·L <= value exactly when dist[s] <= dv.
      const dv = Math.floor(value / L), t = dv >>> m.tableShift;
      if (t >= m.tableSize) {
        s = n - 1;   // only in a corrupt stream (value >= length)
      } else {
        s = m.table[t];
        let hi = m.table[t + 1] + 1;
        if (hi - s <= 2) {
          // At most one boundary in the slot, dist[s + 1] (as the C).
          if (dist[s + 1] <= dv) s++;
        } else {
          while (hi - s > 1) {
            const mid = (s + hi) >>> 1;
            if (dist[mid] > dv) hi = mid;
            else s = mid;
          }
        }
      }
    }
    const x = dist[s] * L;
    const y = s === n - 1 ? this.length : dist[s + 1] * L;
    this.value = value - x;
    this.length = y - x;
    if (this.length < MIN_LEN) this.renorm();
    m.count[s]++;
    if (--m.left === 0) m.update();
    return s;
  }

  // Exp-Golomb of order k (§5.2): unary prefix with the adaptive model,
  // suffix with the static one; -1 for values past 32 bits (corrupt data).
  expGolomb(k, b1) {
    // step = 2^k, doubled along (a power by ** costs V8 a call).
    let v = 0, step = 2 ** k;
    while (this.bit(b1)) {
      v += step;
      step *= 2;
      if (++k > EG_MAX_BITS) return -1;
    }
    v += this.bitsStatic(k);
    // >>> 0 makes it a small integer again (2 ** k gave a double), so the
    // fields it sizes (DataModel.n) keep one representation.
    return v > 0xffffffff ? -1 : v >>> 0;
  }
}

// ---------------------------------------------------------------------------
// Header (§4)

function streamReader(bytes) {
  if (!(bytes instanceof Uint8Array)) throw new TypeError('sc3dmc: bytes must be a Uint8Array');
  const bin = new Reader(bytes, 0, bytes.length, false);
  if (bytes.length >= 4 && bin.u32('start code') === START_CODE) return bin;
  const asc = new Reader(bytes, 0, bytes.length, true);
  if (bytes.length >= 5 && asc.u32('start code') === START_CODE) return asc;
  // Also a stream cut inside its start code: it cannot be told from others.
  fail('BAD_START_CODE', 'expected 0x1F1', 0);
}

function readMinMax(r, dim, what) {
  const min = new Float32Array(dim), max = new Float32Array(dim);
  // Copied as bits: a NaN keeps its payload, as in the C (through a Number
  // it could be quietened or not, depending on how V8 compiled the read).
  const minBits = new Uint32Array(min.buffer), maxBits = new Uint32Array(max.buffer);
  for (let d = 0; d < dim; d++) {
    minBits[d] = r.u32(what);
    maxBits[d] = r.u32(what);
  }
  return { min, max };
}

function checkQbits(q, what, offset) {
  if (q < 1 || q > MAX_QBITS) fail('BAD_QBITS', `${what} ${q}`, offset);
}

// The checks and their order are those of the C parse_header, so both
// decoders name the same result for a bad header.
function readHeader(bytes, limits) {
  const r = streamReader(bytes);
  const h = { streamType: r.ascii ? ASCII : BINARY };
  const check = (ok, code, what) => { if (!ok) fail(code, what, r.pos); };
  h.streamSize = r.u32('stream size');
  if (h.streamSize > bytes.length) fail('TRUNCATED', `header says ${h.streamSize} bytes, ${bytes.length} present`, bytes.length);
  if (h.streamSize < bytes.length) fail('BAD_STREAM_SIZE', `header says ${h.streamSize} bytes, ${bytes.length} present`, h.streamSize);
  h.encodeMode = r.u8('encode mode');
  check(h.encodeMode === TFAN, 'BAD_ENCODE_MODE', `encode mode ${h.encodeMode}`);
  h.creaseAngle = r.f32('crease angle');
  h.flags = r.u8('flags');
  check((h.flags & 0xf0) === 0, 'BAD_HEADER', `reserved flag bits (${h.flags})`);
  h.ncoord = r.u32('ncoord');
  h.nnormal = r.u32('nnormal');
  h.nfloat = r.u32('nFloatAttr');
  h.nint = r.u32('nIntAttr');
  check(h.ncoord > 0, 'BAD_HEADER', 'no vertices');
  check(h.ncoord <= limits.maxVertices, 'OVER_LIMIT', `ncoord ${h.ncoord}`);
  // Each vertex costs >= 3 symbols of a 258-symbol model, >= 0.0113 bits
  // each (binary), or >= 3 bytes (ASCII): a bound before any allocation.
  check(h.ncoord <= bytes.length * (r.ascii ? 1 : 256), 'BAD_HEADER', `ncoord ${h.ncoord} too large for the stream size`);
  check(h.nnormal === 0 || h.nnormal === h.ncoord, 'BAD_HEADER', `nnormal ${h.nnormal} must be 0 or ncoord`);
  check(h.nfloat <= MAX_ATTRIBUTES && h.nint <= MAX_ATTRIBUTES, 'BAD_HEADER', `attribute count ${h.nfloat + h.nint}`);
  check(h.nfloat + h.nint <= limits.maxAttributes, 'OVER_LIMIT', `attribute count ${h.nfloat + h.nint}`);
  h.ntriangles = r.u32('ntriangles');
  check(h.ntriangles <= limits.maxTriangles, 'OVER_LIMIT', `ntriangles ${h.ntriangles}`);
  ({ min: h.coordMin, max: h.coordMax } = readMinMax(r, 3, 'coord min/max'));
  h.coordQbits = r.u8('coord qbits');
  checkQbits(h.coordQbits, 'coord qbits', r.pos);
  h.normalMin = null;
  h.normalMax = null;
  h.normalQbits = 0;
  if (h.nnormal > 0) {
    check(r.u32('normal index count') === 0, 'BAD_HEADER', 'normal index count');
    ({ min: h.normalMin, max: h.normalMax } = readMinMax(r, 3, 'normal min/max'));
    check(r.u8('normal per-vertex') === 1, 'BAD_HEADER', 'normals not per vertex');
    h.normalQbits = r.u8('normal qbits');
    checkQbits(h.normalQbits, 'normal qbits', r.pos);
  }
  h.floats = [];
  for (let a = 0; a < h.nfloat; a++) {
    const n = r.u32('float attribute count');
    check(n === h.ncoord, 'BAD_HEADER', `float attribute ${a}: count ${n} differs from ncoord`);
    check(r.u32('float attribute index count') === 0, 'BAD_HEADER', `float attribute ${a}: index count`);
    const dim = r.u8('float attribute dim');
    check(dim >= 1 && dim <= MAX_DIM, 'BAD_HEADER', `float attribute ${a}: dim ${dim}`);
    const { min, max } = readMinMax(r, dim, 'float attribute min/max');
    check(r.u8('float attribute per-vertex') === 1, 'BAD_HEADER', `float attribute ${a} not per vertex`);
    const type = r.u8('float attribute type'), qbits = r.u8('float attribute qbits');
    checkQbits(qbits, `float attribute ${a} qbits`, r.pos);
    h.floats.push({ n, dim, type, qbits, min, max });
  }
  h.ints = [];
  for (let a = 0; a < h.nint; a++) {
    const n = r.u32('int attribute count');
    check(n === h.ncoord, 'BAD_HEADER', `int attribute ${a}: count ${n} differs from ncoord`);
    check(r.u32('int attribute index count') === 0, 'BAD_HEADER', `int attribute ${a}: index count`);
    const dim = r.u8('int attribute dim');
    check(dim >= 1 && dim <= MAX_DIM, 'BAD_HEADER', `int attribute ${a}: dim ${dim}`);
    check(r.u8('int attribute per-vertex') === 1, 'BAD_HEADER', `int attribute ${a} not per vertex`);
    h.ints.push({ n, dim, type: r.u8('int attribute type') });
  }
  h.connectivityOffset = r.pos;
  const mask = r.u8('connectivity mask');
  check((mask & ~2) === 0, 'BAD_HEADER', `connectivity mask ${mask} (vertex order coding is not supported)`);
  h.triangleOrderCoded = (mask & 2) !== 0;
  h.maxV2T = r.u32('maxV2T');
  const nt = h.ntriangles, v2t = h.maxV2T;
  check(v2t <= nt && (nt === 0 || v2t > 0), 'BAD_HEADER', `maxV2T ${v2t}`);
  check(v2t <= limits.maxValence, 'OVER_LIMIT', `maxV2T (triangles around a vertex) ${v2t}`);
  // Whatever the limit: the C decoder counts a vertex's triangles in 24 bits.
  check(v2t < MAX_V2T, 'OVER_LIMIT', `maxV2T ${v2t} (the decoder counts up to 2^24 - 2)`);
  check(3 * nt <= h.ncoord * v2t, 'BAD_HEADER', `more triangles than ncoord x maxV2T allows (${nt})`);
  return { h, r };
}

function outputBytes(h) {
  let n = 3 * h.ncoord * 4 + 3 * h.nnormal * 4 + 3 * h.ntriangles * 4;
  for (const fa of h.floats) n += fa.n * fa.dim * 4;
  for (const ia of h.ints) n += ia.n * ia.dim * 4;
  return n;
}

function checkBytes(h, limits) {
  const bytes = outputBytes(h);
  // Scratch (a bound): fan-order triangles and their vertex lists,
  // the quantised values of the widest array and the two candidate tables
  // (Predictors: CAND ints and a count byte per vertex each).
  let widest = 3;
  for (const fa of h.floats) widest = Math.max(widest, fa.dim);
  for (const ia of h.ints) widest = Math.max(widest, ia.dim);
  const scratch = 4 * (3 * h.ntriangles * 3 + 6 * h.ncoord + widest * h.ncoord) + 2 * (4 * CAND + 1) * h.ncoord;
  if (bytes + scratch > limits.maxBytes) fail('OVER_LIMIT', `${bytes + scratch} bytes`, 0);
  return { bytes, scratch };
}

/** Reads the header only (and the connectivity mask).  Returns the header
 * fields and the memory a decode needs ({outputBytes, scratchBytes}).
 * Throws Sc3dmcError. */
export function probe(bytes, limits = LIMITS_DEFAULT) {
  limits = { ...LIMITS_DEFAULT, ...limits };
  const { h } = readHeader(bytes, limits);
  const { bytes: out, scratch } = checkBytes(h, limits);
  return {
    streamType: h.streamType, streamSize: h.streamSize, ncoord: h.ncoord, nnormal: h.nnormal,
    ntriangles: h.ntriangles, nfloat: h.nfloat, nint: h.nint,
    triangleOrderCoded: h.triangleOrderCoded, coordQbits: h.coordQbits, normalQbits: h.normalQbits,
    floats: h.floats.map(({ dim, type, qbits }) => ({ dim, type, qbits })),
    ints: h.ints.map(({ dim, type }) => ({ dim, type })),
    outputBytes: out, scratchBytes: scratch,
  };
}

// ---------------------------------------------------------------------------
// Connectivity symbol blocks (§6.1), read lazily: each block has its own
// reader (an arithmetic decoder, or a cursor on the ASCII entries), so no
// symbol is buffered and each is checked where it is used (as in the C).

const ESC = 0, PLAIN = 1, BITS = 2;
const M_NUMFANS = 4, M_DEGREES = 16, M_INDICES = 8, M_ORDER = 16, CONFIG_SYMBOLS = 11;
const U32_MAX = 0xffffffff;

class Syms {
  // Opens the block at r.pos and moves r.pos past it.
  constructor(r, name, kind, M = 0, signed = false) {
    const start = r.pos, head = r.ascii ? 10 : 8;
    this.name = name;
    this.kind = kind;
    this.M = M;
    this.signed = signed;
    this.offset = start;
    this.used = 0;
    this.ascii = r.ascii;
    // Every field set in one order, whatever the kind: one object shape for
    // all blocks, so the next*() methods stay monomorphic.
    this.in = null;
    this.bits = 0;
    this.nbits = 0;
    this.minv = 0;
    this.ac = null;
    this.bm = null;
    this.dm = null;
    if (r.end - r.pos < 2 * (r.ascii ? 5 : 4)) this.fail('TRUNCATED', 'header');
    const size = r.u32(name), count = r.u32(name);
    this.count = count;
    if (size < head || size > r.end - start) this.fail(size < head ? 'BAD_SECTION_SIZE' : 'TRUNCATED', 'size');
    const end = start + size;
    if (r.ascii) {
      this.in = new Reader(r.b, r.pos, end, true);
    } else if (count === 0) {
      if (size !== head) this.fail('BAD_SECTION_SIZE', 'empty block size');
    } else {
      if (kind !== BITS) {
        if (end - r.pos < 4) this.fail('BAD_SECTION_SIZE', 'no minimum');
        const stored = r.u32(name);
        this.minv = kind === ESC ? stored - MINV_BIAS : stored;
      }
      this.ac = new ArithDecoder(r.b, r.pos, end);
      this.bm = new BitModel();
      if (kind !== BITS) this.dm = new DataModel(kind === ESC ? M + 2 : CONFIG_SYMBOLS);
    }
    r.pos = end;
  }

  fail(code, what) {
    fail(code, `connectivity ${this.name} block: ${what}`, this.offset);
  }

  // The next entry, one method per kind (the caller knows its block's), so
  // that each stays small enough to be inlined where it is called.
  nextBit() {
    this.take();
    return this.ascii ? this.nextAscii() : this.ac.bit(this.bm);
  }

  nextPlain() {
    this.take();
    return this.ascii ? this.nextAscii() : this.ac.symbol(this.dm) + this.minv;
  }

  nextEscaped() {
    this.take();
    if (this.ascii) return this.nextAscii();
    const u = escaped(this.ac, this.dm, this.M, 0, this.bm);
    if (u < 0) this.fail('BAD_VALUE', 'escape value too large');
    return u + this.minv;
  }

  take() {
    if (this.used === this.count) this.fail('BAD_CONNECTIVITY', 'more entries used than coded');
    this.used++;
  }

  // Apart, so that the binary paths of the next*() methods stay small enough
  // to inline.
  nextAscii() {
    if (this.kind === BITS) {
      if (this.nbits === 0) {
        if (this.in.pos === this.in.end) this.fail('TRUNCATED', 'entries');
        this.bits = this.in.b[this.in.pos++];
        this.nbits = 7;
      }
      const bit = this.bits & 1;
      this.bits >>= 1;
      this.nbits--;
      return bit;
    }
    const x = readUv(this.in);
    if (x < 0) this.fail('TRUNCATED', 'entries');
    return this.signed ? unzz(x) : x;
  }

  // All entries used, and an ASCII block's bytes exactly.
  close() {
    if (this.used !== this.count) this.fail('BAD_CONNECTIVITY', 'entries left unused');
    if (this.ascii && this.kind !== BITS && this.in.pos !== this.in.end) this.fail('BAD_SECTION_SIZE', 'size differs from the entries');
  }
}

// ASCII var-uint (§2), or -1 when the bytes end or the value passes 32 bits.
function readUv(rd) {
  if (rd.pos === rd.end) return -1;
  let v = rd.b[rd.pos++];
  if (v === 127) {
    let shift = 0, x;
    do {
      if (rd.pos === rd.end || shift > 30) return -1;
      x = rd.b[rd.pos++];
      v += (x >> 1) * 2 ** shift;
      shift += 6;
    } while (x & 1);
  }
  return v > U32_MAX ? -1 : v;
}

// Escape coding (§5.3): a symbol below M, or M + Exp-Golomb; -1 past 32 bits.
function escaped(ac, dm, M, k, b1) {
  const x = ac.symbol(dm);
  if (x !== M) return x;
  const e = ac.expGolomb(k, b1);
  return e < 0 ? -1 : x + e;
}

// ---------------------------------------------------------------------------
// Connectivity reconstruction (§6.2), with the checks of the C decoder.

// Fan vertex lists of the 10 configurations (§6.2 table): first and last
// vertex (0/1 = V[0]/V[1], -1 none) around a middle run of new or coded
// vertices whose length is the degree minus the ends.
const FAN_FIRST = [0, 0, -1, -1, 0, 1, -1, 1, 1, -1];
const FAN_LAST = [1, 1, 0, 1, -1, -1, -1, 0, 0, -1];
const FAN_CODED = [false, true, false, false, false, false, false, false, true, true];

function decodeConnectivity(r, h) {
  const nv = h.ncoord, nt = h.ntriangles, maxV2T = h.maxV2T;
  const start = h.connectivityOffset;
  const numFans = new Syms(r, 'numTFANs', ESC, M_NUMFANS);
  const degrees = new Syms(r, 'degrees', ESC, M_DEGREES);
  const configs = new Syms(r, 'configs', PLAIN);
  const ops = new Syms(r, 'operations', BITS);
  const indices = new Syms(r, 'indices', ESC, M_INDICES, true);
  // Applied after the attribute arrays (§6.2); read here, used at the end.
  const order = h.triangleOrderCoded ? new Syms(r, 'triangle order', ESC, M_ORDER) : null;
  h.connectivityBytes = r.pos - start;
  // The coordinates' candidates are gathered here, from each focus's
  // spokes, for the mode of their array (which follows: §3).
  const mode = coordCandidateMode(r);
  const para = mode === PRED_PARALLELOGRAM;
  const cand = mode === PRED_NONE ? null : new Candidates(nv);

  const tris = new Uint32Array(3 * nt);
  // Vertex -> triangles with it at position 1 or 2 (V2t): at a focus, its
  // list holds exactly the triangles of earlier foci around it.
  const v2t = new V2t(tris, nv);
  const { head, next: nextCorner } = v2t;
  const visitedCap = 2 * maxV2T + 2;
  const visited = new Int32Array(visitedCap), valence = new Int32Array(visitedCap);
  // Spokes of the focus f: (y, c) for each triangle (f, y, c) around an
  // edge (f, y), y > f (any order).
  const spokeY = new Int32Array(visitedCap), spokeC = new Int32Array(visitedCap);
  const fans = new Fans(tris, v2t, visited, visitedCap, nv, ops, indices, start);
  const bad = (code, what, f) => focusFail(code, what, start, f);
  for (let f = 0; f < nv; f++) {
    if (f === fans.next) fans.next++;
    // Conquered triangles (x, f, y) or (x, y, f), x < f: y > f is visited.
    let conquered = 0, nspokes = 0;
    for (let c = head[f]; c >= 0; c = nextCorner[c]) {
      if (++conquered > maxV2T) bad('BAD_CONNECTIVITY', 'more triangles than maxV2T', f);
      const t3 = 3 * (c >> 1), y = tris[t3 + 2 - (c & 1)];
      if (y > f) {
        visited[nspokes] = y;
        spokeY[nspokes] = y;
        spokeC[nspokes++] = tris[t3];
      }
    }
    fans.nvis = visitedList(visited, valence, nspokes);
    const before = fans.ntri;
    const nf = numFans.nextEscaped();
    if (nf < 0 || nf > nt) bad('BAD_CONNECTIVITY', 'fan count', f);
    for (let fan = 0; fan < nf; fan++) {
      const degree = degrees.nextEscaped() + 2 - conquered;
      const cfg = configs.nextPlain();
      if (cfg < 0 || cfg > 9) bad('BAD_CONNECTIVITY', 'fan configuration', f);
      if (degree < 2 || degree > nt + 1) bad('BAD_CONNECTIVITY', 'fan degree', f);
      fans.decode(f, degree, cfg);
      if (conquered + (fans.ntri - before) > maxV2T) bad('BAD_CONNECTIVITY', 'more triangles than maxV2T', f);
    }
    if (cand) {
      for (let t3 = 3 * before; t3 < 3 * fans.ntri; t3 += 3) {
        spokeY[nspokes] = tris[t3 + 1]; spokeC[nspokes++] = tris[t3 + 2];
        spokeY[nspokes] = tris[t3 + 2]; spokeC[nspokes++] = tris[t3 + 1];
      }
      cand.addSpokes(f, spokeY, spokeC, nspokes, para);
    }
  }
  const { next, ntri } = fans;
  if (ntri !== nt || next !== nv)
    fail('BAD_CONNECTIVITY', `connectivity builds ${next} vertices and ${ntri} triangles, header says ${nv} and ${nt}`, start);
  for (const s of [numFans, degrees, configs, ops, indices]) s.close();
  return { tris, order, v2t, cand, para };
}

// The fans of the reconstruction (§6.2): its vertex and triangle counts
// (next, ntri), the visited list of the focus (nvis entries) and the
// triangles made, as the C's struct rec and decode_fan.
class Fans {
  constructor(tris, v2t, visited, visitedCap, nv, ops, indices, start) {
    this.tris = tris;
    this.head = v2t.head;
    this.nextCorner = v2t.next;
    this.visited = visited;
    this.visitedCap = visitedCap;
    this.nv = nv;
    this.nt = tris.length / 3;
    this.ops = ops;
    this.indices = indices;
    this.start = start;
    this.next = 0;
    this.ntri = 0;
    this.nvis = 0;
  }

  // Fan configuration cfg of degree vertices around focus f: its k-th
  // vertex w (§6.2 table: the first and last may be visited ones), and from
  // k = 1 the triangle (f, prev, w).  The counts stay in locals throughout
  // (registers, not the object's fields).
  decode(f, degree, cfg) {
    const { tris, head, nextCorner, visited, visitedCap, nv, nt } = this;
    const first = FAN_FIRST[cfg], last = FAN_LAST[cfg], coded = FAN_CODED[cfg];
    let next = this.next, ntri = this.ntri, nvis = this.nvis, prev = 0;
    for (let k = 0; k < degree; k++) {
      let w;
      const end = k === 0 ? first : k === degree - 1 ? last : -1;
      if (end >= 0) {
        if (end >= nvis) this.fail('BAD_CONNECTIVITY', 'fan needs a visited vertex', f);
        w = visited[end];
      } else if (coded && this.ops.nextBit() !== 0) {
        w = this.codedIndex(f, next, nvis);
      } else {   // a new vertex
        if (next === nv) this.fail('BAD_CONNECTIVITY', 'more vertices than ncoord', f);
        if (nvis === visitedCap) this.fail('BAD_CONNECTIVITY', 'visited list over maxV2T', f);
        visited[nvis++] = next;
        w = next++;
      }
      if (k > 0) {
        if (ntri === nt) this.fail('BAD_CONNECTIVITY', 'more triangles than ntriangles', f);
        if (w === prev || w === f || prev === f) this.fail('BAD_CONNECTIVITY', 'triangle repeats a vertex', f);
        const t = ntri++;
        tris[3 * t] = f; tris[3 * t + 1] = prev; tris[3 * t + 2] = w;
        nextCorner[2 * t] = head[prev]; head[prev] = 2 * t;
        nextCorner[2 * t + 1] = head[w]; head[w] = 2 * t + 1;
      }
      prev = w;
    }
    this.next = next;
    this.ntri = ntri;
    this.nvis = nvis;
  }

  // The vertex of a coded index: a visited one (i < 0) or f + i.  Apart:
  // a path rare in most meshes, whose first run would otherwise throw the
  // fan loop's optimised code away.
  codedIndex(f, next, nvis) {
    const i = this.indices.nextEscaped();
    if (i < 0) {
      if (-i - 1 >= nvis) this.fail('INDEX_OUT_OF_RANGE', 'visited-list index', f);
      return this.visited[-i - 1];
    }
    if (i >= next - f) this.fail('INDEX_OUT_OF_RANGE', 'vertex index', f);
    return f + i;
  }

  fail(code, what, f) {
    focusFail(code, what, this.start, f);
  }
}

// A reconstruction error at focus vertex f of the connectivity at start.
function focusFail(code, what, start, f) {
  fail(code, `connectivity, focus vertex ${f}: ${what}`, start, f);
}

// The candidate mode of the coordinate array at r.pos (§8.1 mask: mode in
// bits 0-2), or PRED_NONE when it has no valid one: then its decode fails
// with the reason, and no candidates are needed.
function coordCandidateMode(r) {
  const at = r.pos + (r.ascii ? 5 : 4);
  if (at >= r.end) return PRED_NONE;
  const mode = r.b[at] & 7;
  return mode === PRED_DIFFERENTIAL || mode === PRED_PARALLELOGRAM ? mode : PRED_NONE;
}

// The visited list (§6.2 step 2) from its n raw entries in vis: ascending,
// unique, and when more than 2, the entries met once (valence 1) first, in
// order (the reference bubbles each forward past larger valences).  tmp:
// n entries of scratch.  Returns the length.
function visitedList(vis, tmp, n) {
  if (n === 2) {   // most foci
    const a = vis[0], b = vis[1];
    if (a > b) { vis[0] = b; vis[1] = a; }
    return a === b ? 1 : 2;
  }
  for (let i = 1; i < n; i++) {   // lists are short: insertion sort
    const w = vis[i];
    let j = i;
    for (; j > 0 && vis[j - 1] > w; j--) vis[j] = vis[j - 1];
    vis[j] = w;
  }
  let m = 0;
  for (let i = 0; i < n; i++) {   // unique entries, tmp = valence
    if (m > 0 && vis[m - 1] === vis[i]) tmp[m - 1]++;
    else { vis[m] = vis[i]; tmp[m++] = 1; }
  }
  if (m <= 2) return m;
  let ones = 0, others = 0;
  for (let i = 0; i < m; i++) {
    if (tmp[i] === 1) vis[ones++] = vis[i];
    else tmp[others++] = vis[i];
  }
  for (let i = 0; i < others; i++) vis[ones + i] = tmp[i];
  return m;
}

// Vertex -> triangles, for the decoded triangles (t0, t1, t2): every one
// starts with its smallest vertex and they come sorted by it (fan order),
// so only positions 1 and 2 are listed: head[v] is a corner 2t + k - 1 of
// triangle t with v at position k (or -1), next[corner] the following one.
// The triangles with v at position 0 are the run tris[3i] === v.
class V2t {
  constructor(tris, nv) {
    this.tris = tris;
    this.head = new Int32Array(nv).fill(-1);
    this.next = new Int32Array(2 * (tris.length / 3));
  }

  // The first triangle whose first vertex is v or more (bisection).
  firstOf(v) {
    const tris = this.tris;
    let lo = 0, hi = tris.length / 3;
    while (lo < hi) {
      const mid = (lo + hi) >>> 1;
      if (tris[3 * mid] < v) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  }
}

// Triangle order (§6.2, last paragraph): fan order -> output order.
function reorderTriangles(tris, order) {
  const nt = tris.length / 3, out = new Uint32Array(tris.length), filled = new Uint8Array(nt);
  let prev = 0;
  for (let i = 0; i < nt; i++) {
    const u = order.nextEscaped();
    if (u < 0) order.fail('BAD_VALUE', 'negative entry');
    const t = unzz(u) + prev;
    if (t < 0 || t >= nt || filled[t]) order.fail('INDEX_OUT_OF_RANGE', `triangle ${i} to position ${t}`);
    filled[t] = 1;
    out[3 * t] = tris[3 * i]; out[3 * t + 1] = tris[3 * i + 1]; out[3 * t + 2] = tris[3 * i + 2];
    prev = t + 1;
  }
  order.close();
  return out;
}

// ---------------------------------------------------------------------------
// Attribute arrays (§8)

// Prediction candidates (§8.3): of each vertex, the NEIGH smallest distinct
// keys (c, b, a), sorted.  A key with c < 0 is the parallelogram
// a + b - (-c - 1) (every one ranks before every neighbour), any other the
// neighbour c.  Because only the smallest keys are kept, the order in which
// they are found does not matter.  Vertex v's are keys[CAND·v, CAND·v +
// 3·count[v]).
const CAND = 3 * NEIGH;
class Candidates {
  constructor(nv) {
    this.keys = new Int32Array(CAND * nv);
    this.count = new Uint8Array(nv);
  }

  // Inserts key (k0, k1, k2) into vertex v's.
  add(v, k0, k1, k2) {
    const keys = this.keys, count = this.count, o = CAND * v, n = count[v];
    for (let j = 0; j < n; j++) {
      const at = o + 3 * j, c0 = keys[at], c1 = keys[at + 1], c2 = keys[at + 2];
      if (c0 === k0 && c1 === k1 && c2 === k2) return;
      if (k0 < c0 || (k0 === c0 && (k1 < c1 || (k1 === c1 && k2 < c2)))) {
        if (j === 0) { keys[o + 3] = c0; keys[o + 4] = c1; keys[o + 5] = c2; }   // NEIGH = 2
        keys[at] = k0; keys[at + 1] = k1; keys[at + 2] = k2;
        if (n < NEIGH) count[v] = n + 1;
        return;
      }
    }
    if (n === NEIGH) return;
    const at = o + 3 * n;
    keys[at] = k0; keys[at + 1] = k1; keys[at + 2] = k2;
    count[v] = n + 1;
  }

  // Inserts neighbour w into vertex v's, when every neighbour before it
  // was smaller (as foci come): it then only fills a free entry, and may
  // repeat only the last.
  addNeighbour(v, w) {
    const n = this.count[v], at = CAND * v + 3 * n;
    if (n === NEIGH || (n > 0 && this.keys[at - 3] === w)) return;
    this.keys[at] = w; this.keys[at + 1] = -1; this.keys[at + 2] = -1;
    this.count[v] = n + 1;
  }

  // What the spokes (y, c) of an ending focus f give (decodeConnectivity):
  // the candidates of v come from the edges (x, y) with x < y < v, and
  // every triangle on such an edge exists once focus x ends.  So f is y's
  // neighbour, and each triangle (f, y, v), v > y, with any other triangle
  // (f, y, c) on its edge, c < v, gives v the parallelogram f + y - c.
  addSpokes(f, spokeY, spokeC, n, para) {
    for (let i = 0; i < n; i++) {
      const y = spokeY[i], v = spokeC[i];
      this.addNeighbour(y, f);
      if (!para || v < y) continue;
      // -1 - c rather than -c - 1: no -0 on the way (c = 0), which
      // throws V8's integer-only code away.
      for (let j = 0; j < n; j++) if (spokeY[j] === y && spokeC[j] < v) this.add(v, -1 - spokeC[j], y, f);
    }
  }

  // Every vertex's, searched in the mesh (the arrays after the
  // coordinates, when they want the other kind).
  static search(v2t, nv, para) {
    const cand = new Candidates(nv), { tris, head, next } = v2t;
    for (let v = 0; v < nv; v++) {
      // Triangles with v first have no vertex below v.
      for (let c = head[v]; c >= 0; c = next[c]) {
        const t3 = 3 * (c >> 1), a = tris[t3], b = tris[t3 + 2 - (c & 1)];   // a < v
        cand.add(v, a, -1, -1);
        if (b > v) continue;
        cand.add(v, b, -1, -1);
        if (!para) continue;
        // Triangles across edge (a, b): a < b, so all are in b's list.
        for (let c2 = head[b]; c2 >= 0; c2 = next[c2]) {
          const u3 = 3 * (c2 >> 1);
          let third;
          if (tris[u3] === a) third = tris[u3 + 2 - (c2 & 1)];
          else if (tris[u3 + 1] === a || tris[u3 + 2] === a) third = tris[u3];
          else continue;
          if (third < v) cand.add(v, -1 - third, b, a);
        }
      }
    }
    return cand;
  }
}

// The candidates of every vertex, made once per kind (neighbours only, or
// with parallelograms) and shared by the arrays of that kind: they depend
// on the connectivity only, and a mesh has up to 2 + nFloatAttr + nIntAttr
// arrays.  The coordinates' kind comes from the connectivity decoder.
class Predictors {
  constructor(v2t, nv, cand, para) {
    this.v2t = v2t;
    this.nv = nv;
    this.kinds = [null, null];
    if (cand) this.kinds[para ? 1 : 0] = cand;
  }

  get(parallelogram) {
    const kind = parallelogram ? 1 : 0;
    return (this.kinds[kind] ??= Candidates.search(this.v2t, this.nv, parallelogram));
  }
}

// Reads the quantised values of one array into q (n × D, Int32Array; D = 2
// for mode-6 normals, which also return their cube-face offsets).  Returns
// {mode, faces, bytes}.
function decodeArray(r, h, what, n, D, isInt, normals, predictors, q) {
  const start = r.pos;
  const size = r.u32(`${what} size`);
  const mask = r.u8(`${what} mask`);
  if (size > r.end - start) fail('TRUNCATED', `${what}: array of ${size} bytes`, start);
  if (size < r.pos - start) fail('BAD_SECTION_SIZE', `${what}: array of ${size} bytes`, start);
  const end = start + size;
  const mode = mask & 7, binar = (mask >> 4) & 7;
  if (mask & 0x88) fail('BAD_BINARIZATION', `${what}: mask 0x${mask.toString(16)}`, start + (r.ascii ? 5 : 4));
  if (binar !== (r.ascii ? BIN_ASCII : BIN_AC_EGC)) fail('BAD_BINARIZATION', `${what}: binarization ${binar}`, start);
  const surf = !isInt && mode === PRED_SURF_NORMALS;
  if (surf && !normals) fail('BAD_PREDICTION', `${what}: surface normal prediction`, start);
  if (!isInt && mode !== PRED_NONE && mode !== PRED_DIFFERENTIAL && mode !== PRED_PARALLELOGRAM && !surf)
    fail('BAD_PREDICTION', `${what}: mode ${mode}`, start);
  const parallelogram = !isInt && mode === PRED_PARALLELOGRAM;
  if (surf) D = 2;                    // two in-face coordinates (§9)
  // Integer arrays: every mode but 0 uses neighbour candidates (§8.4).
  const cmode = isInt && mode !== PRED_NONE ? PRED_DIFFERENTIAL : mode;

  let faces = null;
  let ac = null, b1 = null, mvals = null, mpred = null, M = 0, expK = 0, pr = null, ar = null;
  if (r.ascii) {
    ar = new Reader(r.b, r.pos, end, true);
    pr = new Reader(r.b, end, r.end, true);
    if (r.end - end < 5) fail('TRUNCATED', `${what}: predictor block`, end);
    const psize = pr.u32(`${what} predictor size`);
    if (psize < 5 || psize > r.end - end) fail(psize < 5 ? 'BAD_SECTION_SIZE' : 'TRUNCATED', `${what}: predictor block of ${psize} bytes`, end);
    pr.end = end + psize;
  } else {
    ac = new ArithDecoder(r.b, r.pos, end);
    b1 = new BitModel();
    expK = ac.expGolomb(0, b1);
    M = ac.expGolomb(0, b1);
    if (expK < 0 || expK > 31 || M < 0 || M > 2046) fail('BAD_VALUE', `${what}: escape parameters`, start);
    mvals = new DataModel(M + 2);
    mpred = new DataModel(NEIGH + 1);
  }
  if (surf) {
    // Cube-face offsets, zig-zag coded (§9).
    const dm = ac ? new DataModel(12) : null;
    faces = new Int8Array(n);
    for (let v = 0; v < n; v++) {
      const u = ac ? ac.symbol(dm) : readUv(ar);
      if (u < 0) fail('TRUNCATED', `${what}: face symbols`, start, v);
      if (u > 11) fail('BAD_VALUE', `${what}: face symbol ${u}`, start, v);
      faces[v] = unzz(u);
    }
  }

  const { keys, count } = cmode === PRED_NONE ? { keys: null, count: null } : predictors.get(parallelogram);
  const choiceWhat = `${what} predictor choices`;
  for (let v = 0; v < n; v++) {
    const o = v * D;
    if (count && count[v] >= 2) {
      const p = ac ? ac.symbol(mpred) : pr.u8(choiceWhat);
      if (p >= NEIGH) fail('BAD_VALUE', `${what}: predictor choice ${p}`, start, v);
      const c = CAND * v + 3 * p, k0 = keys[c];
      for (let i = 0; i < D; i++) {
        const pred = k0 < 0
          ? q[keys[c + 1] * D + i] + q[keys[c + 2] * D + i] - q[(-k0 - 1) * D + i]
          : q[k0 * D + i];
        q[o + i] = checkQ(unzz(rawValue(ac, mvals, M, expK, b1, ar, what, start, v)) + pred, what, start, v);
      }
    } else if (v > 0 && cmode !== PRED_NONE) {
      for (let i = 0; i < D; i++) q[o + i] = checkQ(unzz(rawValue(ac, mvals, M, expK, b1, ar, what, start, v)) + q[o - D + i], what, start, v);
    } else {
      for (let i = 0; i < D; i++) q[o + i] = checkQ(rawValue(ac, mvals, M, expK, b1, ar, what, start, v), what, start, v);
    }
  }
  if (ar) {
    if (ar.pos !== end) fail('BAD_SECTION_SIZE', `${what}: ${end - ar.pos} unread bytes`, start);
    if (pr.pos !== pr.end) fail('BAD_SECTION_SIZE', `${what}: ${pr.end - pr.pos} unread predictor bytes`, end);
    r.pos = pr.end;
  } else {
    r.pos = end;
  }
  return { mode, faces, bytes: r.pos - start };
}

// The next raw value of an array: escape coded (binary, §8.1) or a
// var-uint (ASCII).  A plain function, not a closure per array, so its
// optimised code serves every array.
function rawValue(ac, dm, M, expK, b1, ar, what, offset, v) {
  const u = ac ? escaped(ac, dm, M, expK, b1) : readUv(ar);
  if (u < 0) fail(ac ? 'BAD_VALUE' : 'TRUNCATED', `${what}: value`, offset, v);
  return u;
}

function checkQ(x, what, offset, v) {
  if (x > Q_LIMIT || x < -Q_LIMIT - 1) fail('BAD_VALUE', `${what}: quantised value ${x}`, offset, v);
  return x;
}

// Dequantisation in float (§8.2): x = float(Q)·idelta + min; out may be q's
// own buffer (each value is read before its slot is written).
function dequantize(q, n, D, min, max, qbits, out) {
  const fr = Math.fround;
  const scale = new Float32Array(D);
  for (let d = 0; d < D; d++) {
    const range = fr(max[d] - min[d]);
    scale[d] = range > 0 ? fr(range / fr(2 ** qbits - 1)) : 1;
  }
  for (let v = 0, o = 0; v < n; v++) {
    for (let d = 0; d < D; d++, o++) out[o] = fr(fr(q[o]) * scale[d]) + min[d];
  }
}

// Surface-normal prediction (§9).
function decodeNormals(q, faces, qbits, coordQ, v2t, maxV2T, out) {
  const fr = Math.fround;
  const n = faces.length;
  const scale = fr(4 / fr(2 ** (qbits + 1) - 1));  // min -2, max 2 on qbits + 1 bits
  // Cross products are exact in Numbers while their sums stay below 2^53.
  let qmin = 0, qmax = 0;
  for (let i = 0; i < coordQ.length; i++) {
    if (coordQ[i] < qmin) qmin = coordQ[i];
    if (coordQ[i] > qmax) qmax = coordQ[i];
  }
  const span = qmax - qmin;
  // (maxV2T bounds the triangles around a vertex: the decoder checked.)
  const exact = 2 * span * span * maxV2T <= Number.MAX_SAFE_INTEGER;
  const n0 = [0, 0, 0];
  for (let v = 0; v < n; v++) {
    if (exact) crossSum(v, coordQ, v2t, n0);
    else crossSumBig(v, coordQ, v2t, n0);
    const [nx, ny, nz] = n0;
    let norm0 = fr(Math.sqrt(toDouble(nx) * toDouble(nx) + toDouble(ny) * toDouble(ny) + toDouble(nz) * toDouble(nz)));
    if (norm0 === 0) norm0 = 1;
    // Cube face of the predictor (§9), on the exact integers.
    const ax = abs(nx), ay = abs(ny), az = abs(nz);
    let na0, nb0, face0;
    if (az >= ax && az >= ay) { face0 = nz >= 0 ? 0 : 1; na0 = nx; nb0 = ny; }
    else if (ay >= ax && ay >= az) { face0 = ny >= 0 ? 2 : 3; na0 = nz; nb0 = nx; }
    else { face0 = nx >= 0 ? 4 : 5; na0 = ny; nb0 = nz; }
    if (face0 & 1) { na0 = -na0; nb0 = -nb0; }
    let pa = fr(toFloat(na0) / norm0), pb = fr(toFloat(nb0) / norm0);
    const face1 = (face0 + faces[v]) << 24 >> 24;   // 8-bit signed, as the reference
    if (face1 < 0 || face1 > 5) fail('BAD_VALUE', `normal cube face ${face1}`, -1, v);
    if (face1 >> 1 !== face0 >> 1) pa = pb = 0;
    const a = fr(fr(fr(fr(q[2 * v]) * scale) - 2) + pa);
    const b = fr(fr(fr(fr(q[2 * v + 1]) * scale) - 2) + pb);
    cubeToSphere(a, b, face1, out, 3 * v);
  }
}

const abs = (x) => (x < 0 ? -x : x);
const toDouble = (x) => Number(x);

// int -> float32 rounded once (a BigInt is first cut to 26 significant bits
// plus a sticky bit, so the double is exact and fround rounds correctly).
function toFloat(x) {
  if (typeof x === 'number') return Math.fround(x);
  const neg = x < 0n, m = neg ? -x : x;
  const len = m.toString(2).length;
  if (len <= 53) return Math.fround(Number(x));
  const sh = BigInt(len - 26);
  let top = m >> sh;
  if ((top << sh) !== m) top |= 1n;
  const r = Math.fround(Number(top) * 2 ** (len - 26));
  return neg ? -r : r;
}

// The triangles around v: its list, then the run of those it starts.
function crossSum(v, Q, v2t, n0) {
  const { tris, head, next } = v2t, nt = tris.length / 3;
  let nx = 0, ny = 0, nz = 0;
  for (let k = head[v], t = v2t.firstOf(v); k >= 0 || (t < nt && tris[3 * t] === v);) {
    let t3;
    if (k >= 0) { t3 = 3 * (k >> 1); k = next[k]; } else t3 = 3 * t++;
    const a = 3 * tris[t3], b = 3 * tris[t3 + 1], c = 3 * tris[t3 + 2];
    const e1x = Q[b] - Q[a], e1y = Q[b + 1] - Q[a + 1], e1z = Q[b + 2] - Q[a + 2];
    const e2x = Q[c] - Q[a], e2y = Q[c + 1] - Q[a + 1], e2z = Q[c + 2] - Q[a + 2];
    nx += e1y * e2z - e1z * e2y;
    ny += e1z * e2x - e1x * e2z;
    nz += e1x * e2y - e1y * e2x;
  }
  n0[0] = nx; n0[1] = ny; n0[2] = nz;
}

function crossSumBig(v, Q, v2t, n0) {
  const { tris, head, next } = v2t, nt = tris.length / 3;
  let nx = 0n, ny = 0n, nz = 0n;
  for (let k = head[v], t = v2t.firstOf(v); k >= 0 || (t < nt && tris[3 * t] === v);) {
    let t3;
    if (k >= 0) { t3 = 3 * (k >> 1); k = next[k]; } else t3 = 3 * t++;
    const a = 3 * tris[t3], b = 3 * tris[t3 + 1], c = 3 * tris[t3 + 2];
    const e1x = BigInt(Q[b] - Q[a]), e1y = BigInt(Q[b + 1] - Q[a + 1]), e1z = BigInt(Q[b + 2] - Q[a + 2]);
    const e2x = BigInt(Q[c] - Q[a]), e2y = BigInt(Q[c + 1] - Q[a + 1]), e2z = BigInt(Q[c + 2] - Q[a + 2]);
    nx += e1y * e2z - e1z * e2y;
    ny += e1z * e2x - e1x * e2z;
    nz += e1x * e2y - e1y * e2x;
  }
  n0[0] = nx; n0[1] = ny; n0[2] = nz;
}

// s(p, q) of §9: squares rounded to float, the rest in double.
function third(p, q) {
  const t = 1 - Math.fround(p * p) - Math.fround(q * q);
  return Math.fround(Math.sqrt(t > 0 ? t : 0));
}

function cubeToSphere(a, b, face, out, o) {
  switch (face) {
    case 0: out[o] = a; out[o + 1] = b; out[o + 2] = third(a, b); break;
    case 1: out[o] = -a; out[o + 1] = -b; out[o + 2] = -third(-a, -b); break;
    case 2: out[o + 2] = a; out[o] = b; out[o + 1] = third(b, a); break;
    case 3: out[o + 2] = -a; out[o] = -b; out[o + 1] = -third(-b, -a); break;
    case 4: out[o + 1] = a; out[o + 2] = b; out[o] = third(a, b); break;
    default: out[o + 1] = -a; out[o + 2] = -b; out[o] = -third(-a, -b); break;
  }
}

/**
 * Decodes a whole stream.  Returns the mesh, every per-vertex array in
 * decoded order (SC3DMC.md §10):
 *   { ncoord, nnormal, ntriangles, nfloat, nint,
 *     coords: Float32Array(3·ncoord), normals: Float32Array(3·nnormal) | null,
 *     triangles: Uint32Array(3·ntriangles),
 *     floats: [{ dim, type, qbits, pred, min, max, sectionBytes, data: Float32Array }],
 *     ints:   [{ dim, type, pred, sectionBytes, data: Int32Array }],
 *     streamType, streamSize, encodeMode, creaseAngle, flags, triangleOrderCoded,
 *     coordMin, coordMax, coordQbits, coordPred, normalMin, normalMax,
 *     normalQbits, normalPred, connectivityBytes, coordBytes, normalBytes }
 * Throws Sc3dmcError.
 */
export function decode(bytes, limits = LIMITS_DEFAULT) {
  limits = { ...LIMITS_DEFAULT, ...limits };
  const { h, r } = readHeader(bytes, limits);
  checkBytes(h, limits);
  const nv = h.ncoord;
  const { tris, order, v2t, cand, para } = decodeConnectivity(r, h);

  // A float array's quantised values are decoded into its own output
  // (dequantize works in place): the positions last, as the normals'
  // predictor needs them.
  const coords = new Float32Array(3 * nv), coordQ = new Int32Array(coords.buffer);
  const predictors = new Predictors(v2t, nv, cand, para);
  const cr = decodeArray(r, h, 'coordinates', nv, 3, false, false, predictors, coordQ);

  let normals = null, nr = { mode: 0, bytes: 0 };
  if (h.nnormal > 0) {
    normals = new Float32Array(3 * nv);
    const nq = new Int32Array(3 * nv);   // mode 6 uses 2 per vertex
    nr = decodeArray(r, h, 'normals', nv, 3, false, true, predictors, nq);
    if (nr.faces) decodeNormals(nq, nr.faces, h.normalQbits, coordQ, v2t, h.maxV2T, normals);
    else dequantize(nq, nv, 3, h.normalMin, h.normalMax, h.normalQbits, normals);
  }
  dequantize(coordQ, nv, 3, h.coordMin, h.coordMax, h.coordQbits, coords);

  const floats = [];
  for (let a = 0; a < h.nfloat; a++) {
    const fa = h.floats[a];
    const out = { dim: fa.dim, type: fa.type, qbits: fa.qbits, pred: 0, min: fa.min, max: fa.max, sectionBytes: 0, data: null };
    if (fa.n > 0) {
      out.data = new Float32Array(nv * fa.dim);
      const q = new Int32Array(out.data.buffer);
      const res = decodeArray(r, h, `float attribute ${a}`, nv, fa.dim, false, false, predictors, q);
      out.pred = res.mode;
      out.sectionBytes = res.bytes;
      dequantize(q, nv, fa.dim, fa.min, fa.max, fa.qbits, out.data);
    } else {
      out.data = new Float32Array(0);
    }
    floats.push(out);
  }
  const ints = [];
  for (let a = 0; a < h.nint; a++) {
    const ia = h.ints[a];
    const out = { dim: ia.dim, type: ia.type, pred: 0, sectionBytes: 0, data: new Int32Array(ia.n * ia.dim) };
    if (ia.n > 0) {
      const res = decodeArray(r, h, `int attribute ${a}`, nv, ia.dim, true, false, predictors, out.data);
      out.pred = res.mode;
      out.sectionBytes = res.bytes;
    }
    ints.push(out);
  }
  if (r.pos !== bytes.length) fail('TRAILING_BYTES', `${bytes.length - r.pos} bytes`, r.pos);

  return {
    ncoord: nv, nnormal: h.nnormal, ntriangles: h.ntriangles, nfloat: h.nfloat, nint: h.nint,
    coords, normals,
    triangles: order ? reorderTriangles(tris, order) : tris,
    floats, ints,
    streamType: h.streamType, streamSize: h.streamSize, encodeMode: h.encodeMode,
    creaseAngle: h.creaseAngle, flags: h.flags, triangleOrderCoded: h.triangleOrderCoded,
    coordMin: h.coordMin, coordMax: h.coordMax, coordQbits: h.coordQbits, coordPred: cr.mode,
    normalMin: h.normalMin, normalMax: h.normalMax, normalQbits: h.normalQbits, normalPred: nr.mode,
    connectivityBytes: h.connectivityBytes, coordBytes: cr.bytes, normalBytes: nr.bytes,
  };
}

// ---------------------------------------------------------------------------
// Web3DCoding Table 1 (spec/web3dcoding-seed.txt, SC3DMC.md §11)

/**
 * Which attributes carry the sub-mesh index and the bone indices/weights
 * (w3dc_sc3dmc_layout_find): { count (Table 1: 0, 1, 8 or 9), texcoord,
 * skinFloat, jointsInt, weightsFloat, submeshInt } (attribute indices, -1 =
 * absent).  Texcoord: the first dim-2 TEXCOORD float attribute, else the
 * first dim-2 UNKNOWN one.  Literal layout: one UNKNOWN float attribute of
 * dim 1, 8 or 9.  Native layout: int JOINT_ID dim 4 + float WEIGHT dim 4;
 * sub-mesh: an UNKNOWN or INDEX int attribute of dim 1 (also beside a
 * literal dim 8).  Throws TOO_MANY_WEIGHTS (joints or weights wider than 4)
 * or NO_LAYOUT (two candidates for one role, joints without weights, mixed
 * layouts).
 */
export function layoutFind(mesh) {
  const layout = { count: 0, texcoord: -1, skinFloat: -1, jointsInt: -1, weightsFloat: -1, submeshInt: -1 };
  const pick = (role, a, what) => {
    if (layout[role] >= 0) fail('NO_LAYOUT', what);
    layout[role] = a;
  };
  let guessUv = -1;
  mesh.floats.forEach((fa, a) => {
    if (fa.dim === 2 && fa.type === FLOAT_TEXCOORD) {
      if (layout.texcoord < 0) layout.texcoord = a;
    } else if (fa.dim === 2 && fa.type === FLOAT_UNKNOWN) {
      if (guessUv < 0) guessUv = a;
    } else if (fa.type === FLOAT_WEIGHT) {
      if (fa.dim > 4) fail('TOO_MANY_WEIGHTS', 'weight attribute dim > 4');
      if (fa.dim === 4) pick('weightsFloat', a, 'two weight attributes');
    } else if (fa.type === FLOAT_UNKNOWN && (fa.dim === 1 || fa.dim === 8 || fa.dim === 9)) {
      pick('skinFloat', a, 'two Table 1 float attributes');
    }
  });
  if (layout.texcoord < 0) layout.texcoord = guessUv;
  mesh.ints.forEach((ia, a) => {
    if (ia.type === INT_JOINT_ID) {
      if (ia.dim > 4) fail('TOO_MANY_WEIGHTS', 'joint attribute dim > 4');
      if (ia.dim === 4) pick('jointsInt', a, 'two joint attributes');
    } else if (ia.dim === 1 && (ia.type === INT_UNKNOWN || ia.type === INT_INDEX)) {
      pick('submeshInt', a, 'two sub-mesh attributes');
    }
  });
  if ((layout.jointsInt >= 0) !== (layout.weightsFloat >= 0)) fail('NO_LAYOUT', 'joint ids without weights or weights without joint ids');
  const sub = layout.submeshInt >= 0 ? 1 : 0;
  if (layout.skinFloat >= 0) {
    const dim = mesh.floats[layout.skinFloat].dim;
    if (layout.jointsInt >= 0 || (sub && dim !== 8)) fail('NO_LAYOUT', 'literal and native layouts mixed');
    layout.count = dim + sub;
  } else {
    layout.count = (layout.jointsInt >= 0 ? 8 : 0) + sub;
  }
  return layout;
}

// The nearest integer of a decoded index component, floorf(x + 0.5f) as
// the C computes it; -1 (out of range) for huge or non-finite values.
function roundIndex(x) {
  if (!(x > -1e9 && x < 1e9)) return -1;
  return Math.floor(Math.fround(x + 0.5));
}

// Sub-mesh index of vertex v, or -1 when the layout has none.
function submeshOf(mesh, layout, v) {
  if (layout.submeshInt >= 0) return mesh.ints[layout.submeshInt].data[v];
  if (layout.skinFloat >= 0 && (layout.count === 1 || layout.count === 9)) {
    const fa = mesh.floats[layout.skinFloat];
    return roundIndex(fa.data[v * fa.dim + fa.dim - 1]);
  }
  return -1;
}

/**
 * Per-vertex Table 1 values of a decoded mesh (w3dc_sc3dmc_vertex_layout;
 * layout from layoutFind, or null to find it here): { submesh:
 * Uint32Array(n), joints: Uint16Array(4n), weights: Float32Array(4n) }.
 * Bone indices are rounded; weights renormalised to sum 1 (in float, as
 * the C); a zero weight's joint is 0.  Without weights: joints 0, weights
 * (1, 0, 0, 0); without sub-mesh index: 0.  Throws, with the vertex number
 * in `item`: BONE_OUT_OF_RANGE (index >= nbones; 0 = unchecked),
 * SUBMESH_OUT_OF_RANGE (>= nsubmeshes; 0 = unchecked), SHARED_VERTEX (for
 * counts 1 and 9, a triangle whose vertices carry different sub-mesh
 * indices), BAD_WEIGHTS (a negative or infinite weight, or all zero).
 */
export function vertexLayout(mesh, layout = null, nbones = 0, nsubmeshes = 0) {
  layout ??= layoutFind(mesh);
  const n = mesh.ncoord, fr = Math.fround;
  const submesh = new Uint32Array(n), joints = new Uint16Array(4 * n), weights = new Float32Array(4 * n);
  const skin = layout.skinFloat >= 0 ? mesh.floats[layout.skinFloat] : null;
  const idx = [0, 0, 0, 0], w = [0, 0, 0, 0];
  for (let v = 0; v < n; v++) {
    const s = submeshOf(mesh, layout, v);
    if (s < -1 || (s >= 0 && nsubmeshes && s >= nsubmeshes) || s > 0xffffffff)
      fail('SUBMESH_OUT_OF_RANGE', `Table 1: vertex ${v}: sub-mesh index ${s} of ${nsubmeshes}`, -1, v);
    submesh[v] = s < 0 ? 0 : s;
    if (layout.count < 8) {
      weights[4 * v] = 1;
      continue;
    }
    let sum = 0;
    for (let k = 0; k < 4; k++) {
      if (skin) {
        idx[k] = roundIndex(skin.data[v * skin.dim + k]);
        w[k] = skin.data[v * skin.dim + 4 + k];
      } else {
        idx[k] = mesh.ints[layout.jointsInt].data[4 * v + k];
        w[k] = mesh.floats[layout.weightsFloat].data[4 * v + k];
      }
      if (!(w[k] >= 0) || w[k] === Infinity) fail('BAD_WEIGHTS', `Table 1: vertex ${v}: weight ${k} is ${w[k]}`, -1, v);
      sum = fr(sum + w[k]);
    }
    if (sum === 0) fail('BAD_WEIGHTS', `Table 1: vertex ${v}: all weights are zero`, -1, v);
    for (let k = 0; k < 4; k++) {
      if (w[k] === 0) continue;   // a zero weight makes its bone index invalid
      if (idx[k] < 0 || idx[k] > 0xffff || (nbones && idx[k] >= nbones))
        fail('BONE_OUT_OF_RANGE', `Table 1: vertex ${v}: bone index ${idx[k]} of ${nbones} bones`, -1, v);
      joints[4 * v + k] = idx[k];
      weights[4 * v + k] = w[k] / sum;
    }
  }
  if (layout.count === 1 || layout.count === 9) {
    const t = mesh.triangles;
    for (let i = 0; i < t.length; i += 3) {
      const s0 = submeshOf(mesh, layout, t[i]);
      for (let k = 1; k < 3; k++) {
        if (submeshOf(mesh, layout, t[i + k]) !== s0)
          fail('SHARED_VERTEX', `Table 1: vertex ${t[i + k]} of triangle ${i / 3} is in another sub-mesh than vertex ${t[i]}`, -1, t[i + k]);
      }
    }
  }
  return { submesh, joints, weights };
}

// BBA stream decoder: streams of the independent ../shared/tools/bba_ref.py
// (both coding modes) decoded to the same values, the incremental decoder
// fed byte by byte, truncation and bit-flip sweeps, header checks.  The
// WebAssembly build (wasm.js) is held to bba.js object for object on the
// same streams, whole, byte by byte, cut and flipped.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { BbaError, Decoder, decodeAll, probe, validate, quantize, dequantize, CODED } from '../../www/js/decoders/bba.js';
import { decoderSets, python3, shared, sharedPath, throwsCode } from './common.mjs';

// Random streams from bba_ref.py, with the frames its own decoder reads back.
const DRIVER = `
import sys, json, random
sys.path.insert(0, sys.argv[1])
import bba_ref as b
out = []
for t in range(int(sys.argv[2])):
    for mode in (0, 1):
        h, frames = b._random_stream(random.Random(7000 + t), mode)
        if t == 0:
            frames[0] = (frames[0][0], 0, frames[0][2])
        est = b.CodecState(len(h['bones']))
        blob = b.write_header(h) + b''.join(b.encode_frame(h, est, *fr) for fr in frames)
        h2, p = b.read_header(blob)
        dst = b.CodecState(len(h2['bones']))
        dec = []
        while p < len(blob):
            ft, kfi, ups, p = b.decode_frame(h2, dst, blob, p)
            dec.append({'type': ft, 'kfi': kfi, 'updates': [[bi, sorted([int(c), v] for c, v in vals.items())] for bi, vals in ups]})
        out.append({'mode': mode, 'hex': blob.hex(), 'bones': h['bones'], 'frames': dec})
json.dump(out, sys.stdout)
`;

const streams = (() => {
  if (!python3 || !shared) return null;
  const r = spawnSync(python3, ['-c', DRIVER, sharedPath('tools'), '12'], { encoding: 'utf8', maxBuffer: 1 << 28 });
  if (r.status !== 0) throw new Error(`bba_ref.py driver: ${r.stderr}`);
  return JSON.parse(r.stdout).map((s) => ({ ...s, bytes: new Uint8Array(Buffer.from(s.hex, 'hex')) }));
})();
const NO_REF = !python3 ? 'python3 not found' : !shared ? 'no ../shared (bba_ref.py)' : false;

// The frames in the shape of bba_ref's decoder output.
function asRef(frames) {
  return frames.map((f) => ({
    type: f.type, kfi: f.keyFrameIndex,
    updates: f.updates.map((u) => {
      const vals = [];
      for (let c = 0; c < 16; c++) if ((u.mask >> c) & 1) vals.push([c, u.value[c]]);
      return [u.bone, vals];
    }),
  }));
}

test('bba: bba_ref.py streams decode to the same values (modes 0 and 1)', { skip: NO_REF }, async (t) => {
  for (const [i, s] of streams.entries()) {
    await t.test(`stream ${i >> 1} mode ${s.mode}`, () => {
      const { header, frames } = decodeAll(s.bytes);
      assert.equal(header.codingMode, s.mode);
      assert.deepEqual(header.bones.map((b) => [b.id, b.rotationOrder]), s.bones);
      assert.deepEqual(asRef(frames), s.frames);
    });
  }
});

test('bba: the incremental decoder fed byte by byte gives the same frames', { skip: NO_REF }, () => {
  for (const s of streams.slice(0, 6)) {
    const whole = decodeAll(s.bytes).frames;
    const dec = new Decoder();
    const got = [];
    for (let i = 0; i < s.bytes.length; i++) {
      dec.push(s.bytes.subarray(i, i + 1));
      for (let f; (f = dec.next());) got.push(f);
    }
    assert.equal(dec.next(), null);
    dec.finish();
    assert.deepEqual(asRef(got), asRef(whole));
    assert.equal(dec.pending, 0);
  }
});

test('bba: every prefix is "need more" or complete, never corrupt', { skip: NO_REF }, () => {
  for (const s of streams.slice(0, 4)) {
    const ends = new Set();
    const header = probe(s.bytes);
    let p = header.size;
    ends.add(p);
    while (p < s.bytes.length) {
      p += 4 + new DataView(s.bytes.buffer, s.bytes.byteOffset + p).getUint32(0);
      ends.add(p);
    }
    for (let n = 0; n < s.bytes.length; n++) {
      const dec = new Decoder();
      dec.push(s.bytes.subarray(0, n));
      while (dec.next());
      if (n === header.size) {
        assert.equal(throwsCode(assert, () => dec.finish(), `prefix ${n}`).code, 'NO_FRAMES');
      } else if (ends.has(n) && n > header.size) {
        dec.finish();  // a whole number of frames (numOutputFrames is 0 here)
      } else {
        assert.equal(throwsCode(assert, () => dec.finish(), `prefix ${n}`).code, 'TRUNCATED');
      }
      const err = n > header.size && !ends.has(n) ? throwsCode(assert, () => decodeAll(s.bytes.subarray(0, n)), `whole ${n}`) : null;
      if (err) assert.equal(err.code, 'TRUNCATED');
    }
  }
});

test('bba: single-bit flips throw a BbaError or decode within the ranges', { skip: NO_REF }, () => {
  for (const s of streams.filter((x) => x.bytes.length < 3000).slice(0, 4)) {
    for (let i = 0; i < s.bytes.length * 8; i++) {
      const bad = s.bytes.slice();
      bad[i >> 3] ^= 1 << (i & 7);
      try {
        const { header, frames } = decodeAll(bad);
        for (const f of frames) for (const u of f.updates) {
          assert.ok(u.bone < header.numBones);
          for (let c = 0; c < 16; c++) if ((u.mask >> c) & 1) assert.ok(Number.isFinite(u.value[c]));
        }
      } catch (e) {
        assert.ok(e instanceof BbaError, `bit ${i}: ${e && e.stack}`);
      }
    }
  }
});

// bba.js's outcome of fn(decoders): its value, or the error's code.
const outcome = (fn) => {
  try {
    return fn();
  } catch (e) {
    if (!(e instanceof BbaError)) throw e;
    return e.code;
  }
};

const wasmSet = (await decoderSets()).find((s) => s.name === 'wasm');
test('bba: the WebAssembly Decoder returns the JS frames, object for object', { skip: NO_REF || wasmSet.skip }, () => {
  const w = wasmSet.d.bba;
  for (const s of streams) {
    assert.deepStrictEqual(w.decodeAll(s.bytes), decodeAll(s.bytes));
    assert.equal(w.validate(s.bytes), validate(s.bytes));
  }
  // Byte by byte: the header as soon as it is complete, then each frame.
  for (const s of streams.slice(0, 4)) {
    const a = new Decoder(), b = new w.Decoder();
    for (let i = 0; i < s.bytes.length; i++) {
      a.push(s.bytes.subarray(i, i + 1));
      b.push(s.bytes.subarray(i, i + 1));
      for (let f; (f = a.next());) assert.deepStrictEqual(b.next(), f, `byte ${i}`);
      assert.equal(b.next(), null);
      assert.deepStrictEqual(b.header, a.header);
      assert.equal(b.pending, a.pending);
    }
    b.finish();
    b.close();
  }
  // Cuts and single-bit flips: the same frames or the same code.
  for (const s of streams.filter((x) => x.bytes.length < 3000).slice(0, 4)) {
    for (let n = 0; n < s.bytes.length; n += 7) {
      const cut = s.bytes.subarray(0, n);
      assert.deepStrictEqual(outcome(() => w.decodeAll(cut)), outcome(() => decodeAll(cut)), `cut at ${n}`);
    }
    for (let i = 0; i < s.bytes.length * 8; i += 3) {
      const bad = s.bytes.slice();
      bad[i >> 3] ^= 1 << (i & 7);
      assert.deepStrictEqual(outcome(() => w.decodeAll(bad)), outcome(() => decodeAll(bad)), `bit ${i}`);
    }
  }
  // Limits, the sticky failure, and the argument check.
  const s = streams[1].bytes;
  for (const limits of [{ maxBones: 1 }, { maxOutputFrames: 1 }, { maxFrameBytes: 8 }])
    assert.equal(outcome(() => w.decodeAll(s, limits)), outcome(() => decodeAll(s, limits)), JSON.stringify(limits));
  const dec = new w.Decoder();
  dec.push(Uint8Array.of(1, 2, 3));
  assert.equal(throwsCode(assert, () => dec.next(), 'bad magic').code, 'BAD_MAGIC');
  assert.equal(throwsCode(assert, () => dec.finish(), 'after a failure').code, 'BAD_MAGIC');
  dec.close();
  assert.equal(throwsCode(assert, () => dec.push(Uint8Array.of(1)), 'closed').code, 'BAD_MAGIC');
  const closed = new w.Decoder();
  closed.close();
  assert.equal(throwsCode(assert, () => closed.next(), 'closed').code, 'BAD_ARGUMENT');
  assert.throws(() => w.decodeAll([1, 2, 3]), TypeError);
});

// A mode-0 header by hand: magic, version, mode, flags, rate, frames, bones.
function header0(bones, { fps = [30, 1], frames = 0, version = 1, mode = 0 } = {}) {
  const out = new Uint8Array(22 + 3 * bones.length), dv = new DataView(out.buffer);
  out.set([0x42, 0x42, 0x41, 0x31, version, mode]);
  dv.setUint32(8, fps[0]); dv.setUint32(12, fps[1]); dv.setUint32(16, frames); dv.setUint16(20, bones.length);
  bones.forEach(([id, order], i) => { dv.setUint16(22 + 3 * i, id); out[24 + 3 * i] = order; });
  return out;
}

// A raw frame: type, keyFrameIndex, one bone (index 0 of a 1-bone table,
// 1 index bit) with translation x only.
function frame0(type, kfi, tx) {
  const out = new Uint8Array(4 + 5 + 2 + 4), dv = new DataView(out.buffer);
  dv.setUint32(0, out.length - 4);
  out[4] = type; dv.setUint16(5, kfi); dv.setUint16(7, 1);
  // bits: boneIndex 0 (1 bit), groups 10000, tx ty tz = 100 -> 0 10000 100 (9 bits)
  out[9] = 0b01000010; out[10] = 0b00000000;
  dv.setFloat32(11, tx);
  return out;
}

const cat = (...parts) => { const n = parts.reduce((a, p) => a + p.length, 0), o = new Uint8Array(n); let at = 0; for (const p of parts) { o.set(p, at); at += p.length; } return o; };

test('bba: a hand-made raw stream', () => {
  const bytes = cat(header0([[3, 0]], { frames: 4 }), frame0(0, 0, 1.5), frame0(1, 2, -2));
  const { header, frames } = decodeAll(bytes);
  assert.equal(header.numOutputFrames, 4);
  assert.deepEqual(frames.map((f) => [f.type, f.keyFrameIndex, f.updates[0].mask, f.updates[0].value[0]]), [[0, 0, 1, 1.5], [1, 2, 1, -2]]);
  assert.equal(validate(bytes), 2);
  assert.equal(throwsCode(assert, () => decodeAll(cat(header0([[3, 0]], { frames: 5 }), frame0(0, 0, 1))), 'count').code, 'OUTPUT_FRAMES');
  assert.equal(throwsCode(assert, () => decodeAll(cat(header0([[3, 0]]), frame0(1, 0, 1))), 'P first').code, 'FIRST_NOT_INTRA');
  const nan = frame0(0, 0, 0);
  new DataView(nan.buffer).setUint32(11, 0x7fc00000);
  assert.equal(throwsCode(assert, () => decodeAll(cat(header0([[3, 0]]), nan)), 'NaN').code, 'NOT_FINITE');
  const long = frame0(0, 0, 1);
  new DataView(long.buffer).setUint32(0, 12);
  assert.equal(throwsCode(assert, () => decodeAll(cat(header0([[3, 0]]), long, new Uint8Array(1))), 'size').code, 'FRAME_SIZE');
  // A reserved frame type is skipped by its size.
  const skipped = frame0(7, 0, 0);
  assert.equal(decodeAll(cat(header0([[3, 0]]), frame0(0, 0, 1), skipped)).frames[1].skipped, true);
});

test('bba: header checks', () => {
  const code = (bytes, limits) => throwsCode(assert, () => probe(bytes, limits), 'probe').code;
  assert.equal(code(new Uint8Array([0x42, 0x42, 0x41, 0x32])), 'BAD_MAGIC');
  assert.equal(probe(new Uint8Array([0x42, 0x42])), null);             // need more
  assert.equal(probe(header0([[1, 0]]).subarray(0, 23)), null);
  assert.equal(code(header0([[1, 0]], { version: 2 })), 'BAD_VERSION');
  assert.equal(code(header0([[1, 0]], { mode: 2 })), 'BAD_CODING_MODE');
  assert.equal(code(header0([[1, 0]], { fps: [0, 1] })), 'BAD_FRAME_RATE');
  assert.equal(code(header0([])), 'NO_BONES');
  assert.equal(code(header0([[1024, 0]])), 'BONE_ID_RANGE');
  assert.equal(code(header0([[1, 0], [1, 0]])), 'DUPLICATE_BONE_ID');
  assert.equal(code(header0([[1, 24]])), 'ROTATION_ORDER');
  assert.equal(code(header0([[1, 0], [2, 0]]), { maxBones: 1, maxOutputFrames: 10, maxFrameBytes: 100 }), 'OVER_BONE_LIMIT');
  const h = header0([[1, 0]]);
  new DataView(h.buffer).setUint16(20, 1025);
  assert.equal(code(h), 'TOO_MANY_BONES');
  const dec = new Decoder({ maxBones: 4, maxOutputFrames: 10, maxFrameBytes: 8 });
  dec.push(cat(header0([[1, 0]]), frame0(0, 0, 1)));
  assert.equal(throwsCode(assert, () => dec.next(), 'frame limit').code, 'OVER_BYTE_LIMIT');
  assert.equal(throwsCode(assert, () => dec.next(), 'after failure').code, 'OVER_BYTE_LIMIT');
});

test('bba: quantisers (§5.3)', () => {
  const q = { nbits: [8, 10, 8, 8, 10, 8], min: [[-1, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]], max: [[1, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]] };
  assert.equal(quantize(q, 0, 0, -1), 0);
  assert.equal(quantize(q, 0, 0, 1), 255);
  assert.equal(quantize(q, 0, 0, 5), 255);            // clamped
  assert.equal(dequantize(q, 0, 1, 17), 0);           // max <= min: the minimum
  assert.equal(quantize(q, 1, 0, Math.PI), 0);        // periodic: pi wraps to -pi
  assert.equal(dequantize(q, 1, 0, 512), -Math.PI + 512 * (2 * Math.PI / 1024));
  for (let i = 0; i < 256; i++) assert.equal(quantize(q, 0, 0, dequantize(q, 0, 0, i)), i);
  assert.equal(CODED, 1);
});

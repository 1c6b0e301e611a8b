// W3DV / W3DS / W3DA readers: containers written by writers.mjs
// (docs/VBUF.md), read back as views; every prefix, bad fields and
// misaligned or overlapping arrays are refused with a code.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readAnimation, readAnimationHeader, readMesh, readSkeleton, VbufError, GL_FLOAT, GL_UNSIGNED_BYTE } from '../../www/js/decoders/vbuf.js';
import { throwsCode } from './common.mjs';
import { writeAnimation, writeMesh, writeSkeleton } from './writers.mjs';

const tri = () => ({
  positions: Float32Array.of(0, 0, 0, 1, 0, 0, 0, 1, 0), normals: Float32Array.of(0, 0, 1, 0, 0, 1, 0, 0, 1),
  texcoords: Float32Array.of(0, 0, 1, 0, 0, 1), joints: Uint8Array.of(0, 0, 0, 0, 1, 0, 0, 0, 2, 1, 0, 0),
  weights: Float32Array.of(1, 0, 0, 0, 1, 0, 0, 0, 0.5, 0.5, 0, 0), indices: Uint16Array.of(0, 1, 2, 2, 1, 0),
  submeshes: [{ material: 0, first: 0, count: 3 }, { material: 1, first: 3, count: 3 }],
});

test('vbuf: W3DV round trip, views without copies', () => {
  const m = tri(), bytes = writeMesh(m);
  const r = readMesh(bytes);
  assert.equal(r.vertexCount, 3);
  assert.equal(r.indexCount, 6);
  for (const k of ['positions', 'normals', 'texcoords', 'weights', 'joints', 'indices']) {
    assert.deepEqual([...r[k]], [...m[k]], k);
    assert.equal(r[k].buffer, bytes.buffer, `${k} is a view`);
  }
  assert.equal(r.jointsType, GL_UNSIGNED_BYTE);
  assert.deepEqual(r.submeshes, [{ material: 0, firstIndex: 0, indexCount: 3 }, { material: 1, firstIndex: 3, indexCount: 3 }]);
  assert.deepEqual([...r.bboxMax], [1, 1, 1]);
  assert.equal(r.attributes.length, 5);
  // 32-bit indices, 16-bit joints, no optional arrays.
  const big = readMesh(writeMesh({ positions: m.positions, indices: Uint32Array.of(0, 1, 2), joints: Uint16Array.of(0, 0, 0, 0, 300, 0, 0, 0, 1, 0, 0, 0), weights: m.weights }));
  assert.equal(big.indices.constructor, Uint32Array);
  assert.equal(big.joints.constructor, Uint16Array);
  assert.equal(big.normals, null);
  // An unaligned Uint8Array is copied once, then read.
  const shifted = new Uint8Array(bytes.length + 4);
  shifted.set(bytes, 4);
  assert.deepEqual([...readMesh(shifted.subarray(4)).positions], [...m.positions]);
  assert.deepEqual([...readMesh(bytes.buffer).indices], [...m.indices]);
});

test('vbuf: W3DV hostile containers', () => {
  const good = writeMesh(tri());
  const code = (edit) => {
    const b = good.slice(), dv = new DataView(b.buffer);
    edit(b, dv);
    return throwsCode(assert, () => readMesh(b), 'readMesh').code;
  };
  for (let n = 0; n < good.length; n++) {
    const err = throwsCode(assert, () => readMesh(good.slice(0, n)), `prefix ${n}`);
    assert.ok(err instanceof VbufError && err.code === 'TRUNCATED', `prefix ${n}: ${err.code}`);
  }
  assert.equal(code((b) => { b[0] = 0x58; }), 'BAD_MAGIC');
  assert.equal(code((b, dv) => dv.setUint16(4, 2, true)), 'BAD_VERSION');
  assert.equal(code((b, dv) => dv.setUint16(6, 40, true)), 'BAD_FIELD');
  assert.equal(code((b, dv) => dv.setUint32(8, b.length - 16, true)), 'BAD_SIZE');
  assert.equal(code((b) => { b[20] = 3; }), 'BAD_FIELD');                      // index size
  assert.equal(code((b, dv) => dv.setUint32(16, 7, true)), 'BAD_FIELD');       // not a multiple of 3
  assert.equal(code((b, dv) => dv.setUint32(32, 8 + dv.getUint32(32, true), true)), 'BAD_LAYOUT');  // misaligned
  assert.equal(code((b, dv) => dv.setUint32(32, 0xfffffff0, true)), 'BAD_LAYOUT');
  assert.equal(code((b, dv) => dv.setUint32(64 + 4, b.length, true)), 'BAD_LAYOUT');   // positions past the end
  assert.equal(code((b, dv) => dv.setUint32(64 + 8, 12, true)), 'BAD_FIELD');  // positions length
  assert.equal(code((b) => { b[64 + 16] = 1; }), 'BAD_FIELD');                 // two POSITION entries
  assert.equal(code((b) => { b[64 + 1] = 4; }), 'BAD_FIELD');                  // components
  assert.equal(code((b, dv) => dv.setUint16(64 + 48 + 2, GL_FLOAT, true)), 'BAD_FIELD');  // float joints
  assert.equal(code((b, dv) => dv.setUint32(64 + 80 + 16 + 8, 4, true)), 'BAD_FIELD');  // sub-mesh past the indices
  assert.equal(code((b, dv) => dv.setUint16(22, 0, true)), 'BAD_FIELD');       // no sub-mesh
  for (let i = 0; i < 64 * 8; i++) {
    const b = good.slice();
    b[i >> 3] ^= 1 << (i & 7);
    try {
      const r = readMesh(b);
      assert.ok(r.positions.length === 3 * r.vertexCount);
    } catch (e) {
      assert.ok(e instanceof VbufError, `bit ${i}: ${e && e.stack}`);
    }
  }
});

test('vbuf: W3DS and W3DA round trips and checks', () => {
  const local = new Float32Array(32).map((_, i) => i), inv = new Float32Array(32).map((_, i) => -i);
  const s = readSkeleton(writeSkeleton([-1, 0], local, inv));
  assert.equal(s.boneCount, 2);
  assert.deepEqual([...s.parents], [-1, 0]);
  assert.deepEqual([...s.bindLocal], [...local]);
  assert.deepEqual([...s.inverseBind], [...inv]);
  assert.equal(throwsCode(assert, () => readSkeleton(writeSkeleton([-1, 1], local, inv)), 'self parent').code, 'BAD_FIELD');
  assert.equal(throwsCode(assert, () => readSkeleton(writeSkeleton([-1, 2], local, inv)), 'parent range').code, 'BAD_FIELD');
  assert.equal(throwsCode(assert, () => readMesh(writeSkeleton([-1, 0], local, inv)), 'kind').code, 'BAD_MAGIC');
  const mats = new Float32Array(3 * 2 * 16).map((_, i) => i / 7);
  const a = readAnimation(writeAnimation(3, 2, [30, 1], mats));
  assert.deepEqual([a.frameCount, a.boneCount, a.fpsNum, a.fpsDen], [3, 2, 30, 1]);
  assert.deepEqual([...a.local], [...mats]);
  assert.equal(throwsCode(assert, () => readAnimation(writeAnimation(3, 2, [0, 1], mats)), 'fps').code, 'BAD_FIELD');
  assert.equal(throwsCode(assert, () => readAnimation(writeAnimation(4, 2, [30, 1], mats)), 'frames').code, 'BAD_LAYOUT');
  const w3da = writeAnimation(3, 2, [30, 1], mats);
  for (let n = 0; n < w3da.length; n++) assert.equal(throwsCode(assert, () => readAnimation(w3da.slice(0, n)), `prefix ${n}`).code, 'TRUNCATED');
  // The header alone, as it arrives first: the same fields, checked against
  // the size it declares.
  const h = readAnimationHeader(w3da.slice(0, 32));
  assert.deepEqual([h.frameCount, h.boneCount, h.fpsNum, h.fpsDen, h.offset, h.size], [3, 2, 30, 1, 32, w3da.length]);
  for (let n = 0; n < 32; n++) assert.equal(throwsCode(assert, () => readAnimationHeader(w3da.slice(0, n)), `header prefix ${n}`).code, 'TRUNCATED');
  const lying = w3da.slice(0, 32);
  new DataView(lying.buffer).setUint32(12, 4, true);  // more frames than the declared size holds
  assert.equal(throwsCode(assert, () => readAnimationHeader(lying), 'frames').code, 'BAD_LAYOUT');
  assert.equal(throwsCode(assert, () => readAnimationHeader(writeMesh(tri())), 'kind').code, 'BAD_MAGIC');
});

// Poses: the 24 Euler orders against the table of BBA.md §6.2, slerp,
// key-frame interpolation and timing (§5.6), I-frame reset (§5.4), the bind
// pose giving identity skinning matrices, CPU skinning (§6.5).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { bind, parse } from '../../www/js/decoders/anm.js';
import { decodeAll, eulerFromQuat, eulerToQuat } from '../../www/js/decoders/bba.js';
import { Clip, clipDecode, interpolate, localMatrix, matrices, normalMatrices, skeleton, skin, POSE_R, POSE_STRIDE, POSE_T } from '../../www/js/decoders/pose.js';
import { mat4FromAxisAngle, mat4Mul, quatToMat4, xformIdentity, xformLocalMatrix } from '../../www/js/decoders/xform.js';
import { writeAnm, writeBba } from './writers.mjs';

const close = (a, b, eps, what) => {
  assert.equal(a.length, b.length, what);
  for (let i = 0; i < a.length; i++) assert.ok(Math.abs(a[i] - b[i]) <= eps, `${what}[${i}]: ${a[i]} vs ${b[i]}`);
};

// BBA.md §6.2: o -> name; static ('s') orders apply a1, a2, a3 about the
// named fixed axes (matrix R3·R2·R1), rotating ('r') ones compose R1·R2·R3.
const ORDERS = ['XYZs', 'ZYXr', 'XYXs', 'XYXr', 'XZYs', 'YZXr', 'XZXs', 'XZXr', 'YZXs', 'XZYr', 'YZYs', 'YZYr',
  'YXZs', 'ZXYr', 'YXYs', 'YXYr', 'ZXYs', 'YXZr', 'ZXZs', 'ZXZr', 'ZYXs', 'XYZr', 'ZYZs', 'ZYZr'];
const axis = { X: [1, 0, 0], Y: [0, 1, 0], Z: [0, 0, 1] };

test('pose: the 24 Euler orders match the table of BBA.md §6.2', () => {
  const a = [0.3, -0.7, 1.1];
  ORDERS.forEach((name, o) => {
    const R = [0, 1, 2].map((k) => mat4FromAxisAngle(...axis[name[k]], a[k]));
    const expected = name[3] === 's' ? mat4Mul(mat4Mul(R[2], R[1]), R[0]) : mat4Mul(mat4Mul(R[0], R[1]), R[2]);
    const q = eulerToQuat(o, a);
    close(quatToMat4(q), expected, 2e-7, `order ${o} ${name}`);
    // And back: the triple found gives the same rotation.
    const back = eulerFromQuat(o, q);
    close(quatToMat4(eulerToQuat(o, back)), expected, 2e-7, `order ${o} round trip`);
  });
});

test('pose: interpolation is linear for T and shortest-arc slerp for R', () => {
  const a = new Float64Array(POSE_STRIDE), b = new Float64Array(POSE_STRIDE), out = new Float64Array(POSE_STRIDE);
  a.set([0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 0, 0, 0]);
  b.set(a);
  b[POSE_T] = 4;
  const h = Math.SQRT1_2;
  b.set([0, 0, -h, -h], POSE_R);   // -q of a 90° turn about z: the short way is +45°
  interpolate(a, 0, b, 0, 0.5, out, 0);
  assert.equal(out[POSE_T], 2);
  const s = Math.sin(Math.PI / 8), c = Math.cos(Math.PI / 8);
  close(out.subarray(POSE_R, POSE_R + 4), [0, 0, s, c], 1e-12, 'slerp');
  interpolate(a, 0, a, 0, 0.3, out, 0);   // identical rotations: normalised lerp
  close(out.subarray(POSE_R, POSE_R + 4), [0, 0, 0, 1], 0, 'nlerp');
});

const bone = (id, parent, translation = [0, 0, 0]) => ({ id, parent, xform: { ...xformIdentity(), translation } });
const twoBones = () => skeleton(parse(writeAnm([[bone(0, -1, [0, 1, 0]), bone(1, 0, [0, 1, 0])]])));

test('pose: key frames, interpolated frames, timing and looping (§5.6)', () => {
  const skel = twoBones();
  const bytes = writeBba([[0, 0], [1, 0], [7, 0]], [
    [0, 0, [[0, { 0: 1 }]]],
    [1, 3, [[0, { 0: 5 }], [1, { 5: Math.PI / 2 }], [2, { 0: 9 }]]],
    [0, 0, [[1, { 1: 3 }]]],   // I-frame: back to the initial pose, then ty of bone 1
  ]);
  const clip = clipDecode(skel, bytes);
  assert.equal(clip.unknownBones, 1);   // boneID 7 is not in the skeleton
  assert.deepEqual(clip.keyFrame, [0, 4, 5]);
  assert.equal(clip.numFrames, 6);
  const tx = [0, 1, 2, 3, 4].map((j) => clip.sample(j)[POSE_T]);
  close(tx, [1, 2, 3, 4, 5], 1e-12, 'interpolated translation');
  // Bone 1's r3 goes 0 -> pi/2 over 4 frames: frame 2 is 45° about z.
  const mid = clip.sample(2).subarray(POSE_STRIDE + POSE_R, POSE_STRIDE + POSE_R + 4);
  close(mid, [0, 0, Math.sin(Math.PI / 8), Math.cos(Math.PI / 8)], 1e-7, 'slerped rotation');  // pi/2 went through a float32
  // The I-frame reset bone 0 to its ANM translation (0, 1, 0).
  const last = clip.sample(5);
  close(last.subarray(0, 3), [0, 1, 0], 0, 'reset');
  close(last.subarray(POSE_STRIDE, POSE_STRIDE + 3), [0, 3, 0], 1e-7, 'bone 1 ty');
  // Fractional frames blend like interpolated ones; time wraps.
  assert.ok(Math.abs(clip.sample(0.5)[POSE_T] - 1.5) < 1e-12);
  assert.equal(clip.frameAt(1 / 30), 1);
  assert.equal(clip.frameAt(6 / 30 + 1e-9) < 1e-6, true);   // looped back to frame 0
  assert.equal(clip.frameAt(5.5 / 30), 5);                  // past the last frame: held
  assert.equal(clip.frameAt(100, false), 5);
  assert.equal(clip.frameAt(-1, false), 0);
  // The same clip fed frame by frame.
  const streamed = new Clip(skel, decodeAll(bytes).header);
  for (const f of decodeAll(bytes).frames) streamed.addFrame(f);
  assert.deepEqual(streamed.keys, clip.keys);
});

test('pose: the bind pose gives identity skinning matrices and unmoved vertices', () => {
  const rot = { rotation: [0.3, 0.4, 0.5, 0.7], scale: [1, 2, 1], center: [0.1, 0, 0] };
  const anm = parse(writeAnm([[bone(0, -1, [0, 1, 0]), { id: 1, parent: 0, xform: { ...xformIdentity(), translation: [1, 0, 0], ...rot } }]]));
  const skel = skeleton(anm);
  const clip = new Clip(skel, { fpsNum: 30, fpsDen: 1, bones: [{ id: 1, rotationOrder: 13 }] });
  const pose = clip.sample(0);
  close(localMatrix(pose, 1), xformLocalMatrix(anm.bones[1].xform), 1e-6, 'local of the initial pose');
  const K = new Float32Array(32), G = matrices(skel, pose, new Float32Array(32), K);
  close(G, bind(anm).global, 1e-6, 'global of the initial pose');
  for (let b = 0; b < 2; b++) close(K.subarray(16 * b, 16 * b + 16), [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], 1e-6, `K ${b}`);
  const P = Float32Array.of(0.5, 0.25, -1), N = Float32Array.of(0, 0, 1), outP = new Float32Array(3), outN = new Float32Array(3);
  skin(skel, K, normalMatrices(K, 2), 1, P, N, Uint16Array.of(0, 1, 0, 0), Float32Array.of(0.5, 0.5, 0, 0), outP, outN);
  close(outP, P, 1e-6, 'position');
  close(outN, N, 1e-6, 'normal');
});

test('pose: CPU skinning blends bones, drops unknown ones', () => {
  const skel = twoBones();
  const bytes = writeBba([[0, 0], [1, 0]], [[0, 0, [[1, { 0: 2, 1: 1 }]]]]);   // bone 1 moves by (2, 0, 0)
  const clip = clipDecode(skel, bytes);
  const K = new Float32Array(32);
  matrices(skel, clip.sample(0), new Float32Array(32), K);
  const P = Float32Array.of(0, 2, 0, 0, 2, 0, 0, 2, 0, 0, 2, 0), out = new Float32Array(12);
  const joints = Uint16Array.of(1, 0, 0, 0, 0, 1, 0, 0, 9, 0, 0, 0, 1, 9, 0, 0);
  const weights = Float32Array.of(1, 0, 0, 0, 0.5, 0.5, 0, 0, 1, 0, 0, 0, 0.5, 0.5, 0, 0);
  const dropped = skin(skel, K, null, 4, P, null, joints, weights, out, null);
  close(out, [2, 2, 0, 1, 2, 0, 0, 2, 0, 2, 2, 0], 1e-6, 'skinned');
  assert.equal(dropped, 2);   // boneID 9 twice
});

test('pose: localCoordinates 0 skeletons are turned into local poses', () => {
  const anm = parse(writeAnm([[bone(0, -1, [0, 1, 0]), bone(1, 0, [0, 3, 0])]], 0));
  const skel = skeleton(anm);
  close(skel.initial.subarray(POSE_STRIDE, POSE_STRIDE + 3), [0, 2, 0], 1e-6, 'local translation');
  const K = new Float32Array(32);
  matrices(skel, skel.initial, new Float32Array(32), K);
  close(K.subarray(16, 32), [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], 1e-6, 'K');
});

// The viewer's client-side path on packages made by the C packer from
// ../shared/content: package.js -> sc3dmc.js (+ Table 1) -> anm.js ->
// bba.js -> pose.js, every clip sampled and skinned on the CPU; the skinned
// mesh stays finite and near its bind-pose size.  The mesh also decodes to
// the same dump as the C decoder's, and every clip to the same poses; the
// WebAssembly build (when make built it) gives the same mesh and skeleton.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readdirSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { parse as parsePackage } from '../../www/js/decoders/package.js';
import { decode, vertexLayout } from '../../www/js/decoders/sc3dmc.js';
import { parse as parseAnm } from '../../www/js/decoders/anm.js';
import * as pose from '../../www/js/decoders/pose.js';
import { decodeAll } from '../../www/js/decoders/bba.js';

const { clipDecode, matrices, normalMatrices, skeleton, skin } = pose;
import { decoderSets, readBytes, runW3dc, shared, sharedPath, w3dcDecodes, w3dcHas } from './common.mjs';
import { bbaDump, sc3dmcDump, stripComments } from './dump.mjs';

const MODELS = ['CesiumMan', 'Fox'];
const wasm = (await decoderSets()).find((s) => s.name === 'wasm');

function pack(model) {
  const src = sharedPath('content', model);
  const file = readdirSync(src, { recursive: true }).map(String).find((f) => /\.(glb|gltf)$/.test(f));
  const out = join(mkdtempSync(join(tmpdir(), 'w3dc-js-')), model);
  const r = runW3dc(['pack', join(src, file), '-o', out]);
  assert.equal(r.status, 0, r.stderr);
  return out;
}

function extent(p) {
  let lo = Infinity, hi = -Infinity;
  for (const x of p) { lo = Math.min(lo, x); hi = Math.max(hi, x); }
  return hi - lo;
}

test('pipeline: packed characters decode, pose and skin in JS', { skip: !shared ? 'no ../shared' : !w3dcHas('pack') || !w3dcDecodes('.s3d') || !w3dcDecodes('.bba') ? 'w3dc pack / decode .s3d .bba not in $W3DC_BIN' : false }, async (t) => {
  for (const model of MODELS) {
    await t.test(`pipeline ${model}`, () => {
      const dir = pack(model);
      const json = readdirSync(dir).find((f) => f.endsWith('.json'));
      const pkg = parsePackage(readFileSync(join(dir, json)));
      const shape = pkg.shapes.find((s) => s.animation);
      assert.ok(shape, 'an animated shape');
      const bytes = readBytes(join(dir, shape.filename));
      const mesh = decode(bytes);
      // The C decoder reads the packer's stream the same way.
      const c = runW3dc(['decode', join(dir, shape.filename)]);
      assert.equal(c.status, 0, c.stderr);
      assert.equal(stripComments(sc3dmcDump(mesh, bytes.length)), stripComments(c.stdout));
      const anmBytes = readBytes(join(dir, shape.animation.anmFilename));
      const anm = parseAnm(anmBytes);
      if (wasm.skip) {
        t.diagnostic(`${model}: JS only: ${wasm.skip}`);
      } else {
        assert.equal(stripComments(sc3dmcDump(wasm.d.sc3dmc.decode(bytes), bytes.length)), stripComments(c.stdout), 'wasm mesh dump');
        assert.deepStrictEqual(wasm.d.anm.parse(anmBytes), anm, 'wasm skeleton');
      }
      const skel = skeleton(anm);
      const { joints, weights } = vertexLayout(mesh, null, 1024, shape.materials.length);
      const n = mesh.ncoord, size = extent(mesh.coords);
      const K = new Float32Array(16 * skel.boneCount), G = new Float32Array(16 * skel.boneCount);
      const P = new Float32Array(3 * n), N = new Float32Array(3 * n);
      // The bind pose leaves the mesh where it is.
      matrices(skel, skel.initial, G, K);
      assert.equal(skin(skel, K, normalMatrices(K, skel.boneCount), n, mesh.coords, mesh.normals, joints, weights, P, N), 0);
      for (let i = 0; i < P.length; i++) assert.ok(Math.abs(P[i] - mesh.coords[i]) <= 1e-3 * size, `bind pose vertex ${i / 3 | 0}`);
      assert.ok(shape.animation.streams.length >= 1);
      for (const s of shape.animation.streams) {
        const bba = readBytes(join(dir, s.fileName));
        const clip = clipDecode(skel, bba);
        const c = runW3dc(['decode', join(dir, s.fileName), '--anm', join(dir, shape.animation.anmFilename)]);
        assert.equal(c.status, 0, c.stderr);
        assert.equal(stripComments(bbaDump(decodeAll(bba), bba.length, pose, skel, true)), stripComments(c.stdout), `${s.name}: dump`);
        if (!wasm.skip) assert.equal(stripComments(bbaDump(wasm.d.bba.decodeAll(bba), bba.length, pose, skel, true)), stripComments(c.stdout), `${s.name}: wasm dump`);
        assert.ok(clip.numFrames >= 2, `${s.name}: ${clip.numFrames} frames`);
        assert.equal(clip.unknownBones, 0);
        for (let j = 0; j < clip.numFrames; j += Math.max(1, clip.numFrames >> 3)) {
          matrices(skel, clip.sample(j), G, K);
          skin(skel, K, normalMatrices(K, skel.boneCount), n, mesh.coords, mesh.normals, joints, weights, P, N);
          assert.ok(P.every(Number.isFinite) && N.every(Number.isFinite), `${s.name} frame ${j}: finite`);
          const e = extent(P);
          assert.ok(e > 0.3 * size && e < 3 * size, `${s.name} frame ${j}: extent ${e} vs ${size}`);
        }
      }
    });
  }
});

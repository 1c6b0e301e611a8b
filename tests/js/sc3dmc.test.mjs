// SC3DMC JS decoder: the reference vectors bit for bit, the C decoder
// (differential), and hostile inputs.  The WebAssembly build (wasm.js) is
// held to the same vectors and the same C dumps, and returns what the JS
// decoder returns, object for object.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { decode, layoutFind, probe, Sc3dmcError, vertexLayout } from '../../www/js/decoders/sc3dmc.js';
import { sc3dmcDump, stripComments } from './dump.mjs';
import { decoderSets, shared, NO_SHARED, sharedPath, readBytes, w3dc, runW3dc, w3dcDecodes, throwsCode } from './common.mjs';

// Every case folder with a stream and the reference decoder's dump.
function vectors() {
  if (!shared) return [];
  const out = [];
  for (const set of ['sc3dmc', 'sc3dmc-real']) {
    const dir = sharedPath('vectors', set);
    if (!existsSync(dir)) continue;
    for (const c of readdirSync(dir).sort()) {
      const s3d = join(dir, c, `${c}.s3d`), ref = join(dir, c, 'decoded.txt');
      if (existsSync(s3d) && existsSync(ref)) out.push({ name: `${set}/${c}`, s3d, ref });
    }
    // h5: the reference decoder's dump of our model encoder's stream.
    const h5 = join(dir, 'h5_valence300');
    if (existsSync(join(h5, 'decoded_validfan_pymodel.txt')))
      out.push({ name: `${set}/h5_valence300_validfan`, s3d: join(h5, 'h5_valence300_validfan_pymodel.s3d'), ref: join(h5, 'decoded_validfan_pymodel.txt') });
  }
  return out;
}

// First differing line of two dumps, or null.
function firstDiff(a, b) {
  const x = stripComments(a).split('\n'), y = stripComments(b).split('\n');
  for (let i = 0; i < Math.max(x.length, y.length); i++)
    if (x[i] !== y[i]) return `line ${i + 1}: js "${x[i]}" vs "${y[i]}"`;
  return null;
}

const cases = vectors();
const sets = await decoderSets();

for (const set of sets) {
  test(`sc3dmc vectors reproduce decoded.txt (${set.name})`, { skip: set.skip || (shared ? false : NO_SHARED) }, async (t) => {
    assert.ok(cases.length >= 50, `only ${cases.length} vectors found`);
    for (const c of cases) {
      await t.test(c.name, () => {
        const bytes = readBytes(c.s3d);
        const diff = firstDiff(sc3dmcDump(set.d.sc3dmc.decode(bytes), bytes.length), readFileSync(c.ref, 'utf8'));
        assert.equal(diff, null);
      });
    }
  });
}

// Every .s3d of the vector folders (reference streams and variants).
function streams() {
  const out = [];
  for (const set of ['sc3dmc', 'sc3dmc-real']) {
    const dir = sharedPath('vectors', set);
    for (const c of readdirSync(dir).sort())
      for (const f of existsSync(join(dir, c)) && !c.includes('.') ? readdirSync(join(dir, c)) : [])
        if (f.endsWith('.s3d')) out.push({ name: `${set}/${c}/${f}`, path: join(dir, c, f) });
  }
  return out;
}

const cDecodes = w3dcDecodes('.s3d');
test(`sc3dmc ${sets.filter((s) => !s.skip).map((s) => s.name).join(' and ')} decode equals C w3dc decode`, { skip: !shared ? NO_SHARED : !cDecodes ? 'w3dc decode .s3d not in $W3DC_BIN' : false }, async (t) => {
  for (const s of streams()) {
    await t.test(s.name, () => {
      const bytes = readBytes(s.path);
      const c = runW3dc(['decode', s.path]);
      for (const set of sets.filter((x) => !x.skip)) {
        let dump;
        try {
          dump = sc3dmcDump(set.d.sc3dmc.decode(bytes), bytes.length);
        } catch (e) {
          assert.notEqual(c.status, 0, `${set.name} fails (${e.code}) where C decodes`);
          // The WebAssembly build is the C: the same refusal, word for word.
          if (set.name === 'wasm') assert.ok(c.stderr.includes(e.message), `wasm "${e.message}" vs C ${c.stderr}`);
          continue;
        }
        assert.equal(c.status, 0, `C fails where ${set.name} decodes: ${c.stderr}`);
        assert.equal(firstDiff(dump, c.stdout), null, set.name);
      }
    });
  }
});

const wasmSet = sets.find((s) => s.name === 'wasm');
test('sc3dmc wasm decode returns the JS decode, object for object', { skip: wasmSet.skip || (shared ? false : NO_SHARED) }, async (t) => {
  for (const s of streams()) {
    await t.test(s.name, () => {
      const bytes = readBytes(s.path);
      let js;
      try {
        js = decode(bytes);
      } catch (e) {
        // Refused by both, with the same Error class and code.
        const w = throwsCode(assert, () => wasmSet.d.sc3dmc.decode(bytes), s.name);
        assert.ok(w instanceof Sc3dmcError && w.code === e.code, `wasm ${w.code} vs JS ${e.code}`);
        return;
      }
      // Same keys in the same order, same typed array types, same bits.
      const w = wasmSet.d.sc3dmc.decode(bytes);
      assert.deepEqual(Object.keys(w), Object.keys(js));
      assert.deepStrictEqual(w, js);
    });
  }
  // The limits reach the C decoder.
  const bytes = readBytes(cases[0].s3d);
  assert.equal(throwsCode(assert, () => wasmSet.d.sc3dmc.decode(bytes, { maxVertices: 1 }), 'maxVertices 1').code, 'OVER_LIMIT');
  assert.throws(() => wasmSet.d.sc3dmc.decode([1, 2, 3]), TypeError);
});

// The triangles of a decoded mesh by sub-mesh (of their first vertex), in
// increasing sub-mesh order and decoded order within one, with the
// sub-mesh table of the non-empty ones: what a W3DV holds (docs/VBUF.md).
function bySubmesh(mesh, submesh) {
  const groups = new Map();
  for (let t = 0; t < mesh.ntriangles; t++) {
    const s = submesh[mesh.triangles[3 * t]];
    if (!groups.has(s)) groups.set(s, []);
    const group = groups.get(s);
    for (let k = 0; k < 3; k++) group.push(mesh.triangles[3 * t + k]);
  }
  const indices = [], submeshes = [];
  for (const s of [...groups.keys()].sort((x, y) => x - y)) {
    submeshes.push({ material: s, firstIndex: indices.length, indexCount: groups.get(s).length });
    for (const i of groups.get(s)) indices.push(i);
  }
  return { indices, submeshes: submeshes.length ? submeshes : [{ material: 0, firstIndex: 0, indexCount: 0 }] };
}

test('sc3dmc wasm decodeForWebGL lays every stream out as sc3dmc.js and its Table 1 reading do', { skip: wasmSet.skip || (shared ? false : NO_SHARED) }, async (t) => {
  const forWebGL = (...args) => wasmSet.d.sc3dmc.decodeForWebGL(...args);
  for (const s of streams()) {
    await t.test(s.name, () => {
      const bytes = readBytes(s.path);
      let mesh, layout, v;
      try {
        mesh = decode(bytes);
        layout = layoutFind(mesh);
        v = vertexLayout(mesh, layout);
      } catch (e) {
        const w = throwsCode(assert, () => forWebGL(bytes), s.name);
        assert.equal(w.code, e.code, `wasm ${w.code} vs JS ${e.code}`);
        return;
      }
      const g = forWebGL(bytes);
      assert.equal(g.vertexCount, mesh.ncoord);
      assert.deepStrictEqual(g.positions, mesh.coords);
      assert.deepStrictEqual(g.normals, mesh.nnormal === mesh.ncoord && mesh.nnormal ? mesh.normals : null);
      assert.deepStrictEqual(g.texcoords, layout.texcoord >= 0 ? mesh.floats[layout.texcoord].data : null);
      if (layout.count >= 8) {
        assert.deepStrictEqual(g.weights, v.weights);
        assert.deepEqual([...g.joints], [...v.joints]);
        assert.equal(g.joints instanceof Uint8Array, v.joints.every((j) => j < 256), 'the narrowest joint type');
      } else {
        assert.equal(g.weights, null);
        assert.equal(g.joints, null);
      }
      const want = bySubmesh(mesh, v.submesh);
      assert.equal(g.indices instanceof Uint16Array, mesh.ncoord <= 65536, 'the narrowest index type');
      assert.deepEqual([...g.indices], want.indices);
      assert.deepEqual(g.submeshes, want.submeshes);
    });
  }
  // Bones and materials bound the indices as in vertexLayout.
  const vector = (set, c) => readBytes(sharedPath('vectors', set, c, `${c}.s3d`));
  assert.equal(throwsCode(assert, () => forWebGL(vector('sc3dmc-real', 'cm1_cesiumman_skin8'), 10), 'nbones').code, 'BONE_OUT_OF_RANGE');
  assert.equal(throwsCode(assert, () => forWebGL(vector('sc3dmc-real', 'tr2_milktruck_submesh_int1'), 0, 3), 'nsub').code, 'SUBMESH_OUT_OF_RANGE');
  assert.equal(throwsCode(assert, () => forWebGL(vector('sc3dmc', 'c1_sphere_nuv'), 0, 0, { maxVertices: 1 }), 'limits').code, 'OVER_LIMIT');
});

test('sc3dmc probe reads the header', { skip: shared ? false : NO_SHARED }, () => {
  const bytes = readBytes(sharedPath('vectors', 'sc3dmc', 'c1_sphere_nuv', 'c1_sphere_nuv.s3d'));
  const info = probe(bytes);
  assert.equal(info.ncoord, 561);
  assert.equal(info.nnormal, 561);
  assert.equal(info.ntriangles, 960);
  assert.deepEqual(info.floats, [{ dim: 2, type: 4, qbits: 10 }]);
  assert.equal(info.outputBytes, (561 * (3 + 3 + 2) + 960 * 3) * 4);
});

// Streams the sweeps cut: binary, ASCII, normals, attributes, triangle order.
const SWEEP = ['a1_tetra', 'a3_cube_ascii', 'c1_sphere_nuv', 'c2_sphere_nuv_ascii', 'd4_submesh_ibid', 'd5_submesh_ibid_ascii', 'f2_skin9_native', 'h2_components_isolated'];

test('sc3dmc: every prefix of a stream fails cleanly', { skip: shared ? false : NO_SHARED }, async (t) => {
  for (const c of SWEEP) {
    await t.test(`prefixes of ${c}`, () => {
      const bytes = readBytes(sharedPath('vectors', 'sc3dmc', c, `${c}.s3d`));
      decode(bytes);
      for (let n = 0; n < bytes.length; n++) {
        const err = throwsCode(assert, () => decode(bytes.slice(0, n)), `prefix ${n}`);
        assert.ok(err instanceof Sc3dmcError, `prefix ${n}: ${err}`);
        // The size field in the header says how much is missing.
        if (n >= 9) assert.equal(err.code, 'TRUNCATED', `prefix ${n}: ${err.message}`);
      }
    });
  }
});

// The codes of the C decoder: a byte the header's size does not count is
// BAD_STREAM_SIZE; counted, it is after the last array.
test('sc3dmc: a trailing byte is refused', { skip: shared ? false : NO_SHARED }, () => {
  const bytes = readBytes(sharedPath('vectors', 'sc3dmc', 'a1_tetra', 'a1_tetra.s3d'));
  const longer = new Uint8Array(bytes.length + 1);
  longer.set(bytes);
  assert.equal(throwsCode(assert, () => decode(longer), 'one more byte').code, 'BAD_STREAM_SIZE');
  new DataView(longer.buffer).setUint32(4, longer.length, true);
  assert.equal(throwsCode(assert, () => decode(longer), 'one more byte, counted').code, 'TRAILING_BYTES');
});

// Single-bit flips: each must either throw an Sc3dmcError or decode to a
// mesh whose every index is in range (arithmetic-coded payload bits can
// legitimately decode to other values).
test('sc3dmc: single-bit flips never crash or return a broken mesh', { skip: shared ? false : NO_SHARED }, async (t) => {
  for (const c of ['a2_cube', 'a3_cube_ascii', 'd4_submesh_ibid', 'h3_nonmanifold', 'h2_components_isolated']) {
    await t.test(`bit flips of ${c}`, () => {
      const bytes = readBytes(sharedPath('vectors', 'sc3dmc', c, `${c}.s3d`));
      const good = decode(bytes);
      let failures = 0, decodes = 0;
      for (let i = 0; i < bytes.length * 8; i++) {
        const bad = bytes.slice();
        bad[i >> 3] ^= 1 << (i & 7);
        let mesh;
        try {
          mesh = decode(bad);
        } catch (e) {
          assert.ok(e instanceof Sc3dmcError, `bit ${i}: ${e && e.stack}`);
          assert.equal(typeof e.code, 'string');
          failures++;
          continue;
        }
        decodes++;
        assert.equal(mesh.triangles.length, 3 * mesh.ntriangles);
        assert.equal(mesh.coords.length, 3 * mesh.ncoord);
        for (const v of mesh.triangles) assert.ok(v < mesh.ncoord, `bit ${i}: index ${v}`);
      }
      assert.ok(failures > 0 && failures + decodes === bytes.length * 8);
      assert.ok(good.ncoord > 0);
    });
  }
});

test('sc3dmc: hostile headers', () => {
  const bad = (bytes, code, what) => assert.equal(throwsCode(assert, () => decode(bytes), what).code, code, what);
  // Under 4 bytes (or 5 of ASCII) nothing tells an SC3DMC stream.
  bad(new Uint8Array(0), 'BAD_START_CODE', 'empty');
  bad(new Uint8Array([0xf1, 0x01, 0x00]), 'BAD_START_CODE', 'cut inside the start code');
  bad(new Uint8Array([1, 2, 3, 4, 5, 6, 7, 8]), 'BAD_START_CODE', 'garbage');
  // A header declaring 2^32-1 vertices in 64 bytes stops before allocating.
  const h = new Uint8Array(64);
  const dv = new DataView(h.buffer);
  dv.setUint32(0, 0x1f1, true);
  dv.setUint32(4, 64, true);
  h[8] = 2;
  dv.setUint32(14, 0xffffffff, true);
  bad(h, 'OVER_LIMIT', 'huge ncoord');
  dv.setUint32(14, 100, true);
  h[8] = 1;
  bad(h, 'BAD_ENCODE_MODE', 'encode mode 1');
  h[8] = 2;
  dv.setUint32(18, 7, true);
  bad(h, 'BAD_HEADER', 'nnormal != ncoord');
  assert.throws(() => decode([1, 2, 3]), TypeError);
});

// The C decoder counts a vertex's triangles in 24 bits: a maxV2T of 2^24 - 1
// or more is over its limit whatever the caller's maxValence.
test('sc3dmc: maxV2T stays below 2^24 - 1', () => {
  const h = new Uint8Array(64), dv = new DataView(h.buffer);
  dv.setUint32(0, 0x1f1, true);
  dv.setUint32(4, 64, true);
  h[8] = 2;
  dv.setUint32(14, 16384, true);     // ncoord
  dv.setUint32(30, 1 << 24, true);   // ntriangles
  h[58] = 12;                        // coord qbits; then mask 0 and maxV2T
  const limits = { maxValence: 2 ** 32 - 1 };
  dv.setUint32(60, 2 ** 24 - 2, true);
  assert.equal(probe(h, limits).ntriangles, 1 << 24);
  for (const v2t of [2 ** 24 - 1, 2 ** 24]) {
    dv.setUint32(60, v2t, true);
    assert.equal(throwsCode(assert, () => probe(h, limits), `maxV2T ${v2t}`).code, 'OVER_LIMIT');
  }
});

// The header's min/max floats are the stream's bits, NaNs included (the C
// copies them; a Number may quieten a signalling NaN or drop its payload).
test('sc3dmc: header min/max keep their bits, NaN payloads too', { skip: shared ? false : NO_SHARED }, () => {
  const bytes = readBytes(cases.find((c) => c.name === 'sc3dmc-real/cm1_cesiumman_skin8').s3d);
  const dv = new DataView(bytes.buffer, bytes.byteOffset);
  const COORD_MIN0 = 34, COORD_MAX1 = 46;   // §4: 30 bytes of fields, then (min, max) per axis
  dv.setUint32(COORD_MIN0, 0x7f800001, true);   // signalling NaN
  dv.setUint32(COORD_MAX1, 0xffc12345, true);   // negative quiet NaN with a payload
  for (let i = 0; i < 3; i++) {                  // cold and optimised reads alike
    const m = decode(bytes);
    const bits = (f) => Array.from(new Uint32Array(f.buffer, f.byteOffset, f.length), (x) => x.toString(16));
    assert.equal(bits(m.coordMin)[0], '7f800001');
    assert.equal(bits(m.coordMax)[1], 'ffc12345');
  }
});

test('sc3dmc: limits are honoured', { skip: shared ? false : NO_SHARED }, () => {
  const bytes = readBytes(sharedPath('vectors', 'sc3dmc', 'b1_bunny', 'b1_bunny.s3d'));
  const limits = { maxVertices: 1000, maxTriangles: 1 << 20, maxAttributes: 8, maxBytes: 1 << 30 };
  assert.equal(throwsCode(assert, () => probe(bytes, limits), 'vertices').code, 'OVER_LIMIT');
  assert.equal(throwsCode(assert, () => decode(bytes, { ...limits, maxVertices: 1 << 20, maxBytes: 1000 }), 'bytes').code, 'OVER_LIMIT');
});

// The encoder input of a vector case: per-vertex float and int attribute
// values in input order, and vmap (input vertex -> decoded vertex).
function readInput(dir) {
  const tok = readFileSync(join(dir, 'input.raw.txt'), 'utf8').split(/\s+/);
  const at = (word, from = 0) => tok.indexOf(word, from);
  const ncoord = Number(tok[at('ncoord') + 1]);
  const dims = { float: [], int: [] };
  for (let i = at('nfloat'); (i = at('float', i + 1)) >= 0;) dims.float[Number(tok[i + 1])] = Number(tok[i + 2]);
  for (let i = at('nint'); (i = at('int', i + 1)) >= 0;) dims.int[Number(tok[i + 1])] = Number(tok[i + 2]);
  const data = (kind, a) => {
    const i = tok.findIndex((w, k) => w === `${kind}data` && tok[k + 1] === String(a));
    return tok.slice(i + 2, i + 2 + ncoord * dims[kind][a]).map(Number);
  };
  const map = readFileSync(join(dir, 'map.txt'), 'utf8').split('\n');
  const vmap = new Int32Array(ncoord);
  const first = map.findIndex((l) => l.startsWith('vmap '));
  for (let i = 0; i < ncoord; i++) vmap[Number(map[first + 1 + i].split(' ')[0])] = Number(map[first + 1 + i].split(' ')[1]);
  return { ncoord, dims, data, vmap };
}

// Table 1 values against the encoder input: joints exact, weights within
// the quantisation, sub-mesh indices exact (skin8: 4 joints + 4 weights).
const TABLE1 = [
  ['sc3dmc', 'e1_skin8_floatattr', { skin: ['float', 0] }],
  ['sc3dmc', 'e2_skin8_native', { joints: ['int', 0], weights: ['float', 0] }],
  ['sc3dmc', 'e3_skin8_native_ascii', { joints: ['int', 0], weights: ['float', 0] }],
  ['sc3dmc', 'd1_submesh_int1', { submesh: ['int', 0, 0] }],
  ['sc3dmc', 'd3_submesh_float1', { submesh: ['float', 0, 0] }],
  ['sc3dmc-real', 'cm1_cesiumman_skin8', { skin: ['float', 1] }],
  ['sc3dmc-real', 'fx2_fox_skin8_native', { joints: ['int', 0], weights: ['float', 1] }],
  ['sc3dmc-real', 'gl1_girl_skin9', { skin: ['float', 1], submesh: ['float', 1, 8] }],
  ['sc3dmc-real', 'wz1_wizard_skin9', { skin: ['float', 1], submesh: ['float', 1, 8] }],
  ['sc3dmc-real', 'tr2_milktruck_submesh_int1', { submesh: ['int', 0, 0] }],
];

test('sc3dmc Table 1: joints, weights and sub-meshes match the encoder input', { skip: shared ? false : NO_SHARED }, async (t) => {
  for (const [set, c, roles] of TABLE1) {
    await t.test(`table 1 ${c}`, () => {
      const dir = sharedPath('vectors', set, c);
      const mesh = decode(readBytes(join(dir, `${c}.s3d`)));
      const { submesh, joints, weights } = vertexLayout(mesh);
      const input = readInput(dir);
      const skin = roles.skin && input.data(...roles.skin), sd = roles.skin && input.dims[roles.skin[0]][roles.skin[1]];
      const J = roles.joints && input.data(...roles.joints), W = roles.weights && input.data(...roles.weights);
      const S = roles.submesh && input.data(roles.submesh[0], roles.submesh[1]);
      const sdim = roles.submesh && input.dims[roles.submesh[0]][roles.submesh[1]];
      for (let i = 0; i < input.ncoord; i++) {
        const v = input.vmap[i];
        if (S) assert.equal(submesh[v], S[i * sdim + roles.submesh[2]], `vertex ${v} sub-mesh`);
        if (!skin && !J) continue;
        const w = [0, 1, 2, 3].map((k) => (skin ? skin[i * sd + 4 + k] : W[4 * i + k]));
        const sum = w.reduce((a, b) => a + b, 0);
        for (let k = 0; k < 4; k++) {
          // A weight quantised to 0 makes its joint invalid (0).
          if (weights[4 * v + k] === 0) {
            assert.ok(w[k] / sum < 2e-3, `vertex ${v} weight ${k}: 0 vs ${w[k] / sum}`);
            assert.equal(joints[4 * v + k], 0, `vertex ${v} joint ${k}`);
            continue;
          }
          assert.equal(joints[4 * v + k], skin ? skin[i * sd + k] : J[4 * i + k], `vertex ${v} joint ${k}`);
          assert.ok(Math.abs(weights[4 * v + k] - w[k] / sum) < 2e-3, `vertex ${v} weight ${k}: ${weights[4 * v + k]} vs ${w[k] / sum}`);
        }
      }
    });
  }
});

test('sc3dmc Table 1: layouts and errors', { skip: shared ? false : NO_SHARED }, () => {
  const mesh = (set, c) => decode(readBytes(sharedPath('vectors', set, c, `${c}.s3d`)));
  const cm = mesh('sc3dmc-real', 'cm1_cesiumman_skin8');
  assert.deepEqual(layoutFind(cm), { count: 8, texcoord: 0, skinFloat: 1, jointsInt: -1, weightsFloat: -1, submeshInt: -1 });
  assert.deepEqual(layoutFind(mesh('sc3dmc', 'f2_skin9_native')), { count: 9, texcoord: -1, skinFloat: -1, jointsInt: 0, weightsFloat: 0, submeshInt: 1 });
  assert.equal(layoutFind(mesh('sc3dmc', 'c1_sphere_nuv')).count, 0);
  // The bunny's synthetic sub-mesh index splits shared vertices.
  const err = throwsCode(assert, () => vertexLayout(mesh('sc3dmc', 'f1_skin9_floatattr')), 'f1');
  assert.equal(err.code, 'SHARED_VERTEX');
  assert.ok(err.item >= 0);
  assert.equal(throwsCode(assert, () => vertexLayout(cm, null, 10), 'nbones').code, 'BONE_OUT_OF_RANGE');
  assert.equal(throwsCode(assert, () => vertexLayout(mesh('sc3dmc-real', 'tr2_milktruck_submesh_int1'), null, 0, 3), 'nsub').code, 'SUBMESH_OUT_OF_RANGE');
  const plain = vertexLayout(mesh('sc3dmc', 'a1_tetra'));
  assert.deepEqual([...plain.weights.subarray(0, 8)], [1, 0, 0, 0, 1, 0, 0, 0]);
  const two = { ...cm, floats: [cm.floats[1], cm.floats[1]] };
  assert.equal(throwsCode(assert, () => layoutFind(two), 'two').code, 'NO_LAYOUT');
  const wide = { ...cm, floats: [{ ...cm.floats[1], type: 5, dim: 8 }] };
  assert.equal(throwsCode(assert, () => layoutFind(wide), 'wide').code, 'TOO_MANY_WEIGHTS');
});

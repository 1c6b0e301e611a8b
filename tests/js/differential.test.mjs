// C/JS differential on hostile inputs: the fuzz corpora and deterministic
// mutations (bit flips, truncations, overwritten and appended bytes, and
// fields of SC3DMC streams rewritten) of reference streams.  For each input
// the JS decoders, the WebAssembly build (when it is there) and `w3dc
// decode` must agree (tests/js/differ.mjs): the same dump, or a refusal
// with the same result code.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readdirSync, existsSync } from 'node:fs';
import { join } from 'node:path';
import { decode } from '../../www/js/decoders/sc3dmc.js';
import { Differ, mutations } from './differ.mjs';
import { decoderSets, readBytes, root, shared, sharedPath, w3dcDecodes } from './common.mjs';

const allSets = await decoderSets();
const wasmSkip = allSets.find((s) => s.skip)?.skip;
const differ = new Differ(allSets.filter((s) => !s.skip));
test.after(() => differ.close());

// Per test: inputs all decoded, all refused (reported as a diagnostic).
let tally;
const count = (t) => {
  tally = { decoded: 0, refused: 0 };
  if (wasmSkip) t.diagnostic(`C and JS only: ${wasmSkip}`);
  return () => t.diagnostic(`decoded by all ${tally.decoded}, refused by all ${tally.refused}`);
};

function agree(name, bytes, kind, lenient = false) {
  const r = differ.compare(kind, bytes, lenient);
  assert.ok(r.agree, `${name}: ${r.why}`);
  tally[r.c === 'OK' ? 'decoded' : 'refused']++;
}

const corpus = (kind) => {
  const d = join(root, 'tests', 'fuzz', 'corpus', kind);
  return existsSync(d) ? readdirSync(d).sort().map((f) => [`corpus ${f}`, readBytes(join(d, f))]) : [];
};

// Binary SC3DMC fields rewritten: the header's size counting appended
// bytes (then they follow the last array), and a triangle order block's
// minimum (§6.1) made 0, so that its first entry is negative.
function s3dRewrites(bytes) {
  if (bytes[0] !== 0xf1) return [];
  const out = [];
  const longer = new Uint8Array(bytes.length + 1);
  longer.set(bytes);
  new DataView(longer.buffer).setUint32(4, longer.length, true);
  out.push(['a byte appended, counted in the header', longer]);
  const m = decode(bytes);
  if (m.triangleOrderCoded) {
    let sections = m.connectivityBytes + m.coordBytes + m.normalBytes;
    for (const a of [...m.floats, ...m.ints]) sections += a.sectionBytes;
    const b = bytes.slice(), dv = new DataView(b.buffer);
    let at = b.length - sections + 5;           // past the mask and maxV2T
    for (let k = 0; k < 5; k++) at += dv.getUint32(at, true);   // the five TFAN blocks
    dv.setUint32(at + 8, 0, true);              // size, count, then the minimum
    out.push(['triangle order minimum 0', b]);
  }
  return out;
}

const S3D = ['a2_cube', 'a3_cube_ascii', 'c1_sphere_nuv', 'c2_sphere_nuv_ascii', 'd4_submesh_ibid', 'f2_skin9_native', 'h2_components_isolated', 'g4_bunny_q20'];

test('differential: sc3dmc corpus and mutated vectors, C, JS and WebAssembly agree', { skip: !w3dcDecodes('.s3d') ? 'w3dc decode .s3d not in $W3DC_BIN' : !shared ? 'no ../shared' : false }, async (t) => {
  const report = count(t);
  for (const [name, bytes] of corpus('sc3dmc')) await t.test(`s3d ${name}`, () => agree(name, bytes, '.s3d'));
  for (const [k, c] of S3D.entries()) {
    await t.test(`s3d mutations of ${c}`, () => {
      const bytes = readBytes(sharedPath('vectors', 'sc3dmc', c, `${c}.s3d`));
      for (const [name, b] of [...mutations(bytes, 16, 1000 + k), ...s3dRewrites(bytes)]) agree(`${c} ${name}`, b, '.s3d');
    });
  }
  // Cut inside the start code, and nothing at all.
  await t.test('s3d start code prefixes', () => {
    const bytes = readBytes(sharedPath('vectors', 'sc3dmc', 'a2_cube', 'a2_cube.s3d'));
    for (let n = 0; n < 5; n++) agree(`a2_cube cut at ${n}`, bytes.slice(0, n), '.s3d');
  });
  report();
});

test('differential: anm corpus and mutations, strict and lenient', { skip: w3dcDecodes('.anm') ? false : 'w3dc decode .anm not in $W3DC_BIN' }, async (t) => {
  const report = count(t);
  for (const [name, bytes] of corpus('anm')) {
    await t.test(`anm ${name}`, () => {
      for (const lenient of [false, true]) {
        agree(name, bytes, '.anm', lenient);
        for (const [m, b] of mutations(bytes, 16, bytes.length)) agree(`${name} ${m}`, b, '.anm', lenient);
      }
    });
  }
  report();
});

test('differential: bba corpus and mutations', { skip: w3dcDecodes('.bba') ? false : 'w3dc decode .bba not in $W3DC_BIN' }, async (t) => {
  const report = count(t);
  for (const [name, bytes] of corpus('bba')) {
    await t.test(`bba ${name}`, () => {
      agree(name, bytes, '.bba');
      agree(`${name} cut at 0`, bytes.slice(0, 0), '.bba');
      for (const [m, b] of mutations(bytes, 16, bytes.length)) agree(`${name} ${m}`, b, '.bba');
    });
  }
  report();
});

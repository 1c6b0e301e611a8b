// C/JS differential on hostile inputs: the fuzz corpora and deterministic
// mutations (bit flips, truncations, overwritten bytes) of reference
// streams.  For each input the JS decoder, the WebAssembly build and
// `w3dc decode` must agree: all decode to the same dump, or all refuse it
// with the same result (the C message names the JS error's code: the JS
// decoders make the C checks in the C order; the WebAssembly build is the
// C, so its whole message is in C's).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readdirSync, writeFileSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { dumpStream, stripComments } from './dump.mjs';
import { decoderSets, readBytes, root, runW3dc, shared, sharedPath, w3dcDecodes } from './common.mjs';

// The decoder sets held to C on each input: the JS decoders, and the
// WebAssembly build when it is there (BBA: wasm.js hands out the JS
// decoder, frames are decoded as they arrive).
const allSets = await decoderSets();
const sets = allSets.filter((s) => !s.skip);
const wasmSkip = allSets.find((s) => s.skip)?.skip;
const setsFor = (ext) => (ext === '.bba' ? sets.filter((s) => s.name === 'js') : sets);
const names = (ext) => setsFor(ext).map((s) => s.name).join(' and ');

const dir = mkdtempSync(join(tmpdir(), 'w3dc-js-diff-'));

// Deterministic mutations of a stream: n single-bit flips, a few cuts and
// overwritten bytes (xorshift32, so runs are reproducible).
function mutations(bytes, n, seed) {
  let s = seed >>> 0 || 1;
  const rnd = (k) => { s ^= s << 13; s >>>= 0; s ^= s >>> 17; s ^= s << 5; s >>>= 0; return s % k; };
  const out = [];
  for (let i = 0; i < n; i++) {
    const b = bytes.slice();
    const bit = rnd(b.length * 8);
    b[bit >> 3] ^= 1 << (bit & 7);
    out.push([`flip bit ${bit}`, b]);
  }
  for (let i = 0; i < n / 8; i++) {
    const at = rnd(bytes.length);
    out.push([`cut at ${at}`, bytes.slice(0, at)]);
    const b = bytes.slice();
    b[at] = rnd(256);
    out.push([`byte ${at} = ${b[at]}`, b]);
  }
  return out;
}

// Runs C and each decoder set on bytes and compares: the dump, or the
// refusal (err.code, whose message is strerror(code) of the JS module).
function agree(name, bytes, ext, args = []) {
  const path = join(dir, `in${ext}`);
  writeFileSync(path, bytes);
  const c = runW3dc(['decode', path, ...args]);
  for (const set of setsFor(ext)) {
    let out = null, err = null;
    try {
      out = dumpStream(set.d, bytes, ext, { lenient: args.includes('--lenient') });
    } catch (e) {
      if (typeof e.code !== 'string') throw e;
      err = e;
    }
    const who = `${name} (${set.name})`;
    if (err) {
      assert.equal(c.status, 1, `${who}: refuses (${err.code}: ${err.message}), C decodes`);
      const strerror = { '.s3d': set.d.sc3dmc, '.anm': set.d.anm, '.bba': set.d.bba }[ext].strerror;
      assert.ok(c.stderr.includes(`: ${strerror(err.code)}`), `${who}: ${err.code} (${err.message}) vs C ${c.stderr.trim()}`);
      if (set.name === 'wasm') assert.ok(c.stderr.includes(err.message), `${who}: message "${err.message}" vs C ${c.stderr.trim()}`);
    } else {
      assert.equal(c.status, 0, `${who}: decodes, C refuses: ${c.stderr.trim()}`);
      assert.equal(stripComments(out), stripComments(c.stdout), `${who}: dumps differ`);
    }
  }
  tally[c.status === 0 ? 'decoded' : 'refused']++;
}

// Per test: inputs both decoded, both refused (reported as a diagnostic).
let tally;
const count = (t, ext) => {
  tally = { decoded: 0, refused: 0 };
  if (wasmSkip && ext !== '.bba') t.diagnostic(`C and JS only: ${wasmSkip}`);
  return () => t.diagnostic(`decoded by all ${tally.decoded}, refused by all ${tally.refused}`);
};

const corpus = (kind) => {
  const d = join(root, 'tests', 'fuzz', 'corpus', kind);
  return existsSync(d) ? readdirSync(d).sort().map((f) => [`corpus ${f}`, readBytes(join(d, f))]) : [];
};

const S3D = ['a2_cube', 'a3_cube_ascii', 'c1_sphere_nuv', 'c2_sphere_nuv_ascii', 'd4_submesh_ibid', 'f2_skin9_native', 'h2_components_isolated', 'g4_bunny_q20'];

test(`differential: sc3dmc corpus and mutated vectors, C, ${names('.s3d')} agree`, { skip: !w3dcDecodes('.s3d') ? 'w3dc decode .s3d not in $W3DC_BIN' : !shared ? 'no ../shared' : false }, async (t) => {
  const report = count(t, '.s3d');
  for (const [name, bytes] of corpus('sc3dmc')) await t.test(`s3d ${name}`, () => agree(name, bytes, '.s3d'));
  for (const [k, c] of S3D.entries()) {
    await t.test(`s3d mutations of ${c}`, () => {
      const bytes = readBytes(sharedPath('vectors', 'sc3dmc', c, `${c}.s3d`));
      for (const [name, b] of mutations(bytes, 16, 1000 + k)) agree(`${c} ${name}`, b, '.s3d');
    });
  }
  report();
});

test(`differential: anm corpus and mutations, strict and lenient, C, ${names('.anm')}`, { skip: w3dcDecodes('.anm') ? false : 'w3dc decode .anm not in $W3DC_BIN' }, async (t) => {
  const report = count(t, '.anm');
  for (const [name, bytes] of corpus('anm')) {
    await t.test(`anm ${name}`, () => {
      for (const lenient of [false, true]) {
        const args = lenient ? ['--lenient'] : [];
        agree(name, bytes, '.anm', args);
        for (const [m, b] of mutations(bytes, 16, bytes.length)) agree(`${name} ${m}`, b, '.anm', args);
      }
    });
  }
  report();
});

test(`differential: bba corpus and mutations, C and ${names('.bba')}`, { skip: w3dcDecodes('.bba') ? false : 'w3dc decode .bba not in $W3DC_BIN' }, async (t) => {
  const report = count(t, '.bba');
  for (const [name, bytes] of corpus('bba')) {
    await t.test(`bba ${name}`, () => {
      agree(name, bytes, '.bba');
      for (const [m, b] of mutations(bytes, 16, bytes.length)) agree(`${name} ${m}`, b, '.bba');
    });
  }
  report();
});

// C/JS differential on hostile inputs: the fuzz corpora and deterministic
// mutations (bit flips, truncations, overwritten bytes) of reference
// streams.  For each input the JS decoder and `w3dc decode` must agree:
// both decode to the same dump, or both refuse it with the same result
// (the C message names the JS error's code: the JS decoders make the C
// checks in the C order).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readdirSync, writeFileSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import * as sc3dmc from '../../www/js/decoders/sc3dmc.js';
import * as anm from '../../www/js/decoders/anm.js';
import * as bba from '../../www/js/decoders/bba.js';
import * as pose from '../../www/js/decoders/pose.js';
import { xformIdentity } from '../../www/js/decoders/xform.js';
import { anmDump, bbaDump, sc3dmcDump, stripComments } from './dump.mjs';
import { readBytes, root, runW3dc, shared, sharedPath, w3dcDecodes } from './common.mjs';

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

// Runs both decoders on bytes and compares.  js(bytes) returns the dump or
// throws an Error with a code; strerror(code) is the message C prints.
function agree(name, bytes, ext, js, strerror, args = []) {
  const path = join(dir, `in${ext}`);
  writeFileSync(path, bytes);
  const c = runW3dc(['decode', path, ...args]);
  let out = null, err = null;
  try {
    out = js(bytes);
  } catch (e) {
    if (typeof e.code !== 'string') throw e;
    err = e;
  }
  if (err) {
    assert.equal(c.status, 1, `${name}: JS refuses (${err.code}: ${err.message}), C decodes`);
    tally.refused++;
    assert.ok(c.stderr.includes(`: ${strerror(err.code)}`), `${name}: JS ${err.code} (${err.message}) vs C ${c.stderr.trim()}`);
  } else {
    tally.decoded++;
    assert.equal(c.status, 0, `${name}: JS decodes, C refuses: ${c.stderr.trim()}`);
    assert.equal(stripComments(out), stripComments(c.stdout), `${name}: dumps differ`);
  }
}

// Per test: inputs both decoded, both refused (reported as a diagnostic).
let tally;
const count = (t) => { tally = { decoded: 0, refused: 0 }; return () => t.diagnostic(`decoded by both ${tally.decoded}, refused by both ${tally.refused}`); };

const corpus = (kind) => {
  const d = join(root, 'tests', 'fuzz', 'corpus', kind);
  return existsSync(d) ? readdirSync(d).sort().map((f) => [`corpus ${f}`, readBytes(join(d, f))]) : [];
};

const s3dJs = (b) => sc3dmcDump(sc3dmc.decode(b), b.length);
const S3D = ['a2_cube', 'a3_cube_ascii', 'c1_sphere_nuv', 'c2_sphere_nuv_ascii', 'd4_submesh_ibid', 'f2_skin9_native', 'h2_components_isolated', 'g4_bunny_q20'];

test('differential: sc3dmc corpus and mutated vectors, C and JS agree', { skip: !w3dcDecodes('.s3d') ? 'w3dc decode .s3d not in $W3DC_BIN' : !shared ? 'no ../shared' : false }, async (t) => {
  const report = count(t);
  for (const [name, bytes] of corpus('sc3dmc')) await t.test(`s3d ${name}`, () => agree(name, bytes, '.s3d', s3dJs, sc3dmc.strerror));
  for (const [k, c] of S3D.entries()) {
    await t.test(`s3d mutations of ${c}`, () => {
      const bytes = readBytes(sharedPath('vectors', 'sc3dmc', c, `${c}.s3d`));
      for (const [name, b] of mutations(bytes, 16, 1000 + k)) agree(`${c} ${name}`, b, '.s3d', s3dJs, sc3dmc.strerror);
    });
  }
  report();
});

const anmJs = (lenient) => (b) => {
  const a = anm.parse(b, { lenient });
  return anmDump(a, anm.bind(a).global, b.length);
};

test('differential: anm corpus and mutations, strict and lenient', { skip: w3dcDecodes('.anm') ? false : 'w3dc decode .anm not in $W3DC_BIN' }, async (t) => {
  const report = count(t);
  for (const [name, bytes] of corpus('anm')) {
    await t.test(`anm ${name}`, () => {
      for (const lenient of [false, true]) {
        const args = lenient ? ['--lenient'] : [];
        agree(name, bytes, '.anm', anmJs(lenient), anm.strerror, args);
        for (const [m, b] of mutations(bytes, 16, bytes.length)) agree(`${name} ${m}`, b, '.anm', anmJs(lenient), anm.strerror, args);
      }
    });
  }
  report();
});

// Without --anm the C dump poses the stream's own bones, roots at identity.
const bbaJs = (b) => {
  const decoded = bba.decodeAll(b);
  const flat = { bones: decoded.header.bones.map((x) => ({ id: x.id, parent: -1, skeleton: 0, xform: xformIdentity() })), skeletonCount: 1, localCoordinates: 1, tolerated: 0 };
  return bbaDump(decoded, b.length, pose, pose.skeleton(flat), false);
};

test('differential: bba corpus and mutations', { skip: w3dcDecodes('.bba') ? false : 'w3dc decode .bba not in $W3DC_BIN' }, async (t) => {
  const report = count(t);
  for (const [name, bytes] of corpus('bba')) {
    await t.test(`bba ${name}`, () => {
      agree(name, bytes, '.bba', bbaJs, bba.strerror);
      for (const [m, b] of mutations(bytes, 16, bytes.length)) agree(`${name} ${m}`, b, '.bba', bbaJs, bba.strerror);
    });
  }
  report();
});

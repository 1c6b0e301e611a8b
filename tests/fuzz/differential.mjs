// C/JS/WebAssembly differential over SC3DMC, ANM and BBA streams: every
// file is decoded by `w3dc decode` ($W3DC_BIN), by the JS decoders of
// www/js/decoders/ and, when make has built it, by the WebAssembly build;
// all must decode it to the same dump (docs/DUMPS.md), or all refuse it
// with the same result code (tests/js/differ.mjs).  Meant for the corpora
// that fuzzing grows (the committed corpora are small):
//
//   node tests/fuzz/differential.mjs [DIR-OR-FILE...]
//     default: tests/fuzz/corpus/{sc3dmc,anm,bba} and
//              $W3DC_SHARED/vectors/sc3dmc*/*/*.s3d
//
// A file's kind is its extension (.s3d, .anm, .bba), else its directory's
// name (sc3dmc, anm, bba: fuzzer corpora have no extensions), else .s3d.
// Prints one line per disagreement and a summary; exits 1 on any.
import { existsSync, readdirSync, statSync } from 'node:fs';
import { basename, dirname, extname, join } from 'node:path';
import { decoderSets, readBytes, root, shared, w3dc } from '../js/common.mjs';
import { Differ, KINDS } from '../js/differ.mjs';

function files(paths) {
  const out = [];
  for (const p of paths) {
    if (!existsSync(p)) continue;
    if (statSync(p).isDirectory())
      for (const f of readdirSync(p).sort()) out.push(...files([join(p, f)]));
    else out.push(p);
  }
  return out;
}

function vectors() {
  if (!shared) return [];
  const out = [];
  for (const set of ['sc3dmc', 'sc3dmc-real']) {
    const dir = join(shared, 'vectors', set);
    if (!existsSync(dir)) continue;
    for (const c of readdirSync(dir).sort())
      if (statSync(join(dir, c)).isDirectory())
        for (const f of readdirSync(join(dir, c)))
          if (f.endsWith('.s3d')) out.push(join(dir, c, f));
  }
  return out;
}

const DIR_KINDS = { sc3dmc: '.s3d', anm: '.anm', bba: '.bba' };
const kindOf = (path) => (KINDS[extname(path)] ? extname(path) : DIR_KINDS[basename(dirname(path))] ?? '.s3d');

if (!w3dc) {
  console.log('differential: w3dc not in $W3DC_BIN: 0 passed, 0 failed, 1 skipped');
  process.exit(0);
}
const args = process.argv.slice(2);
const corpus = join(root, 'tests', 'fuzz', 'corpus');
const list = args.length ? files(args) : [...files(Object.keys(DIR_KINDS).map((d) => join(corpus, d))), ...vectors()];
const sets = await decoderSets();
for (const s of sets) if (s.skip) console.log(`differential: C and JS only: ${s.skip}`);
const differ = new Differ(sets.filter((s) => !s.skip));
let decoded = 0, refused = 0, differing = 0;
for (const path of list) {
  const r = differ.compare(kindOf(path), readBytes(path));
  if (r.agree) {
    if (r.c === 'OK') decoded++;
    else refused++;
    continue;
  }
  differing++;
  console.log(`DIFFER ${path}: ${r.why}`);
}
differ.close();
console.log(`differential: ${list.length} streams, ${decoded} decoded alike, ${refused} refused alike (same code), ${differing} differ`);
console.log(`differential: ${decoded + refused} passed, ${differing} failed, 0 skipped`);
process.exit(differing ? 1 : 0);

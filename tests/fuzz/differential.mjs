// C/JS differential over SC3DMC streams: every file is decoded by
// `w3dc decode` ($W3DC_BIN) and by www/js/decoders/sc3dmc.js; both must
// refuse it, or both must decode it to the same dump (docs/DUMPS.md).
// Meant for the corpora that fuzzing grows (the committed corpus is small):
//
//   node tests/fuzz/differential.mjs [DIR-OR-FILE...]
//     default: tests/fuzz/corpus/sc3dmc and $W3DC_SHARED/vectors/sc3dmc*/*/*.s3d
//
// Prints one line per disagreement and a summary; exits 1 on any.
import { existsSync, mkdtempSync, readdirSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { decode } from '../../www/js/decoders/sc3dmc.js';
import { readBytes, root, runW3dc, shared, w3dc } from '../js/common.mjs';
import { sc3dmcDump, stripComments } from '../js/dump.mjs';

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

if (!w3dc) {
  console.log('differential: w3dc not in $W3DC_BIN: 0 passed, 0 failed, 1 skipped');
  process.exit(0);
}
const args = process.argv.slice(2);
const list = args.length ? files(args) : [...files([join(root, 'tests', 'fuzz', 'corpus', 'sc3dmc')]), ...vectors()];
// `w3dc decode` picks its decoder by extension; fuzzer corpus files have none.
const scratch = mkdtempSync(join(tmpdir(), 'w3dc-diff-'));
const named = join(scratch, 'stream.s3d');
let decoded = 0, refused = 0, differ = 0;
for (const path of list) {
  const bytes = readBytes(path);
  writeFileSync(named, bytes);
  const c = runW3dc(['decode', named]);
  let js = null, jsError = null;
  try {
    js = stripComments(sc3dmcDump(decode(bytes), bytes.length));
  } catch (e) {
    jsError = e.code ?? e.message;
  }
  if (js === null && c.status !== 0) { refused++; continue; }
  if (js !== null && c.status === 0 && js === stripComments(c.stdout)) { decoded++; continue; }
  differ++;
  const why = js === null ? `JS refuses (${jsError}), C decodes`
    : c.status !== 0 ? `C refuses (${c.stderr.trim()}), JS decodes` : 'dumps differ';
  console.log(`DIFFER ${path}: ${why}`);
}
rmSync(scratch, { recursive: true });
console.log(`differential: ${list.length} streams, ${decoded} decoded alike, ${refused} refused by both, ${differ} differ`);
console.log(`differential: ${decoded + refused} passed, ${differ} failed, 0 skipped`);
process.exit(differ ? 1 : 0);

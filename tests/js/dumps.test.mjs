// C/JS differential on the ANM and BBA dumps of docs/DUMPS.md: the JS
// decoders (anm.js, bba.js, pose.js) and the WebAssembly BBA decoder print what `w3dc decode` prints, for
// skeletons written here and for streams of ../shared/tools/bba_ref.py,
// with and without a skeleton.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { bind, parse } from '../../www/js/decoders/anm.js';
import { decodeAll } from '../../www/js/decoders/bba.js';
import * as pose from '../../www/js/decoders/pose.js';
import { xformIdentity } from '../../www/js/decoders/xform.js';
import { anmDump, bbaDump, stripComments } from './dump.mjs';
import { decoderSets, python3, runW3dc, shared, sharedPath, w3dcDecodes } from './common.mjs';
import { writeAnm } from './writers.mjs';

const dir = mkdtempSync(join(tmpdir(), 'w3dc-js-dumps-'));
let files = 0;
function file(bytes, ext) {
  const p = join(dir, `f${files++}${ext}`);
  writeFileSync(p, bytes);
  return p;
}

// First differing line, or null.
function diff(js, c) {
  const a = stripComments(js).split('\n'), b = stripComments(c).split('\n');
  for (let i = 0; i < Math.max(a.length, b.length); i++) if (a[i] !== b[i]) return `line ${i + 1}: js "${a[i]}" vs C "${b[i]}"`;
  return null;
}

// A deterministic skeleton of n bones (ids 0..n-1), each parented to an
// earlier one, with rotations, scale orientations, centers and scales.
function skeletonOf(n, seed) {
  let s = seed;
  const rnd = () => ((s = (s * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1;
  const bones = [];
  for (let i = 0; i < n; i++) {
    bones.push({
      id: i, parent: i ? Math.floor(((rnd() + 1) / 2) * i) : -1,
      xform: {
        rotation: [rnd(), rnd(), rnd(), 3 * rnd()], scaleOrientation: [rnd(), rnd(), rnd(), rnd()],
        center: [rnd() / 4, rnd() / 4, 0], translation: [rnd(), rnd(), rnd()], scale: [1 + rnd() / 4, 1, 1 + rnd() / 4],
      },
    });
  }
  return bones;
}

const cAnm = w3dcDecodes('.anm');
test('dumps: JS ANM dump equals w3dc decode FILE.anm', { skip: cAnm ? false : 'w3dc decode .anm not in $W3DC_BIN' }, async (t) => {
  const cases = [
    ['identity pair', writeAnm([[{ id: 0, parent: -1, xform: { ...xformIdentity(), translation: [0, 1, 0] } }, { id: 1, parent: 0, xform: { ...xformIdentity(), translation: [0, 0.5, 0] } }]]), false],
    ['20 bones', writeAnm([skeletonOf(20, 1)]), false],
    ['two skeletons, global', writeAnm([skeletonOf(5, 2), skeletonOf(4, 3).map((b) => ({ ...b, id: b.id + 10, parent: b.parent < 0 ? -1 : b.parent + 10 }))], 0), false],
    ['little-endian, lenient', writeAnm([skeletonOf(6, 4)], 1, { little: true }), true],
  ];
  for (const [name, bytes, lenient] of cases) {
    await t.test(`anm dump ${name}`, () => {
      const c = runW3dc(['decode', file(bytes, '.anm'), ...(lenient ? ['--lenient'] : [])]);
      assert.equal(c.status, 0, c.stderr);
      const anm = parse(bytes, { lenient });
      assert.equal(diff(anmDump(anm, bind(anm).global, bytes.length), c.stdout), null);
    });
  }
});

// bba_ref.py streams (both modes), as in bba.test.mjs.
const DRIVER = `
import sys, random
sys.path.insert(0, sys.argv[1])
import bba_ref as b
for t in range(int(sys.argv[2])):
    for mode in (0, 1):
        h, frames = b._random_stream(random.Random(9100 + t), mode)
        frames[0] = (b.FRAME_I, 0, frames[0][2])
        est = b.CodecState(len(h['bones']))
        print((b.write_header(h) + b''.join(b.encode_frame(h, est, *fr) for fr in frames)).hex())
`;

const cBba = w3dcDecodes('.bba');
const bbaSets = (await decoderSets()).filter((s) => !s.skip);
test(`dumps: BBA dump (${bbaSets.map((s) => s.name).join(', ')}) equals w3dc decode FILE.bba [--anm]`, { skip: !cBba ? 'w3dc decode .bba not in $W3DC_BIN' : !python3 || !shared ? 'needs python3 and ../shared/tools/bba_ref.py' : false }, async (t) => {
  const r = spawnSync(python3, ['-c', DRIVER, sharedPath('tools'), '6'], { encoding: 'utf8', maxBuffer: 1 << 28 });
  assert.equal(r.status, 0, r.stderr);
  const streams = r.stdout.trim().split('\n').map((hex) => new Uint8Array(Buffer.from(hex, 'hex')));
  for (const [i, bytes] of streams.entries()) {
    await t.test(`bba dump ${i >> 1} mode ${i & 1}`, () => {
      const bbaFile = file(bytes, '.bba');
      const flatC = runW3dc(['decode', bbaFile]);
      assert.equal(flatC.status, 0, flatC.stderr);
      // With a skeleton of the same boneIDs and one more bone.
      const anmBytes = writeAnm([skeletonOf(decodeAll(bytes).header.numBones + 1, 7 + i)]);
      const c = runW3dc(['decode', bbaFile, '--anm', file(anmBytes, '.anm')]);
      assert.equal(c.status, 0, c.stderr);
      for (const { name, d } of bbaSets) {
        const decoded = d.bba.decodeAll(bytes);
        // Without a skeleton: the stream's bones as roots at the identity.
        const flat = { bones: decoded.header.bones.map((b) => ({ id: b.id, parent: -1, skeleton: 0, xform: xformIdentity() })), skeletonCount: 1, localCoordinates: 1, tolerated: 0 };
        assert.equal(diff(bbaDump(decoded, bytes.length, pose, pose.skeleton(flat), false), flatC.stdout), null, name);
        assert.equal(diff(bbaDump(decoded, bytes.length, pose, pose.skeleton(parse(anmBytes)), true), c.stdout), null, name);
      }
    });
  }
});

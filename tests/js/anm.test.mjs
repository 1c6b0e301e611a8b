// ANM skeleton reader: the example of ANM.md §4.1 (cross-checked with the
// independent ../shared/tools/anm_ref.py), strict and lenient rules,
// validation, bind matrices, hostile inputs; the C dump when w3dc has one.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { AnmError, bind, hierarchy, parse, probe, TOLERATED_LITTLE_ENDIAN, TOLERATED_TAGS, TOLERATED_PARENTS } from '../../www/js/decoders/anm.js';
import { xformIdentity } from '../../www/js/decoders/xform.js';
import { python3, shared, sharedPath, throwsCode } from './common.mjs';
import { writeAnm } from './writers.mjs';

const bone = (id, parent, translation = [0, 0, 0], extra = {}) => ({ id, parent, xform: { ...xformIdentity(), translation, ...extra } });
const example = () => writeAnm([[bone(0, -1, [0, 1, 0]), bone(1, 0, [0, 0.5, 0])]]);

test('anm: the §4.1 example (205 bytes) parses', () => {
  const bytes = example();
  assert.equal(bytes.length, 205);
  assert.deepEqual([...bytes.subarray(0, 16)], [0x41, 0x4e, 0x4d, 0, 0, 0, 1, 0, 0, 0, 0xcd, 0, 0, 0, 1, 1]);
  assert.equal(probe(bytes), 2);
  const anm = parse(bytes);
  assert.equal(anm.skeletonCount, 1);
  assert.equal(anm.localCoordinates, 1);
  assert.deepEqual(anm.bones.map((b) => [b.id, b.parent, b.skeleton]), [[0, -1, 0], [1, 0, 0]]);
  assert.deepEqual(anm.bones[1].xform.translation, [0, 0.5, 0]);
});

test('anm: the JS writer of this test equals anm_ref.py byte for byte', { skip: !python3 ? 'python3 not found' : !shared ? 'no ../shared' : false }, () => {
  const r = spawnSync(python3, ['-c', `import sys; sys.path.insert(0, ${JSON.stringify(sharedPath('tools'))}); import anm_ref; sys.stdout.write(anm_ref.example().hex())`], { encoding: 'utf8' });
  assert.equal(r.status, 0, r.stderr);
  assert.equal(Buffer.from(example()).toString('hex'), r.stdout);
});

test('anm: bind matrices (local, global, inverse bind)', () => {
  const rot = { rotation: [0, 0, 1, Math.PI / 2] };
  const anm = parse(writeAnm([[bone(0, -1, [0, 1, 0], rot), bone(1, 0, [1, 0, 0])]]));
  const { local, global, inverseBind } = bind(anm);
  // Bone 1's origin: the root rotates (1, 0, 0) to (0, 1, 0), then adds (0, 1, 0).
  assert.ok(Math.abs(global[16 + 12] - 0) < 1e-6 && Math.abs(global[16 + 13] - 2) < 1e-6);
  assert.deepEqual([...local.subarray(16 + 12, 16 + 15)], [1, 0, 0]);
  for (let b = 0; b < 2; b++) {
    // inverseBind · global = identity
    for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += inverseBind[16 * b + 4 * k + r] * global[16 * b + 4 * c + k];
      assert.ok(Math.abs(s - (r === c ? 1 : 0)) < 1e-6, `bone ${b} (${r},${c}) = ${s}`);
    }
  }
  // localCoordinates 0: the file holds global transforms.
  const g = parse(writeAnm([[bone(0, -1, [0, 1, 0]), bone(1, 0, [0, 3, 0])]], 0));
  assert.ok(Math.abs(bind(g).local[16 + 13] - 2) < 1e-6);
});

test('anm: hierarchy orders parents before children', () => {
  const anm = parse(writeAnm([[bone(5, 7), bone(7, 9), bone(9, -1), bone(2, -1)]]));
  const { parentIndex, order } = hierarchy(anm);
  assert.deepEqual([...parentIndex], [1, 2, -1, -1]);
  assert.deepEqual([...order], [2, 3, 1, 0]);
});

test('anm: validation errors', () => {
  const code = (skeletons, opt) => throwsCode(assert, () => parse(writeAnm(skeletons), opt), 'parse').code;
  assert.equal(code([[bone(0, -1), bone(0, -1)]]), 'DUPLICATE_BONE_ID');
  assert.equal(code([[bone(1024, -1)]]), 'BAD_BONE_ID');
  assert.equal(code([[bone(0, 3)]]), 'BAD_PARENT');
  assert.equal(code([[bone(0, 0)]]), 'BAD_PARENT');
  assert.equal(code([[bone(0, 1), bone(1, 0)]]), 'CYCLE');
  assert.equal(code([[bone(0, -1)], [bone(1, 0)]]), 'BAD_PARENT');   // parents stay in their skeleton
  assert.equal(code([[bone(0, -1, [NaN, 0, 0])]]), 'BAD_VALUE');
  assert.equal(code([[bone(0, -1), bone(1, -1)]], { maxBones: 1 }), 'OVER_LIMIT');
  assert.equal(code([[]]), 'NO_BONES');
  const singular = parse(writeAnm([[bone(0, -1, [0, 0, 0], { scale: [0, 1, 1] })]]));
  assert.equal(throwsCode(assert, () => bind(singular), 'bind').code, 'SINGULAR');
});

test('anm: strict refuses what lenient tolerates', () => {
  const little = writeAnm([[bone(0, -1, [0, 1, 0])]], 1, { little: true });
  assert.equal(throwsCode(assert, () => parse(little), 'strict LE').code, 'BAD_TAG');
  const le = parse(little, { lenient: true });
  assert.equal(le.tolerated & TOLERATED_LITTLE_ENDIAN, TOLERATED_LITTLE_ENDIAN);
  assert.deepEqual(le.bones[0].xform.translation, [0, 1, 0]);
  const tags = writeAnm([[bone(0, -1)]], 1, { tags: [0x414e4d, 0x123456, 0x545246] });
  assert.equal(throwsCode(assert, () => parse(tags), 'strict tag').code, 'BAD_SKELETON_COUNT');
  assert.equal(parse(tags, { lenient: true }).tolerated & TOLERATED_TAGS, TOLERATED_TAGS);
  const trailing = new Uint8Array(example().length + 3);
  trailing.set(example());
  assert.equal(throwsCode(assert, () => parse(trailing), 'trailing').code, 'TRAILING_BYTES');
  assert.equal(parse(trailing, { lenient: true }).bones.length, 2);
  const orphan = writeAnm([[bone(0, -1), bone(1, 1)]]);
  assert.equal(parse(orphan, { lenient: true }).tolerated & TOLERATED_PARENTS, TOLERATED_PARENTS);
  assert.equal(parse(orphan, { lenient: true }).bones[1].parent, -1);
});

test('anm: every prefix and every bit flip fails cleanly', () => {
  const bytes = writeAnm([[bone(0, -1, [0, 1, 0]), bone(1, 0, [0, 0.5, 0])], [bone(2, -1)]]);
  parse(bytes);
  for (let n = 0; n < bytes.length; n++) {
    const err = throwsCode(assert, () => parse(bytes.subarray(0, n)), `prefix ${n}`);
    assert.ok(err instanceof AnmError);
    assert.equal(err.code, 'TRUNCATED', `prefix ${n}: ${err.message}`);
  }
  for (let i = 0; i < bytes.length * 8; i++) {
    const bad = bytes.slice();
    bad[i >> 3] ^= 1 << (i & 7);
    for (const lenient of [false, true]) {
      try {
        const anm = parse(bad, { lenient });
        assert.ok(anm.bones.length >= 1 && anm.bones.length <= 3);
      } catch (e) {
        assert.ok(e instanceof AnmError, `bit ${i}: ${e && e.stack}`);
      }
    }
  }
});

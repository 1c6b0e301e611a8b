// The viewer's streamed clips (www/js/decode.js BbaClip, W3daClip): a raw
// BBA fed in pieces makes the same local matrices as the whole file, each
// output frame as soon as the key frame at or after it is in (BBA.md
// §5.6), and a cut stream fails at its end; so does the server's W3DA,
// each frame as soon as its bytes are in.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { BbaClip, W3daClip, decodeSkeleton, streamClip, newClip, appendFrames } from '../../www/js/decode.js';
import { xformIdentity } from '../../www/js/decoders/xform.js';
import { writeAnimation, writeAnm, writeBba, writeSkeleton } from './writers.mjs';

const bone = (id, parent, translation) => ({ id, parent, xform: { ...xformIdentity(), translation } });
const anm = writeAnm([[bone(0, -1, [0, 1, 0]), bone(1, 0, [0, 1, 0])]]);
// Keys at output frames 0, 4, 5 and 8 (3 and 2 frames interpolated).
const bba = writeBba([[0, 0], [1, 0]], [
  [0, 0, [[0, { 0: 1 }]]],
  [1, 3, [[0, { 0: 5 }], [1, { 5: Math.PI / 2 }]]],
  [0, 0, [[1, { 1: 3 }]]],
  [1, 2, [[0, { 2: -4 }]]],
]);

async function streamed() {
  const s = await BbaClip.create('walk');
  s.attach(await decodeSkeleton({ format: 'anm', buffer: anm.slice().buffer }));
  return s;
}

test('clip stream: byte by byte equals the whole file, frames ready as their key arrives', async () => {
  const whole = await streamed();
  whole.push(bba);
  const all = whole.finish();
  assert.equal(all.frameCount, 9);
  assert.equal(all.complete, true);
  assert.equal(all.locals.length, 9 * 2 * 16);

  const s = await streamed();
  const seen = [];
  for (let i = 0; i < bba.length; i++) {
    s.push(bba.subarray(i, i + 1));
    const c = s.clip;
    if (seen[seen.length - 1] !== c.framesReady) seen.push(c.framesReady);
    assert.equal(c.complete, false);
    // What is ready is final: the same matrices as the whole decode.
    assert.deepEqual(c.locals.subarray(0, c.framesReady * 32), all.locals.subarray(0, c.framesReady * 32));
  }
  assert.deepEqual(seen, [0, 1, 5, 6, 9], 'frames ready after each key');
  assert.equal(s.clip.frameCount, 9, 'numOutputFrames is known from the header');
  const done = s.finish();
  assert.equal(done.complete, true);
  assert.deepEqual(done.locals, all.locals);
});

test('clip stream: bytes before the skeleton wait for it; a cut stream fails at its end', async () => {
  const s = await BbaClip.create('walk');
  s.push(bba.subarray(0, bba.length - 3));
  assert.equal(s.clip.framesReady, 0, 'nothing decodes without the skeleton');
  s.attach(await decodeSkeleton({ format: 'anm', buffer: anm.slice().buffer }));
  assert.equal(s.clip.framesReady, 6);
  assert.throws(() => s.finish(), e => e.code === 'TRUNCATED');
});

test('clip stream: a header with numOutputFrames 0 (a live recording) grows to the frames received', async () => {
  const unsized = bba.slice();
  new DataView(unsized.buffer).setUint32(16, 0);   // BBA.md §5.2: 0 = unknown
  const s = await streamed();
  for (let i = 0; i < unsized.length; i += 5) {
    s.push(unsized.subarray(i, i + 5));
    assert.equal(s.clip.frameCount, s.clip.framesReady);
    assert.equal(s.clip.sized, false);
  }
  assert.equal(s.finish().frameCount, 9);
});

// streamClip, as the decode Worker (or the page without one) runs it: the
// clip fetched from a server that sends it in pieces, the skeleton given
// after the first pieces; the batches it reports make the whole clip.
async function serve(body, pieces) {
  const { createServer } = await import('node:http');
  const server = createServer(async (req, res) => {
    res.writeHead(200, { 'Content-Type': 'application/octet-stream', 'Content-Length': String(body.length) });
    const step = Math.ceil(body.length / pieces);
    for (let at = 0; at < body.length; at += step) {
      res.write(body.subarray(at, at + step));
      await new Promise(r => setTimeout(r, 5));
    }
    res.end();
  });
  await new Promise(r => server.listen(0, '127.0.0.1', r));
  return { server, url: `http://127.0.0.1:${server.address().port}/walk.bba` };
}

test('clip stream: streamClip fetches in pieces, its batches append to the whole clip', async () => {
  const whole = await streamed();
  whole.push(bba);
  const all = whole.finish();
  const { server, url } = await serve(bba, 8);
  try {
    const clip = newClip('walk');
    let bytes = 0, giveSkeleton, batches = 0;
    const skeleton = new Promise(r => { giveSkeleton = r; });
    const done = await streamClip({ url, bytes: bba.length, name: 'walk', what: 'clip' }, skeleton, p => {
      bytes += p.bytes;
      batches += p.batches.length;
      for (const b of p.batches) appendFrames(clip, b);
      if (bytes >= bba.length / 2) giveSkeleton(anm.slice().buffer);
    });
    assert.equal(bytes, bba.length, 'every byte counted');
    assert.ok(batches >= 2, `frames came in more than one batch (${batches})`);
    assert.equal(clip.complete, true);
    assert.equal(clip.frameCount, 9);
    assert.deepEqual(clip.locals, all.locals);
    assert.ok(done.ms >= 0 && done.bodyEnd > performance.timeOrigin, JSON.stringify(done));
    // A body longer than the size announced fails as a LoadError of the clip.
    await assert.rejects(streamClip({ url, bytes: bba.length - 1, name: 'walk', what: 'clip "walk"' },
                                    Promise.resolve(anm.slice().buffer), () => {}),
                         e => e.what === 'clip "walk"' && /more than/.test(e.message));
    // A skeleton that did not load (null, as the page tells the Worker)
    // fails the clip instead of leaving it waiting.
    await assert.rejects(streamClip({ url, bytes: bba.length, name: 'walk', what: 'clip "walk"' },
                                    Promise.resolve(null), () => {}),
                         e => e.what === 'clip "walk"' && /skeleton did not load/.test(e.message));
  } finally {
    server.close();
  }
});

test('clip stream: with the body in before the skeleton, the frames after the first wait for rest', async () => {
  const { server, url } = await serve(bba, 1);
  try {
    const clip = newClip('walk');
    let giveSkeleton, letRest, bodyIn;
    const skeleton = new Promise(r => { giveSkeleton = r; });
    const rest = new Promise(r => { letRest = r; });
    const body = new Promise(r => { bodyIn = r; });
    let bytes = 0;
    const done = streamClip({ url, bytes: bba.length, name: 'walk', what: 'clip' }, skeleton, p => {
      bytes += p.bytes;
      for (const b of p.batches) appendFrames(clip, b);
      if (bytes === bba.length) bodyIn();
    }, rest);
    await body;
    giveSkeleton(anm.slice().buffer);
    await new Promise(r => setTimeout(r, 50));  // slices would have run by now
    assert.equal(clip.framesReady, 1, 'only the first frame before rest');
    letRest();
    await done;
    assert.equal(clip.complete, true);
    assert.equal(clip.framesReady, 9);
  } finally {
    server.close();
  }
});

// The W3DA of the same 9 frames (the whole BBA decode's matrices) and the
// W3DS of its 2 bones, as the server sends them.
async function decodedForms() {
  const whole = await streamed();
  whole.push(bba);
  const all = whole.finish();
  const w3da = writeAnimation(all.frameCount, 2, [all.fpsNum, all.fpsDen], all.locals);
  const w3ds = writeSkeleton([-1, 0], new Float32Array(32), new Float32Array(32));
  return { all, w3da, w3ds };
}

test('clip stream: a W3DA byte by byte hands on each frame once its bytes are in', async () => {
  const { all, w3da, w3ds } = await decodedForms();
  const s = await W3daClip.create('walk');
  s.attach(await decodeSkeleton({ format: 'w3ds', buffer: w3ds.slice().buffer }));
  for (let i = 0; i < w3da.length; i++) {
    s.push(w3da.subarray(i, i + 1));
    const c = s.clip, whole = Math.max(0, Math.floor((i + 1 - 32) / 128));
    assert.equal(c.framesReady, whole, `frames after ${i + 1} bytes`);
    assert.deepEqual(c.locals.subarray(0, c.framesReady * 32), all.locals.subarray(0, c.framesReady * 32));
  }
  assert.equal(s.clip.frameCount, 9);
  const done = s.finish();
  assert.equal(done.complete, true);
  assert.deepEqual(done.locals, all.locals);
});

test('clip stream: a W3DA waits for its skeleton, refuses another bone count, fails cut or overlong', async () => {
  const { w3da, w3ds } = await decodedForms();
  const s = await W3daClip.create('walk');
  s.push(w3da.subarray(0, 32 + 3 * 128));
  assert.equal(s.clip.framesReady, 0, 'no frame before the bone count is checked');
  s.attach(await decodeSkeleton({ format: 'w3ds', buffer: w3ds.slice().buffer }));
  assert.equal(s.clip.framesReady, 3);
  assert.throws(() => s.finish(), e => e.code === 'TRUNCATED');
  const three = writeSkeleton([-1, 0, 1], new Float32Array(48), new Float32Array(48));
  const other = await W3daClip.create('walk');
  other.push(w3da);
  const threeBones = await decodeSkeleton({ format: 'w3ds', buffer: three.slice().buffer });
  assert.throws(() => other.attach(threeBones), /animates 2 bones, the skeleton has 3/);
  const long = await W3daClip.create('walk');
  long.attach({ boneCount: 2 });
  assert.throws(() => long.push(new Uint8Array([...w3da, 0])), /more than/);
});

test('clip stream: streamClip reads a W3DA in pieces from a server', async () => {
  const { all, w3da, w3ds } = await decodedForms();
  const { server, url } = await serve(w3da, 7);
  try {
    const clip = newClip('walk');
    let bytes = 0;
    await streamClip({ url, bytes: w3da.length, name: 'walk', what: 'clip', format: 'w3da' },
                     Promise.resolve(w3ds.slice().buffer), p => {
      bytes += p.bytes;
      for (const b of p.batches) appendFrames(clip, b);
    });
    assert.equal(bytes, w3da.length);
    assert.equal(clip.complete, true);
    assert.deepEqual(clip.locals, all.locals);
  } finally {
    server.close();
  }
});

// Writers of test inputs: ANM files (ANM.md §4), raw-mode BBA streams
// (BBA.md §5.2-5.3) and the decoded containers (docs/VBUF.md), small
// enough to read and independent of the decoders.
import { GL_FLOAT, GL_UNSIGNED_BYTE, GL_UNSIGNED_SHORT, POSITION, NORMAL, TEXCOORD_0, JOINTS_0, WEIGHTS_0 } from '../../www/js/decoders/vbuf.js';

// ANM.md §4 writer (big-endian, tags 'ANM' 'SKL' 'TRF', ids 1, 2, 3...).
export function writeAnm(skeletons, local = 1, { little = false, tags = [0x414e4d, 0x534b4c, 0x545246] } = {}) {
  const size = 16 + skeletons.reduce((n, bones) => n + 15 + 87 * bones.length, 0);
  const out = new Uint8Array(size), dv = new DataView(out.buffer);
  let p = 0, id = 1;
  const header = (tag, len) => {
    if (little) { out[p] = tag & 255; out[p + 1] = (tag >> 8) & 255; out[p + 2] = tag >> 16; }
    else { out[p] = tag >> 16; out[p + 1] = (tag >> 8) & 255; out[p + 2] = tag & 255; }
    dv.setUint32(p + 3, id++, little);
    dv.setUint32(p + 7, len, little);
    p += 11;
  };
  header(tags[0], size);
  dv.setUint32(p, skeletons.length, little);
  out[p + 4] = local;
  p += 5;
  for (const bones of skeletons) {
    header(tags[1], 15 + 87 * bones.length);
    dv.setUint32(p, bones.length, little);
    p += 4;
    for (const b of bones) {
      dv.setInt32(p, b.id, little);
      dv.setInt32(p + 4, b.parent, little);
      p += 8;
      header(tags[2], 79);
      const x = b.xform;
      for (const v of [...x.rotation, ...x.scaleOrientation, ...x.center, ...x.translation, ...x.scale]) {
        dv.setFloat32(p, v, little);
        p += 4;
      }
    }
  }
  return out;
}

// A raw (mode 0) BBA stream: frames of [type, keyFrameIndex, [[boneIndex, {component: value}]]].
export function writeBba(bones, frames, fps = [30, 1]) {
  const parts = [];
  const head = new Uint8Array(22 + 3 * bones.length), dv = new DataView(head.buffer);
  head.set([0x42, 0x42, 0x41, 0x31, 1, 0]);
  dv.setUint32(8, fps[0]); dv.setUint32(12, fps[1]);
  dv.setUint32(16, frames.reduce((n, f) => n + f[1] + 1, 0));
  dv.setUint16(20, bones.length);
  bones.forEach(([id, order], i) => { dv.setUint16(22 + 3 * i, id); head[24 + 3 * i] = order; });
  parts.push(head);
  let ib = 1;
  while (2 ** ib < bones.length) ib++;
  const groups = [[0, 3], [3, 6], [6, 9], [9, 13], [13, 16]];
  for (const [type, kfi, updates] of frames) {
    const bits = [];
    const put = (v, n) => { for (let i = n - 1; i >= 0; i--) bits.push((v >> i) & 1); };
    const values = [];
    for (const [bi, vals] of updates) {
      put(bi, ib);
      const comps = Object.keys(vals).map(Number).sort((x, y) => x - y);
      for (const [g0, g1] of groups) put(comps.some((c) => c >= g0 && c < g1) ? 1 : 0, 1);
      for (const [g0, g1] of groups) {
        if (!comps.some((c) => c >= g0 && c < g1)) continue;
        for (let c = g0; c < g1; c++) put(comps.includes(c) ? 1 : 0, 1);
      }
      for (const c of comps) values.push(vals[c]);
    }
    while (bits.length % 8) bits.push(0);
    const body = new Uint8Array(4 + 5 + bits.length / 8 + 4 * values.length), bv = new DataView(body.buffer);
    bv.setUint32(0, body.length - 4);
    body[4] = type; bv.setUint16(5, kfi); bv.setUint16(7, updates.length);
    for (let i = 0; i < bits.length; i += 8) body[9 + i / 8] = parseInt(bits.slice(i, i + 8).join(''), 2);
    values.forEach((v, i) => bv.setFloat32(9 + bits.length / 8 + 4 * i, v));
    parts.push(body);
  }
  const out = new Uint8Array(parts.reduce((n, p) => n + p.length, 0));
  let at = 0;
  for (const p of parts) { out.set(p, at); at += p.length; }
  return out;
}

// Decoded containers (docs/VBUF.md): W3DV, W3DS and W3DA as the server
// writes them.
const align16 = (n) => (n + 15) & ~15;

// Places header, tables and arrays as docs/VBUF.md says; returns the bytes
// and the DataView, with `arrays` [{ bytes, at }] filled in.
function layout(headerSize, tableBytes, arrays) {
  let at = align16(headerSize + tableBytes);
  for (const a of arrays) { a.at = at; at = align16(at + a.bytes.byteLength); }
  const out = new Uint8Array(at), dv = new DataView(out.buffer);
  for (const a of arrays) out.set(new Uint8Array(a.bytes.buffer, a.bytes.byteOffset, a.bytes.byteLength), a.at);
  return { out, dv };
}

function header(out, dv, magic, size) {
  for (let i = 0; i < 4; i++) out[i] = magic.charCodeAt(i);
  dv.setUint16(4, 1, true);
  dv.setUint16(6, size, true);
  dv.setUint32(8, out.length, true);
}

export function writeMesh(m) {
  const attrs = [
    [POSITION, 3, GL_FLOAT, m.positions], [NORMAL, 3, GL_FLOAT, m.normals], [TEXCOORD_0, 2, GL_FLOAT, m.texcoords],
    [JOINTS_0, 4, m.joints instanceof Uint16Array ? GL_UNSIGNED_SHORT : GL_UNSIGNED_BYTE, m.joints], [WEIGHTS_0, 4, GL_FLOAT, m.weights],
  ].filter((a) => a[3]).map(([semantic, comps, type, bytes]) => ({ semantic, comps, type, bytes }));
  const idx = { bytes: m.indices };
  const subs = m.submeshes ?? [{ material: 0, first: 0, count: m.indices.length }];
  const { out, dv } = layout(64, 16 * attrs.length + 16 * subs.length, [...attrs, idx]);
  header(out, dv, 'W3DV', 64);
  const n = m.positions.length / 3;
  dv.setUint32(12, n, true);
  dv.setUint32(16, m.indices.length, true);
  out[20] = m.indices.BYTES_PER_ELEMENT;
  out[21] = attrs.length;
  dv.setUint16(22, subs.length, true);
  dv.setUint32(24, 64, true);
  dv.setUint32(28, 64 + 16 * attrs.length, true);
  dv.setUint32(32, idx.at, true);
  dv.setUint32(36, m.indices.byteLength, true);
  (m.bboxMin ?? [0, 0, 0]).forEach((v, i) => dv.setFloat32(40 + 4 * i, v, true));
  (m.bboxMax ?? [1, 1, 1]).forEach((v, i) => dv.setFloat32(52 + 4 * i, v, true));
  attrs.forEach((a, i) => {
    const e = 64 + 16 * i;
    out[e] = a.semantic; out[e + 1] = a.comps; dv.setUint16(e + 2, a.type, true);
    dv.setUint32(e + 4, a.at, true); dv.setUint32(e + 8, a.bytes.byteLength, true);
  });
  subs.forEach((s, i) => {
    const e = 64 + 16 * attrs.length + 16 * i;
    dv.setUint32(e, s.material, true); dv.setUint32(e + 4, s.first, true); dv.setUint32(e + 8, s.count, true);
  });
  return out;
}

export function writeSkeleton(parents, bindLocal, inverseBind) {
  const arrays = [{ bytes: Int32Array.from(parents) }, { bytes: bindLocal }, { bytes: inverseBind }];
  const { out, dv } = layout(32, 0, arrays);
  header(out, dv, 'W3DS', 32);
  dv.setUint32(12, parents.length, true);
  arrays.forEach((a, i) => dv.setUint32(16 + 4 * i, a.at, true));
  return out;
}

export function writeAnimation(frames, bones, fps, local) {
  const arrays = [{ bytes: local }];
  const { out, dv } = layout(32, 0, arrays);
  header(out, dv, 'W3DA', 32);
  dv.setUint32(12, frames, true); dv.setUint32(16, bones, true);
  dv.setUint32(20, fps[0], true); dv.setUint32(24, fps[1], true);
  dv.setUint32(28, arrays[0].at, true);
  return out;
}

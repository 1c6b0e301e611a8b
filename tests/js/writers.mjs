// Writers of test inputs: ANM files (ANM.md §4) and raw-mode BBA streams
// (BBA.md §5.2-5.3), small enough to read and independent of the decoders.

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

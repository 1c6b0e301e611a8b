// Text dumps of decoded streams, in the format of the reference decoder
// dump (../shared/vectors/sc3dmc/README.md, `decoded.txt`) and of
// `w3dc decode FILE.s3d|.anm|.bba`, so that JS output compares with both as
// text.  As a command, the dump of one file by the JS decoders or (--wasm)
// by the WebAssembly build:
//   node tests/js/dump.mjs [--wasm] [--lenient] FILE
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import { bind } from '../../www/js/decoders/anm.js';
import * as pose from '../../www/js/decoders/pose.js';
import { xformIdentity } from '../../www/js/decoders/xform.js';

// C printf("%.9g") for a float32 value (exact decimal digits, ties to even,
// %g's choice between fixed and exponent notation, trailing zeros removed).
export function g9(x) {
  if (Number.isNaN(x)) return nanText(x);
  if (x === Infinity) return 'inf';
  if (x === -Infinity) return '-inf';
  if (x === 0) return Object.is(x, -0) ? '-0' : '0';
  const neg = x < 0, a = Math.abs(x);
  // toExponential rounds ties away from zero; C rounds them to even.
  let [mant, exp] = a.toExponential(8).split('e');
  let digits = mant.replace('.', '');
  let e = Number(exp);
  if (isTie(a)) {
    const down = BigInt(a.toExponential(9).replace('.', '').split('e')[0]) / 10n;
    if (down % 2n === 0n) {
      digits = down.toString();
      e = Number(a.toExponential(9).split('e')[1]);
    }
  }
  let s;
  if (e < -4 || e >= 9) {
    let m = digits[0] + '.' + digits.slice(1);
    m = m.replace(/\.?0+$/, '');
    s = `${m}e${e < 0 ? '-' : '+'}${String(Math.abs(e)).padStart(2, '0')}`;
  } else if (e >= 0) {
    s = digits.slice(0, e + 1) + '.' + digits.slice(e + 1);
    s = s.replace(/0+$/, '').replace(/\.$/, '');
  } else {
    s = '0.' + '0'.repeat(-e - 1) + digits;
    s = s.replace(/0+$/, '');
  }
  return neg ? '-' + s : s;
}

// glibc prints a NaN whose sign bit is set as -nan; JS keeps that bit
// through Float32Array reads and arithmetic, so the dump can say it too.
const signBits = new DataView(new ArrayBuffer(8));
function nanText(x) {
  signBits.setFloat64(0, x);
  return signBits.getUint8(0) & 0x80 ? '-nan' : 'nan';
}

// True when a is exactly halfway between two 9-digit decimals: its exact
// value has 10 significant digits, the last one 5.
function isTie(a) {
  const ten = a.toExponential(9);
  const [m, exp] = ten.split('e');
  if (!m.endsWith('5')) return false;
  // Exact comparison: a = T / 2^s with T an integer.
  let t = a, s = 0;
  while (!Number.isInteger(t)) { t *= 2; s++; }
  const n = BigInt(m.replace('.', ''));
  const k = Number(exp) - 9;          // a =? n · 10^k
  const T = BigInt(t);
  if (k >= 0) return T === n * 10n ** BigInt(k) * 2n ** BigInt(s);
  return T * 10n ** BigInt(-k) === n * 2n ** BigInt(s);
}

const PRED_NAMES = { 0: 'none', 1: 'differential', 5: 'parallelogram', 6: 'surf_normals' };
const predName = (p) => `${p} ${PRED_NAMES[p] ?? 'unknown'}`;
const floats = (arr) => Array.from(arr, g9).join(' ');

function rows(L, data, n, dim, fmt) {
  for (let i = 0, o = 0; i < n; i++) {
    let line = String(i);
    for (let d = 0; d < dim; d++, o++) line += ' ' + fmt(data[o]);
    L.push(line);
  }
}

/** The decoded.txt text of a decoded SC3DMC mesh, without its '#' line. */
export function sc3dmcDump(mesh, fileSize) {
  const L = [];
  L.push(`file_size ${fileSize}`);
  L.push(`stream_type ${mesh.streamType === 1 ? 'ascii' : 'binary'}`);
  L.push(`stream_size ${mesh.streamSize}`);
  L.push(`encode_mode ${mesh.encodeMode}`);
  L.push(`crease_angle ${g9(mesh.creaseAngle)}`);
  L.push(`ncoord ${mesh.ncoord}`, `nnormal ${mesh.nnormal}`, `nfloatattr ${mesh.nfloat}`,
    `nintattr ${mesh.nint}`, `ntriangles ${mesh.ntriangles}`);
  L.push(`triangle_order_coded ${mesh.triangleOrderCoded ? 1 : 0}`);
  L.push(`coord_min ${floats(mesh.coordMin)}`, `coord_max ${floats(mesh.coordMax)}`);
  L.push(`coord_qbits ${mesh.coordQbits}`, `coord_pred ${predName(mesh.coordPred)}`);
  if (mesh.nnormal > 0) {
    L.push(`normal_min ${floats(mesh.normalMin)}`, `normal_max ${floats(mesh.normalMax)}`);
    L.push(`normal_qbits ${mesh.normalQbits}`, `normal_pred ${predName(mesh.normalPred)}`);
  }
  mesh.floats.forEach((fa, a) => {
    L.push(`floatattr ${a} n ${fa.data.length / fa.dim} dim ${fa.dim} type ${fa.type} qbits ${fa.qbits} pred ${predName(fa.pred)}`);
    L.push(`floatattr ${a} min ${floats(fa.min)}`, `floatattr ${a} max ${floats(fa.max)}`);
  });
  mesh.ints.forEach((ia, a) => {
    L.push(`intattr ${a} n ${ia.data.length / ia.dim} dim ${ia.dim} type ${ia.type} pred ${predName(ia.pred)}`);
  });
  let sb = `section_bytes connectivity ${mesh.connectivityBytes} coord ${mesh.coordBytes} normal ${mesh.normalBytes}`;
  mesh.floats.forEach((fa, a) => { sb += ` float${a} ${fa.sectionBytes}`; });
  mesh.ints.forEach((ia, a) => { sb += ` int${a} ${ia.sectionBytes}`; });
  L.push(sb);
  L.push(`positions ${mesh.ncoord}`);
  rows(L, mesh.coords, mesh.ncoord, 3, g9);
  L.push(`normals ${mesh.nnormal}`);
  if (mesh.normals) rows(L, mesh.normals, mesh.nnormal, 3, g9);
  mesh.floats.forEach((fa, a) => {
    const n = fa.data.length / fa.dim;
    L.push(`floatattr_data ${a} ${n} ${fa.dim}`);
    rows(L, fa.data, n, fa.dim, g9);
  });
  mesh.ints.forEach((ia, a) => {
    const n = ia.data.length / ia.dim;
    L.push(`intattr_data ${a} ${n} ${ia.dim}`);
    rows(L, ia.data, n, ia.dim, String);
  });
  L.push(`triangles ${mesh.ntriangles}`);
  rows(L, mesh.triangles, mesh.ntriangles, 3, String);
  L.push('end');
  return L.join('\n') + '\n';
}

/** A dump text without its comment lines, for comparison. */
export function stripComments(text) {
  return text.split('\n').filter((l) => !l.startsWith('#')).join('\n');
}

const floatList = (label, v) => `${label} ${Array.from(v, g9).join(' ')}`;
const TOLERATED = ['little_endian', 'tags', 'trailing_bytes', 'skeleton_count', 'parents'];

/** The `w3dc decode FILE.anm` dump (docs/DUMPS.md), without its '#' line;
 * global = the bind matrices of anm.js bind(). */
export function anmDump(anm, global, fileSize) {
  const L = [`file_size ${fileSize}`, `byte_order ${anm.tolerated & 1 ? 'little' : 'big'}`,
    `local_coordinates ${anm.localCoordinates}`, `skeletons ${anm.skeletonCount}`, `bones ${anm.bones.length}`];
  const tol = TOLERATED.filter((_, i) => anm.tolerated & (1 << i));
  L.push(`tolerated ${tol.length ? tol.join(' ') : 'none'}`);
  anm.bones.forEach((b, i) => {
    const x = b.xform;
    L.push(`bone ${i} id ${b.id} parent ${b.parent} skeleton ${b.skeleton}`, floatList('rotation', x.rotation),
      floatList('scale_orientation', x.scaleOrientation), floatList('center', x.center),
      floatList('translation', x.translation), floatList('scale', x.scale), floatList('global', global.subarray(16 * i, 16 * i + 16)));
  });
  L.push('end');
  return L.join('\n') + '\n';
}

const COMPONENTS = ['tx', 'ty', 'tz', 'r1', 'r2', 'r3', 'sx', 'sy', 'sz', 'sox', 'soy', 'soz', 'soa', 'cx', 'cy', 'cz'];
const CLASSES = ['T', 'R', 'S', 'SOA', 'SOR', 'C'];

/** The `w3dc decode FILE.bba [--anm]` dump, without its '#' line, from a
 * decoded stream ({ header, frames } of bba.js decodeAll), the pose module
 * and the skeleton (null: the stream's bones as roots at the identity). */
export function bbaDump({ header: h, frames }, fileSize, pose, skel, withGlobal) {
  const L = [`file_size ${fileSize}`, `coding_mode ${h.codingMode}`, `frame_rate ${h.fpsNum} ${h.fpsDen}`,
    `output_frames ${h.numOutputFrames}`, `bones ${h.numBones}`];
  h.bones.forEach((b, i) => L.push(`bone ${i} id ${b.id} rotation_order ${b.rotationOrder}`));
  if (h.quant) {
    CLASSES.forEach((c, k) => {
      let line = `quant ${c} nbits ${h.quant.nbits[k]}`;
      if (k === 0 || k === 2 || k === 5) line += ` min ${h.quant.min[k].map(g9).join(' ')} max ${h.quant.max[k].map(g9).join(' ')}`;
      L.push(line);
    });
  }
  let offset = h.size;
  frames.forEach((f, k) => {
    const head = `frame ${k} offset ${offset} size ${f.size}`;
    offset += f.size;
    if (f.skipped) {
      L.push(`${head} skipped ${f.type}`);
      return;
    }
    L.push(`${head} type ${f.type === 0 ? 'I' : 'P'} key_frame_index ${f.keyFrameIndex} updates ${f.updates.length}`);
    for (const u of f.updates) {
      let line = `set ${h.bones[u.bone].id}`;
      for (let c = 0; c < 16; c++) if ((u.mask >> c) & 1) line += ` ${COMPONENTS[c]}=${g9(u.value[c])}`;
      L.push(line);
    }
  });
  const clip = new pose.Clip(skel, h);
  for (const f of frames) clip.addFrame(f);
  const global = new Float32Array(16 * skel.boneCount), S = pose.POSE_STRIDE;
  for (let j = 0; j < clip.numFrames; j++) {
    const p = clip.sample(j);
    pose.matrices(skel, p, global);
    L.push(`pose ${j} time ${g9((j * clip.fpsDen) / clip.fpsNum)}`);
    for (let b = 0; b < skel.boneCount; b++) {
      const o = b * S, part = (name, at, n) => ` ${name} ${Array.from(p.subarray(o + at, o + at + n), g9).join(' ')}`;
      L.push(`bone ${skel.anm.bones[b].id}${part('translation', pose.POSE_T, 3)}${part('rotation', pose.POSE_R, 4)}` +
        `${part('scale', pose.POSE_S, 3)}${part('scale_orientation', pose.POSE_SO, 4)}${part('center', pose.POSE_C, 3)}`);
      if (withGlobal) L.push(floatList('global', global.subarray(16 * b, 16 * b + 16)));
    }
  }
  L.push('end');
  return L.join('\n') + '\n';
}

/** The dump of a stream (ext '.s3d', '.anm' or '.bba'; a BBA without a
 * skeleton, as `w3dc decode` without --anm) by the decoders d ({ sc3dmc,
 * anm, bba }: the JS modules or wasm.js's).  Throws the decoder's error. */
export function dumpStream(d, bytes, ext, { lenient = false } = {}) {
  if (ext === '.s3d') return sc3dmcDump(d.sc3dmc.decode(bytes), bytes.length);
  if (ext === '.anm') {
    const a = d.anm.parse(bytes, { lenient });
    return anmDump(a, bind(a).global, bytes.length);
  }
  if (ext === '.bba') {
    // Without --anm the C dump poses the stream's own bones, roots at identity.
    const decoded = d.bba.decodeAll(bytes);
    const flat = { bones: decoded.header.bones.map((x) => ({ id: x.id, parent: -1, skeleton: 0, xform: xformIdentity() })), skeletonCount: 1, localCoordinates: 1, tolerated: 0 };
    return bbaDump(decoded, bytes.length, pose, pose.skeleton(flat), false);
  }
  throw new Error(`${ext}: unknown extension`);
}

async function main(argv) {
  const wasm = argv.includes('--wasm'), lenient = argv.includes('--lenient');
  const files = argv.filter((a) => !a.startsWith('--'));
  if (files.length !== 1) {
    process.stderr.write('usage: node tests/js/dump.mjs [--wasm] [--lenient] FILE.s3d|.anm|.bba\n');
    return 2;
  }
  const file = files[0], ext = file.slice(file.lastIndexOf('.'));
  const d = wasm
    ? await (await import('../../www/js/decoders/wasm.js')).loadDecoders()
    : Object.fromEntries(await Promise.all(['sc3dmc', 'anm', 'bba'].map(async (m) => [m, await import(`../../www/js/decoders/${m}.js`)])));
  try {
    process.stdout.write(dumpStream(d, new Uint8Array(readFileSync(file)), ext, { lenient }));
  } catch (e) {
    process.stderr.write(`dump: ${file}: ${e.code ? `${e.code}: ` : ''}${e.message}\n`);
    return 1;
  }
  return 0;
}

if (import.meta.url === pathToFileURL(process.argv[1] ?? '').href) process.exitCode = await main(process.argv.slice(2));

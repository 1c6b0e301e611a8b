// One bench round of a JavaScript SC3DMC decoder in node (bench/js.sh):
//
//   node bench/js_decode.mjs w3dc|o3dgc FILE.s3d RUNS WARM
//
// prints "first=MS median=MS first_cpu=MS median_cpu=MS vertices=N
// triangles=N": the first decode of this fresh process (cold: nothing
// compiled yet), then the median of RUNS decodes after WARM more, in wall
// time and in the process's CPU time (all its threads: the compiler's and
// the garbage collector's work counts, the wait for a CPU of a busy host
// does not).  w3dc is www/js/decoders/sc3dmc.js; o3dgc is the
// Open3DGC reference decoder o3dgc.js at $O3DGC_JS, a classic script that
// defines a global `o3dgc` (and reads `window`).  Both decode into fresh
// typed arrays, positions and indices, the o3dgc side into arrays sized
// from its header as its own demo page does (Uint32 indices: the dragons
// have more than 65,535 vertices).
import { readFileSync } from 'node:fs';
import { runInThisContext } from 'node:vm';

const [kind, file, runs, warm] = process.argv.slice(2);
const bytes = new Uint8Array(readFileSync(file));

async function w3dcDecoder() {
  const { decode } = await import('../www/js/decoders/sc3dmc.js');
  return () => {
    const m = decode(bytes);
    return [m.ncoord, m.ntriangles];
  };
}

function o3dgcDecoder() {
  globalThis.window = globalThis;
  runInThisContext(readFileSync(process.env.O3DGC_JS, 'utf8'), { filename: process.env.O3DGC_JS });
  const o3dgc = globalThis.o3dgc;
  return () => {
    // The stream object reads its input as an ArrayBuffer.
    const stream = new o3dgc.BinaryStream(bytes.buffer);
    const decoder = new o3dgc.SC3DMCDecoder(), ifs = new o3dgc.IndexedFaceSet();
    if (decoder.DecodeHeader(ifs, stream) !== o3dgc.O3DGC_OK) throw new Error('o3dgc: header');
    ifs.SetCoordIndex(new Uint32Array(3 * ifs.GetNCoordIndex()));
    ifs.SetCoord(new Float32Array(3 * ifs.GetNCoord()));
    if (ifs.GetNNormal() > 0) ifs.SetNormal(new Float32Array(3 * ifs.GetNNormal()));
    if (decoder.DecodePlayload(ifs, stream) !== o3dgc.O3DGC_OK) throw new Error('o3dgc: payload');
    return [ifs.GetNCoord(), ifs.GetNCoordIndex()];
  };
}

const cpuMs = () => {
  const u = process.cpuUsage();
  return (u.user + u.system) / 1000;
};
// [wall, cpu] milliseconds of one decode, and what it returned.
function timed() {
  const t = performance.now(), c = cpuMs();
  const counts = decodeOnce();
  return [performance.now() - t, cpuMs() - c, counts];
}
const median = (v) => v.sort((a, b) => a - b)[v.length >> 1];

const decodeOnce = kind === 'o3dgc' ? o3dgcDecoder() : await w3dcDecoder();
const [first, firstCpu, [vertices, triangles]] = timed();
for (let i = 0; i < Number(warm); i++) decodeOnce();
const wall = [], cpu = [];
for (let i = 0; i < Number(runs); i++) {
  const [w, c] = timed();
  wall.push(w);
  cpu.push(c);
}
console.log(`first=${first.toFixed(2)} median=${median(wall).toFixed(2)} first_cpu=${firstCpu.toFixed(2)} ` +
            `median_cpu=${median(cpu).toFixed(2)} vertices=${vertices} triangles=${triangles}`);

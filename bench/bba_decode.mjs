// One bench round of a BBA decoder in node (bench/bba.sh, part 3):
//
//   node bench/bba_decode.mjs js|wasm FILE.bba RUNS
//
// prints "load=MS first=MS first_cpu=MS warm=MS frames=N": the decoder's
// import (for wasm: loadDecoders, the module's compilation and
// instantiation; in the viewer it is loaded for SC3DMC anyway), the first
// decodeAll of this fresh process after it (nothing of bba.js compiled
// yet), in wall time and in the process's CPU time; then the median of RUNS
// decodeAll after as many warm-up ones, each timed over enough repetitions
// to last a millisecond.
// js is www/js/decoders/bba.js, wasm the C decoder through wasm.js.
import { readFileSync } from 'node:fs';
import { performance } from 'node:perf_hooks';

const [kind, file, runs] = process.argv.slice(2);
const bytes = new Uint8Array(readFileSync(file));
const cpuMs = () => { const u = process.cpuUsage(); return (u.user + u.system) / 1000; };

const l0 = performance.now();
const bba = kind === 'wasm'
  ? (await (await import('../www/js/decoders/wasm.js')).loadDecoders()).bba
  : await import('../www/js/decoders/bba.js');
const load = performance.now() - l0;
const t0 = performance.now(), c0 = cpuMs();
const frames = bba.decodeAll(bytes).frames.length;
const first = performance.now() - t0, firstCpu = cpuMs() - c0;

let reps = 1;
for (let t = 0; t < 1; reps *= 2) {
  const s = performance.now();
  for (let i = 0; i < reps; i++) bba.decodeAll(bytes);
  t = performance.now() - s;
}
const times = [];
for (let r = 0; r < 2 * runs; r++) {
  const s = performance.now();
  for (let i = 0; i < reps; i++) bba.decodeAll(bytes);
  if (r >= runs) times.push((performance.now() - s) / reps);
}
times.sort((a, b) => a - b);
const f = (x) => x.toFixed(4);
console.log(`load=${f(load)} first=${f(first)} first_cpu=${f(firstCpu)} warm=${f(times[times.length >> 1])} frames=${frames}`);

// bench/wasm.sh's timings: the SC3DMC WebAssembly decoder (www/js/decoders/
// wasm.js) against Draco's (npm draco3d), each decoding a mesh into JS
// typed arrays (positions and indices copied out of the module's memory).
//
//   node bench.mjs warm FILE.s3d FILE.drc RUNS      node, both, warm medians
//   node bench.mjs cold w3dc|draco FILE             node, one cold decode
//                                                   (wall and CPU time)
//   node bench.mjs browser DIR RUNS COLD NAME...    headless Chromium: DIR
//                                                   holds NAME.s3d, NAME.drc
// Each prints JSON.  Warm: the median of RUNS decodes after RUNS/3 warm-up
// decodes and at least 300 ms of them (node: CPU time, the median of 3 alternating rounds; Chromium:
// wall time).  Cold: from nothing loaded to the first decode's arrays, the
// module's fetch, compilation and instantiation included; in node one
// fresh process per figure, in Chromium one fresh page and browser context
// (empty HTTP cache) per figure.
import { readFileSync } from 'node:fs';
import { createServer } from 'node:http';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..', '..');
const draco3d = join(here, 'node_modules', 'draco3d');

// ---- the two decoders, into typed arrays (also run in the page) ----------

// Draco as three.js's DRACOLoader uses it: decode, then copy the index and
// position arrays out of the module's heap.
function dracoDecode(M, decoder, bytes) {
  const buffer = new M.DecoderBuffer();
  buffer.Init(bytes, bytes.length);
  const mesh = new M.Mesh();
  const status = decoder.DecodeBufferToMesh(buffer, mesh);
  if (!status.ok()) throw new Error(`draco: ${status.error_msg()}`);
  const ni = mesh.num_faces() * 3, np = mesh.num_points() * 3;
  let p = M._malloc(ni * 4);
  decoder.GetTrianglesUInt32Array(mesh, ni * 4, p);
  const indices = new Uint32Array(M.HEAPU32.buffer, p, ni).slice();
  M._free(p);
  const attribute = decoder.GetAttribute(mesh, decoder.GetAttributeId(mesh, M.POSITION));
  p = M._malloc(np * 4);
  decoder.GetAttributeDataArrayForAllPoints(mesh, attribute, M.DT_FLOAT32, np * 4, p);
  const positions = new Float32Array(M.HEAPF32.buffer, p, np).slice();
  M._free(p);
  M.destroy(mesh);
  M.destroy(buffer);
  return { positions, indices };
}

function w3dcDecode(d, bytes) {
  const m = d.sc3dmc.decode(bytes);
  return { positions: m.coords, indices: m.triangles };
}

function median(v) {
  v = [...v].sort((a, b) => a - b);
  return v.length % 2 ? v[v.length >> 1] : (v[v.length / 2 - 1] + v[v.length / 2]) / 2;
}

// clock: ms of something (wall time in a page; CPU time in node, which a
// busy shared machine disturbs less).
function warmMs(decode, runs, clock = () => performance.now()) {
  // Warm-up: RUNS/3 decodes and at least 300 ms, so that the engines have
  // tiered the hot functions up (small meshes need many decodes for that).
  let n = 0;
  const t0 = performance.now();
  for (; n < Math.max(2, runs / 3) || performance.now() - t0 < 300; n++) decode();
  // Each figure times a batch of at least 20 ms of decodes: a page's clock
  // ticks in 0.1 ms.
  const batch = Math.max(1, Math.ceil((20 * n) / (performance.now() - t0)));
  const ms = [];
  for (let i = 0; i < runs; i++) {
    const t = clock();
    for (let k = 0; k < batch; k++) decode();
    ms.push((clock() - t) / batch);
  }
  return median(ms);
}

// ---- node -----------------------------------------------------------------

async function nodeDraco() {
  const { createDecoderModule } = createRequire(import.meta.url)(draco3d);
  const M = await createDecoderModule({});
  return { M, decoder: new M.Decoder() };
}

async function nodeW3dc() {
  return (await import(pathToFileURL(join(root, 'www', 'js', 'decoders', 'wasm.js')))).loadDecoders();
}

async function warm(s3dFile, drcFile, runs) {
  const s3d = new Uint8Array(readFileSync(s3dFile)), drc = new Uint8Array(readFileSync(drcFile));
  const d = await nodeW3dc(), { M, decoder } = await nodeDraco();
  const ours = w3dcDecode(d, s3d), theirs = dracoDecode(M, decoder, drc);
  // Three alternating rounds, the median of each side's.
  const cpu = () => { const u = process.cpuUsage(); return (u.user + u.system) / 1000; };
  const w = [], k = [];
  for (let round = 0; round < 3; round++) {
    w.push(warmMs(() => w3dcDecode(d, s3d), runs, cpu));
    k.push(warmMs(() => dracoDecode(M, decoder, drc), runs, cpu));
  }
  return { triangles: ours.indices.length / 3, dracoTriangles: theirs.indices.length / 3, w3dc: median(w), draco: median(k) };
}

// ms: wall time; cpu: the process's CPU time, the compiler's threads
// included (a busy shared machine stretches the first, not the second).
async function cold(which, file) {
  const bytes = new Uint8Array(readFileSync(file));
  const t = performance.now(), c0 = process.cpuUsage();
  if (which === 'w3dc') w3dcDecode(await nodeW3dc(), bytes);
  else {
    const { M, decoder } = await nodeDraco();
    dracoDecode(M, decoder, bytes);
  }
  const c = process.cpuUsage(c0);
  return { ms: performance.now() - t, cpu: (c.user + c.system) / 1000 };
}

// ---- Chromium ---------------------------------------------------------------

// The page: fetches the stream, then times (cold) the loading of the
// decoder and the first decode, or (warm) the median decode.
const PAGE = `<!doctype html><meta charset="utf-8"><title>wasm bench</title>
<script type="module">
${dracoDecode.toString()}
${w3dcDecode.toString()}
${median.toString()}
${warmMs.toString()}
// Draco's loader script is part of its cold start, as our module's JS is.
async function dracoModule() {
  await new Promise((ok, fail) => {
    const s = document.createElement('script');
    s.src = '/draco/draco_decoder_nodejs.js';
    s.onload = ok;
    s.onerror = fail;
    document.head.append(s);
  });
  return DracoDecoderModule({ locateFile: (f) => '/draco/' + f });
}
window.bench = async (which, name, mode, runs) => {
  const bytes = new Uint8Array(await (await fetch('/mesh/' + name + (which === 'w3dc' ? '.s3d' : '.drc'))).arrayBuffer());
  const t = performance.now();
  let decode;
  if (which === 'w3dc') {
    const d = await (await import('/www/js/decoders/wasm.js')).loadDecoders();
    decode = () => w3dcDecode(d, bytes);
  } else {
    const M = await dracoModule(), decoder = new M.Decoder();
    decode = () => dracoDecode(M, decoder, bytes);
  }
  const n = decode().indices.length / 3;
  const first = performance.now() - t;
  return { triangles: n, ms: mode === 'cold' ? first : warmMs(decode, runs) };
};
</script>`;

const TYPES = { js: 'text/javascript', wasm: 'application/wasm', html: 'text/html' };

function serve(dir) {
  const server = createServer((req, res) => {
    const path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    let file = null;
    if (path === '/') file = null;
    else if (path.startsWith('/www/')) file = join(root, path);
    else if (path.startsWith('/draco/')) file = join(draco3d, path.slice(7));
    else if (path.startsWith('/mesh/')) file = join(dir, path.slice(6));
    let body;
    try {
      body = file ? readFileSync(file) : PAGE;
    } catch {
      res.writeHead(404).end();
      return;
    }
    const ext = file ? file.slice(file.lastIndexOf('.') + 1) : 'html';
    res.writeHead(200, { 'Content-Type': TYPES[ext] ?? 'application/octet-stream', 'Cache-Control': 'no-store' });
    res.end(body);
  });
  return new Promise((ok) => server.listen(0, '127.0.0.1', () => ok(server)));
}

async function browser(dir, runs, coldRuns, names) {
  const require = createRequire(join(root, 'tests', 'browser', 'package.json'));
  const { chromium } = require('playwright-core');
  const { MARK, idle } = await import(pathToFileURL(join(root, 'tests', 'browser', 'settle.mjs')).href);
  const server = await serve(dir);
  const url = `http://127.0.0.1:${server.address().port}/`;
  const b = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', args: ['--no-sandbox', '--headless=new', MARK] });
  const out = {};
  try {
    const run = async (which, name, mode) => {
      const context = await b.newContext();
      const page = await context.newPage();
      // A new window's first navigation (settle.mjs) is not the one timed.
      await page.goto('about:blank');
      await idle();
      await page.goto(url);
      await page.waitForFunction(() => typeof window.bench === 'function');
      const r = await page.evaluate(([w, n, m, k]) => window.bench(w, n, m, k), [which, name, mode, runs]);
      await context.close();
      return r;
    };
    for (const name of names) {
      const r = { w3dc: {}, draco: {} };
      for (const which of ['w3dc', 'draco']) r[which].warm = (await run(which, name, 'warm')).ms;
      const cold = { w3dc: [], draco: [] };
      for (let i = 0; i < coldRuns; i++) for (const which of ['w3dc', 'draco']) cold[which].push((await run(which, name, 'cold')).ms);
      for (const which of ['w3dc', 'draco']) r[which].cold = median(cold[which]);
      out[name] = r;
    }
  } finally {
    await b.close();
    server.close();
  }
  return out;
}

const [mode, ...args] = process.argv.slice(2);
let result;
if (mode === 'warm') result = await warm(args[0], args[1], Number(args[2]));
else if (mode === 'cold') result = await cold(args[0], args[1]);
else if (mode === 'browser') result = await browser(args[0], Number(args[1]), Number(args[2]), args.slice(3));
else throw new Error('usage: bench.mjs warm|cold|browser ...');
process.stdout.write(JSON.stringify(result) + '\n');

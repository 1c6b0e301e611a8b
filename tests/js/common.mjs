// Paths and helpers shared by the JS test files.
import { existsSync, readFileSync } from 'node:fs';
import { spawnSync } from 'node:child_process';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const root = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const decoders = join(root, 'www', 'js', 'decoders');

/** ../shared, from $W3DC_SHARED (default: ../shared beside the repo), or
 * null when it is absent. */
export const shared = (() => {
  const p = process.env.W3DC_SHARED || join(root, '..', 'shared');
  return existsSync(p) ? p : null;
})();
export const NO_SHARED = `../shared not found (set W3DC_SHARED)`;

export function sharedPath(...parts) {
  return join(shared, ...parts);
}

export function readBytes(path) {
  return new Uint8Array(readFileSync(path));
}

/** The C command line `w3dc` of $W3DC_BIN, or null. */
export const w3dc = (() => {
  const p = join(process.env.W3DC_BIN || join(root, 'build', 'bin'), 'w3dc');
  return existsSync(p) ? p : null;
})();

/** Runs w3dc with args; {status, stdout, stderr}. */
export function runW3dc(args, input) {
  const r = spawnSync(w3dc, args, { input, encoding: 'utf8', maxBuffer: 1 << 28 });
  return { status: r.status, stdout: r.stdout ?? '', stderr: r.stderr ?? '' };
}

/** Whether `w3dc decode` knows files ending in ext (from its --help). */
export function w3dcDecodes(ext) {
  if (!w3dc) return false;
  const r = runW3dc(['decode', '--help']);
  return r.status === 0 && r.stdout.split('\n').some((l) => l.trim() === ext);
}

/** Whether this w3dc has the subcommand (its --help succeeds). */
export function w3dcHas(command) {
  return !!w3dc && runW3dc([command, '--help']).status === 0;
}

/** The decoders the suites hold to C: the JS modules, and the WebAssembly
 * build (www/js/decoders/wasm.js) when make built it.  Each set is { name,
 * d: { sc3dmc, anm, bba } } or, for a build that is not there, { name,
 * skip }. */
export async function decoderSets() {
  const [sc3dmc, anm, bba] = await Promise.all(['sc3dmc', 'anm', 'bba'].map((m) => import(`../../www/js/decoders/${m}.js`)));
  const sets = [{ name: 'js', d: { sc3dmc, anm, bba } }];
  try {
    const { loadDecoders } = await import('../../www/js/decoders/wasm.js');
    sets.push({ name: 'wasm', d: await loadDecoders() });
  } catch (e) {
    sets.push({ name: 'wasm', skip: `WebAssembly decoders not built (make builds www/wasm/ with wasm-ld, wasi-libc and clang's wasm32 runtime; make deps installs them): ${e.message}` });
  }
  return sets;
}

/** python3, when present. */
export const python3 = (() => {
  const r = spawnSync('python3', ['--version']);
  return r.status === 0 ? 'python3' : null;
})();

/** Expects fn to throw an Error with a string `code`; returns the error. */
export function throwsCode(assert, fn, what) {
  let err = null;
  try {
    fn();
  } catch (e) {
    err = e;
  }
  assert.ok(err, `${what}: no error thrown`);
  assert.ok(err instanceof Error, `${what}: threw a non-Error ${err}`);
  assert.equal(typeof err.code, 'string', `${what}: error without code: ${err && err.stack}`);
  return err;
}

// Same-width unsigned integers over a typed array's bytes: elements
// compare by their bits (a float's -0, NaN payloads).
function bitsOf(a) {
  const U = { 1: Uint8Array, 2: Uint16Array, 4: Uint32Array, 8: BigUint64Array }[a.BYTES_PER_ELEMENT];
  return new U(a.buffer, a.byteOffset, a.length);
}

function showElement(a, i) {
  if (i >= a.length) return '(none: past the end)';
  if (!(a instanceof Float32Array || a instanceof Float64Array)) return String(a[i]);
  const hex = bitsOf(a)[i].toString(16).padStart(2 * a.BYTES_PER_ELEMENT, '0');
  return `${a[i]} (0x${hex})`;
}

/** Asserts that typed arrays a (the JS path) and b (the server path) are
 * the same type, length and bits; null only together.  A difference names
 * what, the first differing index, both values and how many differ. */
export function sameBits(assert, a, b, what) {
  if (!a || !b) return assert.equal(a, b, `${what}: present on one path only`);
  assert.equal(a.constructor.name, b.constructor.name, `${what}: element type`);
  const x = bitsOf(a), y = bitsOf(b), n = Math.min(a.length, b.length);
  let first = -1, count = 0;
  for (let i = 0; i < n; i++) {
    if (x[i] !== y[i]) {
      if (first < 0) first = i;
      count++;
    }
  }
  if (first < 0 && a.length === b.length) return;
  if (first < 0) first = n;
  assert.fail(`${what}: ${count} of ${n} elements differ${a.length !== b.length ? `, lengths ${a.length} vs ${b.length}` : ''}; ` +
              `first at index ${first}: JS ${showElement(a, first)}, server ${showElement(b, first)}`);
}

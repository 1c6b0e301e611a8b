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

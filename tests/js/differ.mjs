// What the C/JS differentials share (tests/js/differential.test.mjs and
// tests/fuzz/differential.mjs): each stream kind's decode by a decoder set
// (the JS decoders, or the WebAssembly build: tests/js/common.mjs
// decoderSets) to the dump of `w3dc decode` (docs/DUMPS.md), the C result
// code of a refusal, mutations of a stream, and one comparison.  The
// decoders agree on a stream when all decode it to the same dump, or all
// refuse it with the same result code (the JS decoders make the C checks in
// the C order; the WebAssembly build is the C).
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import * as sc3dmc from '../../www/js/decoders/sc3dmc.js';
import * as anm from '../../www/js/decoders/anm.js';
import * as bba from '../../www/js/decoders/bba.js';
import { dumpStream, stripComments } from './dump.mjs';
import { root, runW3dc } from './common.mjs';

// The result codes of a C module and their messages, from its header's
// X(NAME, "message") table: the one list both sides name codes from.
function results(header) {
  const text = readFileSync(join(root, 'decoders', header), 'utf8');
  return [...text.matchAll(/X\((\w+), "([^"]*)"\)/g)].map((m) => ({ code: m[1], message: m[2] }));
}

// The BBA dump also builds the pose clip (decoders/pose.h), whose own
// codes are told apart by a prefix.
const poseResults = () => results('pose.h').map(({ code, message }) => ({ code: `POSE_${code}`, message }));

/** The stream kinds by extension: the decoder set's module that decodes
 * them (dump.mjs dumpStream gives their dump or throws an Error with the C
 * result name in `code`), the C codes its refusals may name, and those that
 * the dump's JS steps raise in every set (an ANM's bind matrices are
 * anm.js bind's, a clip's pose pose.js's: their messages are the JS ones). */
export const KINDS = {
  '.s3d': { module: 'sc3dmc', results: results('sc3dmc.h'), jsCodes: [] },
  '.anm': { module: 'anm', results: results('anm.h'), jsCodes: ['SINGULAR'] },
  '.bba': { module: 'bba', results: [...results('bba.h'), ...poseResults()],
            jsCodes: poseResults().map((r) => r.code) },
};

/** The JS decoders as a decoder set. */
export const JS_SET = { name: 'js', d: { sc3dmc, anm, bba } };

/** The code of the message in a `w3dc decode` error line (the longest
 * that it holds, as messages may contain each other), or '?'. */
export function cCode(kind, stderr) {
  let best = null;
  for (const r of KINDS[kind].results)
    if (stderr.includes(r.message) && (!best || r.message.length > best.message.length)) best = r;
  return best ? best.code : '?';
}

/** A comparer of C with decoder sets ({ name, d }: JS_SET, the
 * WebAssembly build), writing its inputs to a scratch directory; close()
 * removes it. */
export class Differ {
  constructor(sets = [JS_SET]) {
    this.sets = sets;
    this.dir = mkdtempSync(join(tmpdir(), 'w3dc-differ-'));
  }

  /** Decodes bytes as kind ('.s3d', '.anm', '.bba') by C and by every set:
   * { agree, c (C's result code, 'OK' for a dump), why (when one
   * disagrees: which, its code and message) }. */
  compare(kind, bytes, lenient = false) {
    const path = join(this.dir, `in${kind}`);
    writeFileSync(path, bytes);
    const out = runW3dc(['decode', path, ...(lenient ? ['--lenient'] : [])]);
    const c = out.status === 0 ? 'OK' : cCode(kind, out.stderr);
    for (const { name, d } of this.sets) {
      let dump = null, code = 'OK', detail = '';
      try {
        dump = dumpStream(d, bytes, kind, { lenient });
      } catch (e) {
        if (typeof e.code !== 'string') throw e;
        code = e.code;
        detail = e.message;
      }
      if (c !== code) return { agree: false, c, why: `C ${c} (${out.stderr.trim()}), ${name} ${code} (${detail})` };
      // The WebAssembly build is the C: its message too (where it decodes
      // this kind itself, not through the JS module, and raised the code).
      const own = d[KINDS[kind].module] !== JS_SET.d[KINDS[kind].module] && !KINDS[kind].jsCodes.includes(code);
      if (code !== 'OK' && name === 'wasm' && own && !out.stderr.includes(detail))
        return { agree: false, c, why: `wasm message "${detail}", C ${out.stderr.trim()}` };
      if (c === 'OK' && stripComments(dump) !== stripComments(out.stdout)) return { agree: false, c, why: `${name}: dumps differ` };
    }
    return { agree: true, c };
  }

  close() {
    rmSync(this.dir, { recursive: true, force: true });
  }
}

/** Deterministic mutations of a stream, [name, bytes] (xorshift32 from
 * seed, so runs are reproducible): n single-bit flips, n / 8 cuts and
 * overwritten bytes, and 1 to 3 bytes appended. */
export function mutations(bytes, n, seed) {
  let s = seed >>> 0 || 1;
  const rnd = (k) => { s ^= s << 13; s >>>= 0; s ^= s >>> 17; s ^= s << 5; s >>>= 0; return s % k; };
  const out = [];
  for (let i = 0; i < n; i++) {
    const b = bytes.slice();
    const bit = rnd(b.length * 8);
    b[bit >> 3] ^= 1 << (bit & 7);
    out.push([`flip bit ${bit}`, b]);
  }
  for (let i = 0; i < n / 8; i++) {
    const at = rnd(bytes.length);
    out.push([`cut at ${at}`, bytes.slice(0, at)]);
    const b = bytes.slice();
    b[at] = rnd(256);
    out.push([`byte ${at} = ${b[at]}`, b]);
  }
  for (let k = 1; k <= 3; k++) {
    const b = new Uint8Array(bytes.length + k);
    b.set(bytes);
    b.fill(rnd(256), bytes.length);
    out.push([`${k} bytes appended`, b]);
  }
  return out;
}

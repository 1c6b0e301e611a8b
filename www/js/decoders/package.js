// The Web3DCoding JSON package (spec/web3dcoding-seed.txt §3): parse and
// validate, with the defaults and URL rules of decoders/package.h.
//
//   parse(text, options)   -> package; throws PackageError ('BAD_JSON',
//                             'TOO_LARGE', 'INVALID') whose `problems` lists
//                             every problem as { path, message }, JSON paths
//                             like "object.shapes[2].transform"; an INVALID
//                             error also carries `package`, filled as far as
//                             the fields allow
//   validate(pkg, options) -> the list of problems of a package in memory
//   urlProblem(url)        -> null when a package may name url, else why not
//   resolve(dir, url)      -> "dir/url" (throws PackageError 'BAD_URL')
//
// A package is { name, shapes: [{ filename, transform (16 numbers,
// column-major), materials: [{ texture, diffuse, emissive, specular,
// ambient, shininess, transparency }], animation: null | { anmFilename,
// streams: [{ name, fileName }] } }] } (C's anm_filename / bba_streams /
// file_name in camelCase).  One difference from the C: JSON.parse keeps the
// last of duplicated keys, so "given N times" is not reported here.

const RESULTS = {
  OK: 'ok',
  BAD_JSON: 'not valid JSON',
  INVALID: "the package does not follow the seed's structure (§3)",
  TOO_LARGE: 'the package is larger than the limit',
  NO_MEMORY: 'out of memory',
  BAD_URL: 'the URL is not a plain relative file name',
  TOO_LONG: 'the path does not fit in the buffer',
};

export function strerror(code) {
  return RESULTS[code] ?? 'unknown result';
}

export class PackageError extends Error {
  constructor(code, problems = [], pkg = null) {
    const first = problems.length ? `: ${problems[0].path || '(document)'}: ${problems[0].message}` : '';
    super(`${strerror(code)}${first}${problems.length > 1 ? ` (and ${problems.length - 1} more)` : ''}`);
    this.name = 'PackageError';
    this.code = code;
    this.problems = problems;
    this.package = pkg;
  }
}

export const MAX_PROBLEMS = 32;
const DEFAULTS = { strict: false, maxBytes: 1 << 20, maxShapes: 256, maxMaterials: 256, maxStreams: 64 };

/** The seed's material defaults (VRML97 Material). */
export function materialDefault() {
  return { texture: null, diffuse: [0.8, 0.8, 0.8], emissive: [0, 0, 0], specular: [0, 0, 0], ambient: 0.2, shininess: 0.2, transparency: 0 };
}

const IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];

// Problems, one per path: a path with a problem at it or at an ancestor
// gets no second one (a missing object's fields are missing too).
class Report {
  constructor() {
    this.items = [];
    this.count = 0;
  }

  add(path, message) {
    const covers = (outer) => path.startsWith(outer) &&
      (path.length === outer.length || outer.length === 0 || path[outer.length] === '.' || path[outer.length] === '[');
    if (this.items.some((p) => covers(p.path))) return;
    if (this.items.length < MAX_PROBLEMS) this.items.push({ path, message });
    this.count++;
  }
}

const key = (at, k) => (at ? `${at}.${k}` : k);
const isObject = (v) => v !== null && typeof v === 'object' && !Array.isArray(v);
const isNumber = (v) => typeof v === 'number';
const has = (o, k) => Object.prototype.hasOwnProperty.call(o, k);

function readString(r, o, k, at, optional) {
  if (!has(o, k) || (optional && o[k] === null)) return null;
  if (typeof o[k] !== 'string') {
    r.add(key(at, k), 'expected a string');
    return null;
  }
  return o[k];
}

function readNumber(r, o, k, at, def) {
  if (!has(o, k)) return def;
  if (!isNumber(o[k])) {
    r.add(key(at, k), 'expected a number');
    return def;
  }
  return o[k];
}

// An array of exactly n numbers; the default unless all are numbers.
function readNumbers(r, o, k, at, def, n) {
  if (!has(o, k)) return def;
  const v = o[k], f = key(at, k);
  if (!Array.isArray(v) || v.length !== n) {
    r.add(f, `expected an array of ${n} numbers`);
    return def;
  }
  let ok = true;
  v.forEach((x, i) => { if (!isNumber(x)) { r.add(`${f}[${i}]`, 'expected a number'); ok = false; } });
  return ok ? v.slice() : def;
}

function readArray(r, o, k, at, max) {
  if (!has(o, k)) return null;
  const v = o[k], f = key(at, k);
  if (!Array.isArray(v)) {
    r.add(f, 'expected an array');
    return null;
  }
  if (v.length > max) {
    r.add(f, `${v.length} items, over the limit of ${max}`);
    return null;
  }
  return v;
}

function readMaterial(r, json, at) {
  const m = materialDefault();
  if (!isObject(json)) {
    r.add(at, 'expected an object');
    return m;
  }
  // Seed §2: one texture layer per mesh, so one URL, not a list.
  if (Array.isArray(json.texture))
    r.add(key(at, 'texture'), 'expected one texture URL (the seed allows one texture per material), got an array');
  m.texture = readString(r, json, 'texture', at, true);
  m.diffuse = readNumbers(r, json, 'diffuse', at, m.diffuse, 3);
  m.emissive = readNumbers(r, json, 'emissive', at, m.emissive, 3);
  m.specular = readNumbers(r, json, 'specular', at, m.specular, 3);
  m.ambient = readNumber(r, json, 'ambient', at, m.ambient);
  m.shininess = readNumber(r, json, 'shininess', at, m.shininess);
  m.transparency = readNumber(r, json, 'transparency', at, m.transparency);
  return m;
}

function readStream(r, json, at) {
  const s = { name: null, fileName: null };
  if (!isObject(json)) {
    r.add(at, 'expected an object');
    return s;
  }
  s.name = readString(r, json, 'name', at, false);
  s.fileName = readString(r, json, 'fileName', at, false);
  if (s.fileName === null && has(json, 'filename'))
    r.add(key(at, 'fileName'), 'missing (the seed spells it "fileName", not "filename")');
  return s;
}

function readAnimation(r, json, at, opt) {
  const a = { anmFilename: null, streams: [] };
  if (!isObject(json)) {
    r.add(at, 'expected an object');
    return a;
  }
  a.anmFilename = readString(r, json, 'anm_filename', at, false);
  const list = readArray(r, json, 'bba_streams', at, opt.maxStreams);
  if (!list && !has(json, 'bba_streams')) r.add(key(at, 'bba_streams'), 'missing (expected an array)');
  if (list) a.streams = list.map((s, i) => readStream(r, s, `${at}.bba_streams[${i}]`));
  return a;
}

function readShape(r, json, at, opt) {
  const s = { filename: null, transform: IDENTITY.slice(), materials: [], animation: null };
  if (!isObject(json)) {
    r.add(at, 'expected an object');
    return s;
  }
  s.filename = readString(r, json, 'filename', at, false);
  if (!has(json, 'transform')) r.add(key(at, 'transform'), 'missing (expected an array of 16 numbers)');
  s.transform = readNumbers(r, json, 'transform', at, s.transform, 16);
  const list = readArray(r, json, 'materials', at, opt.maxMaterials);
  if (list) s.materials = list.map((m, i) => readMaterial(r, m, `${at}.materials[${i}]`));
  if (has(json, 'animation') && json.animation !== null) s.animation = readAnimation(r, json.animation, key(at, 'animation'), opt);
  return s;
}

function readRoot(r, root, opt) {
  const pkg = { name: null, shapes: [] };
  if (!isObject(root)) {
    r.add('', 'expected an object');
    return pkg;
  }
  if (!has(root, 'object')) {
    r.add('object', 'missing (expected an object)');
    return pkg;
  }
  const obj = root.object;
  if (!isObject(obj)) {
    r.add('object', 'expected an object');
    return pkg;
  }
  pkg.name = readString(r, obj, 'name', 'object', false);
  const list = readArray(r, obj, 'shapes', 'object', opt.maxShapes);
  if (list) pkg.shapes = list.map((s, i) => readShape(r, s, `object.shapes[${i}]`, opt));
  return pkg;
}

// "line L, column C" of an offset, for JSON syntax errors.
function lineColumn(text, offset) {
  let line = 1, column = 1;
  for (let i = 0; i < offset && i < text.length; i++) {
    if (text[i] === '\n') { line++; column = 1; } else column++;
  }
  return `line ${line}, column ${column}`;
}

/** Parses and validates a package (a string or UTF-8 bytes). */
export function parse(input, options = {}) {
  const opt = { ...DEFAULTS, ...options };
  const bytes = typeof input === 'string' ? new TextEncoder().encode(input).length : input.byteLength;
  if (bytes > opt.maxBytes) throw new PackageError('TOO_LARGE', [{ path: '', message: `${bytes} bytes, over the limit of ${opt.maxBytes}` }]);
  const text = typeof input === 'string' ? input : new TextDecoder().decode(input);
  let root;
  try {
    root = JSON.parse(text);
  } catch (e) {
    const at = /position (\d+)/.exec(e.message);
    const where = at ? ` at ${lineColumn(text, Number(at[1]))}` : '';
    throw new PackageError('BAD_JSON', [{ path: '', message: `JSON syntax error${where}` }]);
  }
  const r = new Report();
  const pkg = readRoot(r, root, opt);
  check(pkg, opt, r);
  if (r.count) throw new PackageError('INVALID', r.items, pkg);
  return pkg;
}

/** Null when url may be named by a package, else why not ("the URL ..."). */
export function urlProblem(url) {
  if (typeof url !== 'string' || url === '') return 'is empty';
  if (url[0] === '/') return 'is absolute (URLs are relative to the package)';
  for (const ch of url) {
    const c = ch.codePointAt(0);
    if (c < 0x20 || c === 0x7f) return 'has a control character';
    if (ch === ':') return 'has a \':\' (a scheme or a drive; URLs are relative to the package)';
    if (ch === '\\') return "has a backslash (the separator is '/')";
    if (ch === '%' || ch === '?' || ch === '#') return "has a '%', '?' or '#' (the URL must be the file name itself)";
  }
  for (const seg of url.split('/')) {
    if (seg === '') return 'has an empty segment';
    if (seg === '.') return "has a '.' segment";
    if (seg === '..') return "has a '..' segment (it would leave the package folder)";
  }
  return null;
}

/** "dir/url" (just url for an empty dir); throws PackageError BAD_URL. */
export function resolve(dir, url) {
  const why = urlProblem(url);
  if (why) throw new PackageError('BAD_URL', [{ path: '', message: `the URL ${why}` }]);
  if (!dir) return url;
  return dir.endsWith('/') ? dir + url : `${dir}/${url}`;
}

function checkUrl(r, at, k, url) {
  const why = url === null || url === undefined ? null : urlProblem(url);
  if (url === null || url === undefined) r.add(key(at, k), 'missing (expected a string)');
  else if (why) r.add(key(at, k), `the URL ${why}`);
}

// VRML97 §6.27: colours and intensities are in 0..1.
function checkUnit(r, at, k, v) {
  const values = Array.isArray(v) ? v : [v];
  values.forEach((x, i) => {
    if (!(x >= 0 && x <= 1)) r.add(Array.isArray(v) ? `${key(at, k)}[${i}]` : key(at, k), `expected a number in 0..1, got ${x}`);
  });
}

function check(pkg, opt, r) {
  if (pkg.name === null) r.add('object.name', 'missing (expected a string)');
  if (pkg.shapes.length === 0) r.add('object.shapes', 'expected at least one shape');
  let animated = -1;
  pkg.shapes.forEach((s, i) => {
    const at = `object.shapes[${i}]`;
    checkUrl(r, at, 'filename', s.filename);
    s.transform.forEach((x, k) => { if (!Number.isFinite(x)) r.add(`${at}.transform[${k}]`, 'expected a finite number'); });
    if (s.materials.length === 0) r.add(`${at}.materials`, 'expected at least one material');
    s.materials.forEach((m, k) => {
      const mat = `${at}.materials[${k}]`;
      if (m.texture !== null) checkUrl(r, mat, 'texture', m.texture);
      for (const f of ['diffuse', 'emissive', 'specular', 'ambient', 'shininess', 'transparency']) checkUnit(r, mat, f, m[f]);
    });
    if (!s.animation) return;
    const a = `${at}.animation`;
    // Seed §2: "Only one bone-based animated mesh per file is supported."
    if (animated >= 0) r.add(a, `a second animated shape: a package has one bone-animated mesh (object.shapes[${animated}] is the first)`);
    else animated = i;
    checkUrl(r, a, 'anm_filename', s.animation.anmFilename);
    s.animation.streams.forEach((st, k) => {
      const e = `${a}.bba_streams[${k}]`;
      if (st.name === null) r.add(`${e}.name`, 'missing (expected a string)');
      checkUrl(r, e, 'fileName', st.fileName);
    });
    // Seed §2: "Only one animation stream per file is supported."
    if (opt.strict && s.animation.streams.length > 1)
      r.add(`${a}.bba_streams`, `${s.animation.streams.length} streams: a strict package has one animation stream`);
  });
}

/** The problems ({ path, message }) of a package built in memory. */
export function validate(pkg, options = {}) {
  const r = new Report();
  check(pkg, { ...DEFAULTS, ...options }, r);
  return r.items;
}

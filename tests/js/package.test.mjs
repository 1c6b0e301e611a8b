// The JSON package: the seed's example, defaults, every problem with its
// JSON path, the URL rules of decoders/package.h, limits.  (Packages that
// `w3dc pack` writes are parsed in pipeline.test.mjs.)
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { materialDefault, PackageError, parse, resolve, urlProblem, validate } from '../../www/js/decoders/package.js';
import { throwsCode } from './common.mjs';

// Figure 2 of the seed (§3), as JSON.
const RABBIT = {
  object: {
    name: 'rabbit',
    shapes: [{
      filename: 'rabbit_0.s3d',
      transform: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
      materials: [{ texture: 'rabbit_0_0.jpg' }],
      animation: { anm_filename: 'rabbit_0.anm', bba_streams: [{ name: 'rabbit_0_0.bba', fileName: 'rabbit_0_0.bba' }] },
    }],
  },
};
const text = (o) => JSON.stringify(o, null, 2);
const edit = (f) => { const o = structuredClone(RABBIT); f(o); return text(o); };
const problems = (t, opt) => {
  const e = throwsCode(assert, () => parse(t, opt), 'parse');
  assert.ok(e instanceof PackageError);
  return [e.code, e.problems.map((p) => `${p.path}: ${p.message}`)];
};

test('package: the seed example, with the material defaults', () => {
  const pkg = parse(text(RABBIT));
  assert.equal(pkg.name, 'rabbit');
  const s = pkg.shapes[0];
  assert.equal(s.filename, 'rabbit_0.s3d');
  assert.deepEqual(s.materials[0], { ...materialDefault(), texture: 'rabbit_0_0.jpg' });
  assert.deepEqual(s.animation, { anmFilename: 'rabbit_0.anm', streams: [{ name: 'rabbit_0_0.bba', fileName: 'rabbit_0_0.bba' }] });
  assert.deepEqual(parse(new TextEncoder().encode(text(RABBIT))), pkg);
  assert.deepEqual(materialDefault(), { texture: null, diffuse: [0.8, 0.8, 0.8], emissive: [0, 0, 0], specular: [0, 0, 0], ambient: 0.2, shininess: 0.2, transparency: 0 });
  // Several clips are allowed unless strict.
  const two = edit((o) => o.object.shapes[0].animation.bba_streams.push({ name: 'b', fileName: 'b.bba' }));
  assert.equal(parse(two).shapes[0].animation.streams.length, 2);
  assert.deepEqual(problems(two, { strict: true }), ['INVALID', ['object.shapes[0].animation.bba_streams: 2 streams: a strict package has one animation stream']]);
});

test('package: every problem, each with its JSON path', () => {
  const [code, list] = problems(edit((o) => {
    const s = o.object.shapes[0];
    delete o.object.name;
    s.transform = [1, 2, 3];
    s.materials[0].diffuse = [0.5, 2, 0.5];
    s.materials[0].texture = ['a.jpg', 'b.jpg'];
    s.animation.bba_streams[0] = { name: 'x', filename: 'x.bba' };
    o.object.shapes.push({ filename: '../up.s3d', transform: RABBIT.object.shapes[0].transform, materials: [] });
  }));
  assert.equal(code, 'INVALID');
  assert.deepEqual(list.sort(), [
    'object.name: missing (expected a string)',
    'object.shapes[0].animation.bba_streams[0].fileName: missing (the seed spells it "fileName", not "filename")',
    'object.shapes[0].materials[0].diffuse[1]: expected a number in 0..1, got 2',
    'object.shapes[0].materials[0].texture: expected one texture URL (the seed allows one texture per material), got an array',
    'object.shapes[0].transform: expected an array of 16 numbers',
    "object.shapes[1].filename: the URL has a '..' segment (it would leave the package folder)",
    'object.shapes[1].materials: expected at least one material',
  ].sort());
  const e = throwsCode(assert, () => parse(edit((o) => { o.object.shapes[0].filename = 'x:y'; })), 'url');
  assert.equal(e.package.shapes[0].filename, 'x:y');   // filled as far as the fields allow
  assert.deepEqual(problems(edit((o) => { o.object.shapes.push(structuredClone(o.object.shapes[0])); }))[1],
    ['object.shapes[1].animation: a second animated shape: a package has one bone-animated mesh (object.shapes[0] is the first)']);
  assert.deepEqual(problems('{"object": 3}')[1], ['object: expected an object']);
  assert.deepEqual(problems('[]')[1], [': expected an object']);
  assert.deepEqual(problems('{}')[1], ['object: missing (expected an object)']);
  assert.deepEqual(problems(edit((o) => { o.object.shapes = []; }))[1], ['object.shapes: expected at least one shape']);
});

test('package: JSON syntax and size limits', () => {
  const [code, list] = problems('{"object":\n  {"name": }}');
  assert.equal(code, 'BAD_JSON');
  assert.match(list[0], /^: JSON syntax error/);
  assert.equal(problems(text(RABBIT), { maxBytes: 100 })[0], 'TOO_LARGE');
  const many = edit((o) => { o.object.shapes = Array(300).fill(o.object.shapes[0]); });
  assert.deepEqual(problems(many)[1], ['object.shapes: 300 items, over the limit of 256']);
});

test('package: URL rules', () => {
  for (const ok of ['a.s3d', 'dir/a.s3d', 'a b.jpg', 'ü.png', 'a..b.s3d', '.hidden'])
    assert.equal(urlProblem(ok), null, ok);
  const refused = {
    '': 'is empty', '/etc/passwd': 'is absolute', 'http://x/a.s3d': "has a ':'", 'C:a': "has a ':'",
    'a\\b': 'has a backslash', 'a%2e': "has a '%'", 'a?x': "has a '%', '?' or '#'", 'a#x': "has a '%', '?' or '#'",
    '../a': "has a '..' segment", 'a/../b': "has a '..' segment", './a': "has a '.' segment", 'a//b': 'has an empty segment',
    'a/': 'has an empty segment', 'a\nb': 'has a control character', 'a\x7fb': 'has a control character',
  };
  for (const [url, why] of Object.entries(refused)) assert.ok(urlProblem(url)?.startsWith(why), `${JSON.stringify(url)}: ${urlProblem(url)}`);
  assert.equal(resolve('objects/rabbit', 'rabbit_0.s3d'), 'objects/rabbit/rabbit_0.s3d');
  assert.equal(resolve('objects/rabbit/', 'a.jpg'), 'objects/rabbit/a.jpg');
  assert.equal(resolve('', 'a.jpg'), 'a.jpg');
  assert.equal(throwsCode(assert, () => resolve('d', '../a'), 'resolve').code, 'BAD_URL');
  assert.deepEqual(validate(JSON.parse(text({ name: 'x', shapes: [] }))), [{ path: 'object.shapes', message: 'expected at least one shape' }]);
});

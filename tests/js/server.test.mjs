// The three decoders agree on every package there is: for each model of
// ../shared/content that `w3dc pack` accepts and each demo package of
// `make content` (tools/content.sh: the Debian and npm sources), the
// viewer's decode of the raw streams (JS decoders) and its read of the
// server's decoded containers (C decoders on the server, W3DV/W3DS/W3DA)
// give the same arrays, bit for bit: every shape, the skeleton, every clip
// of bba_streams.  One test per package, one subtest per shape.
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, readdirSync, readFileSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { availableParallelism, tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { after, before, test } from 'node:test';

import { NO_SHARED, root, sameBits, shared, sharedPath, w3dc } from './common.mjs';
import { decodeShape } from '../../www/js/decode.js';
import { parse as parsePackage } from '../../www/js/decoders/package.js';

// The model files of ../shared/content (the formats of tests/pack/run.sh).
const MODEL_FILE = /\.(glb|gltf|fbx|dae|obj|x|b3d|ply|ply\.gz)$/i;
// The models `w3dc pack` refuses, and why.  Any other refusal fails.
const REFUSED = [
    [/^minetest_character\/character\.b3d$/, 'assimp 5.2 rejects its animation, ../shared/content/README.md'],
];

const server = w3dc && join(dirname(w3dc), 'w3dc-server');
const noBinaries = !w3dc || !existsSync(server) ? 'w3dc or w3dc-server not built ($W3DC_BIN)' : false;
const work = noBinaries ? null : mkdtempSync(join(tmpdir(), 'w3dc-js-server-'));
const content = work && join(work, 'content');

// Runs a command; {status, stdout, stderr}.
function run(cmd, args, env) {
    return new Promise((resolve) => {
        const p = spawn(cmd, args, { cwd: root, env: { ...process.env, ...env } });
        let stdout = '', stderr = '';
        p.stdout.on('data', (d) => { stdout += d; });
        p.stderr.on('data', (d) => { stderr += d; });
        p.on('close', (status) => resolve({ status, stdout, stderr }));
    });
}

// Runs jobs (async functions) at most `width` at a time; their results in order.
async function pool(jobs, width) {
    const out = new Array(jobs.length);
    let next = 0;
    const lane = async () => { while (next < jobs.length) { const i = next++; out[i] = await jobs[i](); } };
    await Promise.all(Array.from({ length: width }, lane));
    return out;
}

// A server id from a model path: '/' and '.' made '_' (tests/pack/run.sh's ids).
const modelId = (rel) => rel.replace(MODEL_FILE, '').replace(/[/.]/g, '_');

// [{ name, id, skip, packError }]: a package to compare, a model skipped
// with its reason, or one that failed to pack.
async function prepare() {
    if (noBinaries) return [{ name: 'packages', skip: noBinaries }];
    const cases = [];
    const jobs = [];
    if (shared) {
        const dir = sharedPath('content');
        const models = readdirSync(dir, { recursive: true }).map(String).filter((f) => MODEL_FILE.test(f)).sort();
        for (const rel of models) {
            const c = { name: `shared ${rel}`, id: modelId(rel) };
            cases.push(c);
            jobs.push(async () => {
                const r = await run(w3dc, ['pack', join(dir, rel), '-o', join(content, c.id), '--name', c.id]);
                if (r.status === 0) return;
                const why = r.stderr.trim().split('\n').filter((l) => !l.includes('warning')).pop() || `exit ${r.status}`;
                const known = REFUSED.find(([re]) => re.test(rel));
                if (known && r.status === 1) c.skip = `w3dc pack refuses it, as expected (${known[1]}): ${why}`;
                else c.packError = `w3dc pack exit ${r.status}: ${why}`;
            });
        }
    } else {
        cases.push({ name: 'shared content', skip: `${NO_SHARED}: its models are not compared` });
    }
    // tools/content.sh without ../shared packs only the Debian/npm demo
    // sources (downloaded once into build/content-src/).
    const demo = [];
    jobs.push(async () => {
        const r = await run(join(root, 'tools', 'content.sh'), [content], { W3DC_SHARED: join(work, 'no-shared') });
        for (const line of r.stdout.split('\n')) {
            let m;
            if ((m = /^content: ([\w.-]+): packed from /.exec(line))) demo.push({ name: `demo ${m[1]}`, id: m[1] });
            else if ((m = /^content: ([\w.-]+): FAILED: (.*)$/.exec(line))) demo.push({ name: `demo ${m[1]}`, packError: m[2] });
            else if (/: skipped$/.test(line)) demo.push({ name: `demo source: ${line.replace(/^content: /, '')}`, skip: 'tools/content.sh could not get it' });
        }
        if (!demo.length) demo.push({ name: 'demo content', packError: `tools/content.sh made nothing (exit ${r.status}): ${r.stdout}${r.stderr}` });
    });
    await pool(jobs, Math.max(2, availableParallelism()));
    return [...cases, ...demo];
}

const cases = await prepare();

let child, base;

function freePort() {
    return new Promise((resolve, reject) => {
        const s = createServer();
        s.listen(0, '127.0.0.1', () => {
            const { port } = s.address();
            s.close(() => resolve(port));
        });
        s.on('error', reject);
    });
}

before(async () => {
    if (!cases.some((c) => c.id)) return;
    const port = await freePort();
    base = `http://127.0.0.1:${port}`;
    // Its own decode cache: the decoded forms come from this build's C decoders.
    child = spawn(server, ['--listen', `127.0.0.1:${port}`, '--content', content, '--cache', join(work, 'cache'),
                           '--log-level', 'error', '--config', join(root, 'config', 'w3dc.json')],
                  { cwd: root, stdio: ['ignore', 'ignore', 'pipe'] });
    let stderr = '', exited = null;
    child.stderr.on('data', (d) => { stderr += d; });
    child.on('exit', (code, signal) => { exited = signal || `exit ${code}`; });
    for (let i = 0; i < 100 && !exited; i++) {
        try {
            if ((await fetch(`${base}/healthz`)).ok) return;
        } catch { /* not listening yet */ }
        await new Promise(r => setTimeout(r, 100));
    }
    throw new Error(`w3dc-server ${exited ? `stopped (${exited})` : 'did not answer /healthz'}: ${stderr.trim()}`);
});

after(() => {
    if (child) child.kill('SIGTERM');
    if (work) rmSync(work, { recursive: true, force: true });
});

async function bytes(url) {
    const r = await fetch(base + url);
    assert.equal(r.status, 200, `${url}: ${r.status}`);
    return (await r.arrayBuffer());
}

// A decodeShape job for one shape of a manifest.
async function job(shape) {
    const res = async (r, what) => r && { format: r.format, name: r.name, buffer: await bytes(r.url), what };
    return {
        mesh: await res(shape.mesh, 'mesh'),
        skeleton: await res(shape.skeleton, 'skeleton'),
        clips: await Promise.all((shape.clips || []).map(c => res(c, 'clip'))),
        materials: shape.materials.length,
    };
}

async function manifest(id, decoders) {
    const r = await fetch(`${base}/api/objects/${id}/manifest?decoders=${decoders}&webgl=2&cores=8&memory=8`);
    assert.equal(r.status, 200, `manifest of ${id}: ${r.status} ${await r.clone().text()}`);
    return r.json();
}

// The JS path (a) against the server path (b) for one shape of the package.
function compareShape(a, b, shape, w) {
    assert.equal(a.mesh.vertexCount, b.mesh.vertexCount, `${w}: vertices`);
    for (const k of ['positions', 'normals', 'uvs', 'weights', 'indices'])
        sameBits(assert, a.mesh[k], b.mesh[k], `${w} ${k}`);
    // Joints: u16 from the JS Table 1 reading, u8 in W3DV when they fit.
    if (a.mesh.joints || b.mesh.joints)
        sameBits(assert, a.mesh.joints && Uint16Array.from(a.mesh.joints), b.mesh.joints && Uint16Array.from(b.mesh.joints), `${w} joints`);
    assert.deepEqual(a.mesh.submeshes, b.mesh.submeshes, `${w} sub-meshes`);
    assert.equal(!!a.skeleton, !!shape.animation, `${w}: a skeleton on the JS path iff the package animates the shape`);
    assert.equal(!!a.skeleton, !!b.skeleton, `${w}: skeleton on one path only`);
    if (a.skeleton) {
        assert.equal(a.skeleton.boneCount, b.skeleton.boneCount, `${w} bones`);
        sameBits(assert, Int32Array.from(a.skeleton.parents), Int32Array.from(b.skeleton.parents), `${w} skeleton parents`);
        sameBits(assert, a.skeleton.bindLocal, b.skeleton.bindLocal, `${w} skeleton bind-pose local matrices`);
        sameBits(assert, a.skeleton.inverseBind, b.skeleton.inverseBind, `${w} skeleton inverse bind matrices`);
    }
    const streams = shape.animation ? shape.animation.streams : [];
    assert.equal(a.clips.length, streams.length, `${w}: JS clips vs the package's bba_streams`);
    assert.equal(b.clips.length, streams.length, `${w}: server clips vs the package's bba_streams`);
    for (let k = 0; k < a.clips.length; k++) {
        const c = `${w} clip ${k} "${streams[k].name}"`;
        for (const f of ['frameCount', 'boneCount', 'fpsNum', 'fpsDen'])
            assert.equal(a.clips[k][f], b.clips[k][f], `${c} ${f}`);
        sameBits(assert, a.clips[k].locals, b.clips[k].locals, `${c} local matrices`);
    }
}

for (const c of cases) {
    const opt = { skip: c.skip || false };
    test(`${c.name}: JS decode of the raw streams equals the server's decoded containers`, opt, async (t) => {
        assert.ok(!c.packError, c.packError);
        const pkg = parsePackage(readFileSync(join(content, c.id, `${c.id}.json`)));
        const client = await manifest(c.id, 'sc3dmc,anm,bba');
        const server_ = await manifest(c.id, '');
        assert.equal(client.decode, 'client', `${c.id}: client manifest: ${client.reason || ''}`);
        assert.equal(server_.decode, 'server', `${c.id}: server manifest: ${server_.reason || ''}`);
        assert.equal(client.shapes.length, pkg.shapes.length, `${c.id}: client manifest shapes`);
        assert.equal(server_.shapes.length, pkg.shapes.length, `${c.id}: server manifest shapes`);
        for (let i = 0; i < pkg.shapes.length; i++) {
            const shape = pkg.shapes[i];
            const clips = shape.animation ? shape.animation.streams.length : 0;
            await t.test(`${c.name} shape ${i} (${shape.filename}${shape.animation ? `, skeleton, ${clips} clips` : ''})`, async () => {
                // Raw streams on one side, the C decoders' containers on the other.
                const formats = (m) => [m.mesh.format, m.skeleton ? m.skeleton.format : null, ...(m.clips || []).map((r) => r.format)];
                assert.deepEqual(formats(client.shapes[i]), ['sc3dmc', shape.animation ? 'anm' : null, ...Array(clips).fill('bba')]);
                assert.deepEqual(formats(server_.shapes[i]), ['w3dv', shape.animation ? 'w3ds' : null, ...Array(clips).fill('w3da')]);
                const a = await decodeShape(await job(client.shapes[i]));
                const b = await decodeShape(await job(server_.shapes[i]));
                compareShape(a, b, shape, `${c.id} shape ${i}`);
            });
        }
    });
}

// A mismatch must be actionable: what, where, both values.
test('a mismatch names the array, the first differing index and both values', () => {
    const js = new Float32Array([1, 2, 3, 4]), srv = Float32Array.from(js);
    srv[2] = Math.fround(3.0000002);
    assert.throws(() => sameBits(assert, js, srv, 'p shape 0 positions'),
                  { message: 'p shape 0 positions: 1 of 4 elements differ; first at index 2: JS 3 (0x40400000), server 3.000000238418579 (0x40400001)' });
    assert.throws(() => sameBits(assert, new Uint16Array([7, 8]), new Uint16Array([7]), 'indices'),
                  { message: 'indices: 0 of 1 elements differ, lengths 2 vs 1; first at index 1: JS 8, server (none: past the end)' });
    assert.throws(() => sameBits(assert, new Float32Array([-0]), new Float32Array([0]), 'z'), /first at index 0: JS 0 \(0x80000000\), server 0 \(0x00000000\)/);
    sameBits(assert, Float32Array.from(js), js, 'same');
});

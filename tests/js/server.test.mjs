// The three decoders agree: for packages made by `w3dc pack` from
// ../shared/content, the viewer's decode of the raw streams (JS decoders),
// the viewer's read of the server's decoded containers (C decoders on the
// server, W3DV/W3DS/W3DA) give the same arrays, bit for bit.
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { after, before, test } from 'node:test';

import { NO_SHARED, root, shared, sharedPath, w3dc } from './common.mjs';
import { decodeShape } from '../../www/js/decode.js';

// [id, source, clips of its animated shape]
const MODELS = [
    ['CesiumMan', 'CesiumMan/glTF-Binary/CesiumMan.glb', 1],
    ['Fox', 'Fox/glTF-Binary/Fox.glb', 3],
    ['CesiumMilkTruck', 'static/CesiumMilkTruck/CesiumMilkTruck.gltf', 0],
    ['teapot', 'static/utah_teapot/teapot.obj', 0],
];

const server = w3dc && join(dirname(w3dc), 'w3dc-server');
const skip = !shared ? NO_SHARED : !w3dc || !existsSync(server) ? 'w3dc or w3dc-server not built' : false;

let work, child, base;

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
    if (skip) return;
    work = mkdtempSync(join(tmpdir(), 'w3dc-js-server-'));
    for (const [id, source] of MODELS) {
        const r = spawnSync(w3dc, ['pack', sharedPath('content', source), '-o', join(work, 'content', id),
                                   '--name', id], { encoding: 'utf8' });
        assert.equal(r.status, 0, `w3dc pack ${source}: ${r.stderr}`);
    }
    const port = await freePort();
    base = `http://127.0.0.1:${port}`;
    child = spawn(server, ['--listen', `127.0.0.1:${port}`, '--content', join(work, 'content'),
                           '--log-level', 'error', '--config', join(root, 'config', 'w3dc.json')],
                  { cwd: root, stdio: ['ignore', 'ignore', 'inherit'] });
    for (let i = 0; i < 100; i++) {
        try {
            if ((await fetch(`${base}/healthz`)).ok) return;
        } catch { /* not listening yet */ }
        await new Promise(r => setTimeout(r, 100));
    }
    throw new Error('w3dc-server did not answer /healthz');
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
    assert.equal(r.status, 200);
    return r.json();
}

function sameArray(a, b, what) {
    if (a === null || b === null) return assert.equal(a, b, `${what}: present on one path only`);
    assert.equal(a.constructor.name, b.constructor.name, `${what}: element type`);
    assert.equal(a.length, b.length, `${what}: length`);
    assert.deepEqual(Buffer.from(a.buffer, a.byteOffset, a.byteLength),
                     Buffer.from(b.buffer, b.byteOffset, b.byteLength), `${what}: bytes`);
}

for (const [id, , nclips] of MODELS) {
    test(`${id}: JS decode of the raw streams equals the server's decoded containers`, { skip }, async () => {
        const client = await manifest(id, 'sc3dmc,anm,bba');
        const server_ = await manifest(id, '');
        assert.equal(client.decode, 'client');
        assert.equal(server_.decode, 'server');
        assert.equal(client.shapes.length, server_.shapes.length);
        let clips = 0;
        for (let i = 0; i < client.shapes.length; i++) {
            assert.equal(server_.shapes[i].mesh.format, 'w3dv');
            const a = await decodeShape(await job(client.shapes[i]));
            const b = await decodeShape(await job(server_.shapes[i]));
            const w = `${id} shape ${i}`;
            assert.equal(a.mesh.vertexCount, b.mesh.vertexCount, `${w}: vertices`);
            for (const k of ['positions', 'normals', 'uvs', 'weights', 'indices'])
                sameArray(a.mesh[k], b.mesh[k], `${w} ${k}`);
            // Joints: u16 from the JS Table 1 reading, u8 in W3DV when they fit.
            if (a.mesh.joints) assert.deepEqual(Array.from(a.mesh.joints), Array.from(b.mesh.joints), `${w} joints`);
            assert.deepEqual(a.mesh.submeshes, b.mesh.submeshes, `${w} sub-meshes`);
            assert.equal(!!a.skeleton, !!b.skeleton, `${w}: skeleton on one path only`);
            if (a.skeleton) {
                sameArray(Int32Array.from(a.skeleton.parents), Int32Array.from(b.skeleton.parents), `${w} parents`);
                sameArray(a.skeleton.inverseBind, b.skeleton.inverseBind, `${w} inverse bind`);
            }
            assert.equal(a.clips.length, b.clips.length, `${w}: clips`);
            clips += a.clips.length;
            for (let k = 0; k < a.clips.length; k++) {
                assert.equal(a.clips[k].frameCount, b.clips[k].frameCount, `${w} clip ${k} frames`);
                sameArray(a.clips[k].locals, b.clips[k].locals, `${w} clip ${k} local matrices`);
            }
        }
        assert.equal(clips, nclips, `${id}: clips compared`);
    });
}

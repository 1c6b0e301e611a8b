// Decoding of one shape's resources into the viewer's representation
// (scene.js, skin.js), for both paths: raw streams (sc3dmc/anm/bba) through
// the JS decoders of ./decoders/, or the server's decoded containers
// (w3dv/w3ds/w3da, docs/VBUF.md) through ./decoders/vbuf.js.  Runs in the
// decode Worker, or on the page when there is no Worker.
//
// The decoders are imported on demand, so a decoder that fails to load (an
// old browser, a missing file) only removes that decoder from the client's
// profile instead of breaking the page.

const MODULES = ['sc3dmc', 'anm', 'bba', 'pose', 'vbuf'];
// Which modules a profile decoder name needs.
const NEEDS = { sc3dmc: ['sc3dmc', 'vbuf'], anm: ['anm', 'pose'], bba: ['bba', 'pose', 'anm'] };

const modules = {};

async function need(name) {
    if (!modules[name]) modules[name] = await import(`./decoders/${name}.js`);
    return modules[name];
}

// Imports every decoder module; returns the profile's decoder names that
// work here, and why the others do not.
export async function loadDecoders() {
    const failures = {};
    await Promise.all(MODULES.map(async name => {
        try {
            await need(name);
        } catch (e) {
            failures[name] = e.message || String(e);
        }
    }));
    const decoders = Object.keys(NEEDS).filter(d => NEEDS[d].every(m => modules[m]));
    return { decoders, failures };
}

class DecodeError extends Error {
    constructor(what, err) {
        super(err && err.message || String(err));
        this.what = what;
    }
}

// W3DV (as read by vbuf.js) -> the viewer's mesh.
function meshFromContainer(v) {
    return {
        vertexCount: v.vertexCount,
        positions: v.positions,
        normals: v.normals || null,
        uvs: v.texcoords || null,
        joints: v.joints || null,
        weights: v.weights || null,
        indices: v.indices,
        submeshes: v.submeshes.map(s => ({ material: s.material, first: s.firstIndex, count: s.indexCount })),
    };
}

async function decodeMesh(r, nbones, nmaterials) {
    const vbuf = await need('vbuf');
    if (r.format === 'w3dv') return meshFromContainer(vbuf.readMesh(new Uint8Array(r.buffer)));
    if (r.format !== 'sc3dmc') throw new Error(`unknown mesh format "${r.format}"`);
    const sc3dmc = await need('sc3dmc');
    const decoded = sc3dmc.decode(new Uint8Array(r.buffer));
    // The same Table 1 reading and sub-mesh grouping as the server's W3DV.
    return meshFromContainer(vbuf.readMesh(vbuf.fromSc3dmc(decoded, nbones, nmaterials)));
}

async function decodeSkeleton(r) {
    const vbuf = await need('vbuf');
    if (r.format === 'w3ds') {
        const s = vbuf.readSkeleton(new Uint8Array(r.buffer));
        return { boneCount: s.boneCount, parents: s.parents, bindLocal: s.bindLocal, inverseBind: s.inverseBind };
    }
    if (r.format !== 'anm') throw new Error(`unknown skeleton format "${r.format}"`);
    const anm = await need('anm');
    const parsed = anm.parse(new Uint8Array(r.buffer));
    const { parents } = anm.hierarchy(parsed);
    const bind = anm.bind(parsed);
    return { boneCount: parsed.bones.length, parents: Int32Array.from(parents),
             bindLocal: bind.local, inverseBind: bind.inverseBind, anm: parsed };
}

async function decodeClip(r, skeleton) {
    const vbuf = await need('vbuf');
    let a;
    if (r.format === 'w3da') {
        a = vbuf.readAnimation(new Uint8Array(r.buffer));
    } else if (r.format === 'bba') {
        const pose = await need('pose');
        a = pose.sampleClip(new Uint8Array(r.buffer), skeleton.anm);
    } else {
        throw new Error(`unknown animation format "${r.format}"`);
    }
    if (a.boneCount !== skeleton.boneCount)
        throw new Error(`the clip animates ${a.boneCount} bones, the skeleton has ${skeleton.boneCount}`);
    if (!a.frameCount) throw new Error('the clip has no frames');
    return { name: r.name, frameCount: a.frameCount, boneCount: a.boneCount, fpsNum: a.fpsNum, fpsDen: a.fpsDen,
             locals: a.local };
}

// job: { mesh, skeleton | null, clips: [] }, each { format, name, buffer,
// what }.  Returns { mesh, skeleton, clips }; throws an Error with `what`.
export async function decodeShape(job) {
    const step = async (what, f) => {
        try {
            return await f();
        } catch (e) {
            throw new DecodeError(what, e);
        }
    };
    const skeleton = job.skeleton ? await step(job.skeleton.what, () => decodeSkeleton(job.skeleton)) : null;
    const mesh = await step(job.mesh.what, () => decodeMesh(job.mesh, skeleton ? skeleton.boneCount : 0, 0));
    const clips = [];
    if (skeleton)
        for (const c of job.clips) clips.push(await step(c.what, () => decodeClip(c, skeleton)));
    if (skeleton) delete skeleton.anm;  // parser state stays in the Worker
    return { mesh, skeleton, clips };
}

// The ArrayBuffers of a decodeShape result, to transfer rather than copy.
export function transferables(result) {
    const seen = new Set();
    const add = a => { if (a && a.buffer instanceof ArrayBuffer) seen.add(a.buffer); };
    const m = result.mesh;
    [m.positions, m.normals, m.uvs, m.joints, m.weights, m.indices].forEach(add);
    if (result.skeleton) [result.skeleton.parents, result.skeleton.bindLocal, result.skeleton.inverseBind].forEach(add);
    for (const c of result.clips) add(c.locals);
    return [...seen];
}

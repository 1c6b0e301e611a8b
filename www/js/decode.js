// Decoding of one shape's resources into the viewer's representation
// (scene.js, skin.js), for both paths: raw streams (sc3dmc/anm/bba) through
// the JS decoders of ./decoders/, or the server's decoded containers
// (w3dv/w3ds/w3da, docs/VBUF.md) through ./decoders/vbuf.js.  Runs in the
// decode Worker, or on the page when there is no Worker.
//
// The decoders are the C ones compiled to WebAssembly (./decoders/wasm.js)
// where the page may compile them, else the JS decoders, which mirror them
// result for result.  They are imported on demand, so a decoder that fails
// to load (an old browser, a missing file, a CSP without
// 'wasm-unsafe-eval') only removes that engine or decoder from the client's
// profile instead of breaking the page.

// The decoders, from the JS modules or the WebAssembly build, and the
// modules both engines use.
const CODECS = ['sc3dmc', 'anm', 'bba'];
const SHARED = ['pose', 'vbuf'];
// Which modules a profile decoder name needs.
const NEEDS = { sc3dmc: ['sc3dmc'], anm: ['anm', 'pose'], bba: ['bba', 'pose'] };

const modules = {};

async function need(name) {
    if (!modules[name]) modules[name] = await import(`./decoders/${name}.js`);
    return modules[name];
}

// Imports the decoders, the WebAssembly ones unless engine is 'js', and the
// modules both use; returns the profile's decoder names that work here,
// the engine that runs them ('wasm' or 'js'), and why the others do not.
// What is needed is asked for at once (in a Worker that starts cold, each
// import waited for is a round trip more before the first decode); the JS
// decoders only where the WebAssembly ones did not load, so the WebAssembly
// path does not fetch and compile sc3dmc.js (pose.js imports anm.js and
// bba.js for itself).
export async function loadDecoders(engine = 'wasm') {
    const failures = {}, missing = {};
    const load = names => Promise.all(names.map(async name => {
        try {
            await need(name);
        } catch (e) {
            missing[name] = e.message || String(e);
        }
    }));
    const wasm = engine === 'wasm' ? import('./decoders/wasm.js').then(m => m.loadDecoders()).catch(e => {
        failures.wasm = e.message || String(e);
        return null;
    }) : null;
    const shared = load(SHARED);
    const built = await wasm;
    if (built) for (const name of CODECS) modules[name] = built[name];
    else await load(CODECS);
    await shared;
    for (const name of Object.keys(missing)) if (!modules[name]) failures[name] = missing[name];
    const decoders = Object.keys(NEEDS).filter(d => NEEDS[d].every(m => modules[m]));
    return { decoders, engine: built ? 'wasm' : 'js', failures };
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

// Triangles grouped by sub-mesh, stable, sub-meshes in increasing index:
// the order of the server's W3DV (decoders/vbuf_sc3dmc.c), so both paths
// issue the same draws.
function groupTriangles(triangles, submesh, vertexCount) {
    let nsub = 1;
    for (let i = 0; i < vertexCount; i++) if (submesh[i] >= nsub) nsub = submesh[i] + 1;
    const first = new Uint32Array(nsub + 1), ntri = triangles.length / 3;
    for (let t = 0; t < ntri; t++) first[submesh[triangles[3 * t]] + 1]++;
    const submeshes = [];
    for (let s = 0; s < nsub; s++) {
        const n = first[s + 1];
        first[s + 1] += first[s];
        if (n) submeshes.push({ material: s, first: 3 * first[s], count: 3 * n });
    }
    if (!submeshes.length) submeshes.push({ material: 0, first: 0, count: 0 });
    const indices = vertexCount <= 65536 ? new Uint16Array(triangles.length) : new Uint32Array(triangles.length);
    for (let t = 0; t < ntri; t++) {
        const at = 3 * first[submesh[triangles[3 * t]]]++;
        indices[at] = triangles[3 * t];
        indices[at + 1] = triangles[3 * t + 1];
        indices[at + 2] = triangles[3 * t + 2];
    }
    return { indices, submeshes };
}

async function decodeMesh(r, nbones, nmaterials) {
    if (r.format === 'w3dv') return meshFromContainer((await need('vbuf')).readMesh(new Uint8Array(r.buffer)));
    if (r.format !== 'sc3dmc') throw new Error(`unknown mesh format "${r.format}"`);
    const sc3dmc = await need('sc3dmc');
    // The WebAssembly decoders lay the mesh out in C, as the server's W3DV.
    if (sc3dmc.decodeForWebGL)
        return meshFromContainer(sc3dmc.decodeForWebGL(new Uint8Array(r.buffer), nbones, nmaterials));
    const m = sc3dmc.decode(new Uint8Array(r.buffer));
    // The seed's Table 1 reading of the attributes (sub-mesh, bones).
    const layout = sc3dmc.layoutFind(m);
    const v = sc3dmc.vertexLayout(m, layout, nbones, nmaterials);
    const { indices, submeshes } = groupTriangles(m.triangles, v.submesh, m.ncoord);
    return {
        vertexCount: m.ncoord,
        positions: m.coords,
        normals: m.nnormal === m.ncoord && m.nnormal ? m.normals : null,
        uvs: layout.texcoord >= 0 ? m.floats[layout.texcoord].data : null,
        joints: layout.count >= 8 ? v.joints : null,
        weights: layout.count >= 8 ? v.weights : null,
        indices,
        submeshes,
    };
}

export async function decodeSkeleton(r) {
    if (r.format === 'w3ds') {
        const s = (await need('vbuf')).readSkeleton(new Uint8Array(r.buffer));
        return { boneCount: s.boneCount, parents: s.parents, bindLocal: s.bindLocal, inverseBind: s.inverseBind };
    }
    if (r.format !== 'anm') throw new Error(`unknown skeleton format "${r.format}"`);
    const [anm, pose] = await Promise.all([need('anm'), need('pose')]);
    const parsed = anm.parse(new Uint8Array(r.buffer));
    const skel = pose.skeleton(parsed);
    return { boneCount: skel.boneCount, parents: skel.parent, bindLocal: skel.bindLocal,
             inverseBind: skel.inverseBind, skel };
}

// The viewer's clip before its first frame: framesReady frames of frameCount
// (numOutputFrames; `sized` false and the frames so far when the header says
// 0, as a live recording's does), complete once the end of the stream was
// checked.  appendFrames grows it.
export function newClip(name) {
    return { name, frameCount: 0, framesReady: 0, sized: false, complete: false, boneCount: 0,
             fpsNum: 1, fpsDen: 1, locals: new Float32Array(0) };
}

// Adds a BbaClip batch (the next `count` frames' local matrices, or the end
// of the stream) to a clip: the page's, growing as the batches arrive.
export function appendFrames(c, batch) {
    if (batch.count) {
        if (!c.framesReady) {
            const { boneCount, fpsNum, fpsDen, frameCount, sized } = batch;
            Object.assign(c, { boneCount, fpsNum, fpsDen, frameCount, sized });
        }
        const per = 16 * c.boneCount, ready = c.framesReady + batch.count;
        if (ready * per > c.locals.length) {
            const grown = new Float32Array(Math.max(ready, c.frameCount, 2 * c.framesReady) * per);
            grown.set(c.locals);
            c.locals = grown;
        }
        c.locals.set(batch.locals, c.framesReady * per);
        c.framesReady = ready;
        if (c.frameCount < ready) c.frameCount = ready;  // numOutputFrames 0: unknown until the end
    }
    if (batch.complete) {
        c.frameCount = c.framesReady;
        c.locals = c.locals.subarray(0, c.frameCount * 16 * c.boneCount);
        c.complete = true;
    }
}

// A raw BBA clip decoded as its bytes arrive (streamClip feeds it the fetch
// body chunk by chunk; decodeClip gives it a whole file): the local
// matrices of output frame j are made as soon as the key frame at or after
// j is in (frames between keys are interpolated, BBA.md §5.6).  Each step
// that makes frames hands sink one batch for appendFrames; without a sink
// they go to this.clip (newClip's).
export class BbaClip {
    static async create(name, sink) {
        const [bba, pose] = await Promise.all([need('bba'), need('pose')]);
        return new BbaClip(name, bba, pose, sink);
    }

    constructor(name, bba, pose, sink) {
        this.pose = pose;
        this.decoder = new bba.Decoder();
        this.skeleton = null;
        this.keys = null;  // the pose.js Clip, from the first frame on
        this.made = 0;     // output frames handed to the sink
        this.clip = sink ? null : newClip(name);
        this.sink = sink || (batch => appendFrames(this.clip, batch));
    }

    // skeleton: decodeSkeleton's, with the raw ANM state: BBA addresses bones
    // by boneID and starts from the ANM fields, which a decoded (W3DS)
    // skeleton does not carry.  Frames decode from then on: at once, at
    // most `limit` of them (drain's).
    attach(skeleton, limit = Infinity) {
        if (!skeleton.skel) throw new Error('a raw BBA clip needs the raw ANM skeleton, but the skeleton came decoded (w3ds)');
        this.skeleton = skeleton;
        return this.drain(limit);
    }

    // Takes the next bytes of the stream (copied); throws BbaError.
    push(bytes) {
        this.decoder.push(bytes);
        if (this.skeleton) this.drain();
    }

    // The end of the stream (after attach); returns this.clip, complete.
    finish() {
        this.drain();
        this.decoder.finish();
        this.sink({ count: 0, complete: true });
        return this.clip;
    }

    // Makes the output frames the bytes so far allow, at most `limit` of
    // them; true when it stopped at the limit (drain again for the rest).
    drain(limit = Infinity) {
        const { pose, decoder } = this, want = this.made + limit;
        let capped = false;
        for (let f; !(capped = this.keys !== null && this.keys.numFrames >= want) && (f = decoder.next());) {
            if (!this.keys) {
                const h = decoder.header;
                this.keys = new pose.Clip(this.skeleton.skel, h, decoder.limits.maxOutputFrames);
                this.header = { boneCount: this.skeleton.boneCount, fpsNum: h.fpsNum, fpsDen: h.fpsDen,
                                frameCount: h.numOutputFrames, sized: h.numOutputFrames > 0 };
            }
            this.keys.addFrame(f);
        }
        const keys = this.keys, ready = keys ? Math.min(keys.numFrames, want) : 0, first = this.made;
        if (ready <= first) return capped;
        const B = this.header.boneCount, per = 16 * B, locals = new Float32Array((ready - first) * per);
        const at = this.at ??= new Float64Array(B * pose.POSE_STRIDE);
        for (let j = first; j < ready; j++) {
            keys.sample(j, at);
            const base = (j - first) * per;
            for (let b = 0; b < B; b++) pose.localMatrix(at, b, locals.subarray(base + 16 * b, base + 16 * b + 16));
        }
        this.made = ready;
        this.sink({ ...this.header, count: ready - first, locals });
        return capped;
    }
}

// A decoded (W3DA) clip read as its bytes arrive: the server sends it as it
// samples it (docs/HTTP.md "Streaming"), and each whole frame is handed
// on, as BbaClip does (the same interface).  attach(skeleton) checks the
// bone count before any frame goes out.
export class W3daClip {
    static async create(name, sink) {
        return new W3daClip(name, await need('vbuf'), sink);
    }

    constructor(name, vbuf, sink) {
        this.vbuf = vbuf;
        this.clip = sink ? null : newClip(name);
        this.sink = sink || (batch => appendFrames(this.clip, batch));
        this.chunks = [];                  // bytes received, not yet joined
        this.pending = new Uint8Array(0);  // joined bytes not yet handed on
        this.queued = 0;                   // bytes in both
        this.received = 0;
        this.header = null;
        this.made = 0;
        this.bones = -1;  // the skeleton's, once attached
    }

    attach(skeleton) {
        this.bones = skeleton.boneCount;
        this.drain();
    }

    // Takes the next bytes of the stream (copied); throws on a bad header,
    // another bone count or more bytes than the header declares.
    push(bytes) {
        this.chunks.push(bytes.slice());
        this.queued += bytes.length;
        this.received += bytes.length;
        this.drain();
        if (this.header && this.received > this.header.size) throw new Error(`the clip has more than the ${this.header.size} bytes its header declares`);
    }

    finish() {
        this.drain();
        const h = this.header;
        if (!h || this.received !== h.size) throw new this.vbuf.VbufError('TRUNCATED', `${this.received} bytes of ${h ? h.size : 'a W3DA container'}`);
        this.sink({ count: 0, complete: true });
        return this.clip;
    }

    // Joins the chunks into pending: once per drain that can use them, so
    // bytes that wait for the skeleton are not copied chunk after chunk.
    join() {
        if (!this.chunks.length) return;
        const joined = new Uint8Array(this.queued);
        joined.set(this.pending);
        let at = this.pending.length;
        for (const c of this.chunks) {
            joined.set(c, at);
            at += c.length;
        }
        this.pending = joined;
        this.chunks = [];
    }

    drain() {
        if (!this.header) {
            if (this.queued < 32) return;
            this.join();
            const h = this.vbuf.readAnimationHeader(this.pending.subarray(0, 32));
            if (!h.frameCount) throw new Error('the clip has no frames');
            this.header = h;
            this.skip = h.offset;  // header and padding before the matrices
        }
        const h = this.header;
        if (this.bones < 0) return;
        if (h.boneCount !== this.bones) throw new Error(`the clip animates ${h.boneCount} bones, the skeleton has ${this.bones}`);
        this.join();
        const skipped = Math.min(this.skip, this.pending.length);
        this.skip -= skipped;
        const per = 64 * h.boneCount, count = Math.min(Math.floor((this.pending.length - skipped) / per), h.frameCount - this.made);
        let used = skipped;
        if (count > 0) {
            const locals = new Float32Array(count * per / 4);
            new Uint8Array(locals.buffer).set(this.pending.subarray(skipped, skipped + count * per));
            used += count * per;
            this.made += count;
            this.sink({ boneCount: h.boneCount, fpsNum: h.fpsNum, fpsDen: h.fpsDen, frameCount: h.frameCount, sized: true, count, locals });
        }
        this.pending = this.pending.subarray(used);
        this.queued -= used;
    }
}

// Frames a streamed BBA clip makes in one go once its skeleton is in
// (BbaClip.drain): a few milliseconds of work.
const SLICE_FRAMES = 16;

// Fetches a clip and decodes it as its body arrives, where decoding runs
// (the decode Worker, else the page): a raw BBA clip (BbaClip, with the
// raw ANM skeleton) or the server's W3DA (W3daClip, with the W3DS).
// r: { url, bytes (the manifest's size, 0 unknown), name, what, format };
// skeleton: a Promise of the skeleton's bytes.
// onProgress({ bytes, length, batches }) after every chunk: its byte count,
// the Content-Length when the size was unknown, and the BbaClip batches it
// made (appendFrames); a skeleton of null (its download failed) fails the
// clip.  rest: a Promise that the frames after the first wait for when the
// body is in before the skeleton (the viewer's first frame drawn), or null.
// The body itself is not kept.  Resolves to { ms: the decode time,
// bodyEnd: when the body ended, epoch ms }; throws LoadError.
export async function streamClip(r, skeleton, onProgress, rest = null) {
    // The request goes out before the first wait: on the page, the GL
    // context is made right after this call and blocks the page's thread,
    // which held the request back until then (Fox's server path: its W3DA
    // was asked for 190 to 290 ms after the mesh and the texture).
    const response = fetch(r.url);
    response.catch(() => {});  // read, and its failure reported, by fetchBytes
    const { fetchBytes, LoadError } = await import('./fetch.js');
    let batches = [], ms = 0;
    const timed = f => {
        const t = performance.now();
        try {
            f();
        } finally {
            ms += performance.now() - t;
        }
    };
    const report = (bytes, length = 0) => {
        const made = batches;
        batches = [];
        onProgress({ bytes, length, batches: made });
    };
    try {
        const decoded = r.format === 'w3da';
        const stream = await (decoded ? W3daClip : BbaClip).create(r.name, batch => batches.push(batch));
        const attached = skeleton.then(async buffer => {
            if (!buffer) throw new Error('its skeleton did not load');
            const t = performance.now();
            const s = await decodeSkeleton({ format: decoded ? 'w3ds' : 'anm', buffer });
            ms += performance.now() - t;
            // The body is often in by now: its first frame goes out at once
            // (the first shape waits for it), the others after rest, in
            // slices, each in a task of its own, so that a decode waiting
            // in this Worker (the shape's mesh) runs between them.  (A
            // W3DA's frames are only read: all at once.)
            let more = false;
            timed(() => { more = stream.attach(s, 1); });
            report(0);
            if (more && rest) await rest;
            while (more) {
                await new Promise(resolve => setTimeout(resolve));
                timed(() => { more = stream.drain(SLICE_FRAMES); });
                report(0);
            }
        });
        attached.catch(() => {});  // awaited below, after the body
        await fetchBytes(response, r.bytes, (n, chunk) => {
            timed(() => stream.push(chunk));
            report(n);
        }, r.what, length => report(0, length), { keep: false });
        const bodyEnd = performance.timeOrigin + performance.now();
        await attached;
        timed(() => stream.finish());
        report(0);
        return { ms, bodyEnd };
    } catch (e) {
        throw e instanceof LoadError ? e : new LoadError(r.what, e.message || String(e), 'Re-pack the model or try the server decode path.');
    }
}

async function decodeClip(r, skeleton) {
    if (r.format === 'bba') {
        const stream = await BbaClip.create(r.name);
        stream.attach(skeleton);
        stream.push(new Uint8Array(r.buffer));
        return stream.finish();
    }
    if (r.format !== 'w3da') throw new Error(`unknown animation format "${r.format}"`);
    const a = (await need('vbuf')).readAnimation(new Uint8Array(r.buffer));
    if (a.boneCount !== skeleton.boneCount)
        throw new Error(`the clip animates ${a.boneCount} bones, the skeleton has ${skeleton.boneCount}`);
    if (!a.frameCount) throw new Error('the clip has no frames');
    return { name: r.name, frameCount: a.frameCount, framesReady: a.frameCount, complete: true,
             boneCount: a.boneCount, fpsNum: a.fpsNum, fpsDen: a.fpsDen, locals: a.local };
}

// job: { mesh, skeleton | null, clips: [], materials }, resources as
// { format, name, buffer, what }; materials: how many the shape has.
// Returns { mesh, skeleton, clips }; throws an Error with `what`.
export async function decodeShape(job) {
    const step = async (what, f) => {
        try {
            return await f();
        } catch (e) {
            throw new DecodeError(what, e);
        }
    };
    const skeleton = job.skeleton ? await step(job.skeleton.what, () => decodeSkeleton(job.skeleton)) : null;
    const mesh = await step(job.mesh.what, () => decodeMesh(job.mesh, skeleton ? skeleton.boneCount : 0, job.materials));
    const clips = [];
    if (skeleton)
        for (const c of job.clips) clips.push(await step(c.what, () => decodeClip(c, skeleton)));
    if (skeleton) delete skeleton.skel;  // the decoder's state stays here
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

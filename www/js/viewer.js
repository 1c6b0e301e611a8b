// The view of one object: capabilities → manifest → byte-counted downloads →
// decode (client Worker or server) → GPU upload → animated, orbitable view.
// It draws into the shadow parts of a <w3dc-model> (element.js: canvas,
// poster, loading bar, error panel), tells the element what happens
// (host.emit: the element's events) and keeps what a test observes in its
// state (newState: the page's window.__w3dc).

import { sharedWorker, expectedDecoders, profileQuery, deviceHints } from './caps.js';
import { fetchJSON, fetchBytes, serverTiming, formatBytes, formatCount, LoadError } from './fetch.js';
import { webglOffered, createContext, Renderer } from './renderer.js';
import { OrbitCamera } from './camera.js';
import { buildShape, sceneBounds } from './scene.js';
import { transformPoint } from './mat4.js';
import { clipPosition, clipDuration, skinVertices } from './skin.js';
import { Stats } from './stats.js';
import { decodeShape, streamClip, newClip, appendFrames } from './decode.js';

const RAW_FORMATS = { mesh: 'sc3dmc', skeleton: 'anm', clip: 'bba' };
const DECODED_FORMATS = { mesh: 'w3dv', skeleton: 'w3ds', clip: 'w3da' };
// Seconds of a clip received before it starts playing while it arrives.
const BUFFER_S = 0.5;
const ENGINES = { wasm: 'WebAssembly', js: 'JavaScript' };
// The loading card, its progress line and the poster placeholder appear
// only when the first frame is slow to come: a fast load goes from the
// empty stage straight to the model, with no card flashing up for a
// moment, and draws sooner (a software GPU composites every page frame
// before the first frame of the model: with them shown at once, Fox's
// first frame in bench/browser.sh came at 927 ms on the server path and
// 1204 ms on the client path, against 770 and 991 ms without).
const WAITING_DELAY_MS = 800;

// Worker message ids: the viewers of a page share one Worker (caps.js
// sharedWorker), so ids are unique across them.
let lastJob = 0;

// The state of one view: what the tests (tests/browser) observe.
export function newState() {
    return {
        ready: false, path: null, frame: 0, time: 0, clip: null, stats: null, error: null, caps: null,
        live: null,  // live clip: { clip, frames received, connects }
        // Progressive load: shapes drawn; performance.now() of the first shape
        // drawn, of the first animated frame drawn in play, of every clip
        // whole; framesReady: frames received of the clip `frame` is from.
        shapes: 0, firstShapeAt: null, animatedAt: null, clipsCompleteAt: null, framesReady: 0,
        // How much of the stage the first frame and the last one drew (0 to
        // 1: it fades in after the model, renderer.js).
        stageAtFirstFrame: null, stage: 0,
        stageColour: null,  // what the first frames clear to (the element's --stage), as rgb()
    };
}

export class Viewer {
    // host: the element (host.part(id): a shadow part; host.emit(type,
    // detail): one of its events).  options: { server (base URL), id,
    // force ('client' | 'server' | null), noJsDecoders, engine ('wasm' |
    // 'js'), wantWebGL (2, 1, 0),
    // palette, liveClip, autoplay, clip (the clip to play first, or null),
    // posterFirst (the element shows a poster already; else the manifest's
    // comes, at low priority),
    // statsList (a <dl> for the stats rows, or null) }.  state: newState(),
    // which also gets the test controls.
    constructor(host, options, state) {
        this.host = host;
        this.$ = id => host.part(id);
        this.server = options.server;
        this.id = options.id;
        this.force = options.force;
        this.noJsDecoders = options.noJsDecoders;
        this.engine = options.engine;
        this.wantWebGL = options.wantWebGL;
        this.palette = options.palette;
        this.liveClip = options.liveClip;
        this.wantClip = options.clip;
        this.posterFirst = options.posterFirst;
        this.live = null;
        this.slow = false;  // the first frame is slow to come (showWaiting)
        // A streamed clip's frames after its first wait for the first frame
        // drawn (or the end of this view): until then, decoding them took a
        // core from the texture, the mesh and the GPU process that the first
        // frame waits for (Fox's client path: 765 -> 670 ms, medians of 11).
        this.drawn = new Promise(resolve => { this.markDrawn = resolve; });
        this.canvas = this.$('canvas');
        this.stats = new Stats(options.statsList);
        this.state = state;
        state.stats = this.stats.values;
        this.playing = options.autoplay;
        this.speed = 1;
        this.time = 0;
        this.clipName = null;
        this.palettes = [];
        this.controls(state);
    }

    // The test controls on the state.
    controls(state) {
        state.viewer = this;
        // The CPU mirror of the skinned positions drawn (flat x,y,z array).
        state.skinnedPositions = i => this.skinnedPositions(i);
        // Pauses and draws the pose at t seconds; returns the frame shown.
        state.seek = t => {
            this.setPlaying(false);
            this.time = t;
            this.renderFrame();
            return { frame: state.frame, time: state.time };
        };
        state.play = () => this.setPlaying(true);
        // Pauses and draws what GET /objects/{id}/poster.png?t= shows (render.h):
        // the pose at t seconds, framed and grounded by the box of that pose, at
        // yaw and pitch (degrees; the poster's 30 and 12 by default).
        state.posterView = (t, yaw = 30, pitch = 12) => {
            this.renderer.completeStage();
            state.seek(t);
            const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
            this.scene.shapes.forEach((s, i) => {
                const p = this.skinnedPositions(i);
                for (let v = 0; v < p.length; v++) {
                    min[v % 3] = Math.min(min[v % 3], p[v]);
                    max[v % 3] = Math.max(max[v % 3], p[v]);
                }
            });
            this.scene.bounds = { min, max };
            this.camera.frame(min, max, yaw * Math.PI / 180, pitch * Math.PI / 180);
            this.renderFrame();
        };
        // Draws without the model (the stage only) or with it; the stage
        // whole (renderer.js completeStage), as in every hook below.
        state.setModelVisible = on => {
            this.scene.hidden = !on;
            this.renderer.completeStage();
            this.renderFrame();
        };
        // The canvas's pixels as a PNG data URL: drawn now and read in the
        // same task, since the drawing buffer is not kept once composited.
        state.snapshot = () => {
            this.renderer.completeStage();
            this.renderFrame();
            return this.canvas.toDataURL('image/png');
        };
    }

    async run() {
        try {
            await this.start();
        } catch (e) {
            this.fail(e);
        }
    }

    // Stops drawing for good (the element loads something else): no more
    // frames or events, the GL context released.
    stop() {
        this.stopped = true;
        this.markDrawn();  // streams in a shared Worker still end
        clearTimeout(this.waiting);
        const lose = this.renderer && this.renderer.gl.getExtension('WEBGL_lose_context');
        if (lose) lose.loseContext();
    }

    emit(type, detail) {
        if (!this.stopped) this.host.emit(type, detail);
    }

    // The server's URL of a path (the manifest's URLs are absolute paths).
    url(path) {
        return new URL(path, this.server).href;
    }

    step(text) {
        this.$('loading-step').textContent = text;
    }

    progress(done, total) {
        const pct = total ? Math.min(100, (100 * done) / total) : 0;
        this.$('meter-fill').style.width = pct.toFixed(1) + '%';
        this.$('topline-fill').style.width = pct.toFixed(1) + '%';
        this.$('loading-pct').textContent = Math.floor(pct) + '%';
        this.$('loading-detail').textContent = `${formatBytes(done)} of ${formatBytes(total)}`;
        this.stats.set('fetched', total ? `${formatBytes(done)} · ${Math.floor(100 * done / total)}%` : formatBytes(done));
        this.stats.values.bytesFetched = done;
        this.stats.values.bytesTotal = total;
        this.emit('progress', { loaded: done, total });
    }

    async start() {
        performance.mark('w3dc:start');
        this.waiting = setTimeout(() => this.showWaiting(), WAITING_DELAY_MS);
        this.step('Asking the server what to fetch');
        // Nothing waits for what it does not need: the decode Worker loads
        // its decoders while the manifest is asked for and the downloads
        // run; only the first decode waits for the Worker's decoders.  The
        // GL context comes after the downloads have started: making it
        // blocks the page until the GPU process answers (a software GPU
        // busy drawing the page takes a few hundred milliseconds), which
        // the downloads then use, and by then the page's layout is final
        // (the clip controls), so that its drawing buffer is made once.
        const { worker, probe } = this.force === 'server' ? noWorker('not needed: ?decode=server')
                                                          : sharedWorker(this.noJsDecoders, this.engine);
        this.worker = worker;
        const webgl = this.wantWebGL > 0 ? webglOffered(this.wantWebGL) : 0;
        const caps = { decoders: expectedDecoders(this.noJsDecoders), webgl, force: this.force, ...deviceHints(this.engine) };
        this.state.caps = { ...caps, failures: {} };
        const asked = fetchJSON(this.url(`/api/objects/${encodeURIComponent(this.id)}/manifest?${profileQuery(caps)}`), 'manifest');
        this.probe = probe.then(p => {
            Object.assign(this.state.caps, { decoders: p.decoders, engine: p.engine, failures: p.failures });
            this.stats.set('decoders', p.decoders.length ? `${ENGINES[p.engine] || p.engine} · ${p.decoders.join(', ')}` : 'none');
            return p;
        });

        const manifest = resolveUrls(await asked, this.server);
        performance.mark('w3dc:manifest');
        this.manifest = manifest;
        if (!webgl || manifest.decode === 'poster') {
            this.stats.set('webgl', webgl ? `WebGL${webgl}, unused` : 'none');
            // (The page's parameters and the element's attributes share names.)
            this.showPoster(manifest, webgl ? manifest.reason :
                this.wantWebGL === 0 ? 'forced by ?webgl=0' : 'this browser has no WebGL');
            return;
        }
        const path = this.force || manifest.decode;
        if (path !== 'client' && path !== 'server')
            throw new LoadError('manifest', `unknown decode choice "${manifest.decode}"`, 'Update the viewer or the server.');
        // The manifest's formats are followed resource by resource (a server
        // may send some streams raw); only a path forced against its choice
        // remaps them.
        const remap = path !== manifest.decode;
        const shapes = manifest.shapes.map(s => representation(s, path, remap));
        this.path = path;
        this.state.path = path;
        const reason = this.force ? `forced by ?decode=${this.force}` : manifest.reason || '–';
        this.stats.set('path', path === 'client' ? 'client decode' : 'server decode');
        this.stats.set('reason', reason);
        this.emit('manifest', { name: manifest.name || this.id, path, reason });
        this.showPlaceholder(manifest);

        // Downloads, all at once, each URL once (shapes may share a texture
        // or, as instances, a mesh); the bar counts body bytes against the
        // manifest's sizes.  A clip is fetched and decoded where decoding
        // runs as its bytes arrive (streamClip), so that it plays before its
        // body ends: a raw BBA with a raw skeleton, or a W3DA with a W3DS.
        // Only the clip that plays first is fetched now; the others when
        // they are chosen (loadClip).
        const files = new Map();
        const file = (r, what) => {
            if (!r || !r.url) return null;
            if (!files.has(r.url)) files.set(r.url, { url: r.url, bytes: r.bytes || 0, format: r.format, what, uses: 0 });
            const f = files.get(r.url);
            f.uses++;
            return f;
        };
        // One stream per clip and skeleton (instances share it).
        const streams = this.streams = new Map();
        const clipNames = shapes.flatMap(s => s.skeleton ? s.clips.map(c => c.name) : []);
        const firstClip = clipNames.includes(this.wantClip) ? this.wantClip : clipNames[0];
        this.clipName = firstClip || null;
        const jobs = shapes.map((s, i) => {
            const skeleton = file(s.skeleton, `skeleton of shape ${i}`);
            const clips = [];
            for (const c of s.clips) {
                const what = `clip "${c.name}" of shape ${i}`;
                const streamed = skeleton && ((c.format === 'bba' && skeleton.format === 'anm') || (c.format === 'w3da' && skeleton.format === 'w3ds'));
                if (!c.url || !streamed) {
                    clips.push({ name: c.name, file: file(c, what) });
                    continue;
                }
                const key = `${skeleton.url} ${c.url} ${c.name}`;
                if (!streams.has(key)) streams.set(key, { url: c.url, bytes: c.bytes || 0, name: c.name, what, format: c.format, skeleton });
                clips.push({ name: c.name, stream: streams.get(key) });
            }
            // The skeleton is read for the streams too: not transferred.
            if (clips.some(c => c.stream)) skeleton.uses++;
            return {
                mesh: file(s.mesh, `mesh of shape ${i}`), skeleton, clips,
                textures: s.materials.map((m, k) => file(m && m.texture, `texture of material ${k} of shape ${i}`)),
                materials: s.materials.length,
            };
        });
        this.shapeJobs = jobs;
        const firstStreams = [...streams.values()].filter(st => st.name === firstClip);
        const downloading = [...files.values(), ...firstStreams];
        const bytes = this.bytes = { done: 0, total: downloading.reduce((n, f) => n + f.bytes, 0) };
        const counted = this.counted = n => {
            bytes.done += n;
            this.progress(bytes.done, bytes.total);
        };
        const sized = n => { bytes.total += n; };  // a Content-Length the manifest did not give
        this.progress(0, bytes.total);
        this.step(`Downloading ${downloading.length} file${downloading.length > 1 ? 's' : ''}`);
        const t0 = performance.now();
        for (const f of files.values()) {
            f.done = fetchBytes(f.url, f.bytes, counted, f.what, sized).then(got => {
                performance.mark(`w3dc:fetched ${f.what}`);
                f.buffer = got.buffer;
                f.serverMs = serverTiming(got.response);
            }, e => {
                throw e instanceof LoadError ? e : new LoadError(f.what, e.message, 'Re-pack the model or try the server decode path.');
            });
        }
        for (const s of firstStreams) {
            this.streamClip(s, counted, sized);
            s.finished.catch(() => {});  // awaited below; failing first is not unhandled
        }
        const downloads = Promise.all([...files.values(), ...firstStreams].map(f => f.done || f.finished)).then(() => {
            this.stats.set('download', `${(performance.now() - t0).toFixed(0)} ms`);
            this.$('topline-fill').classList.add('done');
        });
        downloads.catch(() => {});  // awaited below, after the shapes

        const td = performance.now();
        const bitmaps = new Map();
        const image = f => {
            if (!bitmaps.has(f)) {
                // Uploaded as soon as decoded (renderer.texture keeps it for
                // addShape): the upload waits for the GPU process, better
                // while the shape's mesh still decodes than after.
                bitmaps.set(f, f.done.then(() => createImageBitmap(new Blob([f.buffer]), { colorSpaceConversion: 'none', premultiplyAlpha: 'none' }))
                    .then(bitmap => { performance.mark(`w3dc:image ${f.what}`); this.renderer.texture(bitmap); return bitmap; },
                          e => { throw e instanceof LoadError ? e : new LoadError(f.what, `the image does not decode (${e.message})`,
                                                                      'The texture file is damaged; re-pack the model.'); }));
            }
            return bitmaps.get(f);
        };
        // Each shape decodes once its own files are in; shapes with the same
        // streams (instances) share one decode.
        const decodes = new Map();
        const decodeOf = j => {
            const key = [j.mesh, j.skeleton, ...j.clips.map(c => c.file || c.stream)].map(f => f && f.url).join(' ');
            if (!decodes.has(key)) {
                const needed = [j.mesh, j.skeleton, ...j.clips.filter(c => !c.stream).map(c => c.file)].filter(Boolean);
                decodes.set(key, Promise.all(needed.map(f => f.done)).then(() => this.decode(j)));
            }
            return decodes.get(key);
        };
        const pending = jobs.map(j => Promise.all([decodeOf(j), Promise.all(j.textures.map(f => f && image(f)))]));
        pending.forEach(p => p.catch(() => {}));  // awaited in order below
        // Each shape appears as soon as it is decoded, its textures are in
        // and its streamed clip has a first frame (the bounds and the pose at
        // t = 0 need it), in whatever order that happens; the animation
        // waits for a short buffer (tick).
        // The clip names are the manifest's: the page lays its controls out
        // now, not as the first shape appears.
        const names = [...new Set(clipNames)];
        this.scene = { shapes: [], bounds: sceneBounds([]), clipNames: names, warnings: [], hidden: false };
        if (names.length) this.emit('clips', { clips: names, live: manifest.live || [] });
        const context = createContext(this.canvas, webgl);
        performance.mark('w3dc:context');
        this.stats.set('webgl', context ? `WebGL${context.version}` : 'none');
        this.state.caps.webgl = context ? context.version : 0;
        if (!context) {
            // The downloads started are left to end unused: a rare case.
            this.showPoster(manifest, 'this browser has no WebGL');
            return;
        }
        this.renderer = new Renderer(context.gl, context.version, {
            palette: this.palette, reducedMotion: matchMedia('(prefers-reduced-motion: reduce)').matches,
            clear: shownColour(this.canvas.getRootNode().host) });
        this.state.stageColour = `rgb(${this.renderer.clear.map(c => Math.round(255 * c)).join(', ')})`;
        this.renderer.warm({ still: shapes.some(s => !s.skeleton), skinned: shapes.some(s => s.skeleton) });
        await Promise.all(jobs.map(async (j, i) => {
            const [d, images] = await pending[i];
            performance.mark(`w3dc:decoded shape ${i}`);
            const started = j.clips.filter(c => c.stream && c.stream.finished).map(c => c.stream);
            await Promise.all(started.map(st => Promise.race([st.firstFrame, st.finished])));
            const decodedClips = [...d.clips];
            const clips = j.clips.map(c => c.stream ? c.stream.clip : decodedClips.shift()).filter(Boolean);
            this.addShape(buildShape(manifest.shapes[i], i, { ...d, clips }, images, this.scene.warnings));
        }));
        const [streamed] = await Promise.all([Promise.all(firstStreams.map(st => st.finished)), downloads]);
        this.state.clipsCompleteAt = performance.now();
        const uniqueDecodes = await Promise.all(decodes.values());
        const clientMs = [...uniqueDecodes, ...streamed].reduce((n, d) => n + d.ms, 0);
        const serverMs = [...files.values()].reduce((n, f) => n + (f.serverMs || 0), 0);
        // Where the streams were decoded: by their formats, since a server
        // may leave some raw on its path.
        const isRaw = f => f && Object.values(RAW_FORMATS).includes(f.format);
        const rawWhere = [...jobs.filter(j => [j.mesh, j.skeleton, ...j.clips.map(c => c.file)].some(isRaw)).map(j => j.where),
                          ...firstStreams.filter(isRaw).map(st => st.where)];
        const here = rawWhere.includes('client Worker') ? 'client Worker' : 'client main thread';
        const all = [...files.values(), ...firstStreams];
        const raw = all.filter(f => Object.values(RAW_FORMATS).includes(f.format)).length;
        this.state.streams = firstStreams.map((s, k) => ({
            url: s.url, where: s.where, ms: streamed[k].ms, frames: s.clip.frameCount,
            bodyEnd: streamed[k].bodyEnd - performance.timeOrigin,  // page clock
        }));
        const decodedThere = all.filter(f => Object.values(DECODED_FORMATS).includes(f.format)).length;
        const where = !decodedThere ? here : raw ? `server and ${here}` : 'server';
        const timed = [...files.values()].some(f => f.serverMs !== null);
        const serverText = timed ? `${serverMs.toFixed(1)} ms · server` : 'on the server';
        this.stats.values.decodeWhere = where;
        this.stats.values.decodeMs = decodedThere ? serverMs : clientMs;
        this.stats.set('decode', !decodedThere ? `${clientMs.toFixed(1)} ms · ${here}` :
            raw ? `${serverText} + ${clientMs.toFixed(1)} ms · ${here}` : serverText);
        this.stats.set('prepare', `${(performance.now() - td).toFixed(0)} ms`);
        for (const w of this.scene.warnings) console.warn('w3dc:', w);
        // Ready: every shape drawn, the clip it plays whole (the tests seek in it).
        this.state.ready = true;
        this.emit('load', { path, shapes: this.scene.shapes.length, clips: this.scene.clipNames });
        if (this.liveClip) await this.startLive(shapes);
    }

    // Adds one built shape to the scene and the GPU; the first one starts
    // the view (camera, controls, the frame loop).  The camera frames the
    // shapes so far until the user moves it.
    addShape(shape) {
        const scene = this.scene, first = !scene.shapes.length;
        scene.shapes.push(shape);
        this.renderer.addShape(shape);
        scene.draws = null;  // the renderer's draw list (renderer.js) is made again with this shape
        scene.bounds = sceneBounds(scene.shapes);
        const tris = scene.shapes.reduce((n, s) => n + s.mesh.indices.length / 3, 0);
        const verts = scene.shapes.reduce((n, s) => n + s.mesh.vertexCount, 0);
        const skinned = scene.shapes.find(s => s.skin);
        this.stats.set('triangles', formatCount(tris));
        this.stats.set('vertices', formatCount(verts));
        this.stats.set('draws', String(scene.shapes.reduce((n, s) => n + s.mesh.submeshes.length, 0)));
        this.stats.set('skinning', skinned ? `${
            { uniform: 'GPU uniforms', texture: 'GPU texture', cpu: 'CPU' }[skinned.gpu.mode]} · ${skinned.skin.boneCount} bones` : 'none (static)');
        this.stats.values.paletteMode = skinned ? skinned.gpu.mode : 'static';
        this.state.shapes = scene.shapes.length;
        if (first) {
            this.camera = new OrbitCamera(this.canvas, () => { this.dirty = true; });
            for (const e of ['pointerdown', 'wheel']) this.canvas.addEventListener(e, () => { this.userMoved = true; }, { once: true });
            this.canvas.addEventListener('webglcontextlost', e => {
                e.preventDefault();
                this.fail(new LoadError('rendering', 'the WebGL context was lost', 'Reload the page; close other GPU-heavy tabs.'));
            });
            new ResizeObserver(() => { this.dirty = true; }).observe(this.canvas);
            this.canvas.addEventListener('keydown', e => {
                if (e.key === ' ') { this.setPlaying(!this.playing); e.preventDefault(); }
            });
        }
        if (!this.userMoved) this.camera.frame(scene.bounds.min, scene.bounds.max);
        if (first) performance.mark('w3dc:draw');
        this.renderFrame();
        if (first) {
            performance.mark('w3dc:first frame');
            this.markDrawn();
            this.stats.firstFrame(performance.now());
            this.state.firstShapeAt = performance.now();
            this.endWaiting();
            this.$('poster').hidden = true;
            this.last = performance.now();
            requestAnimationFrame(t => this.tick(t));
        }
    }

    // A live clip (liveClip): the pose of the skinned shapes follows the
    // live stream (liveplay.js) instead of the packaged clips, from its
    // first frame on; state.live counts its frames.
    async startLive(shapes) {
        const withSkeleton = shapes.find(s => s.skeleton);
        if (!withSkeleton) throw new LoadError('live clip', 'this object has no skeleton to animate', 'Open it without a live clip.');
        const { LivePlayer } = await import('./liveplay.js');
        const url = this.url(`/live/${encodeURIComponent(this.id)}/${encodeURIComponent(this.liveClip)}`);
        const live = new LivePlayer(url, withSkeleton.skeleton.url, () => {
            Object.assign(this.state.live, { frames: live.frames, connects: live.connects,
                                             status: live.status, error: live.error,
                                             retryMs: live.retryMs });
            this.dirty = true;
        });
        this.live = live;
        this.state.live = { clip: this.liveClip, frames: 0, connects: 0, status: live.status,
                            error: null, retryMs: 0 };
        await live.run();
    }

    // Fetches and decodes a streamed clip s (decode.js streamClip): in the
    // Worker when there is one, else here.  The page's clip, s.clip, grows
    // by the frames of each chunk; s.firstFrame resolves at its first frame,
    // s.finished at its end ({ ms, bodyEnd }).  onBytes(n): each chunk's
    // size; onLength(n): the Content-Length of a clip of unknown size.
    streamClip(s, onBytes, onLength) {
        const clip = s.clip = newClip(s.name);
        let firstFrame;
        s.firstFrame = new Promise(resolve => { firstFrame = resolve; });
        const onProgress = p => {
            if (p.length) onLength(p.length);
            if (p.bytes) onBytes(p.bytes);
            for (const batch of p.batches) appendFrames(clip, batch);
            if (clip.framesReady) firstFrame();
        };
        const skeleton = s.skeleton.done.then(() => s.skeleton.buffer);
        const request = { url: s.url, bytes: s.bytes, name: s.name, what: s.what, format: s.format };
        // The server's W3DA needs no decoder: its frames are read here,
        // without waiting for the Worker to start.
        s.where = this.worker && s.format !== 'w3da' ? 'client Worker' : 'client main thread';
        if (s.where === 'client main thread') {
            s.finished = streamClip(request, skeleton, onProgress, this.drawn);
            return;
        }
        const id = ++lastJob;
        const finished = new Promise((resolve, reject) => {
            const onMessage = e => {
                if (!e.data || e.data.id !== id) return;
                if (e.data.op === 'stream') onProgress(e.data);
                if (e.data.op !== 'streamed') return;
                this.worker.removeEventListener('message', onMessage);
                if (e.data.error) reject(new LoadError(e.data.error.what, e.data.error.message, e.data.error.hint));
                else resolve({ ms: e.data.ms, bodyEnd: e.data.bodyEnd });
            };
            this.worker.addEventListener('message', onMessage);
        });
        this.worker.postMessage({ op: 'stream', id, clip: request });
        this.drawn.then(() => this.worker.postMessage({ op: 'stream-rest', id }));
        // A copy: the shape's decode reads the skeleton too.  The Worker
        // waits for it: a skeleton that fails fails the clip here, and null
        // tells the Worker, which then ends the stream instead of waiting.
        skeleton.then(buffer => this.worker.postMessage({ op: 'stream-skeleton', id, buffer }),
                      () => this.worker.postMessage({ op: 'stream-skeleton', id, buffer: null }));
        s.finished = Promise.all([finished, skeleton]).then(([result]) => result);
    }

    // Decodes one shape's streams (its clips but the streamed ones): raw
    // streams in the Worker when there is one, else here; the server's
    // decoded containers here, where reading them is only making views and
    // needs no Worker start-up.  A buffer only this job uses is
    // transferred, a shared one copied.
    async decode(job) {
        const part = f => f && { format: f.format, buffer: f.buffer, what: f.what };
        const clips = job.clips.filter(c => !c.stream);  // the streamed ones decode as they arrive
        const message = {
            mesh: part(job.mesh), skeleton: part(job.skeleton), materials: job.materials,
            clips: clips.map(c => ({ ...part(c.file), name: c.name })),
        };
        const files = [job.mesh, job.skeleton, ...clips.map(c => c.file)].filter(Boolean);
        const onPage = !this.worker || files.every(f => Object.values(DECODED_FORMATS).includes(f.format));
        job.where = onPage ? 'client main thread' : 'client Worker';
        if (onPage) {
            const t = performance.now();
            const result = await decodeShape(message);
            return { ...result, ms: performance.now() - t };
        }
        const { decoders, failures } = await this.probe;
        const raw = files.find(f => Object.values(RAW_FORMATS).includes(f.format) && !decoders.includes(f.format));
        if (raw) {
            const why = failures[raw.format] || failures.worker || failures.all || 'no reason given';
            throw new LoadError(raw.what, `the ${raw.format} decoder did not load in this browser (${why})`, 'Try the server decode path.');
        }
        const id = ++lastJob;
        const transfer = files.filter(f => f.uses === 1).map(f => f.buffer);
        return new Promise((resolve, reject) => {
            const onMessage = e => {
                if (!e.data || e.data.op !== 'decoded' || e.data.id !== id) return;
                this.worker.removeEventListener('message', onMessage);
                if (e.data.error) reject(new LoadError(e.data.error.what, e.data.error.message,
                    this.path === 'client' ? 'Try the server decode path.' : 'Re-pack the model or report the file.'));
                else resolve({ ...e.data.result, ms: e.data.ms });
            };
            this.worker.addEventListener('message', onMessage);
            this.worker.postMessage({ op: 'decode', id, job: message }, transfer);
        });
    }

    // A slow load (WAITING_DELAY_MS): the loading card and line, the
    // placeholder poster, and the event that lets the page show its panels.
    showWaiting() {
        this.slow = true;
        this.$('loading').hidden = this.$('topline').hidden = false;
        if (this.placeholder) this.placeholder();
        this.emit('waiting', {});
    }

    // The wait is over (drawn, a poster instead, or failed).
    endWaiting() {
        clearTimeout(this.waiting);
        this.$('loading').hidden = true;
        this.placeholder = null;
    }

    // The server's poster (the same framing as the view, camera.js) stands
    // in until the first shape is drawn, from the moment the load counts as
    // slow; it is only a picture: without one the stage stays empty.
    // Shown already when the element puts it first.
    showPlaceholder(manifest) {
        if (this.posterFirst || !manifest.poster || !manifest.poster.url) return;
        this.placeholder = () => {
            const img = this.$('poster');
            img.alt = `Poster of ${manifest.name || this.id}`;
            img.addEventListener('error', () => { img.hidden = true; }, { once: true });
            img.fetchPriority = 'low';  // behind the model's own files
            img.src = posterInStage(manifest.poster.url, this.canvas.getRootNode().host);
            img.hidden = false;
        };
        if (this.slow) this.placeholder();
    }

    // Instead of the 3D view (no WebGL, or the manifest says "poster").
    showPoster(manifest, reason) {
        const img = this.$('poster');
        this.canvas.hidden = true;
        this.endWaiting();
        img.alt = `Poster of ${manifest && manifest.name || this.id}`;
        img.hidden = false;
        this.state.path = 'poster';
        this.stats.set('path', 'poster');
        this.stats.set('reason', reason || '–');
        this.emit('manifest', { name: manifest && manifest.name || this.id, path: 'poster', reason: reason || '' });
        // Sized once the page has laid itself out for the object (its title).
        const named = manifest && manifest.poster && manifest.poster.url;
        const url = posterInStage(named || serverPoster(this.server, this.id), this.canvas.getRootNode().host);
        img.addEventListener('load', () => {
            this.state.ready = true;
            this.emit('load', { path: 'poster', shapes: 0, clips: [] });
        }, { once: true });
        img.addEventListener('error', () => {
            img.hidden = true;
            this.fail(new LoadError('poster', `no poster at ${url}`,
                'This browser cannot render 3D and the server has no poster for this object.'));
        }, { once: true });
        if (img.src !== url) img.src = url;
        else if (img.complete && img.naturalWidth) img.dispatchEvent(new Event('load'));
    }

    clipOf(shape) {
        return shape.clips.find(c => c.name === this.clipName) || null;
    }

    duration() {
        const durations = this.scene.shapes.map(s => this.clipOf(s)).filter(Boolean).map(clipDuration);
        return durations.length ? Math.max(...durations) : 0;
    }

    // Plays clip `name`: at once when its frames are here, else once
    // loadClip has brought a buffer of them (the current clip plays on).
    chooseClip(name) {
        this.loadClip(name);
        this.nextClip = name;
        this.dirty = true;
    }

    // Starts the streams of clip `name` that are not fetched yet, and gives
    // each shape of the scene its clip of that name.
    loadClip(name) {
        for (const st of this.streams.values()) {
            if (st.name !== name || st.finished) continue;
            this.bytes.total += st.bytes;
            this.streamClip(st, this.counted, n => { this.bytes.total += n; });
            st.finished.catch(e => this.fail(e));
        }
        for (const shape of this.scene.shapes) {
            if (!shape.skin || shape.clips.some(c => c.name === name)) continue;
            const c = this.shapeJobs[shape.index].clips.find(k => k.name === name && k.stream);
            if (c) shape.clips.push(c.stream.clip);
        }
    }

    // A clip has its first BUFFER_S of frames (or all of a shorter one).
    static buffered(c) {
        const want = Math.ceil(BUFFER_S * c.fpsNum / c.fpsDen);
        return c.buffered ||= c.complete || c.framesReady >= (c.sized ? Math.min(c.frameCount, want) : want);
    }

    // How far playback may go (seconds) in the clips still arriving: not
    // past their last frame received, and not at all before a clip is
    // buffered.  Infinity when every clip played is whole.
    playableUntil() {
        let until = Infinity;
        for (const s of this.scene.shapes) {
            const c = this.clipOf(s);
            if (!c || c.complete) continue;
            until = Math.min(until, Viewer.buffered(c) ? (c.framesReady - 1) * c.fpsDen / c.fpsNum : 0);
        }
        return until;
    }

    setPlaying(on) {
        this.playing = on;
        this.dirty = true;
    }

    // Poses every skinned shape at this.time and draws.
    renderFrame() {
        const shapes = this.scene.shapes;
        let frame = 0, ready = 0;
        this.palettes = shapes.map(s => {
            if (!s.skin) return null;
            if (this.live && this.live.locals && this.live.boneCount === s.skin.boneCount)
                return s.skin.pose(this.live.locals, 0);
            const clip = this.clipOf(s);
            const at = clip ? clipPosition(clip, this.time) : { frame: 0, alpha: 0 };
            if (clip) [frame, ready] = [at.frame, clip.framesReady];
            return s.skin.poseAt(clip, at);
        });
        const again = this.renderer.draw(this.canvas, this.camera, this.scene, this.palettes,
            (shape, positions, normals) => skinVertices(shape.mesh, this.palettes[shape.index], positions, normals));
        // The first frame of an animation drawn in play (the browser tests
        // compare it with the clip body's end).
        const state = this.state;
        if (frame > 0 && this.playing && !state.animatedAt) state.animatedAt = performance.now();
        state.frame = frame;
        state.framesReady = ready;
        state.time = this.time;
        state.clip = this.clipName;
        state.stage = this.renderer.fade;
        state.stageAtFirstFrame ??= state.stage;
        this.dirty = again;  // the next frame completes this one (its mipmaps, the stage)
    }

    tick(now) {
        if (this.stopped) return;
        // Wall-clock time, however slowly frames come (rAF times may precede
        // the first tick's start, hence the floor at 0).
        const dt = Math.max(0, (now - this.last) / 1000);
        this.last = now;
        if (this.nextClip && this.scene.shapes.every(s => !s.skin || !s.clips.some(c => c.name === this.nextClip) ||
                                                          Viewer.buffered(s.clips.find(c => c.name === this.nextClip)))) {
            this.clipName = this.nextClip;
            this.nextClip = null;
            this.time = 0;
        }
        const d = this.duration();
        if (this.playing && d > 0) {
            const until = this.playableUntil(), t = this.time + dt * this.speed;
            this.time = until === Infinity ? t % d : Math.max(this.time, Math.min(t, until));
            this.dirty = true;
        }
        // Static scenes draw only when the camera moves; the fps counter
        // then reads the frames actually drawn.
        if (this.dirty) {
            this.renderFrame();
            this.stats.frame(now);
        }
        requestAnimationFrame(t => this.tick(t));
    }

    // The CPU mirror of what the vertex shader draws for shape i (default:
    // the skinned one): positions skinned with the palette of the last frame
    // drawn, then placed by the shape transform, as `w3dc pose` prints them.
    skinnedPositions(i = Math.max(0, this.scene.shapes.findIndex(s => s.skin))) {
        const s = this.scene.shapes[i], P = s.mesh.positions;
        const skinned = s.skin ? skinVertices(s.mesh, this.palettes[i], new Float32Array(P.length)) : P;
        const out = new Array(P.length);
        for (let v = 0; v < P.length; v += 3) transformPoint(out, s.transform, skinned[v], skinned[v + 1], skinned[v + 2], v);
        return out;
    }

    // Shows e in the error panel (the host may slot its own actions there)
    // and tells the host.
    fail(e) {
        if (this.stopped) return;  // the context lost by stop(), or a load no one waits for
        console.error('w3dc:', e);
        this.endWaiting();
        const what = e instanceof LoadError ? e.what : 'viewer';
        this.$('error-title').textContent = what === 'manifest' ? 'Could not open this object' :
                                            what === 'rendering' ? 'Rendering stopped' : `Could not load the ${what}`;
        if (!this.state.ready) this.canvas.hidden = true;  // nothing drawn yet: show the stage, not a black canvas
        const message = e instanceof LoadError ? e.detail : String(e && e.message || e);
        const hint = e instanceof LoadError && e.hint ? e.hint : 'Reload the page; if it persists, try the other decode path.';
        this.$('error-message').textContent = message;
        this.$('error-hint').textContent = hint;
        this.$('error-panel').hidden = false;
        this.state.error = { what, message: e && e.message || String(e) };
        this.emit('error', { what, message, hint, path: this.path || null });
    }
}

// The server's poster of object id where no manifest names it: as big as
// the manifest's (server/api.c).
export function serverPoster(server, id) {
    return new URL(`/objects/${encodeURIComponent(id)}/poster.png?w=512`, server).href;
}

// A poster URL in the stage's aspect, so that the poster fills the stage as
// the first frame will: its long side as the server gave it, the other the
// element's aspect in sixteenths of it (one at least, and 16 pixels), as
// the server rounds it (docs/HTTP.md, server/poster.c).  The URL asked is
// then the poster served: one entry per aspect in a cache in front of the
// server, not one per window size.
export function posterInStage(url, el) {
    const u = new URL(url, location.href);
    const w = Number(u.searchParams.get('w')), h = Number(u.searchParams.get('h') || w);
    const cw = el ? el.clientWidth : 0, ch = el ? el.clientHeight : 0;
    if (!(w > 0 && h > 0 && cw > 0 && ch > 0)) return url;
    const side = Math.max(w, h), steps = Math.max(1, Math.round(16 * Math.min(cw, ch) / Math.max(cw, ch)));
    const across = Math.max(16, Math.floor(side * steps / 16));
    u.searchParams.set('w', cw >= ch ? side : across);
    u.searchParams.set('h', cw >= ch ? across : side);
    return u.href;
}

// The opaque background colour el shows (the element's: its --stage), as
// [r, g, b] from 0 to 1, so that the model's first frames, drawn before the
// stage, sit on the colour around them; null where it is not an opaque
// rgb() (the renderer's default then).
function shownColour(el) {
    const m = el && /^rgba?\((\d+), (\d+), (\d+)(, [\d.]+)?\)$/.exec(getComputedStyle(el).backgroundColor);
    return m && (!m[4] || m[4] === ', 1') ? [m[1], m[2], m[3]].map(c => c / 255) : null;
}

// What sharedWorker gives where no Worker runs.
function noWorker(why) {
    return { worker: null, probe: Promise.resolve({ decoders: [], engine: null, failures: { worker: why } }) };
}

// The representation of a manifest shape: as the manifest says, or (remap)
// when ?decode= forced the other path than the server chose, the same
// resources through the other representation (docs/HTTP.md: decoded
// representations are the raw URL with ?repr=decoded).  Sizes of a remapped
// resource are unknown (0) and the bar then counts Content-Length.
function representation(shape, path, remap) {
    const want = path === 'server' ? DECODED_FORMATS : RAW_FORMATS;
    const map = (r, kind) => {
        if (!r) return null;
        if (!remap || r.format === want[kind]) return r;
        const base = r.url.replace(/[?&]repr=decoded$/, '');
        return { ...r, format: want[kind], bytes: 0, url: path === 'server' ? base + '?repr=decoded' : base };
    };
    return {
        mesh: map(shape.mesh, 'mesh'),
        skeleton: map(shape.skeleton, 'skeleton'),
        clips: (shape.clips || []).map(c => map(c, 'clip')),
        materials: shape.materials || [],
    };
}

// The manifest with every URL absolute on the server (base): the page, the
// decode Worker (a blob: one on another origin) and the live stream all
// fetch them.
function resolveUrls(manifest, base) {
    const abs = r => { if (r && r.url) r.url = new URL(r.url, base).href; };
    abs(manifest.poster);
    for (const s of manifest.shapes || []) {
        [s.mesh, s.skeleton, ...(s.clips || [])].forEach(abs);
        for (const m of s.materials || []) abs(m && m.texture);
    }
    return manifest;
}

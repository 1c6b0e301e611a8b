// Progressive playback (docs/HTTP.md "Streaming"): a package whose clip is
// large (run.sh makes it with longclip.mjs) is opened through a proxy that
// relays everything at once but the clip: of its body, the proxy sends a
// few seconds of frames and then nothing until the test releases the rest.
// The proxy also holds the mesh for a while, so the load is slow: the
// viewer must show the poster (as it does when the first frame is slow to
// come) until it draws the shape, then play the animation from that part
// alone, hold at the last frame received (never show one it has not got),
// and go on when the rest arrives.  Prints ok/FAIL/skip lines and the
// times (page clock) of the first shape, the first animated frame and the
// clip body's end.
//
// Environment: W3DC_URL (the server), W3DC_OBJECT (the package id with the
// long clip), W3DC_DECODE (client: the raw BBA decoded in the page's
// Worker; server: the W3DA the server sends), CHROMIUM.

import { createServer, request } from 'node:http';
import { check, launch, out, sleep } from './harness.mjs';

const BASE = new URL(process.env.W3DC_URL), ID = process.env.W3DC_OBJECT;
const DECODE = process.env.W3DC_DECODE || 'client', NAME = `progressive (${DECODE} decode)`;
const READY_MS = 120000, HOLD_MS = 60000;
const FIRST_PART = 1 / 50;          // of the clip body: ~4 s of the long CesiumMan clip
const PIECES = 20, PIECE_MS = 100;  // the rest, after the release
const MESH_HELD_MS = 2000;          // over the viewer's 0.8 s before it shows the poster

let release;
const released = new Promise(r => { release = r; });
const proxy = createServer((req, res) => {
    const up = request({ host: BASE.hostname, port: BASE.port, path: req.url, method: req.method, headers: req.headers }, r => {
        res.writeHead(r.statusCode, r.headers);
        if (/\.s3d(\?|$)/.test(req.url)) {
            setTimeout(() => r.pipe(res), MESH_HELD_MS);
            return;
        }
        if (!/\.bba(\?|$)/.test(req.url)) {
            r.pipe(res);
            return;
        }
        const parts = [];
        r.on('data', d => parts.push(d));
        r.on('end', async () => {
            const body = Buffer.concat(parts), first = Math.ceil(body.length * FIRST_PART);
            res.write(body.subarray(0, first));
            await released;
            const step = Math.ceil((body.length - first) / PIECES);
            for (let at = first; at < body.length; at += step) {
                await sleep(PIECE_MS);
                res.write(body.subarray(at, at + step));
            }
            res.end();
        });
    });
    up.on('error', () => res.destroy());
    req.pipe(up);
});
await new Promise(r => proxy.listen(0, '127.0.0.1', r));
const via = `http://127.0.0.1:${proxy.address().port}`;

let browser = null;
try {
    browser = await launch();
    const page = await browser.context.newPage();
    const errors = [];
    page.on('console', m => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', e => errors.push(e.message));
    await page.goto(`${via}/?object=${encodeURIComponent(ID)}&decode=${DECODE}`);
    // Samples the hook every 50 ms until done(state) or ms pass; every
    // sample with a clip shown must show a frame received.
    const overruns = [], postered = { before: 0, after: 0 };
    let samples = 0;
    const watch = async (done, ms) => {
        for (const end = Date.now() + ms; Date.now() < end; await sleep(50)) {
            const s = await page.evaluate(() => window.__w3dc && {
                ready: __w3dc.ready, error: __w3dc.error, shapes: __w3dc.shapes, frame: __w3dc.frame,
                got: __w3dc.framesReady, time: __w3dc.time, animated: __w3dc.animatedAt,
                poster: !document.querySelector('w3dc-model').shadowRoot.getElementById('poster').hidden,
            });
            if (s && s.poster) postered[s.shapes ? 'after' : 'before']++;
            if (s && s.shapes && s.got) {
                samples++;
                if (s.frame > s.got - 1) overruns.push(`frame ${s.frame} of ${s.got} received`);
            }
            if (s && (s.error || done(s))) return s;
        }
        return null;
    };
    // From the first part alone: the shape, then the animation.
    const playing = await watch(s => s.animated !== null, READY_MS);
    check(`${NAME}: the animation plays from the first part of the clip body`, playing && !playing.error,
          playing ? JSON.stringify(playing.error) : `no animated frame in ${READY_MS / 1000} s`);
    // It runs out of frames and holds the last one received.
    let previous = null;
    const held = playing && await watch(s => {
        const still = previous && s.time === previous.time && s.frame === s.got - 1;
        previous = s;
        return still;
    }, HOLD_MS);
    check(`${NAME}: playback holds at the last frame received`, held && !held.error,
          held ? JSON.stringify(held.error) : `still moving or not at the last frame after ${HOLD_MS / 1000} s`);
    release();
    const ready = await watch(s => s.ready, READY_MS);
    check(`${NAME}: the rest arrives, the clip is whole and plays on`, ready && !ready.error && held &&
          ready.got > held.got, JSON.stringify({ held, ready }));
    check(`${NAME}: the poster stands in until the first shape is drawn`, postered.before > 0 && !postered.after,
          `samples with the poster shown: ${postered.before} before the first shape, ${postered.after} after`);
    check(`${NAME}: no frame drawn before it was received`, samples > 0 && !overruns.length,
          samples ? overruns.slice(0, 3).join('; ') : 'no sample with a clip');
    // A raw clip is fetched and decoded in the decode Worker (its resource
    // timing is the Worker's, not the page's), the server's W3DA read on the
    // page: the hook says where, and when its body ended, on the page clock.
    const t = await page.evaluate(() => {
        const clip = __w3dc.streams && __w3dc.streams[0];
        return { firstShape: __w3dc.firstShapeAt, animated: __w3dc.animatedAt, complete: __w3dc.clipsCompleteAt,
                 end: clip && clip.bodyEnd, where: clip && clip.where, decodeMs: clip && clip.ms,
                 decodeWhere: __w3dc.stats.decodeWhere, onPage: performance.getEntriesByType('resource').some(e => /\.bba(\?|$)/.test(e.name)),
                 frames: __w3dc.viewer.scene.shapes[0].clips[0].frameCount };
    });
    // (Reading the W3DA's frames may round to 0 ms, so only the client
    // path's time is checked.)
    const server = DECODE === 'server';
    check(`${NAME}: the clip was fetched and read ${server ? 'on the page' : 'in the decode Worker'}`, ready &&
          t.where === (server ? 'client main thread' : 'client Worker') && t.decodeWhere === (server ? 'server' : 'client Worker') &&
          t.onPage === server && (server || t.decodeMs > 0), JSON.stringify(t));
    if (ready && t.end && t.animated !== null) {
        out(`${NAME}: clip of ${t.frames} frames, decoded in ${t.decodeMs.toFixed(0)} ms (${t.where}); body end at ${t.end.toFixed(0)} ms;` +
            ` first shape drawn at ${t.firstShape.toFixed(0)} ms, first animated frame at ${t.animated.toFixed(0)} ms,` +
            ` clip whole at ${t.complete.toFixed(0)} ms (page clock)`);
        check(`${NAME}: the animation started before the clip body ended`, t.animated < t.end,
              `first animated frame at ${t.animated}, body end at ${t.end}`);
    }
    check(`${NAME}: no console errors`, errors.length === 0, errors.join(' | '));
    // Without Workers the same streamed decode runs on the page.
    const bare = await browser.context.newPage();
    const bareErrors = [];
    bare.on('console', m => { if (m.type() === 'error') bareErrors.push(m.text()); });
    bare.on('pageerror', e => bareErrors.push(e.message));
    await bare.addInitScript(() => { delete window.Worker; });
    await bare.goto(`${via}/?object=${encodeURIComponent(ID)}&decode=${DECODE}`);
    await bare.waitForFunction(() => window.__w3dc && (__w3dc.ready || __w3dc.error), null, { timeout: READY_MS });
    const b = await bare.evaluate(() => ({ error: __w3dc.error, where: __w3dc.streams && __w3dc.streams[0] && __w3dc.streams[0].where,
                                           frames: __w3dc.viewer.scene.shapes[0].clips[0].frameCount }));
    check(`${NAME}: without Workers the clip streams on the main thread`, !b.error && b.where === 'client main thread' &&
          b.frames === t.frames && !bareErrors.length, JSON.stringify({ ...b, errors: bareErrors }));
} catch (e) {
    check(`${NAME}: the cases ran`, false, e.message.split('\n')[0]);
} finally {
    if (browser) await browser.close();
    release();
    proxy.close();
}

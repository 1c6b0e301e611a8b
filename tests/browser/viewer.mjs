// Browser tests of the viewer: Debian's Chromium driven by playwright-core,
// GPU emulated by SwiftShader, against the real w3dc-server (run.sh starts
// it).  Prints ok/FAIL/skip lines; run.sh adds the summary.
//
// Environment: W3DC_URL (the server), W3DC_SHOTS (screenshot folder),
// W3DC_OBJECTS ("id:kind ..." with kind skinned|static), W3DC_POSE (a
// command printing `w3dc pose` output for OBJECT and TIME, or empty),
// CHROMIUM (the browser binary).

import { chromium } from 'playwright-core';
import { writeFileSync, mkdtempSync, rmSync, existsSync } from 'node:fs';
import { execFileSync } from 'node:child_process';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { readPng, writePng, diffImages, compareImages } from './png.mjs';

const BASE = process.env.W3DC_URL;
const SHOTS = process.env.W3DC_SHOTS;
const OBJECTS = (process.env.W3DC_OBJECTS || '').split(/\s+/).filter(Boolean).map(s => {
    const [id, kind] = s.split(':');
    return { id, kind };
});
const POSE = process.env.W3DC_POSE || '';
const VIEWPORT = { width: 800, height: 600 };
const READY_MS = 90000;  // SwiftShader on a loaded machine compiles slowly
const FLAGS = ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox',
               '--disable-background-networking', '--disable-component-update', '--disable-sync',
               '--no-first-run', '--disable-quic', '--disable-features=Translate,MediaRouter'];

let failures = 0;
const out = line => process.stdout.write(line + '\n');
const pass = name => out(`ok   ${name}`);
const fail = (name, why) => { failures++; out(`FAIL ${name}: ${why}`); };
const skip = (name, why) => out(`skip ${name}: ${why}`);
const check = (name, cond, why) => (cond ? pass(name) : fail(name, why));

async function launch(extra = []) {
    const profile = mkdtempSync(join(tmpdir(), 'w3dc-chromium-'));
    const context = await chromium.launchPersistentContext(profile, {
        executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
        headless: true, args: [...FLAGS, ...extra], viewport: VIEWPORT,
    });
    return { context, close: async () => { await context.close(); rmSync(profile, { recursive: true, force: true }); } };
}

// Opens url in a new page, collecting console errors and page errors, and
// waits until the hook says ready or error.
async function open(context, url) {
    const page = await context.newPage();
    const errors = [];
    page.on('console', m => {
        if (m.type() === 'error') errors.push(m.text() + (m.location().url ? ` (${m.location().url})` : ''));
    });
    page.on('pageerror', e => errors.push(e.message));
    try {
        await page.goto(BASE + url);
        await page.waitForFunction(() => window.__w3dc && (window.__w3dc.ready || window.__w3dc.error),
                                   null, { timeout: READY_MS });
    } catch (e) {
        // A hung or crashed server: report it on this case, go on with the next.
        return { page, errors, state: { ready: false, error: e.message.split('\n')[0], caps: null, stats: null } };
    }
    const state = await page.evaluate(() => ({ ready: __w3dc.ready, path: __w3dc.path, error: __w3dc.error,
                                               caps: __w3dc.caps, stats: __w3dc.stats }));
    return { page, errors, state };
}

// The canvas's own pixels (no overlay panels) of the page's <w3dc-model>:
// the view as it stands, drawn and read by the test hook.
async function canvasShot(page, name) {
    const url = await page.evaluate(() => __w3dc.snapshot());
    const png = Buffer.from(url.slice(url.indexOf(',') + 1), 'base64');
    writeFileSync(join(SHOTS, name + '.png'), png);
    return readPng(png);
}

// The model's size (bounding-box diagonal) of a flat x,y,z array.
function diagonal(p) {
    const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < p.length; i += 3)
        for (let k = 0; k < 3; k++) { min[k] = Math.min(min[k], p[i + k]); max[k] = Math.max(max[k], p[i + k]); }
    return Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]);
}

async function testCatalog(context) {
    const { page, errors, state } = await open(context, '/');
    const cards = await page.locator('.card').count();
    // Posters render on the server on first request: give them time to land
    // (or to fail, leaving the monogram).
    await page.waitForFunction(() => [...document.querySelectorAll('.thumb img')].every(i => i.complete),
                               null, { timeout: READY_MS }).catch(() => {});
    await page.waitForTimeout(500);  // the fade-in
    await page.screenshot({ path: join(SHOTS, 'catalog.png') });
    check('catalog lists the objects', state.ready && cards >= OBJECTS.length,
          `ready ${state.ready}, ${cards} cards for ${OBJECTS.length} objects, error ${JSON.stringify(state.error)}`);
    // A missing poster falls back to a monogram by design; other errors count.
    const others = errors.filter(e => !e.includes('/poster.png'));
    // Every card has its monogram under the poster, and no broken image.
    const thumbs = await page.locator('.thumb .initials').count();
    const broken = await page.evaluate(() => [...document.querySelectorAll('.thumb img')]
        .filter(i => i.complete && i.naturalWidth === 0).length);
    check('catalog cards show a poster or a monogram', thumbs === cards && broken === 0,
          `${thumbs} monograms for ${cards} cards, ${broken} broken images`);
    check('catalog without console errors', others.length === 0, others.join(' | '));
    const glow = await page.evaluate(() => getComputedStyle(document.body).backgroundImage);
    check('the catalog page paints its glow', /radial-gradient/.test(glow), glow);
    await page.close();
}

// One object in one decode path; returns the screenshot at a fixed time
// for the cross-path comparison.
const T_SHOT = 0.55;
async function testObject(context, o, path) {
    const name = `${o.id} ${path}`;
    const { page, errors, state } = await open(context, `/?object=${encodeURIComponent(o.id)}&decode=${path}`);
    if (!state.ready) {
        fail(`${name}: ready`, JSON.stringify(state.error));
        await page.close();
        return null;
    }
    check(`${name}: ready on the ${path} path`, state.path === path && state.stats.decodeWhere.startsWith(path),
          `path ${state.path}, decoded ${state.stats.decodeWhere}`);
    // A software GPU pays for a gradient or a blur on every page frame
    // before the model's first one (docs/HTTP.md): the object page has none.
    const painted = await page.evaluate(() => [getComputedStyle(document.body).backgroundImage,
        getComputedStyle(document.getElementById('stage')).backgroundImage,
        getComputedStyle(document.querySelector('.topbar')).backdropFilter]);
    check(`${name}: no gradient or blur painted around the model`, painted.every(v => v === 'none'), painted.join(' | '));
    // The model first, the stage (backdrop, ground) fading in after it.
    const stage = await page.waitForFunction(() => __w3dc.stage === 1, null, { timeout: 5000 }).then(() => 1, () => 0);
    const first = await page.evaluate(() => __w3dc.stageAtFirstFrame);
    check(`${name}: the first frame draws the model alone, the stage then fades in whole`, first === 0 && stage === 1,
          `stage ${first} at the first frame, ${stage ? 'whole' : 'not whole 5 s'} after`);
    check(`${name}: every byte of the manifest fetched`, state.stats.bytesFetched > 0 &&
          state.stats.bytesFetched === state.stats.bytesTotal, `${state.stats.bytesFetched} of ${state.stats.bytesTotal}`);

    await page.evaluate(t => __w3dc.seek(t), T_SHOT);
    const shot = await canvasShot(page, `${o.id}-${path}`);
    await page.evaluate(() => __w3dc.setModelVisible(false));
    const empty = await canvasShot(page, `${o.id}-${path}-background`);
    await page.evaluate(() => __w3dc.setModelVisible(true));
    const cover = diffImages(shot, empty);
    check(`${name}: the model is drawn`, cover.fraction > 0.02 && cover.fraction < 0.9,
          `${(100 * cover.fraction).toFixed(2)}% of the canvas differs from the background`);

    if (o.kind === 'static' && path === 'client') {
        // The orbit camera: a drag turns it, the wheel zooms, a double click
        // goes back to the framing.
        const cam = () => page.evaluate(() => ({ yaw: __w3dc.viewer.camera.yaw, distance: __w3dc.viewer.camera.distance }));
        const box = await page.locator('#canvas').boundingBox();
        const home = await cam();
        await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
        await page.mouse.down();
        await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 30, { steps: 4 });
        await page.mouse.up();
        const dragged = await cam();
        await page.mouse.wheel(0, 400);
        const zoomed = await cam();
        await page.mouse.dblclick(box.x + box.width / 2, box.y + box.height / 2);
        const reset = await cam();
        check(`${name}: drag orbits, wheel zooms, double click resets`,
              dragged.yaw !== home.yaw && zoomed.distance > dragged.distance &&
              reset.yaw === home.yaw && reset.distance === home.distance,
              JSON.stringify({ home, dragged, zoomed, reset }));
    }
    if (o.kind === 'skinned') {
        const before = await page.evaluate(() => ({ frame: __w3dc.frame, time: __w3dc.time }));
        await page.evaluate(() => __w3dc.play());
        let advanced = true;
        try {
            await page.waitForFunction(b => __w3dc.frame !== b.frame && __w3dc.time !== b.time, before, { timeout: 30000 });
        } catch { advanced = false; }
        const after = await page.evaluate(() => ({ frame: __w3dc.frame, time: __w3dc.time }));
        check(`${name}: the animation advances`, advanced, `frame ${before.frame} -> ${after.frame}`);
        await poseMatches(page, o, name);
    }
    await page.screenshot({ path: join(SHOTS, `${o.id}-${path}-page.png`) });
    check(`${name}: no console errors`, errors.length === 0, errors.join(' | '));
    await page.close();
    return shot;
}

// The CPU mirror of the drawn skin against `w3dc pose` at the same time.
const T_POSE = 0.77;
async function poseMatches(page, o, name) {
    const test = `${name}: skinned positions match w3dc pose`;
    if (!POSE) return skip(test, 'no `w3dc pose` in $W3DC_BIN');
    const { frame } = await page.evaluate(t => __w3dc.seek(t), T_POSE);
    const mine = await page.evaluate(() => __w3dc.skinnedPositions());
    let ref;
    try {
        ref = execFileSync('/bin/sh', ['-c', POSE, 'pose', o.id, String(T_POSE)], { maxBuffer: 1 << 28 }).toString()
            .trim().split(/\s+/).map(Number);
    } catch (e) {
        return fail(test, `w3dc pose failed: ${e.message}`);
    }
    if (ref.length !== mine.length) return fail(test, `${ref.length / 3} reference vertices, ${mine.length / 3} drawn`);
    const size = diagonal(ref);
    let worst = 0;
    for (let i = 0; i < ref.length; i++) worst = Math.max(worst, Math.abs(ref[i] - mine[i]));
    check(test, worst <= 1e-4 * size, `max difference ${worst.toExponential(3)} at frame ${frame}, model size ${size.toFixed(4)}`);
}

// What the server cannot serve yet (a representation answered 400, 404 or
// 501: not implemented, as opposed to broken): the cases that need it skip,
// saying so.  Returns null when every URL of the server path answers.
async function serverLacks(o) {
    try {
        const m = await (await fetch(`${BASE}/api/objects/${encodeURIComponent(o.id)}/manifest?decoders=&webgl=2`)).json();
        const resources = m.shapes.flatMap(s => [s.mesh, s.skeleton, ...(s.clips || [])]).filter(Boolean);
        const raw = resources.find(r => !['w3dv', 'w3ds', 'w3da'].includes(r.format));
        if (raw) return `the server path sends ${raw.url} undecoded (format ${raw.format})`;
        for (const url of resources.map(r => r.url)) {
            const res = await fetch(BASE + url, { method: 'HEAD' });
            if ([400, 404, 501].includes(res.status)) return `the server answers ${res.status} for ${url}`;
        }
    } catch (e) {
        return null;  // let the browser case report it
    }
    return null;
}

async function testPaths(context) {
    for (const o of OBJECTS) {
        const shots = {};
        const lacks = await serverLacks(o);
        shots.client = await testObject(context, o, 'client');
        if (lacks) skip(`${o.id} server: every case`, lacks);
        else shots.server = await testObject(context, o, 'server');
        if (!shots.client || !shots.server) {
            skip(`${o.id}: client and server screenshots agree`, 'a path did not render');
            continue;
        }
        const { client: a, server: b } = shots;
        if (a.width !== b.width || a.height !== b.height) {
            fail(`${o.id}: client and server screenshots agree`, `canvas ${a.width}x${a.height} vs ${b.width}x${b.height} ` +
                 '(the animation controls show on one path only?)');
            continue;
        }
        const d = diffImages(a, b);
        check(`${o.id}: client and server screenshots agree`, d.fraction < 0.005 && d.mean < 1,
              `${(100 * d.fraction).toFixed(3)}% of pixels differ, mean ${d.mean.toFixed(3)}`);
    }
}

async function testFallbacks(context) {
    const skinned = OBJECTS.find(o => o.kind === 'skinned') || OBJECTS[0];
    {
        // The choice holds whatever the server can serve; drawing needs it all.
        const lacks = await serverLacks(skinned);
        const { page, errors, state } = await open(context, `/?object=${encodeURIComponent(skinned.id)}&nojsdecoders=1`);
        check('without JS decoders the server path is chosen', state.path === 'server' &&
              state.caps && state.caps.decoders.length === 0, `path ${state.path}, caps ${JSON.stringify(state.caps)}`);
        if (lacks) skip('without JS decoders the server path draws without console errors', lacks);
        else check('without JS decoders the server path draws without console errors', state.ready && errors.length === 0,
                   state.ready ? errors.join(' | ') : `not ready: ${JSON.stringify(state.error)}`);
        await page.close();
    }
    {
        const { page, state } = await open(context, `/?object=${encodeURIComponent(skinned.id)}&webgl=1`);
        let cover = { fraction: 0 };
        if (state.ready) {
            await page.evaluate(t => __w3dc.seek(t), T_SHOT);
            const shot = await canvasShot(page, `${skinned.id}-webgl1`);
            await page.evaluate(() => __w3dc.setModelVisible(false));
            cover = diffImages(shot, await canvasShot(page, `${skinned.id}-webgl1-background`));
        }
        check('WebGL1 fallback draws the model', state.ready && state.caps.webgl === 1 && cover.fraction > 0.02,
              `ready ${state.ready}, webgl ${state.caps && state.caps.webgl}, ${(100 * cover.fraction).toFixed(2)}% drawn`);
        await page.close();
    }
    if (skinned.kind === 'skinned') {
        // A clip published live (the manifest's "live", here added to the
        // server's answer) is offered in the clip menu after the packaged
        // ones; choosing it opens the ?live= page in the same decode path.
        const manifest = `**/api/objects/${encodeURIComponent(skinned.id)}/manifest*`;
        await context.route(manifest, async route => {
            const res = await route.fetch();
            await route.fulfill({ response: res, json: { ...(await res.json()), live: ['onair'] } });
        });
        const { page, state } = await open(context, `/?object=${encodeURIComponent(skinned.id)}&decode=client`);
        await context.unroute(manifest);
        const options = await page.evaluate(() => [...document.getElementById('clip').options].map(o => o.textContent));
        let opened = null;
        if (state.ready && options.includes('onair (live)')) {
            await Promise.all([page.waitForURL(/[?&]live=onair(&|$)/, { timeout: READY_MS }).catch(() => {}),
                               page.selectOption('#clip', { label: 'onair (live)' })]);
            opened = new URL(page.url()).searchParams;
        }
        check('the clip menu offers a live clip of the manifest and opens it', opened && opened.get('live') === 'onair' &&
              opened.get('decode') === 'client' && options.indexOf('onair (live)') === options.length - 1,
              `ready ${state.ready}, options ${JSON.stringify(options)}, opened ${opened}`);
        await page.close();
        // The float-texture bone palette and CPU skinning must draw what the
        // uniform palette does.
        const shots = {}, modes = {};
        for (const palette of ['auto', 'texture', 'cpu']) {
            const { page, state } = await open(context, `/?object=${encodeURIComponent(skinned.id)}&decode=client&palette=${palette}`);
            modes[palette] = state.stats && state.stats.paletteMode;
            if (state.ready) {
                await page.evaluate(t => __w3dc.seek(t), T_SHOT);
                shots[palette] = await canvasShot(page, `${skinned.id}-palette-${palette}`);
            }
            await page.close();
        }
        for (const mode of ['texture', 'cpu']) {
            const d = shots.auto && shots[mode] ? diffImages(shots.auto, shots[mode]) : { fraction: 1 };
            check(`skinning by ${mode === 'cpu' ? 'the CPU' : 'a float-texture palette'} draws like the uniform palette`,
                  modes.auto === 'uniform' && modes[mode] === mode && d.fraction < 0.002,
                  `modes ${JSON.stringify(modes)}, ${(100 * d.fraction).toFixed(3)}% differ`);
        }
    }
}

// The viewer put at the poster's camera (__w3dc.posterView: the pose at t,
// framed by its box with the framing www/js/camera.js shares with
// render/render.c) against GET poster.png of the same size and time,
// compared on RGB (both are opaque).  What still differs is what the two
// renderers do differently: 3x3 supersampling against SwiftShader's 4x
// MSAA at edges, texture filtering, two-sided lighting by winding against
// by normal.  The bounds (docs/HTTP.md "poster.png" gives the measured
// figures): the mean difference, the pixels off by more than
// POSTER_TOLERANCE in a channel, and the worst 16 x 16 block (a missing
// part: the truck without its two wheel shapes measured 26.6 there against
// at most 10.8 for a right view).  Negative controls from the same page:
// the viewer at another time (skinned) or yaw (static) than the poster must
// fail the same bounds.
// A size the server makes as asked (posters come in power-of-two sides).
const POSTER_SIZE = { width: 256, height: 256 };
const POSTER_TOLERANCE = 32, POSTER_MAX_MEAN = 1.5, POSTER_MAX_OFF = 0.01, POSTER_MAX_BLOCK = 16;
async function testPosterMatch(context) {
    const skinned = OBJECTS.find(o => o.kind === 'skinned'), still = OBJECTS.find(o => o.kind === 'static');
    const { width, height } = POSTER_SIZE;
    const verdict = (a, b) => {
        const d = compareImages(a, b, POSTER_TOLERANCE, { sheet: true });
        d.passes = d.mean <= POSTER_MAX_MEAN && d.fraction <= POSTER_MAX_OFF && d.worstBlock <= POSTER_MAX_BLOCK;
        d.text = `mean ${d.mean.toFixed(2)}, ${(100 * d.fraction).toFixed(2)}% of pixels off by > ${POSTER_TOLERANCE}, ` +
                 `worst 16x16 block ${d.worstBlock.toFixed(1)} ` +
                 `(bounds ${POSTER_MAX_MEAN}, ${100 * POSTER_MAX_OFF}%, ${POSTER_MAX_BLOCK})`;
        return d;
    };
    const keep = (name, d) => {
        const path = join(SHOTS, `${name}.png`);
        writeFileSync(path, writePng(d.sheet));
        return path;
    };
    for (const [o, cases, kind] of [[skinned, [[0, 30], [1, 30]], 'skinned'], [still, [[0, 30], [0, 40]], 'static']]) {
        if (!o) {
            skip(`the viewer at the poster camera draws the poster (${kind})`, `no ${kind} object was packed`);
            continue;
        }
        const { page, state } = await open(context, `/?object=${encodeURIComponent(o.id)}&decode=client`);
        if (!state.ready) {
            fail(`${o.id}: viewer at the poster camera`, `not ready: ${JSON.stringify(state.error)}`);
            await page.close();
            continue;
        }
        await page.evaluate(({ width, height }) => {
            const c = document.querySelector('w3dc-model').shadowRoot.getElementById('canvas');
            c.style.setProperty('width', `${width}px`, 'important');
            c.style.setProperty('height', `${height}px`, 'important');
        }, POSTER_SIZE);
        const views = [], posters = [];
        for (const [t, yaw] of cases) {
            await page.evaluate(([t, yaw]) => __w3dc.posterView(t, yaw), [t, yaw]);
            views.push(await canvasShot(page, `${o.id}-posterview-t${t}-yaw${yaw}`));
            const res = await fetch(`${BASE}/objects/${encodeURIComponent(o.id)}/poster.png?w=${width}&h=${height}&t=${t * 1000}`);
            const png = Buffer.from(await res.arrayBuffer());
            writeFileSync(join(SHOTS, `${o.id}-poster-t${t}.png`), png);
            posters.push(res.status === 200 ? readPng(png) : null);
        }
        for (let i = 0; i < cases.length; i++) {
            const [t, yaw] = cases[i], name = `${o.id}: the viewer at the poster camera (t ${t} s, yaw ${yaw}°) draws the poster`;
            if (yaw !== 30) continue;  // the server's posters are at yaw 30: the off-yaw view is a control
            const v = views[i], p = posters[i];
            if (!p || v.width !== width || v.height !== height) {
                fail(name, `poster ${p ? 'read' : 'not 200'}, canvas ${v.width}x${v.height} for ${width}x${height}`);
                continue;
            }
            const d = verdict(v, p);
            if (d.passes) pass(`${name}: ${d.text}`);
            else fail(name, `${d.text}; comparison (viewer | poster | difference): ${keep(`${o.id}-poster-compare-t${t}`, d)}`);
        }
        // The control: the second view against the first poster (another
        // time for the skinned object, another yaw for the static one).
        if (views[1] && posters[0] && views[1].width === width && views[1].height === height) {
            const [t, yaw] = cases[1], d = verdict(views[1], posters[0]);
            const name = `${o.id}: negative control: the viewer at t ${t} s, yaw ${yaw}° does not pass as the poster at t ${cases[0][0]} s, yaw ${cases[0][1]}°`;
            if (!d.passes) pass(`${name}: ${d.text}`);
            else fail(name, `${d.text}; comparison: ${keep(`${o.id}-poster-control`, d)}`);
        }
        await page.close();
    }
}

// The decoder engines: the C decoders compiled to WebAssembly by default,
// the JS decoders with ?engine=js, and the JS decoders again where the
// page's CSP forbids compiling WebAssembly (no 'wasm-unsafe-eval') and
// where the browser has no WebAssembly at all (removed from the page and
// the Worker: Chromium's --noexpose_wasm does not take here), on both
// paths.  Each draws the same picture and the pose of `w3dc pose`.
async function testEngines(context) {
    const o = OBJECTS.find(x => x.kind === 'skinned') || OBJECTS[0];
    const wasmBuilt = existsSync(new URL('../../www/wasm/decoders.js', import.meta.url));
    const run = async (ctx, query, name) => {
        const { page, errors, state } = await open(ctx, `/?object=${encodeURIComponent(o.id)}${query}`);
        let shot = null;
        if (state.ready) {
            await page.evaluate(t => __w3dc.seek(t), T_SHOT);
            shot = await canvasShot(page, `${o.id}-engine-${name}`);
            if (o.kind === 'skinned' && state.path === 'client') await poseMatches(page, o, `engine ${name}`);
        }
        await page.close();
        return { state, errors, shot };
    };
    const agree = (a, b) => a.shot && b.shot && diffImages(a.shot, b.shot).fraction < 0.005;
    const js = await run(context, '&decode=client&engine=js', 'js');
    check('?engine=js decodes with the JS decoders', js.state.ready && js.state.caps.engine === 'js' && !js.errors.length,
          `ready ${js.state.ready}, caps ${JSON.stringify(js.state.caps)}, errors ${js.errors.join(' | ')}`);
    if (!wasmBuilt) {
        skip('the default engine is WebAssembly', 'no www/wasm/decoders.js: the wasm32 toolchain was not there at make time');
    } else {
        const wasm = await run(context, '&decode=client', 'wasm');
        check('the default engine is WebAssembly and draws as the JS decoders', wasm.state.ready &&
              wasm.state.caps.engine === 'wasm' && !wasm.errors.length && agree(wasm, js),
              `ready ${wasm.state.ready}, caps ${JSON.stringify(wasm.state.caps)}, errors ${wasm.errors.join(' | ')}`);
    }
    const www = `${BASE}/www/**`;
    await context.route(www, async route => {
        const res = await route.fetch();
        const headers = res.headers();
        if (headers['content-security-policy'])
            headers['content-security-policy'] = headers['content-security-policy'].replace(/ ?'wasm-unsafe-eval'/g, '');
        await route.fulfill({ response: res, headers });
    });
    const csp = await run(context, '&decode=client', 'csp');
    await context.unroute(www);
    check('a CSP without wasm-unsafe-eval falls back to the JS decoders', csp.state.ready &&
          csp.state.caps.engine === 'js' && /WebAssembly/.test(csp.state.caps.failures.wasm || '') && agree(csp, js),
          `ready ${csp.state.ready}, caps ${JSON.stringify(csp.state.caps)}`);
    const b = await launch();
    try {
        await b.context.addInitScript(() => { delete globalThis.WebAssembly; });
        await b.context.route(`${BASE}/www/js/worker.js*`, async route => {  // (its query says what to load)
            const res = await route.fetch();
            await route.fulfill({ response: res, body: 'delete globalThis.WebAssembly;\n' + await res.text() });
        });
        for (const path of ['client', 'server']) {
            const bare = await run(b.context, `&decode=${path}`, `nowasm-${path}`);
            check(`without WebAssembly the ${path} path draws${path === 'client' ? ' with the JS decoders' : ''}`,
                  bare.state.ready && bare.state.path === path && !bare.errors.length && agree(bare, js) &&
                  (path === 'server' || bare.state.caps.engine === 'js'),
                  `ready ${bare.state.ready}, path ${bare.state.path}, caps ${JSON.stringify(bare.state.caps)}, ` +
                  `errors ${bare.errors.join(' | ')}`);
        }
    } finally {
        await b.close();
    }
}

async function testPoster() {
    const skinned = OBJECTS.find(o => o.kind === 'skinned') || OBJECTS[0];
    const poster = await fetch(`${BASE}/objects/${encodeURIComponent(skinned.id)}/poster.png?w=64&h=64`, { method: 'HEAD' });
    if ([404, 501].includes(poster.status))
        return skip('without WebGL the poster is shown', `the server answers ${poster.status} for the poster`);
    const b = await launch(['--disable-webgl', '--disable-webgl2', '--disable-3d-apis']);
    try {
        const { page, state } = await open(b.context, `/?object=${encodeURIComponent(skinned.id)}`);
        const shown = state.ready && await page.evaluate(() => {
            const root = document.querySelector('w3dc-model').shadowRoot, img = root.getElementById('poster');
            return !img.hidden && img.naturalWidth > 0 && root.getElementById('canvas').hidden;
        });
        await page.screenshot({ path: join(SHOTS, 'poster-no-webgl.png') });
        check('without WebGL the poster is shown', state.ready && state.path === 'poster' && shown,
              `ready ${state.ready}, path ${state.path}, poster shown ${shown}, error ${JSON.stringify(state.error)}`);
        // In the stage's aspect: the server keeps a sixteenth of the long side.
        const fit = await page.evaluate(() => {
            const host = document.querySelector('w3dc-model'), img = host.shadowRoot.getElementById('poster');
            return { pw: img.naturalWidth, ph: img.naturalHeight, sw: host.clientWidth, sh: host.clientHeight };
        });
        const shape = (w, h) => Math.min(w, h) / Math.max(w, h);
        check('without WebGL the poster has the stage\'s aspect',
              fit.sw !== fit.sh && (fit.pw > fit.ph) === (fit.sw > fit.sh) &&
              Math.abs(shape(fit.pw, fit.ph) - shape(fit.sw, fit.sh)) <= 1 / 32 + 1 / Math.max(fit.pw, fit.ph),
              `poster ${fit.pw}x${fit.ph}, stage ${fit.sw}x${fit.sh}`);
        await page.close();
    } finally {
        await b.close();
    }
}

const b = await launch();
try {
    await testCatalog(b.context);
    await testPaths(b.context);
    await testFallbacks(b.context);
    await testEngines(b.context);
    await testPosterMatch(b.context);
} catch (e) {
    fail('browser run', e.stack || e.message);
} finally {
    await b.close();
}
try {
    await testPoster();
} catch (e) {
    fail('poster run', e.stack || e.message);
}
process.exit(failures ? 1 : 0);

// W3DCLoader (www/js/three/W3DCLoader.js) in an integrator's page: three.js
// r170 from npm (tests/browser/node_modules/three) and the page
// three/page.html, both served by this script's own node:http server on
// an origin of its own (127.0.0.1:W3DC_PAGE_PORT: Chromium's Private
// Network Access keeps a page of a public origin from loopback servers),
// the loader and the packages from the w3dc-server on another (CORS: run.sh
// sets cors.origins to this one).  Per object: it renders (pixels that are not the
// background, and colour among them), its clip plays, and three.js's own
// skinning of the loaded SkinnedMesh (applyBoneTransform, the AnimationMixer
// at 5 times) equals `w3dc pose` within float tolerance, on both decode
// paths; a missing package rejects loadAsync with what and why.
//
// Environment: W3DC_URL (the server), W3DC_SHOTS (screenshot folder),
// W3DC_OBJECTS ("id:kind ..."), W3DC_PAGE_PORT (the page's), W3DC_POSE (a command printing `w3dc pose`
// output for OBJECT and TIME, or empty), CHROMIUM.
import { readFileSync, writeFileSync } from 'node:fs';
import { createServer } from 'node:http';
import { execFileSync } from 'node:child_process';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { launch, check, out } from './harness.mjs';
import { readPng, diffImages } from './png.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const BASE = process.env.W3DC_URL;
const SHOTS = process.env.W3DC_SHOTS;
const POSE = process.env.W3DC_POSE || '';
const OBJECTS = (process.env.W3DC_OBJECTS || '').split(/\s+/).filter(Boolean).map(s => s.split(':')[0]);
const PORT = Number(process.env.W3DC_PAGE_PORT);
const ORIGIN = `http://127.0.0.1:${PORT}`;
const READY_MS = 90000;
// Times of the clips (CesiumMan's lasts 2 s, the milk truck's 1.25 s and
// loops): on output frames, between them, and past the end.
const TIMES = [0, 0.3, 0.77, 1.1, 2.6];

const FILES = {
    '/page.html': [join(here, 'three', 'page.html'), 'text/html'],
    '/three.module.js': [join(here, 'node_modules', 'three', 'build', 'three.module.js'), 'text/javascript'],
};

async function open(context, id, decode) {
    const page = await context.newPage();
    const errors = [];
    page.on('console', m => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', e => errors.push(e.message));
    // The server path goes through a decoder set given to the loader.
    const q = new URLSearchParams({ server: BASE, object: id, decode, ...(decode === 'server' ? { wrap: 1 } : {}) });
    await page.goto(`${ORIGIN}/page.html?${q}`);
    try {
        await page.waitForFunction(() => window.__page && (window.__page.ready || window.__page.error),
                                   null, { timeout: READY_MS });
    } catch (e) {
        return { page, errors, state: { ready: false, error: e.message.split('\n')[0] } };
    }
    return { page, errors, state: await page.evaluate(() => ({ ...window.__page })) };
}

async function shot(page, name) {
    const url = await page.evaluate(() => window.__page.shot());
    const png = Buffer.from(url.slice(url.indexOf(',') + 1), 'base64');
    writeFileSync(join(SHOTS, name + '.png'), png);
    return readPng(png);
}

// Of the pixels where a and the background differ: the fraction whose
// channels spread by more than 40 of 255 (coloured, not grey).
function colourFraction(img, bg) {
    let model = 0, coloured = 0;
    for (let i = 0; i < img.width * img.height; i++) {
        const [r, g, b] = img.data.subarray(4 * i, 4 * i + 3), [R, G, B] = bg.data.subarray(4 * i, 4 * i + 3);
        if (Math.abs(r - R) + Math.abs(g - G) + Math.abs(b - B) <= 48) continue;
        model++;
        if (Math.max(r, g, b) - Math.min(r, g, b) > 40) coloured++;
    }
    return model ? coloured / model : 0;
}

function diagonal(p) {
    const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < p.length; i += 3)
        for (let k = 0; k < 3; k++) { min[k] = Math.min(min[k], p[i + k]); max[k] = Math.max(max[k], p[i + k]); }
    return Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]);
}

async function testObject(context, id, decode) {
    const name = `three ${id} ${decode}`;
    const { page, errors, state } = await open(context, id, decode);
    check(`${name}: loads`, state.ready, JSON.stringify(state.error));
    if (!state.ready) return page.close();
    const skinned = state.meshes.filter(m => m.skinned).length;
    check(`${name}: ${state.meshes.length} meshes, ${skinned} skinned, clips ${state.clips.join(',')}`,
          skinned === 1 && state.clips.length >= 1, JSON.stringify(state));
    const p = state.progress || {};
    check(`${name}: onProgress reached ${p.loaded} of ${p.total} files`, p.total >= 3 && p.loaded === p.total,
          JSON.stringify(p));
    if (decode === 'server')
        check(`${name}: decoded by the decoder set given (${state.decoded} shapes)`,
              state.decoded >= 1 && state.decoded <= state.meshes.length, `${state.decoded} decodeShape calls`);
    if (decode === 'client') {
        await page.evaluate(() => window.__page.seek(0.55));
        const img = await shot(page, `three-${id}`);
        await page.evaluate(() => window.__page.setModelVisible(false));
        const bg = await shot(page, `three-${id}-background`);
        await page.evaluate(() => window.__page.setModelVisible(true));
        const cover = diffImages(img, bg).fraction, colour = colourFraction(img, bg);
        check(`${name}: drawn (${(100 * cover).toFixed(1)}% of the canvas)`, cover > 0.02 && cover < 0.9,
              `${(100 * cover).toFixed(2)}% of the canvas differs from the background`);
        check(`${name}: in colour (${(100 * colour).toFixed(1)}% of its pixels)`, colour > 0.05,
              `${(100 * colour).toFixed(2)}% of the model's pixels are coloured`);
        const t0 = await page.evaluate(() => { window.__page.play(); return window.__page.time(); });
        let advanced = true;
        try {
            await page.waitForFunction(t => window.__page.time() > t, t0, { timeout: 30000 });
        } catch { advanced = false; }
        check(`${name}: the clip plays in the AnimationMixer`, advanced, `mixer time stays ${t0}`);
    }
    for (const t of TIMES) {
        const test = `${name}: three.js skinning equals w3dc pose at t=${t}`;
        if (!POSE) {
            out(`skip ${test}: no \`w3dc pose\` in $W3DC_BIN`);
            continue;
        }
        const mine = await page.evaluate(time => { window.__page.seek(time); return window.__page.skinnedPositions(); }, t);
        const ref = execFileSync('/bin/sh', ['-c', POSE, 'pose', id, String(t)], { maxBuffer: 1 << 28 }).toString()
            .trim().split(/\s+/).map(Number);
        if (!mine || ref.length !== mine.length) {
            check(test, false, `${ref.length / 3} reference vertices, ${mine ? mine.length / 3 : 'no'} skinned`);
            continue;
        }
        const size = diagonal(ref);
        let worst = 0;
        for (let i = 0; i < ref.length; i++) worst = Math.max(worst, Math.abs(ref[i] - mine[i]));
        check(`${test} (max ${worst.toExponential(2)}, size ${size.toFixed(3)})`, worst <= 1e-4 * size,
              `max difference ${worst.toExponential(3)}, model size ${size.toFixed(4)}`);
    }
    check(`${name}: no console errors`, errors.length === 0, errors.join(' | '));
    await page.close();
}

const site = createServer((req, res) => {
    const file = FILES[new URL(req.url, ORIGIN).pathname];
    res.writeHead(file ? 200 : 404, { 'Content-Type': file ? file[1] : 'text/plain' });
    res.end(file ? readFileSync(file[0]) : 'not here');
});
await new Promise((ok, err) => site.once('error', err).listen(PORT, '127.0.0.1', ok));
const browser = await launch();
try {
    for (const id of OBJECTS)
        for (const decode of ['client', 'server']) await testObject(browser.context, id, decode);
    // An object the server does not have: loadAsync rejects, saying what.
    const { page, state } = await open(browser.context, 'no-such-object', 'client');
    check(`three: a missing package rejects loadAsync (${state.error})`,
          !state.ready && /the package \(.*no-such-object\.json\): HTTP 404/.test(state.error || ''), JSON.stringify(state));
    await page.close();
} finally {
    await browser.close();
    site.close();
}

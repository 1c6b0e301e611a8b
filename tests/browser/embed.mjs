// Browser tests of <w3dc-model> (www/js/element.js) in a page that is not
// ours: a plain HTML page served by this script's own HTTP server, on
// another origin than the w3dc-server (run.sh grants it in cors.origins),
// with two elements (a skinned object playing its clip, a static one with
// its poster first and a --stage of the page's) and one for an object the
// server does not have.
//
// Environment: W3DC_URL (the server), W3DC_PAGE_PORT (the port of the page
// server: http://127.0.0.1:PORT is the granted origin; the same page at
// http://localhost:PORT is not granted), W3DC_SKINNED and W3DC_STATIC
// (object ids), W3DC_SHOTS (screenshot folder), CHROMIUM.

import { createServer } from 'node:http';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { launch, check, out } from './harness.mjs';
import { readPng, diffImages } from './png.mjs';

const BASE = process.env.W3DC_URL;
const PORT = Number(process.env.W3DC_PAGE_PORT);
const SKINNED = process.env.W3DC_SKINNED, STATIC = process.env.W3DC_STATIC;
const SHOTS = process.env.W3DC_SHOTS;
const READY_MS = 90000;  // SwiftShader on a loaded machine compiles slowly

// Someone's page: one script tag, the elements, and a listener that keeps
// every event the elements fire.
const PAGE = `<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>A page with two models</title><link rel="icon" href="data:,">
<style>body { margin: 16px; background: #fff; font-family: serif; } w3dc-model { display: inline-block; width: 290px; height: 218px; }</style>
<script type="module" src="${BASE}/www/js/element.js"></script>
</head><body>
<h1>Two models</h1>
<w3dc-model id="skinned" server="${BASE}" object="${SKINNED}" decode="client" autoplay camera-controls></w3dc-model>
<w3dc-model id="static" server="${BASE}" object="${STATIC}" decode="client" poster style="--stage: #2a4060"></w3dc-model>
<w3dc-model id="missing" server="${BASE}" object="no-such-object"></w3dc-model>
<script>
window.events = [];
for (const el of document.querySelectorAll('w3dc-model'))
    for (const type of ['load', 'error', 'progress'])
        el.addEventListener(type, e => window.events.push({ id: el.id, type, detail: e.detail }));
</script>
</body></html>`;

const server = createServer((req, res) => {
    if (req.url !== '/') {
        res.writeHead(404).end();
        return;
    }
    res.writeHead(200, { 'Content-Type': 'text/html; charset=utf-8' }).end(PAGE);
});
await new Promise((resolve, reject) => server.once('error', reject).listen(PORT, '127.0.0.1', resolve));

// The canvas of element id: the model drawn at t seconds, then the
// background alone; returns the fraction of pixels that differ.
async function drawn(page, id, t) {
    const shot = async name => {
        const url = await page.evaluate(id => document.getElementById(id).state.snapshot(), id);
        const png = Buffer.from(url.slice(url.indexOf(',') + 1), 'base64');
        writeFileSync(join(SHOTS, `embed-${name}.png`), png);
        return readPng(png);
    };
    await page.evaluate(([id, t]) => document.getElementById(id).state.seek(t), [id, t]);
    const model = await shot(id);
    await page.evaluate(id => document.getElementById(id).state.setModelVisible(false), id);
    const empty = await shot(`${id}-background`);
    await page.evaluate(id => document.getElementById(id).state.setModelVisible(true), id);
    return diffImages(model, empty).fraction;
}

let browser = null;
try {
    browser = await launch();
    const page = await browser.context.newPage();
    const errors = [], requests = [];
    page.on('console', m => {
        if (m.type() === 'error') errors.push(m.text() + (m.location().url ? ` (${m.location().url})` : ''));
    });
    page.on('pageerror', e => errors.push(e.message));
    page.on('request', r => requests.push(r.url()));
    const origin = `http://127.0.0.1:${PORT}`;
    await page.goto(`${origin}/`);
    const settled = await page.waitForFunction(() => ['skinned', 'static', 'missing'].every(id => {
        const s = document.getElementById(id).state;
        return s && (s.ready || s.error);
    }), null, { timeout: READY_MS }).then(() => true, () => false);
    const states = await page.evaluate(() => Object.fromEntries(['skinned', 'static', 'missing'].map(id => {
        const s = document.getElementById(id).state;
        return [id, s && { ready: s.ready, path: s.path, error: s.error, where: s.stats && s.stats.decodeWhere,
                           stageColour: s.stageColour }];
    })));
    check('embed: both elements get ready on a page of another origin', settled && states.skinned.ready && states.static.ready,
          JSON.stringify(states));
    const events = await page.evaluate(() => window.events);
    const fired = (id, type) => events.filter(e => e.id === id && e.type === type);
    check('embed: both fire load', fired('skinned', 'load').length === 1 && fired('static', 'load').length === 1 &&
          fired('skinned', 'load')[0].detail.path === 'client',
          JSON.stringify(events.filter(e => e.type === 'load')));
    const last = fired('skinned', 'progress').pop();
    check('embed: progress counts the bytes up to the total', last && last.detail.total > 0 && last.detail.loaded === last.detail.total,
          JSON.stringify(last));
    const missing = fired('missing', 'error');
    check('embed: an unknown object fires error', missing.length === 1 && missing[0].detail.what === 'manifest' &&
          /404/.test(missing[0].detail.message) && fired('missing', 'load').length === 0, JSON.stringify(missing));

    // One decode Worker for the page, and both elements decoded in it.
    const workers = page.workers().length;
    check('embed: the elements share one decode Worker', workers === 1 &&
          states.skinned.where === 'client Worker' && states.static.where === 'client Worker',
          `${workers} Workers; decoded in ${states.skinned.where} and ${states.static.where}`);
    // The first frames clear to the element's --stage: the page's (static)
    // or, where the page sets none, the element's own.
    check('embed: the model\'s first frames sit on the element\'s --stage',
          states.static.stageColour === 'rgb(42, 64, 96)' && states.skinned.stageColour === 'rgb(23, 27, 37)',
          `static ${states.static.stageColour}, skinned ${states.skinned.stageColour}`);
    // ... in the element's aspect (290x218 in PAGE), in the size the server
    // rounds it to (a sixteenth of the long side), so that a cache in front
    // of the server keeps one entry per aspect.
    const poster = `${BASE}/objects/${encodeURIComponent(STATIC)}/poster.png?`;
    const asked = requests.filter(r => r.startsWith(poster)).map(r => new URL(r).searchParams);
    const sixteenths = asked.length && 16 * asked[0].get('h') / asked[0].get('w');
    check('embed: the poster attribute asks for the server\'s poster, in the element\'s aspect',
          asked.length === 1 && Math.abs(asked[0].get('h') / asked[0].get('w') - 218 / 290) <= 1 / 32 &&
          Number.isInteger(sixteenths),
          `requests for ${poster}: ${asked.map(q => q.toString()).join(', ') || 'none'}`);

    // The skinned one plays its clip (autoplay): its frame advances.
    const clip = await page.evaluate(() => ({ clips: document.getElementById('skinned').clips, clip: document.getElementById('skinned').clip }));
    const before = await page.evaluate(() => { const s = document.getElementById('skinned').state; return { frame: s.frame, time: s.time }; });
    const advanced = await page.waitForFunction(b => {
        const s = document.getElementById('skinned').state;
        return s.frame !== b.frame && s.time !== b.time;
    }, before, { timeout: 30000 }).then(() => true, () => false);
    check('embed: the skinned element plays its clip', advanced && clip.clips.length > 0 && clip.clip === clip.clips[0],
          `frame ${before.frame}, advanced ${advanced}, clips ${JSON.stringify(clip)}`);

    for (const [id, t] of [['skinned', 0.55], ['static', 0]]) {
        const fraction = states[id].ready ? await drawn(page, id, t) : 0;
        check(`embed: the ${id} element draws its model`, fraction > 0.02 && fraction < 0.9,
              `${(100 * fraction).toFixed(2)}% of the canvas differs from the background`);
    }
    // A new object attribute loads that object: in the element that
    // failed, and in one that was drawing (its view stopped, its context
    // released without an error).
    await page.evaluate(id => ['missing', 'static'].forEach(e => document.getElementById(e).setAttribute('object', id)), SKINNED);
    const reloaded = await page.waitForFunction(() => ['missing', 'static'].every(id => document.getElementById(id).state.ready),
                                                null, { timeout: READY_MS }).then(() => true, () => false);
    const after = await page.evaluate(() => Object.fromEntries(['missing', 'static'].map(id => {
        const el = document.getElementById(id);
        return [id, { events: window.events.filter(e => e.id === id && e.type !== 'progress').map(e => e.type).join(' '),
                      error: el.state.error, panel: !el.shadowRoot.getElementById('error-panel').hidden }];
    })));
    check('embed: a new object attribute loads that object', reloaded && !after.missing.error && !after.missing.panel &&
          after.missing.events === 'error load' && after.static.events === 'load load', JSON.stringify(after));
    await page.screenshot({ path: join(SHOTS, 'embed-page.png') });
    const others = errors.filter(e => !e.includes('no-such-object'));
    check('embed: no console errors but the unknown object\'s', others.length === 0, others.join(' | '));
    await page.close();

    // The control: the same page on an origin the server does not grant
    // (localhost is not 127.0.0.1) gets no element at all.
    const denied = await browser.context.newPage();
    try {
        await denied.goto(`http://localhost:${PORT}/`);
        await denied.waitForLoadState('load');
        const defined = await denied.evaluate(() => !!customElements.get('w3dc-model'));
        check('embed: a page of an origin not in cors.origins cannot load the element', !defined, 'the element was defined');
    } catch (e) {
        out(`skip embed: the ungranted origin: ${e.message.split('\n')[0]}`);
    }
    await denied.close();
} catch (e) {
    check('embed: the cases ran', false, e.stack || e.message);
} finally {
    if (browser) await browser.close();
    server.close();
}

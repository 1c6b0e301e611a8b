// Browser cases of live clips (docs/HTTP.md "Streaming"; www/js/liveplay.js):
// a `w3dc live --loop` publisher on the server run.sh started, and
// /?object=ID&live=CLIP in Chromium.  The page gets ready, the live frame
// count grows, the pose drawn changes from one moment to the next and
// nothing is logged as an error.  Prints ok/FAIL/skip lines; run.sh counts
// them.
//
// Environment: W3DC_URL (the server, its live.token W3DC_LIVE_TOKEN), W3DC
// (the w3dc binary), W3DC_LIVE_TOKEN, W3DC_PACKAGE (a skinned package's
// JSON, its folder name being the object id), CHROMIUM.

import { readFileSync } from 'node:fs';
import { spawn } from 'node:child_process';
import { basename, dirname } from 'node:path';
import { check, launch, out, sleep } from './harness.mjs';

const BASE = process.env.W3DC_URL, PKG = process.env.W3DC_PACKAGE;
const READY_MS = 90000;  // SwiftShader on a loaded machine compiles slowly

// Polls fn (async, returning a value or null) until it gives a value.
async function until(fn, ms) {
    for (const end = Date.now() + ms; Date.now() < end; await sleep(100)) {
        const v = await fn();
        if (v) return v;
    }
    return null;
}

const id = basename(dirname(PKG));
const clip = JSON.parse(readFileSync(PKG, 'utf8')).object.shapes
    .map(s => s.animation && s.animation.bba_streams && s.animation.bba_streams[0]).find(Boolean);
if (!clip) {
    out(`skip live: ${PKG} has no clip`);
    process.exit(0);
}
let publisherLog = '';
const publish = () => {
    const p = spawn(process.env.W3DC, ['live', PKG, '--clip', clip.name, '--url', BASE,
                                       '--token', process.env.W3DC_LIVE_TOKEN, '--loop'],
                    { stdio: ['ignore', 'ignore', 'pipe'] });
    p.stderr.on('data', d => { publisherLog += d; });
    return p;
};
let publisher = publish();

let browser = null;
try {
    const listed = await until(async () => {
        const r = await fetch(`${BASE}/live/`).then(a => a.json()).catch(() => null);
        return r && r.streams.some(s => s.id === id && s.clip === clip.name && s.frames > 0);
    }, 20000);
    check('live: the publisher is listed in /live/', listed, publisherLog.trim() || 'not listed after 20 s');

    browser = await launch();
    const page = await browser.context.newPage();
    const errors = [];
    page.on('console', m => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', e => errors.push(e.message));
    await page.goto(`${BASE}/?object=${encodeURIComponent(id)}&live=${encodeURIComponent(clip.name)}`);
    await page.waitForFunction(() => window.__w3dc && (window.__w3dc.ready || window.__w3dc.error),
                               null, { timeout: READY_MS }).catch(() => {});
    const state = await page.evaluate(() => ({ ready: __w3dc.ready, error: __w3dc.error }));
    check('live: the page gets ready', state.ready && !state.error, JSON.stringify(state.error));

    const count = () => page.evaluate(() => (__w3dc.live ? __w3dc.live.frames : 0));
    const first = await until(async () => (await count()) > 0 && count(), 20000);
    check('live: frames arrive', first > 0, 'no live frame in 20 s');
    // Paused, the packaged clip stands still: only the live frames move it.
    await page.evaluate(() => __w3dc.seek(0));
    const a = await page.evaluate(() => __w3dc.skinnedPositions());
    const label = await page.evaluate(() => document.getElementById('clock').textContent);
    check('live: the controls say LIVE', /^LIVE/.test(label), `clock reads "${label}"`);
    const later = await until(async () => { const n = await count(); return n > first && n; }, 20000);
    check('live: the frame count grows', later > first, `stuck at ${first}`);
    // The drawn pose follows the frames: another moment, other positions.
    const moved = await until(async () => {
        const b = await page.evaluate(() => __w3dc.skinnedPositions());
        return b.some((v, i) => Math.abs(v - a[i]) > 1e-4);
    }, 20000);
    check('live: the pose drawn changes over time', moved, 'skinnedPositions stayed the same for 20 s');
    check('live: no console errors', errors.length === 0, errors.join(' | '));

    // The publisher goes and comes back: the page reconnects and goes on.
    const exited = new Promise(r => publisher.once('exit', r));
    publisher.kill('SIGTERM');
    await exited;
    const said = await until(async () => {
        const t = await page.evaluate(() => document.getElementById('clock').textContent);
        return /^live stream ended · retrying in \d+ s$/.test(t) && t;
    }, 20000);
    check('live: the page says the stream ended and that it retries, not a frozen LIVE', said,
          await page.evaluate(() => document.getElementById('clock').textContent));
    const before = await count();
    publisher = publish();
    const resumed = await until(async () => {
        const l = await page.evaluate(() => __w3dc.live);
        return l.connects > 1 && l.frames > before && l;
    }, 30000);
    check('live: reconnects and resumes after the stream ends', resumed,
          JSON.stringify(await page.evaluate(() => __w3dc.live)));
} catch (e) {
    check('live: the cases ran', false, e.message.split('\n')[0]);
} finally {
    if (browser) await browser.close();
    publisher.kill('SIGTERM');
}

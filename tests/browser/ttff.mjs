// Time to first frame, cold, for bench/browser.sh: every object in the
// viewer on both decode paths and, when THREE_URL is set, the same model as
// glTF + Draco in three.js (bench/three/).  Each run is a fresh browser
// context (an empty HTTP cache); the three sides alternate within a run, so
// that a busy spell of the host falls on all of them.  One row per object:
// medians of RUNS, and the ratios to three.js.
//
// Environment: W3DC_URL, W3DC_OBJECTS ("id ..."), THREE_URL, RUNS (default
// 3), CHROMIUM.

import { chromium } from 'playwright-core';

const BASE = process.env.W3DC_URL, THREE = process.env.THREE_URL;
const OBJECTS = (process.env.W3DC_OBJECTS || '').split(/\s+/).filter(Boolean);
const RUNS = Number(process.env.RUNS || 3);
const FLAGS = ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox',
               '--disable-background-networking', '--disable-component-update', '--disable-sync',
               '--no-first-run', '--disable-quic'];
const SIDES = [
    ...(THREE ? [{ name: 'three', url: id => `${THREE}/?model=${encodeURIComponent(id)}` }] : []),
    { name: 'client', url: id => `${BASE}/?object=${encodeURIComponent(id)}&decode=client` },
    { name: 'server', url: id => `${BASE}/?object=${encodeURIComponent(id)}&decode=server` },
];

const median = xs => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
                                        headless: true, args: FLAGS });

// One cold load: { ttff, decodeMs, engine } or { error }.
async function load(url) {
    const context = await browser.newContext({ viewport: { width: 800, height: 600 } });
    const page = await context.newPage();
    try {
        await page.goto(url);
        // Polled with evaluate, not waitForFunction: that one first puts
        // playwright's injected script (330 KB) into the page, whose
        // evaluation (21 ms of the page's thread in a Chrome trace) then
        // falls inside the load being timed, on either side.
        const deadline = Date.now() + 300000;
        while (!await page.evaluate(() => {
            const w = window.__w3dc || window.__three;
            return Boolean(w && (w.error || (w.stats || w).ttffMs));
        })) {
            if (Date.now() > deadline) throw new Error('no first frame in 300 s');
            await new Promise(resolve => setTimeout(resolve, 50));
        }
        // The viewer's decode time is set once every stream is in, after
        // the first frame (the time taken is not the measure: ttffMs is).
        while (Date.now() < deadline && await page.evaluate(() => window.__w3dc && !window.__w3dc.ready && !window.__w3dc.error))
            await new Promise(resolve => setTimeout(resolve, 50));
        return await page.evaluate(() => {
            const w = window.__w3dc || window.__three, s = w.stats || w;
            if (w.error) return { error: w.error.message || String(w.error) };
            return { ttff: s.ttffMs, decodeMs: s.decodeMs || 0, engine: w.caps ? w.caps.engine : '' };
        });
    } catch (e) {
        return { error: e.message.split('\n')[0] };
    } finally {
        await context.close();
    }
}

const pad = (s, n) => String(s).padEnd(n), num = (s, n) => String(s).padStart(n);
console.log(`${pad('object', 20)}${SIDES.map(s => num(`${s.name} ms`, 14)).join('')}` +
            `${num('client decode', 15)}${num('engine', 8)}`);
let failed = 0;
for (const id of OBJECTS) {
    const runs = Object.fromEntries(SIDES.map(s => [s.name, []]));
    for (let i = 0; i < RUNS; i++) {
        for (const side of SIDES) {
            const r = await load(side.url(id));
            if (r.error) {
                console.log(`${pad(id, 20)}${side.name} failed: ${r.error}`);
                failed++;
            } else {
                runs[side.name].push(r);
            }
        }
    }
    const ms = name => runs[name].length ? median(runs[name].map(r => r.ttff)) : NaN;
    const cells = SIDES.map(s => {
        const t = ms(s.name), ratio = THREE && s.name !== 'three' ? ` ${(t / ms('three')).toFixed(2)}x` : '';
        return num(`${t.toFixed(0)}${ratio}`, 14);
    });
    const client = runs.client;
    console.log(`${pad(id, 20)}${cells.join('')}${num(client.length ? median(client.map(r => r.decodeMs)).toFixed(1) : '-', 15)}` +
                `${num(client.length ? client[0].engine : '-', 8)}`);
}
await browser.close();
process.exit(failed ? 1 : 0);

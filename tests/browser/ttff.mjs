// Time to first frame, cold, for bench/browser.sh: every object in the
// viewer on both decode paths and, when THREE_URL is set, the same model as
// glTF + Draco in three.js (bench/three/).  Each run is a fresh browser
// context (an empty HTTP cache); the three sides alternate within a run, so
// that a busy spell of the host falls on all of them.  One row per object:
// medians of RUNS, and the ratios to three.js; then the same for the CPU
// time the whole browser (all its processes) spent from navigation to the
// first frame, which neighbours on a shared host move less than wall time.
// Each window first opens about:blank, and the load is timed once the
// browser is idle again (settle.mjs says why).
//
// Environment: W3DC_URL, W3DC_OBJECTS ("id ..."), THREE_URL, RUNS (default
// 3), CHROMIUM.

import { chromium } from 'playwright-core';
import { MARK, browserCpu, spent, idle, sleep } from './settle.mjs';

const BASE = process.env.W3DC_URL, THREE = process.env.THREE_URL;
const OBJECTS = (process.env.W3DC_OBJECTS || '').split(/\s+/).filter(Boolean);
const RUNS = Number(process.env.RUNS || 3);
const FLAGS = ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox',
               '--disable-background-networking', '--disable-component-update', '--disable-sync',
               '--no-first-run', '--disable-quic', MARK];  // (MARK: settle.mjs)
const SIDES = [
    ...(THREE ? [{ name: 'three', url: id => `${THREE}/?model=${encodeURIComponent(id)}` }] : []),
    { name: 'client', url: id => `${BASE}/?object=${encodeURIComponent(id)}&decode=client` },
    { name: 'server', url: id => `${BASE}/?object=${encodeURIComponent(id)}&decode=server` },
];

const median = xs => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
                                        headless: true, args: FLAGS });

// One cold load: { ttff, cpuMs, decodeMs, engine } or { error }.
async function load(url) {
    const context = await browser.newContext({ viewport: { width: 800, height: 600 } });
    const page = await context.newPage();
    try {
        await page.goto('about:blank');
        await idle();
        const before = browserCpu();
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
            await sleep(50);
        }
        const cpuMs = spent(before, browserCpu());
        // The viewer's decode time is set once every stream is in, after
        // the first frame (the time taken is not the measure: ttffMs is).
        while (Date.now() < deadline && await page.evaluate(() => window.__w3dc && !window.__w3dc.ready && !window.__w3dc.error))
            await sleep(50);
        return await page.evaluate(() => {
            const w = window.__w3dc || window.__three, s = w.stats || w;
            if (w.error) return { error: w.error.message || String(w.error) };
            return { ttff: s.ttffMs, decodeMs: s.decodeMs || 0, engine: w.caps ? w.caps.engine : '' };
        }).then(r => ({ ...r, cpuMs }));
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
const cpuRows = [];
// One row's cells: each side's median of field, with its ratio to three.js.
const row = (runs, field) => {
    const at = name => runs[name].length ? median(runs[name].map(r => r[field])) : NaN;
    return SIDES.map(s => {
        const t = at(s.name), ratio = THREE && s.name !== 'three' ? ` ${(t / at('three')).toFixed(2)}x` : '';
        return num(`${t.toFixed(0)}${ratio}`, 14);
    }).join('');
};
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
    const client = runs.client;
    console.log(`${pad(id, 20)}${row(runs, 'ttff')}${num(client.length ? median(client.map(r => r.decodeMs)).toFixed(1) : '-', 15)}` +
                `${num(client.length ? client[0].engine : '-', 8)}`);
    cpuRows.push(`${pad(id, 20)}${row(runs, 'cpuMs')}`);
}
console.log(`== browser: CPU time of all the browser's processes, navigation to first frame (median of ${RUNS})`);
console.log(`${pad('object', 20)}${SIDES.map(s => num(`${s.name} ms`, 14)).join('')}`);
for (const r of cpuRows) console.log(r);
await browser.close();
process.exit(failed ? 1 : 0);

// Time to first frame, cold, for bench/browser.sh: every object in the
// viewer on both decode paths and, when THREE_URL is set, the same model as
// glTF + Draco in three.js (bench/three/).  Each run is a fresh browser
// context (an empty HTTP cache); the three sides alternate within a run, so
// that a busy spell of the host falls on all of them.  One row per object:
// medians of RUNS, and the ratios to three.js; then the same for the CPU
// time the whole browser (all its processes) spent from navigation to the
// first frame, which neighbours on a shared host move less than wall time.
//
// A fresh context is a new window, whose first navigation makes Chromium
// build its own browser UI in a renderer of its own (the omnibox popup's
// WebUI: 250-300 ms of CPU in a trace, while the page loads).  A visitor's
// window has that already, so each window first opens about:blank and the
// load is timed once the browser is idle again.
//
// Environment: W3DC_URL, W3DC_OBJECTS ("id ..."), THREE_URL, RUNS (default
// 3), CHROMIUM.

import { readFileSync, readdirSync } from 'node:fs';
import { chromium } from 'playwright-core';

const BASE = process.env.W3DC_URL, THREE = process.env.THREE_URL;
const OBJECTS = (process.env.W3DC_OBJECTS || '').split(/\s+/).filter(Boolean);
const RUNS = Number(process.env.RUNS || 3);
// (The last switch, unknown to Chromium, marks this browser's process.)
const MARK = `--w3dc-ttff=${process.pid}`;
const FLAGS = ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox',
               '--disable-background-networking', '--disable-component-update', '--disable-sync',
               '--no-first-run', '--disable-quic', MARK];
const SIDES = [
    ...(THREE ? [{ name: 'three', url: id => `${THREE}/?model=${encodeURIComponent(id)}` }] : []),
    { name: 'client', url: id => `${BASE}/?object=${encodeURIComponent(id)}&decode=client` },
    { name: 'server', url: id => `${BASE}/?object=${encodeURIComponent(id)}&decode=server` },
];

const median = xs => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
                                        headless: true, args: FLAGS });

// CPU time of the browser's processes so far, pid -> ms (/proc/PID/stat's
// utime + stime, in ticks of 10 ms: Linux's USER_HZ): the marked process
// and its descendants (the zygote's renderers, the GPU process, services).
const TICK_MS = 10;
let browserPid = 0;
function browserCpu() {
    const procs = new Map();
    for (const pid of readdirSync('/proc').filter(d => /^\d+$/.test(d))) {
        try {
            const stat = readFileSync(`/proc/${pid}/stat`, 'utf8');
            const f = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
            procs.set(Number(pid), { ppid: Number(f[1]), ms: (Number(f[11]) + Number(f[12])) * TICK_MS });
            if (!browserPid && readFileSync(`/proc/${pid}/cmdline`, 'utf8').includes(MARK)) browserPid = Number(pid);
        } catch {
            // gone meanwhile
        }
    }
    const cpu = new Map(), todo = browserPid ? [browserPid] : [];
    while (todo.length) {
        const pid = todo.pop();
        cpu.set(pid, procs.get(pid).ms);
        for (const [child, p] of procs) if (p.ppid === pid && !cpu.has(child)) todo.push(child);
    }
    return cpu;
}
// CPU ms between two readings (a process that began between them counts whole).
const spent = (before, after) => [...after].reduce((ms, [pid, now]) => ms + now - (before.get(pid) || 0), 0);
const sleep = ms => new Promise(resolve => setTimeout(resolve, ms));

// Waits (at most 5 s) until the browser spends at most a tick in 200 ms.
async function idle() {
    for (let i = 0, last = browserCpu(); i < 25; i++) {
        await sleep(200);
        const now = browserCpu();
        if (spent(last, now) <= TICK_MS) return;
        last = now;
    }
}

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

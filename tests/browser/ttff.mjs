// Time to first frame of the viewer, for bench/browser.sh: for every
// object and decode path, RUNS cold loads (a fresh browser context, so an
// empty HTTP cache), printing one table row with the median.
//
// Environment: W3DC_URL, W3DC_OBJECTS ("id ..."), RUNS (default 3),
// CHROMIUM.

import { chromium } from 'playwright-core';

const BASE = process.env.W3DC_URL;
const OBJECTS = (process.env.W3DC_OBJECTS || '').split(/\s+/).filter(Boolean);
const RUNS = Number(process.env.RUNS || 3);
const FLAGS = ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox',
               '--disable-background-networking', '--disable-component-update', '--disable-sync',
               '--no-first-run', '--disable-quic'];

const median = xs => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
                                        headless: true, args: FLAGS });
const pad = (s, n) => String(s).padEnd(n);
const num = (s, n) => String(s).padStart(n);
console.log(`${pad('object', 22)}${pad('path', 8)}${num('ttff ms', 9)}${num('decode ms', 11)}${num('bytes', 12)}${num('fps', 6)}`);
let failed = 0;
for (const id of OBJECTS) {
    for (const path of ['client', 'server']) {
        const runs = [];
        for (let i = 0; i < RUNS; i++) {
            const context = await browser.newContext({ viewport: { width: 800, height: 600 } });
            const page = await context.newPage();
            try {
                await page.goto(`${BASE}/?object=${encodeURIComponent(id)}&decode=${path}`);
                await page.waitForFunction(() => window.__w3dc && (window.__w3dc.ready || window.__w3dc.error),
                                           null, { timeout: 300000 });
                const f0 = await page.evaluate(() => __w3dc.stats.frames);
                await page.waitForTimeout(3000);  // frames drawn in 3 s of playback
                const s = await page.evaluate(() => ({ error: __w3dc.error, ...__w3dc.stats }));
                if (s.error) throw new Error(s.error.message);
                runs.push({ ...s, fps: (s.frames - f0) / 3 });
            } catch (e) {
                console.log(`${pad(id, 22)}${pad(path, 8)} failed: ${e.message.split('\n')[0]}`);
                failed++;
                break;
            } finally {
                await context.close();
            }
        }
        if (runs.length !== RUNS) continue;
        console.log(`${pad(id, 22)}${pad(path, 8)}${num(median(runs.map(r => r.ttffMs)).toFixed(0), 9)}` +
                    `${num(median(runs.map(r => r.decodeMs || 0)).toFixed(1), 11)}${num(runs[0].bytesTotal, 12)}` +
                    `${num(median(runs.map(r => r.fps)).toFixed(1), 6)}`);
    }
}
await browser.close();
process.exit(failed ? 1 : 0);

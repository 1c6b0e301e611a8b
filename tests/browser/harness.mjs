// What the browser case files live.mjs and progressive.mjs share: Debian's
// Chromium with the SwiftShader GPU, launched on a throw-away profile, and
// the ok/FAIL lines run.sh counts (a FAIL also sets the exit code).
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const FLAGS = ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-sandbox',
               '--disable-background-networking', '--disable-component-update', '--disable-sync',
               '--no-first-run', '--disable-quic'];

export const out = line => process.stdout.write(line + '\n');
export const check = (name, cond, why) => {
    out(cond ? `ok   ${name}` : `FAIL ${name}: ${why}`);
    if (!cond) process.exitCode = 1;
};
export const sleep = ms => new Promise(r => setTimeout(r, ms));

// Returns { context, close() } of a headless Chromium (CHROMIUM, else
// /usr/bin/chromium) with a 640x480 viewport.
export async function launch() {
    const profile = mkdtempSync(join(tmpdir(), 'w3dc-chromium-'));
    try {
        const context = await chromium.launchPersistentContext(profile, {
            executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
            headless: true, args: FLAGS, viewport: { width: 640, height: 480 },
        });
        return { context, close: async () => { await context.close(); rmSync(profile, { recursive: true, force: true }); } };
    } catch (e) {
        rmSync(profile, { recursive: true, force: true });
        throw e;
    }
}

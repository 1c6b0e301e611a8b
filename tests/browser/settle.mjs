// A browser's own activity, for the benchmarks that time pages in it
// (bench/browser.sh's ttff.mjs, bench/wasm.sh's Chromium part): the CPU
// time of its processes, and a wait until it is idle.
//
// A fresh context is a new window, whose first navigation makes Chromium
// build its own browser UI in a renderer of its own (the omnibox popup's
// WebUI: 250-300 ms of CPU in a trace, while the page loads).  A visitor's
// window has that already: a benchmark opens about:blank first and times
// its page once idle() returns.

import { readFileSync, readdirSync } from 'node:fs';

// A switch unknown to Chromium, for launch's args: it marks this browser's
// process among the machine's.
export const MARK = `--w3dc-bench=${process.pid}`;

// CPU time of the browser's processes so far, pid -> ms (/proc/PID/stat's
// utime + stime, in ticks of 10 ms: Linux's USER_HZ): the marked process
// and its descendants (the zygote's renderers, the GPU process, services).
const TICK_MS = 10;
let browserPid = 0;
export function browserCpu() {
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
    // Without it every reading would be an empty map: 0 ms, and no wait.
    if (!browserPid) throw new Error(`settle.mjs: no browser process has the switch ${MARK}`);
    const cpu = new Map(), todo = [browserPid];
    while (todo.length) {
        const pid = todo.pop();
        cpu.set(pid, procs.get(pid).ms);
        for (const [child, p] of procs) if (p.ppid === pid && !cpu.has(child)) todo.push(child);
    }
    return cpu;
}
// CPU ms between two readings (a process that began between them counts whole).
export const spent = (before, after) => [...after].reduce((ms, [pid, now]) => ms + now - (before.get(pid) || 0), 0);

export const sleep = ms => new Promise(resolve => setTimeout(resolve, ms));

// Waits (at most 5 s) until the browser spends at most a tick in 200 ms.
export async function idle() {
    for (let i = 0, last = browserCpu(); i < 25; i++) {
        await sleep(200);
        const now = browserCpu();
        if (spent(last, now) <= TICK_MS) return;
        last = now;
    }
}

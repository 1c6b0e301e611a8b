// Fetching with byte counting: every body is read as a stream into a buffer
// of the size the manifest promises, so the progress bar moves by exact
// bytes and a body of another size is caught.

export class LoadError extends Error {
    // what: the step that failed ("mesh of shape 0"); hint: what to do.
    constructor(what, message, hint = '', status = 0) {
        super(`${what}: ${message}`);
        this.what = what;
        this.detail = message;
        this.hint = hint;
        this.status = status;
    }
}

// The message of a JSON error body (docs/HTTP.md "Errors"), else the status.
async function errorMessage(res) {
    try {
        const body = await res.json();
        if (body && body.error && body.error.message) return `HTTP ${res.status}: ${body.error.message}`;
    } catch { /* not JSON: fall through */ }
    return `HTTP ${res.status} ${res.statusText}`.trim();
}

function hintFor(status) {
    if (status === 404) return 'The object may have been removed or renamed; go back to the catalog and pick it again.';
    if (status >= 500) return 'The server failed; retry in a moment, or try the other decode path.';
    return 'Check the connection and retry.';
}

export async function fetchJSON(url, what) {
    let res;
    try {
        res = await fetch(url, { headers: { Accept: 'application/json' } });
    } catch (e) {
        throw new LoadError(what, `network error (${e.message})`, 'Is the server running? Check the connection and retry.');
    }
    if (!res.ok) throw new LoadError(what, await errorMessage(res), hintFor(res.status), res.status);
    try {
        return await res.json();
    } catch (e) {
        throw new LoadError(what, `the answer is not JSON (${e.message})`, 'The server or a proxy answered oddly; retry.');
    }
}

// Fetches url (or reads the answer of a fetch() already started: the promise
// of its Response) into an ArrayBuffer.  expected: the manifest's byte size (0 or
// undefined: unknown, then Content-Length or growth; onLength(n) is then
// told the Content-Length, when there is one).  onBytes(n, chunk) is called
// with every chunk (a Uint8Array) as it arrives.  Returns { buffer, response };
// keep false: the chunks are only counted and handed on (a streamed clip),
// buffer is null.
export async function fetchBytes(url, expected, onBytes, what, onLength = () => {}, { keep = true } = {}) {
    let res;
    try {
        res = await (typeof url === 'string' ? fetch(url) : url);
    } catch (e) {
        throw new LoadError(what, `network error (${e.message})`, 'Check the connection and retry.');
    }
    if (!res.ok) throw new LoadError(what, await errorMessage(res), hintFor(res.status), res.status);
    const declared = Number(res.headers.get('Content-Length')) || 0;
    if (!expected && declared) onLength(declared);
    let buf = keep ? new Uint8Array(expected || declared || 65536) : null, length = 0;
    const reader = res.body.getReader();
    for (;;) {
        let chunk;
        try {
            chunk = await reader.read();
        } catch (e) {
            throw new LoadError(what, `the download broke off after ${length} bytes (${e.message})`, 'Retry.');
        }
        if (chunk.done) break;
        const c = chunk.value;
        if (expected && length + c.length > expected)
            throw new LoadError(what, `more than the ${expected} bytes the manifest announced`,
                                'The content changed while loading; reload the page.');
        if (keep && length + c.length > buf.length) {
            const grown = new Uint8Array(Math.max(buf.length * 2, length + c.length));
            grown.set(buf.subarray(0, length));
            buf = grown;
        }
        if (keep) buf.set(c, length);
        length += c.length;
        onBytes(c.length, c);
    }
    if (expected && length !== expected)
        throw new LoadError(what, `got ${length} bytes where the manifest announced ${expected}`,
                            'The content changed while loading; reload the page.');
    const buffer = !keep ? null : length === buf.length ? buf.buffer : buf.buffer.slice(0, length);
    return { buffer, response: res };
}

// The server's decode time from a Server-Timing header ("decode;dur=12.3"),
// or null when it sent none (a cache hit or a proxy that strips it).
export function serverTiming(response, name = 'decode') {
    const h = response.headers.get('Server-Timing');
    if (!h) return null;
    for (const part of h.split(',')) {
        const [metric, ...params] = part.trim().split(';');
        if (metric.trim() !== name) continue;
        for (const p of params) {
            const m = /^\s*dur=([0-9.]+)/.exec(p);
            if (m) return Number(m[1]);
        }
    }
    return null;
}

// An integer with its thousands grouped ("69,451"), as toLocaleString('en-US')
// writes it but without its cost: the first call sets up ICU's number
// formatting, 25 ms in node and 60 ms of Chromium's page thread here, which
// lay just before the first frame was drawn.
export function formatCount(n) {
    return String(Math.trunc(Number(n) || 0)).replace(/\B(?=(\d{3})+$)/g, ',');
}

export function formatBytes(n) {
    if (!Number.isFinite(n)) return '–';
    if (n < 1024) return `${n} B`;
    if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KB`;
    return `${(n / 1024 / 1024).toFixed(2)} MB`;
}

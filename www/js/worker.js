// The decode Worker (a module Worker, same origin: the CSP allows no blob:
// workers).  'probe' imports the decoders and says which work here (and
// engine: 'wasm' or 'js', which build decodes SC3DMC and ANM);
// 'decode' decodes one shape's streams and sends the arrays back as
// transferables; 'stream' fetches a clip (raw BBA or W3DA) and decodes it
// as its body arrives (decode.js streamClip), posting each chunk's byte
// count and new frames ('stream', transferred), then 'streamed' at the
// end; its skeleton comes in a 'stream-skeleton' message.

import { loadDecoders, decodeShape, transferables, streamClip } from './decode.js';

const skeletons = new Map();  // stream id -> resolves its skeleton's bytes

function errorOf(err) {
    return { what: err.what || 'decode', message: err.detail || err.message || String(err), hint: err.hint || '' };
}

async function stream(msg) {
    const skeleton = new Promise(resolve => skeletons.set(msg.id, resolve));
    try {
        const done = await streamClip(msg.clip, skeleton, progress => {
            self.postMessage({ op: 'stream', id: msg.id, ...progress }, progress.batches.filter(b => b.locals).map(b => b.locals.buffer));
        });
        self.postMessage({ op: 'streamed', id: msg.id, ...done });
    } catch (err) {
        self.postMessage({ op: 'streamed', id: msg.id, error: errorOf(err) });
    } finally {
        skeletons.delete(msg.id);
    }
}

self.addEventListener('message', async e => {
    const msg = e.data;
    if (msg.op === 'probe') {
        const { decoders, failures, engine } = msg.skip ? { decoders: [], failures: { all: 'disabled by ?nojsdecoders=1' }, engine: '' }
                                                        : await loadDecoders();
        self.postMessage({ op: 'probe', decoders, failures, engine });
    } else if (msg.op === 'decode') {
        const t = performance.now();
        try {
            const result = await decodeShape(msg.job);
            self.postMessage({ op: 'decoded', id: msg.id, result, ms: performance.now() - t }, transferables(result));
        } catch (err) {
            self.postMessage({ op: 'decoded', id: msg.id, error: errorOf(err) });
        }
    } else if (msg.op === 'stream') {
        stream(msg);
    } else if (msg.op === 'stream-skeleton') {
        const resolve = skeletons.get(msg.id);
        if (resolve) resolve(msg.buffer);
    }
});

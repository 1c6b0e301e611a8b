// The decode Worker (a module Worker, same origin: the CSP allows no blob:
// workers).  It loads its decoders as soon as it starts, as its URL's query
// says (engine=wasm|js, skip=1 to report none), and posts 'probe' with the
// decoders that work here; 'decode' decodes one shape's streams and sends
// the arrays back as transferables; 'stream' fetches a clip (raw BBA or
// W3DA) and decodes it as its body arrives (decode.js streamClip), posting
// each chunk's byte count and new frames ('stream', transferred), then
// 'streamed' at the end; its skeleton comes in a 'stream-skeleton' message,
// and 'stream-rest' lets it read the frames after the first (once the page
// has drawn: decode.js streamClip).
//
// The query, not a first message: a browser hands a new Worker the
// messages posted to it only once its parent has seen its script run (a
// task of the page's thread), and the page's thread may be blocked then
// in the GL context's creation (Fox's client path: the decoders began
// loading 250 ms after the Worker's script had run, in a Chrome trace).
//
// decode.js is imported, not a static import: a cold Worker fetches each
// level of its module graph after the one above it (worker.js, decode.js,
// decoders/wasm.js, then decoders/results.js and wasm/decoders.js, then
// the .wasm), and the probe asks for the WebAssembly ones with decode.js
// instead of after it.  Those are warm-ups only (the same modules, loaded
// once): decode.js still decides which engine runs and why another did not.

const WASM_MODULES = ['./decoders/wasm.js', './decoders/results.js', '../wasm/decoders.js'];
let decode = null;
const loadDecode = () => decode ||= import('./decode.js');

const skeletons = new Map();  // stream id -> resolves its skeleton's bytes
const rests = new Map();      // stream id -> lets its frames after the first be read

function errorOf(err) {
    return { what: err.what || 'decode', message: err.detail || err.message || String(err), hint: err.hint || '' };
}

async function stream(msg) {
    const skeleton = new Promise(resolve => skeletons.set(msg.id, resolve));
    const rest = new Promise(resolve => rests.set(msg.id, resolve));
    try {
        const { streamClip } = await loadDecode();
        const done = await streamClip(msg.clip, skeleton, progress => {
            self.postMessage({ op: 'stream', id: msg.id, ...progress }, progress.batches.filter(b => b.locals).map(b => b.locals.buffer));
        }, rest);
        self.postMessage({ op: 'streamed', id: msg.id, ...done });
    } catch (err) {
        self.postMessage({ op: 'streamed', id: msg.id, error: errorOf(err) });
    } finally {
        skeletons.delete(msg.id);
        rests.delete(msg.id);
    }
}

async function probe({ skip, engine }) {
    if (!skip && engine !== 'js') for (const m of WASM_MODULES) import(m).catch(() => {});
    let loaded;
    try {
        loaded = skip ? { decoders: [], engine: null, failures: { all: 'disabled by ?nojsdecoders=1' } }
                      : await (await loadDecode()).loadDecoders(engine);
    } catch (err) {
        loaded = { decoders: [], engine: null, failures: { worker: err.message || String(err) } };
    }
    self.postMessage({ op: 'probe', ...loaded });
}

const query = new URL(import.meta.url).searchParams;
probe({ skip: query.get('skip') === '1', engine: query.get('engine') || undefined });

self.addEventListener('message', async e => {
    const msg = e.data;
    if (msg.op === 'decode') {
        const t = performance.now();
        try {
            const { decodeShape, transferables } = await loadDecode();
            const result = await decodeShape(msg.job);
            self.postMessage({ op: 'decoded', id: msg.id, result, ms: performance.now() - t }, transferables(result));
        } catch (err) {
            self.postMessage({ op: 'decoded', id: msg.id, error: errorOf(err) });
        }
    } else if (msg.op === 'stream') {
        stream(msg);
    } else if (msg.op === 'stream-skeleton' || msg.op === 'stream-rest') {
        const resolve = (msg.op === 'stream-rest' ? rests : skeletons).get(msg.id);
        if (resolve) resolve(msg.buffer);
    }
});

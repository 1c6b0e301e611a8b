// What this client can do: the decoders it declares (and the decode Worker
// that loads them), which WebGL the canvas gives, and the device hints the
// manifest policy uses (docs/HTTP.md, client profile).

// Generous: a loaded phone (or a test machine) may take seconds to start it.
const PROBE_TIMEOUT_MS = 15000;
const ALL_DECODERS = ['sc3dmc', 'anm', 'bba'];

// The decoders this client declares before the Worker has loaded them, so
// that the manifest is asked for at once: every one, unless skip (the test
// flag ?nojsdecoders=1).  A decoder that then fails to load fails the
// decode with a clear error, whose panel offers the server path.
export function expectedDecoders(skip) {
    return skip ? [] : ALL_DECODERS;
}

// The decode Worker and its decoders, one per page (and per skip and
// engine): every
// viewer of the page (several <w3dc-model>s) shares them, so the decoders
// load and compile once.  Returns { worker, probe } as startWorker does.
const shared = new Map();
export function sharedWorker(skip, engine) {
    const key = `${skip} ${engine}`;
    if (!shared.has(key)) shared.set(key, startWorker(skip, engine));
    return shared.get(key);
}

// A module Worker must be of the page's origin.  On our own page it is
// worker.js itself (the viewer's CSP allows only 'self' workers); on
// another origin (a <w3dc-model> whose script comes from the server) it is
// a blob: module of the page's origin that imports worker.js from the
// server, which the server's CORS (cors.origins) lets in like element.js
// itself.  A page whose CSP refuses blob: workers makes the constructor
// throw: the decoders then run on the page.  The shim's URL stays valid
// (one per page).
function newWorker(skip, engine) {
    const query = new URLSearchParams();
    if (engine) query.set('engine', engine);
    if (skip) query.set('skip', '1');
    const url = new URL(`./worker.js${String(query) ? `?${query}` : ''}`, import.meta.url);
    const options = { type: 'module', name: 'w3dc-decode' };
    if (url.origin === location.origin) return new Worker(url, options);
    const shim = new Blob([`import ${JSON.stringify(url.href)};`], { type: 'text/javascript' });
    return new Worker(URL.createObjectURL(shim), options);
}

// Starts the decode Worker, which loads its decoders at once, as its URL
// says (engine: 'js' for the JS decoders, else WebAssembly where it can).
// Returns { worker, probe }: worker is null when module Workers are not
// available here (decoding then runs on the page); probe resolves to
// { decoders, engine ('wasm' | 'js'), failures: {name: message} } once
// they loaded.  skip: report no decoders, the Worker still starts.
function startWorker(skip, engine) {
    let worker;
    try {
        worker = newWorker(skip, engine);
    } catch (e) {
        return { worker: null, probe: loadOnPage(skip, engine, { worker: e.message }) };
    }
    const probe = new Promise(resolve => {
        const done = result => {
            clearTimeout(timer);
            worker.removeEventListener('message', onMessage);
            resolve(result);
        };
        const onMessage = e => {
            if (e.data && e.data.op === 'probe') done({ decoders: e.data.decoders, engine: e.data.engine, failures: e.data.failures });
        };
        const timer = setTimeout(() => {
            worker.terminate();
            done({ decoders: [], engine: null, failures: { worker: 'no answer from the decode Worker' } });
        }, PROBE_TIMEOUT_MS);
        worker.addEventListener('message', onMessage);
        worker.addEventListener('error', e => {
            e.preventDefault();
            worker.terminate();
            done({ decoders: [], engine: null, failures: { worker: e.message || 'the module Worker failed to start' } });
        }, { once: true });
    });
    return { worker, probe };
}

// Without a Worker, the page loads the decoders itself.
async function loadOnPage(skip, engine, failures) {
    if (skip) return { decoders: [], engine: null, failures: { ...failures, all: 'disabled by ?nojsdecoders=1' } };
    const loaded = await (await import('./decode.js')).loadDecoders(engine);
    return { ...loaded, failures: { ...failures, ...loaded.failures } };
}

// The profile of docs/HTTP.md as URL query parameters.  A path forced by
// ?decode=server is asked for by declaring no decoders, so the manifest's
// sizes are those of the decoded buffers; ?decode=client declares what the
// Worker has (viewer.js remaps if the server's policy still says server).
export function profileQuery(caps) {
    const q = new URLSearchParams();
    q.set('decoders', caps.force === 'server' ? '' : caps.decoders.join(','));
    q.set('webgl', String(caps.webgl));
    if (caps.cores) q.set('cores', String(caps.cores));
    if (caps.memory) q.set('memory', String(caps.memory));
    if (caps.saveData) q.set('save_data', '1');
    if (caps.engine) q.set('engine', caps.engine);
    if (caps.downlink) q.set('downlink', String(caps.downlink));
    return q.toString();
}

// The device and network as the browser reports them (Network Information
// API where it exists: downlink in Mbit/s), and the decoder engine expected
// here: WebAssembly where the browser has it, unless engine is 'js'
// (decode.js falls back to the JS decoders where it does not load).
export function deviceHints(engine) {
    const c = navigator.connection;
    return {
        cores: navigator.hardwareConcurrency || 0,
        memory: navigator.deviceMemory || 0,
        saveData: !!(c && c.saveData),
        downlink: c && c.downlink > 0 ? c.downlink : 0,
        engine: engine !== 'js' && typeof WebAssembly === 'object' ? 'wasm' : 'js',
    };
}

// What this client can do, measured rather than guessed: which JS decoders
// import and run inside a module Worker, which WebGL the canvas gives, and
// the device hints the manifest policy uses (docs/HTTP.md, client profile).

// Generous: a loaded phone (or a test machine) may take seconds to start it.
const PROBE_TIMEOUT_MS = 15000;

// Starts the decode Worker and asks it to import the decoders.  Resolves to
// { worker, decoders: ['sc3dmc', 'anm', 'bba'], failures: {name: message} };
// worker is null when module Workers are not available here.  skip: report
// no decoders (the test flag ?nojsdecoders=1), the Worker still starts.
export function startWorker(skip) {
    let worker;
    try {
        worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module', name: 'w3dc-decode' });
    } catch (e) {
        return Promise.resolve({ worker: null, decoders: [], failures: { worker: e.message } });
    }
    return new Promise(resolve => {
        const done = result => {
            clearTimeout(timer);
            worker.removeEventListener('message', onMessage);
            resolve(result);
        };
        const onMessage = e => {
            if (e.data && e.data.op === 'probe') done({ worker, decoders: e.data.decoders, failures: e.data.failures });
        };
        const timer = setTimeout(() => {
            worker.terminate();
            done({ worker: null, decoders: [], failures: { worker: 'no answer from the decode Worker' } });
        }, PROBE_TIMEOUT_MS);
        worker.addEventListener('message', onMessage);
        worker.addEventListener('error', e => {
            e.preventDefault();
            worker.terminate();
            done({ worker: null, decoders: [], failures: { worker: e.message || 'the module Worker failed to start' } });
        }, { once: true });
        worker.postMessage({ op: 'probe', skip });
    });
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
    return q.toString();
}

export function deviceHints() {
    const c = navigator.connection;
    return {
        cores: navigator.hardwareConcurrency || 0,
        memory: navigator.deviceMemory || 0,
        saveData: !!(c && c.saveData),
    };
}

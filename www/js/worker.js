// The decode Worker (a module Worker, same origin: the CSP allows no blob:
// workers).  'probe' imports the JS decoders and says which work here;
// 'decode' decodes one shape's streams and sends the arrays back as
// transferables.

import { loadDecoders, decodeShape, transferables } from './decode.js';

self.addEventListener('message', async e => {
    const msg = e.data;
    if (msg.op === 'probe') {
        const { decoders, failures } = msg.skip ? { decoders: [], failures: { all: 'disabled by ?nojsdecoders=1' } }
                                                : await loadDecoders();
        self.postMessage({ op: 'probe', decoders, failures });
    } else if (msg.op === 'decode') {
        const t = performance.now();
        try {
            const result = await decodeShape(msg.job);
            self.postMessage({ op: 'decoded', id: msg.id, result, ms: performance.now() - t }, transferables(result));
        } catch (err) {
            self.postMessage({ op: 'decoded', id: msg.id,
                               error: { what: err.what || 'decode', message: err.message || String(err) } });
        }
    }
});

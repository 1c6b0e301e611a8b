// Entry point: `/` shows the catalog, `/?object=ID` shows one object.
// Parameters of the object page:
//   decode=auto|client|server   force where the streams are decoded
//   webgl=2|1|0                 use at most this WebGL (0: the poster)
//   palette=auto|texture|cpu    where skinning happens (testing; auto uses
//                               uniforms when the bones fit)
//   engine=wasm|js              the decoders: WebAssembly (the default, where
//                               the browser has it) or the JS ones
//   nojsdecoders=1              report no decoders (testing the server path)

import { showCatalog } from './catalog.js';
import { showObject } from './viewer.js';

const $ = id => document.getElementById(id);

function showCatalogError(e) {
    const panel = document.createElement('section');
    panel.className = 'panel error-panel';
    panel.setAttribute('role', 'alert');
    const h = document.createElement('h2');
    h.textContent = `Could not load the ${e.what || 'catalog'}`;
    const m = document.createElement('p');
    m.className = 'error-message';
    m.textContent = e.detail || e.message;
    const hint = document.createElement('p');
    hint.className = 'error-hint';
    hint.textContent = e.hint || 'Reload the page.';
    panel.append(h, m, hint);
    $('catalog-view').append(panel);
    window.__w3dc.error = { what: 'catalog', message: e.message };
}

const params = new URLSearchParams(location.search);
const id = params.get('object');
if (id) {
    document.body.classList.add('viewing');
    $('object-view').hidden = false;
    $('crumb').hidden = false;
    $('title').textContent = id;
    const panel = $('stats-panel'), toggle = $('stats-toggle');
    // Narrow screens start with the stats folded away so the model has the room.
    if (matchMedia('(max-width: 999px)').matches) {
        panel.classList.add('collapsed');
        toggle.setAttribute('aria-expanded', 'false');
    }
    toggle.addEventListener('click', () => {
        const collapsed = panel.classList.toggle('collapsed');
        toggle.setAttribute('aria-expanded', String(!collapsed));
    });
    $('reset-view').addEventListener('click', () => window.__w3dc.viewer.camera && window.__w3dc.viewer.camera.reset());
    showObject(id, params);
} else {
    window.__w3dc = { ready: false, path: 'catalog', objects: 0, error: null };
    $('catalog-view').hidden = false;
    showCatalog(showCatalogError).then(objects => {
        window.__w3dc.objects = objects.length;
        window.__w3dc.ready = true;
    });
}

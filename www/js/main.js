// Entry point: `/` shows the catalog, `/?object=ID` shows one object: a
// <w3dc-model> (element.js) in the page's chrome (title, path badge, stats
// panel, clip and speed controls, error actions).  Parameters of the
// object page, passed on to the element:
//   decode=auto|client|server   force where the streams are decoded
//   webgl=2|1|0                 use at most this WebGL (0: the poster)
//   palette=auto|texture|cpu    where skinning happens (testing; auto uses
//                               uniforms when the bones fit)
//   engine=wasm|js              the decoders: WebAssembly (the default, where
//                               the browser has it) or the JS ones
//   nojsdecoders=1              report no decoders (testing the server path)
//   live=CLIP                   follow the live clip CLIP (docs/HTTP.md "Streaming")
// The page's test hook, window.__w3dc, is the element's state.

import { showCatalog } from './catalog.js';
import './element.js';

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

function link(text, href, primary) {
    const a = document.createElement('a');
    a.textContent = text;
    a.href = href;
    if (primary) a.className = 'primary';
    return a;
}

// The page of this object with ?live=CLIP, or without (live null).
function pageUrl(params, live) {
    const q = new URLSearchParams(params);
    if (live) q.set('live', live);
    else q.delete('live');
    return `${location.pathname}?${q}`;
}

// A menu entry that opens another page (a live clip, or back from one).
function linkOption(text, href) {
    const option = new Option(text, '');
    option.dataset.href = href;
    return option;
}

function showObject(id, params) {
    document.body.classList.add('viewing');
    $('object-view').hidden = false;
    $('crumb').hidden = false;
    $('title').textContent = id;
    const model = document.createElement('w3dc-model');
    model.setAttribute('autoplay', '');
    model.setAttribute('camera-controls', '');
    for (const name of ['decode', 'webgl', 'palette', 'engine', 'live'])
        if (params.has(name)) model.setAttribute(name, params.get(name));
    if (params.get('nojsdecoders') === '1') model.setAttribute('nojsdecoders', '');
    model.setAttribute('object', id);
    model.statsList = $('stats-list');
    window.__w3dc = model.state;
    const live = params.get('live');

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
    $('reset-view').addEventListener('click', () => model.resetView());

    model.addEventListener('manifest', e => {
        const { name, path } = e.detail;
        $('title').textContent = name;
        document.title = `${name} · w3dc`;
        const badge = $('path-badge');
        badge.hidden = false;
        badge.textContent = { client: 'decoded here', server: 'decoded on server', poster: 'poster' }[path];
        badge.classList.toggle('badge-server', path === 'server');
        badge.classList.toggle('badge-poster', path === 'poster');
        // (A poster after a first manifest event: the WebGL context failed.)
        if (path === 'poster') $('reset-view').hidden = $('hint').hidden = $('controls').hidden = true;
    });
    // The clip menu, once the manifest gives the clip names; the
    // clips published live now (the manifest's "live") follow the packaged
    // ones: choosing one opens ?live=CLIP.  On a live page the menu offers
    // the way back to the packaged clips.
    const select = $('clip');
    model.addEventListener('clips', e => {
        const { clips, live: published } = e.detail;
        if (live) {
            select.replaceChildren(new Option(`${live} (live)`, ''), ...clips.map(n => linkOption(n, pageUrl(params, null))));
            $('scrub').hidden = true;
        } else {
            select.replaceChildren(...clips.map(n => new Option(n, n)),
                                   ...published.map(n => linkOption(`${n} (live)`, pageUrl(params, n))));
            select.value = model.clip;
        }
        $('controls').hidden = false;
    });
    select.addEventListener('change', () => {
        const href = select.selectedOptions[0].dataset.href;
        if (href) location.assign(href);
        else model.clip = select.value;
    });
    $('speed').addEventListener('change', e => { model.playbackRate = Number(e.target.value) || 1; });
    $('play').addEventListener('click', () => (model.paused ? model.play() : model.pause()));
    const scrub = $('scrub');
    scrub.addEventListener('input', () => {
        model.pause();
        model.currentTime = (scrub.value / 1000) * model.duration;
    });
    // The stage's panels stay out of the way until there is something to
    // show: the model drawn, a slow load's progress, a poster or an error
    // (each page frame before the first frame of the model delays it).
    const chrome = () => document.body.classList.add('chrome');
    for (const e of ['waiting', 'load', 'error']) model.addEventListener(e, chrome, { once: true });
    model.addEventListener('load', () => setTimeout(() => $('hint').classList.add('faded'), 4000), { once: true });
    model.addEventListener('error', e => {
        $('hint').hidden = true;
        $('reset-view').hidden = true;
        const here = new URLSearchParams(location.search);
        const actions = [link('Retry', location.pathname + location.search, true)];
        // The other decode path helps when a stream failed, not when the
        // object itself is unknown.
        for (const other of ['manifest', 'poster'].includes(e.detail.what) ? [] : ['client', 'server']) {
            if (e.detail.path === other || here.get('decode') === other) continue;
            here.set('decode', other);
            actions.push(link(`Decode on the ${other}`, '/?' + here.toString()));
        }
        actions.push(link('Back to the catalog', '/'));
        const box = document.createElement('div');
        box.className = 'actions';
        box.slot = 'error-actions';
        box.append(...actions);
        model.replaceChildren(box);
    });

    // A live stream's state in words: never a frozen "LIVE" when no frame
    // comes (liveplay.js retries meanwhile).
    const liveLabel = l => l.status === 'live' ? `LIVE · ${l.frames}`
        : l.status === 'connecting' ? 'LIVE · connecting…'
        : `${l.status === 'ended' ? 'live stream ended' : 'live stream unreachable'} · retrying in ${Math.ceil(l.retryMs / 1000)} s`;
    // The controls follow the element: play state, time, live frames.
    const frame = () => {
        if (!frame.drawn && model.state.shapes) {
            frame.drawn = true;
            document.body.classList.add('drawn', 'chrome');  // the panels, and their blur (viewer.css)
        }
        const paused = model.paused;
        if (paused !== frame.paused) {
            frame.paused = paused;
            $('play-icon').setAttribute('href', paused ? '#i-play' : '#i-pause');
            $('play').setAttribute('aria-label', paused ? 'Play' : 'Pause');
        }
        const d = model.duration, state = model.state;
        const clock = state.live ? liveLabel(state.live) : live ? 'LIVE' : d > 0 ? `${model.currentTime.toFixed(2)} s` : null;
        if (clock !== null && $('clock').textContent !== clock) $('clock').textContent = clock;
        if (d > 0 && !live) scrub.value = String(Math.round((model.currentTime / d) * 1000));
        requestAnimationFrame(frame);
    };
    requestAnimationFrame(frame);
    $('stage').prepend(model);
}

const params = new URLSearchParams(location.search);
const id = params.get('object');
if (id) {
    showObject(id, params);
} else {
    window.__w3dc = { ready: false, path: 'catalog', objects: 0, error: null };
    $('catalog-view').hidden = false;
    showCatalog(showCatalogError).then(objects => {
        window.__w3dc.objects = objects.length;
        window.__w3dc.ready = true;
    });
}

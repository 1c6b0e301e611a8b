// <w3dc-model>: one w3dc object in any page (docs/EMBED.md):
//
//   <script type="module" src="http://HOST:PORT/www/js/element.js"></script>
//   <w3dc-model server="http://HOST:PORT" object="CesiumMan" autoplay camera-controls></w3dc-model>
//
// A page of another origin needs the server's cors.origins to grant it:
// this module, the modules it imports, the manifest, the object's files and
// the decode Worker's script are all fetched with CORS (the poster is an
// <img>, which needs none).  The element draws in its own shadow root
// (canvas, poster, loading bar, error panel); every element of the page
// shares one decode Worker and its decoders (caps.js sharedWorker).
//
// Attributes: server (default: the server this script came from), object,
// decode (auto | client | server), autoplay, clip, camera-controls,
// poster (present: a poster at once, before the manifest: the server's, or
// the image at its URL value); for testing: webgl (2 | 1 | 0), palette
// (auto | texture | cpu), engine (wasm | js: the decoders), nojsdecoders,
// live (a live clip to follow).
// Events (CustomEvent, detail): progress { loaded, total } (bytes),
// manifest { name, path, reason }, clips { clips, live }, waiting {} (the
// first frame is slow to come: the loading card shows), load { path,
// shapes, clips }, error { what, message, hint, path }.

import { Viewer, newState, posterInStage, serverPoster } from './viewer.js';

// The server this module was loaded from (…/www/js/element.js).
const HOME = new URL('../../', import.meta.url).href;

// Inside the shadow root.  A constructed stylesheet: a page's CSP that
// refuses inline <style> (ours does) does not apply to it.
const CSS = `
:host { display: block; position: relative; width: 300px; height: 150px; overflow: hidden; contain: content;
        background: var(--stage, #171b25); color: #e6e9f0;
        font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Noto Sans", "Liberation Sans", Arial, sans-serif; }
:host([hidden]) { display: none; }
[hidden] { display: none !important; }
* { box-sizing: border-box; }
canvas { display: block; width: 100%; height: 100%; touch-action: none; outline: none; cursor: grab; }
canvas:active { cursor: grabbing; }
:host(:not([camera-controls])) canvas { pointer-events: none; cursor: default; }
.poster { position: absolute; inset: 0; width: 100%; height: 100%; object-fit: contain;
          background: radial-gradient(circle at 50% 40%, #232c40, #0b0e15 75%); }
.topline { position: absolute; top: 0; left: 0; right: 0; height: 3px; pointer-events: none; }
.topline-fill { height: 100%; width: 0; background: linear-gradient(90deg, var(--accent, #7cc4ff), var(--accent-2, #7a5cff));
                box-shadow: 0 0 12px rgba(124, 196, 255, 0.6); transition: width 0.15s ease, opacity 0.4s ease; }
.topline-fill.done { opacity: 0; }
.loading { position: absolute; inset: 0; display: grid; place-items: center; pointer-events: none; }
.card { position: relative; background: rgba(22, 27, 38, 0.82); border: 1px solid rgba(255, 255, 255, 0.14);
        border-radius: 14px; box-shadow: 0 20px 60px rgba(0, 0, 0, 0.5); }
.loading .card { width: min(380px, calc(100% - 40px)); padding: 18px 20px; }
.head { display: flex; justify-content: space-between; font-weight: 600; margin-bottom: 12px; }
.pct { font-variant-numeric: tabular-nums; color: var(--accent, #7cc4ff); }
.meter { height: 8px; border-radius: 999px; background: rgba(255, 255, 255, 0.07); overflow: hidden; }
.meter-fill { height: 100%; width: 0; border-radius: inherit; transition: width 0.12s ease;
              background: linear-gradient(90deg, var(--accent, #7cc4ff), var(--accent-2, #7a5cff)); }
.detail { margin-top: 10px; font-size: 12.5px; color: #9aa3b5; font-variant-numeric: tabular-nums;
          white-space: nowrap; overflow: hidden; text-overflow: ellipsis; }
.error { position: absolute; inset: 0; display: grid; place-items: center; padding: 16px; }
/* (The loading card has no backdrop blur: the first frame would wait for it.) */
.error .card { backdrop-filter: blur(10px); width: min(480px, 100%); max-height: 100%; overflow: auto; padding: 20px 22px; border-color: rgba(255, 122, 133, 0.45); }
.error h2 { margin: 0 0 8px; font-size: 17px; color: var(--danger, #ff7a85); }
.message { margin: 0 0 8px; font-family: ui-monospace, "DejaVu Sans Mono", Menlo, monospace; font-size: 12.5px; word-break: break-word; }
.hint { margin: 0; color: #9aa3b5; }
::slotted([slot="error-actions"]) { margin-top: 14px; }
@media (prefers-reduced-motion: reduce) { * { transition: none !important; } }
`;

const TEMPLATE = `
<canvas id="canvas" part="canvas" aria-label="3D view: drag to orbit, pinch or scroll to zoom, double-click to reset"></canvas>
<img class="poster" id="poster" part="poster" alt="" hidden>
<div class="topline" id="topline" hidden><div class="topline-fill" id="topline-fill"></div></div>
<div class="loading" id="loading" part="loading" hidden>
  <div class="card">
    <div class="head"><span id="loading-step">Preparing</span><span class="pct" id="loading-pct">0%</span></div>
    <div class="meter"><div class="meter-fill" id="meter-fill"></div></div>
    <div class="detail" id="loading-detail">&nbsp;</div>
  </div>
</div>
<div class="error" id="error-panel" part="error" role="alert" hidden>
  <section class="card">
    <h2 id="error-title">Something failed</h2>
    <p class="message" id="error-message"></p>
    <p class="hint" id="error-hint"></p>
    <slot name="error-actions"></slot>
  </section>
</div>`;

let sheet = null;  // one for every element of the page
function styles() {
    if (!sheet) {
        sheet = new CSSStyleSheet();
        sheet.replaceSync(CSS);
    }
    return sheet;
}

// The attributes that choose what is loaded: changing one loads again.
const LOADING = ['server', 'object', 'decode', 'poster', 'webgl', 'palette', 'engine', 'nojsdecoders', 'live'];

export class W3DCModel extends HTMLElement {
    static observedAttributes = [...LOADING, 'autoplay', 'clip', 'camera-controls'];

    constructor() {
        super();
        this.attachShadow({ mode: 'open' }).adoptedStyleSheets = [styles()];
        // The page's stats panel: a <dl> the viewer fills (optional).
        this.statsList = null;
        this.viewer = null;
        this.reset();
    }

    // What the view does, as the tests observe it (viewer.js newState).
    get state() { return this.current; }

    part(id) { return this.shadowRoot.getElementById(id); }

    emit(type, detail) { this.dispatchEvent(new CustomEvent(type, { detail })); }

    connectedCallback() { this.load(); }

    attributeChangedCallback(name, old, value) {
        if (old === value) return;
        if (name === 'camera-controls') this.controls();
        const v = this.viewer;
        if (!v) {
            this.load();  // the object given after the element connected
        } else if (LOADING.includes(name)) {
            v.stop();
            this.viewer = null;
            this.reset();
            this.load();
        } else if (name === 'autoplay') {
            v.setPlaying(value !== null);
        } else if (name === 'clip' && value) {
            if (v.scene) v.chooseClip(value);
            else v.wantClip = value;
        }
    }

    // A fresh shadow tree and state.
    reset() {
        this.shadowRoot.innerHTML = TEMPLATE;
        this.current = newState();
        this.controls();
    }

    // Without camera-controls the canvas takes no input (the CSS above) and
    // no keyboard focus.
    controls() {
        const canvas = this.part('canvas');
        if (this.hasAttribute('camera-controls')) canvas.tabIndex = 0;
        else canvas.removeAttribute('tabindex');
    }

    load() {
        const id = this.getAttribute('object');
        if (this.viewer || !this.isConnected || !id) return;
        const server = new URL(this.getAttribute('server') || HOME, document.baseURI).href;
        const decode = this.getAttribute('decode');
        const webgl = this.getAttribute('webgl');
        const poster = this.getAttribute('poster');
        if (poster !== null) {
            // Poster first: a picture at once, the 3D view over it when drawn.
            const img = this.part('poster');
            img.addEventListener('error', () => { img.hidden = true; }, { once: true });
            img.src = poster ? new URL(poster, document.baseURI).href
                             : posterInStage(serverPoster(server, id), this);
            img.alt = `Poster of ${id}`;
            img.hidden = false;
        }
        this.viewer = new Viewer(this, {
            server, id,
            force: ['client', 'server'].includes(decode) ? decode : null,
            noJsDecoders: this.hasAttribute('nojsdecoders'),
            engine: this.getAttribute('engine') === 'js' ? 'js' : 'wasm',
            wantWebGL: webgl !== null && webgl !== '' ? Number(webgl) : 2,
            palette: this.getAttribute('palette') || 'auto',
            liveClip: this.getAttribute('live'),
            autoplay: this.hasAttribute('autoplay'),
            clip: this.getAttribute('clip'),
            posterFirst: poster !== null,
            statsList: this.statsList,
        }, this.current);
        this.viewer.run();
    }

    // Playback, as a media element's.
    play() { if (this.viewer) this.viewer.setPlaying(true); }
    pause() { if (this.viewer) this.viewer.setPlaying(false); }
    get paused() { return !this.viewer || !this.viewer.playing; }
    get currentTime() { return this.viewer ? this.viewer.time : 0; }
    set currentTime(t) {
        if (!this.viewer) return;
        this.viewer.time = Math.max(0, Number(t) || 0);
        this.viewer.dirty = true;
    }
    get duration() { return this.viewer && this.viewer.scene ? this.viewer.duration() : 0; }
    get playbackRate() { return this.viewer ? this.viewer.speed : 1; }
    set playbackRate(r) { if (this.viewer) this.viewer.speed = Number(r) || 1; }
    // The clip names of the object, known from its manifest (the clips
    // event).
    get clips() { return this.viewer && this.viewer.scene ? [...this.viewer.scene.clipNames] : []; }
    // The clip playing (or about to, once buffered).
    get clip() { return this.viewer && (this.viewer.nextClip || this.viewer.clipName) || null; }
    set clip(name) { this.setAttribute('clip', name); }
    // Back to the framing of the first view.
    resetView() { if (this.viewer && this.viewer.camera) this.viewer.camera.reset(); }
}

if (!customElements.get('w3dc-model')) customElements.define('w3dc-model', W3DCModel);

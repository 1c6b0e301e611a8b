// The catalog page: one card per object of /api/objects, with its poster
// (or, when the poster route fails, a monogram) and its sizes.

import { fetchJSON, formatBytes, formatCount } from './fetch.js';

const el = (tag, cls, text) => {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined) e.textContent = text;
    return e;
};

// Initials of up to three words of the name ("CesiumMilkTruck" -> "CMT").
function monogram(name) {
    const words = String(name).replace(/[_-]+/g, ' ').trim().split(/\s+|(?=[A-Z][a-z])/).filter(Boolean);
    return (words.length > 1 ? words.slice(0, 3).map(w => w[0]).join('') : String(name).slice(0, 2)).toUpperCase();
}

// A stable hue per name, so posterless cards tell themselves apart.
function hue(name) {
    let h = 0;
    for (const c of String(name)) h = (h * 31 + c.codePointAt(0)) >>> 0;
    return h % 360;
}

function card(o) {
    const li = el('li');
    const a = el('a', 'card');
    a.href = '/?object=' + encodeURIComponent(o.id);
    const thumb = el('div', 'thumb');
    thumb.style.setProperty('--hue', String(hue(o.id)));
    // The monogram stays underneath: the poster fades in over it when it
    // arrives, and a missing poster leaves the monogram.
    thumb.append(el('span', 'initials', monogram(o.name || o.id)));
    if (o.poster) {
        const img = el('img');
        img.alt = '';
        img.loading = 'lazy';
        img.decoding = 'async';
        img.width = 256;
        img.height = 256;
        img.addEventListener('load', () => img.classList.add('loaded'), { once: true });
        img.addEventListener('error', () => img.remove(), { once: true });
        img.src = o.poster + (o.poster.includes('?') ? '&' : '?') + 'w=256&h=256';
        thumb.append(img);
    }
    const clips = (o.clips || []).length;
    if (clips) thumb.append(el('span', 'anim-tag', clips === 1 ? 'animated' : `${clips} clips`));
    const body = el('div', 'card-body');
    body.append(el('h2', 'card-name', o.name || o.id));
    const facts = el('ul', 'facts');
    const fact = (value, unit) => {
        const f = el('li');
        f.append(el('b', '', value), ' ' + unit);
        facts.append(f);
    };
    fact(formatCount(o.triangles), 'tris');
    if (o.bones) fact(formatCount(o.bones), 'bones');
    if (clips) fact(formatCount(clips), clips === 1 ? 'clip' : 'clips');
    fact(formatBytes(o.raw_bytes), 'coded');
    body.append(facts);
    a.title = `${o.name || o.id}: ${formatCount(o.vertices)} vertices, ${formatCount(o.triangles)} triangles` +
              (clips ? `, clips ${o.clips.join(', ')}` : '') +
              `; ${formatBytes(o.raw_bytes)} coded, ${formatBytes(o.decoded_bytes)} decoded`;
    a.append(thumb, body);
    li.append(a);
    return li;
}

// Renders the catalog into the page.  Returns the object list (the test
// hook reports its length); shows failures through onError.
export async function showCatalog(onError) {
    const list = document.getElementById('cards');
    const summary = document.getElementById('catalog-summary');
    let data;
    try {
        data = await fetchJSON('/api/objects', 'catalog');
    } catch (e) {
        summary.textContent = 'The catalog could not be loaded.';
        onError(e);
        return [];
    }
    const objects = Array.isArray(data.objects) ? data.objects : [];
    list.replaceChildren(...objects.map(card));
    if (!objects.length) {
        summary.textContent = 'No objects yet: pack a model with `w3dc pack` into the content folder.';
    } else {
        const tris = objects.reduce((s, o) => s + (o.triangles || 0), 0);
        const bytes = objects.reduce((s, o) => s + (o.raw_bytes || 0), 0);
        summary.textContent = `${objects.length} object${objects.length > 1 ? 's' : ''} · ${formatCount(tris)} triangles · ${formatBytes(bytes)} of coded streams`;
    }
    return objects;
}

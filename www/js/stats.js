// The stats panel: labelled values in a <dl> (if there is one), and the
// raw numbers the test hook reports (window.__w3dc.stats).

const LABELS = {
    path: 'Path', reason: 'Why', webgl: 'Renderer', decoders: 'Decoders', fetched: 'Fetched',
    download: 'Download', decode: 'Decode', prepare: 'Prepare', ttff: 'First frame', fps: 'FPS',
    triangles: 'Triangles', vertices: 'Vertices', draws: 'Draw calls', skinning: 'Skinning',
};

export class Stats {
    constructor(list) {
        this.rows = new Map();
        this.values = { fps: 0, ttffMs: null, frames: 0 };
        this.window = [];
        if (list) list.replaceChildren();  // a view loaded again starts afresh
        for (const key of list ? Object.keys(LABELS) : []) {
            const dt = document.createElement('dt'), dd = document.createElement('dd');
            dt.textContent = LABELS[key];
            dd.textContent = '–';
            dt.hidden = dd.hidden = true;
            list.append(dt, dd);
            this.rows.set(key, { dt, dd });
        }
    }

    set(key, text) {
        const row = this.rows.get(key);
        if (!row) return;
        row.dd.textContent = text;
        row.dd.title = text;
        row.dt.hidden = row.dd.hidden = false;
    }

    // Time to first frame, from navigation start (performance.now()'s origin).
    firstFrame(now) {
        this.values.ttffMs = now;
        this.set('ttff', `${now.toFixed(0)} ms`);
    }

    // Counts a drawn frame; the rate is over the last second of frames.
    frame(now) {
        this.values.frames++;
        const w = this.window;
        w.push(now);
        while (w.length && now - w[0] > 1000) w.shift();
        if (w.length > 1 && !(now - this.shown < 250)) {  // the text at most 4 times a second
            const fps = ((w.length - 1) * 1000) / (w[w.length - 1] - w[0]);
            this.values.fps = fps;
            this.set('fps', fps < 10 ? fps.toFixed(1) : fps.toFixed(0));
            this.shown = now;
        }
    }
}

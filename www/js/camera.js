// Orbit camera: yaw/pitch around a target, distance along the view axis.
// Input through Pointer Events, so mouse, pen and touch share one path:
// one pointer orbits (right button or shift: pans), two pointers pinch to
// zoom and drag to pan; the wheel zooms; a double click frames the model.

import { lookAt, perspective } from './mat4.js';

const MIN_PITCH = -1.5, MAX_PITCH = 1.5;

export class OrbitCamera {
    constructor(element, onChange) {
        this.element = element;
        this.onChange = onChange;
        this.target = [0, 0, 0];
        this.yaw = 0.6;
        this.pitch = 0.25;
        this.distance = 3;
        this.radius = 1;
        this.fovy = 40 * Math.PI / 180;
        this.home = null;
        this.view = new Float32Array(16);
        this.proj = new Float32Array(16);
        this.eye = [0, 0, 0];
        this.pointers = new Map();
        this.listen();
    }

    // Frames a bounding box: target at its centre, distance such that the
    // bounding sphere fits the narrower field of view with a margin.
    frame(min, max) {
        this.target = [0, 1, 2].map(i => (min[i] + max[i]) / 2);
        this.radius = Math.max(1e-6, Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]) / 2);
        this.distance = this.radius / Math.sin(this.fovy / 2) * 1.25;
        this.yaw = 0.55;
        this.pitch = 0.2;
        this.home = { target: [...this.target], distance: this.distance };
        this.changed();
    }

    reset() {
        if (!this.home) return;
        this.target = [...this.home.target];
        this.distance = this.home.distance;
        this.yaw = 0.55;
        this.pitch = 0.2;
        this.changed();
    }

    // Computes view and projection for a viewport of aspect w/h; the near
    // and far planes follow the distance so depth precision stays good.
    update(aspect) {
        // A portrait viewport narrows the horizontal field: widen the
        // distance so the model still fits across.
        const fit = aspect < 1 ? 1 / aspect : 1;
        const d = this.distance * fit;
        const cp = Math.cos(this.pitch);
        this.eye = [
            this.target[0] + d * cp * Math.sin(this.yaw),
            this.target[1] + d * Math.sin(this.pitch),
            this.target[2] + d * cp * Math.cos(this.yaw),
        ];
        lookAt(this.view, this.eye, this.target, [0, 1, 0]);
        const near = Math.max(d - this.radius * 4, d * 0.01, 1e-4);
        perspective(this.proj, this.fovy, aspect, near, d + this.radius * 8);
    }

    changed() {
        if (this.onChange) this.onChange();
    }

    orbit(dx, dy) {
        const h = this.element.clientHeight || 1;
        this.yaw -= dx / h * Math.PI;
        this.pitch = Math.min(MAX_PITCH, Math.max(MIN_PITCH, this.pitch + dy / h * Math.PI));
        this.changed();
    }

    // Moves the target in the view plane by a screen-space delta.
    pan(dx, dy) {
        const h = this.element.clientHeight || 1;
        const s = 2 * this.distance * Math.tan(this.fovy / 2) / h;
        const v = this.view;  // rows of the rotation: camera right and up
        for (let i = 0; i < 3; i++)
            this.target[i] += (-dx * v[4 * i] + dy * v[4 * i + 1]) * s;
        this.changed();
    }

    zoom(factor) {
        const r = this.radius;
        this.distance = Math.min(r * 40, Math.max(r * 0.05, this.distance * factor));
        this.changed();
    }

    listen() {
        const el = this.element;
        let last = null;  // previous centroid and spread of the active pointers
        const gesture = () => {
            const ps = [...this.pointers.values()];
            const cx = ps.reduce((s, p) => s + p.x, 0) / ps.length;
            const cy = ps.reduce((s, p) => s + p.y, 0) / ps.length;
            const spread = ps.length > 1 ? Math.hypot(ps[0].x - ps[1].x, ps[0].y - ps[1].y) : 0;
            return { cx, cy, spread, n: ps.length };
        };
        el.addEventListener('pointerdown', e => {
            el.setPointerCapture(e.pointerId);
            this.pointers.set(e.pointerId, { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey });
            last = gesture();
        });
        el.addEventListener('pointermove', e => {
            const p = this.pointers.get(e.pointerId);
            if (!p) return;
            p.x = e.clientX;
            p.y = e.clientY;
            const g = gesture();
            if (last && g.n === last.n) {
                const dx = g.cx - last.cx, dy = g.cy - last.cy;
                if (g.n >= 2) {
                    if (last.spread > 0 && g.spread > 0) this.zoom(last.spread / g.spread);
                    this.pan(dx, dy);
                } else if (p.pan) {
                    this.pan(dx, dy);
                } else {
                    this.orbit(dx, dy);
                }
            }
            last = g;
        });
        const up = e => {
            this.pointers.delete(e.pointerId);
            last = this.pointers.size ? gesture() : null;
        };
        el.addEventListener('pointerup', up);
        el.addEventListener('pointercancel', up);
        el.addEventListener('wheel', e => {
            e.preventDefault();
            const lines = e.deltaMode === 1 ? 16 : e.deltaMode === 2 ? 400 : 1;
            this.zoom(Math.exp(e.deltaY * lines * 0.0015));
        }, { passive: false });
        el.addEventListener('dblclick', () => this.reset());
        el.addEventListener('contextmenu', e => e.preventDefault());
        el.addEventListener('keydown', e => {
            const step = 24;
            const keys = {
                ArrowLeft: () => this.orbit(-step, 0), ArrowRight: () => this.orbit(step, 0),
                ArrowUp: () => this.orbit(0, -step), ArrowDown: () => this.orbit(0, step),
                '+': () => this.zoom(0.9), '=': () => this.zoom(0.9), '-': () => this.zoom(1.1),
                Home: () => this.reset(),
            };
            if (keys[e.key]) {
                keys[e.key]();
                e.preventDefault();
            }
        });
    }
}

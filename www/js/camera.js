// Orbit camera: yaw/pitch around a target, distance along the view axis.
// Input through Pointer Events, so mouse, pen and touch share one path:
// one pointer orbits (right button or shift: pans), two pointers pinch to
// zoom and drag to pan; the wheel zooms; a double click frames the model.

import { lookAt, perspective } from './mat4.js';

const MIN_PITCH = -1.5, MAX_PITCH = 1.5;
const DEG = Math.PI / 180;

// The framing the viewer shares with the poster renderer (render/render.c
// frame(), docs/HTTP.md "poster.png"): a vertical field of view of 30°, the
// camera orbiting the centre of the box at yaw (about +Y, from +Z towards
// +X) and pitch (elevation), at the nearest distance where all eight
// corners of the box fit the image of this aspect with a 12% margin, and
// no nearer than 1.01 box radii.  The home view is the poster's default
// (yaw 30°, pitch 12°, render.h W3DC_RENDER_PARAMS_DEFAULT), so the poster
// shown while loading and the first frame drawn agree.
export const POSTER_FOVY = 30 * DEG, POSTER_YAW = 30 * DEG, POSTER_PITCH = 12 * DEG;
const POSTER_MARGIN = 1.12;

export function posterDistance(min, max, yaw, pitch, fovy, aspect) {
    const ty = Math.tan(fovy / 2), tx = ty * aspect;
    const centre = [0, 1, 2].map(i => (min[i] + max[i]) / 2);
    const radius = Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]) / 2 || 1;
    const back = [Math.cos(pitch) * Math.sin(yaw), Math.sin(pitch), Math.cos(pitch) * Math.cos(yaw)];
    const r = Math.hypot(back[2], back[0]) || 1;
    const right = [back[2] / r, 0, -back[0] / r];  // up × back, normalised
    const up = [back[1] * right[2] - back[2] * right[1], back[2] * right[0] - back[0] * right[2],
                back[0] * right[1] - back[1] * right[0]];  // back × right
    let dist = 0;
    for (let i = 0; i < 8; i++) {
        const p = [0, 1, 2].map(c => ((i >> c) & 1 ? max[c] : min[c]) - centre[c]);
        const dot = a => p[0] * a[0] + p[1] * a[1] + p[2] * a[2];
        const z = dot(back);
        dist = Math.max(dist, z + POSTER_MARGIN * Math.abs(dot(right)) / tx,
                        z + POSTER_MARGIN * Math.abs(dot(up)) / ty);
    }
    return Math.max(dist, 1.01 * radius);
}

export class OrbitCamera {
    constructor(element, onChange) {
        this.element = element;
        this.onChange = onChange;
        this.target = [0, 0, 0];
        this.yaw = 0.6;
        this.pitch = 0.25;
        this.distance = 3;
        this.radius = 1;
        this.fovy = POSTER_FOVY;
        this.home = null;
        this.box = null;
        this.fitted = false;  // at the home distance, refitted when the aspect changes
        this.aspect = 1;
        this.view = new Float32Array(16);
        this.proj = new Float32Array(16);
        this.eye = [0, 0, 0];
        this.pointers = new Map();
        this.listen();
    }

    // Frames a bounding box as the poster does (posterDistance), from yaw
    // and pitch (radians; the poster's defaults unless given): the home view.
    frame(min, max, yaw = POSTER_YAW, pitch = POSTER_PITCH) {
        this.box = { min: [...min], max: [...max] };
        this.radius = Math.max(1e-6, Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]) / 2);
        this.home = { target: [0, 1, 2].map(i => (min[i] + max[i]) / 2), yaw, pitch };
        const h = this.element.clientHeight;
        if (h) this.aspect = this.element.clientWidth / h;
        this.reset();
    }

    reset() {
        if (!this.home) return;
        this.target = [...this.home.target];
        this.yaw = this.home.yaw;
        this.pitch = this.home.pitch;
        this.fit(this.aspect);
        this.changed();
    }

    fit(aspect) {
        this.aspect = aspect;
        this.distance = posterDistance(this.box.min, this.box.max, this.yaw, this.pitch, this.fovy, aspect);
        this.fitted = true;
    }

    // Computes view and projection for a viewport of aspect w/h; the near
    // and far planes follow the distance so depth precision stays good.
    update(aspect) {
        // Untouched since framed: the home distance follows the viewport's
        // aspect (a portrait one narrows the horizontal field).
        if (this.fitted && aspect !== this.aspect) this.fit(aspect);
        this.aspect = aspect;
        const d = this.distance;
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
        this.fitted = false;
        const h = this.element.clientHeight || 1;
        this.yaw -= dx / h * Math.PI;
        this.pitch = Math.min(MAX_PITCH, Math.max(MIN_PITCH, this.pitch + dy / h * Math.PI));
        this.changed();
    }

    // Moves the target in the view plane by a screen-space delta.
    pan(dx, dy) {
        this.fitted = false;
        const h = this.element.clientHeight || 1;
        const s = 2 * this.distance * Math.tan(this.fovy / 2) / h;
        const v = this.view;  // rows of the rotation: camera right and up
        for (let i = 0; i < 3; i++)
            this.target[i] += (-dx * v[4 * i] + dy * v[4 * i + 1]) * s;
        this.changed();
    }

    zoom(factor) {
        this.fitted = false;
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

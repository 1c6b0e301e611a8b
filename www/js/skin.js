// Bone palettes and CPU skinning (BBA.md §5.6, §6.3-6.6).
//
// A skeleton is { boneCount, parents: Int32Array, bindLocal, inverseBind }
// (matrices f32x16 column-major, bone after bone) and a clip is
// { name, frameCount, framesReady, complete, boneCount, fpsNum, fpsDen,
// locals } with locals the local matrices L of every bone, frame after
// frame (the first framesReady of them while the clip arrives): the W3DS/W3DA
// representations of docs/VBUF.md, whichever side decoded the streams.
//
// This is the viewer's own and not decoders/pose.js: it must work when no
// decoder module loads (the server path), it starts from W3DA's matrices
// rather than BBA fields, and skinVertices is the CPU twin of the vertex
// shader, which the browser tests hold against `w3dc pose`.

import { multiply } from './mat4.js';

// Parents before children whatever the file order (BBA.md §6.3).  Throws
// on a cycle or a parent index out of range.
export function boneOrder(parents) {
    const n = parents.length, order = [], state = new Uint8Array(n);  // 0 new, 1 visiting, 2 done
    const visit = b => {
        if (state[b] === 2) return;
        if (state[b] === 1) throw new Error('skeleton: bone ' + b + ' is its own ancestor');
        state[b] = 1;
        const p = parents[b];
        if (p >= n || p < -1) throw new Error('skeleton: bone ' + b + ' has parent ' + p + ' out of range');
        if (p >= 0) visit(p);
        state[b] = 2;
        order.push(b);
    };
    for (let b = 0; b < n; b++) visit(b);
    return order;
}

// Where time t (seconds) falls in a looping clip: frame j is shown at
// j·den/num s (BBA.md §5.6), so the position is t·num/den, wrapped from the
// last frame back to frame 0.  Returns { frame, alpha }: between frame and
// frame + 1 by alpha; the last frame holds until the wrap (no blend back to
// frame 0), as in decoders/pose.h.  A clip still arriving (framesReady <
// frameCount) holds its last frame received.
export function clipPosition(clip, t) {
    const x = t * clip.fpsNum / clip.fpsDen, n = clip.frameCount, last = clip.framesReady - 1;
    const j = Math.floor(x);
    const frame = ((j % n) + n) % n;
    if (frame >= last) return { frame: last, alpha: 0 };
    return { frame, alpha: x - j };
}

export function clipDuration(clip) {
    return clip.frameCount * clip.fpsDen / clip.fpsNum;
}

export class Skin {
    constructor(skeleton) {
        this.skeleton = skeleton;
        this.boneCount = skeleton.boneCount;
        this.order = boneOrder(skeleton.parents);
        this.global = new Float32Array(16 * this.boneCount);
        this.palette = new Float32Array(16 * this.boneCount);
        this.pose(skeleton.bindLocal, 0);
    }

    // G = G_parent·L, K = G·inverse bind (BBA.md §6.3, §6.4), from the local
    // matrices at element offset `at` of locals.  Returns the palette K.
    pose(locals, at) {
        const { parents, inverseBind } = this.skeleton, G = this.global, K = this.palette;
        for (const b of this.order) {
            const p = parents[b];
            if (p < 0) G.set(locals.subarray(at + 16 * b, at + 16 * b + 16), 16 * b);
            else multiply(G, G, locals, 16 * b, 16 * p, at + 16 * b);
            multiply(K, G, inverseBind, 16 * b, 16 * b, 16 * b);
        }
        return K;
    }

    // The palette at position { frame, alpha } of clip (clip null: the bind
    // pose, K = I).  Between two frames each bone's local matrix is split
    // into translation, rotation and scale, which are blended like BBA key
    // frames (BBA.md §5.6: linear, and shortest-arc slerp for the rotation).
    poseAt(clip, { frame, alpha }) {
        if (!clip) return this.pose(this.skeleton.bindLocal, 0);
        const n = 16 * clip.boneCount, at = frame * n;
        if (!(alpha > 0)) return this.pose(clip.locals, at);
        if (!this.blend) this.blend = new Float32Array(n);
        for (let b = 0; b < clip.boneCount; b++)
            blendLocal(clip.locals, at + 16 * b, at + n + 16 * b, alpha, this.blend, 16 * b);
        return this.pose(this.blend, 0);
    }
}

// m (at offset o) = T·R·S: translation, unit quaternion [x, y, z, w] and
// per-axis scale (a mirror goes into a negative x scale).  Returns false
// when m is not of that form (a shear, from a scaleOrientation or a
// non-uniform scale under a rotated parent frame): it is then not blended.
function decompose(m, o, out) {
    const s = [0, 1, 2].map(c => Math.hypot(m[o + 4 * c], m[o + 4 * c + 1], m[o + 4 * c + 2]));
    const det = m[o] * (m[o + 5] * m[o + 10] - m[o + 6] * m[o + 9]) - m[o + 4] * (m[o + 1] * m[o + 10] - m[o + 2] * m[o + 9])
              + m[o + 8] * (m[o + 1] * m[o + 6] - m[o + 2] * m[o + 5]);
    if (det < 0) s[0] = -s[0];
    if (!s.every(v => Math.abs(v) > 1e-12)) return false;
    const r = [0, 1, 2].map(c => [0, 1, 2].map(k => m[o + 4 * c + k] / s[c]));  // r[col][row]
    for (let a = 0; a < 3; a++)
        for (let b = a + 1; b < 3; b++)
            if (Math.abs(r[a][0] * r[b][0] + r[a][1] * r[b][1] + r[a][2] * r[b][2]) > 1e-4) return false;
    // Rotation matrix -> quaternion (Shepperd: the largest diagonal term).
    const m00 = r[0][0], m11 = r[1][1], m22 = r[2][2], tr = m00 + m11 + m22, q = out.q;
    if (tr > 0) {
        const k = 0.5 / Math.sqrt(tr + 1);
        q[3] = 0.25 / k; q[0] = (r[1][2] - r[2][1]) * k; q[1] = (r[2][0] - r[0][2]) * k; q[2] = (r[0][1] - r[1][0]) * k;
    } else if (m00 > m11 && m00 > m22) {
        const k = 2 * Math.sqrt(1 + m00 - m11 - m22);
        q[3] = (r[1][2] - r[2][1]) / k; q[0] = 0.25 * k; q[1] = (r[1][0] + r[0][1]) / k; q[2] = (r[2][0] + r[0][2]) / k;
    } else if (m11 > m22) {
        const k = 2 * Math.sqrt(1 + m11 - m00 - m22);
        q[3] = (r[2][0] - r[0][2]) / k; q[0] = (r[1][0] + r[0][1]) / k; q[1] = 0.25 * k; q[2] = (r[2][1] + r[1][2]) / k;
    } else {
        const k = 2 * Math.sqrt(1 + m22 - m00 - m11);
        q[3] = (r[0][1] - r[1][0]) / k; q[0] = (r[2][0] + r[0][2]) / k; q[1] = (r[2][1] + r[1][2]) / k; q[2] = 0.25 * k;
    }
    out.t = [m[o + 12], m[o + 13], m[o + 14]];
    out.s = s;
    return true;
}

const A = { q: [0, 0, 0, 1] }, B = { q: [0, 0, 0, 1] };

// The local matrix between L[oa] and L[ob] at alpha, into out[oo].
function blendLocal(L, oa, ob, alpha, out, oo) {
    if (!decompose(L, oa, A) || !decompose(L, ob, B)) {
        for (let e = 0; e < 16; e++) out[oo + e] = L[oa + e];
        return;
    }
    const a = A.q, b = B.q;
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3], sign = 1;
    if (d < 0) { d = -d; sign = -1; }  // the shorter arc
    let wa = 1 - alpha, wb = alpha * sign;
    const theta = Math.acos(Math.min(1, d));
    if (theta > 1e-6) {
        const st = Math.sin(theta);
        wa = Math.sin((1 - alpha) * theta) / st;
        wb = sign * Math.sin(alpha * theta) / st;
    }
    const q = [0, 1, 2, 3].map(i => wa * a[i] + wb * b[i]);
    const l = Math.hypot(...q);
    const [x, y, z, w] = q.map(v => v / l);
    const t = [0, 1, 2].map(i => A.t[i] + (B.t[i] - A.t[i]) * alpha);
    const s = [0, 1, 2].map(i => A.s[i] + (B.s[i] - A.s[i]) * alpha);
    const R = [1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),
               2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w),
               2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)];
    for (let c = 0; c < 3; c++) {
        for (let k = 0; k < 3; k++) out[oo + 4 * c + k] = R[3 * c + k] * s[c];
        out[oo + 4 * c + 3] = 0;
    }
    out[oo + 12] = t[0]; out[oo + 13] = t[1]; out[oo + 14] = t[2]; out[oo + 15] = 1;
}

// Linear blend skinning with 4 weights, the math of the vertex shader
// (shaders.js modelVertex): Σ w·K[j] divided by Σ w, applied to (x, y, z, 1)
// and to the normal (x, y, z, 0); a vertex whose weights sum to 0 is left
// as it is.  Positions only when outNormals is null.
export function skinVertices(mesh, palette, outPositions, outNormals = null) {
    const { positions: P, normals: N, joints: J, weights: W, vertexCount } = mesh;
    for (let v = 0; v < vertexCount; v++) {
        const v3 = 3 * v, v4 = 4 * v;
        const s = W[v4] + W[v4 + 1] + W[v4 + 2] + W[v4 + 3];
        const x = P[v3], y = P[v3 + 1], z = P[v3 + 2];
        if (!(s > 0)) {
            outPositions[v3] = x; outPositions[v3 + 1] = y; outPositions[v3 + 2] = z;
            if (outNormals) outNormals.set(N.subarray(v3, v3 + 3), v3);
            continue;
        }
        // The 12 elements of Σ w·K[j] that a point and a normal use, in
        // scalars: a first decode runs this unoptimised over every vertex
        // (the scene's bounds), where an array of 16 cost 3x the time.
        let k0 = 0, k1 = 0, k2 = 0, k4 = 0, k5 = 0, k6 = 0, k8 = 0, k9 = 0, k10 = 0, k12 = 0, k13 = 0, k14 = 0;
        for (let i = 0; i < 4; i++) {
            const w = W[v4 + i] / s;
            if (w === 0) continue;
            const o = 16 * J[v4 + i];
            k0 += w * palette[o]; k1 += w * palette[o + 1]; k2 += w * palette[o + 2];
            k4 += w * palette[o + 4]; k5 += w * palette[o + 5]; k6 += w * palette[o + 6];
            k8 += w * palette[o + 8]; k9 += w * palette[o + 9]; k10 += w * palette[o + 10];
            k12 += w * palette[o + 12]; k13 += w * palette[o + 13]; k14 += w * palette[o + 14];
        }
        outPositions[v3] = k0 * x + k4 * y + k8 * z + k12;
        outPositions[v3 + 1] = k1 * x + k5 * y + k9 * z + k13;
        outPositions[v3 + 2] = k2 * x + k6 * y + k10 * z + k14;
        if (outNormals) {
            const nx = N[v3], ny = N[v3 + 1], nz = N[v3 + 2];
            outNormals[v3] = k0 * nx + k4 * ny + k8 * nz;
            outNormals[v3 + 1] = k1 * nx + k5 * ny + k9 * nz;
            outNormals[v3 + 2] = k2 * nx + k6 * ny + k10 * nz;
        }
    }
    return outPositions;
}

// Bone palettes and CPU skinning (BBA.md §5.6, §6.3-6.6).
//
// A skeleton is { boneCount, parents: Int32Array, bindLocal, inverseBind }
// (matrices f32x16 column-major, bone after bone) and a clip is
// { name, frameCount, boneCount, fpsNum, fpsDen, locals } with locals the
// local matrices L of every bone, frame after frame: the W3DS/W3DA
// representations of docs/VBUF.md, whichever side decoded the streams.

import { multiply, transformPoint } from './mat4.js';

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

// The output frame shown at time t (seconds) of a looping clip:
// frame j is shown at j·den/num s (BBA.md §5.6), so j = floor(t·num/den),
// wrapped from the last frame back to frame 0.
export function frameAt(clip, t) {
    const j = Math.floor(t * clip.fpsNum / clip.fpsDen);
    return ((j % clip.frameCount) + clip.frameCount) % clip.frameCount;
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

    // The palette of frame j of clip (null: the bind pose, K = I).
    poseFrame(clip, j) {
        if (!clip) return this.pose(this.skeleton.bindLocal, 0);
        return this.pose(clip.locals, j * 16 * clip.boneCount);
    }
}

// Linear blend skinning with 4 weights, the math of the vertex shader
// (shaders.js modelVertex): Σ w·K[j] divided by Σ w, applied to (x, y, z, 1)
// and to the normal (x, y, z, 0); a vertex whose weights sum to 0 is left
// as it is.  Positions only when outNormals is null.
export function skinVertices(mesh, palette, outPositions, outNormals = null) {
    const { positions: P, normals: N, joints: J, weights: W, vertexCount } = mesh;
    const k = new Float64Array(16);
    for (let v = 0; v < vertexCount; v++) {
        const s = W[4 * v] + W[4 * v + 1] + W[4 * v + 2] + W[4 * v + 3];
        const x = P[3 * v], y = P[3 * v + 1], z = P[3 * v + 2];
        if (!(s > 0)) {
            outPositions[3 * v] = x; outPositions[3 * v + 1] = y; outPositions[3 * v + 2] = z;
            if (outNormals) outNormals.set(N.subarray(3 * v, 3 * v + 3), 3 * v);
            continue;
        }
        k.fill(0);
        for (let i = 0; i < 4; i++) {
            const w = W[4 * v + i] / s;
            if (w === 0) continue;
            const o = 16 * J[4 * v + i];
            for (let e = 0; e < 16; e++) k[e] += w * palette[o + e];
        }
        transformPoint(outPositions, k, x, y, z, 3 * v);
        if (outNormals) {
            const nx = N[3 * v], ny = N[3 * v + 1], nz = N[3 * v + 2];
            outNormals[3 * v] = k[0] * nx + k[4] * ny + k[8] * nz;
            outNormals[3 * v + 1] = k[1] * nx + k[5] * ny + k[9] * nz;
            outNormals[3 * v + 2] = k[2] * nx + k[6] * ny + k[10] * nz;
        }
    }
    return outPositions;
}

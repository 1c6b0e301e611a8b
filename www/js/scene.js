// From decoded resources to what the renderer draws: shapes with their
// transform, mesh, materials (the seed's defaults filled in), skin and
// clips, and the world bounds that frame the camera.
//
// A decoded mesh (decode.js, either path) is { vertexCount, positions,
// normals | null, uvs | null, joints | null, weights | null, indices,
// submeshes: [{ material, first, count }] }.

import { Skin, skinVertices } from './skin.js';

// Seed §3.4 / VRML97 Material defaults.
const MATERIAL_DEFAULTS = { diffuse: [0.8, 0.8, 0.8], emissive: [0, 0, 0], specular: [0, 0, 0],
                            ambient: 0.2, shininess: 0.2, transparency: 0 };

const clamp01 = x => Math.min(1, Math.max(0, x));

function material(m, image) {
    const pick = (k, n) => {
        const v = m && m[k];
        if (n === 1) return Number.isFinite(v) ? clamp01(v) : MATERIAL_DEFAULTS[k];
        return Array.isArray(v) && v.length === 3 && v.every(Number.isFinite) ? v.map(clamp01) : MATERIAL_DEFAULTS[k];
    };
    return { diffuse: pick('diffuse', 3), emissive: pick('emissive', 3), specular: pick('specular', 3),
             ambient: pick('ambient', 1), shininess: pick('shininess', 1), transparency: pick('transparency', 1),
             image: image || null };
}

// Area-weighted vertex normals for a mesh that carries none.
function computeNormals(positions, indices, vertexCount) {
    const n = new Float32Array(3 * vertexCount);
    for (let t = 0; t < indices.length; t += 3) {
        const a = 3 * indices[t], b = 3 * indices[t + 1], c = 3 * indices[t + 2];
        const ux = positions[b] - positions[a], uy = positions[b + 1] - positions[a + 1], uz = positions[b + 2] - positions[a + 2];
        const vx = positions[c] - positions[a], vy = positions[c + 1] - positions[a + 1], vz = positions[c + 2] - positions[a + 2];
        const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
        for (const i of [a, b, c]) { n[i] += nx; n[i + 1] += ny; n[i + 2] += nz; }
    }
    for (let i = 0; i < n.length; i += 3) {
        const l = Math.hypot(n[i], n[i + 1], n[i + 2]) || 1;
        n[i] /= l; n[i + 1] /= l; n[i + 2] /= l;
    }
    return n;
}

// A joint index the skeleton does not have gets weight 0 (BBA.md §6.5);
// returns how many weights were dropped.
function dropUnknownJoints(mesh, boneCount) {
    let dropped = 0;
    const J = mesh.joints, W = mesh.weights;
    for (let i = 0; i < J.length; i++) {
        if (J[i] >= boneCount && W[i] !== 0) {
            if (!dropped) mesh.weights = W.slice();  // the decoded array may be shared
            mesh.weights[i] = 0;
            J[i] = 0;
            dropped++;
        }
    }
    return dropped;
}

// One manifest shape s (index i) from its decoded resources { mesh,
// skeleton | null, clips: [...] } and images (per material, an
// ImageBitmap or null); what it could not use goes to warnings.
export function buildShape(s, i, d, images, warnings) {
    const mesh = d.mesh;
    if (!mesh.normals) mesh.normals = computeNormals(mesh.positions, mesh.indices, mesh.vertexCount);
    const transform = new Float32Array(Array.isArray(s.transform) && s.transform.length === 16
        ? s.transform : [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    const materials = (s.materials && s.materials.length ? s.materials : [{}])
        .map((m, k) => material(m, images && images[k]));
    let skin = null;
    if (mesh.joints && mesh.weights && d.skeleton) {
        const dropped = dropUnknownJoints(mesh, d.skeleton.boneCount);
        if (dropped) warnings.push(`shape ${i}: ${dropped} weights name bones the skeleton lacks; ignored`);
        skin = new Skin(d.skeleton);
    }
    return { index: i, transform, mesh, materials, skin, clips: skin ? d.clips : [] };
}

// The world bounds of shapes as shown at t = 0: a skinned shape's bind pose
// may be far from its animation (a T-pose, or a skin bound in another
// space), so it is measured posed at frame 0 of its first clip.
export function sceneBounds(shapes) {
    let x0 = Infinity, y0 = Infinity, z0 = Infinity, x1 = -Infinity, y1 = -Infinity, z1 = -Infinity;
    for (const s of shapes) {
        const P = s.skin ? skinVertices(s.mesh, s.skin.poseAt(s.clips[0] || null, { frame: 0, alpha: 0 }),
                                        new Float32Array(s.mesh.positions.length)) : s.mesh.positions;
        // mat4.js transformPoint in scalars: a first load runs this
        // unoptimised over every vertex.
        const m = s.transform;
        for (let v = 0; v < P.length; v += 3) {
            const x = P[v], y = P[v + 1], z = P[v + 2];
            const px = m[0] * x + m[4] * y + m[8] * z + m[12];
            const py = m[1] * x + m[5] * y + m[9] * z + m[13];
            const pz = m[2] * x + m[6] * y + m[10] * z + m[14];
            if (px < x0) x0 = px;
            if (px > x1) x1 = px;
            if (py < y0) y0 = py;
            if (py > y1) y1 = py;
            if (pz < z0) z0 = pz;
            if (pz > z1) z1 = pz;
        }
    }
    if (!Number.isFinite(x0)) return { min: [-1, -1, -1], max: [1, 1, 1] };
    return { min: [x0, y0, z0], max: [x1, y1, z1] };
}

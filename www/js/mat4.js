// Column-major 4x4 matrices in Float32Array(16) or plain arrays, as WebGL
// takes them (uniformMatrix4fv(loc, false, m)).  Only what the viewer needs.

export function identity(out = new Float32Array(16)) {
    out.fill(0);
    out[0] = out[5] = out[10] = out[15] = 1;
    return out;
}

// out = a · b.  out may alias a or b.  oa/ob/oo: element offsets, so bone
// palettes stored back to back multiply in place without subarray views.
export function multiply(out, a, b, oo = 0, oa = 0, ob = 0) {
    const a00 = a[oa], a01 = a[oa + 1], a02 = a[oa + 2], a03 = a[oa + 3];
    const a10 = a[oa + 4], a11 = a[oa + 5], a12 = a[oa + 6], a13 = a[oa + 7];
    const a20 = a[oa + 8], a21 = a[oa + 9], a22 = a[oa + 10], a23 = a[oa + 11];
    const a30 = a[oa + 12], a31 = a[oa + 13], a32 = a[oa + 14], a33 = a[oa + 15];
    for (let c = 0; c < 4; c++) {
        const b0 = b[ob + 4 * c], b1 = b[ob + 4 * c + 1], b2 = b[ob + 4 * c + 2], b3 = b[ob + 4 * c + 3];
        out[oo + 4 * c] = a00 * b0 + a10 * b1 + a20 * b2 + a30 * b3;
        out[oo + 4 * c + 1] = a01 * b0 + a11 * b1 + a21 * b2 + a31 * b3;
        out[oo + 4 * c + 2] = a02 * b0 + a12 * b1 + a22 * b2 + a32 * b3;
        out[oo + 4 * c + 3] = a03 * b0 + a13 * b1 + a23 * b2 + a33 * b3;
    }
    return out;
}

export function perspective(out, fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), nf = 1 / (near - far);
    out.fill(0);
    out[0] = f / aspect;
    out[5] = f;
    out[10] = (far + near) * nf;
    out[11] = -1;
    out[14] = 2 * far * near * nf;
    return out;
}

export function lookAt(out, eye, target, up) {
    let zx = eye[0] - target[0], zy = eye[1] - target[1], zz = eye[2] - target[2];
    let l = Math.hypot(zx, zy, zz) || 1;
    zx /= l; zy /= l; zz /= l;
    let xx = up[1] * zz - up[2] * zy, xy = up[2] * zx - up[0] * zz, xz = up[0] * zy - up[1] * zx;
    l = Math.hypot(xx, xy, xz) || 1;
    xx /= l; xy /= l; xz /= l;
    const yx = zy * xz - zz * xy, yy = zz * xx - zx * xz, yz = zx * xy - zy * xx;
    out[0] = xx; out[1] = yx; out[2] = zx; out[3] = 0;
    out[4] = xy; out[5] = yy; out[6] = zy; out[7] = 0;
    out[8] = xz; out[9] = yz; out[10] = zz; out[11] = 0;
    out[12] = -(xx * eye[0] + xy * eye[1] + xz * eye[2]);
    out[13] = -(yx * eye[0] + yy * eye[1] + yz * eye[2]);
    out[14] = -(zx * eye[0] + zy * eye[1] + zz * eye[2]);
    out[15] = 1;
    return out;
}

// The inverse transpose of m's upper 3x3, as a mat3 (9 floats): the matrix
// that carries normals when m scales unevenly.  A singular m gives identity.
export function normalMatrix(out, m) {
    const a = m[0], b = m[1], c = m[2], d = m[4], e = m[5], f = m[6], g = m[8], h = m[9], i = m[10];
    const A = e * i - f * h, B = f * g - d * i, C = d * h - e * g;
    const det = a * A + b * B + c * C;
    if (Math.abs(det) < 1e-30) {
        out.set([1, 0, 0, 0, 1, 0, 0, 0, 1]);
        return out;
    }
    const s = 1 / det;
    out[0] = A * s; out[1] = B * s; out[2] = C * s;
    out[3] = (c * h - b * i) * s; out[4] = (a * i - c * g) * s; out[5] = (b * g - a * h) * s;
    out[6] = (b * f - c * e) * s; out[7] = (c * d - a * f) * s; out[8] = (a * e - b * d) * s;
    return out;
}

// p' = m · (x, y, z, 1), written to out[oo..oo+2].
export function transformPoint(out, m, x, y, z, oo = 0) {
    out[oo] = m[0] * x + m[4] * y + m[8] * z + m[12];
    out[oo + 1] = m[1] * x + m[5] * y + m[9] * z + m[13];
    out[oo + 2] = m[2] * x + m[6] * y + m[10] * z + m[14];
    return out;
}

// Bone transform math shared by anm.js and pose.js; mirrors decoders/xform.h.
//
// Matrices are Float32Array(16), column-major as WebGL takes them
// (uniformMatrix4fv(loc, false, m)): element (row r, column c) is m[4*c + r].
// Quaternions are Float32Array(4) [x, y, z, w].  A transform is the 17 fields
// of an SBBone / ANM TransformAtom:
//   { rotation: [x, y, z, angle], scaleOrientation: [x, y, z, angle],
//     center: [3], translation: [3], scale: [3] }
// As in the C, every function computes in double and rounds once, when it
// stores its float32 result, so C and JS agree to the float (BBA.md §5.1;
// sin/cos/sqrt come from each platform's libm and may differ in the last
// double ulp, which the float rounding almost always hides).
//
// Functions that return a matrix take an optional `out` (allocated when
// omitted); out may not alias an input unless stated.

/** The identity transform (what ANM writers emit for an unmoved bone). */
export function xformIdentity() {
  return { rotation: [0, 0, 1, 0], scaleOrientation: [0, 0, 1, 0], center: [0, 0, 0], translation: [0, 0, 0], scale: [1, 1, 1] };
}

export function mat4Identity(out = new Float32Array(16)) {
  out.fill(0);
  out[0] = out[5] = out[10] = out[15] = 1;
  return out;
}

/** a · b (apply b first); out may alias neither. */
export function mat4Mul(a, b, out = new Float32Array(16)) {
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      // 0 + … as the C sums from 0: a sum of -0 products is +0.
      out[4 * c + r] = 0 + a[r] * b[4 * c] + a[4 + r] * b[4 * c + 1] + a[8 + r] * b[4 * c + 2] + a[12 + r] * b[4 * c + 3];
    }
  }
  return out;
}

// 3x3 in double, column-major: a[3·column + row].
const m3 = () => new Float64Array(9);

function m3OfMat4(m, r = m3()) {
  for (let c = 0; c < 3; c++) for (let row = 0; row < 3; row++) r[3 * c + row] = m[4 * c + row];
  return r;
}

function m3Mul(x, y, r = m3()) {
  for (let c = 0; c < 3; c++) {
    for (let row = 0; row < 3; row++) {
      r[3 * c + row] = 0 + x[row] * y[3 * c] + x[3 + row] * y[3 * c + 1] + x[6 + row] * y[3 * c + 2];
    }
  }
  return r;
}

// [a | t] rounded to float once.
function mat4OfM3(a, tx, ty, tz, out) {
  for (let c = 0; c < 3; c++) {
    for (let row = 0; row < 3; row++) out[4 * c + row] = a[3 * c + row];
    out[4 * c + 3] = 0;
  }
  out[12] = tx; out[13] = ty; out[14] = tz; out[15] = 1;
  return out;
}

/** Inverse of an affine matrix into out; false (out untouched) when the
 * upper 3x3 is singular or the result is not finite.  out may alias m. */
export function mat4Invert(m, out) {
  const e = m3OfMat4(m), inv = m3();
  inv[0] = e[4] * e[8] - e[7] * e[5];
  inv[1] = e[7] * e[2] - e[1] * e[8];
  inv[2] = e[1] * e[5] - e[4] * e[2];
  inv[3] = e[6] * e[5] - e[3] * e[8];
  inv[4] = e[0] * e[8] - e[6] * e[2];
  inv[5] = e[3] * e[2] - e[0] * e[5];
  inv[6] = e[3] * e[7] - e[6] * e[4];
  inv[7] = e[6] * e[1] - e[0] * e[7];
  inv[8] = e[0] * e[4] - e[3] * e[1];
  const det = e[0] * inv[0] + e[3] * inv[1] + e[6] * inv[2];
  if (det === 0 || !Number.isFinite(det)) return false;
  for (let i = 0; i < 9; i++) inv[i] /= det;
  const t = [0, 0, 0];
  for (let row = 0; row < 3; row++) for (let k = 0; k < 3; k++) t[row] -= inv[3 * k + row] * m[12 + k];
  for (let i = 0; i < 9; i++) if (!Number.isFinite(Math.fround(inv[i]))) return false;
  for (let i = 0; i < 3; i++) if (!Number.isFinite(Math.fround(t[i]))) return false;
  mat4OfM3(inv, t[0], t[1], t[2], out);
  return true;
}

/** m · (p, 1) into out (may alias p). */
export function mat4TransformPoint(m, p, out = new Float32Array(3)) {
  return transform(m, p, 1, out);
}

/** m · (d, 0) into out (may alias d). */
export function mat4TransformDirection(m, d, out = new Float32Array(3)) {
  return transform(m, d, 0, out);
}

function transform(m, v, w, out) {
  const x = v[0], y = v[1], z = v[2];
  for (let r = 0; r < 3; r++) out[r] = m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r] * w;
  return out;
}

/** The quaternion of a rotation by angle about (x, y, z) (any length; a
 * zero or non-finite axis gives the identity). */
export function quatFromAxisAngle(x, y, z, angle, out = new Float32Array(4)) {
  const len = Math.sqrt(x * x + y * y + z * z);
  if (!(len > 0) || !Number.isFinite(len)) return quatIdentity(out);
  const s = Math.sin(angle / 2) / len;
  out[0] = x * s; out[1] = y * s; out[2] = z * s; out[3] = Math.cos(angle / 2);
  return out;
}

function quatIdentity(out) {
  out[0] = out[1] = out[2] = 0;
  out[3] = 1;
  return out;
}

/** q / |q|; the identity for q = 0 or a non-finite |q|.  out may alias q. */
export function quatNormalize(q, out = new Float32Array(4)) {
  const n = Math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(n > 0) || !Number.isFinite(n)) return quatIdentity(out);
  out[0] = q[0] / n; out[1] = q[1] / n; out[2] = q[2] / n; out[3] = q[3] / n;
  return out;
}

// The rotation of q / |q| as a double 3x3 (null for q = 0).
function m3FromQuat(x, y, z, w, r = m3()) {
  const n = x * x + y * y + z * z + w * w;
  if (!(n > 0) || !Number.isFinite(n)) return null;
  const s = 2 / n;  // folds the normalisation into the unit formula
  r[0] = 1 - s * (y * y + z * z);
  r[1] = s * (x * y + w * z);
  r[2] = s * (x * z - w * y);
  r[3] = s * (x * y - w * z);
  r[4] = 1 - s * (x * x + z * z);
  r[5] = s * (y * z + w * x);
  r[6] = s * (x * z + w * y);
  r[7] = s * (y * z - w * x);
  r[8] = 1 - s * (x * x + y * y);
  return r;
}

/** The rotation matrix of q (need not be unit; identity for q = 0). */
export function quatToMat4(q, out = new Float32Array(16)) {
  const r = m3FromQuat(q[0], q[1], q[2], q[3]);
  return r ? mat4OfM3(r, 0, 0, 0, out) : mat4Identity(out);
}

// Rodrigues: R = cosθ·I + sinθ·[u]× + (1 − cosθ)·u·uᵀ, u = axis / |axis|.
function m3FromAxisAngle(x, y, z, angle, r = m3()) {
  const len = Math.sqrt(x * x + y * y + z * z);
  if (!(len > 0) || !Number.isFinite(len)) {
    r.fill(0);
    r[0] = r[4] = r[8] = 1;
    return r;
  }
  const u0 = x / len, u1 = y / len, u2 = z / len;
  const c = Math.cos(angle), s = Math.sin(angle), k = 1 - c;
  const u = [u0, u1, u2];
  for (let col = 0; col < 3; col++) {
    for (let row = 0; row < 3; row++) r[3 * col + row] = k * u[row] * u[col] + (row === col ? c : 0);
  }
  r[1] += s * u2; r[2] -= s * u1;
  r[3] -= s * u2; r[5] += s * u0;
  r[6] += s * u1; r[7] -= s * u0;
  return r;
}

/** The rotation matrix of an SFRotation (zero axis = identity). */
export function mat4FromAxisAngle(x, y, z, angle, out = new Float32Array(16)) {
  return mat4OfM3(m3FromAxisAngle(x, y, z, angle), 0, 0, 0, out);
}

// L = T·C·R·SO·S·SO⁻¹·C⁻¹ = [A | t + c − A·c] with A = R·SO·S·SOᵀ.
function compose(x, r, out) {
  const so = x.scaleOrientation, sc = x.scale, c = x.center, t = x.translation;
  const o = m3FromAxisAngle(so[0], so[1], so[2], so[3]);
  const oso = m3();
  for (let j = 0; j < 3; j++) {
    for (let i = 0; i < 3; i++) {
      let s = 0;
      for (let k = 0; k < 3; k++) s += o[3 * k + i] * sc[k] * o[3 * k + j];
      oso[3 * j + i] = s;
    }
  }
  const a = m3Mul(r, oso);
  const tr = [0, 0, 0];
  for (let row = 0; row < 3; row++) {
    let ac = 0;
    for (let k = 0; k < 3; k++) ac += a[3 * k + row] * c[k];
    tr[row] = t[row] + c[row] - ac;
  }
  return mat4OfM3(a, tr[0], tr[1], tr[2], out);
}

/** The local matrix of a Transform (BBA.md §6.1, VRML97 §6.52). */
export function xformLocalMatrix(x, out = new Float32Array(16)) {
  const rot = x.rotation;
  return compose(x, m3FromAxisAngle(rot[0], rot[1], rot[2], rot[3]), out);
}

/** The same with R(rotation) replaced by the upper 3x3 of `rotation`. */
export function xformCompose(x, rotation, out = new Float32Array(16)) {
  return compose(x, m3OfMat4(rotation), out);
}

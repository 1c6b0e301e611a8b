// Poses: what a BBA stream does to an ANM skeleton (BBA.md §5.4-5.6, §6).
// Mirrors decoders/pose.h function for function, with the same arithmetic
// (doubles, rounded to float where the C stores floats):
//
//   skeleton(anm)                  hierarchy order, boneID map, initial pose,
//                                  inverse bind matrices (w3dc_pose_skeleton_init)
//   new Clip(skel, bbaHeader)      the key poses of one stream:
//     clip.addFrame(frame)         apply a decoded BBA frame (streaming)
//     clip.frameAt(t, loop)        output-frame position of time t (seconds)
//     clip.sample(frame, out)      the pose at a (fractional) frame position
//   clipDecode(skel, bytes)        a whole .bba into a Clip
//   interpolate, localMatrix, matrices, normalMatrices, skin   (§6.1-6.5)
//
// A pose is a Float64Array of POSE_STRIDE numbers per bone (skeleton
// order): translation[3], rotation quaternion[4] (x, y, z, w), scale[3],
// scaleOrientation quaternion[4], center[3]; offsets POSE_T, POSE_R,
// POSE_S, POSE_SO, POSE_C.  Matrices are Float32Array, 16 per bone,
// column-major (xform.js).
//
// Timing (§5.6): output frame j is shown at t = j·fpsDen/fpsNum.  Keys sit
// on the output-frame timeline (a key with keyFrameIndex n comes n + 1
// frames after the previous one; the first key is n frames after frame -1,
// the initial pose); a fractional or interpolated frame blends the two
// surrounding keys: linear translation, scale and center, shortest-arc
// slerp of the rotations.  Looping wraps from the last frame to frame 0
// without interpolation.

import { hierarchy, bind, MAX_BONE_ID } from './anm.js';
import { Decoder, eulerFromQuat, eulerToQuat, FRAME_I, NUM_COMPONENTS, TX, R1, SX, SOX, SOY, SOZ, SOA, CX } from './bba.js';
import { mat4Invert, mat4Mul, mat4TransformDirection, mat4TransformPoint, quatFromAxisAngle, quatToMat4, xformCompose } from './xform.js';

export const POSE_T = 0, POSE_R = 3, POSE_S = 7, POSE_SO = 10, POSE_C = 14, POSE_STRIDE = 17;
export const NO_BONE = 0xffff;

// ---------------------------------------------------------------------------
// Rotations

const f32q = new Float32Array(4);

// SFRotation -> quaternion, rounded to float as w3dc_quat_from_axis_angle.
function quatOfAxisAngle(aa, out, o) {
  quatFromAxisAngle(aa[0], aa[1], aa[2], aa[3], f32q);
  out[o] = f32q[0]; out[o + 1] = f32q[1]; out[o + 2] = f32q[2]; out[o + 3] = f32q[3];
}

// Unit quaternion -> SFRotation (axis, angle); the identity is (0 0 1, 0).
function axisAngleOfQuat(q, o, aa) {
  const s = Math.sqrt(q[o] * q[o] + q[o + 1] * q[o + 1] + q[o + 2] * q[o + 2]);
  if (!(s > 0)) {
    aa[0] = 0; aa[1] = 0; aa[2] = 1; aa[3] = 0;
    return aa;
  }
  aa[0] = q[o] / s; aa[1] = q[o + 1] / s; aa[2] = q[o + 2] / s;
  aa[3] = 2 * Math.atan2(s, q[o + 3]);
  return aa;
}

// The rotation of the upper 3x3 of m, whose columns are orthonormal
// (Shepperd: divide by the largest of the four candidate terms).
function quatOfRotation(m, q, o) {
  const R = (row, col) => m[4 * col + row];
  const tr = R(0, 0) + R(1, 1) + R(2, 2);
  let s, x, y, z, w;
  if (tr > 0) {
    s = 2 * Math.sqrt(tr + 1);
    w = s / 4; x = (R(2, 1) - R(1, 2)) / s; y = (R(0, 2) - R(2, 0)) / s; z = (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
    s = 2 * Math.sqrt(1 + R(0, 0) - R(1, 1) - R(2, 2));
    w = (R(2, 1) - R(1, 2)) / s; x = s / 4; y = (R(0, 1) + R(1, 0)) / s; z = (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) > R(2, 2)) {
    s = 2 * Math.sqrt(1 + R(1, 1) - R(0, 0) - R(2, 2));
    w = (R(0, 2) - R(2, 0)) / s; x = (R(0, 1) + R(1, 0)) / s; y = s / 4; z = (R(1, 2) + R(2, 1)) / s;
  } else {
    s = 2 * Math.sqrt(1 + R(2, 2) - R(0, 0) - R(1, 1));
    w = (R(1, 0) - R(0, 1)) / s; x = (R(0, 2) + R(2, 0)) / s; y = (R(1, 2) + R(2, 1)) / s; z = s / 4;
  }
  const n = Math.sqrt(x * x + y * y + z * z + w * w);
  q[o] = x / n; q[o + 1] = y / n; q[o + 2] = z / n; q[o + 3] = w / n;
}

// §5.6: shortest arc, slerp; normalised lerp below 1e-6 rad.
function slerp(a, ao, b, bo, t, out, oo) {
  let dot = a[ao] * b[bo] + a[ao + 1] * b[bo + 1] + a[ao + 2] * b[bo + 2] + a[ao + 3] * b[bo + 3];
  let sign = 1, wa, wb;
  if (dot < 0) { sign = -1; dot = -dot; }
  if (dot > 1) dot = 1;
  if (Math.acos(dot) < 1e-6) {
    wa = 1 - t; wb = t;
  } else {
    const theta = Math.acos(dot), s = Math.sin(theta);
    wa = Math.sin((1 - t) * theta) / s;
    wb = Math.sin(t * theta) / s;
  }
  wb *= sign;
  let n = 0;
  for (let i = 0; i < 4; i++) {
    out[oo + i] = wa * a[ao + i] + wb * b[bo + i];
    n += out[oo + i] * out[oo + i];
  }
  n = Math.sqrt(n);
  for (let i = 0; i < 4; i++) out[oo + i] /= n;
}

/** Blend of bone entries: a[ao..], b[bo..] -> out[oo..] (one bone), linear
 * for translation, scale, center, shortest-arc slerp for the rotations
 * (w3dc_pose_interpolate). */
export function interpolate(a, ao, b, bo, alpha, out, oo) {
  for (const k of [POSE_T, POSE_S, POSE_C]) {
    for (let i = 0; i < 3; i++) out[oo + k + i] = a[ao + k + i] + alpha * (b[bo + k + i] - a[ao + k + i]);
  }
  slerp(a, ao + POSE_R, b, bo + POSE_R, alpha, out, oo + POSE_R);
  slerp(a, ao + POSE_SO, b, bo + POSE_SO, alpha, out, oo + POSE_SO);
}

// ---------------------------------------------------------------------------
// A bone's 16 BBA components (§5.3 canonical order) <-> pose form.

function fieldsOfPose(p, o, order, v, vo) {
  for (let i = 0; i < 3; i++) {
    v[vo + TX + i] = p[o + POSE_T + i];
    v[vo + SX + i] = p[o + POSE_S + i];
    v[vo + CX + i] = p[o + POSE_C + i];
  }
  eulerFromQuat(order, p.subarray(o + POSE_R, o + POSE_R + 4), v.subarray(vo + R1, vo + R1 + 3));
  axisAngleOfQuat(p, o + POSE_SO, v.subarray(vo + SOX, vo + SOX + 4));
}

const soScratch = new Float32Array(4);

function poseOfFields(v, vo, order, p, o) {
  for (let i = 0; i < 3; i++) {
    p[o + POSE_T + i] = v[vo + TX + i];
    p[o + POSE_S + i] = v[vo + SX + i];
    p[o + POSE_C + i] = v[vo + CX + i];
  }
  eulerToQuat(order, v.subarray(vo + R1, vo + R1 + 3), p.subarray(o + POSE_R, o + POSE_R + 4));
  soScratch[0] = v[vo + SOX]; soScratch[1] = v[vo + SOY]; soScratch[2] = v[vo + SOZ]; soScratch[3] = v[vo + SOA];
  quatOfAxisAngle(soScratch, p, o + POSE_SO);
}

// ---------------------------------------------------------------------------
// Skeleton

// §6.3: a shear-free local matrix as translation, rotation, scale (a mirror
// goes into a negative x scale).
function poseOfMatrix(m, p, o) {
  const r = Float32Array.from(m);
  for (let c = 0; c < 3; c++) {
    p[o + POSE_S + c] = Math.sqrt(m[4 * c] * m[4 * c] + m[4 * c + 1] * m[4 * c + 1] + m[4 * c + 2] * m[4 * c + 2]);
    p[o + POSE_T + c] = m[12 + c];
    p[o + POSE_C + c] = 0;
  }
  const det = m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) + m[8] * (m[1] * m[6] - m[5] * m[2]);
  if (det < 0) p[o + POSE_S] = -p[o + POSE_S];
  for (let c = 0; c < 3; c++) for (let row = 0; row < 3; row++) r[4 * c + row] = m[4 * c + row] / p[o + POSE_S + c];
  quatOfRotation(r, p, o + POSE_R);
  p[o + POSE_SO] = p[o + POSE_SO + 1] = p[o + POSE_SO + 2] = 0;
  p[o + POSE_SO + 3] = 1;
}

/** A validated skeleton ready for posing: { anm, boneCount, parent, order,
 * initial (a pose), bindLocal and inverseBind (anm.js bind's local and
 * inverseBind), byId (boneID -> index, NO_BONE) }.  Throws AnmError. */
export function skeleton(anm) {
  const { parentIndex, order } = hierarchy(anm);
  const { local, inverseBind } = bind(anm);
  const n = anm.bones.length;
  const initial = new Float64Array(n * POSE_STRIDE), byId = new Uint16Array(MAX_BONE_ID + 1).fill(NO_BONE);
  anm.bones.forEach((b, i) => {
    const x = b.xform, o = i * POSE_STRIDE;
    byId[b.id] = i;
    if (!anm.localCoordinates) {
      poseOfMatrix(local.subarray(16 * i, 16 * i + 16), initial, o);
      return;
    }
    for (let k = 0; k < 3; k++) {
      initial[o + POSE_T + k] = x.translation[k];
      initial[o + POSE_S + k] = x.scale[k];
      initial[o + POSE_C + k] = x.center[k];
    }
    quatOfAxisAngle(x.rotation, initial, o + POSE_R);
    quatOfAxisAngle(x.scaleOrientation, initial, o + POSE_SO);
  });
  return { anm, boneCount: n, parent: parentIndex, order, initial, bindLocal: local, inverseBind, byId };
}

// ---------------------------------------------------------------------------
// Clip

/** The key poses of one BBA stream (w3dc_pose_clip). */
export class Clip {
  constructor(skel, header, maxKeys = 0) {
    const n = skel.boneCount;
    this.skeleton = skel;
    this.fpsNum = header.fpsNum;
    this.fpsDen = header.fpsDen;
    this.maxKeys = maxKeys || Infinity;
    this.keyFrame = [];        // output frame of each key
    this.keys = [];            // a pose per key
    this.numFrames = 0;        // last key frame + 1
    this.unknownBones = 0;     // BBA bones with no ANM bone
    this.boneOf = Uint16Array.from(header.bones, (b) => (b.id <= MAX_BONE_ID ? skel.byId[b.id] : NO_BONE));
    this.orderOf = new Uint8Array(n);
    header.bones.forEach((b, i) => {
      if (this.boneOf[i] === NO_BONE) this.unknownBones++;
      else this.orderOf[this.boneOf[i]] = b.rotationOrder;
    });
    // §5.4: the Euler triple of the initial pose comes from the ANM rotation
    // in the bone's rotationOrder.
    this.initialFields = new Float64Array(n * NUM_COMPONENTS);
    for (let b = 0; b < n; b++) fieldsOfPose(skel.initial, b * POSE_STRIDE, this.orderOf[b], this.initialFields, b * NUM_COMPONENTS);
    this.fields = this.initialFields.slice();
  }

  get numKeys() {
    return this.keys.length;
  }

  /** Applies a decoded frame and appends its key; skipped frames are
   * ignored.  Throws a RangeError past maxKeys. */
  addFrame(f) {
    if (f.skipped) return;
    const n = this.skeleton.boneCount;
    const frame = (this.keys.length ? this.keyFrame[this.keyFrame.length - 1] + 1 : 0) + f.keyFrameIndex;
    if (this.keys.length >= this.maxKeys) throw new RangeError(`pose: more than ${this.maxKeys} key frames`);
    if (f.type === FRAME_I) this.fields.set(this.initialFields);
    for (const u of f.updates) {
      const b = this.boneOf[u.bone];
      if (b === NO_BONE) continue;
      for (let c = 0; c < NUM_COMPONENTS; c++) if ((u.mask >> c) & 1) this.fields[b * NUM_COMPONENTS + c] = u.value[c];
    }
    const key = new Float64Array(n * POSE_STRIDE);
    for (let b = 0; b < n; b++) poseOfFields(this.fields, b * NUM_COMPONENTS, this.orderOf[b], key, b * POSE_STRIDE);
    this.keys.push(key);
    this.keyFrame.push(frame);
    this.numFrames = frame + 1;
  }

  /** The output-frame position of time t seconds: wrapped into
   * [0, numFrames) when looping (past the last frame it holds the last),
   * else clamped to [0, numFrames - 1]. */
  frameAt(t, loop = true) {
    if (this.numFrames === 0 || !Number.isFinite(t)) return 0;
    let f = (t * this.fpsNum) / this.fpsDen;
    const last = this.numFrames - 1;
    if (loop) {
      f %= this.numFrames;
      if (f < 0) f += this.numFrames;
      return f > last ? last : f;
    }
    return f < 0 ? 0 : f > last ? last : f;
  }

  /** The pose at output-frame position `frame` (clamped; integer positions
   * are the output frames of §5.6).  Without keys: the initial pose. */
  sample(frame, out = new Float64Array(this.skeleton.boneCount * POSE_STRIDE)) {
    const n = this.skeleton.boneCount, keys = this.keys, kf = this.keyFrame;
    if (keys.length === 0) {
      out.set(this.skeleton.initial);
      return out;
    }
    if (!(frame > 0)) frame = 0;
    if (frame > this.numFrames - 1) frame = this.numFrames - 1;
    // The first key at or after `frame`.
    let lo = 0, hi = keys.length - 1;
    while (lo < hi) {
      const mid = lo + ((hi - lo) >> 1);
      if (kf[mid] < frame) lo = mid + 1;
      else hi = mid;
    }
    if (kf[lo] === frame) {
      out.set(keys[lo]);
      return out;
    }
    // Before the first key: the initial pose, one frame before frame 0.
    const prev = lo ? keys[lo - 1] : this.skeleton.initial;
    const prevFrame = lo ? kf[lo - 1] : -1;
    const alpha = (frame - prevFrame) / (kf[lo] - prevFrame);
    for (let b = 0, o = 0; b < n; b++, o += POSE_STRIDE) interpolate(prev, o, keys[lo], o, alpha, out, o);
    return out;
  }
}

/** Decodes a whole stream (every check of bba.js validate) into a Clip.
 * Throws BbaError. */
export function clipDecode(skel, bytes, limits) {
  const dec = new Decoder(limits);
  dec.push(bytes);
  let clip = null;
  for (let f; (f = dec.next());) {
    clip ??= new Clip(skel, dec.header, dec.limits.maxOutputFrames);
    clip.addFrame(f);
  }
  dec.finish();
  return clip;
}

// ---------------------------------------------------------------------------
// Matrices (§6.1-6.4)

const rotScratch = new Float32Array(16), quatScratch = new Float32Array(4), aaScratch = new Float64Array(4);

/** The local matrix of bone b of a pose: T·C·R·SO·S·SO⁻¹·C⁻¹ (§6.1). */
export function localMatrix(pose, b, out = new Float32Array(16)) {
  const o = b * POSE_STRIDE;
  for (let i = 0; i < 4; i++) quatScratch[i] = pose[o + POSE_R + i];
  quatToMat4(quatScratch, rotScratch);
  const so = axisAngleOfQuat(pose, o + POSE_SO, aaScratch);
  const x = {
    translation: Float32Array.of(pose[o + POSE_T], pose[o + POSE_T + 1], pose[o + POSE_T + 2]),
    center: Float32Array.of(pose[o + POSE_C], pose[o + POSE_C + 1], pose[o + POSE_C + 2]),
    scale: Float32Array.of(pose[o + POSE_S], pose[o + POSE_S + 1], pose[o + POSE_S + 2]),
    scaleOrientation: Float32Array.from(so),
  };
  return xformCompose(x, rotScratch, out);
}

/** Global matrices (G = G[parent] · L) and, when skin is given, skinning
 * matrices K = G · inverse bind (identity at the initial pose). */
export function matrices(skel, pose, global = new Float32Array(16 * skel.boneCount), skin = null) {
  const local = new Float32Array(16);
  for (const b of skel.order) {
    const g = global.subarray(16 * b, 16 * b + 16), p = skel.parent[b];
    localMatrix(pose, b, local);
    if (p < 0) g.set(local);
    else mat4Mul(global.subarray(16 * p, 16 * p + 16), local, g);
    if (skin) mat4Mul(g, skel.inverseBind.subarray(16 * b, 16 * b + 16), skin.subarray(16 * b, 16 * b + 16));
  }
  return global;
}

/** Normal matrices (K⁻¹)ᵀ, upper 3x3 (a singular K gives its own 3x3). */
export function normalMatrices(skin, n, normal = new Float32Array(16 * n)) {
  const inv = new Float32Array(16);
  for (let i = 0; i < n; i++) {
    const k = skin.subarray(16 * i, 16 * i + 16), out = normal.subarray(16 * i, 16 * i + 16);
    const ok = mat4Invert(k, inv);
    out.fill(0);
    out[15] = 1;
    for (let c = 0; c < 3; c++) for (let r = 0; r < 3; r++) out[4 * c + r] = ok ? inv[4 * r + c] : k[4 * c + r];
  }
  return normal;
}

/**
 * Linear blend skinning (§6.5) of `count` vertices (w3dc_pose_skin).
 * joints are boneIDs (looked up in skel.byId); a zero weight or an unknown
 * boneID drops its slot; the others are divided by their sum; a vertex
 * with no valid slot is copied.  Normals (when normals, outNormals and
 * normal are given) are normalised.  Returns the number of dropped slots
 * with a non-zero weight.  Outputs may alias inputs.
 */
export function skin(skel, skinMats, normal, count, positions, normals, joints, weights, outPositions, outNormals) {
  let dropped = 0;
  const doNormals = !!(normals && outNormals && normal);
  const bone = [0, 0, 0, 0], w = [0, 0, 0, 0];
  const p = new Float32Array(3), nv = new Float32Array(3), tp = new Float32Array(3), tn = new Float32Array(3);
  for (let v = 0; v < count; v++) {
    p.set(positions.subarray(3 * v, 3 * v + 3));
    if (doNormals) nv.set(normals.subarray(3 * v, 3 * v + 3));
    let total = 0;
    for (let k = 0; k < 4; k++) {
      const id = joints[4 * v + k];
      w[k] = weights[4 * v + k];
      bone[k] = id <= MAX_BONE_ID ? skel.byId[id] : NO_BONE;
      if (w[k] !== 0 && bone[k] === NO_BONE) {
        dropped++;
        w[k] = 0;
      }
      total += w[k];
    }
    if (total === 0) {
      outPositions.set(p, 3 * v);
      if (doNormals) outNormals.set(nv, 3 * v);
      continue;
    }
    let sx = 0, sy = 0, sz = 0, nx = 0, ny = 0, nz = 0;
    for (let k = 0; k < 4; k++) {
      if (w[k] === 0) continue;
      const m = bone[k], f = w[k] / total;
      mat4TransformPoint(skinMats.subarray(16 * m, 16 * m + 16), p, tp);
      sx += f * tp[0]; sy += f * tp[1]; sz += f * tp[2];
      if (doNormals) {
        mat4TransformDirection(normal.subarray(16 * m, 16 * m + 16), nv, tn);
        nx += f * tn[0]; ny += f * tn[1]; nz += f * tn[2];
      }
    }
    outPositions[3 * v] = sx; outPositions[3 * v + 1] = sy; outPositions[3 * v + 2] = sz;
    if (doNormals) {
      const len = Math.sqrt(nx * nx + ny * ny + nz * nz);
      outNormals[3 * v] = len > 0 ? nx / len : nx;
      outNormals[3 * v + 1] = len > 0 ? ny / len : ny;
      outNormals[3 * v + 2] = len > 0 ? nz / len : nz;
    }
  }
  return dropped;
}

/* Bone transform math shared by the skeleton (anm), pose and render code.
 *
 * Matrices are 4x4, column-major as WebGL takes them
 * (`uniformMatrix4fv(loc, false, m)`): element (row r, column c) is m[4*c + r],
 * so a translation sits in m[12], m[13], m[14].  Vectors are columns: P' = M·P.
 *
 * Float or double: matrices and quaternions are *stored* as float (what a
 * GPU palette and a JS Float32Array hold), but every function below computes
 * in double and rounds once, when it stores its result.  BBA.md §5.1 asks for
 * binary64 arithmetic so that the C and JS decoders agree to the last ulp;
 * rounding once per operation keeps chained products (global = parent · local
 * down a deep skeleton) within a few float ulps of the exact value.
 *
 * All functions are pure and total: no allocation, no errors except the one
 * w3dc_mat4_invert reports.  Any float input is safe (NaN in, NaN out). */
#ifndef W3DC_XFORM_H
#define W3DC_XFORM_H

typedef struct w3dc_mat4 {
    float m[16]; /* column-major: m[4 * column + row] */
} w3dc_mat4;

/* A rotation quaternion (x, y, z) = sin(θ/2)·axis, w = cos(θ/2). */
typedef struct w3dc_quat {
    float x, y, z, w;
} w3dc_quat;

/* The 17 fields of a VRML/X3D Transform, of an SBBone and of an ANM
 * TransformAtom, in the TransformAtom's order (ANM.md §4).  Rotations are
 * SFRotation: axis (x, y, z), then the angle in radians. */
struct w3dc_xform {
    float rotation[4];
    float scale_orientation[4];
    float center[3];
    float translation[3];
    float scale[3];
};

/* The identity: rotation and scaleOrientation about (0, 0, 1) by 0, no
 * center or translation, scale 1 1 1 (what ANM.md §4.3 writers emit). */
struct w3dc_xform w3dc_xform_identity(void);

w3dc_mat4 w3dc_mat4_identity(void);

/* a · b (apply b first, then a). */
w3dc_mat4 w3dc_mat4_mul(const w3dc_mat4 *a, const w3dc_mat4 *b);

/* Inverts an affine matrix (bottom row 0 0 0 1; the row is not read and is
 * written as 0 0 0 1).  Returns 0, or -1 (*out untouched) when the upper 3x3
 * is singular or the result would not be finite. */
int w3dc_mat4_invert(const w3dc_mat4 *m, w3dc_mat4 *out);

/* m · (p, 1) and m · (d, 0) for an affine m.  out may alias p / d. */
void w3dc_mat4_transform_point(const w3dc_mat4 *m, const float p[3], float out[3]);
void w3dc_mat4_transform_direction(const w3dc_mat4 *m, const float d[3], float out[3]);

/* The rotation by angle (radians) about the axis (x, y, z), which need not be
 * of unit length.  A zero (or non-finite length) axis gives the identity, as
 * for an SFRotation (BBA.md §6.1). */
w3dc_quat w3dc_quat_from_axis_angle(float x, float y, float z, float angle);

/* q / |q|; the identity quaternion for q = 0 or a non-finite |q|. */
w3dc_quat w3dc_quat_normalize(w3dc_quat q);

/* The rotation matrix of q.  q need not be of unit length: the matrix is that
 * of q / |q| (identity for q = 0). */
w3dc_mat4 w3dc_quat_to_mat4(w3dc_quat q);

/* The rotation matrix of an SFRotation (Rodrigues, BBA.md §6.1); a zero axis
 * gives the identity. */
w3dc_mat4 w3dc_mat4_from_axis_angle(float x, float y, float z, float angle);

/* The local matrix of a Transform (BBA.md §6.1, VRML97 §6.52):
 *   L = T(translation) · T(center) · R(rotation) · R(SO) · S(scale)
 *       · R(SO)^-1 · T(center)^-1 */
w3dc_mat4 w3dc_xform_local_matrix(const struct w3dc_xform *x);

/* The same L with R(rotation) replaced by the upper 3x3 of `rotation` (a
 * pose's Euler or interpolated rotation); x->rotation is not read. */
w3dc_mat4 w3dc_xform_compose(const struct w3dc_xform *x, const w3dc_mat4 *rotation);

#endif

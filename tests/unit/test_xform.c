/* Unit tests of decoders/xform: each expectation is worked out by hand in
 * the comment above it. */
#include "test.h"
#include "xform.h"

#define PI 3.14159265358979323846

#define ASSERT_MAT_NEAR(a, b, tol)                                   \
    do {                                                             \
        for (int test__k = 0; test__k < 16; test__k++)               \
            ASSERT_NEAR((a).m[test__k], (b).m[test__k], tol);        \
    } while (0)

#define ASSERT_VEC3_NEAR(v, x, y, z, tol) \
    do {                                  \
        ASSERT_NEAR((v)[0], x, tol);      \
        ASSERT_NEAR((v)[1], y, tol);      \
        ASSERT_NEAR((v)[2], z, tol);      \
    } while (0)

static w3dc_mat4 translation(float x, float y, float z)
{
    w3dc_mat4 m = w3dc_mat4_identity();
    m.m[12] = x, m.m[13] = y, m.m[14] = z;
    return m;
}

/* Column-major: T(1,2,3)·S(2,2,2) has 2 on the diagonal and the translation
 * in m[12..14]; S·T scales the translation too: (2,4,6). */
TEST(xform_mul_is_column_major)
{
    w3dc_mat4 t = translation(1, 2, 3), s = w3dc_mat4_identity(), ts, st;
    s.m[0] = s.m[5] = s.m[10] = 2;
    ts = w3dc_mat4_mul(&t, &s);
    st = w3dc_mat4_mul(&s, &t);
    ASSERT_EQ_INT(ts.m[0], 2);
    ASSERT_EQ_INT(ts.m[12], 1);
    ASSERT_EQ_INT(ts.m[14], 3);
    ASSERT_EQ_INT(st.m[12], 2);
    ASSERT_EQ_INT(st.m[13], 4);
    ASSERT_EQ_INT(st.m[14], 6);
    ASSERT_EQ_INT(st.m[15], 1);
}

/* 90° about +z takes x to y and y to -x: column 0 is (0,1,0), column 1 is
 * (-1,0,0).  The axis length does not matter. */
TEST(xform_axis_angle_rodrigues)
{
    w3dc_mat4 r = w3dc_mat4_from_axis_angle(0, 0, 5, (float)(PI / 2));
    float p[3] = {1, 0, 0}, q[3];
    ASSERT_NEAR(r.m[0], 0, 1e-7);
    ASSERT_NEAR(r.m[1], 1, 1e-7);
    ASSERT_NEAR(r.m[4], -1, 1e-7);
    ASSERT_NEAR(r.m[5], 0, 1e-7);
    ASSERT_NEAR(r.m[10], 1, 1e-7);
    /* 120° about (1,1,1) permutes the axes: x -> y -> z -> x. */
    r = w3dc_mat4_from_axis_angle(1, 1, 1, (float)(2 * PI / 3));
    w3dc_mat4_transform_point(&r, p, q);
    ASSERT_VEC3_NEAR(q, 0, 1, 0, 1e-6);
    w3dc_mat4_transform_point(&r, q, q);
    ASSERT_VEC3_NEAR(q, 0, 0, 1, 1e-6);
}

/* An SFRotation with a zero axis is the identity, whatever the angle. */
TEST(xform_zero_axis_is_identity)
{
    w3dc_mat4 r = w3dc_mat4_from_axis_angle(0, 0, 0, 1.5f), id = w3dc_mat4_identity();
    w3dc_quat q = w3dc_quat_from_axis_angle(0, 0, 0, 1.5f);
    ASSERT_MAT_NEAR(r, id, 0);
    ASSERT_EQ_INT(q.w, 1);
    ASSERT_EQ_INT(q.x, 0);
}

/* 180° about z: q = (0, 0, sin 90°, cos 90°) = (0,0,1,0).  Doubling q
 * must not change its matrix (the normalisation is folded in), and the
 * matrix must equal Rodrigues' for the same rotation. */
TEST(xform_quat_matches_axis_angle)
{
    w3dc_quat q = w3dc_quat_from_axis_angle(0, 0, 3, (float)PI), q2;
    w3dc_mat4 a, b, c;
    ASSERT_NEAR(q.z, 1, 1e-7);
    ASSERT_NEAR(q.w, 0, 1e-7);
    q = w3dc_quat_from_axis_angle(1, -2, 0.5f, 0.7f);
    q2 = (w3dc_quat){2 * q.x, 2 * q.y, 2 * q.z, 2 * q.w};
    a = w3dc_quat_to_mat4(q);
    b = w3dc_quat_to_mat4(q2);
    c = w3dc_mat4_from_axis_angle(1, -2, 0.5f, 0.7f);
    ASSERT_MAT_NEAR(a, b, 1e-7);
    ASSERT_MAT_NEAR(a, c, 1e-6);
    q2 = w3dc_quat_normalize(q2);
    ASSERT_NEAR(q2.x, q.x, 1e-7);
    ASSERT_NEAR(q2.w, q.w, 1e-7);
    q2 = w3dc_quat_normalize((w3dc_quat){0, 0, 0, 0});
    ASSERT_EQ_INT(q2.w, 1);
}

/* translation (1,2,3), center (1,0,0), rotation 90° about z, scale (2,1,1).
 * p = (2,0,0): C⁻¹ -> (1,0,0), S -> (2,0,0), R -> (0,2,0), C -> (1,2,0),
 * T -> (2,4,3).  The center itself: C⁻¹ -> 0 ... C -> (1,0,0), T -> (2,2,3). */
TEST(xform_local_matrix_order)
{
    struct w3dc_xform x = w3dc_xform_identity();
    float p[3] = {2, 0, 0}, c[3] = {1, 0, 0}, q[3];
    w3dc_mat4 l;
    x.translation[0] = 1, x.translation[1] = 2, x.translation[2] = 3;
    x.center[0] = 1;
    x.rotation[3] = (float)(PI / 2);
    x.scale[0] = 2;
    l = w3dc_xform_local_matrix(&x);
    w3dc_mat4_transform_point(&l, p, q);
    ASSERT_VEC3_NEAR(q, 2, 4, 3, 1e-6);
    w3dc_mat4_transform_point(&l, c, q);
    ASSERT_VEC3_NEAR(q, 2, 2, 3, 1e-6);
    /* A direction sees neither the translation nor the center: (1,0,0) ->
     * S (2,0,0) -> R (0,2,0). */
    w3dc_mat4_transform_direction(&l, c, q);
    ASSERT_VEC3_NEAR(q, 0, 2, 0, 1e-6);
}

/* scaleOrientation 90° about z with scale (2,1,1) scales along y:
 * SO⁻¹ takes y to x, S doubles it, SO takes it back. */
TEST(xform_scale_orientation)
{
    struct w3dc_xform x = w3dc_xform_identity();
    float ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, q[3];
    w3dc_mat4 l;
    x.scale_orientation[3] = (float)(PI / 2);
    x.scale[0] = 2;
    l = w3dc_xform_local_matrix(&x);
    w3dc_mat4_transform_point(&l, ex, q);
    ASSERT_VEC3_NEAR(q, 1, 0, 0, 1e-6);
    w3dc_mat4_transform_point(&l, ey, q);
    ASSERT_VEC3_NEAR(q, 0, 2, 0, 1e-6);
}

/* compose() with R given as a matrix is local_matrix() with that R. */
TEST(xform_compose_matches_local)
{
    struct w3dc_xform x = w3dc_xform_identity();
    w3dc_mat4 r, a, b;
    x.rotation[0] = 0.3f, x.rotation[1] = -1, x.rotation[2] = 2, x.rotation[3] = 2.5f;
    x.scale_orientation[0] = 1, x.scale_orientation[3] = 0.4f;
    x.center[1] = -0.5f, x.translation[2] = 7;
    x.scale[0] = 1.5f, x.scale[2] = 0.25f;
    r = w3dc_mat4_from_axis_angle(0.3f, -1, 2, 2.5f);
    a = w3dc_xform_local_matrix(&x);
    b = w3dc_xform_compose(&x, &r);
    ASSERT_MAT_NEAR(a, b, 1e-6);
}

/* The inverse of T(1,2,3)·R·S(2) maps (2,4,3) back to (2,0,0) (see
 * xform_local_matrix_order); m⁻¹·m = I.  A zero scale is singular. */
TEST(xform_invert_affine)
{
    struct w3dc_xform x = w3dc_xform_identity();
    float p[3] = {2, 4, 3}, q[3];
    w3dc_mat4 l, inv, prod, id = w3dc_mat4_identity(), keep;
    x.translation[0] = 1, x.translation[1] = 2, x.translation[2] = 3;
    x.center[0] = 1;
    x.rotation[3] = (float)(PI / 2);
    x.scale[0] = 2;
    l = w3dc_xform_local_matrix(&x);
    ASSERT_EQ_INT(w3dc_mat4_invert(&l, &inv), 0);
    w3dc_mat4_transform_point(&inv, p, q);
    ASSERT_VEC3_NEAR(q, 2, 0, 0, 1e-6);
    prod = w3dc_mat4_mul(&inv, &l);
    ASSERT_MAT_NEAR(prod, id, 1e-6);
    x.scale[1] = 0;
    l = w3dc_xform_local_matrix(&x);
    keep = inv;
    ASSERT_EQ_INT(w3dc_mat4_invert(&l, &inv), -1);
    ASSERT_MAT_NEAR(inv, keep, 0);
}

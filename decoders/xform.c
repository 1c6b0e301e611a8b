/* Bone transform math: see xform.h for the conventions (column-major,
 * double arithmetic, one rounding per result). */
#include "xform.h"

#include <math.h>

/* A 3x3 in double, column-major like w3dc_mat4: a[3 * column + row]. */
struct m3 {
    double a[9];
};

static struct m3 m3_of_mat4(const w3dc_mat4 *m)
{
    struct m3 r;
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++)
            r.a[3 * c + row] = m->m[4 * c + row];
    return r;
}

static struct m3 m3_mul(const struct m3 *x, const struct m3 *y)
{
    struct m3 r;
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++) {
            double s = 0;
            for (int k = 0; k < 3; k++)
                s += x->a[3 * k + row] * y->a[3 * c + k];
            r.a[3 * c + row] = s;
        }
    return r;
}

/* The affine matrix [a | t], rounded to float once. */
static w3dc_mat4 mat4_of_m3(const struct m3 *a, const double t[3])
{
    w3dc_mat4 r;
    for (int c = 0; c < 3; c++) {
        for (int row = 0; row < 3; row++)
            r.m[4 * c + row] = (float)a->a[3 * c + row];
        r.m[4 * c + 3] = 0.0f;
    }
    for (int row = 0; row < 3; row++)
        r.m[12 + row] = (float)t[row];
    r.m[15] = 1.0f;
    return r;
}

static const struct m3 m3_identity = {{1, 0, 0, 0, 1, 0, 0, 0, 1}};

/* Rodrigues: R = cosθ·I + sinθ·[u]× + (1 - cosθ)·u·uᵀ with u = axis/|axis|. */
static struct m3 m3_from_axis_angle(double x, double y, double z, double angle)
{
    double len = sqrt(x * x + y * y + z * z);
    double u[3], c, s, k;
    struct m3 r;
    if (!(len > 0) || !isfinite(len))
        return m3_identity;
    u[0] = x / len, u[1] = y / len, u[2] = z / len;
    c = cos(angle), s = sin(angle), k = 1 - c;
    for (int col = 0; col < 3; col++)
        for (int row = 0; row < 3; row++)
            r.a[3 * col + row] = k * u[row] * u[col] + (row == col ? c : 0);
    /* [u]×, column-major: (1,0) = z, (2,0) = -y, (0,1) = -z, (2,1) = x, ... */
    r.a[1] += s * u[2], r.a[2] -= s * u[1];
    r.a[3] -= s * u[2], r.a[5] += s * u[0];
    r.a[6] += s * u[1], r.a[7] -= s * u[0];
    return r;
}

struct w3dc_xform w3dc_xform_identity(void)
{
    struct w3dc_xform x = {
        .rotation = {0, 0, 1, 0},
        .scale_orientation = {0, 0, 1, 0},
        .scale = {1, 1, 1},
    };
    return x;
}

w3dc_mat4 w3dc_mat4_identity(void)
{
    w3dc_mat4 r = {{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}};
    return r;
}

w3dc_mat4 w3dc_mat4_mul(const w3dc_mat4 *a, const w3dc_mat4 *b)
{
    w3dc_mat4 r;
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double s = 0;
            for (int k = 0; k < 4; k++)
                s += (double)a->m[4 * k + row] * b->m[4 * c + k];
            r.m[4 * c + row] = (float)s;
        }
    return r;
}

int w3dc_mat4_invert(const w3dc_mat4 *m, w3dc_mat4 *out)
{
    struct m3 a = m3_of_mat4(m), inv;
    const double *e = a.a;
    double det, t[3];
    /* Cofactors, transposed: inv(r, c) = cof(c, r) / det. */
    inv.a[0] = e[4] * e[8] - e[7] * e[5];
    inv.a[1] = e[7] * e[2] - e[1] * e[8];
    inv.a[2] = e[1] * e[5] - e[4] * e[2];
    inv.a[3] = e[6] * e[5] - e[3] * e[8];
    inv.a[4] = e[0] * e[8] - e[6] * e[2];
    inv.a[5] = e[3] * e[2] - e[0] * e[5];
    inv.a[6] = e[3] * e[7] - e[6] * e[4];
    inv.a[7] = e[6] * e[1] - e[0] * e[7];
    inv.a[8] = e[0] * e[4] - e[3] * e[1];
    det = e[0] * inv.a[0] + e[3] * inv.a[1] + e[6] * inv.a[2];
    if (det == 0 || !isfinite(det))
        return -1;
    for (int i = 0; i < 9; i++)
        inv.a[i] /= det;
    /* The inverse of [A | t] is [A^-1 | -A^-1 t]. */
    for (int row = 0; row < 3; row++) {
        t[row] = 0;
        for (int k = 0; k < 3; k++)
            t[row] -= inv.a[3 * k + row] * m->m[12 + k];
    }
    for (int i = 0; i < 9; i++)
        if (!isfinite((float)inv.a[i]))
            return -1;
    for (int i = 0; i < 3; i++)
        if (!isfinite((float)t[i]))
            return -1;
    *out = mat4_of_m3(&inv, t);
    return 0;
}

static void transform(const w3dc_mat4 *m, const float v[3], double w, float out[3])
{
    double in[3] = {v[0], v[1], v[2]};
    for (int row = 0; row < 3; row++)
        out[row] = (float)(m->m[row] * in[0] + m->m[4 + row] * in[1] +
                           m->m[8 + row] * in[2] + m->m[12 + row] * w);
}

void w3dc_mat4_transform_point(const w3dc_mat4 *m, const float p[3], float out[3])
{
    transform(m, p, 1, out);
}

void w3dc_mat4_transform_direction(const w3dc_mat4 *m, const float d[3], float out[3])
{
    transform(m, d, 0, out);
}

w3dc_quat w3dc_quat_from_axis_angle(float x, float y, float z, float angle)
{
    double len = sqrt((double)x * x + (double)y * y + (double)z * z);
    double s = sin(angle / 2.0) / len;
    w3dc_quat q = {0, 0, 0, 1};
    if (!(len > 0) || !isfinite(len))
        return q;
    q.x = (float)(x * s), q.y = (float)(y * s), q.z = (float)(z * s);
    q.w = (float)cos(angle / 2.0);
    return q;
}

w3dc_quat w3dc_quat_normalize(w3dc_quat q)
{
    double n = sqrt((double)q.x * q.x + (double)q.y * q.y + (double)q.z * q.z +
                    (double)q.w * q.w);
    w3dc_quat r = {0, 0, 0, 1};
    if (!(n > 0) || !isfinite(n))
        return r;
    r.x = (float)(q.x / n), r.y = (float)(q.y / n);
    r.z = (float)(q.z / n), r.w = (float)(q.w / n);
    return r;
}

w3dc_mat4 w3dc_quat_to_mat4(w3dc_quat q)
{
    double x = q.x, y = q.y, z = q.z, w = q.w;
    double n = x * x + y * y + z * z + w * w, s;
    static const double zero[3];
    struct m3 r;
    if (!(n > 0) || !isfinite(n))
        return w3dc_mat4_identity();
    /* s = 2 / |q|² folds the normalisation into the usual unit formula. */
    s = 2 / n;
    r.a[0] = 1 - s * (y * y + z * z);
    r.a[1] = s * (x * y + w * z);
    r.a[2] = s * (x * z - w * y);
    r.a[3] = s * (x * y - w * z);
    r.a[4] = 1 - s * (x * x + z * z);
    r.a[5] = s * (y * z + w * x);
    r.a[6] = s * (x * z + w * y);
    r.a[7] = s * (y * z - w * x);
    r.a[8] = 1 - s * (x * x + y * y);
    return mat4_of_m3(&r, zero);
}

w3dc_mat4 w3dc_mat4_from_axis_angle(float x, float y, float z, float angle)
{
    static const double zero[3];
    struct m3 r = m3_from_axis_angle(x, y, z, angle);
    return mat4_of_m3(&r, zero);
}

/* L = T·C·R·SO·S·SO⁻¹·C⁻¹ = [A | t + c - A·c] with A = R·SO·S·SOᵀ
 * (SO is a rotation, so its inverse is its transpose). */
static w3dc_mat4 compose(const struct w3dc_xform *x, const struct m3 *r)
{
    const float *so = x->scale_orientation;
    struct m3 o = m3_from_axis_angle(so[0], so[1], so[2], so[3]);
    struct m3 oso, a;
    double t[3];
    /* (SO·S·SOᵀ)(i, j) = Σ_k SO(i, k)·s_k·SO(j, k) */
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) {
            double s = 0;
            for (int k = 0; k < 3; k++)
                s += o.a[3 * k + i] * (double)x->scale[k] * o.a[3 * k + j];
            oso.a[3 * j + i] = s;
        }
    a = m3_mul(r, &oso);
    for (int row = 0; row < 3; row++) {
        double ac = 0;
        for (int k = 0; k < 3; k++)
            ac += a.a[3 * k + row] * x->center[k];
        t[row] = (double)x->translation[row] + x->center[row] - ac;
    }
    return mat4_of_m3(&a, t);
}

w3dc_mat4 w3dc_xform_local_matrix(const struct w3dc_xform *x)
{
    const float *rot = x->rotation;
    struct m3 r = m3_from_axis_angle(rot[0], rot[1], rot[2], rot[3]);
    return compose(x, &r);
}

w3dc_mat4 w3dc_xform_compose(const struct w3dc_xform *x, const w3dc_mat4 *rotation)
{
    struct m3 r = m3_of_mat4(rotation);
    return compose(x, &r);
}

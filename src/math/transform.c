/* transform.c - affine transform construction, composition and inversion. */
#include "transform.h"

#include "float_err.h"

affine affine_identity(void)
{
    affine a = {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}}};
    return a;
}

affine affine_mul(const affine *a, const affine *b)
{
    affine r;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 4; j++) {
            double s = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
            if (j == 3)
                s += a->m[i][3];
            r.m[i][j] = s;
        }
    }
    return r;
}

bool affine_invert(const affine *a, affine *out)
{
    const double(*m)[4] = a->m;
    double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    if (!isfinite(det) || det == 0)
        return false;
    double inv_det = 1.0 / det;
    affine r;
    r.m[0][0] = c00 * inv_det;
    r.m[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv_det;
    r.m[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv_det;
    r.m[1][0] = c01 * inv_det;
    r.m[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv_det;
    r.m[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv_det;
    r.m[2][0] = c02 * inv_det;
    r.m[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv_det;
    r.m[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv_det;
    for (int i = 0; i < 3; i++)
        r.m[i][3] = -(r.m[i][0] * m[0][3] + r.m[i][1] * m[1][3] + r.m[i][2] * m[2][3]);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++)
            if (!isfinite(r.m[i][j]))
                return false;
    *out = r;
    return true;
}

/* One row of affine_point_error: pbrt-v4's error from the transform's own
 * roundings on the exact point, plus the propagated input error (with one
 * more rounding). */
static inline double row_error(const double m[4], vec3 p, vec3 p_err)
{
    double own = gamma_n(3) * (fabs(m[0] * p.x) + fabs(m[1] * p.y) + fabs(m[2] * p.z) + fabs(m[3]));
    double prop = (gamma_n(3) + 1) * (fabs(m[0]) * p_err.x + fabs(m[1]) * p_err.y + fabs(m[2]) * p_err.z);
    return own + prop;
}

vec3 affine_point_error(const affine *a, vec3 p, vec3 p_err)
{
    /* Unrolled: on every hit, and the loop cost as much as the arithmetic. */
    return v3(row_error(a->m[0], p, p_err), row_error(a->m[1], p, p_err), row_error(a->m[2], p, p_err));
}

transform xf_identity(void)
{
    transform t = {affine_identity(), affine_identity()};
    return t;
}

transform xf_translate(vec3 d)
{
    transform t = xf_identity();
    t.fwd.m[0][3] = d.x, t.fwd.m[1][3] = d.y, t.fwd.m[2][3] = d.z;
    t.inv.m[0][3] = -d.x, t.inv.m[1][3] = -d.y, t.inv.m[2][3] = -d.z;
    return t;
}

transform xf_scale(vec3 s)
{
    transform t = xf_identity();
    t.fwd.m[0][0] = s.x, t.fwd.m[1][1] = s.y, t.fwd.m[2][2] = s.z;
    t.inv.m[0][0] = 1 / s.x, t.inv.m[1][1] = 1 / s.y, t.inv.m[2][2] = 1 / s.z;
    return t;
}

transform xf_rotate(vec3 axis, double radians)
{
    vec3 a = v3_normalize(axis);
    double s = sin(radians), c = cos(radians), k = 1 - c;
    transform t = xf_identity();
    affine *m = &t.fwd;
    m->m[0][0] = a.x * a.x * k + c;
    m->m[0][1] = a.x * a.y * k - a.z * s;
    m->m[0][2] = a.x * a.z * k + a.y * s;
    m->m[1][0] = a.y * a.x * k + a.z * s;
    m->m[1][1] = a.y * a.y * k + c;
    m->m[1][2] = a.y * a.z * k - a.x * s;
    m->m[2][0] = a.z * a.x * k - a.y * s;
    m->m[2][1] = a.z * a.y * k + a.x * s;
    m->m[2][2] = a.z * a.z * k + c;
    /* A rotation's inverse is its transpose: exact, no division. */
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            t.inv.m[i][j] = m->m[j][i];
    return t;
}

bool xf_from_affine(const affine *m, transform *out)
{
    affine inv;
    if (!affine_invert(m, &inv))
        return false;
    out->fwd = *m;
    out->inv = inv;
    return true;
}

transform xf_compose(const transform *parent, const transform *child)
{
    transform t;
    t.fwd = affine_mul(&parent->fwd, &child->fwd);
    t.inv = affine_mul(&child->inv, &parent->inv);
    return t;
}

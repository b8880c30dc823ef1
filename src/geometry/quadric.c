/* quadric.c - the general quadric f(p) = p^T M p + g.p + J = 0 with
 * coefficients q = A..J (shape.h), clipped to the cube
 * [-QUADRIC_BOX, QUADRIC_BOX]^3: intersection, the gradient normal, the hit
 * point moved onto the surface by one Newton step along the gradient with
 * an error bound from the residual, and bounds (the ellipsoid's own box
 * where the quadric is one, else the cube). */
#include <stdbool.h>
#include <stddef.h>

#include "shape.h"

#include "../math/float_err.h"
#include "../math/poly_roots.h"

enum { QA, QB, QC, QD, QE, QF, QG, QH, QI, QJ };

/* f(p) and a bound on its rounding error: ten products of up to three
 * factors summed, gamma(14) times the sum of the terms' magnitudes. */
static double eval_with_error(const double q[10], vec3 p, double *err)
{
    double t[10] = {q[QA] * p.x * p.x, q[QB] * p.y * p.y, q[QC] * p.z * p.z, q[QD] * p.x * p.y,
                    q[QE] * p.x * p.z, q[QF] * p.y * p.z, q[QG] * p.x,       q[QH] * p.y,
                    q[QI] * p.z,       q[QJ]};
    double sum = 0, mag = 0;
    for (int i = 0; i < 10; i++) {
        sum += t[i];
        mag += fabs(t[i]);
    }
    if (err)
        *err = gamma_n(14) * mag;
    return sum;
}

double quadric_implicit(const double q[10], vec3 p) { return eval_with_error(q, p, NULL); }

static vec3 gradient(const double q[10], vec3 p)
{
    return v3(2 * q[QA] * p.x + q[QD] * p.y + q[QE] * p.z + q[QG],
              q[QD] * p.x + 2 * q[QB] * p.y + q[QF] * p.z + q[QH],
              q[QE] * p.x + q[QF] * p.y + 2 * q[QC] * p.z + q[QI]);
}

/* The box of an ellipsoid (M definite), unclipped; false for any other
 * quadric. */
static bool ellipsoid_box(const double q[10], aabb *out)
{
    /* An ellipsoid (M definite): centre m = -M^-1 g / 2, and along axis i a
     * half-extent sqrt(k (M^-1)_ii) with k = m^T M m - J (f = (p-m)^T M
     * (p-m) - k). */
    double a = q[QA], b = q[QB], c = q[QC], d = q[QD] / 2, ee = q[QE] / 2, f = q[QF] / 2;
    double sign = a < 0 ? -1 : 1;
    a *= sign, b *= sign, c *= sign, d *= sign, ee *= sign, f *= sign;
    double m1 = a * b - d * d, det = a * (b * c - f * f) - d * (d * c - f * ee) + ee * (d * f - b * ee);
    if (!(a > 0 && m1 > 0 && det > 0))
        return false;
    /* Inverse of [[a d e][d b f][e f c]] by cofactors. */
    double inv[3][3] = {{b * c - f * f, ee * f - d * c, d * f - b * ee},
                        {ee * f - d * c, a * c - ee * ee, d * ee - a * f},
                        {d * f - b * ee, d * ee - a * f, a * b - d * d}};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            inv[i][j] /= det;
    double g[3] = {sign * q[QG], sign * q[QH], sign * q[QI]};
    double m[3];
    for (int i = 0; i < 3; i++)
        m[i] = -0.5 * (inv[i][0] * g[0] + inv[i][1] * g[1] + inv[i][2] * g[2]);
    /* m^T M m = -g.m / 2, so k = -g.m/2 - J (in the sign-normalized form). */
    double k = -0.5 * (g[0] * m[0] + g[1] * m[1] + g[2] * m[2]) - sign * q[QJ];
    double lo[3], hi[3];
    for (int i = 0; i < 3; i++) {
        /* k <= 0: a point, or no real points at all */
        double h = k > 0 ? sqrt(k * inv[i][i]) * (1 + gamma_n(8)) + gamma_n(8) * fabs(m[i]) : 0;
        lo[i] = m[i] - h;
        hi[i] = m[i] + h;
    }
    out->lo = v3(lo[0], lo[1], lo[2]);
    out->hi = v3(hi[0], hi[1], hi[2]);
    return true;
}

aabb quadric_bounds(const double q[10])
{
    double e = QUADRIC_BOX;
    aabb cube = {v3(-e, -e, -e), v3(e, e, e)}, box;
    if (!ellipsoid_box(q, &box))
        return cube;
    box.lo = v3_max(box.lo, cube.lo);
    box.hi = v3_min(box.hi, cube.hi);
    if (!(box.lo.x <= box.hi.x && box.lo.y <= box.hi.y && box.lo.z <= box.hi.z))
        box.lo = box.hi = v3(0, 0, 0); /* outside the cube: nothing to see */
    return box;
}

bool quadric_is_closed(const double q[10])
{
    aabb box;
    double e = QUADRIC_BOX * (1 + 1e-9);
    return ellipsoid_box(q, &box) && box.lo.x >= -e && box.lo.y >= -e && box.lo.z >= -e && box.hi.x <= e &&
           box.hi.y <= e && box.hi.z <= e;
}

bool quadric_intersect(const ray *r, const double q[10], double t_max, shape_hit *hit)
{
    double len = v3_length(r->dir);
    if (!(len > 0) || !isfinite(len) || !v3_is_finite(r->org) || !(t_max > 0))
        return false;
    vec3 d = v3_scale(r->dir, 1 / len);
    aabb box = quadric_bounds(q);
    if (!(box.lo.x <= box.hi.x))
        return false;
    ray unit = ray_make(r->org, d);
    double s0, s1, s_max = t_max < INFINITY ? t_max * len : INFINITY;
    if (!aabb_intersect(&box, &unit, 0, s_max, &s0, &s1))
        return false;
    /* f(o' + s d) = a s^2 + b s + c about the box entry o'. */
    vec3 o = v3_madd(r->org, d, s0);
    vec3 go = gradient(q, o);
    double c[3];
    c[0] = eval_with_error(q, o, NULL);
    c[1] = v3_dot(go, d);
    c[2] = q[QA] * d.x * d.x + q[QB] * d.y * d.y + q[QC] * d.z * d.z + q[QD] * d.x * d.y + q[QE] * d.x * d.z +
           q[QF] * d.y * d.z;
    double roots[2], span = s1 - s0;
    int n = poly_roots_in(c, 2, 0, span + 1e-12 * (span + 1), roots);
    for (int i = 0; i < n; i++) {
        double s = s0 + roots[i];
        /* Skip a root within its uncertainty of the origin (the surface the
         * ray leaves from), as in torus.c. */
        double err;
        poly_eval(c, 2, roots[i], &err);
        double slope = fabs(c[1] + 2 * c[2] * roots[i]);
        double s_err = 1e-9 * QUADRIC_BOX;
        if (slope > 0)
            s_err = fmin(s_err, err / slope);
        if (!(s > s_err))
            continue;
        double t = s / len;
        if (!(t > 0 && t < t_max))
            continue;
        vec3 p = v3_madd(o, d, roots[i]);
        vec3 grad = gradient(q, p);
        double g2 = v3_length2(grad);
        vec3 p_err;
        if (g2 > 0 && isfinite(g2)) {
            /* One Newton step onto the surface; what is left is bounded by
             * the residual and its rounding over the gradient's length. */
            p = v3_madd(p, grad, -quadric_implicit(q, p) / g2);
            double f_err, f = eval_with_error(q, p, &f_err);
            grad = gradient(q, p);
            double gl = v3_length(grad);
            double dist = gl > 0 ? (fabs(f) + f_err) / gl * (1 + gamma_n(4)) : 0;
            p_err = v3_add(v3_scale(v3_abs(p), gamma_n(3)), v3(dist, dist, dist));
        } else {
            p_err = v3_scale(v3_add(v3_abs(o), v3_abs(v3_scale(d, roots[i]))), gamma_n(4));
        }
        vec3 n_out = v3_normalize(grad);
        if (!(v3_length2(n_out) > 0))
            n_out = v3_neg(d); /* a singular point (the cone's apex): face the ray */
        double e = QUADRIC_BOX;
        double u = (p.x + e) / (2 * e), v = (p.y + e) / (2 * e);
        hit->t = t;
        hit->p = p;
        hit->p_err = p_err;
        hit->n = n_out;
        hit->u = u < 0 ? 0 : u > 1 ? 1 : u;
        hit->v = v < 0 ? 0 : v > 1 ? 1 : v;
        hit->part = 0;
        return true;
    }
    return false;
}

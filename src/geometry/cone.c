/* cone.c - the cone frustum along +z: radius r_bottom at z=0 to r_top at
 * z=height, optional end discs. Intersection and bounds; the unit cylinder
 * is in cylinder.c. Source: the lecture's quadric ray test, with Kahan's
 * fma discriminant and pbrt-v4 style reprojection onto the surface. */
#include <stdbool.h>

#include "shape.h"

#include "../math/float_err.h"

static inline double clamp01(double x) { return x < 0 ? 0 : x > 1 ? 1 : x; }

/* False for meaningless parameters: a radius below 0, or a radius or height
 * that is not finite, or a height that is not positive. */
static bool cone_params(double r0, double r1, double h)
{
    return h > 0 && isfinite(h) && r0 >= 0 && r1 >= 0 && isfinite(r0) && isfinite(r1);
}

aabb cone_bounds(double r_bottom, double r_top, double height)
{
    if (!cone_params(r_bottom, r_top, height))
        return aabb_empty();
    double rm = fmax(r_bottom, r_top);
    aabb b = {v3(-rm, -rm, 0), v3(rm, rm, height)};
    return b;
}

/* a*b - c*d with one rounding's worth of error (Kahan, via fma): the
 * discriminant b^2 - a c is the classic victim of cancellation. */
static inline double diff_of_products(double a, double b, double c, double d)
{
    double cd = c * d;
    double err = fma(-c, d, cd);
    double dop = fma(a, b, -cd);
    return dop + err;
}

/* Side hit at t for the surface r(z) = r0 + k z, or false outside [0,h]. */
static bool side_hit(const ray *r, double t, double r0, double k, double h, shape_hit *hit)
{
    vec3 p = ray_at(r, t);
    if (!(p.z >= 0 && p.z <= h))
        return false;
    double rad = sqrt(p.x * p.x + p.y * p.y);
    double rz = r0 + k * p.z; /* >= 0: interpolates two radii >= 0 */
    /* On the axis, or at a pointed end (rz = 0, the apex), the side has no
     * normal: a set of measure zero, missed. */
    if (!(rad > 0) || !(rz > 0))
        return false;
    /* Reproject xy onto the cone at this z, so the point sits on the surface
     * to a few roundings whatever the error of t. */
    double s = rz / rad;
    p.x *= s;
    p.y *= s;
    /* Conservative box: the ray point's error, the uncertainty of t from the
     * quadratic (moving p along the ray), and the reprojection's roundings
     * (r0 + k z, the length, divide, multiply) on x and y. */
    vec3 err = v3_add(err_ray_point(r->org, r->dir, t), v3_scale(v3_abs(v3_scale(r->dir, t)), gamma_n(16)));
    double e_rad = gamma_n(8) * (r0 + fabs(k * p.z) + rz);
    err.x += e_rad;
    err.y += e_rad;
    double cx = p.x / rz, cy = p.y / rz;
    double phi = atan2(p.y, p.x);
    if (phi < 0)
        phi += 2 * PRISM_PI;
    double u = phi / (2 * PRISM_PI);
    hit->t = t;
    hit->p = p;
    hit->p_err = err;
    /* Outward: the gradient of x^2 + y^2 - r(z)^2 is 2 r(z) (cos phi, sin phi, -k). */
    hit->n = v3_normalize(v3(cx, cy, -k));
    hit->u = u >= 1 ? 0 : u;
    hit->v = clamp01(p.z / h);
    hit->part = 0;
    return true;
}

static bool cap_hit(const ray *r, double zc, double rc, int part, double *t_best, shape_hit *hit)
{
    /* A pointed end has no cap (a disc of radius 0 is a point). */
    if (r->dir.z == 0 || !(rc > 0))
        return false;
    double t = (zc - r->org.z) / r->dir.z;
    if (!(t > 0 && t < *t_best))
        return false;
    vec3 p = ray_at(r, t);
    if (!(p.x * p.x + p.y * p.y <= rc * rc))
        return false;
    vec3 err = v3_add(err_ray_point(r->org, r->dir, t), v3_scale(v3_abs(v3_scale(r->dir, t)), gamma_n(2)));
    *t_best = t;
    hit->t = t;
    hit->p = v3(p.x, p.y, zc); /* on the cap plane exactly */
    hit->p_err = v3(err.x, err.y, 0);
    hit->n = v3(0, 0, part == 2 ? 1 : -1);
    hit->u = clamp01(0.5 * (p.x / rc + 1));
    hit->v = clamp01(0.5 * (p.y / rc + 1));
    hit->part = part;
    return true;
}

/* uv: side (phi/(2 pi), z/height); caps ((x/r+1)/2, (y/r+1)/2).
 * part: 0 side, 1 bottom cap (z=0), 2 top cap (z=height). The radii are
 * the surface's own: a radius of 0 is a pointed end (an apex, no cap); a
 * negative or non-finite radius, or a non-positive or non-finite height,
 * never hits. */
bool cone_intersect(const ray *r, double r_bottom, double r_top, double height, bool capped, double t_max,
                    shape_hit *hit)
{
    if (!cone_params(r_bottom, r_top, height))
        return false;
    if (!v3_is_finite(r->org) || !v3_is_finite(r->dir) || !(t_max > 0))
        return false;
    double r0 = r_bottom, k = (r_top - r_bottom) / height;
    vec3 o = r->org, d = r->dir;
    /* x^2 + y^2 = (r0 + k z)^2 along the ray: radius e + g t. */
    double e = r0 + k * o.z, g = k * d.z;
    /* Differences of squares as (p - q)(p + q): for a far origin, or a ray
     * nearly parallel to the surface, the squares are close and subtracting
     * them would cancel what the factored form keeps. */
    double dxy = sqrt(d.x * d.x + d.y * d.y), oxy = sqrt(o.x * o.x + o.y * o.y);
    double a = (dxy - fabs(g)) * (dxy + fabs(g));
    double b = o.x * d.x + o.y * d.y - e * g;
    double c = (oxy - fabs(e)) * (oxy + fabs(e));
    double t_best = t_max;
    bool found = false;
    shape_hit h;
    /* Either root can be on the other nappe (radius < 0) or outside [0,h];
     * side_hit's z test rejects both, as r(z) >= 0 on [0,h]. */
    double roots[2];
    int n_roots = 0;
    if (a == 0) {
        /* Ray parallel to a generator: one crossing, 2 b t + c = 0. */
        if (b != 0)
            roots[n_roots++] = -c / (2 * b);
    } else {
        double disc = diff_of_products(b, b, a, c);
        if (disc >= 0) {
            double q = -(b + copysign(sqrt(disc), b));
            if (q != 0) {
                double t0 = q / a, t1 = c / q;
                roots[n_roots++] = fmin(t0, t1);
                roots[n_roots++] = fmax(t0, t1);
            }
        }
    }
    for (int i = 0; i < n_roots; i++) {
        double t = roots[i];
        if (t > 0 && t < t_best && side_hit(r, t, r0, k, height, &h)) {
            t_best = t;
            found = true;
            break;
        }
    }
    if (capped) {
        if (cap_hit(r, 0.0, r_bottom, 1, &t_best, &h))
            found = true;
        if (cap_hit(r, height, r_top, 2, &t_best, &h))
            found = true;
    }
    if (found)
        *hit = h;
    return found;
}

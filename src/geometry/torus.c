/* torus.c - the torus about +z: the tube of radius `minor` around the circle
 * of radius `major` in the plane z = 0. Intersection (a quartic in t solved
 * by math/poly_roots.c), the reprojected hit point with its error bound,
 * normal, (u, v) and a tight box. The course's unit torus and its radii are
 * in shape.h (unit_torus_intersect) and docs/scene-format.md.
 * The quartic is set up as in Graphics Gems II ("Intersecting a ray with a
 * torus") after moving the origin to the box entry and normalizing the
 * direction, so that its coefficients stay of the torus's own size. */
#include <stdbool.h>
#include <stddef.h>

#include "shape.h"

#include "../math/float_err.h"
#include "../math/poly_roots.h"

#define PRISM_PI 3.14159265358979323846

aabb torus_bounds(double major, double minor)
{
    double e = major + minor;
    aabb b = {v3(-e, -e, -minor), v3(e, e, minor)};
    return b;
}

/* The implicit function (|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2): negative
 * inside the tube. */
double torus_implicit(vec3 p, double major, double minor)
{
    double k = v3_dot(p, p) + major * major - minor * minor;
    return k * k - 4 * major * major * (p.x * p.x + p.y * p.y);
}

/* u = phi / 2 pi with phi = atan2(y, x) around the axis; v = theta / 2 pi
 * with theta around the tube, 0 on the outer equator, pi/2 on top (+z). */
bool torus_intersect(const ray *r, double major, double minor, double t_max, shape_hit *hit)
{
    double len = v3_length(r->dir);
    if (!(len > 0) || !isfinite(len) || !v3_is_finite(r->org) || !(t_max > 0) || !(major > 0) || !(minor > 0))
        return false;
    /* Distances along the unit direction from here on: s = t |dir|. */
    vec3 d = v3_scale(r->dir, 1 / len);
    aabb box = torus_bounds(major, minor);
    ray unit = ray_make(r->org, d);
    double s0, s1, s_max = t_max < INFINITY ? t_max * len : INFINITY;
    if (!aabb_intersect(&box, &unit, 0, s_max, &s0, &s1))
        return false;
    /* Solve about the box entry o' = o + s0 d: coefficients of size ~R^4,
     * not ~|o|^4 for a far origin. */
    vec3 o = v3_madd(r->org, d, s0);
    double R2 = major * major;
    double b = v3_dot(o, d), k = v3_dot(o, o) + R2 - minor * minor;
    double dxy = d.x * d.x + d.y * d.y, oxy = o.x * o.x + o.y * o.y, odxy = o.x * d.x + o.y * d.y;
    double c[5];
    c[4] = 1;
    c[3] = 4 * b;
    c[2] = 4 * b * b + 2 * k - 4 * R2 * dxy;
    c[1] = 4 * b * k - 8 * R2 * odxy;
    c[0] = k * k - 4 * R2 * oxy;
    double roots[4];
    /* A little beyond the box's far side: the slab test widens its exit, the
     * roots' own rounding must not fall past it. */
    double span = s1 - s0;
    int n = poly_roots_in(c, 4, 0, span + 1e-9 * (span + major + minor), roots);
    for (int i = 0; i < n; i++) {
        double s = s0 + roots[i];
        /* A root within its own uncertainty of the origin is the surface
         * the ray leaves from (a rounding artefact): skip it. The
         * uncertainty is the evaluation error over the slope, capped for
         * the tangent roots where the slope vanishes. */
        double err, dc[4] = {c[1], 2 * c[2], 3 * c[3], 4 * c[4]};
        poly_eval(c, 4, roots[i], &err);
        double slope = fabs(poly_eval(dc, 3, roots[i], NULL));
        double s_err = 1e-9 * (major + minor);
        if (slope > 0)
            s_err = fmin(s_err, err / slope);
        if (!(s > s_err))
            continue;
        double t = s / len;
        if (!(t > 0 && t < t_max))
            continue;
        vec3 p = v3_madd(o, d, roots[i]);
        double rho = sqrt(p.x * p.x + p.y * p.y);
        if (!(rho > 0))
            continue; /* on the axis: no torus point there (minor < major) */
        /* Reprojection onto the tube: the nearest point of the core circle,
         * then the point at distance `minor` from it toward p. Only the few
         * roundings of this step remain in the point, not the root's error. */
        vec3 core = v3(major * p.x / rho, major * p.y / rho, 0);
        vec3 w = v3_sub(p, core);
        double wl = v3_length(w);
        if (!(wl > 0))
            continue;
        vec3 n_out = v3_scale(w, 1 / wl);
        vec3 q = v3_madd(core, n_out, minor);
        double phi = atan2(q.y, q.x);
        if (phi < 0)
            phi += 2 * PRISM_PI;
        double theta = atan2(n_out.z, (rho - major) / wl);
        if (theta < 0)
            theta += 2 * PRISM_PI;
        double u = phi / (2 * PRISM_PI), v = theta / (2 * PRISM_PI);
        double e = gamma_n(12) * (major + minor);
        hit->t = t;
        hit->p = q;
        hit->p_err = v3(e, e, gamma_n(8) * minor);
        hit->n = n_out;
        hit->u = u >= 1 ? 0 : u;
        hit->v = v >= 1 ? 0 : v;
        hit->part = 0;
        return true;
    }
    return false;
}

/* The course's torus (docs/scene-format.md): about +y, radii TORUS_MAJOR
 * and TORUS_MINOR. The torus about +z seen in the cyclic coordinates
 * (X, Y, Z) = (z, x, y), a rotation, so nothing is rounded on the way. */
static vec3 to_z_axis(vec3 v) { return v3(v.z, v.x, v.y); }
static vec3 from_z_axis(vec3 v) { return v3(v.y, v.z, v.x); }

bool unit_torus_intersect(const ray *r, double t_max, shape_hit *hit)
{
    ray rz = ray_make(to_z_axis(r->org), to_z_axis(r->dir));
    if (!torus_intersect(&rz, TORUS_MAJOR, TORUS_MINOR, t_max, hit))
        return false;
    hit->p = from_z_axis(hit->p);
    hit->p_err = from_z_axis(hit->p_err);
    hit->n = from_z_axis(hit->n);
    return true;
}

aabb unit_torus_bounds(void)
{
    aabb b = torus_bounds(TORUS_MAJOR, TORUS_MINOR);
    aabb r = {from_z_axis(b.lo), from_z_axis(b.hi)};
    return r;
}

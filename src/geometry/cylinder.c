/* cylinder.c - the unit cylinder: radius 1 about +z, z in [0,1], with
 * optional end discs. Intersection and bounds; cones are in cone.c.
 * Source: pbrt-v4 Cylinder (reprojection, error bound gamma(3)|x|,|y|) with
 * the quadratic of Ray Tracing Gems ch. 7 applied to the xy projection. */
#include <stdbool.h>

#include "shape.h"

#include "../math/float_err.h"


aabb cylinder_bounds(void)
{
    aabb b = {v3(-1, -1, 0), v3(1, 1, 1)};
    return b;
}

static inline double clamp01(double x) { return x < 0 ? 0 : x > 1 ? 1 : x; }

/* The rest of a hit on part (0 side, 1 bottom cap, 2 top cap) at t, given
 * its point p (on the side: reprojected onto radius 1; on a cap: its plane
 * coordinate exact) and p's error bound: the normal, uv and part. */
static inline __attribute__((always_inline)) void part_hit(int part, double t, vec3 p, vec3 p_err, shape_hit *hit)
{
    hit->t = t;
    hit->p = p;
    hit->p_err = p_err;
    if (part == 0) {
        double phi = atan2(p.y, p.x);
        if (phi < 0)
            phi += 2 * PRISM_PI;
        double u = phi / (2 * PRISM_PI);
        hit->n = v3(p.x, p.y, 0);
        hit->u = u >= 1 ? 0 : u;
        hit->v = p.z;
    } else {
        hit->n = v3(0, 0, part == 2 ? 1 : -1);
        /* Cap uv: the disc's bounding square mapped to [0,1]^2. */
        hit->u = clamp01(0.5 * (p.x + 1));
        hit->v = clamp01(0.5 * (p.y + 1));
    }
    hit->part = part;
}

void cylinder_part_hit(int part, double t, vec3 p, vec3 p_err, shape_hit *hit)
{
    if (part == 0)
        part_hit(0, t, p, p_err, hit);
    else
        part_hit(part, t, p, p_err, hit);
}

/* Side hit at ray parameter t, or false if it lies outside z in [0,1]. */
static bool side_hit(const ray *r, double t, shape_hit *hit)
{
    vec3 p = ray_at(r, t);
    if (!(p.z >= 0 && p.z <= 1))
        return false;
    double rad = sqrt(p.x * p.x + p.y * p.y);
    if (!(rad > 0))
        return false;
    /* Reproject onto radius 1: p's xy carry the ray point's error ~|o| gamma,
     * the rescaled ones only a few roundings (pbrt-v4: gamma(3)). z keeps the
     * ray point's error plus the uncertainty of t; it is tangent to the
     * surface, so it never enters the offset along n. */
    double s = 1.0 / rad;
    p.x *= s;
    p.y *= s;
    double ez = gamma_n(2) * fabs(r->org.z) + gamma_n(8) * fabs(r->dir.z * t);
    part_hit(0, t, p, v3(gamma_n(3) * fabs(p.x), gamma_n(3) * fabs(p.y), ez), hit);
    return true;
}

/* Cap at z = zc (0 or 1) hit before t_best? Fills *hit and lowers t_best. */
static bool cap_hit(const ray *r, double zc, int part, double *t_best, shape_hit *hit)
{
    if (r->dir.z == 0)
        return false;
    double t = (zc - r->org.z) / r->dir.z;
    if (!(t > 0 && t < *t_best))
        return false;
    vec3 p = ray_at(r, t);
    if (!(p.x * p.x + p.y * p.y <= 1))
        return false;
    /* The plane coordinate is exact; x, y carry the ray point's error and two
     * roundings of t (subtract, divide). */
    vec3 err = v3_add(err_ray_point(r->org, r->dir, t), v3_scale(v3_abs(v3_scale(r->dir, t)), gamma_n(2)));
    *t_best = t;
    part_hit(part, t, v3(p.x, p.y, zc), v3(err.x, err.y, 0), hit);
    return true;
}

/* uv: side (phi/(2 pi), z) with phi = atan2(y,x) in [0, 2 pi);
 * caps ((x+1)/2, (y+1)/2). part: 0 side, 1 bottom cap, 2 top cap. */
bool cylinder_intersect(const ray *r, bool capped, double t_max, shape_hit *hit)
{
    if (!v3_is_finite(r->org) || !v3_is_finite(r->dir) || !(t_max > 0))
        return false;
    double t_best = t_max;
    bool found = false;
    shape_hit h;
    double dx = r->dir.x, dy = r->dir.y, ox = r->org.x, oy = r->org.y;
    double a = dx * dx + dy * dy;
    if (a > 0) { /* a == 0: parallel to the axis, only the caps can be hit */
        double b = ox * dx + oy * dy;
        /* Discriminant via the closest approach in xy (see sphere.c). */
        double vx = ox - (b / a) * dx, vy = oy - (b / a) * dy;
        double len_v = sqrt(vx * vx + vy * vy);
        double disc = a * (1 - len_v) * (1 + len_v);
        if (disc >= 0) {
            double c = ox * ox + oy * oy - 1;
            double q = -(b + copysign(sqrt(disc), b));
            if (q != 0) {
                double t0 = q / a, t1 = c / q;
                if (t0 > t1) {
                    double tmp = t0;
                    t0 = t1;
                    t1 = tmp;
                }
                /* The near root may fall outside z in [0,1] while the far
                 * one is in: try both, nearest first. */
                if (t0 > 0 && t0 < t_best && side_hit(r, t0, &h)) {
                    t_best = t0;
                    found = true;
                } else if (t1 > 0 && t1 < t_best && side_hit(r, t1, &h)) {
                    t_best = t1;
                    found = true;
                }
            }
        }
    }
    if (capped) {
        if (cap_hit(r, 0.0, 1, &t_best, &h))
            found = true;
        if (cap_hit(r, 1.0, 2, &t_best, &h))
            found = true;
    }
    if (found)
        *hit = h;
    return found;
}

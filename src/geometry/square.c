/* square.c - the unit square [-0.5,0.5]^2 in the plane z = 0: intersection
 * and bounds. The infinite plane is in plane.c.
 * Source: the lecture's ray-plane test (t = -o.z/d.z) with the hit point
 * snapped onto the plane so the error along the normal is 0 (pbrt-v4 6.8). */
#include <stdbool.h>

#include "shape.h"

#include "../math/float_err.h"

aabb square_bounds(void)
{
    aabb b = {v3(-0.5, -0.5, 0), v3(0.5, 0.5, 0)};
    return b;
}

/* The normal is +z from both sides (the renderer faces it); uv = (x+0.5, y+0.5). */
bool square_intersect(const ray *r, double t_max, shape_hit *hit)
{
    /* A parallel ray (d.z = +-0) never crosses the plane; one lying in it is
     * an edge-on view of a zero-thickness square and misses too. */
    if (r->dir.z == 0 || !v3_is_finite(r->org) || !v3_is_finite(r->dir))
        return false;
    double t = -r->org.z / r->dir.z;
    if (!(t > 0 && t < t_max))
        return false;
    vec3 p = ray_at(r, t);
    if (!(fabs(p.x) <= 0.5 && fabs(p.y) <= 0.5))
        return false;
    /* x, y: the ray point's roundings plus one rounding of t (the division)
     * moving p along the ray. z: the hit is on z = 0 exactly. */
    vec3 err = v3_add(err_ray_point(r->org, r->dir, t), v3_scale(v3_abs(v3_scale(r->dir, t)), gamma_n(1)));
    hit->t = t;
    hit->p = v3(p.x, p.y, 0);
    hit->p_err = v3(err.x, err.y, 0);
    hit->n = v3(0, 0, 1);
    hit->u = p.x + 0.5;
    hit->v = p.y + 0.5;
    hit->part = 0;
    return true;
}

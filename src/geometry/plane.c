/* plane.c - the infinite plane z = 0 (no bounds: it has none). The unit
 * square is in square.c.
 * Source: the lecture's ray-plane test with the hit point snapped onto the
 * plane so the error along the normal is 0 (pbrt-v4 6.8). */
#include <stdbool.h>

#include "shape.h"

#include "../math/float_err.h"

/* The normal is +z from both sides; uv = (x, y), unbounded (textures wrap). */
bool plane_intersect(const ray *r, double t_max, shape_hit *hit)
{
    if (r->dir.z == 0 || !v3_is_finite(r->org) || !v3_is_finite(r->dir))
        return false;
    double t = -r->org.z / r->dir.z;
    if (!(t > 0 && t < t_max))
        return false;
    vec3 p = ray_at(r, t);
    /* A grazing ray from afar can put the hit beyond double range. */
    if (!isfinite(p.x) || !isfinite(p.y))
        return false;
    vec3 err = v3_add(err_ray_point(r->org, r->dir, t), v3_scale(v3_abs(v3_scale(r->dir, t)), gamma_n(1)));
    hit->t = t;
    hit->p = v3(p.x, p.y, 0);
    hit->p_err = v3(err.x, err.y, 0);
    hit->n = v3(0, 0, 1);
    hit->u = p.x;
    hit->v = p.y;
    hit->part = 0;
    return true;
}

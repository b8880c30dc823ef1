/* sphere.c - the unit sphere at the origin: intersection and bounds.
 * Placement by transforms and shading live above src/geometry.
 * Source: Haines et al., "Precision Improvements for Ray/Sphere Intersection"
 * (Ray Tracing Gems, ch. 7) and pbrt-v4 Sphere (reprojection, error bound). */
#include <stdbool.h>

#include "shape.h"

#include "../math/float_err.h"


aabb sphere_bounds(void)
{
    aabb b = {v3(-1, -1, -1), v3(1, 1, 1)};
    return b;
}

/* Surface parameters: u = phi/(2 pi) with phi = atan2(y,x) in [0, 2 pi),
 * v = theta/pi with theta the angle from +z: v = 0 at the north pole (0,0,1),
 * v = 1 at the south pole. */
void sphere_uv(vec3 p, double *u_out, double *v_out)
{
    double phi = atan2(p.y, p.x);
    if (phi < 0)
        phi += 2 * PRISM_PI;
    double z = p.z < -1 ? -1 : p.z > 1 ? 1 : p.z;
    double u = phi / (2 * PRISM_PI);
    *u_out = u >= 1 ? 0 : u; /* phi just below 2 pi can round u up to 1 */
    *v_out = acos(z) / PRISM_PI;
}

bool sphere_intersect(const ray *r, double t_max, shape_hit *hit)
{
    if (!sphere_intersect_geometry(r, t_max, hit))
        return false;
    sphere_uv(hit->p, &hit->u, &hit->v);
    return true;
}

bool sphere_intersect_geometry(const ray *r, double t_max, shape_hit *hit)
{
    vec3 f = r->org, d = r->dir;
    /* a t^2 + 2 b t + c = 0 with the half coefficient b. */
    double a = v3_dot(d, d);
    if (!(a > 0) || !isfinite(a) || !v3_is_finite(f) || !(t_max > 0))
        return false;
    double b = v3_dot(f, d);
    double c = v3_dot(f, f) - 1;
    /* b^2 - a c cancels badly for a far origin (b^2 and a c both ~|f|^2 a).
     * Instead: b^2 - a c = a (1 - |v|^2) with v = f - (b/a) d the vector from
     * the centre to the ray's closest approach, and 1 - |v|^2 = (1-|v|)(1+|v|)
     * carries no cancellation beyond that of |v| itself. */
    vec3 v = v3_madd(f, d, -b / a);
    double len_v = v3_length(v);
    double disc = a * (1 - len_v) * (1 + len_v);
    if (!(disc >= 0))
        return false;
    double root = sqrt(disc);
    /* q has the sign of -b, so b and the root add without cancellation; the
     * second root comes from the product of the roots, c/a. */
    double q = -(b + copysign(root, b));
    if (q == 0)
        return false; /* origin on the sphere and ray tangent there: t = 0 only */
    double t0 = q / a, t1 = c / q;
    if (t0 > t1) {
        double tmp = t0;
        t0 = t1;
        t1 = tmp;
    }
    double t = t0;
    if (!(t > 0)) /* near root behind the origin: the ray starts inside */
        t = t1;
    if (!(t > 0 && t < t_max))
        return false;
    vec3 p = ray_at(r, t);
    double len_p = v3_length(p);
    if (!(len_p > 0))
        return false;
    /* Reprojection: p = o + t d carries error ~|o| gamma; scaling it back onto
     * the sphere leaves only the few roundings of the normalization
     * (pbrt-v4: gamma(5) |p|). */
    p = v3_scale(p, 1.0 / len_p);
    hit->t = t;
    hit->p = p;
    hit->p_err = v3_scale(v3_abs(p), gamma_n(5));
    hit->n = p; /* unit to a few ulps after the reprojection */
    hit->u = hit->v = 0;
    hit->part = 0;
    return true;
}

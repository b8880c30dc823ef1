/* cylinder_lanes.h - cylinder_intersect (cylinder.c) for several rays at
 * once, one ray a SIMD lane, with shape_lanes.h's conventions (include that
 * first). The side's quadratic, the near root tried before the far one,
 * then the caps (bottom, then top) where they come strictly nearer: the
 * single test's operations in its order, so a lane's t, part, point and
 * error bound are cylinder_intersect's bit for bit. As for the other lane
 * shapes t_max is not applied (a hit is in (0, inf), a miss INFINITY): the
 * single test with a finite t_max hits exactly where the lanes' t is below
 * it, at the same t and part (its caps only ever replace a nearer side hit
 * by a nearer cap). Parts are doubles: 0 side, 1 bottom cap, 2 top cap. */
#ifndef PRISM_CYLINDER_LANES_H
#define PRISM_CYLINDER_LANES_H

#include <stdbool.h>

#include "shape_lanes.h"

/* side_hit at t (where ok): whether the ray point lies in z in [0, 1] off
 * the axis, and the point reprojected onto radius 1 with its error bound. */
LANES_FN vd cylinder_side_lanes(const ray_lanes *r, vd t, vd p[6])
{
    vd px = vd_add(r->ox, vd_mul(r->dx, t)), py = vd_add(r->oy, vd_mul(r->dy, t)),
       pz = vd_add(r->oz, vd_mul(r->dz, t));
    vd rad = vd_sqrt(vd_add(vd_mul(px, px), vd_mul(py, py)));
    vd ok = vd_and(vd_and(vd_ge(pz, vd_zero()), vd_le(pz, vd_set1(1))), vd_gt(rad, vd_zero()));
    vd s = vd_div(vd_set1(1.0), rad);
    p[0] = vd_mul(px, s), p[1] = vd_mul(py, s), p[2] = pz;
    const vd g3 = vd_set1(gamma_n(3));
    p[3] = vd_mul(g3, vd_abs(p[0])), p[4] = vd_mul(g3, vd_abs(p[1]));
    p[5] = vd_add(vd_mul(vd_set1(gamma_n(2)), vd_abs(r->oz)), vd_mul(vd_set1(gamma_n(8)), vd_abs(vd_mul(r->dz, t))));
    return ok;
}

/* cap_hit for the cap at z = zc: where the ray meets it in (0, *best) within
 * the unit disc, *best, *part and the point (x, y, zc) and its error bound
 * p[0..5] take it. */
LANES_FN void cylinder_cap_lanes(const ray_lanes *r, double zc, double part, vd *best, vd *best_part, vd p[6])
{
    vd t = vd_div(vd_sub(vd_set1(zc), r->oz), r->dz);
    vd ok = vd_and(vd_neq(r->dz, vd_zero()), vd_and(vd_gt(t, vd_zero()), vd_lt(t, *best)));
    vd tdx = vd_mul(r->dx, t), tdy = vd_mul(r->dy, t);
    vd px = vd_add(r->ox, tdx), py = vd_add(r->oy, tdy);
    ok = vd_and(ok, vd_le(vd_add(vd_mul(px, px), vd_mul(py, py)), vd_set1(1)));
    /* err_ray_point(o, d, t) + |d t| gamma(2) */
    const vd g2 = vd_set1(gamma_n(2));
    vd atx = vd_abs(tdx), aty = vd_abs(tdy);
    vd ex = vd_add(vd_mul(vd_add(vd_abs(r->ox), atx), g2), vd_mul(atx, g2));
    vd ey = vd_add(vd_mul(vd_add(vd_abs(r->oy), aty), g2), vd_mul(aty, g2));
    *best = vd_blend(ok, *best, t);
    *best_part = vd_blend(ok, *best_part, vd_set1(part));
    p[0] = vd_blend(ok, p[0], px), p[1] = vd_blend(ok, p[1], py), p[2] = vd_blend(ok, p[2], vd_set1(zc));
    p[3] = vd_blend(ok, p[3], ex), p[4] = vd_blend(ok, p[4], ey), p[5] = vd_blend(ok, p[5], vd_zero());
}

/* cylinder_intersect's t (INFINITY: a miss), its part in *part and its
 * point and error bound in p[0..5] (lanes that missed: any values). */
LANES_FN vd cylinder_t_lanes(const ray_lanes *r, bool capped, vd *part, vd p[6])
{
    const vd inf = vd_set1(INFINITY), zero = vd_zero(), one = vd_set1(1);
    vd fin = vd_and(vd_finite3(r->ox, r->oy, r->oz), vd_finite3(r->dx, r->dy, r->dz));
    vd a = vd_add(vd_mul(r->dx, r->dx), vd_mul(r->dy, r->dy));
    vd b = vd_add(vd_mul(r->ox, r->dx), vd_mul(r->oy, r->dy));
    vd ba = vd_div(b, a);
    vd vx = vd_sub(r->ox, vd_mul(ba, r->dx)), vy = vd_sub(r->oy, vd_mul(ba, r->dy));
    vd len_v = vd_sqrt(vd_add(vd_mul(vx, vx), vd_mul(vy, vy)));
    vd disc = vd_mul(vd_mul(a, vd_sub(one, len_v)), vd_add(one, len_v));
    vd side = vd_and(vd_gt(a, zero), vd_ge(disc, zero));
    vd c = vd_sub(vd_add(vd_mul(r->ox, r->ox), vd_mul(r->oy, r->oy)), one);
    vd root = vd_sqrt(disc), sign = vd_set1(-0.0);
    vd q = vd_neg(vd_add(b, vd_or(vd_andnot(sign, root), vd_and(sign, b)))); /* -(b + copysign(root, b)) */
    side = vd_andnot(vd_eq(q, zero), side);
    vd t0 = vd_div(q, a), t1 = vd_div(c, q);
    vd swap = vd_gt(t0, t1);
    vd lo = vd_blend(swap, t0, t1), hi = vd_blend(swap, t1, t0);
    /* the near root where it is ahead and on the side, else the far one */
    vd p_lo[6], p_hi[6];
    vd near = vd_and(vd_and(side, vd_and(vd_gt(lo, zero), vd_lt(lo, inf))), cylinder_side_lanes(r, lo, p_lo));
    vd far = vd_and(vd_and(side, vd_and(vd_gt(hi, zero), vd_lt(hi, inf))), cylinder_side_lanes(r, hi, p_hi));
    far = vd_andnot(near, far);
    vd best = vd_blend(near, vd_blend(far, inf, hi), lo);
    for (int k = 0; k < 6; k++)
        p[k] = vd_blend(near, p_hi[k], p_lo[k]);
    *part = zero;
    if (capped) {
        cylinder_cap_lanes(r, 0.0, 1, &best, part, p);
        cylinder_cap_lanes(r, 1.0, 2, &best, part, p);
    }
    return vd_blend(fin, inf, best);
}

/* The outward normal of a hit on part at (reprojected) point p: (x, y, 0)
 * on the side, -z or +z on the bottom or top cap. */
LANES_FN void cylinder_normal_lanes(vd part, const vd p[3], vd n[3])
{
    vd on_side = vd_eq(part, vd_zero());
    n[0] = vd_and(on_side, p[0]);
    n[1] = vd_and(on_side, p[1]);
    n[2] = vd_blend(on_side, vd_blend(vd_eq(part, vd_set1(2)), vd_set1(-1), vd_set1(1)), vd_zero());
}

#endif

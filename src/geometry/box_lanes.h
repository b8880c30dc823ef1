/* box_lanes.h - box_intersect (box.c) for several rays at once, one ray a
 * SIMD lane, with shape_lanes.h's conventions (include that first: its
 * LANES_AVX2 choice, vector type and helpers). The slab loop runs in the
 * lanes with box_slab's operations in its order, its ties (a later axis
 * takes the entry or exit only when strictly beyond) and its edge rules
 * (a ray parallel to a slab: inside it or a miss; an origin on a plane: t
 * 0, never 0 * inf), so a lane's t, face, point and error bound are
 * box_intersect's bit for bit. Faces are doubles 0..5 (shape.h's
 * numbering). As for the other lane shapes, t_max is not applied: a hit is
 * in (0, inf), a miss INFINITY. */
#ifndef PRISM_BOX_LANES_H
#define PRISM_BOX_LANES_H

#include "shape_lanes.h"

/* slab_t: delta * inv, and 0 where the origin is on the plane (delta 0:
 * never 0 * inf = NaN). */
LANES_FN vd box_slab_t_lanes(vd plane, vd o, vd inv)
{
    vd delta = vd_sub(plane, o);
    return vd_blend(vd_eq(delta, vd_zero()), vd_mul(delta, inv), vd_zero());
}

/* One axis of box_slab: where d != 0 the entry and exit are
 * taken where strictly beyond the running ones; where d == 0 nothing is,
 * and the lane stays in only when o is inside the slab. */
LANES_FN void box_slab_lanes(vd o, vd d, double axis, vd *ok, vd *t_near, vd *f_near, vd *t_far, vd *f_far)
{
    const vd half = vd_set1(0.5), neg_half = vd_set1(-0.5);
    vd slab = vd_neq(d, vd_zero());
    *ok = vd_and(*ok, vd_or(slab, vd_and(vd_ge(o, neg_half), vd_le(o, half))));
    vd inv = vd_div(vd_set1(1.0), d);
    vd ta = box_slab_t_lanes(neg_half, o, inv), tb = box_slab_t_lanes(half, o, inv);
    vd swap = vd_gt(ta, tb);
    vd fm = vd_set1(2 * axis), fp = vd_set1(2 * axis + 1);
    vd lo = vd_blend(swap, ta, tb), hi = vd_blend(swap, tb, ta);
    vd flo = vd_blend(swap, fm, fp), fhi = vd_blend(swap, fp, fm);
    vd take_near = vd_and(slab, vd_gt(lo, *t_near));
    *t_near = vd_blend(take_near, *t_near, lo);
    *f_near = vd_blend(take_near, *f_near, flo);
    vd take_far = vd_and(slab, vd_lt(hi, *t_far));
    *t_far = vd_blend(take_far, *t_far, hi);
    *f_far = vd_blend(take_far, *f_far, fhi);
}

/* box_intersect's t (INFINITY: a miss) and face in *face. */
LANES_FN vd box_t_lanes(const ray_lanes *r, vd *face)
{
    const vd inf = vd_set1(INFINITY), zero = vd_zero();
    vd ok = vd_and(vd_finite3(r->ox, r->oy, r->oz), vd_finite3(r->dx, r->dy, r->dz));
    vd t_near = vd_set1(-INFINITY), t_far = inf;
    vd f_near = vd_set1(-1), f_far = vd_set1(-1);
    box_slab_lanes(r->ox, r->dx, 0, &ok, &t_near, &f_near, &t_far, &f_far);
    box_slab_lanes(r->oy, r->dy, 1, &ok, &t_near, &f_near, &t_far, &f_far);
    box_slab_lanes(r->oz, r->dz, 2, &ok, &t_near, &f_near, &t_far, &f_far);
    /* a face entered (not parallel to all three slabs), the entry not past
     * the widened exit (box_intersect's: the least exit widened) */
    ok = vd_and(ok, vd_ge(f_near, zero));
    ok = vd_andnot(vd_gt(t_near, vd_mul(t_far, vd_set1(1 + 2 * gamma_n(3)))), ok);
    /* the entry ahead, else (origin inside or on the cube) the exit */
    vd enter = vd_and(vd_gt(t_near, zero), vd_lt(t_near, inf));
    vd leave = vd_and(vd_and(vd_gt(t_far, zero), vd_lt(t_far, inf)), vd_le(t_near, zero));
    ok = vd_and(ok, vd_or(enter, leave));
    *face = vd_blend(enter, f_far, f_near);
    return vd_blend(ok, inf, vd_blend(enter, t_far, t_near));
}

/* clamp_half (box.c): x < -0.5 ? -0.5 : x > 0.5 ? 0.5 : x */
LANES_FN vd box_clamp_half_lanes(vd x)
{
    const vd half = vd_set1(0.5), neg_half = vd_set1(-0.5);
    return vd_blend(vd_lt(x, neg_half), vd_blend(vd_gt(x, half), x, half), neg_half);
}

/* The hit's point (the face's coordinate +-0.5, the others clamped into the
 * face) in p[0..2] and its error bound in p[3..5], as box_intersect makes
 * them from the ray, t and face. Lanes that missed hold any values. */
LANES_FN void box_point_lanes(const ray_lanes *r, vd t, vd face, vd p[6])
{
    const vd g2 = vd_set1(gamma_n(2)), g4 = vd_set1(gamma_n(4)), half = vd_set1(0.5), neg_half = vd_set1(-0.5);
    const vd o[3] = {r->ox, r->oy, r->oz}, d[3] = {r->dx, r->dy, r->dz};
    for (int c = 0; c < 3; c++) {
        vd td = vd_mul(d[c], t);
        vd pc = vd_add(o[c], td);
        /* err_ray_point(o, d, t) + |d t| gamma(4) */
        vd atd = vd_abs(td);
        vd err = vd_add(vd_mul(vd_add(vd_abs(o[c]), atd), g2), vd_mul(atd, g4));
        vd on_lo = vd_eq(face, vd_set1(2 * c)), on_hi = vd_eq(face, vd_set1(2 * c + 1));
        vd cl = box_clamp_half_lanes(pc);
        p[c] = vd_blend(on_hi, vd_blend(on_lo, cl, neg_half), half);
        p[3 + c] = vd_andnot(vd_or(on_lo, on_hi), err);
    }
}

/* The outward normal of face: -1 or +1 along its axis. */
LANES_FN void box_normal_lanes(vd face, vd n[3])
{
    for (int c = 0; c < 3; c++)
        n[c] = vd_blend(vd_eq(face, vd_set1(2 * c + 1)), vd_blend(vd_eq(face, vd_set1(2 * c)), vd_zero(), vd_set1(-1)),
                        vd_set1(1));
}

#endif

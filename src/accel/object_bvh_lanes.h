/* object_bvh_lanes.h - flat_slabs (object_bvh.c) for several rays against
 * one box, a ray a lane: the same operations in the same order (so the same
 * entries and the same answers, bit for bit), with each ray's near and far
 * planes picked per lane. Include after geometry/shape_lanes.h. */
#ifndef PRISM_OBJECT_BVH_LANES_H
#define PRISM_OBJECT_BVH_LANES_H

#include "../math/float_err.h"
#include "../math/lane_const.h"

/* The rays' side of the slab test: origin, 1/dir, and t_max. */
typedef struct {
    vd ox, oy, oz, ix, iy, iz, tmax;
    vd negx, negy, negz; /* 1/dir < 0: the near plane is the box's hi */
} slab_lanes;

LANES_FN slab_lanes slab_lanes_make(vd ox, vd oy, vd oz, vd dx, vd dy, vd dz, vd tmax)
{
    slab_lanes s;
    const vd one = vd_set1(1.0);
    s.ox = ox, s.oy = oy, s.oz = oz, s.tmax = tmax;
    s.ix = vd_div(one, dx), s.iy = vd_div(one, dy), s.iz = vd_div(one, dz);
    s.negx = vd_lt(s.ix, vd_zero()), s.negy = vd_lt(s.iy, vd_zero()), s.negz = vd_lt(s.iz, vd_zero());
    return s;
}

/* box: lo x, y, z, hi x, y, z. Lanes whose segment (0, tmax) meets it are
 * set in *meets (all ones) and have their bit set in the result; *entry gets
 * where each enters. */
LANES_FN int slab_lanes_hit(const slab_lanes *s, const lane_const box[6], vd *entry, vd *meets)
{
    const vd widen = vd_set1(1 + 2 * gamma_n(3));
    vd lx = vd_const(box[0]), ly = vd_const(box[1]), lz = vd_const(box[2]);
    vd hx = vd_const(box[3]), hy = vd_const(box[4]), hz = vd_const(box[5]);
    vd nx = vd_blend(s->negx, lx, hx), fx = vd_blend(s->negx, hx, lx);
    vd ny = vd_blend(s->negy, ly, hy), fy = vd_blend(s->negy, hy, ly);
    vd nz = vd_blend(s->negz, lz, hz), fz = vd_blend(s->negz, hz, lz);
    vd t0 = vd_max(vd_mul(vd_sub(nx, s->ox), s->ix), vd_zero());
    vd t1 = vd_min(vd_mul(vd_mul(vd_sub(fx, s->ox), s->ix), widen), s->tmax);
    t0 = vd_max(vd_mul(vd_sub(ny, s->oy), s->iy), t0);
    t1 = vd_min(vd_mul(vd_mul(vd_sub(fy, s->oy), s->iy), widen), t1);
    t0 = vd_max(vd_mul(vd_sub(nz, s->oz), s->iz), t0);
    t1 = vd_min(vd_mul(vd_mul(vd_sub(fz, s->oz), s->iz), widen), t1);
    *entry = t0;
    *meets = vd_le(t0, t1);
    return vd_mask(*meets);
}

#endif

/* packet_shape_lanes.h - one lane shape's test for a group of rays in
 * object space, into scene_packet_lanes.h's packet_lanes: the part the
 * closest hits' lanes (scene_packet_kernel.h) and the shadow packets'
 * (shadow_lanes_kernel.h) share, so both give the same bits. Included by
 * those kernel bodies after the shapes' lane headers (LANES_FN, vd). */
#ifndef PRISM_PACKET_SHAPE_LANES_H
#define PRISM_PACKET_SHAPE_LANES_H

#include "../geometry/box_lanes.h"
#include "../geometry/cylinder_lanes.h"
#include "../geometry/shape_lanes.h"
#include "scene_packet_lanes.h"

/* A bound on a regular group's origins and -1/d (the plane t's factors). */
#define PACKET_REGULAR_BOUND 1e290

/* Whether every lane of a group is regular: |o| and |-1/d| at most
 * PACKET_REGULAR_BOUND (so finite, and each |d| at least about 1e-290) and
 * -1/d nonzero (d finite). (An underflow of the product, or an overflow of
 * the sum, only sends a regular group the general way.) For such rays no
 * plane t of an ordered box is NaN, which slab_regular_lanes needs, and
 * object_ray_diag_lanes' folding holds. */
LANES_FN bool regular_lanes(vd ox, vd oy, vd oz, vd nix, vd niy, vd niz)
{
    vd sum = vd_add(vd_add(vd_add(vd_abs(ox), vd_abs(oy)), vd_add(vd_abs(oz), vd_abs(nix))),
                    vd_add(vd_abs(niy), vd_abs(niz)));
    vd prod = vd_mul(vd_mul(nix, niy), niz);
    return vd_mask(vd_and(vd_le(sum, vd_set1(PACKET_REGULAR_BOUND)), vd_neq(prod, vd_zero()))) ==
           (1 << LANES_W) - 1;
}

/* The slab test of scene_packet_kernel.h's slab_hit_lanes (each plane's t
 * as (o - plane)(-1/d)) for regular rays (regular_lanes) and an ordered box
 * (lo <= hi on each axis): the same entry bits and meets without blends.
 * No plane t is NaN, so on each axis the near plane's t (the blend's pick
 * by the sign of d) is the smaller of the two (fl(o - lo) >= fl(o - hi),
 * times -1/d), the far one the larger; where the two are equal they are the
 * same double but for a zero's sign, which the entry (a max that starts
 * from +0 and keeps its second operand on ties) never shows. The exit is
 * the least far t times widen, then against t_max: a positive factor keeps
 * the order of its operands (rounding is monotonic), so the least of the
 * products is the product of the least; the comparison does not see a
 * zero's sign. The origin's differences from the planes come in o_lo
 * (o - lo per axis) and o_hi (o - hi): slab_regular_lanes makes them, the
 * eye packets read them made once (packet_eye). */
LANES_FN int slab_regular_diffs_lanes(const vd o_lo[3], const vd o_hi[3], vd nix, vd niy, vd niz, vd tmax, vd *entry,
                                      vd *meets)
{
    vd lx = vd_mul(o_lo[0], nix), hx = vd_mul(o_hi[0], nix);
    vd t0 = vd_max(vd_min(lx, hx), vd_zero());
    vd far = vd_max(lx, hx);
    vd ly = vd_mul(o_lo[1], niy), hy = vd_mul(o_hi[1], niy);
    t0 = vd_max(vd_min(ly, hy), t0);
    far = vd_min(vd_max(ly, hy), far);
    vd lz = vd_mul(o_lo[2], niz), hz = vd_mul(o_hi[2], niz);
    t0 = vd_max(vd_min(lz, hz), t0);
    far = vd_min(vd_max(lz, hz), far);
    vd t1 = vd_min(vd_mul(far, vd_set1(1 + 2 * gamma_n(3))), tmax);
    *entry = t0;
    *meets = vd_le(t0, t1);
    return vd_mask(*meets);
}

LANES_FN int slab_regular_lanes(vd ox, vd oy, vd oz, vd nix, vd niy, vd niz, vd tmax, const lane_const box[6],
                                vd *entry, vd *meets)
{
    const vd o_lo[3] = {vd_sub(ox, vd_const(box[0])), vd_sub(oy, vd_const(box[1])), vd_sub(oz, vd_const(box[2]))};
    const vd o_hi[3] = {vd_sub(ox, vd_const(box[3])), vd_sub(oy, vd_const(box[4])), vd_sub(oz, vd_const(box[5]))};
    return slab_regular_diffs_lanes(o_lo, o_hi, nix, niy, niz, tmax, entry, meets);
}

/* to_object_lanes (scene_packet_kernel.h) for an inverse that is a
 * diagonal and a translation (packet_objects.inv_diag: every other entry
 * +-0, no translation -0, each diagonal entry's size in [1e-10, 1e10]) and
 * regular rays: each row's zero products (+-0, the rays finite) leave its
 * one product as it is where that is not zero, and a direction's is not
 * (|d| >= 1e-290); an origin's zero becomes the translation's, or +0 from
 * a translation +0, either way. The same bits. */
LANES_FN ray_lanes object_ray_diag_lanes(const lane_const m[12], vd ox, vd oy, vd oz, vd dx, vd dy, vd dz)
{
    ray_lanes q;
    q.ox = vd_add(vd_mul(vd_const(m[0]), ox), vd_const(m[3]));
    q.dx = vd_mul(vd_const(m[0]), dx);
    q.oy = vd_add(vd_mul(vd_const(m[5]), oy), vd_const(m[7]));
    q.dy = vd_mul(vd_const(m[5]), dy);
    q.oz = vd_add(vd_mul(vd_const(m[10]), oz), vd_const(m[11]));
    q.dz = vd_mul(vd_const(m[10]), dz);
    return q;
}

/* Object j's t for the rays q (lanes g ..) into out->t[j], and with points
 * its hit rows into out->p (a sphere's point, a square's point and uv, a
 * cylinder's or box's point, normal and part or face), read only where t
 * is finite. shape: a PACKET_SHAPE_* other than PACKET_SHAPE_OTHER. */
LANES_FN void packet_shape_lanes(int shape, const ray_lanes *q, bool points, packet_lanes *out, size_t j, int g)
{
    vd p[4], p6[6];
    if (shape == PACKET_SHAPE_SPHERE) {
        if (!points) {
            vd_store(out->t[j] + g, sphere_t_lanes(q, NULL));
            return;
        }
        vd_store(out->t[j] + g, sphere_t_lanes(q, p));
        for (int c = 0; c < 3; c++)
            vd_store(out->p[c][j] + g, p[c]);
    } else if (shape == PACKET_SHAPE_CYLINDER || shape == PACKET_SHAPE_CAPPED_CYLINDER) {
        vd part, t = cylinder_t_lanes(q, shape == PACKET_SHAPE_CAPPED_CYLINDER, &part, p6);
        vd_store(out->t[j] + g, t);
        if (!points || !vd_mask(vd_lt(t, vd_set1(INFINITY))))
            return; /* (the rows are read only where t is finite) */
        for (int c = 0; c < 6; c++)
            vd_store(out->p[c][j] + g, p6[c]);
        vd_store(out->p[6][j] + g, part);
    } else if (shape == PACKET_SHAPE_BOX) {
        vd face, t = box_t_lanes(q, &face);
        vd_store(out->t[j] + g, t);
        if (!points || !vd_mask(vd_lt(t, vd_set1(INFINITY))))
            return;
        box_point_lanes(q, t, face, p6);
        for (int c = 0; c < 6; c++)
            vd_store(out->p[c][j] + g, p6[c]);
        vd_store(out->p[6][j] + g, face);
    } else {
        if (!points) {
            vd_store(out->t[j] + g, square_t_lanes(q, NULL));
            return;
        }
        vd_store(out->t[j] + g, square_t_lanes(q, p));
        for (int c = 0; c < 4; c++)
            vd_store(out->p[c][j] + g, p[c]);
    }
}

#endif

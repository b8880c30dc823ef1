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

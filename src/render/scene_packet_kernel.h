/* scene_packet_kernel.h - the body of packet_lanes_avx2 / packet_lanes_sse2
 * (scene_packet_lanes.h), included once by each with PACKET_LANES_NAME set,
 * and LANES_AVX2 for the AVX2 one. */
#include "../geometry/shape_lanes.h"
#include "../accel/object_bvh_lanes.h"
#include "scene_packet_lanes.h"

/* affine_point / affine_vector of a world ray into object space, same order. */
LANES_FN ray_lanes to_object_lanes(const double m[12], vd ox, vd oy, vd oz, vd dx, vd dy, vd dz)
{
    ray_lanes q;
#define APPLY(a, b, c, x, y, z) vd_add(vd_add(vd_mul(a, x), vd_mul(b, y)), vd_mul(c, z))
    vd a0, a1, a2;
    a0 = vd_set1(m[0]), a1 = vd_set1(m[1]), a2 = vd_set1(m[2]);
    q.ox = vd_add(APPLY(a0, a1, a2, ox, oy, oz), vd_set1(m[3]));
    q.dx = APPLY(a0, a1, a2, dx, dy, dz);
    a0 = vd_set1(m[4]), a1 = vd_set1(m[5]), a2 = vd_set1(m[6]);
    q.oy = vd_add(APPLY(a0, a1, a2, ox, oy, oz), vd_set1(m[7]));
    q.dy = APPLY(a0, a1, a2, dx, dy, dz);
    a0 = vd_set1(m[8]), a1 = vd_set1(m[9]), a2 = vd_set1(m[10]);
    q.oz = vd_add(APPLY(a0, a1, a2, ox, oy, oz), vd_set1(m[11]));
    q.dz = APPLY(a0, a1, a2, dx, dy, dz);
#undef APPLY
    return q;
}

#ifdef LANES_AVX2
__attribute__((target("avx2")))
#endif
void PACKET_LANES_NAME(const packet_objects *obj, const packet_rays *r, unsigned active, packet_lanes *out)
{
    for (size_t j = 0; j < obj->n; j++)
        out->box[j] = 0;
    for (int g = 0; g < SCENE_PACKET_SIZE; g += LANES_W) {
        unsigned want = active >> g & ((1u << LANES_W) - 1);
        if (!want)
            continue;
        vd ox = vd_load(r->o[0] + g), oy = vd_load(r->o[1] + g), oz = vd_load(r->o[2] + g);
        vd dx = vd_load(r->d[0] + g), dy = vd_load(r->d[1] + g), dz = vd_load(r->d[2] + g);
        slab_lanes sl = slab_lanes_make(ox, oy, oz, dx, dy, dz, vd_load(r->tmax + g));
        for (size_t j = 0; j < obj->n; j++) {
            vd entry;
            unsigned hit = (unsigned)slab_lanes_hit(&sl, obj->box[j], &entry);
            vd_store(out->entry[j] + g, entry);
            out->box[j] |= (uint8_t)(hit << g);
            if (!(hit & want) || obj->shape[j] == PACKET_SHAPE_OTHER)
                continue;
            ray_lanes q = to_object_lanes(obj->inv[j], ox, oy, oz, dx, dy, dz);
            vd p[4];
            if (obj->shape[j] == PACKET_SHAPE_SPHERE) {
                vd_store(out->t[j] + g, sphere_t_lanes(&q, p));
                for (int c = 0; c < 3; c++)
                    vd_store(out->p[c][j] + g, p[c]);
            } else {
                vd_store(out->t[j] + g, square_t_lanes(&q, p));
                for (int c = 0; c < 4; c++)
                    vd_store(out->p[c][j] + g, p[c]);
            }
        }
    }
}

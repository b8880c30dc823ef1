/* shadow_lanes_kernel.h - the body of shadow_lanes_avx2 / shadow_lanes_sse2
 * (shadow_lanes.h), included once by each with SHADOW_LANES_NAME set, and
 * LANES_AVX2 for the AVX2 one (SHADOW_CROSSINGS_NAME: also
 * shadow_sphere_crossings_*). The same box and shape tests as the closest
 * hits' lanes (scene_packet_kernel.h: the same operations, so the same
 * bits), for the objects the caller kept only, points only where asked, and
 * a square whose plane no lane crosses ahead decided from its z row. */
#include <string.h>

#include "../geometry/shape_lanes.h"
#include "../accel/object_bvh_lanes.h"
#include "packet_shape_lanes.h"
#include "shadow_lanes.h"

#define SL_LC(c) vd_load((c).v)
#define SL_ROW(m, r, x, y, z) \
    vd_add(vd_add(vd_mul(SL_LC(m[r]), x), vd_mul(SL_LC(m[r + 1]), y)), vd_mul(SL_LC(m[r + 2]), z))

/* One group's tests (regular: the rays regular and the boxes ordered, the
 * box test slab_regular_lanes' and diagonal inverses folded; else sl's,
 * slab_lanes_hit; inlined with regular a constant). */
LANES_FN void shadow_group(const packet_objects *obj, const packet_rays *r, int g, unsigned want, uint32_t objects,
                           uint32_t points, bool regular, const slab_lanes *sl, vd nix, vd niy, vd niz,
                           packet_lanes *out, uint8_t below[])
{
    vd ox = vd_load(r->o[0] + g), oy = vd_load(r->o[1] + g), oz = vd_load(r->o[2] + g);
    vd dx = vd_load(r->d[0] + g), dy = vd_load(r->d[1] + g), dz = vd_load(r->d[2] + g);
    vd tmax = vd_load(r->tmax + g);
    for (uint32_t om = objects; om; om &= om - 1) {
        int j = __builtin_ctz(om);
        const lane_const *m = obj->inv[j];
        const int shape = obj->shape[j];
        ray_lanes q;
        if (shape == PACKET_SHAPE_SQUARE) {
            /* plane_t_lanes' crossing from the object-space z row alone
             * (to_object_lanes' operations): where no wanted lane has
             * t > 0 the square's t is INFINITY in all of them; its box
             * bits are left clear (a known miss to the walk) */
            q.oz = vd_add(SL_ROW(m, 8, ox, oy, oz), SL_LC(m[11]));
            q.dz = SL_ROW(m, 8, dx, dy, dz);
            vd t = vd_div(vd_neg(q.oz), q.dz);
            if (!(vd_mask(vd_gt(t, vd_zero())) & want)) {
                vd_store(out->t[j] + g, vd_set1(INFINITY));
                continue;
            }
        }
        vd entry, meets;
        unsigned hit = regular ? (unsigned)slab_regular_lanes(ox, oy, oz, nix, niy, niz, tmax, obj->box[j], &entry,
                                                              &meets)
                               : (unsigned)slab_lanes_hit(sl, obj->box[j], &entry, &meets);
        out->box[j] |= (uint8_t)(hit << g);
        if (!(hit & want) || shape == PACKET_SHAPE_OTHER)
            continue;
        if (regular && obj->inv_diag >> j & 1 && shape == PACKET_SHAPE_SPHERE) {
            q = object_ray_diag_lanes(m, ox, oy, oz, dx, dy, dz);
            packet_shape_lanes(PACKET_SHAPE_SPHERE, &q, points >> j & 1, out, (size_t)j, g);
            below[j] |= (uint8_t)(((unsigned)vd_mask(vd_lt(vd_load(out->t[j] + g), tmax)) & hit) << g);
            continue;
        } else {
            q.ox = vd_add(SL_ROW(m, 0, ox, oy, oz), SL_LC(m[3]));
            q.dx = SL_ROW(m, 0, dx, dy, dz);
            q.oy = vd_add(SL_ROW(m, 4, ox, oy, oz), SL_LC(m[7]));
            q.dy = SL_ROW(m, 4, dx, dy, dz);
            if (shape != PACKET_SHAPE_SQUARE) {
                q.oz = vd_add(SL_ROW(m, 8, ox, oy, oz), SL_LC(m[11]));
                q.dz = SL_ROW(m, 8, dx, dy, dz);
            }
        }
        packet_shape_lanes(shape, &q, points >> j & 1, out, (size_t)j, g);
        below[j] |= (uint8_t)(((unsigned)vd_mask(vd_lt(vd_load(out->t[j] + g), tmax)) & hit) << g);
    }
}

#ifdef LANES_AVX2
__attribute__((target("avx2")))
#endif
void SHADOW_LANES_NAME(const packet_objects *obj, const packet_rays *r, unsigned active, uint32_t objects,
                       uint32_t points, packet_lanes *out, uint8_t below[OBJECT_BVH_FLAT_MAX])
{
    memset(out->box, 0, sizeof out->box);
    memset(below, 0, OBJECT_BVH_FLAT_MAX);
    const vd one = vd_set1(1.0);
    for (int g = 0; g < SCENE_PACKET_SIZE; g += LANES_W) {
        unsigned want = active >> g & ((1u << LANES_W) - 1);
        if (!want)
            continue;
        vd ix = vd_div(one, vd_load(r->d[0] + g)), iy = vd_div(one, vd_load(r->d[1] + g));
        vd iz = vd_div(one, vd_load(r->d[2] + g));
        vd nix = vd_neg(ix), niy = vd_neg(iy), niz = vd_neg(iz);
        if (obj->boxes_ordered &&
            regular_lanes(vd_load(r->o[0] + g), vd_load(r->o[1] + g), vd_load(r->o[2] + g), nix, niy, niz)) {
            shadow_group(obj, r, g, want, objects, points, true, NULL, nix, niy, niz, out, below);
        } else {
            slab_lanes sl = {.ox = vd_load(r->o[0] + g), .oy = vd_load(r->o[1] + g), .oz = vd_load(r->o[2] + g),
                             .ix = ix, .iy = iy, .iz = iz, .tmax = vd_load(r->tmax + g),
                             .negx = vd_lt(ix, vd_zero()), .negy = vd_lt(iy, vd_zero()), .negz = vd_lt(iz, vd_zero())};
            shadow_group(obj, r, g, want, objects, points, false, &sl, nix, niy, niz, out, below);
        }
    }
}

#ifdef SHADOW_CROSSINGS_NAME
/* The crossings of the kt-per-crossing unit sphere of object lane j by the
 * rays in rays, from the lanes' first hits (out->t[j], the point and normal
 * out->p[0..2][j]), as tint_shape counts them (scene_shadow.c): once where
 * the ray leaves the sphere there, twice where it enters and the exit is
 * surely before its tmax (sphere_surely_left's margins: a finite tmax);
 * in neither mask, the walk decides. Returns the once mask, the twice mask in *twice. */
#ifdef LANES_AVX2
__attribute__((target("avx2")))
#endif
unsigned SHADOW_CROSSINGS_NAME(const packet_objects *obj, int j, const packet_lanes *pl, const packet_rays *r,
                               unsigned rays, unsigned *twice)
{
    const lane_const *m = obj->inv[j];
    const unsigned all = (1u << LANES_W) - 1;
    unsigned once = 0, two = 0;
    for (int g = 0; g < SCENE_PACKET_SIZE; g += LANES_W) {
        unsigned want = rays >> g & all;
        if (!want)
            continue;
        vd dx = vd_load(r->d[0] + g), dy = vd_load(r->d[1] + g), dz = vd_load(r->d[2] + g);
        /* affine_vector(inv, dir): the object-space direction */
        vd qx = SL_ROW(m, 0, dx, dy, dz), qy = SL_ROW(m, 4, dx, dy, dz), qz = SL_ROW(m, 8, dx, dy, dz);
        vd px = vd_load(pl->p[0][j] + g), py = vd_load(pl->p[1][j] + g), pz = vd_load(pl->p[2][j] + g);
        unsigned entering = (unsigned)vd_mask(vd_lt(vd_dot(qx, qy, qz, px, py, pz), vd_zero()));
        vd t_end = vd_load(r->tmax + g), margin = vd_mul(vd_set1(1e-6), t_end);
        vd chord = sphere_chord_lanes(px, py, pz, qx, qy, qz);
        vd left = vd_and(vd_gt(chord, margin), vd_gt(vd_sub(vd_sub(t_end, vd_load(pl->t[j] + g)), chord), margin));
        once |= (~entering & want) << g;
        two |= ((unsigned)vd_mask(left) & entering & want) << g; /* (an infinite tmax's margin is infinite) */
    }
    *twice = two;
    return once;
}
#endif

#undef SL_ROW
#undef SL_LC

/* kernel_triangle.h - the kernel's triangle test on one triangle, for the
 * tests' brute-force references: the 4-wide leaf test of
 * accel/mesh_bvh_traverse.h (the one every traversal runs) on a block holding
 * this triangle in lane 0 and NaN padding elsewhere, so its arithmetic is the
 * leaf test's own and a loop over it agrees with the traversal bit for bit.
 * Fills t, u, v (prim = 0). Header-only and static: include it once. */
#ifndef PRISM_TEST_KERNEL_TRIANGLE_H
#define PRISM_TEST_KERNEL_TRIANGLE_H

#include <stdbool.h>

#include "accel/mesh_bvh.h"
#include "accel/mesh_bvh_traverse.h"

static bool kernel_triangle(const float v0[3], const float v1[3], const float v2[3], const float org[3],
                            const float dir[3], float tnear, float tfar, mesh_hit *hit)
{
    tray r;
    if (!ray_setup(&r, org, dir, tnear, tfar))
        return false;
    woop_setup(&r);
    _Alignas(16) mbvh_tri4 blk;
    const float *v[3] = {v0, v1, v2};
    for (int k = 0; k < 3; k++)
        for (int a = 0; a < 3; a++) {
            blk.v[k][a][0] = v[k][a];
            blk.v[k][a][1] = blk.v[k][a][2] = blk.v[k][a][3] = NAN;
        }
    blk.prim[0] = 0;
    blk.prim[1] = blk.prim[2] = blk.prim[3] = 0xffffffffu;
    block_res res;
    int m = block_test(&blk, r.ko, &r.w, r.tnear, tfar, &res);
    lane_hit best = {tfar, 0, 0, 0xffffffffu};
    if (!m || !block_pick(&blk, &res, m, tnear, &best, 0, 0, 0))
        return false;
    hit->t = best.t;
    hit->u = best.u;
    hit->v = best.v;
    hit->prim = 0;
    return true;
}

#endif

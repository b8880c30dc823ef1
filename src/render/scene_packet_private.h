/* scene_packet_private.h - what the closest-hit and the shadow packet
 * queries (scene_trace_packet.c, scene_shadow_packet.c) share: which
 * compilation of the lane kernels runs, rays into lanes, a mesh's lane of
 * the triangle kernel's packet, a lane shape's hit (private to src/render). */
#ifndef PRISM_SCENE_PACKET_PRIVATE_H
#define PRISM_SCENE_PACKET_PRIVATE_H

#include <float.h>
#include <math.h>
#include <stdatomic.h>

#include "../accel/mesh_bvh_packet.h"
#include "../geometry/shape.h"
#include "../math/float_err.h"
#include "object_space.h"
#include "scene_packet_lanes.h"

/* Set by packet_force_sse2, packet_force_avx2 (tests). */
extern atomic_int packet_sse2_forced, packet_avx2_forced;

/* The AVX2 compilation of the lane kernels, unless a test forces SSE2. */
static inline bool packet_lanes_avx2_on(const packet_scene *ps)
{
    return ps->avx2 && !atomic_load_explicit(&packet_sse2_forced, memory_order_relaxed);
}

/* The AVX-512 compilation of the closest hits' lanes (8 rays an
 * instruction), unless a test forces AVX2 or SSE2. (The shadow lanes stay
 * on AVX2: 8 wide they were slower, docs/performance.md.) */
static inline bool packet_lanes_avx512_on(const packet_scene *ps)
{
    return ps->avx512 && !atomic_load_explicit(&packet_sse2_forced, memory_order_relaxed) &&
           !atomic_load_explicit(&packet_avx2_forced, memory_order_relaxed);
}

/* The rays r of active into lanes; the other lanes repeat the first active
 * ray (their answers are not looked at; this keeps them finite). tmax: t_max
 * (NULL: infinite). */
void packet_load_rays(packet_rays *pr, const ray r[SCENE_PACKET_SIZE], unsigned active, const double *t_max);

/* A mesh object's world ray as the single path hands it to the triangle
 * kernel (intersect_object, visit_shadow): into object space (*q), then
 * floats. */
static inline void packet_mesh_lane(mesh_ray8 *mr, int i, const object *o, const ray *wr, double t_max, ray *q_out)
{
    ray q = object_ray(o, wr);
    if (q_out)
        *q_out = q;
    mr->org[0][i] = (float)q.org.x, mr->org[1][i] = (float)q.org.y, mr->org[2][i] = (float)q.org.z;
    mr->dir[0][i] = (float)q.dir.x, mr->dir[1][i] = (float)q.dir.y, mr->dir[2][i] = (float)q.dir.z;
    mr->tnear[i] = FLT_MIN;
    mr->tfar[i] = t_max < FLT_MAX ? (float)t_max : INFINITY;
}

/* The shape_hit sphere_intersect_geometry / square_intersect / box_intersect /
 * cylinder_intersect give, from the lanes' t and point (object lane j, ray i). */
static inline void packet_lane_hit(const packet_lanes *pl, int j, int i, int shape, double t, shape_hit *sh)
{
    sh->t = t;
    sh->u = sh->v = 0;
    sh->part = 0;
    if (shape == PACKET_SHAPE_BOX) {
        box_face_hit((int)pl->p[6][j][i], t, v3(pl->p[0][j][i], pl->p[1][j][i], pl->p[2][j][i]),
                     v3(pl->p[3][j][i], pl->p[4][j][i], pl->p[5][j][i]), sh);
        return;
    }
    if (shape == PACKET_SHAPE_CYLINDER || shape == PACKET_SHAPE_CAPPED_CYLINDER) {
        cylinder_part_hit((int)pl->p[6][j][i], t, v3(pl->p[0][j][i], pl->p[1][j][i], pl->p[2][j][i]),
                          v3(pl->p[3][j][i], pl->p[4][j][i], pl->p[5][j][i]), sh);
        return;
    }
    if (shape == PACKET_SHAPE_SPHERE) {
        vec3 p = v3(pl->p[0][j][i], pl->p[1][j][i], pl->p[2][j][i]);
        sh->p = p;
        sh->p_err = v3_scale(v3_abs(p), gamma_n(5));
        sh->n = p;
        return;
    }
    double x = pl->p[0][j][i], y = pl->p[1][j][i];
    sh->p = v3(x, y, 0);
    sh->p_err = v3(pl->p[2][j][i], pl->p[3][j][i], 0);
    sh->n = v3(0, 0, 1);
    sh->u = x + 0.5;
    sh->v = y + 0.5;
}

#endif

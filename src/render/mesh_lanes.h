/* mesh_lanes.h - up to four mesh hits in AVX2 lanes, a hit a lane: their
 * (t, u, v, prim) transposed and their triangles' vertices gathered, in
 * double, as vec_lanes.h's three-vectors (mesh_finish_lanes.c, the
 * course's tie check in course_model.c).
 * Lanes from n on repeat lane 0. Private to src/render; the includer
 * compiles these for AVX2 (target attributes). */
#ifndef PRISM_MESH_LANES_H
#define PRISM_MESH_LANES_H

#ifdef __x86_64__
#include <immintrin.h>
#include <stdbool.h>

#include "../accel/mesh_bvh.h"
#include "../scene/mesh.h"
#include "vec_lanes.h"

#define MESH_LANES_AVX2 1

/* Whether a mesh's indices fit the gathers' signed 32-bit offsets. */
static inline bool mesh_lanes_fit(const mesh *m) { return m->n_vertices < (1u << 29) && m->n_triangles < (1u << 29); }

/* Each lane's hit (t, u, v in float; prim) and its triangle's vertex
 * indices. */
typedef struct {
    __m128 t, u, v;
    __m128i prim, ix[3];
} mesh_hit_lanes;

__attribute__((target("avx2"))) static inline mesh_hit_lanes mesh_hits_load(const mesh *m,
                                                                            const mesh_hit *const mh[4], int n)
{
    mesh_hit_lanes h;
    __m128 r0 = _mm_loadu_ps(&mh[0]->t), r1 = _mm_loadu_ps(&mh[n > 1 ? 1 : 0]->t),
           r2 = _mm_loadu_ps(&mh[n > 2 ? 2 : 0]->t), r3 = _mm_loadu_ps(&mh[n > 3 ? 3 : 0]->t);
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    h.t = r0, h.u = r1, h.v = r2, h.prim = _mm_castps_si128(r3);
    __m128i tri = _mm_add_epi32(_mm_add_epi32(h.prim, h.prim), h.prim);
    const int *ind = (const int *)m->indices;
    for (int k = 0; k < 3; k++)
        h.ix[k] = _mm_i32gather_epi32(ind + k, tri, 4);
    return h;
}

/* The vertex of index ix in each lane from an array of three floats a
 * vertex (positions, normals), in double. */
__attribute__((target("avx2"))) static inline v4 mesh_vertex_lanes(const float *base, __m128i ix)
{
    __m128i at = _mm_add_epi32(_mm_add_epi32(ix, ix), ix); /* 3 * index */
    v4 v = {_mm256_cvtps_pd(_mm_i32gather_ps(base, at, 4)), _mm256_cvtps_pd(_mm_i32gather_ps(base + 1, at, 4)),
                  _mm256_cvtps_pd(_mm_i32gather_ps(base + 2, at, 4))};
    return v;
}

#endif

#endif

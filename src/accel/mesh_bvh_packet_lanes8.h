/* mesh_bvh_packet_lanes8.h - the 8-lane layer of the packet traversal
 * (private to src/accel): a packet of 8 rays in the lanes of an AVX2
 * vector, lane masks as vectors (all ones in a lane that is in), compiled
 * for AVX2 + FMA (and again with AVX-512VL's registers by
 * mesh_bvh_packet_avx512.c). mesh_bvh_packet_kernel.h writes the traversal
 * once over these names; mesh_bvh_packet_lanes16.h gives them for 16 lanes.
 *
 *   pkvf / pkvi / pkvm   a lane's float, its int, a lane mask
 *   pkv_*                the arithmetic, lane by lane, and the few
 *                        operations across lanes the packet needs */
#ifndef PRISM_MESH_BVH_PACKET_LANES_H
#define PRISM_MESH_BVH_PACKET_LANES_H

#include "mesh_bvh_packet.h"
#include "mesh_bvh_traverse8.h"

#define PK_LANES 8
#define PK_FN AVX2_FN
typedef mesh_ray8 pk_rays;
typedef __m256 pkvf;
typedef __m256i pkvi;
typedef __m256 pkvm;

/* An any-hit leaf at most this many rays reach is tested ray by ray (0: never). */
#ifndef PK_LEAF_SWITCH
#define PK_LEAF_SWITCH 0
#endif
/* The rarely taken paths (a lane finished ray by ray, the edge fallback in
 * double): inlined into the traversal. */
#define PK_COLD_INLINE ALWAYS_INLINE

#define pkv_add _mm256_add_ps
#define pkv_sub _mm256_sub_ps
#define pkv_mul _mm256_mul_ps
#define pkv_div _mm256_div_ps
#define pkv_min _mm256_min_ps
#define pkv_max _mm256_max_ps
#define pkv_fmadd _mm256_fmadd_ps
#define pkv_fmsub _mm256_fmsub_ps
#define pkv_set1 _mm256_set1_ps
#define pkv_load _mm256_load_ps
#define pkv_store _mm256_store_ps
#define pkv_zero _mm256_setzero_ps
#define pkv_seti _mm256_set1_epi32
/* A float of a node row or triangle row in every lane. */
#define pkv_bcast(p) _mm256_broadcast_ss(p)

/* Compares: a mask; _in: and the lanes of m (m first). */
#define pkv_cmp(a, b, op) _mm256_cmp_ps((a), (b), (op))
#define pkv_cmp_in(m, a, b, op) _mm256_and_ps((m), _mm256_cmp_ps((a), (b), (op)))
#define pkm_and _mm256_and_ps
#define pkm_or _mm256_or_ps
#define pkm_andnot _mm256_andnot_ps /* (a, b): b and not a */
#define pkm_bits(m) ((unsigned)_mm256_movemask_ps(m))
/* The start of a chain of _in compares over the lanes of bits m (which the
 * chain's result is and-ed with at the end): here every lane. */
#define pkm_start(bits) _mm256_castsi256_ps(_mm256_set1_epi32(-1))
/* b where m, else a */
#define pkv_select(m, a, b) _mm256_blendv_ps((a), (b), (m))
#define pkvi_select(m, a, b) _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(a), _mm256_castsi256_ps(b), (m)))

/* Lane mask as a vector (all ones where bit i of m is set). */
static AVX2_FN ALWAYS_INLINE __m256 pk_lanes(unsigned m)
{
    const __m256i bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    return _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32((int)m), bit), bit));
}
#define pkm_of(bits) pk_lanes(bits)

static AVX2_FN ALWAYS_INLINE __m256 pk_abs(__m256 v) { return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), v); }
#define pkv_abs pk_abs
static AVX2_FN ALWAYS_INLINE __m256 pkv_signbit(__m256 v) { return _mm256_and_ps(v, _mm256_set1_ps(-0.0f)); }
#define pkv_xor _mm256_xor_ps
/* The lanes with the sign bit set. */
#define pkv_signs(v) ((unsigned)_mm256_movemask_ps(v))

/* Unsigned a > b per lane (prim ids). */
static AVX2_FN ALWAYS_INLINE pkvm pkvi_gtu(__m256i a, __m256i b)
{
    const __m256i sign = _mm256_set1_epi32((int)0x80000000u);
    return _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_xor_si256(a, sign), _mm256_xor_si256(b, sign)));
}

/* The least and the greatest of v over the lanes of `in`, in every lane of
 * the 8 a node's children are tested in. */
static AVX2_FN ALWAYS_INLINE __m256 pk_vmin(__m256 v, __m256 in)
{
    v = _mm256_blendv_ps(_mm256_set1_ps(INFINITY), v, in);
    v = _mm256_min_ps(v, _mm256_permute2f128_ps(v, v, 1));
    v = _mm256_min_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
    return _mm256_min_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
}

static AVX2_FN ALWAYS_INLINE __m256 pk_vmax(__m256 v, __m256 in)
{
    v = _mm256_blendv_ps(_mm256_set1_ps(-INFINITY), v, in);
    v = _mm256_max_ps(v, _mm256_permute2f128_ps(v, v, 1));
    v = _mm256_max_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
    return _mm256_max_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
}
#define pkv_hmin pk_vmin
#define pkv_hmax pk_vmax

/* Woop's edge tests (traverse8.h's): lanes inside, lanes on an edge. */
#define pkv_edges_inside(U, V, W) ((unsigned)edges_inside8((U), (V), (W)))
#define pkv_edges_zero(U, V, W) ((unsigned)edges_zero8((U), (V), (W)))

/* One lane out of a vector, and a vector with lane i replaced. */
static AVX2_FN ALWAYS_INLINE float pkv_lane(__m256 v, int i)
{
    _Alignas(32) float f[8];
    _mm256_store_ps(f, v);
    return f[i];
}

static AVX2_FN ALWAYS_INLINE uint32_t pkvi_lane(__m256i v, int i)
{
    _Alignas(32) uint32_t f[8];
    _mm256_store_si256((__m256i *)f, v);
    return f[i];
}

static AVX2_FN ALWAYS_INLINE __m256 pkv_put(__m256 v, int i, float x)
{
    _Alignas(32) float f[8];
    _mm256_store_ps(f, v);
    f[i] = x;
    return _mm256_load_ps(f);
}

static AVX2_FN ALWAYS_INLINE __m256i pkvi_put(__m256i v, int i, uint32_t x)
{
    _Alignas(32) uint32_t f[8];
    _mm256_store_si256((__m256i *)f, v);
    f[i] = x;
    return _mm256_load_si256((const __m256i *)f);
}
#define pkvi_store(p, v) _mm256_store_si256((__m256i *)(void *)(p), (v))

#endif

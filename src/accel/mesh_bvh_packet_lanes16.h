/* mesh_bvh_packet_lanes16.h - the 16-lane layer of the packet traversal
 * (private to src/accel): a packet of 16 rays in the lanes of an AVX-512
 * vector, lane masks in mask registers, compiled for AVX-512F + VL by
 * mesh_bvh_packet16_avx512.c. The same names as mesh_bvh_packet_lanes8.h,
 * over which mesh_bvh_packet_kernel.h writes the traversal once. */
#ifndef PRISM_MESH_BVH_PACKET_LANES_H
#define PRISM_MESH_BVH_PACKET_LANES_H

#include "mesh_bvh_packet.h"
#include "mesh_bvh_traverse8.h"

#define AVX512_FN __attribute__((target("avx2,fma,avx512f,avx512vl")))
#define PK_LANES 16
#define PK_FN AVX512_FN
typedef mesh_ray16 pk_rays;
typedef __m512 pkvf;
typedef __m512i pkvi;
typedef __mmask16 pkvm;

/* An any-hit leaf at most this many rays reach is tested ray by ray (the
 * single-ray leaf test, 8 triangles a pass) instead of one triangle at a
 * time across 16 lanes: shadow sets 1.6-2.9% faster at 1; at 2 even, at 4
 * slower; for closest hits slower even at 1. */
#ifndef PK_LEAF_SWITCH
#define PK_LEAF_SWITCH 1
#endif
/* Any-hit records regrouped by origin (pk_occluded_records): windows of
 * PK_SORT_WINDOW records after a probe of PK_SORT_PROBE that took more than
 * PK_SORT_NODES node visits a packet. */
#ifndef PK_SORT_WINDOW
#define PK_SORT_WINDOW 8192
#endif
#ifndef PK_SORT_PROBE
#define PK_SORT_PROBE 1024
#endif
#ifndef PK_SORT_NODES
#define PK_SORT_NODES 10.5
#endif
/* The rarely taken paths (a lane finished ray by ray, the edge fallback in
 * double): calls, kept out of the traversal's registers. */
#define PK_COLD_INLINE

#define pkv_add _mm512_add_ps
#define pkv_sub _mm512_sub_ps
#define pkv_mul _mm512_mul_ps
#define pkv_div _mm512_div_ps
#define pkv_min _mm512_min_ps
#define pkv_max _mm512_max_ps
#define pkv_fmadd _mm512_fmadd_ps
#define pkv_fmsub _mm512_fmsub_ps
#define pkv_set1 _mm512_set1_ps
#define pkv_load _mm512_load_ps
#define pkv_store _mm512_store_ps
#define pkv_zero _mm512_setzero_ps
#define pkv_seti _mm512_set1_epi32
#define pkv_bcast(p) _mm512_set1_ps(*(p))

#define pkv_cmp(a, b, op) _mm512_cmp_ps_mask((a), (b), (op))
#define pkv_cmp_in(m, a, b, op) _mm512_mask_cmp_ps_mask((m), (a), (b), (op))
#define pkm_and(a, b) ((__mmask16)((a) & (b)))
#define pkm_or(a, b) ((__mmask16)((a) | (b)))
#define pkm_andnot(a, b) ((__mmask16)(~(a) & (b)))
#define pkm_bits(m) ((unsigned)(m))
#define pkm_of(bits) ((__mmask16)(bits))
#define pkm_start(bits) ((__mmask16)(bits))
#define pkv_select(m, a, b) _mm512_mask_mov_ps((a), (m), (b))
#define pkvi_select(m, a, b) _mm512_mask_mov_epi32((a), (m), (b))

static AVX512_FN ALWAYS_INLINE __m512 pkv_abs(__m512 v)
{
    return _mm512_castsi512_ps(_mm512_and_epi32(_mm512_castps_si512(v), _mm512_set1_epi32(0x7fffffff)));
}

static AVX512_FN ALWAYS_INLINE __m512 pkv_signbit(__m512 v)
{
    return _mm512_castsi512_ps(_mm512_and_epi32(_mm512_castps_si512(v), _mm512_set1_epi32((int)0x80000000u)));
}

static AVX512_FN ALWAYS_INLINE __m512 pkv_xor(__m512 a, __m512 b)
{
    return _mm512_castsi512_ps(_mm512_xor_epi32(_mm512_castps_si512(a), _mm512_castps_si512(b)));
}

static AVX512_FN ALWAYS_INLINE unsigned pkv_signs(__m512 v)
{
    return (unsigned)_mm512_cmplt_epi32_mask(_mm512_castps_si512(v), _mm512_setzero_si512());
}

#define pkvi_gtu(a, b) _mm512_cmpgt_epu32_mask((a), (b))

/* The least and the greatest of v over the lanes of `in`, broadcast to the
 * 8 lanes a node's children are tested in. */
static AVX512_FN ALWAYS_INLINE __m256 pkv_hmin(__m512 v, __mmask16 in)
{
    return _mm256_set1_ps(_mm512_mask_reduce_min_ps(in, v));
}

static AVX512_FN ALWAYS_INLINE __m256 pkv_hmax(__m512 v, __mmask16 in)
{
    return _mm256_set1_ps(_mm512_mask_reduce_max_ps(in, v));
}

/* edges_inside8 / edges_zero8 on 16 lanes. */
static AVX512_FN ALWAYS_INLINE unsigned pkv_edges_inside(__m512 U, __m512 V, __m512 W)
{
    const __m512 zero = _mm512_setzero_ps();
    __mmask16 pos = _mm512_mask_cmp_ps_mask(_mm512_mask_cmp_ps_mask(_mm512_cmp_ps_mask(U, zero, _CMP_GE_OQ), V, zero,
                                                                    _CMP_GE_OQ),
                                            W, zero, _CMP_GE_OQ);
    __mmask16 neg = _mm512_mask_cmp_ps_mask(_mm512_mask_cmp_ps_mask(_mm512_cmp_ps_mask(U, zero, _CMP_LE_OQ), V, zero,
                                                                    _CMP_LE_OQ),
                                            W, zero, _CMP_LE_OQ);
    return (unsigned)(pos | neg);
}

static AVX512_FN ALWAYS_INLINE unsigned pkv_edges_zero(__m512 U, __m512 V, __m512 W)
{
    const __m512 zero = _mm512_setzero_ps();
    return (unsigned)(_mm512_cmp_ps_mask(U, zero, _CMP_EQ_OQ) | _mm512_cmp_ps_mask(V, zero, _CMP_EQ_OQ) |
                      _mm512_cmp_ps_mask(W, zero, _CMP_EQ_OQ));
}

static AVX512_FN ALWAYS_INLINE float pkv_lane(__m512 v, int i)
{
    return _mm512_cvtss_f32(_mm512_permutexvar_ps(_mm512_set1_epi32(i), v));
}

static AVX512_FN ALWAYS_INLINE uint32_t pkvi_lane(__m512i v, int i)
{
    return (uint32_t)_mm_cvtsi128_si32(_mm512_castsi512_si128(_mm512_permutexvar_epi32(_mm512_set1_epi32(i), v)));
}

static AVX512_FN ALWAYS_INLINE __m512 pkv_put(__m512 v, int i, float x)
{
    return _mm512_mask_mov_ps(v, (__mmask16)(1u << i), _mm512_set1_ps(x));
}

static AVX512_FN ALWAYS_INLINE __m512i pkvi_put(__m512i v, int i, uint32_t x)
{
    return _mm512_mask_mov_epi32(v, (__mmask16)(1u << i), _mm512_set1_epi32((int)x));
}
#define pkvi_store(p, v) _mm512_store_si512((void *)(p), (v))

#endif

/* vec_lanes.h - three-vectors of four AVX2 lanes for the Whitted waves'
 * lane code (whitted_lanes.c, whitted_shadows.c, course_lanes.c) and the
 * mesh hits' lanes (mesh_lanes.h): each helper is the
 * scalar vec3 / offset-frame operation with the same operations in the
 * same order per lane (no FMA: -ffp-contract=off, and target("avx2")
 * enables none), so a lane's result has the scalar bits. Private to
 * src/render; include only where __x86_64__ and __GNUC__ hold, and call
 * only where the CPU has AVX2 (packet_kernels_use_avx2). */
#ifndef PRISM_VEC_LANES_H
#define PRISM_VEC_LANES_H

#include <float.h>
#include <immintrin.h>
#include <math.h>

#include "../math/vec3.h"

#define LANE __attribute__((target("avx2"), always_inline)) static inline

typedef __m256d d4;
typedef struct {
    d4 x, y, z;
} v4;

LANE d4 add(d4 a, d4 b) { return _mm256_add_pd(a, b); }
LANE d4 sub(d4 a, d4 b) { return _mm256_sub_pd(a, b); }
LANE d4 mul(d4 a, d4 b) { return _mm256_mul_pd(a, b); }
LANE d4 splat(double v) { return _mm256_set1_pd(v); }
LANE d4 sel(d4 m, d4 yes, d4 no) { return _mm256_blendv_pd(no, yes, m); }
LANE d4 neg(d4 a) { return _mm256_xor_pd(a, _mm256_set1_pd(-0.0)); }
LANE d4 dabs(d4 a) { return _mm256_andnot_pd(_mm256_set1_pd(-0.0), a); }
LANE d4 lt(d4 a, d4 b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
LANE d4 gt(d4 a, d4 b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
LANE v4 v4add(v4 a, v4 b) { return (v4){add(a.x, b.x), add(a.y, b.y), add(a.z, b.z)}; }
LANE v4 v4sub(v4 a, v4 b) { return (v4){sub(a.x, b.x), sub(a.y, b.y), sub(a.z, b.z)}; }
LANE v4 v4mul(v4 a, v4 b) { return (v4){mul(a.x, b.x), mul(a.y, b.y), mul(a.z, b.z)}; }
LANE v4 v4scale(v4 a, d4 k) { return (v4){mul(a.x, k), mul(a.y, k), mul(a.z, k)}; }
LANE v4 v4neg(v4 a) { return (v4){neg(a.x), neg(a.y), neg(a.z)}; }
LANE v4 v4abs(v4 a) { return (v4){dabs(a.x), dabs(a.y), dabs(a.z)}; }
LANE v4 v4sel(d4 m, v4 yes, v4 no) { return (v4){sel(m, yes.x, no.x), sel(m, yes.y, no.y), sel(m, yes.z, no.z)}; }
LANE v4 v4splat(vec3 v) { return (v4){splat(v.x), splat(v.y), splat(v.z)}; }
/* v3_dot's order */
LANE d4 dot(v4 a, v4 b) { return add(add(mul(a.x, b.x), mul(a.y, b.y)), mul(a.z, b.z)); }
/* v3_cross's order */
LANE v4 v4cross(v4 a, v4 b)
{
    return (v4){sub(mul(a.y, b.z), mul(a.z, b.y)), sub(mul(a.z, b.x), mul(a.x, b.z)), sub(mul(a.x, b.y), mul(a.y, b.x))};
}

/* offset_frame_origin's one-ulp step away from the surface: next_up(v)
 * where o > 0, next_down(v) = -next_up(-v) where o < 0, v where o is 0 or
 * NaN. By the bit pattern, as float_err.h's next_up: one step out (+1)
 * where v has o's sign, one in (-1) where not, a zero v first given o's
 * sign (so that it steps to o's smallest subnormal); where the step gives
 * no number (an infinity stepping out, a NaN) v stays. */
LANE d4 step_away4(d4 v, d4 o)
{
    const d4 zero = _mm256_setzero_pd();
    d4 b = sel(_mm256_cmp_pd(v, zero, _CMP_EQ_OQ), _mm256_and_pd(o, splat(-0.0)), v);
    /* -1 where b's and o's signs differ, else 0; with its low bit set: the step */
    __m256i in = _mm256_cmpgt_epi64(_mm256_setzero_si256(), _mm256_castpd_si256(_mm256_xor_pd(b, o)));
    d4 r = _mm256_castsi256_pd(
        _mm256_add_epi64(_mm256_castpd_si256(b), _mm256_or_si256(in, _mm256_set1_epi64x(1))));
    return sel(_mm256_and_pd(_mm256_cmp_pd(o, zero, _CMP_NEQ_OQ), _mm256_cmp_pd(r, v, _CMP_ORD_Q)), r, v);
}
/* offset_frame_make(p, p_err, ng)'s push, step for step: ng scaled to twice
 * the error bound's reach along it. */
LANE v4 frame_offset4(v4 p_err, v4 ng)
{
    d4 len = _mm256_sqrt_pd(dot(ng, ng));
    len = sel(gt(len, splat(DBL_MIN)), len, splat(DBL_MIN));
    d4 d = _mm256_div_pd(dot(v4abs(ng), p_err), len);
    d = mul(d, splat(2.0));
    return v4scale(ng, _mm256_div_pd(d, len));
}
/* offset_frame_origin's sum p + push, each component one ulp further out
 * along the push. */
LANE v4 push_away4(v4 p, v4 push)
{
    v4 po = v4add(p, push);
    return (v4){step_away4(po.x, push.x), step_away4(po.y, push.y), step_away4(po.z, push.z)};
}

#endif

/* shape_lanes.h - the unit shapes' hit tests for several rays at once, one
 * ray a SIMD lane (double precision), for the renderer's packets. Each is
 * the single-ray test of sphere.c / square.c / plane.c with the same
 * operations in the same order, so a lane's t is that test's t bit for bit;
 * only t is computed (the caller finishes the winning hit with the single
 * test). A miss is INFINITY; t_max is not applied (hits are in (0, inf)).
 *
 * Include with LANES_AVX512 defined for 8 lanes of AVX-512, LANES_AVX2 for
 * 4 lanes of AVX2 (their functions carry the target attribute, LANES_TARGET
 * for the kernels' entry points; chosen at run time by the caller), neither
 * for 2 lanes of SSE2. vd_const reads a lane_const (math/lane_const.h). */
#ifndef PRISM_SHAPE_LANES_H
#define PRISM_SHAPE_LANES_H

#include <math.h>

#include "../math/float_err.h"

#if defined(LANES_AVX512)
#include <immintrin.h>
#define LANES_W 8
#define LANES_TARGET __attribute__((target("avx512f,avx512dq")))
#define LANES_FN static inline __attribute__((always_inline, target("avx512f,avx512dq")))
typedef __m512d vd;
/* Masks stay vectors (all ones or zero a lane) so that the bodies are the
 * AVX2 ones; written as GCC's vector operations (not intrinsics), a compare
 * and the ands, ors and selects of its result are left to the compiler,
 * which keeps them in mask registers where it can (a compare under an
 * and: a masked compare; a blend: two masked xors). The ordered compares'
 * signalling forms give the same bits as _CMP_*_OQ. */
#define VD_BITS(x) ((__m512i)(x))
#define vd_set1 _mm512_set1_pd
#define vd_zero _mm512_setzero_pd
#define vd_load _mm512_loadu_pd /* (the lane arrays are 32-byte aligned only) */
#define vd_store _mm512_storeu_pd
#define vd_const(c) _mm512_set1_pd((c).v[0]) /* a broadcast operand: lane_const has 4 */
#define vd_add _mm512_add_pd
#define vd_sub _mm512_sub_pd
#define vd_mul _mm512_mul_pd
#define vd_div _mm512_div_pd
#define vd_sqrt _mm512_sqrt_pd
#define vd_max _mm512_max_pd
#define vd_min _mm512_min_pd
#define vd_and(a, b) ((__m512d)(VD_BITS(a) & VD_BITS(b)))
#define vd_or(a, b) ((__m512d)(VD_BITS(a) | VD_BITS(b)))
#define vd_andnot(a, b) ((__m512d)(~VD_BITS(a) & VD_BITS(b))) /* ~a & b */
#define vd_xor(a, b) ((__m512d)(VD_BITS(a) ^ VD_BITS(b)))
#define vd_lt(a, b) ((__m512d)((a) < (b)))
#define vd_le(a, b) ((__m512d)((a) <= (b)))
#define vd_gt(a, b) ((__m512d)((a) > (b)))
#define vd_ge(a, b) ((__m512d)((a) >= (b)))
#define vd_eq(a, b) ((__m512d)((a) == (b)))
#define vd_neq(a, b) ((__m512d)((a) != (b)))
#define vd_blend(m, a, b) ((__m512d)(VD_BITS(a) ^ ((VD_BITS(a) ^ VD_BITS(b)) & VD_BITS(m)))) /* m ? b : a */
#define vd_mask(m) ((int)_mm512_movepi64_mask(VD_BITS(m)))
#elif defined(LANES_AVX2)
#include <immintrin.h>
#define LANES_W 4
#define LANES_TARGET __attribute__((target("avx2")))
#define LANES_FN static inline __attribute__((always_inline, target("avx2")))
typedef __m256d vd;
#define vd_set1 _mm256_set1_pd
#define vd_zero _mm256_setzero_pd
#define vd_load _mm256_load_pd
#define vd_store _mm256_store_pd
#define vd_const(c) _mm256_load_pd((c).v)
#define vd_add _mm256_add_pd
#define vd_sub _mm256_sub_pd
#define vd_mul _mm256_mul_pd
#define vd_div _mm256_div_pd
#define vd_sqrt _mm256_sqrt_pd
#define vd_max _mm256_max_pd
#define vd_min _mm256_min_pd
#define vd_and _mm256_and_pd
#define vd_or _mm256_or_pd
#define vd_andnot _mm256_andnot_pd /* ~a & b */
#define vd_xor _mm256_xor_pd
#define vd_lt(a, b) _mm256_cmp_pd(a, b, _CMP_LT_OQ)
#define vd_le(a, b) _mm256_cmp_pd(a, b, _CMP_LE_OQ)
#define vd_gt(a, b) _mm256_cmp_pd(a, b, _CMP_GT_OQ)
#define vd_ge(a, b) _mm256_cmp_pd(a, b, _CMP_GE_OQ)
#define vd_eq(a, b) _mm256_cmp_pd(a, b, _CMP_EQ_OQ)
#define vd_neq(a, b) _mm256_cmp_pd(a, b, _CMP_NEQ_UQ)
#define vd_blend(m, a, b) _mm256_blendv_pd(a, b, m) /* m ? b : a */
#define vd_mask _mm256_movemask_pd
#else
#include <emmintrin.h>
#define LANES_W 2
#define LANES_TARGET
#define LANES_FN static inline __attribute__((always_inline))
typedef __m128d vd;
#define vd_set1 _mm_set1_pd
#define vd_zero _mm_setzero_pd
#define vd_load _mm_load_pd
#define vd_store _mm_store_pd
#define vd_const(c) _mm_load_pd((c).v)
#define vd_add _mm_add_pd
#define vd_sub _mm_sub_pd
#define vd_mul _mm_mul_pd
#define vd_div _mm_div_pd
#define vd_sqrt _mm_sqrt_pd
#define vd_max _mm_max_pd
#define vd_min _mm_min_pd
#define vd_and _mm_and_pd
#define vd_or _mm_or_pd
#define vd_andnot _mm_andnot_pd
#define vd_xor _mm_xor_pd
#define vd_lt _mm_cmplt_pd
#define vd_le _mm_cmple_pd
#define vd_gt _mm_cmpgt_pd
#define vd_ge _mm_cmpge_pd
#define vd_eq _mm_cmpeq_pd
#define vd_neq _mm_cmpneq_pd
#define vd_blend(m, a, b) _mm_or_pd(_mm_and_pd(m, b), _mm_andnot_pd(m, a))
#define vd_mask _mm_movemask_pd
#endif

/* A ray in lanes: origin and direction (object space). */
typedef struct {
    vd ox, oy, oz, dx, dy, dz;
} ray_lanes;

LANES_FN vd vd_abs(vd x) { return vd_andnot(vd_set1(-0.0), x); }
LANES_FN vd vd_neg(vd x) { return vd_xor(vd_set1(-0.0), x); }
/* |x| < inf for every component: isfinite, false for NaN. */
LANES_FN vd vd_finite3(vd x, vd y, vd z)
{
    const vd inf = vd_set1(INFINITY);
    return vd_and(vd_and(vd_lt(vd_abs(x), inf), vd_lt(vd_abs(y), inf)), vd_lt(vd_abs(z), inf));
}
/* a.x b.x + a.y b.y + a.z b.z, in v3_dot's order */
LANES_FN vd vd_dot(vd ax, vd ay, vd az, vd bx, vd by, vd bz)
{
    return vd_add(vd_add(vd_mul(ax, bx), vd_mul(ay, by)), vd_mul(az, bz));
}

/* sphere_intersect_geometry's t (sphere.c), and its hit point (reprojected
 * onto the sphere: also the normal) in p[0..2] unless p is NULL (t alone:
 * the point's length is still checked, as its square: sqrt(x) > 0 exactly
 * where x > 0). */
LANES_FN vd sphere_t_lanes(const ray_lanes *r, vd p[3])
{
    vd a = vd_dot(r->dx, r->dy, r->dz, r->dx, r->dy, r->dz);
    vd ok = vd_and(vd_and(vd_gt(a, vd_zero()), vd_lt(a, vd_set1(INFINITY))), vd_finite3(r->ox, r->oy, r->oz));
    vd b = vd_dot(r->ox, r->oy, r->oz, r->dx, r->dy, r->dz);
    vd c = vd_sub(vd_dot(r->ox, r->oy, r->oz, r->ox, r->oy, r->oz), vd_set1(1));
    vd s = vd_div(vd_neg(b), a);
    vd vx = vd_add(r->ox, vd_mul(r->dx, s)), vy = vd_add(r->oy, vd_mul(r->dy, s)), vz = vd_add(r->oz, vd_mul(r->dz, s));
    vd len_v = vd_sqrt(vd_dot(vx, vy, vz, vx, vy, vz));
    vd one = vd_set1(1);
    vd disc = vd_mul(vd_mul(a, vd_sub(one, len_v)), vd_add(one, len_v));
    ok = vd_and(ok, vd_ge(disc, vd_zero()));
    vd root = vd_sqrt(disc);
    vd sign = vd_set1(-0.0);
    vd q = vd_neg(vd_add(b, vd_or(vd_andnot(sign, root), vd_and(sign, b)))); /* -(b + copysign(root, b)) */
    ok = vd_andnot(vd_eq(q, vd_zero()), ok);
    vd t0 = vd_div(q, a), t1 = vd_div(c, q);
    vd swap = vd_gt(t0, t1);
    vd lo = vd_blend(swap, t0, t1), hi = vd_blend(swap, t1, t0);
    vd t = vd_blend(vd_gt(lo, vd_zero()), hi, lo); /* !(t > 0): the far root */
    ok = vd_and(ok, vd_gt(t, vd_zero()));
    vd px = vd_add(r->ox, vd_mul(r->dx, t)), py = vd_add(r->oy, vd_mul(r->dy, t)), pz = vd_add(r->oz, vd_mul(r->dz, t));
    vd len2_p = vd_dot(px, py, pz, px, py, pz);
    if (!p)
        return vd_blend(vd_and(ok, vd_gt(len2_p, vd_zero())), vd_set1(INFINITY), t);
    vd len_p = vd_sqrt(len2_p);
    ok = vd_and(ok, vd_gt(len_p, vd_zero()));
    vd inv = vd_div(one, len_p);
    p[0] = vd_mul(px, inv), p[1] = vd_mul(py, inv), p[2] = vd_mul(pz, inv);
    return vd_blend(ok, vd_set1(INFINITY), t);
}

/* sphere_chord (shape.h) in lanes: from p on the unit sphere along d, -2 p.d / d.d. */
LANES_FN vd sphere_chord_lanes(vd px, vd py, vd pz, vd dx, vd dy, vd dz)
{
    return vd_div(vd_mul(vd_set1(-2), vd_dot(px, py, pz, dx, dy, dz)), vd_dot(dx, dy, dz, dx, dy, dz));
}

/* The plane z = 0 crossed at t > 0 (square.c, plane.c): t, its point's x
 * and y, and whether the test gets that far. */
LANES_FN vd plane_t_lanes(const ray_lanes *r, vd *px, vd *py)
{
    vd ok = vd_and(vd_neq(r->dz, vd_zero()), vd_and(vd_finite3(r->ox, r->oy, r->oz), vd_finite3(r->dx, r->dy, r->dz)));
    vd t = vd_div(vd_neg(r->oz), r->dz);
    ok = vd_and(ok, vd_gt(t, vd_zero()));
    *px = vd_add(r->ox, vd_mul(r->dx, t));
    *py = vd_add(r->oy, vd_mul(r->dy, t));
    return vd_blend(ok, vd_set1(INFINITY), t);
}

/* square_intersect's t (square.c), and its hit point's x, y with their
 * error bounds in p[0..3] unless p is NULL. */
LANES_FN vd square_t_lanes(const ray_lanes *r, vd p[4])
{
    vd px, py, t = plane_t_lanes(r, &px, &py);
    vd half = vd_set1(0.5);
    vd in = vd_and(vd_le(vd_abs(px), half), vd_le(vd_abs(py), half));
    if (!p)
        return vd_blend(in, vd_set1(INFINITY), t);
    /* err_ray_point(o, d, t) + |d t| gamma(1), per axis */
    const vd g1 = vd_set1(gamma_n(1)), g2 = vd_set1(gamma_n(2));
    vd tdx = vd_abs(vd_mul(r->dx, t)), tdy = vd_abs(vd_mul(r->dy, t));
    p[0] = px, p[1] = py;
    p[2] = vd_add(vd_mul(vd_add(vd_abs(r->ox), tdx), g2), vd_mul(tdx, g1));
    p[3] = vd_add(vd_mul(vd_add(vd_abs(r->oy), tdy), g2), vd_mul(tdy, g1));
    return vd_blend(in, vd_set1(INFINITY), t);
}

/* plane_intersect's t (plane.c). */
LANES_FN vd infinite_plane_t_lanes(const ray_lanes *r)
{
    vd px, py, t = plane_t_lanes(r, &px, &py);
    const vd inf = vd_set1(INFINITY);
    vd fin = vd_and(vd_lt(vd_abs(px), inf), vd_lt(vd_abs(py), inf));
    return vd_blend(fin, inf, t);
}

#endif

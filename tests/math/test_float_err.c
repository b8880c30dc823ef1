/* test_float_err.c - error bounds and ray-origin offsetting
 * (src/math/float_err.h, float_err.c): gamma, err_ray_point against an
 * extended-precision reference, offset_ray_origin's side and distance, and
 * offset_frame_origin's agreement with it. */
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "math/float_err.h"
#include "math/math_test_rng.h"

static vec3 rng_vec(uint64_t *s, double scale)
{
    return v3(rng_range(s, -scale, scale), rng_range(s, -scale, scale), rng_range(s, -scale, scale));
}

static void test_gamma_bounds_n_half_ulps_and_grows(void **state)
{
    (void)state;
    /* gamma(n) = n u / (1 - n u) with u = 2^-53: just above n u. */
    for (int n = 1; n < 20; n++) {
        double u = DBL_EPSILON / 2;
        assert_true(gamma_n(n) > n * u);
        assert_true(gamma_n(n) < n * u * (1 + 1e-14));
        assert_true(gamma_n(n + 1) > gamma_n(n));
    }
    assert_true(gamma_nf(3) > 3 * (FLT_EPSILON / 2));
}

static void test_err_ray_point_bounds_the_rounding_of_o_plus_t_d(void **state)
{
    (void)state;
    /* Reference in long double (at least as wide as double); the bound must
     * cover |fl(o + t d) - (o + t d)| per component. */
    uint64_t s = 1;
    for (int i = 0; i < 20000; i++) {
        double scale = pow(10, rng_range(&s, -6, 6));
        vec3 o = rng_vec(&s, scale), d = rng_vec(&s, pow(10, rng_range(&s, -6, 6)));
        double t = pow(10, rng_range(&s, -6, 6));
        vec3 p = v3_madd(o, d, t), e = err_ray_point(o, d, t);
        long double ex = (long double)o.x + (long double)d.x * t;
        long double ey = (long double)o.y + (long double)d.y * t;
        long double ez = (long double)o.z + (long double)d.z * t;
        assert_true(fabsl(p.x - ex) <= e.x);
        assert_true(fabsl(p.y - ey) <= e.y);
        assert_true(fabsl(p.z - ez) <= e.z);
    }
}

/* Signed distance of po from p along the unit normal. */
static double along(vec3 po, vec3 p, vec3 n) { return v3_dot(v3_sub(po, p), n) / v3_length(n); }

static void test_offset_ray_origin_moves_to_side_of_w_by_projected_error(void **state)
{
    (void)state;
    /* For unit normals: the origin lands on w's side of the tangent plane,
     * at least the error box's extent along n away, dot(|n|, p_err). */
    uint64_t s = 2;
    for (int i = 0; i < 20000; i++) {
        double scale = pow(10, rng_range(&s, -4, 6));
        vec3 p = rng_vec(&s, scale);
        vec3 err = v3_scale(v3_abs(rng_vec(&s, 1)), scale * 1e-15);
        vec3 n = v3_normalize(rng_vec(&s, 1));
        vec3 w = rng_vec(&s, 1);
        if (v3_dot(w, n) == 0)
            continue;
        vec3 po = offset_ray_origin(p, err, n, w);
        double dist = along(po, p, n);
        double need = v3_dot(v3_abs(n), err);
        if (v3_dot(w, n) > 0)
            assert_true(dist >= need);
        else
            assert_true(-dist >= need);
        /* Every corner of the error box is behind the new origin. */
        for (int c = 0; c < 8; c++) {
            vec3 corner = v3(p.x + ((c & 1) ? err.x : -err.x), p.y + ((c & 2) ? err.y : -err.y),
                             p.z + ((c & 4) ? err.z : -err.z));
            double side = v3_dot(v3_sub(po, corner), n);
            assert_true(v3_dot(w, n) > 0 ? side > 0 : side < 0);
        }
    }
}

static void test_offset_ray_origin_zero_error_leaves_point(void **state)
{
    (void)state;
    /* No error along n (a face coordinate set exactly): nothing to escape,
     * the point is returned as is, not nudged by an ulp. */
    vec3 p = v3(0.5, 0.25, -0.125);
    vec3 po = offset_ray_origin(p, v3(0, 1e-16, 1e-16), v3(1, 0, 0), v3(1, 1, 0));
    assert_true(po.x == p.x && po.y == p.y && po.z == p.z);
}

static void test_offset_ray_origin_non_unit_normal_gives_same_distance(void **state)
{
    (void)state;
    /* float_err.h: n may have any length. The distance moved along the unit
     * normal must then not depend on |n|: compare |n| = 1e-3, 1, 1e3. */
    uint64_t s = 3;
    for (int i = 0; i < 1000; i++) {
        vec3 p = rng_vec(&s, 10);
        vec3 err = v3_scale(v3_abs(rng_vec(&s, 1)), 1e-14);
        vec3 n = v3_normalize(rng_vec(&s, 1));
        vec3 w = rng_vec(&s, 1);
        double need = v3_dot(v3_abs(n), err);
        const double lens[3] = {1e-3, 1, 1e3};
        for (int k = 0; k < 3; k++) {
            vec3 nk = v3_scale(n, lens[k]);
            vec3 po = offset_ray_origin(p, err, nk, w);
            double dist = fabs(along(po, p, nk));
            assert_true(dist >= need);
            assert_true(dist <= 8 * need + 8 * DBL_EPSILON * 10);
        }
    }
}

static bool same_bits(vec3 a, vec3 b) { return !memcmp(&a, &b, sizeof a); }

/* One frame's origins against offset_ray_origin, bit for bit, for n, -n
 * and other normals, and for w on both sides and in the plane. */
static void check_frame(vec3 p, vec3 err, vec3 n, vec3 w)
{
    offset_frame f = offset_frame_make(p, err, n);
    /* the frame's normal, its negation, and normals that are neither: one
     * or two of the signs flipped, the coordinates turned */
    const vec3 normals[5] = {n, v3_neg(n), v3(-n.x, n.y, n.z), v3(n.x, -n.y, -n.z), v3(n.y, n.z, n.x)};
    const vec3 dirs[3] = {w, v3_neg(w), v3_cross(n, w)};
    for (int i = 0; i < 5; i++)
        for (int j = 0; j < 3; j++)
            assert_true(same_bits(offset_frame_origin(&f, normals[i], dirs[j]),
                                  offset_ray_origin(p, err, normals[i], dirs[j])));
}

static void test_offset_frame_origin_is_offset_ray_origin_bit_for_bit(void **state)
{
    (void)state;
    uint64_t s = 11;
    for (int i = 0; i < 200000; i++) {
        /* Points near and far, errors from none to large, normals of any
         * length; some coordinates exactly zero (either sign), where the
         * rounding steps start from zero. */
        double scale = ldexp(1, (int)(rng_next(&s) % 80) - 40);
        vec3 p = rng_vec(&s, scale), n = rng_vec(&s, ldexp(1, (int)(rng_next(&s) % 20) - 10));
        vec3 err = v3_scale(v3_abs(rng_vec(&s, 1)), scale * ldexp(1, -(int)(rng_next(&s) % 60)));
        vec3 w = rng_vec(&s, 1);
        uint64_t zeros = rng_next(&s);
        double *pc = &p.x, *nc = &n.x, *ec = &err.x;
        for (int k = 0; k < 3; k++) {
            if ((zeros >> k & 7) == 0)
                pc[k] = (zeros >> (8 + k)) & 1 ? -0.0 : 0.0;
            if ((zeros >> (16 + k) & 7) == 0)
                nc[k] = (zeros >> (24 + k)) & 1 ? -0.0 : 0.0;
            if ((zeros >> (32 + k) & 7) == 0)
                ec[k] = 0;
        }
        check_frame(p, err, n, w);
    }
    /* Edges: a zero normal, a zero error, infinite and NaN coordinates. */
    check_frame(v3(1, 2, 3), v3(1e-16, 1e-16, 1e-16), v3(0, 0, 0), v3(0, 1, 0));
    check_frame(v3(-0.0, 0, 1), v3(0, 0, 0), v3(0, 0, 1), v3(0, 1, 1));
    check_frame(v3(INFINITY, 1, -INFINITY), v3(1, 1, 1), v3(1, 1, 1), v3(1, -1, 0));
    check_frame(v3(DBL_MAX, -DBL_MAX, DBL_TRUE_MIN), v3(1e300, 1e300, 1e-300), v3(1, -1, 1), v3(1, 0, 0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gamma_bounds_n_half_ulps_and_grows),
        cmocka_unit_test(test_err_ray_point_bounds_the_rounding_of_o_plus_t_d),
        cmocka_unit_test(test_offset_ray_origin_moves_to_side_of_w_by_projected_error),
        cmocka_unit_test(test_offset_ray_origin_zero_error_leaves_point),
        cmocka_unit_test(test_offset_ray_origin_non_unit_normal_gives_same_distance),
        cmocka_unit_test(test_offset_frame_origin_is_offset_ray_origin_bit_for_bit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

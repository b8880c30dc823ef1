/* test_aabb.c - the slab test aabb_intersect (src/geometry/box.c): exact
 * intervals, the lecture's special cases (parallel rays, origins on slab
 * planes, 0*inf, boxes behind, NaN) and the exit widening. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

/* Widened exit of aabb_intersect: exact * (1 + 2 gamma(3)), itself rounded. */
static double widened(double t) { return t * (1 + 2 * gamma_n(3)); }

static const aabb unit01 = {{0, 0, 0}, {1, 1, 1}};

static void test_aabb_axis_ray_hits_with_exact_entry(void **state)
{
    (void)state;
    /* o.x = -5, d = +x: x in [0,1] for t in [5,6]; y, z parallel and inside.
     * All operands are small integers, so 5 and 6 come out exactly. */
    ray r = ray_make(v3(-5, 0.5, 0.5), v3(1, 0, 0));
    double t0 = -1, t1 = -1;
    assert_true(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
    assert_true(t0 == 5);
    assert_true(t1 == widened(6));
}

static void test_aabb_oblique_ray_interval_is_slab_intersection(void **state)
{
    (void)state;
    /* Box [0,4]^3, o = (-1,-1,-1), d = (1,2,4): x in [1,5], y in [0.5,2.5],
     * z in [0.25,1.25]; the intersection is [1, 1.25] (dyadic, exact). */
    aabb b = {v3(0, 0, 0), v3(4, 4, 4)};
    ray r = ray_make(v3(-1, -1, -1), v3(1, 2, 4));
    double t0, t1;
    assert_true(aabb_intersect(&b, &r, 0, INFINITY, &t0, &t1));
    assert_true(t0 == 1);
    assert_true(t1 == widened(1.25));
}

static void test_aabb_oblique_ray_between_slabs_misses(void **state)
{
    (void)state;
    /* Box [0,2]^3, o = (-1,-1,-1), d = (1,2,4): x in [1,3], z in [0.25,0.75]:
     * disjoint, the ray passes below the box's -x face. */
    aabb b = {v3(0, 0, 0), v3(2, 2, 2)};
    ray r = ray_make(v3(-1, -1, -1), v3(1, 2, 4));
    double t0 = -7, t1 = -7;
    assert_false(aabb_intersect(&b, &r, 0, INFINITY, &t0, &t1));
    assert_true(t0 == -7 && t1 == -7); /* untouched on a miss */
}

static void test_aabb_parallel_ray_inside_slab_hits(void **state)
{
    (void)state;
    /* dir.y = +0 and -0: 1/d = +-inf, but the origin's y = 0.25 is inside [0,1]. */
    double zeros[2] = {0.0, -0.0};
    for (int i = 0; i < 2; i++) {
        ray r = ray_make(v3(-2, 0.25, 0.5), v3(1, zeros[i], 0));
        double t0, t1;
        assert_true(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
        assert_true(t0 == 2);
        assert_true(t1 == widened(3));
    }
}

static void test_aabb_parallel_ray_outside_slab_misses(void **state)
{
    (void)state;
    double zeros[2] = {0.0, -0.0};
    double ys[2] = {-0.25, 1.25};
    for (int i = 0; i < 2; i++) {
        for (int j = 0; j < 2; j++) {
            ray r = ray_make(v3(-2, ys[j], 0.5), v3(1, zeros[i], 0));
            double t0, t1;
            assert_false(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
        }
    }
}

static void test_aabb_origin_on_slab_plane_parallel_counts_inside(void **state)
{
    (void)state;
    /* y = 0 and y = 1 exactly, dir.y = +-0: (plane - o) * inf would be 0*inf =
     * NaN; the deliberate answer is "inside" (closed slab), a finite interval. */
    double zeros[2] = {0.0, -0.0};
    double ys[2] = {0.0, 1.0};
    for (int i = 0; i < 2; i++) {
        for (int j = 0; j < 2; j++) {
            ray r = ray_make(v3(-2, ys[j], 0.5), v3(1, zeros[i], 0));
            double t0 = NAN, t1 = NAN;
            assert_true(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
            assert_false(isnan(t0) || isnan(t1));
            assert_true(t0 == 2);
            assert_true(t1 == widened(3));
        }
    }
}

static void test_aabb_origin_on_plane_with_infinite_inverse_is_not_nan(void **state)
{
    (void)state;
    /* dir.x = 1e-320 is subnormal, so 1/dir.x = +inf although dir.x != 0.
     * Origin x = 0 (the lo plane): (0 - 0) * inf must read as t = 0, and the
     * hi plane as +inf; z gives [-0.5, 0.5]; so the clip is [0, 0.5]. */
    assert_true(isinf(1.0 / 1e-320));
    ray r = ray_make(v3(0, 0.5, 0.5), v3(1e-320, 0, 1));
    double t0 = NAN, t1 = NAN;
    assert_true(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
    assert_true(t0 == 0);
    assert_true(t1 == widened(0.5));
    /* Leaving through the plane it sits on: x interval [-inf, 0], so the clip
     * with [0, inf) is the single point t = 0 (origin on the box counts). */
    r.dir.x = -1e-320;
    t0 = t1 = NAN;
    assert_true(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
    assert_true(t0 == 0 && t1 == 0);
}

static void test_aabb_box_behind_origin_misses(void **state)
{
    (void)state;
    /* Box at t in [-6,-5] for o.x = 5, d = +x. */
    ray r = ray_make(v3(6, 0.5, 0.5), v3(1, 0, 0));
    double t0, t1;
    assert_false(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
    /* The miss comes from t_min: with the whole line allowed it is a hit. */
    assert_true(aabb_intersect(&unit01, &r, -INFINITY, INFINITY, &t0, &t1));
    assert_true(t0 == -6);
}

static void test_aabb_ray_starting_inside_clips_at_zero(void **state)
{
    (void)state;
    ray r = ray_make(v3(0.5, 0.5, 0.5), v3(0, 0, -2)); /* exit z = 0 at t = 0.25 */
    double t0, t1;
    assert_true(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
    assert_true(t0 == 0);
    assert_true(t1 == widened(0.25));
}

static void test_aabb_t_max_clips_interval(void **state)
{
    (void)state;
    ray r = ray_make(v3(-5, 0.5, 0.5), v3(1, 0, 0)); /* box at [5,6] */
    double t0, t1;
    assert_false(aabb_intersect(&unit01, &r, 0, 4.5, &t0, &t1));
    assert_true(aabb_intersect(&unit01, &r, 0, 5.5, &t0, &t1));
    assert_true(t0 == 5 && t1 == 5.5);
    /* t_min beyond the exit misses too. */
    assert_false(aabb_intersect(&unit01, &r, 6.5, INFINITY, &t0, &t1));
}

static void test_aabb_nan_anywhere_misses(void **state)
{
    (void)state;
    for (int k = 0; k < 6; k++) {
        ray r = ray_make(v3(-5, 0.5, 0.5), v3(1, 0, 0));
        vec3 *v = k < 3 ? &r.org : &r.dir;
        *v = v3(k % 3 == 0 ? NAN : v->x, k % 3 == 1 ? NAN : v->y, k % 3 == 2 ? NAN : v->z);
        double t0 = 42, t1 = 42;
        assert_false(aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1));
        assert_true(t0 == 42 && t1 == 42);
    }
    ray r = ray_make(v3(-5, 0.5, 0.5), v3(1, 0, 0));
    double t0, t1;
    assert_false(aabb_intersect(&unit01, &r, NAN, INFINITY, &t0, &t1));
    assert_false(aabb_intersect(&unit01, &r, 0, NAN, &t0, &t1));
}

static void test_aabb_empty_box_misses(void **state)
{
    (void)state;
    /* aabb_empty has lo = +inf > hi = -inf; a naive swap would accept all. */
    aabb e = aabb_empty();
    ray r = ray_make(v3(-5, 0.5, 0.5), v3(1, 1, 1));
    double t0, t1;
    assert_false(aabb_intersect(&e, &r, 0, INFINITY, &t0, &t1));
}

static void test_aabb_corner_touching_rays_all_hit_with_widening(void **state)
{
    (void)state;
    /* 2D view of [0,1]^2 (z inside): the ray from o = (1 - l1, 1 + l2) with
     * d = (l1, -l2) touches only the corner (1,1), at t = 1 exactly: the x
     * slab ends there and the y slab begins there. Computed, they are
     * l1 * fl(1/l1) and l2 * fl(1/l2), each 1 +- an ulp, so without widening
     * the interval [t_y, t_x] is empty for about half of them. l1, l2 = m 2^-20
     * with odd m keep o and d exact while 1/l is inexact. */
    test_rng rng = {7};
    int n = 4000, hits = 0, would_lose = 0;
    for (int i = 0; i < n; i++) {
        double l1 = (double)(2 * (rng_next(&rng) % 400000) + 3) * 0x1.0p-20;
        double l2 = (double)(2 * (rng_next(&rng) % 400000) + 3) * 0x1.0p-20;
        ray r = ray_make(v3(1 - l1, 1 + l2, 0.5), v3(l1, -l2, 0));
        double tx = (1 - r.org.x) * (1 / r.dir.x), ty = (1 - r.org.y) * (1 / r.dir.y);
        if (ty > tx)
            would_lose++;
        double t0, t1;
        if (aabb_intersect(&unit01, &r, 0, INFINITY, &t0, &t1)) {
            hits++;
            assert_true(near_rel(t0, 1, 4 * DBL_EPSILON, 0));
        }
    }
    printf("# corner rays: %d of %d hit; %d would be lost without widening\n", hits, n, would_lose);
    assert_true(would_lose > 0); /* the case has teeth */
    assert_int_equal(hits, n);
}

static void test_aabb_random_rays_through_interior_hit(void **state)
{
    (void)state;
    /* Rays from up to 1e4 box sizes away through a point in the inner half of
     * a random box always hit, and the interval contains that point's t. */
    test_rng rng = {11};
    for (int i = 0; i < 20000; i++) {
        double size = rng_log(&rng, -4, 4);
        vec3 c = v3_scale(rng_unit_vector(&rng), rng_log(&rng, -3, 3));
        aabb b = {v3_sub(c, v3(size, size * 0.5, size * 2)), v3_add(c, v3(size, size * 0.5, size * 2))};
        aabb inner = {v3_madd(c, v3(size, size * 0.5, size * 2), -0.5), v3_madd(c, v3(size, size * 0.5, size * 2), 0.5)};
        vec3 target = rng_in_box(&rng, inner);
        vec3 org = v3_madd(c, rng_unit_vector(&rng), size * rng_log(&rng, 0.5, 4));
        ray r = ray_make(org, v3_sub(target, org));
        double t0, t1;
        assert_true(aabb_intersect(&b, &r, 0, INFINITY, &t0, &t1));
        assert_true(t0 <= 1 && t1 >= 1 && t0 >= 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_aabb_axis_ray_hits_with_exact_entry),
        cmocka_unit_test(test_aabb_oblique_ray_interval_is_slab_intersection),
        cmocka_unit_test(test_aabb_oblique_ray_between_slabs_misses),
        cmocka_unit_test(test_aabb_parallel_ray_inside_slab_hits),
        cmocka_unit_test(test_aabb_parallel_ray_outside_slab_misses),
        cmocka_unit_test(test_aabb_origin_on_slab_plane_parallel_counts_inside),
        cmocka_unit_test(test_aabb_origin_on_plane_with_infinite_inverse_is_not_nan),
        cmocka_unit_test(test_aabb_box_behind_origin_misses),
        cmocka_unit_test(test_aabb_ray_starting_inside_clips_at_zero),
        cmocka_unit_test(test_aabb_t_max_clips_interval),
        cmocka_unit_test(test_aabb_nan_anywhere_misses),
        cmocka_unit_test(test_aabb_empty_box_misses),
        cmocka_unit_test(test_aabb_corner_touching_rays_all_hit_with_widening),
        cmocka_unit_test(test_aabb_random_rays_through_interior_hit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_square_plane.c - the unit square and the infinite plane at z = 0
 * (src/geometry/square.c, plane.c): t, uv, the +z normal from both sides,
 * the exact z coordinate, edges, parallel rays, and spawned rays. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

static void test_square_oblique_ray_hits_with_exact_z_and_uv(void **state)
{
    (void)state;
    /* o = (0.1, -0.2, 2), d = (0.05, 0.1, -1): z = 0 at t = 2, where
     * (x, y) = (0.2, 0), uv = (0.7, 0.5). 0.1 etc. are inexact in binary:
     * a few ulps. */
    ray r = ray_make(v3(0.1, -0.2, 2), v3(0.05, 0.1, -1));
    shape_hit h;
    assert_true(square_intersect(&r, INFINITY, &h));
    assert_true(h.t == 2);
    assert_true(h.p.z == 0 && h.p_err.z == 0);
    assert_true(v3_near(h.p, v3(0.2, 0, 0), 4 * DBL_EPSILON));
    assert_true(near_rel(h.u, 0.7, 4 * DBL_EPSILON, 0) && fabs(h.v - 0.5) <= 4 * DBL_EPSILON);
    assert_true(v3_near(h.n, v3(0, 0, 1), 0));
    /* The error box covers the computed-vs-exact difference. */
    assert_true(fabs(h.p.x - 0.2) <= h.p_err.x && fabs(h.p.y) <= h.p_err.y + 1e-300);
}

static void test_square_hit_from_below_keeps_plus_z_normal(void **state)
{
    (void)state;
    ray r = ray_make(v3(0.25, 0.25, -3), v3(0, 0, 2)); /* t = 1.5 */
    shape_hit h;
    assert_true(square_intersect(&r, INFINITY, &h));
    assert_true(h.t == 1.5);
    assert_true(v3_near(h.n, v3(0, 0, 1), 0));
    assert_true(h.u == 0.75 && h.v == 0.75);
}

static void test_square_edge_is_inclusive_and_outside_misses(void **state)
{
    (void)state;
    shape_hit h;
    ray edge = ray_make(v3(0.5, -0.5, 1), v3(0, 0, -1)); /* the corner itself */
    assert_true(square_intersect(&edge, INFINITY, &h));
    assert_true(h.u == 1 && h.v == 0);
    ray out = ray_make(v3(next_up(0.5), 0, 1), v3(0, 0, -1));
    assert_false(square_intersect(&out, INFINITY, &h));
}

static void test_square_parallel_and_behind_and_t_max_miss(void **state)
{
    (void)state;
    shape_hit h = {.t = 3};
    ray par = ray_make(v3(-2, 0, 0), v3(1, 0, 0));    /* in the plane */
    ray par2 = ray_make(v3(-2, 0, 1), v3(1, 0, -0.0)); /* above, d.z = -0 */
    ray behind = ray_make(v3(0, 0, 1), v3(0, 0, 1));
    ray nan = ray_make(v3(0, 0, 1), v3(0, NAN, -1));
    ray r = ray_make(v3(0, 0, 1), v3(0, 0, -1)); /* t = 1 */
    assert_false(square_intersect(&par, INFINITY, &h));
    assert_false(square_intersect(&par2, INFINITY, &h));
    assert_false(square_intersect(&behind, INFINITY, &h));
    assert_false(square_intersect(&nan, INFINITY, &h));
    assert_false(square_intersect(&r, 1, &h));
    assert_true(h.t == 3);
    /* A ray starting on the square (t = 0) does not hit it. */
    ray on = ray_make(v3(0, 0, 0), v3(0, 0, 1));
    assert_false(square_intersect(&on, INFINITY, &h));
}

static void test_square_bounds_are_flat_unit_square(void **state)
{
    (void)state;
    aabb b = square_bounds();
    assert_true(v3_near(b.lo, v3(-0.5, -0.5, 0), 0) && v3_near(b.hi, v3(0.5, 0.5, 0), 0));
}

static void test_plane_hits_far_from_origin_with_uv_xy(void **state)
{
    (void)state;
    /* o = (0,0,1), d = (1000, -250, -1): t = 1, (x,y) = (1000,-250), uv = xy. */
    ray r = ray_make(v3(0, 0, 1), v3(1000, -250, -1));
    shape_hit h;
    assert_true(plane_intersect(&r, INFINITY, &h));
    assert_true(h.t == 1);
    assert_true(v3_near(h.p, v3(1000, -250, 0), 0));
    assert_true(h.u == 1000 && h.v == -250);
    assert_true(v3_near(h.n, v3(0, 0, 1), 0));
    assert_true(h.p_err.z == 0 && h.p_err.x > 0);
}

static void test_plane_parallel_behind_and_nan_miss(void **state)
{
    (void)state;
    shape_hit h = {.t = 3};
    ray par = ray_make(v3(0, 0, 1), v3(1, 1, 0));
    ray behind = ray_make(v3(0, 0, -1), v3(0, 0, -1));
    ray nan = ray_make(v3(NAN, 0, 1), v3(0, 0, -1));
    ray r = ray_make(v3(0, 0, 1), v3(0, 0, -1));
    assert_false(plane_intersect(&par, INFINITY, &h));
    assert_false(plane_intersect(&behind, INFINITY, &h));
    assert_false(plane_intersect(&nan, INFINITY, &h));
    assert_false(plane_intersect(&r, 0.5, &h));
    assert_true(h.t == 3);
}

static bool square_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    (void)ctx;
    return square_intersect(r, t_max, hit);
}
static bool plane_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    (void)ctx;
    return plane_intersect(r, t_max, hit);
}

static void test_square_spawned_rays_never_self_intersect(void **state)
{
    (void)state;
    spawn_stats st = {0};
    spawn_test(square_fn, NULL, square_bounds(), SPAWN_PLANAR, 5, 50000, &st);
    spawn_report("square", &st);
    assert_true(st.front_hits > 10000);
    assert_int_equal(st.reflect_rehits, 0);
    assert_int_equal(st.through_fail, 0);
}

static void test_plane_spawned_rays_never_self_intersect(void **state)
{
    (void)state;
    spawn_stats st = {0};
    aabb region = {v3(-100, -100, 0), v3(100, 100, 0)};
    spawn_test(plane_fn, NULL, region, SPAWN_PLANAR, 6, 50000, &st);
    spawn_report("plane", &st);
    assert_true(st.front_hits > 10000);
    assert_int_equal(st.reflect_rehits, 0);
    assert_int_equal(st.through_fail, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_square_oblique_ray_hits_with_exact_z_and_uv),
        cmocka_unit_test(test_square_hit_from_below_keeps_plus_z_normal),
        cmocka_unit_test(test_square_edge_is_inclusive_and_outside_misses),
        cmocka_unit_test(test_square_parallel_and_behind_and_t_max_miss),
        cmocka_unit_test(test_square_bounds_are_flat_unit_square),
        cmocka_unit_test(test_plane_hits_far_from_origin_with_uv_xy),
        cmocka_unit_test(test_plane_parallel_behind_and_nan_miss),
        cmocka_unit_test(test_square_spawned_rays_never_self_intersect),
        cmocka_unit_test(test_plane_spawned_rays_never_self_intersect),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

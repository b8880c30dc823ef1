/* test_cylinder.c - the unit cylinder (src/geometry/cylinder.c): side and
 * cap hits with their parts, normals and uv, the inner wall of the open
 * tube, z clipping, tangents, misses, and spawned rays. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

static void test_cylinder_axis_ray_hits_side_exactly(void **state)
{
    (void)state;
    /* o = (-3,0,0.5), d = +x: x = -1 at t = 2 (exact: v = 0, disc = 1). */
    ray r = ray_make(v3(-3, 0, 0.5), v3(1, 0, 0));
    shape_hit h;
    assert_true(cylinder_intersect(&r, false, INFINITY, &h));
    assert_true(h.t == 2);
    assert_int_equal(h.part, 0);
    assert_true(v3_near(h.p, v3(-1, 0, 0.5), 0));
    assert_true(v3_near(h.n, v3(-1, 0, 0), 0));
    assert_true(near_rel(h.u, 0.5, 2 * DBL_EPSILON, 0)); /* phi = pi */
    assert_true(h.v == 0.5);                            /* v = z */
}

static void test_cylinder_oblique_ray_hits_side_at_analytic_point(void **state)
{
    (void)state;
    /* o = (-3,0.6,0.25), d = (2,0,0.25): x = -0.8 at t = 1.1, z = 0.525.
     * Tolerance: a few roundings, 8 eps. */
    ray r = ray_make(v3(-3, 0.6, 0.25), v3(2, 0, 0.25));
    shape_hit h;
    assert_true(cylinder_intersect(&r, true, INFINITY, &h));
    assert_int_equal(h.part, 0);
    assert_true(near_rel(h.t, 1.1, 8 * DBL_EPSILON, 0));
    assert_true(v3_near(h.p, v3(-0.8, 0.6, 0.525), 8 * DBL_EPSILON));
    assert_true(v3_near(h.n, v3(-0.8, 0.6, 0), 8 * DBL_EPSILON));
    assert_true(near_rel(hypot(h.p.x, h.p.y), 1, 4 * DBL_EPSILON, 0)); /* reprojected */
    assert_true(near_rel(h.v, 0.525, 8 * DBL_EPSILON, 0));
}

static void test_cylinder_caps_hit_with_axis_normals_and_uv(void **state)
{
    (void)state;
    shape_hit h;
    /* Straight down at (0.5, 0.25): top disc z = 1 at t = 2, uv = ((x+1)/2, (y+1)/2). */
    ray down = ray_make(v3(0.5, 0.25, 3), v3(0, 0, -1));
    assert_true(cylinder_intersect(&down, true, INFINITY, &h));
    assert_int_equal(h.part, 2);
    assert_true(h.t == 2);
    assert_true(v3_near(h.p, v3(0.5, 0.25, 1), 0) && h.p_err.z == 0);
    assert_true(v3_near(h.n, v3(0, 0, 1), 0));
    assert_true(h.u == 0.75 && h.v == 0.625);
    /* Uncapped, the same ray runs down the open tube parallel to the wall. */
    assert_false(cylinder_intersect(&down, false, INFINITY, &h));
    /* From below: bottom disc at t = 1, normal -z. */
    ray up = ray_make(v3(0, 0, -1), v3(0, 0, 1));
    assert_true(cylinder_intersect(&up, true, INFINITY, &h));
    assert_int_equal(h.part, 1);
    assert_true(h.t == 1);
    assert_true(v3_near(h.n, v3(0, 0, -1), 0));
    /* From inside up the axis: the top disc at t = 0.5. */
    ray in = ray_make(v3(0, 0, 0.5), v3(0, 0, 1));
    assert_true(cylinder_intersect(&in, true, INFINITY, &h));
    assert_int_equal(h.part, 2);
    assert_true(h.t == 0.5);
}

static void test_cylinder_ray_through_open_top_hits_inner_wall(void **state)
{
    (void)state;
    /* o = (-1.5,0,2), d = (1,0,-0.5): x = -1 at t = 0.5 (z = 1.75, above the
     * tube), x = +1 at t = 2.5 (z = 0.75): the far root is the hit. Capped,
     * the top disc comes first at t = 2 (x = 0.5). */
    ray r = ray_make(v3(-1.5, 0, 2), v3(1, 0, -0.5));
    shape_hit h;
    assert_true(cylinder_intersect(&r, false, INFINITY, &h));
    assert_int_equal(h.part, 0);
    assert_true(h.t == 2.5);
    assert_true(v3_near(h.n, v3(1, 0, 0), 0)); /* outward although seen from inside */
    assert_true(h.v == 0.75);
    assert_true(cylinder_intersect(&r, true, INFINITY, &h));
    assert_int_equal(h.part, 2);
    assert_true(h.t == 2);
}

static void test_cylinder_ray_from_inside_hits_far_wall(void **state)
{
    (void)state;
    ray r = ray_make(v3(0, 0, 0.5), v3(0, 2, 0)); /* y = 1 at t = 0.5 */
    shape_hit h;
    assert_true(cylinder_intersect(&r, false, INFINITY, &h));
    assert_true(h.t == 0.5);
    assert_true(v3_near(h.n, v3(0, 1, 0), 0));
    assert_true(near_rel(h.u, 0.25, 2 * DBL_EPSILON, 0));
}

static void test_cylinder_tangent_hits_and_just_outside_misses(void **state)
{
    (void)state;
    ray r = ray_make(v3(-3, 1, 0.5), v3(1, 0, 0)); /* touches (0,1,0.5) at t = 3 */
    shape_hit h;
    assert_true(cylinder_intersect(&r, false, INFINITY, &h));
    assert_true(h.t == 3);
    r.org.y = next_up(1.0);
    assert_false(cylinder_intersect(&r, true, INFINITY, &h));
}

static void test_cylinder_misses_above_behind_nan_and_t_max(void **state)
{
    (void)state;
    shape_hit h = {.t = 8};
    ray above = ray_make(v3(-3, 0, 1.5), v3(1, 0, 0)); /* side roots at z = 1.5 */
    ray behind = ray_make(v3(3, 0, 0.5), v3(1, 0, 0));
    ray nan = ray_make(v3(-3, 0, 0.5), v3(1, 0, NAN));
    ray r = ray_make(v3(-3, 0, 0.5), v3(1, 0, 0)); /* t = 2 */
    assert_false(cylinder_intersect(&above, true, INFINITY, &h));
    assert_false(cylinder_intersect(&behind, true, INFINITY, &h));
    assert_false(cylinder_intersect(&nan, true, INFINITY, &h));
    assert_false(cylinder_intersect(&r, true, 2, &h));
    assert_true(h.t == 8);
}

static void test_cylinder_bounds(void **state)
{
    (void)state;
    aabb b = cylinder_bounds();
    assert_true(v3_near(b.lo, v3(-1, -1, 0), 0) && v3_near(b.hi, v3(1, 1, 1), 0));
}

static bool cyl_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    return cylinder_intersect(r, *(const bool *)ctx, t_max, hit);
}

static void test_cylinder_capped_spawned_rays_never_self_intersect(void **state)
{
    (void)state;
    bool capped = true;
    spawn_stats st = {0};
    spawn_test(cyl_fn, &capped, cylinder_bounds(), SPAWN_CLOSED, 21, 100000, &st);
    spawn_report("capped cylinder", &st);
    assert_true(st.front_hits > 10000);
    assert_int_equal(st.reflect_rehits, 0);
    assert_int_equal(st.through_fail, 0);
    assert_int_equal(st.inward_fail, 0);
}

static void test_cylinder_open_tube_reflections_never_self_intersect(void **state)
{
    (void)state;
    bool capped = false;
    spawn_stats st = {0};
    spawn_test(cyl_fn, &capped, cylinder_bounds(), SPAWN_OPEN, 22, 100000, &st);
    spawn_report("open cylinder", &st);
    assert_true(st.front_hits > 10000);
    assert_int_equal(st.reflect_rehits, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cylinder_axis_ray_hits_side_exactly),
        cmocka_unit_test(test_cylinder_oblique_ray_hits_side_at_analytic_point),
        cmocka_unit_test(test_cylinder_caps_hit_with_axis_normals_and_uv),
        cmocka_unit_test(test_cylinder_ray_through_open_top_hits_inner_wall),
        cmocka_unit_test(test_cylinder_ray_from_inside_hits_far_wall),
        cmocka_unit_test(test_cylinder_tangent_hits_and_just_outside_misses),
        cmocka_unit_test(test_cylinder_misses_above_behind_nan_and_t_max),
        cmocka_unit_test(test_cylinder_bounds),
        cmocka_unit_test(test_cylinder_capped_spawned_rays_never_self_intersect),
        cmocka_unit_test(test_cylinder_open_tube_reflections_never_self_intersect),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_box.c - the unit cube box_intersect / box_bounds (src/geometry/box.c):
 * faces, normals, uv, exact face coordinates, the inside case, misses and
 * the spawned-ray property at arbitrary scale. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

static void test_box_axis_rays_hit_each_face_with_its_normal(void **state)
{
    (void)state;
    /* From 2 units out along each axis, aimed back at the cube through the
     * off-centre point (0.125, 0.25, 0.375) projected on the face: t = 1.5
     * exactly (2 - 0.5), the face coordinate is +-0.5 exactly. */
    for (int face = 0; face < 6; face++) {
        int axis = face / 2;
        double s = (face & 1) ? 1 : -1;
        double c[3] = {0.125, 0.25, 0.375}, dv[3] = {0, 0, 0};
        c[axis] = 2 * s;
        dv[axis] = -s;
        ray r = ray_make(v3(c[0], c[1], c[2]), v3(dv[0], dv[1], dv[2]));
        shape_hit h;
        assert_true(box_intersect(&r, INFINITY, &h));
        assert_int_equal(h.part, face);
        assert_true(h.t == 1.5);
        double nv[3] = {0, 0, 0};
        nv[axis] = s;
        assert_true(v3_near(h.n, v3(nv[0], nv[1], nv[2]), 0));
        c[axis] = 0.5 * s;
        assert_true(v3_near(h.p, v3(c[0], c[1], c[2]), 0));
        assert_true(v3_get(h.p_err, axis) == 0);
        /* uv per face as documented in box.c: v = 0.5 + b for the other two
         * axes a < b, and u = 0.5 +- a, the sign making (u, v, n) right-handed
         * seen from outside. The directions in which u and v grow come from
         * two more hits a step along a and along b (all exact in binary). */
        int a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
        assert_true(h.v == 0.5 + c[b]);
        assert_true(h.u == 0.5 + c[a] || h.u == 0.5 - c[a]);
        const double step = 0.0625;
        double ea[3] = {0, 0, 0}, eb[3] = {0, 0, 0};
        ea[a] = 1, eb[b] = 1;
        vec3 va = v3(ea[0], ea[1], ea[2]), vb = v3(eb[0], eb[1], eb[2]);
        shape_hit ha, hb;
        ray ra = ray_make(v3_add(r.org, v3_scale(va, step)), r.dir), rb = ray_make(v3_add(r.org, v3_scale(vb, step)), r.dir);
        assert_true(box_intersect(&ra, INFINITY, &ha) && box_intersect(&rb, INFINITY, &hb));
        vec3 grow_u = v3_add(v3_scale(va, (ha.u - h.u) / step), v3_scale(vb, (hb.u - h.u) / step));
        vec3 grow_v = v3_add(v3_scale(va, (ha.v - h.v) / step), v3_scale(vb, (hb.v - h.v) / step));
        assert_true(v3_near(v3_cross(grow_u, grow_v), v3(nv[0], nv[1], nv[2]), 0));
    }
}

static void test_box_oblique_ray_hits_top_face_at_analytic_point(void **state)
{
    (void)state;
    /* o = (0,2,0), d = (0.25,-1,0.125): y = 0.5 at t = 1.5, where
     * x = 0.375, z = 0.1875 (inside), so face +y (3), uv = (0.5-x, 0.5+z). */
    ray r = ray_make(v3(0, 2, 0), v3(0.25, -1, 0.125));
    shape_hit h;
    assert_true(box_intersect(&r, INFINITY, &h));
    assert_int_equal(h.part, 3);
    assert_true(h.t == 1.5);
    assert_true(v3_near(h.p, v3(0.375, 0.5, 0.1875), 0));
    assert_true(h.u == 0.125 && h.v == 0.6875);
    /* The error box covers the exact point (here exact) and is small. */
    assert_true(h.p_err.x < 1e-14 && h.p_err.z < 1e-14 && h.p_err.y == 0);
}

static void test_box_ray_from_inside_hits_exit_face_with_outward_normal(void **state)
{
    (void)state;
    ray r = ray_make(v3(0.1, -0.2, 0), v3(0, 0, -2)); /* z = -0.5 at t = 0.25 */
    shape_hit h;
    assert_true(box_intersect(&r, INFINITY, &h));
    assert_int_equal(h.part, 4);
    assert_true(h.t == 0.25);
    assert_true(v3_near(h.n, v3(0, 0, -1), 0));
}

static void test_box_misses_parallel_outside_behind_and_away(void **state)
{
    (void)state;
    shape_hit h = {.t = 99};
    ray par = ray_make(v3(-2, 0.75, 0), v3(1, 0, 0)); /* y outside, parallel */
    ray par_neg0 = ray_make(v3(-2, 0.75, 0), v3(1, -0.0, 0));
    ray behind = ray_make(v3(2, 0, 0), v3(1, 0, 0));
    ray away = ray_make(v3(-2, 0, 0), v3(1, 3, 0)); /* at x=-0.5: y = 4.5 */
    ray zero = ray_make(v3(0, 0, 0), v3(0, 0, 0));
    assert_false(box_intersect(&par, INFINITY, &h));
    assert_false(box_intersect(&par_neg0, INFINITY, &h));
    assert_false(box_intersect(&behind, INFINITY, &h));
    assert_false(box_intersect(&away, INFINITY, &h));
    assert_false(box_intersect(&zero, INFINITY, &h));
    assert_true(h.t == 99);
}

static void test_box_parallel_ray_on_face_plane_hits_deliberately(void **state)
{
    (void)state;
    /* Sliding along the +y face (y = 0.5, dir.y = 0): inside the closed slab,
     * so it enters through -x at t = 1.5 with no NaN anywhere. */
    ray r = ray_make(v3(-2, 0.5, 0), v3(1, 0, 0));
    shape_hit h;
    assert_true(box_intersect(&r, INFINITY, &h));
    assert_int_equal(h.part, 0);
    assert_true(h.t == 1.5);
    assert_false(isnan(h.u) || isnan(h.v) || isnan(h.p.x) || isnan(h.p.y) || isnan(h.p.z));
}

static void test_box_t_max_is_exclusive(void **state)
{
    (void)state;
    ray r = ray_make(v3(-2, 0, 0), v3(1, 0, 0)); /* t = 1.5 */
    shape_hit h;
    assert_false(box_intersect(&r, 1.5, &h));
    assert_true(box_intersect(&r, next_up(1.5), &h));
    assert_true(h.t == 1.5);
    /* From inside, t_max before the exit (0.5) misses. */
    ray in = ray_make(v3(0, 0, 0), v3(1, 0, 0));
    assert_false(box_intersect(&in, 0.25, &h));
}

static void test_box_nan_ray_misses(void **state)
{
    (void)state;
    shape_hit h = {.t = 5};
    ray a = ray_make(v3(NAN, 0, 0), v3(1, 0, 0));
    ray b = ray_make(v3(-2, 0, 0), v3(1, NAN, 0));
    ray c = ray_make(v3(-2, 0, 0), v3(1, 0, 0));
    assert_false(box_intersect(&a, INFINITY, &h));
    assert_false(box_intersect(&b, INFINITY, &h));
    assert_false(box_intersect(&c, NAN, &h));
    assert_true(h.t == 5);
}

static void test_box_bounds_are_the_unit_cube(void **state)
{
    (void)state;
    aabb b = box_bounds();
    assert_true(v3_near(b.lo, v3(-0.5, -0.5, -0.5), 0) && v3_near(b.hi, v3(0.5, 0.5, 0.5), 0));
}

static bool box_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    (void)ctx;
    return box_intersect(r, t_max, hit);
}

static void test_box_spawned_rays_never_self_intersect(void **state)
{
    (void)state;
    spawn_stats st = {0};
    spawn_test(box_fn, NULL, box_bounds(), SPAWN_CLOSED, 1234, 100000, &st);
    spawn_report("box", &st);
    assert_true(st.front_hits > 10000);
    assert_int_equal(st.reflect_rehits, 0);
    assert_int_equal(st.through_fail, 0);
    assert_int_equal(st.inward_fail, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_box_axis_rays_hit_each_face_with_its_normal),
        cmocka_unit_test(test_box_oblique_ray_hits_top_face_at_analytic_point),
        cmocka_unit_test(test_box_ray_from_inside_hits_exit_face_with_outward_normal),
        cmocka_unit_test(test_box_misses_parallel_outside_behind_and_away),
        cmocka_unit_test(test_box_parallel_ray_on_face_plane_hits_deliberately),
        cmocka_unit_test(test_box_t_max_is_exclusive),
        cmocka_unit_test(test_box_nan_ray_misses),
        cmocka_unit_test(test_box_bounds_are_the_unit_cube),
        cmocka_unit_test(test_box_spawned_rays_never_self_intersect),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

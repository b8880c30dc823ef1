/* test_sphere.c - the unit sphere (src/geometry/sphere.c): exact roots,
 * inside/far root, tangents, misses, t_max, uv and normals, the far-origin
 * precision case of Ray Tracing Gems ch. 7, and spawned rays. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

#define PI 3.14159265358979323846

static void test_sphere_axis_ray_hits_pole_exactly(void **state)
{
    (void)state;
    /* o = (0,0,-5), d = +z: t^2 - 10t + 24 = 0, roots 4 and 6; all steps are
     * exact in double (v = 0, disc = 1, q = 6, c/q = 4). */
    ray r = ray_make(v3(0, 0, -5), v3(0, 0, 1));
    shape_hit h;
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(h.t == 4);
    assert_true(v3_near(h.p, v3(0, 0, -1), 0));
    assert_true(v3_near(h.n, v3(0, 0, -1), 0));
    assert_true(h.v == 1); /* theta = pi at the south pole */
    assert_int_equal(h.part, 0);
}

static void test_sphere_offset_ray_hits_at_analytic_point_and_uv(void **state)
{
    (void)state;
    /* o = (-3, 0.6, 0), d = (2,0,0): x^2 = 1 - 0.36 gives x = -0.8 at
     * t = (3 - 0.8)/2 = 1.1. phi = atan2(0.6, -0.8), v = theta/pi = 1/2.
     * Tolerance: a handful of roundings in t, p and the angles, 8 eps. */
    ray r = ray_make(v3(-3, 0.6, 0), v3(2, 0, 0));
    shape_hit h;
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(near_rel(h.t, 1.1, 8 * DBL_EPSILON, 0));
    assert_true(v3_near(h.p, v3(-0.8, 0.6, 0), 8 * DBL_EPSILON));
    assert_true(v3_near(h.n, h.p, 0));
    assert_true(near_rel(v3_length(h.n), 1, 4 * DBL_EPSILON, 0));
    assert_true(near_rel(h.u, atan2(0.6, -0.8) / (2 * PI), 8 * DBL_EPSILON, 0));
    assert_true(near_rel(h.v, 0.5, 8 * DBL_EPSILON, 0));
    /* The error box is the reprojection's gamma(5)|p|. */
    assert_true(near_rel(h.p_err.x, gamma_n(5) * 0.8, 1e-6, 0));
}

static void test_sphere_u_wraps_into_zero_to_one(void **state)
{
    (void)state;
    /* Hit at (0,-1,0): phi = -pi/2 -> 3pi/2, u = 0.75; at (0,1,0) u = 0.25. */
    ray r = ray_make(v3(0, -3, 0), v3(0, 1, 0));
    shape_hit h;
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(near_rel(h.u, 0.75, 4 * DBL_EPSILON, 0));
    r = ray_make(v3(0, 3, 0), v3(0, -1, 0));
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(near_rel(h.u, 0.25, 4 * DBL_EPSILON, 0));
    r = ray_make(v3(0, 0, 3), v3(0, 0, -1));
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(h.v == 0); /* north pole */
}

static void test_sphere_ray_from_inside_takes_far_root_outward_normal(void **state)
{
    (void)state;
    /* From the centre, d = (0,0.5,0): t = 2 (units of |d|), p = (0,1,0). */
    ray r = ray_make(v3(0, 0, 0), v3(0, 0.5, 0));
    shape_hit h;
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(h.t == 2);
    assert_true(v3_near(h.n, v3(0, 1, 0), 0));
    /* Off-centre inside: o = (0,0,0.5), d = -z: roots -0.5 and 1.5. */
    r = ray_make(v3(0, 0, 0.5), v3(0, 0, -1));
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(h.t == 1.5);
    assert_true(v3_near(h.n, v3(0, 0, -1), 0));
}

static void test_sphere_tangent_ray_hits_once_and_outside_misses(void **state)
{
    (void)state;
    /* y = 1 exactly: closest approach distance 1, discriminant exactly 0,
     * double root t = 5 at (0,1,0). One ulp further out the ray misses. */
    ray r = ray_make(v3(-5, 1, 0), v3(1, 0, 0));
    shape_hit h;
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(h.t == 5);
    assert_true(v3_near(h.n, v3(0, 1, 0), 0));
    r.org.y = next_up(1.0);
    assert_false(sphere_intersect(&r, INFINITY, &h));
}

static void test_sphere_misses_behind_away_and_beyond_t_max(void **state)
{
    (void)state;
    shape_hit h = {.t = 77};
    ray behind = ray_make(v3(0, 0, 5), v3(0, 0, 1));
    ray away = ray_make(v3(-5, 1.5, 0), v3(1, 0, 0));
    ray zero = ray_make(v3(-5, 0, 0), v3(0, 0, 0));
    assert_false(sphere_intersect(&behind, INFINITY, &h));
    assert_false(sphere_intersect(&away, INFINITY, &h));
    assert_false(sphere_intersect(&zero, INFINITY, &h));
    ray r = ray_make(v3(0, 0, -5), v3(0, 0, 1)); /* roots 4, 6 */
    assert_false(sphere_intersect(&r, 4, &h));   /* t_max exclusive */
    assert_false(sphere_intersect(&r, 3, &h));
    assert_true(h.t == 77);
    assert_true(sphere_intersect(&r, 4.5, &h));
    assert_true(h.t == 4); /* never the far root when the near one is clipped in */
}

static void test_sphere_nan_ray_misses(void **state)
{
    (void)state;
    shape_hit h = {.t = 77};
    ray a = ray_make(v3(0, NAN, -5), v3(0, 0, 1));
    ray b = ray_make(v3(0, 0, -5), v3(NAN, 0, 1));
    ray c = ray_make(v3(0, 0, -5), v3(0, 0, INFINITY));
    assert_false(sphere_intersect(&a, INFINITY, &h));
    assert_false(sphere_intersect(&b, INFINITY, &h));
    assert_false(sphere_intersect(&c, INFINITY, &h));
    assert_true(h.t == 77);
}

static void test_sphere_far_origin_root_is_accurate(void **state)
{
    (void)state;
    /* o = (0.6, 0, -1e8), d = +z: exact t = 1e8 - 0.8. The textbook
     * b^2 - ac cancels to 0 here (c = 1e16 - 0.64 rounds to 1e16), which
     * would put the hit 0.8 too far; the closest-approach form keeps it.
     * Tolerance: 4 ulps of 1e8 (an ulp is 1.5e-8). */
    double b = -1e8, c = 0.36 + 1e16 - 1;
    assert_true(b * b - c == 0); /* the naive formula loses the root */
    ray r = ray_make(v3(0.6, 0, -1e8), v3(0, 0, 1));
    shape_hit h;
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(fabs(h.t - (1e8 - 0.8)) <= 4 * 1.5e-8);
    /* Reprojected: on the sphere to a few ulps although o + t d carries
     * ~1e-8 of error in z. */
    assert_true(near_rel(v3_length(h.p), 1, 4 * DBL_EPSILON, 0));
    assert_true(v3_near(h.p, v3(0.6, 0, -0.8), 1e-7));
}

static bool sphere_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    (void)ctx;
    return sphere_intersect(r, t_max, hit);
}

static void test_sphere_spawned_rays_never_self_intersect(void **state)
{
    (void)state;
    spawn_stats st = {0};
    spawn_test(sphere_fn, NULL, sphere_bounds(), SPAWN_CLOSED, 99, 100000, &st);
    spawn_report("sphere", &st);
    assert_true(st.front_hits > 10000);
    assert_int_equal(st.reflect_rehits, 0);
    assert_int_equal(st.through_fail, 0);
    assert_int_equal(st.inward_fail, 0);
}

static void test_sphere_bounds_are_unit_cube_of_radius_one(void **state)
{
    (void)state;
    aabb b = sphere_bounds();
    assert_true(v3_near(b.lo, v3(-1, -1, -1), 0) && v3_near(b.hi, v3(1, 1, 1), 0));
}

/* The chord from a point on the sphere to where the line leaves it: along
 * the axis 2 (the pole opposite), halved for a direction twice as long; a
 * slanted entry lands on the sphere again, where the sphere's own
 * intersection from the entry point (the far root) puts it; leaving at p
 * gives a chord <= 0. */
static void test_sphere_chord_reaches_the_exit(void **state)
{
    (void)state;
    assert_true(sphere_chord(v3(0, 0, -1), v3(0, 0, 1)) == 2);
    assert_true(sphere_chord(v3(0, 0, -1), v3(0, 0, 2)) == 1);
    assert_true(sphere_chord(v3(0, 0, -1), v3(0, 0, -1)) <= 0);
    vec3 p = v3_normalize(v3(0.3, -0.5, -0.8)), d = v3(0.2, 0.7, 1.1);
    double c = sphere_chord(p, d);
    assert_true(c > 0);
    assert_true(fabs(v3_length(v3_add(p, v3_scale(d, c))) - 1) < 1e-12);
    ray r = ray_make(v3_sub(p, v3_scale(d, 1)), d); /* from outside, through p */
    shape_hit h;
    assert_true(sphere_intersect(&r, INFINITY, &h));
    assert_true(fabs(h.t - 1) < 1e-12); /* enters at p ... */
    ray inside = ray_make(v3_add(p, v3_scale(d, 0.5 * c)), d);
    assert_true(sphere_intersect(&inside, INFINITY, &h));
    assert_true(fabs(h.t - 0.5 * c) < 1e-12); /* ... and leaves after the chord */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_axis_ray_hits_pole_exactly),
        cmocka_unit_test(test_sphere_offset_ray_hits_at_analytic_point_and_uv),
        cmocka_unit_test(test_sphere_u_wraps_into_zero_to_one),
        cmocka_unit_test(test_sphere_ray_from_inside_takes_far_root_outward_normal),
        cmocka_unit_test(test_sphere_tangent_ray_hits_once_and_outside_misses),
        cmocka_unit_test(test_sphere_misses_behind_away_and_beyond_t_max),
        cmocka_unit_test(test_sphere_nan_ray_misses),
        cmocka_unit_test(test_sphere_far_origin_root_is_accurate),
        cmocka_unit_test(test_sphere_spawned_rays_never_self_intersect),
        cmocka_unit_test(test_sphere_bounds_are_unit_cube_of_radius_one),
        cmocka_unit_test(test_sphere_chord_reaches_the_exit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_cone.c - the cone frustum (src/geometry/cone.c): exact side hits,
 * outward normals perpendicular to the generators, caps, a true apex at a
 * pointed end (the .ray format's 1e-4 clamp is the parser's), agreement
 * with the cylinder when r_bottom == r_top, bad parameters, and spawned
 * rays. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

typedef struct {
    double r0, r1, h;
    bool capped;
} cone_params;

static void test_cone_axis_ray_hits_side_exactly_with_tilted_normal(void **state)
{
    (void)state;
    /* r0 = 1, r1 = 0.5, h = 2: r(z) = 1 - z/4. o = (-3,0,1), d = +x: r(1) =
     * 0.75, so x = -0.75 at t = 2.25. The quadratic is t^2 - 6t + 8.4375 with
     * disc 0.5625: all exact. The outward normal is (-1, 0, 1/4)/|.|: the
     * surface leans in as it rises. */
    ray r = ray_make(v3(-3, 0, 1), v3(1, 0, 0));
    shape_hit h;
    assert_true(cone_intersect(&r, 1, 0.5, 2, false, INFINITY, &h));
    assert_int_equal(h.part, 0);
    assert_true(h.t == 2.25);
    assert_true(v3_near(h.p, v3(-0.75, 0, 1), 0));
    double l = sqrt(1 + 0.0625);
    assert_true(v3_near(h.n, v3(-1 / l, 0, 0.25 / l), 2 * DBL_EPSILON));
    assert_true(near_rel(h.u, 0.5, 2 * DBL_EPSILON, 0));
    assert_true(h.v == 0.5); /* z / height */
}

static void test_cone_normals_are_outward_and_perpendicular_to_generators(void **state)
{
    (void)state;
    /* Rays at random points of random frusta: the normal is unit, points
     * away from the axis (or along +-z consistently with the lean), and is
     * perpendicular to the generator through the hit, (cos phi (r1-r0),
     * sin phi (r1-r0), h). Tolerance 1e-12: the hit carries the ray point's
     * error at up to 10 units, divided by radii down to 0.1. */
    test_rng rng = {3};
    int side = 0;
    for (int i = 0; i < 5000; i++) {
        double r0 = rng_range(&rng, 0.1, 2), r1 = rng_range(&rng, 0.1, 2), hh = rng_range(&rng, 0.2, 3);
        vec3 org = v3_madd(v3(0, 0, hh / 2), rng_unit_vector(&rng), 10);
        vec3 target = v3(rng_range(&rng, -0.5, 0.5), rng_range(&rng, -0.5, 0.5), rng_range(&rng, 0, hh));
        ray r = ray_make(org, v3_sub(target, org));
        shape_hit h;
        if (!cone_intersect(&r, r0, r1, hh, false, INFINITY, &h) || h.part != 0)
            continue;
        side++;
        double rad = hypot(h.p.x, h.p.y);
        assert_true(near_rel(rad, r0 + (r1 - r0) * h.p.z / hh, 1e-12, 0));
        vec3 gen = v3((h.p.x / rad) * (r1 - r0), (h.p.y / rad) * (r1 - r0), hh);
        assert_true(fabs(v3_dot(h.n, v3_normalize(gen))) < 1e-12);
        assert_true(near_rel(v3_length(h.n), 1, 4 * DBL_EPSILON, 0));
        assert_true(h.n.x * h.p.x + h.n.y * h.p.y > 0);
    }
    assert_true(side > 1000);
}

static void test_cone_caps_hit_with_part_normal_and_uv(void **state)
{
    (void)state;
    shape_hit h;
    /* Top disc radius 0.5 at z = 2: from (0.25,0,3) straight down, t = 1,
     * uv = (x/r + 1)/2 = 0.75, 0.5. */
    ray down = ray_make(v3(0.25, 0, 3), v3(0, 0, -1));
    assert_true(cone_intersect(&down, 1, 0.5, 2, true, INFINITY, &h));
    assert_int_equal(h.part, 2);
    assert_true(h.t == 1);
    assert_true(v3_near(h.p, v3(0.25, 0, 2), 0) && h.p_err.z == 0);
    assert_true(v3_near(h.n, v3(0, 0, 1), 0));
    assert_true(h.u == 0.75 && h.v == 0.5);
    /* Bottom disc from below: normal -z, t = 1. */
    ray up = ray_make(v3(0.5, 0.5, -1), v3(0, 0, 1));
    assert_true(cone_intersect(&up, 1, 0.5, 2, true, INFINITY, &h));
    assert_int_equal(h.part, 1);
    assert_true(h.t == 1);
    assert_true(v3_near(h.n, v3(0, 0, -1), 0));
    /* Uncapped, the downward ray enters through the open top and, as the
     * frustum widens below, leaves through the open bottom without touching
     * the wall. */
    assert_false(cone_intersect(&down, 1, 0.5, 2, false, INFINITY, &h));
}

static void test_cone_pointed_end_is_an_apex_without_cap(void **state)
{
    (void)state;
    /* r_top = 0 is the apex (0,0,1): no top disc. Straight down the axis,
     * capped, the ray passes the apex (a point, missed) and meets the bottom
     * disc from inside at z = 0 (t = 3). 2e-4 off the axis it meets the side
     * where r(z) = 1 - z = 2e-4, at t = 3 - z = 2 + 2e-4, with the outward
     * normal (1, 0, 1)/sqrt 2 of the 45-degree wall. */
    ray r = ray_make(v3(0, 0, 3), v3(0, 0, -1));
    shape_hit h;
    assert_true(cone_intersect(&r, 1, 0, 1, true, INFINITY, &h));
    assert_int_equal(h.part, 1);
    assert_true(h.t == 3);
    ray off = ray_make(v3(2e-4, 0, 3), v3(0, 0, -1));
    assert_true(cone_intersect(&off, 1, 0, 1, true, INFINITY, &h));
    assert_int_equal(h.part, 0);
    assert_true(near_rel(h.t, 2 + 2e-4, 1e-12, 0));
    assert_true(v3_near(h.n, v3(sqrt(0.5), 0, sqrt(0.5)), 1e-9));
    /* Just above the apex nothing is left of the cone. */
    ray above = ray_make(v3(-3, 0, 1 + 1e-9), v3(1, 0, 0));
    assert_false(cone_intersect(&above, 1, 0, 1, true, INFINITY, &h));
    /* Bounds are the surface's own: the wider end's radius. */
    aabb b = cone_bounds(0, 0.5, 2);
    assert_true(v3_near(b.lo, v3(-0.5, -0.5, 0), 0) && v3_near(b.hi, v3(0.5, 0.5, 2), 0));
    /* Both radii 0: a line, never hit. */
    ray across = ray_make(v3(-3, 0, 0.5), v3(1, 0, 0));
    assert_false(cone_intersect(&across, 0, 0, 1, true, INFINITY, &h));
}

static void test_cone_with_equal_radii_matches_cylinder(void **state)
{
    (void)state;
    /* Same surface, different formulas: t within 1e-12 relative (both
     * carry the ray point's error from up to 100 units away), same part. */
    test_rng rng = {17};
    int hits = 0;
    for (int i = 0; i < 20000; i++) {
        vec3 org = v3_madd(v3(0, 0, 0.5), rng_unit_vector(&rng), rng_log(&rng, 0.3, 2));
        vec3 target = rng_in_box(&rng, cylinder_bounds());
        ray r = ray_make(org, v3_scale(v3_sub(target, org), rng_log(&rng, -3, 3)));
        shape_hit hc, hk;
        bool a = cylinder_intersect(&r, true, INFINITY, &hc);
        bool b = cone_intersect(&r, 1, 1, 1, true, INFINITY, &hk);
        assert_int_equal(a, b);
        if (!a)
            continue;
        hits++;
        assert_true(near_rel(hc.t, hk.t, 1e-12, 0));
        assert_int_equal(hc.part, hk.part);
        assert_true(v3_near(hc.n, hk.n, 1e-9));
    }
    assert_true(hits > 5000);
}

static void test_cone_ray_from_inside_hits_wall_outward(void **state)
{
    (void)state;
    /* From (0,0,1) along +y: r(1) = 0.75, t = 0.75 for |d| = 1. */
    ray r = ray_make(v3(0, 0, 1), v3(0, 1, 0));
    shape_hit h;
    assert_true(cone_intersect(&r, 1, 0.5, 2, true, INFINITY, &h));
    assert_int_equal(h.part, 0);
    assert_true(h.t == 0.75);
    assert_true(h.n.y > 0 && h.n.z > 0);
}

static void test_cone_bad_parameters_and_nan_miss(void **state)
{
    (void)state;
    ray r = ray_make(v3(-3, 0, 0.5), v3(1, 0, 0));
    shape_hit h = {.t = 4};
    assert_false(cone_intersect(&r, 1, 1, 0, true, INFINITY, &h));
    assert_false(cone_intersect(&r, 1, 1, -1, true, INFINITY, &h));
    assert_false(cone_intersect(&r, 1, 1, NAN, true, INFINITY, &h));
    assert_false(cone_intersect(&r, NAN, 1, 1, true, INFINITY, &h));
    assert_false(cone_intersect(&r, 1, INFINITY, 1, true, INFINITY, &h));
    assert_false(cone_intersect(&r, -1, 1, 1, true, INFINITY, &h)); /* a negative radius */
    assert_false(cone_intersect(&r, 1, -1e-300, 1, true, INFINITY, &h));
    ray nan = ray_make(v3(-3, NAN, 0.5), v3(1, 0, 0));
    assert_false(cone_intersect(&nan, 1, 1, 1, true, INFINITY, &h));
    assert_false(cone_intersect(&r, 1, 1, 1, true, 2, &h)); /* t = 2, exclusive */
    assert_true(h.t == 4);
    aabb e = cone_bounds(1, 1, 0);
    assert_true(e.lo.x > e.hi.x); /* empty */
    e = cone_bounds(-1, 0, 1);
    assert_true(e.lo.x > e.hi.x);
}

static bool cone_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    const cone_params *c = ctx;
    return cone_intersect(r, c->r0, c->r1, c->h, c->capped, t_max, hit);
}

static void test_cone_capped_spawned_rays_never_self_intersect(void **state)
{
    (void)state;
    const cone_params ps[3] = {{1, 0.5, 2, true}, {0, 1, 1, true}, {0.3, 2, 0.5, true}};
    for (int i = 0; i < 3; i++) {
        spawn_stats st = {0};
        spawn_test(cone_fn, &ps[i], cone_bounds(ps[i].r0, ps[i].r1, ps[i].h), SPAWN_CLOSED, 40 + i, 50000, &st);
        spawn_report("capped cone", &st);
        assert_true(st.front_hits > 5000);
        assert_int_equal(st.reflect_rehits, 0);
        assert_int_equal(st.through_fail, 0);
        assert_int_equal(st.inward_fail, 0);
    }
}

static void test_cone_open_reflections_never_self_intersect(void **state)
{
    (void)state;
    const cone_params p = {1, 0.25, 1.5, false};
    spawn_stats st = {0};
    spawn_test(cone_fn, &p, cone_bounds(p.r0, p.r1, p.h), SPAWN_OPEN, 50, 50000, &st);
    spawn_report("open cone", &st);
    assert_true(st.front_hits > 5000);
    assert_int_equal(st.reflect_rehits, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cone_axis_ray_hits_side_exactly_with_tilted_normal),
        cmocka_unit_test(test_cone_normals_are_outward_and_perpendicular_to_generators),
        cmocka_unit_test(test_cone_caps_hit_with_part_normal_and_uv),
        cmocka_unit_test(test_cone_pointed_end_is_an_apex_without_cap),
        cmocka_unit_test(test_cone_with_equal_radii_matches_cylinder),
        cmocka_unit_test(test_cone_ray_from_inside_hits_wall_outward),
        cmocka_unit_test(test_cone_bad_parameters_and_nan_miss),
        cmocka_unit_test(test_cone_capped_spawned_rays_never_self_intersect),
        cmocka_unit_test(test_cone_open_reflections_never_self_intersect),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

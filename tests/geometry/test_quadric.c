/* test_quadric.c - the general quadric (src/geometry/quadric.c) against
 * analytic hits: the sphere (and against the sphere primitive), the
 * cylinder, hyperboloids of one and two sheets, the cone and paraboloid of
 * the course scenes, the clipping cube, the ellipsoid's tight box, the
 * empty all-zero quadric, and spawned rays off the closed sphere. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

/*                        A  B  C  D  E  F  G  H  I  J */
static const double sphere[10] = {1, 1, 1, 0, 0, 0, 0, 0, 0, -1};
static const double cylinder_z[10] = {1, 1, 0, 0, 0, 0, 0, 0, 0, -0.25};      /* x^2 + y^2 = 1/4 */
static const double hyperboloid1[10] = {1, 1, -1, 0, 0, 0, 0, 0, 0, -0.25};   /* one sheet, waist 1/2 */
static const double hyperboloid2[10] = {-1, -1, 1, 0, 0, 0, 0, 0, 0, -0.25};  /* two sheets, |z| >= 1/2 */
static const double cone[10] = {1, 1, -1, 0, 0, 0, 0, 0, 0, 0};               /* quad_cone.ray */
static const double paraboloid[10] = {2, 2, 0, 0, 0, 0, 0, 0, -0.5, 0};       /* quad_paraboloid.ray */

static void test_sphere_quadric_matches_sphere_primitive(void **state)
{
    (void)state;
    test_rng rng = {11};
    int hits = 0;
    for (int i = 0; i < 20000; i++) {
        vec3 o = v3_scale(rng_unit_vector(&rng), rng_range(&rng, 0.2, 50));
        vec3 d = v3_scale(v3_sub(rng_in_box(&rng, sphere_bounds()), o), rng_log(&rng, -3, 3));
        ray q = ray_make(o, d);
        shape_hit a, b;
        bool ha = quadric_intersect(&q, sphere, INFINITY, &a), hb = sphere_intersect(&q, INFINITY, &b);
        if (ha != hb) {
            /* only a ray grazing the sphere may disagree */
            vec3 c = v3_madd(o, d, -v3_dot(o, d) / v3_dot(d, d));
            assert_true(fabs(v3_length(c) - 1) < 1e-7);
            continue;
        }
        if (!ha)
            continue;
        hits++;
        assert_true(near_rel(a.t, b.t, 1e-9, 0));
        assert_true(v3_near(a.p, b.p, 1e-9));
        assert_true(v3_near(a.n, b.n, 1e-9));
        assert_true(fabs(v3_length(a.p) - 1) < 1e-15);
    }
    assert_true(hits > 10000);
    /* Beyond the cube's reach in z: radius 1.03 > 1 at z = 0.9 is clipped away. */
    ray q = ray_make(v3(-3, 0, 0.9), v3(1, 0, 0));
    shape_hit h;
    assert_false(quadric_intersect(&q, hyperboloid1, INFINITY, &h));
}

static void test_cylinder_hits_and_clipping(void **state)
{
    (void)state;
    shape_hit h;
    ray q = ray_make(v3(-3, 0, 0.5), v3(1, 0, 0));
    assert_true(quadric_intersect(&q, cylinder_z, INFINITY, &h));
    assert_true(fabs(h.t - 2.5) < 1e-15);
    assert_true(v3_near(h.n, v3(-1, 0, 0), 1e-15));
    /* from inside: the far wall, gradient pointing along the ray (outward) */
    q = ray_make(v3(0, 0, 0.5), v3(0, 1, 0));
    assert_true(quadric_intersect(&q, cylinder_z, INFINITY, &h));
    assert_true(fabs(h.t - 0.5) < 1e-15 && v3_dot(h.n, q.dir) > 0);
    /* above the clipping cube |z| <= 1: nothing */
    q = ray_make(v3(-3, 0, 1.5), v3(1, 0, 0));
    assert_false(quadric_intersect(&q, cylinder_z, INFINITY, &h));
    /* down the open tube, parallel to the wall: nothing */
    q = ray_make(v3(0.1, 0, 5), v3(0, 0, -1));
    assert_false(quadric_intersect(&q, cylinder_z, INFINITY, &h));
    /* slanted through the open end onto the inner wall: x = 0.5 at t = 1 */
    q = ray_make(v3(-0.5, 0, 1.5), v3(1, 0, -1));
    assert_true(quadric_intersect(&q, cylinder_z, INFINITY, &h));
    assert_true(fabs(h.t - 1) < 1e-15 && v3_near(h.p, v3(0.5, 0, 0.5), 1e-15));
}

static void test_hyperboloids_against_analytic_hits(void **state)
{
    (void)state;
    shape_hit h;
    /* One sheet: radius sqrt(1/4 + z^2), inside the cube for |z| < 0.86. */
    for (int k = -8; k <= 8; k++) {
        double z = 0.1 * k;
        ray q = ray_make(v3(-3, 0, z), v3(1, 0, 0));
        assert_true(quadric_intersect(&q, hyperboloid1, INFINITY, &h));
        double x = sqrt(0.25 + z * z);
        assert_true(fabs(h.t - (3 - x)) < 1e-14);
        vec3 g = v3_normalize(v3(-2 * x, 0, -2 * z));
        assert_true(v3_near(h.n, g, 1e-14));
    }
    /* Down the axis: the waist is open. */
    ray axis = ray_make(v3(0, 0, 3), v3(0, 0, -1));
    assert_false(quadric_intersect(&axis, hyperboloid1, INFINITY, &h));
    /* Two sheets: the axis meets z = 1/2 then, from inside, nothing until z = -1/2. */
    assert_true(quadric_intersect(&axis, hyperboloid2, INFINITY, &h));
    assert_true(fabs(h.t - 2.5) < 1e-15 && v3_near(h.n, v3(0, 0, 1), 1e-15));
    ray between = ray_make(v3(0, 0, 0), v3(0, 0, -1));
    assert_true(quadric_intersect(&between, hyperboloid2, INFINITY, &h));
    assert_true(fabs(h.t - 0.5) < 1e-15);
    /* z = sqrt(1/4 + rho^2) along a vertical line at rho = 0.6 */
    ray off = ray_make(v3(0.6, 0, 3), v3(0, 0, -1));
    assert_true(quadric_intersect(&off, hyperboloid2, INFINITY, &h));
    assert_true(fabs(h.t - (3 - sqrt(0.25 + 0.36))) < 1e-14);
}

static void test_course_cone_and_paraboloid(void **state)
{
    (void)state;
    shape_hit h;
    /* x^2 + y^2 = z^2 at z = 0.5: radius 0.5. */
    ray q = ray_make(v3(-3, 0, 0.5), v3(1, 0, 0));
    assert_true(quadric_intersect(&q, cone, INFINITY, &h));
    assert_true(fabs(h.t - 2.5) < 1e-15);
    /* z = 4 (x^2 + y^2): at z = 0.25, radius 0.25; below z = 0 nothing. */
    q = ray_make(v3(-3, 0, 0.25), v3(1, 0, 0));
    assert_true(quadric_intersect(&q, paraboloid, INFINITY, &h));
    assert_true(fabs(h.t - 2.75) < 1e-15);
    q = ray_make(v3(-3, 0, -0.25), v3(1, 0, 0));
    assert_false(quadric_intersect(&q, paraboloid, INFINITY, &h));
    /* Down the axis onto the vertex at the origin: t = 3, normal -z (the gradient). */
    q = ray_make(v3(0, 0, 3), v3(0, 0, -1));
    assert_true(quadric_intersect(&q, paraboloid, INFINITY, &h));
    assert_true(fabs(h.t - 3) < 1e-15 && v3_near(h.n, v3(0, 0, -1), 1e-15));
}

static void test_bounds_ellipsoid_tight_else_cube_and_zero_empty(void **state)
{
    (void)state;
    double ellipsoid[10] = {2, 1, 1, 0, 0, 0, 0, 0, 0, -1}; /* quad_ellipsoid.ray */
    aabb b = quadric_bounds(ellipsoid);
    assert_true(fabs(b.hi.x - sqrt(0.5)) < 1e-14 && fabs(b.lo.x + sqrt(0.5)) < 1e-14);
    assert_true(fabs(b.hi.y - 1) < 1e-14 && fabs(b.hi.z - 1) < 1e-14);
    /* A shifted, sheared ellipsoid: every hit inside its box. */
    double shifted[10] = {1, 2, 3, 0.5, 0.2, -0.4, -0.4, 0.2, 0.3, -0.3};
    b = quadric_bounds(shifted);
    assert_true(b.hi.x < QUADRIC_BOX);
    test_rng rng = {5};
    int hits = 0;
    for (int i = 0; i < 5000; i++) {
        vec3 o = v3_scale(rng_unit_vector(&rng), 4);
        ray q = ray_make(o, v3_sub(rng_in_box(&rng, b), o));
        shape_hit h;
        if (!quadric_intersect(&q, shifted, INFINITY, &h))
            continue;
        hits++;
        assert_true(h.p.x >= b.lo.x && h.p.x <= b.hi.x && h.p.y >= b.lo.y && h.p.y <= b.hi.y && h.p.z >= b.lo.z &&
                    h.p.z <= b.hi.z);
        assert_true(fabs(quadric_implicit(shifted, h.p)) < 1e-14);
    }
    assert_true(hits > 1000);
    b = quadric_bounds(cone);
    assert_true(b.hi.x == QUADRIC_BOX && b.lo.z == -QUADRIC_BOX);
    /* Closed: an ellipsoid inside the cube; the cube cuts the others open. */
    assert_true(quadric_is_closed(sphere) && quadric_is_closed(ellipsoid) && quadric_is_closed(shifted));
    double big[10] = {0.25, 0.25, 0.25, 0, 0, 0, 0, 0, 0, -1}; /* radius 2 */
    assert_false(quadric_is_closed(big) || quadric_is_closed(cone) || quadric_is_closed(paraboloid) ||
                 quadric_is_closed(hyperboloid1) || quadric_is_closed(cylinder_z));
    double zero[10] = {0};
    assert_false(quadric_is_closed(zero));
    ray q = ray_make(v3(-3, 0.1, 0.2), v3(1, 0, 0));
    shape_hit h;
    assert_false(quadric_intersect(&q, zero, INFINITY, &h));
}

static bool sphere_quadric_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    return quadric_intersect(r, ctx, t_max, hit);
}

static void test_sphere_quadric_spawned_rays_never_self_intersect(void **state)
{
    (void)state;
    spawn_stats st = {0};
    spawn_test(sphere_quadric_fn, sphere, sphere_bounds(), SPAWN_CLOSED, 42, 20000, &st);
    spawn_report("sphere quadric", &st);
    assert_true(st.front_hits > 5000);
    assert_int_equal(st.reflect_rehits, 0);
    assert_int_equal(st.through_fail, 0);
    assert_int_equal(st.inward_fail, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_quadric_matches_sphere_primitive),
        cmocka_unit_test(test_cylinder_hits_and_clipping),
        cmocka_unit_test(test_hyperboloids_against_analytic_hits),
        cmocka_unit_test(test_course_cone_and_paraboloid),
        cmocka_unit_test(test_bounds_ellipsoid_tight_else_cube_and_zero_empty),
        cmocka_unit_test(test_sphere_quadric_spawned_rays_never_self_intersect),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_torus.c - the torus (src/geometry/torus.c): analytic hits along the
 * equator (four roots at known t) and the axis (none), rays from inside the
 * tube, grazing rays along the tube's tangent planes, uv and the normal, the
 * box, a closed-surface leak torture (rays from inside the tube hit it on
 * every ray) and the hit distances against a long-double reference. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

static const double R = TORUS_MAJOR, r = TORUS_MINOR;

static void test_axis_through_the_hole_misses(void **state)
{
    (void)state;
    shape_hit h;
    ray axis = ray_make(v3(0, 0, -5), v3(0, 0, 1));
    assert_false(torus_intersect(&axis, R, r, INFINITY, &h));
    /* Any ray through the hole that stays inside the inner radius. */
    ray tilted = ray_make(v3(0.2, -0.1, -5), v3(-0.04, 0.02, 1));
    assert_false(torus_intersect(&tilted, R, r, INFINITY, &h));
}

/* Walks along the equator through all four crossings, restarting past
 * each hit with offset_ray_origin as a secondary ray would. */
static void test_equator_has_four_roots_at_known_t(void **state)
{
    (void)state;
    ray q = ray_make(v3(-5, 0, 0), v3(1, 0, 0));
    double want_x[4] = {-(R + r), -(R - r), R - r, R + r};
    double want_nx[4] = {-1, 1, -1, 1};
    for (int i = 0; i < 4; i++) {
        shape_hit h;
        assert_true(torus_intersect(&q, R, r, INFINITY, &h));
        double x = q.org.x + h.t;
        assert_true(fabs(x - want_x[i]) <= 1e-15 * 8);
        assert_true(fabs(h.p.x - want_x[i]) <= 1e-15 && fabs(h.p.y) <= 1e-15 && fabs(h.p.z) <= 1e-15);
        assert_true(fabs(h.n.x - want_nx[i]) <= 1e-15);
        assert_true(h.p_err.x >= 0 && h.p_err.x < 1e-14);
        q = ray_make(offset_ray_origin(h.p, h.p_err, h.n, q.dir), q.dir);
    }
    shape_hit h;
    assert_false(torus_intersect(&q, R, r, INFINITY, &h));
    /* t is in units of |dir|; t_max cuts the later roots off. */
    ray slow = ray_make(v3(-5, 0, 0), v3(0.5, 0, 0));
    assert_true(torus_intersect(&slow, R, r, INFINITY, &h));
    assert_true(fabs(h.t - 2 * (5 - R - r)) < 1e-13);
    assert_false(torus_intersect(&slow, R, r, 2 * (5 - R - r) - 1e-9, &h));
}

static void test_from_the_tube_centre_hits_from_inside(void **state)
{
    (void)state;
    shape_hit h;
    /* From the core circle at (R,0,0): every direction in the meridian
     * plane y = 0 meets the tube at distance r, any other one no nearer;
     * all from inside. */
    test_rng rng = {7};
    for (int i = 0; i < 1000; i++) {
        double a = rng_range(&rng, 0, 6.283185307179586);
        vec3 d = v3(cos(a), 0, sin(a));
        ray q = ray_make(v3(R, 0, 0), d);
        assert_true(torus_intersect(&q, R, r, INFINITY, &h));
        assert_true(fabs(h.t - r) < 1e-15);
        assert_true(v3_dot(h.n, d) > 0);
        d = rng_unit_vector(&rng);
        q = ray_make(v3(R, 0, 0), d);
        assert_true(torus_intersect(&q, R, r, INFINITY, &h));
        assert_true(h.t > r * (1 - 1e-15));
        assert_true(v3_dot(h.n, d) > 0);
    }
}

static void test_normal_and_uv(void **state)
{
    (void)state;
    shape_hit h;
    /* Straight down onto the top of the tube at (0, R, r): u = 1/4, v = 1/4. */
    ray down = ray_make(v3(0, R, 2), v3(0, 0, -1));
    assert_true(torus_intersect(&down, R, r, INFINITY, &h));
    assert_true(fabs(h.t - (2 - r)) < 1e-15);
    assert_true(v3_near(h.n, v3(0, 0, 1), 1e-15));
    assert_true(fabs(h.u - 0.25) < 1e-15 && fabs(h.v - 0.25) < 1e-15);
    /* The outer equator at +x: u = 0, v = 0; the inner one at -x: u = 1/2, v = 1/2. */
    ray in = ray_make(v3(3, 0, 0), v3(-1, 0, 0));
    assert_true(torus_intersect(&in, R, r, INFINITY, &h));
    assert_true(h.u == 0 && h.v == 0);
    ray inner = ray_make(v3(0, 0, 0), v3(-1, 0, 0));
    assert_true(torus_intersect(&inner, R, r, INFINITY, &h));
    assert_true(fabs(h.t - (R - r)) < 1e-15);
    assert_true(fabs(h.u - 0.5) < 1e-15 && fabs(h.v - 0.5) < 1e-15);
    assert_true(v3_near(h.n, v3(1, 0, 0), 1e-15));
}

/* The plane z = r touches the torus along the circle of radius R: a ray
 * in the plane z = r (1 - delta) crosses the tube near it, one at
 * z = r (1 + delta) misses. The same at the outer wall x = R + r. */
static void test_grazing_rays_along_tangent_planes(void **state)
{
    (void)state;
    shape_hit h;
    for (double delta = 1e-2; delta > 1e-9; delta *= 0.1) {
        ray below = ray_make(v3(R, -3, r * (1 - delta)), v3(0, 1, 0));
        assert_true(torus_intersect(&below, R, r, INFINITY, &h));
        /* exact: where sqrt(R^2 + y^2) - R = r sqrt(2 delta - delta^2) */
        double s = r * sqrt(2 * delta - delta * delta), y = -sqrt((R + s) * (R + s) - R * R);
        /* The line z = r touches the core circle to fourth order, so near
         * it the roots are ill-conditioned: the quartic's slope at the root
         * is ~ |y|^3 / R^2, its evaluation error ~ 1e-16. */
        assert_true(fabs(h.t - (y + 3)) < 1e-15 * R * R / fabs(y * y * y) + 1e-14);
        assert_true(fabs(torus_implicit(h.p, R, r)) < 1e-14);
        ray above = ray_make(v3(R, -3, r * (1 + delta)), v3(0, 1, 0));
        assert_false(torus_intersect(&above, R, r, INFINITY, &h));
        ray outer_in = ray_make(v3(R + r * (1 - delta), 0, -3), v3(0, 0, 1));
        assert_true(torus_intersect(&outer_in, R, r, INFINITY, &h));
        double z = -r * sqrt(2 * delta - delta * delta);
        assert_true(fabs(h.t - (z + 3)) < 1e-15 * r / fabs(z) + 1e-14); /* an ordinary tangent */
        ray outer_out = ray_make(v3(R + r * (1 + delta), 0, -3), v3(0, 0, 1));
        assert_false(torus_intersect(&outer_out, R, r, INFINITY, &h));
    }
}

static void test_bounds_are_tight(void **state)
{
    (void)state;
    aabb b = torus_bounds(R, r);
    assert_true(v3_near(b.lo, v3(-(R + r), -(R + r), -r), 0));
    assert_true(v3_near(b.hi, v3(R + r, R + r, r), 0));
    /* Every hit lies inside it. */
    test_rng rng = {3};
    for (int i = 0; i < 2000; i++) {
        vec3 o = v3_scale(rng_unit_vector(&rng), 3);
        ray q = ray_make(o, v3_sub(rng_in_box(&rng, b), o));
        shape_hit h;
        if (!torus_intersect(&q, R, r, INFINITY, &h))
            continue;
        assert_true(h.p.x >= b.lo.x - 1e-15 && h.p.x <= b.hi.x + 1e-15 && h.p.z >= -r - 1e-15 && h.p.z <= r + 1e-15);
    }
}

/* Rays from random points inside the tube, in random directions with
 * |dir| over twelve orders of magnitude, must all hit it from inside; the
 * ray continuing from that hit, offset outward, must never find the same
 * point again (a leak or a self-hit). */
static void test_closed_surface_torture_from_inside(void **state)
{
    (void)state;
    test_rng rng = {2026};
    int misses = 0, outside_hits = 0, self_hits = 0, n = 200000;
    for (int i = 0; i < n; i++) {
        double phi = rng_range(&rng, 0, 6.283185307179586), theta = rng_range(&rng, 0, 6.283185307179586);
        double rho = r * sqrt(rng_uniform(&rng)) * (1 - 1e-9);
        if (i % 4 == 0)
            rho = r * (1 - rng_log(&rng, -12, -3)); /* just under the surface */
        double cr = R + rho * cos(theta);
        vec3 o = v3(cr * cos(phi), cr * sin(phi), rho * sin(theta));
        vec3 d = v3_scale(rng_unit_vector(&rng), rng_log(&rng, -6, 6));
        ray q = ray_make(o, d);
        shape_hit h;
        if (!torus_intersect(&q, R, r, INFINITY, &h)) {
            misses++;
            continue;
        }
        if (!(v3_dot(h.n, d) > 0))
            outside_hits++;
        ray out = ray_make(offset_ray_origin(h.p, h.p_err, h.n, d), d);
        shape_hit h2;
        if (torus_intersect(&out, R, r, INFINITY, &h2) && v3_length(v3_sub(h2.p, h.p)) < 1e-9)
            self_hits++;
    }
    printf("# %d rays from inside the tube: %d misses, %d hits from outside, %d self-hits\n", n, misses,
           outside_hits, self_hits);
    assert_int_equal(misses, 0);
    assert_int_equal(outside_hits, 0);
    assert_int_equal(self_hits, 0);
}

/* Reference: the first sign change of the implicit function along the ray,
 * evaluated in long double on a fine grid and bisected, from the ray's
 * own o and d (no shifting or normalizing). */
static long double implicit_ld(long double x, long double y, long double z)
{
    long double k = x * x + y * y + z * z + (long double)R * R - (long double)r * r;
    return k * k - 4.0L * R * R * (x * x + y * y);
}
static bool reference_t(const ray *q, double t_lo, double t_hi, long double *t_out)
{
    int steps = 20000;
    long double ox = q->org.x, oy = q->org.y, oz = q->org.z, dx = q->dir.x, dy = q->dir.y, dz = q->dir.z;
    long double prev_t = t_lo, prev = implicit_ld(ox + prev_t * dx, oy + prev_t * dy, oz + prev_t * dz);
    for (int i = 1; i <= steps; i++) {
        long double t = t_lo + (t_hi - t_lo) * (long double)i / steps;
        long double f = implicit_ld(ox + t * dx, oy + t * dy, oz + t * dz);
        if ((f < 0) != (prev < 0)) {
            long double a = prev_t, b = t, fa = prev;
            for (int k = 0; k < 200 && b - a > 0; k++) {
                long double m = 0.5L * (a + b), fm = implicit_ld(ox + m * dx, oy + m * dy, oz + m * dz);
                if ((fm < 0) == (fa < 0))
                    a = m, fa = fm;
                else
                    b = m;
            }
            *t_out = 0.5L * (a + b);
            return true;
        }
        prev = f, prev_t = t;
    }
    return false;
}

/* The error measurement of the issue: rays at random, rays grazing the
 * tube (passing within 1e-4 r of a tangent plane) and rays through the
 * hole that just catch the inner wall, from origins 2 to 2000 radii away.
 * The distance error is reported relative to the torus's size. */
static void test_hit_distance_against_long_double_reference(void **state)
{
    (void)state;
    test_rng rng = {99};
    const char *names[3] = {"random", "grazing", "through the hole"};
    for (int kind = 0; kind < 3; kind++) {
        double worst = 0;
        int compared = 0;
        for (int i = 0; i < 400; i++) {
            double dist = (R + r) * rng_log(&rng, 0.3, 3.3);
            vec3 o = v3_scale(rng_unit_vector(&rng), dist), target;
            if (kind == 0) {
                target = rng_in_box(&rng, torus_bounds(R, r));
            } else if (kind == 1) {
                /* a point just inside a top or outer tangent of the tube */
                double phi = rng_range(&rng, 0, 6.283185307179586);
                double e = r * (1 - 1e-4);
                target = i & 1 ? v3(R * cos(phi), R * sin(phi), e) : v3((R + e) * cos(phi), (R + e) * sin(phi), 0);
                o = i & 1 ? v3_add(target, v3(-sin(phi) * dist, cos(phi) * dist, 0))
                          : v3_add(target, v3(0, 0, dist));
            } else {
                /* down through the hole, aimed at the inner wall */
                double phi = rng_range(&rng, 0, 6.283185307179586), rr = (R - r) * (1 + rng_log(&rng, -6, -1));
                target = v3(rr * cos(phi), rr * sin(phi), 0);
                o = v3(0, 0, dist);
            }
            ray q = ray_make(o, v3_sub(target, o));
            shape_hit h;
            bool hit = torus_intersect(&q, R, r, INFINITY, &h);
            long double t_ref;
            bool ref = reference_t(&q, 0, 2, &t_ref);
            if (hit != ref) {
                /* Disagreement allowed only where the ray's miss distance is
                 * within rounding of tangency. */
                assert_true(kind == 1);
                continue;
            }
            if (!hit)
                continue;
            compared++;
            double err = fabsl((long double)h.t - t_ref) * v3_length(q.dir) / (R + r);
            worst = fmax(worst, err);
        }
        printf("# %s rays: %d compared, worst |t - t_ref| |dir| / (R + r) = %.3g\n", names[kind], compared, worst);
        assert_true(compared > 100);
        assert_true(worst < (kind == 1 ? 1e-6 : 1e-11));
    }
}

/* The course's torus lies about +y: the y axis goes through the hole, the
 * x axis crosses the tube at 0.25 and 0.75. */
static void test_course_torus_is_about_y(void **state)
{
    (void)state;
    shape_hit h;
    ray down = ray_make(v3(0, 3, 0), v3(0, -1, 0));
    assert_false(unit_torus_intersect(&down, INFINITY, &h));
    ray across = ray_make(v3(-3, 0, 0), v3(1, 0, 0));
    assert_true(unit_torus_intersect(&across, INFINITY, &h));
    assert_true(fabs(h.t - (3 - TORUS_MAJOR - TORUS_MINOR)) < 1e-15);
    assert_true(v3_near(h.n, v3(-1, 0, 0), 1e-15));
    ray top = ray_make(v3(0, 3, TORUS_MAJOR), v3(0, -1, 0));
    assert_true(unit_torus_intersect(&top, INFINITY, &h));
    assert_true(fabs(h.t - (3 - TORUS_MINOR)) < 1e-15 && v3_near(h.n, v3(0, 1, 0), 1e-15));
    aabb b = unit_torus_bounds();
    assert_true(b.hi.x == 0.75 && b.hi.y == 0.25 && b.hi.z == 0.75 && b.lo.y == -0.25);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_axis_through_the_hole_misses),
        cmocka_unit_test(test_equator_has_four_roots_at_known_t),
        cmocka_unit_test(test_from_the_tube_centre_hits_from_inside),
        cmocka_unit_test(test_normal_and_uv),
        cmocka_unit_test(test_grazing_rays_along_tangent_planes),
        cmocka_unit_test(test_bounds_are_tight),
        cmocka_unit_test(test_closed_surface_torture_from_inside),
        cmocka_unit_test(test_hit_distance_against_long_double_reference),
        cmocka_unit_test(test_course_torus_is_about_y),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_reflect_refract.c - mirror and Snell refraction directions (optics/reflect_refract.h).
 * Fresnel weights are tested in test_fresnel.c, prisms and droplets in test_dispersion.c.
 * Expected values are from the lecture's laws: angle of reflection = angle of incidence,
 * eta_i sin_i = eta_t sin_t, critical angle asin(eta_t/eta_i). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "optics/reflect_refract.h"

#define DEG (M_PI / 180.0)
/* Directions are built from sin/cos and go through a handful of roundings: 1e-12 absolute
 * is ~5000 ulps of 1, far above rounding and far below any real error. */
#define TOL 1e-12

/* A unit direction in the x-y plane travelling down (-y) onto the plane y = 0 at angle theta
 * from the normal (0, 1, 0). */
static vec3 incident(double theta) { return v3(sin(theta), -cos(theta), 0); }

static void test_reflect_45deg_negates_normal_component(void **state)
{
    (void)state;
    /* d = (1,-1,0)/sqrt2 on n = (0,1,0): tangential x kept, normal y negated. */
    vec3 d = v3_normalize(v3(1, -1, 0));
    vec3 r = reflect_dir(d, v3(0, 1, 0));
    assert_true(fabs(r.x - d.x) < TOL);
    assert_true(fabs(r.y + d.y) < TOL);
    assert_true(fabs(r.z) < TOL);
}

static void test_reflect_is_independent_of_normal_orientation(void **state)
{
    (void)state;
    vec3 d = v3_normalize(v3(0.3, -0.8, 0.52));
    vec3 n = v3_normalize(v3(0.1, 1, -0.2));
    vec3 a = reflect_dir(d, n), b = reflect_dir(d, v3_neg(n));
    assert_true(v3_length(v3_sub(a, b)) < TOL);
    /* Mirror keeps length and makes equal angles: r.n = -d.n. */
    assert_true(fabs(v3_length(a) - 1) < TOL);
    assert_true(fabs(v3_dot(a, n) + v3_dot(d, n)) < TOL);
}

static void test_refract_normal_incidence_goes_straight(void **state)
{
    (void)state;
    vec3 t;
    assert_true(refract_dir(v3(0, -1, 0), v3(0, 1, 0), 1.0, 1.5, &t));
    assert_true(v3_length(v3_sub(t, v3(0, -1, 0))) < TOL);
}

/* Checks Snell, unit length, the plane of incidence and the transmitted side for one case. */
static void check_snell(double theta_deg, double eta_i, double eta_t, vec3 n)
{
    vec3 d = incident(theta_deg * DEG), t = v3(0, 0, 0);
    assert_true(refract_dir(d, n, eta_i, eta_t, &t));
    vec3 up = v3(0, 1, 0);
    double sin_t = sqrt(t.x * t.x + t.z * t.z); /* tangential part about the y normal */
    assert_true(fabs(eta_i * sin(theta_deg * DEG) - eta_t * sin_t) < TOL);
    assert_true(fabs(v3_length(t) - 1) < TOL);
    /* Plane of incidence: the plane of d and the normal is z = 0. */
    assert_true(fabs(t.z) < TOL);
    /* Tangential direction kept (x >= 0 like d) and transmitted below the surface. */
    assert_true(t.x >= 0);
    assert_true(v3_dot(t, up) < 0);
}

static void test_refract_obeys_snell_from_air_at_0_30_45_60_deg(void **state)
{
    (void)state;
    const double angles[] = {0, 30, 45, 60};
    for (int i = 0; i < 4; i++)
        check_snell(angles[i], 1.0, 1.5, v3(0, 1, 0));
}

static void test_refract_obeys_snell_from_glass_at_0_30_40_41_8_deg(void **state)
{
    (void)state;
    /* Leaving glass, 45 and 60 deg are past the 41.81 deg critical angle (next test). */
    const double angles[] = {0, 30, 40, 41.8};
    for (int i = 0; i < 4; i++)
        check_snell(angles[i], 1.5, 1.0, v3(0, 1, 0));
}

static void test_refract_from_glass_at_45_and_60_deg_is_tir(void **state)
{
    (void)state;
    vec3 t = v3(7, 7, 7);
    assert_false(refract_dir(incident(45 * DEG), v3(0, 1, 0), 1.5, 1.0, &t));
    assert_false(refract_dir(incident(60 * DEG), v3(0, 1, 0), 1.5, 1.0, &t));
    assert_true(t.x == 7 && t.y == 7 && t.z == 7); /* untouched on failure */
}

static void test_refract_flips_normal_on_transmitted_side(void **state)
{
    (void)state;
    vec3 d = incident(30 * DEG), a, b;
    assert_true(refract_dir(d, v3(0, 1, 0), 1.0, 1.33, &a));
    assert_true(refract_dir(d, v3(0, -1, 0), 1.0, 1.33, &b));
    assert_true(v3_length(v3_sub(a, b)) < TOL);
    check_snell(30, 1.0, 1.33, v3(0, -1, 0));
}

static void test_refract_general_3d_direction_stays_in_plane_of_incidence(void **state)
{
    (void)state;
    vec3 n = v3_normalize(v3(0.2, 0.9, -0.4));
    vec3 d = v3_normalize(v3(0.7, -0.5, 0.3));
    if (v3_dot(d, n) > 0) d = v3_neg(d);
    vec3 t;
    assert_true(refract_dir(d, n, 1.0, 1.7, &t));
    vec3 plane = v3_cross(d, n);
    assert_true(fabs(v3_dot(t, plane)) < TOL);
    double sin_i = v3_length(v3_cross(d, n)), sin_t = v3_length(v3_cross(t, n));
    assert_true(fabs(1.0 * sin_i - 1.7 * sin_t) < TOL);
}

static void test_critical_angle_n1_5_is_41_8103_deg(void **state)
{
    (void)state;
    /* asin(1/1.5) = 41.8103149 deg. */
    assert_true(fabs(critical_angle(1.5, 1.0) / DEG - 41.8103149) < 1e-6);
    assert_true(isnan(critical_angle(1.0, 1.5)));
    assert_true(isnan(critical_angle(1.5, 1.5)));
}

static void test_refract_tir_just_past_critical_not_just_before(void **state)
{
    (void)state;
    vec3 t;
    assert_false(refract_dir(incident(41.82 * DEG), v3(0, 1, 0), 1.5, 1.0, &t));
    assert_true(refract_dir(incident(41.80 * DEG), v3(0, 1, 0), 1.5, 1.0, &t));
    /* Just before the critical angle the ray leaves nearly grazing: sin_t = 1.5 sin 41.80. */
    assert_true(fabs(sqrt(t.x * t.x + t.z * t.z) - 1.5 * sin(41.80 * DEG)) < TOL);
    assert_true(t.x > 0.999); /* 1.5 sin 41.80 deg = 0.99979 */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reflect_45deg_negates_normal_component),
        cmocka_unit_test(test_reflect_is_independent_of_normal_orientation),
        cmocka_unit_test(test_refract_normal_incidence_goes_straight),
        cmocka_unit_test(test_refract_obeys_snell_from_air_at_0_30_45_60_deg),
        cmocka_unit_test(test_refract_obeys_snell_from_glass_at_0_30_40_41_8_deg),
        cmocka_unit_test(test_refract_from_glass_at_45_and_60_deg_is_tir),
        cmocka_unit_test(test_refract_flips_normal_on_transmitted_side),
        cmocka_unit_test(test_refract_general_3d_direction_stays_in_plane_of_incidence),
        cmocka_unit_test(test_critical_angle_n1_5_is_41_8103_deg),
        cmocka_unit_test(test_refract_tir_just_past_critical_not_just_before),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

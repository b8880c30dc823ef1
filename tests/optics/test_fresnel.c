/* test_fresnel.c - exact dielectric Fresnel and Schlick (optics/fresnel.h).
 * Directions are tested in test_reflect_refract.c. Expected values: R0 = ((n-1)/(n+1))^2,
 * Brewster tan(theta_B) = n, energy Rs + Ts = 1 with Ts = (nt ct)/(ni ci) ts^2 (Born & Wolf
 * 1.5.3), and the sine/tangent forms of the Fresnel equations as an independent check. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "optics/fresnel.h"

#define DEG (M_PI / 180.0)
/* A few roundings on O(1) quantities: 1e-12 absolute is thousands of ulps. */
#define TOL 1e-12

static void test_fresnel_normal_incidence_n1_5_is_0_04(void **state)
{
    (void)state;
    /* ((1.5 - 1)/(1.5 + 1))^2 = 0.2^2 = 0.04, from either side. */
    assert_true(fabs(fresnel_dielectric(1.0, 1.0, 1.5) - 0.04) < TOL);
    assert_true(fabs(fresnel_dielectric(1.0, 1.5, 1.0) - 0.04) < TOL);
    assert_true(fabs(fresnel_r0(1.0, 1.5) - 0.04) < TOL);
    assert_true(fabs(fresnel_schlick(1.0, 1.0, 1.5) - 0.04) < TOL);
}

static void test_fresnel_grazing_89_999_deg_tends_to_1(void **state)
{
    (void)state;
    /* Near grazing, c = cos 89.999 = 1.745e-5 and 1 - R ~ 2c (1/(n ct) + n/ct) with
     * ct = sqrt(1 - 1/n^2) = 0.745: about 1.0e-4. */
    double c = cos(89.999 * DEG);
    double r = fresnel_dielectric(c, 1.0, 1.5);
    assert_true(r < 1.0);
    assert_true(1.0 - r < 2e-4);
    assert_true(1.0 - r > 5e-5);
}

static void test_fresnel_matches_sine_tangent_form(void **state)
{
    (void)state;
    /* Rs = sin^2(i - t)/sin^2(i + t), Rp = tan^2(i - t)/tan^2(i + t), t from Snell. */
    for (int k = 1; k < 89; k++) {
        double ti = k * DEG, tt = asin(sin(ti) / 1.5);
        double rs = pow(sin(ti - tt) / sin(ti + tt), 2), rp = pow(tan(ti - tt) / tan(ti + tt), 2);
        assert_true(fabs(fresnel_dielectric(cos(ti), 1.0, 1.5) - 0.5 * (rs + rp)) < 1e-11);
    }
}

static void test_fresnel_energy_rs_ts_and_rp_tp_sum_to_1(void **state)
{
    (void)state;
    const double pairs[3][2] = {{1.0, 1.5}, {1.5, 1.0}, {1.33, 2.42}};
    for (int p = 0; p < 3; p++) {
        double ni = pairs[p][0], nt = pairs[p][1];
        for (int k = 0; k < 90; k++) {
            double ci = cos(k * DEG), rs, rp, ts, tp, ct;
            if (!fresnel_amplitudes(ci, ni, nt, &rs, &rp, &ts, &tp, &ct)) {
                assert_true(ni > nt); /* TIR only leaving the denser medium */
                assert_true(fresnel_dielectric(ci, ni, nt) == 1.0);
                continue;
            }
            /* Transmitted power carries the beam-area and impedance factor (nt ct)/(ni ci). */
            double f = (nt * ct) / (ni * ci);
            assert_true(fabs(rs * rs + f * ts * ts - 1.0) < TOL);
            assert_true(fabs(rp * rp + f * tp * tp - 1.0) < TOL);
            assert_true(fabs(fresnel_dielectric(ci, ni, nt) - 0.5 * (rs * rs + rp * rp)) < TOL);
        }
    }
}

static void test_fresnel_same_from_both_sides_at_conjugate_angles(void **state)
{
    (void)state;
    for (int k = 0; k < 90; k++) {
        double ti = k * DEG, tt = asin(sin(ti) / 1.5);
        double a = fresnel_dielectric(cos(ti), 1.0, 1.5);
        double b = fresnel_dielectric(cos(tt), 1.5, 1.0);
        assert_true(fabs(a - b) < 1e-11);
    }
}

static void test_fresnel_brewster_angle_atan_1_5_has_zero_rp(void **state)
{
    (void)state;
    double rs, rp;
    /* Outside: tan(theta_B) = 1.5; inside: tan(theta_B) = 1/1.5. */
    assert_true(fresnel_amplitudes(cos(atan(1.5)), 1.0, 1.5, &rs, &rp, NULL, NULL, NULL));
    assert_true(fabs(rp) < TOL);
    assert_true(rs * rs > 0.1); /* only p vanishes: Rs = 0.148 there */
    assert_true(fresnel_amplitudes(cos(atan(1 / 1.5)), 1.5, 1.0, &rs, &rp, NULL, NULL, NULL));
    assert_true(fabs(rp) < TOL);
}

static void test_fresnel_past_critical_angle_is_1(void **state)
{
    (void)state;
    /* Critical angle asin(1/1.5) = 41.81 deg. */
    assert_true(fresnel_dielectric(cos(41.82 * DEG), 1.5, 1.0) == 1.0);
    assert_true(fresnel_dielectric(cos(60 * DEG), 1.5, 1.0) == 1.0);
    assert_true(fresnel_dielectric(cos(41.80 * DEG), 1.5, 1.0) < 1.0);
    assert_true(fresnel_schlick(cos(41.82 * DEG), 1.5, 1.0) == 1.0);
    assert_false(fresnel_amplitudes(cos(50 * DEG), 1.5, 1.0, NULL, NULL, NULL, NULL, NULL));
}

static void test_schlick_within_0_03_of_exact_below_80_deg_n1_5(void **state)
{
    (void)state;
    double worst = 0;
    for (int k = 0; k < 8000; k++) { /* 0.01 deg steps over [0, 80) */
        double c = cos(k * 0.01 * DEG);
        double e = fabs(fresnel_schlick(c, 1.0, 1.5) - fresnel_dielectric(c, 1.0, 1.5));
        worst = fmax(worst, e);
    }
    print_message("Schlick vs exact, air->1.5, below 80 deg: max |dR| = %.4f\n", worst);
    assert_true(worst < 0.03);
}

static void test_schlick_leaving_glass_uses_transmitted_cosine(void **state)
{
    (void)state;
    /* Inside at theta_i, Schlick must equal Schlick outside at the conjugate angle theta_t,
     * and so be as accurate as outside whenever theta_t < 80 deg. */
    double worst = 0;
    for (int k = 0; k < 4181; k++) { /* inside angles 0 .. 41.80 deg */
        double ti = k * 0.01 * DEG, st = 1.5 * sin(ti);
        if (st >= 1) break;
        double tt = asin(st);
        double in = fresnel_schlick(cos(ti), 1.5, 1.0);
        assert_true(fabs(in - fresnel_schlick(cos(tt), 1.0, 1.5)) < 1e-10);
        if (tt < 80 * DEG)
            worst = fmax(worst, fabs(in - fresnel_dielectric(cos(ti), 1.5, 1.0)));
    }
    assert_true(worst < 0.03);
    /* Without the transmitted cosine Schlick would give 0.04 + 0.96 (1 - cos 40)^5 = 0.041
     * at 40 deg inside, against the exact 0.20. */
    double exact40 = fresnel_dielectric(cos(40 * DEG), 1.5, 1.0);
    assert_true(fabs(fresnel_schlick(cos(40 * DEG), 1.5, 1.0) - exact40) < 0.05);
    assert_true(exact40 > 0.15);
    double naive = 0.04 + 0.96 * pow(1 - cos(40 * DEG), 5);
    assert_true(fabs(naive - exact40) > 0.1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fresnel_normal_incidence_n1_5_is_0_04),
        cmocka_unit_test(test_fresnel_grazing_89_999_deg_tends_to_1),
        cmocka_unit_test(test_fresnel_matches_sine_tangent_form),
        cmocka_unit_test(test_fresnel_energy_rs_ts_and_rp_tp_sum_to_1),
        cmocka_unit_test(test_fresnel_same_from_both_sides_at_conjugate_angles),
        cmocka_unit_test(test_fresnel_brewster_angle_atan_1_5_has_zero_rp),
        cmocka_unit_test(test_fresnel_past_critical_angle_is_1),
        cmocka_unit_test(test_schlick_within_0_03_of_exact_below_80_deg_n1_5),
        cmocka_unit_test(test_schlick_leaving_glass_uses_transmitted_cosine),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

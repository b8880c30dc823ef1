/* test_spectrum.c - CIE fit, sRGB matrices, RGB -> spectrum -> RGB round trips, wavelength
 * bundles and Delta E (optics/spectrum.h). Expected values: CIE 1931 ybar peaks at 1.0 near
 * 555 nm and the three CMF integrals are equal (~106.86, equal-energy white x = y = 1/3);
 * the requirement that a non-dispersive scene look the same spectrally (Delta E76 < 1). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "optics/spectrum.h"

static void test_cie_ybar_peaks_near_1_at_555_nm(void **state)
{
    (void)state;
    double best = 0, at = 0;
    for (double l = 500; l < 620; l += 0.01) {
        double y;
        cie_xyz_bar(l, NULL, &y, NULL);
        if (y > best) { best = y; at = l; }
    }
    print_message("fitted ybar peak %.4f at %.2f nm\n", best, at);
    /* The fit's peak is 0.998 at 554.1 nm (tabulated CIE: 1.000 at 555 nm). */
    assert_true(fabs(best - 1.0) < 0.01);
    assert_true(at > 553 && at < 560);
}

static void test_cie_integrals_equal_and_near_106_9(void **state)
{
    (void)state;
    double xi, yi, zi;
    cie_xyz_bar_integrals(&xi, &yi, &zi);
    /* Midpoint rule, 0.01 nm steps: error ~ h^2 f''/24 per unit length, < 1e-6 here. */
    double sx = 0, sy = 0, sz = 0;
    const int n = 40000;
    for (int i = 0; i < n; i++) {
        double x, y, z, l = PRISM_LAMBDA_MIN + (i + 0.5) * (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / n;
        cie_xyz_bar(l, &x, &y, &z);
        sx += x; sy += y; sz += z;
    }
    double h = (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / n;
    print_message("CMF integrals 380-780: %.4f %.4f %.4f\n", xi, yi, zi);
    assert_true(fabs(sx * h - xi) < 1e-6 * xi);
    assert_true(fabs(sy * h - yi) < 1e-6 * yi);
    assert_true(fabs(sz * h - zi) < 1e-6 * zi);
    /* Tabulated CIE 1931: 106.86 each (360-830 nm); the fit should be within 2%. */
    assert_true(fabs(xi / 106.9 - 1) < 0.02 && fabs(yi / 106.9 - 1) < 0.02 && fabs(zi / 106.9 - 1) < 0.02);
    assert_true(fabs(xi / yi - 1) < 0.02 && fabs(zi / yi - 1) < 0.02);
}

static void test_srgb_matrices_are_inverse_and_white_is_d65(void **state)
{
    (void)state;
    double X, Y, Z;
    linear_srgb_to_xyz(rgb_gray(1), &X, &Y, &Z);
    /* D65 chromaticity (0.3127, 0.3290) at Y = 1: X = 0.9505, Z = 1.0891. */
    assert_true(fabs(X - 0.3127 / 0.3290) < 1e-3 && fabs(Y - 1) < 1e-6 && fabs(Z - 0.3583 / 0.3290) < 1e-3);
    rgb c = rgb_make(0.2, 0.7, 0.4);
    linear_srgb_to_xyz(c, &X, &Y, &Z);
    rgb back = xyz_to_linear_srgb(X, Y, Z);
    /* The two tables are 7-digit roundings of exact inverses. */
    assert_true(fabs(back.r - c.r) < 1e-6 && fabs(back.g - c.g) < 1e-6 && fabs(back.b - c.b) < 1e-6);
}

/* rgb -> spectrum -> bundle of n stratified wavelengths -> rgb. */
static rgb round_trip(rgb c, int n, double jitter, int kind, int basis)
{
    double lambda[4096], rad[4096];
    assert_true(n <= 4096);
    spectrum_sample_wavelengths(n, jitter, lambda);
    for (int k = 0; k < n; k++)
        rad[k] = rgb_to_spectrum_basis(c, lambda[k], kind, basis);
    return spectrum_bundle_to_rgb(lambda, rad, n);
}

static void test_equal_energy_spectrum_maps_to_white(void **state)
{
    (void)state;
    double lambda[1000], one[1000];
    spectrum_sample_wavelengths(1000, 0.5, lambda);
    for (int k = 0; k < 1000; k++) one[k] = 1.0;
    rgb w = spectrum_bundle_to_rgb(lambda, one, 1000);
    /* 1000 midpoint samples of smooth CMFs: quadrature error ~1e-6. */
    assert_true(fabs(w.r - 1) < 1e-5 && fabs(w.g - 1) < 1e-5 && fabs(w.b - 1) < 1e-5);
    rgb lit = round_trip(rgb_gray(3.0), 1000, 0.5, SPECTRUM_ILLUMINANT, SPECTRUM_BASIS_SRGB);
    assert_true(fabs(lit.r - 3) < 3e-5 && fabs(lit.g - 3) < 3e-5 && fabs(lit.b - 3) < 3e-5);
    rgb refl = round_trip(rgb_gray(1.0), 1000, 0.5, SPECTRUM_REFLECTANCE, SPECTRUM_BASIS_SRGB);
    assert_true(delta_e76(refl, rgb_gray(1)) < 1e-3);
}

static void test_white_spectrum_is_flat(void **state)
{
    (void)state;
    for (double l = PRISM_LAMBDA_MIN; l <= PRISM_LAMBDA_MAX; l += 3.7)
        assert_true(fabs(rgb_to_spectrum(rgb_gray(1), l, SPECTRUM_REFLECTANCE) - 1) < 1e-6);
}

static void test_reflectance_clamped_illuminant_not(void **state)
{
    (void)state;
    assert_true(rgb_to_spectrum(rgb_gray(2), 550, SPECTRUM_REFLECTANCE) <= 1.0);
    assert_true(fabs(rgb_to_spectrum(rgb_gray(2), 550, SPECTRUM_ILLUMINANT) - 2) < 1e-6);
    assert_true(rgb_to_spectrum(rgb_make(-1, -1, -1), 550, SPECTRUM_ILLUMINANT) == 0);
}

/* Seeded LCG (Numerical Recipes constants) so the colour set is the same everywhere. */
static double lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (*s >> 8) / 16777216.0;
}

static int colour_set(rgb *out)
{
    int n = 0;
    const double prim[9][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0, 1, 1},
                               {1, 0, 1}, {1, 1, 1}, {0.5, 0.5, 0.5}, {0.18, 0.18, 0.18}};
    for (int i = 0; i < 9; i++) out[n++] = rgb_make(prim[i][0], prim[i][1], prim[i][2]);
    out[n++] = rgb_gray(0.02);
    uint32_t s = 12345;
    for (int i = 0; i < 200; i++) {
        double r = lcg(&s), g = lcg(&s), b = lcg(&s);
        out[n++] = rgb_make(r, g, b);
    }
    return n;
}

static void measure(int basis, int n_lambda, int n_jitter, double *mean, double *max)
{
    rgb cs[256];
    int n = colour_set(cs);
    double sum = 0, mx = 0;
    for (int i = 0; i < n; i++) {
        /* Average several jittered bundles, as a renderer averages camera samples. */
        rgb acc = rgb_gray(0);
        for (int j = 0; j < n_jitter; j++)
            acc = rgb_add(acc, round_trip(cs[i], n_lambda, (j + 0.5) / n_jitter, SPECTRUM_REFLECTANCE, basis));
        double e = delta_e76(cs[i], rgb_scale(acc, 1.0 / n_jitter));
        sum += e;
        mx = fmax(mx, e);
    }
    *mean = sum / n;
    *max = mx;
}

static void test_rgb_spectrum_rgb_round_trip_delta_e_below_1(void **state)
{
    (void)state;
    double mean, max;
    measure(SPECTRUM_BASIS_SRGB, 1000, 1, &mean, &max);
    print_message("sRGB-fitted Smits basis, 1000 wavelengths: mean dE76 %.4f, max %.4f\n", mean, max);
    assert_true(mean < 1.0);
    assert_true(max < 1.0);
    /* A renderer's bundle: 8 wavelengths, 64 jittered bundles per colour. */
    measure(SPECTRUM_BASIS_SRGB, 8, 64, &mean, &max);
    print_message("sRGB-fitted Smits basis, 64 x 8 wavelengths: mean dE76 %.4f, max %.4f\n", mean, max);
    assert_true(mean < 1.0);
}

static void test_smits_published_table_misses_srgb_primaries(void **state)
{
    (void)state;
    /* Why the default basis is re-fitted: Smits' own table was made for other primaries and
     * CMFs. This documents the measured gap; it fails if the published table is mis-typed
     * so badly that it round-trips better than it can. */
    double mean, max;
    measure(SPECTRUM_BASIS_SMITS1999, 1000, 1, &mean, &max);
    print_message("Smits 1999 published table, 1000 wavelengths: mean dE76 %.4f, max %.4f\n", mean, max);
    assert_true(mean > 1.0);
    /* Its white still round-trips: it is flat to 0.08%. */
    rgb w = round_trip(rgb_gray(1), 1000, 0.5, SPECTRUM_REFLECTANCE, SPECTRUM_BASIS_SMITS1999);
    assert_true(delta_e76(w, rgb_gray(1)) < 0.1);
}

static void test_wavelength_bundle_has_one_sample_per_stratum(void **state)
{
    (void)state;
    const double jitters[] = {0.0, 0.3, 0.999999, 1.3, -0.25};
    for (int j = 0; j < 5; j++) {
        double l[16];
        spectrum_sample_wavelengths(16, jitters[j], l);
        double w = (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / 16;
        double frac = jitters[j] - floor(jitters[j]);
        for (int k = 0; k < 16; k++) {
            double lo = PRISM_LAMBDA_MIN + k * w;
            assert_true(l[k] >= lo && l[k] < lo + w);
            assert_true(fabs(l[k] - (lo + frac * w)) < 1e-9); /* one shared jitter */
        }
    }
    double a[7], b[7];
    spectrum_sample_wavelengths(7, 0.42, a);
    spectrum_sample_wavelengths(7, 0.42, b);
    for (int k = 0; k < 7; k++) assert_true(a[k] == b[k]);
    double one;
    spectrum_sample_wavelengths(1, 0.0, &one);
    assert_true(one == PRISM_LAMBDA_MIN);
}

static void test_empty_bundle_is_black(void **state)
{
    (void)state;
    rgb c = spectrum_bundle_to_rgb(NULL, NULL, 0);
    assert_true(rgb_is_black(c));
}

static void test_delta_e76_white_black_is_100_and_identity_0(void **state)
{
    (void)state;
    /* L* of white is 100, of black 0, both with a* = b* = 0. */
    assert_true(fabs(delta_e76(rgb_gray(1), rgb_gray(0)) - 100) < 1e-9);
    assert_true(delta_e76(rgb_make(0.3, 0.6, 0.1), rgb_make(0.3, 0.6, 0.1)) == 0);
    /* Mid grey: Y = 0.18 gives L* = 116 * 0.18^(1/3) - 16 = 49.50. */
    assert_true(fabs(delta_e76(rgb_gray(0.18), rgb_gray(0)) - (116 * cbrt(0.18) - 16)) < 1e-4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cie_ybar_peaks_near_1_at_555_nm),
        cmocka_unit_test(test_cie_integrals_equal_and_near_106_9),
        cmocka_unit_test(test_srgb_matrices_are_inverse_and_white_is_d65),
        cmocka_unit_test(test_equal_energy_spectrum_maps_to_white),
        cmocka_unit_test(test_white_spectrum_is_flat),
        cmocka_unit_test(test_reflectance_clamped_illuminant_not),
        cmocka_unit_test(test_rgb_spectrum_rgb_round_trip_delta_e_below_1),
        cmocka_unit_test(test_smits_published_table_misses_srgb_primaries),
        cmocka_unit_test(test_wavelength_bundle_has_one_sample_per_stratum),
        cmocka_unit_test(test_empty_bundle_is_black),
        cmocka_unit_test(test_delta_e76_white_black_is_100_and_identity_0),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

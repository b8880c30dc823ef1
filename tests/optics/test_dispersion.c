/* test_dispersion.c - index versus wavelength (optics/dispersion.h) and what it does to rays:
 * a 60 deg BK7 prism at minimum deviation and the primary and secondary rainbow of a water
 * droplet, traced with refract_dir/reflect_dir, plus Fresnel energy across a bundle.
 * Expected indices are the published catalogue values quoted at each test, not our output. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "optics/dispersion.h"
#include "optics/fresnel.h"
#include "optics/reflect_refract.h"
#include "optics/spectrum.h"

#define DEG (M_PI / 180.0)

static dispersion glass(const char *name)
{
    dispersion d;
    assert_true(dispersion_from_glass(name, &d));
    return d;
}

/* Catalogues print 5 decimals; a Sellmeier fit reproduces them to a few 1e-5. */
#define CAT_TOL 1e-4

static void check_fdc(const char *name, double nf, double nd, double nc)
{
    dispersion d = glass(name);
    double f = dispersion_index(&d, PRISM_LAMBDA_F), dd = dispersion_index(&d, PRISM_LAMBDA_D),
           c = dispersion_index(&d, PRISM_LAMBDA_C);
    print_message("%-12s nF %.6f nd %.6f nC %.6f  V_d %.3f\n", name, f, dd, c, dispersion_abbe_number(&d));
    assert_true(fabs(f - nf) < CAT_TOL);
    assert_true(fabs(dd - nd) < CAT_TOL);
    assert_true(fabs(c - nc) < CAT_TOL);
}

static void test_bk7_matches_schott_catalogue_at_f_d_c(void **state)
{
    (void)state;
    check_fdc("BK7", 1.52238, 1.51680, 1.51432); /* Schott N-BK7 data sheet */
    dispersion d = glass("BK7");
    assert_true(fabs(dispersion_abbe_number(&d) - 64.17) < 0.01); /* V_d 64.17 */
}

static void test_fused_silica_matches_malitson_at_f_d_c(void **state)
{
    (void)state;
    check_fdc("fused_silica", 1.46313, 1.45846, 1.45637); /* Malitson 1965; V_d 67.8 */
    dispersion d = glass("fused_silica");
    assert_true(fabs(dispersion_abbe_number(&d) - 67.8) < 0.05);
}

static void test_sf11_matches_schott_catalogue_at_f_d_c(void **state)
{
    (void)state;
    check_fdc("SF11", 1.80645, 1.78472, 1.77599); /* Schott SF11 data sheet, V_d 25.68 */
    dispersion d = glass("SF11");
    assert_true(fabs(dispersion_abbe_number(&d) - 25.68) < 0.01);
}

static void test_water_matches_handbook_at_20c(void **state)
{
    (void)state;
    /* Handbook values for water at 20 C relative to air: n_F 1.33712, n_D (sodium, 589.29 nm)
     * 1.33299, n_C 1.33115 (the 1.33299 usually quoted is n_D, not n_d at 587.56 nm). */
    dispersion d = glass("water");
    assert_true(fabs(dispersion_index(&d, PRISM_LAMBDA_F) - 1.33712) < CAT_TOL);
    assert_true(fabs(dispersion_index(&d, 589.29) - 1.33299) < CAT_TOL);
    assert_true(fabs(dispersion_index(&d, PRISM_LAMBDA_C) - 1.33115) < CAT_TOL);
}

static void test_diamond_nd_is_2_4175(void **state)
{
    (void)state;
    dispersion d = glass("diamond");
    double nd = dispersion_index(&d, PRISM_LAMBDA_D);
    print_message("diamond nd %.6f V_d %.2f\n", nd, dispersion_abbe_number(&d));
    assert_true(fabs(nd - 2.4175) < CAT_TOL);
}

static void test_catalogue_indices_fall_with_wavelength(void **state)
{
    (void)state;
    /* Normal dispersion: all five are transparent in the visible, so n decreases. */
    const char *names[] = {"BK7", "fused_silica", "SF11", "water", "diamond"};
    for (int g = 0; g < 5; g++) {
        dispersion d = glass(names[g]);
        double prev = INFINITY;
        for (double l = PRISM_LAMBDA_MIN; l <= PRISM_LAMBDA_MAX; l += 5) {
            double n = dispersion_index(&d, l);
            assert_true(n < prev);
            assert_true(n > 1.3 && n < 2.5);
            prev = n;
        }
    }
}

static void test_unknown_glass_is_rejected(void **state)
{
    (void)state;
    dispersion d = dispersion_constant(1.25);
    assert_false(dispersion_from_glass("unobtainium", &d));
    assert_false(dispersion_from_glass(NULL, &d));
    assert_true(d.kind == DISPERSION_NONE && d.c[0] == 1.25); /* untouched */
}

static void test_abbe_model_reproduces_nd_and_vd(void **state)
{
    (void)state;
    const double nds[] = {1.5168, 1.7847, 1.4585}, vds[] = {64.17, 25.68, 67.8};
    for (int i = 0; i < 3; i++) {
        dispersion d = dispersion_from_abbe(nds[i], vds[i]);
        /* Both conditions are solved exactly; the residue is rounding in A and B. */
        assert_true(fabs(dispersion_index(&d, PRISM_LAMBDA_D) - nds[i]) < 1e-13);
        assert_true(fabs(dispersion_abbe_number(&d) - vds[i]) < 1e-9 * vds[i]);
        assert_true(dispersion_index(&d, 400) > dispersion_index(&d, 700));
    }
    /* V_d <= 0 (or infinite) means no dispersion. */
    dispersion flat = dispersion_from_abbe(1.5, 0);
    assert_true(dispersion_index(&flat, 400) == 1.5 && dispersion_index(&flat, 700) == 1.5);
}

static void test_abbe_model_close_to_bk7_sellmeier(void **state)
{
    (void)state;
    /* A two-term Cauchy through N-BK7's n_d and V_d stays within 1e-3 of the Sellmeier over
     * 400-700 nm (Cauchy is the short-wavelength expansion of a UV resonance). */
    dispersion s = glass("BK7"), a = dispersion_from_abbe(1.51680, 64.17);
    for (double l = 400; l <= 700; l += 10)
        assert_true(fabs(dispersion_index(&s, l) - dispersion_index(&a, l)) < 1e-3);
}

static void test_cauchy_and_constant_kinds(void **state)
{
    (void)state;
    /* n = A + B/lambda^2: at 500 nm = 0.5 um, 1.5 + 0.004/0.25 = 1.516. */
    dispersion c = {DISPERSION_CAUCHY, {1.5, 0.004, 0, 0, 0, 0}};
    assert_true(fabs(dispersion_index(&c, 500) - 1.516) < 1e-14);
    dispersion k = dispersion_constant(1.7), zero = {0, {0}};
    assert_true(dispersion_index(&k, 450) == 1.7);
    assert_true(dispersion_index(&zero, 450) == 1.0);
    assert_true(isinf(dispersion_abbe_number(&k)));
}

/* ---- 60 deg prism ---- */

/* Deviation (radians) of a ray meeting face 1 of an apex-A prism of index n at angle theta
 * from the face normal, or NAN if it does not get out of face 2. 2D in the x-y plane, apex up:
 * face normals (outward) n1 = (-cos A/2, sin A/2), n2 = (cos A/2, sin A/2). */
static double prism_deviation(double theta, double apex, double n)
{
    vec3 n1 = v3(-cos(apex / 2), sin(apex / 2), 0), n2 = v3(cos(apex / 2), sin(apex / 2), 0);
    vec3 up1 = v3(sin(apex / 2), cos(apex / 2), 0); /* along face 1 towards the apex */
    vec3 d = v3_add(v3_scale(v3_neg(n1), cos(theta)), v3_scale(up1, sin(theta)));
    vec3 t, out;
    if (!refract_dir(d, n1, 1.0, n, &t))
        return NAN;
    if (!refract_dir(t, n2, n, 1.0, &out)) /* n2 faces out: refract_dir flips it */
        return NAN;
    return acos(fmax(-1.0, fmin(1.0, v3_dot(d, out))));
}

/* Golden-section search for an extremum of f over [a, b] (sign = +1 min, -1 max), after a
 * coarse scan brackets it. Returns the extreme value. */
typedef double (*scalar_fn)(double x, const void *ctx);

static double extremum(scalar_fn f, const void *ctx, double a, double b, double sign)
{
    const int n = 400;
    double best = INFINITY, bx = a;
    for (int i = 0; i <= n; i++) {
        double x = a + (b - a) * i / n, v = sign * f(x, ctx);
        if (v < best) { best = v; bx = x; }
    }
    double lo = fmax(a, bx - (b - a) / n), hi = fmin(b, bx + (b - a) / n);
    const double g = (sqrt(5.0) - 1) / 2;
    double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
    double f1 = sign * f(x1, ctx), f2 = sign * f(x2, ctx);
    for (int it = 0; it < 100; it++) {
        if (f1 < f2) { hi = x2; x2 = x1; f2 = f1; x1 = hi - g * (hi - lo); f1 = sign * f(x1, ctx); }
        else { lo = x1; x1 = x2; f1 = f2; x2 = lo + g * (hi - lo); f2 = sign * f(x2, ctx); }
    }
    return sign * fmin(fmin(f1, f2), best);
}

typedef struct { double apex, n; } prism_ctx;

static double prism_fn(double theta, const void *ctx)
{
    const prism_ctx *p = ctx;
    double dv = prism_deviation(theta, p->apex, p->n);
    return isnan(dv) ? INFINITY : dv;
}

static void test_bk7_60deg_prism_min_deviation_matches_formula(void **state)
{
    (void)state;
    dispersion bk7 = glass("BK7");
    const double lambdas[2] = {486.1, 656.3};
    double dmin[2];
    for (int i = 0; i < 2; i++) {
        prism_ctx p = {60 * DEG, dispersion_index(&bk7, lambdas[i])};
        dmin[i] = extremum(prism_fn, &p, 0, 89.9 * DEG, +1);
        /* Symmetric passage: D = 2 asin(n sin(A/2)) - A. */
        double formula = 2 * asin(p.n * sin(p.apex / 2)) - p.apex;
        print_message("BK7 prism %.1f nm: n %.5f D_min traced %.5f deg, formula %.5f deg\n",
                      lambdas[i], p.n, dmin[i] / DEG, formula / DEG);
        assert_true(fabs(dmin[i] - formula) < 0.01 * DEG);
    }
    /* Blue is bent more than red: D(486) - D(656) ~ 0.8 deg for n_F - n_C = 0.008. */
    assert_true(dmin[0] - dmin[1] > 0.5 * DEG);
}

/* ---- water droplet ---- */

typedef struct { double n; int n_reflections; } drop_ctx;

/* Angular radius of the bow (deg from the antisolar point), 180 - deviation, for a ray of
 * impact parameter b on a unit sphere, traced in the x-y plane with n_reflections inside. */
static double drop_radius(double b, const void *ctx)
{
    const drop_ctx *c = ctx;
    vec3 d = v3(1, 0, 0);
    vec3 p = v3(-sqrt(1 - b * b), b, 0); /* entry point = outward normal */
    vec3 t;
    if (!refract_dir(d, p, 1.0, c->n, &t))
        return NAN;
    for (int k = 0; k <= c->n_reflections; k++) {
        p = v3_madd(p, t, -2 * v3_dot(p, t)); /* next point of the chord on the unit circle */
        p = v3_normalize(p);
        if (k < c->n_reflections)
            t = reflect_dir(t, p);
    }
    vec3 out;
    if (!refract_dir(t, p, c->n, 1.0, &out))
        return NAN;
    return 180.0 - acos(fmax(-1.0, fmin(1.0, v3_dot(d, out)))) / DEG;
}

/* Closed form (Descartes): extremal deviation where cos i = sqrt((n^2 - 1)/(k^2 + 2k)) for k
 * reflections; deviation 180 k + 2 i - 2 (k + 1) r degrees. Returned as the bow radius. */
static double descartes_radius(double n, int k)
{
    double ci = sqrt((n * n - 1) / (k * k + 2 * k)), i = acos(ci), r = asin(sin(i) / n);
    double dev = 180.0 * k + (2 * i - 2 * (k + 1) * r) / DEG;
    return k == 1 ? 180 - dev : dev - 180;
}

static double bow(double lambda, int k)
{
    dispersion w = glass("water");
    drop_ctx c = {dispersion_index(&w, lambda), k};
    /* Primary: light fills the disk inside the bow, the bow is the largest radius. Secondary:
     * light lies outside, the bow is the smallest radius. */
    double r = extremum(drop_radius, &c, 0, 0.99999, k == 1 ? -1 : +1);
    double closed = descartes_radius(c.n, k);
    print_message("water %.1f nm n %.5f, %d reflection(s): bow %.3f deg traced, %.3f closed form\n",
                  lambda, c.n, k, r, closed);
    assert_true(fabs(r - closed) < 0.01);
    return r;
}

static void test_droplet_primary_bow_red_42_3_violet_40_6(void **state)
{
    (void)state;
    /* Textbook primary bow: 42.3 deg red, 40.6 deg violet (400 nm). With Daimon-Masumura
     * water, 42.3 is reached at the C line (656 nm, n 1.3311); at 700 nm n is 1.3302 and
     * the bow is 0.15 deg wider, still inside the 42.3 +- 0.25 band we allow there. */
    assert_true(fabs(bow(PRISM_LAMBDA_C, 1) - 42.3) < 0.1);
    assert_true(fabs(bow(700, 1) - 42.3) < 0.25);
    assert_true(fabs(bow(400, 1) - 40.6) < 0.1);
}

static void test_droplet_secondary_bow_is_50_to_54_deg_and_reversed(void **state)
{
    (void)state;
    double red = bow(700, 2), violet = bow(400, 2);
    assert_true(red > 50 && red < 54);
    assert_true(violet > 50 && violet < 54);
    assert_true(violet > red); /* colours reversed: violet outside in the secondary */
}

/* ---- energy across a wavelength bundle ---- */

static void test_fresnel_energy_conserved_at_every_bundle_wavelength(void **state)
{
    (void)state;
    const char *names[] = {"BK7", "SF11", "water"};
    double lambda[16];
    spectrum_sample_wavelengths(16, 0.37, lambda);
    for (int g = 0; g < 3; g++) {
        dispersion d = glass(names[g]);
        for (int k = 0; k < 16; k++) {
            double n = dispersion_index(&d, lambda[k]);
            for (int a = 0; a < 90; a += 7) {
                double ci = cos(a * DEG), rs, rp, ts, tp, ct;
                assert_true(fresnel_amplitudes(ci, 1.0, n, &rs, &rp, &ts, &tp, &ct));
                double f = n * ct / ci;
                double r = fresnel_dielectric(ci, 1.0, n);
                double t = 0.5 * f * (ts * ts + tp * tp); /* unpolarised transmitted power */
                assert_true(fabs(r + t - 1.0) < 1e-12);
            }
        }
        /* Dispersion shows in R: at normal incidence blue reflects more than red. */
        assert_true(fresnel_dielectric(1, 1, dispersion_index(&d, 400)) >
                    fresnel_dielectric(1, 1, dispersion_index(&d, 700)));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bk7_matches_schott_catalogue_at_f_d_c),
        cmocka_unit_test(test_fused_silica_matches_malitson_at_f_d_c),
        cmocka_unit_test(test_sf11_matches_schott_catalogue_at_f_d_c),
        cmocka_unit_test(test_water_matches_handbook_at_20c),
        cmocka_unit_test(test_diamond_nd_is_2_4175),
        cmocka_unit_test(test_catalogue_indices_fall_with_wavelength),
        cmocka_unit_test(test_unknown_glass_is_rejected),
        cmocka_unit_test(test_abbe_model_reproduces_nd_and_vd),
        cmocka_unit_test(test_abbe_model_close_to_bk7_sellmeier),
        cmocka_unit_test(test_cauchy_and_constant_kinds),
        cmocka_unit_test(test_bk7_60deg_prism_min_deviation_matches_formula),
        cmocka_unit_test(test_droplet_primary_bow_red_42_3_violet_40_6),
        cmocka_unit_test(test_droplet_secondary_bow_is_50_to_54_deg_and_reversed),
        cmocka_unit_test(test_fresnel_energy_conserved_at_every_bundle_wavelength),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

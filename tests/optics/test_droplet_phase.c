/* test_droplet_phase.c - the tabulated phase function of a water drop (optics/droplet_phase.h)
 * against geometric optics derived here independently: Descartes' minimum-deviation angles
 * found by a numerical search of the deviation formula, and van de Hulst's per-order powers
 * integrated over the impact parameter with the Fresnel equations written out again below. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "optics/dispersion.h"
#include "optics/droplet_phase.h"

#define DEG (M_PI / 180.0)

static dispersion water(void)
{
    dispersion d;
    assert_true(dispersion_from_glass("water", &d));
    return d;
}

/* Scattering angle of order p >= 1 at incidence angle ti (van de Hulst 12.2: deviation
 * 2(ti - tt) + (p - 1)(pi - 2 tt), folded onto [0, pi]). */
static double scattering_angle(double n, int p, double ti)
{
    double tt = asin(sin(ti) / n);
    double D = 2 * (ti - tt) + (p - 1) * (M_PI - 2 * tt);
    double t = fmod(D, 2 * M_PI);
    return t > M_PI ? 2 * M_PI - t : t;
}

/* Descartes' angle: the extremum of the scattering angle over the incidence angle, found by
 * a fine scan and golden-section refinement (no closed form used). */
static double descartes(double n, int p)
{
    double best = 0, best_t = 0;
    bool want_max = p == 2 ? false : true; /* primary: scattering angle has a minimum (138 deg) */
    for (int i = 1; i < 20000; i++) {
        double ti = i * (M_PI / 2) / 20000;
        double t = scattering_angle(n, p, ti);
        if (i == 1 || (want_max ? t > best : t < best))
            best = t, best_t = ti;
    }
    double a = best_t - M_PI / 40000, b = best_t + M_PI / 40000, g = (sqrt(5) - 1) / 2;
    for (int it = 0; it < 200; it++) {
        double c = b - g * (b - a), d = a + g * (b - a);
        double fc = scattering_angle(n, p, c), fd = scattering_angle(n, p, d);
        if (want_max ? fc > fd : fc < fd)
            b = d;
        else
            a = c;
    }
    return scattering_angle(n, p, 0.5 * (a + b));
}

/* Unpolarised fraction of power in order p at impact parameter b: Fresnel's equations
 * (Born & Wolf 1.5.2) for s and p separately, then averaged. */
static double order_fraction(double n, int p, double b)
{
    double ci = sqrt(fmax(0, 1 - b * b)), st = b / n, ct = sqrt(1 - st * st);
    double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
    double R[2] = {rs * rs, rp * rp}, f = 0;
    for (int k = 0; k < 2; k++)
        f += p == 0 ? R[k] : (1 - R[k]) * (1 - R[k]) * pow(R[k], p - 1);
    return f / 2;
}

/* Integral of order_fraction 2b db over [0, 1]: substitute b = sin(u) to spread the points
 * where the integrand turns steeply near grazing; Simpson's rule. */
static double order_power(double n, int p)
{
    const int N = 200000;
    double h = (M_PI / 2) / N, s = 0;
    for (int i = 0; i <= N; i++) {
        double u = i * h, b = sin(u);
        double f = order_fraction(n, p, b) * 2 * b * cos(u);
        s += f * (i == 0 || i == N ? 1 : i % 2 ? 4 : 2);
    }
    return s * h / 3;
}

static droplet_phase build(const dispersion *d, double l0, double dl, int nl, int first, int last, double sun,
                           bool absolute)
{
    droplet_phase_options o;
    droplet_phase_options_default(&o);
    o.lambda_min = l0, o.lambda_step = dl, o.n_lambda = nl;
    o.first_order = first, o.last_order = last;
    o.sun_radius = sun;
    o.absolute = absolute;
    droplet_phase dp;
    assert_true(droplet_phase_build(&dp, d, &o));
    return dp;
}

/* Angle of the largest value of the table in [lo, hi] (radians), scanned in 0.001 deg. */
static double peak(const droplet_phase *dp, double lambda, double lo, double hi)
{
    double best = -1, at = lo;
    for (double t = lo; t <= hi; t += 0.001 * DEG) {
        double v = droplet_phase_eval(dp, lambda, t);
        if (v > best)
            best = v, at = t;
    }
    return at;
}

/* The sphere's integral of the phase function, by a midpoint rule much finer than its bins. */
static double sphere_integral(const droplet_phase *dp, double lambda)
{
    const int N = 400000;
    double h = M_PI / N, s = 0;
    for (int i = 0; i < N; i++) {
        double t = (i + 0.5) * h;
        s += droplet_phase_eval(dp, lambda, t) * 2 * M_PI * sin(t) * h;
    }
    return s;
}

static void test_peaks_at_descartes_angles_per_wavelength(void **state)
{
    (void)state;
    dispersion d = water();
    droplet_phase dp = build(&d, 400, 150, 3, 0, 6, 0, false);
    for (int k = 0; k < 3; k++) {
        double lambda = 400 + 150 * k, n = dispersion_index(&d, lambda);
        double want1 = descartes(n, 2), want2 = descartes(n, 3);
        double got1 = peak(&dp, lambda, 134 * DEG, 145 * DEG);
        double got2 = peak(&dp, lambda, 120 * DEG, 133 * DEG);
        print_message("%3.0f nm n %.5f  primary bow %.3f deg (Descartes %.3f), secondary %.3f deg (%.3f)\n", lambda,
                      n, 180 - got1 / DEG, 180 - want1 / DEG, 180 - got2 / DEG, 180 - want2 / DEG);
        assert_true(fabs(got1 - want1) < 0.05 * DEG);
        assert_true(fabs(got2 - want2) < 0.05 * DEG);
        /* The closed form the module uses to place its grid agrees with the search. */
        assert_true(fabs(droplet_descartes_angle(n, 2) - want1) < 1e-6);
        assert_true(fabs(droplet_descartes_angle(n, 3) - want2) < 1e-6);
    }
    /* Dispersion: red's primary bow is the outer one (smaller scattering angle), its
     * secondary the inner one. */
    assert_true(peak(&dp, 700, 134 * DEG, 145 * DEG) < peak(&dp, 400, 134 * DEG, 145 * DEG));
    assert_true(peak(&dp, 700, 120 * DEG, 133 * DEG) > peak(&dp, 400, 120 * DEG, 133 * DEG));
    droplet_phase_free(&dp);
}

static void test_integrates_to_one(void **state)
{
    (void)state;
    dispersion d = water();
    droplet_phase_options o;
    droplet_phase_options_default(&o);
    o.sun_radius = 0.27 * DEG;
    droplet_phase dp;
    assert_true(droplet_phase_build(&dp, &d, &o));
    const double lambdas[] = {400, 550, 700, 382.5, 777.5};
    for (size_t i = 0; i < sizeof lambdas / sizeof *lambdas; i++) {
        double I = sphere_integral(&dp, lambdas[i]);
        print_message("integral over the sphere at %.1f nm: %.6f\n", lambdas[i], I);
        assert_true(fabs(I - 1) < 1e-3);
    }
    droplet_phase_free(&dp);
    /* A wide disk (its kernel applied in strided taps) and none at all. */
    const double suns[] = {3 * DEG, 0};
    for (int i = 0; i < 2; i++) {
        dp = build(&d, 550, 1, 1, 0, 6, suns[i], false);
        double I = sphere_integral(&dp, 550);
        print_message("sun radius %.1f deg: integral %.6f\n", suns[i] / DEG, I);
        assert_true(fabs(I - 1) < 1e-3);
        droplet_phase_free(&dp);
    }
}

static void test_power_per_order_matches_van_de_hulst(void **state)
{
    (void)state;
    dispersion d = water();
    double total = 0;
    for (int p = 0; p <= 6; p++) {
        droplet_phase dp = build(&d, 550, 1, 1, p, p, 0, true);
        double n = dispersion_index(&d, 550);
        double want = order_power(n, p);
        double in_table = sphere_integral(&dp, 550);
        double counted = dp.order_power[p];
        print_message("p = %d: van de Hulst %.6f, table %.6f, traced %.6f\n", p, want, in_table, counted);
        assert_true(fabs(in_table - want) < 0.01 * want);
        assert_true(fabs(counted - want) < 0.01 * want);
        total += want;
        droplet_phase_free(&dp);
    }
    /* Orders 0..6 carry all but ~5e-4 of the power (none is absorbed; the rest leaves in
     * higher orders, mostly near grazing incidence where R is large). */
    assert_true(total > 0.999 && total <= 1 + 1e-9);
}

static void test_non_dispersive_drop_has_one_bow_angle(void **state)
{
    (void)state;
    dispersion d = dispersion_constant(1.333);
    droplet_phase dp = build(&d, 400, 150, 3, 0, 6, 0.27 * DEG, false);
    double p400 = peak(&dp, 400, 134 * DEG, 145 * DEG), s400 = peak(&dp, 400, 120 * DEG, 133 * DEG);
    for (int k = 1; k < 3; k++) {
        double lambda = 400 + 150 * k;
        assert_true(peak(&dp, lambda, 134 * DEG, 145 * DEG) == p400);
        assert_true(peak(&dp, lambda, 120 * DEG, 133 * DEG) == s400);
        assert_memory_equal(droplet_phase_row(&dp, 0), droplet_phase_row(&dp, k), dp.n_bins * sizeof(float));
    }
    droplet_phase_free(&dp);
}

/* The sun's disk spreads the bow's caustic over its radius, and no further. */
static void test_sun_disk_spreads_the_caustic_over_its_radius(void **state)
{
    (void)state;
    dispersion d = water();
    droplet_phase point = build(&d, 550, 1, 1, 0, 6, 0, false);
    droplet_phase sun = build(&d, 550, 1, 1, 0, 6, 0.27 * DEG, false);
    double td = descartes(dispersion_index(&d, 550), 2);
    /* Outside the primary (smaller scattering angle) geometric optics sends no bow light. */
    double near_p = droplet_phase_eval(&point, 550, td - 0.15 * DEG);
    double near_s = droplet_phase_eval(&sun, 550, td - 0.15 * DEG);
    double far_p = droplet_phase_eval(&point, 550, td - 0.5 * DEG);
    double far_s = droplet_phase_eval(&sun, 550, td - 0.5 * DEG);
    print_message("0.15 deg outside the bow: point %.4f, sun %.4f; 0.5 deg: %.4f, %.4f\n", near_p, near_s, far_p,
                  far_s);
    assert_true(near_s > 3 * near_p);
    assert_true(fabs(far_s - far_p) < 0.01 * far_p);
    /* The peak itself is lowered: the caustic's power is spread, not lost. */
    assert_true(droplet_phase_eval(&sun, 550, td) < droplet_phase_eval(&point, 550, td));
    droplet_phase_free(&point);
    droplet_phase_free(&sun);
}

static void test_deterministic_and_rejects_bad_options(void **state)
{
    (void)state;
    dispersion d = water();
    droplet_phase a = build(&d, 550, 1, 1, 0, 6, 0.27 * DEG, false);
    droplet_phase b = build(&d, 550, 1, 1, 0, 6, 0.27 * DEG, false);
    assert_memory_equal(a.table, b.table, a.n_bins * sizeof(float));
    assert_true(droplet_phase_same(&a, &d, &b.opt));
    droplet_phase_options o = a.opt;
    o.sun_radius = 0.5 * DEG;
    assert_false(droplet_phase_same(&a, &d, &o));
    droplet_phase_free(&a);
    droplet_phase_free(&b);
    droplet_phase_options_default(&o);
    o.last_order = DROPLET_MAX_ORDER + 1;
    droplet_phase c;
    assert_false(droplet_phase_build(&c, &d, &o));
    assert_null(c.table);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_peaks_at_descartes_angles_per_wavelength),
        cmocka_unit_test(test_integrates_to_one),
        cmocka_unit_test(test_power_per_order_matches_van_de_hulst),
        cmocka_unit_test(test_non_dispersive_drop_has_one_bow_angle),
        cmocka_unit_test(test_sun_disk_spreads_the_caustic_over_its_radius),
        cmocka_unit_test(test_deterministic_and_rejects_bad_options),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

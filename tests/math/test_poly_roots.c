/* test_poly_roots.c - real roots in an interval (src/math/poly_roots.c):
 * known roots of products of linear factors, double roots (tangents),
 * clustered and wide-spread roots against a long-double reference, lowered
 * degrees, intervals that cut roots off, and Horner's error bound. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

#include "math/float_err.h"
#include "math/poly_roots.h"
#include "math/math_test_rng.h"

/* Coefficients of prod (x - r_i), expanded in long double then rounded. */
static void from_roots(const double *r, int n, double *c)
{
    long double p[5] = {1, 0, 0, 0, 0};
    for (int k = 0; k < n; k++) {
        for (int i = k + 1; i > 0; i--)
            p[i] = p[i - 1] - r[k] * p[i];
        p[0] = -r[k] * p[0];
    }
    for (int i = 0; i <= n; i++)
        c[i] = (double)p[i];
}

static void test_four_distinct_roots_found_in_order(void **state)
{
    (void)state;
    double r[4] = {4, -1, 2.5, 0.25}, c[5], x[4];
    from_roots(r, 4, c);
    int n = poly_roots_in(c, 4, -10, 10, x);
    assert_int_equal(n, 4);
    double want[4] = {-1, 0.25, 2.5, 4};
    for (int i = 0; i < 4; i++)
        assert_true(fabs(x[i] - want[i]) <= 4 * DBL_EPSILON * fabs(want[i]));
}

static void test_interval_cuts_roots_off(void **state)
{
    (void)state;
    double r[4] = {4, -1, 2.5, 0.25}, c[5], x[4];
    from_roots(r, 4, c);
    assert_int_equal(poly_roots_in(c, 4, 0, 3, x), 2);
    assert_true(fabs(x[0] - 0.25) < 1e-15 && fabs(x[1] - 2.5) < 1e-14);
    assert_int_equal(poly_roots_in(c, 4, 5, 9, x), 0);
    /* A root exactly at an end counts. */
    assert_int_equal(poly_roots_in(c, 4, 4, 9, x), 1);
    assert_true(x[0] == 4);
}

static void test_double_root_is_reported_once(void **state)
{
    (void)state;
    /* (x - 1)^2 (x - 3)(x + 2): the tangent at 1 has no sign change. */
    double r[4] = {1, 1, 3, -2}, c[5], x[4];
    from_roots(r, 4, c);
    int n = poly_roots_in(c, 4, -5, 5, x);
    assert_int_equal(n, 3);
    assert_true(fabs(x[0] + 2) < 1e-14);
    assert_true(fabs(x[1] - 1) < 1e-7); /* a double root is conditioned as sqrt(eps) */
    assert_true(fabs(x[2] - 3) < 1e-14);
    /* (x^2 + 1)(x^2 + 2) has none. */
    double none[5] = {2, 0, 3, 0, 1};
    assert_int_equal(poly_roots_in(none, 4, -100, 100, x), 0);
}

static void test_lowered_degree_and_zero_polynomial(void **state)
{
    (void)state;
    double x[4];
    double quad[5] = {-2, 0, 1, 0, 0}; /* x^2 - 2 written as a quartic */
    assert_int_equal(poly_roots_in(quad, 4, -3, 3, x), 2);
    assert_true(fabs(x[0] + sqrt(2)) < 4e-16 && fabs(x[1] - sqrt(2)) < 4e-16);
    double lin[3] = {3, -6, 0};
    assert_int_equal(poly_roots_in(lin, 2, -3, 3, x), 1);
    assert_true(x[0] == 0.5);
    double zero[5] = {0, 0, 0, 0, 0};
    assert_int_equal(poly_roots_in(zero, 4, -3, 3, x), 0);
    double constant[3] = {1, 0, 0};
    assert_int_equal(poly_roots_in(constant, 2, -3, 3, x), 0);
}

/* Random quartics with four real roots, spread over six orders of
 * magnitude or clustered within 1e-3: each root within a few times its
 * condition-number bound of the exact one. Closed-form Ferrari loses up to
 * half the digits on the clustered ones. */
static void test_random_quartics_match_their_roots(void **state)
{
    (void)state;
    uint64_t seed = 21;
    double worst = 0;
    int tested = 0;
    for (int k = 0; k < 20000; k++) {
        double r[4];
        bool cluster = k & 1;
        double centre = rng_range(&seed, -10, 10);
        for (int i = 0; i < 4; i++)
            r[i] = cluster ? centre + rng_range(&seed, -1e-3, 1e-3)
                           : copysign(pow(10, rng_range(&seed, -3, 3)), rng_range(&seed, -1, 1));
        double c[5], x[4];
        from_roots(r, 4, c);
        /* sort the roots */
        for (int i = 0; i < 4; i++)
            for (int j = i + 1; j < 4; j++)
                if (r[j] < r[i]) {
                    double t = r[i];
                    r[i] = r[j];
                    r[j] = t;
                }
        double min_gap = INFINITY;
        for (int i = 0; i < 3; i++)
            min_gap = fmin(min_gap, r[i + 1] - r[i]);
        if (min_gap < 1e-6 * (fabs(r[0]) + fabs(r[3])))
            continue; /* nearly double: covered by the tangent test */
        /* Roots the rounded coefficients cannot resolve (the polynomial
         * between two of them is below its own evaluation error) are not
         * four roots any more: skip those. */
        bool resolvable = true;
        for (int i = 0; i < 3; i++) {
            double err, mid = 0.5 * (r[i] + r[i + 1]);
            double v = poly_eval(c, 4, mid, &err);
            resolvable = resolvable && fabs(v) > 100 * err;
        }
        if (!resolvable)
            continue;
        tested++;
        int n = poly_roots_in(c, 4, -2000, 2000, x);
        assert_int_equal(n, 4);
        for (int i = 0; i < 4; i++) {
            /* Error bound of a simple root: eval error / |p'(r)|, where the
             * coefficients themselves carry a rounding each. */
            double dc[4] = {c[1], 2 * c[2], 3 * c[3], 4 * c[4]}, err;
            poly_eval(c, 4, r[i], &err);
            double bound = 4 * err / fabs(poly_eval(dc, 3, r[i], NULL)) + 4 * DBL_EPSILON * fabs(r[i]);
            double e = fabs(x[i] - r[i]);
            assert_true(e <= bound);
            worst = fmax(worst, e / bound);
        }
    }
    printf("# %d quartics: worst root error / its condition bound %.3g\n", tested, worst);
    assert_true(tested > 10000);
}

static void test_horner_error_bound_holds(void **state)
{
    (void)state;
    uint64_t seed = 5;
    for (int k = 0; k < 10000; k++) {
        double c[5];
        for (int i = 0; i < 5; i++)
            c[i] = rng_range(&seed, -10, 10);
        double x = rng_range(&seed, -3, 3), err;
        double p = poly_eval(c, 4, x, &err);
        long double ref = 0;
        for (int i = 4; i >= 0; i--)
            ref = ref * x + c[i];
        assert_true(fabsl((long double)p - ref) <= err);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_four_distinct_roots_found_in_order),
        cmocka_unit_test(test_interval_cuts_roots_off),
        cmocka_unit_test(test_double_root_is_reported_once),
        cmocka_unit_test(test_lowered_degree_and_zero_polynomial),
        cmocka_unit_test(test_random_quartics_match_their_roots),
        cmocka_unit_test(test_horner_error_bound_holds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

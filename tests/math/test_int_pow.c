/* test_int_pow.c - whole powers by multiplication (src/math/int_pow.h):
 * int_pow against libm's pow within int_pow.h's stated bound for every
 * exponent 0 .. INT_POW_MAX over many bases, special bases bit for bit,
 * and pow_whole handing every exponent int_pow does not serve to pow. */
#include <float.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "math/int_pow.h"
#include "math/math_test_rng.h"

static uint64_t bits(double x)
{
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

/* int_pow.h's bound against pow: int_pow within gamma(n - 1) of x^n, pow
 * within one ulp (2^-52 relative), so their difference within
 * (n + 1) 2^-53 of |pow| (and a little: the gamma's denominator), plus
 * one smallest subnormal a product where the power underflows. */
static void assert_within_bound(double x, unsigned n)
{
    double got = int_pow(x, n), want = pow(x, n);
    if (n <= 1) { /* 1, or 1 x: exact */
        if (bits(got) != bits(want) && !(isnan(got) && isnan(want)))
            fail_msg("int_pow(%a, %u) = %a, pow %a", x, n, got, want);
        return;
    }
    double bound = (n + 1) * 0x1.0p-53 * (1 + 0x1.0p-30) * fabs(want) + n * DBL_TRUE_MIN;
    if (!(fabs(got - want) <= bound))
        fail_msg("int_pow(%a, %u) = %a, pow %a: off by %g, bound %g", x, n, got, want, fabs(got - want), bound);
}

static void test_int_pow_within_bound_of_pow(void **state)
{
    (void)state;
    uint64_t seed = 17;
    for (unsigned n = 0; n <= INT_POW_MAX; n++) {
        /* bases whose n-th power stays normal: |log2 x| <= 1000 / n */
        double reach = 1000.0 / (n ? n : 1);
        for (int k = 0; k < 200; k++) {
            double x = exp2(rng_range(&seed, -reach, reach));
            assert_within_bound(k & 1 ? -x : x, n);
        }
        /* the Phong lobe's bases, R.V in [0, 1], underflowing for large n */
        for (int k = 0; k < 50; k++)
            assert_within_bound(rng_range(&seed, 0, 1), n);
    }
}

/* Bases whose powers pow gives exactly (or as inf, 0, NaN): int_pow the
 * same bits, signs of zeros and infinities included. */
static void test_int_pow_special_bases_exact(void **state)
{
    (void)state;
    const double bases[] = {0.0, -0.0, 1, -1, 2, -2, 0.5, -0.5, INFINITY, -INFINITY, DBL_MAX, DBL_TRUE_MIN};
    for (size_t i = 0; i < sizeof bases / sizeof bases[0]; i++)
        for (unsigned n = 0; n <= INT_POW_MAX; n++) {
            double got = int_pow(bases[i], n), want = pow(bases[i], n);
            if (bits(got) != bits(want))
                fail_msg("int_pow(%a, %u) = %a, pow %a", bases[i], n, got, want);
        }
    for (unsigned n = 1; n <= INT_POW_MAX; n++)
        assert_true(isnan(int_pow(NAN, n)));
    assert_true(int_pow(NAN, 0) == 1 && pow(NAN, 0) == 1);
}

static void test_int_pow_serves_whole_exponents_only(void **state)
{
    (void)state;
    const double yes[] = {0.0, -0.0, 1, 5, 120, 200, INT_POW_MAX};
    const double no[] = {-1, -120, 0.5, 25.6, 120.000001, INT_POW_MAX + 0.5, INT_POW_MAX + 1, 1e300,
                         DBL_TRUE_MIN, INFINITY, -INFINITY, NAN};
    for (size_t i = 0; i < sizeof yes / sizeof yes[0]; i++)
        assert_true(int_pow_serves(yes[i]));
    for (size_t i = 0; i < sizeof no / sizeof no[0]; i++)
        assert_false(int_pow_serves(no[i]));
}

/* pow_whole: int_pow's bits where it serves the exponent, pow's anywhere
 * else (negative, fractional, large, infinite and NaN exponents). */
static void test_pow_whole_chooses(void **state)
{
    (void)state;
    uint64_t seed = 5;
    const double other[] = {-1, -2, -120, -0.5, 0.5, 25.6, 120.5, INT_POW_MAX + 1, 2048, 1e300, INFINITY, -INFINITY};
    for (int k = 0; k < 2000; k++) {
        double x = rng_range(&seed, 0, 1.5);
        for (size_t i = 0; i < sizeof other / sizeof other[0]; i++)
            assert_true(bits(pow_whole(x, other[i])) == bits(pow(x, other[i])));
        assert_true(isnan(pow_whole(x, NAN)));
        unsigned n = (unsigned)(rng_next(&seed) % (INT_POW_MAX + 1));
        assert_true(bits(pow_whole(x, n)) == bits(int_pow(x, n)));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_int_pow_within_bound_of_pow),
        cmocka_unit_test(test_int_pow_special_bases_exact),
        cmocka_unit_test(test_int_pow_serves_whole_exponents_only),
        cmocka_unit_test(test_pow_whole_chooses),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

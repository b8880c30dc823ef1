/* test_color.c - rgb helpers (src/math/color.h): rgb_pow and
 * rgb_map_distinct give, bit for bit, what one call per channel gives, for
 * grey and coloured values, signed zeros, NaN and infinities, and call the
 * function once for a grey colour. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "math/color.h"

static int calls;
static double counted_pow(double x, double e)
{
    calls++;
    return pow(x, e);
}

static void assert_same_bits(double got, double want)
{
    if (memcmp(&got, &want, sizeof got) != 0)
        fail_msg("%a, want %a", got, want);
}

static void test_each_channel_as_its_own_call(void **state)
{
    (void)state;
    const double v[] = {0.7, 0.7000000000000001, 0.3, 0.0, -0.0, 1.0, 1e-300, NAN, INFINITY, -2.0, 0.95};
    const double e[] = {0.5, 1.0, 2.0, 3.0, -1.0, 12.75, 1e-9, 0.0};
    int n = (int)(sizeof v / sizeof v[0]), checked = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            for (int k = 0; k < n; k++)
                for (size_t x = 0; x < sizeof e / sizeof e[0]; x++) {
                    rgb got = rgb_pow(rgb_make(v[i], v[j], v[k]), e[x]);
                    assert_same_bits(got.r, pow(v[i], e[x]));
                    assert_same_bits(got.g, pow(v[j], e[x]));
                    assert_same_bits(got.b, pow(v[k], e[x]));
                    checked++;
                }
    assert_int_equal(checked, n * n * n * 8);
}

static void test_calls_once_per_distinct_channel(void **state)
{
    (void)state;
    calls = 0;
    rgb_map_distinct(rgb_gray(0.7), counted_pow, 2.5);
    assert_int_equal(calls, 1);
    calls = 0;
    rgb_map_distinct(rgb_make(0.7, 0.2, 0.7), counted_pow, 2.5);
    assert_int_equal(calls, 2);
    calls = 0;
    rgb_map_distinct(rgb_make(0.0, -0.0, 0.0), counted_pow, 3.0); /* -0 is not +0: pow(-0, 3) = -0 */
    assert_int_equal(calls, 2);
    assert_true(signbit(rgb_map_distinct(rgb_make(0.0, -0.0, 0.0), counted_pow, 3.0).g));
    calls = 0;
    rgb_map_distinct(rgb_make(0.1, 0.2, 0.3), counted_pow, 2.5);
    assert_int_equal(calls, 3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_channel_as_its_own_call),
        cmocka_unit_test(test_calls_once_per_distinct_channel),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

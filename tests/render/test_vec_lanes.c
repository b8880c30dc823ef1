/* test_vec_lanes.c - vec_lanes.h's one-ulp push of ray origins
 * (push_away4) against offset_frame_origin's scalar steps (float_err.h:
 * next_up where the push is positive, next_down where negative, none
 * where it is zero or NaN), bit for bit, lane by lane, on the values where
 * a step by the bit pattern goes wrong: sums of either zero, the smallest
 * subnormals, the largest finite numbers, infinities, NaNs, and ordinary
 * sums of both signs. */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "math/float_err.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include "render/vec_lanes.h"

/* Bit for bit, but any NaN for a NaN: IEEE 754 leaves a NaN result's sign
 * and payload open, and x86 passes on the first operand's, so a compiler
 * that writes p + push as push + p (Clang does) gives -NaN for NaN + -NaN. */
static bool same(double a, double b) { return (isnan(a) && isnan(b)) || memcmp(&a, &b, sizeof a) == 0; }

/* the points' and pushes' coordinates: each pair of them, and each with its
 * own negation (a sum of exactly zero), once in some lane */
static const double values[] = {0.0,      -0.0,     DBL_TRUE_MIN, -DBL_TRUE_MIN, 2 * DBL_TRUE_MIN, DBL_MIN,
                                -DBL_MIN, DBL_MAX,  -DBL_MAX,     INFINITY,      -INFINITY,        NAN,
                                -NAN,     1.0,      -1.0,         0.75,          -3.5e-7,          1e-300,
                                -1e-300,  1e300,    2.5e-16,      -2.5e-16,      123456.789,       -0.1};
enum { N_VALUES = sizeof values / sizeof values[0] };

__attribute__((target("avx2"))) static void check_lanes(const double p[3][4], const double push[3][4])
{
    v4 pl = {_mm256_loadu_pd(p[0]), _mm256_loadu_pd(p[1]), _mm256_loadu_pd(p[2])};
    v4 ol = {_mm256_loadu_pd(push[0]), _mm256_loadu_pd(push[1]), _mm256_loadu_pd(push[2])};
    v4 got = push_away4(pl, ol);
    double g[3][4];
    _mm256_storeu_pd(g[0], got.x), _mm256_storeu_pd(g[1], got.y), _mm256_storeu_pd(g[2], got.z);
    for (int j = 0; j < 4; j++) {
        /* the frame's own normal and a direction on its side: the push as it is */
        offset_frame f = {v3(p[0][j], p[1][j], p[2][j]), v3(0, 0, 0), v3(1, 1, 1),
                          v3(push[0][j], push[1][j], push[2][j])};
        vec3 want = offset_frame_origin(&f, f.n, v3(1, 1, 1));
        double w[3] = {want.x, want.y, want.z};
        for (int c = 0; c < 3; c++)
            if (!same(w[c], g[c][j]))
                fail_msg("lane %d axis %d: p %a push %a: scalar %a, lanes %a", j, c, p[c][j], push[c][j], w[c],
                         g[c][j]);
    }
}

static void test_push_away_as_scalar(void **state)
{
    (void)state;
    if (!__builtin_cpu_supports("avx2")) {
        print_message("skipped: no AVX2\n");
        skip();
    }
    int checked = 0;
    double p[3][4], push[3][4];
    for (int a = 0; a < N_VALUES; a++)
        for (int b = 0; b < N_VALUES; b++) {
            /* lane j axis c: a pair of values, the axes and lanes rotating through both orders and the
             * point's negation as the push */
            for (int j = 0; j < 4; j++)
                for (int c = 0; c < 3; c++) {
                    int q = (j + c) % 4;
                    double x = values[a], y = values[(b + 5 * j + 7 * c) % N_VALUES];
                    p[c][j] = q == 1 ? y : x;
                    push[c][j] = q == 0 ? y : q == 1 ? x : q == 2 ? -x : values[b];
                }
            check_lanes((const double(*)[4])p, (const double(*)[4])push);
            checked++;
        }
    assert_int_equal(checked, N_VALUES * N_VALUES);
}
#else
static void test_push_away_as_scalar(void **state)
{
    (void)state;
    skip();
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_push_away_as_scalar),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* int_pow.h - x^n for a whole exponent n by binary powering: the shading
 * models' integer powers (a Phong shininess, Schlick's fifth power) in a
 * few multiplications instead of a call of libm's pow.
 *
 * Rounding: x^n as any tree of its n - 1 products is within
 * gamma(n - 1) = (n-1)u / (1 - (n-1)u) of the exact power (u = 2^-53;
 * Higham, "Accuracy and Stability of Numerical Algorithms", 3.1), so at
 * most n - 1 ulps off where the result is normal; pow is within one.
 * Lane code doing the same products in the same order (whitted_lanes.c)
 * has the same bits. */
#ifndef PRISM_INT_POW_H
#define PRISM_INT_POW_H

#include <math.h>
#include <stdbool.h>

/* The largest exponent int_pow serves (its error bound grows with n). */
#define INT_POW_MAX 1024

/* Whether n is a whole number in 0 .. INT_POW_MAX (false for NaN). */
static inline bool int_pow_serves(double n) { return n >= 0 && n <= INT_POW_MAX && n == (double)(unsigned)n; }

/* x^n, right to left: r takes x^(2^k) for each set bit k of n. */
static inline double int_pow(double x, unsigned n)
{
    double r = 1;
    for (;;) {
        if (n & 1)
            r *= x;
        n >>= 1;
        if (!n)
            return r;
        x *= x;
    }
}

/* x^n: int_pow where it serves n, else pow (negative, fractional, large
 * or NaN exponents). */
static inline double pow_whole(double x, double n) { return int_pow_serves(n) ? int_pow(x, (unsigned)n) : pow(x, n); }

#endif

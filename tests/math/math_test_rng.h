/* math_test_rng.h - the math tests' random numbers: splitmix64, as in
 * tests/geometry/geom_test_util.h (math tests do not depend on the
 * geometry test helpers). */
#ifndef PRISM_MATH_TEST_RNG_H
#define PRISM_MATH_TEST_RNG_H

#include <stdint.h>

static inline uint64_t rng_next(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
/* uniform in [lo, hi) */
static inline double rng_range(uint64_t *s, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(rng_next(s) >> 11) * 0x1.0p-53);
}

#endif

/* lane_const.h - a double repeated for every SIMD lane (up to 4 of AVX2's),
 * aligned so that a packet kernel reads it as an instruction's memory
 * operand instead of broadcasting it first. */
#ifndef PRISM_LANE_CONST_H
#define PRISM_LANE_CONST_H

typedef struct {
    _Alignas(32) double v[4];
} lane_const;

static inline lane_const lane_const_of(double x)
{
    lane_const c = {{x, x, x, x}};
    return c;
}

#endif

/* color.h - linear RGB radiance and reflectance triples.
 * Kept apart from vec3 so that a colour is never added to a point by mistake.
 * Spectral quantities live in optics/spectrum.h. */
#ifndef PRISM_COLOR_H
#define PRISM_COLOR_H

#include <math.h>
#include <stdint.h>
#include <string.h>

typedef struct {
    double r, g, b;
} rgb;

static inline rgb rgb_make(double r, double g, double b) { rgb c = {r, g, b}; return c; }
static inline rgb rgb_gray(double v) { return rgb_make(v, v, v); }
static inline rgb rgb_add(rgb a, rgb b) { return rgb_make(a.r + b.r, a.g + b.g, a.b + b.b); }
static inline rgb rgb_sub(rgb a, rgb b) { return rgb_make(a.r - b.r, a.g - b.g, a.b - b.b); }
static inline rgb rgb_mul(rgb a, rgb b) { return rgb_make(a.r * b.r, a.g * b.g, a.b * b.b); }
static inline rgb rgb_scale(rgb a, double s) { return rgb_make(a.r * s, a.g * s, a.b * s); }
/* a + b*c, the shading accumulate */
static inline rgb rgb_madd(rgb a, rgb b, rgb c) { return rgb_make(a.r + b.r * c.r, a.g + b.g * c.g, a.b + b.b * c.b); }
/* fmax's result, NaN rules and order of equal zeros included, without the
 * libm call (glibc's fmax is maxsd after a NaN check). */
static inline double fmax_inline(double a, double b) { return a > b || b != b ? a : b; }
static inline double rgb_max(rgb a) { return fmax_inline(a.r, fmax_inline(a.g, a.b)); }
/* All three == 0 (either zero): without the sign bits, the bit patterns are
 * zero; a NaN or any other value leaves a bit set. One test, no branches. */
static inline int rgb_is_black(rgb a)
{
    uint64_t r, g, b;
    memcpy(&r, &a.r, sizeof r), memcpy(&g, &a.g, sizeof g), memcpy(&b, &a.b, sizeof b);
    return ((r | g | b) << 1) == 0;
}
/* f applied to each channel, once per distinct channel (by bit pattern):
 * grey colours cost one call of a libm function, with the bits of three. */
static inline int same_double_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }
static inline rgb rgb_map_distinct(rgb k, double (*f)(double, double), double e)
{
    double r = f(k.r, e);
    double g = same_double_bits(k.g, k.r) ? r : f(k.g, e);
    double b = same_double_bits(k.b, k.r) ? r : same_double_bits(k.b, k.g) ? g : f(k.b, e);
    return rgb_make(r, g, b);
}
/* k^e per channel (pow once per distinct channel). */
static inline rgb rgb_pow(rgb k, double e) { return rgb_map_distinct(k, pow, e); }

static inline double rgb_luminance(rgb a) { return 0.2126 * a.r + 0.7152 * a.g + 0.0722 * a.b; }

#endif

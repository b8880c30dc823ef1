/* float_err.h - floating-point error bounds, the replacement for a scene epsilon.
 * gamma(n) bounds the relative error of n chained roundings (Higham; pbrt-v4
 * util/float.h). A shape returns each hit point with an absolute error box;
 * offset_ray_origin moves a new ray's origin just outside that box. */
#ifndef PRISM_FLOAT_ERR_H
#define PRISM_FLOAT_ERR_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "vec3.h"

#define PRISM_MACHINE_EPS (DBL_EPSILON * 0.5)
#define PRISM_MACHINE_EPS_F (FLT_EPSILON * 0.5f)

/* Bound on |computed - exact| / |exact| after n roundings in double. */
static inline double gamma_n(int n) { return (n * PRISM_MACHINE_EPS) / (1 - n * PRISM_MACHINE_EPS); }
/* The same bound for single-precision (mesh kernel) arithmetic. */
static inline double gamma_nf(int n) { return (n * (double)PRISM_MACHINE_EPS_F) / (1 - n * (double)PRISM_MACHINE_EPS_F); }

/* nextafter(v, +-INFINITY) by the bit pattern (pbrt-v4 NextFloatUp): the
 * same results, +-0 and infinities included, without a libm call. */
static inline double next_up(double v)
{
    if (!(v < INFINITY))
        return v; /* +inf, NaN */
    if (v == 0)
        return DBL_TRUE_MIN;
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    bits = v > 0 ? bits + 1 : bits - 1;
    memcpy(&v, &bits, sizeof v);
    return v;
}
static inline double next_down(double v) { return -next_up(-v); }

/* Error box of p = o + t*d, computed in double, with o and d exact and t exact.
 * Each component: one multiply and one add, so gamma(2)*(|o| + |t d|). */
static inline vec3 err_ray_point(vec3 o, vec3 d, double t)
{
    vec3 td = v3_abs(v3_scale(d, t));
    return v3_scale(v3_add(v3_abs(o), td), gamma_n(2));
}

/* Origin for a ray leaving a surface point p (error box p_err, geometric
 * normal n, any length) in direction w. The origin is pushed along n, to the
 * side w leaves from, by the error box projected on |n|, then each
 * coordinate is rounded one ulp further away (pbrt-v4 OffsetRayOrigin). */
vec3 offset_ray_origin(vec3 p, vec3 p_err, vec3 n, vec3 w);

/* The same origins for many rays leaving one point: the push along the
 * normal (a square root and two divisions) is computed once, and each ray
 * only picks its side and rounds. offset_frame_origin(f, n, w) is
 * offset_ray_origin(p, p_err, n, w) bit for bit, for n = the frame's normal
 * or its negation (the other side's geometric normal); for any other n it
 * calls offset_ray_origin. */
typedef struct {
    vec3 p, p_err, n; /* as given to offset_frame_make */
    vec3 offset;      /* the push along +n, before the side is chosen */
} offset_frame;

static inline offset_frame offset_frame_make(vec3 p, vec3 p_err, vec3 n)
{
    offset_frame f = {p, p_err, n, {0, 0, 0}};
    double len = v3_length(n);
    len = len > DBL_MIN ? len : DBL_MIN; /* offset_ray_origin's arithmetic, step for step */
    double d = v3_dot(v3_abs(n), p_err) / len;
    d *= 2.0;
    f.offset = v3_scale(n, d / len);
    return f;
}

#if defined(__GNUC__)
__attribute__((always_inline)) /* a call passes n and w through memory: more than the work */
#endif
static inline vec3 offset_frame_origin(const offset_frame *f, vec3 n, vec3 w)
{
    vec3 offset;
    /* n is f->n or its negation bit for bit (signed zeros decide po's):
     * the bit patterns' differences are 0 or the sign bits alone. */
    const uint64_t sign = UINT64_C(1) << 63;
    uint64_t a[3], b[3];
    memcpy(a, &n, sizeof a), memcpy(b, &f->n, sizeof b);
    uint64_t dx = a[0] ^ b[0], dy = a[1] ^ b[1], dz = a[2] ^ b[2];
    if ((dx | dy | dz) == 0) {
        offset = f->offset;
    } else {
        if (((dx ^ sign) | (dy ^ sign) | (dz ^ sign)) != 0)
            return offset_ray_origin(f->p, f->p_err, n, w);
        offset = v3_neg(f->offset); /* (-n) (d / |n|), exactly */
    }
    if (v3_dot(w, n) < 0)
        offset = v3_neg(offset);
    vec3 po = v3_add(f->p, offset);
    if (offset.x > 0) po.x = next_up(po.x); else if (offset.x < 0) po.x = next_down(po.x);
    if (offset.y > 0) po.y = next_up(po.y); else if (offset.y < 0) po.y = next_down(po.y);
    if (offset.z > 0) po.z = next_up(po.z); else if (offset.z < 0) po.z = next_down(po.z);
    return po;
}

#endif

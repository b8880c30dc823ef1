/* vec3.h - 3-vectors of doubles for points, directions and normals.
 * Everything is static inline: these sit in every hot loop. Colours live in
 * color.h; single-precision kernel data lives with the BVH. */
#ifndef PRISM_VEC3_H
#define PRISM_VEC3_H

#include <math.h>

/* pi to double precision (M_PI is POSIX, not C11): the one definition. */
#define PRISM_PI 3.14159265358979323846

typedef struct {
    double x, y, z;
} vec3;

static inline vec3 v3(double x, double y, double z) { vec3 r = {x, y, z}; return r; }
static inline vec3 v3_add(vec3 a, vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline vec3 v3_sub(vec3 a, vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline vec3 v3_scale(vec3 a, double s) { return v3(a.x * s, a.y * s, a.z * s); }
/* a + b*s */
static inline vec3 v3_madd(vec3 a, vec3 b, double s) { return v3(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s); }
static inline vec3 v3_mul(vec3 a, vec3 b) { return v3(a.x * b.x, a.y * b.y, a.z * b.z); }
static inline vec3 v3_neg(vec3 a) { return v3(-a.x, -a.y, -a.z); }
static inline vec3 v3_abs(vec3 a) { return v3(fabs(a.x), fabs(a.y), fabs(a.z)); }
static inline double v3_dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline vec3 v3_cross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline double v3_length2(vec3 a) { return v3_dot(a, a); }
static inline double v3_length(vec3 a) { return sqrt(v3_dot(a, a)); }
/* Unit vector along a; a zero vector stays zero rather than becoming NaN. */
static inline vec3 v3_normalize(vec3 a)
{
    double len = v3_length(a);
    return len > 0 ? v3_scale(a, 1.0 / len) : a;
}
static inline vec3 v3_min(vec3 a, vec3 b) { return v3(fmin(a.x, b.x), fmin(a.y, b.y), fmin(a.z, b.z)); }
static inline vec3 v3_max(vec3 a, vec3 b) { return v3(fmax(a.x, b.x), fmax(a.y, b.y), fmax(a.z, b.z)); }
static inline double v3_max_component(vec3 a) { return fmax(a.x, fmax(a.y, a.z)); }
static inline double v3_get(vec3 a, int axis) { return axis == 0 ? a.x : axis == 1 ? a.y : a.z; }
static inline int v3_is_finite(vec3 a) { return isfinite(a.x) && isfinite(a.y) && isfinite(a.z); }
/* Flip n to the hemisphere of v. */
static inline vec3 v3_face_forward(vec3 n, vec3 v) { return v3_dot(n, v) < 0 ? v3_neg(n) : n; }

#endif

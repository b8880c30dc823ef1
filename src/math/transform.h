/* transform.h - affine transforms (3x4 row-major matrices with their inverses).
 * Objects are unit shapes placed by an object-to-world transform; rays are
 * taken into object space, hits brought back with their error bounds. */
#ifndef PRISM_TRANSFORM_H
#define PRISM_TRANSFORM_H

#include <stdbool.h>

#include "ray.h"
#include "vec3.h"

typedef struct {
    double m[3][4]; /* row-major; implicit last row (0 0 0 1); column 3 is translation */
} affine;

typedef struct {
    affine fwd; /* object -> world */
    affine inv; /* world -> object */
} transform;

affine affine_identity(void);
affine affine_mul(const affine *a, const affine *b); /* a * b: b applies first */
/* false when m is singular or not finite (a degenerate scale, say). */
bool affine_invert(const affine *m, affine *out);

static inline vec3 affine_point(const affine *a, vec3 p)
{
    return v3(a->m[0][0] * p.x + a->m[0][1] * p.y + a->m[0][2] * p.z + a->m[0][3],
              a->m[1][0] * p.x + a->m[1][1] * p.y + a->m[1][2] * p.z + a->m[1][3],
              a->m[2][0] * p.x + a->m[2][1] * p.y + a->m[2][2] * p.z + a->m[2][3]);
}
static inline vec3 affine_vector(const affine *a, vec3 v)
{
    return v3(a->m[0][0] * v.x + a->m[0][1] * v.y + a->m[0][2] * v.z,
              a->m[1][0] * v.x + a->m[1][1] * v.y + a->m[1][2] * v.z,
              a->m[2][0] * v.x + a->m[2][1] * v.y + a->m[2][2] * v.z);
}
/* Absolute error of affine_point(a, p) for p carrying error p_err
 * (pbrt-v4 Transform::operator()(Point3fi)). */
vec3 affine_point_error(const affine *a, vec3 p, vec3 p_err);

transform xf_identity(void);
transform xf_translate(vec3 d);
transform xf_scale(vec3 s); /* identity with a warning-free zero check left to callers */
transform xf_rotate(vec3 axis, double radians); /* right-handed about the normalized axis */
/* From a full matrix given by rows (the .ray `transform` form); false if singular. */
bool xf_from_affine(const affine *m, transform *out);
transform xf_compose(const transform *parent, const transform *child); /* parent * child */

static inline vec3 xf_point(const transform *t, vec3 p) { return affine_point(&t->fwd, p); }
static inline vec3 xf_vector(const transform *t, vec3 v) { return affine_vector(&t->fwd, v); }
/* Normals transform by the inverse transpose. Result is not normalized. */
static inline vec3 xf_normal(const transform *t, vec3 n)
{
    const affine *i = &t->inv;
    return v3(i->m[0][0] * n.x + i->m[1][0] * n.y + i->m[2][0] * n.z,
              i->m[0][1] * n.x + i->m[1][1] * n.y + i->m[2][1] * n.z,
              i->m[0][2] * n.x + i->m[1][2] * n.y + i->m[2][2] * n.z);
}
/* World ray into object space; t is preserved (dir is not renormalized). */
static inline ray xf_ray_to_object(const transform *t, const ray *r)
{
    return ray_make(affine_point(&t->inv, r->org), affine_vector(&t->inv, r->dir));
}

#endif

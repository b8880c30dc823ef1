/* ray.h - a ray org + t*dir. dir need not be unit length: object-space rays
 * keep the world t, so t is measured in units of |dir|. The valid interval
 * (0, t_max) travels beside the ray, as in pbrt. */
#ifndef PRISM_RAY_H
#define PRISM_RAY_H

#include "vec3.h"

typedef struct {
    vec3 org;
    vec3 dir;
} ray;

static inline ray ray_make(vec3 org, vec3 dir) { ray r = {org, dir}; return r; }
static inline vec3 ray_at(const ray *r, double t) { return v3_madd(r->org, r->dir, t); }

#endif

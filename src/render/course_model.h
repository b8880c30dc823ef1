/* course_model.h - the course renderer's rules, where they part from the
 * physically based ones (docs/scene-format.md, "Renderer semantics", where
 * each rule's evidence against the course's images is). A material chooses
 * them by its shading model (SHADING_COURSE, the default of .ray files);
 * the physical path never calls these hooks. */
#ifndef PRISM_COURSE_MODEL_H
#define PRISM_COURSE_MODEL_H

#include <stdbool.h>

#include "../geometry/shape.h"
#include "../math/color.h"
#include "../math/ray.h"
#include "../scene/scene.h"
#include "scene_trace.h"
#include "surface_side.h"

/* Visibility of back faces: eye and mirror rays do not see a mesh from
 * behind; refracted rays see a transmissive mesh from inside. */
bool course_sees(const scene *s, const surface_hit *h, vec3 dir, ray_kind kind);

/* Which side a ray arrives from and the normals to shade with: the side is
 * decided by the course's shading normal (a smooth mesh's raw interpolated
 * normal, the cone top cap's normal along the ray); an open surface is
 * always entered; a surface seen from behind that normal is unlit if
 * opaque; a flat-shaded triangle is lit with its own normal; no kr from
 * inside; TIR off a mesh stays in the mesh's medium. */
void course_side(const scene *s, const surface_interaction *si, vec3 dir, surface_side *out);

/* Radiance env leaving the scene from inside a kt^distance medium: the
 * course weights it by kt^-1 (its miss distance -1). */
rgb course_escape(rgb env, rgb kt);

/* The course's cone test: the first crossing of the side wall along the
 * whole line that lies within 0 <= z <= height decides; behind the origin
 * (or none) the cone is missed, caps included. */
bool course_cone_intersect(const object *o, const ray *r, double t_max, shape_hit *hit);

/* The course's cone side shading normal (x, y, -2 r(z) r'(z)) at object
 * point p, unnormalized. */
vec3 course_cone_normal(const object *o, vec3 p);

#endif

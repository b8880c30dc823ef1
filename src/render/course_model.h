/* course_model.h - the course renderer's rules, where they part from the
 * physically based ones (docs/scene-format.md, "Renderer semantics", where
 * each rule's evidence against the course's images is). A material chooses
 * them by its shading model (SHADING_COURSE, the default of .ray files);
 * the physical path never calls these hooks. */
#ifndef PRISM_COURSE_MODEL_H
#define PRISM_COURSE_MODEL_H

#include <stdbool.h>

#include "../accel/mesh_bvh.h"
#include "../geometry/shape.h"
#include "../math/color.h"
#include "../math/ray.h"
#include "../scene/scene.h"
#include "scene_trace.h"
#include "surface_side.h"

/* Visibility of back faces: eye and mirror rays do not see a mesh from
 * behind; refracted rays see a transmissive mesh from inside. (Inline: the
 * eye packets ask it for every mesh hit.) */
static inline bool course_sees(const scene *s, const surface_hit *h, vec3 dir, ray_kind kind)
{
    /* Shadow rays (scene_shadow) are blocked from both sides, and analytic
     * shapes are seen from both sides by every ray. */
    const object *o = &s->objects[h->object];
    if (o->kind != OBJ_MESH || v3_dot(dir, h->ng) <= 0)
        return true;
    /* A ray inside a transmissive mesh must meet the faces it leaves by. */
    return kind == RAY_REFRACTED && material_is_transmissive(&s->materials[o->material]);
}
/* Whether course_sees can hide o's faces at all (only meshes' back faces). */
static inline bool course_may_hide(const object *o) { return o->kind == OBJ_MESH; }

/* Which side a ray arrives from and the normals to shade with: the side is
 * decided by the course's shading normal (a smooth mesh's raw interpolated
 * normal, the cone top cap's normal along the ray); an open surface is
 * always entered; a surface seen from behind that normal is unlit if
 * opaque; a flat-shaded triangle is lit with its own normal; no kr from
 * inside; TIR off a mesh stays in the mesh's medium. */
void course_side(const scene *s, const surface_interaction *si, vec3 dir, surface_side *out);

/* The course's shading normal where it differs in sign from h->ns, which
 * keeps "same side as ng": a smooth mesh's interpolated vertex normal as it
 * is, and the capped cone's top cap normal, which points along the ray from
 * either side. False where the course has no such normal. */
static inline bool course_shading_normal(const scene *s, const surface_hit *h, vec3 dir, vec3 *out)
{
    const object *o = &s->objects[h->object];
    if (o->kind == OBJ_CONE && o->capped && h->part == 2) {
        *out = v3_dot(dir, h->ns) > 0 ? h->ns : v3_neg(h->ns);
        return true;
    }
    if (o->kind != OBJ_MESH || !s->meshes[o->mesh]->normals)
        return false;
    *out = h->ns_turned ? v3_neg(h->ns) : h->ns;
    return true;
}

/* course_side, inline where a hit is shaded in a loop (the waves). */
static inline void course_side_at(const scene *s, const surface_interaction *si, vec3 dir, surface_side *out)
{
    const surface_hit *h = &si->hit;
    const object *o = &s->objects[h->object];
    vec3 ns = h->ns;
    bool course_ns = course_shading_normal(s, h, dir, &ns);
    /* By the shading normal: a smooth mesh seen past its shading terminator
     * counts as seen from inside. An open surface has no inside: a ray
     * always arrives from outside. */
    bool front = v3_dot(dir, ns) < 0;
    out->enter = front || h->open;
    out->N = front ? ns : v3_neg(ns);
    out->Ng = front ? h->ng : v3_neg(h->ng);
    /* A flat-shaded triangle is lit with its own normal (front =
     * counter-clockwise) from either side; other surfaces on the side seen. */
    bool one_sided = o->kind == OBJ_MESH && !s->meshes[o->mesh]->normals;
    out->N_light = one_sided ? ns : out->N;
    /* Opaque, seen from behind the course shading normal: no direct light. */
    out->lit = !(course_ns && !front && !material_is_transmissive(si->mat));
    /* No reflection from inside (an open surface reflects on both sides). */
    out->reflects = out->enter;
    out->tir_stays_inside = o->kind == OBJ_MESH;
}

/* Radiance env leaving the scene from inside a kt^distance medium: the
 * course weights it by kt^-1 (its miss distance -1). */
rgb course_escape(rgb env, rgb kt);

/* The course's cone test: the first crossing of the side wall along the
 * whole line that lies within 0 <= z <= height decides; behind the origin
 * (or none) the cone is missed, caps included. */
bool course_cone_intersect(const object *o, const ray *r, double t_max, shape_hit *hit);

/* The course's conventions on the hit sh of analytic object o, applied to
 * hit (finished by the physical rules): the cone side's shading normal
 * (x, y, -2 r(z) r'(z)), and the box's (u, v) per face, with (a, b) the
 * other two axes in increasing order: u = 0.5 + a on the + face and
 * 0.5 - a on the - face, v = 0.5 + b (geometry's differs on the y faces). */
void course_shape_hit(const object *o, const shape_hit *sh, surface_hit *hit);
/* Whether course_shape_hit changes anything on o's hits (cones and boxes). */
static inline bool course_shape_hit_applies(const object *o) { return o->kind == OBJ_CONE || o->kind == OBJ_BOX; }

/* ---- --compat: the course renderer's arithmetic ---- */

/* The course's camera converts the field of view with its own PI, a little
 * larger than pi: at fov = 90 a pixel-corner ray lies just outside an edge
 * that M_PI puts it on. */
#define COURSE_PI 3.14159265359

/* Where a ray meets a triangle, decided in double precision as the course
 * does: inside when every edge function is positive; a point exactly on an
 * edge (an edge function exactly 0) is outside. */
typedef enum { COURSE_TRI_MISS, COURSE_TRI_TIE, COURSE_TRI_HIT } course_tri_result;
course_tri_result course_triangle_test(vec3 p0, vec3 p1, vec3 p2, const ray *r, double *t, double *b1, double *b2);
/* Whether course_triangle_test on the float vertices q0, q1, q2 (x, y, z)
 * gives COURSE_TRI_TIE, without the barycentrics. */
bool course_triangle_tie(const float *q0, const float *q1, const float *q2, const ray *r);
/* course_triangle_tie for n (1 to 4) hits of mesh m at once: bit k whether
 * hit mh[k] of the object-space ray q[k] is a tie (AVX2, a hit a lane). */
unsigned course_triangle_ties(const mesh *m, const mesh_hit *const mh[4], const ray *const q[4], int n);
/* Tests only: course_triangle_tie(s) without their AVX2 lanes (the same answers). */
void course_tie_force_scalar(bool on);

/* Closest hit of an object-space ray on mesh m over (0, t_max) with the
 * course's tie rule: the single-precision BVH proposes every triangle it
 * hits (its watertight test counts edge ties in), and a candidate the
 * double test finds exactly on an edge is dropped. The others keep the
 * BVH's answer (t, barycentrics): where the two precisions disagree off an
 * edge no crack opens, and taking the double t and barycentrics instead
 * moved 16 of the 72 course reference images both ways (trimesh2 -2.2 dB,
 * shell +7.8 dB) without a better fit (docs/scene-format.md). */
bool course_mesh_intersect(const mesh *m, const ray *r, double t_max, mesh_hit *out);

#endif

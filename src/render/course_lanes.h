/* course_lanes.h - the local shading of eight eye hits of a mesh scene at
 * a time in AVX2 lanes (render.c's eye packets through whitted.c's
 * whitted_radiance_hits): the course model's side (course_side_at, smooth
 * and flat-shaded meshes included) and its Phong with every light's shadow
 * ray, each lane the same operations in the same order as trace_at's
 * scalar code (local_shading_at), so the same bits. A light's shadow rays
 * are one packet; the Phong lobe's power stays scalar, per lane. Private
 * to src/render. */
#ifndef PRISM_COURSE_LANES_H
#define PRISM_COURSE_LANES_H

#include "whitted_shading.h"

enum { COURSE_LANES = 8 };

/* Whether the lanes serve eye hits of w's paths at all: the CPU has AVX2
 * (and no test turned them off), the path is plain (no recorder, no
 * caustics, no rain), every light is a point or directional light. */
bool course_lanes_serve(const whitted *w);

/* Whether the lanes serve eye hits of material m (where course_lanes_serve
 * holds): an opaque course material with a diffuse colour and no
 * reflection worth a mirror ray at weight 1 (so trace_at sends no child:
 * scatter_at's matte short cut), of constant Fresnel without dispersion. */
static inline bool course_lanes_serve_material(const whitted *w, const material *m)
{
    return m->model == SHADING_COURSE && m->fresnel == FRESNEL_NONE && m->disp.kind == DISPERSION_NONE &&
           !material_is_transmissive(m) && !rgb_is_black(m->color[MAT_KD]) &&
           !worth_tracing(rgb_gray(1), m->color[MAT_KR], w->min_weight);
}

/* Whether the lanes serve the eye hit si of a material they serve: on any
 * object but a cone (whose cap the course shades by the ray), with no
 * shadows ahead for it. */
static inline bool course_lanes_serve_place(const whitted *w, const surface_interaction *si)
{
    return w->s->objects[si->hit.object].kind != OBJ_CONE && !(w->shadows_ahead && w->shadows_ahead->si == si);
}

static inline bool course_lanes_serve_hit(const whitted *w, const surface_interaction *si)
{
    return course_lanes_serve_material(w, si->mat) && course_lanes_serve_place(w, si);
}

/* local_shading_at's answer (RGB) for the eye rays r[lanes[j]] and their
 * hits si[lanes[j]], j = 0 .. n-1 (n <= COURSE_LANES; the other lanes are
 * computed on copies of the first and not written), each served
 * (course_lanes_serve_hit), into L[lanes[j]]; plus_zero: each answer + 0
 * (as trace_at adds scatter_at's +0). pk: the eye packets' scene, whose
 * scene_shadow_packet_lanes traces each light's shadow rays at once, handed
 * over in lanes (NULL, or w->stats counting: scene_shadow per ray). */
void course_local_lanes(const whitted *w, const packet_scene *pk, const ray r[], const surface_interaction si[],
                        const int lanes[COURSE_LANES], int n, bool plus_zero, rgb L[]);

/* Tests and measurements: 0 turns the lanes off (every hit scalar);
 * default 1. Process-wide. */
void course_lanes_on(int on);

#endif

/* whitted_lanes.h - the waves' shading of four hits at a time in AVX2
 * lanes (whitted_waves.c): for the plain RGB course-model case (constant
 * or resolved colours, constant Fresnel, no dispersion, point, spot and
 * directional lights, the side by the hit's own normal), the side, local
 * shading with the shadow answers, the split and both children's set-up,
 * each lane the same operations in the same order as wave_shade's scalar
 * code (whitted_shading.h), so the same bits. Private to src/render. */
#ifndef PRISM_WHITTED_LANES_H
#define PRISM_WHITTED_LANES_H

#include "whitted_shading.h"

enum { SHADE_LANES = 4 };

/* The hits of one call: lanes 0 .. n-1 (n <= SHADE_LANES); the others are
 * computed on copies of lane 0 and not looked at. */
typedef struct {
    int n;
    const ray *r[SHADE_LANES];
    const path_state *ps[SHADE_LANES];
    const surface_interaction *si[SHADE_LANES];
    const shadow_ahead *ahead[SHADE_LANES]; /* the hit's shadows ahead (NULL: none) */
    /* Unless NULL (and then n == SHADE_LANES): the rays' directions and the
     * hits' p, p_err and ng (ns the same) are lanes first .. first+3 of
     * these arrays, the same values as r's and si's. */
    const struct packet_rays *rays;
    const struct packet_finish *hits;
    int first;
} lane_hits;

/* What wave_shade computes for each lane: the local shading, and the
 * mirror (0) and refracted (1) child where bit j of has[c] is set: its
 * origin, direction, Fresnel weight and path weight. */
typedef struct {
    _Alignas(32) double L[3][SHADE_LANES];
    _Alignas(32) double org[2][3][SHADE_LANES];
    _Alignas(32) double dir[2][3][SHADE_LANES];
    _Alignas(32) double w[2][3][SHADE_LANES];
    _Alignas(32) double weight[2][3][SHADE_LANES];
    unsigned has[2];
    unsigned enter; /* bit j: the ray arrives from outside (the refracted child's medium) */
} lane_shading;

/* Whether the lanes serve hits of scene s at all: the CPU has AVX2 (and no
 * test turned them off), no area lights. */
bool whitted_lanes_serve_scene(const scene *s);

/* Whether the lanes serve the hit si (in a scene they serve): a course
 * material of constant Fresnel without dispersion, on an object whose side
 * the course decides by the hit's own normal (not a mesh, not a cone). The
 * same for every hit of one object: resolving a material's maps changes
 * colours and scalars, not these (and no mesh is served). */
static inline bool whitted_lanes_serve_hit(const scene *s, const surface_interaction *si)
{
    const material *m = si->mat;
    object_kind k = s->objects[si->hit.object].kind;
    return m->model == SHADING_COURSE && m->fresnel == FRESNEL_NONE && m->disp.kind == DISPERSION_NONE &&
           k != OBJ_MESH && k != OBJ_CONE;
}

/* wave_shade's side, local shading and children for the hits of in (their
 * rays plain: no recorder, no caustics, no media), w's scene and settings. */
void whitted_shade_lanes(const whitted *w, const lane_hits *in, lane_shading *out);

/* Tests and measurements: 0 turns the lanes off (every hit scalar);
 * default 1. Process-wide. */
void whitted_shading_lanes(int on);

#endif

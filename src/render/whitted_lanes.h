/* whitted_lanes.h - the waves' shading of four hits at a time in AVX2
 * lanes (whitted_waves.c): for the plain RGB course-model case (constant
 * or resolved colours, constant Fresnel, no dispersion, point, spot and
 * directional lights, the side by the hit's own normal), the side, local
 * shading with the shadow answers, the split and both children's set-up,
 * each lane the same operations in the same order as wave_shade's scalar
 * code (whitted_shading.h), so the same bits. Private to src/render. */
#ifndef PRISM_WHITTED_LANES_H
#define PRISM_WHITTED_LANES_H

#include "scene_packet_lanes.h"
#include "whitted_shading.h"

enum { SHADE_LANES = 4 };

/* A wave of rays (whitted_waves.c): lane k holds eye lane k's ray where
 * bit k of has is set (a hit's mirror or refracted ray keeps its lane, so
 * no wave has two rays of one lane); the other lanes hold finite rays
 * once the wave is complete. */
typedef struct {
    unsigned has;
    struct packet_rays pr;
    _Alignas(32) double weight[3][SCENE_PACKET_SIZE]; /* path_state.weight */
    int medium[SCENE_PACKET_SIZE];                   /* path_state.medium */
} wave_rays;

/* What a wave keeps of its hits (lane k: ray k's) for the sum after its
 * children: the local shading and the children's Fresnel weights. */
typedef struct {
    _Alignas(32) double L[3][SCENE_PACKET_SIZE];
    _Alignas(32) double w[2][3][SCENE_PACKET_SIZE];
    unsigned enter; /* bit k: ray k arrives from outside (the refracted child's medium) */
} wave_shading;

/* The hits of one call: the wave's lanes lane[0 .. n-1] (n <= SHADE_LANES;
 * the call's other lanes are computed on copies of its lane 0 and not
 * looked at), all of one depth. */
typedef struct {
    int n;
    int lane[SHADE_LANES];
    bool consecutive; /* n == SHADE_LANES and lane[j] == lane[0] + j: rows of the arrays */
    int depth;
    const ray *r;                     /* the rays as records, r[lane[j]] */
    const surface_interaction *si;    /* their hits, si[lane[j]] */
    const shadow_ahead *ahead;        /* ahead[lane[j]]: the hit's shadows ahead (its si NULL: none) */
    const double (*weight)[SCENE_PACKET_SIZE]; /* the rays' path weights, weight[c][lane[j]] */
    const struct packet_rays *rays;   /* the rays' directions in lanes, as r's */
    /* Unless NULL: the hits' p, p_err and ng (ns the same) in lanes, as si's. */
    const struct packet_finish *hits;
} lane_hits;

/* Whether the lanes serve hits of scene s at all: the CPU has AVX2 (and no
 * test turned them off), no area lights. */
bool whitted_lanes_serve_scene(const scene *s);

/* Whether the lanes serve the hit si (in a scene they serve): a course
 * material of constant Fresnel without dispersion, on an object whose side
 * the course decides by the hit's own normal (not a mesh, not a cone). The
 * same for every hit of one object: resolving a material's maps changes
 * colours and scalars, not these (and no mesh is served). */
static inline bool whitted_lanes_serve(const material *m, object_kind k)
{
    return m->model == SHADING_COURSE && m->fresnel == FRESNEL_NONE && m->disp.kind == DISPERSION_NONE &&
           k != OBJ_MESH && k != OBJ_CONE;
}
static inline bool whitted_lanes_serve_hit(const scene *s, const surface_interaction *si)
{
    return whitted_lanes_serve(si->mat, s->objects[si->hit.object].kind);
}

/* Whether the lanes serve the hits of every object of s (a scene they
 * serve): each object's by its own material (a hit's is that one, its maps
 * resolved, but for meshes, which are not served). */
static inline bool whitted_lanes_serve_objects(const scene *s)
{
    for (size_t i = 0; i < s->n_objects; i++)
        if (!whitted_lanes_serve(&s->materials[s->objects[i].material], s->objects[i].kind))
            return false;
    return true;
}

/* What the lanes serve of scene s (whitted.lanes_serving): nothing, the
 * hits whitted_lanes_serve_hit says, or every hit. The same for a whole
 * render, so render_integrator asks once; LANES_ASK (0, a whitted made
 * otherwise) has each packet ask. */
enum { LANES_ASK, LANES_NONE, LANES_SOME, LANES_EVERY };
static inline unsigned char whitted_lanes_serving(const scene *s)
{
    return !whitted_lanes_serve_scene(s) ? LANES_NONE : whitted_lanes_serve_objects(s) ? LANES_EVERY : LANES_SOME;
}

/* wave_shade's side, local shading and children for the hits of in (their
 * rays plain: no recorder, no caustics, no media), w's scene and settings:
 * into out's lanes lane[j], and each child into lane lane[j] of child[0]
 * (mirror) or child[1] (refracted), its bit of has set, its origin,
 * direction and path weight written (not its medium: the caller's, from
 * out->enter). */
void whitted_shade_lanes(const whitted *w, const lane_hits *in, wave_shading *out, wave_rays *child[2]);

/* Tests and measurements: 0 turns the lanes off (every hit scalar);
 * default 1. Process-wide. */
void whitted_shading_lanes(int on);

#endif

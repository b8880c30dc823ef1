/* scene_trace.h - rays against a whole scene: closest hit for eye and
 * secondary rays, and the shadow (any-hit) query with its own code path,
 * which stops at the first opaque blocker, never looks past the light and
 * lets transmissive blockers tint the light (Ray Tracing II, "Shadows"). */
#ifndef PRISM_SCENE_TRACE_H
#define PRISM_SCENE_TRACE_H

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "../math/color.h"
#include "../math/float_err.h"
#include "../math/ray.h"
#include "../scene/scene.h"

/* Where a ray meets a surface: the geometry, finished in world space. */
typedef struct {
    double t;        /* world ray parameter (units of |dir|) */
    vec3 p, p_err;   /* world hit point and its absolute error box */
    vec3 ng;         /* world geometric normal, unit; outward for closed shapes */
    vec3 ns;         /* world shading normal, unit, same side as ng */
    double u, v;     /* texture coordinates */
    uint32_t object; /* index into scene->objects */
    uint32_t prim;   /* mesh triangle, else 0 */
    double b1, b2;   /* mesh barycentrics of the triangle's 2nd and 3rd vertex */
    int part;        /* the shape's piece (shape_hit.part): box face, cap 1/2 or side 0 */
    bool flat;       /* zero-thickness surface (square, plane): it has no inside */
    bool open;       /* bounds no solid: flat, or a cylinder or cone without caps */
    bool ns_turned;  /* the interpolated shading normal pointed against ng and was turned */
} surface_hit;

/* What made a ray; the course model decides by it which faces it sees. */
typedef enum { RAY_CAMERA, RAY_MIRROR, RAY_REFRACTED } ray_kind;

/* A hit as the integrator sees it (pbrt's SurfaceInteraction): the
 * geometry, the material there (textures and vertex materials resolved) and
 * the medium on each side, as object ids (-1: air; the format has no medium
 * stack, so outside is always air). */
typedef struct {
    surface_hit hit;
    material material;
    const material *mat; /* the material to shade with: &material, or (where nothing
                            is resolved at the hit: no maps, no vertex materials) the
                            scene's own, which the packet queries do not copy */
    int medium_inside, medium_outside;
} surface_interaction;

/* Counters for tests and `prism info`; NULL when not wanted. */
typedef struct {
    uint64_t object_tests;  /* primitive (object) intersection tests */
    uint64_t shadow_rays;
} trace_stats;

/* The closest surface along r over (0, t_max), seen from both sides. */
bool scene_intersect(const scene *s, const ray *r, double t_max, surface_hit *hit, trace_stats *stats);

/* The closest surface a ray of this kind sees (the course model hides some
 * back faces, course_sees), finished into an interaction: t counts from r's
 * origin also past hidden faces. The one place a hit is finished.
 * course_ties (--compat): triangles are decided in double precision with
 * exact edge ties outside, as the course renderer does (course_model.h). */
bool scene_trace(const scene *s, const ray *r, ray_kind kind, bool course_ties, surface_interaction *si,
                 trace_stats *stats);

/* Light transmitted along r over (0, t_max): (1,1,1) when nothing is in the
 * way, black at the first opaque blocker. start_object/start_inside say
 * whether the ray leaves from inside the object it starts on (-1: none), for
 * kt^distance transmission that begins inside a medium. */
rgb scene_shadow(const scene *s, const ray *r, double t_max, int start_object, bool start_inside,
                 trace_stats *stats);

/* An eye hit's shadow ray towards one light, set up and traced ahead of
 * shading together with the other eye hits' of a packet (render.c): what
 * local shading would compute for that light at that hit, bit for bit, so
 * shading takes it instead of computing it again (whitted.c). */
typedef struct shadow_ahead {
    const surface_interaction *si; /* the eye hit it was made for; NULL: none */
    size_t light;                  /* index into scene->lights (a point or directional light) */
    bool incident;                 /* light_incident(light, si->hit.p, &to_light, &scale) */
    bool traced;                   /* answer is the ray's; false: shading sets up and traces its own */
    vec3 to_light;
    double scale;
    /* scene_shadow(r, t_max, hit.object, to_light . ng < 0 && !hit.flat) for shading's ray r from the
     * hit's offset frame towards the light (shadow_towards): the ray itself is shading's to make again */
    rgb answer;
} shadow_ahead;

/* ahead, where it was made for the hit si and light number light; else NULL
 * (ahead may be NULL). */
static inline const shadow_ahead *shadow_ahead_for(const shadow_ahead *ahead, const surface_interaction *si,
                                                   size_t light)
{
    return ahead && ahead->si == si && ahead->light == light ? ahead : NULL;
}

/* light_incident's answer as ahead holds it. */
static inline bool shadow_ahead_incident(const shadow_ahead *ahead, vec3 *to_light, double *scale)
{
    *to_light = ahead->to_light;
    *scale = ahead->scale;
    return ahead->incident;
}

/* The material at a hit, with textures and per-vertex materials resolved. */
void surface_material(const scene *s, const surface_hit *hit, material *out);

/* The same material by reference: the scene's own where the hit resolves
 * nothing, else surface_material's answer in *storage. */
const material *surface_material_ref(const scene *s, const surface_hit *hit, material *storage);

/* Where every map of m is a checker and all of one size (so one parity
 * decides them all): m resolved on its even squares (out[0]) and its odd
 * ones (out[1]), and in *checker the texture whose parity
 * (texture_checker_odd) picks one, what surface_material gives there.
 * False for other materials. */
bool material_checker_forms(const scene *s, const material *m, material out[2], const texture **checker);

/* Does the material read a texture (and so the hit's uv)? */
static inline bool material_has_maps(const material *m)
{
    for (int i = 0; i < MAT_N_COLORS; i++)
        if (m->color_map[i] >= 0)
            return true;
    for (int i = 0; i < MAT_N_SCALARS; i++)
        if (m->scalar_map[i] >= 0)
            return true;
    return false;
}

/* Is the material transmissive (any kt channel > 0)? */
static inline bool material_is_transmissive(const material *m)
{
    return !rgb_is_black(m->color[MAT_KT]) || m->color_map[MAT_KT] >= 0;
}

#endif

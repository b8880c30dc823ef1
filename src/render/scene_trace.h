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

/* A shadow ray traced ahead of shading (the eye packets', render/eye_packet.h):
 * the arguments of scene_shadow and its answer. */
typedef struct shadow_ahead {
    ray r;
    double t_max;
    int start_object;
    bool start_inside;
    bool valid;
    rgb answer;
} shadow_ahead;

/* Whether ahead holds these very arguments (bit for bit). */
static inline bool shadow_ahead_matches(const shadow_ahead *ahead, const ray *r, double t_max, int start_object,
                                        bool start_inside)
{
    if (!ahead->valid || ahead->start_object != start_object || ahead->start_inside != start_inside)
        return false;
    uint64_t a[7], b[7];
    memcpy(a, &ahead->r, sizeof ahead->r), memcpy(a + 6, &ahead->t_max, sizeof t_max);
    memcpy(b, r, sizeof *r), memcpy(b + 6, &t_max, sizeof t_max);
    uint64_t d = 0;
    for (int i = 0; i < 7; i++)
        d |= a[i] ^ b[i];
    return d == 0;
}

/* scene_shadow(s, r, ...), or ahead's answer when it is for these
 * arguments. ahead may be NULL. */
static inline rgb scene_shadow_ahead(const shadow_ahead *ahead, const scene *s, const ray *r, double t_max,
                                     int start_object, bool start_inside, trace_stats *stats)
{
    if (ahead && shadow_ahead_matches(ahead, r, t_max, start_object, start_inside)) {
        if (stats)
            stats->shadow_rays++;
        return ahead->answer;
    }
    return scene_shadow(s, r, t_max, start_object, start_inside, stats);
}

/* The material at a hit, with textures and per-vertex materials resolved. */
void surface_material(const scene *s, const surface_hit *hit, material *out);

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

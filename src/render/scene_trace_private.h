/* scene_trace_private.h - the pieces of scene_trace.c and scene_shadow.c
 * that they and the packet queries (scene_trace_packet.c) share, so a
 * packet's lanes end in the very code a single ray runs (private to
 * src/render). */
#ifndef PRISM_SCENE_TRACE_PRIVATE_H
#define PRISM_SCENE_TRACE_PRIVATE_H

#include "../accel/mesh_bvh.h"
#include "../scene/scene_accel.h"
#include "scene_trace.h"

/* A world-space vector in float, for the single-precision mesh kernels. */
static inline void to_float3(vec3 v, float out[3])
{
    out[0] = (float)v.x, out[1] = (float)v.y, out[2] = (float)v.z;
}

typedef struct {
    shape_hit sh;  /* analytic shapes */
    mesh_hit mh;   /* meshes */
} object_hit;

/* Intersects object o with a world ray over (0, t_max); on a hit fills *oh
 * and returns its t, else returns INFINITY. */
double intersect_object(const scene *s, const object *o, const ray *wr, double t_max, object_hit *oh,
                        bool course_ties);

/* The closest hit's surface_hit from the winning object's test (id, *best,
 * its t). */
void closest_finish(const scene *s, uint32_t id, const object_hit *best, double t, surface_hit *hit);

/* scene_trace once si->hit holds the closest hit along r: the faces the
 * course model hides are passed, the material resolved; si->mat is the
 * scene's own material where nothing is resolved at the hit (no texture,
 * no vertex materials: surface_material_ref), si->material then unwritten
 * (the packet queries' answers: their readers read si->mat). */
bool scene_trace_finish(const scene *s, const ray *r, ray_kind kind, bool course_ties, surface_interaction *si,
                        trace_stats *stats);

/* scene_shadow over a flat hierarchy, given its k candidate leaves (as
 * object_bvh_flat_candidates lists them); bit i of known_miss: the ray is
 * known to miss candidate i's object (its test is skipped). */
rgb shadow_walk(const scene *s, const ray *r, double t_max, int start_object, bool start_inside,
                const uint32_t *leaves, size_t k, uint32_t known_miss, trace_stats *stats);

/* shadow_walk over a hierarchy without unbounded objects where the walk's
 * analytic objects along r are known with their first hits: ids[i] (object
 * ids, in the walk's order) is met first at hits[i] (t in (0, t_max), as
 * intersect_object would find it); the objects the walk would visit and
 * miss left out. */
rgb shadow_walk_hits(const scene *s, const ray *r, double t_max, int start_object, bool start_inside,
                     const uint32_t *ids, const shape_hit *hits, size_t k, trace_stats *stats);

/* shadow_walk_hits' answer where the walk meets one object alone, of
 * material m (kt a surface crossing's), crossing its surface n times. */
rgb shadow_crossings_tint(const material *m, int crossings);

/* True only where square_intersect misses object o (a square) along the
 * world ray wr over (0, t_max): from the plane crossing alone (shadow rays
 * skip the rest of the test there). */
bool shadow_square_misses(const object *o, const ray *wr, double t_max);

/* Whether a one-mesh scene's (scene_accel.single_mesh >= 0) box test
 * (object_bvh_flat_closest's lane_slab on the box world_bounds is, bit for
 * bit) surely passes with entry 0: the
 * origin inside the closed box makes every near plane's distance <= 0 or NaN
 * and every far one's >= 0 or NaN, which leave (0, t_max) as they are; so
 * rays leaving the mesh's own surface (every ray after the eye hit) skip its
 * three divisions. A NaN origin or t_max < 0 takes the test. */
static inline bool scene_single_box_takes(const scene_accel *a, const ray *r, double t_max)
{
    const aabb *b = &a->world_bounds;
    return r->org.x >= b->lo.x && r->org.x <= b->hi.x && r->org.y >= b->lo.y && r->org.y <= b->hi.y &&
           r->org.z >= b->lo.z && r->org.z <= b->hi.z && t_max >= 0;
}

#endif

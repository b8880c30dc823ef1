/* object_bvh.h - the top level of the two-level hierarchy: a binned-SAH BVH
 * over scene objects' world bounds. Leaves hold object ids; the caller's
 * visit function does the object's own test (a shape, or a mesh's own BVH).
 * Knows nothing of materials or shapes. */
#ifndef PRISM_OBJECT_BVH_H
#define PRISM_OBJECT_BVH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "../geometry/shape.h"
#include "../math/ray.h"

typedef struct object_bvh object_bvh;

/* Builds over n finite boxes; NULL when out of memory. n may be 0. */
object_bvh *object_bvh_build(const aabb *bounds, size_t n);
void object_bvh_free(object_bvh *bvh);

/* Closest hit: visit tests object id against (0, *t_max); on a hit it stores
 * what it needs, shrinks *t_max and returns true. Children are visited near
 * first and skipped once beyond *t_max. Returns whether anything was hit. */
typedef bool (*object_visit_fn)(void *ctx, uint32_t id, const ray *r, double *t_max);
bool object_bvh_intersect(const object_bvh *bvh, const ray *r, double t_max, object_visit_fn visit, void *ctx);

/* Any hit: stops as soon as visit returns true (the object blocks). */
typedef bool (*object_any_fn)(void *ctx, uint32_t id, const ray *r, double t_max);
bool object_bvh_occluded(const object_bvh *bvh, const ray *r, double t_max, object_any_fn visit, void *ctx);

size_t object_bvh_node_count(const object_bvh *bvh);

/* Up to this many objects the tree is not walked: every object's box is
 * tested in one loop (docs/performance.md has the crossover). */
#define OBJECT_BVH_FLAT_MAX 16

/* Whether the flat test below serves this hierarchy. */
bool object_bvh_is_flat(const object_bvh *bvh);

/* Flat hierarchies only: the ids whose boxes the segment (0, t_max) of r
 * meets, in the tree's leaf order (the order object_bvh_occluded visits
 * them), with the parameter where the ray enters each box. ids and t_entry
 * hold OBJECT_BVH_FLAT_MAX entries; returns how many were written. */
size_t object_bvh_flat_candidates(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids,
                                  double *t_entry);

#endif

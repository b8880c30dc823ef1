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

/* Up to this many objects every object's and node's box is tested in one
 * SIMD loop before the walk (docs/performance.md), and the walks below need
 * no call per node or per object. */
#define OBJECT_BVH_FLAT_MAX 16

/* Tests only: run the flat walks' box tests in SSE2 even where the CPU has
 * AVX2 (both give the same bits). */
void object_bvh_force_sse2(bool on);

/* Whether the flat walks below serve this hierarchy. */
bool object_bvh_is_flat(const object_bvh *bvh);

/* Closest hit, flat hierarchies only: the ids object_bvh_intersect could
 * visit, in its order, each with the entry of its leaf's box and whether it
 * is its leaf's first. The caller takes a leaf (its first id and the rest)
 * only when that entry is <= the closest hit so far, as the tree walk would.
 * The arrays hold OBJECT_BVH_FLAT_MAX entries; returns how many. */
size_t object_bvh_flat_closest(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids, double *t_entry,
                               bool *leaf_first);
/* Tests only: object_bvh_flat_closest by the whole walk always (it takes a
 * short cut where at most one object's own box is met): the same lists. */
size_t object_bvh_flat_closest_walk(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids,
                                    double *t_entry, bool *leaf_first);

/* Whether the hierarchy is flat, one leaf of one object whose box is the
 * leaf's bit for bit: then object_bvh_flat_closest lists that object, with
 * its own box's entry and first = true, exactly when its own box is met. */
bool object_bvh_flat_single(const object_bvh *bvh);

/* Flat hierarchies only: the ids whose own boxes the segment (0, t_max)
 * meets, in leaf order, with the parameter where the ray enters each box
 * (OBJECT_BVH_FLAT_MAX at most). In this order they are what
 * object_bvh_occluded visits (less those whose own box the ray misses).
 * Tested near first, they find the closest hit with fewer tests than the
 * tree's order; an exact tie between two objects may then go the other way. */
size_t object_bvh_flat_candidates(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids,
                                  double *t_entry);

/* For shadow (any-hit) rays: bit i set where object_bvh_flat_candidates
 * lists leaf i (the ids of object_bvh_flat_boxes, in that order; the same
 * slab tests, without the entries), or UINT64_MAX where the hierarchy is
 * not flat (object_bvh_is_flat false). */
uint64_t object_bvh_shadow_mask(const object_bvh *bvh, const ray *r, double t_max);

/* Flat hierarchies only, up to 8 rays (origins o[axis][i], directions
 * d[axis][i], i in active): bit i of the answer whether ray i meets the
 * root's box on (0, t_max), bit for bit the root's answer in
 * object_bvh_flat_closest(bvh, ray i, t_max, ...) (which lists nothing for
 * a ray whose root box is missed). AVX2 4 rays an instruction where the CPU
 * has it, else SSE2. */
unsigned object_bvh_flat_root_packet(const object_bvh *bvh, const double o[3][8], const double d[3][8],
                                     unsigned active, double t_max);

/* Flat hierarchies only: bit i set where object lane i (object_bvh_flat_boxes'
 * order) is a leaf of its own sharing its box's lane, so that where its own
 * box alone is met (with finite 1/d and origin) object_bvh_flat_closest
 * lists it alone, first of its leaf, with its own box's entry (hierarchies
 * of more than two objects; for packets, scene_trace_packet.c). */
uint64_t object_bvh_flat_own_leaves(const object_bvh *bvh);
/* Flat hierarchies only: the entry object_bvh_flat_closest gives object
 * lane i where its own box alone is met (its leaf's box's, by the same slab
 * test). */
double object_bvh_flat_leaf_entry(const object_bvh *bvh, size_t i, const ray *r, double t_max);

/* Flat hierarchies only: the objects' boxes as flat_slabs tests them, for
 * packets of rays (object_bvh_lanes.h): lane i (0 .. returned count - 1) is
 * leaf leaves[i], its box lo x, y, z, hi x, y, z at columns[c * stride + i]. */
size_t object_bvh_flat_boxes(const object_bvh *bvh, const double **columns, size_t *stride, const uint32_t **leaves);

#endif

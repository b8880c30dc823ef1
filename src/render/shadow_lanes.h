/* shadow_lanes.h - the SIMD part of the shadow packets (private to
 * src/render, scene_trace_packet.c's scene_shadow_packet): for 8 shadow
 * rays, the box test and the lane shape's t of each object asked for, in
 * lanes, into scene_packet_lanes.h's
 * packet_lanes. One body (shadow_lanes_kernel.h) compiled for AVX2 and for
 * SSE2 (shadow_lanes_avx2.c, _sse2.c). */
#ifndef PRISM_SHADOW_LANES_H
#define PRISM_SHADOW_LANES_H

#include <stdint.h>

#include "scene_packet_lanes.h"

/* For the rays in active (other lanes repeat a finite ray) and the objects
 * in objects (bit j: object lane j): out->box[j] and out->t[j] as
 * packet_lanes_* give them, below[j] the rays among out->box[j] whose
 * lane-shape t is below their r->tmax, and the hit's rows (out->p) for the
 * objects in points where t is finite. Objects not in objects get box bits 0; a
 * square that no wanted ray of a group of lanes crosses ahead gets t
 * INFINITY and box bits 0 there (its t would be INFINITY: the walk takes
 * a box bit with an infinite t as a known miss). */
void shadow_lanes_avx2(const packet_objects *obj, const packet_rays *r, unsigned active, uint32_t objects,
                       uint32_t points, packet_lanes *out, uint8_t below[OBJECT_BVH_FLAT_MAX]);
void shadow_lanes_sse2(const packet_objects *obj, const packet_rays *r, unsigned active, uint32_t objects,
                       uint32_t points, packet_lanes *out, uint8_t below[OBJECT_BVH_FLAT_MAX]);

/* For the rays in rays, whose walks meet object lane j alone, a unit sphere
 * whose kt is a surface crossing's, where out (shadow_lanes_*'s, with
 * j's points) has their first hits: the rays that cross it once (the
 * return), twice (*twice), as the walk would count them; the rest the walk
 * decides (the exit too close to the hit or to tmax, or tmax infinite). */
unsigned shadow_sphere_crossings_avx2(const packet_objects *obj, int j, const packet_lanes *out, const packet_rays *r,
                                      unsigned rays, unsigned *twice);
unsigned shadow_sphere_crossings_sse2(const packet_objects *obj, int j, const packet_lanes *out, const packet_rays *r,
                                      unsigned rays, unsigned *twice);

#endif

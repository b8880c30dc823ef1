/* mesh_finish_lanes.h - the eye packets' mesh hits finished four at a time
 * in AVX2 lanes: what finish_mesh_hit (scene_trace.c) computes for a hit, a
 * hit a lane, with the same operations in the same order (no FMA), so the
 * same bits. Private to src/render (scene_trace_packet.c). */
#ifndef PRISM_MESH_FINISH_LANES_H
#define PRISM_MESH_FINISH_LANES_H

#include <stdbool.h>
#include <stdint.h>

#include "../accel/mesh_bvh.h"
#include "../scene/scene.h"
#include "scene_trace.h"

/* Whether mesh_finish_lanes serves object o's hits: a mesh placed by the
 * identity, without texture coordinates, small enough for 32-bit gather
 * indices, on a CPU with AVX2. */
bool mesh_finish_lanes_serve(const scene *s, const object *o);

/* closest_finish (scene_trace_private.h) of hits mh[k] at t[k] on object
 * id, into h[k], for k < n (1 to 4). Returns the lanes (bit k) it left
 * undone, whose point or error box is not finite: the scalar finish takes
 * those (object_point_to_world's general path). */
unsigned mesh_finish_lanes(const scene *s, uint32_t id, const mesh_hit *const mh[4], const double t[4],
                           surface_hit *const h[4], int n);

#endif

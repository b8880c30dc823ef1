/* mesh_bvh_packet.h - closest-hit and any-hit queries for packets of up to 8
 * coherent rays (camera rays of a tile, shadow rays from nearby points
 * towards one light) on the triangle BVH. Answers are those of
 * mesh_bvh_intersect / mesh_bvh_occluded ray by ray, bit for bit: the
 * packet only changes the order in which boxes and triangles are met. */
#ifndef PRISM_MESH_BVH_PACKET_H
#define PRISM_MESH_BVH_PACKET_H

#include "mesh_bvh.h"

#define MESH_PACKET_SIZE 8

/* Rays in structure-of-arrays form, lane i = ray i. Lanes outside the
 * active mask are never read. */
typedef struct {
    _Alignas(32) float org[3][MESH_PACKET_SIZE];
    _Alignas(32) float dir[3][MESH_PACKET_SIZE];
    _Alignas(32) float tnear[MESH_PACKET_SIZE];
    _Alignas(32) float tfar[MESH_PACKET_SIZE];
} mesh_ray8;

/* The first n (<= 8) of the ray records at `records` (8 floats each: ox oy
 * oz tnear dx dy dz tfar, the layout of prism_ray_record) into lanes 0..n-1;
 * the other lanes are zeroed. */
void mesh_ray8_load(mesh_ray8 *rays, const float *records, unsigned n);

/* Closest hits of the active rays (bit i of active = ray i). Returns the mask
 * of rays that hit; hits[i] is written for those only. */
unsigned mesh_bvh_intersect_packet(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active,
                                   mesh_hit hits[MESH_PACKET_SIZE]);
/* Any hit in [tnear, tfar] (no filter): the mask of occluded active rays. */
unsigned mesh_bvh_occluded_packet(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active);

/* Which implementation the packet queries take: 1 = the AVX2/AVX-512VL packet
 * traversal where the BVH is 8-wide and the CPU has it, 0 = ray by ray
 * through the single-ray queries (the SSE2 fallback, and what tests compare
 * against). Process-wide; for tests and benchmarks. */
void mesh_bvh_packet_force_single(int on);
/* Whether packet queries on this BVH run the packet traversal. */
bool mesh_bvh_packet_is_simd(const mesh_bvh *bvh);

#endif

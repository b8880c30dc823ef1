/* mesh_bvh_packet.h - closest-hit and any-hit queries for packets of up to 8
 * coherent rays (camera rays of a tile, shadow rays from nearby points
 * towards one light) on the triangle BVH. Answers are those of
 * mesh_bvh_intersect / mesh_bvh_occluded ray by ray, bit for bit: the
 * packet only changes the order in which boxes and triangles are met. */
#ifndef PRISM_MESH_BVH_PACKET_H
#define PRISM_MESH_BVH_PACKET_H

#include <string.h>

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
/* Records into lanes one at a time: lane i of rows org[0..2] (row 0..2),
 * dir[0..2] (3..5), tnear (6), tfar (7), each row `width` floats apart. */
static inline void mesh_rays_load_lanes(float *rows, unsigned width, const float *records, unsigned n)
{
    memset(rows, 0, 8 * width * sizeof(float));
    for (unsigned i = 0; i < n && i < width; i++) {
        const float *r = records + 8 * i;
        for (int a = 0; a < 3; a++) {
            rows[a * width + i] = r[a];
            rows[(3 + a) * width + i] = r[4 + a];
        }
        rows[6 * width + i] = r[3];
        rows[7 * width + i] = r[7];
    }
}
_Static_assert(sizeof(mesh_ray8) == 8 * MESH_PACKET_SIZE * sizeof(float), "mesh_ray8: 8 rows, no padding");

/* The same, one lane at a time (inlined where a kernel loads a stream's tail). */
static inline void mesh_ray8_load_lanes(mesh_ray8 *rays, const float *records, unsigned n)
{
    mesh_rays_load_lanes((float *)(void *)rays, MESH_PACKET_SIZE, records, n);
}

/* Closest hits of the active rays (bit i of active = ray i). Returns the mask
 * of rays that hit; hits[i] is written for those only. */
unsigned mesh_bvh_intersect_packet(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active,
                                   mesh_hit hits[MESH_PACKET_SIZE]);
/* Any hit in [tnear, tfar] (no filter): the mask of occluded active rays. */
unsigned mesh_bvh_occluded_packet(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active);

/* A hit record as prism_hit_record: t (+inf on a miss) and the triangle
 * (0xffffffff on a miss). */
typedef struct {
    float t;
    uint32_t prim;
} mesh_hit_record;

/* n ray records (as mesh_ray8_load) taken 8 consecutive ones at a time as
 * packets (the rays of a scanline, of a tile, shadow rays of neighbouring
 * points towards one light): their closest hits as (t, prim) records, or
 * one byte per ray (1 = occluded). The answers of the single-ray queries. */
void mesh_bvh_intersect_records(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out);
void mesh_bvh_occluded_records(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out);

/* Packets of 16 rays: on CPUs with AVX-512F one packet in the 16 lanes of
 * a 512-bit vector (mesh_bvh_packet16_avx512.c), elsewhere two packets of
 * 8. The same answers as the single-ray queries. */
#define MESH_PACKET16_SIZE 16

typedef struct {
    _Alignas(64) float org[3][MESH_PACKET16_SIZE];
    _Alignas(64) float dir[3][MESH_PACKET16_SIZE];
    _Alignas(64) float tnear[MESH_PACKET16_SIZE];
    _Alignas(64) float tfar[MESH_PACKET16_SIZE];
} mesh_ray16;

/* The first n (<= 16) ray records into lanes 0..n-1, the rest zeroed. */
_Static_assert(sizeof(mesh_ray16) == 8 * MESH_PACKET16_SIZE * sizeof(float), "mesh_ray16: 8 rows, no padding");
static inline void mesh_ray16_load_lanes(mesh_ray16 *rays, const float *records, unsigned n)
{
    mesh_rays_load_lanes((float *)(void *)rays, MESH_PACKET16_SIZE, records, n);
}

/* As mesh_bvh_intersect_packet / _occluded_packet, bit i of active = ray i. */
unsigned mesh_bvh_intersect_packet16(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active,
                                     mesh_hit hits[MESH_PACKET16_SIZE]);
unsigned mesh_bvh_occluded_packet16(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active);

/* n ray records as streams of incoherent rays (mesh_bvh_packet_stream.c):
 * sorted by direction octant into streams of 32 that traverse the BVH
 * together, each ray tested on its own; one byte per ray (1 = occluded),
 * the single-ray answers. Ray by ray where the BVH is 4-wide. */
void mesh_bvh_occluded_stream(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out);

/* Which implementation the packet queries take: 1 = the AVX2/AVX-512VL packet
 * traversal where the BVH is 8-wide and the CPU has it, 0 = ray by ray
 * through the single-ray queries (the SSE2 fallback, and what tests compare
 * against). Process-wide; for tests and benchmarks. */
void mesh_bvh_packet_force_single(int on);
/* Whether packet queries on this BVH run the packet traversal. */
bool mesh_bvh_packet_is_simd(const mesh_bvh *bvh);
/* The widest packet the records entry points and the 16-ray queries use:
 * 16 (the default: 16 lanes where the BVH runs its AVX-512 compilation, else
 * 8) or 8 (packets of 8 throughout). Process-wide; for tests and benchmarks. */
void mesh_bvh_packet_max_width(int lanes);
/* The lanes of a packet the records entry points run on this BVH: 16, 8, or
 * 1 (ray by ray). */
int mesh_bvh_packet_width(const mesh_bvh *bvh);
/* Whether the 16-lane any-hit records entry point regroups its rays by
 * origin (mesh_bvh_packet_order.h): 0 = where a probe of the first rays
 * finds divergent packets (the default), 1 = always, -1 = never.
 * Process-wide; for tests and benchmarks. */
void mesh_bvh_packet_sort_mode(int mode);
int mesh_bvh_packet_sorting(void);

#endif

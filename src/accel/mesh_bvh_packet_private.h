/* mesh_bvh_packet_private.h - the packet kernels each instruction-set file
 * exports to the dispatch in mesh_bvh_packet.c (private to src/accel). */
#ifndef PRISM_MESH_BVH_PACKET_PRIVATE_H
#define PRISM_MESH_BVH_PACKET_PRIVATE_H

#include "mesh_bvh_packet.h"
#include "mesh_bvh_traverse.h"

#ifdef MBVH_HAVE_AVX2_PATH
unsigned mbvh_intersect_packet8_avx2(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active,
                                     mesh_hit hits[MESH_PACKET_SIZE]);
unsigned mbvh_occluded_packet8_avx2(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active);
void mbvh_ray8_load_records_avx2(const float *records, mesh_ray8 *rays);
unsigned mbvh_intersect_packet8_avx512(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active,
                                       mesh_hit hits[MESH_PACKET_SIZE]);
unsigned mbvh_occluded_packet8_avx512(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active);
void mbvh_intersect_records_avx2(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out);
void mbvh_occluded_records_avx2(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out);
void mbvh_intersect_records_avx512(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out);
void mbvh_occluded_records_avx512(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out);
/* 16 lanes (mesh_bvh_packet16_avx512.c) */
unsigned mbvh_intersect_packet16_avx512(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active,
                                        mesh_hit hits[MESH_PACKET16_SIZE]);
unsigned mbvh_occluded_packet16_avx512(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active);
void mbvh_intersect_records16_avx512(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out);
void mbvh_occluded_records16_avx512(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out);
#endif

#endif

/* mesh_bvh_stream.h - closest hits of streams of incoherent rays (diffuse
 * bounces, ambient-occlusion or path-tracing rays): the entry point the
 * scene layer calls and the per-instruction-set kernels behind it (private
 * to src/accel and src/scene). */
#ifndef PRISM_MESH_BVH_STREAM_H
#define PRISM_MESH_BVH_STREAM_H

#include "mesh_bvh_packet.h"

/* n ray records (8 floats each, as mesh_bvh_intersect_records) into hit
 * records: the single-ray query's answer for each ray, bit for bit. The
 * rays' setup is made for 16 rays at a time in vector lanes
 * (mesh_bvh_stream_closest.h), the 16 go down the tree's first levels
 * together (mesh_bvh_stream_hybrid.h), then each on its own; ray by ray
 * where the BVH is 4-wide. */
void mesh_bvh_intersect_stream(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out);

void mbvh_intersect_stream_avx2(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out);
void mbvh_intersect_stream_avx512(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out);

#endif

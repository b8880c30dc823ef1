/* mesh_bvh_packet8.h - the packet traversal (mesh_bvh_packet_kernel.h) for
 * packets of 8 rays in the lanes of an AVX2 vector (private to src/accel).
 * Inlined into the entry points of mesh_bvh_packet_avx2.c and
 * mesh_bvh_packet_avx512.c, which compile it for their instruction set. */
#ifndef PRISM_MESH_BVH_PACKET8_H
#define PRISM_MESH_BVH_PACKET8_H

#include "mesh_bvh_packet_lanes8.h"
#include "mesh_bvh_packet_kernel.h"

#endif

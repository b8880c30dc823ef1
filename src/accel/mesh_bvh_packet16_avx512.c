/* mesh_bvh_packet16_avx512.c - packets of 16 rays in the 16 lanes of an
 * AVX-512 vector, active lanes in mask registers: the packet traversal of
 * mesh_bvh_packet_kernel.h over the 16-lane layer (mesh_bvh_packet_lanes16.h),
 * twice the rays per node visit and per triangle fetch of the 8-lane
 * packets, as Embree's 16-wide hybrid packets on AVX-512 CPUs. Chosen at run
 * time where the CPU has AVX-512F (mesh_bvh_packet.c). Same answers, bit for
 * bit, as the single-ray queries. */
#include "mesh_bvh_packet_lanes16.h"
#include "mesh_bvh_packet_kernel.h"
#include "mesh_bvh_packet_private.h"

#ifdef MBVH_HAVE_AVX2_PATH
AVX512_FN unsigned mbvh_intersect_packet16_avx512(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active,
                                                  mesh_hit hits[MESH_PACKET16_SIZE])
{
    return pk_intersect(bvh, rays, active, hits, 1);
}

AVX512_FN unsigned mbvh_occluded_packet16_avx512(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active)
{
    return pk_occluded(bvh, rays, active);
}

AVX512_FN void mbvh_intersect_records16_avx512(const mesh_bvh *bvh, const float *rec, size_t n, mesh_hit_record *out)
{
    pk_intersect_records(bvh, rec, n, out);
}

AVX512_FN void mbvh_occluded_records16_avx512(const mesh_bvh *bvh, const float *rec, size_t n, uint8_t *out)
{
    pk_occluded_records(bvh, rec, n, out);
}
#endif

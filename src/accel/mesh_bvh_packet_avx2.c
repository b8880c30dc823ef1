/* mesh_bvh_packet_avx2.c - the packet queries of mesh_bvh_packet8.h compiled
 * for AVX2 + FMA, chosen at run time where the CPU has them. */
#include "mesh_bvh_packet8.h"
#include "mesh_bvh_packet_private.h"

#ifdef MBVH_HAVE_AVX2_PATH
AVX2_FN unsigned mbvh_intersect_packet8_avx2(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active,
                                             mesh_hit hits[MESH_PACKET_SIZE])
{
    return pk_intersect(bvh, rays, active, hits, 1);
}

AVX2_FN void mbvh_ray8_load_records_avx2(const float *records, mesh_ray8 *rays)
{
    pk_load_next(records, MESH_PACKET_SIZE, rays);
}

AVX2_FN unsigned mbvh_occluded_packet8_avx2(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active)
{
    return pk_occluded(bvh, rays, active);
}
AVX2_FN void mbvh_intersect_records_avx2(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out)
{
    pk_intersect_records(bvh, records, n, out);
}

AVX2_FN void mbvh_occluded_records_avx2(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out)
{
    pk_occluded_records(bvh, records, n, out);
}
#endif

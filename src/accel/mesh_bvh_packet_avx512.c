/* mesh_bvh_packet_avx512.c - the packet queries of mesh_bvh_packet8.h
 * compiled a second time, for AVX-512F + VL: the same AVX2 instructions (so
 * the same answers) with 32 vector registers, as mesh_bvh_traverse_avx512.c. */
#include "mesh_bvh_packet8.h"
#include "mesh_bvh_packet_private.h"

#ifdef MBVH_HAVE_AVX2_PATH
#define AVX512_FN __attribute__((target("avx2,fma,avx512f,avx512vl")))

AVX512_FN unsigned mbvh_intersect_packet8_avx512(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active,
                                                 mesh_hit hits[MESH_PACKET_SIZE])
{
    return pk_intersect(bvh, rays, active, hits, 1);
}

AVX512_FN unsigned mbvh_occluded_packet8_avx512(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active)
{
    return pk_occluded(bvh, rays, active);
}
AVX512_FN void mbvh_intersect_records_avx512(const mesh_bvh *bvh, const float *records, size_t n,
                                             mesh_hit_record *out)
{
    pk_intersect_records(bvh, records, n, out);
}

AVX512_FN void mbvh_occluded_records_avx512(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out)
{
    pk_occluded_records(bvh, records, n, out);
}
#endif

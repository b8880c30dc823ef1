/* mesh_bvh_traverse_avx2.c - the 8-wide queries compiled for AVX2 + FMA
 * (mesh_bvh_traverse8.h), chosen at run time where the CPU has them. */
#include "mesh_bvh_traverse8.h"

#ifdef MBVH_HAVE_AVX2_PATH
/* Without a key the key tests compile away. */
AVX2_FN bool mbvh_intersect8_avx2(const mesh_bvh *bvh, const float o[3], const float d[3], float tnear, float tfar,
                                  mesh_hit *hit)
{
    return closest8_query(bvh, o, d, tnear, tfar, hit, 0, 0, 0);
}

AVX2_FN bool mbvh_closest8_keyed_avx2(const mesh_bvh *bvh, const float o[3], const float d[3], float tnear,
                                      float tfar, mesh_hit *hit, int use_key, float key_t, uint32_t key_prim)
{
    return closest8_query(bvh, o, d, tnear, tfar, hit, use_key, key_t, key_prim);
}

AVX2_FN bool mbvh_occluded8_avx2(const mesh_bvh *bvh, const float o[3], const float d[3], float tnear, float tfar,
                                 mesh_hit_filter filter, void *ctx)
{
    return occluded8_query(bvh, o, d, tnear, tfar, filter, ctx);
}
#endif

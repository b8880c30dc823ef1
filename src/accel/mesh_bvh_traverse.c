/* mesh_bvh_traverse.c - closest-hit and any-hit queries on the triangle BVH
 * (layout in mesh_bvh_layout.h, build in mesh_bvh_build.c): the dispatch to
 * the 4-wide SSE2 kernels (mesh_bvh_traverse_sse2.c) or, on 8-wide BVHs, to
 * the AVX2 or AVX-512VL compilation of the 8-wide ones (mesh_bvh_traverse_avx2.c,
 * mesh_bvh_traverse_avx512.c), by what the CPU has, checked at run time. */
#include "mesh_bvh_traverse.h"

bool mesh_bvh_have_avx2(void)
{
#ifdef MBVH_HAVE_AVX2_PATH
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return false;
#endif
}

bool mesh_bvh_have_avx512(void)
{
#ifdef MBVH_HAVE_AVX2_PATH
    return mesh_bvh_have_avx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
#else
    return false;
#endif
}

int mesh_bvh_width(const mesh_bvh *bvh) { return bvh->width; }

bool mesh_bvh_uses_avx512(const mesh_bvh *bvh) { return bvh->avx512; }

bool mesh_bvh_intersect(const mesh_bvh *bvh, const float org[3], const float dir[3], float tnear, float tfar,
                        mesh_hit *hit)
{
#ifdef MBVH_HAVE_AVX2_PATH
    if (bvh->width == 8)
        return bvh->avx512 ? mbvh_intersect8_avx512(bvh, org, dir, tnear, tfar, hit)
                           : mbvh_intersect8_avx2(bvh, org, dir, tnear, tfar, hit);
#endif
    return mbvh_intersect4(bvh, org, dir, tnear, tfar, hit);
}

bool mesh_bvh_occluded(const mesh_bvh *bvh, const float org[3], const float dir[3], float tnear, float tfar,
                       mesh_hit_filter filter, void *ctx)
{
    const bool simple = !filter || !bvh->has_split_refs;
#ifdef MBVH_HAVE_AVX2_PATH
    if (simple && bvh->width == 8)
        return bvh->avx512 ? mbvh_occluded8_avx512(bvh, org, dir, tnear, tfar, filter, ctx)
                           : mbvh_occluded8_avx2(bvh, org, dir, tnear, tfar, filter, ctx);
#endif
    return mbvh_occluded_general(bvh, org, dir, tnear, tfar, filter, ctx, simple);
}

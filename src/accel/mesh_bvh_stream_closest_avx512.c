/* mesh_bvh_stream_closest_avx512.c - mesh_bvh_stream_closest.h compiled for
 * AVX-512F + VL (tuned as mesh_bvh_traverse_avx512.c is): the lanes' setup
 * in 512-bit vectors, the traversal with 32 vector registers. Runs where
 * the BVH runs its AVX-512 compilation. */
#include "mesh_bvh_stream.h"
#define SC_VW 8
#include "mesh_bvh_stream_closest.h"

#ifdef MBVH_HAVE_AVX2_PATH
#define AVX512_FN __attribute__((target("avx2,fma,avx512f,avx512vl")))

AVX512_FN void mbvh_intersect_stream_avx512(const mesh_bvh *bvh, const float *records, size_t n,
                                            mesh_hit_record *out)
{
    sc_intersect_stream(bvh, records, n, out);
}
#endif

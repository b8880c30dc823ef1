/* mesh_bvh_stream_closest_avx512.c - the closest-hit stream compiled for
 * AVX-512F + VL (tuned as mesh_bvh_traverse_avx512.c is): the lanes' setup
 * of mesh_bvh_stream_closest.h, then the 16 rays' shared descent of
 * mesh_bvh_stream_hybrid.h in 512-bit vectors, the traversal with 32 vector
 * registers. Runs where the BVH runs its AVX-512 compilation. */
#include "mesh_bvh_stream.h"
#define SC_VW 8
#include "mesh_bvh_stream_closest.h"
#define AVX512_FN __attribute__((target("avx2,fma,avx512f,avx512vl")))
#define SH_AVX512
#define SH_FN AVX512_FN
#include "mesh_bvh_stream_hybrid.h"

#ifdef MBVH_HAVE_AVX2_PATH
AVX512_FN void mbvh_intersect_stream_avx512(const mesh_bvh *bvh, const float *records, size_t n,
                                            mesh_hit_record *out)
{
    sh_intersect_stream(bvh, records, n, out);
}
#endif

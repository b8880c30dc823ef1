/* mesh_bvh_stream_closest.c - closest hits of streams of incoherent rays:
 * the dispatch by node width and CPU, and the AVX2 compilation of
 * mesh_bvh_stream_closest.h (the AVX-512 one is
 * mesh_bvh_stream_closest_avx512.c). */
#include "mesh_bvh_stream.h"
#define SC_VW 8
#include "mesh_bvh_stream_closest.h"
#include "mesh_bvh_stream_hybrid.h"

#ifdef MBVH_HAVE_AVX2_PATH
AVX2_FN void mbvh_intersect_stream_avx2(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out)
{
    sh_intersect_stream(bvh, records, n, out);
}
#endif

void mesh_bvh_intersect_stream(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out)
{
#ifdef MBVH_HAVE_AVX2_PATH
    if (bvh->width == 8) {
        (bvh->avx512 ? mbvh_intersect_stream_avx512 : mbvh_intersect_stream_avx2)(bvh, records, n, out);
        return;
    }
#endif
    mesh_bvh_intersect_records(bvh, records, n, out); /* ray by ray on 4-wide nodes */
}

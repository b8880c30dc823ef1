/* mesh_bvh.h - the triangle kernel: a BVH over one mesh's triangles in object
 * space, single precision, with closest-hit and any-hit traversal.
 * It knows positions and indices only: no materials, no file formats. */
#ifndef PRISM_MESH_BVH_H
#define PRISM_MESH_BVH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "prism.h"

typedef struct mesh_bvh mesh_bvh;

typedef struct {
    int spatial_splits; /* SBVH reference splitting (Stich et al. 2009) */
    int n_threads;      /* build threads; 0 = all cores */
    int no_avx512;      /* 8-wide queries in their AVX2 compilation even where the CPU
                         * has AVX-512VL (answers are the same; for testing that path) */
} mesh_bvh_options;

typedef struct {
    float t;       /* ray parameter in units of |dir| */
    float u, v;    /* barycentrics of the triangle's 2nd and 3rd vertex */
    uint32_t prim; /* triangle index */
} mesh_hit;

/* Builds over the given arrays, which are copied into the kernel's own layout
 * (the caller may free them). NULL on failure with *status set. */
mesh_bvh *mesh_bvh_build(const float *positions, size_t n_vertices, const uint32_t *indices, size_t n_triangles,
                         const mesh_bvh_options *opt, prism_status *status);
void mesh_bvh_free(mesh_bvh *bvh);
/* As mesh_bvh_build with a node width: 4 (SSE2 traversal), 8 (AVX2
 * traversal, used only when the CPU has AVX2, else 4) or 0 = the best the
 * CPU runs (what mesh_bvh_build does). Answers do not depend on the width. */
mesh_bvh *mesh_bvh_build_width(const float *positions, size_t n_vertices, const uint32_t *indices,
                               size_t n_triangles, const mesh_bvh_options *opt, int width, prism_status *status);
/* Node width of a built BVH (4 or 8). */
int mesh_bvh_width(const mesh_bvh *bvh);
/* Whether this CPU runs the AVX2 traversal (checked at run time). */
bool mesh_bvh_have_avx2(void);
/* Whether it also has AVX-512F and VL, for which the 8-wide queries are
 * compiled a second time (32 vector registers), and whether a BVH uses that. */
bool mesh_bvh_have_avx512(void);
bool mesh_bvh_uses_avx512(const mesh_bvh *bvh);

/* Closest hit with tnear <= t <= tfar. false on a miss (hit untouched).
 * Among hits at the same t the least triangle index wins, so the answer
 * does not depend on the BVH (width, spatial splits) or traversal order.
 * Rays with NaN/Inf components or a zero direction never hit. */
bool mesh_bvh_intersect(const mesh_bvh *bvh, const float org[3], const float dir[3], float tnear, float tfar,
                        mesh_hit *hit);

/* Any-hit query for shadow rays. Without a filter, stops at the first
 * triangle hit in [tnear, tfar]. With a filter, calls it for each hit
 * (each triangle at most once); the filter returns true to stop (occluded)
 * or false to ignore that hit and go on. */
/* How "at most once" holds: without spatial splits every triangle sits in
 * exactly one leaf. With them (a triangle in several leaves whose boxes may
 * overlap, so a clipped-interval rule is not enough) the filtered query
 * visits hits in strictly increasing (t, prim) order, one closest-hit pass
 * per hit the filter rejects; all references of a triangle give the same
 * (t, prim), so each triangle is offered once. */
typedef bool (*mesh_hit_filter)(void *ctx, const mesh_hit *hit);
bool mesh_bvh_occluded(const mesh_bvh *bvh, const float org[3], const float dir[3], float tnear, float tfar,
                       mesh_hit_filter filter, void *ctx);

/* Object-space bounds of all triangles. */
void mesh_bvh_bounds(const mesh_bvh *bvh, float lo[3], float hi[3]);
void mesh_bvh_stats(const mesh_bvh *bvh, prism_accel_stats *stats);

#endif

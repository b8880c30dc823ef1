/* mesh_bvh_build_private.h - what the files of the BVH builder share: the
 * tunables, the reference and set types, the SSE box math, the chunked
 * parallel helpers and the split record. Builder files: mesh_bvh_build.c
 * (recursion, node and leaf layout, entry points), mesh_bvh_binning.c (object
 * binning and the SAH choice), mesh_bvh_spatial.c (spatial splits),
 * mesh_bvh_partition.c (moving references to the children). */
#ifndef PRISM_MESH_BVH_BUILD_PRIVATE_H
#define PRISM_MESH_BVH_BUILD_PRIVATE_H

#include <emmintrin.h>
#include <float.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "mesh_bvh_layout.h"

/* Tunables. */
#define N_BINS 64            /* object-split bins per axis for large sets (Wald 2007 uses 16-32) */
#define N_BINS_SMALL 32      /* ... and below BINS_WIDE_MIN references */
#define BINS_WIDE_MIN 65536  /* finer bins only near the top, where a bin spans most geometry: Sponza
                              * SAH 23.96 -> 23.34, instructions per ray -13% primary, -3% diffuse,
                              * -4% shadow; bunny, dragon within +-2%; build time unchanged */
#define N_SPATIAL_BINS 16    /* spatial-split bins per axis */
#define TRAV_COST 1.2f       /* SAH cost of a node visit, relative to one block test: an 8-wide node
                              * visit costs more than a block test (bigger leaves then; their two
                              * blocks are one 8-lane pass). Against 1.0, trace time (bench rays, best
                              * of 3-5 alternated): bunny, dragon, Sponza 1-8% faster on every ray
                              * kind; 1.1 and 1.3 slower on 7 and 8 of the 9 sets, 1.4-2.0 slow
                              * Sponza's shadow rays by 18-23% */
#define BLOCK_COST 1.0f      /* SAH cost of testing one 4-triangle block */
#define SPATIAL_ALPHA 1e-4f  /* try spatial splits when child overlap > alpha * root area (Stich 2009
                              * suggests 1e-5; 1e-4 builds 30-40% faster here for the same trace
                              * speed: instructions per ray within 1% on bunny, dragon, Sponza) */
#define SPATIAL_MIN_REFS 16  /* near the leaves duplicates cost memory for little gain */
#define SPLIT_BUDGET 0.12    /* at most this many extra references per triangle (keeps <= 64 B/triangle) */
#define FORK_MIN_REFS 8192   /* do not fork a thread for fewer references */
#define MEDIAN_DEPTH 48      /* beyond this depth split at the median to bound depth */
#define SAH_MAX_LEAF 8       /* the SAH may stop at most this many triangles in a leaf */
#define MAX_TASKS 64
#define BIN_TWO_SETS_MIN 256 /* fewer references are binned into one set of bins (see bin_refs) */


typedef struct {
    float lo[3], hi[3];
} box3;

/* A triangle reference: its (possibly clipped) box and triangle index. */
typedef struct {
    _Alignas(16) float lo[3];
    uint32_t id;
    float hi[3];
    uint32_t pad; /* always 0, so lane 3 of (lo + hi) stays harmless */
} bref;

/* Boxes in SSE registers; lane 3 is ignored. */
typedef struct {
    __m128 lo, hi;
} vbox;

static inline vbox vbox_empty(void)
{
    vbox b = {_mm_set1_ps(FLT_MAX), _mm_set1_ps(-FLT_MAX)};
    return b;
}

static inline box3 vbox_get(vbox v)
{
    _Alignas(16) float lo[4], hi[4];
    _mm_store_ps(lo, v.lo);
    _mm_store_ps(hi, v.hi);
    box3 b = {{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}};
    return b;
}

static inline __m128 mask_xyz(void) { return _mm_castsi128_ps(_mm_set_epi32(0, -1, -1, -1)); }

/* A set of references being split: a span of some array, its bounds and the
 * bounds of the doubled centroids (lo + hi). */
typedef struct {
    bref *r;
    size_t n;
    box3 b;  /* union of reference boxes */
    box3 cb; /* bounds of lo+hi over references */
    /* Extra references spatial splits may add in this subtree: the root's
     * SPLIT_BUDGET, shared out to the children of every split by their
     * reference counts (as Embree shares its builder's extended ranges), so
     * that the tree never depends on which thread used the budget first. */
    size_t budget;
} bset;

/* Per-thread statistics, summed at the end, and the thread's current
 * chunks of the node and block arrays. */
typedef struct {
    double sah;      /* unnormalized: sum of area * cost */
    size_t n_leaves;
    size_t n_nodes;  /* nodes made (the array also has the chunks' unused tails) */
    int max_depth;
    size_t node_next, node_end, block_next, block_end;
    size_t spare_block; /* 1 + a block skipped to align a leaf (take_blocks), or 0 */
} task_stats;

typedef struct {
    const float *pos;
    const uint32_t *idx;
    int spatial;
    float root_area;
    /* Final arrays, written in place by the build: reserved for the worst
     * case (one node and one block per reference) as untouched virtual
     * memory, trimmed afterwards, so only used pages are ever faulted in. */
    int width;                  /* children per node: 4 or 8 */
    size_t node_size;           /* sizeof(mbvh_node) or sizeof(mbvh_node8) */
    char *nodes;                /* cap_nodes nodes of node_size bytes */
    size_t cap_nodes;
    atomic_size_t n_nodes;
    mbvh_tri4 *blocks;
    size_t cap_blocks;
    atomic_size_t n_blocks;
    bool heap;                  /* a small tree: both arrays from malloc, copied to their size at the end */
    atomic_size_t n_refs;       /* references placed in leaves */
    task_stats stats[MAX_TASKS];
    /* The references and a second array of the same size: a big set (see
     * PAR_MIN_REFS) is partitioned into the other array at the same offsets,
     * whose span there is always dead (it held an ancestor). pong is NULL
     * for small meshes or when it could not be allocated. */
    bref *ping, *pong;
    size_t n_base;
    atomic_int n_tasks;
    atomic_int failed;          /* an allocation or capacity failed somewhere */
} bctx;

static inline box3 box_empty(void)
{
    box3 b = {{FLT_MAX, FLT_MAX, FLT_MAX}, {-FLT_MAX, -FLT_MAX, -FLT_MAX}};
    return b;
}

static inline void box_grow_ref(box3 *b, const bref *r)
{
    for (int k = 0; k < 3; k++) {
        b->lo[k] = r->lo[k] < b->lo[k] ? r->lo[k] : b->lo[k];
        b->hi[k] = r->hi[k] > b->hi[k] ? r->hi[k] : b->hi[k];
    }
}

static inline void box_grow_box(box3 *b, const box3 *o)
{
    for (int k = 0; k < 3; k++) {
        b->lo[k] = o->lo[k] < b->lo[k] ? o->lo[k] : b->lo[k];
        b->hi[k] = o->hi[k] > b->hi[k] ? o->hi[k] : b->hi[k];
    }
}

static inline void box_grow_pt(box3 *b, const float p[3])
{
    for (int k = 0; k < 3; k++) {
        b->lo[k] = p[k] < b->lo[k] ? p[k] : b->lo[k];
        b->hi[k] = p[k] > b->hi[k] ? p[k] : b->hi[k];
    }
}

static inline float box_area(const box3 *b)
{
    float dx = b->hi[0] - b->lo[0], dy = b->hi[1] - b->lo[1], dz = b->hi[2] - b->lo[2];
    if (dx < 0 || dy < 0 || dz < 0)
        return 0;
    return 2 * (dx * dy + dy * dz + dz * dx);
}

static inline int box_valid(const box3 *b) { return b->lo[0] <= b->hi[0] && b->lo[1] <= b->hi[1] && b->lo[2] <= b->hi[2]; }

/* SAH counts blocks of 4, the unit the leaf test works in (as Embree does). */
static inline float blocks_of(size_t n) { return (float)((n + 3) >> 2); }

static inline vbox vbox_union(vbox a, vbox b)
{
    vbox u = {_mm_min_ps(a.lo, b.lo), _mm_max_ps(a.hi, b.hi)};
    return u;
}

/* Grows b by a reference's box (lo, hi) and cb by its doubled centroid. */
static inline void grow_bounds(vbox *b, vbox *cb, __m128 lo, __m128 hi)
{
    __m128 c = _mm_and_ps(_mm_add_ps(lo, hi), mask_xyz());
    b->lo = _mm_min_ps(b->lo, lo);
    b->hi = _mm_max_ps(b->hi, hi);
    cb->lo = _mm_min_ps(cb->lo, c);
    cb->hi = _mm_max_ps(cb->hi, c);
}

/* ---- work shared by threads near the root ------------------------------ */

/* Sets of at least this many references are binned (and, in the root node,
 * partitioned) by all the threads their subtree may use. At the top of the
 * tree one set is all the work there is: the dragon's root node (three
 * levels of splits to fill its 8 children) took 33-43 ms of a 200-230 ms
 * 2-thread build on one thread, 23-26 ms on two; with the reference setup
 * in chunks as well, the whole build 10-12% less (best and median of 10). */
#define PAR_MIN_REFS 65536
#define PAR_MAX 8

typedef void (*chunk_fn)(void *ctx, int chunk, int n_chunks);

/* fn(ctx, k, n) for every chunk k < n on up to n threads of the pool. The
 * chunks write disjoint outputs, so the result never depends on the threads. */
void run_chunks(chunk_fn fn, void *ctx, int n);

static inline int par_chunks(size_t n, int n_threads)
{
    if (n < PAR_MIN_REFS || n_threads < 2)
        return 1;
    return n_threads < PAR_MAX ? n_threads : PAR_MAX;
}

static inline size_t chunk_begin(size_t n, int k, int n_chunks) { return n * (size_t)k / (size_t)n_chunks; }

/* ---- split search ------------------------------------------------------ */

typedef enum { SPLIT_LEAF, SPLIT_OBJECT, SPLIT_SPATIAL, SPLIT_MEDIAN } split_kind;

typedef struct {
    split_kind kind;
    int axis;
    int bin;        /* first bin of the right side */
    float scale;    /* object: bins per unit of doubled centroid; spatial: bins per unit */
    float origin;   /* object: cb.lo[axis]; spatial: b.lo[axis] */
    float pos;      /* spatial: split plane */
    size_t n_left, n_right; /* spatial: reference counts after splitting */
} split;

static inline int obj_bin(float c, float origin, float scale)
{
    /* Clamp in float first: a huge scale (a thin node) must not overflow the int conversion. */
    float f = (c - origin) * scale;
    if (!(f > 0))
        return 0;
    return f >= (float)N_BINS ? N_BINS - 1 : (int)f;
}

static inline int sp_bin(float x, float origin, float scale)
{
    /* Clamp in float first: a huge scale (a thin node) must not overflow the int conversion. */
    float f = (x - origin) * scale;
    if (!(f > 0))
        return 0;
    return f >= (float)N_SPATIAL_BINS ? N_SPATIAL_BINS - 1 : (int)f;
}

/* The split search (mesh_bvh_binning.c): the cheapest of a leaf, the best
 * binned object split and, with spatial splits on, the best spatial split. */
split find_split(bctx *c, const bset *s, int depth, int n_threads);
/* Spatial splits (mesh_bvh_spatial.c). */
int clip_ref(const bctx *c, const bref *ref, int axis, float a, float b, box3 *out);
float find_spatial_split(const bctx *c, const bset *s, split *sp);
/* Moves the references of s to its two children l and r (mesh_bvh_partition.c). */
int do_split(bctx *c, const bset *s, const split *sp, bset *l, bset *r, bref **owned, int par_threads);

#endif

/* mesh_bvh_build.c - builds the 4- or 8-wide triangle BVH: binned SAH (Wald
 * 2007, "On fast construction of SAH-based BVHs") with optional spatial splits
 * (Stich, Friedrich, Dietrich 2009, "Spatial splits in BVHs"). Each node is
 * grown Embree-style by splitting its largest child until it is full; nodes
 * and leaf blocks are written in place. Near the top, threads of the pool
 * (base/parallel.h) take a node's subtrees as jobs, and the root node's
 * splits are binned and partitioned on all of them. Traversal is in mesh_bvh_traverse.c. */
#include <emmintrin.h>
#include <float.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "../base/parallel.h"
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

static box3 box_empty(void)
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

static void set_bounds(bset *s)
{
    vbox b = vbox_empty(), cb = vbox_empty();
    for (size_t i = 0; i < s->n; i++)
        grow_bounds(&b, &cb, _mm_load_ps(s->r[i].lo), _mm_load_ps(s->r[i].hi));
    s->b = vbox_get(b);
    s->cb = vbox_get(cb);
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

typedef struct {
    chunk_fn fn;
    void *ctx;
    int n_chunks;
} chunk_loop;

static void chunk_job(void *p, size_t chunk, int worker)
{
    (void)worker;
    chunk_loop *l = p;
    l->fn(l->ctx, (int)chunk, l->n_chunks);
}

/* fn(ctx, k, n) for every chunk k < n on up to n threads of the pool. The
 * chunks write disjoint outputs, so the result never depends on the threads. */
static void run_chunks(chunk_fn fn, void *ctx, int n)
{
    chunk_loop l = {fn, ctx, n};
    parallel_for((size_t)n, n, chunk_job, &l);
}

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

/* Bounds of (triangle ref->id) ∩ {a <= x_axis <= b} ∩ ref's box. The
 * crossing points are computed in double and moved outward by an ulp or two so
 * the box never loses a sliver of the triangle. Returns 0 when empty. */
static int clip_ref(const bctx *c, const bref *ref, int axis, float a, float b, box3 *out)
{
    const uint32_t *ix = c->idx + 3 * (size_t)ref->id;
    const float *v[3] = {c->pos + 3 * (size_t)ix[0], c->pos + 3 * (size_t)ix[1], c->pos + 3 * (size_t)ix[2]};
    box3 r = box_empty();
    for (int i = 0; i < 3; i++) {
        const float *p = v[i], *q = v[(i + 1) % 3];
        if (p[axis] >= a && p[axis] <= b)
            box_grow_pt(&r, p);
        float planes[2] = {a, b};
        for (int k = 0; k < 2; k++) {
            float s = planes[k];
            if ((p[axis] < s && q[axis] > s) || (p[axis] > s && q[axis] < s)) {
                double w = ((double)s - p[axis]) / ((double)q[axis] - p[axis]);
                float lo[3], hi[3];
                for (int j = 0; j < 3; j++) {
                    if (j == axis) {
                        lo[j] = hi[j] = s;
                    } else {
                        /* At least one ulp outward (|f| * 2^-23 >= 1 ulp), FLT_MIN for f = 0. */
                        float f = (float)(p[j] + w * ((double)q[j] - p[j]));
                        float step = fabsf(f) * 0x1p-23f + FLT_MIN;
                        lo[j] = f - step;
                        hi[j] = f + step;
                    }
                }
                box_grow_pt(&r, lo);
                box_grow_pt(&r, hi);
            }
        }
    }
    for (int k = 0; k < 3; k++) {
        r.lo[k] = r.lo[k] > ref->lo[k] ? r.lo[k] : ref->lo[k];
        r.hi[k] = r.hi[k] < ref->hi[k] ? r.hi[k] : ref->hi[k];
    }
    if (r.lo[axis] < a)
        r.lo[axis] = a;
    if (r.hi[axis] > b)
        r.hi[axis] = b;
    *out = r;
    return box_valid(&r);
}

/* Per-axis bins: the union of the boxes and the count of the references
 * whose doubled centroid falls in each. Bin-major, with the three axes' counts
 * side by side (lane = axis), so the SAH sweep runs all three axes at once. */
typedef struct {
    vbox vb[N_BINS][3];
    _Alignas(16) uint32_t count[N_BINS][4];
} bin_set;

static void bins_clear(bin_set *b, int nb)
{
    for (int i = 0; i < nb; i++) {
        _mm_store_si128((__m128i *)b->count[i], _mm_setzero_si128());
        b->vb[i][0] = b->vb[i][1] = b->vb[i][2] = vbox_empty();
    }
}

static void bins_merge(bin_set *into, const bin_set *b, int nb)
{
    for (int k = 0; k < nb; k++) {
        for (int a = 0; a < 3; a++)
            into->vb[k][a] = vbox_union(into->vb[k][a], b->vb[k][a]);
        __m128i c = _mm_add_epi32(_mm_load_si128((const __m128i *)into->count[k]),
                                  _mm_load_si128((const __m128i *)b->count[k]));
        _mm_store_si128((__m128i *)into->count[k], c);
    }
}

/* Surface areas of three boxes, one per lane (lane 3: 0), each as
 * 2 ((dx dy + dy dz) + dz dx), the order box_area uses too. */
static inline __m128 vbox_area3(vbox b0, vbox b1, vbox b2)
{
    __m128 d0 = _mm_sub_ps(b0.hi, b0.lo), d1 = _mm_sub_ps(b1.hi, b1.lo), d2 = _mm_sub_ps(b2.hi, b2.lo);
    __m128 d3 = _mm_setzero_ps();
    _MM_TRANSPOSE4_PS(d0, d1, d2, d3); /* now d0 = dx of the three boxes, d1 = dy, d2 = dz */
    __m128 p = _mm_add_ps(_mm_add_ps(_mm_mul_ps(d0, d1), _mm_mul_ps(d1, d2)), _mm_mul_ps(d2, d0));
    return _mm_mul_ps(_mm_set1_ps(2), p);
}

/* blocks_of per lane. */
static inline __m128 blocks_of4(__m128i n) { return _mm_cvtepi32_ps(_mm_srli_epi32(_mm_add_epi32(n, _mm_set1_epi32(3)), 2)); }

typedef struct {
    const bref *r;
    size_t n;
    int nb;
    __m128 cblo, sc;
    bin_set *parts; /* one per chunk */
} bin_job;

/* Bins r[0..n) into out (cleared here). */
static void bin_refs(const bref *r, size_t n, int nb, __m128 cblo, __m128 sc, bin_set *out)
{
    /* Two bin sets, even and odd references: neighbours in the array tend
     * to fall in the same bin, and one set would chain every update on the
     * previous store. Merged at the end. Below BIN_TWO_SETS_MIN references
     * clearing and merging the second set costs more than it saves. */
    bin_set odd;
    bins_clear(out, nb);
    /* The bin of each axis at once; the same arithmetic as obj_bin (the
     * partition recomputes it), clamped in float before truncation. */
    const __m128 zero = _mm_setzero_ps(), top = _mm_set1_ps((float)(nb - 1)), m = mask_xyz();
#define BIN_ONE(B, ref)                                                                                           \
    do {                                                                                                          \
        __m128 lo = _mm_load_ps((ref)->lo), hi = _mm_load_ps((ref)->hi);                                          \
        __m128 c = _mm_and_ps(_mm_add_ps(lo, hi), m);                                                             \
        __m128 f = _mm_min_ps(_mm_max_ps(_mm_mul_ps(_mm_sub_ps(c, cblo), sc), zero), top);                        \
        __m128i bi = _mm_cvttps_epi32(f);                                                                         \
        int b0 = _mm_cvtsi128_si32(bi), b1 = _mm_cvtsi128_si32(_mm_shuffle_epi32(bi, 1)),                         \
            b2 = _mm_cvtsi128_si32(_mm_shuffle_epi32(bi, 2));                                                     \
        (B)->vb[b0][0].lo = _mm_min_ps((B)->vb[b0][0].lo, lo);                                                    \
        (B)->vb[b0][0].hi = _mm_max_ps((B)->vb[b0][0].hi, hi);                                                    \
        (B)->count[b0][0]++;                                                                                      \
        (B)->vb[b1][1].lo = _mm_min_ps((B)->vb[b1][1].lo, lo);                                                    \
        (B)->vb[b1][1].hi = _mm_max_ps((B)->vb[b1][1].hi, hi);                                                    \
        (B)->count[b1][1]++;                                                                                      \
        (B)->vb[b2][2].lo = _mm_min_ps((B)->vb[b2][2].lo, lo);                                                    \
        (B)->vb[b2][2].hi = _mm_max_ps((B)->vb[b2][2].hi, hi);                                                    \
        (B)->count[b2][2]++;                                                                                      \
    } while (0)
    if (n < BIN_TWO_SETS_MIN) {
        for (size_t i = 0; i < n; i++)
            BIN_ONE(out, &r[i]);
        return;
    }
    bins_clear(&odd, nb);
    size_t i = 0;
    for (; i + 1 < n; i += 2) {
        BIN_ONE(out, &r[i]);
        BIN_ONE(&odd, &r[i + 1]);
    }
    if (i < n)
        BIN_ONE(out, &r[i]);
#undef BIN_ONE
    bins_merge(out, &odd, nb);
}

static void bin_chunk(void *ctx, int k, int n_chunks)
{
    bin_job *j = ctx;
    size_t b = chunk_begin(j->n, k, n_chunks), e = chunk_begin(j->n, k + 1, n_chunks);
    bin_refs(j->r + b, e - b, j->nb, j->cblo, j->sc, &j->parts[k]);
}

/* Binned object split over doubled centroids; returns its SAH cost (the
 * children's part only, in units of area * blocks), INFINITY if none.
 * Large sets get more bins, small ones fewer: there the fixed cost of the
 * sweep would dominate. Big sets are binned in n_threads chunks (min, max
 * and counts merge exactly: the same bins for any number of threads). */
static float find_object_split(const bset *s, split *sp, box3 *lb_out, box3 *rb_out, int n_threads)
{
    float best = INFINITY;
    int nb = s->n >= BINS_WIDE_MIN ? N_BINS : s->n >= N_BINS_SMALL ? N_BINS_SMALL : (s->n < 4 ? 4 : (int)s->n);
    float scale[3];
    for (int a = 0; a < 3; a++) {
        float ext = s->cb.hi[a] - s->cb.lo[a];
        scale[a] = ext > 0 ? (float)nb * 0.99999f / ext : 0;
    }
    const __m128 cblo = _mm_set_ps(0, s->cb.lo[2], s->cb.lo[1], s->cb.lo[0]);
    const __m128 sc = _mm_set_ps(0, scale[2], scale[1], scale[0]);
    bin_set bins;
    int nc = par_chunks(s->n, n_threads);
    bin_set *parts = nc > 1 ? malloc((size_t)nc * sizeof *parts) : NULL;
    if (parts) {
        bin_job job = {s->r, s->n, nb, cblo, sc, parts};
        run_chunks(bin_chunk, &job, nc);
        bins = parts[0];
        for (int k = 1; k < nc; k++)
            bins_merge(&bins, &parts[k], nb);
        free(parts);
    } else {
        bin_refs(s->r, s->n, nb, cblo, sc, &bins);
    }
    /* The sweep, all three axes at once (lane = axis): right-to-left the
     * areas and counts of the right sides, then left-to-right the costs.
     * Per axis the first bin of least cost wins, and across axes the first
     * axis, as a sweep of one axis after the other would choose. */
    __m128 rarea[N_BINS];
    __m128i rcount[N_BINS];
    vbox acc0 = vbox_empty(), acc1 = vbox_empty(), acc2 = vbox_empty();
    __m128i cn = _mm_setzero_si128();
    for (int i = nb - 1; i > 0; i--) {
        acc0 = vbox_union(acc0, bins.vb[i][0]);
        acc1 = vbox_union(acc1, bins.vb[i][1]);
        acc2 = vbox_union(acc2, bins.vb[i][2]);
        cn = _mm_add_epi32(cn, _mm_load_si128((const __m128i *)bins.count[i]));
        rarea[i] = vbox_area3(acc0, acc1, acc2);
        rcount[i] = cn;
    }
    acc0 = acc1 = acc2 = vbox_empty();
    cn = _mm_setzero_si128();
    /* Axes without extent (scale 0) put every reference in bin 0: no
     * candidate there, as all their right counts are 0. Lane 3 is never one. */
    const __m128i no_lane3 = _mm_set_epi32(-1, 0, 0, 0);
    __m128 best_cost = _mm_set1_ps(INFINITY);
    __m128i best_bin = _mm_setzero_si128();
    for (int i = 1; i < nb; i++) {
        acc0 = vbox_union(acc0, bins.vb[i - 1][0]);
        acc1 = vbox_union(acc1, bins.vb[i - 1][1]);
        acc2 = vbox_union(acc2, bins.vb[i - 1][2]);
        cn = _mm_add_epi32(cn, _mm_load_si128((const __m128i *)bins.count[i - 1]));
        __m128 cost = _mm_add_ps(_mm_mul_ps(vbox_area3(acc0, acc1, acc2), blocks_of4(cn)),
                                 _mm_mul_ps(rarea[i], blocks_of4(rcount[i])));
        __m128i empty = _mm_or_si128(_mm_or_si128(_mm_cmpeq_epi32(cn, _mm_setzero_si128()),
                                                  _mm_cmpeq_epi32(rcount[i], _mm_setzero_si128())),
                                     no_lane3);
        __m128 better = _mm_andnot_ps(_mm_castsi128_ps(empty), _mm_cmplt_ps(cost, best_cost));
        best_cost = _mm_or_ps(_mm_and_ps(better, cost), _mm_andnot_ps(better, best_cost));
        best_bin = _mm_or_si128(_mm_and_si128(_mm_castps_si128(better), _mm_set1_epi32(i)),
                                _mm_andnot_si128(_mm_castps_si128(better), best_bin));
    }
    _Alignas(16) float bc[4];
    _Alignas(16) int32_t bb[4];
    _mm_store_ps(bc, best_cost);
    _mm_store_si128((__m128i *)bb, best_bin);
    int axis = -1;
    for (int a = 0; a < 3; a++)
        if (scale[a] != 0 && bc[a] < best) {
            best = bc[a];
            axis = a;
        }
    if (axis < 0)
        return best;
    int bin = bb[axis];
    vbox lb = vbox_empty(), rb = vbox_empty();
    for (int i = 0; i < nb; i++) {
        vbox *side = i < bin ? &lb : &rb;
        *side = vbox_union(*side, bins.vb[i][axis]);
    }
    sp->kind = SPLIT_OBJECT;
    sp->axis = axis;
    sp->bin = bin;
    sp->scale = scale[axis];
    sp->origin = s->cb.lo[axis];
    *lb_out = vbox_get(lb);
    *rb_out = vbox_get(rb);
    return best;
}

/* Binned spatial split (chopped binning, Stich 2009 section 4). */
static float find_spatial_split(const bctx *c, const bset *s, split *sp)
{
    float best = INFINITY;
    /* Only the longest axis: chopped binning clips every straddling
     * triangle per bin, and the other axes rarely win (build time 3x). */
    int la = 0;
    for (int a = 1; a < 3; a++)
        if (s->b.hi[a] - s->b.lo[a] > s->b.hi[la] - s->b.lo[la])
            la = a;
    for (int a = la; a == la; a++) {
        float ext = s->b.hi[a] - s->b.lo[a];
        if (!(ext > 0))
            continue;
        float scale = (float)N_SPATIAL_BINS / ext, width = ext / N_SPATIAL_BINS;
        size_t enter[N_SPATIAL_BINS] = {0}, leave[N_SPATIAL_BINS] = {0};
        box3 bb[N_SPATIAL_BINS];
        for (int i = 0; i < N_SPATIAL_BINS; i++)
            bb[i] = box_empty();
        for (size_t i = 0; i < s->n; i++) {
            const bref *r = s->r + i;
            int b0 = sp_bin(r->lo[a], s->b.lo[a], scale), b1 = sp_bin(r->hi[a], s->b.lo[a], scale);
            enter[b0]++;
            leave[b1]++;
            if (b0 == b1) {
                box_grow_ref(&bb[b0], r);
                continue;
            }
            for (int b = b0; b <= b1; b++) {
                float pa = b == 0 ? -INFINITY : s->b.lo[a] + width * b;
                float pb = b == N_SPATIAL_BINS - 1 ? INFINITY : s->b.lo[a] + width * (b + 1);
                box3 cl;
                if (clip_ref(c, r, a, pa, pb, &cl))
                    box_grow_box(&bb[b], &cl);
            }
        }
        float rarea[N_SPATIAL_BINS];
        size_t rcount[N_SPATIAL_BINS];
        box3 acc = box_empty();
        size_t cn = 0;
        for (int i = N_SPATIAL_BINS - 1; i > 0; i--) {
            box_grow_box(&acc, &bb[i]);
            cn += leave[i];
            rarea[i] = box_area(&acc);
            rcount[i] = cn;
        }
        acc = box_empty();
        cn = 0;
        for (int i = 1; i < N_SPATIAL_BINS; i++) {
            box_grow_box(&acc, &bb[i - 1]);
            cn += enter[i - 1];
            if (cn == 0 || rcount[i] == 0)
                continue;
            float cost = box_area(&acc) * blocks_of(cn) + rarea[i] * blocks_of(rcount[i]);
            if (cost < best) {
                best = cost;
                sp->kind = SPLIT_SPATIAL;
                sp->axis = a;
                sp->bin = i;
                sp->scale = scale;
                sp->origin = s->b.lo[a];
                sp->pos = s->b.lo[a] + width * i;
                sp->n_left = cn;
                sp->n_right = rcount[i];
            }
        }
    }
    return best;
}

static split find_split(bctx *c, const bset *s, int depth, int n_threads)
{
    split sp = {SPLIT_LEAF, 0, 0, 0, 0, 0, 0, 0};
    if (s->n <= 1)
        return sp;
    if (depth >= MEDIAN_DEPTH) {
        sp.kind = s->n <= MBVH_MAX_LEAF_TRIS ? SPLIT_LEAF : SPLIT_MEDIAN;
        return sp;
    }
    float area = box_area(&s->b);
    float leaf_cost = BLOCK_COST * area * blocks_of(s->n);
    box3 lb, rb;
    float cost = BLOCK_COST * find_object_split(s, &sp, &lb, &rb, n_threads);
    if (c->spatial && cost < INFINITY && s->n > SPATIAL_MIN_REFS && s->budget > 0) {
        box3 ov;
        for (int k = 0; k < 3; k++) {
            ov.lo[k] = lb.lo[k] > rb.lo[k] ? lb.lo[k] : rb.lo[k];
            ov.hi[k] = lb.hi[k] < rb.hi[k] ? lb.hi[k] : rb.hi[k];
        }
        if (box_valid(&ov) && box_area(&ov) > SPATIAL_ALPHA * c->root_area) {
            split ss;
            float scost = BLOCK_COST * find_spatial_split(c, s, &ss);
            if (scost < cost && ss.n_left + ss.n_right - s->n <= s->budget) {
                cost = scost;
                sp = ss;
            }
        }
    }
    if (cost == INFINITY) {
        /* All centroids coincide: no binned split exists. */
        sp.kind = s->n <= MBVH_MAX_LEAF_TRIS ? SPLIT_LEAF : SPLIT_MEDIAN;
        return sp;
    }
    if (s->n <= SAH_MAX_LEAF && leaf_cost <= TRAV_COST * area + cost)
        sp.kind = SPLIT_LEAF;
    return sp;
}

/* ---- partitioning ------------------------------------------------------ */

/* Where a set of the reference arrays is partitioned to: the same span of
 * the other array; NULL for a set elsewhere (spatial splits' own arrays). */
static bref *other_array(const bctx *c, const bref *r, size_t n)
{
    if (!c->pong)
        return NULL;
    uintptr_t p = (uintptr_t)r, a = (uintptr_t)c->ping, b = (uintptr_t)c->pong, len = c->n_base * sizeof *r;
    if (p >= a && p + n * sizeof *r <= a + len)
        return c->pong + (r - c->ping);
    if (p >= b && p + n * sizeof *r <= b + len)
        return c->ping + (r - c->pong);
    return NULL;
}

typedef struct {
    const bref *src;
    bref *dst;
    size_t n;
    const split *sp;
    size_t n_left[PAR_MAX];           /* per chunk, from part_count */
    size_t left_at[PAR_MAX], right_at[PAR_MAX];
    vbox lb[PAR_MAX], lc[PAR_MAX], rb[PAR_MAX], rc[PAR_MAX];
} part_job;

static inline int goes_left(const bref *ref, const split *sp)
{
    return obj_bin(ref->lo[sp->axis] + ref->hi[sp->axis], sp->origin, sp->scale) < sp->bin;
}

static void part_count(void *ctx, int k, int n_chunks)
{
    part_job *j = ctx;
    size_t b = chunk_begin(j->n, k, n_chunks), e = chunk_begin(j->n, k + 1, n_chunks), nl = 0;
    for (size_t i = b; i < e; i++)
        nl += (size_t)goes_left(&j->src[i], j->sp);
    j->n_left[k] = nl;
}

static void part_scatter(void *ctx, int k, int n_chunks)
{
    part_job *j = ctx;
    size_t b = chunk_begin(j->n, k, n_chunks), e = chunk_begin(j->n, k + 1, n_chunks);
    size_t li = j->left_at[k], ri = j->right_at[k];
    vbox lb = vbox_empty(), lc = vbox_empty(), rb = vbox_empty(), rc = vbox_empty();
    for (size_t i = b; i < e; i++) {
        const bref *ref = &j->src[i];
        __m128 lo = _mm_load_ps(ref->lo), hi = _mm_load_ps(ref->hi);
        if (goes_left(ref, j->sp)) {
            j->dst[li++] = *ref;
            grow_bounds(&lb, &lc, lo, hi);
        } else {
            j->dst[ri++] = *ref;
            grow_bounds(&rb, &rc, lo, hi);
        }
    }
    j->lb[k] = lb, j->lc[k] = lc, j->rb[k] = rb, j->rc[k] = rc;
}

/* l and r: the first nl and the other n - nl references at a, with their
 * bounds and centroid bounds. */
static void set_children(bset *l, bset *r, bref *a, size_t nl, size_t n, vbox lb, vbox lc, vbox rb, vbox rc)
{
    l->r = a;
    l->n = nl;
    r->r = a + nl;
    r->n = n - nl;
    l->b = vbox_get(lb);
    l->cb = vbox_get(lc);
    r->b = vbox_get(rb);
    r->cb = vbox_get(rc);
}

/* An object split of a big set: a stable partition into dst, in chunks
 * (count, then scatter), so the same children in the same order for any
 * number of threads. Returns 0 when a side would be empty. */
static int stable_split(const bset *s, const split *sp, bref *dst, bset *l, bset *r, int n_threads)
{
    part_job j = {.src = s->r, .dst = dst, .n = s->n, .sp = sp};
    int nc = par_chunks(s->n, n_threads);
    run_chunks(part_count, &j, nc);
    size_t nl = 0;
    for (int k = 0; k < nc; k++)
        nl += j.n_left[k];
    if (nl == 0 || nl == s->n)
        return 0;
    size_t li = 0, ri = nl;
    for (int k = 0; k < nc; k++) {
        j.left_at[k] = li;
        j.right_at[k] = ri;
        li += j.n_left[k];
        ri += chunk_begin(s->n, k + 1, nc) - chunk_begin(s->n, k, nc) - j.n_left[k];
    }
    run_chunks(part_scatter, &j, nc);
    vbox lb = vbox_empty(), lc = vbox_empty(), rb = vbox_empty(), rc = vbox_empty();
    for (int k = 0; k < nc; k++) {
        lb = vbox_union(lb, j.lb[k]), lc = vbox_union(lc, j.lc[k]);
        rb = vbox_union(rb, j.rb[k]), rc = vbox_union(rc, j.rc[k]);
    }
    set_children(l, r, dst, nl, s->n, lb, lc, rb, rc);
    return 1;
}

/* Splits s into l and r. New arrays (spatial splits) are recorded in owned[]
 * for the caller to free once the subtree is built. Returns 0 on failure to
 * split (the caller then falls back to the median). par_threads > 0: the
 * splits that fill the root node, which are partitioned by stable_split on
 * that many threads; all others in place (Hoare), one pass over the data
 * where stable_split makes two and writes the other array. Chosen by depth,
 * not by thread count, so that the tree is the same for any number of
 * threads. */
static int split_refs(bctx *c, const bset *s, const split *sp, bset *l, bset *r, bref **owned, int par_threads)
{
    *owned = NULL;
    if (par_threads > 0 && sp->kind == SPLIT_OBJECT && s->n >= PAR_MIN_REFS) {
        bref *dst = other_array(c, s->r, s->n);
        if (dst)
            return stable_split(s, sp, dst, l, r, par_threads);
    }
    if (sp->kind == SPLIT_SPATIAL) {
        size_t cap = sp->n_left + sp->n_right;
        bref *arr = malloc(cap * sizeof *arr);
        if (!arr) {
            atomic_store(&c->failed, 1);
            return 0;
        }
        /* Left references fill from the front, right ones from the back. */
        size_t nl = 0, nr = 0;
        int a = sp->axis;
        for (size_t i = 0; i < s->n; i++) {
            const bref *ref = s->r + i;
            int b0 = sp_bin(ref->lo[a], sp->origin, sp->scale), b1 = sp_bin(ref->hi[a], sp->origin, sp->scale);
            if (b1 < sp->bin) {
                arr[nl++] = *ref;
            } else if (b0 >= sp->bin) {
                arr[cap - 1 - nr++] = *ref;
            } else {
                box3 lbx, rbx;
                int okl = clip_ref(c, ref, a, -INFINITY, sp->pos, &lbx);
                int okr = clip_ref(c, ref, a, sp->pos, INFINITY, &rbx);
                if (!okl && !okr) {
                    okl = 1; /* cannot happen for a finite triangle; keep it whole */
                    memcpy(lbx.lo, ref->lo, sizeof lbx.lo);
                    memcpy(lbx.hi, ref->hi, sizeof lbx.hi);
                }
                if (okl) {
                    bref t = *ref;
                    memcpy(t.lo, lbx.lo, sizeof t.lo);
                    memcpy(t.hi, lbx.hi, sizeof t.hi);
                    arr[nl++] = t;
                }
                if (okr) {
                    bref t = *ref;
                    memcpy(t.lo, rbx.lo, sizeof t.lo);
                    memcpy(t.hi, rbx.hi, sizeof t.hi);
                    arr[cap - 1 - nr++] = t;
                }
            }
        }
        if (nl == 0 || nr == 0) {
            free(arr);
            return 0;
        }
        if (cap > nl + nr) /* clipping left fewer references than binned */
            memmove(arr + nl, arr + cap - nr, nr * sizeof *arr);
        *owned = arr;
        l->r = arr;
        l->n = nl;
        r->r = arr + nl;
        r->n = nr;
    } else if (sp->kind == SPLIT_OBJECT) {
        /* Hoare partition that grows both sides' bounds on the way. */
        size_t i = 0, j = s->n;
        int a = sp->axis;
        vbox lb = vbox_empty(), lc = vbox_empty(), rb = vbox_empty(), rc = vbox_empty();
        bref *R = s->r;
#define GROW(B, C, ref) grow_bounds(&(B), &(C), _mm_load_ps((ref)->lo), _mm_load_ps((ref)->hi))
        for (;;) {
            while (i < j && obj_bin(R[i].lo[a] + R[i].hi[a], sp->origin, sp->scale) < sp->bin) {
                GROW(lb, lc, &R[i]);
                i++;
            }
            while (i < j && obj_bin(R[j - 1].lo[a] + R[j - 1].hi[a], sp->origin, sp->scale) >= sp->bin) {
                GROW(rb, rc, &R[j - 1]);
                j--;
            }
            if (i >= j)
                break;
            bref t = R[i];
            R[i] = R[j - 1];
            R[j - 1] = t;
            GROW(lb, lc, &R[i]);
            GROW(rb, rc, &R[j - 1]);
            i++;
            j--;
        }
#undef GROW
        if (i == 0 || i == s->n)
            return 0;
        set_children(l, r, s->r, i, s->n, lb, lc, rb, rc);
        return 1;
    } else {
        l->r = s->r;
        l->n = s->n / 2;
        r->r = s->r + l->n;
        r->n = s->n - l->n;
    }
    set_bounds(l);
    set_bounds(r);
    return 1;
}

/* split_refs, then the budget left after the references it added shared
 * by the children's reference counts (find_split only picks spatial splits
 * that fit the set's budget). */
static int do_split(bctx *c, const bset *s, const split *sp, bset *l, bset *r, bref **owned, int par_threads)
{
    if (!split_refs(c, s, sp, l, r, owned, par_threads))
        return 0;
    size_t left = s->budget - (l->n + r->n - s->n);
    l->budget = (size_t)((uint64_t)left * l->n / (l->n + r->n));
    r->budget = left - l->budget;
    return 1;
}

/* ---- recursive build --------------------------------------------------- */

static size_t page_round(size_t bytes)
{
    size_t pg = (size_t)sysconf(_SC_PAGESIZE);
    return (bytes + pg - 1) / pg * pg;
}

/* Big arrays come straight from mmap, asking for transparent huge pages:
 * page faults, not arithmetic, dominated the build on 4 KiB pages. They
 * start on a 2 MiB boundary, so that huge pages cover them from their first
 * byte and the arrays keep the same alignment from run to run: with the
 * base wherever mmap put it, Sponza's shadow rays took 79-87 ms in some runs
 * and 115-125 ms in others (the same tree); aligned, 81-84 ms in every run. */
#define BIG_ALIGN ((size_t)2 << 20)
static void *big_alloc(size_t bytes)
{
    if (bytes == 0)
        bytes = 1;
    size_t span = bytes + BIG_ALIGN;
    char *q = mmap(NULL, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (q == MAP_FAILED)
        return NULL;
    /* Give back the part before the boundary and the part after the array. */
    char *p = (char *)(((uintptr_t)q + BIG_ALIGN - 1) & ~(uintptr_t)(BIG_ALIGN - 1));
    if (p > q)
        munmap(q, (size_t)(p - q));
    size_t keep = page_round(bytes), after = (size_t)(q + span - p);
    if (after > keep)
        munmap(p + keep, after - keep);
#ifdef MADV_HUGEPAGE
    madvise(p, bytes, MADV_HUGEPAGE);
#endif
    return p;
}


/* Returns the pages past used (of a mapping of cap bytes) to the system. */
static void big_trim(void *p, size_t cap, size_t used)
{
    size_t keep = page_round(used ? used : 1), all = page_round(cap ? cap : 1);
    if (p && keep < all)
        munmap((char *)p + keep, all - keep);
}

static void big_free(void *p, size_t used)
{
    if (p)
        munmap(p, page_round(used ? used : 1));
}

/* Nodes and blocks are handed to each thread in chunks, so that a subtree
 * one thread builds lies together in memory in depth-first order, as a
 * one-thread build lays it out; taken one at a time from a shared counter,
 * two threads' nodes interleave and the dragon traces 5-8% slower. A chunk's
 * unused tail stays untouched (virtual) memory, never referenced. */
#define NODE_CHUNK 64
#define BLOCK_CHUNK 256

static size_t take(atomic_size_t *counter, size_t *next, size_t *end, size_t n, size_t chunk)
{
    if (*end - *next < n) {
        size_t grab = chunk > n ? chunk : n;
        *next = atomic_fetch_add(counter, grab);
        *end = *next + grab;
    }
    size_t first = *next;
    *next += n;
    return first;
}

static uint32_t make_leaf(bctx *c, task_stats *ts, const bset *s, int depth)
{
    size_t nb = (s->n + 3) / 4;
    size_t first = take(&c->n_blocks, &ts->block_next, &ts->block_end, nb, BLOCK_CHUNK);
    if (first + nb > c->cap_blocks || first + nb > MBVH_MAX_BLOCKS) {
        atomic_store(&c->failed, 1);
        return MBVH_EMPTY;
    }
    atomic_fetch_add_explicit(&c->n_refs, s->n, memory_order_relaxed);
    for (size_t k = 0; k < nb; k++) {
        mbvh_tri4 *blk = &c->blocks[first + k];
        for (int lane = 0; lane < MBVH_WIDTH; lane++) {
            size_t i = 4 * k + (size_t)lane;
            if (i < s->n) {
                uint32_t id = s->r[i].id;
                const uint32_t *ix = c->idx + 3 * (size_t)id;
                for (int v = 0; v < 3; v++) {
                    const float *p = c->pos + 3 * (size_t)ix[v];
                    blk->v[v][0][lane] = p[0];
                    blk->v[v][1][lane] = p[1];
                    blk->v[v][2][lane] = p[2];
                }
                blk->prim[lane] = id;
            } else {
                for (int v = 0; v < 3; v++)
                    for (int a = 0; a < 3; a++)
                        blk->v[v][a][lane] = NAN;
                blk->prim[lane] = 0xffffffffu;
            }
        }
    }
    ts->n_leaves++;
    ts->sah += BLOCK_COST * box_area(&s->b) * (double)nb;
    if (depth > ts->max_depth)
        ts->max_depth = depth;
    return MBVH_LEAF_BIT | ((uint32_t)(nb - 1) << MBVH_BLOCK_SHIFT) | (uint32_t)first;
}

static uint32_t build_node(bctx *c, int task, bset *s, int depth, int n_threads);

/* A node's inner children as jobs for a few threads: each thread takes the
 * next job, the largest first (longest-processing-time order), so a thread
 * that finishes early takes more. Handing each of two threads a fixed half of
 * the references instead left one of them waiting: on the dragon 147 against
 * 237 ms in one build, and the halves' work differs by more than their
 * reference counts. */
typedef struct {
    bctx *c;
    bset *sets;
    uint32_t *out;
    int order[MBVH_WIDTH8]; /* children to build, most references first */
    int threads[MBVH_WIDTH8]; /* threads each may use in turn */
    int task[MBVH_WIDTH8];    /* the build task of each worker of the loop */
    int n_jobs;
    int depth;
} job_queue;

/* One child subtree: a job of the parallel loop; worker w builds with task
 * q->task[w] (its node and reference chunks, its statistics). */
static void subtree_job(void *p, size_t k, int worker)
{
    job_queue *q = p;
    int i = q->order[k];
    q->out[i] = build_node(q->c, q->task[worker], &q->sets[i], q->depth, q->threads[k]);
}

static int new_task(bctx *c)
{
    int t = atomic_fetch_add(&c->n_tasks, 1);
    return t < MAX_TASKS ? t : -1;
}

static uint32_t build_node(bctx *c, int task, bset *s, int depth, int n_threads)
{
    task_stats *ts = &c->stats[task];
    if (atomic_load_explicit(&c->failed, memory_order_relaxed))
        return MBVH_EMPTY;
    split sp = find_split(c, s, depth, n_threads);
    if (sp.kind == SPLIT_LEAF)
        return make_leaf(c, ts, s, depth);

    bset ch[MBVH_WIDTH8];
    int is_leaf[MBVH_WIDTH8] = {0};
    bref *owned[MBVH_WIDTH8 - 1];
    int n_owned = 0, n_ch = 2;
    bref *o;
    /* The splits of the root node run on all threads (see do_split). */
    int par = depth == 0 ? n_threads : 0;
    if (!do_split(c, s, &sp, &ch[0], &ch[1], &o, par)) {
        sp.kind = SPLIT_MEDIAN;
        do_split(c, s, &sp, &ch[0], &ch[1], &o, par);
    }
    if (o)
        owned[n_owned++] = o;
    /* Grow to 4 children by splitting the child of largest area. */
    while (n_ch < c->width) {
        int best = -1;
        float best_area = -1;
        for (int i = 0; i < n_ch; i++) {
            float ar = box_area(&ch[i].b);
            if (!is_leaf[i] && ch[i].n > 1 && ar > best_area) {
                best_area = ar;
                best = i;
            }
        }
        if (best < 0)
            break;
        split cs = find_split(c, &ch[best], depth + 1, n_threads);
        if (cs.kind == SPLIT_LEAF) {
            is_leaf[best] = 1;
            continue;
        }
        bset l, r;
        if (!do_split(c, &ch[best], &cs, &l, &r, &o, par)) {
            cs.kind = SPLIT_MEDIAN;
            do_split(c, &ch[best], &cs, &l, &r, &o, par);
        }
        if (o)
            owned[n_owned++] = o;
        ch[best] = l;
        ch[n_ch++] = r;
    }

    size_t me = take(&c->n_nodes, &ts->node_next, &ts->node_end, 1, NODE_CHUNK);
    ts->n_nodes++;
    if (me >= c->cap_nodes || me >= MBVH_LEAF_BIT) {
        atomic_store(&c->failed, 1);
        for (int i = 0; i < n_owned; i++)
            free(owned[i]);
        return MBVH_EMPTY;
    }
    ts->sah += TRAV_COST * box_area(&s->b);
    uint32_t refs[MBVH_WIDTH8];

    job_queue q = {.c = c, .sets = ch, .out = refs, .depth = depth + 1};
    for (int i = 0; i < n_ch; i++) {
        if (is_leaf[i]) {
            refs[i] = make_leaf(c, ts, &ch[i], depth + 1);
            continue;
        }
        int k = q.n_jobs++;
        for (; k > 0 && ch[q.order[k - 1]].n < ch[i].n; k--)
            q.order[k] = q.order[k - 1];
        q.order[k] = i;
    }
    /* A job of more than its share of the references (Sponza's root: one
     * child of 211k of 262k) may use all the threads for its own children,
     * or the others would wait for it; the rest use their share. */
    int n_workers = 1;
    for (int k = 0; k < q.n_jobs; k++)
        q.threads[k] = 1;
    if (n_threads > 1 && s->n >= FORK_MIN_REFS) {
        n_workers = n_threads < q.n_jobs ? n_threads : q.n_jobs;
        for (int k = 0; k < q.n_jobs; k++) {
            int share = n_threads / n_workers;
            q.threads[k] = ch[q.order[k]].n * (size_t)n_workers > s->n ? n_threads : share;
        }
    }
    q.task[0] = task;
    for (int k = 1; k < n_workers; k++) {
        q.task[k] = new_task(c);
        if (q.task[k] < 0) {
            n_workers = k;
            break;
        }
    }
    parallel_for((size_t)q.n_jobs, n_workers, subtree_job, &q);

    /* Children in order of decreasing surface area. The any-hit traversal
     * enters child 0 and stacks the others, so it visits the largest box
     * first and then the rest from the smallest up. Measured against build
     * order (each alternative built and timed): Sponza shadow rays 125 ->
     * 79 ms, dragon and bunny -2 to -3%; largest to smallest throughout was
     * slower than build order (155 ms), as was smallest first (121) or most
     * triangles first (134). Closest-hit traversal sorts by distance. */
    for (int i = 1; i < n_ch; i++) {
        bset cs = ch[i];
        uint32_t cr = refs[i];
        float ca = box_area(&cs.b);
        int j = i;
        for (; j > 0 && box_area(&ch[j - 1].b) < ca; j--) {
            ch[j] = ch[j - 1];
            refs[j] = refs[j - 1];
        }
        ch[j] = cs;
        refs[j] = cr;
    }
    /* Both node types are SoA: box rows of `width` floats, then children. */
    int w = c->width;
    char *nd = c->nodes + me * c->node_size;
    float *box = (float *)nd;
    uint32_t *child = (uint32_t *)(nd + 6 * (size_t)w * sizeof(float));
    uint32_t *ntris = child + w;
    for (int i = 0; i < w; i++) {
        int used = i < n_ch && refs[i] != MBVH_EMPTY;
        for (int a = 0; a < 3; a++) {
            box[(2 * a) * w + i] = used ? ch[i].b.lo[a] : INFINITY;
            box[(2 * a + 1) * w + i] = used ? ch[i].b.hi[a] : -INFINITY;
        }
        child[i] = used ? refs[i] : MBVH_EMPTY;
        ntris[i] = used && (refs[i] & MBVH_LEAF_BIT) ? (uint32_t)ch[i].n : 0;
    }
    for (int i = 0; i < n_owned; i++)
        free(owned[i]);
    return (uint32_t)me;
}

typedef struct {
    const float *pos;
    const uint32_t *idx;
    size_t n_vertices, n_triangles;
    bref *refs;
    size_t count[PAR_MAX]; /* references made by each chunk, from its first triangle's slot on */
    int bad[PAR_MAX];      /* a vertex index out of range */
    vbox b[PAR_MAX], cb[PAR_MAX];
} ref_job;

static void make_refs_chunk(void *ctx, int k, int n_chunks)
{
    ref_job *j = ctx;
    size_t t0 = chunk_begin(j->n_triangles, k, n_chunks), t1 = chunk_begin(j->n_triangles, k + 1, n_chunks);
    bref *out = j->refs + t0;
    size_t n = 0;
    vbox all = vbox_empty(), call = vbox_empty();
    j->bad[k] = 0;
    for (size_t t = t0; t < t1; t++) {
        const uint32_t *ix = j->idx + 3 * t;
        if (ix[0] >= j->n_vertices || ix[1] >= j->n_vertices || ix[2] >= j->n_vertices) {
            j->bad[k] = 1;
            break;
        }
        const float *p0 = j->pos + 3 * (size_t)ix[0], *p1 = j->pos + 3 * (size_t)ix[1],
                    *p2 = j->pos + 3 * (size_t)ix[2];
        if (!(isfinite(p0[0]) && isfinite(p0[1]) && isfinite(p0[2]) && isfinite(p1[0]) && isfinite(p1[1]) &&
              isfinite(p1[2]) && isfinite(p2[0]) && isfinite(p2[1]) && isfinite(p2[2])))
            continue;
        __m128 a = _mm_set_ps(0, p0[2], p0[1], p0[0]), b = _mm_set_ps(0, p1[2], p1[1], p1[0]),
               d = _mm_set_ps(0, p2[2], p2[1], p2[0]);
        __m128 lo = _mm_min_ps(_mm_min_ps(a, b), d), hi = _mm_max_ps(_mm_max_ps(a, b), d);
        bref *r = &out[n++];
        _mm_store_ps(r->lo, lo);
        _mm_store_ps(r->hi, hi);
        r->id = (uint32_t)t;
        r->pad = 0;
        grow_bounds(&all, &call, lo, hi);
    }
    j->count[k] = n;
    j->b[k] = all;
    j->cb[k] = call;
}

mesh_bvh *mesh_bvh_build(const float *positions, size_t n_vertices, const uint32_t *indices, size_t n_triangles,
                         const mesh_bvh_options *opt, prism_status *status)
{
    return mesh_bvh_build_width(positions, n_vertices, indices, n_triangles, opt, 0, status);
}

mesh_bvh *mesh_bvh_build_width(const float *positions, size_t n_vertices, const uint32_t *indices,
                               size_t n_triangles, const mesh_bvh_options *opt, int width, prism_status *status)
{
    prism_status st = PRISM_OK;
    mesh_bvh *bvh = NULL;
    bref *refs = NULL;
    size_t refs_bytes = 0;
    bctx *c = NULL;
    if (n_triangles > 0 && (!positions || !indices)) {
        st = PRISM_ERR_INVALID_ARG;
        goto done;
    }
    if (n_triangles > (size_t)UINT32_MAX / 2) {
        st = PRISM_ERR_RANGE;
        goto done;
    }
    bvh = calloc(1, sizeof *bvh);
    c = calloc(1, sizeof *c);
    refs_bytes = (n_triangles ? n_triangles : 1) * sizeof *refs;
    refs = big_alloc(refs_bytes);
    if (!bvh || !c || !refs) {
        st = PRISM_ERR_NOMEM;
        goto done;
    }
    c->pos = positions;
    c->idx = indices;
    c->spatial = opt && opt->spatial_splits;
    /* 8-wide nodes need the AVX2 traversal; otherwise 4-wide SSE2. */
    if (width != 4 && mesh_bvh_have_avx2())
        width = 8;
    else
        width = 4;
    c->width = width;
    c->node_size = width == 8 ? sizeof(mbvh_node8) : sizeof(mbvh_node);

    int n_threads = parallel_thread_count(opt ? opt->n_threads : 0);
    if (n_threads > MAX_TASKS / 2)
        n_threads = MAX_TASKS / 2;

    /* References: one per triangle with finite vertices (others can never be hit). */
    ref_job rj = {.pos = positions, .idx = indices, .n_vertices = n_vertices, .n_triangles = n_triangles,
                  .refs = refs};
    int n_chunks = par_chunks(n_triangles, n_threads);
    run_chunks(make_refs_chunk, &rj, n_chunks);
    size_t n = 0;
    vbox all = vbox_empty(), call = vbox_empty();
    for (int k = 0; k < n_chunks; k++) {
        if (rj.bad[k]) {
            st = PRISM_ERR_INVALID_ARG;
            goto done;
        }
        /* Chunks skipping a non-finite triangle leave a gap to close. */
        size_t at = chunk_begin(n_triangles, k, n_chunks);
        if (at != n)
            memmove(refs + n, refs + at, rj.count[k] * sizeof *refs);
        n += rj.count[k];
        all = vbox_union(all, rj.b[k]);
        call = vbox_union(call, rj.cb[k]);
    }
    box3 allb = vbox_get(all);
    size_t budget = c->spatial ? (size_t)(SPLIT_BUDGET * (double)n) : 0;
    size_t max_refs = n + budget;
    /* Worst cases: a node and a block per reference, plus the chunks' tails
     * (reserved address space only, see big_alloc). */
    c->cap_nodes = max_refs + MAX_TASKS * NODE_CHUNK;
    c->cap_blocks = max_refs + max_refs / 32 + MAX_TASKS * (BLOCK_CHUNK + MBVH_MAX_LEAF_TRIS / 4);
    c->nodes = big_alloc(c->cap_nodes * c->node_size);
    c->blocks = big_alloc(c->cap_blocks * sizeof *c->blocks);
    if (!c->nodes || !c->blocks) {
        st = PRISM_ERR_NOMEM;
        goto done;
    }
    atomic_init(&c->n_nodes, 0);
    atomic_init(&c->n_blocks, 0);
    atomic_init(&c->n_refs, 0);
    atomic_init(&c->n_tasks, 1);
    atomic_init(&c->failed, 0);
    c->root_area = box_area(&allb);

    /* The second reference array for the big sets' partitions (without it
     * they are partitioned in place, as the small ones are). */
    if (n >= PAR_MIN_REFS) {
        c->pong = big_alloc(n * sizeof *refs);
        c->ping = refs;
        c->n_base = n;
    }

    uint32_t root = MBVH_EMPTY;
    if (n > 0) {
        bset s = {refs, n, allb, vbox_get(call), budget};
        root = build_node(c, 0, &s, 0, n_threads);
    }
    if (atomic_load(&c->failed)) {
        st = PRISM_ERR_NOMEM;
        goto done;
    }
    /* Extents (the chunks' tails included): what the arrays span. */
    size_t n_nodes = atomic_load(&c->n_nodes), n_blocks = atomic_load(&c->n_blocks);
    n_nodes = n_nodes < c->cap_nodes ? n_nodes : c->cap_nodes;
    n_blocks = n_blocks < c->cap_blocks ? n_blocks : c->cap_blocks;
    big_trim(c->nodes, c->cap_nodes * c->node_size, n_nodes * c->node_size);
    big_trim(c->blocks, c->cap_blocks * sizeof *c->blocks, n_blocks * sizeof *c->blocks);
    bvh->width = width;
    bvh->avx512 = width == 8 && !(opt && opt->no_avx512) && mesh_bvh_have_avx512();
    if (width == 8)
        bvh->nodes8 = (mbvh_node8 *)c->nodes;
    else
        bvh->nodes = (mbvh_node *)c->nodes;
    bvh->blocks = c->blocks;
    c->nodes = NULL;
    c->blocks = NULL;
    bvh->n_nodes = n_nodes;
    bvh->n_blocks = n_blocks;
    bvh->root = root;
    for (int a = 0; a < 3; a++) {
        bvh->lo[a] = n ? allb.lo[a] : INFINITY;
        bvh->hi[a] = n ? allb.hi[a] : -INFINITY;
    }
    float extent = 0;
    for (int a = 0; a < 3; a++)
        extent = n && allb.hi[a] - allb.lo[a] > extent ? allb.hi[a] - allb.lo[a] : extent;
    bvh->fused_slack_max = extent * 0x1p-12f;
    size_t n_refs = atomic_load(&c->n_refs);
    bvh->has_split_refs = n_refs > n;
    task_stats sum = {0};
    int n_tasks = atomic_load(&c->n_tasks);
    for (int i = 0; i < n_tasks && i < MAX_TASKS; i++) {
        sum.sah += c->stats[i].sah;
        sum.n_leaves += c->stats[i].n_leaves;
        sum.n_nodes += c->stats[i].n_nodes;
        if (c->stats[i].max_depth > sum.max_depth)
            sum.max_depth = c->stats[i].max_depth;
    }
    /* The traversal stacks hold MBVH_STACK_SIZE entries: guaranteed by the
     * median splits below MEDIAN_DEPTH, checked here all the same. */
    if (sum.max_depth >= MBVH_MAX_DEPTH) {
        st = PRISM_ERR_RANGE;
        goto done;
    }
    prism_accel_stats *ps = &bvh->stats;
    ps->n_triangles = n_triangles;
    ps->n_references = n_refs;
    ps->n_nodes = sum.n_nodes;
    ps->n_leaves = sum.n_leaves;
    ps->max_depth = sum.max_depth;
    ps->sah_cost = c->root_area > 0 ? sum.sah / c->root_area : 0;
    ps->bytes = sizeof *bvh + n_nodes * c->node_size + n_blocks * sizeof(mbvh_tri4);

done:
    if (c) {
        big_free(c->pong, c->n_base * sizeof *refs);
        big_free(c->nodes, c->cap_nodes * c->node_size);
        big_free(c->blocks, c->cap_blocks * sizeof *c->blocks);
        free(c);
    }
    big_free(refs, refs_bytes);
    if (st != PRISM_OK) {
        mesh_bvh_free(bvh);
        bvh = NULL;
    }
    if (status)
        *status = st;
    return bvh;
}

void mesh_bvh_free(mesh_bvh *bvh)
{
    if (!bvh)
        return;
    big_free(bvh->nodes, bvh->n_nodes * sizeof(mbvh_node));
    big_free(bvh->nodes8, bvh->n_nodes * sizeof(mbvh_node8));
    big_free(bvh->blocks, bvh->n_blocks * sizeof *bvh->blocks);
    free(bvh);
}

void mesh_bvh_bounds(const mesh_bvh *bvh, float lo[3], float hi[3])
{
    for (int a = 0; a < 3; a++) {
        lo[a] = bvh->lo[a];
        hi[a] = bvh->hi[a];
    }
}

void mesh_bvh_stats(const mesh_bvh *bvh, prism_accel_stats *stats) { *stats = bvh->stats; }

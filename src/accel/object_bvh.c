/* object_bvh.c - binned SAH build (Wald 2007, "On fast construction of
 * SAH-based bounding volume hierarchies") over object boxes, flattened
 * depth-first so a node's first child follows it, and stack traversal.
 * Scenes have thousands of objects at most: clarity over speed here; the
 * triangle kernel (mesh_bvh) is where speed matters. */
#include "object_bvh.h"

#include <emmintrin.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "../math/float_err.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define OBJECT_BVH_AVX2 1
#endif

enum {
    N_BINS = 16,    /* SAH buckets per axis */
    MAX_LEAF = 2,   /* objects per leaf before a split is forced */
    STACK_SIZE = 64 /* traversal stack: depth is bounded by the build below */
};

typedef struct {
    double lo[3], hi[3]; /* bounds, as arrays for the slab loop */
    uint32_t offset; /* leaf: first index into ids; interior: second child */
    uint16_t count;  /* 0 = interior */
    uint8_t axis;    /* split axis, for near-first ordering */
} node;

/* The flat walks keep one bit a lane: objects and nodes, each rounded up to even. */
_Static_assert(3 * OBJECT_BVH_FLAT_MAX + 4 <= 64, "OBJECT_BVH_FLAT_MAX too large for a 64-bit lane mask");

struct object_bvh {
    node *nodes;
    size_t n_nodes;
    uint32_t *ids;
    size_t n_ids;
    /* Few objects (n_ids <= OBJECT_BVH_FLAT_MAX): every object's box in the
     * order of ids (lanes 0 .. n_ids-1), then the nodes' (from lane
     * n_obj_lanes, n_ids rounded up to even; node_lane says where each
     * node's box is), as six columns lo x, y, z, hi
     * x, y, z of n_flat lanes (a multiple of FLAT_PAD), so one SIMD loop
     * does a ray's slab tests: AVX2, 4 lanes an instruction, where the CPU
     * has it, else SSE2, 2 lanes. */
    double *flat;
    size_t n_flat, n_obj_lanes;
    uint8_t node_lane[2 * OBJECT_BVH_FLAT_MAX]; /* node i's lane in flat */
    uint8_t leaf_lane[OBJECT_BVH_FLAT_MAX];     /* object lane i's leaf's lane */
    bool avx2;
    bool single; /* object_bvh_flat_single */
};

/* Lanes a column is padded to: the AVX2 loop reads 4 at a time. */
enum { FLAT_PAD = 4 };

/* Room for every lane of a flat hierarchy, padding included. */
#define FLAT_LANES_MAX (3 * OBJECT_BVH_FLAT_MAX + FLAT_PAD)

static atomic_int force_sse2;

void object_bvh_force_sse2(bool on) { atomic_store(&force_sse2, on ? 1 : 0); }

typedef struct {
    const aabb *bounds;
    vec3 *centres;
    uint32_t *ids;
    node *nodes;
    size_t n_nodes;
} builder;

static double area(aabb b)
{
    vec3 d = v3_sub(b.hi, b.lo);
    if (d.x < 0)
        return 0;
    return 2 * (d.x * d.y + d.y * d.z + d.z * d.x);
}

static size_t build(builder *b, size_t begin, size_t end, int depth)
{
    size_t idx = b->n_nodes++;
    node *nd = &b->nodes[idx];
    aabb box = aabb_empty(), cbox = aabb_empty();
    for (size_t i = begin; i < end; i++) {
        box = aabb_union(box, b->bounds[b->ids[i]]);
        cbox = aabb_add_point(cbox, b->centres[b->ids[i]]);
    }
    nd->lo[0] = box.lo.x, nd->lo[1] = box.lo.y, nd->lo[2] = box.lo.z;
    nd->hi[0] = box.hi.x, nd->hi[1] = box.hi.y, nd->hi[2] = box.hi.z;
    size_t n = end - begin;
    /* depth < 48 keeps the traversal stack (2 entries per level) in bounds */
    if (n <= MAX_LEAF || depth >= 48) {
        nd->offset = (uint32_t)begin;
        nd->count = (uint16_t)n;
        nd->axis = 0;
        return idx;
    }
    vec3 ext = v3_sub(cbox.hi, cbox.lo);
    int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : ext.y >= ext.z ? 1 : 2;
    double lo = v3_get(cbox.lo, axis), extent = v3_get(ext, axis);
    size_t mid = begin + n / 2;
    if (extent > 0) {
        aabb bin_box[N_BINS];
        size_t bin_n[N_BINS] = {0};
        for (int k = 0; k < N_BINS; k++)
            bin_box[k] = aabb_empty();
        double scale = N_BINS / extent;
        for (size_t i = begin; i < end; i++) {
            int k = (int)((v3_get(b->centres[b->ids[i]], axis) - lo) * scale);
            k = k < 0 ? 0 : k >= N_BINS ? N_BINS - 1 : k;
            bin_n[k]++;
            bin_box[k] = aabb_union(bin_box[k], b->bounds[b->ids[i]]);
        }
        double best = INFINITY;
        int best_k = -1;
        for (int k = 1; k < N_BINS; k++) {
            aabb l = aabb_empty(), r = aabb_empty();
            size_t nl = 0, nr = 0;
            for (int j = 0; j < k; j++)
                l = aabb_union(l, bin_box[j]), nl += bin_n[j];
            for (int j = k; j < N_BINS; j++)
                r = aabb_union(r, bin_box[j]), nr += bin_n[j];
            if (!nl || !nr)
                continue;
            double cost = area(l) * (double)nl + area(r) * (double)nr;
            if (cost < best)
                best = cost, best_k = k;
        }
        if (best_k > 0) {
            size_t i = begin, j = end;
            while (i < j) {
                int k = (int)((v3_get(b->centres[b->ids[i]], axis) - lo) * scale);
                k = k < 0 ? 0 : k >= N_BINS ? N_BINS - 1 : k;
                if (k < best_k) {
                    i++;
                } else {
                    uint32_t t = b->ids[i];
                    b->ids[i] = b->ids[--j];
                    b->ids[j] = t;
                }
            }
            mid = i;
        }
    }
    if (mid == begin || mid == end)
        mid = begin + n / 2;
    nd->axis = (uint8_t)axis;
    nd->count = 0;
    build(b, begin, mid, depth + 1);
    size_t second = build(b, mid, end, depth + 1);
    b->nodes[idx].offset = (uint32_t)second;
    return idx;
}

object_bvh *object_bvh_build(const aabb *bounds, size_t n)
{
    object_bvh *bvh = calloc(1, sizeof *bvh);
    if (!bvh)
        return NULL;
    if (n == 0)
        return bvh;
    builder b = {bounds, malloc(n * sizeof(vec3)), malloc(n * sizeof(uint32_t)), malloc(2 * n * sizeof(node)), 0};
    if (!b.centres || !b.ids || !b.nodes) {
        free(b.centres), free(b.ids), free(b.nodes), free(bvh);
        return NULL;
    }
    for (size_t i = 0; i < n; i++) {
        b.ids[i] = (uint32_t)i;
        b.centres[i] = v3_scale(v3_add(bounds[i].lo, bounds[i].hi), 0.5);
    }
    build(&b, 0, n, 0);
    free(b.centres);
    bvh->nodes = b.nodes;
    bvh->n_nodes = b.n_nodes;
    bvh->ids = b.ids;
    bvh->n_ids = n;
    if (n <= OBJECT_BVH_FLAT_MAX) {
        /* A leaf of one object whose box is that object's, bit for bit (the
         * usual leaf), shares the object's lane; other nodes get their own. */
        size_t lanes = (n + 1) & ~(size_t)1, m = lanes;
        for (size_t i = 0; i < b.n_nodes; i++) {
            const node *nd = &b.nodes[i];
            const aabb *ob = nd->count == 1 ? &bounds[b.ids[nd->offset]] : NULL;
            double own[6] = {0};
            if (ob)
                own[0] = ob->lo.x, own[1] = ob->lo.y, own[2] = ob->lo.z, own[3] = ob->hi.x, own[4] = ob->hi.y,
                own[5] = ob->hi.z;
            if (ob && !memcmp(own, nd->lo, sizeof(double[3])) && !memcmp(own + 3, nd->hi, sizeof(double[3])))
                bvh->node_lane[i] = (uint8_t)nd->offset;
            else
                bvh->node_lane[i] = (uint8_t)m++;
        }
        m = (m + FLAT_PAD - 1) / FLAT_PAD * FLAT_PAD;
        bvh->flat = aligned_alloc(32, 6 * m * sizeof(double));
        if (!bvh->flat) {
            object_bvh_free(bvh);
            return NULL;
        }
        bvh->n_flat = m;
        bvh->n_obj_lanes = lanes;
#ifdef OBJECT_BVH_AVX2
        bvh->avx2 = __builtin_cpu_supports("avx2");
#endif
        for (size_t i = 0; i < m; i++) {
            aabb box = aabb_empty(); /* a padding lane, never looked at */
            if (i < n)
                box = bounds[b.ids[i]];
            for (int c = 0; c < 6; c++)
                bvh->flat[c * m + i] = c < 3 ? v3_get(box.lo, c) : v3_get(box.hi, c - 3);
        }
        for (size_t i = 0; i < b.n_nodes; i++) {
            const node *nd = &b.nodes[i];
            size_t l = bvh->node_lane[i];
            if (l < lanes)
                continue;
            for (int c = 0; c < 3; c++)
                bvh->flat[c * m + l] = nd->lo[c], bvh->flat[(c + 3) * m + l] = nd->hi[c];
        }
        for (size_t i = 0; i < b.n_nodes; i++)
            for (uint32_t k = 0; k < b.nodes[i].count; k++)
                bvh->leaf_lane[b.nodes[i].offset + k] = bvh->node_lane[i];
        /* the root shares the object's lane: its box is the object's, bit for bit */
        bvh->single = n == 1 && b.n_nodes == 1 && b.nodes[0].count == 1 && bvh->node_lane[0] == 0;
    }
    return bvh;
}

void object_bvh_free(object_bvh *bvh)
{
    if (!bvh)
        return;
    free(bvh->nodes);
    free(bvh->ids);
    free(bvh->flat);
    free(bvh);
}

size_t object_bvh_node_count(const object_bvh *bvh) { return bvh ? bvh->n_nodes : 0; }

/* Per-ray constants for the slab test, as arrays so the axis loop indexes. */
typedef struct {
    double org[3], inv_dir[3];
    int neg[3];
} trav_ray;

static trav_ray trav_setup(const ray *r)
{
    trav_ray tr;
    double o[3] = {r->org.x, r->org.y, r->org.z}, d[3] = {r->dir.x, r->dir.y, r->dir.z};
    for (int a = 0; a < 3; a++) {
        tr.org[a] = o[a];
        /* 1/±0 = ±inf is wanted: the slab then spans everything or nothing. */
        tr.inv_dir[a] = 1.0 / d[a];
        tr.neg[a] = tr.inv_dir[a] < 0;
    }
    return tr;
}

/* Slab test. A NaN from 0*inf (origin on a slab plane of a parallel ray)
 * fails both comparisons and so never narrows the interval: conservative,
 * never a miss. Plain comparisons, not fmin/fmax, compile to min/max
 * instructions with exactly that NaN behaviour. */
static bool slab_hit(const trav_ray *tr, const node *b, double t_max, double *t_entry)
{
    const double *lo = b->lo, *hi = b->hi;
    double t0 = 0, t1 = t_max;
    for (int a = 0; a < 3; a++) {
        double near = ((tr->neg[a] ? hi[a] : lo[a]) - tr->org[a]) * tr->inv_dir[a];
        double far = ((tr->neg[a] ? lo[a] : hi[a]) - tr->org[a]) * tr->inv_dir[a];
        far *= 1 + 2 * gamma_n(3); /* Ize 2013: rounding must not lose a hit */
        t0 = near > t0 ? near : t0;
        t1 = far < t1 ? far : t1;
    }
    *t_entry = t0;
    return t0 <= t1;
}

/* The closest-hit walk's step at an interior node with children a, b (a
 * first by the split axis): into the one the ray enters first, the other
 * pushed; false when it enters neither. */
static inline bool descend(uint32_t a, uint32_t b, bool ha, bool hb, double ta, double tb, uint32_t *stack, int *sp,
                           uint32_t *cur)
{
    if (ha && hb) {
        if (tb < ta) {
            uint32_t t = a;
            a = b, b = t;
        }
        stack[(*sp)++] = b;
        *cur = a;
        return true;
    }
    if (ha || hb) {
        *cur = ha ? a : b;
        return true;
    }
    return false;
}

bool object_bvh_intersect(const object_bvh *bvh, const ray *r, double t_max, object_visit_fn visit, void *ctx)
{
    if (!bvh->n_nodes)
        return false;
    trav_ray tr = trav_setup(r);
    uint32_t stack[STACK_SIZE];
    int sp = 0;
    uint32_t cur = 0;
    bool hit = false;
    double t_entry;
    if (!slab_hit(&tr, &bvh->nodes[0], t_max, &t_entry))
        return false;
    for (;;) {
        const node *nd = &bvh->nodes[cur];
        if (nd->count) {
            for (uint32_t i = 0; i < nd->count; i++)
                hit |= visit(ctx, bvh->ids[nd->offset + i], r, &t_max);
        } else {
            uint32_t a = cur + 1, b = nd->offset;
            if (tr.neg[nd->axis]) {
                uint32_t t = a;
                a = b, b = t;
            }
            double ta, tb;
            bool ha = slab_hit(&tr, &bvh->nodes[a], t_max, &ta);
            bool hb = slab_hit(&tr, &bvh->nodes[b], t_max, &tb);
            if (descend(a, b, ha, hb, ta, tb, stack, &sp, &cur))
                continue;
        }
        /* pop, skipping nodes that start beyond the current closest hit */
        for (;;) {
            if (sp == 0)
                return hit;
            cur = stack[--sp];
            if (slab_hit(&tr, &bvh->nodes[cur], t_max, &t_entry))
                break;
        }
    }
}

bool object_bvh_occluded(const object_bvh *bvh, const ray *r, double t_max, object_any_fn visit, void *ctx)
{
    if (!bvh->n_nodes)
        return false;
    trav_ray tr = trav_setup(r);
    uint32_t stack[STACK_SIZE];
    int sp = 0;
    stack[sp++] = 0;
    double t_entry;
    while (sp) {
        const node *nd = &bvh->nodes[stack[--sp]];
        if (!slab_hit(&tr, nd, t_max, &t_entry))
            continue;
        if (nd->count) {
            for (uint32_t i = 0; i < nd->count; i++)
                if (visit(ctx, bvh->ids[nd->offset + i], r, t_max))
                    return true;
        } else {
            uint32_t first = (uint32_t)(nd - bvh->nodes) + 1;
            stack[sp++] = nd->offset;
            stack[sp++] = first;
        }
    }
    return false;
}

bool object_bvh_is_flat(const object_bvh *bvh) { return bvh->flat != NULL; }

/* slab_hit for every lane at once, W lanes an instruction (the same
 * operations in the same order on each lane, so the same answers bit for
 * bit; no FMA, the product's own rounding is part of the answer) over the
 * first `lanes` lanes, rounded up to W: bit i of the result whether lane i's
 * box meets (0, t_max), entry[i] where the ray enters it. near > t0 ? near :
 * t0 is max(near, t0) and far < t1 ? far : t1 is min(far, t1), NaNs
 * included. One body for SSE2 (P = _mm, W = 2) and AVX2 (_mm256, 4); STORE
 * keeps the entries (or not: the shadows read the mask alone). It leaves
 * the answer in `mask`. */
#define FLAT_SLABS_BODY(VT, P, W, CMPLE, STORE)                                                                          \
    const size_t m = bvh->n_flat;                                                                               \
    double ix = 1.0 / r->dir.x, iy = 1.0 / r->dir.y, iz = 1.0 / r->dir.z; /* trav_setup's values */            \
    const double *col = bvh->flat;                                                                              \
    const double *nx = col + (ix < 0 ? 3 : 0) * m, *fx = col + (ix < 0 ? 0 : 3) * m;                            \
    const double *ny = col + (iy < 0 ? 4 : 1) * m, *fy = col + (iy < 0 ? 1 : 4) * m;                            \
    const double *nz = col + (iz < 0 ? 5 : 2) * m, *fz = col + (iz < 0 ? 2 : 5) * m;                            \
    const VT ox = P##_set1_pd(r->org.x), oy = P##_set1_pd(r->org.y), oz = P##_set1_pd(r->org.z);                \
    const VT vx = P##_set1_pd(ix), vy = P##_set1_pd(iy), vz = P##_set1_pd(iz);                                  \
    const VT widen = P##_set1_pd(1 + 2 * gamma_n(3)), tmax = P##_set1_pd(t_max);                                \
    uint64_t mask = 0;                                                                                          \
    for (size_t i = 0; i < lanes; i += W) {                                                                     \
        VT t0 = P##_max_pd(P##_mul_pd(P##_sub_pd(P##_load_pd(nx + i), ox), vx), P##_setzero_pd());              \
        VT t1 = P##_min_pd(P##_mul_pd(P##_mul_pd(P##_sub_pd(P##_load_pd(fx + i), ox), vx), widen), tmax);       \
        t0 = P##_max_pd(P##_mul_pd(P##_sub_pd(P##_load_pd(ny + i), oy), vy), t0);                               \
        t1 = P##_min_pd(P##_mul_pd(P##_mul_pd(P##_sub_pd(P##_load_pd(fy + i), oy), vy), widen), t1);            \
        t0 = P##_max_pd(P##_mul_pd(P##_sub_pd(P##_load_pd(nz + i), oz), vz), t0);                               \
        t1 = P##_min_pd(P##_mul_pd(P##_mul_pd(P##_sub_pd(P##_load_pd(fz + i), oz), vz), widen), t1);            \
        mask |= (uint64_t)P##_movemask_pd(CMPLE(t0, t1)) << i;                                                  \
        STORE(entry + i, t0);                                                                                   \
    }

#define NO_STORE(p, v) ((void)(v)) /* (p is not evaluated) */

static uint64_t flat_slabs_sse2(const object_bvh *bvh, size_t lanes, const ray *r, double t_max, double *entry)
{
    FLAT_SLABS_BODY(__m128d, _mm, 2, _mm_cmple_pd, _mm_storeu_pd)
    return mask;
}

#ifdef OBJECT_BVH_AVX2
#define AVX2_CMPLE(a, b) _mm256_cmp_pd(a, b, _CMP_LE_OQ)
__attribute__((target("avx2"))) static uint64_t flat_slabs_avx2(const object_bvh *bvh, size_t lanes, const ray *r,
                                                                double t_max, double *entry)
{
    FLAT_SLABS_BODY(__m256d, _mm256, 4, AVX2_CMPLE, _mm256_storeu_pd)
    return mask;
}
#endif

/* FLAT_SLABS_BODY's two first lanes, one SSE2 step, inline: for the
 * candidates of two objects (trimesh3's shadow rays), where the general
 * loop's set-up cost more than its one step. The same operations on the
 * same operands, so the same bits. */
static inline uint64_t flat_slabs2(const object_bvh *bvh, const ray *r, double t_max, double *entry)
{
    const size_t m = bvh->n_flat;
    const double *col = bvh->flat;
    double ix = 1.0 / r->dir.x, iy = 1.0 / r->dir.y, iz = 1.0 / r->dir.z;
    const __m128d widen = _mm_set1_pd(1 + 2 * gamma_n(3));
    __m128d nx = _mm_load_pd(col + (ix < 0 ? 3 : 0) * m), fx = _mm_load_pd(col + (ix < 0 ? 0 : 3) * m);
    __m128d ny = _mm_load_pd(col + (iy < 0 ? 4 : 1) * m), fy = _mm_load_pd(col + (iy < 0 ? 1 : 4) * m);
    __m128d nz = _mm_load_pd(col + (iz < 0 ? 5 : 2) * m), fz = _mm_load_pd(col + (iz < 0 ? 2 : 5) * m);
    __m128d ox = _mm_set1_pd(r->org.x), oy = _mm_set1_pd(r->org.y), oz = _mm_set1_pd(r->org.z);
    __m128d vx = _mm_set1_pd(ix), vy = _mm_set1_pd(iy), vz = _mm_set1_pd(iz);
    __m128d t0 = _mm_max_pd(_mm_mul_pd(_mm_sub_pd(nx, ox), vx), _mm_setzero_pd());
    __m128d t1 = _mm_min_pd(_mm_mul_pd(_mm_mul_pd(_mm_sub_pd(fx, ox), vx), widen), _mm_set1_pd(t_max));
    t0 = _mm_max_pd(_mm_mul_pd(_mm_sub_pd(ny, oy), vy), t0);
    t1 = _mm_min_pd(_mm_mul_pd(_mm_mul_pd(_mm_sub_pd(fy, oy), vy), widen), t1);
    t0 = _mm_max_pd(_mm_mul_pd(_mm_sub_pd(nz, oz), vz), t0);
    t1 = _mm_min_pd(_mm_mul_pd(_mm_mul_pd(_mm_sub_pd(fz, oz), vz), widen), t1);
    _mm_storeu_pd(entry, t0);
    return (uint64_t)_mm_movemask_pd(_mm_cmple_pd(t0, t1));
}

/* The slab tests of the first `lanes` lanes; entry needs room for lanes
 * rounded up to FLAT_PAD. */
static inline uint64_t flat_slabs(const object_bvh *bvh, size_t lanes, const ray *r, double t_max, double *entry)
{
#ifdef OBJECT_BVH_AVX2
    /* two lanes are one SSE2 step: AVX2 would not save an instruction */
    if (lanes > 2 && bvh->avx2 && !atomic_load_explicit(&force_sse2, memory_order_relaxed))
        return flat_slabs_avx2(bvh, lanes, r, t_max, entry);
#endif
    return flat_slabs_sse2(bvh, lanes, r, t_max, entry);
}

/* One axis of lane_slab. */
static inline void slab_axis(double lo, double hi, double o, double inv, double *t0, double *t1)
{
    bool neg = inv < 0;
    double near = ((neg ? hi : lo) - o) * inv, far = ((neg ? lo : hi) - o) * inv * (1 + 2 * gamma_n(3));
    *t0 = near > *t0 ? near : *t0;
    *t1 = far < *t1 ? far : *t1;
}

/* One lane of flat_slabs, in scalar code: the same operations in the same
 * order (x > y ? x : y is max_pd's answer, NaNs included; likewise min), so
 * the same bits. For a hierarchy of one object, whose set-up would cost
 * more than its one box test. */
static inline bool lane_slab(const object_bvh *bvh, size_t i, const ray *r, double t_max, double *entry)
{
    const size_t m = bvh->n_flat;
    const double *col = bvh->flat + i;
    double t0 = 0, t1 = t_max;
    slab_axis(col[0], col[3 * m], r->org.x, 1.0 / r->dir.x, &t0, &t1);
    slab_axis(col[m], col[4 * m], r->org.y, 1.0 / r->dir.y, &t0, &t1);
    slab_axis(col[2 * m], col[5 * m], r->org.z, 1.0 / r->dir.z, &t0, &t1);
    *entry = t0;
    return t0 <= t1;
}

static inline __attribute__((always_inline)) size_t flat_closest_walk(const object_bvh *bvh, const ray *r,
                                                                      uint64_t all, const double *entry,
                                                                      uint32_t *ids, double *t_entry,
                                                                      bool *leaf_first);

size_t object_bvh_flat_closest(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids, double *t_entry,
                               bool *leaf_first)
{
    /* object_bvh_intersect's walk with every slab test done up front: a node
     * it would enter with the closest hit so far at t is one whose box meets
     * (0, t_max) and starts at or before t; the caller checks the second
     * part at each leaf's first object (t only shrinks, and a box starts no
     * earlier than its parent's, so the order below is the walk's). */
    if (bvh->single) {
        /* the root is a leaf of one object sharing its lane */
        if (!lane_slab(bvh, 0, r, t_max, t_entry))
            return 0;
        ids[0] = bvh->ids[0];
        leaf_first[0] = true;
        return 1;
    }
    double entry[FLAT_LANES_MAX];
    if (bvh->n_ids > 2) {
        /* The objects' own boxes first (the walk lists only objects whose
         * box is met): none met, nothing listed. One met: every box holding
         * it is met as well, so the walk reaches its leaf and lists it
         * alone, first of its leaf with the leaf's entry. (A node's box is
         * the exact union of its objects' boxes; with finite 1/d components
         * and a finite origin no product is NaN, and each rounded step of
         * the slab test is monotonic in the plane, so a bigger box's t0 is
         * no later and its t1 no earlier.) Else the whole walk. Two objects
         * (a root and two leaves) have too little walk to pay for it. */
        uint64_t objs = flat_slabs(bvh, bvh->n_obj_lanes, r, t_max, entry) & ((UINT64_C(1) << bvh->n_ids) - 1);
        if (!objs)
            return 0;
        if (!(objs & (objs - 1)) && isfinite(1.0 / r->dir.x) && isfinite(1.0 / r->dir.y) &&
            isfinite(1.0 / r->dir.z) && isfinite(r->org.x) && isfinite(r->org.y) && isfinite(r->org.z)) {
            int i = __builtin_ctzll(objs);
            size_t leaf = bvh->leaf_lane[i];
            ids[0] = bvh->ids[i];
            if (leaf == (size_t)i)
                t_entry[0] = entry[i];
            else
                lane_slab(bvh, leaf, r, t_max, &t_entry[0]); /* flat_slabs' bits */
            leaf_first[0] = true;
            return 1;
        }
    }
    uint64_t all = flat_slabs(bvh, bvh->n_flat, r, t_max, entry); /* bit i: lane i */
    return flat_closest_walk(bvh, r, all, entry, ids, t_entry, leaf_first);
}

size_t object_bvh_flat_closest_walk(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids,
                                    double *t_entry, bool *leaf_first)
{
    if (bvh->single)
        return object_bvh_flat_closest(bvh, r, t_max, ids, t_entry, leaf_first);
    double entry[FLAT_LANES_MAX];
    uint64_t all = flat_slabs(bvh, bvh->n_flat, r, t_max, entry);
    return flat_closest_walk(bvh, r, all, entry, ids, t_entry, leaf_first);
}

/* The walk over the lanes' answers all (bit i: lane i met) and entry. */
static inline __attribute__((always_inline)) size_t flat_closest_walk(const object_bvh *bvh, const ray *r,
                                                                      uint64_t all, const double *entry,
                                                                      uint32_t *ids, double *t_entry,
                                                                      bool *leaf_first)
{
    const uint8_t *lane = bvh->node_lane;
    size_t k = 0;
    if (!(all >> lane[0] & 1))
        return 0;
    /* trav_setup's neg[axis], once a ray */
    const bool neg[3] = {1.0 / r->dir.x < 0, 1.0 / r->dir.y < 0, 1.0 / r->dir.z < 0};
    uint32_t stack[2 * OBJECT_BVH_FLAT_MAX];
    int sp = 0;
    uint32_t cur = 0;
    for (;;) {
        const node *nd = &bvh->nodes[cur];
        if (nd->count) {
            /* An object whose own box the segment misses cannot be hit. */
            bool first = true;
            for (uint32_t i = 0; i < nd->count; i++) {
                if (!(all >> (nd->offset + i) & 1))
                    continue;
                ids[k] = bvh->ids[nd->offset + i];
                t_entry[k] = entry[lane[cur]];
                leaf_first[k] = first;
                first = false;
                k++;
            }
        } else {
            uint32_t a = cur + 1, b = nd->offset;
            if (neg[nd->axis]) {
                uint32_t t = a;
                a = b, b = t;
            }
            if (descend(a, b, all >> lane[a] & 1, all >> lane[b] & 1, entry[lane[a]], entry[lane[b]], stack, &sp,
                        &cur))
                continue;
        }
        /* pop, skipping nodes the segment misses */
        for (;;) {
            if (sp == 0)
                return k;
            cur = stack[--sp];
            if (all >> lane[cur] & 1)
                break;
        }
    }
}

bool object_bvh_flat_single(const object_bvh *bvh) { return bvh->single; }

size_t object_bvh_flat_candidates(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids,
                                  double *t_entry)
{
    if (bvh->n_ids == 1) {
        if (!lane_slab(bvh, 0, r, t_max, t_entry))
            return 0;
        ids[0] = bvh->ids[0];
        return 1;
    }
    double entry[OBJECT_BVH_FLAT_MAX + FLAT_PAD];
    uint64_t hit = (bvh->n_obj_lanes == 2 ? flat_slabs2(bvh, r, t_max, entry)
                                          : flat_slabs(bvh, bvh->n_obj_lanes, r, t_max, entry)) &
                   ((1ull << bvh->n_ids) - 1);
    size_t k = 0;
    for (; hit; hit &= hit - 1) {
        int i = __builtin_ctzll(hit);
        ids[k] = bvh->ids[i];
        t_entry[k] = entry[i];
        k++;
    }
    return k;
}

#ifdef OBJECT_BVH_AVX2
/* object_bvh_shadow_mask by the AVX2 loop: FLAT_SLABS_BODY without the
 * entries, so the same bits as flat_slabs'. */
__attribute__((target("avx2"))) static uint64_t shadow_mask_avx2(const object_bvh *bvh, const ray *r, double t_max)
{
    const size_t lanes = bvh->n_obj_lanes;
    FLAT_SLABS_BODY(__m256d, _mm256, 4, AVX2_CMPLE, NO_STORE)
    return mask & ((1ull << bvh->n_ids) - 1);
}
#endif

/* object_bvh_shadow_mask without AVX2's loop: one object, two lanes, or
 * SSE2 (object_bvh_flat_candidates' tests). */
static __attribute__((noinline)) uint64_t shadow_mask_other(const object_bvh *bvh, const ray *r, double t_max)
{
    double entry[OBJECT_BVH_FLAT_MAX + FLAT_PAD];
    if (bvh->n_ids == 1)
        return lane_slab(bvh, 0, r, t_max, entry);
    uint64_t hit = bvh->n_obj_lanes == 2 ? flat_slabs2(bvh, r, t_max, entry)
                                         : flat_slabs_sse2(bvh, bvh->n_obj_lanes, r, t_max, entry);
    return hit & ((1ull << bvh->n_ids) - 1);
}

uint64_t object_bvh_shadow_mask(const object_bvh *bvh, const ray *r, double t_max)
{
    if (!bvh->flat)
        return UINT64_MAX;
#ifdef OBJECT_BVH_AVX2
    /* (n_obj_lanes > 2 also means n_ids > 1) */
    if (bvh->n_obj_lanes > 2 && bvh->avx2 && !atomic_load_explicit(&force_sse2, memory_order_relaxed))
        return shadow_mask_avx2(bvh, r, t_max);
#endif
    return shadow_mask_other(bvh, r, t_max);
}

/* The root lane's slab test of FLAT_SLABS_BODY for several rays a vector:
 * the same operations on the same operands in the same order per ray (the
 * near and far planes picked by the sign test `1/d < 0` of trav_setup, as a
 * compare, not the sign bit, so a NaN's sign does not pick), so the same
 * bits. One body for SSE2 (W = 2, blend by masks) and AVX2 (W = 4). */
#define ROOT_PACKET_BODY(VT, P, W, SELECT, CMPLT, CMPLE)                                                          \
    const size_t m = bvh->n_flat, l = bvh->node_lane[0];                                                        \
    const double *col = bvh->flat;                                                                              \
    const VT widen = P##_set1_pd(1 + 2 * gamma_n(3)), tmax = P##_set1_pd(t_max), zero = P##_setzero_pd();       \
    const VT one = P##_set1_pd(1.0);                                                                            \
    VT lo[3], hi[3];                                                                                            \
    for (int a = 0; a < 3; a++)                                                                                 \
        lo[a] = P##_set1_pd(col[a * m + l]), hi[a] = P##_set1_pd(col[(a + 3) * m + l]);                         \
    unsigned mask = 0;                                                                                          \
    for (int i = 0; i < 8; i += W) {                                                                            \
        if (!(active >> i & ((1u << W) - 1)))                                                                   \
            continue;                                                                                           \
        VT t0 = zero, t1 = tmax;                                                                                \
        for (int a = 0; a < 3; a++) {                                                                           \
            VT org = P##_loadu_pd(&o[a][i]), inv = P##_div_pd(one, P##_loadu_pd(&d[a][i]));                     \
            VT neg = CMPLT(inv, zero);                                                                          \
            VT near = SELECT(lo[a], hi[a], neg), far = SELECT(hi[a], lo[a], neg);                               \
            t0 = P##_max_pd(P##_mul_pd(P##_sub_pd(near, org), inv), t0);                                        \
            t1 = P##_min_pd(P##_mul_pd(P##_mul_pd(P##_sub_pd(far, org), inv), widen), t1);                      \
        }                                                                                                       \
        mask |= (unsigned)P##_movemask_pd(CMPLE(t0, t1)) << i;                                                  \
    }                                                                                                           \
    return mask & active;

#define SSE2_SELECT(a, b, m) _mm_or_pd(_mm_and_pd(m, b), _mm_andnot_pd(m, a))
#define SSE2_CMPLT(a, b) _mm_cmplt_pd(a, b)
static unsigned root_packet_sse2(const object_bvh *bvh, const double o[3][8], const double d[3][8], unsigned active,
                                 double t_max)
{
    ROOT_PACKET_BODY(__m128d, _mm, 2, SSE2_SELECT, SSE2_CMPLT, _mm_cmple_pd)
}

#ifdef OBJECT_BVH_AVX2
#define AVX2_SELECT(a, b, m) _mm256_blendv_pd(a, b, m)
#define AVX2_CMPLT(a, b) _mm256_cmp_pd(a, b, _CMP_LT_OQ)
__attribute__((target("avx2"))) static unsigned root_packet_avx2(const object_bvh *bvh, const double o[3][8],
                                                                 const double d[3][8], unsigned active, double t_max)
{
    ROOT_PACKET_BODY(__m256d, _mm256, 4, AVX2_SELECT, AVX2_CMPLT, AVX2_CMPLE)
}
#endif

unsigned object_bvh_flat_root_packet(const object_bvh *bvh, const double o[3][8], const double d[3][8],
                                     unsigned active, double t_max)
{
#ifdef OBJECT_BVH_AVX2
    if (bvh->avx2 && !atomic_load_explicit(&force_sse2, memory_order_relaxed))
        return root_packet_avx2(bvh, o, d, active, t_max);
#endif
    return root_packet_sse2(bvh, o, d, active, t_max);
}

uint64_t object_bvh_flat_own_leaves(const object_bvh *bvh)
{
    uint64_t own = 0;
    for (size_t i = 0; i < bvh->n_ids; i++)
        own |= (uint64_t)(bvh->leaf_lane[i] == i) << i;
    return own;
}

double object_bvh_flat_leaf_entry(const object_bvh *bvh, size_t i, const ray *r, double t_max)
{
    double entry;
    lane_slab(bvh, bvh->leaf_lane[i], r, t_max, &entry);
    return entry;
}

size_t object_bvh_flat_boxes(const object_bvh *bvh, const double **columns, size_t *stride, const uint32_t **leaves)
{
    *columns = bvh->flat;
    *stride = bvh->n_flat;
    *leaves = bvh->ids;
    return bvh->flat ? bvh->n_ids : 0;
}

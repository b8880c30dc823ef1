/* object_bvh.c - binned SAH build (Wald 2007, "On fast construction of
 * SAH-based bounding volume hierarchies") over object boxes, flattened
 * depth-first so a node's first child follows it, and stack traversal.
 * Scenes have thousands of objects at most: clarity over speed here; the
 * triangle kernel (mesh_bvh) is where speed matters. */
#include "object_bvh.h"

#include <emmintrin.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../math/float_err.h"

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
_Static_assert(3 * OBJECT_BVH_FLAT_MAX + 2 <= 64, "OBJECT_BVH_FLAT_MAX too large for a 64-bit lane mask");

struct object_bvh {
    node *nodes;
    size_t n_nodes;
    uint32_t *ids;
    size_t n_ids;
    /* Few objects (n_ids <= OBJECT_BVH_FLAT_MAX): every object's box in the
     * order of ids (lanes 0 .. n_ids-1), then every node's (from lane
     * n_obj_lanes, n_ids rounded up to even), as six columns lo x, y, z, hi
     * x, y, z of n_flat lanes, so one SSE2 loop does a ray's slab tests. */
    double *flat;
    size_t n_flat, n_obj_lanes;
};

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
        size_t lanes = (n + 1) & ~(size_t)1, m = lanes + ((b.n_nodes + 1) & ~(size_t)1);
        bvh->flat = aligned_alloc(16, 6 * m * sizeof(double));
        if (!bvh->flat) {
            object_bvh_free(bvh);
            return NULL;
        }
        bvh->n_flat = m;
        bvh->n_obj_lanes = lanes;
        for (size_t i = 0; i < m; i++) {
            aabb box = aabb_empty(); /* a padding lane, never looked at */
            if (i < n) {
                box = bounds[b.ids[i]];
            } else if (i >= lanes && i - lanes < b.n_nodes) {
                const node *nd = &b.nodes[i - lanes];
                box.lo = v3(nd->lo[0], nd->lo[1], nd->lo[2]);
                box.hi = v3(nd->hi[0], nd->hi[1], nd->hi[2]);
            }
            double col[6] = {box.lo.x, box.lo.y, box.lo.z, box.hi.x, box.hi.y, box.hi.z};
            for (int c = 0; c < 6; c++)
                bvh->flat[c * m + i] = col[c];
        }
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

/* slab_hit for every node at once, two nodes per SSE2 instruction (the same
 * operations in the same order, so the same answers bit for bit) over the
 * first `lanes` lanes: bit i of the result whether lane i's box meets
 * (0, t_max), entry[i] where the ray enters it. */
static uint64_t flat_slabs(const object_bvh *bvh, size_t lanes, const ray *r, double t_max, double *entry)
{
    const size_t m = bvh->n_flat;
    /* trav_setup's values, kept in registers */
    double ix = 1.0 / r->dir.x, iy = 1.0 / r->dir.y, iz = 1.0 / r->dir.z;
    const double *col = bvh->flat;
    const double *nx = col + (ix < 0 ? 3 : 0) * m, *fx = col + (ix < 0 ? 0 : 3) * m;
    const double *ny = col + (iy < 0 ? 4 : 1) * m, *fy = col + (iy < 0 ? 1 : 4) * m;
    const double *nz = col + (iz < 0 ? 5 : 2) * m, *fz = col + (iz < 0 ? 2 : 5) * m;
    const __m128d ox = _mm_set1_pd(r->org.x), oy = _mm_set1_pd(r->org.y), oz = _mm_set1_pd(r->org.z);
    const __m128d vx = _mm_set1_pd(ix), vy = _mm_set1_pd(iy), vz = _mm_set1_pd(iz);
    const __m128d widen = _mm_set1_pd(1 + 2 * gamma_n(3)), tmax = _mm_set1_pd(t_max);
    uint64_t mask = 0;
    for (size_t i = 0; i < lanes; i += 2) {
        /* near > t0 ? near : t0 is max_pd(near, t0); far < t1 ? far : t1 is min_pd(far, t1) */
        __m128d t0 = _mm_max_pd(_mm_mul_pd(_mm_sub_pd(_mm_load_pd(nx + i), ox), vx), _mm_setzero_pd());
        __m128d t1 = _mm_min_pd(_mm_mul_pd(_mm_mul_pd(_mm_sub_pd(_mm_load_pd(fx + i), ox), vx), widen), tmax);
        t0 = _mm_max_pd(_mm_mul_pd(_mm_sub_pd(_mm_load_pd(ny + i), oy), vy), t0);
        t1 = _mm_min_pd(_mm_mul_pd(_mm_mul_pd(_mm_sub_pd(_mm_load_pd(fy + i), oy), vy), widen), t1);
        t0 = _mm_max_pd(_mm_mul_pd(_mm_sub_pd(_mm_load_pd(nz + i), oz), vz), t0);
        t1 = _mm_min_pd(_mm_mul_pd(_mm_mul_pd(_mm_sub_pd(_mm_load_pd(fz + i), oz), vz), widen), t1);
        mask |= (uint64_t)_mm_movemask_pd(_mm_cmple_pd(t0, t1)) << i;
        _mm_store_pd(entry + i, t0);
    }
    return mask;
}

size_t object_bvh_flat_closest(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids, double *t_entry,
                               bool *leaf_first)
{
    /* object_bvh_intersect's walk with every slab test done up front: a node
     * it would enter with the closest hit so far at t is one whose box meets
     * (0, t_max) and starts at or before t; the caller checks the second
     * part at each leaf's first object (t only shrinks, and a box starts no
     * earlier than its parent's, so the order below is the walk's). */
    _Alignas(16) double entry_all[3 * OBJECT_BVH_FLAT_MAX + 2];
    uint64_t all = flat_slabs(bvh, bvh->n_flat, r, t_max, entry_all);
    uint64_t own = all; /* bit i: object i of ids (its own box) */
    uint64_t hit = all >> bvh->n_obj_lanes; /* bit i: node i */
    const double *entry = entry_all + bvh->n_obj_lanes;
    size_t k = 0;
    if (!(hit & 1))
        return 0;
    uint32_t stack[2 * OBJECT_BVH_FLAT_MAX];
    int sp = 0;
    uint32_t cur = 0;
    for (;;) {
        const node *nd = &bvh->nodes[cur];
        if (nd->count) {
            /* An object whose own box the segment misses cannot be hit. */
            bool first = true;
            for (uint32_t i = 0; i < nd->count; i++) {
                if (!(own >> (nd->offset + i) & 1))
                    continue;
                ids[k] = bvh->ids[nd->offset + i];
                t_entry[k] = entry[cur];
                leaf_first[k] = first;
                first = false;
                k++;
            }
        } else {
            uint32_t a = cur + 1, b = nd->offset;
            double dx = r->dir.x, dy = r->dir.y, dz = r->dir.z;
            double d = nd->axis == 0 ? dx : nd->axis == 1 ? dy : dz;
            if (1.0 / d < 0) { /* trav_setup's neg[axis] */
                uint32_t t = a;
                a = b, b = t;
            }
            if (descend(a, b, hit >> a & 1, hit >> b & 1, entry[a], entry[b], stack, &sp, &cur))
                continue;
        }
        /* pop, skipping nodes the segment misses */
        for (;;) {
            if (sp == 0)
                return k;
            cur = stack[--sp];
            if (hit >> cur & 1)
                break;
        }
    }
}

bool object_bvh_flat_single(const object_bvh *bvh)
{
    if (!bvh->flat || bvh->n_ids != 1 || bvh->n_nodes != 1 || bvh->nodes[0].count != 1)
        return false;
    /* the root's box is the object's, bit for bit (lane 0 and lane n_obj_lanes) */
    for (int c = 0; c < 6; c++)
        if (memcmp(&bvh->flat[c * bvh->n_flat], &bvh->flat[c * bvh->n_flat + bvh->n_obj_lanes], sizeof(double)))
            return false;
    return true;
}

size_t object_bvh_flat_candidates(const object_bvh *bvh, const ray *r, double t_max, uint32_t *ids,
                                  double *t_entry)
{
    _Alignas(16) double entry[OBJECT_BVH_FLAT_MAX + 1];
    uint64_t hit = flat_slabs(bvh, bvh->n_obj_lanes, r, t_max, entry) & ((1ull << bvh->n_ids) - 1);
    size_t k = 0;
    for (; hit; hit &= hit - 1) {
        int i = __builtin_ctzll(hit);
        ids[k] = bvh->ids[i];
        t_entry[k] = entry[i];
        k++;
    }
    return k;
}

size_t object_bvh_flat_boxes(const object_bvh *bvh, const double **columns, size_t *stride, const uint32_t **leaves)
{
    *columns = bvh->flat;
    *stride = bvh->n_flat;
    *leaves = bvh->ids;
    return bvh->flat ? bvh->n_ids : 0;
}

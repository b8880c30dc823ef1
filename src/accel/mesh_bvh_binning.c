/* mesh_bvh_binning.c - the builder's split search: references binned by
 * their centroids along all three axes at once (Wald 2007), the SAH sweep
 * over the bins, and the choice between a leaf, that object split and a
 * spatial split (mesh_bvh_spatial.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mesh_bvh_build_private.h"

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

split find_split(bctx *c, const bset *s, int depth, int n_threads)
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

/* mesh_bvh_stream_hybrid.h - the closest-hit stream's shared descent
 * (private to src/accel, AVX-512 only; included by
 * mesh_bvh_stream_closest_avx512.c after mesh_bvh_stream_closest.h): the 16
 * rays whose setup sc_setup made go down the first levels of the tree
 * together, each node's children tested against all of them in 16-lane
 * vectors, while more than SH_SWITCH rays enter a child. A child entered by
 * fewer, or a leaf, becomes a stack entry of each ray that enters it; when
 * the shared descent is done, each ray runs the single-ray traversal once,
 * over its own entries (closest8_seeded, with the constants sc_setup made),
 * nearest first. After Benthin et al. 2012 and Embree's hybrid traversal,
 * except that a ray leaves the packet once, with its stack, instead of
 * being restarted below each node.
 *
 * Same answers as the single-ray query, bit for bit: every ray's test of a
 * child is node8_hit_fused's arithmetic, lane by lane (its own near and far
 * planes by its direction's signs, so the packet's rays need not share an
 * octant), and its entries cover every subtree its single-ray traversal
 * could enter (the shared descent culls nothing by hits: none are found
 * before it ends). The order of visits then changes only the work: the
 * traversal keeps the least (t, prim) whatever the order (tie_bound).
 * Rays without the fused test, or whose entries would overflow, take the
 * single-ray traversal from the root. */
#ifndef PRISM_MESH_BVH_STREAM_HYBRID_H
#define PRISM_MESH_BVH_STREAM_HYBRID_H

#ifdef MBVH_HAVE_AVX2_PATH
#ifndef AVX512_FN
#define AVX512_FN __attribute__((target("avx2,fma,avx512f,avx512vl")))
#endif

/* A child more than this many rays enter is descended by the packet. */
#ifndef SH_SWITCH
#define SH_SWITCH 8
#endif
/* Stack entries a ray may collect in the shared descent. */
#define SH_SEEDS 64

typedef struct {
    uint32_t ref;
    uint32_t lanes;
} sh_entry;

typedef struct {
    stack_entry e[SC_LANES][SH_SEEDS];
    int n[SC_LANES];
} sh_seeds;

/* The shared descent of the rays `lanes` (fused, usable): their entries
 * into *Q. Returns the lanes whose entries overflowed. */
static AVX512_FN ALWAYS_INLINE unsigned sh_descend(const mesh_bvh *bvh, const sc_rays *S, unsigned lanes, sh_seeds *Q,
                                                   int cap)
{
    const __m512 rv0 = _mm512_load_ps(S->rv[0]), rv1 = _mm512_load_ps(S->rv[1]), rv2 = _mm512_load_ps(S->rv[2]);
    const __m512 pv0 = _mm512_load_ps(S->pv[0]), pv1 = _mm512_load_ps(S->pv[1]), pv2 = _mm512_load_ps(S->pv[2]);
    const __m512 slack = _mm512_load_ps(S->slack), tnear = _mm512_load_ps(S->tn);
    /* the single-ray query's first bound, best.t + slack with best.t = tfar */
    const __m512 tfar = _mm512_add_ps(_mm512_load_ps(S->tf), slack);
    const __m512 widen = _mm512_set1_ps(WIDEN_TFAR);
    const __m512i negs = _mm512_load_si512((const void *)S->negs);
    const __mmask16 n0 = _mm512_test_epi32_mask(negs, _mm512_set1_epi32(1));
    const __mmask16 n1 = _mm512_test_epi32_mask(negs, _mm512_set1_epi32(2));
    const __mmask16 n2 = _mm512_test_epi32_mask(negs, _mm512_set1_epi32(4));
    for (int i = 0; i < SC_LANES; i++)
        Q->n[i] = 0;
    unsigned overflow = 0;
    sh_entry stack[MBVH_STACK_SIZE];
    int sp = 0;
    stack[sp++] = (sh_entry){bvh->root, lanes};
    while (sp) {
        sh_entry e = stack[--sp];
        const mbvh_node8 *n = &bvh->nodes8[e.ref];
        const __mmask16 in = (__mmask16)e.lanes;
        for (int c = 0; c < MBVH_WIDTH8; c++) {
            uint32_t child = n->child[c];
            if (child == MBVH_EMPTY)
                continue;
            __m512 lo0 = _mm512_set1_ps(n->box[0][c]), hi0 = _mm512_set1_ps(n->box[1][c]);
            __m512 lo1 = _mm512_set1_ps(n->box[2][c]), hi1 = _mm512_set1_ps(n->box[3][c]);
            __m512 lo2 = _mm512_set1_ps(n->box[4][c]), hi2 = _mm512_set1_ps(n->box[5][c]);
            __m512 tnx = _mm512_fmsub_ps(_mm512_mask_mov_ps(lo0, n0, hi0), rv0, pv0);
            __m512 tny = _mm512_fmsub_ps(_mm512_mask_mov_ps(lo1, n1, hi1), rv1, pv1);
            __m512 tnz = _mm512_fmsub_ps(_mm512_mask_mov_ps(lo2, n2, hi2), rv2, pv2);
            __m512 tfx = _mm512_fmsub_ps(_mm512_mask_mov_ps(hi0, n0, lo0), rv0, pv0);
            __m512 tfy = _mm512_fmsub_ps(_mm512_mask_mov_ps(hi1, n1, lo1), rv1, pv1);
            __m512 tfz = _mm512_fmsub_ps(_mm512_mask_mov_ps(hi2, n2, lo2), rv2, pv2);
            /* node8_hit_fused's operations, in its order */
            __m512 tn = _mm512_max_ps(_mm512_max_ps(tnx, tny), _mm512_max_ps(tnz, tnear));
            __m512 tf = _mm512_min_ps(_mm512_min_ps(tfx, tfy), tfz);
            tf = _mm512_min_ps(_mm512_fmadd_ps(tf, widen, slack), tfar);
            unsigned m = (unsigned)_mm512_mask_cmp_ps_mask(in, tn, tf, _CMP_LE_OQ);
            if (!m)
                continue;
            if (!(child & MBVH_LEAF_BIT) && __builtin_popcount(m) > SH_SWITCH) {
                stack[sp++] = (sh_entry){child, m};
                continue;
            }
            _Alignas(64) float t[SC_LANES];
            _mm512_store_ps(t, tn);
            for (; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                int k = Q->n[i];
                if (k == cap) {
                    overflow |= 1u << i;
                    continue;
                }
                Q->e[i][k] = (stack_entry){child, t[i]};
                Q->n[i] = k + 1;
            }
        }
    }
    return overflow;
}

/* Lane i's entries far to near (the last is popped first), by insertion. */
static AVX512_FN ALWAYS_INLINE void sh_sort(stack_entry *e, int n)
{
    for (int j = 1; j < n; j++) {
        stack_entry x = e[j];
        int k = j;
        for (; k > 0 && e[k - 1].t < x.t; k--)
            e[k] = e[k - 1];
        e[k] = x;
    }
}

/* Lane i through the single-ray traversal over its entries. */
static AVX512_FN NOINLINE int sh_trace(const mesh_bvh *bvh, const sc_rays *S, int i, stack_entry *e, int n,
                                       mesh_hit *h)
{
    tray r;
    tray8 q;
    sc_tray(S, i, &r, &q);
    sh_sort(e, n);
    return closest8_seeded(bvh, &r, &q, 1, S->tn[i], S->tf[i], h, 0, 0, 0, e[n - 1].ref, NULL, e, n - 1);
}

static AVX512_FN ALWAYS_INLINE void sh_intersect_stream(const mesh_bvh *bvh, const float *rec, size_t n,
                                                        mesh_hit_record *out)
{
    sc_rays S;
    sh_seeds Q;
    /* seeds + the pushes below them (7 per level, +8) within the traversal's stack */
    int cap = MBVH_STACK_SIZE - 7 * bvh->stats.max_depth - 8;
    cap = cap < SH_SEEDS ? cap : SH_SEEDS;
    const int shared = !(bvh->root & MBVH_LEAF_BIT) && cap > 0;
    for (size_t i0 = 0; i0 < n; i0 += SC_LANES, rec += 8 * SC_LANES, out += SC_LANES) {
        int k = n - i0 < SC_LANES ? (int)(n - i0) : SC_LANES;
        sc_load(&S, rec, k);
        sc_setup(&S, bvh->fused_slack_max);
        unsigned pk = 0;
        for (int i = 0; i < k; i++)
            pk |= (unsigned)(S.usable[i] & S.fused[i] & 1) << i;
        unsigned redo = 0;
        if (shared && __builtin_popcount(pk) > SH_SWITCH)
            redo = sh_descend(bvh, &S, pk, &Q, cap);
        else
            pk = 0;
        for (int i = 0; i < k; i++) {
            mesh_hit h;
            int hit;
            if ((pk & ~redo) >> i & 1)
                hit = Q.n[i] && sh_trace(bvh, &S, i, Q.e[i], Q.n[i], &h);
            else
                hit = S.usable[i] && sc_trace(bvh, &S, i, &h);
            sc_write(&out[i], hit, &h);
        }
    }
}
#endif

#endif

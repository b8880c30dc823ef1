/* mesh_bvh_stream_hybrid.h - the closest-hit stream's shared descent
 * (private to src/accel; included after mesh_bvh_stream_closest.h by
 * mesh_bvh_stream_closest.c for AVX2, the 16 lanes as two 8-lane vectors,
 * and by mesh_bvh_stream_closest_avx512.c with SH_AVX512, one 16-lane
 * vector): the 16 rays whose setup sc_setup made go down the first levels
 * of the tree together, each node's children tested against all of them,
 * while more than SH_SWITCH rays enter a child. A child entered by fewer,
 * or a leaf, becomes a stack entry of each ray that enters it; when the
 * shared descent is done, each ray runs the single-ray traversal once, over
 * its own entries nearest first (closest8_seeded, with the constants
 * sc_setup made). After Benthin et al. 2012 and Embree's hybrid traversal,
 * except that a ray leaves the packet once, with its stack, instead of
 * being set up again below each node where it goes alone.
 *
 * Same answers as the single-ray query, bit for bit: every ray's test of a
 * child is node8_hit_fused's arithmetic, lane by lane (its own near and far
 * planes by its direction's signs, so the packet's rays need not share an
 * octant), and its entries cover every subtree its single-ray traversal
 * could enter (the shared descent culls nothing by hits: none are found
 * before it ends). The order of visits then changes only the work: the
 * traversal keeps the least (t, prim) whatever the order (tie_bound).
 * Rays without the fused test, or whose entries would overflow, take the
 * single-ray traversal from the root (sc_trace). */
#ifndef PRISM_MESH_BVH_STREAM_HYBRID_H
#define PRISM_MESH_BVH_STREAM_HYBRID_H

#ifdef MBVH_HAVE_AVX2_PATH
/* SH_FN: the including file's instruction set (AVX2_FN, or AVX-512F + VL
 * with SH_AVX512: the 16 lanes in one vector, masks in mask registers). */
#ifndef SH_FN
#define SH_FN AVX2_FN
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

/* The lanes' constants of the child test, and the test: child c of n
 * against the lanes `in`, each lane node8_hit_fused's operations in its
 * order with its own near and far planes; the lanes that enter it, their
 * entry distances in *tn_out (sh_store_t puts them in an array). */
#ifdef SH_AVX512
typedef struct {
    __m512 rv0, rv1, rv2, pv0, pv1, pv2, slack, tnear, tfar;
    __mmask16 n0, n1, n2;
} sh_lanes;
typedef __m512 sh_tv;

static SH_FN ALWAYS_INLINE void sh_lanes_of(const sc_rays *S, sh_lanes *L)
{
    L->rv0 = _mm512_load_ps(S->rv[0]), L->rv1 = _mm512_load_ps(S->rv[1]), L->rv2 = _mm512_load_ps(S->rv[2]);
    L->pv0 = _mm512_load_ps(S->pv[0]), L->pv1 = _mm512_load_ps(S->pv[1]), L->pv2 = _mm512_load_ps(S->pv[2]);
    L->slack = _mm512_load_ps(S->slack);
    L->tnear = _mm512_load_ps(S->tn);
    /* the single-ray query's first bound, best.t + slack with best.t = tfar */
    L->tfar = _mm512_add_ps(_mm512_load_ps(S->tf), L->slack);
    const __m512i negs = _mm512_load_si512((const void *)S->negs);
    L->n0 = _mm512_test_epi32_mask(negs, _mm512_set1_epi32(1));
    L->n1 = _mm512_test_epi32_mask(negs, _mm512_set1_epi32(2));
    L->n2 = _mm512_test_epi32_mask(negs, _mm512_set1_epi32(4));
}

static SH_FN ALWAYS_INLINE unsigned sh_child(const mbvh_node8 *n, int c, const sh_lanes *L, unsigned in, sh_tv *tn_out)
{
    __m512 lo0 = _mm512_set1_ps(n->box[0][c]), hi0 = _mm512_set1_ps(n->box[1][c]);
    __m512 lo1 = _mm512_set1_ps(n->box[2][c]), hi1 = _mm512_set1_ps(n->box[3][c]);
    __m512 lo2 = _mm512_set1_ps(n->box[4][c]), hi2 = _mm512_set1_ps(n->box[5][c]);
    __m512 tnx = _mm512_fmsub_ps(_mm512_mask_mov_ps(lo0, L->n0, hi0), L->rv0, L->pv0);
    __m512 tny = _mm512_fmsub_ps(_mm512_mask_mov_ps(lo1, L->n1, hi1), L->rv1, L->pv1);
    __m512 tnz = _mm512_fmsub_ps(_mm512_mask_mov_ps(lo2, L->n2, hi2), L->rv2, L->pv2);
    __m512 tfx = _mm512_fmsub_ps(_mm512_mask_mov_ps(hi0, L->n0, lo0), L->rv0, L->pv0);
    __m512 tfy = _mm512_fmsub_ps(_mm512_mask_mov_ps(hi1, L->n1, lo1), L->rv1, L->pv1);
    __m512 tfz = _mm512_fmsub_ps(_mm512_mask_mov_ps(hi2, L->n2, lo2), L->rv2, L->pv2);
    __m512 tn = _mm512_max_ps(_mm512_max_ps(tnx, tny), _mm512_max_ps(tnz, L->tnear));
    __m512 tf = _mm512_min_ps(_mm512_min_ps(tfx, tfy), tfz);
    tf = _mm512_min_ps(_mm512_fmadd_ps(tf, _mm512_set1_ps(WIDEN_TFAR), L->slack), L->tfar);
    *tn_out = tn;
    return (unsigned)_mm512_mask_cmp_ps_mask((__mmask16)in, tn, tf, _CMP_LE_OQ);
}

static SH_FN ALWAYS_INLINE void sh_store_t(float *t, sh_tv tn) { _mm512_store_ps(t, tn); }
#else
/* AVX2: the 16 lanes as two vectors of 8. */
typedef struct {
    __m256 neg[3][2], tfar[2];
    const sc_rays *S;
} sh_lanes;
typedef struct {
    __m256 h[2];
} sh_tv;

static SH_FN ALWAYS_INLINE void sh_lanes_of(const sc_rays *S, sh_lanes *L)
{
    L->S = S;
    for (int h = 0; h < 2; h++) {
        __m256i negs = _mm256_load_si256((const __m256i *)(const void *)(S->negs + 8 * h));
        for (int a = 0; a < 3; a++)
            L->neg[a][h] = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
                _mm256_and_si256(negs, _mm256_set1_epi32(1 << a)), _mm256_set1_epi32(1 << a)));
        L->tfar[h] = _mm256_add_ps(_mm256_load_ps(S->tf + 8 * h), _mm256_load_ps(S->slack + 8 * h));
    }
}

/* One axis: the entry and exit distances of lanes h..h+7. */
#define SH_AXIS(a, tn_, tf_) \
    do { \
        __m256 lo = _mm256_set1_ps(n->box[2 * (a)][c]), hi = _mm256_set1_ps(n->box[2 * (a) + 1][c]); \
        __m256 rv = _mm256_load_ps(S->rv[a] + 8 * h), pv = _mm256_load_ps(S->pv[a] + 8 * h); \
        tn_ = _mm256_fmsub_ps(_mm256_blendv_ps(lo, hi, L->neg[a][h]), rv, pv); \
        tf_ = _mm256_fmsub_ps(_mm256_blendv_ps(hi, lo, L->neg[a][h]), rv, pv); \
    } while (0)

static SH_FN ALWAYS_INLINE unsigned sh_child(const mbvh_node8 *n, int c, const sh_lanes *L, unsigned in, sh_tv *tn_out)
{
    const sc_rays *S = L->S;
    unsigned m = 0;
    for (int h = 0; h < 2; h++) {
        __m256 tnx, tny, tnz, tfx, tfy, tfz;
        SH_AXIS(0, tnx, tfx);
        SH_AXIS(1, tny, tfy);
        SH_AXIS(2, tnz, tfz);
        __m256 tn = _mm256_max_ps(_mm256_max_ps(tnx, tny), _mm256_max_ps(tnz, _mm256_load_ps(S->tn + 8 * h)));
        __m256 tf = _mm256_min_ps(_mm256_min_ps(tfx, tfy), tfz);
        tf = _mm256_min_ps(_mm256_fmadd_ps(tf, _mm256_set1_ps(WIDEN_TFAR), _mm256_load_ps(S->slack + 8 * h)),
                           L->tfar[h]);
        tn_out->h[h] = tn;
        m |= (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(tn, tf, _CMP_LE_OQ)) << (8 * h);
    }
    return m & in;
}
#undef SH_AXIS

static SH_FN ALWAYS_INLINE void sh_store_t(float *t, sh_tv tn)
{
    _mm256_store_ps(t, tn.h[0]);
    _mm256_store_ps(t + 8, tn.h[1]);
}
#endif

/* The shared descent of the rays `lanes` (fused, usable): their entries
 * into *Q. Returns the lanes whose entries overflowed. */
static SH_FN ALWAYS_INLINE unsigned sh_descend(const mesh_bvh *bvh, const sc_rays *S, unsigned lanes, sh_seeds *Q,
                                               int cap)
{
    sh_lanes L;
    sh_lanes_of(S, &L);
    for (int i = 0; i < SC_LANES; i++)
        Q->n[i] = 0;
    unsigned overflow = 0;
    sh_entry stack[MBVH_STACK_SIZE];
    int sp = 0;
    stack[sp++] = (sh_entry){bvh->root, lanes};
    while (sp) {
        sh_entry e = stack[--sp];
        const mbvh_node8 *n = &bvh->nodes8[e.ref];
        /* All 8 children first, without a branch (an empty slot's inverted
         * box lets no lane in), then what their lanes do. */
        _Alignas(64) float t[MBVH_WIDTH8][SC_LANES];
        unsigned ms[MBVH_WIDTH8];
        for (int c = 0; c < MBVH_WIDTH8; c++) {
            sh_tv tn;
            ms[c] = sh_child(n, c, &L, e.lanes, &tn);
            sh_store_t(t[c], tn);
        }
        for (int c = 0; c < MBVH_WIDTH8; c++) {
            unsigned m = ms[c];
            if (!m)
                continue;
            uint32_t child = n->child[c];
            if (!(child & MBVH_LEAF_BIT) && __builtin_popcount(m) > SH_SWITCH) {
                stack[sp++] = (sh_entry){child, m};
                continue;
            }
            for (; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                int k = Q->n[i], full = k == cap;
                /* a full lane's entries are dropped: it starts again from the root */
                Q->e[i][k - full] = (stack_entry){child, t[c][i]};
                Q->n[i] = k + !full;
                overflow |= (unsigned)full << i;
            }
        }
    }
    return overflow;
}

/* Lane i's entries far to near (the last is popped first), by insertion. */
static SH_FN ALWAYS_INLINE void sh_sort(stack_entry *e, int n)
{
    for (int j = 1; j < n; j++) {
        stack_entry x = e[j];
        int k = j;
        for (; k > 0 && e[k - 1].t < x.t; k--)
            e[k] = e[k - 1];
        e[k] = x;
    }
}

/* Lane i through the single-ray traversal over its n (>= 1) entries. */
static SH_FN NOINLINE int sh_trace(const mesh_bvh *bvh, const sc_rays *S, int i, stack_entry *e, int n,
                                   mesh_hit *h)
{
    tray r;
    tray8 q;
    sc_tray(S, i, &r, &q);
    sh_sort(e, n);
    return closest8_seeded(bvh, &r, &q, 1, S->tn[i], S->tf[i], h, 0, 0, 0, e[n - 1].ref, NULL, e, n - 1);
}

static SH_FN ALWAYS_INLINE void sh_intersect_stream(const mesh_bvh *bvh, const float *rec, size_t n,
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

/* mesh_bvh_packet16_avx512.c - packets of 16 rays in the 16 lanes of an
 * AVX-512 vector, active lanes in mask registers: the traversal of
 * mesh_bvh_packet8.h (frustum of the packet against a node's 8 children,
 * then each child the frustum lets through against every lane, triangles one
 * at a time against every lane, subtrees few lanes enter finished ray by
 * ray) with twice the rays per node visit and per triangle fetch, as
 * Embree's 16-wide hybrid packets on AVX-512 CPUs. Chosen at run time where
 * the CPU has AVX-512F (mesh_bvh_packet.c).
 *
 * Same answers, bit for bit, as the single-ray queries: each lane does the
 * single-ray arithmetic in the same operations and order (the fused slab
 * test, Woop's test with its double-precision edge fallback, the (t, prim)
 * tie rule), only 16 at a time. */
#include "mesh_bvh_packet8.h"
#include "mesh_bvh_packet_private.h"

#ifdef MBVH_HAVE_AVX2_PATH
#define AVX512_FN __attribute__((target("avx2,fma,avx512f,avx512vl")))
#define P16 MESH_PACKET16_SIZE

/* A subtree at most this many of the packet's rays enter is finished ray by
 * ray (Benthin et al. 2012). */
#ifndef PK16_SWITCH
#define PK16_SWITCH 2
#endif
/* An any-hit leaf at most this many rays reach is tested ray by ray (the
 * single-ray leaf test, 8 triangles a pass) instead of one triangle at a
 * time across 16 lanes: shadow sets 1.6-2.9% faster at 1; at 2 even, at 4
 * slower; for closest hits slower even at 1. */
#ifndef PK16_LEAF_SWITCH
#define PK16_LEAF_SWITCH 1
#endif

typedef struct {
    __m512 org[3], rdir[3], ordir[3], slack, tnear, tfar;
    __m512 sx, sy, sz, okx, oky, okz; /* Woop's shear, per lane, made at the first leaf */
    /* The frustum, broadcast over a node's 8 children (pk8's). */
    __m256 rmin[3], rmax[3], pmin[3], pmax[3], tnear_min, slack_max;
    size_t near_[3], far_[3];
    size_t ko[3];
    int kx, ky, kz, woop_ready;
    const mesh_ray16 *rays;
} pk16;

static AVX512_FN ALWAYS_INLINE __m512 p16_abs(__m512 v)
{
    return _mm512_castsi512_ps(_mm512_and_epi32(_mm512_castps_si512(v), _mm512_set1_epi32(0x7fffffff)));
}

static AVX512_FN ALWAYS_INLINE __m512 p16_xor(__m512 a, __m512 b)
{
    return _mm512_castsi512_ps(_mm512_xor_epi32(_mm512_castps_si512(a), _mm512_castps_si512(b)));
}

/* Sign bits as a lane mask (movemask). */
static AVX512_FN ALWAYS_INLINE unsigned p16_signs(__m512 v)
{
    return (unsigned)_mm512_cmplt_epi32_mask(_mm512_castps_si512(v), _mm512_setzero_si512());
}

/* pk8_setup for 16 lanes: the same per-lane checks, the same choice of the
 * packet (rays sharing the node rows and Woop axes of the first eligible
 * ray, or the most common such pattern), the frustum over its rays. */
static AVX512_FN ALWAYS_INLINE void pk16_setup(const mesh_bvh *bvh, const mesh_ray16 *R, unsigned active, pk16 *p,
                                              unsigned *packet, unsigned *alone)
{
    const __m512 zero = _mm512_setzero_ps();
    p->sx = p->sy = p->sz = p->okx = p->oky = p->okz = zero;
    p->woop_ready = 0;
    p->rays = R;
    __m512 o[3], d[3], rv[3], pv[3];
    for (int a = 0; a < 3; a++) {
        o[a] = _mm512_load_ps(R->org[a]);
        d[a] = _mm512_load_ps(R->dir[a]);
    }
    __m512 tn = _mm512_load_ps(R->tnear), tf = _mm512_load_ps(R->tfar);
    __m512 chk = zero;
    __mmask16 dzero = 0xffff;
    for (int a = 0; a < 3; a++) {
        chk = _mm512_add_ps(chk, _mm512_add_ps(_mm512_sub_ps(o[a], o[a]), _mm512_sub_ps(d[a], d[a])));
        dzero &= _mm512_cmp_ps_mask(d[a], zero, _CMP_EQ_OQ);
    }
    __mmask16 usable = _mm512_cmp_ps_mask(chk, zero, _CMP_EQ_OQ) & _mm512_cmp_ps_mask(tn, tf, _CMP_LE_OQ) & ~dzero;
    __m512 fin = zero, pmax = zero, dmax = zero;
    for (int a = 0; a < 3; a++) {
        rv[a] = _mm512_div_ps(_mm512_set1_ps(1.0f), d[a]);
        pv[a] = _mm512_mul_ps(o[a], rv[a]);
        fin = _mm512_add_ps(fin, _mm512_add_ps(_mm512_sub_ps(pv[a], pv[a]), _mm512_sub_ps(rv[a], rv[a])));
        pmax = _mm512_max_ps(pmax, p16_abs(pv[a]));
        dmax = _mm512_max_ps(dmax, p16_abs(d[a]));
    }
    __m512 slack = _mm512_mul_ps(_mm512_set1_ps(3.0f), _mm512_mul_ps(pmax, _mm512_set1_ps(0x1p-23f)));
    __mmask16 fused = _mm512_cmp_ps_mask(fin, zero, _CMP_EQ_OQ) &
                      _mm512_cmp_ps_mask(_mm512_mul_ps(slack, dmax), _mm512_set1_ps(bvh->fused_slack_max), _CMP_LE_OQ);
    unsigned use = (unsigned)usable & active;
    unsigned elig = (unsigned)fused & use;
    __m512 ax = p16_abs(d[0]), ay = p16_abs(d[1]), az = p16_abs(d[2]);
    __mmask16 gxy = _mm512_cmp_ps_mask(ax, ay, _CMP_GT_OQ);
    unsigned bits[5] = {p16_signs(d[0]), p16_signs(d[1]), p16_signs(d[2]),
                        (unsigned)(gxy & _mm512_cmp_ps_mask(ax, az, _CMP_GT_OQ)),
                        (unsigned)(~gxy & _mm512_cmp_ps_mask(ay, az, _CMP_GT_OQ)) & 0xffffu};
    int bestc = 0;
    unsigned pk = pk_choose(bits, elig, &bestc);
    if (__builtin_popcount(pk) <= PK16_SWITCH)
        pk = 0;
    *packet = pk;
    *alone = use & ~pk;
    for (int a = 0; a < 3; a++) {
        p->org[a] = o[a];
        p->rdir[a] = rv[a];
        p->ordir[a] = pv[a];
    }
    p->slack = slack;
    p->tnear = tn;
    p->tfar = tf;
    const __mmask16 in = (__mmask16)pk;
    for (int a = 0; a < 3; a++) {
        p->rmin[a] = _mm256_set1_ps(_mm512_mask_reduce_min_ps(in, rv[a]));
        p->rmax[a] = _mm256_set1_ps(_mm512_mask_reduce_max_ps(in, rv[a]));
        p->pmin[a] = _mm256_set1_ps(_mm512_mask_reduce_min_ps(in, pv[a]));
        p->pmax[a] = _mm256_set1_ps(_mm512_mask_reduce_max_ps(in, pv[a]));
    }
    p->tnear_min = _mm256_set1_ps(_mm512_mask_reduce_min_ps(in, tn));
    p->slack_max = _mm256_set1_ps(_mm512_mask_reduce_max_ps(in, slack));
    pk_axes(bestc, p->near_, p->far_, &p->kx, &p->ky, &p->kz, p->ko);
}

static AVX512_FN ALWAYS_INLINE void pk16_woop(pk16 *p)
{
    const mesh_ray16 *R = p->rays;
    __m512 dz = _mm512_load_ps(R->dir[p->kz]);
    p->sx = _mm512_div_ps(_mm512_load_ps(R->dir[p->kx]), dz);
    p->sy = _mm512_div_ps(_mm512_load_ps(R->dir[p->ky]), dz);
    p->sz = _mm512_div_ps(_mm512_set1_ps(1.0f), dz);
    p->okx = p->org[p->kx];
    p->oky = p->org[p->ky];
    p->okz = p->org[p->kz];
    p->woop_ready = 1;
}

/* pk8_frustum: the 8 children against the packet's frustum. */
static AVX512_FN ALWAYS_INLINE unsigned pk16_frustum(const mbvh_node8 *n, const pk16 *p, __m256 tfar_f,
                                                     __m256 *tn_out)
{
    const __m256 zero = _mm256_setzero_ps();
    __m256 tn = p->tnear_min, tf = _mm256_set1_ps(INFINITY);
    for (int a = 0; a < 3; a++) {
        __m256 bn = ROW8(n, p->near_[a]), bf = ROW8(n, p->far_[a]);
        __m256 rn = _mm256_blendv_ps(p->rmin[a], p->rmax[a], _mm256_cmp_ps(bn, zero, _CMP_LT_OQ));
        __m256 rf = _mm256_blendv_ps(p->rmax[a], p->rmin[a], _mm256_cmp_ps(bf, zero, _CMP_LT_OQ));
        tn = _mm256_max_ps(tn, _mm256_fmsub_ps(bn, rn, p->pmax[a]));
        tf = _mm256_min_ps(tf, _mm256_fmsub_ps(bf, rf, p->pmin[a]));
    }
    tf = _mm256_min_ps(_mm256_fmadd_ps(tf, _mm256_set1_ps(WIDEN_TFAR), p->slack_max), tfar_f);
    *tn_out = tn;
    return (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(tn, tf, _CMP_LE_OQ));
}

/* node8_hit_fused for child c and every lane of `lanes`. */
#define PK16ROW(n, off, c) _mm512_set1_ps(((const float *)((const char *)(n) + (off)))[c])
static AVX512_FN ALWAYS_INLINE __mmask16 pk16_child(const mbvh_node8 *n, int c, const pk16 *p, __m512 tfar_v,
                                                   __mmask16 lanes, __m512 *tn_out)
{
    __m512 tnx = _mm512_fmsub_ps(PK16ROW(n, p->near_[0], c), p->rdir[0], p->ordir[0]);
    __m512 tny = _mm512_fmsub_ps(PK16ROW(n, p->near_[1], c), p->rdir[1], p->ordir[1]);
    __m512 tnz = _mm512_fmsub_ps(PK16ROW(n, p->near_[2], c), p->rdir[2], p->ordir[2]);
    __m512 tfx = _mm512_fmsub_ps(PK16ROW(n, p->far_[0], c), p->rdir[0], p->ordir[0]);
    __m512 tfy = _mm512_fmsub_ps(PK16ROW(n, p->far_[1], c), p->rdir[1], p->ordir[1]);
    __m512 tfz = _mm512_fmsub_ps(PK16ROW(n, p->far_[2], c), p->rdir[2], p->ordir[2]);
    __m512 tn = _mm512_max_ps(_mm512_max_ps(tnx, tny), _mm512_max_ps(tnz, p->tnear));
    __m512 tf = _mm512_min_ps(_mm512_min_ps(tfx, tfy), tfz);
    tf = _mm512_min_ps(_mm512_fmadd_ps(tf, _mm512_set1_ps(WIDEN_TFAR), p->slack), tfar_v);
    *tn_out = tn;
    return _mm512_mask_cmp_ps_mask(lanes, tn, tf, _CMP_LE_OQ);
}
#undef PK16ROW

/* edges_inside8 / edges_zero8 / edge_fallback8 on 16 lanes. */
static AVX512_FN ALWAYS_INLINE __mmask16 p16_edges_inside(__m512 U, __m512 V, __m512 W, __mmask16 lanes)
{
    const __m512 zero = _mm512_setzero_ps();
    __mmask16 pos = _mm512_mask_cmp_ps_mask(_mm512_mask_cmp_ps_mask(_mm512_cmp_ps_mask(U, zero, _CMP_GE_OQ), V, zero,
                                                                    _CMP_GE_OQ),
                                            W, zero, _CMP_GE_OQ);
    __mmask16 neg = _mm512_mask_cmp_ps_mask(_mm512_mask_cmp_ps_mask(_mm512_cmp_ps_mask(U, zero, _CMP_LE_OQ), V, zero,
                                                                    _CMP_LE_OQ),
                                            W, zero, _CMP_LE_OQ);
    return (pos | neg) & lanes;
}

static AVX512_FN ALWAYS_INLINE __mmask16 p16_edges_zero(__m512 U, __m512 V, __m512 W)
{
    const __m512 zero = _mm512_setzero_ps();
    return _mm512_cmp_ps_mask(U, zero, _CMP_EQ_OQ) | _mm512_cmp_ps_mask(V, zero, _CMP_EQ_OQ) |
           _mm512_cmp_ps_mask(W, zero, _CMP_EQ_OQ);
}

static AVX512_FN void p16_edge_fallback(__m512 *U, __m512 *V, __m512 *W, __m512 ax, __m512 ay, __m512 bx, __m512 by,
                                        __m512 cx, __m512 cy, unsigned zl)
{
    _Alignas(64) float fu[P16], fv[P16], fw[P16], fax[P16], fay[P16], fbx[P16], fby[P16], fcx[P16], fcy[P16];
    _mm512_store_ps(fu, *U);
    _mm512_store_ps(fv, *V);
    _mm512_store_ps(fw, *W);
    _mm512_store_ps(fax, ax);
    _mm512_store_ps(fay, ay);
    _mm512_store_ps(fbx, bx);
    _mm512_store_ps(fby, by);
    _mm512_store_ps(fcx, cx);
    _mm512_store_ps(fcy, cy);
    for (int q = 0; q < P16; q += 4)
        if ((zl >> q) & 15)
            edge_fallback(fu + q, fv + q, fw + q, fax + q, fay + q, fbx + q, fby + q, fcx + q, fcy + q,
                          (int)((zl >> q) & 15));
    *U = _mm512_load_ps(fu);
    *V = _mm512_load_ps(fv);
    *W = _mm512_load_ps(fw);
}

/* pk8_triangle on 16 lanes: Woop's test of triangle j of blk, the lanes of
 * `lanes` with tnear |det| <= T' <= bound |det|, and T', |det|, V', W'. */
static AVX512_FN ALWAYS_INLINE __mmask16 pk16_triangle(const mbvh_tri4 *blk, int j, const pk16 *p, __mmask16 lanes,
                                                      __m512 bound, __m512 *Tp_o, __m512 *adet_o, __m512 *V_o,
                                                      __m512 *W_o, const int uv)
{
#define VTX(vi, k) _mm512_set1_ps(((const float *)((const char *)blk->v[vi] + p->ko[k]))[j])
    __m512 az = _mm512_sub_ps(VTX(0, 2), p->okz);
    __m512 bz = _mm512_sub_ps(VTX(1, 2), p->okz);
    __m512 cz = _mm512_sub_ps(VTX(2, 2), p->okz);
    __m512 ax = _mm512_sub_ps(_mm512_sub_ps(VTX(0, 0), p->okx), _mm512_mul_ps(p->sx, az));
    __m512 ay = _mm512_sub_ps(_mm512_sub_ps(VTX(0, 1), p->oky), _mm512_mul_ps(p->sy, az));
    __m512 bx = _mm512_sub_ps(_mm512_sub_ps(VTX(1, 0), p->okx), _mm512_mul_ps(p->sx, bz));
    __m512 by = _mm512_sub_ps(_mm512_sub_ps(VTX(1, 1), p->oky), _mm512_mul_ps(p->sy, bz));
    __m512 cx = _mm512_sub_ps(_mm512_sub_ps(VTX(2, 0), p->okx), _mm512_mul_ps(p->sx, cz));
    __m512 cy = _mm512_sub_ps(_mm512_sub_ps(VTX(2, 1), p->oky), _mm512_mul_ps(p->sy, cz));
#undef VTX
    __m512 U = _mm512_sub_ps(_mm512_mul_ps(cx, by), _mm512_mul_ps(cy, bx));
    __m512 V = _mm512_sub_ps(_mm512_mul_ps(ax, cy), _mm512_mul_ps(ay, cx));
    __m512 W = _mm512_sub_ps(_mm512_mul_ps(bx, ay), _mm512_mul_ps(by, ax));
    __mmask16 m = p16_edges_inside(U, V, W, lanes);
    if (!m)
        return 0;
    unsigned zl = (unsigned)(p16_edges_zero(U, V, W) & m);
    if (zl) {
        p16_edge_fallback(&U, &V, &W, ax, ay, bx, by, cx, cy, zl);
        m = p16_edges_inside(U, V, W, lanes);
        if (!m)
            return 0;
    }
    __m512 det = _mm512_add_ps(_mm512_add_ps(U, V), W);
    __m512 T = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(U, _mm512_mul_ps(p->sz, az)),
                                           _mm512_mul_ps(V, _mm512_mul_ps(p->sz, bz))),
                             _mm512_mul_ps(W, _mm512_mul_ps(p->sz, cz)));
    __m512 dsign = _mm512_castsi512_ps(
        _mm512_and_epi32(_mm512_castps_si512(det), _mm512_set1_epi32((int)0x80000000u)));
    __m512 Tp = p16_xor(T, dsign);
    __m512 adet = p16_xor(det, dsign);
    m = _mm512_mask_cmp_ps_mask(m, Tp, _mm512_mul_ps(p->tnear, adet), _CMP_GE_OQ);
    m = _mm512_mask_cmp_ps_mask(m, Tp, _mm512_mul_ps(bound, adet), _CMP_LE_OQ);
    m = _mm512_mask_cmp_ps_mask(m, det, _mm512_setzero_ps(), _CMP_NEQ_UQ);
    *Tp_o = Tp;
    *adet_o = adet;
    if (uv) {
        *V_o = p16_xor(V, dsign);
        *W_o = p16_xor(W, dsign);
    }
    return m;
}

/* Eight records into lanes h..h+7. */
static AVX512_FN ALWAYS_INLINE void p16_load8(const float *rec, mesh_ray16 *out, int h)
{
    pk_transpose8(rec, out->org[0] + h, out->org[1] + h, out->org[2] + h, out->tnear + h, out->dir[0] + h,
                  out->dir[1] + h, out->dir[2] + h, out->tfar + h);
}

#define PK16_LANE_RAY(R, i, o, d) \
    const float o[3] = {(R)->org[0][i], (R)->org[1][i], (R)->org[2][i]}; \
    const float d[3] = {(R)->dir[0][i], (R)->dir[1][i], (R)->dir[2][i]}

typedef struct {
    __m512 t, bound, V, W, D;
    __m512i prim;
} pk16_best;

typedef struct {
    __m512 tn;
    uint32_t ref, lanes;
} pk16_entry;

static AVX512_FN ALWAYS_INLINE float p16_lane(__m512 v, int i)
{
    return _mm512_cvtss_f32(_mm512_permutexvar_ps(_mm512_set1_epi32(i), v));
}

/* Lane i finished ray by ray from node ref with its best hit so far. */
static AVX512_FN void pk16_lane_closest(const mesh_bvh *bvh, const mesh_ray16 *R, int i, uint32_t ref, pk16_best *b,
                                        const int uv)
{
    PK16_LANE_RAY(R, i, o, d);
    mesh_hit init = {p16_lane(b->t, i), 0, 0,
                     (uint32_t)_mm_cvtsi128_si32(_mm512_castsi512_si128(
                         _mm512_permutexvar_epi32(_mm512_set1_epi32(i), b->prim)))},
             h;
    if (!pk_lane_finish_closest(bvh, o, d, R->tnear[i], R->tfar[i], ref, &init, &h))
        return;
    const __mmask16 li = (__mmask16)(1u << i);
    b->t = _mm512_mask_mov_ps(b->t, li, _mm512_set1_ps(h.t));
    b->prim = _mm512_mask_mov_epi32(b->prim, li, _mm512_set1_epi32((int)h.prim));
    if (uv) {
        b->V = _mm512_mask_mov_ps(b->V, li, _mm512_set1_ps(h.u));
        b->W = _mm512_mask_mov_ps(b->W, li, _mm512_set1_ps(h.v));
        b->D = _mm512_mask_mov_ps(b->D, li, _mm512_set1_ps(1.0f));
    }
    lane_hit lh = {h.t, h.u, h.v, h.prim};
    b->bound = _mm512_mask_mov_ps(b->bound, li, _mm512_set1_ps(tie_bound(&lh)));
}

/* The frustum's far bound: the greatest per-lane bound of the packet. */
static AVX512_FN ALWAYS_INLINE __m256 p16_far(__m512 tfar_v, __mmask16 lanes)
{
    return _mm256_set1_ps(_mm512_mask_reduce_max_ps(lanes, tfar_v));
}

static AVX512_FN ALWAYS_INLINE unsigned pk16_intersect(const mesh_bvh *bvh, const mesh_ray16 *R, unsigned active,
                                                      mesh_hit hits[P16], const int uv)
{
    pk16 p;
    unsigned lanes, alone, found = 0;
    pk16_setup(bvh, R, active, &p, &lanes, &alone);
    for (unsigned m = alone; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        PK16_LANE_RAY(R, i, o, d);
        if (closest8_query(bvh, o, d, R->tnear[i], R->tfar[i], &hits[i], 0, 0, 0))
            found |= 1u << i;
    }
    uint32_t ref = bvh->root;
    if (!lanes || ref == MBVH_EMPTY)
        return found;
    pk16_best b = {p.tfar, p.tfar, _mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_set1_ps(1.0f),
                   _mm512_set1_epi32(-1)};
    __m512 tfar_v = _mm512_add_ps(b.t, p.slack);
    const __mmask16 all_lanes = (__mmask16)lanes;
    __m256 tfar_f = p16_far(tfar_v, all_lanes);
    pk16_entry stack[MBVH_STACK_SIZE];
    int sp = 0;
    unsigned cur = lanes;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            if (__builtin_popcount(cur) <= PK16_SWITCH) {
                for (unsigned m = cur; m; m &= m - 1)
                    pk16_lane_closest(bvh, R, __builtin_ctz(m), ref, &b, uv);
                tfar_v = _mm512_add_ps(b.t, p.slack);
                tfar_f = p16_far(tfar_v, all_lanes);
                goto pop;
            }
            const mbvh_node8 *n = &bvh->nodes8[ref];
            __m256 ftn;
            unsigned cand = pk16_frustum(n, &p, tfar_f, &ftn);
            /* children ordered by the frustum's entry distance, far to near */
            _Alignas(32) float fkey[8];
            _mm256_store_ps(fkey, ftn);
            __m512 ctn[8];
            float key[8];
            int slot[8], k = 0;
            unsigned cmask[8];
            for (unsigned v = cand; v; v &= v - 1) {
                int c = __builtin_ctz(v);
                __m512 tn;
                __mmask16 mc = pk16_child(n, c, &p, tfar_v, (__mmask16)cur, &tn);
                if (!mc)
                    continue;
                ctn[c] = tn;
                cmask[c] = mc;
                float kc = fkey[c];
                int j = k++;
                while (j > 0 && key[j - 1] < kc) {
                    key[j] = key[j - 1];
                    slot[j] = slot[j - 1];
                    j--;
                }
                key[j] = kc;
                slot[j] = c;
            }
            if (k == 0)
                goto pop;
            for (int j = 0; j < k - 1; j++) {
                int c = slot[j];
                stack[sp].tn = ctn[c];
                stack[sp].ref = n->child[c];
                stack[sp].lanes = cmask[c];
                sp++;
            }
            ref = n->child[slot[k - 1]];
            cur = cmask[slot[k - 1]];
            continue;
        } else if (ref != MBVH_EMPTY) {
            const mbvh_tri4 *blk = &bvh->blocks[ref & MBVH_BLOCK_MASK];
            int nb = (int)((ref >> MBVH_BLOCK_SHIFT) & 3) + 1;
            if (!p.woop_ready)
                pk16_woop(&p);
            for (int bi = 0; bi < nb; bi++)
                for (unsigned tm = pk_block_tris(&blk[bi]); tm; tm &= tm - 1) {
                    int j = __builtin_ctz(tm);
                    uint32_t prim = blk[bi].prim[j];
                    __m512 Tp, adet, V = _mm512_setzero_ps(), W = _mm512_setzero_ps();
                    __mmask16 m = pk16_triangle(&blk[bi], j, &p, (__mmask16)cur, b.bound, &Tp, &adet, &V, &W, uv);
                    if (!m)
                        continue;
                    __m512 t = _mm512_div_ps(Tp, adet);
                    __m512i pv = _mm512_set1_epi32((int)prim);
                    __mmask16 better = _mm512_cmp_ps_mask(t, b.t, _CMP_LT_OQ) |
                                       (_mm512_cmp_ps_mask(t, b.t, _CMP_EQ_OQ) & _mm512_cmpgt_epu32_mask(b.prim, pv));
                    m &= better & _mm512_cmp_ps_mask(t, p.tnear, _CMP_GE_OQ);
                    if (!m)
                        continue;
                    b.t = _mm512_mask_mov_ps(b.t, m, t);
                    b.prim = _mm512_mask_mov_epi32(b.prim, m, pv);
                    if (uv) {
                        b.V = _mm512_mask_mov_ps(b.V, m, V);
                        b.W = _mm512_mask_mov_ps(b.W, m, W);
                        b.D = _mm512_mask_mov_ps(b.D, m, adet);
                    }
                    b.bound = _mm512_mask_mov_ps(
                        b.bound, m, _mm512_add_ps(t, _mm512_mul_ps(p16_abs(t), _mm512_set1_ps(0x1p-20f))));
                }
            tfar_v = _mm512_add_ps(b.t, p.slack);
            tfar_f = p16_far(tfar_v, all_lanes);
        }
    pop:
        for (;;) {
            if (sp == 0)
                goto out;
            sp--;
            unsigned m = (unsigned)_mm512_mask_cmp_ps_mask((__mmask16)stack[sp].lanes, stack[sp].tn, tfar_v, _CMP_LE_OQ);
            if (m) {
                ref = stack[sp].ref;
                cur = m;
                break;
            }
        }
    }
out:;
    _Alignas(64) float t[P16], V[P16], W[P16], D[P16];
    _Alignas(64) uint32_t prim[P16];
    _mm512_store_ps(t, b.t);
    _mm512_store_si512(prim, b.prim);
    if (uv) {
        _mm512_store_ps(V, b.V);
        _mm512_store_ps(W, b.W);
        _mm512_store_ps(D, b.D);
    }
    for (unsigned m = lanes; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        if (prim[i] == 0xffffffffu)
            continue;
        hits[i].t = t[i];
        hits[i].u = uv ? V[i] / D[i] : 0.0f;
        hits[i].v = uv ? W[i] / D[i] : 0.0f;
        hits[i].prim = prim[i];
        found |= 1u << i;
    }
    return found;
}

static AVX512_FN ALWAYS_INLINE unsigned pk16_occluded(const mesh_bvh *bvh, const mesh_ray16 *R, unsigned active)
{
    pk16 p;
    unsigned lanes, alone, occ = 0;
    pk16_setup(bvh, R, active, &p, &lanes, &alone);
    for (unsigned m = alone; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        PK16_LANE_RAY(R, i, o, d);
        if (occluded8_query(bvh, o, d, R->tnear[i], R->tfar[i], NULL, NULL))
            occ |= 1u << i;
    }
    uint32_t ref = bvh->root;
    if (!lanes || ref == MBVH_EMPTY)
        return occ;
    const __m512 tfar_v = _mm512_add_ps(p.tfar, p.slack);
    const __m256 tfar_f = p16_far(tfar_v, (__mmask16)lanes);
    struct {
        uint32_t ref, lanes;
    } stack[MBVH_STACK_SIZE];
    int sp = 0;
    unsigned cur = lanes, done = 0;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            if (__builtin_popcount(cur) <= PK16_SWITCH) {
                for (unsigned m = cur; m; m &= m - 1) {
                    int i = __builtin_ctz(m);
                    PK16_LANE_RAY(R, i, o, d);
                    if (pk_lane_finish_any(bvh, o, d, R->tnear[i], R->tfar[i], ref))
                        done |= 1u << i;
                }
                if (done == lanes)
                    break;
                goto pop;
            }
            const mbvh_node8 *n = &bvh->nodes8[ref];
            __m256 ftn;
            unsigned valid = pk16_frustum(n, &p, tfar_f, &ftn);
            uint32_t next = MBVH_EMPTY;
            unsigned next_lanes = 0;
            for (unsigned v = valid; v; v &= v - 1) {
                int c = __builtin_ctz(v);
                __m512 tn;
                unsigned mc = (unsigned)pk16_child(n, c, &p, tfar_v, (__mmask16)cur, &tn);
                if (!mc)
                    continue;
                if (next_lanes) {
                    stack[sp].ref = next;
                    stack[sp].lanes = next_lanes;
                    sp++;
                }
                next = n->child[c];
                next_lanes = mc;
            }
            if (!next_lanes)
                goto pop;
            ref = next;
            cur = next_lanes;
            continue;
        } else if (ref != MBVH_EMPTY) {
            if (__builtin_popcount(cur) <= PK16_LEAF_SWITCH) {
                for (unsigned m = cur; m; m &= m - 1) {
                    int i = __builtin_ctz(m);
                    PK16_LANE_RAY(R, i, o, d);
                    if (pk_lane_finish_any(bvh, o, d, R->tnear[i], R->tfar[i], ref))
                        done |= 1u << i;
                }
                if (done == lanes)
                    break;
                goto pop;
            }
            const mbvh_tri4 *blk = &bvh->blocks[ref & MBVH_BLOCK_MASK];
            int nb = (int)((ref >> MBVH_BLOCK_SHIFT) & 3) + 1;
            if (!p.woop_ready)
                pk16_woop(&p);
            for (int bi = 0; bi < nb && cur; bi++)
                for (unsigned tm = pk_block_tris(&blk[bi]); tm && cur; tm &= tm - 1) {
                    int j = __builtin_ctz(tm);
                    __m512 Tp, adet, V, W;
                    __mmask16 m = pk16_triangle(&blk[bi], j, &p, (__mmask16)cur, p.tfar, &Tp, &adet, &V, &W, 0);
                    if (!m)
                        continue;
                    __m512 t = _mm512_div_ps(Tp, adet);
                    m = _mm512_mask_cmp_ps_mask(m, t, p.tnear, _CMP_GE_OQ);
                    m = _mm512_mask_cmp_ps_mask(m, t, p.tfar, _CMP_LE_OQ);
                    done |= m;
                    cur &= ~(unsigned)m;
                }
            if (done == lanes)
                break;
        }
    pop:
        for (;;) {
            if (sp == 0)
                goto out;
            sp--;
            unsigned m = stack[sp].lanes & ~done;
            if (m) {
                ref = stack[sp].ref;
                cur = m;
                break;
            }
        }
    }
out:
    return occ | done;
}

/* The next k (<= 16) records into a packet; the mask of its rays. */
static AVX512_FN ALWAYS_INLINE unsigned pk16_load_next(const float *rec, size_t k, mesh_ray16 *R)
{
    if (k >= P16) {
        p16_load8(rec, R, 0);
        p16_load8(rec + 8 * 8, R, 8);
        return 0xffffu;
    }
    mesh_ray16_load_lanes(R, rec, (unsigned)k);
    return (1u << k) - 1;
}

AVX512_FN unsigned mbvh_intersect_packet16_avx512(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active,
                                                  mesh_hit hits[MESH_PACKET16_SIZE])
{
    return pk16_intersect(bvh, rays, active, hits, 1);
}

AVX512_FN unsigned mbvh_occluded_packet16_avx512(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active)
{
    return pk16_occluded(bvh, rays, active);
}

AVX512_FN void mbvh_intersect_records16_avx512(const mesh_bvh *bvh, const float *rec, size_t n, mesh_hit_record *out)
{
    mesh_ray16 R;
    mesh_hit h[P16];
    for (size_t i = 0; i < n; i += P16, rec += 8 * P16, out += P16) {
        size_t k = n - i < P16 ? n - i : P16;
        unsigned f = pk16_intersect(bvh, &R, pk16_load_next(rec, k, &R), h, 0);
        for (size_t j = 0; j < k; j++) {
            int hit = (f >> j) & 1;
            out[j].t = hit ? h[j].t : INFINITY;
            out[j].prim = hit ? h[j].prim : 0xffffffffu;
        }
    }
}

AVX512_FN void mbvh_occluded_records16_avx512(const mesh_bvh *bvh, const float *rec, size_t n, uint8_t *out)
{
    mesh_ray16 R;
    for (size_t i = 0; i < n; i += P16, rec += 8 * P16, out += P16) {
        size_t k = n - i < P16 ? n - i : P16;
        unsigned o = pk16_occluded(bvh, &R, pk16_load_next(rec, k, &R));
        for (size_t j = 0; j < k; j++)
            out[j] = (uint8_t)((o >> j) & 1);
    }
}
#endif

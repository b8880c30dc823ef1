/* mesh_bvh_packet8.h - packet traversal of the 8-wide BVH (private to
 * src/accel): 8 rays in the 8 lanes of an AVX2 vector, each node's children
 * tested one after the other against all of them, each triangle likewise.
 * Inlined into the entry points of mesh_bvh_packet_avx2.c and
 * mesh_bvh_packet_avx512.c, which compile it for their instruction set.
 *
 * After Wald et al. 2001 (packets over a shared traversal order) and Benthin
 * et al. 2012, "Combining single and packet-ray tracing for arbitrary ray
 * distributions on the Intel MIC architecture": a subtree entered by too few
 * of the packet's rays is finished ray by ray with the single-ray query
 * (closest8_body / anyhit8_body from that node, with the ray's best hit so
 * far), so divergent packets cost about what single rays cost.
 *
 * Same answers, bit for bit, as the single-ray queries: every lane does the
 * single-ray arithmetic exactly (the fused slab test with its slack, Woop's
 * test with the ray's own shear, the same double-precision edge fallback, the
 * same (t, prim) order), and both find the least (t, prim) over all
 * triangles whatever the order of visits (tie_bound). A lane joins the
 * packet only when its node rows (direction signs) and its shear axes are
 * the packet's and its fused test is usable; other rays go alone. */
#ifndef PRISM_MESH_BVH_PACKET8_H
#define PRISM_MESH_BVH_PACKET8_H

#include "mesh_bvh_packet.h"
#include "mesh_bvh_traverse8.h"

/* A subtree that at most this many of the packet's rays enter is finished
 * ray by ray (Benthin et al. 2012). */
#ifndef PK_SWITCH
#define PK_SWITCH 2
#endif
#ifndef PK_LANE_TESTS
#define PK_LANE_TESTS 1
#endif

/* The packet: per-lane constants of the rays that travel together. */
typedef struct {
    __m256 org[3], rdir[3], ordir[3], slack, tnear, tfar;
    __m256 sx, sy, sz, okx, oky, okz; /* Woop's shear, per lane, made at the first leaf */
    /* The frustum: per axis the least and greatest 1/d and o/d of the
     * packet's rays, the least tnear, the largest slack (pk8_frustum). */
    __m256 rmin[3], rmax[3], pmin[3], pmax[3], tnear_min, slack_max;
    size_t near_[3], far_[3];         /* shared rows of an mbvh_node8 */
    size_t ko[3];                     /* shared rows of an mbvh_tri4 vertex */
    int kx, ky, kz, woop_ready;
    const mesh_ray8 *rays;
} pk8;

/* Lane mask as a vector (all ones where bit i of m is set). */
static AVX2_FN ALWAYS_INLINE __m256 pk_lanes(unsigned m)
{
    const __m256i bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    return _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32((int)m), bit), bit));
}

static AVX2_FN ALWAYS_INLINE __m256 pk_abs(__m256 v) { return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), v); }

/* The least and the greatest of v over the lanes of `in`, in every lane. */
static AVX2_FN ALWAYS_INLINE __m256 pk_vmin(__m256 v, __m256 in)
{
    v = _mm256_blendv_ps(_mm256_set1_ps(INFINITY), v, in);
    v = _mm256_min_ps(v, _mm256_permute2f128_ps(v, v, 1));
    v = _mm256_min_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
    return _mm256_min_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
}

static AVX2_FN ALWAYS_INLINE __m256 pk_vmax(__m256 v, __m256 in)
{
    v = _mm256_blendv_ps(_mm256_set1_ps(-INFINITY), v, in);
    v = _mm256_max_ps(v, _mm256_permute2f128_ps(v, v, 1));
    v = _mm256_max_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
    return _mm256_max_ps(v, _mm256_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
}

/* Of the eligible rays (elig), those that share the node rows (direction
 * signs, bits[0..2]) and Woop axes (bits[3..4]) of the first one, or the
 * most common such pattern if those are fewer than half; *bestc: that
 * pattern (signs in bits 0-2, kz above). Scalar, shared by the 8- and
 * 16-lane packets. */
static ALWAYS_INLINE unsigned pk_choose(const unsigned bits[5], unsigned elig, int *bestc_out)
{
    unsigned pk = 0, mixed = 0;
    int bestc = 0;
    for (int k = 0; k < 5; k++)
        mixed |= (bits[k] & elig) != 0 && (bits[k] & elig) != elig;
    /* the common case, all eligible rays alike: what the search below finds */
    if (!mixed && elig) {
        int i0 = __builtin_ctz(elig);
        pk = elig;
        bestc = (int)(bits[0] >> i0 & 1) | (int)(bits[1] >> i0 & 1) << 1 | (int)(bits[2] >> i0 & 1) << 2 |
                ((bits[3] >> i0) & 1 ? 0 : (bits[4] >> i0) & 1 ? 1 : 2) << 3;
    }
    for (unsigned rest = mixed ? elig : 0; rest && 2 * __builtin_popcount(pk) < __builtin_popcount(elig);) {
        int i0 = __builtin_ctz(rest);
        unsigned same = rest;
        for (int k = 0; k < 5; k++)
            same &= ((bits[k] >> i0) & 1) ? bits[k] : ~bits[k];
        if (__builtin_popcount(same) > __builtin_popcount(pk)) {
            pk = same;
            bestc = (int)(bits[0] >> i0 & 1) | (int)(bits[1] >> i0 & 1) << 1 | (int)(bits[2] >> i0 & 1) << 2 |
                    ((bits[3] >> i0) & 1 ? 0 : (bits[4] >> i0) & 1 ? 1 : 2) << 3;
        }
        rest &= ~same;
    }
    *bestc_out = bestc;
    return pk;
}

/* The node rows and Woop axes (kx, ky, kz and their vertex rows) of a
 * pattern chosen by pk_choose. */
static ALWAYS_INLINE void pk_axes(int bestc, size_t near_[3], size_t far_[3], int *kx, int *ky, int *kz, size_t ko[3])
{
    plane_rows(bestc & 7, sizeof(float) * MBVH_WIDTH8, near_, far_);
    static const uint8_t next[3] = {1, 2, 0};
    int z = bestc >> 3, k1 = next[z], k2 = next[k1];
    int flip = (bestc >> z) & 1; /* d_kz < 0: its largest component is not zero */
    *kz = z;
    *kx = flip ? k2 : k1;
    *ky = flip ? k1 : k2;
    ko[0] = (size_t)*kx * sizeof(float) * MBVH_WIDTH;
    ko[1] = (size_t)*ky * sizeof(float) * MBVH_WIDTH;
    ko[2] = (size_t)*kz * sizeof(float) * MBVH_WIDTH;
}

/* Sorts the rays into the packet and the rest. *packet: the lanes that
 * travel together; *alone: active, usable rays that take the single-ray
 * query (other sign pattern or shear axis, or no fused test). Unusable rays
 * (NaN/Inf, empty interval, zero direction) are in neither: they miss, as
 * in the single-ray query. The per-lane checks are ray8_setup_direct's and
 * fused_setup's, operation for operation. */
static AVX2_FN ALWAYS_INLINE void pk8_setup(const mesh_bvh *bvh, const mesh_ray8 *R, unsigned active, pk8 *p,
                                            unsigned *packet, unsigned *alone)
{
    const __m256 zero = _mm256_setzero_ps();
    /* Fields read only when the packet has rays, set here all the same. */
    p->sx = p->sy = p->sz = p->okx = p->oky = p->okz = zero;
    p->woop_ready = 0;
    p->rays = R;
    __m256 o[3], d[3], rv[3], pv[3];
    for (int a = 0; a < 3; a++) {
        o[a] = _mm256_load_ps(R->org[a]);
        d[a] = _mm256_load_ps(R->dir[a]);
    }
    __m256 tn = _mm256_load_ps(R->tnear), tf = _mm256_load_ps(R->tfar);
    __m256 chk = zero, dzero = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
    for (int a = 0; a < 3; a++) {
        chk = _mm256_add_ps(chk, _mm256_add_ps(_mm256_sub_ps(o[a], o[a]), _mm256_sub_ps(d[a], d[a])));
        dzero = _mm256_and_ps(dzero, _mm256_cmp_ps(d[a], zero, _CMP_EQ_OQ));
    }
    __m256 usable = _mm256_and_ps(_mm256_cmp_ps(chk, zero, _CMP_EQ_OQ), _mm256_cmp_ps(tn, tf, _CMP_LE_OQ));
    usable = _mm256_andnot_ps(dzero, usable);
    __m256 fin = zero, pmax = zero, dmax = zero;
    for (int a = 0; a < 3; a++) {
        rv[a] = _mm256_div_ps(_mm256_set1_ps(1.0f), d[a]);
        pv[a] = _mm256_mul_ps(o[a], rv[a]);
        fin = _mm256_add_ps(fin, _mm256_add_ps(_mm256_sub_ps(pv[a], pv[a]), _mm256_sub_ps(rv[a], rv[a])));
        pmax = _mm256_max_ps(pmax, pk_abs(pv[a]));
        dmax = _mm256_max_ps(dmax, pk_abs(d[a]));
    }
    __m256 slack = _mm256_mul_ps(_mm256_set1_ps(3.0f), _mm256_mul_ps(pmax, _mm256_set1_ps(0x1p-23f)));
    __m256 fused = _mm256_and_ps(_mm256_cmp_ps(fin, zero, _CMP_EQ_OQ),
                                 _mm256_cmp_ps(_mm256_mul_ps(slack, dmax), _mm256_set1_ps(bvh->fused_slack_max),
                                               _CMP_LE_OQ));
    unsigned use = (unsigned)_mm256_movemask_ps(usable) & active;
    unsigned elig = (unsigned)_mm256_movemask_ps(fused) & use;
    /* Sign pattern and Woop axis kz per lane (woop_axes' rule: kz = 0 where
     * |dx| > |dy| and |dx| > |dz|, 1 where not the first but |dy| > |dz|,
     * else 2), as five lane masks; the packet is the rays that agree with
     * the first eligible one, or the most common pattern if those are fewer
     * than half. */
    __m256 ax = pk_abs(d[0]), ay = pk_abs(d[1]), az = pk_abs(d[2]);
    __m256 gxy = _mm256_cmp_ps(ax, ay, _CMP_GT_OQ);
    unsigned bits[5] = {(unsigned)_mm256_movemask_ps(d[0]), (unsigned)_mm256_movemask_ps(d[1]),
                        (unsigned)_mm256_movemask_ps(d[2]),
                        (unsigned)_mm256_movemask_ps(_mm256_and_ps(gxy, _mm256_cmp_ps(ax, az, _CMP_GT_OQ))),
                        (unsigned)_mm256_movemask_ps(_mm256_andnot_ps(gxy, _mm256_cmp_ps(ay, az, _CMP_GT_OQ)))};
    int bestc = 0;
    unsigned pk = pk_choose(bits, elig, &bestc);
    if (__builtin_popcount(pk) <= PK_SWITCH)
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
    const __m256 in = pk_lanes(pk);
    for (int a = 0; a < 3; a++) {
        p->rmin[a] = pk_vmin(rv[a], in);
        p->rmax[a] = pk_vmax(rv[a], in);
        p->pmin[a] = pk_vmin(pv[a], in);
        p->pmax[a] = pk_vmax(pv[a], in);
    }
    p->tnear_min = pk_vmin(tn, in);
    p->slack_max = pk_vmax(slack, in);
    pk_axes(bestc, p->near_, p->far_, &p->kx, &p->ky, &p->kz, p->ko);
}

/* woop_axes' constants for every lane: the same divisions, lane by lane. */
static AVX2_FN ALWAYS_INLINE void pk8_woop(pk8 *p)
{
    const mesh_ray8 *R = p->rays;
    __m256 dz = _mm256_load_ps(R->dir[p->kz]);
    p->sx = _mm256_div_ps(_mm256_load_ps(R->dir[p->kx]), dz);
    p->sy = _mm256_div_ps(_mm256_load_ps(R->dir[p->ky]), dz);
    p->sz = _mm256_div_ps(_mm256_set1_ps(1.0f), dz);
    p->okx = p->org[p->kx];
    p->oky = p->org[p->ky];
    p->okz = p->org[p->kz];
    p->woop_ready = 1;
}

/* All 8 children against the packet's frustum, one 8-wide test: a child it
 * misses, every ray of the packet misses. Each lane computes
 * fl(b * r - p) per plane (node8_hit_fused, one rounding of the exact value);
 * the frustum takes, per child, the r and p of the packet's range that make
 * b * r - p least for the entry plane and greatest for the exit plane, so
 * its one rounding is at or below every lane's entry distance and at or
 * above every lane's exit distance (rounding is monotonic), and min, max and
 * the widening keep the order. tfar_f: the largest bound of the lanes. */
static AVX2_FN ALWAYS_INLINE unsigned pk8_frustum(const mbvh_node8 *n, const pk8 *p, __m256 tfar_f, __m256 *tn_out)
{
    const __m256 zero = _mm256_setzero_ps();
    __m256 tn = p->tnear_min, tf = _mm256_set1_ps(INFINITY);
    for (int a = 0; a < 3; a++) {
        __m256 bn = ROW8(n, p->near_[a]), bf = ROW8(n, p->far_[a]);
        /* b >= 0: the least r makes b * r least; b < 0: the greatest (either sign of r) */
        __m256 rn = _mm256_blendv_ps(p->rmin[a], p->rmax[a], _mm256_cmp_ps(bn, zero, _CMP_LT_OQ));
        __m256 rf = _mm256_blendv_ps(p->rmax[a], p->rmin[a], _mm256_cmp_ps(bf, zero, _CMP_LT_OQ));
        tn = _mm256_max_ps(tn, _mm256_fmsub_ps(bn, rn, p->pmax[a]));
        tf = _mm256_min_ps(tf, _mm256_fmsub_ps(bf, rf, p->pmin[a]));
    }
    tf = _mm256_min_ps(_mm256_fmadd_ps(tf, _mm256_set1_ps(WIDEN_TFAR), p->slack_max), tfar_f);
    *tn_out = tn;
    return (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(tn, tf, _CMP_LE_OQ));
}

/* node8_hit_fused for one child c and every lane. */
#define PKROW(n, off, c) _mm256_broadcast_ss((const float *)((const char *)(n) + (off)) + (c))
static AVX2_FN ALWAYS_INLINE __m256 pk8_child(const mbvh_node8 *n, int c, const pk8 *p, __m256 tfar_v, __m256 *tn_out)
{
    __m256 tnx = _mm256_fmsub_ps(PKROW(n, p->near_[0], c), p->rdir[0], p->ordir[0]);
    __m256 tny = _mm256_fmsub_ps(PKROW(n, p->near_[1], c), p->rdir[1], p->ordir[1]);
    __m256 tnz = _mm256_fmsub_ps(PKROW(n, p->near_[2], c), p->rdir[2], p->ordir[2]);
    __m256 tfx = _mm256_fmsub_ps(PKROW(n, p->far_[0], c), p->rdir[0], p->ordir[0]);
    __m256 tfy = _mm256_fmsub_ps(PKROW(n, p->far_[1], c), p->rdir[1], p->ordir[1]);
    __m256 tfz = _mm256_fmsub_ps(PKROW(n, p->far_[2], c), p->rdir[2], p->ordir[2]);
    __m256 tn = _mm256_max_ps(_mm256_max_ps(tnx, tny), _mm256_max_ps(tnz, p->tnear));
    __m256 tf = _mm256_min_ps(_mm256_min_ps(tfx, tfy), tfz);
    tf = _mm256_min_ps(_mm256_fmadd_ps(tf, _mm256_set1_ps(WIDEN_TFAR), p->slack), tfar_v);
    *tn_out = tn;
    return _mm256_cmp_ps(tn, tf, _CMP_LE_OQ);
}
#undef PKROW

/* Woop's test of triangle j of blk for every lane, block_test's arithmetic
 * lane for lane. Returns the lanes of `lanes` that pass with
 * tnear |det| <= T' <= bound |det|, and T', |det|, V', W' of every lane. */
static AVX2_FN ALWAYS_INLINE unsigned pk8_triangle(const mbvh_tri4 *blk, int j, const pk8 *p, unsigned lanes,
                                                   __m256 bound, __m256 *Tp_o, __m256 *adet_o, __m256 *V_o,
                                                   __m256 *W_o)
{
#define VTX(vi, k) _mm256_broadcast_ss((const float *)((const char *)blk->v[vi] + p->ko[k]) + j)
    __m256 az = _mm256_sub_ps(VTX(0, 2), p->okz);
    __m256 bz = _mm256_sub_ps(VTX(1, 2), p->okz);
    __m256 cz = _mm256_sub_ps(VTX(2, 2), p->okz);
    __m256 ax = _mm256_sub_ps(_mm256_sub_ps(VTX(0, 0), p->okx), _mm256_mul_ps(p->sx, az));
    __m256 ay = _mm256_sub_ps(_mm256_sub_ps(VTX(0, 1), p->oky), _mm256_mul_ps(p->sy, az));
    __m256 bx = _mm256_sub_ps(_mm256_sub_ps(VTX(1, 0), p->okx), _mm256_mul_ps(p->sx, bz));
    __m256 by = _mm256_sub_ps(_mm256_sub_ps(VTX(1, 1), p->oky), _mm256_mul_ps(p->sy, bz));
    __m256 cx = _mm256_sub_ps(_mm256_sub_ps(VTX(2, 0), p->okx), _mm256_mul_ps(p->sx, cz));
    __m256 cy = _mm256_sub_ps(_mm256_sub_ps(VTX(2, 1), p->oky), _mm256_mul_ps(p->sy, cz));
#undef VTX
    __m256 U = _mm256_sub_ps(_mm256_mul_ps(cx, by), _mm256_mul_ps(cy, bx));
    __m256 V = _mm256_sub_ps(_mm256_mul_ps(ax, cy), _mm256_mul_ps(ay, cx));
    __m256 W = _mm256_sub_ps(_mm256_mul_ps(bx, ay), _mm256_mul_ps(by, ax));
    const __m256 zero = _mm256_setzero_ps();
    unsigned m = (unsigned)edges_inside8(U, V, W) & lanes;
    if (!m)
        return 0;
    unsigned zl = (unsigned)edges_zero8(U, V, W) & m;
    if (zl) {
        edge_fallback8(&U, &V, &W, ax, ay, bx, by, cx, cy, (int)zl);
        m = (unsigned)edges_inside8(U, V, W) & lanes;
        if (!m)
            return 0;
    }
    __m256 det = _mm256_add_ps(_mm256_add_ps(U, V), W);
    __m256 T = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(U, _mm256_mul_ps(p->sz, az)),
                                           _mm256_mul_ps(V, _mm256_mul_ps(p->sz, bz))),
                             _mm256_mul_ps(W, _mm256_mul_ps(p->sz, cz)));
    __m256 dsign = _mm256_and_ps(det, _mm256_set1_ps(-0.0f));
    __m256 Tp = _mm256_xor_ps(T, dsign);
    __m256 adet = _mm256_xor_ps(det, dsign);
    __m256 ok = _mm256_and_ps(_mm256_cmp_ps(Tp, _mm256_mul_ps(p->tnear, adet), _CMP_GE_OQ),
                              _mm256_cmp_ps(Tp, _mm256_mul_ps(bound, adet), _CMP_LE_OQ));
    ok = _mm256_and_ps(ok, _mm256_cmp_ps(det, zero, _CMP_NEQ_UQ));
    m &= (unsigned)_mm256_movemask_ps(ok);
    *Tp_o = Tp;
    *adet_o = adet;
    *V_o = _mm256_xor_ps(V, dsign);
    *W_o = _mm256_xor_ps(W, dsign);
    return m;
}

/* The triangles of a block (padding lanes have prim ~0). */
static AVX2_FN ALWAYS_INLINE unsigned pk_block_tris(const mbvh_tri4 *blk)
{
    __m128i pad = _mm_cmpeq_epi32(_mm_load_si128((const __m128i *)blk->prim), _mm_set1_epi32(-1));
    return ~(unsigned)_mm_movemask_ps(_mm_castsi128_ps(pad)) & 15u;
}

/* Eight ray records (ox oy oz tnear dx dy dz tfar, as prism_ray_record and
 * shared/formats/rays.md) into 8 lanes: one 8 x 8 transpose, each row
 * stored (aligned) at its own address. */
static AVX2_FN ALWAYS_INLINE void pk_transpose8(const float *rec, float *ox, float *oy, float *oz, float *tnear,
                                                float *dx, float *dy, float *dz, float *tfar)
{
    /* r_i = record i; after the two 128-bit halves are paired, records i and i + 4 share a register */
#define PK_PAIR(i) _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(rec + 8 * (i))), \
                                        _mm_loadu_ps(rec + 8 * ((i) + 4)), 1)
#define PK_PAIR_HI(i) _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(rec + 8 * (i) + 4)), \
                                           _mm_loadu_ps(rec + 8 * ((i) + 4) + 4), 1)
    /* lo: ox oy oz tnear of records (0,4) (1,5) (2,6) (3,7); hi: dx dy dz tfar */
    __m256 l0 = PK_PAIR(0), l1 = PK_PAIR(1), l2 = PK_PAIR(2), l3 = PK_PAIR(3);
    __m256 h0 = PK_PAIR_HI(0), h1 = PK_PAIR_HI(1), h2 = PK_PAIR_HI(2), h3 = PK_PAIR_HI(3);
#undef PK_PAIR
#undef PK_PAIR_HI
    __m256 a = _mm256_unpacklo_ps(l0, l1), b = _mm256_unpackhi_ps(l0, l1);
    __m256 c = _mm256_unpacklo_ps(l2, l3), d = _mm256_unpackhi_ps(l2, l3);
    _mm256_store_ps(ox, _mm256_shuffle_ps(a, c, 0x44));
    _mm256_store_ps(oy, _mm256_shuffle_ps(a, c, 0xee));
    _mm256_store_ps(oz, _mm256_shuffle_ps(b, d, 0x44));
    _mm256_store_ps(tnear, _mm256_shuffle_ps(b, d, 0xee));
    a = _mm256_unpacklo_ps(h0, h1), b = _mm256_unpackhi_ps(h0, h1);
    c = _mm256_unpacklo_ps(h2, h3), d = _mm256_unpackhi_ps(h2, h3);
    _mm256_store_ps(dx, _mm256_shuffle_ps(a, c, 0x44));
    _mm256_store_ps(dy, _mm256_shuffle_ps(a, c, 0xee));
    _mm256_store_ps(dz, _mm256_shuffle_ps(b, d, 0x44));
    _mm256_store_ps(tfar, _mm256_shuffle_ps(b, d, 0xee));
}

static AVX2_FN ALWAYS_INLINE void pk8_load_records(const float *rec, mesh_ray8 *out)
{
    pk_transpose8(rec, out->org[0], out->org[1], out->org[2], out->tnear, out->dir[0], out->dir[1], out->dir[2],
                  out->tfar);
}

/* One lane's ray as the single-ray query sets it up. */
#define PK_LANE_RAY(R, i, o, d) \
    const float o[3] = {(R)->org[0][i], (R)->org[1][i], (R)->org[2][i]}; \
    const float d[3] = {(R)->dir[0][i], (R)->dir[1][i], (R)->dir[2][i]}

/* The packet's best hits, per lane: t, prim, and V', W', |det| of the hit
 * (u = V'/|det|, v = W'/|det| at the end, the single-ray query's divisions);
 * a hit found ray by ray is kept as (u, v, 1). */
typedef struct {
    __m256 t, bound, V, W, D;
    __m256i prim;
} pk_best;

typedef struct {
    __m256 tn;
    uint32_t ref, lanes;
} pk_entry;

/* A packet lane finished ray by ray below node ref (the single-ray query
 * from there, its closest hit so far in init): whether it found a closer
 * hit (*h), or any hit. */
static AVX2_FN ALWAYS_INLINE bool pk_lane_finish_closest(const mesh_bvh *bvh, const float o[3], const float d[3],
                                                         float tnear, float tfar, uint32_t ref, const mesh_hit *init,
                                                         mesh_hit *h)
{
    tray r;
    tray8 q;
    if (!ray8_setup_direct(&q, &r, o, d, tnear, tfar))
        return false; /* not reached: packet lanes are usable */
    return fused_setup(bvh, &q, &r) ? closest8_body(bvh, &r, &q, 1, tnear, tfar, h, 0, 0, 0, ref, init)
                                    : closest8_body(bvh, &r, &q, 0, tnear, tfar, h, 0, 0, 0, ref, init);
}

static AVX2_FN ALWAYS_INLINE bool pk_lane_finish_any(const mesh_bvh *bvh, const float o[3], const float d[3],
                                                     float tnear, float tfar, uint32_t ref)
{
    tray r;
    tray8 q;
    if (!ray8_setup_direct(&q, &r, o, d, tnear, tfar))
        return false; /* not reached: packet lanes are usable */
    return fused_setup(bvh, &q, &r) ? anyhit8_body(bvh, &r, &q, 1, tnear, tfar, NULL, NULL, ref)
                                    : anyhit8_body(bvh, &r, &q, 0, tnear, tfar, NULL, NULL, ref);
}

/* Finishes lane i of the packet ray by ray from node ref, with its best hit
 * so far (and its u, v where uv is set). */
static AVX2_FN ALWAYS_INLINE void pk8_lane_closest(const mesh_bvh *bvh, const mesh_ray8 *R, int i, uint32_t ref,
                                                   pk_best *b, const int uv)
{
    PK_LANE_RAY(R, i, o, d);
    _Alignas(32) float t[8], V[8], W[8], D[8];
    _Alignas(32) uint32_t prim[8];
    _mm256_store_ps(t, b->t);
    _mm256_store_si256((__m256i *)prim, b->prim);
    mesh_hit init = {t[i], 0, 0, prim[i]}, h;
    if (!pk_lane_finish_closest(bvh, o, d, R->tnear[i], R->tfar[i], ref, &init, &h))
        return;
    t[i] = h.t;
    prim[i] = h.prim;
    b->t = _mm256_load_ps(t);
    b->prim = _mm256_load_si256((const __m256i *)prim);
    if (uv) {
        _mm256_store_ps(V, b->V);
        _mm256_store_ps(W, b->W);
        _mm256_store_ps(D, b->D);
        V[i] = h.u;
        W[i] = h.v;
        D[i] = 1.0f;
        b->V = _mm256_load_ps(V);
        b->W = _mm256_load_ps(W);
        b->D = _mm256_load_ps(D);
    }
    lane_hit lh = {h.t, h.u, h.v, h.prim};
    _Alignas(32) float bd[8];
    _mm256_store_ps(bd, b->bound);
    bd[i] = tie_bound(&lh);
    b->bound = _mm256_load_ps(bd);
}

/* Closest hits; hits[i].u, .v are left 0 unless uv is set. */
static AVX2_FN ALWAYS_INLINE unsigned pk8_intersect(const mesh_bvh *bvh, const mesh_ray8 *R, unsigned active,
                                                    mesh_hit hits[MESH_PACKET_SIZE], const int uv)
{
    pk8 p;
    unsigned lanes, alone, found = 0;
    pk8_setup(bvh, R, active, &p, &lanes, &alone);
    for (unsigned m = alone; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        PK_LANE_RAY(R, i, o, d);
        if (closest8_query(bvh, o, d, R->tnear[i], R->tfar[i], &hits[i], 0, 0, 0))
            found |= 1u << i;
    }
    uint32_t ref = bvh->root;
    if (!lanes || ref == MBVH_EMPTY)
        return found;
    pk_best b = {p.tfar, p.tfar, _mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_set1_ps(1.0f),
                 _mm256_set1_epi32(-1)};
    __m256 tfar_v = _mm256_add_ps(b.t, p.slack);
    const __m256 all_lanes = pk_lanes(lanes);
    /* the frustum's far bound: the greatest of the packet's, updated as hits shorten the rays */
    __m256 tfar_f = pk_vmax(tfar_v, all_lanes);
    const __m256 inf = _mm256_set1_ps(INFINITY);
    const __m256i sign = _mm256_set1_epi32((int)0x80000000u);
    pk_entry stack[MBVH_STACK_SIZE];
    int sp = 0;
    unsigned cur = lanes;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            if (__builtin_popcount(cur) <= PK_SWITCH) {
                for (unsigned m = cur; m; m &= m - 1)
                    pk8_lane_closest(bvh, R, __builtin_ctz(m), ref, &b, uv);
                tfar_v = _mm256_add_ps(b.t, p.slack);
                tfar_f = pk_vmax(tfar_v, all_lanes);
                goto pop;
            }
            const mbvh_node8 *n = &bvh->nodes8[ref];
            __m256 lanev = pk_lanes(cur);
            __m256 ftn;
            unsigned cand = pk8_frustum(n, &p, tfar_f, &ftn);
            _Alignas(32) float fkey[8];
            _mm256_store_ps(fkey, ftn);
            __m256 ctn[8];
            float key[8];
            int slot[8], k = 0;
            unsigned cmask[8];
            for (unsigned v = cand; v; v &= v - 1) {
                int c = __builtin_ctz(v);
#if PK_LANE_TESTS
                __m256 tn;
                __m256 hit = _mm256_and_ps(pk8_child(n, c, &p, tfar_v, &tn), lanev);
                unsigned mc = (unsigned)_mm256_movemask_ps(hit);
                if (!mc)
                    continue;
                ctn[c] = _mm256_blendv_ps(inf, tn, hit);
                cmask[c] = mc;
#else
                ctn[c] = _mm256_set1_ps(fkey[c]);
                cmask[c] = cur;
#endif
                float kc = fkey[c];
                /* insertion, far to near */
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
                pk8_woop(&p);
            for (int bi = 0; bi < nb; bi++)
                for (unsigned tm = pk_block_tris(&blk[bi]); tm; tm &= tm - 1) {
                    int j = __builtin_ctz(tm);
                    uint32_t prim = blk[bi].prim[j];
                    __m256 Tp, adet, V, W;
                    unsigned m = pk8_triangle(&blk[bi], j, &p, cur, b.bound, &Tp, &adet, &V, &W);
                    if (!m)
                        continue;
                    __m256 t = _mm256_div_ps(Tp, adet);
                    __m256i pv = _mm256_set1_epi32((int)prim);
                    __m256 less_prim = _mm256_castsi256_ps(
                        _mm256_cmpgt_epi32(_mm256_xor_si256(b.prim, sign), _mm256_xor_si256(pv, sign)));
                    __m256 better = _mm256_or_ps(_mm256_cmp_ps(t, b.t, _CMP_LT_OQ),
                                                 _mm256_and_ps(_mm256_cmp_ps(t, b.t, _CMP_EQ_OQ), less_prim));
                    better = _mm256_and_ps(better, _mm256_cmp_ps(t, p.tnear, _CMP_GE_OQ));
                    m &= (unsigned)_mm256_movemask_ps(better);
                    if (!m)
                        continue;
                    __m256 sel = pk_lanes(m);
                    b.t = _mm256_blendv_ps(b.t, t, sel);
                    b.prim = _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(b.prim), _mm256_castsi256_ps(pv), sel));
                    if (uv) {
                        b.V = _mm256_blendv_ps(b.V, V, sel);
                        b.W = _mm256_blendv_ps(b.W, W, sel);
                        b.D = _mm256_blendv_ps(b.D, adet, sel);
                    }
                    b.bound = _mm256_blendv_ps(
                        b.bound, _mm256_add_ps(t, _mm256_mul_ps(pk_abs(t), _mm256_set1_ps(0x1p-20f))), sel);
                }
            tfar_v = _mm256_add_ps(b.t, p.slack);
            tfar_f = pk_vmax(tfar_v, all_lanes);
        }
    pop:
        for (;;) {
            if (sp == 0)
                goto out;
            sp--;
            unsigned m = (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(stack[sp].tn, tfar_v, _CMP_LE_OQ)) & stack[sp].lanes;
            if (m) {
                ref = stack[sp].ref;
                cur = m;
                break;
            }
        }
    }
out:;
    _Alignas(32) float t[8], V[8], W[8], D[8];
    _Alignas(32) uint32_t prim[8];
    _mm256_store_ps(t, b.t);
    _mm256_store_si256((__m256i *)prim, b.prim);
    _mm256_store_ps(V, b.V);
    _mm256_store_ps(W, b.W);
    _mm256_store_ps(D, b.D);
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

/* Any hit: lanes leave the packet as they find one. */
static AVX2_FN ALWAYS_INLINE unsigned pk8_occluded(const mesh_bvh *bvh, const mesh_ray8 *R, unsigned active)
{
    pk8 p;
    unsigned lanes, alone, occ = 0;
    pk8_setup(bvh, R, active, &p, &lanes, &alone);
    for (unsigned m = alone; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        PK_LANE_RAY(R, i, o, d);
        if (occluded8_query(bvh, o, d, R->tnear[i], R->tfar[i], NULL, NULL))
            occ |= 1u << i;
    }
    uint32_t ref = bvh->root;
    if (!lanes || ref == MBVH_EMPTY)
        return occ;
    const __m256 tfar_v = _mm256_add_ps(p.tfar, p.slack);
    const __m256 tfar_f = pk_vmax(tfar_v, pk_lanes(lanes));
    struct {
        uint32_t ref, lanes;
    } stack[MBVH_STACK_SIZE];
    int sp = 0;
    unsigned cur = lanes, done = 0;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            if (__builtin_popcount(cur) <= PK_SWITCH) {
                for (unsigned m = cur; m; m &= m - 1) {
                    int i = __builtin_ctz(m);
                    PK_LANE_RAY(R, i, o, d);
                    if (pk_lane_finish_any(bvh, o, d, R->tnear[i], R->tfar[i], ref))
                        done |= 1u << i;
                }
                if (done == lanes)
                    break;
                goto pop;
            }
            const mbvh_node8 *n = &bvh->nodes8[ref];
            __m256 lanev = pk_lanes(cur);
            __m256 ftn;
            unsigned valid = pk8_frustum(n, &p, tfar_f, &ftn);
            uint32_t next = MBVH_EMPTY;
            unsigned next_lanes = 0;
            for (unsigned v = valid; v; v &= v - 1) {
                int c = __builtin_ctz(v);
                __m256 tn;
                unsigned mc = (unsigned)_mm256_movemask_ps(_mm256_and_ps(pk8_child(n, c, &p, tfar_v, &tn), lanev));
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
            const mbvh_tri4 *blk = &bvh->blocks[ref & MBVH_BLOCK_MASK];
            int nb = (int)((ref >> MBVH_BLOCK_SHIFT) & 3) + 1;
            if (!p.woop_ready)
                pk8_woop(&p);
            for (int bi = 0; bi < nb && cur; bi++)
                for (unsigned tm = pk_block_tris(&blk[bi]); tm && cur; tm &= tm - 1) {
                    int j = __builtin_ctz(tm);
                    __m256 Tp, adet, V, W;
                    unsigned m = pk8_triangle(&blk[bi], j, &p, cur, p.tfar, &Tp, &adet, &V, &W);
                    if (!m)
                        continue;
                    __m256 t = _mm256_div_ps(Tp, adet);
                    __m256 in = _mm256_and_ps(_mm256_cmp_ps(t, p.tnear, _CMP_GE_OQ), _mm256_cmp_ps(t, p.tfar, _CMP_LE_OQ));
                    m &= (unsigned)_mm256_movemask_ps(in);
                    done |= m;
                    cur &= ~m;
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

/* The next k (<= 8) of n ray records into a packet; the mask of its rays. */
static AVX2_FN ALWAYS_INLINE unsigned pk8_load_next(const float *rec, size_t k, mesh_ray8 *R)
{
    if (k >= MESH_PACKET_SIZE) {
        pk8_load_records(rec, R);
        return (1u << MESH_PACKET_SIZE) - 1;
    }
    mesh_ray8_load_lanes(R, rec, (unsigned)k);
    return (1u << k) - 1;
}

/* n records, 8 consecutive ones at a time, to (t, prim) records. */
static AVX2_FN ALWAYS_INLINE void pk8_intersect_records(const mesh_bvh *bvh, const float *rec, size_t n,
                                                        mesh_hit_record *out)
{
    mesh_ray8 R;
    mesh_hit h[MESH_PACKET_SIZE];
    for (size_t i = 0; i < n; i += MESH_PACKET_SIZE, rec += 8 * MESH_PACKET_SIZE, out += MESH_PACKET_SIZE) {
        size_t k = n - i < MESH_PACKET_SIZE ? n - i : MESH_PACKET_SIZE;
        unsigned f = pk8_intersect(bvh, &R, pk8_load_next(rec, k, &R), h, 0);
        for (size_t j = 0; j < k; j++) {
            int hit = (f >> j) & 1;
            out[j].t = hit ? h[j].t : INFINITY;
            out[j].prim = hit ? h[j].prim : 0xffffffffu;
        }
    }
}

static AVX2_FN ALWAYS_INLINE void pk8_occluded_records(const mesh_bvh *bvh, const float *rec, size_t n, uint8_t *out)
{
    mesh_ray8 R;
    for (size_t i = 0; i < n; i += MESH_PACKET_SIZE, rec += 8 * MESH_PACKET_SIZE, out += MESH_PACKET_SIZE) {
        size_t k = n - i < MESH_PACKET_SIZE ? n - i : MESH_PACKET_SIZE;
        unsigned o = pk8_occluded(bvh, &R, pk8_load_next(rec, k, &R));
        for (size_t j = 0; j < k; j++)
            out[j] = (uint8_t)((o >> j) & 1);
    }
}

#endif

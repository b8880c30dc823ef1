/* mesh_bvh_packet_kernel.h - packet traversal of the 8-wide BVH (private to
 * src/accel), written once for any packet width: included after a lanes
 * header (mesh_bvh_packet_lanes8.h: 8 rays in an AVX2 vector, masks as
 * vectors; mesh_bvh_packet_lanes16.h: 16 rays in an AVX-512 vector, masks
 * in mask registers), which names the vector type, the mask type and the
 * few operations (pkv_*, pkm_*), as Embree's vfloat<K> / vbool<K>. The
 * 8-lane instantiation is mesh_bvh_packet8.h (compiled by
 * mesh_bvh_packet_avx2.c and _avx512.c), the 16-lane one
 * mesh_bvh_packet16_avx512.c; the loops over ray records that drive it are
 * mesh_bvh_packet_records.h.
 *
 * Each node's 8 children are first tested against the packet's frustum,
 * then the children it lets through one after the other against all the
 * rays; each triangle likewise (Wald et al. 2001: packets over a shared
 * traversal order). After Benthin et al. 2012, "Combining single and
 * packet-ray tracing for arbitrary ray distributions on the Intel MIC
 * architecture": a subtree entered by too few of the packet's rays is
 * finished ray by ray with the single-ray query (closest8_body /
 * anyhit8_body from that node, with the ray's best hit so far), so
 * divergent packets cost about what single rays cost.
 *
 * Same answers, bit for bit, as the single-ray queries: every lane does the
 * single-ray arithmetic exactly (the fused slab test with its slack, Woop's
 * test with the ray's own shear, the same double-precision edge fallback, the
 * same (t, prim) order), and both find the least (t, prim) over all
 * triangles whatever the order of visits (tie_bound). A lane joins the
 * packet only when its node rows (direction signs) and its shear axes are
 * the packet's and its fused test is usable; other rays go alone. */
#ifndef PRISM_MESH_BVH_PACKET_KERNEL_H
#define PRISM_MESH_BVH_PACKET_KERNEL_H

#ifndef PK_LANES
#error "include a lanes header (mesh_bvh_packet_lanes8.h or _lanes16.h) first"
#endif

/* A subtree that at most this many of the packet's rays enter is finished
 * ray by ray (Benthin et al. 2012). */
#ifndef PK_SWITCH
#define PK_SWITCH 2
#endif
/* Any-hit records regrouped by origin in windows of this many (0: never;
 * pk_occluded_records). */
#ifndef PK_SORT_WINDOW
#define PK_SORT_WINDOW 0
#endif

/* Counters of an instrumented build (-DPK_STATS; never in the shipped
 * kernel): per query kind (0 closest, 1 any hit), node and leaf visits of the
 * packet by active lanes, subtrees finished ray by ray, triangle tests, and
 * TSC cycles spent in the ray-by-ray finishing; printed at exit. */
#ifdef PK_STATS
#include <stdio.h>
#include <x86intrin.h>
static unsigned long long pks_node[2][PK_LANES + 1], pks_leaf[2][PK_LANES + 1], pks_switch[2][PK_LANES + 1];
static unsigned long long pks_packets[2], pks_rays[2], pks_alone[2], pks_tri[2], pks_tri_lanes[2], pks_cand[2], pks_hitc[2];
static unsigned long long pks_cyc_leaf[2], pks_cyc_setup[2], pks_cyc_all[2], pks_cyc_finish[2], pks_cyc_alone[2], pks_cyc_sort, pks_cyc_sorted;
static void __attribute__((destructor)) pks_print(void)
{
    for (int k = 0; k < 2; k++) {
        if (!pks_packets[k])
            continue;
        unsigned long long nn = 0, nl = 0, ns = 0, wn = 0, wl = 0;
        for (int i = 0; i <= PK_LANES; i++) {
            nn += pks_node[k][i], nl += pks_leaf[k][i], ns += pks_switch[k][i];
            wn += pks_node[k][i] * (unsigned)i, wl += pks_leaf[k][i] * (unsigned)i;
        }
        fprintf(stderr, "pkstats %d lanes, %s: packets %llu rays %llu alone %llu | node visits %llu (%.2f lanes avg), "
                "frustum-passed children %.2f/node (hit by a lane %.2f) | leaf visits %llu (%.2f lanes avg), "
                "tri tests %llu (%.2f lanes avg) | switch events %llu\n",
                PK_LANES, k ? "any" : "closest", pks_packets[k], pks_rays[k], pks_alone[k], nn, nn ? (double)wn / nn : 0,
                nn ? (double)pks_cand[k] / nn : 0, nn ? (double)pks_hitc[k] / nn : 0, nl, nl ? (double)wl / nl : 0,
                pks_tri[k], pks_tri[k] ? (double)pks_tri_lanes[k] / pks_tri[k] : 0, ns);
        fprintf(stderr, "pkstats cycles: all %.1f M, finishing ray by ray %.1f M (%.1f%%), alone rays %.1f M (%.1f%%)\n",
                pks_cyc_all[k] * 1e-6, pks_cyc_finish[k] * 1e-6, 100.0 * pks_cyc_finish[k] / pks_cyc_all[k],
                pks_cyc_alone[k] * 1e-6, 100.0 * pks_cyc_alone[k] / pks_cyc_all[k]);
        fprintf(stderr, "pkstats sort cycles %.1f M, sorted windows %.1f M\n", pks_cyc_sort * 1e-6, pks_cyc_sorted * 1e-6);
        fprintf(stderr, "pkstats cycles: setup %.1f%%, leaves (packet) %.1f%%\n", 100.0 * pks_cyc_setup[k] / pks_cyc_all[k],
                100.0 * pks_cyc_leaf[k] / pks_cyc_all[k]);
        fprintf(stderr, "pkstats active lanes: node visits / leaf visits / switch events\n");
        for (int i = 0; i <= PK_LANES; i++)
            fprintf(stderr, "  %2d %12llu %12llu %12llu\n", i, pks_node[k][i], pks_leaf[k][i], pks_switch[k][i]);
    }
}
#define PKS(x) (x)
#define PKS_START unsigned long long pks_t0 = __rdtsc()
#define PKS_CLOCK(v) unsigned long long v = __rdtsc()
#else
#define PKS(x) ((void)0)
#define PKS_START ((void)0)
#define PKS_CLOCK(v) ((void)0)
#endif
/* a packet node visit by lanes cur, cand: the children its frustum let through */

/* ---- the parts that do not depend on the width ---- */

/* Of the eligible rays (elig), those that share the node rows (direction
 * signs, bits[0..2]) and Woop axes (bits[3..4]) of the first one, or the
 * most common such pattern if those are fewer than half; *bestc: that
 * pattern (signs in bits 0-2, kz above). */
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

/* The triangles of a block (padding lanes have prim ~0). */
static AVX2_FN ALWAYS_INLINE unsigned pk_block_tris(const mbvh_tri4 *blk)
{
    __m128i pad = _mm_cmpeq_epi32(_mm_load_si128((const __m128i *)blk->prim), _mm_set1_epi32(-1));
    return ~(unsigned)_mm_movemask_ps(_mm_castsi128_ps(pad)) & 15u;
}

/* Eight ray records (ox oy oz tnear dx dy dz tfar, as prism_ray_record and
 * shared/formats/rays.md) into 8 lanes: one 8 x 8 transpose, each row
 * stored (aligned) at its own address. */
/* Lanes 0-3 from the four records at lo, lanes 4-7 from those at hi, each
 * `stride` floats after the one before (8: consecutive records). */
static AVX2_FN ALWAYS_INLINE void pk_transpose4x2(const float *lo, const float *hi, size_t stride, float *ox,
                                                  float *oy, float *oz, float *tnear, float *dx, float *dy, float *dz,
                                                  float *tfar)
{
    /* after the two 128-bit halves are paired, records lo[i] and hi[i] share a register */
#define PK_PAIR(i) _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(lo + stride * (i))), \
                                        _mm_loadu_ps(hi + stride * (i)), 1)
#define PK_PAIR_HI(i) _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(lo + stride * (i) + 4)), \
                                           _mm_loadu_ps(hi + stride * (i) + 4), 1)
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

static AVX2_FN ALWAYS_INLINE void pk_transpose8(const float *rec, float *ox, float *oy, float *oz, float *tnear,
                                                float *dx, float *dy, float *dz, float *tfar)
{
    pk_transpose4x2(rec, rec + 32, 8, ox, oy, oz, tnear, dx, dy, dz, tfar);
}

/* One lane's ray as the single-ray query sets it up. */
#define PK_LANE_RAY(R, i, o, d) \
    const float o[3] = {(R)->org[0][i], (R)->org[1][i], (R)->org[2][i]}; \
    const float d[3] = {(R)->dir[0][i], (R)->dir[1][i], (R)->dir[2][i]}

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

/* ---- the traversal, PK_LANES rays wide ---- */

/* The packet: per-lane constants of the rays that travel together. */
typedef struct {
    pkvf org[3], rdir[3], ordir[3], slack, tnear, tfar;
    pkvf sx, sy, sz, okx, oky, okz; /* Woop's shear, per lane, made at the first leaf */
    /* The frustum, in the 8 lanes of a node's children: per axis the least
     * and greatest 1/d and o/d of the packet's rays, the least tnear, the
     * largest slack (pk_frustum). */
    __m256 rmin[3], rmax[3], pmin[3], pmax[3], tnear_min, slack_max;
    size_t near_[3], far_[3];         /* shared rows of an mbvh_node8 */
    size_t ko[3];                     /* shared rows of an mbvh_tri4 vertex */
    int kx, ky, kz, woop_ready;
    const pk_rays *rays;
} pk_packet;

/* Sorts the rays into the packet and the rest. *packet: the lanes that
 * travel together; *alone: active, usable rays that take the single-ray
 * query (other sign pattern or shear axis, or no fused test). Unusable rays
 * (NaN/Inf, empty interval, zero direction) are in neither: they miss, as
 * in the single-ray query. The per-lane checks are ray8_setup_direct's and
 * fused_setup's, operation for operation. */
static PK_FN ALWAYS_INLINE void pk_setup(const mesh_bvh *bvh, const pk_rays *R, unsigned active, pk_packet *p,
                                         unsigned *packet, unsigned *alone)
{
    const pkvf zero = pkv_zero();
    /* Fields read only when the packet has rays, set here all the same. */
    p->sx = p->sy = p->sz = p->okx = p->oky = p->okz = zero;
    p->woop_ready = 0;
    p->rays = R;
    pkvf o[3], d[3], rv[3], pv[3];
    for (int a = 0; a < 3; a++) {
        o[a] = pkv_load(R->org[a]);
        d[a] = pkv_load(R->dir[a]);
    }
    pkvf tn = pkv_load(R->tnear), tf = pkv_load(R->tfar);
    pkvf chk = zero;
    for (int a = 0; a < 3; a++)
        chk = pkv_add(chk, pkv_add(pkv_sub(o[a], o[a]), pkv_sub(d[a], d[a])));
    pkvm dzero = pkv_cmp(d[0], zero, _CMP_EQ_OQ);
    dzero = pkv_cmp_in(dzero, d[1], zero, _CMP_EQ_OQ);
    dzero = pkv_cmp_in(dzero, d[2], zero, _CMP_EQ_OQ);
    pkvm usable = pkm_andnot(dzero, pkv_cmp_in(pkv_cmp(chk, zero, _CMP_EQ_OQ), tn, tf, _CMP_LE_OQ));
    pkvf fin = zero, pmax = zero, dmax = zero;
    for (int a = 0; a < 3; a++) {
        rv[a] = pkv_div(pkv_set1(1.0f), d[a]);
        pv[a] = pkv_mul(o[a], rv[a]);
        fin = pkv_add(fin, pkv_add(pkv_sub(pv[a], pv[a]), pkv_sub(rv[a], rv[a])));
        pmax = pkv_max(pmax, pkv_abs(pv[a]));
        dmax = pkv_max(dmax, pkv_abs(d[a]));
    }
    pkvf slack = pkv_mul(pkv_set1(3.0f), pkv_mul(pmax, pkv_set1(0x1p-23f)));
    pkvm fused = pkv_cmp_in(pkv_cmp(fin, zero, _CMP_EQ_OQ), pkv_mul(slack, dmax), pkv_set1(bvh->fused_slack_max),
                            _CMP_LE_OQ);
    unsigned use = pkm_bits(usable) & active;
    unsigned elig = pkm_bits(fused) & use;
    /* Sign pattern and Woop axis kz per lane (woop_axes' rule: kz = 0 where
     * |dx| > |dy| and |dx| > |dz|, 1 where not the first but |dy| > |dz|,
     * else 2), as five lane masks; the packet is the rays that agree with
     * the first eligible one, or the most common pattern if those are fewer
     * than half. */
    pkvf ax = pkv_abs(d[0]), ay = pkv_abs(d[1]), az = pkv_abs(d[2]);
    pkvm gxy = pkv_cmp(ax, ay, _CMP_GT_OQ);
    unsigned bits[5] = {pkv_signs(d[0]), pkv_signs(d[1]), pkv_signs(d[2]),
                        pkm_bits(pkv_cmp_in(gxy, ax, az, _CMP_GT_OQ)),
                        pkm_bits(pkm_andnot(gxy, pkv_cmp(ay, az, _CMP_GT_OQ)))};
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
    const pkvm in = pkm_of(pk);
    for (int a = 0; a < 3; a++) {
        p->rmin[a] = pkv_hmin(rv[a], in);
        p->rmax[a] = pkv_hmax(rv[a], in);
        p->pmin[a] = pkv_hmin(pv[a], in);
        p->pmax[a] = pkv_hmax(pv[a], in);
    }
    p->tnear_min = pkv_hmin(tn, in);
    p->slack_max = pkv_hmax(slack, in);
    pk_axes(bestc, p->near_, p->far_, &p->kx, &p->ky, &p->kz, p->ko);
}

/* woop_axes' constants for every lane: the same divisions, lane by lane. */
static PK_FN ALWAYS_INLINE void pk_woop(pk_packet *p)
{
    const pk_rays *R = p->rays;
    pkvf dz = pkv_load(R->dir[p->kz]);
    p->sx = pkv_div(pkv_load(R->dir[p->kx]), dz);
    p->sy = pkv_div(pkv_load(R->dir[p->ky]), dz);
    p->sz = pkv_div(pkv_set1(1.0f), dz);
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
/* One axis of the frustum test: entry and exit bounds of its planes. */
static PK_FN ALWAYS_INLINE void pk_frustum_axis(const mbvh_node8 *n, const pk_packet *p, int a, __m256 *tn, __m256 *tf)
{
    const __m256 zero = _mm256_setzero_ps();
    __m256 bn = ROW8(n, p->near_[a]), bf = ROW8(n, p->far_[a]);
    /* b >= 0: the least r makes b * r least; b < 0: the greatest (either sign of r) */
    __m256 rn = _mm256_blendv_ps(p->rmin[a], p->rmax[a], _mm256_cmp_ps(bn, zero, _CMP_LT_OQ));
    __m256 rf = _mm256_blendv_ps(p->rmax[a], p->rmin[a], _mm256_cmp_ps(bf, zero, _CMP_LT_OQ));
    *tn = _mm256_max_ps(*tn, _mm256_fmsub_ps(bn, rn, p->pmax[a]));
    *tf = _mm256_min_ps(*tf, _mm256_fmsub_ps(bf, rf, p->pmin[a]));
}

static PK_FN ALWAYS_INLINE unsigned pk_frustum(const mbvh_node8 *n, const pk_packet *p, __m256 tfar_f,
                                               __m256 *tn_out)
{
    __m256 tn = p->tnear_min, tf = _mm256_set1_ps(INFINITY);
    /* a loop: unrolled by hand, GCC 12 copies the test once more (16 lanes, shadow rays 3-5% slower) */
    for (int a = 0; a < 3; a++)
        pk_frustum_axis(n, p, a, &tn, &tf);
    tf = _mm256_min_ps(_mm256_fmadd_ps(tf, _mm256_set1_ps(WIDEN_TFAR), p->slack_max), tfar_f);
    *tn_out = tn;
    return (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(tn, tf, _CMP_LE_OQ));
}

/* A packet node visit by the lanes cur (kind: 0 closest, 1 any hit, for the
 * counters): pk_frustum. */
static PK_FN ALWAYS_INLINE unsigned pk_node_frustum(const mbvh_node8 *n, const pk_packet *p, __m256 tfar_f,
                                                    unsigned cur, int kind, __m256 *tn_out)
{
    unsigned cand = pk_frustum(n, p, tfar_f, tn_out);
    PKS((pks_node[kind][__builtin_popcount(cur)]++, pks_cand[kind] += (unsigned)__builtin_popcount(cand)));
    (void)cur, (void)kind;
    return cand;
}

/* node8_hit_fused for child c and every lane of `lanes`. */
#define PKROW(n, off, c) pkv_bcast((const float *)((const char *)(n) + (off)) + (c))
static PK_FN ALWAYS_INLINE pkvm pk_child(const mbvh_node8 *n, int c, const pk_packet *p, pkvf tfar_v, pkvm lanes,
                                         pkvf *tn_out)
{
    pkvf tnx = pkv_fmsub(PKROW(n, p->near_[0], c), p->rdir[0], p->ordir[0]);
    pkvf tny = pkv_fmsub(PKROW(n, p->near_[1], c), p->rdir[1], p->ordir[1]);
    pkvf tnz = pkv_fmsub(PKROW(n, p->near_[2], c), p->rdir[2], p->ordir[2]);
    pkvf tfx = pkv_fmsub(PKROW(n, p->far_[0], c), p->rdir[0], p->ordir[0]);
    pkvf tfy = pkv_fmsub(PKROW(n, p->far_[1], c), p->rdir[1], p->ordir[1]);
    pkvf tfz = pkv_fmsub(PKROW(n, p->far_[2], c), p->rdir[2], p->ordir[2]);
    pkvf tn = pkv_max(pkv_max(tnx, tny), pkv_max(tnz, p->tnear));
    pkvf tf = pkv_min(pkv_min(tfx, tfy), tfz);
    tf = pkv_min(pkv_fmadd(tf, pkv_set1(WIDEN_TFAR), p->slack), tfar_v);
    *tn_out = tn;
    return pkv_cmp_in(lanes, tn, tf, _CMP_LE_OQ);
}
#undef PKROW

/* The lanes zl whose edge values are exactly zero decided again in double
 * (edge_fallback, 4 lanes a call), in place. */
static PK_FN PK_COLD_INLINE void pk_edge_fallback(pkvf *U, pkvf *V, pkvf *W, pkvf ax, pkvf ay, pkvf bx, pkvf by, pkvf cx, pkvf cy,
                                   unsigned zl)
{
    _Alignas(64) float f[9][PK_LANES];
    const pkvf in[9] = {*U, *V, *W, ax, ay, bx, by, cx, cy};
    for (int k = 0; k < 9; k++)
        pkv_store(f[k], in[k]);
    for (int q = 0; q < PK_LANES; q += 4)
        if ((zl >> q) & 15)
            edge_fallback(f[0] + q, f[1] + q, f[2] + q, f[3] + q, f[4] + q, f[5] + q, f[6] + q, f[7] + q, f[8] + q,
                          (int)((zl >> q) & 15));
    *U = pkv_load(f[0]);
    *V = pkv_load(f[1]);
    *W = pkv_load(f[2]);
}

/* Woop's test lane by lane (block_test's arithmetic): the vertices a, b, c
 * on the axes kx, ky, kz (va[0..2] ...) against the shear (s: sx, sy, sz;
 * ok: the origin on kx, ky, kz). Vectors by value, not in arrays, so that
 * GCC keeps them in registers. Returns the lanes of `lanes` that pass with
 * tnear |det| <= T' <= bound |det|, and T', |det| (and V', W' where uv). */
#define PK_WOOP_ARGS pkvf vax, pkvf vay, pkvf vaz, pkvf vbx, pkvf vby, pkvf vbz, pkvf vcx, pkvf vcy, pkvf vcz, \
                     pkvf sx, pkvf sy, pkvf sz, pkvf okx, pkvf oky, pkvf okz
static PK_FN ALWAYS_INLINE unsigned pk_woop_test(PK_WOOP_ARGS, pkvf tnear, pkvf bound, unsigned lanes, pkvf *Tp_o,
                                                 pkvf *adet_o, pkvf *V_o, pkvf *W_o, const int uv)
{
    pkvf az = pkv_sub(vaz, okz);
    pkvf bz = pkv_sub(vbz, okz);
    pkvf cz = pkv_sub(vcz, okz);
    pkvf ax = pkv_sub(pkv_sub(vax, okx), pkv_mul(sx, az));
    pkvf ay = pkv_sub(pkv_sub(vay, oky), pkv_mul(sy, az));
    pkvf bx = pkv_sub(pkv_sub(vbx, okx), pkv_mul(sx, bz));
    pkvf by = pkv_sub(pkv_sub(vby, oky), pkv_mul(sy, bz));
    pkvf cx = pkv_sub(pkv_sub(vcx, okx), pkv_mul(sx, cz));
    pkvf cy = pkv_sub(pkv_sub(vcy, oky), pkv_mul(sy, cz));
    pkvf U = pkv_sub(pkv_mul(cx, by), pkv_mul(cy, bx));
    pkvf V = pkv_sub(pkv_mul(ax, cy), pkv_mul(ay, cx));
    pkvf W = pkv_sub(pkv_mul(bx, ay), pkv_mul(by, ax));
    unsigned m = pkv_edges_inside(U, V, W) & lanes;
    if (!m)
        return 0;
    unsigned zl = pkv_edges_zero(U, V, W) & m;
    if (zl) {
        pk_edge_fallback(&U, &V, &W, ax, ay, bx, by, cx, cy, zl);
        m = pkv_edges_inside(U, V, W) & lanes;
        if (!m)
            return 0;
    }
    pkvf det = pkv_add(pkv_add(U, V), W);
    pkvf T = pkv_add(pkv_add(pkv_mul(U, pkv_mul(sz, az)), pkv_mul(V, pkv_mul(sz, bz))), pkv_mul(W, pkv_mul(sz, cz)));
    pkvf dsign = pkv_signbit(det);
    pkvf Tp = pkv_xor(T, dsign);
    pkvf adet = pkv_xor(det, dsign);
    pkvm ok = pkv_cmp_in(pkm_start(m), Tp, pkv_mul(tnear, adet), _CMP_GE_OQ);
    ok = pkv_cmp_in(ok, Tp, pkv_mul(bound, adet), _CMP_LE_OQ);
    ok = pkv_cmp_in(ok, det, pkv_zero(), _CMP_NEQ_UQ);
    m &= pkm_bits(ok);
    *Tp_o = Tp;
    *adet_o = adet;
    if (uv) {
        *V_o = pkv_xor(V, dsign);
        *W_o = pkv_xor(W, dsign);
    }
    return m;
}

/* Woop's test of triangle j of blk for every lane. */
static PK_FN ALWAYS_INLINE unsigned pk_triangle(const mbvh_tri4 *blk, int j, const pk_packet *p, unsigned lanes,
                                                pkvf bound, pkvf *Tp_o, pkvf *adet_o, pkvf *V_o, pkvf *W_o,
                                                const int uv)
{
#define VTX(vi, k) pkv_bcast((const float *)((const char *)blk->v[vi] + p->ko[k]) + j)
    return pk_woop_test(VTX(0, 0), VTX(0, 1), VTX(0, 2), VTX(1, 0), VTX(1, 1), VTX(1, 2), VTX(2, 0), VTX(2, 1),
                        VTX(2, 2), p->sx, p->sy, p->sz, p->okx, p->oky, p->okz, p->tnear, bound, lanes, Tp_o, adet_o,
                        V_o, W_o, uv);
#undef VTX
}

#if PK_LANES == 16
/* An any-hit leaf reached by few of the packet's rays: two rays against
 * eight triangles (two blocks) per 16-lane vector, lanes 0-7 ray a, lanes
 * 8-15 ray b, instead of one triangle against all 16 lanes at a time. Each
 * (ray, triangle) lane does pk_triangle's arithmetic (the ray's shear and
 * bounds, the triangle's vertex rows), so the answers are the same. Returns
 * the rays of cur with a hit in [tnear, tfar]. */
static PK_FN ALWAYS_INLINE unsigned pk_leaf_any_pairs(const mbvh_tri4 *blk, int nb, const pk_packet *p, unsigned cur)
{
    unsigned hit = 0;
    for (int bi = 0; bi < nb && cur; bi += 2) {
        const int two = bi + 1 < nb;
        const unsigned tv = pk_block_tris(&blk[bi]) | (two ? pk_block_tris(&blk[bi + 1]) << 4 : 0u);
        const __mmask16 tris = (__mmask16)(tv | tv << 8);
        __m512 v[3][3]; /* vertex vi, axis ko[k]: 8 triangles, in both halves */
        for (int vi = 0; vi < 3; vi++)
            for (int k = 0; k < 3; k++) {
                __m128 lo = _mm_load_ps((const float *)((const char *)blk[bi].v[vi] + p->ko[k]));
                __m128 hi = two ? _mm_load_ps((const float *)((const char *)blk[bi + 1].v[vi] + p->ko[k]))
                                : _mm_setzero_ps();
                __m256 r8 = _mm256_insertf128_ps(_mm256_castps128_ps256(lo), hi, 1);
                v[vi][k] = _mm512_castpd_ps(_mm512_broadcast_f64x4(_mm256_castps_pd(r8)));
            }
        for (unsigned rest = cur; rest;) {
            int a = __builtin_ctz(rest);
            rest &= rest - 1;
            int b = rest ? __builtin_ctz(rest) : a;
            rest &= rest ? rest - 1 : 0;
            const __m512i idx = _mm512_mask_blend_epi32(0xff00, _mm512_set1_epi32(a), _mm512_set1_epi32(b));
#define LANES_OF(x) _mm512_permutexvar_ps(idx, p->x)
            const pkvf tnear = LANES_OF(tnear), tfar = LANES_OF(tfar);
            pkvf Tp, adet, V, W;
            unsigned m = pk_woop_test(v[0][0], v[0][1], v[0][2], v[1][0], v[1][1], v[1][2], v[2][0], v[2][1], v[2][2],
                                      LANES_OF(sx), LANES_OF(sy), LANES_OF(sz), LANES_OF(okx), LANES_OF(oky),
                                      LANES_OF(okz), tnear, tfar, tris, &Tp, &adet, &V, &W, 0);
#undef LANES_OF
            if (!m)
                continue;
            pkvf t = pkv_div(Tp, adet);
            unsigned h = pkm_bits(pkv_cmp_in(pkv_cmp_in(pkm_start(m), t, tnear, _CMP_GE_OQ), t, tfar, _CMP_LE_OQ)) & m;
            hit |= (h & 0xffu ? 1u << a : 0u) | (h >> 8 ? 1u << b : 0u);
        }
        cur &= ~hit;
    }
    return hit;
}
#endif

/* The next k (<= PK_LANES) of n ray records into a packet (whole packets
 * by 8 x 8 transposes); the mask of its rays. */
static PK_FN ALWAYS_INLINE unsigned pk_load_next(const float *rec, size_t k, pk_rays *R)
{
    if (k >= PK_LANES) {
        for (int h = 0; h < PK_LANES; h += 8)
            pk_transpose8(rec + 8 * h, R->org[0] + h, R->org[1] + h, R->org[2] + h, R->tnear + h, R->dir[0] + h,
                          R->dir[1] + h, R->dir[2] + h, R->tfar + h);
        return (unsigned)((1ull << PK_LANES) - 1);
    }
    mesh_rays_load_lanes((float *)(void *)R, PK_LANES, rec, (unsigned)k);
    return (1u << k) - 1;
}

/* The packet's best hits, per lane: t, prim, and V', W', |det| of the hit
 * (u = V'/|det|, v = W'/|det| at the end, the single-ray query's divisions);
 * a hit found ray by ray is kept as (u, v, 1). */
typedef struct {
    pkvf t, bound, V, W, D;
    pkvi prim;
} pk_best;

typedef struct {
    pkvf tn;
    uint32_t ref, lanes;
} pk_entry;

/* The packet set up (pk_setup, *lanes: its rays), and the rays that do not
 * travel with it each through its own single-ray query: closest hits into
 * hits[i], or any hit where hits is NULL. The mask of those that hit. */
static PK_FN ALWAYS_INLINE unsigned pk_begin(const mesh_bvh *bvh, const pk_rays *R, unsigned active, pk_packet *p,
                                             unsigned *lanes, mesh_hit *hits)
{
    unsigned alone, hit = 0;
    PKS_CLOCK(pks_ts);
    pk_setup(bvh, R, active, p, lanes, &alone);
    PKS(pks_cyc_setup[!hits] += __rdtsc() - pks_ts);
    PKS(pks_packets[!hits]++);
    PKS(pks_rays[!hits] += (unsigned)__builtin_popcount(*lanes | alone));
    PKS(pks_alone[!hits] += (unsigned)__builtin_popcount(alone));
    PKS_START;
    for (unsigned m = alone; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        PK_LANE_RAY(R, i, o, d);
        if (hits ? closest8_query(bvh, o, d, R->tnear[i], R->tfar[i], &hits[i], 0, 0, 0)
                 : occluded8_query(bvh, o, d, R->tnear[i], R->tfar[i], NULL, NULL))
            hit |= 1u << i;
    }
    PKS(pks_cyc_alone[!hits] += __rdtsc() - pks_t0);
    return hit;
}

/* Finishes lane i of the packet ray by ray from node ref, with its best hit
 * so far (and its u, v where uv is set). */
static PK_FN PK_COLD_INLINE void pk_lane_closest(const mesh_bvh *bvh, const pk_rays *R, int i, uint32_t ref,
                                                 pk_best *b, const int uv)
{
    PK_LANE_RAY(R, i, o, d);
    mesh_hit init = {pkv_lane(b->t, i), 0, 0, pkvi_lane(b->prim, i)}, h;
    if (!pk_lane_finish_closest(bvh, o, d, R->tnear[i], R->tfar[i], ref, &init, &h))
        return;
    b->t = pkv_put(b->t, i, h.t);
    b->prim = pkvi_put(b->prim, i, h.prim);
    if (uv) {
        b->V = pkv_put(b->V, i, h.u);
        b->W = pkv_put(b->W, i, h.v);
        b->D = pkv_put(b->D, i, 1.0f);
    }
    lane_hit lh = {h.t, h.u, h.v, h.prim};
    b->bound = pkv_put(b->bound, i, tie_bound(&lh));
}

/* Closest hits; hits[i].u, .v are left 0 unless uv is set. */
static PK_FN ALWAYS_INLINE unsigned pk_intersect(const mesh_bvh *bvh, const pk_rays *R, unsigned active,
                                                 mesh_hit hits[PK_LANES], const int uv)
{
    pk_packet p;
    unsigned lanes, found = pk_begin(bvh, R, active, &p, &lanes, hits);
    uint32_t ref = bvh->root;
    if (!lanes || ref == MBVH_EMPTY)
        return found;
    pk_best b = {p.tfar, p.tfar, pkv_zero(), pkv_zero(), pkv_set1(1.0f), pkv_seti(-1)};
    pkvf tfar_v = pkv_add(b.t, p.slack);
    const pkvm all_lanes = pkm_of(lanes);
    /* the frustum's far bound: the greatest of the packet's, updated as hits shorten the rays */
    __m256 tfar_f = pkv_hmax(tfar_v, all_lanes);
    pk_entry stack[MBVH_STACK_SIZE];
    int sp = 0;
    unsigned cur = lanes;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            if (__builtin_popcount(cur) <= PK_SWITCH) {
                PKS_START;
                for (unsigned m = cur; m; m &= m - 1)
                    pk_lane_closest(bvh, R, __builtin_ctz(m), ref, &b, uv);
                PKS(pks_cyc_finish[0] += __rdtsc() - pks_t0);
                PKS(pks_switch[0][__builtin_popcount(cur)]++);
                tfar_v = pkv_add(b.t, p.slack);
                tfar_f = pkv_hmax(tfar_v, all_lanes);
                goto pop;
            }
            const mbvh_node8 *n = &bvh->nodes8[ref];
            __m256 ftn;
            unsigned cand = pk_node_frustum(n, &p, tfar_f, cur, 0, &ftn);
            const pkvm lanev = pkm_of(cur);
            /* children ordered by the frustum's entry distance, far to near */
            _Alignas(32) float fkey[8];
            _mm256_store_ps(fkey, ftn);
            pkvf ctn[8];
            float key[8];
            int slot[8], k = 0;
            unsigned cmask[8];
            for (unsigned v = cand; v; v &= v - 1) {
                int c = __builtin_ctz(v);
                pkvf tn;
                unsigned mc = pkm_bits(pk_child(n, c, &p, tfar_v, lanev, &tn));
                if (!mc)
                    continue;
                ctn[c] = tn;
                cmask[c] = mc;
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
                pk_woop(&p);
            PKS(pks_leaf[0][__builtin_popcount(cur)]++);
            for (int bi = 0; bi < nb; bi++)
                for (unsigned tm = pk_block_tris(&blk[bi]); tm; tm &= tm - 1) {
                    int j = __builtin_ctz(tm);
                    uint32_t prim = blk[bi].prim[j];
                    pkvf Tp, adet, V = pkv_zero(), W = pkv_zero();
                    PKS((pks_tri[0]++, pks_tri_lanes[0] += (unsigned)__builtin_popcount(cur)));
                    unsigned m = pk_triangle(&blk[bi], j, &p, cur, b.bound, &Tp, &adet, &V, &W, uv);
                    if (!m)
                        continue;
                    pkvf t = pkv_div(Tp, adet);
                    pkvi pv = pkv_seti((int)prim);
                    pkvm better = pkm_or(pkv_cmp(t, b.t, _CMP_LT_OQ), pkv_cmp_in(pkvi_gtu(b.prim, pv), t, b.t, _CMP_EQ_OQ));
                    better = pkv_cmp_in(better, t, p.tnear, _CMP_GE_OQ);
                    m &= pkm_bits(better);
                    if (!m)
                        continue;
                    const pkvm sel = pkm_of(m);
                    b.t = pkv_select(sel, b.t, t);
                    b.prim = pkvi_select(sel, b.prim, pv);
                    if (uv) {
                        b.V = pkv_select(sel, b.V, V);
                        b.W = pkv_select(sel, b.W, W);
                        b.D = pkv_select(sel, b.D, adet);
                    }
                    b.bound = pkv_select(sel, b.bound, pkv_add(t, pkv_mul(pkv_abs(t), pkv_set1(0x1p-20f))));
                }
            tfar_v = pkv_add(b.t, p.slack);
            tfar_f = pkv_hmax(tfar_v, all_lanes);
        }
    pop:
        for (;;) {
            if (sp == 0)
                goto out;
            sp--;
            unsigned m = pkm_bits(pkv_cmp(stack[sp].tn, tfar_v, _CMP_LE_OQ)) & stack[sp].lanes;
            if (m) {
                ref = stack[sp].ref;
                cur = m;
                break;
            }
        }
    }
out:;
    _Alignas(64) float t[PK_LANES], V[PK_LANES], W[PK_LANES], D[PK_LANES];
    _Alignas(64) uint32_t prim[PK_LANES];
    pkv_store(t, b.t);
    pkvi_store(prim, b.prim);
    if (uv) {
        pkv_store(V, b.V);
        pkv_store(W, b.W);
        pkv_store(D, b.D);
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

/* The lanes of cur finished ray by ray from node ref: those that hit. */
static PK_FN ALWAYS_INLINE unsigned pk_lanes_finish_any(const mesh_bvh *bvh, const pk_rays *R, unsigned cur,
                                                        uint32_t ref)
{
    unsigned hit = 0;
    PKS_START;
    for (unsigned m = cur; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        PK_LANE_RAY(R, i, o, d);
        if (pk_lane_finish_any(bvh, o, d, R->tnear[i], R->tfar[i], ref))
            hit |= 1u << i;
    }
    PKS(pks_cyc_finish[1] += __rdtsc() - pks_t0);
    PKS(pks_switch[1][__builtin_popcount(cur)]++);
    return hit;
}

/* Any hit: lanes leave the packet as they find one. *nodes: plus the
 * packet's node visits. */
static PK_FN ALWAYS_INLINE unsigned pk_occluded_n(const mesh_bvh *bvh, const pk_rays *R, unsigned active,
                                                  unsigned *nodes)
{
    pk_packet p;
    unsigned lanes, occ = pk_begin(bvh, R, active, &p, &lanes, NULL);
    uint32_t ref = bvh->root;
    if (!lanes || ref == MBVH_EMPTY)
        return occ;
    const pkvf tfar_v = pkv_add(p.tfar, p.slack);
    const __m256 tfar_f = pkv_hmax(tfar_v, pkm_of(lanes));
    struct {
        uint32_t ref, lanes;
    } stack[MBVH_STACK_SIZE];
    int sp = 0;
    unsigned cur = lanes, done = 0;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            if (__builtin_popcount(cur) <= PK_SWITCH) {
                done |= pk_lanes_finish_any(bvh, R, cur, ref);
                if (done == lanes)
                    break;
                goto pop;
            }
            const mbvh_node8 *n = &bvh->nodes8[ref];
            __m256 ftn;
            ++*nodes;
            unsigned valid = pk_node_frustum(n, &p, tfar_f, cur, 1, &ftn);
            const pkvm lanev = pkm_of(cur);
            uint32_t next = MBVH_EMPTY;
            unsigned next_lanes = 0;
            for (unsigned v = valid; v; v &= v - 1) {
                int c = __builtin_ctz(v);
                pkvf tn;
                unsigned mc = pkm_bits(pk_child(n, c, &p, tfar_v, lanev, &tn));
                if (!mc)
                    continue;
                PKS(pks_hitc[1]++);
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
            PKS(pks_leaf[1][__builtin_popcount(cur)]++);
            if (PK_LEAF_SWITCH && __builtin_popcount(cur) <= PK_LEAF_SWITCH) {
                done |= pk_lanes_finish_any(bvh, R, cur, ref);
                if (done == lanes)
                    break;
                goto pop;
            }
            PKS_CLOCK(pks_tl);
            const mbvh_tri4 *blk = &bvh->blocks[ref & MBVH_BLOCK_MASK];
            int nb = (int)((ref >> MBVH_BLOCK_SHIFT) & 3) + 1;
            if (!p.woop_ready)
                pk_woop(&p);
#if PK_LANES == 16
            /* ray pairs against 8 triangles a pass where that takes no more
             * passes than the packet's one triangle at a time */
            int ntri = 0;
            for (int bi = 0; bi < nb; bi++)
                ntri += __builtin_popcount(pk_block_tris(&blk[bi]));
            if ((__builtin_popcount(cur) + 1) / 2 * ((nb + 1) / 2) <= ntri) {
                unsigned h = pk_leaf_any_pairs(blk, nb, &p, cur);
                done |= h;
                cur = 0;
            } else
#endif
            for (int bi = 0; bi < nb && cur; bi++)
                for (unsigned tm = pk_block_tris(&blk[bi]); tm && cur; tm &= tm - 1) {
                    int j = __builtin_ctz(tm);
                    pkvf Tp, adet, V, W;
                    PKS((pks_tri[1]++, pks_tri_lanes[1] += (unsigned)__builtin_popcount(cur)));
                    unsigned m = pk_triangle(&blk[bi], j, &p, cur, p.tfar, &Tp, &adet, &V, &W, 0);
                    if (!m)
                        continue;
                    pkvf t = pkv_div(Tp, adet);
                    m &= pkm_bits(pkv_cmp_in(pkv_cmp_in(pkm_start(m), t, p.tnear, _CMP_GE_OQ), t, p.tfar, _CMP_LE_OQ));
                    done |= m;
                    cur &= ~m;
                }
            PKS(pks_cyc_leaf[1] += __rdtsc() - pks_tl);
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

static PK_FN ALWAYS_INLINE unsigned pk_occluded(const mesh_bvh *bvh, const pk_rays *R, unsigned active)
{
    unsigned nodes = 0; /* not read: compiled out */
    return pk_occluded_n(bvh, R, active, &nodes);
}

#include "mesh_bvh_packet_records.h"

#endif

/* whitted_lanes.c - the waves' shading in AVX2 lanes (whitted_lanes.h):
 * wave_shade's plain path (whitted_waves.c, whitted_shading.h) for four
 * hits at once. Each lane does the scalar code's operations in the scalar
 * code's order (no FMA: -ffp-contract=off, and target("avx2") enables
 * none); its decisions become masks and blends; the Phong lobe's whole
 * powers are int_pow's products in lanes. A fractional exponent's pow and
 * any shadow ray not traced ahead stay scalar, per lane, as in
 * local_shading_at. */
#include "whitted_lanes.h"

#include <stdatomic.h>
#include <stddef.h>

static atomic_int lanes_off;

void whitted_shading_lanes(int on) { atomic_store(&lanes_off, !on); }

#if defined(__x86_64__) && defined(__GNUC__)
#include "scene_packet_lanes.h"
#include "vec_lanes.h"

bool whitted_lanes_serve_scene(const scene *s)
{
    if (atomic_load_explicit(&lanes_off, memory_order_relaxed) || !packet_kernels_use_avx2())
        return false;
    for (size_t i = 0; i < s->n_lights; i++)
        if (s->lights[i].kind == LIGHT_AREA)
            return false;
    return true;
}

LANE v4 rgb4(rgb c) { return (v4){splat(c.r), splat(c.g), splat(c.b)}; }
/* v3_madd(a, b, s): a + b s */
LANE v4 madd(v4 a, v4 b, d4 s) { return (v4){add(a.x, mul(b.x, s)), add(a.y, mul(b.y, s)), add(a.z, mul(b.z, s))}; }
/* reflect_dir(d, n) */
LANE v4 reflect4(v4 d, v4 n) { return madd(d, n, mul(splat(-2.0), dot(d, n))); }
/* rgb_is_black: all three bit patterns zero but for the sign */
LANE d4 black(v4 c)
{
    __m256i b = _mm256_castpd_si256(_mm256_or_pd(_mm256_or_pd(c.x, c.y), c.z));
    return _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_slli_epi64(b, 1), _mm256_setzero_si256()));
}
/* fmax_inline(a, b): a > b || b != b ? a : b */
LANE d4 fmax4(d4 a, d4 b) { return sel(_mm256_or_pd(gt(a, b), _mm256_cmp_pd(b, b, _CMP_UNORD_Q)), a, b); }
/* rgb_max */
LANE d4 cmax(v4 c) { return fmax4(c.x, fmax4(c.y, c.z)); }
/* worth_tracing(weight, w, min_weight) */
LANE d4 worth(v4 weight, v4 w, d4 min_weight)
{
    return _mm256_and_pd(_mm256_cmp_pd(cmax(v4mul(weight, w)), min_weight, _CMP_GE_OQ),
                         gt(cmax(w), _mm256_setzero_pd()));
}
/* bit j of b as lane j's mask */
LANE d4 mask_of(unsigned b)
{
    const __m256i bit = _mm256_set_epi64x(8, 4, 2, 1);
    return _mm256_castsi256_pd(
        _mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x((long long)b), bit), bit));
}
LANE unsigned bits_of(d4 m) { return (unsigned)_mm256_movemask_pd(m); }

/* int_pow(x, n) in each lane (n >= 0 as 64-bit integers): its products in
 * its order, so its bits. */
/* int_pow4 where every lane has exponent n */
LANE d4 int_pow4_one(d4 x, unsigned n)
{
    d4 r = splat(1);
    for (;;) {
        if (n & 1)
            r = mul(r, x);
        n >>= 1;
        if (!n)
            return r;
        x = mul(x, x);
    }
}
LANE d4 int_pow4(d4 x, __m256i n)
{
    const __m256i one = _mm256_set1_epi64x(1);
    d4 r = splat(1);
    for (;;) {
        r = sel(_mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(n, one), one)), mul(r, x), r);
        n = _mm256_srli_epi64(n, 1);
        if (_mm256_testz_si256(n, n))
            return r;
        x = mul(x, x);
    }
}

/* offset_frame_origin(of, Ng, w) for the side's Ng = +-of.n: the push os
 * (of.offset turned to the side), turned to w's side, added and rounded. */
LANE v4 origin4(v4 p, v4 os, v4 Ng, v4 w)
{
    /* (v4neg where w leaves from the other side: a sign bit flipped) */
    d4 flip = _mm256_and_pd(lt(dot(w, Ng), _mm256_setzero_pd()), splat(-0.0));
    return push_away4(p, (v4){_mm256_xor_pd(os.x, flip), _mm256_xor_pd(os.y, flip), _mm256_xor_pd(os.z, flip)});
}

/* A row of four lanes of arrays (whitted_lanes.h: lane_hits.rays, hits). */
#define ROW(a, f) ((v4){_mm256_loadu_pd((a)[0] + (f)), _mm256_loadu_pd((a)[1] + (f)), _mm256_loadu_pd((a)[2] + (f))})
/* The call's lanes of a wave's array a[3][8] (l: lane_hits.lane). */
#define GL(a, l) ((v4){G4((a)[0][l[0]], (a)[0][l[1]], (a)[0][l[2]], (a)[0][l[3]]), \
                       G4((a)[1][l[0]], (a)[1][l[1]], (a)[1][l[2]], (a)[1][l[3]]), \
                       G4((a)[2][l[0]], (a)[2][l[1]], (a)[2][l[2]], (a)[2][l[3]])})
/* Lane gathers: a field of each lane's struct. */
#define G4(e0, e1, e2, e3) _mm256_set_pd((e3), (e2), (e1), (e0))
#define GV(a, f) ((v4){G4(a[0]->f.x, a[1]->f.x, a[2]->f.x, a[3]->f.x), G4(a[0]->f.y, a[1]->f.y, a[2]->f.y, a[3]->f.y), \
                       G4(a[0]->f.z, a[1]->f.z, a[2]->f.z, a[3]->f.z)})
/* a material colour: one broadcast where the four lanes share the material */
#define MC(i) (same ? rgb4(m[0]->color[i]) : colors4(m, i))
#define MS(f) (same ? splat(m[0]->f) : G4(m[0]->f, m[1]->f, m[2]->f, m[3]->f))

/* Four records' fields (four doubles in a row from field f of each: one
 * load a record), transposed into lanes: out[i] lane j is record j's
 * double i. */
#define ROWS4(a, f, out) transpose4(_mm256_loadu_pd(&a[0]->f), _mm256_loadu_pd(&a[1]->f), \
                                    _mm256_loadu_pd(&a[2]->f), _mm256_loadu_pd(&a[3]->f), out)
LANE void transpose4(d4 r0, d4 r1, d4 r2, d4 r3, d4 out[4])
{
    d4 t01 = _mm256_unpacklo_pd(r0, r1), u01 = _mm256_unpackhi_pd(r0, r1);
    d4 t23 = _mm256_unpacklo_pd(r2, r3), u23 = _mm256_unpackhi_pd(r2, r3);
    out[0] = _mm256_permute2f128_pd(t01, t23, 0x20), out[2] = _mm256_permute2f128_pd(t01, t23, 0x31);
    out[1] = _mm256_permute2f128_pd(u01, u23, 0x20), out[3] = _mm256_permute2f128_pd(u01, u23, 0x31);
}
/* the shadows ahead's to_light and scale, and their scale and answer: four doubles in a row */
_Static_assert(offsetof(shadow_ahead, scale) == offsetof(shadow_ahead, to_light) + 3 * sizeof(double) &&
                   offsetof(shadow_ahead, answer) == offsetof(shadow_ahead, scale) + sizeof(double),
               "shadow_ahead's to_light, scale and answer are seven doubles in a row");
LANE void incident4(const shadow_ahead *const a[SHADE_LANES], v4 *to_light, d4 *scale)
{
    d4 t[4];
    ROWS4(a, to_light.x, t);
    *to_light = (v4){t[0], t[1], t[2]}, *scale = t[3];
}
LANE v4 answer4(const shadow_ahead *const a[SHADE_LANES])
{
    d4 t[4];
    ROWS4(a, scale, t);
    return (v4){t[1], t[2], t[3]};
}

/* colour i of four materials: its three doubles and the next (within the struct: the next colour or
 * color_map) as one load a material, transposed */
_Static_assert(offsetof(material, color) + sizeof(rgb) * MAT_N_COLORS + sizeof(double) <= sizeof(material),
               "a material's last colour is followed by a double's bytes");
LANE v4 colors4(const material *const m[SHADE_LANES], int i)
{
    d4 t[4];
    ROWS4(m, color[i].r, t);
    return (v4){t[0], t[1], t[2]};
}

LANE void store4(double out[3][SHADE_LANES], v4 v)
{
    _mm256_store_pd(out[0], v.x), _mm256_store_pd(out[1], v.y), _mm256_store_pd(out[2], v.z);
}
LANE vec3 lane3(const double a[3][SHADE_LANES], int j) { return v3(a[0][j], a[1][j], a[2][j]); }

/* v's lanes 0 .. n-1 into the call's lanes of a wave's array a[3][8] (rows: in->consecutive) */
LANE void put4(double a[3][SCENE_PACKET_SIZE], const lane_hits *in, bool rows, v4 v)
{
    if (rows) {
        int f = in->lane[0];
        _mm256_storeu_pd(a[0] + f, v.x), _mm256_storeu_pd(a[1] + f, v.y), _mm256_storeu_pd(a[2] + f, v.z);
        return;
    }
    _Alignas(32) double t[3][SHADE_LANES];
    store4(t, v);
    for (int j = 0; j < in->n; j++)
        a[0][in->lane[j]] = t[0][j], a[1][in->lane[j]] = t[1][j], a[2][in->lane[j]] = t[2][j];
}
/* bits j of b (j < n) as the call's lanes' bits */
LANE unsigned lanes_of(const lane_hits *in, bool rows, unsigned b)
{
    if (rows)
        return b << in->lane[0];
    unsigned out = 0;
    for (; b; b &= b - 1)
        out |= 1u << in->lane[__builtin_ctz(b)];
    return out;
}

/* the child rays of the lanes has (a wave's rays q): from p pushed by os to d's side of Ng, along d,
 * of Fresnel weight wc (into w) and path weight weight wc */
LANE void send_child(const lane_hits *in, bool rows, wave_rays *q, double w[3][SCENE_PACKET_SIZE], unsigned has, v4 p, v4 os,
                     v4 Ng, v4 d, v4 wc, v4 weight)
{
    q->has |= lanes_of(in, rows, has);
    put4(q->pr.o, in, rows, origin4(p, os, Ng, d));
    put4(q->pr.d, in, rows, d);
    put4(w, in, rows, wc);
    put4(q->weight, in, rows, v4mul(weight, wc));
}

/* A material's decisions for the lanes, each the bit at the lowest of a nibble (whitted_shade_lanes). */
enum { DECIDE_TRANSM = 0, DECIDE_LIGHTS = 4, DECIDE_CLEAR = 8, DECIDE_SPEC = 12, DECIDE_SURFACE = 16,
       DECIDE_ALL = 0x11111 };
static inline unsigned decisions(const material *m)
{
    bool kd_black = rgb_is_black(m->color[MAT_KD]), ks_black = rgb_is_black(m->color[MAT_KS]);
    /* local_shading_at: a surface with no diffuse or specular term reflects no light directly */
    bool lights = !(kd_black && ks_black && m->color_map[MAT_KD] < 0 && m->color_map[MAT_KS] < 0);
    return (unsigned)material_is_transmissive(m) << DECIDE_TRANSM | (unsigned)lights << DECIDE_LIGHTS |
           (unsigned)kd_black << DECIDE_CLEAR | (unsigned)!ks_black << DECIDE_SPEC |
           (unsigned)(m->transmission == TRANSMIT_SURFACE) << DECIDE_SURFACE;
}

/* decisions() of four materials (lane j's in bit j of each nibble): the colours' black tests as lanes */
LANE unsigned decisions4(const material *const m[SHADE_LANES])
{
    unsigned kd_black = bits_of(black(colors4(m, MAT_KD))), ks_black = bits_of(black(colors4(m, MAT_KS))),
             kt_black = bits_of(black(colors4(m, MAT_KT)));
    unsigned no_maps = 0, kt_map = 0, surface = 0;
    for (int j = 0; j < SHADE_LANES; j++) {
        /* (both maps < 0: the and of two ints is negative) */
        no_maps |= (unsigned)((m[j]->color_map[MAT_KD] & m[j]->color_map[MAT_KS]) < 0) << j;
        kt_map |= (unsigned)(m[j]->color_map[MAT_KT] >= 0) << j;
        surface |= (unsigned)(m[j]->transmission == TRANSMIT_SURFACE) << j;
    }
    return ((~kt_black | kt_map) & 0xf) << DECIDE_TRANSM | (~(kd_black & ks_black & no_maps) & 0xf) << DECIDE_LIGHTS |
           kd_black << DECIDE_CLEAR | (~ks_black & 0xf) << DECIDE_SPEC | surface << DECIDE_SURFACE;
}

/* wave_shade's split and children for the lanes in scat (scatter_rays_at
 * with constant Fresnel: interface_scatter without whitted_split's call,
 * TIR's kt joining kr). */
__attribute__((target("avx2"), always_inline)) static inline void shade_split(const whitted *w, const material *const *m,
                                                                 bool same, const lane_hits *in, bool rows, const int *lane,
                                                                 const surface_interaction *const *si, unsigned scat,
                                                                 unsigned transm, unsigned surface, v4 dir, v4 ng,
                                                                 v4 N, d4 front, d4 enter, wave_shading *out,
                                                                 wave_rays *child[2])
{
    const d4 zero = _mm256_setzero_pd(), transm_m = mask_of(transm);
    d4 reflects = enter;
    v4 wr = v4sel(reflects, MC(MAT_KR), (v4){zero, zero, zero});
    v4 wt = {zero, zero, zero}, refracted = {zero, zero, zero};
    d4 tir = zero;
    unsigned refr = scat & transm;
    if (refr) {
        d4 surf = mask_of(surface), one = splat(1);
        v4 kt = MC(MAT_KT);
        kt = v4sel(surf, kt, (v4){one, one, one});
        d4 eta_out = MS(index_outside), eta_in = MS(scalar[MAT_INDEX]);
        d4 eta_i = sel(enter, eta_out, eta_in), eta_t = sel(enter, eta_in, eta_out);
        /* refract_dir(dir, N, eta_i, eta_t) */
        d4 cos_i = neg(dot(dir, N));
        d4 turn = lt(cos_i, zero);
        v4 n = v4sel(turn, v4neg(N), N);
        cos_i = sel(turn, neg(cos_i), cos_i);
        cos_i = sel(gt(cos_i, one), one, cos_i);
        d4 eta = _mm256_div_pd(eta_i, eta_t);
        d4 sin2_t = mul(mul(eta, eta), _mm256_sub_pd(one, mul(cos_i, cos_i)));
        tir = _mm256_and_pd(transm_m, gt(sin2_t, one));
        d4 cos_t = _mm256_sqrt_pd(_mm256_sub_pd(one, sin2_t));
        v4 t = madd(v4scale(dir, eta), n, _mm256_sub_pd(mul(eta, cos_i), cos_t));
        d4 tl = _mm256_sqrt_pd(dot(t, t));
        refracted = v4sel(gt(tl, zero), v4scale(t, _mm256_div_pd(one, tl)), t);
        wt = v4sel(transm_m, kt, wt);
        wr = v4sel(tir, v4add(wr, wt), wr);
        wt = v4sel(tir, (v4){zero, zero, zero}, wt);
    }
    /* worth_tracing is false where the Fresnel weight is black (rgb_max 0): only the others ask it */
    unsigned ask[2] = {scat & ~bits_of(black(wr)), refr & ~bits_of(tir)};
    if (!(ask[0] | ask[1]))
        return;
    v4 weight = rows ? ROW(in->weight, lane[0]) : GL(in->weight, lane);
    d4 min_weight = splat(w->min_weight);
    unsigned has[2] = {ask[0] ? ask[0] & bits_of(worth(weight, wr, min_weight)) : 0,
                       ask[1] ? ask[1] & bits_of(worth(weight, wt, min_weight)) : 0};
    if (!(has[0] | has[1]))
        return;
    /* the frame (offset_frame_make(p, p_err, ng), step for step), its push turned to the side */
    v4 p, pe;
    if (rows && in->hits)
        p = ROW(in->hits->p, lane[0]), pe = ROW(in->hits->p_err, lane[0]);
    else
        p = GV(si, hit.p), pe = GV(si, hit.p_err);
    v4 off = frame_offset4(pe, ng);
    v4 os = v4sel(front, off, v4neg(off)), Ng = v4sel(front, ng, v4neg(ng));
    /* each child by its own call (no arrays of the two: their vectors stay in registers) */
    if (has[0])
        send_child(in, rows, child[0], out->w[0], has[0], p, os, Ng, reflect4(dir, N), wr, weight);
    if (has[1])
        send_child(in, rows, child[1], out->w[1], has[1], p, os, Ng, refracted, wt, weight);
}

/* whitted_shade_lanes, rows: in->consecutive (a constant in each copy below, so that the rows' copy takes
 * its lanes, hits and shadows ahead as lane 0's plus constants and tests no lane layout) */
__attribute__((target("avx2"), always_inline)) static inline void shade_lanes(const whitted *w, const lane_hits *in,
                                                                             const bool rows, wave_shading *out,
                                                                             wave_rays *child[2])
{
    const scene *s = w->s;
    /* a short call's lanes n .. 3 copies of lane 0, so every lane reads its own entries */
    int lane[SHADE_LANES];
    const surface_interaction *si[SHADE_LANES];
    const material *m[SHADE_LANES];
    unsigned open = 0;
    for (int j = 0; j < SHADE_LANES; j++) {
        if (rows) /* (the lanes and their hits one apart, no index to load and scale) */
            lane[j] = in->lane[0] + j, si[j] = &in->si[in->lane[0]] + j;
        else
            lane[j] = in->lane[j < in->n ? j : 0], si[j] = &in->si[lane[j]];
        m[j] = si[j]->mat;
        open |= (unsigned)si[j]->hit.open << j;
    }
    const unsigned valid = (1u << in->n) - 1;
    const unsigned scat = in->depth < w->max_depth ? valid : 0;
    open &= valid;
    const bool same = m[0] == m[1] && m[1] == m[2] && m[2] == m[3];
    /* the material's decisions, once where the lanes share it: a nibble each, lane j's bit j of it (one
     * code times the lanes' bits, or the four materials' in lanes), so no accumulator lives in memory */
    const unsigned d = same ? decisions(m[0]) * valid : decisions4(m) & valid * DECIDE_ALL;
    const unsigned transm = d >> DECIDE_TRANSM & 0xf, lights_on = d >> DECIDE_LIGHTS & 0xf,
                   clear = d >> DECIDE_CLEAR & 0xf, spec_on = d >> DECIDE_SPEC & 0xf,
                   surface = d >> DECIDE_SURFACE & 0xf;
    const d4 zero = _mm256_setzero_pd();
    const d4 transm_m = mask_of(transm);

    /* the side (course_side_at without a course shading normal: lit, no TIR staying inside) */
    v4 dir, ns, ng;
    if (rows) {
        dir = ROW(in->rays->d, lane[0]);
        if (in->hits)
            ng = ROW(in->hits->ng, lane[0]), ns = ng;
        else
            ns = GV(si, hit.ns), ng = GV(si, hit.ng);
    } else {
        dir = GL(in->rays->d, lane), ns = GV(si, hit.ns), ng = GV(si, hit.ng);
    }
    d4 front = lt(dot(dir, ns), zero);
    d4 enter = _mm256_or_pd(front, mask_of(open));
    v4 N = v4sel(front, ns, v4neg(ns));
    out->enter |= lanes_of(in, rows, bits_of(enter) & valid);
    if (scat)
        shade_split(w, m, same, in, rows, lane, si, scat, transm, surface, dir, ng, N, front, enter, out, child);

    /* local shading: emission and ambient, then each light */
    v4 L = v4add(MC(MAT_KE), v4mul(MC(MAT_KA), rgb4(s->ambient)));
    if (lights_on) {
        v4 kd = MC(MAT_KD), ks = MC(MAT_KS);
        d4 shin = MS(scalar[MAT_SHININESS]);
        /* phong_lobe_zero's tests of the exponent: the lobe unused (no specular colour, 0 <= n <= 1e6),
         * and n > 0 (then 0 behind the lobe) */
        const unsigned lobe_unused = ~spec_on & bits_of(_mm256_and_pd(_mm256_cmp_pd(shin, zero, _CMP_GE_OQ),
                                                                      _mm256_cmp_pd(shin, splat(1e6), _CMP_LE_OQ)));
        const unsigned lobe_positive = bits_of(gt(shin, zero));
        /* the exponents int_pow serves (int_pow_serves: 0 <= n <= INT_POW_MAX, whole), 0 in the others */
        const d4 whole = _mm256_and_pd(_mm256_and_pd(_mm256_cmp_pd(shin, zero, _CMP_GE_OQ),
                                                     _mm256_cmp_pd(shin, splat(INT_POW_MAX), _CMP_LE_OQ)),
                                       _mm256_cmp_pd(_mm256_round_pd(shin, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC),
                                                     shin, _CMP_EQ_OQ));
        const __m256i shin_int =
            _mm256_cvtepi32_epi64(_mm256_cvttpd_epi32(_mm256_and_pd(whole, shin)));
        const unsigned whole_bits = bits_of(whole);
        for (size_t i = 0; i < s->n_lights; i++) {
            const light *li = &s->lights[i];
            _Alignas(32) double ld[3][SHADE_LANES], fd[SHADE_LANES], ans[3][SHADE_LANES];
            const shadow_ahead *a[SHADE_LANES];
            unsigned inc = 0, traced = 0, ahead = 0;
            for (int j = 0; j < SHADE_LANES; j++) {
                a[j] = shadow_ahead_for(&in->ahead[lane[j]], si[j], i);
                if (a[j] && a[j]->traced)
                    ahead |= 1u << j;
            }
            if (ahead == 0xf) {
                /* every lane's ray traced ahead (the common case): its answers as they are */
                for (int j = 0; j < SHADE_LANES; j++)
                    inc |= (unsigned)a[j]->incident << j;
                traced = 0xf;
            }
            for (int j = 0; ahead != 0xf && j < SHADE_LANES; j++) {
                vec3 to = v3(0, 0, 0);
                double f = 0;
                bool ok;
                if (a[j]) {
                    ok = shadow_ahead_incident(a[j], &to, &f);
                    if (a[j]->traced) {
                        traced |= 1u << j;
                        ans[0][j] = a[j]->answer.r, ans[1][j] = a[j]->answer.g, ans[2][j] = a[j]->answer.b;
                    }
                } else {
                    ok = light_incident(li, si[j]->hit.p, &to, &f);
                }
                if (ok)
                    inc |= 1u << j;
                ld[0][j] = to.x, ld[1][j] = to.y, ld[2][j] = to.z, fd[j] = f;
            }
            unsigned act = lights_on & inc;
            if (!act)
                continue;
            v4 Ld;
            d4 f_dist;
            if (ahead == 0xf)
                incident4(a, &Ld, &f_dist);
            else
                Ld = (v4){_mm256_load_pd(ld[0]), _mm256_load_pd(ld[1]), _mm256_load_pd(ld[2])}, f_dist = _mm256_load_pd(fd);
            d4 ndl = dot(N, Ld);
            /* transmissive: |N.L|; else a light behind (ndl <= 0) adds nothing */
            act &= transm | bits_of(_mm256_cmp_pd(ndl, zero, _CMP_NLE_UQ));
            ndl = sel(transm_m, dabs(ndl), ndl);
            if (!act)
                continue;
            /* shadow rays not traced ahead: as local_shading_at traces them */
            unsigned need = act & ~traced;
            if (need) {
                _Alignas(32) double nl[3][SHADE_LANES], lv[3][SHADE_LANES], nd[SHADE_LANES];
                store4(nl, N), store4(lv, L), _mm256_store_pd(nd, ndl);
                for (unsigned q = need; q; q &= q - 1) {
                    int j = __builtin_ctz(q);
                    vec3 Ldir = lane3(ld, j);
                    if ((clear >> j & 1) && lights_nothing(m[j], lane3(nl, j), Ldir, v3_neg(in->r[lane[j]].dir), nd[j],
                                                           rgb_make(lv[0][j], lv[1][j], lv[2][j]), li->color, fd[j])) {
                        act &= ~(1u << j);
                        continue;
                    }
                    const surface_hit *h = &si[j]->hit;
                    offset_frame of = offset_frame_make(h->p, h->p_err, h->ng);
                    ray sr;
                    double t_max;
                    rgb S = shadow_towards(w, a[j], h, &of, li, Ldir, &sr, &t_max, false);
                    ans[0][j] = S.r, ans[1][j] = S.g, ans[2][j] = S.b;
                }
            }
            v4 S;
            if (ahead == 0xf) {
                S = answer4(a);
            } else {
                for (int j = 0; j < SHADE_LANES; j++)
                    if (!(act >> j & 1))
                        ans[0][j] = ans[1][j] = ans[2][j] = 0;
                S = (v4){_mm256_load_pd(ans[0]), _mm256_load_pd(ans[1]), _mm256_load_pd(ans[2])};
            }
            act &= ~bits_of(black(S));
            if (!act)
                continue;
            /* the Phong lobe: 0 where phong_lobe_zero, else pow_whole per lane */
            v4 R = reflect4(v4neg(Ld), N);
            /* R.V with V = -dir, as -(R.dir): negating a product or a sum is exact, so the two differ at
             * most in a zero's sign, which neither test below nor the base (0 there) sees */
            d4 rvn = dot(R, dir);
            unsigned lobes = act & ~(lobe_unused | (lobe_positive & bits_of(_mm256_cmp_pd(rvn, zero, _CMP_NLT_UQ))));
            d4 sp = zero;
            if (lobes) {
                d4 base = sel(lt(rvn, zero), neg(rvn), zero);
                if (lobes & whole_bits) {
                    /* one exponent where the lanes share the material: the loop's control scalar */
                    d4 pw = same ? int_pow4_one(base, (unsigned)m[0]->scalar[MAT_SHININESS]) : int_pow4(base, shin_int);
                    sp = _mm256_and_pd(mask_of(lobes & whole_bits), pw);
                }
                if (lobes & ~whole_bits) {
                    _Alignas(32) double spec[SHADE_LANES], bs[SHADE_LANES], ns4[SHADE_LANES];
                    _mm256_store_pd(spec, sp), _mm256_store_pd(bs, base), _mm256_store_pd(ns4, shin);
                    for (unsigned q = lobes & ~whole_bits; q; q &= q - 1) {
                        int j = __builtin_ctz(q);
                        spec[j] = pow(bs[j], ns4[j]);
                    }
                    sp = _mm256_load_pd(spec);
                }
            }
            v4 term = v4add(v4scale(kd, ndl), v4scale(ks, sp));
            v4 add_L = v4scale(v4mul(v4mul(S, rgb4(li->color)), term), f_dist);
            L = v4sel(mask_of(act), v4add(L, add_L), L);
        }
    }
    put4(out->L, in, rows, L);
}

__attribute__((target("avx2"))) void whitted_shade_lanes(const whitted *w, const lane_hits *in, wave_shading *out,
                                                        wave_rays *child[2])
{
    if (in->consecutive)
        shade_lanes(w, in, true, out, child);
    else
        shade_lanes(w, in, false, out, child);
}

#else

bool whitted_lanes_serve_scene(const scene *s)
{
    (void)s;
    return false;
}

void whitted_shade_lanes(const whitted *w, const lane_hits *in, wave_shading *out, wave_rays *child[2])
{
    (void)w, (void)in, (void)out, (void)child;
}

#endif

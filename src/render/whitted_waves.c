/* whitted_waves.c - Whitted's recursion over a packet of eye hits
 * (whitted.h: whitted_radiance_packet): with the eye hits' first shadow rays
 * traced ahead as packets (whitted_shadows.c), the mirror and refracted rays
 * traced generation by generation as waves through scene_trace_packet, each
 * hit shaded by the recursion's own code (whitted_shading.h) and summed in
 * its order of operations, so the pixels keep their bits. */
#include "whitted.h"

#include <stdatomic.h>
#include <string.h>

#include "../scene/mesh.h"
#include "scene_packet_lanes.h"
#include "whitted_lanes.h"

static atomic_int packet_recursion_off;

void whitted_packet_recursion(int on) { atomic_store(&packet_recursion_off, !on); }

static atomic_int counting;
static atomic_long counted_waves, counted_arrays, counted_gapped, counted_rows, counted_gathers, counted_scalar,
    counted_ahead;

void whitted_wave_counting(int on)
{
    atomic_store(&counted_waves, 0), atomic_store(&counted_arrays, 0), atomic_store(&counted_gapped, 0);
    atomic_store(&counted_rows, 0), atomic_store(&counted_gathers, 0), atomic_store(&counted_scalar, 0);
    atomic_store(&counted_ahead, 0), atomic_store(&counting, on);
}

whitted_wave_counts whitted_wave_counted(void)
{
    whitted_wave_counts n = {atomic_load(&counted_waves), atomic_load(&counted_arrays),
                             atomic_load(&counted_gapped), atomic_load(&counted_rows),
                             atomic_load(&counted_gathers), atomic_load(&counted_scalar),
                             atomic_load(&counted_ahead)};
    return n;
}

bool whitted_packet_serves(const whitted *w)
{
    return !atomic_load_explicit(&packet_recursion_off, memory_order_relaxed) && !w->tree && !w->caustics &&
           !w->s->n_media && !w->stats;
}

/* The packet's recursion generation by generation: a wave is the rays of
 * one generation (of any lanes) and one kind, traced as one packet, each
 * ray in its eye lane's lane (whitted_lanes.h: wave_rays); each hit is
 * shaded as trace_at shades it, its mirror rays make one wave and its
 * refracted rays another, whose radiance comes back before the hits' own
 * is summed, in trace_at's order of operations: the same bits.
 * The secondary hits' shadow rays towards the eye hits' light go ahead as
 * packets too for waves of WAVE_AHEAD_MIN rays or more (a packet of two
 * costs less than two shadow rays traced by shading, one alone more), where
 * that pays (whitted_secondary_shadows_pay). The hits the shading lanes serve
 * (whitted_lanes.h) are shaded four at a time, a last group of fewer than
 * LANES_MIN by the scalar code (docs/performance.md, "shading in lanes
 * (session 9)"; since the lanes' two copies and cheaper set-up, a pair
 * costs less in the lanes than twice the scalar code, a hit alone more). */
enum { WAVE_MAX = SCENE_PACKET_SIZE };
#ifndef LANES_MIN
#define LANES_MIN 2
#endif
#ifndef WAVE_AHEAD_MIN
#define WAVE_AHEAD_MIN 2
#endif

typedef struct {
    const whitted *w; /* per lane */
    const packet_scene *pk;
    int shadow_light; /* the light the hits' shadows go ahead to (-1: none; -2: not looked for yet) */
    bool lanes;       /* the hits the lanes serve are shaded four at a time (whitted_lanes.h) */
    bool every_object; /* the lanes serve every object's hits (whitted_lanes_serve_objects): no hit asked */
    unsigned active;  /* the eye lanes */
} wave_ctx;

/* The light the eye hits' shadows went ahead to, if the waves' shadows go
 * ahead to it too (whitted_secondary_shadows_pay); else -1. Looked for by
 * the first wave that could send its shadows ahead (most packets have none). */
static int wave_shadow_light(const wave_ctx *c)
{
    for (unsigned m = c->active; m; m &= m - 1) {
        const shadow_ahead *a = c->w[__builtin_ctz(m)].shadows_ahead;
        if (a && a->si)
            return whitted_secondary_shadows_pay(c->w->s, c->pk, (int)a->light) ? (int)a->light : -1;
    }
    return -1;
}

/* What a wave keeps of its hits beyond the lanes' wave_shading, for the
 * few the scalar code shades. */
typedef struct {
    unsigned direct;     /* bit k: the children's sum was computed by the recursion, in sum[k] */
    unsigned tir_inside; /* bit k: scatter_rays.tir_inside */
    rgb sum[WAVE_MAX];
} wave_scalar;

/* Whether a path in medium `medium` is dimmed (transmittance below 1):
 * elsewhere trace_at's product with 1 changes no bit, so it is left out. */
static inline bool wave_absorbs(const whitted *w, int medium)
{
    return medium >= 0 && w->s->materials[w->s->objects[medium].material].transmission == TRANSMIT_DISTANCE;
}

bool whitted_dims_by_distance(const scene *s)
{
    for (size_t i = 0; i < s->n_objects; i++) {
        const object *o = &s->objects[i];
        const material *m = &s->materials[o->material];
        if (m->transmission == TRANSMIT_DISTANCE &&
            (material_is_transmissive(m) || (o->kind == OBJ_MESH && s->meshes[o->mesh]->vertex_material)))
            return true;
    }
    return false;
}

/* The path state of a wave's ray k, for the scalar code. */
static inline path_state wave_state(const double weight[3][WAVE_MAX], const int *medium, int k, int depth,
                                    ray_kind kind)
{
    path_state ps = {depth, rgb_make(weight[0][k], weight[1][k], weight[2][k]), medium[k], 0, kind};
    return ps;
}

/* ray k's child c of state next and ray cr, into lane k of wave q */
static void wave_put(wave_rays *q, int k, const ray *cr, const path_state *next)
{
    q->has |= 1u << k;
    q->pr.o[0][k] = cr->org.x, q->pr.o[1][k] = cr->org.y, q->pr.o[2][k] = cr->org.z;
    q->pr.d[0][k] = cr->dir.x, q->pr.d[1][k] = cr->dir.y, q->pr.d[2][k] = cr->dir.z;
    q->weight[0][k] = next->weight.r, q->weight[1][k] = next->weight.g, q->weight[2][k] = next->weight.b;
    q->medium[k] = next->medium;
}

/* trace_at's plain path for ray k at surface si up to its children, which
 * go to lane k of child[0] (mirror) and child[1] (refracted). */
static void wave_shade(const whitted *w, const ray *r, const path_state *ps, int k, const surface_interaction *si,
                       const shadow_ahead *aheads, wave_shading *out, wave_scalar *sc_out, wave_rays *child[2])
{
    surface_side side;
    arrival_at(w->s, si, r->dir, &side);
    offset_frame own;
    const offset_frame *of = hit_frame(si, &own);
    rgb L = local_shading_at(w, aheads, si, &side, of, v3_neg(r->dir), 0, true);
    out->L[0][k] = L.r, out->L[1][k] = L.g, out->L[2][k] = L.b;
    if (ps->depth >= w->max_depth)
        return;
    const material *m = si->mat;
    if (m->disp.kind != DISPERSION_NONE && material_is_transmissive(m)) {
        sc_out->direct |= 1u << k;
        sc_out->sum[k] = whitted_scatter_spectral(w, r, si, &side, of, ps, L);
        return;
    }
    scatter_rays sc;
    ray cr[2];
    path_state next[2];
    for (int c = 0; c < 2; c++)
        sc.r[c] = &cr[c], sc.next[c] = &next[c];
    scatter_rays_at(w, r, si, m, &side, of, ps, true, &sc);
    sc_out->tir_inside |= (unsigned)sc.tir_inside << k;
    for (int c = 0; c < 2; c++)
        if (sc.has[c]) {
            wave_put(child[c], k, &cr[c], &next[c]);
            out->w[c][0][k] = sc.w[c].r, out->w[c][1][k] = sc.w[c].g, out->w[c][2][k] = sc.w[c].b;
        }
}

/* A wave's lanes without a ray made lane f's (the kernels want finite rays
 * there), every tmax infinite: what packet_rays_complete does for a wave
 * in lanes 0 .. n-1. */
static void wave_complete(wave_rays *q)
{
    packet_rays *pr = &q->pr;
    int f = __builtin_ctz(q->has);
    for (int i = 0; i < WAVE_MAX; i++)
        pr->tmax[i] = INFINITY;
    for (unsigned m = ~q->has & ((1u << WAVE_MAX) - 1); m; m &= m - 1) {
        int i = __builtin_ctz(m);
        for (int c = 0; c < 3; c++)
            pr->o[c][i] = pr->o[c][f], pr->d[c][i] = pr->d[c][f];
    }
}

/* Whether m has n bits or more (popcount is a libgcc call without -mpopcnt). */
static inline bool at_least(unsigned m, int n)
{
    for (int i = 1; i < n; i++)
        m &= m - 1;
    return m != 0;
}

#if defined(__x86_64__) && defined(__GNUC__)
#define WAVE_SUM_AVX2 1
#include <immintrin.h>

/* Lanes of all ones where bit g + j of bits is set (j = 0 .. 3). */
__attribute__((target("avx2"), always_inline)) static inline __m256d bit_lanes(__m256i bits, __m256i bit)
{
    return _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(bits, bit), bit));
}

/* wave_run's ordered sum for the hits found (none with sc.direct), four
 * lanes at a time: per lane the scalar loop's operations in its order
 * (S = 0 + w0 c0 where a mirror ray went, + L where it was a total
 * internal reflection that met a surface, + w1 c1 where a refracted ray
 * went; L + S where the hits scattered), the branches as masks, so the
 * same bits; into out's lanes of found alone (the escapes are there). The
 * lanes without a child hold no value of it: masked out, never stored. */
__attribute__((target("avx2"))) static void wave_sum_avx2(const wave_shading *sh, const double cL[2][3][WAVE_MAX],
                                                          unsigned found, unsigned mirror, unsigned tir,
                                                          unsigned refr, bool scattered, double out[3][WAVE_MAX])
{
    const __m256i fb = _mm256_set1_epi64x(found), mb = _mm256_set1_epi64x(mirror), tb = _mm256_set1_epi64x(tir),
                  rb = _mm256_set1_epi64x(refr);
    const __m256d zero = _mm256_setzero_pd();
    for (int g = 0; g < WAVE_MAX; g += 4) {
        if (!(found >> g & 15))
            continue;
        const __m256i bit = _mm256_sllv_epi64(_mm256_setr_epi64x(1, 2, 4, 8), _mm256_set1_epi64x(g));
        const __m256i store = _mm256_castpd_si256(bit_lanes(fb, bit));
        const __m256d m_mirror = bit_lanes(mb, bit), m_tir = bit_lanes(tb, bit), m_refr = bit_lanes(rb, bit);
        for (int ch = 0; ch < 3; ch++) {
            __m256d L = _mm256_load_pd(sh->L[ch] + g);
            if (scattered) {
                __m256d S = zero;
                if (mirror) {
                    S = _mm256_and_pd(m_mirror, _mm256_add_pd(zero, _mm256_mul_pd(_mm256_load_pd(sh->w[0][ch] + g),
                                                                                   _mm256_load_pd(cL[0][ch] + g))));
                    S = _mm256_blendv_pd(S, _mm256_add_pd(S, L), m_tir);
                }
                if (refr)
                    S = _mm256_blendv_pd(S,
                                         _mm256_add_pd(S, _mm256_mul_pd(_mm256_load_pd(sh->w[1][ch] + g),
                                                                        _mm256_load_pd(cL[1][ch] + g))),
                                         m_refr);
                L = _mm256_add_pd(L, S);
            }
            _mm256_maskstore_pd(out[ch] + g, store, L);
        }
    }
}

/* (r, g, b) into out's lanes of m. */
__attribute__((target("avx2"))) static void wave_fill_avx2(unsigned m, double r, double g, double b,
                                                           double out[3][WAVE_MAX])
{
    const __m256i mb = _mm256_set1_epi64x(m);
    for (int i = 0; i < WAVE_MAX; i += 4) {
        if (!(m >> i & 15))
            continue;
        const __m256i bit = _mm256_sllv_epi64(_mm256_setr_epi64x(1, 2, 4, 8), _mm256_set1_epi64x(i));
        const __m256i store = _mm256_castpd_si256(bit_lanes(mb, bit));
        _mm256_maskstore_pd(out[0] + i, store, _mm256_set1_pd(r));
        _mm256_maskstore_pd(out[1] + i, store, _mm256_set1_pd(g));
        _mm256_maskstore_pd(out[2] + i, store, _mm256_set1_pd(b));
    }
}

/* The eye's radiance from lanes into records: in[.][k] into out[k] for k
 * in 0 .. n-1, four whole records of a group as three stores. */
__attribute__((target("avx2"))) static void wave_records_avx2(const double in[3][WAVE_MAX], int n, rgb *out)
{
    _Static_assert(sizeof(rgb) == 3 * sizeof(double), "rgb is three doubles");
    int g = 0;
    for (; g + 4 <= n; g += 4) {
        /* (r0 r3 r2 r1), (g1 g0 g3 g2), (b2 b1 b0 b3): each record's lane in place */
        __m256d r = _mm256_permute4x64_pd(_mm256_load_pd(in[0] + g), 0x6c);
        __m256d gr = _mm256_permute_pd(_mm256_load_pd(in[1] + g), 0x5);
        __m256d b = _mm256_permute4x64_pd(_mm256_load_pd(in[2] + g), 0xc6);
        double *o = &out[g].r;
        _mm256_storeu_pd(o, _mm256_blend_pd(_mm256_blend_pd(r, gr, 0x2), b, 0x4));     /* r0 g0 b0 r1 */
        _mm256_storeu_pd(o + 4, _mm256_blend_pd(_mm256_blend_pd(gr, b, 0x2), r, 0x4)); /* g1 b1 r2 g2 */
        _mm256_storeu_pd(o + 8, _mm256_blend_pd(_mm256_blend_pd(b, r, 0x2), gr, 0x4)); /* b2 r3 g3 b3 */
    }
    for (; g < n; g++)
        out[g] = rgb_make(in[0][g], in[1][g], in[2][g]);
}
#endif

/* A wave's rays as wave_run reads them (wave_rays' fields, or the eye
 * packet's). */
typedef struct {
    unsigned has;
    const packet_rays *rays;
    const double (*weight)[WAVE_MAX];
    const int *medium;
    bool in_air; /* every medium -1 */
    int depth;
    ray_kind kind;
} wave_in;

/* The eye packet's shadows ahead where it has none: every si NULL. */
static const shadow_ahead no_ahead[WAVE_MAX];

/* Radiance out[.][k] along each ray k of the wave q (bit k of q->has);
 * returns the rays that met a surface (bit k). The eye packet's call: the
 * rays r and their surfaces given (bit k of given_found; also as arrays,
 * hits, unless NULL), with w[k].shadows_ahead, the radiance into eye_out[k]
 * instead. A wave's: the rays in lanes alone (r, given, hits and eye_out
 * NULL). */
static unsigned wave_run(wave_ctx *c, const wave_in *q, const ray *r, const surface_interaction *given,
                         unsigned given_found, const packet_finish *hits, double out[3][WAVE_MAX], rgb *eye_out)
{
    const whitted *w0 = &c->w[0]; /* (every lane's scene and settings are the same) */
    const packet_rays *rays = q->rays;
    const int depth = q->depth;
    const ray_kind kind = q->kind;
    surface_interaction own[WAVE_MAX];
    const surface_interaction *si = given ? given : own;
    unsigned found = given_found & q->has;
    ray records[WAVE_MAX];
    packet_finish own_hits;
    shadow_ahead ahead[WAVE_MAX];
    const shadow_ahead *aheads = ahead; /* aheads[k]: ray k's shadows ahead (its si NULL: none) */
    if (!given) {
        /* the records the shadows ahead and the scalar shading read */
        packet_rays_records(rays, (int)(sizeof(unsigned) * 8) - __builtin_clz(q->has), records);
        r = records;
        bool arrays;
        found = scene_trace_packet_hits(c->pk, w0->s, r, rays, q->has, kind, w0->course_ties, own, &own_hits,
                                        &arrays);
        hits = arrays ? &own_hits : NULL;
        const bool count = atomic_load_explicit(&counting, memory_order_relaxed);
        if (count)
            atomic_fetch_add(&counted_waves, 1), atomic_fetch_add(&counted_arrays, arrays),
                atomic_fetch_add(&counted_gapped, (q->has & (q->has + 1)) != 0);
        /* a wave's hits take &ahead[k] whether or not their shadows went ahead (si NULL: none) */
        for (int k = 0; k < WAVE_MAX; k++)
            ahead[k].si = NULL;
        if (c->shadow_light != -1 && at_least(q->has, WAVE_AHEAD_MIN)) {
            if (c->shadow_light == -2)
                c->shadow_light = wave_shadow_light(c);
            if (c->shadow_light >= 0) {
                whitted_shadows_ahead(w0->s, c->pk, c->shadow_light, r, rays, own, hits, found, ahead);
                if (count)
                    atomic_fetch_add(&counted_ahead, 1);
            }
        }
    } else {
        /* the eye's: one array, w[k].shadows_ahead = w[0].shadows_ahead + k (whitted_radiance_packet) */
        aheads = c->w[0].shadows_ahead ? c->w[0].shadows_ahead : no_ahead;
    }
    wave_shading sh;
    sh.enter = 0;
    wave_scalar sc; /* (sum[k] written where direct has bit k) */
    sc.direct = sc.tir_inside = 0;
    wave_rays mirror, refr;
    wave_rays *child[2] = {&mirror, &refr};
    mirror.has = refr.has = 0;
    /* the hits the lanes serve, four at a time */
    unsigned served = 0;
    if (c->lanes) {
        lane_hits in;
        in.n = 0, in.depth = depth, in.r = r, in.si = si, in.ahead = aheads, in.weight = q->weight;
        in.rays = rays, in.hits = hits;
        bool count = !given && atomic_load_explicit(&counting, memory_order_relaxed);
        uint32_t object = UINT32_MAX; /* the last hit's object, and whether the lanes serve it (every bit) */
        unsigned object_served = 0;
        /* lane by lane from the first found one, by a pointer and a moving bit
         * (no index arithmetic on the large records) */
        const int first = found ? __builtin_ctz(found) : 0;
        const surface_interaction *sp = si + first;
        if (c->every_object)
            served = found;
        for (unsigned m = c->every_object ? 0 : found >> first, bit = 1u << first; m; m >>= 1, bit <<= 1, sp++) {
            if (!(m & 1))
                continue;
            if (sp->hit.object != object)
                object = sp->hit.object, object_served = whitted_lanes_serve_hit(w0->s, sp) ? ~0u : 0;
            served |= object_served & bit;
        }
        _Static_assert(SHADE_LANES == 4, "a group of four consecutive lanes is four bits of served");
        for (unsigned m = served; m;) {
            const int f = __builtin_ctz(m);
            in.consecutive = (m >> f & 15) == 15;
            if (in.consecutive) { /* the next four lanes in a row: taken as one run of bits */
                in.n = SHADE_LANES;
                for (int j = 0; j < SHADE_LANES; j++)
                    in.lane[j] = f + j;
                m &= ~(15u << f);
            } else {
                for (in.n = 0; m && in.n < SHADE_LANES; m &= m - 1)
                    in.lane[in.n++] = __builtin_ctz(m);
            }
            if (in.n < LANES_MIN) { /* a hit alone: the scalar code is cheaper */
                for (int j = 0; j < in.n; j++)
                    served &= ~(1u << in.lane[j]);
                break;
            }
            if (count && !in.consecutive)
                atomic_fetch_add(&counted_gathers, 1);
            else if (count && hits)
                atomic_fetch_add(&counted_rows, 1);
            whitted_shade_lanes(w0, &in, &sh, child);
        }
        if (count)
            atomic_fetch_add(&counted_scalar, __builtin_popcount(found & ~served));
    }
    /* the refracted children's media (the mirror rays stay in the parent's) */
    memcpy(mirror.medium, q->medium, sizeof mirror.medium);
    const unsigned lanes_refr = refr.has;
    bool refr_in_air = true;
    for (unsigned m = lanes_refr; m; m &= m - 1) {
        int k = __builtin_ctz(m);
        refr.medium[k] = sh.enter >> k & 1 ? si[k].medium_inside : si[k].medium_outside;
        refr_in_air &= refr.medium[k] < 0;
    }
    for (unsigned m = found & ~served; m; m &= m - 1) {
        int k = __builtin_ctz(m);
        path_state ps = wave_state(q->weight, q->medium, k, depth, kind);
        wave_shade(&c->w[k], &r[k], &ps, k, &si[k], &aheads[k], &sh, &sc, child);
    }
#ifdef WAVE_SUM_AVX2
    /* the sum in lanes (wave_sum_avx2), but where the recursion summed a
     * dispersive hit's children; the eye's radiance then through lanes too */
    const bool sum_lanes = c->pk->avx2 && !sc.direct;
#else
    const bool sum_lanes = false;
#endif
    _Alignas(32) double eye_lanes[3][WAVE_MAX];
    rgb *const records_out = sum_lanes ? NULL : eye_out; /* the escapes' and the scalar sum's records */
    if (eye_out && sum_lanes)
        out = eye_lanes;
    /* the escapes: in air, where only the background shows, every ray's is the first one's */
    rgb e = rgb_gray(0);
    bool e_known = false;
    for (unsigned m = ~found & q->has; m; m &= m - 1) {
        int k = __builtin_ctz(m);
        if (!e_known) {
            path_state ps = wave_state(q->weight, q->medium, k, depth, kind);
            e = escape(&c->w[k], &r[k], &ps), e_known = q->in_air && w0->background_only;
#ifdef WAVE_SUM_AVX2
            if (e_known && sum_lanes) { /* this one and the rest: e, as lanes */
                wave_fill_avx2(m, e.r, e.g, e.b, out);
                break;
            }
#endif
        }
        if (records_out)
            records_out[k] = e;
        else
            out[0][k] = e.r, out[1][k] = e.g, out[2][k] = e.b;
    }
    for (unsigned m = refr.has & ~lanes_refr; m; m &= m - 1) /* (the scalar code's, set by wave_put) */
        refr_in_air &= refr.medium[__builtin_ctz(m)] < 0;
    /* the next waves: the mirror rays, then the refracted rays */
    _Alignas(32) double cL[2][3][WAVE_MAX];
    unsigned mirror_found = 0;
    for (int ch = 0; ch < 2; ch++) {
        wave_rays *next = child[ch];
        if (!next->has)
            continue;
        wave_complete(next);
        wave_in nq = {next->has, &next->pr,  next->weight, next->medium, ch ? refr_in_air : q->in_air,
                      depth + 1, ch ? RAY_REFRACTED : RAY_MIRROR};
        unsigned f = wave_run(c, &nq, NULL, NULL, 0, NULL, cL[ch], NULL);
        if (!ch)
            mirror_found = f;
    }
    const bool scattered = depth < w0->max_depth;
#ifdef WAVE_SUM_AVX2
    if (sum_lanes) {
        wave_sum_avx2(&sh, (const double(*)[3][WAVE_MAX])cL, found, mirror.has, sc.tir_inside & mirror_found & mirror.has,
                      refr.has, scattered, out);
        for (unsigned m = q->in_air || w0->dims_none ? 0 : found; m; m &= m - 1) { /* (L + S) T, as below */
            int k = __builtin_ctz(m);
            if (wave_absorbs(w0, q->medium[k])) {
                path_state ps = wave_state(q->weight, q->medium, k, depth, kind);
                rgb T = transmittance(w0, &ps, si[k].hit.t * v3_length(r[k].dir));
                out[0][k] *= T.r, out[1][k] *= T.g, out[2][k] *= T.b;
            }
        }
        if (eye_out)
            wave_records_avx2((const double(*)[WAVE_MAX])out,
                              q->has ? (int)(sizeof(unsigned) * 8) - __builtin_clz(q->has) : 0, eye_out);
        return found;
    }
#endif
    for (unsigned m = found; m; m &= m - 1) {
        int k = __builtin_ctz(m);
        rgb L = rgb_make(sh.L[0][k], sh.L[1][k], sh.L[2][k]);
        if (scattered) {
            rgb S;
            if (sc.direct >> k & 1) {
                S = sc.sum[k];
            } else {
                S = rgb_gray(0);
                if (mirror.has >> k & 1) {
                    S = rgb_madd(S, rgb_make(sh.w[0][0][k], sh.w[0][1][k], sh.w[0][2][k]),
                                 rgb_make(cL[0][0][k], cL[0][1][k], cL[0][2][k]));
                    if ((sc.tir_inside & mirror_found) >> k & 1)
                        S = rgb_add(S, L);
                }
                if (refr.has >> k & 1)
                    S = rgb_madd(S, rgb_make(sh.w[1][0][k], sh.w[1][1][k], sh.w[1][2][k]),
                                 rgb_make(cL[1][0][k], cL[1][1][k], cL[1][2][k]));
            }
            L = rgb_add(L, S);
        }
        if (!q->in_air && !w0->dims_none && wave_absorbs(w0, q->medium[k])) {
            path_state ps = wave_state(q->weight, q->medium, k, depth, kind);
            L = rgb_mul(L, transmittance(w0, &ps, si[k].hit.t * v3_length(r[k].dir)));
        }
        if (eye_out)
            eye_out[k] = L;
        else
            out[0][k] = L.r, out[1][k] = L.g, out[2][k] = L.b;
    }
    return found;
}

/* Every eye ray's path weight and medium (the same for every packet). */
_Static_assert(SCENE_PACKET_SIZE == 8, "eye_weight and eye_medium list 8 lanes");
static const double eye_weight[3][SCENE_PACKET_SIZE] = {
    {1, 1, 1, 1, 1, 1, 1, 1}, {1, 1, 1, 1, 1, 1, 1, 1}, {1, 1, 1, 1, 1, 1, 1, 1}};
static const int eye_medium[SCENE_PACKET_SIZE] = {-1, -1, -1, -1, -1, -1, -1, -1};

void whitted_radiance_packet(const whitted w[SCENE_PACKET_SIZE], const packet_scene *pk,
                             const ray r[SCENE_PACKET_SIZE], const packet_rays *rays,
                             const surface_interaction si[SCENE_PACKET_SIZE], const packet_finish *hits,
                             unsigned found, unsigned active, rgb out[SCENE_PACKET_SIZE])
{
    const unsigned serving = w->lanes_serving != LANES_ASK ? w->lanes_serving : whitted_lanes_serving(w->s);
    wave_ctx c = {w, pk, -2, serving != LANES_NONE, serving == LANES_EVERY, active};
    packet_rays own;
    if (!rays) { /* the rays in lanes, the others lane 0's (finite) */
        for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
            const ray *ri = &r[active >> i & 1 ? i : 0];
            own.o[0][i] = ri->org.x, own.o[1][i] = ri->org.y, own.o[2][i] = ri->org.z;
            own.d[0][i] = ri->dir.x, own.d[1][i] = ri->dir.y, own.d[2][i] = ri->dir.z;
            own.tmax[i] = INFINITY;
        }
        rays = &own;
    }
    wave_in q = {active, rays, eye_weight, eye_medium, true, 0, RAY_CAMERA};
    wave_run(&c, &q, r, si, found, hits, NULL, out);
}

/* whitted_shadows.c - the eye hits' first shadow rays towards one light
 * (whitted.h: whitted_shadows_ahead): set up as shading sets them up (in
 * AVX2 lanes for a point light, else lane by lane) and traced as one packet
 * (scene_shadow_packet), so shading takes their answers with the same bits. */
#include "whitted.h"

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "scene_packet_lanes.h"
#include "whitted_shading.h"

/* The eye hits' shadow rays towards the light, lane by lane: shading's own
 * set-up (the frame, light_incident, the side, the origin, the length).
 * opaque: the lit hits whose material is not transmissive. Returns the
 * rays to trace, *inside the ones of them that leave to the side the normal
 * points away from (inside their object unless it is flat); their records traced, answering (1,1,1)
 * until the packet says otherwise. */
static unsigned shadow_setup_scalar(const light *li, const ray *r, const surface_interaction *si, unsigned lit,
                                    unsigned opaque, shadow_ahead *ahead, ray *sr, double *t_max,
                                    unsigned *inside)
{
    unsigned want = 0, in = 0;
    for (unsigned m = lit; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        const surface_hit *h = &si[i].hit;
        shadow_ahead *a = &ahead[i];
        a->traced = false;
        a->incident = light_incident(li, h->p, &a->to_light, &a->scale);
        if (!a->incident)
            continue;
        vec3 Ldir = a->to_light;
        double dn = v3_dot(h->ng, Ldir), de = v3_dot(h->ng, r[i].dir);
        if ((opaque >> i & 1) && (de < 0 ? dn <= 0 : dn >= 0))
            continue; /* lit from behind: an opaque surface's back */
        offset_frame of = offset_frame_make(h->p, h->p_err, h->ng); /* what shading leaves from */
        vec3 org = offset_frame_origin(&of, h->ng, Ldir);
        sr[i] = ray_make(org, Ldir);
        t_max[i] = light_shadow_distance(li, org, Ldir);
        in |= (unsigned)(dn < 0) << i;
        want |= 1u << i;
        a->traced = true, a->answer = rgb_gray(1);
    }
    *inside = in;
    return want;
}

#if defined(__x86_64__) && defined(__GNUC__)
#define SHADOW_LANES_AVX2 1

#include "vec_lanes.h"

/* The 4x4 matrix of rows a, b, c, d transposed: out[j] = (a[j], b[j], c[j], d[j]). */
LANE void transpose4(__m256d a, __m256d b, __m256d c, __m256d d, __m256d out[4])
{
    __m256d t0 = _mm256_unpacklo_pd(a, b), t1 = _mm256_unpackhi_pd(a, b); /* a0 b0 a2 b2, a1 b1 a3 b3 */
    __m256d t2 = _mm256_unpacklo_pd(c, d), t3 = _mm256_unpackhi_pd(c, d);
    out[0] = _mm256_permute2f128_pd(t0, t2, 0x20), out[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
    out[2] = _mm256_permute2f128_pd(t0, t2, 0x31), out[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

/* (the layouts the rows are stored into and loaded from) */
_Static_assert(offsetof(shadow_ahead, scale) == offsetof(shadow_ahead, to_light) + 3 * sizeof(double),
               "to_light, then scale");
_Static_assert(offsetof(ray, dir) == 3 * sizeof(double), "a ray is its origin, then its direction");
_Static_assert(offsetof(shadow_ahead, traced) == offsetof(shadow_ahead, incident) + 1 && sizeof(bool) == 1,
               "incident, then traced, one byte each");
_Static_assert(offsetof(surface_hit, p_err) == offsetof(surface_hit, p) + 3 * sizeof(double) &&
                   offsetof(surface_hit, ng) == offsetof(surface_hit, p) + 6 * sizeof(double),
               "a hit's p, p_err and ng are nine doubles in a row");

/* A lane's record: its light direction and scale as one row, its incident
 * and traced bytes (both: bits 0 and 8) in one store, and (1,1,1) (nothing
 * in the way, unless the packet says otherwise). */
LANE void record_lane(shadow_ahead *a, __m256d row, unsigned both)
{
    _mm256_storeu_pd(&a->to_light.x, row);
    const uint16_t b = (uint16_t)both;
    memcpy(&a->incident, &b, sizeof b);
    a->answer = rgb_gray(1);
}

/* shadow_setup_scalar for a point or a directional light, four lanes at a
 * time: the same operations in the same order per lane, so the same bits
 * (a directional light: light_incident_any's -direction, scale 1, always
 * incident; light_shadow_distance's infinity). pr (lit is lanes 0 .. n-1):
 * the shadow rays and lengths are written into its lanes, not into sr and
 * t_max; rays, hits: the same rays and hits as arrays (either NULL: read
 * from r and si). */
__attribute__((target("avx2"))) static unsigned shadow_setup_avx2(const light *li, const ray *r,
                                                                  const surface_interaction *si, unsigned lit,
                                                                  unsigned opaque,
                                                                  shadow_ahead *ahead, ray *sr, double *t_max,
                                                                  unsigned *inside, packet_rays *pr,
                                                                  const packet_rays *rays, const packet_finish *hits)
{
    int idx[SCENE_PACKET_SIZE], n = 0;
    if (pr)
        n = __builtin_ctz(~lit);
    else
        for (unsigned m = lit; m; m &= m - 1)
            idx[n++] = __builtin_ctz(m);
    const bool directional = li->kind == LIGHT_DIRECTIONAL;
    /* the course's attenuation 1 / (c + l d + q d^2), 1 where that is not
     * below 1: always 1 where c <= 1 and l = q = 0 (c + 0 d + 0 d^2 is c, or
     * NaN for an infinite d) */
    uint64_t lin, quad; /* l = q = 0: their bits but the signs all zero (one test for both; a NaN's are not) */
    memcpy(&lin, &li->atten_linear, sizeof lin), memcpy(&quad, &li->atten_quad, sizeof quad);
    const bool unattenuated = !((lin | quad) << 1) && li->atten_const <= 1;
    const bool rows = pr && hits; /* the hits and rays as arrays, in the lanes they go to */
    const v4 lpos = v4splat(li->position), ldir_dir = v4splat(v3_neg(li->direction));
    const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1);
    unsigned want = 0, below_bits = 0;
    for (int g = 0; g < n; g += 4) {
        int k[4]; /* the lanes gathered (a short group repeats its first) */
        for (int j = 0; !rows && j < 4; j++)
            k[j] = pr ? (g + j < n ? g + j : g) : idx[g + j < n ? g + j : g];
        v4 p, pe, ng, dir;
        if (rows) {
#define ROW(a) {_mm256_load_pd(a[0] + g), _mm256_load_pd(a[1] + g), _mm256_load_pd(a[2] + g)}
            p = (v4)ROW(hits->p), pe = (v4)ROW(hits->p_err), ng = (v4)ROW(hits->ng), dir = (v4)ROW(rays->d);
#undef ROW
            if (g + 4 > n) { /* the lanes past n (other rays, or none) take lane g's values */
                __m256d past = _mm256_castsi256_pd(_mm256_cmpgt_epi64(_mm256_setr_epi64x(g, g + 1, g + 2, g + 3),
                                                                      _mm256_set1_epi64x(n - 1)));
#define FIRST(v) v = sel(past, _mm256_permute4x64_pd(v, 0), v)
                FIRST(p.x), FIRST(p.y), FIRST(p.z), FIRST(pe.x), FIRST(pe.y), FIRST(pe.z);
                FIRST(ng.x), FIRST(ng.y), FIRST(ng.z), FIRST(dir.x), FIRST(dir.y), FIRST(dir.z);
#undef FIRST
            }
        } else {
            /* each hit's p, p_err, ng and each ray's org.z, dir as four-double
             * rows, transposed into lanes */
            const double *h[4], *d[4];
            for (int j = 0; j < 4; j++)
                h[j] = &si[k[j]].hit.p.x, d[j] = &r[k[j]].org.z;
            __m256d t[4];
#define ROWS(o) _mm256_loadu_pd(h[0] + o), _mm256_loadu_pd(h[1] + o), _mm256_loadu_pd(h[2] + o), _mm256_loadu_pd(h[3] + o)
            transpose4(ROWS(0), t);
            p = (v4){t[0], t[1], t[2]}, pe.x = t[3];
            transpose4(ROWS(4), t);
            pe.y = t[0], pe.z = t[1], ng.x = t[2], ng.y = t[3];
#undef ROWS
            ng.z = _mm256_set_pd(h[3][8], h[2][8], h[1][8], h[0][8]);
            transpose4(_mm256_loadu_pd(d[0]), _mm256_loadu_pd(d[1]), _mm256_loadu_pd(d[2]), _mm256_loadu_pd(d[3]), t);
            dir = (v4){t[1], t[2], t[3]};
        }
        /* offset_frame_make */
        v4 offset = frame_offset4(pe, ng);
        v4 ldir = ldir_dir;
        __m256d scale = one, incident = _mm256_cmp_pd(one, one, _CMP_EQ_OQ);
        if (!directional) {
            /* light_incident_from and the course's attenuation */
            v4 to = v4sub(lpos, p);
            __m256d dist = _mm256_sqrt_pd(dot(to, to));
            ldir = v4scale(to, _mm256_div_pd(one, dist));
            incident = _mm256_cmp_pd(dist, zero, _CMP_GT_OQ);
            if (!unattenuated) {
                __m256d denom = _mm256_add_pd(_mm256_add_pd(_mm256_set1_pd(li->atten_const),
                                                            _mm256_mul_pd(_mm256_set1_pd(li->atten_linear), dist)),
                                              _mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(li->atten_quad), dist), dist));
                scale = _mm256_blendv_pd(one, _mm256_div_pd(one, denom), _mm256_cmp_pd(denom, one, _CMP_GT_OQ));
                incident = _mm256_and_pd(incident, _mm256_cmp_pd(scale, zero, _CMP_GT_OQ));
            }
        }
        /* the side the light is on */
        __m256d dn = dot(ng, ldir), de = dot(ng, dir);
        __m256d dn_neg = _mm256_cmp_pd(dn, zero, _CMP_LT_OQ);
        __m256d back = _mm256_blendv_pd(_mm256_cmp_pd(dn, zero, _CMP_GE_OQ), _mm256_cmp_pd(dn, zero, _CMP_LE_OQ),
                                        _mm256_cmp_pd(de, zero, _CMP_LT_OQ));
        /* offset_frame_origin(of, ng, ldir): the push to the light's side, one ulp further */
        v4 push = v4sel(dn_neg, v4neg(offset), offset);
        v4 org = push_away4(p, push);
        __m256d len_shadow = _mm256_set1_pd(INFINITY);
        if (!directional) {
            v4 tl = v4sub(lpos, org);
            len_shadow = _mm256_sqrt_pd(dot(tl, tl));
        }
        /* Each lane's light direction and scale as a four-double row (a
         * 4x4 transposition of the lanes), stored whole into its record;
         * the shadow rays into the packet's lanes, or as rows into sr. */
        __m256d ls[4], ro[4];
        transpose4(ldir.x, ldir.y, ldir.z, scale, ls);
        double tm[4];
        if (pr) { /* group g is lanes g .. g+3 */
            _mm256_store_pd(pr->o[0] + g, org.x), _mm256_store_pd(pr->o[1] + g, org.y);
            _mm256_store_pd(pr->o[2] + g, org.z), _mm256_store_pd(pr->d[0] + g, ldir.x);
            _mm256_store_pd(pr->d[1] + g, ldir.y), _mm256_store_pd(pr->d[2] + g, ldir.z);
            _mm256_store_pd(pr->tmax + g, len_shadow);
        } else {
            transpose4(org.x, org.y, org.z, ldir.x, ro);
            _mm256_storeu_pd(tm, len_shadow);
        }
        unsigned inc = (unsigned)_mm256_movemask_pd(incident), bk = (unsigned)_mm256_movemask_pd(back),
                 below = (unsigned)_mm256_movemask_pd(dn_neg);
        const int valid_n = n - g < 4 ? n - g : 4;
        const unsigned valid = (1u << valid_n) - 1;
        unsigned opaque_g = pr ? opaque >> g : 0; /* bit j: lane j's */
        for (int j = 0; !pr && j < valid_n; j++)
            opaque_g |= (opaque >> k[j] & 1) << j;
        /* traced: lit, and not from behind on an opaque surface's back */
        const unsigned ok = inc & ~(bk & opaque_g) & valid;
        const unsigned flags = inc | ok << 8; /* lane j's incident and traced bytes: bits j and 8 + j */
        if (pr && valid_n == 4) { /* (a whole group of the packet's lanes: the loop unrolled) */
            for (int j = 0; j < 4; j++)
                record_lane(&ahead[g + j], ls[j], flags >> j & 0x101);
        } else {
            for (int j = 0; j < valid_n; j++) {
                int i = pr ? g + j : k[j];
                if (!pr) {
                    __m128d dyz = _mm256_castpd256_pd128(_mm256_permute4x64_pd(ls[j], 0x09)); /* to_light y, z */
                    _mm256_storeu_pd(&sr[i].org.x, ro[j]), _mm_storeu_pd(&sr[i].dir.y, dyz), t_max[i] = tm[j];
                }
                record_lane(&ahead[i], ls[j], flags >> j & 0x101);
            }
        }
        if (pr) {
            want |= ok << g, below_bits |= (below & valid) << g;
        } else {
            for (int j = 0; j < valid_n; j++)
                want |= (ok >> j & 1) << k[j], below_bits |= (below >> j & 1) << k[j];
        }
    }
    *inside = below_bits;
    return want;
}
#endif

static atomic_int lanes_scalar;

void whitted_lanes_scalar(int on) { atomic_store(&lanes_scalar, on ? 1 : 0); }

void whitted_shadows_ahead(const scene *s, const packet_scene *pk, int light_index, const ray r[SCENE_PACKET_SIZE],
                           const packet_rays *rays, const surface_interaction si[SCENE_PACKET_SIZE],
                           const packet_finish *hits, unsigned found, shadow_ahead ahead[SCENE_PACKET_SIZE])
{
    const light *li = &s->lights[light_index];
    int start[SCENE_PACKET_SIZE];
    unsigned lit = 0, opaque = 0;
    const material *last = NULL; /* neighbouring hits mostly share a material: its decisions once */
    bool lights = false;
    unsigned opaque_mat = 0; /* every bit: the material is not transmissive */
    /* lane by lane from the first found one, by pointers and a moving bit
     * (no index arithmetic on the large records) */
    const int first = found ? __builtin_ctz(found) : 0;
    const surface_interaction *sp = si + first;
    shadow_ahead *a = ahead + first;
    int *st = start + first;
    for (unsigned m = found >> first, bit = 1u << first; m; m >>= 1, bit <<= 1, sp++, a++, st++) {
        if (!(m & 1))
            continue;
        const material *mat = sp->mat;
        if (mat != last) {
            last = mat;
            /* no direct light is reflected: shading asks for none */
            lights = !(rgb_is_black(mat->color[MAT_KD]) && rgb_is_black(mat->color[MAT_KS]) &&
                       mat->color_map[MAT_KD] < 0 && mat->color_map[MAT_KS] < 0);
            opaque_mat = material_is_transmissive(mat) ? 0 : ~0u;
        }
        if (!lights)
            continue;
        a->si = sp;
        a->light = (size_t)light_index;
        *st = (int)sp->hit.object;
        lit |= bit;
        opaque |= opaque_mat & bit;
    }
    if (!lit)
        return;
    unsigned want, inside;
    ray sr[SCENE_PACKET_SIZE];
    double t_max_own[SCENE_PACKET_SIZE];
    const ray *rays_given = sr;
    const double *t_max = t_max_own;
    packet_rays lanes, *pr = NULL; /* the shadow rays in lanes, where the set-up writes them */
#ifdef SHADOW_LANES_AVX2
    if ((li->kind == LIGHT_POINT || li->kind == LIGHT_DIRECTIONAL) && pk->avx2 &&
        !atomic_load_explicit(&lanes_scalar, memory_order_relaxed)) {
        if (!(lit & (lit + 1))) /* its groups are the packet's own lanes */
            pr = &lanes, rays_given = NULL, t_max = lanes.tmax;
        want = shadow_setup_avx2(li, r, si, lit, opaque, ahead, sr, t_max_own, &inside, pr, rays, hits);
    } else
#endif
        want = shadow_setup_scalar(li, r, si, lit, opaque, ahead, sr, t_max_own, &inside);
    for (unsigned m = inside; m; m &= m - 1) /* a flat hit has no inside (few rays leave below the normal) */
        if (si[__builtin_ctz(m)].hit.flat)
            inside &= ~(1u << __builtin_ctz(m));
    for (unsigned m = pk->some_kd_black ? want : 0; m; m &= m - 1) { /* rays shading would not trace: left out */
        int i = __builtin_ctz(m);
        if (rgb_is_black(si[i].mat->color[MAT_KD]) &&
            shading_skips_light(s, &si[i], r[i].dir, li, ahead[i].to_light, ahead[i].scale))
            want &= ~(1u << i), ahead[i].traced = false;
    }
    rgb answer[SCENE_PACKET_SIZE];
    unsigned written = 0, blocked = 0;
    if (want)
        written = scene_shadow_packet_lanes(pk, s, rays_given, pr, t_max, start, inside, want, &blocked, answer);
    /* the answers the packet wrote, black where it says blocked (the set-up left (1,1,1)) */
    for (unsigned m = written; m; m &= m - 1)
        ahead[__builtin_ctz(m)].answer = answer[__builtin_ctz(m)];
    for (unsigned m = blocked; m; m &= m - 1)
        ahead[__builtin_ctz(m)].answer = rgb_gray(0);
}

bool whitted_secondary_shadows_pay(const scene *s, const packet_scene *pk, int light_index)
{
    /* Measured (docs/performance.md, "Shadow rays (session 7)"): the set-up
     * in lanes and the lanes' hits feeding the glass walk beat shading's
     * single rays; the scalar set-up, or shapes the lanes do not test, lose. */
    bool lanes = pk->avx2 && !atomic_load_explicit(&lanes_scalar, memory_order_relaxed);
    if (light_index < 0 || !pk->analytic || !lanes)
        return false;
    light_kind kind = s->lights[light_index].kind;
    return kind == LIGHT_POINT || kind == LIGHT_DIRECTIONAL;
}

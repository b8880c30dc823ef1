/* course_lanes.c - the course model's local shading of up to eight eye
 * hits in AVX2 lanes, two halves of four (course_lanes.h): trace_at's
 * course_side_at and local_shading_at (whitted_shading.h) for the plain
 * RGB path, each lane the scalar code's operations in its order (no FMA:
 * -ffp-contract=off, and target("avx2") enables none); decisions become
 * masks and blends. A light's shadow rays go as one packet in lanes
 * (scene_shadow_packet_lanes: scene_shadow's answers, most of them as the
 * blocked bits alone) or one by one; phong_lobe
 * is called per lane, as the scalar code calls it. */
#include "course_lanes.h"

#include <stdatomic.h>

static atomic_int lanes_off;

void course_lanes_on(int on) { atomic_store(&lanes_off, !on); }

#if defined(__x86_64__) && defined(__GNUC__)
#include "scene_packet_lanes.h"
#include "vec_lanes.h"

bool course_lanes_serve(const whitted *w)
{
    if (w->tree || w->caustics || w->s->n_media || atomic_load_explicit(&lanes_off, memory_order_relaxed) ||
        !packet_kernels_use_avx2())
        return false;
    for (size_t i = 0; i < w->s->n_lights; i++)
        if (w->s->lights[i].kind != LIGHT_POINT && w->s->lights[i].kind != LIGHT_DIRECTIONAL)
            return false;
    return true;
}

/* a vec3 or rgb field of each lane's hit, ray or material */
#define LANES3(a, f, x, y, z)                                                                          \
    ((v4){_mm256_set_pd(a[3]->f.x, a[2]->f.x, a[1]->f.x, a[0]->f.x),                                   \
          _mm256_set_pd(a[3]->f.y, a[2]->f.y, a[1]->f.y, a[0]->f.y),                                   \
          _mm256_set_pd(a[3]->f.z, a[2]->f.z, a[1]->f.z, a[0]->f.z)})
#define LANES_V(a, f) LANES3(a, f, x, y, z)
#define LANES_C(a, f) LANES3(a, f, r, g, b)

LANE vec3 rgb_vec(rgb c) { return v3(c.r, c.g, c.b); }

/* bit j of b as lane j's mask */
LANE d4 lane_mask(unsigned b)
{
    const __m256i bit = _mm256_set_epi64x(8, 4, 2, 1);
    return _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x((long long)b), bit), bit));
}
LANE unsigned lane_bits(d4 m) { return (unsigned)_mm256_movemask_pd(m); }

/* The lanes' state of one half (four hits) of a group. */
typedef struct {
    v4 N, V, kd, ks, p, push, ng, L;
} half;

__attribute__((target("avx2"))) void course_local_lanes(const whitted *w, const packet_scene *pk,
                                                        const ray r_in[], const surface_interaction si_in[],
                                                        const int lanes[COURSE_LANES], int n, bool plus_zero,
                                                        rgb L_out[])
{
    const scene *s = w->s;
    const surface_hit *h[COURSE_LANES];
    const material *m[COURSE_LANES];
    const ray *r[COURSE_LANES];
    unsigned smooth = 0, one_sided = 0, turned = 0, specular = 0, lobe = 0;
    /* a group's hits mostly share one object and one material: each looked
     * at once where it repeats the lane before */
    const material *m_last = NULL;
    uint32_t o_last = UINT32_MAX;
    unsigned smooth1 = 0, one_sided1 = 0, spec1 = 0, lobe1 = 0;
    bool one_material = true;
    for (int j = 0; j < COURSE_LANES; j++) {
        int k = lanes[j < n ? j : 0];
        h[j] = &si_in[k].hit, m[j] = si_in[k].mat, r[j] = &r_in[k];
        if (h[j]->object != o_last) {
            o_last = h[j]->object;
            const object *o = &s->objects[o_last];
            bool mesh = o->kind == OBJ_MESH, normals = mesh && s->meshes[o->mesh]->normals;
            smooth1 = normals, one_sided1 = mesh && !normals;
        }
        smooth |= smooth1 << j, one_sided |= one_sided1 << j;
        if (h[j]->ns_turned)
            turned |= 1u << j;
        if (m[j] != m_last) {
            one_material = j == 0, m_last = m[j];
            bool spec = !rgb_is_black(m[j]->color[MAT_KS]);
            spec1 = spec;
            /* phong_lobe is 0 for every R.V where phong_lobe_zero holds at R.V = 1
             * (only its part free of R.V can): no call for these lanes */
            lobe1 = !phong_lobe_zero(1, m[j]->scalar[MAT_SHININESS], spec);
        }
        specular |= spec1 << j, lobe |= lobe1 << j;
    }
    const d4 zero = _mm256_setzero_pd();
    const int halves = n > 4 ? 2 : 1;
    half hf[2];
    unsigned lit = 0;
    for (int g = 0; g < halves; g++) {
        const surface_hit *const *hg = h + 4 * g;
        const material *const *mg = m + 4 * g;
        const ray *const *rg = r + 4 * g;
        half *q = &hf[g];
        /* the side (course_side_at): a smooth mesh's raw interpolated normal decides it */
        v4 dir = LANES_V(rg, dir), ns = LANES_V(hg, ns);
        q->ng = LANES_V(hg, ng);
        ns = v4sel(lane_mask((smooth & turned) >> 4 * g & 15), v4neg(ns), ns);
        d4 front = lt(dot(dir, ns), zero);
        q->N = v4sel(front, ns, v4neg(ns));
        q->N = v4sel(lane_mask(one_sided >> 4 * g & 15), ns, q->N);
        /* opaque, seen from behind the course shading normal: no direct light */
        lit |= (~((smooth >> 4 * g & 15) & ~lane_bits(front)) & 15) << 4 * g;
        /* local_shading_at: emission and ambient, then each light */
        v4 ambient = v4splat(rgb_vec(s->ambient));
        if (one_material) {
            const material *m0 = m[0];
            q->L = v4add(v4splat(rgb_vec(m0->color[MAT_KE])), v4mul(v4splat(rgb_vec(m0->color[MAT_KA])), ambient));
            q->kd = v4splat(rgb_vec(m0->color[MAT_KD])), q->ks = v4splat(rgb_vec(m0->color[MAT_KS]));
        } else {
            q->L = v4add(LANES_C(mg, color[MAT_KE]), v4mul(LANES_C(mg, color[MAT_KA]), ambient));
            q->kd = LANES_C(mg, color[MAT_KD]), q->ks = LANES_C(mg, color[MAT_KS]);
        }
        q->V = v4neg(dir);
        q->p = LANES_V(hg, p);
        q->push = frame_offset4(LANES_V(hg, p_err), q->ng); /* offset_frame_make's, step for step */
    }
    lit &= (1u << n) - 1;
    for (size_t i = 0; lit && i < s->n_lights; i++) {
        const light *li = &s->lights[i];
        v4 Ld[2];
        d4 f_dist[2], ndl[2];
        unsigned act = 0, below = 0;
        packet_rays sr; /* the shadow rays, a lane each (scene_shadow_packet_lanes' form) */
        for (int g = 0; g < halves; g++) {
            half *q = &hf[g];
            unsigned a = lit >> 4 * g & 15;
            if (li->kind == LIGHT_POINT) {
                /* light_incident_from, then its scale > 0 */
                v4 to = v4sub(v4splat(li->position), q->p);
                d4 dist = _mm256_sqrt_pd(dot(to, to));
                a &= lane_bits(gt(dist, zero));
                Ld[g] = v4scale(to, _mm256_div_pd(splat(1), dist));
                /* light_course_attenuation */
                d4 denom = add(add(splat(li->atten_const), mul(splat(li->atten_linear), dist)),
                               mul(mul(splat(li->atten_quad), dist), dist));
                f_dist[g] = sel(gt(denom, splat(1)), _mm256_div_pd(splat(1), denom), splat(1));
                a &= lane_bits(gt(f_dist[g], zero));
            } else {
                Ld[g] = v4splat(v3_neg(li->direction)), f_dist[g] = splat(1);
            }
            /* a light behind (ndl <= 0) adds nothing */
            ndl[g] = dot(q->N, Ld[g]);
            a &= lane_bits(_mm256_cmp_pd(ndl[g], zero, _CMP_NLE_UQ));
            act |= a << 4 * g;
            /* the shadow rays (shadow_towards): offset_frame_origin's side of ng, the light's distance */
            d4 ldn = dot(Ld[g], q->ng);
            v4 org = push_away4(q->p, v4sel(lt(ldn, zero), v4neg(q->push), q->push));
            d4 t_max = splat(INFINITY);
            if (li->kind == LIGHT_POINT) {
                v4 to = v4sub(v4splat(li->position), org);
                t_max = _mm256_sqrt_pd(dot(to, to));
            }
            below |= lane_bits(lt(ldn, zero)) << 4 * g;
            _mm256_store_pd(sr.o[0] + 4 * g, org.x), _mm256_store_pd(sr.o[1] + 4 * g, org.y);
            _mm256_store_pd(sr.o[2] + 4 * g, org.z);
            _mm256_store_pd(sr.d[0] + 4 * g, Ld[g].x), _mm256_store_pd(sr.d[1] + 4 * g, Ld[g].y);
            _mm256_store_pd(sr.d[2] + 4 * g, Ld[g].z);
            _mm256_store_pd(sr.tmax + 4 * g, t_max);
        }
        if (!act)
            continue;
        _Alignas(32) double ans[3][COURSE_LANES];
        unsigned blocked = 0, written = 0;
        if (pk && !w->stats) {
            /* the lanes not traced hold a copy of a traced one (finite, as the packet asks) */
            int first = __builtin_ctz(act);
            for (unsigned b = ~act & 0xffu; b; b &= b - 1) {
                int j = __builtin_ctz(b);
                for (int c = 0; c < 3; c++)
                    sr.o[c][j] = sr.o[c][first], sr.d[c][j] = sr.d[c][first];
                sr.tmax[j] = sr.tmax[first];
            }
            int start[SCENE_PACKET_SIZE];
            unsigned inside = 0;
            for (unsigned b = act; b; b &= b - 1) {
                int j = __builtin_ctz(b);
                start[j] = (int)h[j]->object;
                inside |= (unsigned)((below >> j & 1) && !h[j]->flat) << j;
            }
            rgb S8[SCENE_PACKET_SIZE];
            written = scene_shadow_packet_lanes(pk, s, NULL, &sr, sr.tmax, start, inside, act, &blocked, S8);
            for (unsigned b = written; b; b &= b - 1) {
                int j = __builtin_ctz(b);
                ans[0][j] = S8[j].r, ans[1][j] = S8[j].g, ans[2][j] = S8[j].b;
            }
        } else {
            written = act;
            for (unsigned b = act; b; b &= b - 1) {
                int j = __builtin_ctz(b);
                ray r1 = ray_make(v3(sr.o[0][j], sr.o[1][j], sr.o[2][j]), v3(sr.d[0][j], sr.d[1][j], sr.d[2][j]));
                rgb S = scene_shadow(s, &r1, sr.tmax[j], (int)h[j]->object, (below >> j & 1) && !h[j]->flat,
                                     w->stats);
                ans[0][j] = S.r, ans[1][j] = S.g, ans[2][j] = S.b;
            }
        }
        /* the answers not written: black where blocked, else nothing in the way */
        act &= ~(blocked & ~written);
        _Alignas(32) double rv[COURSE_LANES], spec[COURSE_LANES] = {0, 0, 0, 0, 0, 0, 0, 0};
        v4 S[2];
        for (int g = 0; g < halves; g++) {
            half *q = &hf[g];
            S[g] = v4splat(v3(1, 1, 1));
            unsigned wg = written >> 4 * g & 15;
            if (wg) {
                d4 wm = lane_mask(wg);
                S[g] = v4sel(wm, (v4){_mm256_load_pd(ans[0] + 4 * g), _mm256_load_pd(ans[1] + 4 * g),
                                      _mm256_load_pd(ans[2] + 4 * g)}, S[g]);
                /* rgb_is_black(S): nothing to add */
                __m256i sb = _mm256_castpd_si256(_mm256_or_pd(_mm256_or_pd(S[g].x, S[g].y), S[g].z));
                d4 black = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_slli_epi64(sb, 1), _mm256_setzero_si256()));
                act &= ~((lane_bits(black) & wg) << 4 * g);
            }
            /* reflect_dir(-L, N) . V */
            v4 nl = v4neg(Ld[g]);
            d4 k = mul(splat(-2.0), dot(nl, q->N));
            v4 R = {add(nl.x, mul(q->N.x, k)), add(nl.y, mul(q->N.y, k)), add(nl.z, mul(q->N.z, k))};
            _mm256_store_pd(rv + 4 * g, dot(R, q->V));
        }
        /* the lobe per lane where it can be nonzero (phong_lobe) */
        for (unsigned b = act & lobe; b; b &= b - 1) {
            int j = __builtin_ctz(b);
            spec[j] = phong_lobe(rv[j], m[j]->scalar[MAT_SHININESS], specular >> j & 1);
        }
        for (int g = 0; g < halves; g++) {
            half *q = &hf[g];
            d4 sp = _mm256_load_pd(spec + 4 * g);
            v4 term = v4add(v4scale(q->kd, ndl[g]), v4scale(q->ks, sp));
            v4 Il = v4splat(v3(li->color.r, li->color.g, li->color.b));
            v4 add_L = v4scale(v4mul(v4mul(S[g], Il), term), f_dist[g]);
            q->L = v4sel(lane_mask(act >> 4 * g & 15), v4add(q->L, add_L), q->L);
        }
    }
    _Alignas(32) double out[3][COURSE_LANES];
    for (int g = 0; g < halves; g++) {
        v4 L = plus_zero ? v4add(hf[g].L, (v4){zero, zero, zero}) : hf[g].L;
        _mm256_store_pd(out[0] + 4 * g, L.x), _mm256_store_pd(out[1] + 4 * g, L.y), _mm256_store_pd(out[2] + 4 * g, L.z);
    }
    for (int j = 0; j < n; j++)
        L_out[lanes[j]] = rgb_make(out[0][j], out[1][j], out[2][j]);
}

#else

bool course_lanes_serve(const whitted *w)
{
    (void)w;
    return false;
}

void course_local_lanes(const whitted *w, const packet_scene *pk, const ray r[], const surface_interaction si[],
                        const int lanes[COURSE_LANES], int n, bool plus_zero, rgb L[])
{
    (void)w, (void)pk, (void)r, (void)si, (void)lanes, (void)n, (void)plus_zero, (void)L;
}

#endif

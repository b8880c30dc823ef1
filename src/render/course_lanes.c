/* course_lanes.c - the course model's local shading of four eye hits in
 * AVX2 lanes (course_lanes.h): trace_at's course_side_at and
 * local_shading_at (whitted_shading.h) for the plain RGB path, each lane
 * the scalar code's operations in its order (no FMA: -ffp-contract=off,
 * and target("avx2") enables none); decisions become masks and blends.
 * scene_shadow and phong_lobe are called per lane, as the scalar code
 * calls them. */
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

/* bit j of b as lane j's mask */
LANE d4 lane_mask(unsigned b)
{
    const __m256i bit = _mm256_set_epi64x(8, 4, 2, 1);
    return _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x((long long)b), bit), bit));
}
LANE unsigned lane_bits(d4 m) { return (unsigned)_mm256_movemask_pd(m); }

__attribute__((target("avx2"))) void course_local_lanes(const whitted *w, const ray *const r_in[COURSE_LANES],
                                                        const surface_interaction *const si_in[COURSE_LANES], int n,
                                                        rgb L_out[COURSE_LANES])
{
    const scene *s = w->s;
    const surface_hit *h[COURSE_LANES];
    const material *m[COURSE_LANES];
    const ray *r[COURSE_LANES];
    unsigned smooth = 0, one_sided = 0, turned = 0, specular = 0, lobe = 0;
    for (int j = 0; j < COURSE_LANES; j++) {
        int k = j < n ? j : 0;
        h[j] = &si_in[k]->hit, m[j] = si_in[k]->mat, r[j] = r_in[k];
        const object *o = &s->objects[h[j]->object];
        if (o->kind == OBJ_MESH) {
            if (s->meshes[o->mesh]->normals)
                smooth |= 1u << j;
            else
                one_sided |= 1u << j;
        }
        if (h[j]->ns_turned)
            turned |= 1u << j;
        bool spec = !rgb_is_black(m[j]->color[MAT_KS]);
        specular |= (unsigned)spec << j;
        /* phong_lobe is 0 for every R.V where phong_lobe_zero holds at R.V = 1
         * (only its part free of R.V can): no call for these lanes */
        lobe |= (unsigned)!phong_lobe_zero(1, m[j]->scalar[MAT_SHININESS], spec) << j;
    }
    const d4 zero = _mm256_setzero_pd();

    /* the side (course_side_at): a smooth mesh's raw interpolated normal decides it */
    v4 dir = LANES_V(r, dir), ns = LANES_V(h, ns), ng = LANES_V(h, ng);
    ns = v4sel(lane_mask(smooth & turned), v4neg(ns), ns);
    d4 front = lt(dot(dir, ns), zero);
    v4 N = v4sel(front, ns, v4neg(ns));
    N = v4sel(lane_mask(one_sided), ns, N);
    /* opaque, seen from behind the course shading normal: no direct light */
    unsigned lit = ~(smooth & ~lane_bits(front)) & ((1u << n) - 1);

    /* local_shading_at: emission and ambient, then each light */
    v4 L = v4add(LANES_C(m, color[MAT_KE]), v4mul(LANES_C(m, color[MAT_KA]), v4splat(v3(s->ambient.r, s->ambient.g, s->ambient.b))));
    if (lit) {
        v4 V = v4neg(dir), kd = LANES_C(m, color[MAT_KD]), ks = LANES_C(m, color[MAT_KS]);
        v4 p = LANES_V(h, p);
        v4 push = frame_offset4(LANES_V(h, p_err), ng); /* offset_frame_make's, step for step */
        for (size_t i = 0; i < s->n_lights; i++) {
            const light *li = &s->lights[i];
            v4 Ld;
            d4 f_dist;
            unsigned act = lit;
            if (li->kind == LIGHT_POINT) {
                /* light_incident_from, then its scale > 0 */
                v4 to = v4sub(v4splat(li->position), p);
                d4 dist = _mm256_sqrt_pd(dot(to, to));
                act &= lane_bits(gt(dist, zero));
                Ld = v4scale(to, _mm256_div_pd(splat(1), dist));
                /* light_course_attenuation */
                d4 denom = add(add(splat(li->atten_const), mul(splat(li->atten_linear), dist)),
                               mul(mul(splat(li->atten_quad), dist), dist));
                f_dist = sel(gt(denom, splat(1)), _mm256_div_pd(splat(1), denom), splat(1));
                act &= lane_bits(gt(f_dist, zero));
            } else {
                Ld = v4splat(v3_neg(li->direction)), f_dist = splat(1);
            }
            /* a light behind (ndl <= 0) adds nothing */
            d4 ndl = dot(N, Ld);
            act &= lane_bits(_mm256_cmp_pd(ndl, zero, _CMP_NLE_UQ));
            if (!act)
                continue;
            /* the shadow rays (shadow_towards): offset_frame_origin's side of ng, the light's distance */
            d4 ldn = dot(Ld, ng);
            v4 org = push_away4(p, v4sel(lt(ldn, zero), v4neg(push), push));
            d4 t_max = splat(INFINITY);
            if (li->kind == LIGHT_POINT) {
                v4 to = v4sub(v4splat(li->position), org);
                t_max = _mm256_sqrt_pd(dot(to, to));
            }
            unsigned below = lane_bits(lt(ldn, zero));
            _Alignas(32) double o[3][COURSE_LANES], d[3][COURSE_LANES], tm[COURSE_LANES], ans[3][COURSE_LANES];
            _mm256_store_pd(o[0], org.x), _mm256_store_pd(o[1], org.y), _mm256_store_pd(o[2], org.z);
            _mm256_store_pd(d[0], Ld.x), _mm256_store_pd(d[1], Ld.y), _mm256_store_pd(d[2], Ld.z);
            _mm256_store_pd(tm, t_max);
            for (int j = 0; j < COURSE_LANES; j++) {
                rgb S = rgb_gray(0);
                if (act >> j & 1) {
                    ray sr = ray_make(v3(o[0][j], o[1][j], o[2][j]), v3(d[0][j], d[1][j], d[2][j]));
                    S = scene_shadow(s, &sr, tm[j], (int)h[j]->object, (below >> j & 1) && !h[j]->flat, w->stats);
                }
                ans[0][j] = S.r, ans[1][j] = S.g, ans[2][j] = S.b;
            }
            v4 S = {_mm256_load_pd(ans[0]), _mm256_load_pd(ans[1]), _mm256_load_pd(ans[2])};
            /* rgb_is_black(S): nothing to add */
            __m256i sb = _mm256_castpd_si256(_mm256_or_pd(_mm256_or_pd(S.x, S.y), S.z));
            act &= ~lane_bits(_mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_slli_epi64(sb, 1), _mm256_setzero_si256())));
            if (!act)
                continue;
            /* reflect_dir(-L, N) . V, and the lobe per lane where it can be nonzero (phong_lobe) */
            v4 nl = v4neg(Ld);
            d4 k = mul(splat(-2.0), dot(nl, N));
            v4 R = {add(nl.x, mul(N.x, k)), add(nl.y, mul(N.y, k)), add(nl.z, mul(N.z, k))};
            _Alignas(32) double rv[COURSE_LANES], spec[COURSE_LANES] = {0, 0, 0, 0};
            _mm256_store_pd(rv, dot(R, V));
            for (unsigned q = act & lobe; q; q &= q - 1) {
                int j = __builtin_ctz(q);
                spec[j] = phong_lobe(rv[j], m[j]->scalar[MAT_SHININESS], specular >> j & 1);
            }
            d4 sp = _mm256_load_pd(spec);
            v4 term = v4add(v4scale(kd, ndl), v4scale(ks, sp));
            v4 add_L = v4scale(v4mul(v4mul(S, v4splat(v3(li->color.r, li->color.g, li->color.b))), term), f_dist);
            L = v4sel(lane_mask(act), v4add(L, add_L), L);
        }
    }
    _Alignas(32) double out[3][COURSE_LANES];
    _mm256_store_pd(out[0], L.x), _mm256_store_pd(out[1], L.y), _mm256_store_pd(out[2], L.z);
    for (int j = 0; j < n; j++)
        L_out[j] = rgb_make(out[0][j], out[1][j], out[2][j]);
}

#else

bool course_lanes_serve(const whitted *w)
{
    (void)w;
    return false;
}

void course_local_lanes(const whitted *w, const ray *const r[COURSE_LANES],
                        const surface_interaction *const si[COURSE_LANES], int n, rgb L[COURSE_LANES])
{
    (void)w, (void)r, (void)si, (void)n, (void)L;
}

#endif

/* course_model.c - the course renderer's rules; see course_model.h and
 * docs/scene-format.md ("Renderer semantics") for the evidence of each. */
#include "course_model.h"

#include <float.h>
#include <math.h>
#include <stdatomic.h>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define COURSE_TIE_AVX2 1
#endif

#include "mesh_lanes.h"

void course_side(const scene *s, const surface_interaction *si, vec3 dir, surface_side *out)
{
    course_side_at(s, si, dir, out);
}

rgb course_escape(rgb env, rgb kt)
{
    return rgb_make(kt.r > 0 ? env.r / kt.r : 0, kt.g > 0 ? env.g / kt.g : 0, kt.b > 0 ? env.b / kt.b : 0);
}

bool course_cone_intersect(const object *o, const ray *r, double t_max, shape_hit *hit)
{
    /* The decisions reuse the exact test of geometry/cone.c: a wall
     * crossing behind the origin is a hit of the reversed ray. So a ray
     * leaving a cone's wall never meets that cone again (an open cone lights
     * its inside wall), a ray inside a cone does not see it, and a ray
     * through both caps misses. */
    shape_hit side, h;
    ray back = ray_make(r->org, v3_neg(r->dir));
    if (cone_intersect(&back, o->r_bottom, o->r_top, o->height, false, INFINITY, &side))
        return false;
    if (!cone_intersect(r, o->r_bottom, o->r_top, o->height, false, INFINITY, &side))
        return false;
    if (o->capped && cone_intersect(r, o->r_bottom, o->r_top, o->height, true, side.t, &h) && h.part != 0)
        side = h;
    if (!(side.t < t_max))
        return false;
    *hit = side;
    return true;
}

/* Twice the gradient's axial part: its cones shade as if their sides were
 * steeper. (The radii are at least 1e-4, the .ray format's clamp.) */
static vec3 course_cone_normal(const object *o, vec3 p)
{
    double r0 = o->r_bottom, r1 = o->r_top;
    double k = (r1 - r0) / o->height, rz = r0 + k * p.z;
    return v3(p.x / rz, p.y / rz, -2 * k);
}

/* The course's box texture coordinates on face part at object point p. */
static void course_box_uv(int part, vec3 p, double *u, double *v)
{
    int axis = part / 2, a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
    double pa = v3_get(p, a), pb = v3_get(p, b);
    double cu = (part & 1) ? 0.5 + pa : 0.5 - pa, cv = 0.5 + pb;
    *u = cu < 0 ? 0 : cu > 1 ? 1 : cu;
    *v = cv < 0 ? 0 : cv > 1 ? 1 : cv;
}

void course_shape_hit(const object *o, const shape_hit *sh, surface_hit *hit)
{
    if (o->kind == OBJ_CONE && sh->part == 0)
        hit->ns = v3_normalize(xf_normal(&o->xf, course_cone_normal(o, sh->p)));
    else if (o->kind == OBJ_BOX)
        course_box_uv(sh->part, sh->p, &hit->u, &hit->v);
}

/* ---- --compat: the course renderer's arithmetic -------------------------- */

/* The course's plane hit: the normal n = (p1 - p0) x (p2 - p0), the ray
 * parameter and point where the ray meets the plane; false where the ray is
 * parallel to it. */
static inline __attribute__((always_inline)) bool course_plane_hit(vec3 p0, vec3 p1, vec3 p2, const ray *r,
                                                                   vec3 *n_out, double *t, vec3 *p)
{
    vec3 n = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
    double denom = v3_dot(n, r->dir);
    if (denom == 0)
        return false;
    *t = v3_dot(n, v3_sub(p0, r->org)) / denom;
    *p = ray_at(r, *t);
    *n_out = n;
    return true;
}

/* The course's edge functions at its plane hit, shared by the full test and
 * the tie check so that both decide with the very same operations. False
 * where the ray is parallel to the plane. */
static inline __attribute__((always_inline)) bool course_edge_functions(vec3 p0, vec3 p1, vec3 p2, const ray *r, vec3 *n_out, double *t,
                                         double w[3])
{
    vec3 e1 = v3_sub(p1, p0), n, p;
    double th;
    if (!course_plane_hit(p0, p1, p2, r, &n, &th, &p))
        return false;
    /* Edge functions: n . ((b - a) x (p - a)) for each edge a -> b. */
    w[2] = v3_dot(n, v3_cross(e1, v3_sub(p, p0)));
    w[0] = v3_dot(n, v3_cross(v3_sub(p2, p1), v3_sub(p, p1)));
    w[1] = v3_dot(n, v3_cross(v3_sub(p0, p2), v3_sub(p, p2)));
    *n_out = n;
    *t = th;
    return true;
}

course_tri_result course_triangle_test(vec3 p0, vec3 p1, vec3 p2, const ray *r, double *t, double *b1, double *b2)
{
    vec3 n;
    double th, w[3];
    if (!course_edge_functions(p0, p1, p2, r, &n, &th, w))
        return COURSE_TRI_MISS;
    if (w[0] < 0 || w[1] < 0 || w[2] < 0 || !(w[0] + w[1] + w[2] > 0))
        return COURSE_TRI_MISS;
    *t = th;
    double nn = v3_dot(n, n);
    *b1 = w[1] / nn;
    *b2 = w[2] / nn;
    return w[0] == 0 || w[1] == 0 || w[2] == 0 ? COURSE_TRI_TIE : COURSE_TRI_HIT;
}

static bool course_triangle_tie_scalar(const float *q0, const float *q1, const float *q2, const ray *r)
{
    vec3 n;
    double th, w[3];
    if (!course_edge_functions(v3(q0[0], q0[1], q0[2]), v3(q1[0], q1[1], q1[2]), v3(q2[0], q2[1], q2[2]), r, &n,
                               &th, w))
        return false;
    /* A tie: inside or on every edge, on at least one, not degenerate. */
    return (w[0] == 0 || w[1] == 0 || w[2] == 0) && w[0] >= 0 && w[1] >= 0 && w[2] >= 0 &&
           w[0] + w[1] + w[2] > 0;
}

#ifdef COURSE_TIE_AVX2
/* course_triangle_tie_scalar with the three edge functions side by side in
 * AVX2 lanes (lane 0: edge p0 -> p1, w[2]; lane 1: p1 -> p2, w[0]; lane 2:
 * p2 -> p0, w[1]; lane 3 repeats lane 0): every lane does the scalar
 * code's operations in its order (no FMA), so the same bits. */
__attribute__((target("avx2"))) static bool course_triangle_tie_avx2(const float *q0, const float *q1,
                                                                     const float *q2, const ray *r)
{
    vec3 p0 = v3(q0[0], q0[1], q0[2]), p1 = v3(q1[0], q1[1], q1[2]), p2 = v3(q2[0], q2[1], q2[2]), n, p;
    double th;
    if (!course_plane_hit(p0, p1, p2, r, &n, &th, &p))
        return false;
    /* a = b - a_vertex (the edge), b = p - a_vertex, per lane */
    __m256d cx = _mm256_set_pd(p0.x, p2.x, p1.x, p0.x), cy = _mm256_set_pd(p0.y, p2.y, p1.y, p0.y),
            cz = _mm256_set_pd(p0.z, p2.z, p1.z, p0.z);
    __m256d nxt_x = _mm256_set_pd(p1.x, p0.x, p2.x, p1.x), nxt_y = _mm256_set_pd(p1.y, p0.y, p2.y, p1.y),
            nxt_z = _mm256_set_pd(p1.z, p0.z, p2.z, p1.z);
    __m256d ax = _mm256_sub_pd(nxt_x, cx), ay = _mm256_sub_pd(nxt_y, cy), az = _mm256_sub_pd(nxt_z, cz);
    __m256d bx = _mm256_sub_pd(_mm256_set1_pd(p.x), cx), by = _mm256_sub_pd(_mm256_set1_pd(p.y), cy),
            bz = _mm256_sub_pd(_mm256_set1_pd(p.z), cz);
    /* v3_cross(a, b), then v3_dot(n, .) left to right */
    __m256d kx = _mm256_sub_pd(_mm256_mul_pd(ay, bz), _mm256_mul_pd(az, by));
    __m256d ky = _mm256_sub_pd(_mm256_mul_pd(az, bx), _mm256_mul_pd(ax, bz));
    __m256d kz = _mm256_sub_pd(_mm256_mul_pd(ax, by), _mm256_mul_pd(ay, bx));
    __m256d w = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(n.x), kx), _mm256_mul_pd(_mm256_set1_pd(n.y), ky)),
        _mm256_mul_pd(_mm256_set1_pd(n.z), kz));
    __m256d zero = _mm256_setzero_pd();
    int on_edge = _mm256_movemask_pd(_mm256_cmp_pd(w, zero, _CMP_EQ_OQ));
    int inside = _mm256_movemask_pd(_mm256_cmp_pd(w, zero, _CMP_GE_OQ));
    if (!on_edge || inside != 15)
        return false;
    double lane[4];
    _mm256_storeu_pd(lane, w);
    return lane[1] + lane[2] + lane[0] > 0; /* w[0] + w[1] + w[2] */
}
#endif

static atomic_int tie_force_scalar;

void course_tie_force_scalar(bool on) { atomic_store(&tie_force_scalar, on ? 1 : 0); }

bool course_triangle_tie(const float *q0, const float *q1, const float *q2, const ray *r)
{
#ifdef COURSE_TIE_AVX2
    if (__builtin_cpu_supports("avx2") && !atomic_load_explicit(&tie_force_scalar, memory_order_relaxed))
        return course_triangle_tie_avx2(q0, q1, q2, r);
#endif
    return course_triangle_tie_scalar(q0, q1, q2, r);
}

#ifdef MESH_LANES_AVX2
/* course_triangle_tie_scalar for four hits of mesh m, a hit a lane (lanes
 * from n on repeat lane 0): every lane does the scalar code's operations in
 * its order (no FMA), so the same bits. Bit k: hit k is a tie. */
__attribute__((target("avx2"))) static unsigned course_triangle_ties_avx2(const mesh *m, const mesh_hit *const mh[4],
                                                                          const ray *const q[4], int n)
{
    mesh_hit_lanes hl = mesh_hits_load(m, mh, n);
    v4 p0 = mesh_vertex_lanes(m->positions, hl.ix[0]), p1 = mesh_vertex_lanes(m->positions, hl.ix[1]),
             p2 = mesh_vertex_lanes(m->positions, hl.ix[2]);
    /* the rays' origins and directions, transposed (moves only) */
    const ray *r[4] = {q[0], q[n > 1 ? 1 : 0], q[n > 2 ? 2 : 0], q[n > 3 ? 3 : 0]};
    __m256d a = _mm256_loadu_pd(&r[0]->org.x), b = _mm256_loadu_pd(&r[1]->org.x), c = _mm256_loadu_pd(&r[2]->org.x),
            d = _mm256_loadu_pd(&r[3]->org.x);
    __m256d ab0 = _mm256_unpacklo_pd(a, b), ab1 = _mm256_unpackhi_pd(a, b), cd0 = _mm256_unpacklo_pd(c, d),
            cd1 = _mm256_unpackhi_pd(c, d);
    v4 org = {_mm256_permute2f128_pd(ab0, cd0, 0x20), _mm256_permute2f128_pd(ab1, cd1, 0x20),
                    _mm256_permute2f128_pd(ab0, cd0, 0x31)};
    __m256d ac = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(&r[0]->dir.y)), _mm_loadu_pd(&r[2]->dir.y), 1);
    __m256d bd = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(&r[1]->dir.y)), _mm_loadu_pd(&r[3]->dir.y), 1);
    v4 dir = {_mm256_permute2f128_pd(ab1, cd1, 0x31), _mm256_unpacklo_pd(ac, bd), _mm256_unpackhi_pd(ac, bd)};
    /* course_plane_hit */
    v4 e1 = v4sub(p1, p0), nv = v4cross(e1, v4sub(p2, p0));
    __m256d denom = dot(nv, dir);
    __m256d t = _mm256_div_pd(dot(nv, v4sub(p0, org)), denom);
    v4 p = {_mm256_add_pd(org.x, _mm256_mul_pd(dir.x, t)), _mm256_add_pd(org.y, _mm256_mul_pd(dir.y, t)),
                  _mm256_add_pd(org.z, _mm256_mul_pd(dir.z, t))};
    /* course_edge_functions */
    __m256d w2 = dot(nv, v4cross(e1, v4sub(p, p0)));
    __m256d w0 = dot(nv, v4cross(v4sub(p2, p1), v4sub(p, p1)));
    __m256d w1 = dot(nv, v4cross(v4sub(p0, p2), v4sub(p, p2)));
    const __m256d zero = _mm256_setzero_pd();
#define CMP(x, op) _mm256_cmp_pd(x, zero, op)
    __m256d on = _mm256_or_pd(_mm256_or_pd(CMP(w0, _CMP_EQ_OQ), CMP(w1, _CMP_EQ_OQ)), CMP(w2, _CMP_EQ_OQ));
    __m256d inside = _mm256_and_pd(_mm256_and_pd(CMP(w0, _CMP_GE_OQ), CMP(w1, _CMP_GE_OQ)), CMP(w2, _CMP_GE_OQ));
    __m256d tie = _mm256_and_pd(_mm256_and_pd(CMP(denom, _CMP_NEQ_UQ), on),
                                _mm256_and_pd(inside, CMP(_mm256_add_pd(_mm256_add_pd(w0, w1), w2), _CMP_GT_OQ)));
#undef CMP
    return (unsigned)_mm256_movemask_pd(tie) & ((1u << n) - 1);
}
#endif

unsigned course_triangle_ties(const mesh *m, const mesh_hit *const mh[4], const ray *const q[4], int n)
{
#ifdef MESH_LANES_AVX2
    if (__builtin_cpu_supports("avx2") && !atomic_load_explicit(&tie_force_scalar, memory_order_relaxed) &&
        mesh_lanes_fit(m))
        return course_triangle_ties_avx2(m, mh, q, n);
#endif
    unsigned ties = 0;
    for (int k = 0; k < n; k++) {
        const uint32_t *ix = m->indices + 3 * (size_t)mh[k]->prim;
        ties |= (unsigned)course_triangle_tie_scalar(m->positions + 3 * (size_t)ix[0], m->positions + 3 * (size_t)ix[1],
                                                     m->positions + 3 * (size_t)ix[2], q[k])
                << k;
    }
    return ties;
}

/* Whether the double test finds the BVH's hit h exactly on an edge. */
static bool is_course_tie(const mesh *m, const ray *r, const mesh_hit *h)
{
    const uint32_t *ix = m->indices + 3 * (size_t)h->prim;
    return course_triangle_tie(m->positions + 3 * (size_t)ix[0], m->positions + 3 * (size_t)ix[1],
                               m->positions + 3 * (size_t)ix[2], r);
}

typedef struct {
    const mesh *m;
    const ray *r;
    double t_max;
    mesh_hit best;
    bool found;
} course_mesh_ctx;

static bool course_candidate(void *vctx, const mesh_hit *h)
{
    course_mesh_ctx *c = vctx;
    if (is_course_tie(c->m, c->r, h))
        return false;
    if (!c->found || h->t < c->best.t || (h->t == c->best.t && h->prim < c->best.prim)) {
        c->best = *h;
        c->found = true;
    }
    return false; /* go on: every candidate is looked at */
}

bool course_mesh_intersect(const mesh *m, const ray *r, double t_max, mesh_hit *out)
{
    float org[3] = {(float)r->org.x, (float)r->org.y, (float)r->org.z};
    float dir[3] = {(float)r->dir.x, (float)r->dir.y, (float)r->dir.z};
    float tfar = t_max < FLT_MAX ? (float)t_max : INFINITY;
    /* The BVH's closest hit is the least (t, prim) of all its candidates:
     * unless it is a tie, it is also the least of those that are not, the
     * answer. Only a tie needs every candidate looked at (rare: the closest-
     * hit query keeps the tracing cost of the physical path). */
    mesh_hit h;
    if (!mesh_bvh_intersect(m->bvh, org, dir, FLT_MIN, tfar, &h))
        return false;
    if (!is_course_tie(m, r, &h)) {
        if (!(h.t < t_max))
            return false;
        *out = h;
        return true;
    }
    course_mesh_ctx c = {.m = m, .r = r, .t_max = t_max, .found = false};
    mesh_bvh_occluded(m->bvh, org, dir, FLT_MIN, tfar, course_candidate, &c);
    if (!c.found || !(c.best.t < t_max))
        return false;
    *out = c.best;
    return true;
}

/* mesh_finish_lanes.c - finish_mesh_hit four hits at a time (mesh_finish_lanes.h).
 * The triangles' vertices (and vertex normals) are gathered per lane from
 * the mesh's arrays, every lane then runs finish_mesh_hit's operations in
 * its order, and the answers are transposed into each hit's surface_hit. */
#include "mesh_finish_lanes.h"

#include <stddef.h>

#include "../math/float_err.h"

#include "mesh_lanes.h"

bool mesh_finish_lanes_serve(const scene *s, const object *o)
{
#ifdef MESH_LANES_AVX2
    if (o->kind != OBJ_MESH || !o->xf_identity || !__builtin_cpu_supports("avx2"))
        return false;
    const mesh *m = s->meshes[o->mesh];
    return !m->uvs && mesh_lanes_fit(m);
#else
    (void)s, (void)o;
    return false;
#endif
}

#ifdef MESH_LANES_AVX2
/* surface_hit's doubles from t to v are 15 in a row, then object and prim:
 * four rows of four lanes' values are stored as each hit's 16 slots. */
_Static_assert(offsetof(surface_hit, p) == 1 * sizeof(double) && offsetof(surface_hit, p_err) == 4 * sizeof(double) &&
                   offsetof(surface_hit, ng) == 7 * sizeof(double) && offsetof(surface_hit, ns) == 10 * sizeof(double) &&
                   offsetof(surface_hit, u) == 13 * sizeof(double) && offsetof(surface_hit, v) == 14 * sizeof(double) &&
                   offsetof(surface_hit, object) == 15 * sizeof(double) &&
                   offsetof(surface_hit, b2) == offsetof(surface_hit, b1) + sizeof(double),
               "surface_hit's layout as mesh_finish_lanes stores it");

/* (a b0 + b b1) + c b2, per component: the barycentric blend's order. */
__attribute__((target("avx2"))) static inline v4 blend3(v4 a, v4 b, v4 c, __m256d b0,
                                                               __m256d b1, __m256d b2)
{
    v4 r = {_mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(b0, a.x), _mm256_mul_pd(b1, b.x)), _mm256_mul_pd(b2, c.x)),
                  _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(b0, a.y), _mm256_mul_pd(b1, b.y)), _mm256_mul_pd(b2, c.y)),
                  _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(b0, a.z), _mm256_mul_pd(b1, b.z)), _mm256_mul_pd(b2, c.z))};
    return r;
}

/* v3_normalize(xf_normal(xf, n)) */
__attribute__((target("avx2"))) static inline v4 normal_lanes(const transform *xf, v4 n)
{
    const double(*i)[4] = xf->inv.m;
#define ROW(c)                                                                                                         \
    _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(i[0][c]), n.x), _mm256_mul_pd(_mm256_set1_pd(i[1][c]), n.y)), \
                  _mm256_mul_pd(_mm256_set1_pd(i[2][c]), n.z))
    v4 g = {ROW(0), ROW(1), ROW(2)};
#undef ROW
    __m256d len = _mm256_sqrt_pd(dot(g, g));
    __m256d inv = _mm256_div_pd(_mm256_set1_pd(1.0), len);
    __m256d pos = _mm256_cmp_pd(len, _mm256_setzero_pd(), _CMP_GT_OQ);
    v4 r = {_mm256_blendv_pd(g.x, _mm256_mul_pd(g.x, inv), pos), _mm256_blendv_pd(g.y, _mm256_mul_pd(g.y, inv), pos),
                  _mm256_blendv_pd(g.z, _mm256_mul_pd(g.z, inv), pos)};
    return r;
}

/* Lane k of each of a, b, c, d as four doubles at out[k]. */
__attribute__((target("avx2"))) static inline void store_rows(__m256d a, __m256d b, __m256d c, __m256d d,
                                                               double *const out[4], int n)
{
    __m256d ab0 = _mm256_unpacklo_pd(a, b), ab1 = _mm256_unpackhi_pd(a, b); /* a0 b0 a2 b2, a1 b1 a3 b3 */
    __m256d cd0 = _mm256_unpacklo_pd(c, d), cd1 = _mm256_unpackhi_pd(c, d);
    __m256d lane[4] = {_mm256_permute2f128_pd(ab0, cd0, 0x20), _mm256_permute2f128_pd(ab1, cd1, 0x20),
                       _mm256_permute2f128_pd(ab0, cd0, 0x31), _mm256_permute2f128_pd(ab1, cd1, 0x31)};
    for (int k = 0; k < n; k++)
        _mm256_storeu_pd(out[k], lane[k]);
}

__attribute__((target("avx2"))) unsigned mesh_finish_lanes(const scene *s, uint32_t id, const mesh_hit *const mh[4],
                                                           const double t[4], surface_hit *const h[4], int n)
{
    const object *o = &s->objects[id];
    const mesh *m = s->meshes[o->mesh];
    mesh_hit_lanes hl = mesh_hits_load(m, mh, n);
    v4 p0 = mesh_vertex_lanes(m->positions, hl.ix[0]), p1 = mesh_vertex_lanes(m->positions, hl.ix[1]),
             p2 = mesh_vertex_lanes(m->positions, hl.ix[2]);
    __m256d b1 = _mm256_cvtps_pd(hl.u), b2 = _mm256_cvtps_pd(hl.v);
    __m256d b0 = _mm256_sub_pd(_mm256_sub_pd(_mm256_set1_pd(1.0), b1), b2);
    /* p = (p0 b0 + p1 b1) + p2 b2; its error box from the same products */
    v4 a = {_mm256_mul_pd(p0.x, b0), _mm256_mul_pd(p0.y, b0), _mm256_mul_pd(p0.z, b0)};
    v4 b = {_mm256_mul_pd(p1.x, b1), _mm256_mul_pd(p1.y, b1), _mm256_mul_pd(p1.z, b1)};
    v4 c = {_mm256_mul_pd(p2.x, b2), _mm256_mul_pd(p2.y, b2), _mm256_mul_pd(p2.z, b2)};
    v4 p = {_mm256_add_pd(_mm256_add_pd(a.x, b.x), c.x), _mm256_add_pd(_mm256_add_pd(a.y, b.y), c.y),
                  _mm256_add_pd(_mm256_add_pd(a.z, b.z), c.z)};
    const __m256d sign = _mm256_set1_pd(-0.0), err = _mm256_set1_pd(gamma_nf(7));
#define ABS(x) _mm256_andnot_pd(sign, x)
    v4 e = {_mm256_mul_pd(_mm256_add_pd(_mm256_add_pd(ABS(a.x), ABS(b.x)), ABS(c.x)), err),
                  _mm256_mul_pd(_mm256_add_pd(_mm256_add_pd(ABS(a.y), ABS(b.y)), ABS(c.y)), err),
                  _mm256_mul_pd(_mm256_add_pd(_mm256_add_pd(ABS(a.z), ABS(b.z)), ABS(c.z)), err)};
    /* object_point_to_world's identity: where p and its error sum finite */
    __m256d ps = _mm256_add_pd(_mm256_add_pd(p.x, p.y), p.z), es = _mm256_add_pd(_mm256_add_pd(e.x, e.y), e.z);
    __m256d zero = _mm256_setzero_pd();
    __m256d finite = _mm256_and_pd(_mm256_cmp_pd(_mm256_sub_pd(ps, ps), zero, _CMP_EQ_OQ),
                                   _mm256_cmp_pd(_mm256_sub_pd(es, es), zero, _CMP_EQ_OQ));
    const __m256d own = _mm256_set1_pd(gamma_n(3)), prop = _mm256_set1_pd(gamma_n(3) + 1);
    v4 wp = {_mm256_add_pd(p.x, zero), _mm256_add_pd(p.y, zero), _mm256_add_pd(p.z, zero)};
    v4 we = {_mm256_add_pd(_mm256_mul_pd(own, ABS(p.x)), _mm256_mul_pd(prop, e.x)),
                   _mm256_add_pd(_mm256_mul_pd(own, ABS(p.y)), _mm256_mul_pd(prop, e.y)),
                   _mm256_add_pd(_mm256_mul_pd(own, ABS(p.z)), _mm256_mul_pd(prop, e.z))};
#undef ABS
    /* the normal (p1 - p0) x (p2 - p0) */
    v4 ng = normal_lanes(&o->xf, v4cross(v4sub(p1, p0), v4sub(p2, p0))), ns = ng;
    unsigned turned = 0;
    if (m->normals) {
        v4 na = mesh_vertex_lanes(m->normals, hl.ix[0]), nb = mesh_vertex_lanes(m->normals, hl.ix[1]),
                 nc = mesh_vertex_lanes(m->normals, hl.ix[2]);
        v4 sn = normal_lanes(&o->xf, blend3(na, nb, nc, b0, b1, b2));
        /* a zero interpolated normal leaves ns = ng; else turned to ng's side */
        __m256d some = _mm256_cmp_pd(dot(sn, sn), zero, _CMP_GT_OQ);
        __m256d flip = _mm256_and_pd(some, _mm256_cmp_pd(dot(sn, ng), zero, _CMP_LT_OQ));
        __m256d turn = _mm256_and_pd(flip, sign);
        ns.x = _mm256_blendv_pd(ng.x, _mm256_xor_pd(sn.x, turn), some);
        ns.y = _mm256_blendv_pd(ng.y, _mm256_xor_pd(sn.y, turn), some);
        ns.z = _mm256_blendv_pd(ng.z, _mm256_xor_pd(sn.z, turn), some);
        turned = (unsigned)_mm256_movemask_pd(flip);
    }
    double *slot[4] = {NULL, NULL, NULL, NULL}; /* (set for k < n below; GCC cannot see it with some profiles) */
    for (int k = 0; k < n; k++)
        slot[k] = &h[k]->t;
    __m256d tv = _mm256_loadu_pd(t); /* (lanes from n on: not stored) */
    store_rows(tv, wp.x, wp.y, wp.z, slot, n);
    for (int k = 0; k < n; k++)
        slot[k] += 4;
    store_rows(we.x, we.y, we.z, ng.x, slot, n);
    for (int k = 0; k < n; k++)
        slot[k] += 4;
    store_rows(ng.y, ng.z, ns.x, ns.y, slot, n);
    for (int k = 0; k < n; k++)
        slot[k] += 4;
    store_rows(ns.z, b1, b2, zero, slot, n); /* u = b1, v = b2; the last slot: object and prim, below */
    __m256d bb0 = _mm256_unpacklo_pd(b1, b2), bb1 = _mm256_unpackhi_pd(b1, b2); /* b1 b2 of lanes 0, 2; 1, 3 */
    __m128d bb[4] = {_mm256_castpd256_pd128(bb0), _mm256_castpd256_pd128(bb1), _mm256_extractf128_pd(bb0, 1),
                     _mm256_extractf128_pd(bb1, 1)};
    for (int k = 0; k < n; k++) {
        surface_hit *x = h[k];
        _mm_storeu_pd(&x->b1, bb[k]);
        x->object = id;
        x->prim = mh[k]->prim;
        x->part = 0;
        x->flat = x->open = false;
        x->ns_turned = turned >> k & 1;
    }
    return ~(unsigned)_mm256_movemask_pd(finite) & ((1u << n) - 1);
}
#else
unsigned mesh_finish_lanes(const scene *s, uint32_t id, const mesh_hit *const mh[4], const double t[4],
                           surface_hit *const h[4], int n)
{
    (void)s, (void)id, (void)mh, (void)t, (void)h;
    return (1u << n) - 1; /* never served: mesh_finish_lanes_serve */
}
#endif

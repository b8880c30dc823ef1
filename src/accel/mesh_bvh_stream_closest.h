/* mesh_bvh_stream_closest.h - closest hits of a stream of incoherent rays
 * (private to src/accel), part 1: the rays' setup done for 16 rays at a
 * time in vector lanes (usability, 1/d, the fused slab test's o/d and
 * slack, Woop's shear), and a lane through the single-ray traversal
 * (closest8_body) with its constants already made. The setup and the call
 * around it are about a fifth of a diffuse ray's instructions in the
 * single-ray query (bench/README.md, "Streams (issue 18, session 5)").
 * Part 2, the 16 rays' shared descent of the tree's first levels, is
 * mesh_bvh_stream_hybrid.h. Inlined into mesh_bvh_stream_closest.c (AVX2)
 * and mesh_bvh_stream_closest_avx512.c.
 *
 * The answers are the single-ray query's, bit for bit: each lane computes
 * what ray8_setup_direct, fused_setup and woop_axes compute, in the same
 * operations (divisions and products round the same in any lane), and the
 * traversal is closest8_body itself. */
#ifndef PRISM_MESH_BVH_STREAM_CLOSEST_H
#define PRISM_MESH_BVH_STREAM_CLOSEST_H

#include "mesh_bvh_packet.h"
#include "mesh_bvh_traverse8.h"

#ifdef MBVH_HAVE_AVX2_PATH
#define SC_LANES 16
#define NOINLINE __attribute__((noinline))

/* The per-ray constants of SC_LANES rays, one array per quantity. */
typedef struct {
    _Alignas(64) float o[3][SC_LANES], d[3][SC_LANES], tn[SC_LANES], tf[SC_LANES];
    _Alignas(64) float rv[3][SC_LANES], pv[3][SC_LANES], slack[SC_LANES];
    _Alignas(64) float sx[SC_LANES], sy[SC_LANES], sz[SC_LANES], okx[SC_LANES], oky[SC_LANES], okz[SC_LANES];
    _Alignas(64) int32_t usable[SC_LANES], fused[SC_LANES], negs[SC_LANES], kx[SC_LANES], ky[SC_LANES],
        kz[SC_LANES];
} sc_rays;

/* n (<= SC_LANES) records into the lanes; lanes n.. get a zero direction,
 * which makes them unusable. */
static AVX2_FN ALWAYS_INLINE void sc_load(sc_rays *S, const float *rec, int n)
{
    for (int i = 0; i < SC_LANES; i++) {
        const float *r = rec + 8 * (i < n ? i : 0);
        float keep = i < n ? 1.0f : 0.0f;
        for (int a = 0; a < 3; a++) {
            S->o[a][i] = r[a];
            S->d[a][i] = r[4 + a] * keep;
        }
        S->tn[i] = r[3];
        S->tf[i] = r[7];
    }
}

/* Each lane as ray8_setup_direct (ray_usable), fused_setup and woop_axes
 * decide and compute it, in GCC's generic vectors of SC_LANES floats (one
 * 512-bit register under AVX-512, two 256-bit ones under AVX2): the same
 * IEEE operations lane by lane, selects by masks where they branch. */
/* SC_VW: lanes per generic vector, 16 for the AVX-512 compilation, 8 for
 * AVX2 (set by the including file; 16-lane vectors split badly on AVX2). */
#ifndef SC_VW
#define SC_VW SC_LANES
#endif
typedef float sc_vf __attribute__((vector_size(4 * SC_VW)));
typedef int32_t sc_vi __attribute__((vector_size(4 * SC_VW)));

/* Macros, not functions: a 64-byte vector returned by value has no AVX2 ABI. */
#define sc_sel(m, a, b) ((sc_vf)(((sc_vi)(a) & (m)) | ((sc_vi)(b) & ~(m))))
#define sc_seli(m, a, b) (((a) & (m)) | ((b) & ~(m)))
#define sc_abs(v) ((sc_vf)((sc_vi)(v) & 0x7fffffff))
#define sc_max(a, b) sc_sel((a) > (b), (a), (b))

static AVX2_FN ALWAYS_INLINE void sc_setup_part(sc_rays *S, int h, float fused_slack_max)
{
#define LD(p) (*(const sc_vf *)(const void *)((p) + h))
#define ST(p, v) (*(sc_vf *)(void *)((p) + h) = (v))
#define STI(p, v) (*(sc_vi *)(void *)((p) + h) = (v))
    const sc_vf ox = LD(S->o[0]), oy = LD(S->o[1]), oz = LD(S->o[2]);
    const sc_vf dx = LD(S->d[0]), dy = LD(S->d[1]), dz = LD(S->d[2]);
    const sc_vf zero = {0}, one = zero + 1.0f;
    /* ray_usable: x - x is 0 exactly when x is finite */
    sc_vf chk = ((ox - ox) + (dx - dx)) + ((oy - oy) + (dy - dy)) + ((oz - oz) + (dz - dz));
    sc_vi usable = (chk == zero) & (LD(S->tn) <= LD(S->tf)) & ~((dx == zero) & (dy == zero) & (dz == zero));
    sc_vf rx = one / dx, ry = one / dy, rz = one / dz;
    sc_vf px = ox * rx, py = oy * ry, pz = oz * rz;
    /* fused_setup */
    sc_vf fchk = ((px - px) + (rx - rx)) + ((py - py) + (ry - ry)) + ((pz - pz) + (rz - rz));
    sc_vf slack = (zero + 3.0f) * (sc_max(sc_max(sc_abs(px), sc_abs(py)), sc_abs(pz)) * 0x1p-23f);
    sc_vf ax = sc_abs(dx), ay = sc_abs(dy), az = sc_abs(dz);
    sc_vf dmax = sc_max(sc_max(ax, ay), az);
    sc_vi fused = (fchk == zero) & (slack * dmax <= fused_slack_max);
    /* woop_axes: kz the axis of the largest |d| (its table as masks) */
    sc_vi b0 = ax > ay, b1 = ax > az, b2 = ay > az;
    sc_vi z0 = b0 & b1, z1 = ~b0 & b2 & ~z0, z2 = ~(z0 | z1);
    sc_vf dkz = sc_sel(z0, dx, sc_sel(z1, dy, dz));
    sc_vi flip = dkz < zero;
    /* (kx, ky) = (k1, k2) = next axes after kz, swapped when flip */
    sc_vf d1 = sc_sel(z0, dy, sc_sel(z1, dz, dx)), d2 = sc_sel(z0, dz, sc_sel(z1, dx, dy));
    sc_vf o1 = sc_sel(z0, oy, sc_sel(z1, oz, ox)), o2 = sc_sel(z0, oz, sc_sel(z1, ox, oy));
    const sc_vi izero = {0};
    sc_vi kz = sc_seli(z0, izero, sc_seli(z1, izero + 1, izero + 2));
    sc_vi k1 = sc_seli(z2, izero, kz + 1), k2 = sc_seli(z1, izero, k1 + 1);
    ST(S->sx, sc_sel(flip, d2, d1) / dkz);
    ST(S->sy, sc_sel(flip, d1, d2) / dkz);
    ST(S->sz, one / dkz);
    ST(S->okx, sc_sel(flip, o2, o1));
    ST(S->oky, sc_sel(flip, o1, o2));
    ST(S->okz, sc_sel(z0, ox, sc_sel(z1, oy, oz)));
    STI(S->kx, sc_seli(flip, k2, k1));
    STI(S->ky, sc_seli(flip, k1, k2));
    STI(S->kz, kz);
    ST(S->rv[0], rx), ST(S->rv[1], ry), ST(S->rv[2], rz);
    ST(S->pv[0], px), ST(S->pv[1], py), ST(S->pv[2], pz);
    ST(S->slack, slack);
    STI(S->usable, usable);
    STI(S->fused, fused);
    /* the sign bits of d, as _mm_movemask_ps (-0 counts as negative) */
    const sc_vi sx_ = (sc_vi)dx, sy_ = (sc_vi)dy, sz_ = (sc_vi)dz;
    STI(S->negs, ((sx_ >> 31) & 1) | ((sy_ >> 31) & 2) | ((sz_ >> 31) & 4));
#undef LD
#undef ST
#undef STI
}
#undef sc_sel
#undef sc_seli
#undef sc_abs
#undef sc_max

static AVX2_FN ALWAYS_INLINE void sc_setup(sc_rays *S, float fused_slack_max)
{
    for (int h = 0; h < SC_LANES; h += SC_VW)
        sc_setup_part(S, h, fused_slack_max);
}

/* Lane i's tray and tray8, as ray8_setup_direct, fused_setup (when fused)
 * and woop8_setup leave them. */
static AVX2_FN ALWAYS_INLINE void sc_tray(const sc_rays *S, int i, tray *r, tray8 *q)
{
    /* written out, not as a loop over the axes: so the tray8 stays in
     * registers through the traversal, as in closest8_query */
    q->org[0] = _mm256_set1_ps(S->o[0][i]);
    q->org[1] = _mm256_set1_ps(S->o[1][i]);
    q->org[2] = _mm256_set1_ps(S->o[2][i]);
    q->rdir[0] = _mm256_set1_ps(S->rv[0][i]);
    q->rdir[1] = _mm256_set1_ps(S->rv[1][i]);
    q->rdir[2] = _mm256_set1_ps(S->rv[2][i]);
    q->ordir[0] = _mm256_set1_ps(S->pv[0][i]);
    q->ordir[1] = _mm256_set1_ps(S->pv[1][i]);
    q->ordir[2] = _mm256_set1_ps(S->pv[2][i]);
    q->slack = _mm256_set1_ps(S->slack[i]);
    q->tnear = _mm256_set1_ps(S->tn[i]);
    plane_rows(S->negs[i], sizeof(float) * MBVH_WIDTH8, q->near_, q->far_);
    q->sx = _mm256_set1_ps(S->sx[i]);
    q->sy = _mm256_set1_ps(S->sy[i]);
    q->sz = _mm256_set1_ps(S->sz[i]);
    q->okx = _mm256_set1_ps(S->okx[i]);
    q->oky = _mm256_set1_ps(S->oky[i]);
    q->okz = _mm256_set1_ps(S->okz[i]);
    r->tnear = _mm_set1_ps(S->tn[i]);
    r->ko[0] = (size_t)S->kx[i] * sizeof(float) * MBVH_WIDTH;
    r->ko[1] = (size_t)S->ky[i] * sizeof(float) * MBVH_WIDTH;
    r->ko[2] = (size_t)S->kz[i] * sizeof(float) * MBVH_WIDTH;
    r->woop_ready = 1;
    r->o = r->d = NULL; /* read only by woop_axes, which is done */
}

static AVX2_FN ALWAYS_INLINE void sc_write(mesh_hit_record *out, int hit, const mesh_hit *h)
{
    out->t = hit ? h->t : INFINITY;
    out->prim = hit ? h->prim : 0xffffffffu;
}

/* Lane i through the single-ray traversal. Not inlined into the stream's
 * loop: the loop's own live values would crowd the traversal's registers
 * (inlined, the stream ran 4% slower than single rays). */
static AVX2_FN NOINLINE int sc_trace(const mesh_bvh *bvh, const sc_rays *S, int i, mesh_hit *h)
{
    tray r;
    tray8 q;
    sc_tray(S, i, &r, &q);
    return S->fused[i] ? closest8_body(bvh, &r, &q, 1, S->tn[i], S->tf[i], h, 0, 0, 0, bvh->root, NULL)
                       : closest8_body(bvh, &r, &q, 0, S->tn[i], S->tf[i], h, 0, 0, 0, bvh->root, NULL);
}

#endif

#endif

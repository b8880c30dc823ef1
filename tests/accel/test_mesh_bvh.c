/* test_mesh_bvh.c - the triangle BVH kernel (accel/mesh_bvh.h): closest hits
 * against brute force, watertightness of closed meshes from inside, any-hit
 * against closest-hit, SBVH against plain builds, the filter contract,
 * degenerate rays, the memory bound, and builds on 1-3 threads. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "accel/kernel_triangle.h"
#include "accel/mesh_bvh.h"
#include "prism.h"

#include "accel_fixtures.h"

/* Subdivided icosahedron projected on the unit sphere: closed, every edge shared
 * by exactly two triangles, vertices shared (no duplicates). */
static soup icosphere(int levels)
{
    const double t = (1 + sqrt(5.0)) / 2;
    double v0[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                        {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    uint32_t f0[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                          {11, 10, 2}, {10, 7, 6}, {7, 1, 8},   {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                          {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    size_t cap_v = 12, nt = 20;
    for (int l = 0; l < levels; l++) {
        cap_v += nt * 3 / 2;
        nt *= 4;
    }
    double *pv = malloc(cap_v * 3 * sizeof(double));
    uint32_t *f = malloc(nt * 3 * sizeof(uint32_t));
    memcpy(pv, v0, sizeof v0);
    memcpy(f, f0, sizeof f0);
    size_t n_v = 12, n_f = 20;
    for (int l = 0; l < levels; l++) {
        /* Midpoint cache: edge (a,b) with a<b -> vertex, linear search is fine at this size. */
        size_t n_e = 0, cap_e = n_f * 3;
        uint32_t(*edges)[3] = malloc(cap_e * sizeof *edges);
        uint32_t *nf = malloc(n_f * 12 * sizeof(uint32_t));
        for (size_t i = 0; i < n_f; i++) {
            uint32_t m[3];
            for (int k = 0; k < 3; k++) {
                uint32_t a = f[3 * i + k], b = f[3 * i + (k + 1) % 3];
                uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
                size_t e;
                for (e = 0; e < n_e; e++)
                    if (edges[e][0] == lo && edges[e][1] == hi)
                        break;
                if (e == n_e) {
                    for (int c = 0; c < 3; c++)
                        pv[3 * n_v + c] = 0.5 * (pv[3 * a + c] + pv[3 * b + c]);
                    edges[n_e][0] = lo;
                    edges[n_e][1] = hi;
                    edges[n_e][2] = (uint32_t)n_v++;
                    n_e++;
                }
                m[k] = edges[e][2];
            }
            uint32_t a = f[3 * i], b = f[3 * i + 1], c = f[3 * i + 2];
            uint32_t q[12] = {a, m[0], m[2], b, m[1], m[0], c, m[2], m[1], m[0], m[1], m[2]};
            memcpy(nf + 12 * i, q, sizeof q);
        }
        free(edges);
        free(f);
        f = nf;
        n_f *= 4;
    }
    soup s = {malloc(n_v * 3 * sizeof(float)), f, n_v, n_f};
    for (size_t i = 0; i < n_v; i++) {
        double *p = pv + 3 * i, len = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        for (int c = 0; c < 3; c++)
            s.pos[3 * i + c] = (float)(p[c] / len);
    }
    free(pv);
    return s;
}

/* Cube [-1,1]^3 with each face an n x n grid of quads split into two
 * triangles; grid vertices shared along face seams. */
static soup grid_cube(int n)
{
    size_t nv_max = (size_t)6 * (n + 1) * (n + 1);
    soup s = {malloc(nv_max * 3 * sizeof(float)), malloc((size_t)6 * n * n * 6 * sizeof(uint32_t)), 0, 0};
    for (int face = 0; face < 6; face++) {
        int ax = face / 2;
        float side = face % 2 ? 1.0f : -1.0f;
        int u = (ax + 1) % 3, v = (ax + 2) % 3;
        uint32_t id[64][64];
        for (int i = 0; i <= n; i++)
            for (int j = 0; j <= n; j++) {
                float p[3];
                p[ax] = side;
                p[u] = -1 + 2.0f * (float)i / (float)n;
                p[v] = -1 + 2.0f * (float)j / (float)n;
                /* Reuse a vertex already made on another face (exact float match). */
                size_t k;
                for (k = 0; k < s.nv; k++)
                    if (s.pos[3 * k] == p[0] && s.pos[3 * k + 1] == p[1] && s.pos[3 * k + 2] == p[2])
                        break;
                if (k == s.nv) {
                    memcpy(s.pos + 3 * k, p, sizeof p);
                    s.nv++;
                }
                id[i][j] = (uint32_t)k;
            }
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                uint32_t q[6] = {id[i][j], id[i + 1][j], id[i + 1][j + 1], id[i][j], id[i + 1][j + 1], id[i][j + 1]};
                memcpy(s.idx + 3 * s.nt, q, sizeof q);
                s.nt += 2;
            }
    }
    return s;
}

/* The kernel a test runs on, its cmocka state: 4 = 4-wide nodes (SSE2),
 * 8 = 8-wide nodes in their best compilation (AVX-512VL where the CPU has
 * it), 80 = 8-wide nodes in their AVX2 compilation. Every test runs once per
 * kernel the CPU supports. */
static int kernel_of(void **state) { return state && *state ? *(int *)*state : 0; }
static int width_of(void **state) { return kernel_of(state) == 80 ? 8 : kernel_of(state); }
static int no512_of(void **state) { return kernel_of(state) == 80; }

static mesh_bvh *build_w(const soup *s, int spatial, void **state)
{
    mesh_bvh_options o = {spatial, 2, no512_of(state)};
    prism_status st = PRISM_ERR_IO;
    mesh_bvh *b = mesh_bvh_build_width(s->pos, s->nv, s->idx, s->nt, &o, width_of(state), &st);
    assert_non_null(b);
    assert_int_equal(st, PRISM_OK);
    assert_int_equal(mesh_bvh_width(b), width_of(state));
    assert_true(mesh_bvh_uses_avx512(b) == (width_of(state) == 8 && !no512_of(state) && mesh_bvh_have_avx512()));
    return b;
}

#define build(s, spatial) build_w((s), (spatial), state)

/* Brute force over the kernel's own triangle test, keeping the least (t, prim). */
static bool brute(const soup *s, const float o[3], const float d[3], float tnear, float tfar, mesh_hit *best)
{
    bool found = false;
    for (size_t t = 0; t < s->nt; t++) {
        mesh_hit h;
        const uint32_t *ix = s->idx + 3 * t;
        if (kernel_triangle(s->pos + 3 * ix[0], s->pos + 3 * ix[1], s->pos + 3 * ix[2], o, d, tnear, tfar, &h) &&
            (!found || h.t < best->t)) {
            *best = h;
            best->prim = (uint32_t)t;
            found = true;
        }
    }
    return found;
}

/* Independent reference: double-precision Moller-Trumbore. */
static bool brute_double(const soup *s, const float o[3], const float d[3], double *t_out)
{
    bool found = false;
    for (size_t t = 0; t < s->nt; t++) {
        const uint32_t *ix = s->idx + 3 * t;
        const float *A = s->pos + 3 * ix[0], *B = s->pos + 3 * ix[1], *C = s->pos + 3 * ix[2];
        double e1[3], e2[3], tv[3], p[3], q[3];
        for (int k = 0; k < 3; k++) {
            e1[k] = B[k] - A[k];
            e2[k] = C[k] - A[k];
            tv[k] = o[k] - A[k];
        }
        p[0] = d[1] * e2[2] - d[2] * e2[1];
        p[1] = d[2] * e2[0] - d[0] * e2[2];
        p[2] = d[0] * e2[1] - d[1] * e2[0];
        double det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
        if (det == 0)
            continue;
        double u = (tv[0] * p[0] + tv[1] * p[1] + tv[2] * p[2]) / det;
        q[0] = tv[1] * e1[2] - tv[2] * e1[1];
        q[1] = tv[2] * e1[0] - tv[0] * e1[2];
        q[2] = tv[0] * e1[1] - tv[1] * e1[0];
        double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
        double tt = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
        if (u < 0 || v < 0 || u + v > 1 || tt < 0)
            continue;
        if (!found || tt < *t_out)
            *t_out = tt;
        found = true;
    }
    return found;
}

static void random_ray(rng *r, float o[3], float d[3])
{
    /* Origins in a box around the unit cube, aimed at a point inside it. */
    for (int a = 0; a < 3; a++) {
        o[a] = (float)(rnd(r) * 3 - 1);
        d[a] = (float)(rnd(r) - o[a]);
    }
}

/* Closest hit as brute force's (same t, same least triangle) and any-hit on
 * the same side; returns whether brute force hit, with both answers in h, g. */
static bool agrees_with_brute_force(const mesh_bvh *b, const soup *s, const float o[3], const float d[3], float tfar,
                                    mesh_hit *h, mesh_hit *g)
{
    bool bh = mesh_bvh_intersect(b, o, d, 0, tfar, h);
    bool bg = brute(s, o, d, 0, tfar, g);
    assert_int_equal(bh, bg);
    assert_int_equal(mesh_bvh_occluded(b, o, d, 0, tfar, NULL, NULL), bg);
    if (bh) {
        assert_true(h->t == g->t);
        assert_int_equal(h->prim, g->prim);
    }
    return bg;
}

/* ---- tests ---- */

static void test_closest_hit_matches_brute_force_exactly(void **state)
{
    soup s = random_soup(3000, 1);
    mesh_bvh *b = build(&s, 0);
    rng r = {7};
    int hits = 0;
    for (int i = 0; i < 4000; i++) {
        float o[3], d[3];
        random_ray(&r, o, d);
        mesh_hit h, g;
        bool bh = mesh_bvh_intersect(b, o, d, 0, INFINITY, &h);
        bool bg = brute(&s, o, d, 0, INFINITY, &g);
        assert_int_equal(bh, bg);
        if (bh) {
            /* Same arithmetic, so the same float t and the same (least) triangle. */
            assert_true(h.t == g.t);
            assert_int_equal(h.prim, g.prim);
            assert_true(h.u == g.u && h.v == g.v);
            hits++;
        }
    }
    /* Rays aim into a cube holding 3000 triangles: most must hit, or the test tests nothing. */
    assert_true(hits > 1000);
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_closest_hit_t_matches_double_reference_within_1e4(void **state)
{
    soup s = random_soup(2000, 2);
    mesh_bvh *b = build(&s, 0);
    rng r = {11};
    for (int i = 0; i < 3000; i++) {
        float o[3], d[3];
        random_ray(&r, o, d);
        mesh_hit h;
        double t = 0;
        bool bh = mesh_bvh_intersect(b, o, d, 0, INFINITY, &h);
        bool bd = brute_double(&s, o, d, &t);
        /* Random rays graze an edge with probability ~1e-7: hit/miss must agree. */
        assert_int_equal(bh, bd);
        /* rays.md tolerance: |t_a - t_b| <= 1e-4 * max(1, |t_b|). */
        if (bh)
            assert_true(fabs(h.t - t) <= 1e-4 * fmax(1.0, fabs(t)));
    }
    mesh_bvh_free(b);
    soup_free(&s);
}

/* The 8-wide kernel takes a fused-multiply-add slab test whose rounding
 * slack grows with |o / d|, and the plain test where that slack is large or
 * 1/d infinite: rays from 10^2 away take the first, rays along an axis and
 * every ray at a mesh moved 10^4 away the second. Every answer must be the
 * brute-force one, bit for bit. (That the slack is needed at all is shown by
 * the leak tests below: without it rays from inside escape.) */
static void test_far_origins_and_near_parallel_rays_match_brute_force(void **state)
{
    static const float tiny[] = {0.0f, 1e-3f, 1e-8f, 1e-20f, 1e-38f};
    for (int far_mesh = 0; far_mesh < 2; far_mesh++) {
        soup s = random_soup(2000, 5);
        float shift = far_mesh ? 1e4f : 0.0f;
        for (size_t i = 0; i < 3 * s.nv; i++)
            s.pos[i] += shift;
        mesh_bvh *b = build(&s, 0);
        rng r = {17};
        int hits = 0;
        for (int i = 0; i < 6000; i++) {
            float o[3], d[3], aim[3];
            for (int a = 0; a < 3; a++)
                aim[a] = shift + (float)rnd(&r);
            int kind = i % 3;
            if (kind < 2) {
                /* From 10^2 or 10^4 away (kind 0, 1), aimed into the cube. */
                double u[3], len = 0, dist = kind ? 1e4 : 1e2;
                for (int a = 0; a < 3; a++) {
                    u[a] = rnd(&r) * 2 - 1;
                    len += u[a] * u[a];
                }
                len = sqrt(len);
                for (int a = 0; a < 3; a++) {
                    o[a] = (float)(shift + 0.5 + dist * u[a] / len);
                    d[a] = aim[a] - o[a];
                }
            } else {
                /* Along an axis, with the other components zero or tiny. */
                int ax = (int)(rnd(&r) * 3) % 3;
                for (int a = 0; a < 3; a++) {
                    o[a] = aim[a];
                    d[a] = tiny[(int)(rnd(&r) * 5) % 5] * (rnd(&r) < 0.5 ? -1.0f : 1.0f);
                }
                o[ax] = shift + (rnd(&r) < 0.5 ? -2.0f : 3.0f);
                d[ax] = o[ax] < shift ? 1.0f : -1.0f;
            }
            mesh_hit h, g;
            hits += agrees_with_brute_force(b, &s, o, d, INFINITY, &h, &g);
        }
        /* Most rays are aimed into the cube of triangles. */
        assert_true(hits > 2000);
        mesh_bvh_free(b);
        soup_free(&s);
    }
}

static void test_tfar_and_tnear_limit_hits(void **state)
{
    soup s = random_soup(1500, 3);
    mesh_bvh *b = build(&s, 0);
    rng r = {13};
    for (int i = 0; i < 2000; i++) {
        float o[3], d[3];
        random_ray(&r, o, d);
        float tn = (float)(0.5 * rnd(&r)), tf = tn + (float)rnd(&r);
        mesh_hit h = {0}, g = {0};
        bool bh = mesh_bvh_intersect(b, o, d, tn, tf, &h);
        bool bg = brute(&s, o, d, tn, tf, &g);
        assert_int_equal(bh, bg);
        if (bh) {
            assert_true(h.t == g.t && h.t >= tn && h.t <= tf);
            assert_int_equal(h.prim, g.prim);
        }
        assert_int_equal(mesh_bvh_occluded(b, o, d, tn, tf, NULL, NULL), bh);
    }
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_any_hit_agrees_with_closest_hit(void **state)
{
    soup s = random_soup(3000, 4);
    mesh_bvh *b = build(&s, 0);
    rng r = {17};
    int hits = 0, misses = 0;
    for (int i = 0; i < 5000; i++) {
        float o[3], d[3];
        random_ray(&r, o, d);
        mesh_hit h;
        bool c = mesh_bvh_intersect(b, o, d, 0, INFINITY, &h);
        assert_int_equal(mesh_bvh_occluded(b, o, d, 0, INFINITY, NULL, NULL), c);
        hits += c;
        misses += !c;
    }
    assert_true(hits > 0 && misses > 0);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Eight slabs of triangles along x, far apart, so the top of the tree
 * splits them apart. Two triangles at opposite corners of each slab make its
 * box span y, z in [-3, 3], so a ray along the x axis enters all eight (the
 * 8-wide kernel sorts three to eight children hit at once with a network, and
 * any-hit packs them with a table), while 18 small triangles near the axis
 * are hit only now and then: the answer may lie in any slab, the farthest
 * included. Rays from both ends, some stopped by t_far; every answer must be
 * brute force's, bit for bit, and any-hit must agree with it. */
static void test_rays_through_every_child_of_a_node_match_brute_force(void **state)
{
    enum { SLABS = 8, PER_SLAB = 20 };
    soup s = {malloc(9 * SLABS * PER_SLAB * sizeof(float)), malloc(3 * SLABS * PER_SLAB * sizeof(uint32_t)),
              3 * SLABS * PER_SLAB, SLABS * PER_SLAB};
    rng r = {31};
    for (size_t t = 0; t < s.nt; t++) {
        float x0 = (float)(t / PER_SLAB), *v = s.pos + 9 * t;
        int j = (int)(t % PER_SLAB);
        if (j < 2) { /* the corners (3, 3) and (-3, -3) */
            float c = j ? -3.0f : 3.0f, e = j ? 0.2f : -0.2f;
            const float corner[9] = {x0, c, c, x0 + 0.4f, c + e, c, x0, c, c + e};
            memcpy(v, corner, sizeof corner);
        } else {
            float x = x0 + (float)(rnd(&r) * 0.4), y = (float)(rnd(&r) - 0.5), z = (float)(rnd(&r) - 0.5);
            const float small[9] = {x, y, z, x + 0.01f, y + 0.1f, z, x, y, z + 0.1f};
            memcpy(v, small, sizeof small);
        }
        for (int k = 0; k < 3; k++)
            s.idx[3 * t + k] = (uint32_t)(3 * t + k);
    }
    mesh_bvh *b = build(&s, 0);
    int hits = 0, misses = 0, far_slab_hits = 0;
    for (int i = 0; i < 20000; i++) {
        int backwards = i & 1;
        float o[3] = {backwards ? 9.0f : -1.0f, (float)(rnd(&r) - 0.5), (float)(rnd(&r) - 0.5)};
        float d[3] = {backwards ? -1.0f : 1.0f, (float)((rnd(&r) - 0.5) * 0.02), (float)((rnd(&r) - 0.5) * 0.02)};
        float tfar = (i & 2) ? (float)(rnd(&r) * 10) : INFINITY;
        mesh_hit h, g;
        bool bg = agrees_with_brute_force(b, &s, o, d, tfar, &h, &g);
        if (bg) {
            assert_true(h.u == g.u && h.v == g.v);
            far_slab_hits += (int)(g.prim / PER_SLAB) == (backwards ? 0 : SLABS - 1);
        }
        hits += bg;
        misses += !bg;
    }
    /* Answers in every part of the row, the farthest slab among them. */
    assert_true(hits > 2000 && misses > 2000 && far_slab_hits > 50);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* 1M rays from inside a closed mesh: a quarter random, a quarter through
 * vertices, half through points on edges (where rounding decides). None may
 * escape, for closest- and any-hit. */
static void check_closed(void **state, const soup *s, double inner_radius, int n_rays, int spatial)
{
    mesh_bvh *b = build(s, spatial);
    rng r = {23 + (uint64_t)spatial};
    int misses = 0, occ_misses = 0;
    for (int i = 0; i < n_rays; i++) {
        float o[3], d[3], target[3];
        for (int a = 0; a < 3; a++)
            o[a] = (float)((rnd(&r) * 2 - 1) * inner_radius / sqrt(3.0));
        int kind = i % 4;
        size_t t = (size_t)(rnd(&r) * (double)s->nt) % s->nt;
        const uint32_t *ix = s->idx + 3 * t;
        if (kind == 0) {
            for (int a = 0; a < 3; a++)
                target[a] = (float)(rnd(&r) * 2 - 1);
        } else if (kind == 1) {
            memcpy(target, s->pos + 3 * ix[i % 3], sizeof target);
        } else {
            const float *p = s->pos + 3 * ix[i % 3], *q = s->pos + 3 * ix[(i + 1) % 3];
            float w = (float)rnd(&r);
            for (int a = 0; a < 3; a++)
                target[a] = p[a] + w * (q[a] - p[a]);
        }
        for (int a = 0; a < 3; a++)
            d[a] = target[a] - o[a];
        if (d[0] == 0 && d[1] == 0 && d[2] == 0)
            d[0] = 1;
        mesh_hit h;
        misses += !mesh_bvh_intersect(b, o, d, 0, INFINITY, &h);
        occ_misses += !mesh_bvh_occluded(b, o, d, 0, INFINITY, NULL, NULL);
    }
    if (misses || occ_misses)
        fprintf(stderr, "closed mesh: %d closest-hit and %d any-hit misses of %d\n", misses, occ_misses, n_rays);
    assert_int_equal(misses, 0);
    assert_int_equal(occ_misses, 0);
    mesh_bvh_free(b);
}

static void test_icosphere_from_inside_has_no_leaks(void **state)
{
    soup s = icosphere(3); /* 1280 triangles */
    assert_int_equal(s.nt, 1280);
    /* The inscribed radius of the polyhedron is > 0.98; origins stay within 0.9. */
    check_closed(state, &s, 0.9, 1000000, 0);
    soup_free(&s);
}

static void test_grid_cube_from_inside_has_no_leaks_with_spatial_splits(void **state)
{
    soup s = grid_cube(8); /* 768 triangles, axis-aligned shared edges */
    check_closed(state, &s, 0.99, 500000, 0);
    check_closed(state, &s, 0.99, 500000, 1);
    soup_free(&s);
}

/* Long thin diagonal triangles force spatial splits. */
static soup slivers(size_t n, uint64_t seed)
{
    rng r = {seed};
    soup s = {malloc(9 * n * sizeof(float)), malloc(3 * n * sizeof(uint32_t)), 3 * n, n};
    for (size_t t = 0; t < n; t++) {
        double a[3], c[3];
        for (int k = 0; k < 3; k++) {
            a[k] = rnd(&r);
            c[k] = rnd(&r);
        }
        double off[3] = {0.02 * rnd(&r), 0.02 * rnd(&r), 0.02 * rnd(&r)};
        for (int k = 0; k < 3; k++) {
            s.pos[9 * t + k] = (float)a[k];
            s.pos[9 * t + 3 + k] = (float)c[k];
            s.pos[9 * t + 6 + k] = (float)(a[k] + off[k]);
        }
        for (int v = 0; v < 3; v++)
            s.idx[3 * t + v] = (uint32_t)(3 * t + v);
    }
    return s;
}

/* a's triangles, then b's (both freed). */
static soup soup_cat(soup a, soup b)
{
    soup s = {malloc(3 * (a.nv + b.nv) * sizeof(float)), malloc(3 * (a.nt + b.nt) * sizeof(uint32_t)), a.nv + b.nv,
              a.nt + b.nt};
    memcpy(s.pos, a.pos, 3 * a.nv * sizeof(float));
    memcpy(s.pos + 3 * a.nv, b.pos, 3 * b.nv * sizeof(float));
    memcpy(s.idx, a.idx, 3 * a.nt * sizeof(uint32_t));
    for (size_t i = 0; i < 3 * b.nt; i++)
        s.idx[3 * a.nt + i] = b.idx[i] + (uint32_t)a.nv;
    soup_free(&a);
    soup_free(&b);
    return s;
}

static void test_spatial_split_build_gives_same_hits_as_plain_build(void **state)
{
    soup s = soup_cat(slivers(300, 5), random_soup(3000, 5));
    mesh_bvh *plain = build(&s, 0), *sbvh = build(&s, 1);
    prism_accel_stats ps, ss;
    mesh_bvh_stats(plain, &ps);
    mesh_bvh_stats(sbvh, &ss);
    assert_int_equal(ps.n_references, s.nt);
    /* Slivers spanning the cube among small triangles: the SBVH must split
     * some references. */
    assert_true(ss.n_references > s.nt);
    rng r = {29};
    for (int i = 0; i < 5000; i++) {
        float o[3], d[3];
        random_ray(&r, o, d);
        mesh_hit a, b;
        bool ha = mesh_bvh_intersect(plain, o, d, 0, INFINITY, &a);
        bool hb = mesh_bvh_intersect(sbvh, o, d, 0, INFINITY, &b);
        assert_int_equal(ha, hb);
        /* Ties resolve to the least triangle index in both, so answers are identical. */
        if (ha) {
            assert_true(a.t == b.t);
            assert_int_equal(a.prim, b.prim);
        }
        assert_int_equal(mesh_bvh_occluded(sbvh, o, d, 0, INFINITY, NULL, NULL), ha);
    }
    mesh_bvh_free(plain);
    mesh_bvh_free(sbvh);
    soup_free(&s);
}

typedef struct {
    unsigned *count; /* calls per triangle */
    uint32_t stop_at; /* accept this triangle, ~0 = accept none */
    int calls;
} filter_state;

static bool count_filter(void *ctx, const mesh_hit *h)
{
    filter_state *f = ctx;
    f->count[h->prim]++;
    f->calls++;
    return h->prim == f->stop_at;
}

static void check_filter(void **state, int spatial)
{
    soup s = soup_cat(slivers(1000, 6), random_soup(3000, 6));
    mesh_bvh *b = build(&s, spatial);
    prism_accel_stats st;
    mesh_bvh_stats(b, &st);
    /* With spatial splits some triangles sit in several leaves. */
    assert_true(spatial ? st.n_references > s.nt : st.n_references == s.nt);
    rng r = {31};
    unsigned *count = calloc(s.nt, sizeof *count);
    int total = 0;
    for (int i = 0; i < 500; i++) {
        float o[3], d[3];
        random_ray(&r, o, d);
        memset(count, 0, s.nt * sizeof *count);
        filter_state f = {count, 0xffffffffu, 0};
        /* A filter that rejects everything sees every triangle on the ray once. */
        assert_false(mesh_bvh_occluded(b, o, d, 0, INFINITY, count_filter, &f));
        int expected = 0;
        for (size_t t = 0; t < s.nt; t++) {
            mesh_hit h;
            const uint32_t *ix = s.idx + 3 * t;
            bool hit = kernel_triangle(s.pos + 3 * ix[0], s.pos + 3 * ix[1], s.pos + 3 * ix[2], o, d, 0, INFINITY, &h);
            expected += hit;
            assert_true(count[t] <= 1);
            assert_int_equal(count[t], hit ? 1u : 0u);
        }
        assert_int_equal(f.calls, expected);
        total += expected;
        /* Accepting one of them makes the ray occluded. */
        for (size_t t = 0; t < s.nt && expected; t++)
            if (count[t]) {
                filter_state g = {count, (uint32_t)t, 0};
                memset(count, 0, s.nt * sizeof *count);
                assert_true(mesh_bvh_occluded(b, o, d, 0, INFINITY, count_filter, &g));
                break;
            }
    }
    assert_true(total > 500); /* slivers crossing the cube: rays meet several each */
    free(count);
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_filter_called_once_per_triangle_plain(void **state)
{
    check_filter(state, 0);
}

static void test_filter_called_once_per_triangle_with_spatial_splits(void **state)
{
    check_filter(state, 1);
}

static void test_nan_inf_and_zero_rays_neither_crash_nor_hit(void **state)
{
    soup s = random_soup(500, 8);
    mesh_bvh *b = build(&s, 0);
    const float bad[][3] = {{NAN, 0, 0}, {INFINITY, 0, 0}, {0, -INFINITY, 0}, {0, 0, NAN}};
    const float good_o[3] = {0.5f, 0.5f, -1}, good_d[3] = {0, 0, 1};
    mesh_hit h;
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_false(mesh_bvh_intersect(b, bad[i], good_d, 0, INFINITY, &h));
        assert_false(mesh_bvh_intersect(b, good_o, bad[i], 0, INFINITY, &h));
        assert_false(mesh_bvh_occluded(b, bad[i], good_d, 0, INFINITY, NULL, NULL));
        assert_false(mesh_bvh_occluded(b, good_o, bad[i], 0, INFINITY, NULL, NULL));
    }
    const float zero[3] = {0, 0, 0};
    assert_false(mesh_bvh_intersect(b, good_o, zero, 0, INFINITY, &h));
    assert_false(mesh_bvh_intersect(b, good_o, good_d, NAN, INFINITY, &h));
    assert_false(mesh_bvh_intersect(b, good_o, good_d, 2, 1, &h)); /* empty interval */
    mesh_bvh_free(b);
    soup_free(&s);
}

/* A ray lying in a box's face plane, parallel to it: (b - o) * (1/0) is
 * 0 * inf = NaN, which the slab test must ignore (closed boxes). The ray
 * then hits the triangle's edge x = 0 exactly, which the watertight test
 * accepts (edge function exactly 0, decided in double). */
static void test_ray_in_slab_plane_hits_edge(void **state)
{
    /* 200 copies spread in x so that the root is an inner node whose child box has lo_x = 0. */
    size_t n = 200;
    soup s = {malloc(9 * n * sizeof(float)), malloc(3 * n * sizeof(uint32_t)), 3 * n, n};
    for (size_t t = 0; t < n; t++) {
        float x0 = (float)(t * 3);
        float v[9] = {x0, 0, 0, x0 + 1, 0, 0, x0, 1, 0};
        memcpy(s.pos + 9 * t, v, sizeof v);
        for (int k = 0; k < 3; k++)
            s.idx[3 * t + k] = (uint32_t)(3 * t + k);
    }
    mesh_bvh *b = build(&s, 0);
    const float o[3] = {0, 0.5f, 1}, d[3] = {0, 0, -1};
    mesh_hit h;
    assert_true(mesh_bvh_intersect(b, o, d, 0, INFINITY, &h));
    assert_true(h.t == 1.0f); /* from z = 1 to the plane z = 0 at unit speed */
    assert_int_equal(h.prim, 0);
    assert_true(mesh_bvh_occluded(b, o, d, 0, INFINITY, NULL, NULL));
    /* tfar just short of the plane: no hit. */
    assert_false(mesh_bvh_intersect(b, o, d, 0, 0.999f, &h));
    mesh_bvh_free(b);
    soup_free(&s);
}

/* 5000 copies of one triangle: no binned split exists (all centroids
 * coincide), so the builder must fall back to median splits and still
 * bound the depth; ties go to the least index. */
static void test_coincident_triangles_build_and_hit_least_index(void **state)
{
    size_t n = 5000;
    soup s = {malloc(9 * sizeof(float)), malloc(3 * n * sizeof(uint32_t)), 3, n};
    const float v[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    memcpy(s.pos, v, sizeof v);
    for (size_t t = 0; t < n; t++)
        for (int k = 0; k < 3; k++)
            s.idx[3 * t + k] = (uint32_t)k;
    mesh_bvh *b = build(&s, 0);
    prism_accel_stats st;
    mesh_bvh_stats(b, &st);
    assert_int_equal(st.n_references, n);
    assert_true(st.max_depth < 64);
    const float o[3] = {0.25f, 0.25f, 1}, d[3] = {0, 0, -1};
    mesh_hit h;
    assert_true(mesh_bvh_intersect(b, o, d, 0, INFINITY, &h));
    assert_true(h.t == 1.0f);
    assert_int_equal(h.prim, 0);
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_empty_mesh_never_hits(void **state)
{
    mesh_bvh_options o = {0, 1, no512_of(state)};
    prism_status st;
    mesh_bvh *b = mesh_bvh_build_width(NULL, 0, NULL, 0, &o, width_of(state), &st);
    assert_non_null(b);
    const float org[3] = {0, 0, 0}, d[3] = {1, 0, 0};
    mesh_hit h;
    assert_false(mesh_bvh_intersect(b, org, d, 0, INFINITY, &h));
    assert_false(mesh_bvh_occluded(b, org, d, 0, INFINITY, NULL, NULL));
    mesh_bvh_free(b);
}

static void test_index_out_of_range_is_rejected(void **state)
{
    float p[9] = {0};
    uint32_t ix[3] = {0, 1, 3};
    mesh_bvh_options o = {0, 1, no512_of(state)};
    prism_status st = PRISM_OK;
    assert_null(mesh_bvh_build_width(p, 3, ix, 1, &o, width_of(state), &st));
    assert_int_equal(st, PRISM_ERR_INVALID_ARG);
}

static void test_memory_is_at_most_64_bytes_per_triangle(void **state)
{
    soup s = random_soup(20000, 9);
    mesh_bvh *b = build(&s, 0);
    prism_accel_stats st;
    mesh_bvh_stats(b, &st);
    assert_int_equal(st.n_triangles, 20000);
    assert_true((double)st.bytes / 20000.0 <= 64.0);
    assert_true(st.max_depth > 0 && st.n_nodes > 0 && st.n_leaves > st.n_nodes);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Above 65,536 triangles the reference setup and the root node's splits run
 * on several threads (mesh_bvh_build.c, PAR_MIN_REFS). The tree must not
 * depend on how many: same node and leaf counts, bitwise the same hits, every
 * finite triangle placed once (the non-finite ones, scattered over the
 * threads' chunks, dropped), an index out of range in the last chunk
 * rejected. */
static void test_big_mesh_same_tree_for_any_thread_count(void **state)
{
    soup s = random_soup(100003, 21);
    size_t n_bad = 0;
    for (size_t t = 777; t < s.nt; t += 10007, n_bad++)
        s.pos[9 * t + 4] = NAN;
    mesh_bvh *b[3];
    prism_accel_stats st[3];
    for (int k = 0; k < 3; k++) {
        mesh_bvh_options o = {0, k + 1, no512_of(state)};
        prism_status ps = PRISM_ERR_IO;
        b[k] = mesh_bvh_build_width(s.pos, s.nv, s.idx, s.nt, &o, width_of(state), &ps);
        assert_non_null(b[k]);
        mesh_bvh_stats(b[k], &st[k]);
        assert_int_equal(st[k].n_references, s.nt - n_bad);
    }
    for (int k = 1; k < 3; k++) {
        assert_int_equal(st[k].n_nodes, st[0].n_nodes);
        assert_int_equal(st[k].n_leaves, st[0].n_leaves);
        assert_int_equal(st[k].max_depth, st[0].max_depth);
        assert_true(fabs(st[k].sah_cost - st[0].sah_cost) <= 1e-9 * st[0].sah_cost);
    }
    rng r = {5};
    int hits = 0;
    for (int i = 0; i < 1500; i++) {
        /* Even rays aim into the cube, odd ones anywhere (some miss). */
        float o[3], d[3];
        for (int a = 0; a < 3; a++) {
            o[a] = (float)(rnd(&r) * 3 - 1);
            d[a] = i % 2 ? (float)(rnd(&r) * 2 - 1) : (float)rnd(&r) - o[a];
        }
        mesh_hit h[3];
        bool hit0 = mesh_bvh_intersect(b[0], o, d, 0, INFINITY, &h[0]);
        for (int k = 1; k < 3; k++) {
            assert_int_equal(mesh_bvh_intersect(b[k], o, d, 0, INFINITY, &h[k]), hit0);
            if (hit0)
                assert_memory_equal(&h[k], &h[0], sizeof h[0]);
        }
        if (i < 60) {
            mesh_hit g;
            assert_int_equal(brute(&s, o, d, 0, INFINITY, &g), hit0);
            if (hit0) {
                assert_true(g.t == h[0].t);
                assert_int_equal(g.prim, h[0].prim);
            }
        }
        hits += hit0;
    }
    assert_true(hits > 500 && hits < 1400);
    for (int k = 0; k < 3; k++)
        mesh_bvh_free(b[k]);
    s.idx[3 * (s.nt - 2) + 1] = (uint32_t)s.nv;
    mesh_bvh_options o = {0, 2, no512_of(state)};
    prism_status ps = PRISM_OK;
    assert_null(mesh_bvh_build_width(s.pos, s.nv, s.idx, s.nt, &o, width_of(state), &ps));
    assert_int_equal(ps, PRISM_ERR_INVALID_ARG);
    soup_free(&s);
}

/* Spatial splits share their budget of extra references out to the
 * children of each split, so the tree is the same on every build and for
 * any number of threads (a budget taken first-come by the threads gave a
 * different tree, SAH and reference count from run to run). */
static void test_spatial_split_tree_same_for_any_thread_count(void **state)
{
    soup s = random_soup(40000, 33);
    prism_accel_stats st[6];
    for (int k = 0; k < 6; k++) {
        mesh_bvh_options o = {1, k % 3 + 1, no512_of(state)};
        prism_status ps = PRISM_ERR_IO;
        mesh_bvh *b = mesh_bvh_build_width(s.pos, s.nv, s.idx, s.nt, &o, width_of(state), &ps);
        assert_non_null(b);
        mesh_bvh_stats(b, &st[k]);
        mesh_bvh_free(b);
    }
    assert_true(st[0].n_references > s.nt);
    assert_true(st[0].n_references <= s.nt + s.nt * 12 / 100);
    for (int k = 1; k < 6; k++) {
        assert_int_equal(st[k].n_references, st[0].n_references);
        assert_int_equal(st[k].n_nodes, st[0].n_nodes);
        assert_int_equal(st[k].n_leaves, st[0].n_leaves);
        assert_true(fabs(st[k].sah_cost - st[0].sah_cost) <= 1e-9 * st[0].sah_cost);
    }
    soup_free(&s);
}

static void test_bunny_matches_brute_force(void **state)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/data/meshes/bunny.ply", PRISM_SHARED_DIR);
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "skipping: %s not found\n", path);
        skip();
    }
    fclose(f);
    soup s = {NULL, NULL, 0, 0};
    assert_true(read_bench_ply(path, &s));
    assert_int_equal(s.nt, 69451);
    mesh_bvh *b = build(&s, 0), *sb = build(&s, 1);
    float lo[3], hi[3];
    mesh_bvh_bounds(b, lo, hi);
    rng r = {37};
    int hits = 0;
    for (int i = 0; i < 300; i++) {
        float o[3], d[3];
        for (int a = 0; a < 3; a++) {
            o[a] = lo[a] + (hi[a] - lo[a]) * (float)(rnd(&r) * 3 - 1);
            d[a] = lo[a] + (hi[a] - lo[a]) * (float)rnd(&r) - o[a];
        }
        mesh_hit h, g, k;
        bool bh = mesh_bvh_intersect(b, o, d, 0, INFINITY, &h);
        bool bg = brute(&s, o, d, 0, INFINITY, &g);
        assert_int_equal(bh, bg);
        assert_int_equal(mesh_bvh_intersect(sb, o, d, 0, INFINITY, &k), bh);
        if (bh) {
            assert_true(h.t == g.t && k.t == g.t);
            assert_int_equal(h.prim, g.prim);
            hits++;
        }
    }
    assert_true(hits > 50);
    mesh_bvh_free(b);
    mesh_bvh_free(sb);
    soup_free(&s);
}

static int w4 = 4, w8 = 8, w8_avx2 = 80;

int main(void)
{
#define T(name, w) cmocka_unit_test_prestate(name, &w)
#define ALL_TESTS(w)                                                   \
    T(test_closest_hit_matches_brute_force_exactly, w),                \
    T(test_closest_hit_t_matches_double_reference_within_1e4, w),      \
    T(test_far_origins_and_near_parallel_rays_match_brute_force, w),   \
    T(test_tfar_and_tnear_limit_hits, w),                              \
    T(test_any_hit_agrees_with_closest_hit, w),                        \
    T(test_rays_through_every_child_of_a_node_match_brute_force, w),   \
    T(test_icosphere_from_inside_has_no_leaks, w),                     \
    T(test_grid_cube_from_inside_has_no_leaks_with_spatial_splits, w), \
    T(test_spatial_split_build_gives_same_hits_as_plain_build, w),     \
    T(test_filter_called_once_per_triangle_plain, w),                  \
    T(test_filter_called_once_per_triangle_with_spatial_splits, w),    \
    T(test_nan_inf_and_zero_rays_neither_crash_nor_hit, w),            \
    T(test_ray_in_slab_plane_hits_edge, w),                            \
    T(test_coincident_triangles_build_and_hit_least_index, w),         \
    T(test_empty_mesh_never_hits, w),                                  \
    T(test_index_out_of_range_is_rejected, w),                         \
    T(test_memory_is_at_most_64_bytes_per_triangle, w),                \
    T(test_big_mesh_same_tree_for_any_thread_count, w),                \
    T(test_spatial_split_tree_same_for_any_thread_count, w),           \
    T(test_bunny_matches_brute_force, w),
    const struct CMUnitTest tests4[] = {ALL_TESTS(w4)};
    const struct CMUnitTest tests8[] = {ALL_TESTS(w8)};
    const struct CMUnitTest tests8_avx2[] = {ALL_TESTS(w8_avx2)};
    int failed = cmocka_run_group_tests_name("4-wide nodes (SSE2)", tests4, NULL, NULL);
    if (!mesh_bvh_have_avx2()) {
        fprintf(stderr, "skipping the 8-wide groups: this CPU has no AVX2\n");
        return failed;
    }
    if (mesh_bvh_have_avx512()) {
        failed += cmocka_run_group_tests_name("8-wide nodes (AVX-512VL)", tests8, NULL, NULL);
        failed += cmocka_run_group_tests_name("8-wide nodes (AVX2)", tests8_avx2, NULL, NULL);
    } else {
        fprintf(stderr, "skipping the 8-wide AVX-512VL group: this CPU has no AVX-512VL\n");
        failed += cmocka_run_group_tests_name("8-wide nodes (AVX2)", tests8, NULL, NULL);
    }
    return failed;
}

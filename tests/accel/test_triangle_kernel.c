/* test_triangle_kernel.c - the ray/triangle test the renderer runs: Woop's
 * watertight test in single precision inside the mesh kernel
 * (accel/mesh_bvh.h), queried as the renderer queries it, through
 * mesh_bvh_intersect on small meshes. Exact t and barycentrics, back faces,
 * edges and vertices, degenerate and edge-on triangles, the [tnear, tfar]
 * range and bad rays, and watertightness: over a subdivided square and a
 * vertex fan, rays exactly through edges and vertices never slip through. */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "accel/mesh_bvh.h"

/* ---- helpers ---- */

typedef struct {
    float p[3];
} fvec;

static fvec fv(double x, double y, double z)
{
    fvec v = {{(float)x, (float)y, (float)z}};
    return v;
}

/* A BVH over n triangles of three vertices each (no shared indices: the
 * kernel copies positions into its blocks, so sharing changes nothing). */
static mesh_bvh *bvh_of(const fvec (*tri)[3], size_t n)
{
    float *pos = malloc((n ? 9 * n : 1) * sizeof(float));
    uint32_t *idx = malloc((n ? 3 * n : 1) * sizeof(uint32_t));
    assert_non_null(pos);
    assert_non_null(idx);
    for (size_t t = 0; t < n; t++)
        for (int v = 0; v < 3; v++) {
            for (int a = 0; a < 3; a++)
                pos[9 * t + 3 * v + a] = tri[t][v].p[a];
            idx[3 * t + v] = (uint32_t)(3 * t + v);
        }
    prism_status st = PRISM_ERR_IO;
    mesh_bvh *b = mesh_bvh_build(pos, 3 * n, idx, n, NULL, &st);
    assert_non_null(b);
    assert_int_equal(st, PRISM_OK);
    free(pos);
    free(idx);
    return b;
}

/* One triangle, one ray, over [tnear, tfar]. */
static bool hit1(fvec a, fvec b, fvec c, fvec org, fvec dir, float tnear, float tfar, mesh_hit *h)
{
    const fvec tri[1][3] = {{a, b, c}};
    mesh_bvh *bvh = bvh_of(tri, 1);
    bool hit = mesh_bvh_intersect(bvh, org.p, dir.p, tnear, tfar, h);
    mesh_bvh_free(bvh);
    return hit;
}

static bool hit_all(fvec a, fvec b, fvec c, fvec org, fvec dir, mesh_hit *h)
{
    return hit1(a, b, c, org, dir, 0, INFINITY, h);
}

static const fvec A0 = {{0, 0, 0}}, A1 = {{1, 0, 0}}, A2 = {{0, 1, 0}};

typedef struct {
    uint64_t s;
} rng;
static uint64_t rng_next(rng *r)
{
    r->s ^= r->s << 13;
    r->s ^= r->s >> 7;
    r->s ^= r->s << 17;
    return r->s;
}
static double rng_range(rng *r, double lo, double hi)
{
    return lo + (hi - lo) * (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

/* ---- single triangles ---- */

static void test_axis_ray_hits_with_exact_t_and_barycentrics(void **state)
{
    (void)state;
    /* (0.25, 0.25) in the right triangle of the xy plane: b1 = x, b2 = y. */
    mesh_hit h;
    assert_true(hit_all(A0, A1, A2, fv(0.25, 0.25, 1), fv(0, 0, -1), &h));
    assert_true(h.t == 1);
    assert_true(h.u == 0.25f && h.v == 0.25f);
    assert_int_equal(h.prim, 0);
}

static void test_back_face_hits_without_culling(void **state)
{
    (void)state;
    mesh_hit h;
    fvec org = fv(0.5, 0.25, -2), dir = fv(0, 0, 4); /* from below: t = 0.5 */
    assert_true(hit_all(A0, A1, A2, org, dir, &h));
    assert_true(h.t == 0.5f);
    assert_true(h.u == 0.5f && h.v == 0.25f);
    /* Reversed winding: the same point, the barycentrics of the swapped
     * vertices swapped. */
    assert_true(hit_all(A0, A2, A1, org, dir, &h));
    assert_true(h.t == 0.5f);
    assert_true(h.u == 0.25f && h.v == 0.5f);
}

static void test_oblique_ray_hits_centroid(void **state)
{
    (void)state;
    /* Plane x + y + z = 1; from the origin along (1,1,1) the hit is the
     * centroid at t = 1/3, barycentrics 1/3: a few float roundings. */
    mesh_hit h;
    assert_true(hit_all(fv(1, 0, 0), fv(0, 1, 0), fv(0, 0, 1), fv(0, 0, 0), fv(1, 1, 1), &h));
    assert_true(fabsf(h.t - 1.0f / 3) <= 4 * FLT_EPSILON);
    assert_true(fabsf(h.u - 1.0f / 3) <= 4 * FLT_EPSILON && fabsf(h.v - 1.0f / 3) <= 4 * FLT_EPSILON);
}

static void test_edge_and_vertex_are_inclusive(void **state)
{
    (void)state;
    mesh_hit h;
    assert_true(hit_all(A0, A1, A2, fv(0.5, 0.5, 1), fv(0, 0, -1), &h)); /* on the hypotenuse */
    assert_true(h.u == 0.5f && h.v == 0.5f);
    assert_true(hit_all(A0, A1, A2, fv(1, 0, 1), fv(0, 0, -1), &h)); /* p1 itself */
    assert_true(h.u == 1 && h.v == 0);
    fvec out = {{0.5f, nextafterf(0.5f, 1), 1}};
    assert_false(hit_all(A0, A1, A2, out, fv(0, 0, -1), &h));
}

static void test_degenerate_and_edge_on_miss(void **state)
{
    (void)state;
    mesh_hit h = {.t = 6};
    /* Collinear and coincident vertices: zero area, exactly. */
    assert_false(hit_all(fv(0, 0, 0), fv(1, 1, 1), fv(2, 2, 2), fv(1, 1, 3), fv(0, 0, -1), &h));
    assert_false(hit_all(fv(1, 1, 1), fv(1, 1, 1), fv(1, 1, 0), fv(1, 1, 3), fv(0, 0, -1), &h));
    assert_false(hit_all(fv(0, 0, 0), fv(1, 1, 1), fv(2, 2, 2), fv(1, 1, 3), fv(1, 1, -1), &h));
    /* A ray in the triangle's plane sees it edge-on. */
    assert_false(hit_all(A0, A1, A2, fv(-1, 0.25, 0), fv(1, 0, 0), &h));
    assert_true(h.t == 6);
}

static void test_range_is_inclusive_and_bad_rays_miss(void **state)
{
    (void)state;
    mesh_hit h = {.t = 6};
    fvec org = fv(0.25, 0.25, 1), down = fv(0, 0, -1); /* t = 1 */
    assert_false(hit_all(A0, A1, A2, org, fv(0, 0, 1), &h)); /* behind */
    assert_false(hit1(A0, A1, A2, org, down, 0, nextafterf(1, 0), &h));
    assert_false(hit1(A0, A1, A2, org, down, nextafterf(1, 2), INFINITY, &h));
    assert_false(hit_all(A0, A1, A2, fv(0.25, NAN, 1), down, &h));
    assert_false(hit_all(A0, A1, A2, org, fv(0, 0, NAN), &h));
    assert_false(hit_all(A0, A1, A2, org, fv(0, 0, 0), &h));
    assert_false(hit_all(A0, A1, A2, fv(INFINITY, 0.25, 1), down, &h));
    assert_true(h.t == 6);
    /* [tnear, tfar] is closed at both ends. */
    assert_true(hit1(A0, A1, A2, org, down, 1, 1, &h) && h.t == 1);
}

/* ---- watertightness ---- */

/* Moller-Trumbore in float without any care for edges: only used to show
 * that the rays below are hard cases (it loses some of them). */
static bool naive_triangle(const fvec *org, const fvec *dir, fvec p0, fvec p1, fvec p2)
{
    float e1[3], e2[3], tv[3], pv[3], qv[3];
    for (int a = 0; a < 3; a++) {
        e1[a] = p1.p[a] - p0.p[a];
        e2[a] = p2.p[a] - p0.p[a];
        tv[a] = org->p[a] - p0.p[a];
    }
    const float *d = dir->p;
    pv[0] = d[1] * e2[2] - d[2] * e2[1], pv[1] = d[2] * e2[0] - d[0] * e2[2], pv[2] = d[0] * e2[1] - d[1] * e2[0];
    float det = e1[0] * pv[0] + e1[1] * pv[1] + e1[2] * pv[2];
    if (det == 0)
        return false;
    float inv = 1 / det;
    float u = (tv[0] * pv[0] + tv[1] * pv[1] + tv[2] * pv[2]) * inv;
    if (u < 0 || u > 1)
        return false;
    qv[0] = tv[1] * e1[2] - tv[2] * e1[1], qv[1] = tv[2] * e1[0] - tv[0] * e1[2], qv[2] = tv[0] * e1[1] - tv[1] * e1[0];
    float v = (d[0] * qv[0] + d[1] * qv[1] + d[2] * qv[2]) * inv;
    if (v < 0 || u + v > 1)
        return false;
    return (e2[0] * qv[0] + e2[1] * qv[1] + e2[2] * qv[2]) * inv > 0;
}

#define GRID 8
#define N_TRI (2 * GRID * GRID)

/* A point of the tilted plane z = x/2 + y/4 over the unit square, scaled by
 * 2^scale_exp and shifted by `shift`: for the dyadic x, y used below, with
 * these scales and shifts, every coordinate is exact in float. */
static fvec plane_point(double x, double y, int scale_exp, double shift)
{
    return fv(ldexp(x, scale_exp) + shift, ldexp(y, scale_exp) + shift, ldexp(x / 2 + y / 4, scale_exp) + shift);
}

/* The square cut into GRID^2 cells of two triangles each, the diagonals
 * alternating (a-c in odd cells, b-d in even ones). */
static void build_grid(fvec tri[N_TRI][3], int scale_exp, double shift, bool flat)
{
    int k = 0;
    for (int i = 0; i < GRID; i++) {
        for (int j = 0; j < GRID; j++) {
            double x0 = (double)i / GRID, y0 = (double)j / GRID, x1 = x0 + 1.0 / GRID, y1 = y0 + 1.0 / GRID;
            fvec a, b, c, d;
            if (flat) { /* z = 0 over [1,2]^2 */
                a = fv(1 + x0, 1 + y0, 0), b = fv(1 + x1, 1 + y0, 0), c = fv(1 + x1, 1 + y1, 0), d = fv(1 + x0, 1 + y1, 0);
            } else {
                a = plane_point(x0, y0, scale_exp, shift), b = plane_point(x1, y0, scale_exp, shift);
                c = plane_point(x1, y1, scale_exp, shift), d = plane_point(x0, y1, scale_exp, shift);
            }
            fvec *t0 = tri[k++], *t1 = tri[k++];
            if ((i + j) & 1)
                t0[0] = a, t0[1] = b, t0[2] = c, t1[0] = a, t1[1] = c, t1[2] = d;
            else
                t0[0] = a, t0[1] = b, t0[2] = d, t1[0] = b, t1[1] = c, t1[2] = d;
        }
    }
}

static bool exact_through(fvec org, fvec dir, fvec target)
{
    for (int a = 0; a < 3; a++)
        if (org.p[a] + dir.p[a] != target.p[a])
            return false;
    return true;
}

static void test_rays_exactly_through_mesh_edges_and_vertices_never_miss(void **state)
{
    (void)state;
    /* Targets: interior grid vertices (shared by up to 6 triangles), points
     * on interior axis-parallel edges, and points on the cell diagonals, at
     * parameters s = m/2^10. Origins: dyadic with 10 fraction bits, above and
     * below the plane, so dir = target - origin is exact in float and the
     * ray passes exactly through the target at t = 1. The mesh must answer
     * every ray, and at t = 1. */
    rng r = {2013};
    static fvec tri[N_TRI][3];
    const int scales[4] = {0, -10, 10, 0};
    const double shifts[4] = {0, 0, -1024, 4};
    int rays = 0, misses = 0, naive_misses = 0;
    for (int sc = 0; sc < 4; sc++) {
        build_grid(tri, scales[sc], shifts[sc], false);
        mesh_bvh *bvh = bvh_of((const fvec(*)[3])tri, N_TRI);
        for (int n = 0; n < 6000; n++) {
            int kind = n % 3;
            int i = 1 + (int)(rng_next(&r) % (GRID - 1)), j = 1 + (int)(rng_next(&r) % (GRID - 1));
            double s = (double)(rng_next(&r) % 1024) * 0x1.0p-10 / GRID;
            double x = (double)i / GRID, y = (double)j / GRID;
            if (kind == 1) {
                if (rng_next(&r) & 1)
                    y += s; /* along the edge x = i/GRID */
                else
                    x += s;
            } else if (kind == 2) {
                x -= 1.0 / GRID;
                y -= 1.0 / GRID;
                if ((i - 1 + j - 1) & 1)
                    x += s, y += s;
                else
                    x += s, y += 1.0 / GRID - s;
            }
            fvec target = plane_point(x, y, scales[sc], shifts[sc]);
            double side = (rng_next(&r) & 1) ? 1 : -1;
            double ox = (double)(rng_next(&r) % 4096) * 0x1.0p-10 - 1.5, oy = (double)(rng_next(&r) % 4096) * 0x1.0p-10 - 1.5;
            double oz = side * (1 + (double)(rng_next(&r) % 2048) * 0x1.0p-10) + ox / 2 + oy / 4;
            fvec org = fv(ldexp(ox, scales[sc]) + shifts[sc], ldexp(oy, scales[sc]) + shifts[sc],
                          ldexp(oz, scales[sc]) + shifts[sc]);
            fvec dir = {{target.p[0] - org.p[0], target.p[1] - org.p[1], target.p[2] - org.p[2]}};
            /* The construction really is exact. */
            assert_true(exact_through(org, dir, target));
            mesh_hit h;
            bool hit = mesh_bvh_intersect(bvh, org.p, dir.p, 0, INFINITY, &h);
            if (hit)
                assert_true(fabsf(h.t - 1) <= 1e-5f);
            int naive = 0;
            for (int k = 0; k < N_TRI; k++)
                naive += naive_triangle(&org, &dir, tri[k][0], tri[k][1], tri[k][2]);
            rays++;
            misses += !hit;
            naive_misses += naive == 0;
        }
        mesh_bvh_free(bvh);
    }
    printf("# watertight grid: %d rays, %d missed (naive float Moller-Trumbore: %d)\n", rays, misses, naive_misses);
    assert_int_equal(misses, 0);
}

static void test_arbitrary_rays_through_flat_mesh_edges_never_miss(void **state)
{
    (void)state;
    /* The grid flat in z = 0 over [1,2]^2. A point on an axis-parallel edge
     * may then have any float as its free coordinate: origins with x, y in
     * [T/2, 2T] of the target T make dir = T - o exact (Sterbenz; z: o.z - 0
     * is exact), so the ray meets the edge exactly at t = 1 while the shear
     * (the direction's ratios) rounds. */
    rng r = {1984};
    static fvec tri[N_TRI][3];
    build_grid(tri, 0, 0, true);
    mesh_bvh *bvh = bvh_of((const fvec(*)[3])tri, N_TRI);
    int rays = 0, misses = 0, naive_misses = 0;
    for (int n = 0; n < 20000; n++) {
        int i = 1 + (int)(rng_next(&r) % (GRID - 1)), j = 1 + (int)(rng_next(&r) % (GRID - 1));
        fvec target = fv(1 + (double)i / GRID, 1 + (double)j / GRID, 0);
        if (n % 4 != 0) { /* 3 in 4 on an edge, the rest on a vertex */
            if (rng_next(&r) & 1)
                target.p[1] = (float)rng_range(&r, 1, 2);
            else
                target.p[0] = (float)rng_range(&r, 1, 2);
        }
        double side = (rng_next(&r) & 1) ? 1 : -1;
        fvec org = fv(target.p[0] * rng_range(&r, 0.5, 2), target.p[1] * rng_range(&r, 0.5, 2),
                      side * exp2(rng_range(&r, -6, 3)));
        fvec dir = {{target.p[0] - org.p[0], target.p[1] - org.p[1], target.p[2] - org.p[2]}};
        assert_true(exact_through(org, dir, target));
        mesh_hit h;
        bool hit = mesh_bvh_intersect(bvh, org.p, dir.p, 0, INFINITY, &h);
        int naive = 0;
        for (int q = 0; q < N_TRI; q++)
            naive += naive_triangle(&org, &dir, tri[q][0], tri[q][1], tri[q][2]);
        rays++;
        misses += !hit;
        naive_misses += naive == 0;
    }
    mesh_bvh_free(bvh);
    printf("# watertight flat grid: %d rays, %d missed (naive float Moller-Trumbore: %d)\n", rays, misses,
           naive_misses);
    assert_int_equal(misses, 0);
}

static void test_rays_exactly_through_fan_vertex_never_miss(void **state)
{
    (void)state;
    /* A fan of 7 triangles around a centre c in a random plane. Origins o
     * with each component in [c/2, 2c] make dir = c - o exact (Sterbenz), so
     * every ray passes exactly through the shared vertex. */
    rng r = {77};
    int rays = 0, misses = 0;
    for (int f = 0; f < 50; f++) {
        fvec c = fv(rng_range(&r, 0.1, 10), rng_range(&r, 0.1, 10), rng_range(&r, 0.1, 10));
        double n[3] = {rng_range(&r, -1, 1), rng_range(&r, -1, 1), rng_range(&r, -1, 1)};
        double nl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (int a = 0; a < 3; a++)
            n[a] /= nl;
        /* t1, t2: a frame of the plane. */
        double h[3] = {fabs(n[0]) < 0.9 ? 1 : 0, fabs(n[0]) < 0.9 ? 0 : 1, 0};
        double t1[3] = {n[1] * h[2] - n[2] * h[1], n[2] * h[0] - n[0] * h[2], n[0] * h[1] - n[1] * h[0]};
        double l1 = sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
        for (int a = 0; a < 3; a++)
            t1[a] /= l1;
        double t2[3] = {n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]};
        double clen = sqrt((double)c.p[0] * c.p[0] + (double)c.p[1] * c.p[1] + (double)c.p[2] * c.p[2]);
        fvec ring[7], fan[7][3];
        for (int k = 0; k < 7; k++) {
            double ang = (k + rng_range(&r, -0.3, 0.3)) * (2 * 3.14159265358979323846 / 7);
            double rad = rng_range(&r, 0.01, 0.1) * clen;
            ring[k] = fv(c.p[0] + rad * (t1[0] * cos(ang) + t2[0] * sin(ang)),
                         c.p[1] + rad * (t1[1] * cos(ang) + t2[1] * sin(ang)),
                         c.p[2] + rad * (t1[2] * cos(ang) + t2[2] * sin(ang)));
        }
        for (int k = 0; k < 7; k++)
            fan[k][0] = c, fan[k][1] = ring[k], fan[k][2] = ring[(k + 1) % 7];
        mesh_bvh *bvh = bvh_of((const fvec(*)[3])fan, 7);
        for (int q = 0; q < 200; q++) {
            fvec org = fv(c.p[0] * rng_range(&r, 0.5, 2), c.p[1] * rng_range(&r, 0.5, 2), c.p[2] * rng_range(&r, 0.5, 2));
            fvec dir = {{c.p[0] - org.p[0], c.p[1] - org.p[1], c.p[2] - org.p[2]}};
            assert_true(exact_through(org, dir, c));
            /* Rays nearly in the fan's plane see its rounded vertices
             * edge-on: not the case this test is about. */
            double dl = sqrt((double)dir.p[0] * dir.p[0] + (double)dir.p[1] * dir.p[1] + (double)dir.p[2] * dir.p[2]);
            if (fabs(dir.p[0] * n[0] + dir.p[1] * n[1] + dir.p[2] * n[2]) < 1e-3 * dl)
                continue;
            mesh_hit hh;
            rays++;
            misses += !mesh_bvh_intersect(bvh, org.p, dir.p, 0, INFINITY, &hh);
        }
        mesh_bvh_free(bvh);
    }
    printf("# fan vertex: %d rays, %d missed\n", rays, misses);
    assert_true(rays > 9000);
    assert_int_equal(misses, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_axis_ray_hits_with_exact_t_and_barycentrics),
        cmocka_unit_test(test_back_face_hits_without_culling),
        cmocka_unit_test(test_oblique_ray_hits_centroid),
        cmocka_unit_test(test_edge_and_vertex_are_inclusive),
        cmocka_unit_test(test_degenerate_and_edge_on_miss),
        cmocka_unit_test(test_range_is_inclusive_and_bad_rays_miss),
        cmocka_unit_test(test_rays_exactly_through_mesh_edges_and_vertices_never_miss),
        cmocka_unit_test(test_arbitrary_rays_through_flat_mesh_edges_never_miss),
        cmocka_unit_test(test_rays_exactly_through_fan_vertex_never_miss),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

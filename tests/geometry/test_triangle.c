/* test_triangle.c - the watertight ray/triangle test (src/geometry/
 * triangle.c): exact t and barycentrics, back faces, edges and vertices,
 * degenerate and edge-on triangles, watertightness over a subdivided square
 * and a vertex fan with rays exactly through edges and vertices, and spawned
 * rays at arbitrary scale. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "geometry/geom_test_util.h"

static const vec3 A0 = {0, 0, 0}, A1 = {1, 0, 0}, A2 = {0, 1, 0};

static void test_triangle_axis_ray_hits_with_exact_t_and_barycentrics(void **state)
{
    (void)state;
    /* (0.25, 0.25) in the right triangle of the xy plane: b1 = x, b2 = y. */
    ray r = ray_make(v3(0.25, 0.25, 1), v3(0, 0, -1));
    shape_hit h;
    assert_true(triangle_intersect(&r, A0, A1, A2, INFINITY, &h));
    assert_true(h.t == 1);
    assert_true(h.u == 0.25 && h.v == 0.25);
    assert_true(v3_near(h.p, v3(0.25, 0.25, 0), 0));
    assert_true(v3_near(h.n, v3(0, 0, 1), 0)); /* (p1-p0)x(p2-p0) */
    assert_int_equal(h.part, 0);
}

static void test_triangle_back_face_hits_without_culling(void **state)
{
    (void)state;
    ray r = ray_make(v3(0.5, 0.25, -2), v3(0, 0, 4)); /* from below: t = 0.5 */
    shape_hit h;
    assert_true(triangle_intersect(&r, A0, A1, A2, INFINITY, &h));
    assert_true(h.t == 0.5);
    assert_true(h.u == 0.5 && h.v == 0.25);
    assert_true(v3_near(h.n, v3(0, 0, 1), 0)); /* the winding's normal, not faced */
    /* Reversed winding: same hit, the normal flips. */
    assert_true(triangle_intersect(&r, A0, A2, A1, INFINITY, &h));
    assert_true(v3_near(h.n, v3(0, 0, -1), 0));
}

static void test_triangle_oblique_ray_hits_centroid(void **state)
{
    (void)state;
    /* Plane x + y + z = 1; from the origin along (1,1,1) the hit is the
     * centroid at t = 1/3, barycentrics 1/3. A few roundings: 8 eps. */
    vec3 p0 = v3(1, 0, 0), p1 = v3(0, 1, 0), p2 = v3(0, 0, 1);
    ray r = ray_make(v3(0, 0, 0), v3(1, 1, 1));
    shape_hit h;
    assert_true(triangle_intersect(&r, p0, p1, p2, INFINITY, &h));
    assert_true(near_rel(h.t, 1.0 / 3, 8 * DBL_EPSILON, 0));
    assert_true(near_rel(h.u, 1.0 / 3, 8 * DBL_EPSILON, 0) && near_rel(h.v, 1.0 / 3, 8 * DBL_EPSILON, 0));
    double s = 1 / sqrt(3.0);
    assert_true(v3_near(h.n, v3(s, s, s), 4 * DBL_EPSILON));
    /* The hit point is within its error box of the exact centroid (the
     * double 1/3 is itself half an ulp, 3e-17, off; the box is ~2.6e-16). */
    assert_true(fabs(h.p.x - 1.0 / 3) <= h.p_err.x && fabs(h.p.z - 1.0 / 3) <= h.p_err.z);
}

static void test_triangle_edge_and_vertex_are_inclusive(void **state)
{
    (void)state;
    shape_hit h;
    ray edge = ray_make(v3(0.5, 0.5, 1), v3(0, 0, -1)); /* on the hypotenuse */
    assert_true(triangle_intersect(&edge, A0, A1, A2, INFINITY, &h));
    assert_true(h.u == 0.5 && h.v == 0.5);
    ray vert = ray_make(v3(1, 0, 1), v3(0, 0, -1)); /* p1 itself */
    assert_true(triangle_intersect(&vert, A0, A1, A2, INFINITY, &h));
    assert_true(h.u == 1 && h.v == 0);
    ray out = ray_make(v3(0.5, next_up(0.5), 1), v3(0, 0, -1));
    assert_false(triangle_intersect(&out, A0, A1, A2, INFINITY, &h));
}

static void test_triangle_degenerate_and_edge_on_miss(void **state)
{
    (void)state;
    shape_hit h = {.t = 6};
    /* Collinear and coincident vertices: zero area, exactly. */
    ray r = ray_make(v3(1, 1, 3), v3(0, 0, -1)); /* through (1,1,1) on the line */
    assert_false(triangle_intersect(&r, v3(0, 0, 0), v3(1, 1, 1), v3(2, 2, 2), INFINITY, &h));
    assert_false(triangle_intersect(&r, v3(1, 1, 1), v3(1, 1, 1), v3(1, 1, 0), INFINITY, &h));
    ray r2 = ray_make(v3(1, 1, 3), v3(1, 1, -1));
    assert_false(triangle_intersect(&r2, v3(0, 0, 0), v3(1, 1, 1), v3(2, 2, 2), INFINITY, &h));
    /* A ray in the triangle's plane sees it edge-on. */
    ray in_plane = ray_make(v3(-1, 0.25, 0), v3(1, 0, 0));
    assert_false(triangle_intersect(&in_plane, A0, A1, A2, INFINITY, &h));
    assert_true(h.t == 6);
}

static void test_triangle_misses_behind_t_max_and_nan(void **state)
{
    (void)state;
    shape_hit h = {.t = 6};
    ray behind = ray_make(v3(0.25, 0.25, 1), v3(0, 0, 1));
    ray r = ray_make(v3(0.25, 0.25, 1), v3(0, 0, -1)); /* t = 1 */
    ray nan = ray_make(v3(0.25, NAN, 1), v3(0, 0, -1));
    ray nand = ray_make(v3(0.25, 0.25, 1), v3(0, 0, NAN));
    ray zero = ray_make(v3(0.25, 0.25, 1), v3(0, 0, 0));
    assert_false(triangle_intersect(&behind, A0, A1, A2, INFINITY, &h));
    assert_false(triangle_intersect(&r, A0, A1, A2, 1, &h));
    assert_false(triangle_intersect(&nan, A0, A1, A2, INFINITY, &h));
    assert_false(triangle_intersect(&nand, A0, A1, A2, INFINITY, &h));
    assert_false(triangle_intersect(&zero, A0, A1, A2, INFINITY, &h));
    assert_false(triangle_intersect(&r, v3(NAN, 0, 0), A1, A2, INFINITY, &h));
    assert_true(h.t == 6);
}

/* Moller-Trumbore without any care for edges: only used to show that the
 * watertightness rays below are hard cases (it loses some of them). */
static bool naive_triangle(const ray *r, vec3 p0, vec3 p1, vec3 p2)
{
    vec3 e1 = v3_sub(p1, p0), e2 = v3_sub(p2, p0);
    vec3 pv = v3_cross(r->dir, e2);
    double det = v3_dot(e1, pv);
    if (det == 0)
        return false;
    double inv = 1 / det;
    vec3 tv = v3_sub(r->org, p0);
    double u = v3_dot(tv, pv) * inv;
    if (u < 0 || u > 1)
        return false;
    vec3 qv = v3_cross(tv, e1);
    double v = v3_dot(r->dir, qv) * inv;
    if (v < 0 || u + v > 1)
        return false;
    return v3_dot(e2, qv) * inv > 0;
}

#define GRID 8
#define N_TRI (2 * GRID * GRID)

/* The square [0,1]^2 cut into GRID^2 cells of two triangles each (diagonals
 * alternating), lifted into the tilted plane z = x/2 + y/4, then scaled by
 * 2^scale_exp and shifted by `shift` (a dyadic): every coordinate stays
 * exactly representable, and so do points on the edges used below. */
static vec3 grid_vertex(int i, int j, int scale_exp, double shift)
{
    double x = (double)i / GRID, y = (double)j / GRID;
    return v3(ldexp(x, scale_exp) + shift, ldexp(y, scale_exp) + shift, ldexp(x / 2 + y / 4, scale_exp) + shift);
}
static vec3 plane_point(double x, double y, int scale_exp, double shift)
{
    return v3(ldexp(x, scale_exp) + shift, ldexp(y, scale_exp) + shift, ldexp(x / 2 + y / 4, scale_exp) + shift);
}

static void build_grid(vec3 tri[N_TRI][3], int scale_exp, double shift)
{
    int k = 0;
    for (int i = 0; i < GRID; i++) {
        for (int j = 0; j < GRID; j++) {
            vec3 a = grid_vertex(i, j, scale_exp, shift), b = grid_vertex(i + 1, j, scale_exp, shift);
            vec3 c = grid_vertex(i + 1, j + 1, scale_exp, shift), d = grid_vertex(i, j + 1, scale_exp, shift);
            if ((i + j) & 1) { /* diagonal a-c */
                tri[k][0] = a, tri[k][1] = b, tri[k][2] = c, k++;
                tri[k][0] = a, tri[k][1] = c, tri[k][2] = d, k++;
            } else { /* diagonal b-d */
                tri[k][0] = a, tri[k][1] = b, tri[k][2] = d, k++;
                tri[k][0] = b, tri[k][1] = c, tri[k][2] = d, k++;
            }
        }
    }
}

static void test_triangle_rays_exactly_through_mesh_edges_and_vertices_never_miss(void **state)
{
    (void)state;
    /* Targets: interior grid vertices (shared by up to 6 triangles), points
     * on interior axis-parallel edges, and points on the cell diagonals, at
     * parameters s = m/2^10. Origins: dyadic with 10 fraction bits, above and
     * below the plane, so dir = target - origin is exact and the ray passes
     * exactly through the target at t = 1. Each ray is tested against all
     * triangles; the count of rays hitting none must be 0. */
    test_rng rng = {2013};
    static vec3 tri[N_TRI][3];
    const int scales[3] = {0, -20, 20};
    const double shifts[3] = {0, 0.5, -1024};
    int rays = 0, misses = 0, naive_misses = 0, multi = 0;
    for (int sc = 0; sc < 3; sc++) {
        build_grid(tri, scales[sc], shifts[sc]);
        for (int n = 0; n < 6000; n++) {
            int kind = n % 3;
            int i = 1 + (int)(rng_next(&rng) % (GRID - 1)), j = 1 + (int)(rng_next(&rng) % (GRID - 1));
            double s = (double)(rng_next(&rng) % 1024) * 0x1.0p-10 / GRID;
            double x = (double)i / GRID, y = (double)j / GRID;
            if (kind == 1) {
                if (rng_next(&rng) & 1)
                    y += s; /* along the edge x = i/GRID */
                else
                    x += s;
            } else if (kind == 2) {
                /* along the cell's diagonal: a-c in odd cells, b-d in even */
                x -= 1.0 / GRID;
                y -= 1.0 / GRID;
                int ci = i - 1, cj = j - 1;
                if ((ci + cj) & 1)
                    x += s, y += s;
                else
                    x += s, y += 1.0 / GRID - s;
            }
            vec3 target = plane_point(x, y, scales[sc], shifts[sc]);
            double side = (rng_next(&rng) & 1) ? 1 : -1;
            vec3 o01 = v3((double)(rng_next(&rng) % 4096) * 0x1.0p-10 - 1.5,
                          (double)(rng_next(&rng) % 4096) * 0x1.0p-10 - 1.5,
                          side * (1 + (double)(rng_next(&rng) % 2048) * 0x1.0p-10));
            vec3 org = v3(ldexp(o01.x, scales[sc]) + shifts[sc], ldexp(o01.y, scales[sc]) + shifts[sc],
                          ldexp(o01.z + (o01.x / 2 + o01.y / 4), scales[sc]) + shifts[sc]);
            ray r = ray_make(org, v3_sub(target, org));
            /* The construction really is exact: org + dir == target. */
            assert_true(v3_near(v3_add(org, r.dir), target, 0));
            int hits = 0, naive = 0;
            for (int k = 0; k < N_TRI; k++) {
                shape_hit h;
                if (triangle_intersect(&r, tri[k][0], tri[k][1], tri[k][2], INFINITY, &h)) {
                    hits++;
                    assert_true(near_rel(h.t, 1, 1e-12, 0));
                }
                naive += naive_triangle(&r, tri[k][0], tri[k][1], tri[k][2]);
            }
            rays++;
            misses += hits == 0;
            naive_misses += naive == 0;
            multi += hits > 1;
        }
    }
    printf("# watertight grid: %d rays, %d missed (naive Moller-Trumbore: %d), %d hit more than one triangle\n",
           rays, misses, naive_misses, multi);
    assert_int_equal(misses, 0);
}

static void test_triangle_arbitrary_rays_through_flat_mesh_edges_never_miss(void **state)
{
    (void)state;
    /* The same grid flat in z = 0 over [1,2]^2. A point on an axis-parallel
     * edge may then have any double as its free coordinate, so targets and
     * directions are not dyadic: origins with x, y in [T/2, 2T] of the target
     * T make dir = T - o exact (Sterbenz; z: o.z - 0 is exact), and the ray
     * meets the edge exactly at t = 1 while the shear (dir ratios) rounds. */
    test_rng rng = {1984};
    static vec3 tri[N_TRI][3];
    int k = 0;
    for (int i = 0; i < GRID; i++) {
        for (int j = 0; j < GRID; j++) {
            vec3 a = v3(1 + (double)i / GRID, 1 + (double)j / GRID, 0), b = v3(a.x + 1.0 / GRID, a.y, 0);
            vec3 c = v3(b.x, a.y + 1.0 / GRID, 0), d = v3(a.x, c.y, 0);
            if ((i + j) & 1) {
                tri[k][0] = a, tri[k][1] = b, tri[k][2] = c, k++;
                tri[k][0] = a, tri[k][1] = c, tri[k][2] = d, k++;
            } else {
                tri[k][0] = a, tri[k][1] = b, tri[k][2] = d, k++;
                tri[k][0] = b, tri[k][1] = c, tri[k][2] = d, k++;
            }
        }
    }
    int rays = 0, misses = 0, naive_misses = 0;
    for (int n = 0; n < 20000; n++) {
        int i = 1 + (int)(rng_next(&rng) % (GRID - 1)), j = 1 + (int)(rng_next(&rng) % (GRID - 1));
        vec3 target = v3(1 + (double)i / GRID, 1 + (double)j / GRID, 0);
        if (n % 4 != 0) { /* 3 in 4 on an edge, the rest on a vertex */
            if (rng_next(&rng) & 1)
                target.y = rng_range(&rng, 1, 2);
            else
                target.x = rng_range(&rng, 1, 2);
        }
        double side = (rng_next(&rng) & 1) ? 1 : -1;
        vec3 org = v3(target.x * rng_range(&rng, 0.5, 2), target.y * rng_range(&rng, 0.5, 2),
                      side * rng_log(&rng, -2, 1));
        ray r = ray_make(org, v3_sub(target, org));
        assert_true(v3_near(v3_add(org, r.dir), target, 0));
        int hits = 0, naive = 0;
        for (int q = 0; q < N_TRI; q++) {
            shape_hit h;
            hits += triangle_intersect(&r, tri[q][0], tri[q][1], tri[q][2], INFINITY, &h);
            naive += naive_triangle(&r, tri[q][0], tri[q][1], tri[q][2]);
        }
        rays++;
        misses += hits == 0;
        naive_misses += naive == 0;
    }
    printf("# watertight flat grid: %d rays, %d missed (naive Moller-Trumbore: %d)\n", rays, misses, naive_misses);
    assert_int_equal(misses, 0);
}

static void test_triangle_rays_exactly_through_fan_vertex_never_miss(void **state)
{
    (void)state;
    /* A fan of 7 triangles around a non-dyadic centre c in a random plane.
     * Origins o with each component in [c/2, 2c] make dir = c - o exact
     * (Sterbenz), so every ray passes exactly through the shared vertex. */
    test_rng rng = {77};
    int rays = 0, misses = 0;
    for (int f = 0; f < 50; f++) {
        vec3 c = v3(rng_range(&rng, 0.1, 10), rng_range(&rng, 0.1, 10), rng_range(&rng, 0.1, 10));
        vec3 nrm = rng_unit_vector(&rng);
        vec3 t1 = v3_normalize(v3_cross(nrm, fabs(nrm.x) < 0.9 ? v3(1, 0, 0) : v3(0, 1, 0)));
        vec3 t2 = v3_cross(nrm, t1);
        vec3 ring[7];
        for (int k = 0; k < 7; k++) {
            double ang = (k + rng_range(&rng, -0.3, 0.3)) * (2 * 3.14159265358979323846 / 7);
            double rad = rng_range(&rng, 0.01, 0.1) * v3_length(c);
            ring[k] = v3_add(c, v3_add(v3_scale(t1, rad * cos(ang)), v3_scale(t2, rad * sin(ang))));
        }
        for (int n = 0; n < 200; n++) {
            vec3 org = v3(c.x * rng_range(&rng, 0.5, 2), c.y * rng_range(&rng, 0.5, 2), c.z * rng_range(&rng, 0.5, 2));
            ray r = ray_make(org, v3_sub(c, org));
            assert_true(v3_near(v3_add(org, r.dir), c, 0));
            if (v3_dot(r.dir, nrm) == 0)
                continue;
            int hits = 0;
            for (int k = 0; k < 7; k++) {
                shape_hit h;
                hits += triangle_intersect(&r, c, ring[k], ring[(k + 1) % 7], INFINITY, &h);
            }
            rays++;
            misses += hits == 0;
        }
    }
    printf("# fan vertex: %d rays, %d missed\n", rays, misses);
    assert_true(rays > 9000);
    assert_int_equal(misses, 0);
}

typedef struct {
    vec3 p[3];
} tri_ctx;

static bool tri_fn(const void *ctx, const ray *r, double t_max, shape_hit *hit)
{
    const tri_ctx *t = ctx;
    return triangle_intersect(r, t->p[0], t->p[1], t->p[2], t_max, hit);
}

static void test_triangle_spawned_rays_never_self_intersect_at_any_scale(void **state)
{
    (void)state;
    /* Random triangles of size 1e-3..1e3 placed up to 1e3 from the origin;
     * rays from up to 1e4 triangle sizes away. */
    test_rng rng = {555};
    spawn_stats st = {0};
    for (int k = 0; k < 200; k++) {
        vec3 c = v3_scale(rng_unit_vector(&rng), rng_log(&rng, -2, 3));
        double size = rng_log(&rng, -3, 3);
        tri_ctx t;
        aabb b = aabb_empty();
        for (int i = 0; i < 3; i++) {
            t.p[i] = v3_madd(c, rng_unit_vector(&rng), size);
            b = aabb_add_point(b, t.p[i]);
        }
        spawn_test(tri_fn, &t, b, SPAWN_PLANAR, 1000 + k, 500, &st);
    }
    spawn_report("triangle", &st);
    assert_true(st.front_hits > 10000);
    assert_int_equal(st.reflect_rehits, 0);
    assert_int_equal(st.through_fail, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_triangle_axis_ray_hits_with_exact_t_and_barycentrics),
        cmocka_unit_test(test_triangle_back_face_hits_without_culling),
        cmocka_unit_test(test_triangle_oblique_ray_hits_centroid),
        cmocka_unit_test(test_triangle_edge_and_vertex_are_inclusive),
        cmocka_unit_test(test_triangle_degenerate_and_edge_on_miss),
        cmocka_unit_test(test_triangle_misses_behind_t_max_and_nan),
        cmocka_unit_test(test_triangle_rays_exactly_through_mesh_edges_and_vertices_never_miss),
        cmocka_unit_test(test_triangle_arbitrary_rays_through_flat_mesh_edges_never_miss),
        cmocka_unit_test(test_triangle_rays_exactly_through_fan_vertex_never_miss),
        cmocka_unit_test(test_triangle_spawned_rays_never_self_intersect_at_any_scale),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

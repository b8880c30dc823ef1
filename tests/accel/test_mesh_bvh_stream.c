/* test_mesh_bvh_stream.c - closest hits of streams of incoherent rays
 * (accel/mesh_bvh_stream.h) against the single-ray query, bit for bit: the t
 * (as bits) and triangle of every record, on random soups with rays of all
 * eight octants, every stream length 0..100 (whole groups of 16 and tails),
 * streams starting mid-array, rays inside the boxes, parallel and
 * axis-parallel rays (1/d infinite: the unfused box test), origins far off
 * (the fused test's slack too large), tnear > 0, short intervals, unusable
 * records (NaN, Inf, empty interval, zero direction), coincident triangles
 * (the tie rule), an empty mesh, bundles of rays that go down the tree
 * together (the AVX-512 stream's shared descent: rays of several octants in
 * one bundle, rays handed over at every depth, rays with more entries than
 * it keeps), and the benchmark meshes' camera and diffuse rays. Each test runs on 4-wide nodes (ray by ray), on 8-wide nodes in their
 * AVX-512 compilation where the CPU has it, and in their AVX2 compilation. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "accel/mesh_bvh.h"
#include "accel/mesh_bvh_stream.h"
#include "accel_fixtures.h"
#include "bench_fixtures.h"

/* cmocka state: 4 = 4-wide nodes, 8 = 8-wide (AVX-512 where the CPU has
 * it), 80 = 8-wide in the AVX2 compilation. */
static int kernel_of(void **state) { return state && *state ? *(int *)*state : 0; }

static mesh_bvh *build_k(const soup *s, int spatial, void **state)
{
    int k = kernel_of(state);
    mesh_bvh_options o = {spatial, 2, k == 80};
    prism_status st = PRISM_ERR_IO;
    mesh_bvh *b = mesh_bvh_build_width(s->pos, s->nv, s->idx, s->nt, &o, k == 4 ? 4 : 8, &st);
    assert_non_null(b);
    assert_int_equal(st, PRISM_OK);
    if (s->nt) {
        assert_int_equal(mesh_bvh_width(b), k == 4 ? 4 : 8);
        assert_true(mesh_bvh_uses_avx512(b) == (k == 8 && mesh_bvh_have_avx512()));
    }
    return b;
}

/* The stream's answers for n records against the single-ray query, record
 * by record; the record after the last stays untouched. Returns the hits. */
static long check_stream(const mesh_bvh *b, const float *rec, size_t n)
{
    mesh_hit_record *out = malloc((n + 1) * sizeof *out);
    assert_non_null(out);
    memset(out, 0xab, (n + 1) * sizeof *out);
    mesh_bvh_intersect_stream(b, rec, n, out);
    mesh_hit_record guard;
    memset(&guard, 0xab, sizeof guard);
    assert_memory_equal(&out[n], &guard, sizeof guard);
    long hits = 0;
    for (size_t i = 0; i < n; i++) {
        const float *r = rec + 8 * i;
        const float o[3] = {r[0], r[1], r[2]}, d[3] = {r[4], r[5], r[6]};
        mesh_hit h;
        mesh_hit_record want = {INFINITY, 0xffffffffu};
        if (mesh_bvh_intersect(b, o, d, r[3], r[7], &h)) {
            want.t = h.t;
            want.prim = h.prim;
            hits++;
        }
        if (memcmp(&want.t, &out[i].t, sizeof want.t) || want.prim != out[i].prim)
            fail_msg("record %zu of %zu: stream (%a, %u), single ray (%a, %u)", i, n, (double)out[i].t, out[i].prim,
                     (double)want.t, want.prim);
    }
    free(out);
    return hits;
}

/* n records from origins in [lo, hi)^3, directions uniform in all octants. */
static void random_records(float *rec, size_t n, rng *r, double lo, double hi)
{
    for (size_t i = 0; i < n; i++) {
        float *q = rec + 8 * i;
        for (int a = 0; a < 3; a++) {
            q[a] = (float)(lo + (hi - lo) * rnd(r));
            q[4 + a] = (float)(rnd(r) - 0.5);
        }
        q[3] = i % 5 == 1 ? 0.05f : 0.0f;
        q[7] = i % 4 == 2 ? (float)(0.05 + 0.5 * rnd(r)) : INFINITY;
    }
}

/* Every stream length 0..100, from the array's start and from the middle,
 * of rays from around and from inside the soup, with unusable records. */
static void test_every_length(void **state)
{
    soup s = random_soup(3000, 41);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {3};
    enum { N = 100 };
    float rec[8 * (N + 7)];
    long hits = 0, rays = 0;
    for (int trial = 0; trial < 4; trial++) {
        random_records(rec, N + 7, &r, trial & 1 ? 0.2 : -1.0, trial & 1 ? 0.8 : 2.0);
        if (trial >= 2) { /* unusable records among good ones */
            rec[8 * 3 + 0] = NAN;
            rec[8 * 9 + 3] = 2.0f, rec[8 * 9 + 7] = 1.0f;
            rec[8 * 17 + 4] = rec[8 * 17 + 5] = rec[8 * 17 + 6] = 0.0f;
            rec[8 * 20 + 5] = INFINITY;
            rec[8 * 31 + 1] = -INFINITY;
            rec[8 * 40 + 3] = NAN;
            rec[8 * 47 + 7] = NAN;
        }
        for (size_t n = 0; n <= N; n++) {
            hits += check_stream(b, rec, n);
            rays += (long)n;
        }
        for (size_t off = 1; off < 7; off += 2)
            hits += check_stream(b, rec + 8 * off, N);
    }
    assert_true(hits > rays / 10 && hits < rays - rays / 10); /* hits and misses both common */
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Long streams: many groups, all octants, one octant crowded. */
static void test_long_streams(void **state)
{
    soup s = random_soup(4000, 43);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {4};
    enum { N = 3000 };
    float *rec = malloc(sizeof(float) * 8 * N);
    assert_non_null(rec);
    random_records(rec, N, &r, -0.5, 1.5);
    for (int i = 0; i < N; i += 3)
        for (int a = 4; a < 7; a++)
            rec[8 * i + a] = fabsf(rec[8 * i + a]);
    long hits = check_stream(b, rec, N);
    assert_true(hits > N / 10);
    free(rec);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Directions along an axis, with one zero component, tiny components, in the
 * planes of vertices (slab planes of leaf boxes); origins far off, so the
 * fused box test's slack is too large and the unfused test runs. */
static void test_parallel_and_far_rays(void **state)
{
    soup s = random_soup(2000, 47);
    mesh_bvh *b = build_k(&s, 0, state);
    const float dirs[][3] = {{1, 0, 0},  {0, 0, -1},       {0, 1, 0},        {0.5f, 0, -1},
                             {0, -0.7f, 0.7f}, {-1, -1, -1}, {1e-20f, 1, 0}, {0.3f, -0.2f, 1}};
    rng r = {8};
    enum { N = 53 };
    float rec[8 * N];
    long hits = 0;
    for (size_t k = 0; k < sizeof dirs / sizeof dirs[0]; k++)
        for (int p = 0; p < 6; p++) {
            for (int i = 0; i < N; i++) {
                float *q = rec + 8 * i;
                const float *dk = dirs[(k + (size_t)(p == 5 ? i : 0)) % 8];
                double far = p == 4 ? 1e6 : 2.0;
                for (int a = 0; a < 3; a++) {
                    q[a] = (float)(0.1 + 0.8 * rnd(&r) - far * dk[a]);
                    q[4 + a] = dk[a];
                }
                if (p % 2 == 0) { /* in a vertex's plane on every axis the ray does not move along */
                    const float *v = s.pos + 3 * (size_t)(rnd(&r) * (double)s.nv);
                    for (int a = 0; a < 3; a++)
                        if (dk[a] == 0)
                            q[a] = v[a];
                }
                q[3] = 0.0f;
                q[7] = INFINITY;
            }
            hits += check_stream(b, rec, N);
        }
    assert_true(hits > 200);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Coincident triangles (each twice, under two indices) and shared edges:
 * among hits at one t the least index wins, in the stream as in single rays. */
static void test_ties(void **state)
{
    enum { G = 24 };
    soup s = {malloc(sizeof(float) * 9 * 2 * G * G), malloc(sizeof(uint32_t) * 3 * 2 * G * G), 0, 0};
    assert_non_null(s.pos);
    assert_non_null(s.idx);
    /* a G x G grid of triangles in the plane z = 0.5, each repeated later */
    for (int copy = 0; copy < 2; copy++)
        for (int y = 0; y < G; y++)
            for (int x = 0; x < G; x++) {
                size_t t = (size_t)copy * G * G + (size_t)y * G + (size_t)x;
                float v[3][3] = {{(float)x / G, (float)y / G, 0.5f},
                                 {(float)(x + 1) / G, (float)y / G, 0.5f},
                                 {(float)x / G, (float)(y + 1) / G, 0.5f}};
                if ((x + y) & 1) /* the other half of the cell */
                    v[0][0] = (float)(x + 1) / G, v[0][1] = (float)(y + 1) / G;
                memcpy(s.pos + 9 * t, v, sizeof v);
                for (int k = 0; k < 3; k++)
                    s.idx[3 * t + k] = (uint32_t)(3 * t + k);
            }
    s.nv = 3 * 2 * G * G;
    s.nt = 2 * G * G;
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {21};
    enum { N = 97 };
    float rec[8 * N];
    for (int i = 0; i < N; i++) {
        float *q = rec + 8 * i;
        /* through grid vertices and edges half the time */
        double gx = i % 2 ? floor(rnd(&r) * G) / G : rnd(&r), gy = i % 3 ? floor(rnd(&r) * G) / G : rnd(&r);
        double dx = rnd(&r) - 0.5, dy = rnd(&r) - 0.5, dz = i % 2 ? 1.0 : -1.0;
        q[0] = (float)(gx - 0.5 * dx), q[1] = (float)(gy - 0.5 * dy), q[2] = (float)(0.5 - 0.5 * dz);
        q[4] = (float)dx, q[5] = (float)dy, q[6] = (float)dz;
        q[3] = 0.0f, q[7] = INFINITY;
    }
    long hits = check_stream(b, rec, N);
    assert_true(hits > N / 2);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Bundles of 16 rays that share their first nodes, so that the 16 go down
 * the tree together (mesh_bvh_stream_hybrid.h) and leave it at every depth:
 * nearly one origin and direction, directions straddling the axis planes
 * (rays of several octants in one bundle), origins inside the boxes, short
 * intervals (each ray's t_max its own), some rays unusable or without the
 * fused test (far off) among the others. */
static void test_bundles(void **state)
{
    soup s = random_soup(5000, 53);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {31};
    enum { N = 16 * 40 };
    float *rec = malloc(sizeof(float) * 8 * N);
    assert_non_null(rec);
    long hits = 0, rays = 0;
    for (int trial = 0; trial < 24; trial++) {
        double spread = trial % 3 == 0 ? 1e-3 : trial % 3 == 1 ? 0.05 : 0.4; /* direction spread */
        for (int g = 0; g < N / 16; g++) {
            double o[3], d[3];
            for (int a = 0; a < 3; a++) {
                o[a] = trial & 4 ? 0.2 + 0.6 * rnd(&r) : -0.5 + 2.0 * rnd(&r); /* inside the soup, or around */
                d[a] = rnd(&r) - 0.5;
            }
            if (trial & 8) /* along an axis: the bundle straddles two planes of signs */
                d[g % 3] = 0, d[(g + 1) % 3] = 0, d[(g + 2) % 3] = g & 1 ? 1 : -1;
            for (int i = 0; i < 16; i++) {
                float *q = rec + 8 * (16 * g + i);
                for (int a = 0; a < 3; a++) {
                    q[a] = (float)(o[a] + 1e-3 * (rnd(&r) - 0.5));
                    q[4 + a] = (float)(d[a] + spread * (rnd(&r) - 0.5));
                }
                q[3] = i % 7 == 3 ? 0.1f : 0.0f;
                q[7] = i % 5 == 1 ? (float)(0.05 + 0.3 * rnd(&r)) : INFINITY;
                if (trial & 16 && i == 5) /* far off: no fused test */
                    for (int a = 0; a < 3; a++)
                        q[a] -= 1e6f * q[4 + a];
                if (trial & 16 && i == 9)
                    q[6] = NAN;
            }
        }
        hits += check_stream(b, rec, N);
        hits += check_stream(b, rec + 8 * 7, N - 7); /* bundles split across groups */
        rays += 2 * N - 7;
    }
    assert_true(hits > rays / 10 && hits < rays - rays / 10);
    free(rec);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* A row of small triangles along x, bundles of rays along it: a ray enters
 * hundreds of leaves' boxes, more than the shared descent keeps for a ray
 * (such rays start again from the root); and bundles across the row. */
static void test_row_of_leaves(void **state)
{
    enum { T = 4000 };
    soup s = {malloc(sizeof(float) * 9 * T), malloc(sizeof(uint32_t) * 3 * T), 3 * T, T};
    assert_non_null(s.pos);
    assert_non_null(s.idx);
    rng r = {37};
    for (int t = 0; t < T; t++) {
        double x = (double)t / T, y = 0.5 + 0.01 * (rnd(&r) - 0.5), z = 0.5 + 0.01 * (rnd(&r) - 0.5);
        float v[3][3] = {{(float)x, (float)(y - 0.02), (float)(z - 0.02)},
                         {(float)x, (float)(y + 0.02), (float)(z - 0.01)},
                         {(float)(x + 0.2 / T), (float)(y - 0.01), (float)(z + 0.02)}};
        memcpy(s.pos + 9 * t, v, sizeof v);
        for (int k = 0; k < 3; k++)
            s.idx[3 * t + k] = (uint32_t)(3 * t + k);
    }
    mesh_bvh *b = build_k(&s, 0, state);
    enum { N = 16 * 12 };
    float rec[8 * N];
    long hits = 0;
    for (int trial = 0; trial < 6; trial++) {
        for (int i = 0; i < N; i++) {
            float *q = rec + 8 * i;
            int along = trial < 4;
            double sgn = trial & 1 ? -1.0 : 1.0;
            /* slopes of 0.004-0.006 (not tinier: the rays keep the fused
             * test), through the row's middle at x = 0.5 */
            double dy = (i & 1 ? 1 : -1) * (0.004 + 0.002 * rnd(&r)), dz = (i & 2 ? 1 : -1) * (0.004 + 0.002 * rnd(&r));
            double x0 = along ? 0.5 - sgn : rnd(&r);
            q[0] = (float)x0;
            q[1] = (float)(0.5 + 0.002 * (rnd(&r) - 0.5) - (along ? dy * sgn : 1.0));
            q[2] = (float)(0.5 + 0.002 * (rnd(&r) - 0.5) - (along ? dz * sgn : 0.0));
            q[4] = (float)(along ? sgn : dz);
            q[5] = (float)(along ? dy : 1.0);
            q[6] = (float)dz;
            q[3] = 0.0f;
            q[7] = trial == 2 && i % 2 ? 1.2f : INFINITY;
        }
        hits += check_stream(b, rec, N);
    }
    assert_true(hits > N);
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_empty_mesh_and_stream(void **state)
{
    soup s = {NULL, NULL, 0, 0};
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {2};
    float rec[8 * 20];
    random_records(rec, 20, &r, 0, 1);
    assert_int_equal(check_stream(b, rec, 20), 0);
    assert_int_equal(check_stream(b, rec, 0), 0);
    mesh_bvh_free(b);
}

static void test_spatial_split_bvh(void **state)
{
    soup s = random_soup(2000, 49);
    mesh_bvh *b = build_k(&s, 1, state);
    rng r = {10};
    enum { N = 400 };
    float rec[8 * N];
    random_records(rec, N, &r, -0.5, 1.5);
    assert_true(check_stream(b, rec, N) > N / 10);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* The benchmark meshes: a 96 x 96 camera framed as shared/bench/embree's
 * embree_rays.c frames it (those rays as a stream too), then from each hit
 * one diffuse ray (a hemisphere about the normal, all octants), in hit order:
 * the incoherent set the stream is for. */
static void bench_mesh(void **state, const char *name)
{
    soup s;
    bench_soup(name, &s);
    mesh_bvh *b = build_k(&s, 0, state);
    bench_view v = bench_frame(b);
    enum { W = 96, H = 96 };
    float *cam = malloc(sizeof(float) * 8 * W * H), *dif = malloc(sizeof(float) * 8 * W * H);
    assert_non_null(cam);
    assert_non_null(dif);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            float *q = cam + 8 * ((size_t)y * W + (size_t)x);
            bench_camera_ray(&v, x, y, W, H, q, q + 4);
            q[3] = 0.0f, q[7] = INFINITY;
        }
    assert_true(check_stream(b, cam, (size_t)W * H) > W * H / 10);
    rng r = {17};
    size_t nd = 0;
    for (size_t i = 0; i < (size_t)W * H; i++) {
        const float *q = cam + 8 * i;
        const float o[3] = {q[0], q[1], q[2]}, d[3] = {q[4], q[5], q[6]};
        mesh_hit h;
        double n[3];
        if (!mesh_bvh_intersect(b, o, d, 0.0f, INFINITY, &h) || !bench_hit_normal(&s, h.prim, d, n))
            continue;
        /* a direction in the hemisphere about n: a random one, flipped into it */
        double u[3] = {rnd(&r) - 0.5, rnd(&r) - 0.5, rnd(&r) - 0.5}, un = 0;
        for (int a = 0; a < 3; a++)
            un += u[a] * n[a];
        float *p = dif + 8 * nd++;
        for (int a = 0; a < 3; a++) {
            p[a] = (float)(o[a] + (double)h.t * d[a] + n[a] * 1e-4 * v.diag);
            p[4 + a] = (float)(un < 0 ? u[a] - 2 * un * n[a] : u[a]);
        }
        p[3] = 0.0f, p[7] = INFINITY;
    }
    assert_true(nd > W * H / 10);
    long hits = check_stream(b, dif, nd);
    assert_true(hits > 0 && hits < (long)nd);
    free(cam);
    free(dif);
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_bench_bunny(void **state) { bench_mesh(state, "bunny"); }
static void test_bench_sponza(void **state) { bench_mesh(state, "crytek_sponza"); }
static void test_bench_dragon(void **state)
{
    if (bench_dragon_skipped())
        skip();
    bench_mesh(state, "dragon");
}

static int k4 = 4, k8 = 8, k8_avx2 = 80;

int main(void)
{
#define T(name, k) cmocka_unit_test_prestate(name, &k)
#define ALL_TESTS(k)                        \
    T(test_every_length, k),                \
    T(test_long_streams, k),                \
    T(test_parallel_and_far_rays, k),       \
    T(test_ties, k),                        \
    T(test_bundles, k),                     \
    T(test_row_of_leaves, k),               \
    T(test_empty_mesh_and_stream, k),       \
    T(test_spatial_split_bvh, k),           \
    T(test_bench_bunny, k),                 \
    T(test_bench_sponza, k),                \
    T(test_bench_dragon, k),
    const struct CMUnitTest tests4[] = {ALL_TESTS(k4)};
    const struct CMUnitTest tests8[] = {ALL_TESTS(k8)};
    const struct CMUnitTest tests8_avx2[] = {ALL_TESTS(k8_avx2)};
    int failed = cmocka_run_group_tests_name("4-wide nodes: ray by ray (SSE2 fallback)", tests4, NULL, NULL);
    if (!mesh_bvh_have_avx2()) {
        fprintf(stderr, "skipping the 8-wide groups: this CPU has no AVX2\n");
        return failed;
    }
    if (mesh_bvh_have_avx512())
        failed += cmocka_run_group_tests_name("8-wide nodes, AVX-512 compilation", tests8, NULL, NULL);
    else
        fprintf(stderr, "skipping the AVX-512 group: this CPU has no AVX-512F/VL\n");
    failed += cmocka_run_group_tests_name("8-wide nodes, AVX2 compilation", tests8_avx2, NULL, NULL);
    return failed;
}

/* test_mesh_bvh_packet.c - the packet queries (accel/mesh_bvh_packet.h)
 * against the single-ray ones, bit for bit: t, u, v and prim of every closest
 * hit, every occlusion answer, for every shape of the active mask, on random
 * soups, rays starting inside boxes, parallel and axis-parallel rays, mixed
 * and unusable lanes, ties between coincident triangles, empty packets and
 * meshes, and the benchmark meshes' camera, shadow and diffuse rays; the
 * records entry points (streams of packets) likewise, with tails, and the
 * any-hit streams of incoherent rays (mesh_bvh_occluded_stream). Each
 * test runs on 4-wide nodes (the SSE2 fallback: ray by ray), on 8-wide nodes
 * in their AVX-512VL and AVX2 compilations (the packet traversal), and with
 * the packet traversal switched off on 8-wide nodes, and on 8-wide nodes with
 * packets of 16 (the AVX-512 16-lane kernel where the CPU has AVX-512F; two
 * packets of 8 in every other group): every 8-ray packet checked is also
 * checked widened to 16 rays under 16-bit masks of many shapes; and once more
 * with the 16-lane any-hit records always regrouped by origin
 * (mesh_bvh_packet_order.h), which long record streams exercise in every
 * group. */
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
#include "accel/mesh_bvh_packet.h"
#include "accel_fixtures.h"
#include "bench_fixtures.h"

/* cmocka state: 4 = 4-wide nodes, 8 = 8-wide (AVX-512VL where the CPU has
 * it) with packets of 8 throughout, 16 = 8-wide with the 16-lane AVX-512
 * packets, 80 = 8-wide in the AVX2 compilation, 81 = 8-wide with the packet
 * traversal forced off (ray by ray). */
static int kernel_of(void **state) { return state && *state ? *(int *)*state : 0; }

static int current_kernel; /* of the last build_k */

static mesh_bvh *build_k(const soup *s, int spatial, void **state)
{
    int k = kernel_of(state);
    current_kernel = k;
    mesh_bvh_options o = {spatial, 2, k == 80};
    mesh_bvh_packet_max_width(k == 16 || k == 161 ? 16 : 8);
    mesh_bvh_packet_sort_mode(k == 161 ? 1 : 0);
    if (k == 161)
        k = 16; /* 16-lane packets, any-hit records always regrouped */
    prism_status st = PRISM_ERR_IO;
    mesh_bvh *b = mesh_bvh_build_width(s->pos, s->nv, s->idx, s->nt, &o, k == 4 ? 4 : 8, &st);
    assert_non_null(b);
    assert_int_equal(st, PRISM_OK);
    mesh_bvh_packet_force_single(k == 81);
    assert_true(mesh_bvh_packet_is_simd(b) == (k == 8 || k == 16 || k == 80));
    if (s->nt)
        assert_int_equal(mesh_bvh_packet_width(b), k == 16 ? 16 : k == 8 || k == 80 ? 8 : 1);
    return b;
}

typedef struct {
    long packets, lanes, hits, occluded;
} tally;

static void set_lane(mesh_ray8 *R, int i, const float o[3], const float d[3], float tnear, float tfar)
{
    for (int a = 0; a < 3; a++) {
        R->org[a][i] = o[a];
        R->dir[a][i] = d[a];
    }
    R->tnear[i] = tnear;
    R->tfar[i] = tfar;
}

/* mesh_bvh_occluded_stream on n records against the single-ray any-hit
 * query, record by record; the byte after the last stays untouched. */
static void check_stream(const mesh_bvh *b, const float *rec, size_t n)
{
    uint8_t *occ = malloc(n + 1);
    assert_non_null(occ);
    memset(occ, 0xab, n + 1);
    mesh_bvh_occluded_stream(b, rec, n, occ);
    assert_int_equal(occ[n], 0xab);
    for (size_t i = 0; i < n; i++) {
        const float *r = rec + 8 * i;
        const float o[3] = {r[0], r[1], r[2]}, d[3] = {r[4], r[5], r[6]};
        if (occ[i] != (mesh_bvh_occluded(b, o, d, r[3], r[7], NULL, NULL) ? 1 : 0)) {
            fprintf(stderr, "stream record %zu of %zu: %d\n", i, n, occ[i]);
            fail();
        }
    }
    free(occ);
}

/* The records entry points (mesh_bvh_intersect_records / _occluded_records)
 * on n ray records against the single-ray queries, record by record, t to
 * the bit; the record after the last must stay untouched. */
static void check_records(const mesh_bvh *b, const float *rec, size_t n)
{
    mesh_hit_record *out = malloc((n + 1) * sizeof *out);
    uint8_t *occ = malloc(n + 1);
    assert_non_null(out);
    assert_non_null(occ);
    memset(out, 0xab, (n + 1) * sizeof *out);
    memset(occ, 0xab, n + 1);
    mesh_bvh_intersect_records(b, rec, n, out);
    mesh_bvh_occluded_records(b, rec, n, occ);
    check_stream(b, rec, n);
    unsigned char untouched[sizeof *out];
    memset(untouched, 0xab, sizeof untouched);
    assert_memory_equal(&out[n], untouched, sizeof untouched);
    assert_int_equal(occ[n], 0xab);
    for (size_t i = 0; i < n; i++) {
        const float *r = rec + 8 * i;
        const float o[3] = {r[0], r[1], r[2]}, d[3] = {r[4], r[5], r[6]};
        mesh_hit sh;
        bool hit = mesh_bvh_intersect(b, o, d, r[3], r[7], &sh);
        mesh_hit_record want = {hit ? sh.t : INFINITY, hit ? sh.prim : 0xffffffffu};
        if (memcmp(&out[i], &want, sizeof want)) {
            fprintf(stderr, "record %zu of %zu: t=%a prim=%u, single t=%a prim=%u\n", i, n, out[i].t, out[i].prim,
                    want.t, want.prim);
            fail();
        }
        assert_int_equal(occ[i], mesh_bvh_occluded(b, o, d, r[3], r[7], NULL, NULL) ? 1 : 0);
    }
    free(out);
    free(occ);
}

/* Lanes 0..k-1 of a packet as ray records. */
static void records_of(const mesh_ray8 *R, unsigned k, float *rec)
{
    for (unsigned i = 0; i < k; i++) {
        float *r = rec + 8 * i;
        for (int a = 0; a < 3; a++) {
            r[a] = R->org[a][i];
            r[4 + a] = R->dir[a][i];
        }
        r[3] = R->tnear[i];
        r[7] = R->tfar[i];
    }
}

/* Lane i of a packet's answers (hit mask hm, occlusion mask om, hit ph)
 * against the single-ray queries on its ray, t, u, v and prim to the bit. */
static void check_lane(const mesh_bvh *b, const float o[3], const float d[3], float tnear, float tfar, int i,
                       unsigned hm, unsigned om, const mesh_hit *ph, tally *t)
{
    mesh_hit sh;
    bool hit = mesh_bvh_intersect(b, o, d, tnear, tfar, &sh);
    bool occ = mesh_bvh_occluded(b, o, d, tnear, tfar, NULL, NULL);
    t->lanes++;
    assert_int_equal((hm >> i) & 1, hit);
    assert_int_equal((om >> i) & 1, occ);
    if (hit) {
        if (memcmp(ph, &sh, sizeof sh)) {
            fprintf(stderr, "lane %d: packet t=%a u=%a v=%a prim=%u, single t=%a u=%a v=%a prim=%u\n", i, ph->t,
                    ph->u, ph->v, ph->prim, sh.t, sh.u, sh.v, sh.prim);
            fail();
        }
        t->hits++;
    }
    t->occluded += occ;
}

static void assert_untouched(const mesh_hit *h)
{
    unsigned char untouched[sizeof(mesh_hit)];
    memset(untouched, 0xab, sizeof untouched);
    assert_memory_equal(h, untouched, sizeof untouched);
}

/* One packet under one mask, both queries, against the single-ray ones lane
 * by lane; outputs of inactive lanes must stay untouched. A mask of the
 * first k lanes also goes through the records entry points as k records. */
static void check_packet(const mesh_bvh *b, const mesh_ray8 *R, unsigned mask, tally *t)
{
    mesh_hit ph[MESH_PACKET_SIZE];
    memset(ph, 0xab, sizeof ph);
    unsigned hm = mesh_bvh_intersect_packet(b, R, mask, ph);
    unsigned om = mesh_bvh_occluded_packet(b, R, mask);
    if ((mask & (mask + 1)) == 0) {
        float rec[8 * MESH_PACKET_SIZE];
        unsigned k = (unsigned)__builtin_popcount(mask);
        records_of(R, k, rec);
        check_records(b, rec, k);
    }
    assert_int_equal(hm & ~mask, 0);
    assert_int_equal(om & ~mask, 0);
    t->packets++;
    for (int i = 0; i < MESH_PACKET_SIZE; i++) {
        const float o[3] = {R->org[0][i], R->org[1][i], R->org[2][i]};
        const float d[3] = {R->dir[0][i], R->dir[1][i], R->dir[2][i]};
        if (!((mask >> i) & 1))
            assert_untouched(&ph[i]);
        else
            check_lane(b, o, d, R->tnear[i], R->tfar[i], i, hm, om, &ph[i], t);
    }
}

/* A 16-ray packet under one 16-bit mask against the single-ray queries,
 * lane by lane (t, u, v, prim); inactive lanes' outputs stay untouched. */
static void check_packet16(const mesh_bvh *b, const mesh_ray16 *R, unsigned mask, tally *t)
{
    mesh_hit ph[MESH_PACKET16_SIZE];
    memset(ph, 0xab, sizeof ph);
    unsigned hm = mesh_bvh_intersect_packet16(b, R, mask, ph);
    unsigned om = mesh_bvh_occluded_packet16(b, R, mask);
    assert_int_equal(hm & ~mask, 0);
    assert_int_equal(om & ~mask, 0);
    t->packets++;
    for (int i = 0; i < MESH_PACKET16_SIZE; i++) {
        const float o[3] = {R->org[0][i], R->org[1][i], R->org[2][i]};
        const float d[3] = {R->dir[0][i], R->dir[1][i], R->dir[2][i]};
        if (!((mask >> i) & 1))
            assert_untouched(&ph[i]);
        else
            check_lane(b, o, d, R->tnear[i], R->tfar[i], i, hm, om, &ph[i], t);
    }
}

/* Lane i of an 8-ray packet into lane j of a 16-ray one. */
static void copy_lane16(mesh_ray16 *W, int j, const mesh_ray8 *R, int i)
{
    for (int a = 0; a < 3; a++) {
        W->org[a][j] = R->org[a][i];
        W->dir[a][j] = R->dir[a][i];
    }
    W->tnear[j] = R->tnear[i];
    W->tfar[j] = R->tfar[i];
}

/* Two 8-ray packets as one of 16 (A in lanes 0..7, B in 8..15). */
static void widen16(mesh_ray16 *W, const mesh_ray8 *A, const mesh_ray8 *B)
{
    for (int i = 0; i < 8; i++) {
        copy_lane16(W, i, A, i);
        copy_lane16(W, 8 + i, B, i);
    }
}

/* A packet of 8 widened to 16 (lanes 8..15: its lanes in another order),
 * under 16-bit masks of many shapes (a few where packets of 16 are two of 8):
 * 8-bit masks in both halves (every 7th),
 * every single lane, every prefix and suffix. */
static void check_masks16(const mesh_bvh *b, const mesh_ray8 *R, tally *t)
{
    mesh_ray16 W;
    for (int i = 0; i < 8; i++) {
        copy_lane16(&W, i, R, i);
        copy_lane16(&W, 8 + i, R, (5 * i + 3) % 8);
    }
    if (current_kernel != 16) { /* two packets of 8 here: a few shapes suffice */
        const unsigned few[] = {0xffff, 0x00ff, 0xff00, 0x5a5a, 0x8001, 0x0100};
        for (size_t i = 0; i < sizeof few / sizeof few[0]; i++)
            check_packet16(b, &W, few[i], t);
        return;
    }
    for (unsigned m = 0; m < 256; m += 7) {
        unsigned rev = 0;
        for (int i = 0; i < 8; i++)
            rev |= ((m >> i) & 1u) << (7 - i);
        check_packet16(b, &W, m | rev << 8, t);
    }
    for (int i = 0; i <= 16; i++) {
        check_packet16(b, &W, (1u << i) >> 1, t);
        check_packet16(b, &W, ((1u << i) - 1) & 0xffffu, t);
        check_packet16(b, &W, 0xffffu & ~((1u << i) - 1), t);
    }
    check_packet16(b, &W, 0xffff0000u, t); /* bits beyond the packet are ignored */
}

static void check_all_masks(const mesh_bvh *b, const mesh_ray8 *R, tally *t)
{
    for (unsigned mask = 0; mask < 256; mask++)
        check_packet(b, R, mask, t);
    check_masks16(b, R, t);
}

/* Bench packets of 8 gathered in pairs and checked as packets of 16. */
typedef struct {
    mesh_ray8 first;
    int have;
} pair16;

static void pair16_add(const mesh_bvh *b, pair16 *q, const mesh_ray8 *R, tally *t)
{
    if (!q->have) {
        q->first = *R;
        q->have = 1;
        return;
    }
    mesh_ray16 W;
    widen16(&W, &q->first, R);
    check_packet16(b, &W, 0xffff, t);
    check_packet16(b, &W, 0x3cc3, t);
    q->have = 0;
}

/* A coherent packet: origins within `spread` of o0, directions towards points
 * within `aim_spread` of target. */
static void coherent_packet(mesh_ray8 *R, rng *r, const double o0[3], double spread, const double target[3],
                            double aim_spread, float tfar)
{
    for (int i = 0; i < MESH_PACKET_SIZE; i++) {
        float o[3], d[3];
        for (int a = 0; a < 3; a++) {
            o[a] = (float)(o0[a] + spread * (rnd(r) - 0.5));
            d[a] = (float)(target[a] + aim_spread * (rnd(r) - 0.5) - o[a]);
        }
        set_lane(R, i, o, d, 0, tfar);
    }
}

static void test_random_rays_every_mask(void **state)
{
    soup s = random_soup(3000, 11);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {5};
    tally t = {0};
    mesh_ray8 R;
    for (int p = 0; p < 24; p++) {
        double o0[3] = {rnd(&r) * 3 - 1, rnd(&r) * 3 - 1, rnd(&r) * 3 - 1}, tg[3] = {rnd(&r), rnd(&r), rnd(&r)};
        int kind = p % 3; /* coherent, loosely coherent, incoherent */
        float tfar = p % 4 == 3 ? (float)(0.5 + rnd(&r)) : INFINITY;
        coherent_packet(&R, &r, o0, kind == 0 ? 0.01 : kind == 1 ? 0.2 : 2.0, tg, kind == 0 ? 0.05 : 1.0, tfar);
        check_all_masks(b, &R, &t);
    }
    assert_true(t.hits > 5000 && t.occluded > 5000);
    assert_true(t.hits < t.lanes);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Streams of every length 0..41 (whole packets and tails), of coherent
 * packets, of rays mixing directions, and of unusable records. */
static void test_record_streams(void **state)
{
    soup s = random_soup(2000, 23);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {9};
    enum { N = 41 };
    float rec[8 * N];
    for (int trial = 0; trial < 12; trial++) {
        double o0[3] = {rnd(&r) * 3 - 1, rnd(&r) * 3 - 1, rnd(&r) * 3 - 1}, tg[3] = {rnd(&r), rnd(&r), rnd(&r)};
        for (int i = 0; i < N; i++) {
            double spread = trial % 3 == 0 ? 0.01 : trial % 3 == 1 ? 0.3 : 2.0;
            float *q = rec + 8 * i;
            for (int a = 0; a < 3; a++) {
                q[a] = (float)(o0[a] + spread * (rnd(&r) - 0.5));
                q[4 + a] = (float)(tg[a] + spread * (rnd(&r) - 0.5) - q[a]);
            }
            q[3] = trial % 4 == 1 ? 0.1f : 0.0f;
            q[7] = trial % 4 == 2 ? (float)(0.3 + rnd(&r)) : INFINITY;
        }
        if (trial == 11) { /* unusable records among good ones: NaN, empty interval, zero direction */
            rec[8 * 3 + 0] = NAN;
            rec[8 * 9 + 3] = 2.0f, rec[8 * 9 + 7] = 1.0f;
            rec[8 * 17 + 4] = rec[8 * 17 + 5] = rec[8 * 17 + 6] = 0.0f;
        }
        for (size_t n = 0; n <= N; n++)
            check_records(b, rec, n);
        check_records(b, rec + 8 * 5, N - 5); /* packets that start mid-stream */
    }
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Streams of incoherent rays: all eight octants interleaved, more than a
 * stream's 32 rays in some octants, rays from inside the mesh's boxes, short
 * and infinite intervals, unusable records and axis-parallel directions
 * among them. */
static void test_occlusion_streams(void **state)
{
    soup s = random_soup(3000, 31);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {12};
    enum { N = 700 };
    float *rec = malloc(sizeof(float) * 8 * N);
    assert_non_null(rec);
    long occluded = 0;
    for (int trial = 0; trial < 4; trial++) {
        for (int i = 0; i < N; i++) {
            float *q = rec + 8 * i;
            for (int a = 0; a < 3; a++) {
                q[a] = (float)(trial & 1 ? 0.2 + 0.6 * rnd(&r) : rnd(&r) * 3 - 1);
                q[4 + a] = (float)(rnd(&r) - 0.5);
            }
            if (trial == 2 && i % 3 == 0) /* one octant crowded: streams fill and restart */
                q[4] = (float)fabs(q[4]), q[5] = (float)fabs(q[5]), q[6] = (float)fabs(q[6]);
            if (i % 37 == 5)
                q[4] = q[5] = 0.0f; /* along z */
            q[3] = i % 5 == 1 ? 0.05f : 0.0f;
            q[7] = i % 4 == 2 ? (float)(0.05 + 0.5 * rnd(&r)) : INFINITY;
        }
        rec[8 * 7 + 1] = NAN;
        rec[8 * 11 + 3] = 3.0f, rec[8 * 11 + 7] = 1.0f;
        rec[8 * 13 + 4] = rec[8 * 13 + 5] = rec[8 * 13 + 6] = 0.0f;
        rec[8 * 17 + 6] = -INFINITY;
        check_stream(b, rec, N);
        check_stream(b, rec + 8 * 3, N - 3);
        uint8_t *occ = malloc(N);
        assert_non_null(occ);
        mesh_bvh_occluded_stream(b, rec, N, occ);
        for (int i = 0; i < N; i++)
            occluded += occ[i];
        free(occ);
    }
    assert_true(occluded > N / 2 && occluded < 4 * N - N / 2); /* both answers well represented */
    free(rec);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Long any-hit record streams, which the 16-lane kernel regroups by origin
 * in windows (always in the group that forces it, where its probe finds
 * divergent packets otherwise): more than two windows, lengths that leave
 * short runs and part packets, all octants, rays in scanline order and in
 * random order, from inside the mesh's boxes, unusable records among them;
 * every answer against the single-ray query. */
static void test_regrouped_records(void **state)
{
    soup s = random_soup(4000, 41);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {44};
    enum { N = 17003 };
    float *rec = malloc(sizeof(float) * 8 * N);
    assert_non_null(rec);
    for (int trial = 0; trial < 3; trial++) {
        const double light[3] = {0.4, 3.0, 0.7};
        for (int i = 0; i < N; i++) {
            float *q = rec + 8 * i;
            if (trial == 0) { /* rows of a grid of origins towards a point light, as a renderer's shadow rays */
                int x = i % 181, y = i / 181;
                double o[3] = {-1 + 3.0 * x / 181, -1 + 3.0 * (y % 50) / 50, 0.3 + 0.2 * sin(0.1 * x + 0.3 * y)};
                for (int a = 0; a < 3; a++) {
                    q[a] = (float)o[a];
                    q[4 + a] = (float)(light[a] - o[a]);
                }
                q[3] = 0.0f, q[7] = 0.9999f;
            } else { /* random origins and directions, every octant */
                for (int a = 0; a < 3; a++) {
                    q[a] = (float)(trial == 1 ? rnd(&r) * 3 - 1 : 0.2 + 0.6 * rnd(&r));
                    q[4 + a] = (float)(rnd(&r) - 0.5);
                }
                q[3] = i % 5 == 1 ? 0.05f : 0.0f;
                q[7] = i % 4 == 2 ? (float)(0.05 + 0.5 * rnd(&r)) : INFINITY;
            }
        }
        for (int i = 5; i < N; i += 997) { /* unusable records: NaN, empty interval, zero direction, inf */
            rec[8 * i + 1] = NAN;
            rec[8 * (i + 1) + 3] = 3.0f, rec[8 * (i + 1) + 7] = 1.0f;
            rec[8 * (i + 2) + 4] = rec[8 * (i + 2) + 5] = rec[8 * (i + 2) + 6] = 0.0f;
            rec[8 * (i + 3) + 6] = -INFINITY;
        }
        uint8_t *occ = malloc(N + 1), *want = malloc(N);
        assert_non_null(occ);
        assert_non_null(want);
        long occluded = 0;
        for (int i = 0; i < N; i++) {
            const float *q = rec + 8 * i;
            const float o[3] = {q[0], q[1], q[2]}, d[3] = {q[4], q[5], q[6]};
            want[i] = mesh_bvh_occluded(b, o, d, q[3], q[7], NULL, NULL) ? 1 : 0;
            occluded += want[i];
        }
        assert_true(occluded > N / 20 && occluded < N - N / 20); /* both answers well represented */
        static const size_t starts[] = {0, 3, 1026}, lens[] = {N, 8192 + 4096 + 1, 2 * 8192, 2049, 2048 + 16 * 5 + 3};
        for (size_t si = 0; si < sizeof starts / sizeof *starts; si++)
            for (size_t li = 0; li < sizeof lens / sizeof *lens; li++) {
                size_t s0 = starts[si], n = lens[li] < N - s0 ? lens[li] : N - s0;
                memset(occ, 0xab, N + 1);
                mesh_bvh_occluded_records(b, rec + 8 * s0, n, occ);
                assert_int_equal(occ[n], 0xab);
                for (size_t i = 0; i < n; i++)
                    if (occ[i] != want[s0 + i]) {
                        fprintf(stderr, "trial %d, records %zu..%zu: record %zu: %d, single %d\n", trial, s0,
                                s0 + n, s0 + i, occ[i], want[s0 + i]);
                        fail();
                    }
            }
        free(occ);
        free(want);
    }
    free(rec);
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_rays_starting_inside_boxes(void **state)
{
    soup s = random_soup(4000, 12);
    mesh_bvh *b = build_k(&s, 0, state);
    rng r = {6};
    tally t = {0};
    mesh_ray8 R;
    for (int p = 0; p < 64; p++) {
        double o0[3] = {0.2 + 0.6 * rnd(&r), 0.2 + 0.6 * rnd(&r), 0.2 + 0.6 * rnd(&r)};
        double tg[3] = {rnd(&r) * 3 - 1, rnd(&r) * 3 - 1, rnd(&r) * 3 - 1};
        coherent_packet(&R, &r, o0, 0.02, tg, 0.3, p & 1 ? 0.3f : INFINITY);
        if (p & 2) /* some starting beyond tnear = 0 */
            for (int i = 0; i < 8; i++)
                R.tnear[i] = (float)(0.05 * rnd(&r));
        for (unsigned mask = 0; mask < 256; mask += (p & 4) ? 1 : 17)
            check_packet(b, &R, mask, &t);
    }
    assert_true(t.hits > 1000 && t.occluded > 1000);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* All eight rays with one direction: oblique, along an axis (1/d infinite:
 * those take the single-ray query), with one zero component, and in the
 * planes of vertices (slab planes of leaf boxes). */
static void test_parallel_rays(void **state)
{
    soup s = random_soup(2000, 13);
    mesh_bvh *b = build_k(&s, 0, state);
    tally t = {0};
    mesh_ray8 R;
    const float dirs[][3] = {{0.3f, -0.2f, 1}, {1, 0, 0}, {0, 0, -1}, {0, 1, 0}, {0.5f, 0, -1}, {0, -0.7f, 0.7f},
                             {-1, -1, -1}, {1e-20f, 1, 0}};
    rng r = {7};
    for (size_t k = 0; k < sizeof dirs / sizeof dirs[0]; k++)
        for (int p = 0; p < 24; p++) {
            for (int i = 0; i < 8; i++) {
                float o[3];
                for (int a = 0; a < 3; a++)
                    o[a] = (float)(0.1 + 0.8 * rnd(&r)) - 2 * dirs[k][a];
                if (p % 3 == 0) { /* in a vertex's plane on every axis the ray does not move along */
                    const float *v = s.pos + 3 * (size_t)(rnd(&r) * (double)s.nv);
                    for (int a = 0; a < 3; a++)
                        if (dirs[k][a] == 0)
                            o[a] = v[a];
                }
                set_lane(&R, i, o, dirs[k], 0, INFINITY);
            }
            check_all_masks(b, &R, &t);
        }
    assert_true(t.hits > 1000);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Lanes the packet cannot take (NaN, Inf, zero direction, empty interval,
 * other direction signs, other dominant axis) beside ones it can. */
static void test_mixed_and_unusable_lanes(void **state)
{
    soup s = random_soup(2000, 14);
    mesh_bvh *b = build_k(&s, 0, state);
    tally t = {0};
    mesh_ray8 R;
    rng r = {8};
    for (int p = 0; p < 40; p++) {
        double o0[3] = {-0.5, 0.5, 0.5}, tg[3] = {0.5, 0.5, 0.5};
        coherent_packet(&R, &r, o0, 0.05, tg, 0.8, INFINITY);
        int lane = p % 8;
        float o[3] = {R.org[0][lane], R.org[1][lane], R.org[2][lane]};
        float d[3] = {R.dir[0][lane], R.dir[1][lane], R.dir[2][lane]};
        switch (p % 5) {
        case 0: d[1] = NAN; break;
        case 1: o[2] = INFINITY; break;
        case 2: d[0] = d[1] = d[2] = 0; break;
        case 3: set_lane(&R, (lane + 1) % 8, o, d, 2.0f, 1.0f); break;
        case 4: d[0] = -d[0]; d[1] = 3; break; /* other signs and axis */
        }
        set_lane(&R, lane, o, d, 0, INFINITY);
        check_all_masks(b, &R, &t);
    }
    assert_true(t.hits > 1000);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* Coincident triangles (the same triangle under four indices, scattered in
 * the index order) and a fine grid whose diagonals many rays cross exactly:
 * the least index wins among equal t, in packets as alone. */
static void test_ties_resolve_as_single_rays(void **state)
{
    const int n = 24;
    soup s = {malloc((size_t)(n + 1) * (n + 1) * 12 + 4 * 9 * 4), malloc((size_t)n * n * 2 * 12 + 4 * 12), 0, 0};
    for (int i = 0; i <= n; i++)
        for (int j = 0; j <= n; j++) {
            float *v = s.pos + 3 * s.nv++;
            v[0] = (float)i / n, v[1] = (float)j / n, v[2] = 0.5f;
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            uint32_t a = (uint32_t)(i * (n + 1) + j), q[6] = {a, a + (uint32_t)n + 1, a + (uint32_t)n + 2,
                                                              a, a + (uint32_t)n + 2, a + 1};
            memcpy(s.idx + 3 * s.nt, q, sizeof q);
            s.nt += 2;
        }
    uint32_t base = (uint32_t)s.nv;
    const float tri[9] = {0.2f, 0.2f, 0.3f, 0.8f, 0.3f, 0.3f, 0.4f, 0.9f, 0.3f};
    memcpy(s.pos + 3 * s.nv, tri, sizeof tri);
    s.nv += 3;
    for (int k = 0; k < 4; k++) {
        uint32_t q[3] = {base, base + 1, base + 2};
        size_t at = k == 0 ? s.nt : (size_t)k * 97; /* move a grid triangle to the end, the copy into its slot */
        if (k) {
            memcpy(s.idx + 3 * s.nt, s.idx + 3 * at, 12);
            memcpy(s.idx + 3 * at, q, 12);
        } else {
            memcpy(s.idx + 3 * at, q, 12);
        }
        s.nt++;
    }
    mesh_bvh *b = build_k(&s, 0, state);
    tally t = {0};
    mesh_ray8 R;
    rng r = {9};
    for (int p = 0; p < 64; p++) {
        for (int i = 0; i < 8; i++) {
            /* Points on grid diagonals or edges, seen from above. */
            float x = (float)((int)(rnd(&r) * n) + (p & 1 ? 0.5 : 0.0)) / n, y = p & 1 ? x : (float)((int)(rnd(&r) * n)) / n;
            if (p & 2)
                x = (float)(0.3 + 0.3 * rnd(&r)), y = (float)(0.3 + 0.3 * rnd(&r));
            float o[3] = {0.5f, 0.5f, 2.0f}, d[3] = {x - 0.5f, y - 0.5f, -1.5f};
            set_lane(&R, i, o, d, 0, INFINITY);
        }
        check_all_masks(b, &R, &t);
    }
    assert_true(t.hits > 10000);
    mesh_bvh_free(b);
    soup_free(&s);
}

static void test_empty_packets_and_empty_mesh(void **state)
{
    soup s = random_soup(500, 15);
    mesh_bvh *b = build_k(&s, 0, state);
    mesh_ray8 R;
    rng r = {10};
    double o0[3] = {0.5, 0.5, -1}, tg[3] = {0.5, 0.5, 0.5};
    coherent_packet(&R, &r, o0, 0.1, tg, 0.5, INFINITY);
    mesh_hit h[8];
    memset(h, 0x5a, sizeof h);
    unsigned char untouched[sizeof h];
    memset(untouched, 0x5a, sizeof untouched);
    assert_int_equal(mesh_bvh_intersect_packet(b, &R, 0, h), 0);
    assert_int_equal(mesh_bvh_occluded_packet(b, &R, 0), 0);
    assert_int_equal(mesh_bvh_intersect_packet(b, &R, 0xff00, h), 0); /* bits beyond the packet are ignored */
    assert_memory_equal(h, untouched, sizeof h);
    mesh_ray16 W;
    widen16(&W, &R, &R);
    mesh_hit h16[16];
    memset(h16, 0x5a, sizeof h16);
    unsigned char untouched16[sizeof h16];
    memset(untouched16, 0x5a, sizeof untouched16);
    assert_int_equal(mesh_bvh_intersect_packet16(b, &W, 0, h16), 0);
    assert_int_equal(mesh_bvh_occluded_packet16(b, &W, 0), 0);
    assert_int_equal(mesh_bvh_intersect_packet16(b, &W, 0xffff0000u, h16), 0);
    assert_memory_equal(h16, untouched16, sizeof h16);
    mesh_bvh_free(b);
    soup_free(&s);
    soup e = {NULL, NULL, 0, 0};
    b = build_k(&e, 0, state);
    assert_int_equal(mesh_bvh_intersect_packet(b, &R, 0xff, h), 0);
    assert_int_equal(mesh_bvh_occluded_packet(b, &R, 0xff), 0);
    assert_int_equal(mesh_bvh_intersect_packet16(b, &W, 0xffff, h16), 0);
    assert_int_equal(mesh_bvh_occluded_packet16(b, &W, 0xffff), 0);
    float rec[8 * 16];
    for (int i = 0; i < 16; i++) {
        const float q[8] = {W.org[0][i], W.org[1][i], W.org[2][i], W.tnear[i],
                            W.dir[0][i], W.dir[1][i], W.dir[2][i], W.tfar[i]};
        memcpy(rec + 8 * i, q, sizeof q);
    }
    check_records(b, rec, 16);
    mesh_bvh_free(b);
}

static void test_spatial_split_bvh(void **state)
{
    soup s = random_soup(3000, 16);
    mesh_bvh *b = build_k(&s, 1, state);
    rng r = {11};
    tally t = {0};
    mesh_ray8 R;
    for (int p = 0; p < 24; p++) {
        double o0[3] = {rnd(&r) * 3 - 1, rnd(&r) * 3 - 1, -1}, tg[3] = {rnd(&r), rnd(&r), rnd(&r)};
        coherent_packet(&R, &r, o0, 0.02, tg, 0.1, INFINITY);
        check_all_masks(b, &R, &t);
    }
    assert_true(t.hits > 1000);
    mesh_bvh_free(b);
    soup_free(&s);
}

/* The benchmark meshes: a 128 x 128 camera in scanline order as
 * shared/bench/embree/embree_rays.c frames it, then from each hit one shadow
 * ray towards a point light and one cosine-distributed diffuse ray, each set
 * in packets of 8 consecutive rays, every lane against the single-ray query. */
static void bench_mesh(void **state, const char *name)
{
    soup s;
    bench_soup(name, &s);
    mesh_bvh *b = build_k(&s, 0, state);
    bench_view v = bench_frame(b);
    const int W = 128, H = 128;
    const double *c = v.centre, diag = v.diag;
    double light[3] = {c[0] + 0.5 * diag, c[1] + 1.5 * diag, c[2] + 0.7 * diag};
    tally t = {0};
    mesh_ray8 P, S, D;
    pair16 P16 = {.have = 0}, S16 = {.have = 0}, D16 = {.have = 0};
    int ns = 0;
    rng r = {17};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x += 8) {
            for (int i = 0; i < 8; i++) {
                float o[3], d[3];
                bench_camera_ray(&v, x + i, y, W, H, o, d);
                set_lane(&P, i, o, d, 0, INFINITY);
            }
            mesh_hit h[8];
            unsigned hm = mesh_bvh_intersect_packet(b, &P, 0xff, h);
            check_packet(b, &P, 0xff, &t);
            check_packet(b, &P, 0x5a, &t);
            pair16_add(b, &P16, &P, &t);
            for (unsigned m = hm; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                const float pd[3] = {P.dir[0][i], P.dir[1][i], P.dir[2][i]};
                double n[3], q[3];
                if (!bench_hit_normal(&s, h[i].prim, pd, n))
                    continue;
                float so[3], sd[3], dd[3];
                double u1 = rnd(&r), u2 = rnd(&r), lz = sqrt(1 - u1), rr = sqrt(u1);
                for (int a = 0; a < 3; a++) {
                    q[a] = P.org[a][i] + (double)h[i].t * P.dir[a][i] + n[a] * 1e-4 * diag;
                    so[a] = (float)q[a];
                    sd[a] = (float)(light[a] - q[a]);
                    /* a direction in the hemisphere about n, not exactly cosine-weighted (enough here) */
                    dd[a] = (float)(n[a] * lz + rr * cos(6.2831853 * u2) * (a == 0 ? 1 : 0) +
                                    rr * sin(6.2831853 * u2) * (a == 1 ? 1 : 0));
                }
                set_lane(&S, ns, so, sd, 0, 0.9999f);
                set_lane(&D, ns, so, dd, 0, INFINITY);
                if (++ns == 8) {
                    check_packet(b, &S, 0xff, &t);
                    check_packet(b, &D, 0xff, &t);
                    pair16_add(b, &S16, &S, &t);
                    pair16_add(b, &D16, &D, &t);
                    ns = 0;
                }
            }
        }
    assert_true(t.hits > W * H / 10);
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

static int k4 = 4, k8 = 8, k16 = 16, k16_sorted = 161, k8_avx2 = 80, k8_single = 81;

int main(void)
{
#define T(name, k) cmocka_unit_test_prestate(name, &k)
#define ALL_TESTS(k)                                  \
    T(test_random_rays_every_mask, k),                \
    T(test_record_streams, k),                        \
    T(test_occlusion_streams, k),                     \
    T(test_regrouped_records, k),                     \
    T(test_rays_starting_inside_boxes, k),            \
    T(test_parallel_rays, k),                         \
    T(test_mixed_and_unusable_lanes, k),              \
    T(test_ties_resolve_as_single_rays, k),           \
    T(test_empty_packets_and_empty_mesh, k),          \
    T(test_spatial_split_bvh, k),                     \
    T(test_bench_bunny, k),                           \
    T(test_bench_sponza, k),                          \
    T(test_bench_dragon, k),
    const struct CMUnitTest tests4[] = {ALL_TESTS(k4)};
    const struct CMUnitTest tests8[] = {ALL_TESTS(k8)};
    const struct CMUnitTest tests16[] = {ALL_TESTS(k16)};
    const struct CMUnitTest tests16_sorted[] = {ALL_TESTS(k16_sorted)};
    const struct CMUnitTest tests8_avx2[] = {ALL_TESTS(k8_avx2)};
    const struct CMUnitTest tests8_single[] = {ALL_TESTS(k8_single)};
    int failed = cmocka_run_group_tests_name("4-wide nodes: ray by ray (SSE2 fallback)", tests4, NULL, NULL);
    if (!mesh_bvh_have_avx2()) {
        fprintf(stderr, "skipping the packet traversal groups: this CPU has no AVX2\n");
        return failed;
    }
    failed += cmocka_run_group_tests_name("8-wide nodes, packet traversal forced off", tests8_single, NULL, NULL);
    if (mesh_bvh_have_avx512()) {
        failed += cmocka_run_group_tests_name("16-lane packets (AVX-512)", tests16, NULL, NULL);
        failed += cmocka_run_group_tests_name("16-lane packets, any-hit records always regrouped", tests16_sorted,
                                              NULL, NULL);
        failed += cmocka_run_group_tests_name("8-wide packets (AVX-512VL)", tests8, NULL, NULL);
    } else {
        fprintf(stderr, "skipping the AVX-512 packet groups: this CPU has no AVX-512F/VL\n");
    }
    failed += cmocka_run_group_tests_name("8-wide packets (AVX2)", tests8_avx2, NULL, NULL);
    return failed;
}

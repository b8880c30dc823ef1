/* test_shape_lanes.c - boxes and cylinders as packet lane shapes
 * (geometry/box_lanes.h, cylinder_lanes.h through the packet kernels,
 * render/scene_packet_lanes.h) give box_intersect's / cylinder_intersect's
 * hit bit for bit: t, face or part, point and error bound from the lanes,
 * normal, uv and part from box_face_hit / cylinder_part_hit, and the
 * finished world hit (point, error box, normal) as closest_finish makes it;
 * on rays at faces, edges, corners and rims, in a face's or cap's plane,
 * parallel to slabs and along the axis, tangent, from inside and on the
 * surface, through open ends, with signed zeros and subnormal directions,
 * far origins, random rays under random transforms; open and capped
 * cylinders; AVX2 and SSE2 lanes; no NaN in a hit. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "geometry/shape.h"
#include "math/float_err.h"
#include "math/transform.h"
#include "render/scene_packet_lanes.h"

static uint64_t rng = 0x6a09e667f3bcc909ull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}
static int pick(int n) { return (int)(uniform() * n); }

static bool same(double a, double b) { return !memcmp(&a, &b, sizeof a); }
static bool same3(vec3 a, vec3 b) { return same(a.x, b.x) && same(a.y, b.y) && same(a.z, b.z); }

/* One lane object of shape under transform xf, its world box everything. */
static void lane_object(packet_objects *obj, int shape, const transform *xf)
{
    memset(obj, 0, sizeof *obj);
    obj->n = 1;
    obj->shape[0] = shape;
    for (int c = 0; c < 3; c++)
        obj->box[0][c] = lane_const_of(-1e30), obj->box[0][3 + c] = lane_const_of(1e30);
    for (int c = 0; c < 12; c++) {
        obj->inv[0][c] = lane_const_of(xf->inv.m[c / 4][c % 4]);
        obj->fwd[0][c] = lane_const_of(xf->fwd.m[c / 4][c % 4]);
        obj->fwd_abs[0][c] = lane_const_of(fabs(xf->fwd.m[c / 4][c % 4]));
    }
}

typedef struct {
    int faces[6], inside, parallel, miss, hits;
} coverage;

/* The single test of a lane shape, and its hit's tail from the lanes' values. */
static bool single_test(int shape, const ray *q, shape_hit *h)
{
    if (shape == PACKET_SHAPE_BOX)
        return box_intersect(q, INFINITY, h);
    return cylinder_intersect(q, shape == PACKET_SHAPE_CAPPED_CYLINDER, INFINITY, h);
}
static bool inside(int shape, vec3 o)
{
    if (shape == PACKET_SHAPE_BOX)
        return fabs(o.x) <= 0.5 && fabs(o.y) <= 0.5 && fabs(o.z) <= 0.5;
    return o.x * o.x + o.y * o.y <= 1 && o.z >= 0 && o.z <= 1;
}

/* The lanes against the single test for 8 world rays under xf. */
static void check_rays(int shape, const transform *xf, const ray r[8], bool sse2, coverage *cov, const char *what)
{
    packet_objects obj;
    lane_object(&obj, shape, xf);
    packet_rays pr;
    for (int i = 0; i < 8; i++) {
        pr.o[0][i] = r[i].org.x, pr.o[1][i] = r[i].org.y, pr.o[2][i] = r[i].org.z;
        pr.d[0][i] = r[i].dir.x, pr.d[1][i] = r[i].dir.y, pr.d[2][i] = r[i].dir.z;
        pr.tmax[i] = INFINITY;
    }
    static packet_lanes pl, pl_t;
    for (int points = 0; points < 2; points++)
        (sse2 ? packet_lanes_sse2 : packet_lanes_avx2)(&obj, &pr, 0xff, points, points ? &pl : &pl_t);
    _Alignas(32) double win[8];
    uint8_t wins[OBJECT_BVH_FLAT_MAX] = {0};
    shape_hit want[8];
    bool hit[8];
    for (int i = 0; i < 8; i++) {
        ray q = xf_ray_to_object(xf, &r[i]);
        hit[i] = single_test(shape, &q, &want[i]);
        bool met = pl.box[0] >> i & 1;
        if (hit[i] && !met)
            fail_msg("%s: lane %d: the single test hits at t %.17g, the world box test misses", what, i, want[i].t);
        if (!met)
            continue;
        double t = pl.t[0][i];
        if (!same(t, pl_t.t[0][i]))
            fail_msg("%s: lane %d: t %.17g with points, %.17g without", what, i, t, pl_t.t[0][i]);
        if (!hit[i]) {
            if (t != INFINITY)
                fail_msg("%s: lane %d: lanes hit at t %.17g, the single test misses", what, i, t);
            cov->miss++;
            win[i] = -1;
            continue;
        }
        shape_hit got;
        (shape == PACKET_SHAPE_BOX ? box_face_hit : cylinder_part_hit)(
            (int)pl.p[6][0][i], t, v3(pl.p[0][0][i], pl.p[1][0][i], pl.p[2][0][i]),
            v3(pl.p[3][0][i], pl.p[4][0][i], pl.p[5][0][i]), &got);
        const shape_hit *w = &want[i];
        if (!same(got.t, w->t) || got.part != w->part || !same3(got.p, w->p) || !same3(got.p_err, w->p_err) ||
            !same3(got.n, w->n) || !same(got.u, w->u) || !same(got.v, w->v))
            fail_msg("%s: lane %d: lanes t %.17g part %d p (%.17g %.17g %.17g) err (%g %g %g), the single test's t "
                     "%.17g part %d p (%.17g %.17g %.17g) err (%g %g %g)",
                     what, i, got.t, got.part, got.p.x, got.p.y, got.p.z, got.p_err.x, got.p_err.y, got.p_err.z, w->t,
                     w->part, w->p.x, w->p.y, w->p.z, w->p_err.x, w->p_err.y, w->p_err.z);
        assert_false(isnan(t) || isnan(got.p.x + got.p.y + got.p.z) || isnan(got.p_err.x + got.p_err.y + got.p_err.z));
        cov->hits++;
        cov->faces[w->part]++;
        cov->inside += inside(shape, q.org);
        cov->parallel += q.dir.x == 0 || q.dir.y == 0 || q.dir.z == 0;
        win[i] = 0;
        wins[0] |= (uint8_t)(1u << i);
    }
    if (!wins[0])
        return;
    /* the finish: closest_finish's world point, error box and normal */
    packet_finish pf;
    (sse2 ? packet_finish_sse2 : packet_finish_avx2)(&obj, &pl, win, wins, &pf);
    for (int i = 0; i < 8; i++) {
        if (win[i] < 0)
            continue;
        vec3 p = xf_point(xf, want[i].p), e = affine_point_error(&xf->fwd, want[i].p, want[i].p_err);
        vec3 n = v3_normalize(xf_normal(xf, want[i].n));
        vec3 gp = v3(pf.p[0][i], pf.p[1][i], pf.p[2][i]), ge = v3(pf.p_err[0][i], pf.p_err[1][i], pf.p_err[2][i]);
        vec3 gn = v3(pf.ng[0][i], pf.ng[1][i], pf.ng[2][i]);
        if (!same3(gp, p) || !same3(ge, e) || !same3(gn, n))
            fail_msg("%s: lane %d: finished p (%.17g %.17g %.17g) n (%.17g %.17g %.17g), the single path's p "
                     "(%.17g %.17g %.17g) n (%.17g %.17g %.17g)",
                     what, i, gp.x, gp.y, gp.z, gn.x, gn.y, gn.z, p.x, p.y, p.z, n.x, n.y, n.z);
    }
}

/* A coordinate at or near the cube's features. */
static double edge_coord(void)
{
    const double v[] = {-0.5, 0.5, 0, -0.0, 0.25, -0.375, 2, -2, 0.5, -0.5, 1e-300};
    int k = pick(14);
    if (k < 11)
        return v[k];
    if (k == 11)
        return nextafter(uniform() < 0.5 ? 0.5 : -0.5, uniform() < 0.5 ? 0 : 1e9 * (uniform() - 0.5));
    return 4 * uniform() - 2;
}

static double edge_dir(void)
{
    const double v[] = {0, -0.0, 1, -1, 0.5, -0.5, 1e-310, -1e-310, 3e-300};
    int k = pick(11);
    return k < 9 ? v[k] : 2 * uniform() - 1;
}

/* Rays at the cube's faces, edges and corners in its own space (identity
 * and exact scalings: the features stay exact), on, in and along its
 * planes. */
static void test_box_lanes_edges(void **state)
{
    (void)state;
    transform xfs[2] = {xf_identity(), xf_scale(v3(2, 0.5, 4))};
    for (int sse2 = 0; sse2 < 2; sse2++) {
        if (!sse2 && !__builtin_cpu_supports("avx2"))
            continue;
        coverage cov = {0};
        for (int n = 0; n < 60000; n++) {
            const transform *xf = &xfs[n % 2];
            ray r[8];
            for (int i = 0; i < 8; i++) {
                vec3 o = v3(edge_coord(), edge_coord(), edge_coord()), d = v3(edge_dir(), edge_dir(), edge_dir());
                if (n % 5 == 4) {
                    /* aimed exactly at a corner, an edge's midpoint or a face's centre from 2 steps back */
                    vec3 at = v3(0.5 * (pick(3) - 1), 0.5 * (pick(3) - 1), 0.5 * (pick(3) - 1));
                    d = v3(0.5 * (pick(5) - 2), 0.5 * (pick(5) - 2), 0.5 * (pick(5) - 2));
                    o = v3_sub(at, v3_scale(d, 2));
                }
                r[i] = ray_make(xf_point(xf, o), xf_vector(xf, d));
            }
            check_rays(PACKET_SHAPE_BOX, xf, r, sse2, &cov, sse2 ? "edges, SSE2" : "edges, AVX2");
        }
        /* the cases are there */
        for (int f = 0; f < 6; f++)
            assert_true(cov.faces[f] > 1000);
        assert_true(cov.inside > 1000);
        assert_true(cov.parallel > 1000);
        assert_true(cov.miss > 1000);
    }
}

/* A random rotation, uneven scale and translation (every 7th: none). */
static transform random_placement(int n)
{
    if (n % 7 == 0)
        return xf_identity();
    transform rot = xf_rotate(v3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5 + 1e-3), 7 * uniform());
    transform sc = xf_scale(v3(0.2 + 3 * uniform(), 0.2 + 3 * uniform(), 0.2 + 3 * uniform()));
    transform tr = xf_translate(v3(4 * uniform() - 2, 4 * uniform() - 2, 4 * uniform() - 2));
    transform a = xf_compose(&rot, &sc);
    return xf_compose(&tr, &a);
}

/* Random rays from inside, outside and far away under random placements
 * (rotation, uneven scale, translation). */
static void test_box_lanes_random(void **state)
{
    (void)state;
    for (int sse2 = 0; sse2 < 2; sse2++) {
        if (!sse2 && !__builtin_cpu_supports("avx2"))
            continue;
        coverage cov = {0};
        for (int n = 0; n < 20000; n++) {
            transform xf = random_placement(n);
            ray r[8];
            double far = n % 11 == 0 ? 1e12 : 3;
            for (int i = 0; i < 8; i++) {
                vec3 o = v3(far * (2 * uniform() - 1), far * (2 * uniform() - 1), far * (2 * uniform() - 1));
                vec3 at = xf_point(&xf, v3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5));
                vec3 d = i % 3 ? v3_sub(at, o) : v3(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1);
                if (i == 7)
                    o = at; /* from inside */
                r[i] = ray_make(o, d);
            }
            check_rays(PACKET_SHAPE_BOX, &xf, r, sse2, &cov, sse2 ? "random, SSE2" : "random, AVX2");
        }
        for (int f = 0; f < 6; f++)
            assert_true(cov.faces[f] > 1000);
        assert_true(cov.inside > 1000);
        assert_true(cov.miss > 1000);
    }
}

/* A coordinate at or near the cylinder's features (axis, rim, cap planes). */
static double cyl_coord(void)
{
    const double v[] = {0, -0.0, 1, -1, 0.5, -0.5, 2, -2, 0.6, 0.8, -0.6, 1e-300};
    int k = pick(15);
    if (k < 12)
        return v[k];
    if (k == 12)
        return nextafter(uniform() < 0.5 ? 1 : -1, uniform() < 0.5 ? 0 : 2 * (uniform() - 0.5));
    return 4 * uniform() - 2;
}

/* Rays at the cylinder's rims, along and across its axis, in its caps'
 * planes, tangent (0.6, 0.8 on the unit circle), through the open ends,
 * from inside; open and capped; exact placements. */
static void test_cylinder_lanes_edges(void **state)
{
    (void)state;
    transform xfs[2] = {xf_identity(), xf_scale(v3(2, 0.5, 4))};
    for (int sse2 = 0; sse2 < 2; sse2++) {
        if (!sse2 && !__builtin_cpu_supports("avx2"))
            continue;
        coverage cov[2];
        memset(cov, 0, sizeof cov);
        for (int n = 0; n < 60000; n++) {
            const transform *xf = &xfs[n % 2];
            int capped = n / 2 % 2;
            ray r[8];
            for (int i = 0; i < 8; i++) {
                vec3 o = v3(cyl_coord(), cyl_coord(), cyl_coord()), d = v3(edge_dir(), edge_dir(), edge_dir());
                if (n % 5 == 4) {
                    /* aimed exactly at a rim point, a cap's centre or a side point from 2 steps back */
                    const double ring[][2] = {{1, 0}, {0, -1}, {0.6, 0.8}, {-0.8, 0.6}, {0, 0}};
                    int k = pick(5);
                    vec3 at = v3(ring[k][0], ring[k][1], 0.5 * pick(3));
                    d = v3(0.5 * (pick(5) - 2), 0.5 * (pick(5) - 2), 0.5 * (pick(5) - 2));
                    o = v3_sub(at, v3_scale(d, 2));
                }
                r[i] = ray_make(xf_point(xf, o), xf_vector(xf, d));
            }
            int shape = capped ? PACKET_SHAPE_CAPPED_CYLINDER : PACKET_SHAPE_CYLINDER;
            check_rays(shape, xf, r, sse2, &cov[capped], sse2 ? "cylinder edges, SSE2" : "cylinder edges, AVX2");
        }
        for (int c = 0; c < 2; c++) {
            assert_true(cov[c].faces[0] > 1000);
            assert_true(cov[c].inside > 1000);
            assert_true(cov[c].parallel > 1000);
            assert_true(cov[c].miss > 1000);
        }
        assert_true(cov[1].faces[1] > 1000 && cov[1].faces[2] > 1000);
        assert_int_equal(cov[0].faces[1] + cov[0].faces[2], 0);
    }
}

/* Random rays from inside, outside and far away under random placements. */
static void test_cylinder_lanes_random(void **state)
{
    (void)state;
    for (int sse2 = 0; sse2 < 2; sse2++) {
        if (!sse2 && !__builtin_cpu_supports("avx2"))
            continue;
        coverage cov[2];
        memset(cov, 0, sizeof cov);
        for (int n = 0; n < 20000; n++) {
            int capped = n % 2;
            transform xf = random_placement(n);
            ray r[8];
            double far = n % 11 == 0 ? 1e12 : 3;
            for (int i = 0; i < 8; i++) {
                vec3 o = v3(far * (2 * uniform() - 1), far * (2 * uniform() - 1), far * (2 * uniform() - 1));
                vec3 at = xf_point(&xf, v3(2 * uniform() - 1, 2 * uniform() - 1, uniform()));
                vec3 d = i % 3 ? v3_sub(at, o) : v3(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1);
                if (i == 7)
                    o = at; /* from inside (mostly) */
                r[i] = ray_make(o, d);
            }
            int shape = capped ? PACKET_SHAPE_CAPPED_CYLINDER : PACKET_SHAPE_CYLINDER;
            check_rays(shape, &xf, r, sse2, &cov[capped], sse2 ? "cylinder random, SSE2" : "cylinder random, AVX2");
        }
        for (int c = 0; c < 2; c++) {
            assert_true(cov[c].faces[0] > 1000);
            assert_true(cov[c].inside > 1000);
            assert_true(cov[c].miss > 1000);
        }
        assert_true(cov[1].faces[1] > 1000 && cov[1].faces[2] > 1000);
    }
}

/* Rays with infinite or NaN components: no hit from the lanes (the world
 * box test may still let them through to the shape). */
static void test_lanes_not_finite(void **state)
{
    (void)state;
    transform id = xf_identity();
    const double bad[] = {INFINITY, -INFINITY, NAN};
    for (int sse2 = 0; sse2 < 2; sse2++) {
        if (!sse2 && !__builtin_cpu_supports("avx2"))
            continue;
        coverage cov = {0};
        for (int n = 0; n < 200; n++) {
            ray r[8];
            for (int i = 0; i < 8; i++) {
                double c[6] = {uniform() - 0.5, uniform() - 0.5, 3, uniform() - 0.5, uniform() - 0.5, -1};
                c[pick(6)] = bad[pick(3)];
                r[i] = ray_make(v3(c[0], c[1], c[2]), v3(c[3], c[4], c[5]));
            }
            for (int shape = PACKET_SHAPE_BOX; shape <= PACKET_SHAPE_CAPPED_CYLINDER; shape++)
                check_rays(shape, &id, r, sse2, &cov, "not finite");
        }
        assert_int_equal(cov.hits, 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_box_lanes_edges),
        cmocka_unit_test(test_box_lanes_random),
        cmocka_unit_test(test_cylinder_lanes_edges),
        cmocka_unit_test(test_cylinder_lanes_random),
        cmocka_unit_test(test_lanes_not_finite),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

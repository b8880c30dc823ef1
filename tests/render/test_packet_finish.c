/* test_packet_finish.c - the closest-hit packets' finish for spheres and
 * squares (render/scene_packet_lanes.h: packet_finish_*) against the single
 * path's (closest_finish: xf_point, affine_point_error, the normalized
 * xf_normal) bit for bit, where the finish folds its rows (a sphere under a
 * diagonal transform and translation, packet_objects.fwd_diag; a square's
 * z = 0, fwd_flat) and where it must not (a translation of -0, a rotation):
 * object-space points with +-0 coordinates, AVX2 and SSE2 lanes. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "math/float_err.h"
#include "math/transform.h"
#include "render/scene_packet_lanes.h"

static uint64_t rng = 0x510e527fade682d1ull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static bool same(double a, double b) { return !memcmp(&a, &b, sizeof a); }

/* A coordinate of a transform's entries: often a signed zero. */
static double entry(void)
{
    double u = uniform();
    return u < 0.3 ? 0.0 : u < 0.5 ? -0.0 : 4 * uniform() - 2;
}

/* A placement: a scale (negative too), every fourth a rotation as well,
 * and a translation whose components are often +0 or -0 (set in the rows:
 * composing turns a -0 into +0). */
static transform placement(int n)
{
    vec3 s = v3(0.1 + 3 * uniform(), 0.1 + 3 * uniform(), 0.1 + 3 * uniform());
    if (n % 3 == 1)
        s.x = -s.x, s.z = -s.z;
    transform xf = xf_scale(s);
    if (n % 4 == 3) {
        transform rot = xf_rotate(v3(uniform(), uniform(), uniform() + 0.1), 3 * uniform());
        xf = xf_compose(&xf, &rot);
    }
    for (int r = 0; r < 3; r++)
        xf.fwd.m[r][3] = uniform() < 0.1 ? -0.0 : entry();
    return xf;
}

/* A unit sphere's point (x, y, z) with some components +-0 exactly. */
static vec3 sphere_point(void)
{
    double c[3];
    for (;;) {
        for (int a = 0; a < 3; a++)
            c[a] = uniform() < 0.3 ? (uniform() < 0.5 ? 0.0 : -0.0) : 2 * uniform() - 1;
        double len = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        if (len > 0.1)
            return v3(c[0] / len, c[1] / len, c[2] / len);
    }
}

/* The finish of 8 lanes of one object (shape, xf) against the single path. */
static void check_finish(int shape, const transform *xf, bool sse2, int *folded)
{
    static packet_objects obj;
    memset(&obj, 0, sizeof obj);
    obj.n = 1;
    obj.shape[0] = shape;
    packet_object_place(&obj, 0, xf);
    double ng_square[3];
    packet_square_normal(xf, ng_square);
    for (int c = 0; c < 3; c++)
        obj.square_ng[0][c] = lane_const_of(ng_square[c]);
    *folded += shape == PACKET_SHAPE_SPHERE ? (int)(obj.fwd_diag & 1) : (int)(obj.fwd_flat & 1);
    static packet_lanes pl;
    vec3 p[8], e[8], n[8];
    for (int i = 0; i < 8; i++) {
        if (shape == PACKET_SHAPE_SPHERE) { /* sphere.c's hit: the point, its error, the normal */
            p[i] = n[i] = sphere_point();
            e[i] = v3(fabs(p[i].x) * gamma_n(5), fabs(p[i].y) * gamma_n(5), fabs(p[i].z) * gamma_n(5));
            pl.p[0][0][i] = p[i].x, pl.p[1][0][i] = p[i].y, pl.p[2][0][i] = p[i].z;
        } else { /* square.c's: z = 0 and its error 0 */
            double x = uniform() < 0.3 ? (uniform() < 0.5 ? 0.0 : -0.0) : uniform() - 0.5;
            double y = uniform() < 0.3 ? (uniform() < 0.5 ? 0.0 : -0.0) : uniform() - 0.5;
            p[i] = v3(x, y, 0), e[i] = v3(uniform() * 1e-15, uniform() * 1e-15, 0), n[i] = v3(0, 0, 1);
            pl.p[0][0][i] = x, pl.p[1][0][i] = y, pl.p[2][0][i] = e[i].x, pl.p[3][0][i] = e[i].y;
        }
    }
    _Alignas(32) double win[8];
    uint8_t wins[OBJECT_BVH_FLAT_MAX] = {0xff};
    for (int i = 0; i < 8; i++)
        win[i] = 0;
    packet_finish pf;
    (sse2 ? packet_finish_sse2 : packet_finish_avx2)(&obj, &pl, win, wins, &pf);
    for (int i = 0; i < 8; i++) {
        vec3 wp = xf_point(xf, p[i]), we = affine_point_error(&xf->fwd, p[i], e[i]);
        vec3 wn = v3_normalize(xf_normal(xf, n[i]));
        double want[9] = {wp.x, wp.y, wp.z, we.x, we.y, we.z, wn.x, wn.y, wn.z};
        double got[9] = {pf.p[0][i], pf.p[1][i], pf.p[2][i], pf.p_err[0][i], pf.p_err[1][i], pf.p_err[2][i],
                         pf.ng[0][i], pf.ng[1][i], pf.ng[2][i]};
        for (int k = 0; k < 9; k++)
            if (!same(got[k], want[k]))
                fail_msg("%s %s: lane %d, %s %d: finish %.17g, single path %.17g (object point %.17g %.17g %.17g)",
                         shape == PACKET_SHAPE_SPHERE ? "sphere" : "square", sse2 ? "SSE2" : "AVX2", i,
                         k < 3 ? "point" : k < 6 ? "error" : "normal", k % 3, got[k], want[k], p[i].x, p[i].y,
                         p[i].z);
    }
}

static void test_finish_folds(void **state)
{
    (void)state;
    for (int sse2 = 0; sse2 < 2; sse2++) {
        if (!sse2 && !__builtin_cpu_supports("avx2"))
            continue;
        for (int shape = PACKET_SHAPE_SPHERE; shape <= PACKET_SHAPE_SQUARE; shape++) {
            int folded = 0, runs = 20000;
            for (int n = 0; n < runs; n++) {
                transform xf = placement(n);
                check_finish(shape, &xf, sse2, &folded);
            }
            /* both ways are there */
            assert_true(folded > runs / 4);
            assert_true(folded < runs - runs / 8);
        }
    }
}

/* The transforms the folds take and refuse: packet_object_place's bits. */
static void test_fold_bits(void **state)
{
    (void)state;
    static packet_objects obj;
    memset(&obj, 0, sizeof obj);
    transform sc = xf_scale(v3(2, -0.5, 3)), plus = xf_translate(v3(1, 0.0, -2));
    transform a = xf_compose(&plus, &sc), b = a;
    b.fwd.m[1][3] = -0.0;
    transform rot = xf_rotate(v3(1, 0, 0), -1.5707963267948966);
    transform c = xf_compose(&plus, &rot);
    packet_object_place(&obj, 2, &a);
    assert_true(obj.fwd_diag >> 2 & 1 && obj.fwd_flat >> 2 & 1);
    packet_object_place(&obj, 2, &b); /* the translation's -0: neither */
    assert_false(obj.fwd_diag >> 2 & 1 || obj.fwd_flat >> 2 & 1);
    packet_object_place(&obj, 3, &c); /* a rotation: no diagonal, a square's z still left out */
    assert_false(obj.fwd_diag >> 3 & 1);
    assert_true(obj.fwd_flat >> 3 & 1);
    packet_object_place(&obj, 2, &a);
    assert_int_equal(obj.fwd_diag, 1u << 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_finish_folds),
        cmocka_unit_test(test_fold_bits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_transform.c - affine transforms (src/math/transform.c): inverses of
 * composed rotate/scale/translate, general inversion, normals, rejection of
 * singular matrices, the point error bound, and rays into object space. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "math/float_err.h"
#include "math/transform.h"
#include "math/math_test_rng.h"

static vec3 rng_vec(uint64_t *s, double lo, double hi)
{
    return v3(rng_range(s, lo, hi), rng_range(s, lo, hi), rng_range(s, lo, hi));
}
static double rng_sign(uint64_t *s) { return (rng_next(s) & 1) ? 1 : -1; }

/* translate * rotate * scale with scales in [0.1, 10] (either sign): the
 * condition number is at most 100. */
static transform random_trs(uint64_t *s, double *cond)
{
    vec3 sc = v3(rng_sign(s) * pow(10, rng_range(s, -1, 1)), rng_sign(s) * pow(10, rng_range(s, -1, 1)),
                 rng_sign(s) * pow(10, rng_range(s, -1, 1)));
    transform S = xf_scale(sc);
    transform R = xf_rotate(rng_vec(s, -1, 1), rng_range(s, -7, 7));
    transform T = xf_translate(rng_vec(s, -1e3, 1e3));
    transform RS = xf_compose(&R, &S);
    double amax = fmax(fabs(sc.x), fmax(fabs(sc.y), fabs(sc.z)));
    double amin = fmin(fabs(sc.x), fmin(fabs(sc.y), fabs(sc.z)));
    *cond = amax / amin;
    return xf_compose(&T, &RS);
}

/* a * b == identity, entry by entry, within k eps of |row i of a| times
 * |column j of b| (plus the translation): the scale rounding is relative to.
 * The norms rather than the sum of |products|: a rotation's rows are unit
 * to a few eps only, and that error is relative to the norms (an
 * off-diagonal entry of R^T R can have tiny products yet eps of error). */
static bool product_is_identity(const affine *a, const affine *b, double k)
{
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 4; j++) {
            double v = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
            double mag = hypot(hypot(a->m[i][0], a->m[i][1]), a->m[i][2]) *
                         hypot(hypot(b->m[0][j], b->m[1][j]), b->m[2][j]);
            if (j == 3) {
                v += a->m[i][3];
                mag += fabs(a->m[i][3]);
            }
            double want = (i == j) ? 1 : 0;
            if (!(fabs(v - want) <= k * DBL_EPSILON * fmax(mag, 1)))
                return false;
        }
    }
    return true;
}

static void test_transform_composed_trs_inverse_times_forward_is_identity(void **state)
{
    (void)state;
    /* The inverse is built from exact-ish pieces (1/s, transpose, -d); the
     * composition rounds a few times per entry: 16 eps of the magnitudes. */
    uint64_t s = 1;
    for (int i = 0; i < 2000; i++) {
        double cond;
        transform t = random_trs(&s, &cond);
        assert_true(product_is_identity(&t.fwd, &t.inv, 16));
        assert_true(product_is_identity(&t.inv, &t.fwd, 16));
    }
}

static void test_transform_general_inverse_of_composed_matrix_is_identity(void **state)
{
    (void)state;
    /* affine_invert by cofactors: error grows with the condition number
     * (<= 100 here): allow 16 eps * cond of the magnitudes. */
    uint64_t s = 2;
    for (int i = 0; i < 2000; i++) {
        double cond;
        transform t = random_trs(&s, &cond);
        transform g;
        assert_true(xf_from_affine(&t.fwd, &g));
        assert_true(product_is_identity(&g.fwd, &g.inv, 16 * cond));
        assert_true(product_is_identity(&g.inv, &g.fwd, 16 * cond));
    }
}

static void test_transform_point_round_trip_returns_point(void **state)
{
    (void)state;
    uint64_t s = 3;
    for (int i = 0; i < 2000; i++) {
        double cond;
        transform t = random_trs(&s, &cond);
        vec3 p = rng_vec(&s, -100, 100);
        vec3 q = affine_point(&t.inv, xf_point(&t, p));
        /* World coordinates reach ~1e3 (translation) + 1e3 (scaled p):
         * allow 64 eps * cond of that. */
        double tol = 64 * DBL_EPSILON * cond * 2e3;
        assert_true(fabs(q.x - p.x) <= tol && fabs(q.y - p.y) <= tol && fabs(q.z - p.z) <= tol);
    }
}

static void test_transform_normals_stay_perpendicular_to_transformed_tangents(void **state)
{
    (void)state;
    /* n . t = 0 before; after, (M^-T n) . (M t) = n^T M^-1 M t = 0 exactly
     * in reals. Tolerance relative to |N||T|: 16 eps * cond. */
    uint64_t s = 4;
    for (int i = 0; i < 5000; i++) {
        double cond;
        transform t = random_trs(&s, &cond);
        vec3 n = v3_normalize(rng_vec(&s, -1, 1));
        vec3 tan = v3_normalize(v3_cross(n, rng_vec(&s, -1, 1)));
        vec3 N = xf_normal(&t, n), T = xf_vector(&t, tan);
        assert_true(fabs(v3_dot(N, T)) <= 16 * DBL_EPSILON * cond * v3_length(N) * v3_length(T));
    }
    /* A non-uniform scale shows that a plain xf_vector would not do: the
     * plane x + y = 0 scaled by (2,1,1) has normal (1,2,0)/|.|, not (2,1,0). */
    transform sc = xf_scale(v3(2, 1, 1));
    vec3 N = v3_normalize(xf_normal(&sc, v3(1, 1, 0)));
    assert_true(fabs(N.x - 1 / sqrt(5.0)) < 1e-15 && fabs(N.y - 2 / sqrt(5.0)) < 1e-15 && N.z == 0);
}

static void test_transform_singular_or_non_finite_matrix_is_rejected(void **state)
{
    (void)state;
    affine flat = affine_identity();
    flat.m[1][1] = 0; /* scale (1,0,1) */
    affine rank2 = {{{1, 2, 3, 0}, {4, 5, 6, 0}, {5, 7, 9, 1}}}; /* row 3 = row 1 + row 2: det 0 exactly */
    affine zero = {{{0, 0, 0, 1}, {0, 0, 0, 2}, {0, 0, 0, 3}}};
    affine nan = affine_identity();
    nan.m[0][3] = NAN; /* the linear part is fine, the translation is not */
    affine inf = affine_identity();
    inf.m[2][2] = INFINITY;
    const affine *bad[5] = {&flat, &rank2, &zero, &nan, &inf};
    for (int i = 0; i < 5; i++) {
        affine out = affine_identity();
        out.m[0][0] = 42;
        assert_false(affine_invert(bad[i], &out));
        assert_true(out.m[0][0] == 42); /* untouched */
        transform t;
        assert_false(xf_from_affine(bad[i], &t));
    }
}

static void test_transform_rotation_quarter_turn_maps_axes(void **state)
{
    (void)state;
    /* About +z by pi/2 (right-handed): x -> y, y -> -x. cos(pi/2) is 6e-17,
     * not 0: tolerance 2 eps. The inverse is the exact transpose. */
    transform r = xf_rotate(v3(0, 0, 2), 3.14159265358979323846 / 2);
    vec3 a = xf_vector(&r, v3(1, 0, 0)), b = xf_vector(&r, v3(0, 1, 0));
    assert_true(fabs(a.x) < 2 * DBL_EPSILON && fabs(a.y - 1) < 2 * DBL_EPSILON && a.z == 0);
    assert_true(fabs(b.x + 1) < 2 * DBL_EPSILON && fabs(b.y) < 2 * DBL_EPSILON && b.z == 0);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            assert_true(r.inv.m[i][j] == r.fwd.m[j][i]);
}

static void test_transform_point_error_bounds_actual_rounding(void **state)
{
    (void)state;
    /* affine_point_error(m, p, e) must cover |fl(M p') - M p| for any p'
     * within e of p: checked with p' at the corners of the box and a long
     * double reference for the exact M p. */
    uint64_t s = 5;
    for (int i = 0; i < 3000; i++) {
        double cond;
        transform t = random_trs(&s, &cond);
        /* Dyadic p (10 fraction bits, |p| < 8) and e (multiples of 2^-44)
         * make the corners p +- e exact, so they really are within e of p. */
        vec3 p = v3_scale(v3((double)(int)(rng_next(&s) % 16384) - 8192, (double)(int)(rng_next(&s) % 16384) - 8192,
                             (double)(int)(rng_next(&s) % 16384) - 8192),
                          0x1.0p-10);
        vec3 e = v3_scale(v3((double)(rng_next(&s) % 4096), (double)(rng_next(&s) % 4096), (double)(rng_next(&s) % 4096)),
                          0x1.0p-44);
        vec3 bound = affine_point_error(&t.fwd, p, e);
        const affine *m = &t.fwd;
        long double ex[3];
        for (int r = 0; r < 3; r++)
            ex[r] = (long double)m->m[r][0] * p.x + (long double)m->m[r][1] * p.y + (long double)m->m[r][2] * p.z +
                    m->m[r][3];
        for (int c = 0; c < 8; c++) {
            vec3 pc = v3(p.x + ((c & 1) ? e.x : -e.x), p.y + ((c & 2) ? e.y : -e.y), p.z + ((c & 4) ? e.z : -e.z));
            vec3 q = affine_point(m, pc);
            assert_true(fabsl(q.x - ex[0]) <= bound.x);
            assert_true(fabsl(q.y - ex[1]) <= bound.y);
            assert_true(fabsl(q.z - ex[2]) <= bound.z);
        }
    }
}

static void test_transform_ray_to_object_preserves_t(void **state)
{
    (void)state;
    /* The object ray is not renormalized: the world point at t maps to the
     * object point at the same t. */
    uint64_t s = 6;
    for (int i = 0; i < 2000; i++) {
        double cond;
        transform t = random_trs(&s, &cond);
        ray w = ray_make(rng_vec(&s, -50, 50), rng_vec(&s, -1, 1));
        double tt = rng_range(&s, 0, 20);
        ray o = xf_ray_to_object(&t, &w);
        vec3 a = affine_point(&t.inv, ray_at(&w, tt)), b = ray_at(&o, tt);
        double tol = 64 * DBL_EPSILON * cond * 2e3;
        assert_true(fabs(a.x - b.x) <= tol && fabs(a.y - b.y) <= tol && fabs(a.z - b.z) <= tol);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_transform_composed_trs_inverse_times_forward_is_identity),
        cmocka_unit_test(test_transform_general_inverse_of_composed_matrix_is_identity),
        cmocka_unit_test(test_transform_point_round_trip_returns_point),
        cmocka_unit_test(test_transform_normals_stay_perpendicular_to_transformed_tangents),
        cmocka_unit_test(test_transform_singular_or_non_finite_matrix_is_rejected),
        cmocka_unit_test(test_transform_rotation_quarter_turn_maps_axes),
        cmocka_unit_test(test_transform_point_error_bounds_actual_rounding),
        cmocka_unit_test(test_transform_ray_to_object_preserves_t),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

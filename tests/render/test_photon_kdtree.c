/* test_photon_kdtree.c - the photons' kd-tree and hash grid find exactly
 * the photons a brute-force search finds within a radius, on scattered
 * photons, photons on a plane and heaps of photons at one point (ties at the
 * splits), no more than a limit when one is given; the tree's k-th nearest
 * distance is the brute force's; and each photon's colour is its spectral
 * power through the CIE path. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "optics/spectrum.h"
#include "render/photon_grid.h"
#include "render/photon_kdtree.h"
#include "render/sampler.h"

typedef struct {
    size_t count;
    double sum;
} tally;

static void count_one(void *user, const gather_photon *p)
{
    tally *t = user;
    t->count++;
    t->sum += p->rgb[0];
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : (x > y);
}

static void check_against_brute_force(const photon *ph, size_t n, double r, int queries)
{
    photon_kdtree t = {0};
    assert_true(photon_kdtree_build(&t, ph, n));
    photon_grid g = {0};
    assert_true(photon_grid_build(&g, ph, n, 0.7 * r)); /* queries span 3-4 cubes a side */
    double *d = malloc((n ? n : 1) * sizeof *d);
    for (int q = 0; q < queries; q++) {
        /* query points near photons, and a few anywhere */
        vec3 p = v3(sample_1d(q, 0, 0) * 2 - 1, sample_1d(q, 0, 1) * 2 - 1, sample_1d(q, 0, 2) * 2 - 1);
        if (q % 2 && n)
            p = v3(ph[q % n].p[0] + 0.01, ph[q % n].p[1], ph[q % n].p[2]);
        tally got = {0, 0}, capped = {0, 0};
        size_t found = photon_kdtree_gather(&t, p, r, 0, count_one, &got);
        size_t found_capped = photon_kdtree_gather(&t, p, r, 5, count_one, &capped);
        size_t want = 0;
        for (size_t i = 0; i < n; i++) {
            double dx = ph[i].p[0] - p.x, dy = ph[i].p[1] - p.y, dz = ph[i].p[2] - p.z;
            want += dx * dx + dy * dy + dz * dz <= r * r;
        }
        assert_int_equal(got.count, want);
        assert_int_equal(found, want);
        tally in_grid = {0, 0};
        assert_int_equal(photon_grid_gather(&g, p, r, 0, count_one, &in_grid), want);
        assert_int_equal(in_grid.count, want);
        assert_int_equal(photon_grid_gather(&g, p, r, 5, count_one, &in_grid), want < 5 ? want : 5);
        /* the k-th nearest: the brute force's k-th smallest distance (float
         * rounding apart), or r when fewer than k lie within r */
        const int k = 7;
        for (size_t i = 0; i < n; i++) {
            double dx = ph[i].p[0] - p.x, dy = ph[i].p[1] - p.y, dz = ph[i].p[2] - p.z;
            d[i] = sqrt(dx * dx + dy * dy + dz * dz);
        }
        qsort(d, n, sizeof *d, by_value);
        double kth = photon_kdtree_kth_distance(&t, p, r, k);
        if (n >= (size_t)k && d[k - 1] < r * (1 - 1e-5))
            assert_float_equal(kth, d[k - 1], 1e-5);
        else if (n < (size_t)k || d[k - 1] > r * (1 + 1e-5))
            assert_float_equal(kth, r, 0);
        /* with a limit: that many of them, no more */
        assert_int_equal(found_capped, want < 5 ? want : 5);
        assert_int_equal(capped.count, found_capped);
    }
    free(d);
    photon_grid_free(&g);
    photon_kdtree_free(&t);
}

static photon *make_photons(size_t n, int kind)
{
    photon *ph = calloc(n ? n : 1, sizeof *ph);
    for (size_t i = 0; i < n; i++) {
        double x = sample_1d(i, 1, 0) * 2 - 1, y = sample_1d(i, 1, 1) * 2 - 1, z = sample_1d(i, 1, 2) * 2 - 1;
        if (kind == 1)
            z = 0.25; /* all on a plane */
        if (kind == 2)
            x = (double)(i % 3) * 0.1, y = 0, z = 0; /* three heaps */
        ph[i].p[0] = (float)x, ph[i].p[1] = (float)y, ph[i].p[2] = (float)z;
        ph[i].power[0] = 1;
    }
    return ph;
}

static void test_gathers_match_brute_force(void **state)
{
    (void)state;
    size_t sizes[] = {0, 1, 2, 3, 7, 100, 5000};
    for (int kind = 0; kind < 3; kind++)
        for (size_t k = 0; k < sizeof sizes / sizeof *sizes; k++) {
            photon *ph = make_photons(sizes[k], kind);
            check_against_brute_force(ph, sizes[k], 0.05, 200);
            check_against_brute_force(ph, sizes[k], 0.3, 50);
            free(ph);
        }
}

static void test_spectral_photon_colour_is_cie(void **state)
{
    (void)state;
    photon ph = {{0, 0, 0}, {0, 0, -1}, 600, {2.5f, 0, 0}};
    photon_kdtree t = {0};
    assert_true(photon_kdtree_build(&t, &ph, 1));
    double l = 600, v = 2.5;
    rgb want = spectrum_bundle_to_rgb(&l, &v, 1);
    assert_float_equal(t.v[0].rgb[0], want.r, 1e-5 * fabs(want.r));
    assert_float_equal(t.v[0].rgb[1], want.g, 1e-5 * fabs(want.g) + 1e-7);
    assert_float_equal(t.v[0].rgb[2], want.b, 1e-5 * fabs(want.b) + 1e-7);
    photon_kdtree_free(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gathers_match_brute_force),
        cmocka_unit_test(test_spectral_photon_colour_is_cie),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

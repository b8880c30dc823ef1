/* test_compat_ties.c - `--compat` where pixel-corner rays meet object edges
 * exactly (fov 90). The expected pictures are written from two facts about
 * the course renderer (issue 16): its camera converts the field of view with
 * PI = 3.14159265359, a little larger than pi, so at fov 90 the image plane
 * is 2 (1 + 2.1e-13) high at unit distance, not 2; and it decides triangles
 * in double precision, where a point exactly on an edge is outside.
 *
 * Camera at the origin looking down -z, 8 x 8 pixels, one ray through each
 * pixel's lower-left corner: column i (from the left) and row j (from the
 * bottom) have slopes s = (i/8 - 0.5) h and (j/8 - 0.5) h, with h = 2 tan(fov/2). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

#include "render/course_model.h"
#include "render/scene_trace.h"
#include "scene/mesh.h"
#include "scene/ray_parser.h"

#define N 8

#define CAMERA                                                                                                     \
    "SBT-raytracer 1.0\ncamera { position = (0,0,0); viewdir = (0,0,-1); updir = (0,1,0); fov = 90;"               \
    " aspectratio = 1; }\n"
#define WHITE "material = { emissive = (1,1,1); }"

static scene *parse_ok(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "ties.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

/* covered[j][i]: whether the object shows at column i, row j from the bottom. */
static void render_compat(const scene *s, bool covered[N][N])
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = opt.height = N;
    opt.compat = 1;
    opt.n_threads = 1;
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    for (int j = 0; j < N; j++)
        for (int i = 0; i < N; i++)
            covered[j][i] = img->pixels[3 * ((N - 1 - j) * N + i)] > 0.5f;
    prism_image_free(img);
}

static void assert_picture(bool got[N][N], bool want[N][N], const char *what)
{
    char g[N * (N + 1) + 1], w[N * (N + 1) + 1];
    int k = 0;
    bool same = true;
    for (int j = N - 1; j >= 0; j--, k++) {
        for (int i = 0; i < N; i++, k++) {
            g[k] = got[j][i] ? '#' : '.';
            w[k] = want[j][i] ? '#' : '.';
            same = same && got[j][i] == want[j][i];
        }
        g[k] = w[k] = '\n';
    }
    g[k] = w[k] = 0;
    if (!same)
        fail_msg("%s: got\n%swanted\n%s", what, g, w);
}

/* A box whose front face z = -2 spans x, y in [-1, 1]: its edges are where
 * the slope is +-1/2, i.e. on the corner rays of columns and rows 2 and 6
 * if h were 2. With the course's PI those rays pass 4e-13 outside, so the
 * face covers only columns and rows 3..5 (slopes -1/4, 0, 1/4). */
static void test_compat_fov_uses_the_course_pi(void **state)
{
    (void)state;
    double h_course = 2 * tan(90 * COURSE_PI / 360), h_pi = 2 * tan(M_PI / 4);
    assert_true(h_course > 2 && h_pi <= 2); /* the fact the picture rests on */
    scene *s = parse_ok(CAMERA "translate(0,0,-2.5, scale(2,2,1, box { " WHITE " }))\n");
    bool got[N][N], want[N][N];
    render_compat(s, got);
    for (int j = 0; j < N; j++)
        for (int i = 0; i < N; i++) {
            double sx = (i / (double)N - 0.5) * h_course, sy = (j / (double)N - 0.5) * h_course;
            want[j][i] = fabs(2 * sx) <= 1 && fabs(2 * sy) <= 1;
        }
    for (int k = 0; k < N; k++)
        assert_int_equal(want[k][2] || want[k][6] || want[2][k] || want[6][k], false);
    assert_picture(got, want, "box at fov 90 under --compat");
    scene_free(s);
}

/* A triangle at z = -2 with its legs on x = 0 and y = 0 and its hypotenuse
 * x + y = 2.8 (slopes summing to 1.4, away from every corner ray). Column 4
 * and row 4 have slope exactly 0 whatever h is, so their rays meet the legs
 * exactly: outside, by the course's double-precision rule. The picture is
 * the 8 pixels with both slopes > 0 and their sum < 1.4. */
static void test_compat_triangle_edge_ties_fall_outside(void **state)
{
    (void)state;
    scene *s = parse_ok(CAMERA "trimesh { points = ((0,0,-2),(2.8,0,-2),(0,2.8,-2)); faces = ((0,1,2)); " WHITE
                               " }\n");
    bool got[N][N], want[N][N];
    render_compat(s, got);
    double h = 2 * tan(90 * COURSE_PI / 360);
    int n_want = 0;
    for (int j = 0; j < N; j++)
        for (int i = 0; i < N; i++) {
            double sx = (i / (double)N - 0.5) * h, sy = (j / (double)N - 0.5) * h;
            want[j][i] = sx > 0 && sy > 0 && sx + sy < 1.4;
            n_want += want[j][i];
        }
    assert_int_equal(n_want, 8);
    assert_picture(got, want, "triangle at fov 90 under --compat");
    /* The single-precision kernel alone (what renders use outside --compat)
     * counts the tie in: the corner ray of column 4, row 5 hits the leg. */
    ray r = ray_make(v3(0, 0, 0), v3_normalize(v3(0, (5.0 / N - 0.5) * h, -1)));
    surface_hit hit;
    assert_true(scene_intersect(s, &r, INFINITY, &hit, NULL));
    assert_true(hit.p.x == 0);
    /* And the double test calls it a tie. */
    double t, b1, b2;
    assert_int_equal(course_triangle_test(v3(0, 0, -2), v3(2.8f, 0, -2), v3(0, 2.8f, -2), &r, &t, &b1, &b2),
                     COURSE_TRI_TIE);
    scene_free(s);
}

/* xorshift64*: the same stream on every machine. */
static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double uniform(void)
{
    rng_state ^= rng_state >> 12, rng_state ^= rng_state << 25, rng_state ^= rng_state >> 27;
    return (double)((rng_state * 0x2545f4914f6cdd1dull) >> 11) / 9007199254740992.0;
}

/* A coordinate on a grid of 1/4 in [-2, 2] (ties are exact there) or any float. */
static float coordinate(bool grid) { return grid ? (float)(floor(uniform() * 17) / 4 - 2) : (float)(uniform() * 4 - 2); }

/* Case i of the tie tests: a random triangle q and a ray r, often aimed
 * exactly at an edge, a vertex or the triangle's plane, on grids where edge
 * functions are exactly 0, or at a degenerate triangle. */
static void tie_case(int i, float q[3][3], ray *r)
{
    bool grid = i % 2 == 0;
    for (int v = 0; v < 3; v++)
        for (int k = 0; k < 3; k++)
            q[v][k] = coordinate(grid);
    if (i % 97 == 0) /* degenerate: two equal vertices */
        for (int k = 0; k < 3; k++)
            q[2][k] = q[1][k];
    vec3 p[3];
    for (int v = 0; v < 3; v++)
        p[v] = v3(q[v][0], q[v][1], q[v][2]);
    /* The aim: a point on an edge (at a grid fraction), a vertex, or inside. */
    double a = floor(uniform() * 5) / 4, b = uniform();
    int e = (int)(uniform() * 3);
    vec3 from = p[e], to = p[(e + 1) % 3];
    vec3 aim;
    switch (i % 4) {
    case 0: aim = v3_add(from, v3_scale(v3_sub(to, from), a)); break;
    case 1: aim = from; break;
    case 2: aim = v3_add(v3_add(v3_scale(p[0], 1 - b), v3_scale(p[1], b * (1 - a))), v3_scale(p[2], b * a)); break;
    default: aim = v3(coordinate(grid), coordinate(grid), coordinate(grid)); break;
    }
    vec3 org = v3(coordinate(grid), coordinate(grid), coordinate(grid) + (grid ? 4 : 0));
    vec3 dir = i % 8 == 3 ? v3(1, 0, 0) : v3_sub(aim, org);
    *r = ray_make(org, dir);
}

/* course_triangle_tie (the mesh path's check; its SIMD and scalar forms)
 * against course_triangle_test == COURSE_TRI_TIE on tie_case's cases. */
static void test_course_triangle_tie_agrees_with_the_full_test(void **state)
{
    (void)state;
    int counts[3] = {0, 0, 0}, ties_checked = 0;
    for (int i = 0; i < 400000; i++) {
        float q[3][3];
        ray r;
        tie_case(i, q, &r);
        vec3 p[3];
        for (int v = 0; v < 3; v++)
            p[v] = v3(q[v][0], q[v][1], q[v][2]);
        double t, b1, b2;
        course_tri_result want = course_triangle_test(p[0], p[1], p[2], &r, &t, &b1, &b2);
        counts[want]++;
        bool got = course_triangle_tie(q[0], q[1], q[2], &r);
        if (got != (want == COURSE_TRI_TIE))
            fail_msg("case %d: course_triangle_tie %d, course_triangle_test %d", i, got, want);
        course_tie_force_scalar(true); /* and without its SIMD lanes */
        bool scalar = course_triangle_tie(q[0], q[1], q[2], &r);
        course_tie_force_scalar(false);
        if (scalar != got)
            fail_msg("case %d: course_triangle_tie scalar %d, lanes %d", i, scalar, got);
        ties_checked += got;
    }
    /* Every outcome occurs often, ties included. */
    assert_true(counts[COURSE_TRI_MISS] > 10000);
    assert_true(counts[COURSE_TRI_HIT] > 10000);
    assert_true(ties_checked > 10000);
}

/* course_triangle_ties (the eye packets' check, a hit a lane) against
 * course_triangle_tie hit by hit: tie_case's triangles as one mesh, 1 to 4
 * hits at once, in AVX2 lanes and without them. */
static void test_course_triangle_ties_agree_hit_by_hit(void **state)
{
    (void)state;
    enum { TRIS = 64 };
    mesh *m = mesh_create(3 * TRIS, TRIS);
    assert_non_null(m);
    int ties_checked = 0;
    for (int round = 0; round < 2000; round++) {
        ray r[TRIS];
        for (int k = 0; k < TRIS; k++) {
            float q[3][3];
            tie_case(round * TRIS + k, q, &r[k]);
            for (int v = 0; v < 3; v++) {
                for (int c = 0; c < 3; c++)
                    m->positions[3 * (3 * k + v) + c] = q[v][c];
                m->indices[3 * k + v] = (uint32_t)(3 * k + (v + round) % 3); /* vertex orders vary */
            }
        }
        for (int k = 0; k < TRIS; k += 4) {
            int n = 1 + (round + k / 4) % 4;
            mesh_hit h[4];
            const mesh_hit *mh[4];
            const ray *rq[4];
            for (int l = 0; l < 4; l++) {
                h[l] = (mesh_hit){.prim = (uint32_t)(k + l)};
                mh[l] = &h[l], rq[l] = &r[k + l];
            }
            unsigned got = course_triangle_ties(m, mh, rq, n);
            course_tie_force_scalar(true);
            unsigned scalar = course_triangle_ties(m, mh, rq, n);
            course_tie_force_scalar(false);
            for (int l = 0; l < 4; l++) {
                const uint32_t *ix = m->indices + 3 * (k + l);
                bool want = l < n && course_triangle_tie(m->positions + 3 * ix[0], m->positions + 3 * ix[1],
                                                         m->positions + 3 * ix[2], &r[k + l]);
                if ((bool)(got >> l & 1) != want || (bool)(scalar >> l & 1) != want)
                    fail_msg("round %d, hit %d of %d: lanes %d, scalar %d, course_triangle_tie %d", round, l, n,
                             got >> l & 1, scalar >> l & 1, want);
                ties_checked += want;
            }
        }
    }
    assert_true(ties_checked > 10000);
    mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_compat_fov_uses_the_course_pi),
        cmocka_unit_test(test_compat_triangle_edge_ties_fall_outside),
        cmocka_unit_test(test_course_triangle_tie_agrees_with_the_full_test),
        cmocka_unit_test(test_course_triangle_ties_agree_hit_by_hit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

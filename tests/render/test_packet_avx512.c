/* test_packet_avx512.c - the closest hits' lane kernels compiled for
 * AVX-512 (scene_packet_avx512.c: one group of 8 lanes) give the AVX2
 * ones' results (two groups of 4) bit for bit: packet_lanes (with and
 * without points), packet_closest, packet_finish and packet_hits, on the
 * flat scenes the packet tests use, with camera packets, random rays, rays
 * along the axes and grazing z = 0, rays with signed zeros, subnormal and
 * huge components, under every kind of active mask; and whole renders, with
 * the AVX2 lanes forced and not; and the eye rays' set-up (packet_camera)
 * in its three modes, for ordinary and degenerate cameras. (The AVX2
 * kernels are checked against the single-ray code by test_scene_trace_packet
 * and test_shape_lanes; test_scene_trace_packet's test_walk_lanes checks
 * packet_closest_avx512 against its reference walk on lanes drawn to tie.)
 * Skipped where the CPU has no AVX-512F/DQ. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "render/camera.h"
#include "render/scene_packet_lanes.h"
#include "render/scene_trace_packet.h"
#include "scene/scene_accel.h"

#define SHARED PRISM_SHARED_DIR
#define N_PACKETS 4000

static uint64_t rng = 0xbb67ae8584caa73bull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static bool have_avx512(void)
{
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq"))
        return true;
    fprintf(stderr, "skipping the AVX-512 packet kernels: this CPU has no AVX-512F/DQ\n");
    return false;
}

static bool same(double a, double b) { return !memcmp(&a, &b, sizeof a); }

/* A component of a hard ray: signed zeros, a subnormal, huge, or ordinary. */
static double hard_value(void)
{
    static const double v[] = {0.0, -0.0, 4.9e-324, -2.2e-310, 1e-300, 1e300, -1e300, 0.5, -1, 3};
    return uniform() < 0.5 ? v[(int)(uniform() * 10)] : 4 * uniform() - 2;
}

static vec3 random_point(const scene *s)
{
    aabb b = s->accel->world_bounds;
    double l[3] = {b.lo.x, b.lo.y, b.lo.z}, h[3] = {b.hi.x, b.hi.y, b.hi.z}, c[3];
    for (int a = 0; a < 3; a++) {
        double lo = fmax(l[a], -20), hi = fmin(h[a], 20);
        if (!(lo < hi))
            lo = -1, hi = 1;
        c[a] = lo - 0.1 * (hi - lo) + 1.2 * (hi - lo) * uniform();
    }
    return v3(c[0], c[1], c[2]);
}

static vec3 random_dir(void)
{
    for (;;) {
        vec3 d = v3(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1);
        if (v3_length2(d) > 1e-6 && v3_length2(d) <= 1)
            return v3_normalize(d);
    }
}

/* Rows of the lanes a shape's hit fills (packet_shape_lanes.h). */
static int hit_rows(int shape)
{
    return shape == PACKET_SHAPE_SPHERE ? 3 : shape == PACKET_SHAPE_SQUARE ? 4 : PACKET_HIT_ROWS;
}

/* What the kernels promise for the rays in active (other lanes are not
 * looked at): the box bits, entries and meets; t where the box is met;
 * the hit rows where t is finite (and points asked). */
static void expect_same_lanes(const packet_objects *obj, const packet_lanes *a, const packet_lanes *b,
                              unsigned active, bool points, const char *what, int n)
{
    for (size_t j = 0; j < obj->n; j++) {
        if ((a->box[j] ^ b->box[j]) & active)
            fail_msg("%s: packet %d object %zu: box bits AVX2 %#x, AVX-512 %#x (active %#x)", what, n, j, a->box[j],
                     b->box[j], active);
        for (int i = 0; i < 8; i++) {
            if (!(active >> i & 1))
                continue;
            if (!same(a->entry[j][i], b->entry[j][i]) || !same(a->meets[j][i], b->meets[j][i]))
                fail_msg("%s: packet %d object %zu lane %d: entry %.17g / %.17g", what, n, j, i, a->entry[j][i],
                         b->entry[j][i]);
            if (!(a->box[j] >> i & 1) || obj->shape[j] == PACKET_SHAPE_OTHER)
                continue;
            if (!same(a->t[j][i], b->t[j][i]))
                fail_msg("%s: packet %d object %zu lane %d: t AVX2 %.17g, AVX-512 %.17g", what, n, j, i, a->t[j][i],
                         b->t[j][i]);
            if (!points || a->t[j][i] == INFINITY)
                continue;
            for (int c = 0; c < hit_rows(obj->shape[j]); c++)
                if (!same(a->p[c][j][i], b->p[c][j][i]))
                    fail_msg("%s: packet %d object %zu lane %d: row %d AVX2 %.17g, AVX-512 %.17g", what, n, j, i, c,
                             a->p[c][j][i], b->p[c][j][i]);
        }
    }
}

static void expect_same_finish(const packet_finish *a, const packet_finish *b, unsigned hit, const char *what, int n)
{
    for (int i = 0; i < 8; i++) {
        if (!(hit >> i & 1))
            continue;
        for (int c = 0; c < 3; c++)
            if (!same(a->p[c][i], b->p[c][i]) || !same(a->p_err[c][i], b->p_err[c][i]) ||
                !same(a->ng[c][i], b->ng[c][i]))
                fail_msg("%s: packet %d lane %d axis %d: finished p %.17g / %.17g, err %.17g / %.17g, n %.17g / %.17g",
                         what, n, i, c, a->p[c][i], b->p[c][i], a->p_err[c][i], b->p_err[c][i], a->ng[c][i],
                         b->ng[c][i]);
    }
}

/* The walk's answers (packet_closest_*, packet_hits_*) for the rays in active. */
static void expect_same_walk(unsigned hit_a, unsigned hit_b, const double *win_a, const double *win_b,
                             const double *t_a, const double *t_b, const uint8_t *wins_a, const uint8_t *wins_b,
                             size_t n_obj, unsigned active, const char *what, int n)
{
    if (hit_a != hit_b)
        fail_msg("%s: packet %d: hits AVX2 %#x, AVX-512 %#x", what, n, hit_a, hit_b);
    for (size_t j = 0; j < n_obj; j++)
        if (wins_a[j] != wins_b[j])
            fail_msg("%s: packet %d object %zu: winners AVX2 %#x, AVX-512 %#x", what, n, j, wins_a[j], wins_b[j]);
    for (int i = 0; i < 8; i++)
        if (active >> i & 1 && (!same(win_a[i], win_b[i]) || (hit_a >> i & 1 && !same(t_a[i], t_b[i]))))
            fail_msg("%s: packet %d lane %d: winner %g t %.17g AVX2, %g t %.17g AVX-512", what, n, i, win_a[i], t_a[i],
                     win_b[i], t_b[i]);
}

/* Lanes compared where packet_hits served the packet and some ray hit,
 * by the winner's shape (so that every shape's finish is covered). */
static int hits_checked[PACKET_SHAPE_CAPPED_CYLINDER + 1];

/* Both compilations on one packet of rays. */
static void check_rays(const packet_scene *ps, const ray r[8], unsigned active, const char *what, int n)
{
    packet_rays pr;
    for (int i = 0; i < 8; i++) {
        pr.o[0][i] = r[i].org.x, pr.o[1][i] = r[i].org.y, pr.o[2][i] = r[i].org.z;
        pr.d[0][i] = r[i].dir.x, pr.d[1][i] = r[i].dir.y, pr.d[2][i] = r[i].dir.z;
        pr.tmax[i] = uniform() < 0.8 ? INFINITY : 20 * uniform();
    }
    static packet_lanes a, b;
    for (int points = 0; points < 2; points++) {
        memset(&a, 0, sizeof a), memset(&b, 0, sizeof b);
        packet_lanes_avx2(&ps->obj, &pr, active, points, &a);
        packet_lanes_avx512(&ps->obj, &pr, active, points, &b);
        expect_same_lanes(&ps->obj, &a, &b, active, points, what, n);
    }
    if (ps->obj.n > PACKET_WALK_MAX)
        return;
    bool lane_shapes = true;
    for (size_t j = 0; j < ps->obj.n; j++)
        lane_shapes &= ps->obj.shape[j] != PACKET_SHAPE_OTHER;
    if (!lane_shapes)
        return; /* (packet_hits serves scenes of lane shapes only) */
    _Alignas(32) double win_a[8], win_b[8], t_a[8], t_b[8];
    uint8_t wins_a[OBJECT_BVH_FLAT_MAX] = {0}, wins_b[OBJECT_BVH_FLAT_MAX] = {0};
    packet_finish fa, fb;
    memset(&a, 0, sizeof a), memset(&b, 0, sizeof b);
    unsigned hit_a = packet_hits_avx2(&ps->obj, &pr, active, &a, win_a, t_a, wins_a, &fa);
    unsigned hit_b = packet_hits_avx512(&ps->obj, &pr, active, &b, win_b, t_b, wins_b, &fb);
    expect_same_lanes(&ps->obj, &a, &b, active, true, what, n);
    expect_same_walk(hit_a, hit_b, win_a, win_b, t_a, t_b, wins_a, wins_b, ps->obj.n, active, what, n);
    expect_same_finish(&fa, &fb, hit_a, what, n);
    for (size_t j = 0; j < ps->obj.n; j++)
        hits_checked[ps->obj.shape[j]] += wins_a[j] != 0;
    /* and the finish alone, from the same lanes and winners */
    packet_finish_avx512(&ps->obj, &a, win_a, wins_a, &fb);
    expect_same_finish(&fa, &fb, hit_a, what, n);
}

/* Camera packets (8 pixels of a row), random rays from a point or from
 * anywhere, axis rays and rays grazing z = 0, hard components. */
static void check_scene(const scene *s, const char *what)
{
    packet_scene ps;
    packet_scene_make(s, &ps);
    if (!ps.flat) {
        fprintf(stderr, "skipped: %s is not a flat scene\n", what);
        return;
    }
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 96, opt.height = 72;
    camera cam = camera_make(&s->camera, &opt);
    for (int n = 0; n < N_PACKETS; n++) {
        ray r[8];
        int kind = n % 5;
        int px = (n * 8) % opt.width, py = (n * 8 / opt.width) % opt.height;
        vec3 org = random_point(s);
        for (int i = 0; i < 8; i++) {
            if (kind <= 1) {
                r[i] = camera_ray(&cam, (px + i + uniform()) / opt.width, (py + uniform()) / opt.height);
            } else if (kind == 2) {
                r[i] = ray_make(n % 8 < 4 ? org : random_point(s), random_dir());
            } else if (kind == 3) {
                vec3 d = i % 4 == 0   ? v3(1, 0, 0)
                         : i % 4 == 1 ? v3(0, -1, 0)
                         : i % 4 == 2 ? v3(0, 0, i < 4 ? 1 : -1)
                                      : v3_normalize(v3(uniform() - 0.5, 1e-9 * (uniform() - 0.5), 1));
                r[i] = ray_make(random_point(s), d);
            } else {
                r[i] = ray_make(uniform() < 0.5 ? random_point(s) : v3(hard_value(), hard_value(), hard_value()),
                                v3(hard_value(), hard_value(), hard_value()));
            }
        }
        /* all, one half, the other, random (the empty mask included) */
        static const unsigned masks[] = {0xff, 0x0f, 0xf0, 0x81};
        unsigned active = kind == 0 ? 0xff : n % 3 ? (unsigned)(uniform() * 256) : masks[n / 3 % 4];
        check_rays(&ps, r, active, what, n);
    }
}

/* Returns whether the scene was read and checked. */
static bool check_file(const char *path)
{
    scene *s = NULL;
    prism_error err = {0};
    if (prism_scene_load(path, &s, &err) != PRISM_OK) {
        fprintf(stderr, "skipped: %s not readable\n", path);
        return false;
    }
    check_scene(s, path);
    prism_scene_free(s);
    return true;
}

static void test_scenes(void **state)
{
    (void)state;
    if (!have_avx512())
        skip();
    int shared_missing = !check_file(SHARED "/bench/povray/whitted.ray");
    const char *own[] = {"whitted.ray", "prism.ray", "soft_shapes.ray", "caustic.ray", "rainbow.ray"};
    for (size_t i = 0; i < sizeof own / sizeof own[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/scenes/%s", PRISM_SOURCE_DIR, own[i]);
        check_file(path);
    }
    /* boxes, cylinders, cones, spheres and squares of the course */
    const char *course[] = {"sphere_box.ray", "texture_box.ray", "cylinder.ray", "cone.ray",  "box.ray",
                            "reflection.ray", "easy2.ray",       "spheres.ray",   "trans.ray", "box_png.ray"};
    for (size_t i = 0; i < sizeof course / sizeof course[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/scenes/sbt/scenes/%s", SHARED, course[i]);
        shared_missing += !check_file(path);
    }
    /* Every lane shape is met only in the course scenes of ../shared. */
    if (shared_missing) {
        fprintf(stderr, "skipping the lane shapes' coverage: %d scenes of %s are missing\n", shared_missing, SHARED);
        skip();
    }
    for (int k = PACKET_SHAPE_SPHERE; k <= PACKET_SHAPE_CAPPED_CYLINDER; k++)
        if (hits_checked[k] < 100)
            fail_msg("lane shape %d won only %d packets in packet_hits", k, hits_checked[k]);
}

/* packet_camera_avx512 against packet_camera_avx2, bit for bit: jittered,
 * centred and corner samples of random cameras and images, hard values
 * among them, and cameras whose rays have no length (left unnormalized). */
static void test_camera(void **state)
{
    (void)state;
    if (!have_avx512())
        skip();
    for (int k = 0; k < 20000; k++) {
        packet_camera_in in;
        memset(&in, 0, sizeof in);
        in.mode = (packet_camera_mode)(k % 3);
        bool flat = k % 97 == 0; /* look, u and v all zero: every ray of length 0 */
        for (int c = 0; c < 3; c++) {
            in.look[c] = flat ? 0 : k % 5 == 0 ? hard_value() : 2 * uniform() - 1;
            in.u[c] = flat ? 0 : k % 7 == 0 ? hard_value() : uniform();
            in.v[c] = flat ? 0 : uniform() - 0.5;
        }
        in.n = 1 + (int)(uniform() * 8);
        in.sx = (int)(uniform() * in.n), in.sy = (int)(uniform() * in.n);
        in.W = 1 + (int)(uniform() * 4000), in.H = 1 + (int)(uniform() * 3000);
        for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
            in.px[i] = (int)(uniform() * in.W), in.row[i] = (int)(uniform() * in.H);
            in.jitter[0][i] = uniform(), in.jitter[1][i] = uniform();
        }
        double a[3][SCENE_PACKET_SIZE], b[3][SCENE_PACKET_SIZE];
        packet_camera_avx2(&in, a);
        packet_camera_avx512(&in, b);
        if (memcmp(a, b, sizeof a))
            fail_msg("camera %d (mode %d): the AVX-512 eye rays differ from AVX2's", k, (int)in.mode);
        if (flat)
            for (int i = 0; i < SCENE_PACKET_SIZE; i++)
                assert_true(b[0][i] == 0 && b[1][i] == 0 && b[2][i] == 0);
        else if (k % 5 && k % 7)
            for (int i = 0; i < SCENE_PACKET_SIZE; i++) /* ordinary cameras: unit directions */
                assert_true(fabs(b[0][i] * b[0][i] + b[1][i] * b[1][i] + b[2][i] * b[2][i] - 1) < 1e-12);
    }
}

/* Whole renders with the AVX-512 lanes and with AVX2's forced
 * (packet_force_avx2): the same pixels, at 1 and 2 threads. */
static void test_render_same_bytes(void **state)
{
    (void)state;
    if (!have_avx512())
        skip();
    const char *paths[] = {SHARED "/bench/povray/whitted.ray", PRISM_SOURCE_DIR "/scenes/soft_shapes.ray",
                           SHARED "/scenes/sbt/scenes/cylinder.ray"};
    for (size_t k = 0; k < sizeof paths / sizeof paths[0]; k++) {
        scene *s = NULL;
        prism_error err = {0};
        if (prism_scene_load(paths[k], &s, &err) != PRISM_OK) {
            fprintf(stderr, "skipped: %s not readable\n", paths[k]);
            continue;
        }
        prism_render_options opt;
        prism_render_options_default(&opt);
        opt.width = 120, opt.height = 90, opt.spp = 4, opt.max_depth = 5;
        prism_image *img[3];
        for (int m = 0; m < 3; m++) {
            packet_force_avx2(m == 1);
            opt.n_threads = m == 2 ? 2 : 1;
            assert_int_equal(prism_render(s, &opt, &img[m], &err), PRISM_OK);
        }
        packet_force_avx2(0);
        size_t bytes = 3 * sizeof(float) * (size_t)opt.width * opt.height;
        for (int m = 1; m < 3; m++)
            if (memcmp(img[0]->pixels, img[m]->pixels, bytes))
                fail_msg("%s: the image with AVX-512 lanes and %s differ", paths[k],
                         m == 1 ? "with AVX2's" : "at 2 threads");
        for (int m = 0; m < 3; m++)
            prism_image_free(img[m]);
        prism_scene_free(s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scenes),
        cmocka_unit_test(test_render_same_bytes),
        cmocka_unit_test(test_camera),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

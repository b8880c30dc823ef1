/* test_pixel_sample_lanes.c - a packet's eye rays made in SIMD lanes
 * (pixel_sample_row, render/pixel_sample.h) are pixel_sample_setup's, bit
 * for bit, with the same per-sample settings: jittered strata, one sample
 * (the pixel's centre) and --compat (its corner); sample numbers past the
 * keyed table; rows of 1 to 20 pixels (more than one packet's width);
 * odd image shapes and cameras; AVX2 and SSE2 lanes; and a packet's
 * samples one after another (pixel_packet_begin / _sample), in blocks of
 * one and two rows. */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "render/camera.h"
#include "render/pixel_sample.h"
#include "render/scene_packet_lanes.h"
#include "render/sampler.h"
#include "render/scene_trace_packet.h"
#include "scene/ray_parser.h"
#include "scene/scene_accel.h"

static scene *parse(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "camera.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

static void expect_same_sample(const ray *a, const whitted *wa, const ray *b, const whitted *wb, const char *what,
                               int px, int py, int k)
{
    if (memcmp(a, b, sizeof *a))
        fail_msg("%s: pixel (%d, %d) sample %d: lanes dir (%.17g %.17g %.17g), single (%.17g %.17g %.17g)", what, px,
                 py, k, a->dir.x, a->dir.y, a->dir.z, b->dir.x, b->dir.y, b->dir.z);
    assert_memory_equal(&wa->lambda_jitter, &wb->lambda_jitter, sizeof wa->lambda_jitter);
    assert_true(wa->light.pixel == wb->light.pixel);
    assert_true(wa->light.sample == wb->light.sample);
    assert_true(wa->light.n_samples == wb->light.n_samples && wa->s == wb->s && wa->max_depth == wb->max_depth);
}

/* Every row of a small image (and a few of a big one) for samples ks. */
static void check_frame(const scene *s, prism_render_options *opt, const char *what)
{
    camera cam = camera_make(&s->camera, opt);
    whitted base = render_integrator(s, opt);
    int n = pixel_strata(opt);
    const int ks[] = {0, 1, n * n - 1, 255, 256, 300};
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (size_t q = 0; q < sizeof ks / sizeof ks[0]; q++) {
            int k = ks[q];
            for (int py = 0; py < opt->height; py += 1 + opt->height / 7)
                for (int lanes = 1; lanes <= 20 && lanes <= opt->width; lanes += lanes < 9 ? 1 : 5) {
                    int x0 = (py * 7 + lanes) % (opt->width - lanes + 1);
                    ray r[20], want;
                    whitted w[20], ww;
                    for (int i = 0; i < lanes; i++)
                        w[i] = base;
                    pixel_sample_row(&base, &cam, opt, n, x0, lanes, py, k, r, w);
                    for (int i = 0; i < lanes; i++) {
                        want = pixel_sample_setup(&base, &cam, opt, n, x0 + i, py, k, &ww);
                        expect_same_sample(&r[i], &w[i], &want, &ww, what, x0 + i, py, k);
                    }
                    /* the form that writes lanes too, at each place in a packet */
                    for (int lane0 = 0; lane0 + lanes <= 8; lane0 += 1 + lanes % 3) {
                        packet_rays pr;
                        memset(&pr, 0, sizeof pr);
                        ray rl[8];
                        whitted wl[8];
                        for (int i = 0; i < lanes; i++)
                            wl[i] = base;
                        pixel_sample_row_lanes(&base, &cam, opt, n, x0, lanes, py, k, rl, wl, &pr, lane0);
                        for (int i = 0; i < lanes; i++) {
                            expect_same_sample(&rl[i], &wl[i], &r[i], &w[i], what, x0 + i, py, k);
                            double lane[6] = {pr.o[0][lane0 + i], pr.o[1][lane0 + i], pr.o[2][lane0 + i],
                                              pr.d[0][lane0 + i], pr.d[1][lane0 + i], pr.d[2][lane0 + i]};
                            assert_memory_equal(lane, &r[i], sizeof lane);
                        }
                    }
                    /* the copying form */
                    pixel_sample_setup_row(&base, &cam, opt, n, x0, lanes, py, k, r, w);
                    for (int i = 0; i < lanes; i++) {
                        want = pixel_sample_setup(&base, &cam, opt, n, x0 + i, py, k, &ww);
                        expect_same_sample(&r[i], &w[i], &want, &ww, what, x0 + i, py, k);
                        assert_memory_equal(&w[i], &ww, sizeof ww);
                    }
                }
        }
    }
    packet_force_sse2(0);
}

/* Samples 0 .. 11 of the packet pp is at, each lane pixel_sample_setup's
 * ray and settings; pr's lanes the rays, those past the block lane 0's,
 * tmax infinite. */
static void check_packet_samples(pixel_packet *pp, const whitted *base, const camera *cam,
                                 const prism_render_options *opt, int x0, int nx, int y0, int ny, ray *r, whitted *w,
                                 packet_rays *pr, const char *what)
{
    int n = pixel_strata(opt), last = n * n < 12 ? n * n : 12;
    for (int k = 0; k < last; k++) {
        pixel_packet_sample(pp, k, r, w, pr);
        for (int i = 0; i < 8; i++) {
            int lane = i < nx * ny ? i : 0, px = x0 + lane % nx, py = y0 + lane / nx;
            whitted ww;
            ray want = pixel_sample_setup(base, cam, opt, n, px, py, k, &ww);
            if (i == lane)
                expect_same_sample(&r[i], &w[i], &want, &ww, what, px, py, k);
            double got[6] = {pr->o[0][i], pr->o[1][i], pr->o[2][i], pr->d[0][i], pr->d[1][i], pr->d[2][i]};
            if (memcmp(got, &want, sizeof got))
                fail_msg("%s: %dx%d packet at (%d, %d), lane %d sample %d: not the pixel's ray", what, nx, ny, x0, y0,
                         i, k);
            assert_true(isinf(pr->tmax[i]) && pr->tmax[i] > 0);
        }
    }
}

/* A packet's samples one after the other (pixel_packet_begin, then
 * pixel_packet_sample for every k, as render_packet takes them): nx x ny
 * blocks of one and two rows, whole and cut at a tile's edge, each lane
 * pixel_sample_setup's ray and settings; pr's lanes the rays, those past
 * the block lane 0's, tmax infinite. */
static void check_packets(const scene *s, prism_render_options *opt, const char *what)
{
    camera cam = camera_make(&s->camera, opt);
    whitted base = render_integrator(s, opt);
    int n = pixel_strata(opt);
    const int shapes[][2] = {{8, 1}, {4, 2}, {3, 2}, {1, 2}, {5, 1}, {1, 1}, {2, 4}, {1, 8}};
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (size_t q = 0; q < sizeof shapes / sizeof shapes[0]; q++) {
            int nx = shapes[q][0], ny = shapes[q][1];
            if (nx > opt->width || ny > opt->height)
                continue;
            for (int y0 = 0; y0 + ny <= opt->height; y0 += 1 + opt->height / 5) {
                int x0 = (y0 * 5 + nx) % (opt->width - nx + 1);
                ray r[8];
                whitted w[8];
                packet_rays pr;
                memset(&pr, 0x55, sizeof pr);
                for (int i = 0; i < nx * ny; i++)
                    w[i] = base;
                pixel_packet pp;
                pixel_packet_begin(&pp, &base, &cam, opt, n, x0, nx, y0, ny, r, w, &pr);
                check_packet_samples(&pp, &base, &cam, opt, x0, nx, y0, ny, r, w, &pr, what);
            }
        }
    }
    packet_force_sse2(0);
}

/* A tile's packets as render.c takes them: one pixel_packet_frame, then
 * pixel_packet_at for each packet of 4x2 (or 8x1) pixels over the image,
 * cut at its edges, the samples of each against pixel_sample_setup (the
 * lanes' settings and rays left from the packet before must not show). */
static void check_frame_packets(const scene *s, prism_render_options *opt, const char *what)
{
    camera cam = camera_make(&s->camera, opt);
    whitted base = render_integrator(s, opt);
    int n = pixel_strata(opt);
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (int cols = 4; cols <= 8; cols += 4) {
            int rows = 8 / cols;
            ray r[8];
            whitted w[8];
            packet_rays pr;
            memset(&pr, 0x55, sizeof pr);
            for (int i = 0; i < 8; i++)
                w[i] = base;
            pixel_packet pp;
            pixel_packet_frame(&pp, &base, &cam, opt, n, 8, r, w, &pr);
            int step = opt->height > 40 ? 7 : 1; /* every row of a small image, some of a big one */
            for (int y0 = 0; y0 < opt->height; y0 += rows * step)
                for (int x0 = 0; x0 < opt->width && x0 < 64; x0 += cols) {
                    int nx = opt->width - x0 < cols ? opt->width - x0 : cols;
                    int ny = opt->height - y0 < rows ? opt->height - y0 : rows;
                    pixel_packet_at(&pp, x0, nx, y0, ny, w);
                    check_packet_samples(&pp, &base, &cam, opt, x0, nx, y0, ny, r, w, &pr, what);
                }
        }
    }
    packet_force_sse2(0);
}

static void test_rows_match_single_samples(void **state)
{
    (void)state;
    const char *cameras[] = {
        ("camera { position = (0, 1.2, 4.5); viewdir = (0, -0.06651901052377393, -0.997785157856609); "
         "updir = (0, 0.997785157856609, -0.06651901052377393); fov = 38.55260281805282; aspectratio = 1.3333333333333333; }"),
        "camera { position = (3,-2,7); viewdir = (-0.3,0.2,-1); updir = (0.1,1,0.3); fov = 71; aspectratio = 0.6; }",
        "camera { position = (0,0,0); viewdir = (0,0,-1); updir = (0,1,0); fov = 1; }",
    };
    const int sizes[][3] = {{160, 120, 9}, {37, 23, 4}, {8, 8, 1}, {1, 5, 16}, {20, 3, 2}, {65536, 2, 9}};
    for (size_t c = 0; c < sizeof cameras / sizeof cameras[0]; c++) {
        char text[1024];
        snprintf(text, sizeof text, "SBT-raytracer 1.0\n%s\nsphere { material = { diffuse = (1,1,1); } }\n",
                 cameras[c]);
        scene *s = parse(text);
        for (size_t z = 0; z < sizeof sizes / sizeof sizes[0]; z++)
            for (int compat = 0; compat < 2; compat++) {
                prism_render_options opt;
                prism_render_options_default(&opt);
                opt.width = sizes[z][0], opt.height = sizes[z][1], opt.spp = sizes[z][2], opt.compat = compat;
                char what[128];
                snprintf(what, sizeof what, "camera %zu, %dx%d, %d spp%s", c, opt.width, opt.height, opt.spp,
                         compat ? ", compat" : "");
                check_frame(s, &opt, what);
                check_packets(s, &opt, what);
                check_frame_packets(s, &opt, what);
            }
        prism_scene_free(s);
    }
}

/* A sphere of the given material seen from (0,0,5), and a 40x30 frame of spp
 * samples a pixel in *opt. */
static scene *small_frame(const char *material, int spp, prism_render_options *opt)
{
    char text[512];
    snprintf(text, sizeof text,
             "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n"
             "sphere { material = { %s } }\n",
             material);
    prism_render_options_default(opt);
    opt->width = 40, opt->height = 30, opt->spp = spp;
    return parse(text);
}

/* A scene that reads the wavelength jitter (a dispersive glass): the lanes
 * draw it as the single sample does. */
static void test_rows_with_wavelength_jitter(void **state)
{
    (void)state;
    prism_render_options opt;
    scene *s = small_frame("transmissive = (1,1,1); index = 1.5; abbe = 30;", 4, &opt);
    whitted base = render_integrator(s, &opt);
    if (!base.lambda_jitter_used) {
        prism_scene_free(s);
        fail_msg("the scene should read the wavelength jitter");
    }
    check_frame(s, &opt, "dispersive");
    check_packets(s, &opt, "dispersive packets");
    check_frame_packets(s, &opt, "dispersive frame");
    opt.spp = 1; /* the wavelength jitter alone draws from the pixel's hash */
    check_packets(s, &opt, "dispersive packets, one sample");
    check_frame_packets(s, &opt, "dispersive frame, one sample");
    prism_scene_free(s);
}

/* The jitter lanes against sample_1d_keyed bit for bit: random and edge
 * pixel ids and keys (all bits set, powers of two, the hashes whose 53 bits
 * straddle the 32-bit halves the AVX2 conversion splits at), every count. */
static void test_jitter_lanes_match_scalar(void **state)
{
    (void)state;
    uint64_t z = 12345;
    const uint64_t edges[] = {0, 1, 2, 0xffffffffull, 0x100000000ull, 0x7fffffffffffffffull, 0x8000000000000000ull,
                              ~0ull, 0x100000001b3ull, 0x9e3779b97f4a7c15ull};
    size_t n_edges = sizeof edges / sizeof edges[0];
    int kinds = 1;
    if (packet_kernels_use_avx2())
        kinds = 2;
#ifdef __x86_64__
    if (kinds == 2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq"))
        kinds = 3;
#endif
    if (kinds < 3)
        print_message("no AVX-512DQ here: its jitter lanes are not checked\n");
    for (int round = 0; round < 20000; round++) {
        uint64_t pixel[8], key;
        for (int i = 0; i < 8; i++) {
            z = hash_mix64(z);
            pixel[i] = round < 64 ? edges[(size_t)(round + i) % n_edges] : round & 1 ? z : z >> (z & 63);
        }
        z = hash_mix64(z);
        key = round < 64 ? edges[(size_t)round % n_edges] : z;
        int n = 1 + round % 8;
        for (int kind = 0; kind < kinds; kind++) {
            double out[8];
            pixel_jitter_lanes(pixel, key, n, out, kind);
            for (int i = 0; i < n; i++) {
                double want = sample_1d_keyed(pixel[i], key);
                if (memcmp(&out[i], &want, sizeof want))
                    fail_msg("kind %d, pixel %#llx key %#llx: %.17g, want %.17g", kind, (unsigned long long)pixel[i],
                             (unsigned long long)key, out[i], want);
            }
            for (int i = n; i < 8; i++)
                assert_true(out[i] >= 0 && out[i] < 1);
        }
    }
}

/* The film rule, written out: NaN and anything not above 0 is 0, anything
 * not below FLT_MAX is FLT_MAX, else the float nearest. */
static float film_rule(double c)
{
    if (!(c > 0))
        return 0;
    return c < FLT_MAX ? (float)c : FLT_MAX;
}

/* pixel_store_row against the rule bit for bit: NaNs, zeros of both signs,
 * negatives, subnormals, values around FLT_MAX (below, at, between it and
 * the next float, above), infinities, random magnitudes; rows of 1 to 9
 * pixels (the lanes' pairs and quads and the scalar tail), the scales of 1,
 * 4 and 9 samples; nothing written past the row. */
static void test_store_row_clamps_as_the_film(void **state)
{
    (void)state;
    const double specials[] = {NAN, -NAN, 0.0, -0.0, -1.0, -1e300, -INFINITY, INFINITY, 1e300, 4.9e-324, 1e-40,
                               (double)FLT_MAX, nextafter((double)FLT_MAX, 0), nextafter((double)FLT_MAX, INFINITY),
                               (double)FLT_MAX * (1 + 0x1p-25), (double)FLT_MAX * 1.5, 0.5, 1.0, 0x1.000001p0,
                               0x1.0000017p0, 255.5 / 256, 65504.0};
    const size_t n_specials = sizeof specials / sizeof specials[0];
    const double scales[] = {1.0, 1.0 / 4, 1.0 / 9};
    uint64_t z = 99;
    for (int round = 0; round < 3000; round++) {
        int n = 1 + round % 9;
        double scale = scales[(round / 9) % 3];
        rgb sum[9];
        double *c = &sum[0].r;
        for (int j = 0; j < 3 * n; j++) {
            z = hash_mix64(z);
            c[j] = round < 200 ? specials[(size_t)(round + 7 * j) % n_specials]
                   : (z & 3) == 0 ? specials[(z >> 8) % n_specials]
                                  : ldexp((double)(z >> 11) * 0x1p-53 - 0.25, (int)((z >> 2) % 300) - 150);
        }
        float out[28];
        for (int j = 0; j < 28; j++)
            out[j] = -7.0f;
        pixel_store_row(out, sum, n, scale);
        for (int j = 0; j < 3 * n; j++) {
            float want = film_rule(c[j] * scale);
            if (memcmp(&out[j], &want, sizeof want))
                fail_msg("row of %d, component %d: %.17g * %.17g stored %.9g, want %.9g", n, j, c[j], scale,
                         (double)out[j], (double)want);
        }
        for (int j = 3 * n; j < 28; j++)
            assert_true(out[j] == -7.0f);
    }
}

/* pixel_packet_store against pixel_store_row row by row, bit for bit, for
 * the blocks pixel_packet_at sets (8x1, 4x2 and the cut ones at a tile's
 * edge), AVX and SSE2: each row at its stride, nothing written between the
 * rows or past the block. */
static void test_packet_store_matches_rows(void **state)
{
    (void)state;
    prism_render_options opt;
    scene *s = small_frame("diffuse = (1,1,1);", 1, &opt);
    camera cam = camera_make(&s->camera, &opt);
    whitted base = render_integrator(s, &opt);
    const int shapes[][2] = {{8, 1}, {4, 2}, {3, 2}, {1, 2}, {5, 1}, {1, 1}, {2, 1}, {2, 2}};
    const double specials[] = {NAN, -0.0, -3.0, INFINITY, 1e300, (double)FLT_MAX, 4.9e-324, 0.25, 0x1.0000017p0};
    uint64_t z = 7;
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        ray r[8];
        whitted w[8];
        packet_rays pr;
        for (int i = 0; i < 8; i++)
            w[i] = base;
        pixel_packet pp;
        pixel_packet_frame(&pp, &base, &cam, &opt, 1, 8, r, w, &pr);
        for (int round = 0; round < 400; round++) {
            int nx = shapes[round % 8][0], ny = shapes[round % 8][1];
            pixel_packet_at(&pp, 3, nx, 5, ny, w);
            rgb sum[8];
            double *c = &sum[0].r;
            for (int j = 0; j < 3 * nx * ny; j++) {
                z = hash_mix64(z);
                c[j] = z % 3 == 0 ? specials[(z >> 8) % 9] : ldexp((double)(z >> 11) * 0x1p-53 - 0.3, (int)(z % 40) - 20);
            }
            double scale = round & 1 ? 1.0 : 1.0 / 9;
            enum { STRIDE = 29 };
            float got[3 * STRIDE], want[3 * STRIDE];
            for (int j = 0; j < 3 * STRIDE; j++)
                got[j] = want[j] = -5.0f;
            pixel_packet_store(&pp, got, STRIDE, sum, scale);
            for (int v = 0; v < ny; v++)
                pixel_store_row(want + v * STRIDE, sum + v * nx, nx, scale);
            if (memcmp(got, want, sizeof got))
                fail_msg("%dx%d block, %s: not pixel_store_row's values", nx, ny, sse2 ? "SSE2" : "AVX");
        }
    }
    packet_force_sse2(0);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rows_match_single_samples),
        cmocka_unit_test(test_rows_with_wavelength_jitter),
        cmocka_unit_test(test_jitter_lanes_match_scalar),
        cmocka_unit_test(test_store_row_clamps_as_the_film),
        cmocka_unit_test(test_packet_store_matches_rows),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

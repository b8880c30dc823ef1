/* test_soft_shadow.c - area lights (render/light_sample.c, issue 21): the
 * umbra and penumbra of a sphere under a disk light, measured from a
 * 512-wide image, against the similar-triangle (tangent-line) prediction;
 * the disk shrunk toward a point converges to the point light's image; the
 * light's disk is seen by eye rays and casts no shadow of its own; the
 * samples are stratified over the disk; the bytes do not depend on the
 * thread count. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "render/light_sample.h"
#include "scene/ray_parser.h"
#include "scene/scene.h"

/* Floor y = 0, sphere of radius A at height C, disk light of radius R at
 * height H, all on the y axis. */
#define A 0.5
#define C 1.5
#define H 4.0

static scene *parse_ok(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "soft.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

/* The scene; camera: 0 looks straight down from just under the sphere
 * (the floor fills the image, one pixel = a fixed floor length), 1 looks
 * at the sphere and its shadow from the side. light: "area" or "point". */
static scene *make_scene(double radius, bool sphere, int camera, bool point)
{
    char text[2048];
    const char *cams[2] = {
        "camera { position = (0,0.99,0); viewdir = (0,-1,0); updir = (0,0,1); fov = 120; aspectratio = 1; }\n",
        "camera { position = (0,2.5,-5); viewdir = (0,-0.4,1); updir = (0,1,0.4); fov = 50; aspectratio = 1; }\n"};
    char light[512];
    if (point)
        snprintf(light, sizeof light,
                 "point_light { position = (0,%g,0); colour = (1,1,1); constant_attenuation_coeff = 1; "
                 "linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n",
                 H);
    else
        snprintf(light, sizeof light,
                 "area_light { position = (0,%g,0); colour = (1,1,1); bottom_radius = %.17g; "
                 "constant_attenuation_coeff = 1; linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n",
                 H, radius);
    snprintf(text, sizeof text,
             "SBT-raytracer 1.0\n%s%s%s"
             "scale(20, rotate(1,0,0,-1.5707963267948966, square { material = { diffuse = (0.8,0.8,0.8); } }))\n",
             cams[camera], light,
             sphere ? "translate(0,1.5,0, scale(0.5, sphere { material = { diffuse = (0.5,0.6,0.7); } }))\n" : "");
    return parse_ok(text);
}

static prism_image *render(const scene *s, int w, int h, int spp, int light_samples, int threads, const int *region)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = spp, opt.light_samples = light_samples, opt.n_threads = threads;
    opt.max_depth = 0;
    if (region)
        memcpy(opt.region, region, sizeof opt.region);
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    return img;
}

/* Where the line from the light point (lx, H) tangent to the sphere's
 * cross-section on its +x side meets the floor: the larger of the two
 * tangents' floor crossings. */
static double tangent_floor_x(double lx)
{
    double vx = -lx, vy = C - H, d = hypot(vx, vy), alpha = asin(A / d), best = -INFINITY;
    for (int sgn = -1; sgn <= 1; sgn += 2) {
        double ca = cos(sgn * alpha), sa = sin(sgn * alpha);
        double dx = vx * ca - vy * sa, dy = vx * sa + vy * ca;
        double x = lx + dx * (0 - H) / dy;
        best = fmax(best, x);
    }
    return best;
}

static void test_umbra_and_penumbra_match_similar_triangles(void **state)
{
    (void)state;
    const int W = 512, row = 256;
    const double R = 0.5, half_width = 0.99 * tan(60 * M_PI / 180), px = 2 * half_width / W;
    int region[4] = {0, row, W, row + 1};
    scene *lit = make_scene(R, false, 0, false), *shadowed = make_scene(R, true, 0, false);
    prism_image *a = render(lit, W, W, 1, 1024, 2, region), *b = render(shadowed, W, W, 1, 1024, 2, region);
    /* The floor's row through the centre: visibility = shadowed / unshadowed,
     * exactly 0 where no sample sees the light and exactly 1 where all do
     * (the same sample points in both). */
    double umbra[2] = {0, 0}, penumbra[2] = {0, 0};
    for (int side = 0; side < 2; side++) {
        int last_dark = -1, first_full = -1;
        for (int k = 0; k < W / 2; k++) {
            int i = side ? W / 2 + k : W / 2 - 1 - k;
            double v = b->pixels[3 * i + 1] / a->pixels[3 * i + 1];
            if (v == 0)
                last_dark = k;
            if (v == 1 && first_full < 0)
                first_full = k;
        }
        assert_true(last_dark >= 0 && first_full > last_dark);
        /* pixel k covers floor radii [k, k+1) px: the edge lies between the
         * last dark pixel's centre and the next one's. */
        umbra[side] = last_dark + 1.0;
        penumbra[side] = first_full;
    }
    double want_umbra = tangent_floor_x(R) / px, want_penumbra = tangent_floor_x(-R) / px;
    printf("# R = %g at H = %g over a sphere r = %g at %g: umbra %.1f / %.1f px (predicted %.2f), penumbra %.1f / "
           "%.1f px (predicted %.2f), 1 px = %.5f\n",
           R, H, A, C, umbra[0], umbra[1], want_umbra, penumbra[0], penumbra[1], want_penumbra, px);
    for (int side = 0; side < 2; side++) {
        assert_true(fabs(umbra[side] - want_umbra) <= 2);
        assert_true(fabs(penumbra[side] - want_penumbra) <= 2);
    }
    prism_image_free(a);
    prism_image_free(b);
    scene_free(lit);
    scene_free(shadowed);
}

static double psnr(const prism_image *a, const prism_image *b)
{
    double se = 0;
    size_t n = 3 * (size_t)a->width * a->height;
    for (size_t i = 0; i < n; i++) {
        double x = fmin(1, a->pixels[i]), y = fmin(1, b->pixels[i]);
        se += (x - y) * (x - y);
    }
    return se > 0 ? 10 * log10(n / se) : INFINITY;
}

static void test_shrinking_disk_converges_to_point_light(void **state)
{
    (void)state;
    scene *pt = make_scene(0, true, 1, true);
    prism_image *ref = render(pt, 128, 128, 4, 16, 2, NULL);
    double prev = 0;
    double radii[3] = {0.3, 0.03, 0.003};
    for (int i = 0; i < 3; i++) {
        scene *s = make_scene(radii[i], true, 1, false);
        prism_image *img = render(s, 128, 128, 4, 16, 2, NULL);
        double p = psnr(img, ref);
        printf("# disk radius %g: PSNR %.1f dB against the point light\n", radii[i], p);
        assert_true(p > prev);
        if (radii[i] <= 0.03)
            assert_true(p >= 40);
        prev = p;
        prism_image_free(img);
        scene_free(s);
    }
    /* Radius 0 is the point light exactly (its disk has no surface). */
    scene *z = make_scene(0, true, 1, false);
    prism_image *img = render(z, 128, 128, 4, 16, 2, NULL);
    assert_true(isinf(psnr(img, ref)));
    prism_image_free(img);
    scene_free(z);
    prism_image_free(ref);
    scene_free(pt);
}

/* Eye rays see the disk in the light's colour; it blocks no shadow ray
 * (the floor straight under it is lit as without it). */
static void test_disk_is_visible_and_casts_no_shadow(void **state)
{
    (void)state;
    scene *s = parse_ok("SBT-raytracer 1.0\n"
                        "camera { position = (0,0,0); viewdir = (0,1,0); updir = (0,0,1); fov = 10; }\n"
                        "area_light { position = (0,3,0); colour = (0.25,0.5,1); bottom_radius = 1; }\n");
    prism_image *img = render(s, 9, 9, 1, 4, 1, NULL);
    const float *c = img->pixels + 3 * (4 * 9 + 4);
    assert_true(c[0] == 0.25f && c[1] == 0.5f && c[2] == 1.0f);
    prism_image_free(img);
    scene_free(s);
    /* Looking down at the floor from just above it, beside the light: its
     * disk sits between the floor and a point light straight above. */
    const char *fmt = "SBT-raytracer 1.0\n"
                      "camera { position = (0,0.5,0); viewdir = (0,-1,0); updir = (0,0,1); fov = 10; }\n"
                      "point_light { position = (0,3,0); colour = (1,1,1); }\n%s"
                      "scale(20, rotate(1,0,0,-1.5707963267948966, square { material = { diffuse = (1,1,1); } }))\n";
    char with[1024], without[1024];
    snprintf(with, sizeof with, fmt, "area_light { position = (0,2,0); colour = (0,0,0); bottom_radius = 1; }\n");
    snprintf(without, sizeof without, fmt, "");
    scene *s1 = parse_ok(with), *s2 = parse_ok(without);
    prism_image *i1 = render(s1, 9, 9, 1, 4, 1, NULL), *i2 = render(s2, 9, 9, 1, 4, 1, NULL);
    assert_true(i2->pixels[3 * 40] > 0);
    assert_memory_equal(i1->pixels, i2->pixels, sizeof(float) * 3 * 81);
    prism_image_free(i1);
    prism_image_free(i2);
    scene_free(s1);
    scene_free(s2);
}

/* The N = 16 samples of one shading point are a (0,4,2)-net before the
 * concentric map (one point in each 4 x 4 cell of the square), so each
 * quarter of the disk and its inner disk of half the radius (a quarter of
 * the area) get exactly 4. */
static void test_samples_are_stratified_over_the_disk(void **state)
{
    (void)state;
    light li = {0};
    li.kind = LIGHT_AREA;
    li.radius = 1;
    li.normal = v3(0, -1, 0);
    for (uint64_t pixel = 0; pixel < 50; pixel++) {
        light_sampling ls = {pixel, 0, 1, 16};
        int quadrant[4] = {0}, ring[2] = {0};
        for (int k = 0; k < 16; k++) {
            vec3 p = light_sample_point(&li, 0, &ls, k);
            assert_true(fabs(p.y) < 1e-15);
            double r2 = p.x * p.x + p.z * p.z;
            assert_true(r2 <= 1);
            quadrant[(p.x > 0) + 2 * (p.z > 0)]++;
            ring[r2 >= 0.25]++;
        }
        /* Equal-area quadrants and rings get exactly their share. */
        for (int q = 0; q < 4; q++)
            assert_int_equal(quadrant[q], 4);
        assert_int_equal(ring[0], 4);
    }
    /* Across 4 pixel samples the 64 points are stratified as a whole. */
    int cells[8] = {0};
    for (uint32_t s = 0; s < 4; s++) {
        light_sampling ls = {7, s, 4, 16};
        for (int k = 0; k < 16; k++) {
            vec3 p = light_sample_point(&li, 0, &ls, k);
            double a = atan2(p.z, p.x) + M_PI;
            cells[(int)(a / (2 * M_PI) * 8) % 8]++;
        }
    }
    for (int c = 0; c < 8; c++)
        assert_true(cells[c] >= 6 && cells[c] <= 10);
}

static void test_same_bytes_for_any_thread_count(void **state)
{
    (void)state;
    scene *s = make_scene(0.5, true, 1, false);
    prism_image *a = render(s, 64, 64, 4, 8, 1, NULL), *b = render(s, 64, 64, 4, 8, 2, NULL);
    prism_image *c = render(s, 64, 64, 4, 8, 5, NULL);
    assert_memory_equal(a->pixels, b->pixels, sizeof(float) * 3 * 64 * 64);
    assert_memory_equal(a->pixels, c->pixels, sizeof(float) * 3 * 64 * 64);
    prism_image_free(a);
    prism_image_free(b);
    prism_image_free(c);
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_umbra_and_penumbra_match_similar_triangles),
        cmocka_unit_test(test_shrinking_disk_converges_to_point_light),
        cmocka_unit_test(test_disk_is_visible_and_casts_no_shadow),
        cmocka_unit_test(test_samples_are_stratified_over_the_disk),
        cmocka_unit_test(test_same_bytes_for_any_thread_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

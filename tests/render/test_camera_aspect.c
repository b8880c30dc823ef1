/* test_camera_aspect.c - pictures never stretch (render/camera.c, issue 22):
 * a sphere on the optical axis projects to a circle, so its silhouette must
 * be as wide as it is high in every image shape, and its diameter must be
 * the analytic one on the image's shorter side (pbrt's rule: the scene
 * frame's shorter-side span goes to the image's shorter side). Under
 * --compat the course's rule stretches it by the ratio of the aspects. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "prism.h"

/* A unit sphere 5 units in front of the camera, emitting white; 30 degrees
 * of vertical field of view in a 4:3 frame; no lights, black background. */
static const char *scene_text(double aspect, double dist)
{
    static char text[512];
    snprintf(text, sizeof text,
             "SBT-raytracer 1.0\n"
             "camera { position = (0,0,%.17g); viewdir = (0,0,-1); updir = (0,1,0); fov = 30; aspectratio = %.17g; }\n"
             "sphere { material = { emissive = (1,1,1); } }\n",
             dist, aspect);
    return text;
}

/* Width and height in pixels of the bright pixels' bounding box. */
static void silhouette(const prism_image *img, int *w, int *h)
{
    int x0 = img->width, x1 = -1, y0 = img->height, y1 = -1;
    for (int y = 0; y < img->height; y++)
        for (int x = 0; x < img->width; x++)
            if (img->pixels[3 * ((size_t)y * img->width + x)] > 0.5f) {
                x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1;
                y0 = y < y0 ? y : y0, y1 = y > y1 ? y : y1;
            }
    *w = x1 - x0 + 1;
    *h = y1 - y0 + 1;
}

static prism_image *render(double aspect, double dist, int width, int height, int compat)
{
    prism_scene *s = NULL;
    prism_error err = {0};
    const char *text = scene_text(aspect, dist);
    assert_int_equal(prism_scene_load_ray_text(text, strlen(text), "sphere.ray", "", &s, &err), PRISM_OK);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = width, opt.height = height, opt.compat = compat, opt.n_threads = 2;
    prism_image *img = NULL;
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    prism_scene_free(s);
    return img;
}

/* The sphere's diameter on the image plane at unit distance over the
 * frame's vertical span there: 2 tan(asin(1/dist)) / (2 tan(15 deg)). */
static double diameter_over_span(double dist) { return tan(asin(1 / dist)) / tan(15 * M_PI / 180); }

static void test_sphere_stays_round_in_every_image_shape(void **state)
{
    (void)state;
    const int sizes[][2] = {{256, 192}, {300, 100}, {100, 300}, {200, 200}, {64, 256}, {400, 90}};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        int W = sizes[i][0], H = sizes[i][1];
        prism_image *img = render(4.0 / 3.0, 5, W, H, 0);
        int w, h;
        silhouette(img, &w, &h);
        int shorter = W < H ? W : H;
        double want = diameter_over_span(5) * shorter;
        print_message("%dx%d: silhouette %d x %d pixels, analytic diameter %.1f\n", W, H, w, h, want);
        assert_true(abs(w - h) <= 1);
        assert_true(fabs(w - want) <= 2 && fabs(h - want) <= 2);
        prism_image_free(img);
    }
}

/* A portrait scene (aspect 3:4) at its own shape keeps its frame: the
 * vertical fov spans the height; in a landscape image the same frame's
 * shorter (horizontal) span, 0.75 of the vertical one, goes to the image's
 * height. */
static void test_portrait_scene_keeps_its_frame(void **state)
{
    (void)state;
    prism_image *img = render(0.75, 8, 150, 200, 0);
    int w, h;
    silhouette(img, &w, &h);
    double want = diameter_over_span(8) * 200; /* the scene's own shape: fov is vertical */
    assert_true(fabs(w - want) <= 2 && fabs(h - want) <= 2);
    prism_image_free(img);
    img = render(0.75, 8, 200, 150, 0);
    silhouette(img, &w, &h);
    want = diameter_over_span(8) / 0.75 * 150;
    print_message("portrait scene in 200x150: %d x %d, analytic %.1f\n", w, h, want);
    assert_true(abs(w - h) <= 1);
    assert_true(fabs(w - want) <= 2);
    prism_image_free(img);
}

/* --compat: the course renderer's rule, u from the scene's aspect whatever
 * the image, so a 300x100 image of a 4:3 scene stretches by (3 / (4/3)). */
static void test_compat_keeps_the_course_rule(void **state)
{
    (void)state;
    prism_image *img = render(4.0 / 3.0, 5, 300, 100, 1);
    int w, h;
    silhouette(img, &w, &h);
    double ratio = (double)w / h, want = 3.0 / (4.0 / 3.0);
    print_message("--compat 300x100: %d x %d, ratio %.3f (course rule %.3f)\n", w, h, ratio, want);
    assert_true(fabs(ratio - want) < 0.05 * want);
    assert_true(fabs(h - diameter_over_span(5) * 100) <= 2);
    prism_image_free(img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_stays_round_in_every_image_shape),
        cmocka_unit_test(test_portrait_scene_keeps_its_frame),
        cmocka_unit_test(test_compat_keeps_the_course_rule),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

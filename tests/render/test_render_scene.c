/* test_render_scene.c - renders of the built-in Whitted scene checked by
 * their properties: shadows, the mirror's reflection of the floor, the sky,
 * thread-count independence, and the .ray copy of the scene. Invariance under
 * scaling and moving the whole scene is in test_torture.c. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "render/camera.h"
#include "scene/scene.h"

enum { W = 160, H = 120 };

static prism_image *render(const prism_scene *s, int w, int h, int spp, int threads)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = spp, opt.n_threads = threads;
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    return img;
}

static const float *pixel(const prism_image *img, int x, int y)
{
    return img->pixels + 3 * ((size_t)y * img->width + x);
}

static double lum(const float *p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

/* Pixel of world point p: solve p - eye = lambda (look + a u + b v). */
static void project(const scene *s, int w, int h, vec3 p, int *px, int *py)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h;
    camera c = camera_make(&s->camera, &opt);
    vec3 d = v3_sub(p, c.eye);
    /* Cramer's rule on the columns look, u, v. */
    vec3 A = c.look, B = c.u, C = c.v;
    double det = v3_dot(A, v3_cross(B, C));
    double lambda = v3_dot(d, v3_cross(B, C)) / det;
    double a = v3_dot(A, v3_cross(d, C)) / det / lambda;
    double b = v3_dot(A, v3_cross(B, d)) / det / lambda;
    *px = (int)floor((a + 0.5) * w);
    *py = h - 1 - (int)floor((b + 0.5) * h);
}

/* Where the light's ray through a sphere centre meets the floor y = 0. */
static vec3 shadow_centre(vec3 light, vec3 centre)
{
    vec3 d = v3_sub(centre, light);
    return v3_madd(light, d, -light.y / d.y);
}

static void test_default_scene_shadows_are_darker_than_lit_floor(void **state)
{
    (void)state;
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    prism_image *img = render(s, W, H, 1, 2);
    vec3 light = s->lights[0].position;
    /* objects 1 and 2 are the spheres; their centres are the transforms' translations */
    for (int k = 1; k <= 2; k++) {
        const affine *f = &s->objects[k].xf.fwd;
        vec3 centre = v3(f->m[0][3], f->m[1][3], f->m[2][3]);
        vec3 sh = shadow_centre(light, centre);
        /* An even number of checks (whole units) aside keeps the checker colour;
         * 2 for the far sphere keeps the point inside the frame. */
        vec3 lit = v3_add(sh, v3(k == 1 ? 2 : 4, 0, 0));
        int sx, sy, lx, ly;
        project(s, W, H, sh, &sx, &sy);
        project(s, W, H, lit, &lx, &ly);
        assert_true(sx >= 0 && sx < W && sy >= 0 && sy < H);
        assert_true(lx >= 0 && lx < W && ly >= 0 && ly < H);
        double ls = lum(pixel(img, sx, sy)), ll = lum(pixel(img, lx, ly));
        assert_true(ls < 0.9 * ll);
    }
    prism_image_free(img);
    prism_scene_free(s);
}

static void test_default_scene_mirror_sphere_shows_red_and_yellow(void **state)
{
    (void)state;
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    prism_image *img = render(s, W, H, 1, 2);
    const affine *f = &s->objects[1].xf.fwd;
    vec3 centre = v3(f->m[0][3], f->m[1][3], f->m[2][3]);
    int cx, cy, ex, ey;
    project(s, W, H, centre, &cx, &cy);
    project(s, W, H, v3_add(centre, v3(0, 0.95, 0)), &ex, &ey);
    int radius = abs(cy - ey);
    assert_true(radius > 3);
    int red = 0, yellow = 0;
    for (int y = cy - radius; y <= cy + radius; y++) {
        for (int x = cx - radius; x <= cx + radius; x++) {
            if ((x - cx) * (x - cx) + (y - cy) * (y - cy) > radius * radius || x < 0 || y < 0 || x >= W || y >= H)
                continue;
            const float *p = pixel(img, x, y);
            if (p[0] > 2 * p[1] && p[0] > 2 * p[2] && p[0] > 0.1)
                red++;
            if (p[0] > 0.1 && p[1] > 0.6 * p[0] && p[2] < 0.5 * p[1])
                yellow++;
        }
    }
    assert_true(red >= 5);
    assert_true(yellow >= 5);
    prism_image_free(img);
    prism_scene_free(s);
}

static void test_default_scene_background_is_sky_blue(void **state)
{
    (void)state;
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    prism_image *img = render(s, W, H, 1, 1);
    const float *p = pixel(img, 0, 0); /* the top-left corner looks over the floor into the sky */
    assert_float_equal(p[0], s->background.r, 1e-6);
    assert_float_equal(p[1], s->background.g, 1e-6);
    assert_float_equal(p[2], s->background.b, 1e-6);
    assert_true(p[2] > p[1] && p[1] > p[0]);
    prism_image_free(img);
    prism_scene_free(s);
}

static void test_one_and_two_threads_give_identical_pixels(void **state)
{
    (void)state;
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    prism_image *a = render(s, 97, 61, 4, 1); /* odd sizes: partial tiles */
    prism_image *b = render(s, 97, 61, 4, 2);
    assert_memory_equal(a->pixels, b->pixels, sizeof(float) * 3 * 97 * 61);
    prism_image_free(a);
    prism_image_free(b);
    prism_scene_free(s);
}

static void test_whitted_ray_file_renders_like_the_built_in_scene(void **state)
{
    (void)state;
    prism_scene *a, *b;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&a, &err), PRISM_OK);
    if (prism_scene_load(PRISM_SOURCE_DIR "/scenes/whitted.ray", &b, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    prism_image *x = render(a, W, H, 1, 2), *y = render(b, W, H, 1, 2);
    /* the same numbers in both: the images agree to the last bit */
    assert_memory_equal(x->pixels, y->pixels, sizeof(float) * 3 * W * H);
    prism_image_free(x);
    prism_image_free(y);
    prism_scene_free(a);
    prism_scene_free(b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_scene_shadows_are_darker_than_lit_floor),
        cmocka_unit_test(test_default_scene_mirror_sphere_shows_red_and_yellow),
        cmocka_unit_test(test_default_scene_background_is_sky_blue),
        cmocka_unit_test(test_one_and_two_threads_give_identical_pixels),
        cmocka_unit_test(test_whitted_ray_file_renders_like_the_built_in_scene),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_course_shapes.c - the course's extension scenes as images: the
 * quadric that equals a sphere renders as the sphere primitive does (PSNR
 * >= 45 dB), and the ten scenes of soft/, torus/ and quad/ render without
 * error, with finite pixels, and show their objects. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include <cmocka.h>

#include "scene/ray_parser.h"
#include "scene/scene.h"

static scene *parse_text(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "shapes.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

static prism_image *render(const scene *s, int w, int spp)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = (int)(w / s->camera.aspect + 0.5), opt.spp = spp, opt.n_threads = 2;
    opt.light_samples = 4;
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    return img;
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

/* quad_sphere.ray's light and material, a specular highlight included. */
static void test_quadric_sphere_matches_sphere_primitive(void **state)
{
    (void)state;
    const char *fmt = "SBT-raytracer 1.0\n"
                      "camera { position = (0,0,-4); viewdir = (0,0,1); aspectratio = 1; updir = (0,1,0); }\n"
                      "point_light { position = (-2, 2, -2); colour = (1, 0.3, 0.3); }\n"
                      "directional_light { direction = (0, 0, 1); colour = (0.2, 0.2, 0.2); }\n"
                      "material = { diffuse = (0.4,0.8,0.2); specular = (1,1,0); shininess = 64; }\n"
                      "translate(0.2,0.1,0, scale(0.8, %s))\n"
                      "translate(0,0,3, scale(4, square { material = { diffuse = (0.5,0.5,0.5); } }))\n";
    char a[1024], b[1024];
    snprintf(a, sizeof a, fmt, "quadric { points = ((1,1),(1,0),(0,0),(0,0),(0,-1)); }");
    snprintf(b, sizeof b, fmt, "sphere {}");
    scene *sq = parse_text(a), *ss = parse_text(b);
    prism_image *iq = render(sq, 128, 4), *is = render(ss, 128, 4);
    double p = psnr(iq, is);
    printf("# quadric sphere against the sphere primitive: %.1f dB\n", p);
    assert_true(p >= 45);
    /* and the test can fail: an ellipsoid 2x^2 + y^2 + z^2 = 1 is far off */
    char c[1024];
    snprintf(c, sizeof c, fmt, "quadric { points = ((2,1),(1,0),(0,0),(0,0),(0,-1)); }");
    scene *se = parse_text(c);
    prism_image *ie = render(se, 128, 4);
    printf("# ellipsoid quadric against the sphere primitive: %.1f dB\n", psnr(ie, is));
    assert_true(psnr(ie, is) < 40);
    prism_image_free(ie);
    scene_free(se);
    prism_image_free(iq);
    prism_image_free(is);
    scene_free(sq);
    scene_free(ss);
}

static void test_the_ten_extension_scenes_render(void **state)
{
    (void)state;
    const char *root = PRISM_SHARED_DIR "/scenes/sbt/scenes";
    struct stat st;
    if (stat(root, &st) != 0) {
        print_message("skipped: %s is absent\n", root);
        skip();
    }
    const char *names[10] = {"soft/soft1",          "soft/soft2",        "torus/torus1",     "torus/torus2",
                             "torus/torus_reflect", "torus/torii",       "quad/quad_sphere", "quad/quad_ellipsoid",
                             "quad/quad_paraboloid", "quad/quad_cone"};
    for (int i = 0; i < 10; i++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/%s.ray", root, names[i]);
        scene *s = NULL;
        prism_error err = {0};
        assert_int_equal(ray_parse_file(path, &s, &err), PRISM_OK);
        assert_int_equal(scene_prepare(s, &err), PRISM_OK);
        prism_image *img = render(s, 64, 1);
        size_t n = (size_t)img->width * img->height, lit = 0;
        for (size_t k = 0; k < n; k++) {
            const float *c = img->pixels + 3 * k;
            assert_true(isfinite(c[0]) && isfinite(c[1]) && isfinite(c[2]));
            lit += c[0] + c[1] + c[2] > 0.01f;
        }
        /* Every scene's objects cover some of the frame, none all of it
         * except the rooms of soft1 and torus_reflect. */
        printf("# %s: %zu of %zu pixels lit\n", names[i], lit, n);
        assert_true(lit > n / 100);
        prism_image_free(img);
        scene_free(s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_quadric_sphere_matches_sphere_primitive),
        cmocka_unit_test(test_the_ten_extension_scenes_render),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

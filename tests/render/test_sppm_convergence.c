/* test_sppm_convergence.c - progressive photon mapping converges: the RMSE
 * of a caustic image against a render 16 times longer falls with the number
 * of passes K as a power K^s. With alpha = 2/3 the variance and the squared
 * bias of SPPM both fall as K^(-2/3) (Knaus & Zwicker 2011), so s is about
 * -1/3; a fixed radius (plain photon mapping) would stop at its bias, s -> 0.
 * The slope is fitted over K = 1..16 against 256 other passes. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "render/sppm.h"

enum { W = 48, H = 36 };

static scene *caustic_scene(void)
{
    scene *s = scene_create();
    material g = material_default(), w = material_default();
    g.color[MAT_KT] = rgb_gray(1);
    g.scalar[MAT_INDEX] = 1.5;
    g.fresnel = FRESNEL_EXACT;
    w.color[MAT_KD] = rgb_gray(0.8);
    object o;
    memset(&o, 0, sizeof o);
    o.kind = OBJ_SPHERE;
    transform t = xf_translate(v3(0, 0, 1));
    o.xf = t;
    o.material = (uint32_t)scene_add_material(s, &g);
    scene_add_object(s, &o);
    o.kind = OBJ_SQUARE;
    transform k = xf_scale(v3(8, 8, 1));
    o.xf = k;
    o.material = (uint32_t)scene_add_material(s, &w);
    scene_add_object(s, &o);
    light l;
    memset(&l, 0, sizeof l);
    l.kind = LIGHT_POINT;
    l.color = rgb_gray(20);
    l.position = v3(0, 2, 4);
    l.atten_quad = 1;
    scene_add_light(s, &l);
    s->camera.position = v3(0, -4, 3.5);
    s->camera.look = v3_normalize(v3(0, 3, -3.5));
    s->camera.up = v3(0, 0, 1);
    s->camera.fov_deg = 45;
    s->camera.aspect = (double)W / H;
    prism_error err = {0};
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

/* The caustic image alone (no Whitted part), from passes first_pass on. */
static prism_image *render(const scene *s, int passes, uint32_t first_pass)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = W, opt.height = H;
    opt.caustics = 1, opt.photons = 20000, opt.passes = passes;
    opt.radius = 0.15;
    prism_image *img = prism_image_create(W, H);
    assert_non_null(img);
    prism_error err = {0};
    assert_int_equal(sppm_render(s, &opt, 0, 0, W, H, first_pass, img, NULL, &err), PRISM_OK);
    return img;
}

static double rmse(const prism_image *a, const prism_image *b)
{
    double sum = 0;
    for (size_t i = 0; i < (size_t)3 * W * H; i++) {
        double d = (double)a->pixels[i] - b->pixels[i];
        sum += d * d;
    }
    return sqrt(sum / (3.0 * W * H));
}

static void test_rmse_falls_at_sppm_rate(void **state)
{
    (void)state;
    scene *s = caustic_scene();
    prism_image *ref = render(s, 256, 1000); /* passes independent of the others' */
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int n = 0;
    for (int k = 1; k <= 16; k *= 2) {
        prism_image *img = render(s, k, 0);
        double e = rmse(img, ref);
        printf("%2d passes: RMSE %.5f\n", k, e);
        double x = log((double)k), y = log(e);
        sx += x, sy += y, sxx += x * x, sxy += x * y, n++;
        prism_image_free(img);
    }
    double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    printf("log-log slope of RMSE against passes: %.3f (SPPM: about -1/3)\n", slope);
    assert_true(slope < -0.2 && slope > -0.6);
    prism_image_free(ref);
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rmse_falls_at_sppm_rate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_spectral.c - spectral transport: a scene without dispersion looks the
 * same traced spectrally (mean Delta E76 < 1 against RGB). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "optics/spectrum.h"
#include "render/whitted.h"

static prism_image *render(const prism_scene *s, int spectral, int spp)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 80, opt.height = 60, opt.spp = spp, opt.spectral = spectral;
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    return img;
}

static void test_non_dispersive_scene_spectral_matches_rgb(void **state)
{
    (void)state;
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    prism_image *a = render(s, 0, 4), *b = render(s, 1, 4);
    double sum = 0, worst = 0;
    size_t n = (size_t)a->width * a->height;
    for (size_t i = 0; i < n; i++) {
        const float *p = a->pixels + 3 * i, *q = b->pixels + 3 * i;
        /* Delta E on display-range colours: clamp as the image writer does */
        rgb x = rgb_make(fmin(1, p[0]), fmin(1, p[1]), fmin(1, p[2]));
        rgb y = rgb_make(fmin(1, q[0]), fmin(1, q[1]), fmin(1, q[2]));
        double e = delta_e76(x, y);
        sum += e;
        worst = fmax(worst, e);
    }
    print_message("mean Delta E76 %.3f, max %.3f\n", sum / n, worst);
    assert_true(sum / n < 1.0);
    prism_image_free(a);
    prism_image_free(b);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_non_dispersive_scene_spectral_matches_rgb),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

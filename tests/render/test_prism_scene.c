/* test_prism_scene.c - scenes/prism.ray, Newton's experiment: the white slit
 * seen through a 60-degree SF11 prism is spread into a spectrum, and red is
 * deviated least. The deviation of each colour is read from the image: the
 * angle between the camera ray of the colour's centroid pixel and the
 * direction from the prism's exit face to the slit. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

#include <cmocka.h>

#include "optics/dispersion.h"
#include "render/camera.h"
#include "scene/scene.h"

enum { W = 120, H = 90 };

static double deviation_deg(const camera *c, double px, double py, vec3 exit_dir)
{
    ray r = camera_ray(c, (px + 0.5) / W, 1 - (py + 0.5) / H);
    return acos(v3_dot(r.dir, exit_dir)) * 180 / M_PI;
}

static void test_prism_spreads_slit_and_red_deviates_least(void **state)
{
    (void)state;
    prism_scene *s;
    prism_error err = {0};
    if (prism_scene_load(PRISM_SOURCE_DIR "/scenes/prism.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = W, opt.height = H, opt.spp = 9;
    prism_image *img;
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    /* centroids of clearly red and clearly blue pixels */
    double rx = 0, ry = 0, rw = 0, bx = 0, by = 0, bw = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            const float *p = img->pixels + 3 * ((size_t)y * W + x);
            if (p[0] > 0.05 && p[0] > 3 * p[1] && p[0] > 3 * p[2])
                rx += x * p[0], ry += y * p[0], rw += p[0];
            if (p[2] > 0.05 && p[2] > 2 * p[0] && p[2] > 2 * p[1])
                bx += x * p[2], by += y * p[2], bw += p[2];
        }
    assert_true(rw > 0 && bw > 0); /* both ends of the spectrum are there */
    camera c = camera_make(&s->camera, &opt);
    /* The slit is the last object; the rays leave the exit face near (0.5, 0.29, 0). */
    const affine *f = &s->objects[s->n_objects - 1].xf.fwd;
    vec3 slit = v3(f->m[0][3], f->m[1][3], f->m[2][3]);
    vec3 exit_dir = v3_normalize(v3_sub(slit, v3(0.5, 0.288675, 0)));
    double d_red = deviation_deg(&c, rx / rw, ry / rw, exit_dir);
    double d_blue = deviation_deg(&c, bx / bw, by / bw, exit_dir);
    /* Snell at minimum deviation, D = 2 asin(n sin 30) - 60, for the
     * catalogue SF11 at 640 nm and 460 nm: the spread the image must show. */
    dispersion sf11;
    assert_true(dispersion_from_glass("SF11", &sf11));
    double D_red = 2 * asin(dispersion_index(&sf11, 640) * 0.5) * 180 / M_PI - 60;
    double D_blue = 2 * asin(dispersion_index(&sf11, 460) * 0.5) * 180 / M_PI - 60;
    print_message("deviation red %.2f deg, blue %.2f deg (Snell: %.2f, %.2f)\n", d_red, d_blue, D_red, D_blue);
    assert_true(d_red < d_blue);
    /* The colour classes are broad bands whose centroids sit inside the
     * spectrum, and the camera rays cross the prism near, not at, minimum
     * deviation: only the spread's size is checked, within 0.3x..2x of
     * Snell's (no dispersion would give 0, a wrong sign fails above). */
    double spread = d_blue - d_red, want = D_blue - D_red;
    assert_true(spread > 0.3 * want && spread < 2 * want);
    prism_image_free(img);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_prism_spreads_slit_and_red_deviates_least),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

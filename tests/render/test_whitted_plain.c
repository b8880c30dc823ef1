/* test_whitted_plain.c - the integrator's specialised paths give the general
 * path's answers bit for bit (whitted.c): a plain path (RGB, no recorder, no
 * caustics, no rain) is the same code compiled without those tests, and
 * `background_only` takes the background colour without environment.c.
 * Every pixel sample of a grid, on the Whitted scene, the repository's
 * scenes, course scenes with textures, cube maps and meshes, and the
 * built-in scene, with the recorder attached (the general path) and without,
 * and with background_only forced off. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "render/camera.h"
#include "render/environment.h"
#include "render/pixel_sample.h"
#include "render/ray_tree.h"

static bool same_bits(rgb a, rgb b) { return memcmp(&a, &b, sizeof a) == 0; }

/* Every sample of a cols x rows grid of pixels: the plain answer, the
 * recorder's and the one without background_only agree bit for bit.
 * Returns how many samples were compared. */
static int compare_paths(const prism_scene *s, int width, int height, int spp, int depth, bool compat)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = width, opt.height = height, opt.spp = spp, opt.max_depth = depth, opt.compat = compat;
    camera cam = camera_make(&s->camera, &opt);
    whitted plain = render_integrator(s, &opt);
    whitted env_general = plain;
    env_general.background_only = false;
    int strata = pixel_strata(&opt), n = 0;
    for (int py = 0; py < height; py += 3)
        for (int px = 0; px < width; px += 3)
            for (int k = 0; k < strata * strata; k++) {
                rgb a = pixel_sample_radiance(&plain, &cam, &opt, strata, px, py, k);
                rgb b = pixel_sample_radiance(&env_general, &cam, &opt, strata, px, py, k);
                ray_tree *t = ray_tree_create(s);
                assert_non_null(t);
                whitted recorded = plain;
                recorded.tree = t;
                rgb c = pixel_sample_radiance(&recorded, &cam, &opt, strata, px, py, k);
                prism_ray_tree_free(t);
                if (!same_bits(a, b) || !same_bits(a, c))
                    fail_msg("pixel (%d, %d) sample %d: plain (%.17g %.17g %.17g), general environment (%.17g %.17g "
                             "%.17g), recorded (%.17g %.17g %.17g)",
                             px, py, k, a.r, a.g, a.b, b.r, b.g, b.b, c.r, c.g, c.b);
                n++;
            }
    return n;
}

static int compare_file(const char *path, int width, int height, int spp, int depth, bool compat)
{
    if (access(path, R_OK) != 0) {
        print_message("skipped (not found): %s\n", path);
        return 0;
    }
    prism_scene *s;
    prism_error err = {0};
    if (prism_scene_load(path, &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    int n = compare_paths(s, width, height, spp, depth, compat);
    prism_scene_free(s);
    return n;
}

static void test_whitted_scene_plain_equals_general(void **state)
{
    (void)state;
    int n = compare_file(PRISM_SHARED_DIR "/bench/povray/whitted.ray", 64, 48, 9, 5, false);
    n += compare_file(PRISM_SOURCE_DIR "/scenes/whitted.ray", 64, 48, 4, 5, false);
    assert_true(n > 0);
}

static void test_repository_scenes_plain_equals_general(void **state)
{
    (void)state;
    /* prism.ray and rainbow.ray are dispersive and rainy: their paths leave
     * the plain path (wavelength bundles, rain) where they must. */
    const char *names[] = {"caustic", "droplets", "newton", "prism", "rainbow", "soft_shapes"};
    int n = 0;
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[512];
        snprintf(path, sizeof path, PRISM_SOURCE_DIR "/scenes/%s.ray", names[i]);
        n += compare_file(path, 48, 36, 1, 5, false);
    }
    assert_true(n > 0);
}

static void test_course_scenes_plain_equals_general(void **state)
{
    (void)state;
    /* textures (box, texture_map), a cube map (scene_blank with the autumn
     * faces is the CLI's; here the scene's own), glass and mirrors, a mesh,
     * a glass mesh with no diffuse term (the plain path skips shadow rays
     * whose term is 0: whitted_shading.h, lights_nothing), matte meshes
     * (the plain path's matte short cut in whitted.c's scatter_at) */
    const char *names[] = {"box.ray",        "texture_box.ray", "simple/texture_map.ray", "trans.ray",
                           "reflection.ray", "sphere_box.ray",  "easy2.ray",              "polymesh/dragon1.ray",
                           "polymesh/dragon5.ray", "polymesh/trimesh1.ray"};
    int n = 0;
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[512];
        snprintf(path, sizeof path, PRISM_SHARED_DIR "/scenes/sbt/scenes/%s", names[i]);
        n += compare_file(path, 40, 40, 1, 5, true);
        n += compare_file(path, 24, 24, 4, 3, false);
    }
    if (n == 0)
        skip();
}

static void test_default_scene_plain_equals_general(void **state)
{
    (void)state;
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    assert_true(compare_paths(s, 64, 48, 4, 5, false) > 0);
    prism_scene_free(s);
}

/* environment_is_background: only without a cube map and visible suns. */
static void test_environment_is_background_only_without_cubemap_or_sun(void **state)
{
    (void)state;
    scene *s = scene_create();
    s->background = rgb_make(0.25, -0.0, 0.5);
    assert_true(environment_is_background(s));
    rgb e = environment_radiance(s, v3(0.3, -0.2, 0.9));
    assert_true(e.r == 0.25 && e.b == 0.5);
    light sun = {0};
    sun.kind = LIGHT_DIRECTIONAL;
    sun.direction = v3(0, -1, 0);
    sun.color = rgb_gray(1);
    assert_int_equal(scene_add_light(s, &sun), 0);
    assert_true(environment_is_background(s)); /* an invisible sun */
    s->lights[0].angular_radius = 0.01;
    assert_false(environment_is_background(s));
    s->lights[0].angular_radius = 0;
    s->has_cubemap = true;
    assert_false(environment_is_background(s));
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_whitted_scene_plain_equals_general),
        cmocka_unit_test(test_repository_scenes_plain_equals_general),
        cmocka_unit_test(test_course_scenes_plain_equals_general),
        cmocka_unit_test(test_default_scene_plain_equals_general),
        cmocka_unit_test(test_environment_is_background_only_without_cubemap_or_sun),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

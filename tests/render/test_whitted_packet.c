/* test_whitted_packet.c - the recursion over a packet of eye hits
 * (whitted_radiance_packet: the mirror and refracted rays traced generation
 * by generation as packets, their shadow rays ahead as packets) gives the
 * single recursion's answers bit for bit (whitted_radiance_hit per lane):
 * lane by lane on random and camera packets of every size, with and without
 * the shadow rays ahead, on the Whitted scene, a deep scene of physical
 * glass (every hit splits), Prism's own scenes and course scenes
 * with meshes; and whole renders with the packet recursion on and off, on 1
 * and 2 threads, the same bytes. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "render/camera.h"
#include "render/pixel_sample.h"
#include "render/whitted.h"

#define SHARED PRISM_SHARED_DIR

static uint64_t rng = 0x2545f4914f6cdd1dull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static bool same_bits(rgb a, rgb b) { return memcmp(&a, &b, sizeof a) == 0; }

/* A physical glass sphere in a box of mirrors with glass slabs: every hit
 * sends a mirror and a refracted ray (inside too): full waves of both kinds. */
static const char deep_scene[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0, 0, 6); viewdir = (0, 0, -1); updir = (0, 1, 0); fov = 60; }\n"
    "background { color = (0.2, 0.3, 0.5); }\n"
    "ambient_light { color = (0.2, 0.2, 0.2); }\n"
    "point_light { position = (1, 3, 4); color = (1, 1, 1); }\n"
    "directional_light { direction = (0.3, -1, -0.2); color = (0.4, 0.4, 0.3); }\n"
    "sphere { material = { diffuse = (0.05, 0.05, 0.05); specular = (0.5, 0.5, 0.5); shininess = 40;"
    " transmissive = (0.9, 0.95, 0.9); index = 1.5; fresnel = exact; } }\n"
    "translate(1.6, 0.2, -1, scale(0.8, sphere { material = { diffuse = (0.1, 0.1, 0.1);"
    " reflective = (0.8, 0.8, 0.8); transmissive = (0.2, 0.2, 0.2); index = 1.3; fresnel = schlick; } }))\n"
    "translate(-1.7, -0.3, -0.5, scale(1.2, 0.6, 0.3, box { material = { diffuse = (0.1, 0.3, 0.1);"
    " transmissive = (0.7, 0.7, 0.7); index = 1.4; reflective = (0.2, 0.2, 0.2); } }))\n"
    "translate(0, -1.5, 0, rotate(1, 0, 0, -1.5707963267948966, scale(12, square {"
    " material = { diffuse = (0.6, 0.6, 0.6); reflective = (0.5, 0.5, 0.5); } })))\n"
    "translate(0, 0, -4, scale(12, square { material = { diffuse = (0.2, 0.2, 0.2); reflective = (0.7, 0.7, 0.7); } }))\n";

static prism_scene *load(const char *path)
{
    if (access(path, R_OK) != 0) {
        print_message("skipped (not found): %s\n", path);
        return NULL;
    }
    prism_scene *s;
    prism_error err = {0};
    if (prism_scene_load(path, &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    return s;
}

static prism_scene *load_text(const char *text)
{
    char path[] = "/tmp/prism_whitted_packet_XXXXXX.ray";
    int fd = mkstemps(path, 4);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    prism_scene *s = load(path);
    unlink(path);
    assert_non_null(s);
    return s;
}

/* The first point or directional light (render.c's choice), -1: none. */
static int first_light(const prism_scene *s)
{
    for (size_t i = 0; i < s->n_lights; i++)
        if (s->lights[i].kind == LIGHT_POINT || s->lights[i].kind == LIGHT_DIRECTIONAL)
            return (int)i;
    return -1;
}

/* n packets of `lanes` rays (1..8): camera rays of neighbouring pixels, or
 * random rays from around the camera; the packet answer per lane against
 * whitted_radiance_hit with the same hits and shadows ahead. Returns how
 * many lanes were compared (0 where packets do not serve the scene). */
static int compare_packets(const prism_scene *s, int n_packets, int depth, double min_weight, bool compat)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 64, opt.height = 48, opt.spp = 4, opt.max_depth = depth, opt.min_weight = min_weight;
    opt.compat = compat;
    packet_scene pk;
    packet_scene_make(s, &pk);
    whitted base = render_integrator(s, &opt);
    if (!pk.flat || !whitted_packet_serves(&base))
        return 0;
    camera cam = camera_make(&s->camera, &opt);
    int compared = 0;
    for (int p = 0; p < n_packets; p++) {
        int lanes = 1 + p % SCENE_PACKET_SIZE;
        unsigned active = (1u << lanes) - 1;
        ray r[SCENE_PACKET_SIZE];
        whitted w[SCENE_PACKET_SIZE];
        int x0 = (int)(uniform() * (opt.width - lanes)), y = (int)(uniform() * opt.height), k = p % 4;
        if (p % 3 != 2) {
            pixel_sample_setup_row(&base, &cam, &opt, 2, x0, lanes, y, k, r, w);
        } else {
            vec3 o = s->camera.position;
            for (int i = 0; i < lanes; i++) {
                vec3 d = v3(uniform() * 2 - 1, uniform() * 2 - 1, uniform() * 2 - 1);
                r[i] = ray_make(v3_add(o, v3(uniform() * 0.2, uniform() * 0.2, 0)), v3_normalize(d));
                w[i] = base;
            }
        }
        surface_interaction si[SCENE_PACKET_SIZE];
        unsigned found = scene_trace_packet(&pk, s, r, active, RAY_CAMERA, base.course_ties, si);
        shadow_ahead ahead[SCENE_PACKET_SIZE];
        for (int i = 0; i < SCENE_PACKET_SIZE; i++)
            ahead[i].si = NULL;
        int light = p % 2 ? first_light(s) : -1;
        if (light >= 0)
            whitted_shadows_ahead(s, &pk, light, r, si, found, ahead);
        for (int i = 0; i < lanes; i++)
            w[i].shadows_ahead = &ahead[i];
        rgb got[SCENE_PACKET_SIZE];
        whitted_radiance_packet(w, &pk, r, si, found, active, got);
        for (int i = 0; i < lanes; i++) {
            rgb want = whitted_radiance_hit(&w[i], &r[i], found >> i & 1 ? &si[i] : NULL);
            if (!same_bits(got[i], want))
                fail_msg("packet %d lane %d of %d (light %d): packet (%.17g %.17g %.17g), single (%.17g %.17g %.17g)",
                         p, i, lanes, light, got[i].r, got[i].g, got[i].b, want.r, want.g, want.b);
            compared++;
        }
    }
    return compared;
}

/* Whole renders: the packet recursion off, on, and on with 2 threads. */
static void check_render_same_bytes(const prism_scene *s, int w, int h, int spp, int depth, bool compat,
                                    const char *name)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = spp, opt.max_depth = depth, opt.compat = compat;
    prism_image *img[3];
    prism_error err = {0};
    int modes[3][2] = {{0, 1}, {1, 1}, {1, 2}};
    for (int m = 0; m < 3; m++) {
        whitted_packet_recursion(modes[m][0]);
        opt.n_threads = modes[m][1];
        assert_int_equal(prism_render(s, &opt, &img[m], &err), PRISM_OK);
    }
    whitted_packet_recursion(1);
    size_t bytes = 3 * sizeof(float) * (size_t)w * h;
    for (int m = 1; m < 3; m++)
        if (memcmp(img[0]->pixels, img[m]->pixels, bytes))
            fail_msg("%s: the packet recursion (mode %d) changes the image", name, m);
    for (int m = 0; m < 3; m++)
        prism_image_free(img[m]);
}

static void test_whitted_scene(void **state)
{
    (void)state;
    prism_scene *s = load(SHARED "/bench/povray/whitted.ray");
    if (!s)
        skip();
    assert_true(compare_packets(s, 600, 5, 1.0 / 256, false) > 0);
    assert_true(compare_packets(s, 200, 12, 1e-6, false) > 0);
    check_render_same_bytes(s, 83, 61, 4, 5, false, "whitted.ray");
    check_render_same_bytes(s, 40, 30, 1, 0, false, "whitted.ray depth 0");
    prism_scene_free(s);
}

/* Full waves of both kinds down to the depth limit, tiny weight cut-offs. */
static void test_deep_glass(void **state)
{
    (void)state;
    prism_scene *s = load_text(deep_scene);
    assert_true(compare_packets(s, 400, 8, 1e-7, false) > 0);
    assert_true(compare_packets(s, 200, 3, 1.0 / 256, false) > 0);
    check_render_same_bytes(s, 45, 33, 4, 9, false, "deep glass");
    prism_scene_free(s);
}

static void test_repository_scenes(void **state)
{
    (void)state;
    /* prism.ray and newton.ray are dispersive (the bundles stay on the
     * recursion), rainbow.ray and droplets.ray rainy (not served) */
    const char *names[] = {"whitted", "caustic", "droplets", "newton", "prism", "rainbow", "soft_shapes"};
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[512];
        snprintf(path, sizeof path, PRISM_SOURCE_DIR "/scenes/%s.ray", names[i]);
        prism_scene *s = load(path);
        assert_non_null(s); /* the repository's own scenes are always there */
        compare_packets(s, 120, 5, 1.0 / 256, false);
        check_render_same_bytes(s, 48, 36, 1, 5, false, names[i]);
        prism_scene_free(s);
    }
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    assert_true(compare_packets(s, 200, 5, 1.0 / 256, false) > 0);
    check_render_same_bytes(s, 64, 48, 4, 5, false, "default scene");
    prism_scene_free(s);
}

/* The course's rules (back faces, no kr from inside, TIR staying in a mesh,
 * shadow filters), textures, meshes with and without --compat. */
static void test_course_scenes(void **state)
{
    (void)state;
    const char *names[] = {"trans.ray", "reflection.ray", "spheres.ray", "sphere_box.ray", "easy2.ray",
                           "hitchcock.ray", "texture_box.ray", "simple/box_cyl_transp_shadow.ray",
                           "polymesh/dragon5.ray", "polymesh/trimesh3.ray", "polymesh/easy4.ray"};
    int n = 0;
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[512];
        snprintf(path, sizeof path, SHARED "/scenes/sbt/scenes/%s", names[i]);
        prism_scene *s = load(path);
        if (!s)
            continue;
        n += compare_packets(s, 80, 5, 1.0 / 256, true);
        n += compare_packets(s, 80, 5, 1.0 / 256, false);
        check_render_same_bytes(s, 48, 40, 1, 5, true, names[i]);
        check_render_same_bytes(s, 30, 22, 4, 3, false, names[i]);
        prism_scene_free(s);
    }
    if (n == 0)
        skip();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_whitted_scene),
        cmocka_unit_test(test_deep_glass),
        cmocka_unit_test(test_repository_scenes),
        cmocka_unit_test(test_course_scenes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

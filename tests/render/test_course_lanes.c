/* test_course_lanes.c - the course model's local shading of eye hits in
 * lanes (course_lanes.h, through whitted_radiance_hits) gives the single
 * recursion's answers bit for bit (whitted_radiance_hit per lane): packets
 * of 1 to 8 camera and random rays with random hit masks, on a scene made
 * to reach every decision (smooth meshes whose normals turn against their
 * faces, a flat-shaded mesh, analytic shapes, point lights with and
 * without attenuation, a directional light, specular and emissive
 * materials beside ones the lanes leave to the scalar path), and on course
 * scenes with meshes, the shadow rays one by one and as packets; and whole
 * renders with the lanes on and off, the same bytes. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "render/camera.h"
#include "render/course_lanes.h"
#include "render/pixel_sample.h"
#include "render/whitted.h"

/* splitmix64: the next of a fixed sequence of numbers in [0, 1) */
static uint64_t sequence = 1;
static double uniform(void)
{
    uint64_t z = (sequence += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1p-53;
}

/* Every side and light the lanes decide: a smooth mesh whose vertex
 * normals lean far from its faces (some turned against them, so seen past
 * the shading terminator), a flat-shaded mesh, a sphere, a box and a
 * square; three point lights (all three attenuation terms, the course's
 * default, none) and a directional one; a shiny mesh whose emission and
 * ambient term are -0 in red, an emissive and a matte material, and
 * mirrors and glass the lanes do not serve; a background for the misses. */
static const char lanes_scene[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0, 0.5, 6); viewdir = (0, -0.08, -1); updir = (0, 1, 0); fov = 60; }\n"
    "background { color = (0.1, 0.2, 0.35); }\n"
    "ambient_light { color = (0.2, 0.25, 0.3); }\n"
    "point_light { position = (2, 3, 4); color = (1, 0.9, 0.8); constant_attenuation_coeff = 0.25;"
    " linear_attenuation_coeff = 0.3; quadratic_attenuation_coeff = 0.15; }\n"
    "point_light { position = (0.5, 4, 1); color = (0.3, 0.3, 0.3); }\n"
    "point_light { position = (-3, 1, 2); color = (0.5, 0.5, 0.6); constant_attenuation_coeff = 1;"
    " linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n"
    "directional_light { direction = (0.3, -1, -0.4); color = (0.4, 0.4, 0.3); }\n"
    "polymesh { material = { diffuse = (0.6, 0.4, 0.3); emissive = (-0, 0, 0); ambient = (-0, 0.5, 0.5);"
    " specular = (0.5, 0.5, 0.5); shininess = 30; }\n"
    "  points = ((-2, -1, 0), (0, -1.2, -1), (-1, 1, -0.5), (-2.5, 0.8, 0.5), (0.3, 0.6, 0.2));\n"
    "  faces = ((0, 1, 2), (0, 2, 3), (1, 4, 2));\n"
    "  normals = ((0.9, 0.1, -0.3), (-0.2, 0.3, 1), (0.1, -0.9, -0.2), (0, 0, 1), (-0.8, 0.5, -0.6)); }\n"
    "polymesh { material = { diffuse = (0.2, 0.7, 0.3); emissive = (0.05, 0, 0.1); }\n"
    "  points = ((0.5, -1.5, -1), (2.5, -1.2, -0.5), (1.5, 1, -2), (2.8, 1.2, 0.5));\n"
    "  faces = ((0, 1, 2), (1, 3, 2)); }\n"
    "translate(0, 1.6, -1, scale(0.6, sphere { material = { diffuse = (0.7, 0.7, 0.2); specular = (0.9, 0.9, 0.9);"
    " shininess = 64; } }))\n"
    "translate(-1.2, -0.2, 1, rotate(1, 1, 0, 0.6, box { material = { diffuse = (0.3, 0.3, 0.8); } }))\n"
    "translate(1.4, 0.2, 1.2, scale(0.5, sphere { material = { diffuse = (0.1, 0.1, 0.1);"
    " reflective = (0.8, 0.8, 0.8); } }))\n"
    "translate(-0.2, -0.6, 2, scale(0.5, sphere { material = { diffuse = (0.1, 0.1, 0.1);"
    " transmissive = (0.8, 0.8, 0.8); index = 1.5; } }))\n"
    "translate(0, -2, 0, rotate(1, 0, 0, -1.5707963267948966, scale(12, square {"
    " material = { diffuse = (0.5, 0.5, 0.5); } })))\n";

/* The scene of file path (NULL where it is not there) or, for path NULL, of text. */
static prism_scene *scene_of(const char *path, const char *text)
{
    if (path && access(path, R_OK) != 0) {
        print_message("skipped (not found): %s\n", path);
        return NULL;
    }
    prism_scene *s;
    prism_error err = {0};
    prism_status st = path ? prism_scene_load(path, &s, &err)
                           : prism_scene_load_ray_text(text, strlen(text), "lanes_scene", NULL, &s, &err);
    if (st != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    return s;
}

/* How many hits the lanes served in compare_packets, and of them how many
 * were smooth mesh hits seen past the terminator (unlit). */
static int served, served_unlit;

/* n packets of 1..8 rays (camera rays of neighbouring pixels, or random
 * rays from around the camera), each lane's hit by scene_trace and kept or
 * dropped at random; whitted_radiance_hits against whitted_radiance_hit. */
static int compare_packets(const prism_scene *s, int n_packets, int depth, bool compat)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 64, opt.height = 48, opt.spp = 4, opt.max_depth = depth, opt.compat = compat;
    whitted base = render_integrator(s, &opt);
    camera cam = camera_make(&s->camera, &opt);
    bool serve = course_lanes_serve(&base);
    packet_scene pk;
    packet_scene_make(s, &pk);
    int compared = 0;
    for (int p = 0; p < n_packets; p++) {
        int lanes = 1 + p % SCENE_PACKET_SIZE;
        ray r[SCENE_PACKET_SIZE];
        whitted w[SCENE_PACKET_SIZE];
        int x0 = (int)(uniform() * (opt.width - lanes)), y = (int)(uniform() * opt.height);
        pixel_sample_setup_row(&base, &cam, &opt, 2, x0, lanes, y, p % 4, r, w);
        for (int i = 0; p % 3 == 2 && i < lanes; i++) /* rays from around the camera in random directions */
            r[i] = ray_make(v3_add(s->camera.position, v3(0.2 * uniform(), 0.2 * uniform(), 0)),
                            v3_normalize(v3(2 * uniform() - 1, 2 * uniform() - 1, -uniform())));
        surface_interaction si[SCENE_PACKET_SIZE];
        unsigned found = 0;
        for (int i = 0; i < lanes; i++) {
            w[i].shadows_ahead = NULL;
            if (scene_trace(s, &r[i], RAY_CAMERA, base.course_ties, &si[i], NULL) && uniform() < 0.9)
                found |= 1u << i;
        }
        rgb got[SCENE_PACKET_SIZE];
        /* every other packet: the shadow rays as packets (render.c's packet scene) */
        whitted_radiance_hits(w, p % 2 && pk.flat ? &pk : NULL, r, si, found, lanes, got);
        for (int i = 0; i < lanes; i++) {
            bool hit = found >> i & 1;
            rgb want = whitted_radiance_hit(&w[i], &r[i], hit ? &si[i] : NULL);
            if (memcmp(&got[i], &want, sizeof want))
                fail_msg("packet %d lane %d of %d: lanes (%.17g %.17g %.17g), single (%.17g %.17g %.17g)", p, i,
                         lanes, got[i].r, got[i].g, got[i].b, want.r, want.g, want.b);
            if (serve && hit && course_lanes_serve_hit(&w[i], &si[i])) {
                served++;
                surface_side side;
                course_side(s, &si[i], r[i].dir, &side);
                served_unlit += !side.lit;
            }
            compared++;
        }
    }
    return compared;
}

/* s rendered at compat settings, depth 5, on `threads` threads with the lanes on or off. */
static prism_image *render_with(const prism_scene *s, int size, int spp, int threads, bool lanes)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = opt.height = size, opt.spp = spp, opt.max_depth = 5, opt.compat = true, opt.n_threads = threads;
    prism_image *img;
    prism_error err = {0};
    course_lanes_on(lanes);
    prism_status st = prism_render(s, &opt, &img, &err);
    course_lanes_on(1);
    assert_int_equal(st, PRISM_OK);
    return img;
}

/* Whole renders with the lanes on, on 1 and 2 threads: the bytes of the render without them. */
static void check_render_same_bytes(const prism_scene *s, int size, int spp, const char *name)
{
    prism_image *scalar = render_with(s, size, spp, 1, false);
    for (int threads = 1; threads <= 2; threads++) {
        prism_image *lanes = render_with(s, size, spp, threads, true);
        if (memcmp(scalar->pixels, lanes->pixels, 3 * sizeof(float) * (size_t)size * size))
            fail_msg("%s: the course lanes change the image (%d threads)", name, threads);
        prism_image_free(lanes);
    }
    prism_image_free(scalar);
}

static void test_made_scene(void **state)
{
    (void)state;
    prism_scene *s = scene_of(NULL, lanes_scene);
    served = served_unlit = 0;
    assert_true(compare_packets(s, 3000, 5, true) > 0);
    assert_true(compare_packets(s, 600, 0, false) > 0); /* no children: no +0 from the matte short cut */
    print_message("made scene: %d hits served by the lanes, %d of them unlit\n", served, served_unlit);
    if (course_lanes_serve(&(whitted){.s = s})) {
        assert_true(served > 1000);
        assert_true(served_unlit > 0);
    }
    check_render_same_bytes(s, 80, 4, "made scene");
    prism_scene_free(s);
}

/* The made scene under a visible sun (a directional light with a disk,
 * near the middle of the view): the misses see the environment, not the
 * background alone, so each miss's escape is its own. */
static void test_made_scene_under_a_sun(void **state)
{
    (void)state;
    static const char sun[] =
        "directional_light { direction = (0.05, 0.1, 1); color = (0.5, 0.4, 0.3); angular_radius = 25; }\n";
    char text[sizeof lanes_scene + sizeof sun];
    snprintf(text, sizeof text, "%s%s", lanes_scene, sun);
    prism_scene *s = scene_of(NULL, text);
    assert_true(compare_packets(s, 1200, 5, true) > 0);
    prism_scene_free(s);
}

static void test_course_mesh_scenes(void **state)
{
    (void)state;
    const char *names[] = {"polymesh/trimesh1.ray", "polymesh/dragon1.ray", "polymesh/trimesh2.ray",
                           "polymesh/z-polytest.ray", "polymesh/trimesh3.ray"};
    int n = 0;
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[512];
        snprintf(path, sizeof path, PRISM_SHARED_DIR "/scenes/sbt/scenes/%s", names[i]);
        prism_scene *s = scene_of(path, NULL);
        if (!s)
            continue;
        n += compare_packets(s, 400, 5, true);
        if (i < 2)
            check_render_same_bytes(s, 64, 1, names[i]);
        prism_scene_free(s);
    }
    if (n == 0)
        skip();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_made_scene),
        cmocka_unit_test(test_made_scene_under_a_sun),
        cmocka_unit_test(test_course_mesh_scenes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

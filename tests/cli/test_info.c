/* test_info.c - `prism info SCENE` (issue 22, item 5): objects by kind,
 * triangles, lights by kind, materials, bounds, camera, image size, and the
 * render's cost measured on its own paths. The cost is checked against
 * scenes whose ray counts are known exactly: a wall filling the view lit by
 * two lights takes one eye ray and two shadow rays per sample, a mirror wall
 * one reflected ray more, a camera looking at nothing only the eye rays.
 * --json, standard input, meshes (their BVH report) and errors too. */
#include <cjson/cJSON.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include <cmocka.h>

#include "cli/proc_util.h"

static char dir[256];
static char out_text[1 << 16], err_text[1 << 16];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "info");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

#define run(...) pu_prism_in(dir, out_text, err_text, sizeof err_text, __VA_ARGS__)

static void write_text(const char *name, const char *text)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *fp = fopen(p, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
}

static double json_number(const cJSON *j, const char *a, const char *b)
{
    const cJSON *o = cJSON_GetObjectItemCaseSensitive(j, a);
    if (b)
        o = cJSON_GetObjectItemCaseSensitive(o, b);
    assert_true(cJSON_IsNumber(o));
    return o->valuedouble;
}

static void test_course_scene_is_described(void **state)
{
    (void)state;
    assert_int_equal(run("info %s/scenes/whitted.ray", PRISM_SOURCE_DIR), 0);
    assert_string_equal(err_text, "");
    assert_non_null(strstr(out_text, "objects:      3 (2 sphere, 1 square)"));
    assert_non_null(strstr(out_text, "triangles:    0"));
    assert_non_null(strstr(out_text, "lights:       1 (1 point), ambient light"));
    assert_non_null(strstr(out_text, "materials:    3"));
    assert_non_null(strstr(out_text, "bounds:       (-8, "));
    assert_non_null(strstr(out_text, "camera:       eye (0, 1.6, 6.5)"));
    assert_non_null(strstr(out_text, "fov 40 deg"));
    assert_non_null(strstr(out_text, "image:        512 x 384, 1 sample per pixel, depth 5"));
    assert_non_null(strstr(out_text, "render cost:"));
    /* The render's own size rule: the height from the width and the scene's 4:3. */
    assert_int_equal(run("info %s/scenes/whitted.ray -w 100 -s 4 -d 2", PRISM_SOURCE_DIR), 0);
    assert_non_null(strstr(out_text, "image:        100 x 75, 4 samples per pixel, depth 2"));
}

/* A unit square scaled to a wall far wider than the view, facing the camera. */
static const char wall[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); fov = 40; }\n"
    "point_light { position = (1,1,4); color = (0.5,0.5,0.5); }\n"
    "point_light { position = (-1,1,4); color = (0.5,0.5,0.5); }\n"
    "scale(100, square { material = { diffuse = (0.8,0.8,0.8); %s } })\n";

static cJSON *info_json(const char *args)
{
    int st = run("info %s --json", args);
    if (st != 0)
        print_error("prism info %s --json: status %d: %s", args, st, err_text);
    assert_int_equal(st, 0);
    cJSON *j = cJSON_Parse(out_text);
    assert_non_null(j);
    return j;
}

static void test_cost_is_exact_where_it_is_known(void **state)
{
    (void)state;
    char text[1024];
    snprintf(text, sizeof text, wall, "");
    write_text("wall.ray", text);
    snprintf(text, sizeof text, wall, "reflective = (0.5,0.5,0.5);");
    write_text("mirror.ray", text);
    write_text("empty.ray", "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                            "point_light { position = (1,1,4); color = (1,1,1); }\n");

    /* 128 x 96 x 4 samples: every one meets the wall, each shadow ray a light. */
    cJSON *j = info_json("wall.ray -w 128 -H 96 -s 4");
    double samples = 128.0 * 96 * 4;
    assert_true(json_number(j, "cost", "samples") == samples);
    assert_true(json_number(j, "cost", "eye") == samples);
    assert_true(json_number(j, "cost", "shadow") == 2 * samples);
    assert_true(json_number(j, "cost", "reflected") == 0);
    assert_true(json_number(j, "cost", "refracted") == 0);
    assert_true(json_number(j, "cost", "rays") == 3 * samples);
    assert_true(json_number(j, "objects", "total") == 1);
    assert_true(json_number(j, "objects", "square") == 1);
    assert_true(json_number(j, "lights", "point") == 2);
    assert_true(json_number(j, "image", "width") == 128);
    assert_true(json_number(j, "image", "spp") == 4);
    cJSON_Delete(j);

    /* A mirror wall: one reflected ray per sample more, leaving the scene (no shadow rays of its own). */
    j = info_json("mirror.ray -w 128 -H 96 -s 4");
    assert_true(json_number(j, "cost", "eye") == samples);
    assert_true(json_number(j, "cost", "shadow") == 2 * samples);
    assert_true(json_number(j, "cost", "reflected") == samples);
    assert_true(json_number(j, "cost", "rays") == 4 * samples);
    cJSON_Delete(j);

    /* Nothing to hit: the eye rays alone. */
    j = info_json("empty.ray -w 64 -H 64");
    assert_true(json_number(j, "cost", "eye") == 64 * 64);
    assert_true(json_number(j, "cost", "shadow") == 0);
    assert_true(json_number(j, "objects", "total") == 0);
    assert_true(json_number(j, "bounds", "unbounded") == 0);
    assert_null(cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "bounds"), "min"));
    cJSON_Delete(j);

    /* The same from standard input. */
    assert_int_equal(run("info - < wall.ray"), 0);
    assert_non_null(strstr(out_text, "scene:        <stdin>"));
    assert_non_null(strstr(out_text, "lights:       2 (2 point)"));
}

static void test_meshes_and_errors(void **state)
{
    (void)state;
    write_text("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n");
    assert_int_equal(run("info tri.obj"), 0);
    assert_non_null(strstr(out_text, "triangles:       2"));
    assert_non_null(strstr(out_text, "vertices:        4"));
    assert_non_null(strstr(out_text, "bvh nodes:"));
    /* A mesh named by a scene is counted in the scene's triangles. */
    write_text("mesh.ray", "SBT-raytracer 1.0\ncamera { position = (0.5,0.5,3); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                           "directional_light { direction = (0,0,-1); color = (1,1,1); }\n"
                           "trimesh { file = \"tri.obj\"; }\nsphere { }\n");
    assert_int_equal(run("info mesh.ray"), 0);
    assert_non_null(strstr(out_text, "objects:      2 (1 sphere, 1 mesh)"));
    assert_non_null(strstr(out_text, "triangles:    2"));
    assert_non_null(strstr(out_text, "primitives:   3"));
    assert_non_null(strstr(out_text, "lights:       1 (1 directional)"));
    /* Errors: one line, status 2. */
    assert_int_equal(run("info tri.obj --json"), 2);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_int_equal(run("info missing.ray"), 2);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_non_null(strstr(err_text, "prism: missing.ray"));
    assert_int_equal(run("info"), 2);
    assert_int_equal(run("info wall.ray extra.ray"), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_course_scene_is_described),
        cmocka_unit_test(test_cost_is_exact_where_it_is_known),
        cmocka_unit_test(test_meshes_and_errors),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

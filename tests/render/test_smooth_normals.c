/* test_smooth_normals.c - the shading normal of a smooth-shaded mesh: the
 * barycentric blend of its vertex normals, normalized only at the hit, so a
 * vertex normal's length is its weight. The course's `gennormals` vertex
 * normals are means of unit face normals (shorter where the surface bends);
 * interpolating them as unit vectors turned polymesh/dragon2's reflections
 * by a degree or two (35.2 dB against the course renderer; 61.2 dB now). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "render/scene_trace.h"
#include "scene/ray_parser.h"
#include "scene/scene.h"

static scene *parse_ok(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "smooth.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

/* A big triangle in z = 0 (vertices 0,1,2) and a small one in y = 0 sharing
 * vertex 0, whose gennormals normal is the mean (0,1,1)/2 of +z and +y;
 * vertices 1 and 2 touch only the big triangle: +z. */
#define TWO_FACES                                                                                              \
    "SBT-raytracer 1.0\n"                                                                                      \
    "trimesh { points = ((0,0,0),(10,0,0),(0,10,0),(0,0,1),(1,0,0)); faces = ((0,1,2),(0,3,4)); gennormals; }\n"

static void test_gennormals_shading_normal_weights_vertices_by_normal_length(void **state)
{
    (void)state;
    scene *s = parse_ok(TWO_FACES);
    /* Straight down at barycentrics (0.5, 0.25, 0.25) of the big triangle. */
    ray r = ray_make(v3(2.5, 2.5, 5), v3(0, 0, -1));
    surface_hit h;
    assert_true(scene_intersect(s, &r, INFINITY, &h, NULL));
    assert_true(fabs(h.t - 5) < 1e-12);
    /* 0.5 (0,.5,.5) + 0.25 (0,0,1) + 0.25 (0,0,1) = (0, .25, .75). Unit vertex
     * normals would give (0, .3536, .8536): y = 0.3827 after normalizing. */
    double len = sqrt(0.25 * 0.25 + 0.75 * 0.75);
    assert_true(fabs(h.ns.x) < 1e-7);
    assert_true(fabs(h.ns.y - 0.25 / len) < 1e-7);
    assert_true(fabs(h.ns.z - 0.75 / len) < 1e-7);
    /* The geometric normal is the face's own. */
    assert_true(h.ng.x == 0 && h.ng.y == 0 && fabs(h.ng.z - 1) < 1e-15);
    scene_free(s);
}

static void test_given_normals_are_interpolated_as_given(void **state)
{
    (void)state;
    /* Explicit normals of different lengths: (0,0,2) counts twice as much as
     * (0,1,0) at equal barycentrics. */
    scene *s = parse_ok("SBT-raytracer 1.0\n"
                        "trimesh { points = ((0,0,0),(3,0,0),(0,3,0)); faces = ((0,1,2));"
                        " normals = ((0,0,2),(0,1,0),(0,1,0)); }\n");
    ray r = ray_make(v3(1, 1, 4), v3(0, 0, -1)); /* barycentrics (1/3, 1/3, 1/3) */
    surface_hit h;
    assert_true(scene_intersect(s, &r, INFINITY, &h, NULL));
    double len = sqrt(2.0 * 2.0 + 2.0 * 2.0) / 3; /* (0, 2/3, 2/3) */
    assert_true(fabs(h.ns.y - (2.0 / 3) / len) < 1e-7 && fabs(h.ns.z - (2.0 / 3) / len) < 1e-7);
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gennormals_shading_normal_weights_vertices_by_normal_length),
        cmocka_unit_test(test_given_normals_are_interpolated_as_given),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_course_model.c - what a glass mesh does in the course model (Fresnel
 * none, kt^distance) at total internal reflection, where the course renderer
 * parts from textbook optics (docs/scene-format.md, "Renderer semantics"):
 * the reflected ray stays in the medium, sees no back faces of a mesh,
 * leaves the scene weighted kt^-1, and when it meets a surface the point's
 * local shading counts twice. A right-angle prism gives exact answers: a ray
 * entering a leg face square on meets the hypotenuse at 45 degrees, beyond
 * the critical angle 41.81 degrees of n = 1.5. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "render/whitted.h"
#include "scene/ray_parser.h"

/* Cross-section (x, z) = (0,0), (1,0), (0,1), from y = -1 to 1, faces wound
 * counter-clockwise seen from outside: legs z = 0 and x = 0, hypotenuse
 * x + z = 1. Emission 0.1 makes every visible hit count; kt = 0.5. */
#define PRISM_MESH                                                                                                \
    "trimesh { points = ((0,-1,0),(1,-1,0),(0,-1,1),(0,1,0),(1,1,0),(0,1,1));\n"                                  \
    "  faces = ((0,3,4),(0,4,1),(0,2,5),(0,5,3),(1,4,5),(1,5,2),(0,1,2),(3,5,4));\n"                            \
    "  material = { emissive = (0.1,0.1,0.1); transmissive = (0.5,0.5,0.5); index = 1.5; }; }\n"

#define E 0.1  /* the prism's emission */
#define KT 0.5 /* its transmission per unit length */
#define B 0.2  /* the background */

static scene *parse_ok(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "course.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

static rgb radiance(const scene *s, vec3 org, vec3 dir)
{
    whitted w = {s, 5, 0, NULL, 16, 0.5, NULL, false, {0}, false, false, NULL, false, 0, false};
    ray r = ray_make(org, dir);
    return whitted_radiance(&w, &r, 0, rgb_gray(1), -1);
}

/* Enter the leg z = 0 at x = 0.3, 0.7 inside to the hypotenuse, TIR turns
 * the ray to -x; the leg x = 0 is a back face to it, so it leaves unbent
 * and escapes: background B weighted kt^-1, then kt^0.7 for the way in. */
static void test_tir_ray_escapes_through_back_face_weighted_by_inverse_kt(void **state)
{
    (void)state;
    scene *s = parse_ok("SBT-raytracer 1.0\nbackground { color = (0.2,0.2,0.2); }\n" PRISM_MESH);
    rgb L = radiance(s, v3(0.3, 0, -5), v3(0, 0, 1));
    double expect = E + (E + B / KT) * pow(KT, 0.7);
    assert_float_equal(L.r, expect, 1e-9);
    assert_float_equal(L.b, expect, 1e-9);
    scene_free(s);
}

/* The same path with an emissive square across the escape at x = -1: the
 * TIR ray meets it 1.3 further on, so the hypotenuse's own emission counts
 * twice and the square's light comes back through kt^1.3. */
static void test_tir_ray_that_meets_a_surface_counts_local_shading_twice(void **state)
{
    (void)state;
    scene *s = parse_ok("SBT-raytracer 1.0\nbackground { color = (0.2,0.2,0.2); }\n" PRISM_MESH
                        "translate(-1,0,0.7, rotate(0,1,0,1.5707963267948966, scale(4, square {\n"
                        "  material = { emissive = (0.3,0.3,0.3); }; })))\n");
    rgb L = radiance(s, v3(0.3, 0, -5), v3(0, 0, 1));
    double expect = E + (2 * E + 0.3 * pow(KT, 1.3)) * pow(KT, 0.7);
    assert_float_equal(L.g, expect, 1e-9);
    scene_free(s);
}

/* Only refracted rays see a glass mesh from inside: an eye ray starting in
 * the prism passes its back faces and sees the background. */
static void test_eye_ray_inside_glass_mesh_sees_no_back_face(void **state)
{
    (void)state;
    scene *s = parse_ok("SBT-raytracer 1.0\nbackground { color = (0.2,0.2,0.2); }\n" PRISM_MESH);
    rgb L = radiance(s, v3(0.3, 0, 0.3), v3(-1, 0, 0));
    assert_float_equal(L.r, B, 0);
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tir_ray_escapes_through_back_face_weighted_by_inverse_kt),
        cmocka_unit_test(test_tir_ray_that_meets_a_surface_counts_local_shading_twice),
        cmocka_unit_test(test_eye_ray_inside_glass_mesh_sees_no_back_face),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

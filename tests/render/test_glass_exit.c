/* test_glass_exit.c - a ray inside a glass solid leaves it where Snell says,
 * for every shape, under the physical shading model; the course model keeps
 * its own answers (docs/scene-format.md, "Renderer semantics"); and the
 * model is chosen per material within one scene. Each case starts a ray
 * inside a solid of index 1.5 (kt = 0.5 per unit, kt^distance) and checks
 * (1) the exit point and the normal against the solid's analytic surface,
 * (2) the refracted direction against Snell's law built from that normal,
 * (3) the radiance: a background B seen through the exit, at depth 1 (so the
 *     internally reflected ray adds nothing): (1 - F) B kt^d physically,
 *     with F the exact Fresnel reflectance at the exit. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

#include <cmocka.h>

#include "optics/fresnel.h"
#include "render/scene_trace.h"
#include "render/surface_side.h"
#include "render/whitted.h"
#include "scene/ray_parser.h"

#define B 0.6   /* the background */
#define KT 0.5  /* transmission per unit length */
#define ETA 1.5

typedef struct {
    const char *name;
    const char *object; /* the solid, with %s for its material block */
    vec3 org, dir;      /* dir unnormalized */
    vec3 exit;          /* analytic exit point */
    vec3 normal;        /* analytic outward unit normal there */
} glass_case;

static vec3 unit(vec3 v) { return v3_normalize(v); }

/* The cases: an exact surface for each shape. */
static glass_case cases[5];

static void make_cases(void)
{
    /* Unit sphere, from (0,0,0.3) along +x: x = sqrt(1 - 0.09). */
    double xs = sqrt(1 - 0.09);
    cases[0] = (glass_case){"sphere", "sphere { material = %s; }", v3(0, 0, 0.3), v3(1, 0, 0), v3(xs, 0, 0.3),
                            v3(xs, 0, 0.3)};
    /* Unit cylinder (capped), along (1, 0.5, 0.2): leaves the wall where
     * x^2 + y^2 = 1, t = 1/sqrt(1.25) in units of the unnormalized dir. */
    double tc = 1 / sqrt(1.25);
    cases[1] = (glass_case){"cylinder", "cylinder { material = %s; }", v3(0, 0, 0.3), v3(1, 0.5, 0.2),
                            v3(tc, 0.5 * tc, 0.3 + 0.2 * tc), v3(tc, 0.5 * tc, 0)};
    /* The cone: capped, radius 1 at z = 0 to 0.2 at z = 1, from
     * (0,0,0.3) along +x: r(0.3) = 0.76, outward normal (1, 0, 0.8)/|.|
     * (the gradient of x^2 + y^2 - r(z)^2 with r' = -0.8). */
    cases[2] = (glass_case){"cone",
                            "cone { height = 1; bottom_radius = 1; top_radius = 0.2; capped = true; material = %s; }",
                            v3(0, 0, 0.3), v3(1, 0, 0), v3(0.76, 0, 0.3), unit(v3(1, 0, 0.8))};
    /* Unit cube, along (1, 0.3, 0): the +x face at (0.5, 0.15, 0.3). */
    cases[3] = (glass_case){"box", "box { material = %s; }", v3(0, 0, 0.3), v3(1, 0.3, 0), v3(0.5, 0.15, 0.3),
                            v3(1, 0, 0)};
    /* A right-angle prism (legs z = 0 and x = 0, hypotenuse x + z = 1, y in
     * [-1, 1]), from (0.3, 0, 0.3) along (-1, 0.2, -0.3): the leg x = 0 at
     * (0, 0.06, 0.21). */
    cases[4] = (glass_case){
        "mesh",
        "trimesh { points = ((0,-1,0),(1,-1,0),(0,-1,1),(0,1,0),(1,1,0),(0,1,1));\n"
        "  faces = ((0,3,4),(0,4,1),(0,2,5),(0,5,3),(1,4,5),(1,5,2),(0,1,2),(3,5,4)); material = %s; }",
        v3(0.3, 0, 0.3), v3(-1, 0.2, -0.3), v3(0, 0.06, 0.21), v3(-1, 0, 0)};
}

#define PHYSICAL "{ transmissive = (0.5,0.5,0.5); index = 1.5; fresnel = exact; }"
#define COURSE "{ transmissive = (0.5,0.5,0.5); index = 1.5; }"

static scene *scene_of(const char *objects)
{
    char text[4096];
    snprintf(text, sizeof text, "SBT-raytracer 1.0\nbackground { color = (%g,%g,%g); }\n%s\n", B, B, B, objects);
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "glass.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

static scene *case_scene(const glass_case *c, const char *material)
{
    char obj[2048];
    snprintf(obj, sizeof obj, c->object, material);
    return scene_of(obj);
}

/* Radiance of the ray starting inside object `medium`, to depth 1. */
static rgb radiance_from_inside(const scene *s, vec3 org, vec3 dir, int medium)
{
    whitted w = {0};
    w.s = s;
    w.max_depth = 1;
    w.n_wavelengths = 16;
    ray r = ray_make(org, unit(dir));
    return whitted_radiance(&w, &r, 0, rgb_gray(1), medium);
}

static void assert_vec_near(vec3 a, vec3 b, double tol, const char *what, const char *name)
{
    if (!(v3_length(v3_sub(a, b)) <= tol))
        fail_msg("%s %s: (%.12g, %.12g, %.12g), expected (%.12g, %.12g, %.12g)", name, what, a.x, a.y, a.z, b.x, b.y,
                 b.z);
}

static void test_physical_glass_ray_leaves_every_shape_by_snell(void **state)
{
    (void)state;
    for (int i = 0; i < 5; i++) {
        const glass_case *c = &cases[i];
        scene *s = case_scene(c, PHYSICAL);
        vec3 d = unit(c->dir);
        ray r = ray_make(c->org, d);
        /* (1) the exit point and the side: a ray inside sees the wall and
         * arrives on its inner side, shading with the true normal. */
        surface_interaction si;
        if (!scene_trace(s, &r, RAY_REFRACTED, false, &si, NULL))
            fail_msg("%s: the ray inside does not meet the glass", c->name);
        /* Meshes are intersected in single precision. */
        double tol = i == 4 ? 1e-6 : 1e-12;
        assert_vec_near(si.hit.p, c->exit, tol, "exit point", c->name);
        assert_vec_near(si.hit.ng, c->normal, tol, "geometric normal", c->name);
        assert_vec_near(si.hit.ns, c->normal, tol, "shading normal", c->name);
        surface_side side;
        surface_arrival(s, &si, d, &side);
        assert_false(side.enter);
        assert_vec_near(side.N, v3_neg(c->normal), tol, "side normal", c->name);
        /* (2) Snell: the tangential part scales by eta_i/eta_t = 1.5, the
         * normal part makes the direction unit. */
        double cos_i = v3_dot(d, c->normal);
        vec3 tangential = v3_sub(d, v3_scale(c->normal, cos_i));
        double sin2_t = ETA * ETA * v3_length2(tangential);
        assert_true(sin2_t < 1);
        vec3 expect_t = v3_add(v3_scale(tangential, ETA), v3_scale(c->normal, sqrt(1 - sin2_t)));
        surface_optics so = surface_optics_of(&si.material, &side);
        interface_event ev;
        interface_scatter(&so, d, side.N, ETA, 1.0, &ev);
        assert_false(ev.tir);
        assert_vec_near(ev.refracted, expect_t, tol, "refracted direction", c->name);
        /* (3) what the integrator returns through that exit. */
        double F = fresnel_dielectric(cos_i, ETA, 1.0);
        double dist = v3_length(v3_sub(c->exit, c->org));
        double expect = (1 - F) * B * pow(KT, dist);
        rgb L = radiance_from_inside(s, c->org, c->dir, 0);
        if (fabs(L.g - expect) > (i == 4 ? 1e-6 : 1e-9))
            fail_msg("%s: radiance %.12g, expected (1 - F) B kt^d = %.12g (F = %.6f, d = %.6f)", c->name, L.g,
                     expect, F, dist);
        scene_free(s);
    }
}

/* The course model: constant kt (here 1 at the surface, the path absorbs),
 * no kr from inside. The cone is the course's, which a ray inside does not
 * see, and an eye ray does not see a mesh from behind: both escape weighted
 * kt^-1 (the course's miss distance -1); a refracted ray inside the mesh
 * does meet its wall. Today's answers, which the course's reference images
 * confirm (docs/scene-format.md). */
static void test_course_glass_keeps_the_course_answers(void **state)
{
    (void)state;
    for (int i = 0; i < 5; i++) {
        const glass_case *c = &cases[i];
        scene *s = case_scene(c, COURSE);
        rgb L = radiance_from_inside(s, c->org, c->dir, 0);
        double dist = v3_length(v3_sub(c->exit, c->org));
        double expect = i == 2 || i == 4 ? B / KT : B * pow(KT, dist);
        if (fabs(L.g - expect) > 1e-9)
            fail_msg("%s (course): radiance %.12g, expected %.12g", c->name, L.g, expect);
        surface_interaction si;
        ray r = ray_make(c->org, unit(c->dir));
        bool seen = scene_trace(s, &r, RAY_REFRACTED, false, &si, NULL);
        assert_int_equal(seen, i != 2);
        if (seen)
            assert_vec_near(si.hit.p, c->exit, i == 4 ? 1e-6 : 1e-12, "exit point", c->name);
        scene_free(s);
    }
}

/* One scene, two cones of the same shape: the one whose material asks for
 * exact Fresnel is the true cone, the other the course's. */
static void test_shading_model_is_chosen_per_material(void **state)
{
    (void)state;
    const char *cone = "cone { height = 1; bottom_radius = 1; top_radius = 0.2; capped = true; material = %s; }";
    char objs[2048], a[512], b[512];
    snprintf(a, sizeof a, cone, COURSE);
    snprintf(b, sizeof b, cone, PHYSICAL);
    snprintf(objs, sizeof objs, "%s\ntranslate(0, 5, 0, %s)\n", a, b);
    scene *s = scene_of(objs);
    assert_int_equal(s->materials[s->objects[0].material].model, SHADING_COURSE);
    assert_int_equal(s->materials[s->objects[1].material].model, SHADING_PHYSICAL);
    rgb course = radiance_from_inside(s, v3(0, 0, 0.3), v3(1, 0, 0), 0);
    rgb physical = radiance_from_inside(s, v3(0, 5, 0.3), v3(1, 0, 0), 1);
    double cos_i = 1 / sqrt(1.64);
    double F = fresnel_dielectric(cos_i, ETA, 1.0);
    assert_float_equal(course.r, B / KT, 1e-12);
    assert_float_equal(physical.r, (1 - F) * B * pow(KT, 0.76), 1e-9);
    /* The course cone's side also shades with the course's normal
     * (x, y, -2 r r'), the physical one with the true normal. */
    surface_interaction si;
    ray down = ray_make(v3(3, 0, 0.3), v3(-1, 0, 0));
    assert_true(scene_trace(s, &down, RAY_CAMERA, false, &si, NULL));
    assert_vec_near(si.hit.ns, unit(v3(1, 0, 1.6)), 1e-12, "course cone shading normal", "cone");
    ray down2 = ray_make(v3(3, 5, 0.3), v3(-1, 0, 0));
    assert_true(scene_trace(s, &down2, RAY_CAMERA, false, &si, NULL));
    assert_vec_near(si.hit.ns, unit(v3(1, 0, 0.8)), 1e-12, "physical cone shading normal", "cone");
    scene_free(s);
}

/* The box's (u, v) is the model's own too: on the +y face the course
 * renderer's u runs along +x (box.ray matches ref/ with it), geometry's
 * along -x, so that (u, v, n) is right-handed on every face. */
static void test_box_uv_is_the_models_own(void **state)
{
    (void)state;
    scene *s = scene_of("box { material = " COURSE "; }\ntranslate(0, 0, 5, box { material = " PHYSICAL "; })\n");
    surface_interaction si;
    /* Down onto the +y face at (x, z) = (0.25, 0.125) of each box. */
    ray course = ray_make(v3(0.25, 3, 0.125), v3(0, -1, 0));
    assert_true(scene_trace(s, &course, RAY_CAMERA, false, &si, NULL));
    assert_int_equal(si.hit.part, 3);
    assert_true(si.hit.u == 0.75 && si.hit.v == 0.625);
    ray physical = ray_make(v3(0.25, 3, 5.125), v3(0, -1, 0));
    assert_true(scene_trace(s, &physical, RAY_CAMERA, false, &si, NULL));
    assert_int_equal(si.hit.part, 3);
    assert_true(si.hit.u == 0.25 && si.hit.v == 0.625);
    scene_free(s);
}

int main(void)
{
    make_cases();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_physical_glass_ray_leaves_every_shape_by_snell),
        cmocka_unit_test(test_course_glass_keeps_the_course_answers),
        cmocka_unit_test(test_shading_model_is_chosen_per_material),
        cmocka_unit_test(test_box_uv_is_the_models_own),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

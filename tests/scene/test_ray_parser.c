/* test_ray_parser.c - the .ray lexer and parser (scene/ray_parser.h) against
 * the grammar of shared/scenes/sbt/FORMAT.md and the decisions in
 * docs/scene-format.md: values land in the scene raw, inheritance and
 * transform order are right, every error class has its exact line:col, and
 * every course scene parses (the student ones fail cleanly).
 * Error positions are derived from a marker substring of the test's own text. */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "scene/ray_parser.h"
#include "scene/scene.h"

#define HDR "SBT-raytracer 1.0\n"
/* Products and sums of a few O(1) doubles: 1e-12 absolute is thousands of ulps. */
#define TOL 1e-12

static scene *parse_ok(const char *text)
{
    prism_error err = {0};
    scene *s = NULL;
    prism_status st = ray_parse_string(text, "inline.ray", &s, &err);
    if (st != PRISM_OK) {
        char buf[1200];
        prism_error_format(&err, buf, sizeof buf);
        print_error("unexpected parse error: %s\n", buf);
    }
    assert_int_equal(st, PRISM_OK);
    assert_non_null(s);
    return s;
}

/* Line and column (1-based, bytes) of the first occurrence of marker in text. */
static void pos_of(const char *text, const char *marker, int *line, int *col)
{
    const char *at = strstr(text, marker);
    assert_non_null(at);
    int l = 1, c = 1;
    for (const char *p = text; p < at; p++) {
        if (*p == '\n')
            l++, c = 1;
        else
            c++;
    }
    *line = l, *col = c;
}

/* Parsing fails with code at marker's position, with an "expected ..." message. */
static void parse_fails_at(const char *text, const char *marker, prism_status code)
{
    prism_error err = {0};
    scene *s = (scene *)1;
    prism_status st = ray_parse_string(text, "inline.ray", &s, &err);
    assert_int_not_equal(st, PRISM_OK);
    assert_null(s);
    assert_int_equal(err.code, st);
    int line, col;
    pos_of(text, marker, &line, &col);
    if (err.line != line || err.col != col || st != code)
        print_error("got %d:%d code %d '%s', wanted %d:%d code %d\n", err.line, err.col, st, err.msg, line, col,
                    code);
    assert_int_equal(err.line, line);
    assert_int_equal(err.col, col);
    assert_int_equal(st, code);
    assert_string_equal(err.file, "inline.ray");
    assert_non_null(strstr(err.msg, "expected"));
}

static void assert_vec(vec3 v, double x, double y, double z, double tol)
{
    assert_true(fabs(v.x - x) <= tol);
    assert_true(fabs(v.y - y) <= tol);
    assert_true(fabs(v.z - z) <= tol);
}

static void assert_rgb(rgb c, double r, double g, double b)
{
    assert_true(c.r == r && c.g == g && c.b == b);
}

static const material *mat_of(const scene *s, size_t obj)
{
    assert_true(obj < s->n_objects);
    return &s->materials[s->objects[obj].material];
}

/* ---------------------------------------------------------------- camera */

static void test_camera_fields_are_stored_raw(void **state)
{
    (void)state;
    /* Non-unit, non-orthogonal vectors as in simple/box.ray: no normalization. */
    scene *s = parse_ok(HDR "camera { position = (1,2,3); viewdir = (0,0,-2); updir = (0,3,1); fov = 45; "
                            "aspectratio = 1.5 }\n");
    assert_vec(s->camera.position, 1, 2, 3, 0);
    assert_vec(s->camera.look, 0, 0, -2, 0);
    assert_vec(s->camera.up, 0, 3, 1, 0);
    assert_true(s->camera.fov_deg == 45);
    assert_true(s->camera.aspect == 1.5);
    scene_free(s);
}

static void test_camera_without_fov_leaves_fov_unset_and_defaults(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "camera { position = (0,0,5) }\n");
    assert_true(s->camera.fov_deg <= 0);
    assert_vec(s->camera.look, 0, 0, -1, 0);
    assert_vec(s->camera.up, 0, 1, 0, 0);
    assert_true(s->camera.aspect == 1);
    scene_free(s);
}

static void test_camera_viewdir_without_updir_fails_at_brace(void **state)
{
    (void)state;
    parse_fails_at(HDR "camera {\n  viewdir = (0,0,1);\n}\n", "}", PRISM_ERR_PARSE);
}

static void test_camera_several_blocks_write_one_camera(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "camera { fov = 30; }\ncamera { position = (0,1,0) }\n");
    assert_true(s->camera.fov_deg == 30);
    assert_vec(s->camera.position, 0, 1, 0, 0);
    scene_free(s);
}

/* ---------------------------------------------------------------- lights */

static void test_point_light_attenuation_defaults_to_0_0_1(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "point_light { position = (1,2,3); colour = (0.5,0.25,1); }\n"
                            "point_light { position = (0,0,0); color = (1,1,1); constant_attenuation_coeff = 0.25;"
                            " linear_attenuation_coeff = 0.5; quadratic_attenuation_coeff = 2 }\n");
    assert_int_equal(s->n_lights, 2);
    assert_int_equal(s->lights[0].kind, LIGHT_POINT);
    assert_vec(s->lights[0].position, 1, 2, 3, 0);
    assert_rgb(s->lights[0].color, 0.5, 0.25, 1);
    assert_true(s->lights[0].atten_const == 0 && s->lights[0].atten_linear == 0 && s->lights[0].atten_quad == 1);
    assert_true(s->lights[1].atten_const == 0.25 && s->lights[1].atten_linear == 0.5 &&
                s->lights[1].atten_quad == 2);
    scene_free(s);
}

static void test_directional_light_direction_is_normalized(void **state)
{
    (void)state;
    /* (3,0,-4) has length 5. */
    scene *s = parse_ok(HDR "directional_light { direction = (3,0,-4); color = (1,1,1) }\n");
    assert_int_equal(s->lights[0].kind, LIGHT_DIRECTIONAL);
    assert_vec(s->lights[0].direction, 0.6, 0, -0.8, TOL);
    scene_free(s);
}

static void test_ambient_lights_add_up(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "ambient_light { color = (0.25,0.5,0) }\nambient_light { colour = (0.5,0.25,1) }\n");
    assert_int_equal(s->n_lights, 0);
    assert_rgb(s->ambient, 0.75, 0.75, 1);
    scene_free(s);
}

static void test_point_light_without_position_fails_at_brace(void **state)
{
    (void)state;
    parse_fails_at(HDR "point_light {\n\tcolor = (1,1,1);\n}\n", "}", PRISM_ERR_PARSE);
}

static void test_point_light_repeated_color_fails_at_second(void **state)
{
    (void)state;
    parse_fails_at(HDR "point_light { position=(0,0,0); color=(1,1,1); colour=(0,0,0); }\n", "colour",
                   PRISM_ERR_PARSE);
}

/* ------------------------------------------------------------- materials */

static void test_material_default_inherits_and_objects_override(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "material = { diffuse = (1,0,0); shininess = 10; }\n"
                            "sphere { material = { specular = (0,1,0); } }\n"
                            "sphere { }\n"
                            "material = { index = 1.5 }\n" /* starts from the previous default */
                            "box { }\n");
    assert_int_equal(s->n_objects, 3);
    const material *a = mat_of(s, 0), *b = mat_of(s, 1), *c = mat_of(s, 2);
    assert_rgb(a->color[MAT_KD], 1, 0, 0);
    assert_rgb(a->color[MAT_KS], 0, 1, 0);
    assert_true(a->scalar[MAT_SHININESS] == 10);
    assert_rgb(b->color[MAT_KD], 1, 0, 0);
    assert_rgb(b->color[MAT_KS], 0, 0, 0);
    assert_rgb(c->color[MAT_KD], 1, 0, 0);
    assert_true(c->scalar[MAT_INDEX] == 1.5);
    /* Every object owns its material. */
    assert_true(s->objects[0].material != s->objects[1].material);
    assert_true(s->objects[1].material != s->objects[2].material);
    scene_free(s);
}

static void test_material_base_defaults_are_course_values(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "sphere {}\n");
    const material *m = mat_of(s, 0);
    for (int i = 0; i < MAT_N_COLORS; i++) {
        assert_rgb(m->color[i], 0, 0, 0);
        assert_int_equal(m->color_map[i], -1);
    }
    assert_true(m->scalar[MAT_SHININESS] == 0 && m->scalar[MAT_INDEX] == 1);
    assert_int_equal(m->fresnel, FRESNEL_NONE);
    assert_int_equal(m->transmission, TRANSMIT_DISTANCE);
    scene_free(s);
}

static void test_named_material_reference_gets_the_named_block(void **state)
{
    (void)state;
    /* The course parser fails on `material = red;`; Prism does what it says. */
    scene *s = parse_ok(HDR "material = { name red; diffuse = (1,0,0); }\n"
                            "material = { diffuse = (0,0,1); }\n"
                            "sphere { material = red; }\n"
                            "box { material = { name = \"green\"; diffuse = (0,1,0) } }\n"
                            "square { material = \"green\" }\n");
    assert_rgb(mat_of(s, 0)->color[MAT_KD], 1, 0, 0);
    assert_rgb(mat_of(s, 1)->color[MAT_KD], 0, 1, 0);
    assert_rgb(mat_of(s, 2)->color[MAT_KD], 0, 1, 0);
    scene_free(s);
}

static void test_unknown_material_name_fails_at_name(void **state)
{
    (void)state;
    parse_fails_at(HDR "sphere {\n  material = nosuch;\n}\n", "nosuch", PRISM_ERR_PARSE);
}

static void test_unknown_material_field_fails_at_field(void **state)
{
    (void)state;
    parse_fails_at(HDR "sphere { material = { diffuse = (1,1,1); glossiness = 3; } }\n", "glossiness",
                   PRISM_ERR_PARSE);
}

static void test_group_material_applies_inside_group_only(void **state)
{
    (void)state;
    /* `material =` inside a group is a course-parser bug; here it is scoped to the group. */
    scene *s = parse_ok(HDR "material = { diffuse = (1,0,0) }\n"
                            "translate(0,0,1, { material = { specular = (0,0,1) }; sphere {} box {} })\n"
                            "cone {}\n");
    assert_int_equal(s->n_objects, 3);
    assert_rgb(mat_of(s, 0)->color[MAT_KS], 0, 0, 1);
    assert_rgb(mat_of(s, 0)->color[MAT_KD], 1, 0, 0);
    assert_rgb(mat_of(s, 1)->color[MAT_KS], 0, 0, 1);
    assert_rgb(mat_of(s, 2)->color[MAT_KS], 0, 0, 0);
    assert_rgb(mat_of(s, 2)->color[MAT_KD], 1, 0, 0);
    /* The group shares its enclosing transform. */
    assert_vec(xf_point(&s->objects[1].xf, v3(0, 0, 0)), 0, 0, 1, 0);
    scene_free(s);
}

static void test_prism_optics_fields_parse(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "sphere { material = { fresnel = exact; index_outside = 1.33; transmission = surface;"
                            " index = 1.5 } }\n"
                            "sphere { material = { fresnel = schlick } }\n");
    const material *a = mat_of(s, 0);
    assert_int_equal(a->fresnel, FRESNEL_EXACT);
    assert_true(a->index_outside == 1.33);
    assert_int_equal(a->transmission, TRANSMIT_SURFACE);
    assert_int_equal(mat_of(s, 1)->fresnel, FRESNEL_SCHLICK);
    assert_int_equal(mat_of(s, 1)->transmission, TRANSMIT_DISTANCE);
    scene_free(s);
}

/* The shading model: course by default and with fresnel = none, physical
 * with Fresnel on; `model` names it and wins within its block; a block that
 * sets neither inherits it. */
static void test_shading_model_follows_fresnel_unless_named(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "sphere { material = { diffuse = (1,0,0) } }\n"
                            "sphere { material = { fresnel = exact } }\n"
                            "sphere { material = { model = course; fresnel = exact } }\n"
                            "sphere { material = { fresnel = schlick; model = course } }\n"
                            "sphere { material = { model = physical } }\n"
                            "material = { fresnel = exact; }\n"
                            "sphere { material = { diffuse = (0,1,0) } }\n"
                            "sphere { material = { fresnel = none } }\n");
    int expect[] = {SHADING_COURSE, SHADING_PHYSICAL, SHADING_COURSE,  SHADING_COURSE,
                    SHADING_PHYSICAL, SHADING_PHYSICAL, SHADING_COURSE};
    for (size_t i = 0; i < 7; i++)
        assert_int_equal(mat_of(s, i)->model, expect[i]);
    assert_int_equal(mat_of(s, 4)->fresnel, FRESNEL_NONE);
    scene_free(s);
    parse_fails_at(HDR "sphere { material = { model = pbr } }\n", "pbr", PRISM_ERR_PARSE);
}

static void test_bad_fresnel_value_fails_at_value(void **state)
{
    (void)state;
    parse_fails_at(HDR "sphere { material = { fresnel = fancy } }\n", "fancy", PRISM_ERR_PARSE);
}

/* ------------------------------------------------------------ geometry */

static void test_translate_of_scale_scales_first(void **state)
{
    (void)state;
    /* translate(1,2,3, scale(2, sphere)): centre = T(S(0)) = (1,2,3); the
     * surface point S(1,0,0) = (2,0,0) moves to (3,2,3): radius 2. */
    scene *s = parse_ok(HDR "translate(1,2,3, scale(2, sphere {}))\n"
                            "scale(2, translate(1,2,3, sphere {}));\n");
    const transform *a = &s->objects[0].xf, *b = &s->objects[1].xf;
    assert_int_equal(s->objects[0].kind, OBJ_SPHERE);
    assert_vec(xf_point(a, v3(0, 0, 0)), 1, 2, 3, 0);
    assert_vec(xf_point(a, v3(1, 0, 0)), 3, 2, 3, 0);
    /* The other order: S(T(0)) = (2,4,6), still radius 2. */
    assert_vec(xf_point(b, v3(0, 0, 0)), 2, 4, 6, 0);
    assert_vec(xf_point(b, v3(0, 1, 0)), 2, 6, 6, 0);
    scene_free(s);
}

static void test_scale_with_three_factors(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "scale(1,2,3, box {})\n");
    assert_vec(xf_point(&s->objects[0].xf, v3(1, 1, 1)), 1, 2, 3, 0);
    scene_free(s);
}

static void test_rotate_angle_is_radians_about_normalized_axis(void **state)
{
    (void)state;
    /* pi/2 about +z takes x to y; the axis (0,0,2) is normalized first.
     * cos(pi/2) rounds to 6.1e-17: tolerance TOL. */
    scene *s = parse_ok(HDR "rotate(0,0,2, 1.5707963267948966, box {})\n");
    assert_vec(xf_point(&s->objects[0].xf, v3(1, 0, 0)), 0, 1, 0, TOL);
    assert_vec(xf_point(&s->objects[0].xf, v3(0, 0, 1)), 0, 0, 1, TOL);
    scene_free(s);
}

static void test_transform_rows_are_matrix_rows(void **state)
{
    (void)state;
    /* Rows (1,0,0,5),(0,2,0,6),(0,0,3,7): (1,1,1) -> (1+5, 2+6, 3+7). */
    scene *s = parse_ok(HDR "transform((1,0,0,5),(0,2,0,6),(0,0,3,7),(0,0,0,1), sphere {})\n");
    assert_vec(xf_point(&s->objects[0].xf, v3(1, 1, 1)), 6, 8, 10, 0);
    /* The inverse undoes it: (6,8,10) -> (1,1,1) (exact: 1/2 and 1/3 scaled back). */
    vec3 back = affine_point(&s->objects[0].xf.inv, v3(6, 8, 10));
    assert_vec(back, 1, 1, 1, TOL);
    scene_free(s);
}

static void test_transform_projective_row_fails(void **state)
{
    (void)state;
    parse_fails_at(HDR "transform((1,0,0,0),(0,1,0,0),(0,0,1,0),(0,0,1,1), sphere {})\n", "(1,0,0,0)",
                   PRISM_ERR_RANGE);
}

static void test_singular_scale_fails_at_keyword(void **state)
{
    (void)state;
    parse_fails_at(HDR "translate(0,0,0,\n   scale(0, sphere {}))\n", "scale", PRISM_ERR_RANGE);
}

static void test_cone_fields_and_radius_clamp(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "cone { height = 2; bottom_radius = 0.5; top_radius = 0; capped = false; }\n"
                            "cone { }\ncylinder { }\n");
    const object *a = &s->objects[0], *b = &s->objects[1];
    assert_int_equal(a->kind, OBJ_CONE);
    assert_true(a->height == 2 && a->r_bottom == 0.5 && a->r_top == 1e-4 && !a->capped);
    assert_true(b->height == 1 && b->r_bottom == 1 && b->r_top == 1e-4 && b->capped);
    assert_int_equal(s->objects[2].kind, OBJ_CYLINDER);
    assert_true(s->objects[2].capped);
    scene_free(s);
}

static void test_object_names_are_accepted_and_ignored(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "sphere { name = \"ball\"; material = { diffuse = (1,1,1) } name = other }\n");
    assert_int_equal(s->n_objects, 1);
    scene_free(s);
}

/* ------------------------------------------------------------- trimesh */

static void test_trimesh_quad_is_fan_triangulated_faces_before_points(void **state)
{
    (void)state;
    /* faces may precede points; (0,1,2,3) -> (0,1,2), (0,2,3). */
    scene *s = parse_ok(HDR "trimesh { faces = ((0,1,2,3)); points = ((0,0,0),(1,0,0),(1,1,0),(0,1,0)); }\n");
    assert_int_equal(s->n_objects, 1);
    assert_int_equal(s->objects[0].kind, OBJ_MESH);
    const mesh *m = s->meshes[s->objects[0].mesh];
    assert_int_equal(m->n_vertices, 4);
    assert_int_equal(m->n_triangles, 2);
    const uint32_t want[6] = {0, 1, 2, 0, 2, 3};
    for (int i = 0; i < 6; i++)
        assert_int_equal(m->indices[i], want[i]);
    assert_true(m->positions[3 * 2] == 1.0f && m->positions[3 * 2 + 1] == 1.0f);
    assert_null(m->normals);
    assert_null(m->vertex_material);
    scene_free(s);
}

static void test_trimesh_degenerate_triangles_are_dropped(void **state)
{
    (void)state;
    /* (0,1,1) repeats a vertex; (0,1,3) is collinear; only (0,1,2) stays. */
    scene *s = parse_ok(HDR "polymesh { points = ((0,0,0),(1,0,0),(0,1,0),(2,0,0));\n"
                            " faces = ((0,1,1),(0,1,3),(0,1,2)); }\n");
    const mesh *m = s->meshes[0];
    assert_int_equal(m->n_triangles, 1);
    assert_int_equal(m->indices[2], 2);
    scene_free(s);
}

static void test_trimesh_index_out_of_range_fails_at_index(void **state)
{
    (void)state;
    parse_fails_at(HDR "trimesh {\n  faces = ((0,1,2),\n     (0,2,7));\n  points = ((0,0,0),(1,0,0),(0,1,0));\n}\n",
                   "7", PRISM_ERR_RANGE);
}

static void test_trimesh_negative_index_fails_at_index(void **state)
{
    (void)state;
    parse_fails_at(HDR "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,-1,2)); }\n", "-1",
                   PRISM_ERR_RANGE);
}

static void test_trimesh_fractional_index_fails(void **state)
{
    (void)state;
    parse_fails_at(HDR "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1.5,2)); }\n", "1.5",
                   PRISM_ERR_RANGE);
}

static void test_trimesh_face_with_two_indices_fails_at_paren(void **state)
{
    (void)state;
    parse_fails_at(HDR "trimesh { points = ((0,0,0),(1,0,0)); faces = ((0,1)); }\n", "(0,1)", PRISM_ERR_PARSE);
}

static void test_trimesh_gennormals_averages_face_normals(void **state)
{
    (void)state;
    /* A CCW quad in z = 0: n = (b-a)x(c-a) = +z at every vertex. */
    scene *s = parse_ok(HDR "trimesh { points = ((0,0,0),(1,0,0),(1,1,0),(0,1,0)); faces = ((0,1,2,3));"
                            " gennormals; }\n");
    const mesh *m = s->meshes[0];
    assert_non_null(m->normals);
    for (int v = 0; v < 4; v++) {
        assert_true(m->normals[3 * v] == 0.0f && m->normals[3 * v + 1] == 0.0f);
        assert_true(m->normals[3 * v + 2] == 1.0f);
    }
    scene_free(s);
}

static void test_trimesh_gennormals_weights_faces_equally(void **state)
{
    (void)state;
    /* Vertex 0 is shared by a big triangle in z = 0 (normal +z, area 50) and a
     * small one in y = 0 (n = (0,0,1)x(1,0,0) = +y, area 0.5). The course
     * takes the MEAN of the unit face normals and keeps it unnormalized:
     * (0,1,1)/2, length 1/sqrt 2 -- not the area-weighted (0,1,100)/|.| and
     * not the unit (0,1,1)/sqrt 2. */
    scene *s = parse_ok(HDR "trimesh { points = ((0,0,0),(10,0,0),(0,10,0),(0,0,1),(1,0,0));\n"
                            " faces = ((0,1,2),(0,3,4)); gennormals; }\n");
    const float *n = s->meshes[0]->normals;
    assert_non_null(n);
    assert_true(n[0] == 0.0f && n[1] == 0.5f && n[2] == 0.5f);
    /* Vertex 1 touches only the big triangle: +z, unit. */
    assert_true(n[3] == 0.0f && n[4] == 0.0f && n[5] == 1.0f);
    /* Vertex 4 touches only the small one: +y. */
    assert_true(n[12] == 0.0f && n[13] == 1.0f && n[14] == 0.0f);
    scene_free(s);
}

static void test_trimesh_normals_and_texcoords_one_per_point(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,2));\n"
                            " normals = ((0,0,1),(0,0.5,0.5),(1,0,0)); texcoords = ((0,0),(1,0),(0.25,1)); }\n");
    const mesh *m = s->meshes[0];
    assert_non_null(m->normals);
    assert_true(m->normals[4] == 0.5f && m->normals[5] == 0.5f); /* stored as given */
    assert_non_null(m->uvs);
    assert_true(m->uvs[4] == 0.25f && m->uvs[5] == 1.0f);
    scene_free(s);
}

static void test_trimesh_normal_count_mismatch_fails_at_list(void **state)
{
    (void)state;
    parse_fails_at(HDR "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,2));\n"
                       "  normals = ((0,0,1)); }\n",
                   "normals", PRISM_ERR_PARSE);
}

static void test_trimesh_vertex_materials_inherit_mesh_material(void **state)
{
    (void)state;
    /* The mesh material comes after the list; the per-vertex blocks still inherit it. */
    scene *s = parse_ok(HDR "trimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,2));\n"
                            " materials = ({ diffuse = (1,0,0) }, { diffuse = (0,1,0) }, { diffuse = (0,0,1);"
                            " specular = (1,1,1) });\n"
                            " material = { specular = (0.5,0.5,0.5); shininess = 7 }; }\n");
    const mesh *m = s->meshes[0];
    assert_non_null(m->vertex_material);
    const material *v0 = &s->materials[m->vertex_material[0]], *v2 = &s->materials[m->vertex_material[2]];
    assert_rgb(v0->color[MAT_KD], 1, 0, 0);
    assert_rgb(v0->color[MAT_KS], 0.5, 0.5, 0.5);
    assert_true(v0->scalar[MAT_SHININESS] == 7);
    assert_rgb(v2->color[MAT_KD], 0, 0, 1);
    assert_rgb(v2->color[MAT_KS], 1, 1, 1);
    assert_rgb(mat_of(s, 0)->color[MAT_KS], 0.5, 0.5, 0.5);
    scene_free(s);
}

static void test_trimesh_all_degenerate_adds_no_object(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "trimesh { points = ((0,0,0),(1,0,0),(2,0,0)); faces = ((0,1,2)); }\n");
    assert_int_equal(s->n_objects, 0);
    assert_int_equal(s->n_meshes, 0);
    scene_free(s);
}

static void test_trimesh_file_mesh_loads_relative_to_scene(void **state)
{
    (void)state;
    /* An ASCII PLY with one quad, beside the scene file. */
    char dir[] = "/tmp/prism_ray_test_XXXXXX";
    assert_non_null(mkdtemp(dir));
    char ply[600], ray[600];
    snprintf(ply, sizeof ply, "%s/quad.ply", dir);
    snprintf(ray, sizeof ray, "%s/s.ray", dir);
    FILE *f = fopen(ply, "w");
    assert_non_null(f);
    fputs("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
          "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
          "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
          f);
    fclose(f);
    f = fopen(ray, "w");
    assert_non_null(f);
    fputs(HDR "translate(0,0,1, trimesh { file = \"quad.ply\"; gennormals; })\n", f);
    fclose(f);
    prism_error err = {0};
    scene *s = NULL;
    prism_status st = ray_parse_file(ray, &s, &err);
    if (st != PRISM_OK)
        print_error("%s:%d:%d: %s\n", err.file, err.line, err.col, err.msg);
    assert_int_equal(st, PRISM_OK);
    assert_int_equal(s->n_objects, 1);
    const mesh *m = s->meshes[0];
    assert_int_equal(m->n_vertices, 4);
    assert_int_equal(m->n_triangles, 2);
    assert_non_null(m->normals);
    assert_true(m->normals[2] == 1.0f);
    scene_free(s);
    unlink(ply);
    unlink(ray);
    rmdir(dir);
}

static void test_trimesh_file_and_points_fails(void **state)
{
    (void)state;
    parse_fails_at(HDR "trimesh { points = ((0,0,0)); file = \"x.ply\"; }\n", "file", PRISM_ERR_PARSE);
    parse_fails_at(HDR "trimesh { file = \"x.ply\"; }\n", "\"x.ply", PRISM_ERR_IO);
}

/* ----------------------------------------------------- lexical and errors */

static void test_comments_of_both_kinds_are_skipped(void **state)
{
    (void)state;
    const char *text = HDR "// a line comment\n/* a block\n   over lines */ sphere { /* inline */ } // end";
    scene *s = parse_ok(text);
    assert_int_equal(s->n_objects, 1);
    scene_free(s);
    /* Lines inside a block comment still count for later errors. */
    parse_fails_at(HDR "/*\n\n*/ bogus", "bogus", PRISM_ERR_PARSE);
}

static void test_numbers_lex_like_the_course(void **state)
{
    (void)state;
    /* Leading '.', '-', exponent with 'e-' and leading zeros in the exponent. */
    scene *s = parse_ok(HDR "point_light { position = (-.5, 1.5e-005, 2.); color = (1e1, -0, 1) }\n");
    assert_true(s->lights[0].position.x == -0.5);
    assert_true(s->lights[0].position.y == 1.5e-5);
    assert_true(s->lights[0].position.z == 2);
    assert_true(s->lights[0].color.r == 10);
    scene_free(s);
}

static void test_number_1_minus_2_is_rejected(void **state)
{
    (void)state;
    /* The course reads `1-2` as 1; Prism rejects the whole run. */
    parse_fails_at(HDR "translate(1-2, 0, 0, sphere {})\n", "1-2", PRISM_ERR_PARSE);
}

static void test_infinite_number_is_rejected(void **state)
{
    (void)state;
    parse_fails_at(HDR "scale(1e999, sphere {})\n", "1e999", PRISM_ERR_RANGE);
}

static void test_unknown_keyword_fails_at_keyword(void **state)
{
    (void)state;
    parse_fails_at(HDR "camera { fov = 30 }\n  teapot_light { }\n", "teapot_light", PRISM_ERR_PARSE);
    parse_fails_at(HDR "sphere {}\n  teapot { }\n", "teapot", PRISM_ERR_PARSE);
}

static void test_wrong_tuple_arity_fails_at_paren(void **state)
{
    (void)state;
    parse_fails_at(HDR "point_light { position = (1,2); color = (1,1,1) }\n", "(1,2)", PRISM_ERR_PARSE);
    parse_fails_at(HDR "sphere { material = { diffuse = (1,1,1,1) } }\n", "(1,1,1,1)", PRISM_ERR_PARSE);
}

static void test_wrong_header_is_not_a_scene(void **state)
{
    (void)state;
    parse_fails_at("ply\nformat ascii 1.0\n", "ply", PRISM_ERR_PARSE);
    parse_fails_at("\x89PNG\r\n", "\x89", PRISM_ERR_PARSE);
    parse_fails_at("", "", PRISM_ERR_PARSE);
    parse_fails_at("SBT-raytracer 2.0\n", "2.0", PRISM_ERR_RANGE);
}

static void test_unterminated_comment_fails_at_opening(void **state)
{
    (void)state;
    parse_fails_at(HDR "sphere {}\n  /* never closed\n\n", "/*", PRISM_ERR_PARSE);
}

static void test_unterminated_string_fails_at_quote(void **state)
{
    (void)state;
    parse_fails_at(HDR "sphere { name = \"abc\n }\n", "\"abc", PRISM_ERR_PARSE);
}

static void test_early_end_of_file_fails_at_end(void **state)
{
    (void)state;
    const char *text = HDR "translate(0,0,0, sphere { material = { diffuse = (1,1,";
    prism_error err = {0};
    scene *s = NULL;
    assert_int_equal(ray_parse_string(text, "inline.ray", &s, &err), PRISM_ERR_PARSE);
    /* End of file is just past the last character, on line 2. */
    assert_int_equal(err.line, 2);
    assert_int_equal(err.col, (int)strlen(text) - (int)strlen(HDR) + 1);
    assert_non_null(strstr(err.msg, "found end of file"));
}

static void test_unreadable_texture_fails_at_file_name(void **state)
{
    (void)state;
    parse_fails_at(HDR "sphere { material = { diffuse = map(\"does_not_exist.png\") } }\n", "\"does_not",
                   PRISM_ERR_IO);
}

static void test_deep_nesting_is_capped_without_crash(void **state)
{
    (void)state;
    /* 300 nested translates: the 257th fails at its keyword. */
    size_t n = 300, len = strlen(HDR) + n * 24 + 64;
    char *text = malloc(len);
    assert_non_null(text);
    char *p = text + sprintf(text, "%s", HDR);
    for (size_t i = 0; i < n; i++)
        p += sprintf(p, "translate(0,0,0,\n");
    sprintf(p, "sphere {}");
    prism_error err = {0};
    scene *s = NULL;
    assert_int_equal(ray_parse_string(text, "inline.ray", &s, &err), PRISM_ERR_RANGE);
    assert_int_equal(err.line, 2 + RAY_MAX_DEPTH);
    assert_int_equal(err.col, 1);
    assert_null(s);
    free(text);
}

static void test_stray_semicolons_and_optional_separators(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR ";;\ncamera { fov = 30 position = (0,0,1) };\n"
                            "translate(0,0,0, sphere {});\n;");
    assert_int_equal(s->n_objects, 1);
    scene_free(s);
}

/* --------------------------------------------------- the course's scenes */

typedef struct {
    int standard_ok, standard_failed, student_failed, student_ok;
} sweep;

/* The course's extension exercises (area lights, tori, quadrics) parse
 * like the standard scenes now; secret.pathray (spot lights and a path
 * tracer) may still be refused, cleanly. */
static bool is_student(const char *rel) { return !strcmp(rel, "secret.pathray"); }

static void parse_tree(const char *root, const char *rel, sweep *sw)
{
    char dirpath[1024];
    snprintf(dirpath, sizeof dirpath, "%s/%s", root, rel);
    DIR *d = opendir(dirpath);
    assert_non_null(d);
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.')
            continue;
        char sub[1024], full[2048];
        snprintf(sub, sizeof sub, "%s%s", rel, e->d_name);
        snprintf(full, sizeof full, "%s/%s", root, sub);
        struct stat st;
        assert_int_equal(stat(full, &st), 0);
        if (S_ISDIR(st.st_mode)) {
            strcat(sub, "/");
            parse_tree(root, sub, sw);
            continue;
        }
        size_t n = strlen(sub);
        bool ray = n > 4 && !strcmp(sub + n - 4, ".ray");
        if (!ray && strcmp(sub, "secret.pathray") != 0)
            continue;
        prism_error err = {0};
        scene *s = NULL;
        prism_status status = ray_parse_file(full, &s, &err);
        if (ray && !is_student(sub)) {
            if (status != PRISM_OK) {
                print_error("%s:%d:%d: %s\n", err.file, err.line, err.col, err.msg);
                sw->standard_failed++;
            } else {
                sw->standard_ok++;
            }
        } else if (status != PRISM_OK) {
            /* A clean error: a message and a position in that file. */
            assert_true(err.msg[0] != '\0');
            assert_true(err.line > 0);
            assert_string_equal(err.file, full);
            sw->student_failed++;
        } else {
            sw->student_ok++;
        }
        scene_free(s);
    }
    closedir(d);
}

static void test_all_course_scenes_parse_and_student_ones_fail_cleanly(void **state)
{
    (void)state;
    const char *root = PRISM_SHARED_DIR "/scenes/sbt/scenes";
    struct stat st;
    if (stat(root, &st) != 0) {
        print_message("skipped: %s is absent\n", root);
        skip();
    }
    sweep sw = {0};
    parse_tree(root, "", &sw);
    print_message("standard: %d ok, %d failed; student: %d rejected, %d accepted\n", sw.standard_ok,
                  sw.standard_failed, sw.student_failed, sw.student_ok);
    assert_int_equal(sw.standard_failed, 0);
    assert_int_equal(sw.standard_ok, 77); /* 67 + 2 soft, 4 torus, 4 quad */
    assert_int_equal(sw.student_failed + sw.student_ok, 1);
}

/* area_light: a point light's fields plus bottom_radius; a disk facing
 * -y, which the scene also holds as a shadowless emitting disk object. */
static void test_area_light_fields_and_its_disk(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "area_light { bottom_radius = 0.5; position = (-1,4,-0.4); colour = (1,1,0.7)\n"
                            "  constant_attenuation_coeff = 0.25; linear_attenuation_coeff = 0.5;\n"
                            "  quadratic_attenuation_coeff = 0.125; }\n");
    assert_int_equal(s->n_lights, 1);
    const light *l = &s->lights[0];
    assert_int_equal(l->kind, LIGHT_AREA);
    assert_true(l->radius == 0.5 && l->position.y == 4 && l->color.b == 0.7);
    assert_true(l->atten_const == 0.25 && l->atten_linear == 0.5 && l->atten_quad == 0.125);
    assert_true(l->normal.x == 0 && l->normal.y == -1 && l->normal.z == 0);
    assert_int_equal(s->n_objects, 1);
    const object *o = &s->objects[0];
    assert_int_equal(o->kind, OBJ_DISK);
    assert_true(o->light_surface);
    assert_true(mat_of(s, 0)->color[MAT_KE].g == 1);
    /* The disk's rim point (1,0,0) lands at radius 0.5 in the plane y = 4. */
    vec3 rim = xf_point(&o->xf, v3(1, 0, 0)), n = v3_normalize(xf_normal(&o->xf, v3(0, 0, 1)));
    assert_true(fabs(rim.y - 4) < 1e-12 && fabs(hypot(rim.x + 1, rim.z + 0.4) - 0.5) < 1e-12);
    assert_true(fabs(n.y + 1) < 1e-12);
    scene_free(s);
    /* radius 0: a point light with no surface */
    s = parse_ok(HDR "area_light { position = (0,1,0); color = (1,1,1); }\n");
    assert_int_equal(s->n_objects, 0);
    assert_true(s->lights[0].radius == 0);
    scene_free(s);
    parse_fails_at(HDR "area_light { position = (0,1,0); color = (1,1,1); bottom_radius = -1; }\n", "-1",
                   PRISM_ERR_RANGE);
    parse_fails_at(HDR "area_light { color = (1,1,1); }\n", "}", PRISM_ERR_PARSE);
    parse_fails_at(HDR "area_light { position = (0,1,0); color = (1,1,1); height = 2; }\n", "height",
                   PRISM_ERR_PARSE);
}

/* quadric: the five pairs are A..J in reading order; no points, all 0. */
static void test_quadric_points_and_default(void **state)
{
    (void)state;
    scene *s = parse_ok(HDR "quadric { points = ((1,2),(3,4),(5,6),(7,8),(9,10)); }\n quadric {}\n"
                            "torus { material = { diffuse = (1,0,0); } }\n");
    assert_int_equal(s->n_objects, 3);
    assert_int_equal(s->objects[0].kind, OBJ_QUADRIC);
    for (int i = 0; i < 10; i++) {
        assert_true(s->objects[0].quadric[i] == i + 1);
        assert_true(s->objects[1].quadric[i] == 0);
    }
    assert_int_equal(s->objects[2].kind, OBJ_TORUS);
    assert_true(mat_of(s, 2)->color[MAT_KD].r == 1);
    scene_free(s);
    parse_fails_at(HDR "quadric { points = ((1,2),(3,4),(5,6),(7,8)); }\n", "); }", PRISM_ERR_PARSE);
    parse_fails_at(HDR "quadric { points = ((1,2),(3,4),(5,6),(7,8),(9,10,11)); }\n", "(9,10,11)", PRISM_ERR_PARSE);
    parse_fails_at(HDR "quadric { radius = 1; }\n", "radius", PRISM_ERR_PARSE);
    parse_fails_at(HDR "torus { capped = true; }\n", "capped", PRISM_ERR_PARSE);
}

static void test_course_scene_details(void **state)
{
    (void)state;
    const char *root = PRISM_SHARED_DIR "/scenes/sbt/scenes";
    struct stat st;
    if (stat(root, &st) != 0) {
        print_message("skipped: %s is absent\n", root);
        skip();
    }
    prism_error err = {0};
    scene *s = NULL;
    /* texture_box.ray: one square with diffuse = map("skin1.bmp") (256 x 256). */
    assert_int_equal(ray_parse_file(PRISM_SHARED_DIR "/scenes/sbt/scenes/texture_box.ray", &s, &err), PRISM_OK);
    assert_int_equal(s->n_objects, 1);
    assert_int_equal(s->objects[0].kind, OBJ_SQUARE);
    int t = mat_of(s, 0)->color_map[MAT_KD];
    assert_true(t >= 0);
    assert_int_equal(s->textures[t].width, 256);
    assert_int_equal(s->textures[t].height, 256);
    assert_true(mat_of(s, 0)->scalar[MAT_SHININESS] == 64);
    scene_free(s);
    /* polymesh/sier.ray: per-vertex materials on one mesh. */
    assert_int_equal(ray_parse_file(PRISM_SHARED_DIR "/scenes/sbt/scenes/polymesh/sier.ray", &s, &err), PRISM_OK);
    assert_int_equal(s->n_meshes, 1);
    assert_non_null(s->meshes[0]->vertex_material);
    scene_free(s);
}

static void test_scene_load_dispatches_ray_files(void **state)
{
    (void)state;
    const char *path = PRISM_SHARED_DIR "/scenes/sbt/scenes/simple/box.ray";
    struct stat st;
    if (stat(path, &st) != 0) {
        print_message("skipped: %s is absent\n", path);
        skip();
    }
    prism_error err = {0};
    prism_scene *s = NULL;
    assert_int_equal(prism_scene_load(path, &s, &err), PRISM_OK);
    assert_int_equal(s->n_objects, 1);
    prism_scene_free(s);
    /* A missing file is an I/O error naming the file. */
    memset(&err, 0, sizeof err);
    assert_int_equal(prism_scene_load("/nonexistent/x.ray", &s, &err), PRISM_ERR_IO);
    assert_null(s);
    assert_string_equal(err.file, "/nonexistent/x.ray");
}

/* A trimesh of n points (plain decimals), n-2 fan faces, normals and
 * texture coordinates, with sep between list items and between a tuple's
 * numbers, and every odd_every-th item (odd_every > 0) written for the
 * general path only: after a comment, its numbers with an exponent (the
 * same values: both paths round correctly). */
static char *grid_mesh_text(int n, const char *sep, int odd_every)
{
    size_t cap = (size_t)n * 400 + 1000, len = 0;
    char *t = malloc(cap);
    assert_non_null(t);
#define ADD(...) (len += (size_t)snprintf(t + len, cap - len, __VA_ARGS__))
    ADD(HDR "trimesh {\n points = (");
    for (int i = 0; i < n; i++) {
        const char *comma = i ? "," : "", *gap = i ? sep : "";
        if (odd_every > 0 && i % odd_every == odd_every - 1)
            ADD("%s%s/* odd */(%d%02de-2,%s%d5e-1,%s-%d125e-3)", comma, gap, i % 7, i % 100, sep, i / 7, sep, i % 3);
        else
            ADD("%s%s(%d.%02d,%s%d.5,%s-%d.125)", comma, gap, i % 7, i % 100, sep, i / 7, sep, i % 3);
    }
    ADD(");\n faces = (");
    for (int i = 1; i + 1 < n; i++) {
        const char *comma = i > 1 ? "," : "", *gap = i > 1 ? sep : "";
        if (odd_every > 0 && i % odd_every == 0)
            ADD("%s%s// odd\n(0,%s%de0,%s%d)", comma, gap, sep, i, sep, i + 1);
        else
            ADD("%s%s(0,%s%d,%s%d)", comma, gap, sep, i, sep, i + 1);
    }
    ADD(");\n normals = (");
    for (int i = 0; i < n; i++)
        ADD("%s%s(0,%s%s,%s0)", i ? "," : "", i ? sep : "", sep,
            odd_every > 0 && i % odd_every == 1 ? "10e-1" : "1", sep);
    ADD(");\n texcoords = (");
    for (int i = 0; i < n; i++)
        ADD("%s%s(%d.5,%s%s)", i ? "," : "", i ? sep : "", i % 5, sep,
            odd_every > 0 && i % odd_every == 2 ? "/* odd */0.5" : "0.5");
    ADD(");\n}\n");
#undef ADD
    assert_true(len < cap);
    return t;
}

/* The lists' fast path (runs of plain items read straight from the source)
 * gives the mesh the general path gives: the same floats and indices whether
 * the items are plain, spread over lines, or broken by items only the
 * general path reads. */
static void test_trimesh_lists_read_the_same_in_any_layout(void **state)
{
    (void)state;
    const int n = 300;
    const char *seps[] = {"", " ", "\n  ", " \t\r\n"};
    scene *ref = NULL;
    for (int k = 0; k < 8; k++) {
        char *text = grid_mesh_text(n, seps[k % 4], k < 4 ? 0 : 2 + k);
        scene *s = parse_ok(text);
        free(text);
        assert_int_equal(s->n_meshes, 1);
        const mesh *m = s->meshes[0];
        assert_int_equal(m->n_vertices, n);
        assert_true(m->n_triangles > (size_t)n / 2); /* degenerate ones dropped */
        assert_non_null(m->normals);
        assert_non_null(m->uvs);
        if (!ref) {
            ref = s;
            assert_true(m->positions[3 * 5] == 5.05f && m->positions[3 * 9 + 1] == 1.5f);
            continue;
        }
        const mesh *r = ref->meshes[0];
        assert_memory_equal(m->positions, r->positions, 3 * m->n_vertices * sizeof(float));
        assert_memory_equal(m->indices, r->indices, 3 * m->n_triangles * sizeof(uint32_t));
        assert_memory_equal(m->normals, r->normals, 3 * m->n_vertices * sizeof(float));
        assert_memory_equal(m->uvs, r->uvs, 2 * m->n_vertices * sizeof(float));
        scene_free(s);
    }
    scene_free(ref);
}

/* Errors after long runs of plain items keep the general path's place and
 * message: the run stops before the item it cannot take. */
static void test_trimesh_errors_inside_long_lists_keep_their_place(void **state)
{
    (void)state;
    char *plain = malloc(20000);
    assert_non_null(plain);
    size_t len = 0;
    for (int i = 0; i < 200; i++)
        len += (size_t)snprintf(plain + len, 20000 - len, "%s(%d.5,%d.25,-1.0)%s", i ? "," : "", i, i % 9,
                                i % 40 == 39 ? "\n" : " ");
    struct {
        const char *bad, *marker;
        prism_status code;
    } cases[] = {
        {",(7,8)", "(7,8)", PRISM_ERR_PARSE},                         /* too few numbers */
        {",(1,2,3,4)", "(1,2,3,4)", PRISM_ERR_PARSE},                 /* too many */
        {",(20000000000000.0,0,0)", "(20000000000000.0", PRISM_ERR_RANGE}, /* beyond the mesh range */
        {" (4,5,6)", "(4,5,6)", PRISM_ERR_PARSE},                     /* no ',' */
        {",(4,5,x)", "x)", PRISM_ERR_PARSE},                          /* not a number */
        {",(4,5,1-2)", "1-2", PRISM_ERR_PARSE},                       /* a number the course reads otherwise */
        {",\n\n  (4,,6)", ",6)", PRISM_ERR_PARSE},                    /* lines after the run */
    };
    char text[24000];
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        snprintf(text, sizeof text, HDR "trimesh {\n points = (%s%s,(0,0,0));\n faces = ((0,1,2));\n}\n", plain,
                 cases[c].bad);
        parse_fails_at(text, cases[c].marker, cases[c].code);
    }
    /* Faces: a negative and a fractional index after a run, and an early end. */
    char faces[8000];
    len = 0;
    for (int i = 0; i < 150; i++)
        len += (size_t)snprintf(faces + len, sizeof faces - len, "%s(0,%d,%d)%s", i ? "," : "", i % 3 + 1, i % 3 + 2,
                                i % 50 == 49 ? "\n" : "");
    const char *points = "points = ((0,0,0),(1,0,0),(0,1,0),(1,1,0),(2,2,0));";
    snprintf(text, sizeof text, HDR "trimesh { %s\n faces = (%s,(0,-1,2)); }\n", points, faces);
    parse_fails_at(text, "-1", PRISM_ERR_RANGE);
    snprintf(text, sizeof text, HDR "trimesh { %s\n faces = (%s,(0,1.5,2)); }\n", points, faces);
    parse_fails_at(text, "1.5", PRISM_ERR_RANGE);
    snprintf(text, sizeof text, HDR "trimesh { %s\n faces = (%s,(0,1)); }\n", points, faces);
    parse_fails_at(text, "(0,1))", PRISM_ERR_PARSE);
    snprintf(text, sizeof text, HDR "trimesh { %s\n faces = (%s,(0,1,9)); }\n", points, faces);
    parse_fails_at(text, "9)", PRISM_ERR_RANGE);
    snprintf(text, sizeof text, HDR "trimesh { %s\n faces = (%s,", points, faces);
    size_t end = strlen(text);
    int line = 1;
    for (size_t i = 0; i < end; i++)
        line += text[i] == '\n';
    prism_error err = {0};
    scene *s = NULL;
    assert_int_not_equal(ray_parse_string(text, "inline.ray", &s, &err), PRISM_OK);
    assert_int_equal(err.line, line);
    free(plain);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_camera_fields_are_stored_raw),
        cmocka_unit_test(test_camera_without_fov_leaves_fov_unset_and_defaults),
        cmocka_unit_test(test_camera_viewdir_without_updir_fails_at_brace),
        cmocka_unit_test(test_camera_several_blocks_write_one_camera),
        cmocka_unit_test(test_point_light_attenuation_defaults_to_0_0_1),
        cmocka_unit_test(test_directional_light_direction_is_normalized),
        cmocka_unit_test(test_ambient_lights_add_up),
        cmocka_unit_test(test_point_light_without_position_fails_at_brace),
        cmocka_unit_test(test_point_light_repeated_color_fails_at_second),
        cmocka_unit_test(test_material_default_inherits_and_objects_override),
        cmocka_unit_test(test_material_base_defaults_are_course_values),
        cmocka_unit_test(test_named_material_reference_gets_the_named_block),
        cmocka_unit_test(test_unknown_material_name_fails_at_name),
        cmocka_unit_test(test_unknown_material_field_fails_at_field),
        cmocka_unit_test(test_group_material_applies_inside_group_only),
        cmocka_unit_test(test_prism_optics_fields_parse),
        cmocka_unit_test(test_shading_model_follows_fresnel_unless_named),
        cmocka_unit_test(test_bad_fresnel_value_fails_at_value),
        cmocka_unit_test(test_translate_of_scale_scales_first),
        cmocka_unit_test(test_scale_with_three_factors),
        cmocka_unit_test(test_rotate_angle_is_radians_about_normalized_axis),
        cmocka_unit_test(test_transform_rows_are_matrix_rows),
        cmocka_unit_test(test_transform_projective_row_fails),
        cmocka_unit_test(test_singular_scale_fails_at_keyword),
        cmocka_unit_test(test_cone_fields_and_radius_clamp),
        cmocka_unit_test(test_object_names_are_accepted_and_ignored),
        cmocka_unit_test(test_trimesh_quad_is_fan_triangulated_faces_before_points),
        cmocka_unit_test(test_trimesh_degenerate_triangles_are_dropped),
        cmocka_unit_test(test_trimesh_index_out_of_range_fails_at_index),
        cmocka_unit_test(test_trimesh_negative_index_fails_at_index),
        cmocka_unit_test(test_trimesh_fractional_index_fails),
        cmocka_unit_test(test_trimesh_face_with_two_indices_fails_at_paren),
        cmocka_unit_test(test_trimesh_gennormals_averages_face_normals),
        cmocka_unit_test(test_trimesh_gennormals_weights_faces_equally),
        cmocka_unit_test(test_trimesh_normals_and_texcoords_one_per_point),
        cmocka_unit_test(test_trimesh_normal_count_mismatch_fails_at_list),
        cmocka_unit_test(test_trimesh_vertex_materials_inherit_mesh_material),
        cmocka_unit_test(test_trimesh_all_degenerate_adds_no_object),
        cmocka_unit_test(test_trimesh_file_mesh_loads_relative_to_scene),
        cmocka_unit_test(test_trimesh_file_and_points_fails),
        cmocka_unit_test(test_comments_of_both_kinds_are_skipped),
        cmocka_unit_test(test_numbers_lex_like_the_course),
        cmocka_unit_test(test_number_1_minus_2_is_rejected),
        cmocka_unit_test(test_infinite_number_is_rejected),
        cmocka_unit_test(test_unknown_keyword_fails_at_keyword),
        cmocka_unit_test(test_wrong_tuple_arity_fails_at_paren),
        cmocka_unit_test(test_wrong_header_is_not_a_scene),
        cmocka_unit_test(test_unterminated_comment_fails_at_opening),
        cmocka_unit_test(test_unterminated_string_fails_at_quote),
        cmocka_unit_test(test_early_end_of_file_fails_at_end),
        cmocka_unit_test(test_trimesh_lists_read_the_same_in_any_layout),
        cmocka_unit_test(test_trimesh_errors_inside_long_lists_keep_their_place),
        cmocka_unit_test(test_unreadable_texture_fails_at_file_name),
        cmocka_unit_test(test_deep_nesting_is_capped_without_crash),
        cmocka_unit_test(test_stray_semicolons_and_optional_separators),
        cmocka_unit_test(test_all_course_scenes_parse_and_student_ones_fail_cleanly),
        cmocka_unit_test(test_area_light_fields_and_its_disk),
        cmocka_unit_test(test_quadric_points_and_default),
        cmocka_unit_test(test_course_scene_details),
        cmocka_unit_test(test_scene_load_dispatches_ray_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

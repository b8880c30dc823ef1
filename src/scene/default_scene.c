/* default_scene.c - the built-in scene: Whitted's 1980 picture recreated
 * (T. Whitted, "An Improved Illumination Model for Shaded Display", CACM
 * 23(6)): a red and yellow checkerboard floor, a glass sphere in front of a
 * mirror sphere, one point light, a sky-blue background. scenes/whitted.ray
 * is the same scene in the .ray format. */
#include <math.h>
#include <stdlib.h>

#include "scene.h"

static int add_checker(scene *s)
{
    texture t = {0};
    t.kind = TEX_CHECKER;
    t.even = rgb_make(0.85, 0.10, 0.05); /* red */
    t.odd = rgb_make(0.95, 0.85, 0.10);  /* yellow */
    t.checks_per_unit = 16;              /* the floor square is 16 x 24 units: checks of one unit */
    return scene_add_texture(s, &t);
}

prism_status prism_scene_create_default(prism_scene **out, prism_error *err)
{
    *out = NULL;
    scene *s = scene_create();
    if (!s)
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory");
    s->camera.position = v3(0, 1.6, 6.5);
    s->camera.look = v3_normalize(v3(0, -0.17, -1));
    s->camera.up = v3_normalize(v3_cross(v3_cross(s->camera.look, v3(0, 1, 0)), s->camera.look));
    s->camera.fov_deg = 40;
    s->camera.aspect = 4.0 / 3.0;
    s->background = rgb_make(0.40, 0.65, 0.95);
    s->ambient = rgb_gray(0.12);

    light sun = {0};
    sun.kind = LIGHT_POINT;
    sun.position = v3(4, 9, 7);
    sun.color = rgb_gray(1.0);
    sun.atten_const = 1; /* no falloff: one light, as in Whitted's picture */
    int ok = scene_add_light(s, &sun) >= 0;

    int checker = add_checker(s);
    material floor = material_default();
    floor.color[MAT_KA] = rgb_gray(1);
    floor.color[MAT_KD] = rgb_gray(0.8);
    floor.color_map[MAT_KD] = checker;
    floor.color_map[MAT_KA] = checker;
    material mirror = material_default();
    mirror.color[MAT_KD] = rgb_gray(0.05);
    mirror.color[MAT_KA] = rgb_gray(0.05);
    mirror.color[MAT_KS] = rgb_gray(0.6);
    mirror.scalar[MAT_SHININESS] = 80;
    mirror.color[MAT_KR] = rgb_gray(0.85);
    material glass = material_default();
    glass.color[MAT_KS] = rgb_gray(0.7);
    glass.scalar[MAT_SHININESS] = 120;
    glass.color[MAT_KT] = rgb_make(0.80, 0.86, 0.90); /* transmittance per unit length */
    glass.scalar[MAT_INDEX] = 1.5;
    glass.model = SHADING_PHYSICAL;
    glass.fresnel = FRESNEL_EXACT;
    int m_floor = scene_add_material(s, &floor), m_mirror = scene_add_material(s, &mirror),
        m_glass = scene_add_material(s, &glass);
    ok = ok && checker >= 0 && m_floor >= 0 && m_mirror >= 0 && m_glass >= 0;

    /* Floor: the unit square (z = 0) turned to face +y, 16 x 24 units. */
    object o = {0};
    o.kind = OBJ_SQUARE;
    o.material = (uint32_t)m_floor;
    transform rot = xf_rotate(v3(1, 0, 0), -M_PI / 2), scl = xf_scale(v3(16, 24, 1)),
              mov = xf_translate(v3(0, 0, -4));
    transform t = xf_compose(&rot, &scl);
    o.xf = xf_compose(&mov, &t);
    ok = ok && scene_add_object(s, &o) >= 0;

    o.kind = OBJ_SPHERE;
    o.material = (uint32_t)m_mirror;
    transform c1 = xf_translate(v3(0.9, 1.0, -1.4)), r1 = xf_scale(v3(1.0, 1.0, 1.0));
    o.xf = xf_compose(&c1, &r1);
    ok = ok && scene_add_object(s, &o) >= 0;

    o.material = (uint32_t)m_glass;
    transform c2 = xf_translate(v3(-0.75, 1.05, 1.1)), r2 = xf_scale(v3(0.8, 0.8, 0.8));
    o.xf = xf_compose(&c2, &r2);
    ok = ok && scene_add_object(s, &o) >= 0;

    if (!ok) {
        scene_free(s);
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory");
    }
    prism_status st = scene_prepare(s, err);
    if (st != PRISM_OK) {
        scene_free(s);
        return st;
    }
    *out = s;
    return PRISM_OK;
}

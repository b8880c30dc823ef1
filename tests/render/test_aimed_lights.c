/* test_aimed_lights.c - spot_light and beam_light (render/lights.h,
 * scene/ray_parser_lights.c): the fields parse into the light and bad ones
 * fail at their position; a spot lights the inside of its cone at the point
 * light's strength, nothing outside, and its soft edge in between; a beam
 * lights only the points in front of its aperture and is invisible; the
 * photons each light emits carry, on average, exactly its power. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>

#include <cmocka.h>

#include "render/lights.h"
#include "render/sampler.h"
#include "scene/ray_parser.h"

#define HEAD "SBT-raytracer 1.0\n"

static scene *parse_ok(const char *text)
{
    prism_error err = {0};
    scene *s = NULL;
    if (ray_parse_string(text, "inline.ray", &s, &err) != PRISM_OK)
        fail_msg("%d:%d: %s", err.line, err.col, err.msg);
    return s;
}

static void parse_fails_at(const char *text, const char *marker)
{
    prism_error err = {0};
    scene *s = NULL;
    assert_int_not_equal(ray_parse_string(text, "inline.ray", &s, &err), PRISM_OK);
    assert_null(s);
    const char *at = strstr(text, marker);
    assert_non_null(at);
    int line = 1, col = 1;
    for (const char *p = text; p < at; p++)
        *p == '\n' ? (line++, col = 1) : col++;
    if (err.line != line || err.col != col)
        fail_msg("error at %d:%d (%s), wanted %d:%d", err.line, err.col, err.msg, line, col);
    assert_non_null(strstr(err.msg, "expected"));
}

static void test_spot_and_beam_fields_parse(void **state)
{
    (void)state;
    scene *s = parse_ok(HEAD "spot_light { position = (0, 0, 5); direction = (0, 0, -2); color = (1, 2, 3);\n"
                             "  angle = 30; falloff = 10; quadratic_attenuation_coeff = 0.5; }\n"
                             "beam_light { position = (1, 0, 0); direction = (0, 3, 0); color = (4, 4, 4);"
                             " radius = 0.25; }\n"
                             "beam_light { position = (0, 0, 0); direction = (1, 0, 0); color = (1, 1, 1);"
                             " slit = (0.5, 0.02); slit_direction = (1, 0, 1); }\n");
    assert_int_equal(s->n_lights, 3);
    const light *sp = &s->lights[0], *b = &s->lights[1], *sl = &s->lights[2];
    assert_int_equal(sp->kind, LIGHT_SPOT);
    assert_float_equal(sp->direction.z, -1, 1e-12);
    assert_float_equal(sp->cos_outer, cos(30 * M_PI / 180), 1e-12);
    assert_float_equal(sp->cos_inner, cos(20 * M_PI / 180), 1e-12);
    assert_float_equal(sp->atten_quad, 0.5, 0);
    assert_float_equal(sp->color.b, 3, 0);
    assert_int_equal(b->kind, LIGHT_BEAM);
    assert_float_equal(b->beam_radius, 0.25, 0);
    assert_float_equal(b->direction.y, 1, 1e-12);
    assert_int_equal(sl->kind, LIGHT_BEAM);
    assert_float_equal(sl->beam_radius, 0, 0);
    assert_float_equal(sl->slit_w, 0.5, 0);
    assert_float_equal(sl->slit_h, 0.02, 0);
    /* slit_direction made perpendicular to the beam: (0, 0, 1) */
    assert_float_equal(sl->slit_u.x, 0, 1e-12);
    assert_float_equal(sl->slit_u.z, 1, 1e-12);
    scene_free(s);
}

static void test_bad_aimed_lights_fail_at_their_position(void **state)
{
    (void)state;
    parse_fails_at(HEAD "spot_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); angle = 95; }",
                   "95");
    parse_fails_at(HEAD "spot_light { position = (0,0,0); direction = (0,0,0); color = (1,1,1); angle = 9; }",
                   "(0,0,0); color");
    parse_fails_at(HEAD "spot_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); }", "}");
    parse_fails_at(HEAD "spot_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); angle = 9;"
                        " panel_distance = 1; }",
                   "panel_distance");
    parse_fails_at(HEAD "beam_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); }", "}");
    parse_fails_at(HEAD "beam_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); radius = 1;"
                        " slit = (1, 1); }",
                   "}");
    parse_fails_at(HEAD "beam_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); radius = -1; }",
                   "-1");
    parse_fails_at(HEAD "beam_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); slit = (1, 0); }",
                   "slit");
    parse_fails_at(HEAD "beam_light { position = (0,0,0); direction = (0,0,1); color = (1,1,1); radius = 1;"
                        " radius = 2; }",
                   "radius = 2");
}

static light spot(double angle_deg, double falloff_deg)
{
    light l;
    memset(&l, 0, sizeof l);
    l.kind = LIGHT_SPOT;
    l.color = rgb_gray(1);
    l.position = v3(0, 0, 0);
    l.direction = v3(0, 0, -1);
    l.atten_quad = 1;
    l.cos_outer = cos(angle_deg * M_PI / 180);
    l.cos_inner = cos((angle_deg - falloff_deg) * M_PI / 180);
    return l;
}

/* Light arriving at the point at angle theta (degrees) off the axis, 2 away. */
static double spot_at(const light *l, double theta_deg)
{
    double t = theta_deg * M_PI / 180;
    vec3 to;
    double f;
    if (!light_incident(l, v3(2 * sin(t), 0, -2 * cos(t)), &to, &f))
        return 0;
    assert_float_equal(v3_dot(to, v3(-sin(t), 0, cos(t))), 1, 1e-12); /* towards the light */
    return f;
}

static void test_spot_lights_its_cone_with_a_soft_edge(void **state)
{
    (void)state;
    light l = spot(30, 10);
    assert_float_equal(spot_at(&l, 0), 0.25, 1e-12); /* 1/d^2 at d = 2, as a point light */
    assert_float_equal(spot_at(&l, 19.9), 0.25, 1e-12);
    assert_float_equal(spot_at(&l, 30.1), 0, 0);
    double mid = spot_at(&l, 25);
    assert_true(mid > 0.02 && mid < 0.23);
    assert_true(spot_at(&l, 22) > spot_at(&l, 28)); /* falls across the edge */
    /* a light behind the spot's back gets nothing */
    vec3 to;
    double f;
    assert_false(light_incident(&l, v3(0, 0, 2), &to, &f));
    /* the distance a shadow ray may travel: to the light */
    assert_float_equal(light_shadow_distance(&l, v3(0, 0, -3), v3(0, 0, 1)), 3, 1e-12);
}

static void test_beam_lights_only_its_prism_of_light(void **state)
{
    (void)state;
    light b;
    memset(&b, 0, sizeof b);
    b.kind = LIGHT_BEAM;
    b.color = rgb_gray(1);
    b.position = v3(0, 0, 0);
    b.direction = v3(1, 0, 0);
    b.beam_radius = 0.5;
    vec3 to;
    double f;
    assert_true(light_incident(&b, v3(10, 0.49, 0), &to, &f));
    assert_float_equal(f, 1, 0);
    assert_float_equal(to.x, -1, 0);
    assert_false(light_incident(&b, v3(10, 0.51, 0), &to, &f)); /* outside the radius */
    assert_false(light_incident(&b, v3(-1, 0, 0), &to, &f));    /* behind the aperture */
    assert_float_equal(light_shadow_distance(&b, v3(10, 0.2, 0), to), 10, 1e-12);
    /* a slit 1 wide along z and 0.1 across */
    b.beam_radius = 0, b.slit_w = 1, b.slit_h = 0.1, b.slit_u = v3(0, 0, 1);
    assert_true(light_incident(&b, v3(3, 0.04, 0.49), &to, &f));
    assert_false(light_incident(&b, v3(3, 0.06, 0), &to, &f));
    assert_false(light_incident(&b, v3(3, 0, 0.51), &to, &f));
}

/* The mean photon weight is 1 (so photons carry light_power on average),
 * and every photon leaves in a direction the light sends light. */
static void test_photons_carry_each_lights_power(void **state)
{
    (void)state;
    light_bounds bounds = {v3(0, 0, 0), 2};
    light ls[3];
    ls[0] = spot(40, 15);
    ls[1] = spot(10, 0);
    memset(&ls[2], 0, sizeof ls[2]);
    ls[2].kind = LIGHT_BEAM, ls[2].direction = v3(0, 0, -1), ls[2].slit_w = 2, ls[2].slit_h = 0.5;
    ls[2].slit_u = v3(1, 0, 0), ls[2].position = v3(0, 0, 3);
    for (int k = 0; k < 3; k++) {
        double sum = 0;
        const int N = 200000;
        for (int i = 0; i < N; i++) {
            double u[4] = {sample_1d(i, 0, 0), sample_1d(i, 0, 1), sample_1d(i, 0, 2), sample_1d(i, 0, 3)};
            double w;
            ray r = light_emit(&ls[k], &bounds, u, &w);
            sum += w;
            if (ls[k].kind == LIGHT_SPOT)
                assert_true(v3_dot(r.dir, ls[k].direction) >= ls[k].cos_outer - 1e-12);
            else
                assert_true(fabs(r.org.x) <= 1 && fabs(r.org.y) <= 0.25 && r.dir.z == -1);
        }
        assert_float_equal(sum / N, 1, 0.005);
    }
    /* the spot's power: 2 pi times the profile's integral over the cosine */
    light l = spot(40, 15);
    double integral = 0;
    const int steps = 100000;
    for (int i = 0; i < steps; i++) {
        double c = l.cos_outer + (i + 0.5) * (1 - l.cos_outer) / steps;
        integral += light_spot_profile(&l, c) * (1 - l.cos_outer) / steps;
    }
    assert_float_equal(light_power(&l, &bounds), 2 * M_PI * integral, 1e-6);
    assert_float_equal(light_power(&ls[2], &bounds), 1.0, 1e-12);
}

/* The point light, inline in lights.h: the unit direction to it and the
 * course's attenuation, against the formula; nothing at its own position. */
static void test_point_light_direction_and_attenuation(void **state)
{
    (void)state;
    const double atten[3][3] = {{1, 0, 0}, {0.25, 0.5, 0.125}, {0, 0, 1}};
    for (int a = 0; a < 3; a++) {
        light l;
        memset(&l, 0, sizeof l);
        l.kind = LIGHT_POINT;
        l.position = v3(1, 2, -3);
        l.atten_const = atten[a][0], l.atten_linear = atten[a][1], l.atten_quad = atten[a][2];
        for (int i = 0; i < 2000; i++) {
            vec3 p = v3(sample_1d(i, 0, 0) * 20 - 10, sample_1d(i, 0, 1) * 20 - 10, sample_1d(i, 0, 2) * 20 - 10);
            vec3 to;
            double f;
            assert_true(light_incident(&l, p, &to, &f));
            double d = v3_length(v3_sub(l.position, p));
            double denom = l.atten_const + l.atten_linear * d + l.atten_quad * d * d;
            assert_float_equal(f, denom > 1 ? 1 / denom : 1, 1e-15);
            assert_float_equal(v3_dot(to, v3_scale(v3_sub(l.position, p), 1 / d)), 1, 1e-12);
            assert_float_equal(v3_length(to), 1, 1e-12);
            assert_float_equal(light_shadow_distance(&l, p, to), d, 1e-12 * d);
        }
        vec3 to;
        double f;
        assert_false(light_incident(&l, l.position, &to, &f));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_point_light_direction_and_attenuation),
        cmocka_unit_test(test_spot_and_beam_fields_parse),
        cmocka_unit_test(test_bad_aimed_lights_fail_at_their_position),
        cmocka_unit_test(test_spot_lights_its_cone_with_a_soft_edge),
        cmocka_unit_test(test_beam_lights_only_its_prism_of_light),
        cmocka_unit_test(test_photons_carry_each_lights_power),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

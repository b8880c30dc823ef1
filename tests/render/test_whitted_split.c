/* test_whitted_split.c - reflection/transmission weights per Fresnel mode
 * (optics/interface.h), and the recursion's depth limit and weight cut-off. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cmocka.h>

#include "render/whitted.h"

/* Clear glass with kr 0.3, absorbing along the path (kt 1 at the surface). */
static surface_optics glass(fresnel_mode mode)
{
    surface_optics o = {mode, rgb_gray(0.3), rgb_gray(1), true};
    return o;
}

static void test_fresnel_modes_split_energy_exactly(void **state)
{
    (void)state;
    fresnel_mode modes[2] = {FRESNEL_SCHLICK, FRESNEL_EXACT};
    for (int k = 0; k < 2; k++) {
        surface_optics m = glass(modes[k]);
        for (int i = 0; i <= 90; i++) {
            double c = cos(i * M_PI / 180);
            rgb wr, wt;
            whitted_split(&m, c, 1.0, 1.5, false, &wr, &wt);
            assert_true(wr.r + wt.r == 1.0); /* exactly: wt is computed as 1 - F */
            whitted_split(&m, c, 1.5, 1.0, false, &wr, &wt);
            assert_true(wr.g + wt.g == 1.0);
        }
    }
}

static void test_exact_fresnel_at_normal_incidence_reflects_4_percent(void **state)
{
    (void)state;
    surface_optics m = glass(FRESNEL_EXACT);
    rgb wr, wt;
    whitted_split(&m, 1.0, 1.0, 1.5, false, &wr, &wt);
    assert_float_equal(wr.r, 0.04, 1e-12); /* ((1.5-1)/(1.5+1))^2 */
}

static void test_total_internal_reflection_sends_everything_to_reflection(void **state)
{
    (void)state;
    surface_optics m = glass(FRESNEL_EXACT);
    rgb wr, wt;
    whitted_split(&m, 0.2, 1.5, 1.0, true, &wr, &wt);
    assert_float_equal(wr.r, 1, 0);
    assert_float_equal(wt.r, 0, 0);
    m = glass(FRESNEL_NONE);
    whitted_split(&m, 0.2, 1.5, 1.0, true, &wr, &wt);
    assert_float_equal(wr.r, 1.3, 1e-15); /* kr + the kt that could not leave */
    assert_float_equal(wt.r, 0, 0);
}

static void test_constant_mode_uses_kr_and_kt(void **state)
{
    (void)state;
    surface_optics m = glass(FRESNEL_NONE);
    m.kt = rgb_make(0.2, 0.4, 0.6); /* transmission = surface: kt at the crossing */
    rgb wr, wt;
    whitted_split(&m, 0.5, 1.0, 1.5, false, &wr, &wt);
    assert_float_equal(wr.b, 0.3, 0);
    assert_float_equal(wt.b, 0.6, 0);
}

/* Two parallel mirrors facing each other: the depth limit and the weight
 * cut-off bound the number of bounces. */
static void test_depth_limit_and_weight_cutoff_bound_recursion(void **state)
{
    (void)state;
    scene *s = scene_create();
    material mirror = material_default();
    mirror.color[MAT_KR] = rgb_gray(0.5);
    mirror.color[MAT_KE] = rgb_gray(1); /* each bounce adds its emission, weighted */
    int mm = scene_add_material(s, &mirror);
    for (int k = 0; k < 2; k++) {
        object o = {0};
        o.kind = OBJ_PLANE;
        transform mv = xf_translate(v3(0, 0, k ? 1 : -1));
        o.xf = mv;
        o.material = (uint32_t)mm;
        scene_add_object(s, &o);
    }
    prism_error err = {0};
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    trace_stats st = {0};
    whitted w = {s, 3, 0, &st, 16, 0.5, NULL, false, {0}, false, false, NULL, false, 0, false};
    ray r = ray_make(v3(0, 0, 0), v3(0, 0, 1));
    rgb L = whitted_radiance(&w, &r, 0, rgb_gray(1), -1);
    /* depth 3: 1 + 0.5 + 0.25 + 0.125 */
    assert_float_equal(L.r, 1.875, 1e-12);
    /* weight cut-off 0.2: the 0.125 generation is not traced */
    w.max_depth = 10;
    w.min_weight = 0.2;
    L = whitted_radiance(&w, &r, 0, rgb_gray(1), -1);
    assert_float_equal(L.r, 1.75, 1e-12);
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fresnel_modes_split_energy_exactly),
        cmocka_unit_test(test_exact_fresnel_at_normal_incidence_reflects_4_percent),
        cmocka_unit_test(test_total_internal_reflection_sends_everything_to_reflection),
        cmocka_unit_test(test_constant_mode_uses_kr_and_kt),
        cmocka_unit_test(test_depth_limit_and_weight_cutoff_bound_recursion),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_caustics.c - photons through glass against optics (render/
 * photon_trace.h, render/sppm.h): the flux a glass slab lets through is the
 * Fresnel transmission of its two faces with the internal reflections the
 * depth limit allows; a glass sphere brings a collimated beam to its paraxial
 * focus n r / (2 (n - 1)) from its centre; and a caustic render gives the
 * same bytes on 1 and 2 threads. The Fresnel reflectance here is written out
 * from Born & Wolf, not taken from optics/fresnel.c. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "render/photon_trace.h"
#include "render/sppm.h"

/* Unpolarised reflectance of a dielectric interface from index n1 into n2 at
 * incidence angle theta (radians): the mean of Rs and Rp; 1 past TIR. */
static double reflectance(double theta, double n1, double n2)
{
    double s = n1 / n2 * sin(theta);
    if (s >= 1)
        return 1;
    double ci = cos(theta), ct = sqrt(1 - s * s);
    double rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
    double rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
    return 0.5 * (rs * rs + rp * rp);
}

static void prepare(scene *s)
{
    prism_error err = {0};
    if (scene_prepare(s, &err) != PRISM_OK)
        fail_msg("%s", err.msg);
}

static int add(scene *s, object_kind kind, transform xf, const material *m, bool capped)
{
    object o;
    memset(&o, 0, sizeof o);
    o.kind = kind;
    o.xf = xf;
    o.capped = capped;
    int mid = scene_add_material(s, m);
    assert_true(mid >= 0);
    o.material = (uint32_t)mid;
    return scene_add_object(s, &o);
}

static transform place(vec3 at, vec3 size)
{
    transform t = xf_translate(at), k = xf_scale(size);
    return xf_compose(&t, &k);
}

static material glass(double n)
{
    material m = material_default();
    m.color[MAT_KT] = rgb_gray(1);
    m.scalar[MAT_INDEX] = n;
    m.fresnel = FRESNEL_EXACT;
    return m;
}

static material white_diffuse(void)
{
    material m = material_default();
    m.color[MAT_KD] = rgb_gray(1);
    return m;
}

/* Sum of stored photon power (red channel) over the photons of a pass. */
static double trace_pass(const scene *s, int depth, uint64_t n, photon_list *out)
{
    photon_source ps;
    assert_true(photon_source_init(&ps, s, depth));
    assert_true(photon_trace_range(&ps, 0, 0, n, n, out, NULL));
    photon_source_free(&ps);
    double sum = 0;
    for (size_t i = 0; i < out->n; i++)
        sum += out->v[i].power[0];
    return sum;
}

/* A point light of intensity 1 at height 2 above a glass slab (a capped
 * cylinder, radius 50, 0.2 thick) over a white floor. Through the slab the
 * floor gets, per direction at angle theta, T = (1 - R)^2 sum_k R^(2k), k
 * internal round trips, as many as the depth limit lets reach the floor
 * (the floor is hit on bounce 2 + 2k). Expected flux: 2 pi int T sin. */
static void test_slab_passes_fresnel_transmission_of_both_faces(void **state)
{
    (void)state;
    const double n = 1.5, radius = 50, height = 2;
    for (int depth = 2; depth <= 6; depth += 4) {
        scene *s = scene_create();
        material g = glass(n), w = white_diffuse();
        add(s, OBJ_CYLINDER, place(v3(0, 0, -0.2), v3(radius, radius, 0.2)), &g, true);
        add(s, OBJ_SQUARE, place(v3(0, 0, -1), v3(4 * radius, 4 * radius, 1)), &w, false);
        light l;
        memset(&l, 0, sizeof l);
        l.kind = LIGHT_POINT;
        l.color = rgb_gray(1);
        l.position = v3(0, 0, height);
        l.atten_quad = 1; /* f = 1/d^2: photons keep their power (d > 1 everywhere here) */
        scene_add_light(s, &l);
        prepare(s);
        const uint64_t N = 400000;
        photon_list pl = {0};
        double flux = trace_pass(s, depth, N, &pl) / (double)N;
        int round_trips = (depth - 2) / 2;
        double theta_max = atan(radius / height), expected = 0;
        const int steps = 20000;
        for (int i = 0; i < steps; i++) {
            double th = (i + 0.5) * theta_max / steps;
            double R = reflectance(th, 1, n), T = 0;
            for (int k = 0; k <= round_trips; k++)
                T += (1 - R) * (1 - R) * pow(R, 2 * k);
            expected += 2 * M_PI * T * sin(th) * theta_max / steps;
        }
        printf("slab, depth %d: flux under the slab %.5f, Fresnel %.5f (%+.3f%%), %zu photons stored\n", depth, flux,
               expected, 100 * (flux / expected - 1), pl.n);
        assert_true(fabs(flux / expected - 1) < 0.01);
        photon_list_free(&pl);
        scene_free(s);
    }
}

/* Flux per emitted photon, stored by N photons of the scene's one light;
 * aimed at the mirrors and glass (the default) or sent everywhere. */
static double flux_per_photon(const scene *s, uint64_t n, bool aimed, double *stored_share)
{
    photon_source ps;
    assert_true(photon_source_init(&ps, s, 5));
    if (!aimed)
        ps.n_targets = 0;
    photon_list pl = {0};
    assert_true(photon_trace_range(&ps, 0, 0, n, n, &pl, NULL));
    double sum = 0;
    for (size_t i = 0; i < pl.n; i++)
        sum += pl.v[i].power[0];
    *stored_share = (double)pl.n / (double)n;
    photon_list_free(&pl);
    photon_source_free(&ps);
    return sum / (double)n;
}

/* Photons aimed at the bounding spheres of the mirrors and glass carry the
 * same flux to the floor as photons sent over the light's whole emission:
 * a glass ball and a mirror ball whose cones from the light overlap, under
 * a point light, a spot light and a directional light. The aimed photons
 * (200000) all head for the balls; of the unaimed (3000000, 10000000 from
 * the directional light) fewer reach them. */
static void test_aimed_photons_carry_the_same_flux(void **state)
{
    (void)state;
    for (int kind = 0; kind < 3; kind++) {
        scene *s = scene_create();
        material g = glass(1.5), w = white_diffuse(), mirror = material_default();
        mirror.color[MAT_KR] = rgb_gray(0.9);
        add(s, OBJ_SPHERE, place(v3(0, 0, 1), v3(1, 1, 1)), &g, false);
        add(s, OBJ_SPHERE, place(v3(2.5, 0, 0.7), v3(0.7, 0.7, 0.7)), &mirror, false);
        add(s, OBJ_SQUARE, place(v3(0, 0, 0), v3(40, 40, 1)), &w, false);
        light l;
        memset(&l, 0, sizeof l);
        l.color = rgb_gray(1);
        l.atten_quad = 1;
        l.position = v3(-3, 0, 4);
        if (kind == 0)
            l.kind = LIGHT_POINT;
        if (kind == 1) {
            l.kind = LIGHT_SPOT;
            l.direction = v3_normalize(v3(4, 0, -3.2));
            l.cos_inner = cos(15 * M_PI / 180), l.cos_outer = cos(30 * M_PI / 180);
        }
        if (kind == 2)
            l.kind = LIGHT_DIRECTIONAL, l.direction = v3_normalize(v3(0.6, 0.1, -1));
        scene_add_light(s, &l);
        prepare(s);
        double share_aimed, share_all;
        double aimed = flux_per_photon(s, 200000, true, &share_aimed);
        double all = flux_per_photon(s, kind == 2 ? 10000000 : 3000000, false, &share_all);
        const char *name[] = {"point", "spot", "directional"};
        printf("%s light: flux per photon aimed %.6f (%.1f%% stored), everywhere %.6f (%.2f%% stored): %+.2f%%\n",
               name[kind], aimed, 100 * share_aimed, all, 100 * share_all, 100 * (aimed / all - 1));
        assert_true(share_aimed > 1.5 * share_all);
        assert_true(fabs(aimed / all - 1) < 0.03);
        scene_free(s);
    }
}

/* A collimated beam (radius 0.05) along -z into a glass sphere of radius 1:
 * the power within 1e-4 of the axis, over planes z = -d, peaks at the
 * paraxial focus d = n r / (2 (n - 1)) (the beam's rim focuses 0.07%
 * short of it: spherical aberration). Away from the focus the spot widens
 * by about d/30 per unit, so the peak is resolved to a few 1e-3. */
static void test_sphere_focuses_beam_at_paraxial_focus(void **state)
{
    (void)state;
    const double n = 1.5, r = 1, f = n * r / (2 * (n - 1)), rho = 1e-4;
    double best_d = 0, best = -1;
    for (double d = 1.40; d <= 1.60 + 1e-9; d += 0.005) {
        scene *s = scene_create();
        material g = glass(n), w = white_diffuse();
        add(s, OBJ_SPHERE, place(v3(0, 0, 0), v3(r, r, r)), &g, false);
        add(s, OBJ_SQUARE, place(v3(0, 0, -d), v3(10, 10, 1)), &w, false);
        light l;
        memset(&l, 0, sizeof l);
        l.kind = LIGHT_BEAM;
        l.color = rgb_gray(1);
        l.position = v3(0, 0, 5);
        l.direction = v3(0, 0, -1);
        l.beam_radius = 0.05;
        scene_add_light(s, &l);
        prepare(s);
        photon_list pl = {0};
        trace_pass(s, 5, 20000, &pl);
        double on_axis = 0;
        for (size_t i = 0; i < pl.n; i++) {
            const photon *p = &pl.v[i];
            if (p->p[0] * p->p[0] + p->p[1] * p->p[1] < rho * rho && fabs(p->p[2] + d) < 1e-6)
                on_axis += p->power[0];
        }
        if (on_axis > best)
            best = on_axis, best_d = d;
        photon_list_free(&pl);
        scene_free(s);
    }
    printf("sphere: brightest on the axis at %.3f from the centre, paraxial focus %.3f (%+.2f%%)\n", best_d, f,
           100 * (best_d / f - 1));
    assert_true(fabs(best_d / f - 1) < 0.02);
}

/* The photons of a pass, and a caustic render, do not depend on the
 * number of threads. */
static void test_caustics_same_bytes_on_any_thread_count(void **state)
{
    (void)state;
    scene *s = scene_create();
    material g = glass(1.5), w = white_diffuse();
    add(s, OBJ_SPHERE, place(v3(0, 0, 1), v3(1, 1, 1)), &g, false);
    add(s, OBJ_SQUARE, place(v3(0, 0, 0), v3(20, 20, 1)), &w, false);
    light l;
    memset(&l, 0, sizeof l);
    l.kind = LIGHT_POINT;
    l.color = rgb_gray(20);
    l.position = v3(0, 2, 4);
    l.atten_quad = 1;
    scene_add_light(s, &l);
    s->camera.position = v3(0, -5, 3);
    s->camera.look = v3_normalize(v3(0, 5, -2.5));
    s->camera.up = v3(0, 0, 1);
    s->camera.fov_deg = 40;
    s->camera.aspect = 4.0 / 3;
    prepare(s);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 64, opt.height = 48;
    opt.caustics = 1, opt.photons = 30000, opt.passes = 3;
    prism_image *img[2];
    prism_error err = {0};
    for (int t = 0; t < 2; t++) {
        opt.n_threads = t + 1;
        assert_int_equal(prism_render(s, &opt, &img[t], &err), PRISM_OK);
    }
    assert_memory_equal(img[0]->pixels, img[1]->pixels, sizeof(float) * 3 * 64 * 48);
    /* and the caustic is there: the focus is brighter than any lit floor */
    opt.caustics = 0;
    prism_image *plain;
    assert_int_equal(prism_render(s, &opt, &plain, &err), PRISM_OK);
    float max_on = 0, max_off = 0;
    for (size_t i = 0; i < 64 * 48 * 3; i++) {
        max_on = fmaxf(max_on, img[0]->pixels[i]);
        max_off = fmaxf(max_off, plain->pixels[i]);
    }
    printf("brightest pixel: %.3f with caustics, %.3f without\n", max_on, max_off);
    assert_true(max_on > 2 * max_off);
    prism_image_free(plain);
    prism_image_free(img[0]);
    prism_image_free(img[1]);
    scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_slab_passes_fresnel_transmission_of_both_faces),
        cmocka_unit_test(test_sphere_focuses_beam_at_paraxial_focus),
        cmocka_unit_test(test_aimed_photons_carry_the_same_flux),
        cmocka_unit_test(test_caustics_same_bytes_on_any_thread_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_rain.c - rain as a medium (render/medium.h, scene/rain.h): the transmittance of a
 * slab against exp(-tau), optical depth 0 against no rain at all, and a rendered bow read
 * off the image (pinhole camera, known sun direction) against a prediction made here from
 * geometric optics alone: the Fresnel equations, the deviation of each order as a function
 * of the impact parameter, and the sun's disk, integrated without the tabulation code. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "optics/dispersion.h"
#include "optics/spectrum.h"
#include "render/camera.h"
#include "render/medium.h"
#include "render/whitted.h"
#include "scene/ray_parser.h"
#include "scene/scene.h"

#define DEG (M_PI / 180.0)

static scene *parse_ok(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "rain.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

static prism_image *render(const scene *s, int w, int h, int spp, int spectral)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = spp, opt.spectral = spectral;
    opt.n_threads = 2;
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    return img;
}

/* ---- transmittance ---- */

/* An emissive wall seen through a slab 10 units thick, straight on and at 30 degrees. */
static const char *slab_scene(char *buf, size_t n, double tau, bool with_rain)
{
    char rain[256] = "";
    if (with_rain)
        snprintf(rain, sizeof rain,
                 "rain { min = (-100,-100,-30); max = (100,100,-20); optical_depth = %.17g; index = 1.333; }\n", tau);
    snprintf(buf, n,
             "SBT-raytracer 1.0\n"
             "camera { position = (0,0,0); viewdir = (0,0,-1); updir = (0,1,0); fov = 90; }\n"
             "directional_light { direction = (0,0,-1); color = (1,1,1); }\n"
             "%s"
             "translate(0,0,-50, scale(1000, square { material = { emissive = (0.5,0.25,0.125); }; }));\n",
             rain);
    return buf;
}

/* Radiance along one ray with the sun behind the wall (it lights no drop the ray sees:
 * its rays from the drops towards the sun are blocked by the wall). */
static rgb radiance(const scene *s, vec3 dir)
{
    whitted w = {.s = s, .max_depth = 5, .min_weight = 0, .n_wavelengths = 16, .lambda_jitter = 0.5};
    ray r = ray_make(v3(0, 0, 0), v3_normalize(dir));
    return whitted_radiance(&w, &r, 0, rgb_gray(1), -1);
}

static void test_slab_keeps_exp_minus_tau_of_the_background(void **state)
{
    (void)state;
    char buf[1024];
    const double taus[] = {0.1, 0.7, 3};
    for (size_t i = 0; i < 3; i++) {
        scene *s = parse_ok(slab_scene(buf, sizeof buf, taus[i], true));
        /* The sun shines from behind the wall, so only extinction is seen. */
        s->lights[0].direction = v3(0, 0, 1);
        rgb a = radiance(s, v3(0, 0, -1));
        rgb b = radiance(s, v3(0, sin(30 * DEG), -cos(30 * DEG)));
        double want_a = exp(-taus[i]), want_b = exp(-taus[i] / cos(30 * DEG));
        print_message("tau %.1f: straight %.9f (exp %.9f), at 30 deg %.9f (%.9f)\n", taus[i], a.r / 0.5, want_a,
                      b.r / 0.5, want_b);
        assert_true(fabs(a.r - 0.5 * want_a) < 1e-6 && fabs(a.g - 0.25 * want_a) < 1e-6);
        assert_true(fabs(b.r - 0.5 * want_b) < 1e-6 && fabs(b.b - 0.125 * want_b) < 1e-6);
        ray shadow = ray_make(v3(0, 0, 0), v3(0, 0, -1));
        assert_true(fabs(medium_transmittance(s, &shadow, INFINITY) - want_a) < 1e-12);
        assert_true(medium_transmittance(s, &shadow, 15) == 1); /* stops before the slab */
        scene_free(s);
    }
}

static void test_zero_optical_depth_changes_no_pixel(void **state)
{
    (void)state;
    char buf[1024];
    scene *dry = parse_ok(slab_scene(buf, sizeof buf, 0, false));
    scene *wet = parse_ok(slab_scene(buf, sizeof buf, 0, true));
    prism_image *a = render(dry, 48, 32, 4, 0), *b = render(wet, 48, 32, 4, 0);
    assert_memory_equal(a->pixels, b->pixels, sizeof(float) * 3 * 48 * 32);
    /* ... while a little rain does change them. */
    scene *damp = parse_ok(slab_scene(buf, sizeof buf, 0.01, true));
    prism_image *c = render(damp, 48, 32, 4, 0);
    assert_memory_not_equal(a->pixels, c->pixels, sizeof(float) * 3 * 48 * 32);
    prism_image_free(a);
    prism_image_free(b);
    prism_image_free(c);
    scene_free(dry);
    scene_free(wet);
    scene_free(damp);
}

/* ---- the rendered bow ---- */

/* The camera looks up the meridian through the antisolar point (straight ahead, -z, where
 * the sun's light goes), 46 degrees above it, fov 24 degrees: rows cover 34..58 degrees
 * from the antisolar point at 0.05 degrees per row. */
#define BOW_W 4
#define BOW_H 480
#define LOOK_DEG 46.0
#define FOV_DEG 24.0
#define SUN_RADIUS_DEG 0.27

static scene *bow_scene(const char *drops)
{
    char buf[1024];
    snprintf(buf, sizeof buf,
             "SBT-raytracer 1.0\n"
             "camera { position = (0,0,0); viewdir = (0,%.17g,%.17g); updir = (0,%.17g,%.17g); fov = %g;"
             " aspectratio = %.17g; }\n"
             "directional_light { direction = (0,0,-1); color = (1,1,1); angular_radius = %g; }\n"
             "rain { min = (-500,-10,-200); max = (500,500,-100); optical_depth = 0.05; %s }\n",
             sin(LOOK_DEG * DEG), -cos(LOOK_DEG * DEG), cos(LOOK_DEG * DEG), sin(LOOK_DEG * DEG), FOV_DEG,
             (double)BOW_W / BOW_H, SUN_RADIUS_DEG, drops);
    return parse_ok(buf);
}

/* Angle from the antisolar point of each row's centre ray (the camera's own rays). */
static void row_angles(const scene *s, double *angle)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = BOW_W, opt.height = BOW_H;
    camera cam = camera_make(&s->camera, &opt);
    for (int y = 0; y < BOW_H; y++) {
        ray r = camera_ray(&cam, 0.5, (BOW_H - 1 - y + 0.5) / BOW_H);
        angle[y] = acos(fmax(-1, fmin(1, -v3_normalize(r.dir).z)));
    }
}

/* Row profile of one channel, averaged over the columns. */
static void profile(const prism_image *img, int c, double *out)
{
    for (int y = 0; y < BOW_H; y++) {
        double s = 0;
        for (int x = 0; x < BOW_W; x++)
            s += img->pixels[3 * ((size_t)y * BOW_W + x) + c];
        out[y] = s / BOW_W;
    }
}

/* Where f peaks over the samples whose angle is in [lo, hi]: the best sample refined by a
 * parabola through it and its neighbours. */
static double peak_angle(const double *f, const double *angle, int n, double lo, double hi)
{
    int best = -1;
    for (int i = 1; i + 1 < n; i++)
        if (angle[i] >= lo && angle[i] <= hi && (best < 0 || f[i] > f[best]))
            best = i;
    assert_true(best > 0);
    double a = f[best - 1], b = f[best], c = f[best + 1];
    double den = a - 2 * b + c, off = den < 0 ? 0.5 * (a - c) / den : 0;
    return angle[best] + off * (angle[best + 1] - angle[best - 1]) / 2;
}

/* The prediction. Power of order p leaving at impact parameter b (Fresnel, s and p): */
static double order_fraction(double n, int p, double b)
{
    double ci = sqrt(fmax(0, 1 - b * b)), st = b / n, ct = sqrt(1 - st * st);
    double rs = (ci - n * ct) / (ci + n * ct), rp = (n * ci - ct) / (n * ci + ct);
    double R[2] = {rs * rs, rp * rp}, f = 0;
    for (int k = 0; k < 2; k++)
        f += p == 0 ? R[k] : (1 - R[k]) * (1 - R[k]) * pow(R[k], p - 1);
    return f / 2;
}

/* Angle from the antisolar point (pi - scattering angle) of order p at impact parameter b. */
static double bow_angle(double n, int p, double b)
{
    double ti = asin(b), tt = asin(b / n);
    double D = p == 0 ? M_PI - 2 * ti : 2 * (ti - tt) + (p - 1) * (M_PI - 2 * tt);
    double t = fmod(D, 2 * M_PI);
    return M_PI - (t > M_PI ? 2 * M_PI - t : t);
}

/* Predicted single-scattering profile (arbitrary units) at angles a[0..n) from the
 * antisolar point, one wavelength: each impact-parameter step's power is spread over the
 * sun disk's profile across the scattering direction, 2 sqrt(r^2 - x^2)/(pi r^2), and
 * divided by the solid angle 2 pi sin(angle) per unit angle. Orders 0..4. */
static void predict(double n, const double *a, int na, double *out)
{
    const double r = SUN_RADIUS_DEG * DEG, a0 = a[0], da = (a[na - 1] - a[0]) / (na - 1);
    memset(out, 0, (size_t)na * sizeof *out);
    const int NB = 40000;
    for (int p = 0; p <= 4; p++)
        for (int j = 0; j < NB; j++) {
            double u0 = (double)j / NB, u1 = (double)(j + 1) / NB, b = sqrt(0.5 * (u0 + u1));
            double w = order_fraction(n, p, b) * (u1 - u0), c = bow_angle(n, p, b);
            int i0 = (int)ceil((c - r - a0) / da), i1 = (int)floor((c + r - a0) / da);
            for (int i = i0 < 0 ? 0 : i0; i <= i1 && i < na; i++) {
                double x = a[i] - c;
                out[i] += w * 2 * sqrt(fmax(0, r * r - x * x)) / (M_PI * r * r);
            }
        }
    for (int i = 0; i < na; i++)
        out[i] /= 2 * M_PI * sin(a[i]);
}

/* Channel profiles over a fine grid of angles for water, through the same colour
 * conversion as the renderer's (optics/spectrum.h), with the sun's white as a spectrum. */
#define NA 1201 /* 34..58 deg in 0.02 deg */
#define NL 40
static void predicted_channels(const dispersion *d, double *angle, double *red, double *blue, double *green)
{
    double lambda[NL], *prof = malloc(sizeof(double) * NA * NL), spike[NL] = {0};
    for (int i = 0; i < NA; i++)
        angle[i] = (34 + 0.02 * i) * DEG;
    for (int k = 0; k < NL; k++)
        lambda[k] = PRISM_LAMBDA_MIN + (k + 0.5) * (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / NL;
    for (int k = 0; k < NL; k++)
        predict(dispersion_index(d, lambda[k]), angle, NA, prof + (size_t)k * NA);
    memset(red, 0, sizeof(double) * NA), memset(green, 0, sizeof(double) * NA), memset(blue, 0, sizeof(double) * NA);
    for (int k = 0; k < NL; k++) {
        spike[k] = rgb_to_spectrum(rgb_gray(1), lambda[k], SPECTRUM_ILLUMINANT);
        rgb basis = spectrum_bundle_to_rgb(lambda, spike, NL);
        spike[k] = 0;
        for (int i = 0; i < NA; i++) {
            red[i] += basis.r * prof[(size_t)k * NA + i];
            green[i] += basis.g * prof[(size_t)k * NA + i];
            blue[i] += basis.b * prof[(size_t)k * NA + i];
        }
    }
    free(prof);
}

static double mean_over(const double *f, const double *angle, int n, double lo, double hi)
{
    double s = 0;
    int m = 0;
    for (int i = 0; i < n; i++)
        if (angle[i] >= lo * DEG && angle[i] <= hi * DEG)
            s += f[i], m++;
    return s / m;
}

static void check_bow(const prism_image *img, const scene *s, const char *what)
{
    double angle[BOW_H], red[BOW_H], green[BOW_H], blue[BOW_H];
    row_angles(s, angle);
    profile(img, 0, red), profile(img, 1, green), profile(img, 2, blue);
    static double pa[NA], pr[NA], pg[NA], pb[NA];
    dispersion water;
    assert_true(dispersion_from_glass("water", &water));
    predicted_channels(&water, pa, pr, pb, pg);
    struct { const char *name; double lo, hi; } bows[2] = {{"primary", 38, 45}, {"secondary", 48, 56}};
    double got[2][2], want[2][2];
    for (int k = 0; k < 2; k++) {
        got[k][0] = peak_angle(red, angle, BOW_H, bows[k].lo * DEG, bows[k].hi * DEG) / DEG;
        got[k][1] = peak_angle(blue, angle, BOW_H, bows[k].lo * DEG, bows[k].hi * DEG) / DEG;
        want[k][0] = peak_angle(pr, pa, NA, bows[k].lo * DEG, bows[k].hi * DEG) / DEG;
        want[k][1] = peak_angle(pb, pa, NA, bows[k].lo * DEG, bows[k].hi * DEG) / DEG;
        print_message("%s, %s bow: red peak %.3f deg (predicted %.3f), blue %.3f (%.3f)\n", what, bows[k].name,
                      got[k][0], want[k][0], got[k][1], want[k][1]);
        assert_true(fabs(got[k][0] - want[k][0]) < 0.1);
        assert_true(fabs(got[k][1] - want[k][1]) < 0.1);
    }
    /* Colour order: red outside blue in the primary, inside it in the secondary. */
    assert_true(got[0][0] > got[0][1] + 0.5);
    assert_true(got[1][0] < got[1][1] - 0.5);
    /* Alexander's dark band: darker than inside the primary and outside the secondary. */
    double inside = mean_over(green, angle, BOW_H, 35, 39), band = mean_over(green, angle, BOW_H, 44, 49),
           outside = mean_over(green, angle, BOW_H, 54, 57);
    print_message("%s: green inside the primary %.5f, dark band %.5f, outside the secondary %.5f\n", what, inside, band,
                  outside);
    assert_true(band < 0.5 * inside && band < 0.8 * outside);
}

static void test_rendered_bow_matches_geometric_optics(void **state)
{
    (void)state;
    scene *s = bow_scene("glass = water;");
    prism_image *img = render(s, BOW_W, BOW_H, 1, 0);
    check_bow(img, s, "RGB");
    prism_image_free(img);
    /* Traced spectrally from the eye (each wavelength through droplet_phase_eval). */
    img = render(s, BOW_W, BOW_H, 16, 1);
    check_bow(img, s, "spectral");
    prism_image_free(img);
    scene_free(s);
}

static void test_non_dispersive_drops_make_one_bow_angle(void **state)
{
    (void)state;
    scene *s = bow_scene("index = 1.333;");
    prism_image *img = render(s, BOW_W, BOW_H, 1, 0);
    double angle[BOW_H], red[BOW_H], blue[BOW_H];
    row_angles(s, angle);
    profile(img, 0, red), profile(img, 2, blue);
    for (int k = 0; k < 2; k++) {
        double lo = (k ? 48 : 38) * DEG, hi = (k ? 56 : 45) * DEG;
        double r = peak_angle(red, angle, BOW_H, lo, hi), b = peak_angle(blue, angle, BOW_H, lo, hi);
        print_message("n = 1.333: bow %d red peak %.4f deg, blue %.4f deg\n", k + 1, r / DEG, b / DEG);
        assert_true(fabs(r - b) < 0.005 * DEG);
    }
    prism_image_free(img);
    scene_free(s);
}

/* The README's scene (scenes/rainbow.ray) at a small size: its bows and dark band where the
 * scene's own camera and sun put them, read over the sky (rays above the hills). */
static void test_readme_scene_shows_both_bows_and_the_dark_band(void **state)
{
    (void)state;
    prism_scene *ps = NULL;
    prism_error err = {0};
    if (prism_scene_load(PRISM_SOURCE_DIR "/scenes/rainbow.ray", &ps, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    const scene *s = ps;
    assert_true(s->n_media == 1 && s->n_lights == 1);
    const int W = 192, H = 108;
    prism_image *img = render(s, W, H, 1, 0);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = W, opt.height = H; /* the rendered image's camera */
    camera cam = camera_make(&s->camera, &opt);
    vec3 anti = s->lights[0].direction; /* where the sunlight goes: the antisolar point */
    double sum[4] = {0}, red[2] = {0}, blue[2] = {0};
    int n[4] = {0};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            ray r = camera_ray(&cam, (x + 0.5) / W, (H - 1 - y + 0.5) / H);
            vec3 d = v3_normalize(r.dir);
            if (d.y < 0.15) /* hills and ground */
                continue;
            double a = acos(fmax(-1, fmin(1, v3_dot(d, anti)))) / DEG;
            const float *px = img->pixels + 3 * ((size_t)y * W + x);
            int band = a < 38 ? 0 : a > 44 && a < 49 ? 1 : a > 54 ? 2 : a > 40 && a < 43 ? 3 : -1;
            if (band >= 0)
                sum[band] += px[1], n[band]++;
            /* outer and inner halves of the primary, for its colour order */
            int half = a > 41.4 && a < 42.6 ? 0 : a > 40.2 && a < 41.4 ? 1 : -1;
            if (half >= 0)
                red[half] += px[0], blue[half] += px[2];
        }
    for (int k = 0; k < 4; k++)
        assert_true(n[k] > 20);
    double inside = sum[0] / n[0], band = sum[1] / n[1], outside = sum[2] / n[2], bow = sum[3] / n[3];
    print_message("scenes/rainbow.ray, green: inside %.4f, primary %.4f, dark band %.4f, outside %.4f\n", inside, bow,
                  band, outside);
    assert_true(bow > inside && inside > band && outside > band);
    /* Red outside, blue inside the primary. */
    assert_true(red[0] / blue[0] > red[1] / blue[1]);
    prism_image_free(img);
    prism_scene_free(ps);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_slab_keeps_exp_minus_tau_of_the_background),
        cmocka_unit_test(test_zero_optical_depth_changes_no_pixel),
        cmocka_unit_test(test_rendered_bow_matches_geometric_optics),
        cmocka_unit_test(test_non_dispersive_drops_make_one_bow_angle),
        cmocka_unit_test(test_readme_scene_shows_both_bows_and_the_dark_band),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

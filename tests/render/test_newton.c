/* test_newton.c - scenes/newton.ray, Newton's prism with caustics: where
 * 450, 550 and 650 nm land on the screen, against a ray traced through the
 * prism's faces by Snell's law in this test (its own vector form, the
 * catalogue's SF11 index): the deviation angles agree within 0.1 degree,
 * and red is deviated least. Measured twice: from the photon map (the
 * photons within 1.5 nm of each wavelength), and from the rendered image.
 * On the image the slit's width (0.03) blurs each wavelength over ~30 nm of
 * its neighbours, so a hue read off the band cannot place one to 0.1
 * degree; instead the scene's beam is rendered once per wavelength with its
 * photons confined to a 4 nm band (sppm_config's internal band, documented
 * in docs/caustics.md), and the band's position is the centroid of the
 * flux the screen's pixels show. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

#include <cmocka.h>

#include "optics/dispersion.h"
#include "render/camera.h"
#include "render/photon_trace.h"
#include "render/sppm.h"

typedef struct {
    double x, y;
} v2;

static v2 sub2(v2 a, v2 b) { return (v2){a.x - b.x, a.y - b.y}; }
static double dot2(v2 a, v2 b) { return a.x * b.x + a.y * b.y; }
static double cross2(v2 a, v2 b) { return a.x * b.y - a.y * b.x; }

/* Snell in vector form: d unit, n unit against d, from n1 into n2. */
static v2 snell(v2 d, v2 n, double n1, double n2)
{
    double c = -dot2(d, n), eta = n1 / n2, k = 1 - eta * eta * (1 - c * c);
    assert_true(k >= 0);
    double f = eta * c - sqrt(k);
    return (v2){eta * d.x + f * n.x, eta * d.y + f * n.y};
}

/* Where the ray o + t d first crosses one of the triangle's edges (other
 * than `skip`), with that edge's outward normal. */
static int cross_edge(const v2 tri[3], v2 o, v2 d, int skip, v2 *at, v2 *normal)
{
    v2 centre = {(tri[0].x + tri[1].x + tri[2].x) / 3, (tri[0].y + tri[1].y + tri[2].y) / 3};
    double best = INFINITY;
    int edge = -1;
    for (int e = 0; e < 3; e++) {
        if (e == skip)
            continue;
        v2 a = tri[e], b = tri[(e + 1) % 3], ab = sub2(b, a);
        double den = cross2(d, ab);
        if (fabs(den) < 1e-12)
            continue;
        double t = cross2(sub2(a, o), ab) / den, u = cross2(sub2(a, o), d) / den;
        if (t > 1e-9 && u >= 0 && u <= 1 && t < best) {
            best = t, edge = e;
            *at = (v2){o.x + t * d.x, o.y + t * d.y};
            double len = sqrt(dot2(ab, ab));
            v2 n = {ab.y / len, -ab.x / len};
            if (dot2(n, sub2(a, centre)) < 0)
                n = (v2){-n.x, -n.y};
            *normal = n;
        }
    }
    return edge;
}

/* The scene's geometry as the test reads it. */
typedef struct {
    prism_scene *s;
    const light *beam;
    v2 tri[3];
    double x_screen; /* the screen's front face, x = x_screen */
    dispersion sf11;
} newton_scene;

static void load_newton(newton_scene *ns)
{
    prism_scene *s;
    prism_error err = {0};
    if (prism_scene_load(PRISM_SOURCE_DIR "/scenes/newton.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    const light *beam = NULL;
    for (size_t i = 0; i < s->n_lights; i++)
        if (s->lights[i].kind == LIGHT_BEAM)
            beam = &s->lights[i];
    assert_non_null(beam);
    assert_true(fabs(beam->direction.z) < 1e-12); /* the beam is level: the optics are in the xy plane */
    /* The prism's section (its mesh's first three points, at the floor) and
     * the screen's front face (the box after the floor and wall). */
    const object *prism = NULL, *screen = NULL;
    for (size_t i = 0; i < s->n_objects; i++) {
        if (s->objects[i].kind == OBJ_MESH)
            prism = &s->objects[i];
        if (s->objects[i].kind == OBJ_BOX)
            screen = &s->objects[i];
    }
    assert_non_null(prism);
    assert_non_null(screen);
    const mesh *m = s->meshes[prism->mesh];
    v2 tri[3];
    for (int k = 0; k < 3; k++) {
        vec3 p = xf_point(&prism->xf, v3(m->positions[3 * k], m->positions[3 * k + 1], m->positions[3 * k + 2]));
        tri[k] = (v2){p.x, p.y};
    }
    double x_screen = screen->xf.fwd.m[0][3] - 0.5 * screen->xf.fwd.m[0][0];
    assert_true(dispersion_from_glass("SF11", &ns->sf11));
    ns->s = s, ns->beam = beam, ns->x_screen = x_screen;
    for (int k = 0; k < 3; k++)
        ns->tri[k] = tri[k];
}

/* Snell: the beam's central ray at lambda through the two faces it meets;
 * its deviation (degrees), exit point and direction. */
static double snell_deviation(const newton_scene *ns, double lambda, v2 *exit_at, v2 *exit_dir)
{
    double n = dispersion_index(&ns->sf11, lambda);
    v2 d0 = {ns->beam->direction.x, ns->beam->direction.y};
    v2 at1, n1, at2, n2, o = {ns->beam->position.x, ns->beam->position.y};
    int e1 = cross_edge(ns->tri, o, d0, -1, &at1, &n1);
    assert_true(e1 >= 0);
    v2 inside = snell(d0, n1, 1, n);
    int e2 = cross_edge(ns->tri, at1, inside, e1, &at2, &n2);
    assert_true(e2 >= 0);
    v2 out = snell(inside, (v2){-n2.x, -n2.y}, n, 1);
    *exit_at = at2, *exit_dir = out;
    return acos(dot2(out, d0)) * 180 / M_PI;
}

/* The deviation of the ray from the exit point to (x_screen, y). */
static double deviation_to(const newton_scene *ns, v2 exit_at, double y)
{
    v2 d0 = {ns->beam->direction.x, ns->beam->direction.y};
    v2 seen = {ns->x_screen - exit_at.x, y - exit_at.y};
    return acos(dot2(seen, d0) / sqrt(dot2(seen, seen))) * 180 / M_PI;
}

static void test_bands_land_where_snell_sends_them(void **state)
{
    (void)state;
    newton_scene ns;
    load_newton(&ns);
    prism_scene *s = ns.s;
    double x_screen = ns.x_screen;
    dispersion sf11 = ns.sf11;

    photon_source ps;
    assert_true(photon_source_init(&ps, s, 5));
    const uint64_t N = 400000;
    photon_list pl = {0};
    assert_true(photon_trace_range(&ps, 0, 0, N, N, &pl, NULL));
    photon_source_free(&ps);

    const double lambdas[3] = {450, 550, 650};
    double deviation[3];
    for (int b = 0; b < 3; b++) {
        double n = dispersion_index(&sf11, lambdas[b]);
        v2 at2, out;
        double want = snell_deviation(&ns, lambdas[b], &at2, &out);
        double y_want = at2.y + (x_screen - at2.x) / out.x * out.y;
        /* The photons of this band on the screen: their mean landing point. */
        double sum_y = 0, count = 0;
        for (size_t i = 0; i < pl.n; i++) {
            const photon *p = &pl.v[i];
            if (fabs(p->p[0] - x_screen) < 1e-4 && fabs(p->lambda - lambdas[b]) <= 1.5)
                sum_y += p->p[1], count++;
        }
        assert_true(count > 100);
        double got = deviation_to(&ns, at2, sum_y / count);
        deviation[b] = got;
        printf("%3.0f nm: n = %.5f, %5.0f photons, deviation %.4f deg (Snell %.4f, %+.4f), screen y %.4f (Snell "
               "%.4f)\n",
               lambdas[b], n, count, got, want, got - want, sum_y / count, y_want);
        assert_true(fabs(got - want) < 0.1);
    }
    assert_true(deviation[2] < deviation[1] && deviation[1] < deviation[0]); /* red least */
    photon_list_free(&pl);
    prism_scene_free(s);
}

/* Where the camera ray through image point (x, y) in [0,1]^2 meets the
 * screen's plane. */
static vec3 on_screen(const camera *cam, const newton_scene *ns, double x, double y)
{
    ray r = camera_ray(cam, x, y);
    double t = (ns->x_screen - r.org.x) / r.dir.x;
    return v3_madd(r.org, r.dir, t);
}

/* The image at the scene's 1280x720, rendered as its README command does
 * but for the region around the spectrum (x 300..620, y 180..400) and the
 * caustic part alone (the Whitted image does not see the beam), with the
 * room lamp taken out so only the beam's photons are left. For each
 * wavelength its photons are confined to lambda +- 2 nm; each pixel's flux
 * is its brightness times its footprint's area on the screen (the corners'
 * rays meet the screen's plane), and the band's place is the flux-weighted
 * mean height of the footprints over the pixels brighter than 5% of the
 * brightest. */
static void test_bands_in_the_image_land_where_snell_sends_them(void **state)
{
    (void)state;
    newton_scene ns;
    load_newton(&ns);
    prism_scene *s = ns.s;
    size_t kept = 0;
    for (size_t i = 0; i < s->n_lights; i++)
        if (s->lights[i].kind == LIGHT_BEAM)
            s->lights[kept++] = s->lights[i];
    s->n_lights = kept;
    const light *beam = &s->lights[0];
    ns.beam = beam;

    enum { W = 1280, H = 720, X0 = 300, Y0 = 180, X1 = 620, Y1 = 400 };
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = W, opt.height = H;
    opt.caustics = 1, opt.photons = 100000, opt.passes = 4;
    camera cam = camera_make(&s->camera, &opt);
    const double lambdas[3] = {450, 550, 650};
    double deviation[3];
    for (int b = 0; b < 3; b++) {
        sppm_config cfg = SPPM_CONFIG_DEFAULT;
        cfg.lambda_lo = lambdas[b] - 2, cfg.lambda_hi = lambdas[b] + 2;
        prism_image *img = prism_image_create(X1 - X0, Y1 - Y0);
        assert_non_null(img);
        prism_error err = {0};
        assert_int_equal(sppm_render_config(s, &opt, &cfg, X0, Y0, X1, Y1, 0, img, NULL, &err), PRISM_OK);
        double peak = 0;
        for (int i = 0; i < (X1 - X0) * (Y1 - Y0); i++) {
            const float *c = img->pixels + 3 * i;
            peak = fmax(peak, (double)c[0] + c[1] + c[2]);
        }
        assert_true(peak > 0);
        double sum_w = 0, sum_wy = 0;
        int lit = 0;
        for (int py = Y0; py < Y1; py++)
            for (int px = X0; px < X1; px++) {
                const float *c = img->pixels + 3 * ((size_t)(py - Y0) * (X1 - X0) + (px - X0));
                double v = (double)c[0] + c[1] + c[2];
                if (v < 0.05 * peak)
                    continue;
                /* the pixel's footprint, from its corners (image y runs up) */
                double x0 = (double)px / W, x1 = (double)(px + 1) / W;
                double y0 = (double)(H - 1 - py) / H, y1 = (double)(H - py) / H;
                vec3 a = on_screen(&cam, &ns, x0, y0), bq = on_screen(&cam, &ns, x1, y0);
                vec3 cq = on_screen(&cam, &ns, x1, y1), d = on_screen(&cam, &ns, x0, y1);
                double area = 0.5 * fabs((cq.y - a.y) * (d.z - bq.z) - (cq.z - a.z) * (d.y - bq.y));
                vec3 mid = on_screen(&cam, &ns, (px + 0.5) / W, (H - 1 - py + 0.5) / H);
                sum_w += v * area, sum_wy += v * area * mid.y;
                lit++;
            }
        prism_image_free(img);
        assert_true(lit > 50);
        double y_got = sum_wy / sum_w;
        v2 at2, out;
        double want = snell_deviation(&ns, lambdas[b], &at2, &out);
        double y_want = at2.y + (ns.x_screen - at2.x) / out.x * out.y;
        double got = deviation_to(&ns, at2, y_got);
        deviation[b] = got;
        printf("image, %3.0f nm: %4d lit pixels, screen y %.4f (Snell %.4f), deviation %.4f deg (Snell %.4f, "
               "%+.4f)\n",
               lambdas[b], lit, y_got, y_want, got, want, got - want);
        assert_true(fabs(got - want) < 0.1);
    }
    assert_true(deviation[2] < deviation[1] && deviation[1] < deviation[0]); /* red least */
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bands_land_where_snell_sends_them),
        cmocka_unit_test(test_bands_in_the_image_land_where_snell_sends_them),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

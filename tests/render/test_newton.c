/* test_newton.c - scenes/newton.ray, Newton's prism with caustics: where
 * the photons of 450, 550 and 650 nm land on the screen, against a ray
 * traced through the prism's faces by Snell's law in this test (its own
 * vector form, the catalogue's SF11 index): the deviation angles agree
 * within 0.1 degree, and red is deviated least. The landing points are read
 * from the photon map (the band of each wavelength, +-1.5 nm), not the
 * image: on the image the slit's width blurs each wavelength over ~30 nm. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

#include <cmocka.h>

#include "optics/dispersion.h"
#include "render/photon_trace.h"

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

static void test_bands_land_where_snell_sends_them(void **state)
{
    (void)state;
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
    dispersion sf11;
    assert_true(dispersion_from_glass("SF11", &sf11));

    photon_source ps;
    assert_true(photon_source_init(&ps, s, 5));
    const uint64_t N = 400000;
    photon_list pl = {0};
    assert_true(photon_trace_range(&ps, 0, 0, N, N, &pl, NULL));
    photon_source_free(&ps);

    const double lambdas[3] = {450, 550, 650};
    double deviation[3];
    v2 d0 = {beam->direction.x, beam->direction.y};
    for (int b = 0; b < 3; b++) {
        double n = dispersion_index(&sf11, lambdas[b]);
        /* Snell: the beam's central ray through the two faces it meets. */
        v2 at1, n1, at2, n2, o = {beam->position.x, beam->position.y};
        int e1 = cross_edge(tri, o, d0, -1, &at1, &n1);
        assert_true(e1 >= 0);
        v2 inside = snell(d0, n1, 1, n);
        int e2 = cross_edge(tri, at1, inside, e1, &at2, &n2);
        assert_true(e2 >= 0);
        v2 out = snell(inside, (v2){-n2.x, -n2.y}, n, 1);
        double want = acos(dot2(out, d0)) * 180 / M_PI;
        double y_want = at2.y + (x_screen - at2.x) / out.x * out.y;
        /* The photons of this band on the screen: their mean landing point. */
        double sum_y = 0, count = 0;
        for (size_t i = 0; i < pl.n; i++) {
            const photon *p = &pl.v[i];
            if (fabs(p->p[0] - x_screen) < 1e-4 && fabs(p->lambda - lambdas[b]) <= 1.5)
                sum_y += p->p[1], count++;
        }
        assert_true(count > 100);
        v2 seen = {x_screen - at2.x, sum_y / count - at2.y};
        double got = acos(dot2(seen, d0) / sqrt(dot2(seen, seen))) * 180 / M_PI;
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bands_land_where_snell_sends_them),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

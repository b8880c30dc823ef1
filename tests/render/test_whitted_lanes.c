/* test_whitted_lanes.c - the waves' shading in lanes (whitted_lanes.h)
 * against the scalar shading it replaces (whitted_shading.h: the side,
 * local_shading_at with its shadow rays, scatter_rays_at), bit for bit: the
 * local shading, which children are sent, their origins, directions,
 * Fresnel and path weights, on real hits of every kind the lanes serve and
 * on edited ones (an origin coordinate rounding from exactly 0, no error
 * box, a normal at right angles to the ray, zero components of either
 * sign, |dir . N| above 1), at every path weight from cut off to full, every depth, in calls
 * of 1 to 4 lanes anywhere in a wave (nothing written outside them) and
 * of four consecutive lanes read as rows; most lanes with a shadow ray
 * towards the first light as if traced ahead (the waves' one array of
 * them), of an answer no trace gives, so a lane that misses its own
 * shows. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "render/pixel_sample.h"
#include "render/scene_packet_lanes.h"
#include "render/whitted_lanes.h"

/* splitmix64's stream, as doubles in [0, 1) */
static uint64_t stream = 12345;
static double uniform(void)
{
    uint64_t z = (stream += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1p-53;
}

static bool same(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

/* Glass of both transmission kinds and of an index below the outside's
 * (TIR from outside, where kr counts), a clear glass, a mirror, a box, a
 * cylinder, a checkered floor (open), three kinds of light. */
static const char scene_text[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0, 1, 4); viewdir = (0, -0.2, -1); updir = (0, 1, 0); fov = 60; }\n"
    "background { color = (0.25, 0.4, 0.8); }\n"
    "ambient_light { color = (0.3, 0.3, 0.3); }\n"
    "point_light { position = (-2, 5, 3); color = (1, 0.9, 0.8); constant_attenuation_coeff = 0.5;"
    " linear_attenuation_coeff = 0.1; quadratic_attenuation_coeff = 0.02; }\n"
    "directional_light { direction = (0.4, -1, -0.3); color = (0.3, 0.3, 0.4); }\n"
    "spot_light { position = (2, 4, 1); direction = (-0.3, -1, -0.4); color = (0.5, 0.5, 0.5); angle = 40; }\n"
    "translate(0, 0.5, 0, scale(1.2, sphere { material = { diffuse = (0.02, 0.02, 0.02);"
    " specular = (0.7, 0.7, 0.7); shininess = 64; reflective = (0.1, 0.1, 0.1);"
    " transmissive = (0.9, 0.85, 0.9); transmission = surface; index = 1.5; } }))\n"
    "translate(-1.8, 0.4, -2, scale(0.7, sphere { material = { specular = (0.9, 0.9, 0.9); shininess = 0.5;"
    " transmissive = (0.8, 0.9, 0.95); index = 1.33; } }))\n"
    "translate(1.9, 0.3, -2.2, scale(0.6, sphere { material = { diffuse = (0.01, 0.01, 0.01);"
    " specular = (0.9, 0.9, 0.9); shininess = 200; reflective = (0.85, 0.85, 0.85); emissive = (0.05, 0, 0); } }))\n"
    "translate(0.3, 0.3, -3.5, scale(0.8, sphere { material = { diffuse = (0.3, 0.3, 0.3); specular = (0.2, 0.2, 0.2);"
    " reflective = (0.3, 0.2, 0.1); transmissive = (0.5, 0.5, 0.5); index = 0.8; } }))\n"
    "translate(-1, -0.2, -1.2, scale(0.5, box { material = { diffuse = (0.2, 0.5, 0.2); reflective = (0.3, 0.3, 0.3);"
    " transmissive = (0.6, 0.6, 0.6); index = 1.2; } }))\n"
    "translate(1.2, -0.3, -0.8, scale(0.3, 0.3, 0.6, cylinder { material = { diffuse = (0.5, 0.2, 0.2);"
    " specular = (0.4, 0.4, 0.4); shininess = 12.5; reflective = (0.4, 0.4, 0.4); } }))\n"
    "translate(0, -0.5, 0, rotate(1, 0, 0, -1.5707963267948966, scale(30, 30, 1, square { material = {"
    " ambient = checker((0.1, 0.01, 0.01), (0.1, 0.1, 0.02), 40);"
    " diffuse = checker((0.9, 0.09, 0.09), (0.9, 0.9, 0.18), 40); reflective = (0.2, 0.2, 0.2); } })))\n";

static prism_scene *load_text(const char *text)
{
    prism_scene *s = NULL;
    prism_error err = {0};
    if (prism_scene_load_ray_text(text, strlen(text), "lanes.ray", NULL, &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    return s;
}

typedef struct {
    ray r;
    path_state ps;
    surface_interaction si;
} case_hit;

/* A hit of a random ray from around the scene, served by the lanes, then
 * edited by `edit` (0: none). False where the ray finds no such hit. */
static bool make_case(const scene *s, int edit, case_hit *c)
{
    vec3 o = v3(uniform() * 6 - 3, uniform() * 3 - 0.4, uniform() * 6 - 4);
    vec3 d = v3_normalize(v3(uniform() * 2 - 1, uniform() * 2 - 1, uniform() * 2 - 1));
    c->r = ray_make(o, d);
    ray_kind kind = uniform() < 0.5 ? RAY_MIRROR : RAY_REFRACTED;
    if (!scene_trace(s, &c->r, kind, false, &c->si, NULL) || !whitted_lanes_serve_hit(s, &c->si))
        return false;
    surface_hit *h = &c->si.hit;
    offset_frame of = offset_frame_make(h->p, h->p_err, h->ng);
    switch (edit) {
    case 1: /* an origin coordinate p + offset exactly 0 on one side */
        h->p.x = -of.offset.x, h->p.y = of.offset.y;
        break;
    case 2: /* no error box: no push, no rounding */
        h->p_err = v3(0, 0, 0);
        break;
    case 3: /* the shading normal at right angles to the ray: seen from behind */
        h->ns = v3_normalize(v3_cross(d, v3_cross(h->ns, d)));
        break;
    case 4: /* zero components of both signs */
        h->ng = v3_normalize(v3(0, h->ng.y < 0 ? -1 : 1, -0.0));
        h->ns = v3(-0.0, h->ng.y, 0);
        break;
    case 5: /* |dir . N| just above 1 by rounding (refract_dir clamps it) */
        h->ns = v3_scale(v3_neg(d), 1 + 4e-16);
        break;
    }
    static const double weights[] = {1, 0.5, 0.02, 1.0 / 256, 1.0 / 300, 1e-3};
    double wt = weights[(int)(uniform() * 6)];
    c->ps.depth = (int)(uniform() * 6);
    c->ps.weight = rgb_make(wt, wt * (uniform() < 0.5 ? 1 : 0.3), wt);
    c->ps.medium = uniform() < 0.3 ? (int)h->object : -1;
    c->ps.lambda = 0;
    c->ps.kind = kind;
    return true;
}

static bool same_vec(const double a[3][SCENE_PACKET_SIZE], int k, vec3 v)
{
    return same(a[0][k], v.x) && same(a[1][k], v.y) && same(a[2][k], v.z);
}

/* One call's wave: the arrays whitted_shade_lanes reads (lane k: a case's
 * ray and hit) and those it writes, the latter filled with a marker first
 * so that writes outside the call's lanes show. */
typedef struct {
    ray r[SCENE_PACKET_SIZE];
    surface_interaction si[SCENE_PACKET_SIZE];
    shadow_ahead ahead[SCENE_PACKET_SIZE]; /* one array, as the waves hand it over */
    _Alignas(32) double weight[3][SCENE_PACKET_SIZE];
    _Alignas(32) packet_rays pr;
    _Alignas(32) packet_finish hits;
    wave_shading out;
    wave_rays child[2];
} call_wave;

static const double marker = -1234.5;

static void wave_fill(call_wave *cw)
{
    memset(cw, 0, sizeof *cw);
    for (int k = 0; k < SCENE_PACKET_SIZE; k++)
        for (int a = 0; a < 3; a++) {
            cw->out.L[a][k] = marker;
            for (int c = 0; c < 2; c++)
                cw->out.w[c][a][k] = cw->child[c].pr.o[a][k] = cw->child[c].pr.d[a][k] =
                    cw->child[c].weight[a][k] = marker;
        }
}

/* case c as lane k of the wave; most lanes with a shadow ray towards light
 * 0 as if traced ahead, of an answer no trace gives (so a lane that missed
 * its own and traced shows), some with only the light's incidence */
static void wave_put_case(const scene *s, call_wave *cw, int k, const case_hit *c)
{
    cw->r[k] = c->r, cw->si[k] = c->si, cw->ahead[k].si = NULL;
    if (uniform() < 0.75) {
        shadow_ahead *a = &cw->ahead[k];
        a->si = &cw->si[k], a->light = 0;
        a->incident = light_incident(&s->lights[0], c->si.hit.p, &a->to_light, &a->scale);
        a->traced = uniform() < 0.8;
        a->answer = rgb_make(0.5 + 0.25 * uniform(), 0.25 * uniform(), 0.75);
    }
    cw->weight[0][k] = c->ps.weight.r, cw->weight[1][k] = c->ps.weight.g, cw->weight[2][k] = c->ps.weight.b;
    const surface_hit *h = &c->si.hit;
    cw->pr.o[0][k] = c->r.org.x, cw->pr.o[1][k] = c->r.org.y, cw->pr.o[2][k] = c->r.org.z;
    cw->pr.d[0][k] = c->r.dir.x, cw->pr.d[1][k] = c->r.dir.y, cw->pr.d[2][k] = c->r.dir.z;
    cw->hits.p[0][k] = h->p.x, cw->hits.p[1][k] = h->p.y, cw->hits.p[2][k] = h->p.z;
    cw->hits.p_err[0][k] = h->p_err.x, cw->hits.p_err[1][k] = h->p_err.y, cw->hits.p_err[2][k] = h->p_err.z;
    cw->hits.ng[0][k] = h->ng.x, cw->hits.ng[1][k] = h->ng.y, cw->hits.ng[2][k] = h->ng.z;
}

/* lane k of the call's results against the scalar shading of case c */
static void check_lane(const whitted *w, const case_hit *c, const call_wave *cw, int k, int id)
{
    const surface_interaction *si = &cw->si[k]; /* (the shadows ahead name it) */
    const wave_shading *out = &cw->out;
    surface_side side;
    arrival_at(w->s, si, c->r.dir, &side);
    offset_frame own;
    const offset_frame *of = hit_frame(si, &own);
    rgb L = local_shading_at(w, &cw->ahead[k], si, &side, of, v3_neg(c->r.dir), 0, true);
    if (!same(L.r, out->L[0][k]) || !same(L.g, out->L[1][k]) || !same(L.b, out->L[2][k]))
        fail_msg("case %d lane %d: local (%.17g %.17g %.17g), lanes (%.17g %.17g %.17g)", id, k, L.r, L.g, L.b,
                 out->L[0][k], out->L[1][k], out->L[2][k]);
    scatter_rays sc = {{false, false}, {NULL, NULL}, {NULL, NULL}, {{0, 0, 0}, {0, 0, 0}}, false, false};
    ray cr[2];
    path_state cn[2];
    for (int q = 0; q < 2; q++)
        sc.r[q] = &cr[q], sc.next[q] = &cn[q];
    if (c->ps.depth < w->max_depth)
        scatter_rays_at(w, &c->r, si, si->mat, &side, of, &c->ps, true, &sc);
    assert_false(sc.tir_inside);
    assert_int_equal(side.enter, out->enter >> k & 1);
    for (int q = 0; q < 2; q++) {
        const wave_rays *ch = &cw->child[q];
        if (sc.has[q] != (ch->has >> k & 1))
            fail_msg("case %d lane %d: child %d sent %d, lanes %d", id, k, q, sc.has[q], ch->has >> k & 1);
        if (!sc.has[q])
            continue;
        if (!same_vec(ch->pr.o, k, cr[q].org) || !same_vec(ch->pr.d, k, cr[q].dir))
            fail_msg("case %d lane %d: child %d ray (%.17g %.17g %.17g) (%.17g %.17g %.17g), lanes (%.17g %.17g "
                     "%.17g) (%.17g %.17g %.17g)",
                     id, k, q, cr[q].org.x, cr[q].org.y, cr[q].org.z, cr[q].dir.x, cr[q].dir.y, cr[q].dir.z,
                     ch->pr.o[0][k], ch->pr.o[1][k], ch->pr.o[2][k], ch->pr.d[0][k], ch->pr.d[1][k],
                     ch->pr.d[2][k]);
        vec3 wk = v3(sc.w[q].r, sc.w[q].g, sc.w[q].b), pw = v3(cn[q].weight.r, cn[q].weight.g, cn[q].weight.b);
        if (!same_vec(out->w[q], k, wk) || !same_vec(ch->weight, k, pw))
            fail_msg("case %d lane %d: child %d weights differ", id, k, q);
    }
}

/* lane k, outside the call: nothing written */
static void check_untouched(const call_wave *cw, int k)
{
    assert_false(cw->out.enter >> k & 1);
    for (int a = 0; a < 3; a++) {
        assert_true(same(cw->out.L[a][k], marker));
        for (int c = 0; c < 2; c++) {
            assert_false(cw->child[c].has >> k & 1);
            assert_true(same(cw->out.w[c][a][k], marker) && same(cw->child[c].pr.o[a][k], marker) &&
                        same(cw->child[c].pr.d[a][k], marker) && same(cw->child[c].weight[a][k], marker));
        }
    }
}

/* The call for cases[of[0 .. n-1]] in lanes lane[0 .. n-1] of a wave (their
 * depths made the first's: one call, one depth), checked lane by lane;
 * consecutive: n == 4 in lanes lane[0] .., read as rows. Adds the children
 * sent to children[]. */
static void run_call(const whitted *w, case_hit *cases, const int *of, const int *lane, int n, bool consecutive,
                     bool with_hits, int children[3])
{
    static call_wave cw;
    wave_fill(&cw);
    for (int j = 0; j < n; j++) {
        cases[of[j]].ps.depth = cases[of[0]].ps.depth;
        wave_put_case(w->s, &cw, lane[j], &cases[of[j]]);
    }
    lane_hits in;
    in.n = n, in.consecutive = consecutive, in.depth = cases[of[0]].ps.depth;
    for (int j = 0; j < n; j++)
        in.lane[j] = lane[j];
    in.r = cw.r, in.si = cw.si, in.ahead = cw.ahead, in.weight = cw.weight, in.rays = &cw.pr;
    in.hits = with_hits ? &cw.hits : NULL;
    wave_rays *child[2] = {&cw.child[0], &cw.child[1]};
    whitted_shade_lanes(w, &in, &cw.out, child);
    unsigned mine = 0;
    for (int j = 0; j < n; j++) {
        check_lane(w, &cases[of[j]], &cw, lane[j], of[j]);
        mine |= 1u << lane[j];
        children[0] += cw.child[0].has >> lane[j] & 1, children[1] += cw.child[1].has >> lane[j] & 1;
        children[2]++; /* the lanes checked */
    }
    for (int k = 0; k < SCENE_PACKET_SIZE; k++)
        if (!(mine >> k & 1))
            check_untouched(&cw, k);
}

static void test_lanes_against_scalar(void **state)
{
    (void)state;
    if (!packet_kernels_use_avx2()) {
        print_message("skipped: no AVX2\n");
        skip();
    }
    prism_scene *s = load_text(scene_text);
    assert_true(whitted_lanes_serve_scene(s));
    prism_render_options opt;
    prism_render_options_default(&opt);
    whitted w = render_integrator(s, &opt);
    enum { N_CASES = 4000 };
    static case_hit cases[N_CASES];
    int n = 0, tried = 0, kinds[6] = {0}, children[3] = {0};
    while (n < N_CASES && tried++ < 200 * N_CASES) {
        int edit = n % 6;
        if (make_case(s, edit, &cases[n]))
            kinds[edit]++, n++;
    }
    assert_int_equal(n, N_CASES);
    /* calls of 1 .. 4 lanes anywhere in the wave (increasing, as the waves
     * call them), read by lane */
    int sizes[SHADE_LANES + 1] = {0};
    for (int i = 0; i < n;) {
        int m = 1 + (i / 7) % SHADE_LANES;
        if (m > n - i)
            m = n - i;
        int of[SHADE_LANES], lane[SHADE_LANES], k = (int)(uniform() * (SCENE_PACKET_SIZE - m + 1));
        for (int j = 0; j < m; j++) {
            of[j] = i + j, lane[j] = k;
            /* a gap now and then, leaving room for the lanes still to come */
            k += 1 + (uniform() < 0.5 && k + 1 + (m - j - 1) < SCENE_PACKET_SIZE - 1);
        }
        run_call(&w, cases, of, lane, m, false, false, children);
        sizes[m]++;
        i += m;
    }
    for (int m = 1; m <= SHADE_LANES; m++)
        assert_true(sizes[m] > 100);
    /* Whole groups in four consecutive lanes, read as rows, with the hits
     * as arrays too (the cases whose ns is ng, as the arrays say) and
     * without (any case). */
    static int rows_of[N_CASES];
    int n_rows = 0;
    for (int i = 0; i < n; i++)
        if (!memcmp(&cases[i].si.hit.ns, &cases[i].si.hit.ng, sizeof(vec3)))
            rows_of[n_rows++] = i;
    assert_true(n_rows > N_CASES / 3);
    for (int g = 0; g + SHADE_LANES <= n_rows; g += SHADE_LANES) {
        int first = (g / SHADE_LANES) % 5, lane[SHADE_LANES];
        for (int j = 0; j < SHADE_LANES; j++)
            lane[j] = first + j;
        run_call(&w, cases, rows_of + g, lane, SHADE_LANES, true, true, children);
    }
    for (int g = 0; g + SHADE_LANES <= n; g += SHADE_LANES) {
        int first = (g / SHADE_LANES) % 5, lane[SHADE_LANES], of[SHADE_LANES];
        for (int j = 0; j < SHADE_LANES; j++)
            lane[j] = first + j, of[j] = g + j;
        run_call(&w, cases, of, lane, SHADE_LANES, true, false, children);
    }
    for (int k = 0; k < 6; k++)
        assert_true(kinds[k] > N_CASES / 7);
    /* both children were set up often, and some hits sent none */
    assert_true(children[0] > n / 10 && children[1] > n / 20 && children[0] < children[2]);
    prism_scene_free(s);
}

/* The lanes stand aside where they do not serve: off by the switch, and
 * for hits of meshes, cones, Fresnel or dispersive materials. */
static void test_lanes_serve(void **state)
{
    (void)state;
    prism_scene *s = load_text(scene_text);
    prism_render_options opt;
    prism_render_options_default(&opt);
    const bool avx2 = packet_kernels_use_avx2();
    whitted_shading_lanes(0);
    assert_false(whitted_lanes_serve_scene(s));
    assert_int_equal(render_integrator(s, &opt).lanes_serving, LANES_NONE); /* (once a render: the switch seen) */
    whitted_shading_lanes(1);
    assert_int_equal(whitted_lanes_serve_scene(s), avx2);
    assert_int_equal(render_integrator(s, &opt).lanes_serving, avx2 ? LANES_EVERY : LANES_NONE);
    surface_interaction si;
    memset(&si, 0, sizeof si);
    si.material = s->materials[s->objects[0].material];
    si.mat = &si.material;
    si.hit.object = 0;
    assert_true(whitted_lanes_serve_hit(s, &si));
    si.material.fresnel = FRESNEL_SCHLICK;
    assert_false(whitted_lanes_serve_hit(s, &si));
    si.material.fresnel = FRESNEL_NONE, si.material.model = SHADING_PHYSICAL;
    assert_false(whitted_lanes_serve_hit(s, &si));
    /* every object served, then one not (its material's Fresnel) */
    assert_true(whitted_lanes_serve_objects(s));
    s->materials[s->objects[2].material].fresnel = FRESNEL_SCHLICK;
    assert_false(whitted_lanes_serve_objects(s));
    assert_int_equal(render_integrator(s, &opt).lanes_serving, avx2 ? LANES_SOME : LANES_NONE);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_lanes_against_scalar),
        cmocka_unit_test(test_lanes_serve),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

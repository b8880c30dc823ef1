/* test_whitted_packet.c - the recursion over a packet of eye hits
 * (whitted_radiance_packet: the mirror and refracted rays traced generation
 * by generation as packets, their shadow rays ahead as packets) gives the
 * single recursion's answers bit for bit (whitted_radiance_hit per lane):
 * lane by lane on random and camera packets of every size, with and without
 * the shadow rays ahead, on the Whitted scene, a deep scene of physical
 * glass (every hit splits), Prism's own scenes and course scenes
 * with meshes; and whole renders with the packet recursion on and off, on 1
 * and 2 threads, the same bytes. The waves' shading in lanes
 * (whitted_lanes.h) on every kind of hit it serves: the same answers. */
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

#include "render/camera.h"
#include "render/lights.h"
#include "render/pixel_sample.h"
#include "render/scene_packet_lanes.h"
#include "render/surface_side.h"
#include "render/whitted.h"
#include "render/whitted_lanes.h"

#define SHARED PRISM_SHARED_DIR

static uint64_t rng = 0x2545f4914f6cdd1dull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static bool same_bits(rgb a, rgb b) { return memcmp(&a, &b, sizeof a) == 0; }

/* A physical glass sphere in a box of mirrors with glass slabs: every hit
 * sends a mirror and a refracted ray (inside too): full waves of both kinds. */
static const char deep_scene[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0, 0, 6); viewdir = (0, 0, -1); updir = (0, 1, 0); fov = 60; }\n"
    "background { color = (0.2, 0.3, 0.5); }\n"
    "ambient_light { color = (0.2, 0.2, 0.2); }\n"
    "point_light { position = (1, 3, 4); color = (1, 1, 1); }\n"
    "directional_light { direction = (0.3, -1, -0.2); color = (0.4, 0.4, 0.3); }\n"
    "sphere { material = { diffuse = (0.05, 0.05, 0.05); specular = (0.5, 0.5, 0.5); shininess = 40;"
    " transmissive = (0.9, 0.95, 0.9); index = 1.5; fresnel = exact; } }\n"
    "translate(1.6, 0.2, -1, scale(0.8, sphere { material = { diffuse = (0.1, 0.1, 0.1);"
    " reflective = (0.8, 0.8, 0.8); transmissive = (0.2, 0.2, 0.2); index = 1.3; fresnel = schlick; } }))\n"
    "translate(-1.7, -0.3, -0.5, scale(1.2, 0.6, 0.3, box { material = { diffuse = (0.1, 0.3, 0.1);"
    " transmissive = (0.7, 0.7, 0.7); index = 1.4; reflective = (0.2, 0.2, 0.2); } }))\n"
    "translate(0, -1.5, 0, rotate(1, 0, 0, -1.5707963267948966, scale(12, square {"
    " material = { diffuse = (0.6, 0.6, 0.6); reflective = (0.5, 0.5, 0.5); } })))\n"
    "translate(0, 0, -4, scale(12, square { material = { diffuse = (0.2, 0.2, 0.2); reflective = (0.7, 0.7, 0.7); } }))\n";

/* A closed mesh of kt^distance glass beside a sphere and a floor: the
 * shadow rays that leave the mesh from inside take its tint over their
 * length (scene_shadow's start object), so each ray's start object counts. */
static const char distance_mesh_scene[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0, 0, 6); viewdir = (0, 0, -1); updir = (0, 1, 0); fov = 60; }\n"
    "point_light { position = (1, 3, 4); color = (1, 1, 1); }\n"
    "polymesh { material = { diffuse = (0.2, 0.2, 0.2); transmissive = (0.6, 0.8, 0.7); index = 1.4;"
    " transmission = distance; }\n"
    "  points = ((-2, -1, -1), (1, -1, -1), (-0.5, 2, -1), (-0.5, 0, 1.5));\n"
    "  faces = ((0, 2, 1), (0, 1, 3), (1, 2, 3), (2, 0, 3)); }\n"
    "translate(1.6, 0.2, -1, scale(0.8, sphere { material = { diffuse = (0.5, 0.1, 0.1); } }))\n"
    "translate(0, -1.5, 0, rotate(1, 0, 0, -1.5707963267948966, scale(12, square {"
    " material = { diffuse = (0.6, 0.6, 0.6); } })))\n";

static prism_scene *load(const char *path)
{
    if (access(path, R_OK) != 0) {
        print_message("skipped (not found): %s\n", path);
        return NULL;
    }
    prism_scene *s;
    prism_error err = {0};
    if (prism_scene_load(path, &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    return s;
}

static prism_scene *load_text(const char *text)
{
    char path[] = "/tmp/prism_whitted_packet_XXXXXX.ray";
    int fd = mkstemps(path, 4);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    prism_scene *s = load(path);
    unlink(path);
    assert_non_null(s);
    return s;
}

/* The first point or directional light (render.c's choice), -1: none. */
static int first_light(const prism_scene *s)
{
    for (size_t i = 0; i < s->n_lights; i++)
        if (s->lights[i].kind == LIGHT_POINT || s->lights[i].kind == LIGHT_DIRECTIONAL)
            return (int)i;
    return -1;
}

/* n packets of `lanes` rays (1..8): camera rays of neighbouring pixels, or
 * random rays from around the camera; the packet answer per lane against
 * whitted_radiance_hit with the same hits and shadows ahead. Returns how
 * many lanes were compared (0 where packets do not serve the scene). */
/* How many packets compare_packets traced with the hits as arrays (scene_trace_packet_hits). */
static int arrays_used;

static int compare_packets(const prism_scene *s, int n_packets, int depth, double min_weight, bool compat)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 64, opt.height = 48, opt.spp = 4, opt.max_depth = depth, opt.min_weight = min_weight;
    opt.compat = compat;
    packet_scene pk;
    packet_scene_make(s, &pk);
    whitted base = render_integrator(s, &opt);
    if (!pk.flat || !whitted_packet_serves(&base))
        return 0;
    camera cam = camera_make(&s->camera, &opt);
    int compared = 0;
    for (int p = 0; p < n_packets; p++) {
        int lanes = 1 + p % SCENE_PACKET_SIZE;
        unsigned active = (1u << lanes) - 1;
        ray r[SCENE_PACKET_SIZE];
        whitted w[SCENE_PACKET_SIZE];
        int x0 = (int)(uniform() * (opt.width - lanes)), y = (int)(uniform() * opt.height), k = p % 4;
        if (p % 3 != 2) {
            pixel_sample_setup_row(&base, &cam, &opt, 2, x0, lanes, y, k, r, w);
        } else {
            vec3 o = s->camera.position;
            for (int i = 0; i < lanes; i++) {
                vec3 d = v3(uniform() * 2 - 1, uniform() * 2 - 1, uniform() * 2 - 1);
                r[i] = ray_make(v3_add(o, v3(uniform() * 0.2, uniform() * 0.2, 0)), v3_normalize(d));
                w[i] = base;
            }
        }
        surface_interaction si[SCENE_PACKET_SIZE];
        /* every other pair of packets: the rays and hits as arrays too (render.c's hand-over) */
        bool as_arrays = p % 4 >= 2, arrays = false;
        packet_rays pr;
        packet_finish hits;
        unsigned found;
        if (as_arrays) {
            for (int i = 0; i < lanes; i++)
                pr.o[0][i] = r[i].org.x, pr.o[1][i] = r[i].org.y, pr.o[2][i] = r[i].org.z,
                pr.d[0][i] = r[i].dir.x, pr.d[1][i] = r[i].dir.y, pr.d[2][i] = r[i].dir.z;
            packet_rays_complete(&pr, lanes);
            found = scene_trace_packet_hits(&pk, s, r, &pr, active, RAY_CAMERA, base.course_ties, si, &hits, &arrays);
            arrays_used += arrays;
        } else {
            found = scene_trace_packet(&pk, s, r, active, RAY_CAMERA, base.course_ties, si);
        }
        shadow_ahead ahead[SCENE_PACKET_SIZE];
        for (int i = 0; i < SCENE_PACKET_SIZE; i++)
            ahead[i].si = NULL;
        int light = p % 2 ? first_light(s) : -1;
        if (light >= 0)
            whitted_shadows_ahead(s, &pk, light, r, as_arrays ? &pr : NULL, si, arrays ? &hits : NULL, found,
                                        ahead);
        for (int i = 0; i < lanes; i++)
            w[i].shadows_ahead = &ahead[i];
        /* now and then a whitted not made by render_integrator: the packet asks what the lanes serve */
        if (p % 5 == 4)
            for (int i = 0; i < lanes; i++)
                w[i].lanes_serving = LANES_ASK;
        rgb got[SCENE_PACKET_SIZE];
        whitted_radiance_packet(w, &pk, r, as_arrays ? &pr : NULL, si, arrays ? &hits : NULL, found, active,
                                      got);
        for (int i = 0; i < lanes; i++) {
            rgb want = whitted_radiance_hit(&w[i], &r[i], found >> i & 1 ? &si[i] : NULL);
            if (!same_bits(got[i], want))
                fail_msg("packet %d lane %d of %d (light %d): packet (%.17g %.17g %.17g), single (%.17g %.17g %.17g)",
                         p, i, lanes, light, got[i].r, got[i].g, got[i].b, want.r, want.g, want.b);
            compared++;
        }
    }
    return compared;
}

/* Whole renders: the packet recursion off, on, and on with 2 threads. */
static void check_render_same_bytes(const prism_scene *s, int w, int h, int spp, int depth, bool compat,
                                    const char *name)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = spp, opt.max_depth = depth, opt.compat = compat;
    prism_image *img[3];
    prism_error err = {0};
    int modes[3][2] = {{0, 1}, {1, 1}, {1, 2}};
    for (int m = 0; m < 3; m++) {
        whitted_packet_recursion(modes[m][0]);
        opt.n_threads = modes[m][1];
        assert_int_equal(prism_render(s, &opt, &img[m], &err), PRISM_OK);
    }
    whitted_packet_recursion(1);
    size_t bytes = 3 * sizeof(float) * (size_t)w * h;
    for (int m = 1; m < 3; m++)
        if (memcmp(img[0]->pixels, img[m]->pixels, bytes))
            fail_msg("%s: the packet recursion (mode %d) changes the image", name, m);
    for (int m = 0; m < 3; m++)
        prism_image_free(img[m]);
}

static void test_whitted_scene(void **state)
{
    (void)state;
    prism_scene *s = load(SHARED "/bench/povray/whitted.ray");
    if (!s)
        skip();
    arrays_used = 0;
    whitted_wave_counting(1);
    assert_true(compare_packets(s, 600, 5, 1.0 / 256, false) > 0);
    assert_true(compare_packets(s, 200, 12, 1e-6, false) > 0);
    whitted_wave_counts n = whitted_wave_counted();
    whitted_wave_counting(0);
    assert_true(arrays_used > 300); /* (spheres and squares: the packets hand out their hits as arrays) */
    /* the waves' hits as arrays too, and shading lanes reading them */
    assert_true(n.waves > 300);
    assert_int_equal(n.waves_arrays, n.waves);
    assert_true(n.lane_rows > 100);
    /* rays keeping their eye lanes, groups read lane by lane, hits left to the scalar code */
    assert_true(n.waves_gapped > 30 && n.lane_gathers > 30 && n.scalar_hits > 30);
    /* the waves' shadows ahead towards the eye hits' point light (looked for
     * by the first wave that could send them), none where they do not pay
     * (the set-up lane by lane: whitted_secondary_shadows_pay) */
    assert_true(n.waves_ahead > 100);
    whitted_lanes_scalar(1);
    whitted_wave_counting(1);
    assert_true(compare_packets(s, 200, 5, 1.0 / 256, false) > 0);
    n = whitted_wave_counted();
    whitted_wave_counting(0);
    whitted_lanes_scalar(0);
    assert_true(n.waves > 100);
    assert_int_equal(n.waves_ahead, 0);
    check_render_same_bytes(s, 83, 61, 4, 5, false, "whitted.ray");
    check_render_same_bytes(s, 40, 30, 1, 0, false, "whitted.ray depth 0");
    prism_scene_free(s);
}

/* Full waves of both kinds down to the depth limit, tiny weight cut-offs. */
static void test_deep_glass(void **state)
{
    (void)state;
    prism_scene *s = load_text(deep_scene);
    assert_true(compare_packets(s, 400, 8, 1e-7, false) > 0);
    assert_true(compare_packets(s, 200, 3, 1.0 / 256, false) > 0);
    check_render_same_bytes(s, 45, 33, 4, 9, false, "deep glass");
    prism_scene_free(s);
}

static void test_repository_scenes(void **state)
{
    (void)state;
    /* prism.ray and newton.ray are dispersive (the bundles stay on the
     * recursion), rainbow.ray and droplets.ray rainy (not served) */
    const char *names[] = {"whitted", "caustic", "droplets", "newton", "prism", "rainbow", "soft_shapes"};
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[512];
        snprintf(path, sizeof path, PRISM_SOURCE_DIR "/scenes/%s.ray", names[i]);
        prism_scene *s = load(path);
        assert_non_null(s); /* the repository's own scenes are always there */
        compare_packets(s, 120, 5, 1.0 / 256, false);
        check_render_same_bytes(s, 48, 36, 1, 5, false, names[i]);
        prism_scene_free(s);
    }
    prism_scene *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    assert_true(compare_packets(s, 200, 5, 1.0 / 256, false) > 0);
    check_render_same_bytes(s, 64, 48, 4, 5, false, "default scene");
    prism_scene_free(s);
}

/* The course's rules (back faces, no kr from inside, TIR staying in a mesh,
 * shadow filters), textures, meshes with and without --compat. */
static void test_course_scenes(void **state)
{
    (void)state;
    const char *names[] = {"trans.ray", "reflection.ray", "spheres.ray", "sphere_box.ray", "easy2.ray",
                           "hitchcock.ray", "texture_box.ray", "simple/box_cyl_transp_shadow.ray",
                           "polymesh/dragon5.ray", "polymesh/trimesh3.ray", "polymesh/easy4.ray"};
    int n = 0;
    long mesh_waves = 0;
    for (size_t i = 0; i < sizeof names / sizeof *names; i++) {
        char path[512];
        snprintf(path, sizeof path, SHARED "/scenes/sbt/scenes/%s", names[i]);
        prism_scene *s = load(path);
        if (!s)
            continue;
        whitted_wave_counting(1);
        n += compare_packets(s, 80, 5, 1.0 / 256, true);
        n += compare_packets(s, 80, 5, 1.0 / 256, false);
        whitted_wave_counts c = whitted_wave_counted();
        whitted_wave_counting(0);
        if (s->n_meshes) { /* the waves' records for the single-ray finish, no arrays */
            assert_int_equal(c.waves_arrays, 0);
            mesh_waves += c.waves;
        }
        check_render_same_bytes(s, 48, 40, 1, 5, true, names[i]);
        check_render_same_bytes(s, 30, 22, 4, 3, false, names[i]);
        prism_scene_free(s);
    }
    if (n == 0)
        skip();
    assert_true(mesh_waves > 0);
}

/* Bit for bit, NaNs equal to NaNs (their payloads are the compiler's order). */
static bool same_double(double a, double b) { return (isnan(a) && isnan(b)) || memcmp(&a, &b, sizeof a) == 0; }
static bool same_vec(vec3 a, vec3 b) { return same_double(a.x, b.x) && same_double(a.y, b.y) && same_double(a.z, b.z); }

/* One lane's shadow set-up from the SIMD lanes against the scalar code. */
static void check_ahead_lane(const shadow_ahead *a, const shadow_ahead *b, int p, int i)
{
    if (a->si != b->si)
        fail_msg("case %d lane %d: si %p vs %p", p, i, (const void *)a->si, (const void *)b->si);
    if (!a->si)
        return;
    bool same = a->light == b->light && a->traced == b->traced && a->incident == b->incident;
    if (same && a->incident)
        same = same_vec(a->to_light, b->to_light) && same_double(a->scale, b->scale);
    if (same && a->traced)
        same = same_double(a->answer.r, b->answer.r) && same_double(a->answer.g, b->answer.g) &&
               same_double(a->answer.b, b->answer.b);
    if (!same)
        fail_msg("case %d lane %d: lanes (traced %d, incident %d, answer %.17g %.17g %.17g), "
                 "scalar (traced %d, incident %d, answer %.17g %.17g %.17g)",
                 p, i, a->traced, a->incident, a->answer.r, a->answer.g, a->answer.b, b->traced, b->incident,
                 b->answer.r, b->answer.g, b->answer.b);
}

/* A traced record's answer against shading's own shadow ray (shadow_towards:
 * the hit's offset frame, the push to the light's side, the light's
 * distance) traced alone. */
static void check_ahead_answer(const prism_scene *s, const light *li, const shadow_ahead *a, int p, int i)
{
    if (!a->si || !a->traced)
        return;
    const surface_hit *h = &a->si->hit;
    offset_frame of = offset_frame_make(h->p, h->p_err, h->ng);
    vec3 org = offset_frame_origin(&of, h->ng, a->to_light);
    ray sr = ray_make(org, a->to_light);
    double t_max = light_shadow_distance(li, org, a->to_light);
    bool inside = v3_dot(a->to_light, h->ng) < 0 && !h->flat;
    rgb want = scene_shadow(s, &sr, t_max, (int)h->object, inside, NULL);
    if (!(same_double(a->answer.r, want.r) && same_double(a->answer.g, want.g) && same_double(a->answer.b, want.b)))
        fail_msg("case %d lane %d: answer %.17g %.17g %.17g, scene_shadow %.17g %.17g %.17g", p, i, a->answer.r,
                 a->answer.g, a->answer.b, want.r, want.g, want.b);
}

/* A value for hit coordinates: mostly ordinary, sometimes an edge. */
static double edgy(double scale)
{
    static const double edges[] = {0.0, -0.0, 1.0, -1.0, 0.5, 1e-300, -1e-300, 4.9e-324, 1e300, -1e300, INFINITY,
                                   -INFINITY};
    double u = uniform();
    if (u < 0.08)
        return edges[(int)(uniform() * (sizeof edges / sizeof *edges))];
    return (uniform() * 2 - 1) * scale;
}

/* whitted_shadows_ahead in SIMD lanes against the scalar set-up, lane by
 * lane, under the scene's point light and a directional one, on hits made
 * up around every object of the scene: random points,
 * normals and error boxes (edges: zeros of both signs, tiny, huge, infinite
 * values; the point on the light; pushes landing on 0), both sides, every
 * material of the scene, with the attenuation varied. */
static void check_shadows_ahead_lanes(prism_scene *s, int n_cases)
{
    packet_scene pk;
    packet_scene_make(s, &pk);
    int li_index = first_light(s);
    if (!pk.flat || li_index < 0)
        return;
    light *li = &s->lights[li_index];
    const light saved = *li;
    for (int p = 0; p < n_cases; p++) {
        if (p % 50 == 49) { /* other attenuations: below and above 1 */
            li->atten_const = uniform() * 2, li->atten_linear = uniform() * 0.5, li->atten_quad = uniform() * 0.1;
            if (p % 100 == 99) /* a constant attenuation alone (the set-up's unattenuated case where <= 1) */
                li->atten_linear = li->atten_quad = 0;
            else if (p % 200 == 49) /* a quadratic one alone, the linear -0 (the set-up reads both as one) */
                li->atten_const = uniform(), li->atten_linear = -0.0;
            else if (p % 200 == 149) /* a linear one alone */
                li->atten_const = uniform(), li->atten_quad = 0;
        }
        /* every third packet under a directional light (its set-up in lanes too) */
        li->kind = p % 3 == 2 ? LIGHT_DIRECTIONAL : saved.kind;
        if (li->kind == LIGHT_DIRECTIONAL)
            li->direction = p % 7 == 0 ? v3(0, 0, p % 2 ? 1 : -1)
                                       : v3_normalize(v3(uniform() * 2 - 1, uniform() * 2 - 1, uniform() * 2 - 1));
        ray r[SCENE_PACKET_SIZE];
        surface_interaction si[SCENE_PACKET_SIZE];
        memset(si, 0, sizeof si);
        unsigned found = 0;
        for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
            if (uniform() < 0.85)
                found |= 1u << i;
            surface_hit *h = &si[i].hit;
            h->object = (uint32_t)(uniform() * s->n_objects);
            si[i].material = s->materials[s->objects[h->object].material];
            si[i].mat = &si[i].material;
            double big = uniform() < 0.5 ? 1 : 50;
            h->p = v3(edgy(big), edgy(big), edgy(big));
            h->p_err = v3(fabs(edgy(1e-12)), fabs(edgy(1e-12)), fabs(edgy(1e-12)));
            h->ng = v3_normalize(v3(uniform() * 2 - 1, uniform() * 2 - 1, uniform() * 2 - 1));
            int c = (int)(uniform() * 10);
            if (c == 0) { /* an axis normal and a push that lands exactly on 0 */
                h->ng = v3(0, uniform() < 0.5 ? 1 : -1, 0);
                h->p_err = v3(0, 0x1p-20, 0);
                h->p = v3(uniform(), (uniform() < 0.5 ? 2 : -2) * 0x1p-20, uniform());
            } else if (c == 1) {
                h->p = li->position; /* no direction to the light */
            } else if (c == 2) {
                h->ng = v3(edgy(1), edgy(1), edgy(1)); /* not unit, maybe zero or infinite */
            } else if (c == 3) {
                h->p_err = v3(0, 0, 0);
            }
            h->ns = h->ng;
            h->flat = uniform() < 0.3;
            h->t = uniform() * 10;
            r[i] = ray_make(s->camera.position, v3_normalize(v3_sub(h->p, s->camera.position)));
            if (uniform() < 0.2)
                r[i].dir = v3_neg(r[i].dir);
        }
        /* every other case: the hits lanes 0 .. k-1 (render.c's packets),
         * handed to the lanes as arrays too (the set-up's whole and short
         * groups of rows) */
        bool as_arrays = p % 2;
        packet_rays pr;
        packet_finish hits;
        if (as_arrays) {
            found = (1u << (1 + p / 2 % SCENE_PACKET_SIZE)) - 1;
            for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
                const surface_hit *h = &si[i].hit;
                pr.o[0][i] = r[i].org.x, pr.o[1][i] = r[i].org.y, pr.o[2][i] = r[i].org.z;
                pr.d[0][i] = r[i].dir.x, pr.d[1][i] = r[i].dir.y, pr.d[2][i] = r[i].dir.z;
                hits.p[0][i] = h->p.x, hits.p[1][i] = h->p.y, hits.p[2][i] = h->p.z;
                hits.p_err[0][i] = h->p_err.x, hits.p_err[1][i] = h->p_err.y, hits.p_err[2][i] = h->p_err.z;
                hits.ng[0][i] = h->ng.x, hits.ng[1][i] = h->ng.y, hits.ng[2][i] = h->ng.z;
            }
        }
        shadow_ahead lanes[SCENE_PACKET_SIZE], scalar[SCENE_PACKET_SIZE];
        for (int i = 0; i < SCENE_PACKET_SIZE; i++)
            lanes[i].si = scalar[i].si = NULL;
        whitted_lanes_scalar(0);
        whitted_shadows_ahead(s, &pk, li_index, r, as_arrays ? &pr : NULL, si, as_arrays ? &hits : NULL, found, lanes);
        whitted_lanes_scalar(1);
        whitted_shadows_ahead(s, &pk, li_index, r, NULL, si, NULL, found, scalar);
        whitted_lanes_scalar(0);
        for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
            check_ahead_lane(&lanes[i], &scalar[i], p, i);
            check_ahead_answer(s, li, &lanes[i], p, i);
        }
    }
    *li = saved;
}

static void test_shadows_ahead_lanes(void **state)
{
    (void)state;
    prism_scene *s = load(SHARED "/bench/povray/whitted.ray");
    if (s) {
        check_shadows_ahead_lanes(s, 4000);
        prism_scene_free(s);
    }
    s = load_text(deep_scene);
    check_shadows_ahead_lanes(s, 4000);
    prism_scene_free(s);
    s = load_text(distance_mesh_scene);
    check_shadows_ahead_lanes(s, 4000);
    prism_scene_free(s);
}

/* Which scenes' paths may be dimmed by distance (whitted_dims_by_distance,
 * render_integrator's dims_none): a transmissive object of kt^distance, a
 * mesh of vertex materials on such a material; not an opaque one, nor
 * glass of surface transmission. */
static void test_dims_by_distance(void **state)
{
    (void)state;
    prism_render_options opt;
    prism_render_options_default(&opt);
    prism_scene *s = load_text(deep_scene); /* (the box: transmissive, kt^distance by default) */
    assert_true(whitted_dims_by_distance(s));
    assert_false(render_integrator(s, &opt).dims_none);
    prism_scene_free(s);
    s = load_text(distance_mesh_scene);
    assert_true(whitted_dims_by_distance(s));
    /* the mesh made opaque: its material still kt^distance, but no ray enters it... */
    material *m = &s->materials[s->objects[0].material];
    assert_int_equal(s->objects[0].kind, OBJ_MESH);
    m->color[MAT_KT] = rgb_gray(0);
    assert_false(whitted_dims_by_distance(s));
    assert_true(render_integrator(s, &opt).dims_none);
    /* ... unless its vertex materials may let them in */
    uint32_t ids[4] = {0};
    s->meshes[s->objects[0].mesh]->vertex_material = ids;
    assert_true(whitted_dims_by_distance(s));
    s->meshes[s->objects[0].mesh]->vertex_material = NULL;
    prism_scene_free(s);
    s = load(SHARED "/bench/povray/whitted.ray"); /* (the glass: transmission = surface) */
    if (s) {
        assert_false(whitted_dims_by_distance(s));
        assert_true(render_integrator(s, &opt).dims_none);
        prism_scene_free(s);
    }
}

/* The shadow rays ahead left out (whitted_shadows_ahead, shading_skips_light)
 * are ones shading cannot use: on camera packets of a scene with clear glass
 * (no diffuse term) under a point light (the set-up in lanes) and on
 * dragon5 (a directional light), every lane lit, incident and not traced
 * is unlit, an opaque back, or has a term kd ndl + ks (R.V)^n of exactly 0
 * (pow here, not phong_lobe), so its light adds nothing whatever the shadow
 * answer; and some are left out. (That shading traces any ray it needs is
 * test_whitted_packet's compare_packets.) */
static int check_left_out(const prism_scene *s, bool compat)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 96, opt.height = 72, opt.spp = 1, opt.compat = compat;
    packet_scene pk;
    packet_scene_make(s, &pk);
    whitted base = render_integrator(s, &opt);
    int li_index = first_light(s);
    assert_true(pk.flat && li_index >= 0 && pk.some_kd_black);
    const light *li = &s->lights[li_index];
    camera cam = camera_make(&s->camera, &opt);
    int left_out = 0;
    for (int y = 0; y < opt.height; y++)
        for (int x0 = 0; x0 < opt.width; x0 += SCENE_PACKET_SIZE) {
            ray r[SCENE_PACKET_SIZE];
            whitted w[SCENE_PACKET_SIZE];
            pixel_sample_setup_row(&base, &cam, &opt, 1, x0, SCENE_PACKET_SIZE, y, 0, r, w);
            surface_interaction si[SCENE_PACKET_SIZE];
            unsigned found = scene_trace_packet(&pk, s, r, 0xff, RAY_CAMERA, base.course_ties, si);
            shadow_ahead ahead[SCENE_PACKET_SIZE];
            for (int i = 0; i < SCENE_PACKET_SIZE; i++)
                ahead[i].si = NULL;
            whitted_shadows_ahead(s, &pk, li_index, r, NULL, si, NULL, found, ahead);
            for (unsigned m = found; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                const shadow_ahead *a = &ahead[i];
                if (!a->si || !a->incident || a->traced)
                    continue;
                const material *mat = si[i].mat;
                surface_side side;
                surface_arrival(s, &si[i], r[i].dir, &side);
                double ndl = v3_dot(side.N_light, a->to_light);
                if (!side.lit || (!material_is_transmissive(mat) && ndl <= 0))
                    continue; /* shading traces none here */
                const surface_hit *h = &si[i].hit;
                double dn = v3_dot(h->ng, a->to_light), de = v3_dot(h->ng, r[i].dir);
                if (!material_is_transmissive(mat) && (de < 0 ? dn <= 0 : dn >= 0))
                    continue; /* an opaque surface lit from behind: the set-up's own rule */
                vec3 R = v3_sub(v3_scale(side.N_light, 2 * v3_dot(side.N_light, a->to_light)), a->to_light);
                double rv = v3_dot(R, v3_neg(r[i].dir));
                double spec = pow_whole(rv > 0 ? rv : 0, mat->scalar[MAT_SHININESS]); /* phong_lobe's */
                rgb term = rgb_add(rgb_scale(mat->color[MAT_KD], fabs(ndl)), rgb_scale(mat->color[MAT_KS], spec));
                if (!rgb_is_black(rgb_scale(rgb_mul(term, li->color), a->scale)))
                    fail_msg("pixel (%d, %d): a shadow ray left out with a term (%g %g %g)", x0 + i, y, term.r, term.g,
                             term.b);
                left_out++;
            }
        }
    return left_out;
}

static void test_shadows_ahead_left_out(void **state)
{
    (void)state;
    prism_scene *s = load_text("SBT-raytracer 1.0\n"
                               "camera { position = (0, 0, 4); viewdir = (0, 0, -1); updir = (0, 1, 0); fov = 50; }\n"
                               "point_light { position = (2, 3, 4); color = (1, 1, 1); }\n"
                               "sphere { material = { specular = (0.9, 0.9, 0.9); shininess = 60;"
                               " transmissive = (0.8, 0.8, 0.8); index = 1.5; } }\n"
                               "translate(0, -1.2, 0, rotate(1, 0, 0, -1.5707963267948966, scale(8, square {"
                               " material = { diffuse = (0.6, 0.6, 0.6); } })))\n");
    assert_true(check_left_out(s, false) > 100);
    prism_scene_free(s);
    s = load(SHARED "/scenes/sbt/scenes/polymesh/dragon5.ray");
    if (!s)
        return;
    assert_true(check_left_out(s, true) > 100);
    prism_scene_free(s);
}

/* Every kind of hit the waves' shading lanes serve (whitted_lanes.h): glass
 * of surface and distance transmission seen from outside and inside (the
 * camera inside a sphere: TIR), a clear glass (no kd: lights_nothing), a
 * mirror, emission, shininess 0, fractional and large, a checkered floor (an
 * open square: always entered), boxes and a cylinder, a point, a spot and a
 * directional light, an index below the outside's; and hits it does not
 * serve (a cone, a Schlick glass) in the same waves. */
static const char lanes_scene[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0.2, 0.6, 0.3); viewdir = (0, -0.2, -1); updir = (0, 1, 0); fov = 100; }\n"
    "background { color = (0.3, 0.45, 0.7); }\n"
    "ambient_light { color = (0.2, 0.25, 0.3); }\n"
    "spot_light { position = (1.5, 3, 2); direction = (-0.2, -1, -0.5); color = (0.6, 0.5, 0.5); angle = 35; falloff = 4; }\n"
    "point_light { position = (-1, 4, 2); color = (0.9, 0.9, 1); quadratic_attenuation_coeff = 0.05; }\n"
    "directional_light { direction = (-0.3, -1, -0.6); color = (0.25, 0.3, 0.3); }\n"
    "translate(0, -0.5, 0, rotate(1, 0, 0, -1.5707963267948966, scale(20, 20, 1, square { material = {"
    " diffuse = checker((0.8, 0.1, 0.1), (0.8, 0.8, 0.2), 30); ambient = checker((0.08, 0.01, 0.01),"
    " (0.08, 0.08, 0.02), 30); reflective = (0.25, 0.25, 0.25); } })))\n"
    /* the camera inside this one: inside hits, TIR */
    "translate(0.1, 0.4, 0.1, scale(1.3, sphere { material = { transmissive = (0.92, 0.88, 0.9);"
    " reflective = (0.08, 0.08, 0.08); index = 1.45; transmission = surface; specular = (0.6, 0.6, 0.6);"
    " shininess = 80; diffuse = (0.03, 0.03, 0.03); } }))\n"
    /* an index below the outside's: TIR from outside, where kr counts */
    "translate(-0.2, 0.2, -3.2, scale(0.9, sphere { material = { index = 0.75; transmissive = (0.6, 0.6, 0.6);"
    " reflective = (0.2, 0.3, 0.1); specular = (0.3, 0.3, 0.3); diffuse = (0.25, 0.25, 0.25); } }))\n"
    "translate(1.7, 0.2, -1.9, scale(0.5, sphere { material = { reflective = (0.9, 0.9, 0.9); shininess = 150;"
    " specular = (0.8, 0.8, 0.8); emissive = (0, 0.04, 0); diffuse = (0.02, 0.02, 0.02); } }))\n"
    /* clear glass: no kd */
    "translate(-1.6, 0.3, -1.8, scale(0.6, sphere { material = { transmissive = (0.85, 0.9, 0.9); index = 1.3;"
    " specular = (0.8, 0.8, 0.8); shininess = 0.7; } }))\n"
    "translate(1.1, -0.2, -0.9, scale(0.35, 0.35, 0.5, cylinder { material = { reflective = (0.35, 0.35, 0.35);"
    " shininess = 10; specular = (0.5, 0.5, 0.5); diffuse = (0.4, 0.25, 0.2); } }))\n"
    "translate(-0.9, -0.25, -1.1, scale(0.45, box { material = { index = 1.25; transmissive = (0.5, 0.7, 0.5);"
    " reflective = (0.25, 0.25, 0.25); diffuse = (0.15, 0.4, 0.15); } }))\n"
    /* not served: a cone and a Schlick glass in the same waves */
    "translate(-2.2, -0.3, -0.6, scale(0.4, 0.4, 0.7, cone { material = { reflective = (0.4, 0.4, 0.4);"
    " diffuse = (0.3, 0.3, 0.1); } }))\n"
    "translate(2.1, 0.5, 0.1, scale(0.45, sphere { material = { fresnel = schlick; index = 1.55;"
    " transmissive = (0.9, 0.9, 0.9); diffuse = (0.04, 0.04, 0.04); } }))\n";

/* Whole renders with the shading lanes off and on: the same bytes. */
static void check_lanes_same_bytes(const prism_scene *s, int w, int h, int spp, int depth, double min_weight,
                                   const char *name)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = spp, opt.max_depth = depth, opt.min_weight = min_weight;
    prism_image *img[2];
    prism_error err = {0};
    for (int m = 0; m < 2; m++) {
        whitted_shading_lanes(m);
        assert_int_equal(prism_render(s, &opt, &img[m], &err), PRISM_OK);
    }
    whitted_shading_lanes(1);
    if (memcmp(img[0]->pixels, img[1]->pixels, 3 * sizeof(float) * (size_t)w * h))
        fail_msg("%s: the shading lanes change the image", name);
    for (int m = 0; m < 2; m++)
        prism_image_free(img[m]);
}

static void test_shading_lanes(void **state)
{
    (void)state;
    prism_scene *s = load_text(lanes_scene);
    double weights[] = {1.0 / 256, 0.05, 0.3, 1e-9};
    whitted_wave_counting(1);
    for (int d = 0; d <= 8; d++)
        assert_true(compare_packets(s, d < 2 ? 60 : 150, d, weights[d % 4], false) > 0);
    whitted_wave_counts n = whitted_wave_counted();
    whitted_wave_counting(0);
    /* some objects served, some not (whitted_lanes_serving: LANES_SOME): both in the waves */
    if (packet_kernels_use_avx2())
        assert_true(n.lane_rows + n.lane_gathers > 100 && n.scalar_hits > 100);
    check_lanes_same_bytes(s, 64, 48, 4, 6, 1.0 / 256, "lanes scene");
    check_lanes_same_bytes(s, 40, 30, 1, 12, 1e-9, "lanes scene, deep");
    prism_scene_free(s);
    s = load(SHARED "/bench/povray/whitted.ray");
    if (s) {
        check_lanes_same_bytes(s, 80, 60, 4, 5, 1.0 / 256, "whitted.ray");
        prism_scene_free(s);
    }
}

/* Two glass squares of different tints side by side (each ray that
 * enters one travels on inside it and leaves the scene there): waves whose
 * escapes are in air, in one medium, in two; the escape in air is the
 * background alone, in a medium tinted by it (whitted_shading.h: escape). */
static const char tinted_squares_scene[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0, 0, 4); viewdir = (0, 0, -1); updir = (0, 1, 0); fov = 50; }\n"
    "background { color = (0.2, 0.3, 0.5); }\n"
    "point_light { position = (1, 3, 4); color = (1, 1, 1); }\n"
    "translate(-0.55, 0, 0, rotate(0, 1, 0, 0.3, square { material = { diffuse = (0.1, 0.1, 0.1);"
    " transmissive = (1, 0.5, 1); index = 1.3; } }))\n"
    "translate(0.55, 0, 0, rotate(0, 1, 0, -0.3, square { material = { diffuse = (0.1, 0.1, 0.1);"
    " transmissive = (0.5, 1, 1); index = 1.3; } }))\n";

static void test_escapes_in_media(void **state)
{
    (void)state;
    prism_scene *s = load_text(tinted_squares_scene);
    assert_true(compare_packets(s, 400, 5, 1.0 / 256, false) > 0);
    assert_true(compare_packets(s, 200, 5, 1.0 / 256, true) > 0);
    check_render_same_bytes(s, 48, 36, 2, 5, false, "tinted squares");
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_whitted_scene),
        cmocka_unit_test(test_deep_glass),
        cmocka_unit_test(test_repository_scenes),
        cmocka_unit_test(test_course_scenes),
        cmocka_unit_test(test_shadows_ahead_lanes),
        cmocka_unit_test(test_shadows_ahead_left_out),
        cmocka_unit_test(test_shading_lanes),
        cmocka_unit_test(test_dims_by_distance),
        cmocka_unit_test(test_escapes_in_media),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

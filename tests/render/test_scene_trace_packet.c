/* test_scene_trace_packet.c - the packet queries (render/scene_trace_packet.h)
 * give the single-ray answers bit for bit: scene_trace_packet against
 * scene_trace and scene_shadow_packet against scene_shadow, on the Whitted
 * benchmark scene, Prism's own scenes, course scenes with meshes and the
 * course's shapes, and a scene built to tie (two spheres and a square that
 * meet); on camera packets (the renderer's), random rays from inside and
 * outside, rays along the axes and grazing the square's plane; with masks
 * of every shape and the empty one; on the AVX2 lanes and on the SSE2 ones;
 * --compat's edge ties on a mesh; the shadow packets' walk through glass,
 * and their crossings of a lone glass sphere counted in lanes.
 * And whole renders, with and without
 * meshes: packets on and off, shadows ahead on and off, 1 and 2 threads
 * give the same bytes. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "math/float_err.h"
#include "render/camera.h"
#include "render/scene_packet_lanes.h"
#include "render/scene_trace_packet.h"
#include "render/scene_trace_private.h"
#include "scene/ray_parser.h"
#include "scene/scene_accel.h"

#define SHARED PRISM_SHARED_DIR
#define N_PACKETS 3000

static uint64_t rng = 0x9e3779b97f4a7c15ull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static vec3 random_dir(void)
{
    for (;;) {
        vec3 d = v3(2 * uniform() - 1, 2 * uniform() - 1, 2 * uniform() - 1);
        if (v3_length2(d) > 1e-6 && v3_length2(d) <= 1)
            return v3_normalize(d);
    }
}

/* A point in (a little beyond) the scene's bounds. */
static vec3 random_point(const scene *s)
{
    aabb b = s->accel->world_bounds;
    vec3 lo = b.lo, hi = b.hi;
    /* huge floors: stay within a few units of the origin on such axes */
    double c[3], l[3] = {lo.x, lo.y, lo.z}, h[3] = {hi.x, hi.y, hi.z};
    for (int a = 0; a < 3; a++) {
        double lo_a = fmax(l[a], -20), hi_a = fmin(h[a], 20);
        if (!(lo_a < hi_a))
            lo_a = -1, hi_a = 1;
        double ext = hi_a - lo_a;
        c[a] = lo_a - 0.1 * ext + 1.2 * ext * uniform();
    }
    return v3(c[0], c[1], c[2]);
}

static void expect_same_hit(const surface_interaction *a, const surface_interaction *b, const char *what)
{
    const surface_hit *x = &a->hit, *y = &b->hit;
    bool same = !memcmp(&x->t, &y->t, sizeof x->t) && !memcmp(&x->p, &y->p, sizeof x->p) &&
                !memcmp(&x->p_err, &y->p_err, sizeof x->p_err) && !memcmp(&x->ng, &y->ng, sizeof x->ng) &&
                !memcmp(&x->ns, &y->ns, sizeof x->ns) && !memcmp(&x->u, &y->u, sizeof x->u) &&
                !memcmp(&x->v, &y->v, sizeof x->v) && x->object == y->object && x->prim == y->prim &&
                !memcmp(&x->b1, &y->b1, sizeof x->b1) && !memcmp(&x->b2, &y->b2, sizeof x->b2) &&
                x->part == y->part && x->flat == y->flat && x->open == y->open && x->ns_turned == y->ns_turned &&
                a->medium_inside == b->medium_inside && a->medium_outside == b->medium_outside &&
                !memcmp(a->mat->color, b->mat->color, sizeof a->mat->color) &&
                !memcmp(a->mat->scalar, b->mat->scalar, sizeof a->mat->scalar) &&
                !memcmp(a->mat->color_map, b->mat->color_map, sizeof a->mat->color_map) &&
                a->mat->model == b->mat->model;
    if (!same)
        fail_msg("%s: packet hit differs: object %u t %.17g vs object %u t %.17g", what, x->object, x->t, y->object,
                 y->t);
}

static int eye_packets; /* check_packet's packets from one point (the eye entry's) */

/* One packet of rays through both queries, closest hits and shadows. */
static void check_packet(const packet_scene *ps, const scene *s, const ray r[8], unsigned active, bool course_ties,
                         const char *what)
{
    surface_interaction got[8], want;
    unsigned found = scene_trace_packet(ps, s, r, active, RAY_CAMERA, course_ties, got);
    assert_int_equal(found & ~active, 0);
    for (int i = 0; i < 8; i++) {
        if (!(active >> i & 1))
            continue;
        bool hit = scene_trace(s, &r[i], RAY_CAMERA, course_ties, &want, NULL);
        if (hit != (bool)(found >> i & 1))
            fail_msg("%s: lane %d: packet says %s, single ray %s", what, i, found >> i & 1 ? "hit" : "miss",
                     hit ? "hit" : "miss");
        if (hit)
            expect_same_hit(&got[i], &want, what);
    }
    /* The same query from rays given in lanes (scene_trace_packet_lanes), the
     * lanes outside active holding other finite rays: the same hits. */
    packet_rays pr;
    for (int i = 0; i < 8; i++) {
        const ray *q = active >> i & 1 ? &r[i] : &r[(i + 3) % 8];
        pr.o[0][i] = q->org.x, pr.o[1][i] = q->org.y, pr.o[2][i] = q->org.z;
        pr.d[0][i] = -q->dir.y, pr.d[1][i] = q->dir.x, pr.d[2][i] = q->dir.z;
        if (active >> i & 1)
            pr.d[0][i] = q->dir.x, pr.d[1][i] = q->dir.y;
    }
    packet_rays_complete(&pr, 8);
    surface_interaction got_lanes[8];
    unsigned found_lanes = scene_trace_packet_lanes(ps, s, r, &pr, active, RAY_CAMERA, course_ties, got_lanes);
    assert_int_equal(found_lanes, found);
    for (int i = 0; i < 8; i++)
        if (found >> i & 1)
            expect_same_hit(&got_lanes[i], &got[i], what);
    /* Rays that all start at one point: the eye packets' entry
     * (scene_trace_packet_eye, its terms made for that point, every lane
     * from there) gives the same hits, and the same arrays. */
    int first = active ? __builtin_ctz(active) : 0;
    bool shared = active != 0;
    for (int i = 0; i < 8; i++)
        shared &= !(active >> i & 1) || !memcmp(&r[i].org, &r[first].org, sizeof r[i].org);
    if (shared) {
        packet_eye pe;
        packet_eye_make(ps, r[first].org, &pe);
        packet_rays er;
        for (int i = 0; i < 8; i++) {
            const ray *q = active >> i & 1 ? &r[i] : &r[first];
            er.o[0][i] = q->org.x, er.o[1][i] = q->org.y, er.o[2][i] = q->org.z;
            er.d[0][i] = q->dir.x, er.d[1][i] = q->dir.y, er.d[2][i] = q->dir.z;
            er.tmax[i] = INFINITY;
        }
        surface_interaction got_eye[8];
        packet_finish hits;
        bool arrays;
        unsigned found_eye = scene_trace_packet_eye(ps, &pe, 0, s, r, &er, active, course_ties, got_eye, &hits, &arrays);
        assert_int_equal(found_eye, found);
        for (int i = 0; i < 8; i++) {
            if (!(found >> i & 1))
                continue;
            expect_same_hit(&got_eye[i], &got[i], what);
            if (arrays) {
                const surface_hit *h = &got[i].hit;
                vec3 p = v3(hits.p[0][i], hits.p[1][i], hits.p[2][i]);
                vec3 e = v3(hits.p_err[0][i], hits.p_err[1][i], hits.p_err[2][i]);
                vec3 n = v3(hits.ng[0][i], hits.ng[1][i], hits.ng[2][i]);
                assert_memory_equal(&p, &h->p, sizeof p);
                assert_memory_equal(&e, &h->p_err, sizeof e);
                assert_memory_equal(&n, &h->ng, sizeof n);
            }
        }
        eye_packets++;
    }
    /* Shadow rays: some from the hits towards a point, some free. */
    ray sr[8];
    double t_max[8];
    int start[8];
    bool inside[8];
    vec3 light = random_point(s);
    for (int i = 0; i < 8; i++) {
        vec3 org = found >> i & 1 ? got[i].hit.p : r[i].org;
        vec3 d = v3_sub(light, org);
        if (i % 3 == 2) {
            sr[i] = ray_make(org, r[i].dir);
            t_max[i] = i % 2 ? INFINITY : 1 + 10 * uniform();
        } else {
            sr[i] = ray_make(org, v3_normalize(d));
            t_max[i] = v3_length(d);
        }
        start[i] = found >> i & 1 ? (int)got[i].hit.object : -1;
        inside[i] = uniform() < 0.3;
    }
    rgb ans[8];
    for (int i = 0; i < 8; i++)
        ans[i] = rgb_make(-7, -7, -7);
    scene_shadow_packet(ps, s, sr, t_max, start, inside, active, ans);
    for (int i = 0; i < 8; i++) {
        if (!(active >> i & 1)) {
            assert_true(ans[i].r == -7);
            continue;
        }
        rgb w = scene_shadow(s, &sr[i], t_max[i], start[i], inside[i], NULL);
        if (memcmp(&w, &ans[i], sizeof w))
            fail_msg("%s: shadow lane %d: packet (%.17g %.17g %.17g), single (%.17g %.17g %.17g)", what, i,
                     ans[i].r, ans[i].g, ans[i].b, w.r, w.g, w.b);
    }
}

/* Camera packets as the renderer makes them (8 pixels of a row), random
 * rays, axis rays and rays grazing z = 0 of some square; all masks. */
static void check_scene(scene *s, bool course_ties, const char *what)
{
    packet_scene ps;
    packet_scene_make(s, &ps);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 96, opt.height = 72;
    camera cam = camera_make(&s->camera, &opt);
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (int n = 0; n < N_PACKETS; n++) {
            ray r[8];
            int kind = n % 4;
            int px = (n * 8) % opt.width, py = (n * 8 / opt.width) % opt.height;
            vec3 org = random_point(s);
            for (int i = 0; i < 8; i++) {
                if (kind <= 1) { /* the camera's */
                    r[i] = camera_ray(&cam, (px + i + uniform()) / opt.width, (py + uniform()) / opt.height);
                } else if (kind == 2) { /* random, from one point or from anywhere */
                    r[i] = ray_make(n % 8 < 4 ? org : random_point(s), random_dir());
                } else { /* along the axes and grazing the plane z = 0 of an object */
                    vec3 d = i % 4 == 0   ? v3(1, 0, 0)
                             : i % 4 == 1 ? v3(0, -1, 0)
                             : i % 4 == 2 ? v3(0, 0, i < 4 ? 1 : -1)
                                          : v3_normalize(v3(uniform() - 0.5, 1e-9 * (uniform() - 0.5), 1));
                    r[i] = ray_make(random_point(s), d);
                }
            }
            unsigned active = kind == 0 ? 0xff : (unsigned)(uniform() * 256);
            check_packet(&ps, s, r, active, course_ties, what);
        }
        check_packet(&ps, s, (ray[8]){{{0, 0, 0}, {0, 0, 1}}}, 0, course_ties, what); /* the empty packet */
    }
    packet_force_sse2(0);
}

/* packet_eye_aim / packet_eye_misses: no ray through a block of pixels
 * meets the box of an object the block's misses name (the renderer's block
 * widened as render.c widens it), for rays through every part of the
 * block's pixels, their edges and corners too: their box bits in the lanes
 * (AVX2 and SSE2) are clear, and the eye entry gives the same hits with the
 * misses as without. Cameras: the scene's and random ones (eyes anywhere,
 * u and v of any size, not orthogonal). *named counts the objects named,
 * *all the blocks where every object is (the eye entry's early answer). */
static void check_eye_misses(scene *s, const char *what, int *named, int *all)
{
    packet_scene ps;
    packet_scene_make(s, &ps);
    if (!ps.flat || !ps.analytic || ps.obj.n > PACKET_WALK_MAX)
        return;
    for (int c = 0; c < 30; c++) {
        prism_render_options opt;
        prism_render_options_default(&opt);
        opt.width = 8 + (int)(uniform() * 300), opt.height = 2 + (int)(uniform() * 200);
        camera cam = camera_make(&s->camera, &opt);
        if (c % 3) {
            vec3 look = random_dir(), up = random_dir();
            cam.eye = random_point(s);
            cam.look = v3_scale(look, 0.5 + uniform());
            cam.u = v3_scale(v3_normalize(v3_cross(look, up)), 0.05 + 3 * uniform());
            cam.v = v3_add(v3_scale(up, 0.05 + 3 * uniform()), v3_scale(look, uniform() - 0.5));
        }
        packet_eye pe;
        packet_eye_make(&ps, cam.eye, &pe);
        packet_eye_aim(&ps, &pe, cam.look, cam.u, cam.v, opt.width, opt.height);
        const double W = opt.width, H = opt.height, pad = 0.01;
        for (int b = 0; b < 300; b++) {
            int nx = 1 + (int)(uniform() * 8), ny = 1 + (int)(uniform() * 2);
            int x0 = (int)(uniform() * (opt.width - nx + 1)), y0 = (int)(uniform() * (opt.height - ny + 1));
            const double xr[2] = {(x0 - pad) / W - 0.5, (x0 + nx + pad) / W - 0.5};
            const double yr[2] = {(H - y0 - ny - pad) / H - 0.5, (H - y0 + pad) / H - 0.5};
            unsigned misses = packet_eye_misses(&pe, xr, yr);
            if (!misses)
                continue;
            *named += __builtin_popcount(misses);
            *all += misses == (1u << ps.obj.n) - 1;
            for (int n = 0; n < 4; n++) {
                ray r[8];
                packet_rays er;
                for (int i = 0; i < 8; i++) {
                    /* the pixels' edges and corners (jitter 0 or 1) as well as inside */
                    int px = x0 + (int)(uniform() * nx), py = y0 + (int)(uniform() * ny), e = (n + i) % 3;
                    double jx = e == 0 ? 0 : e == 1 ? 1 : uniform(), jy = i % 2 ? uniform() : (double)(n % 2);
                    r[i] = camera_ray(&cam, (px + jx) / W, (H - 1 - py + jy) / H);
                    er.o[0][i] = r[i].org.x, er.o[1][i] = r[i].org.y, er.o[2][i] = r[i].org.z;
                    er.d[0][i] = r[i].dir.x, er.d[1][i] = r[i].dir.y, er.d[2][i] = r[i].dir.z;
                    er.tmax[i] = INFINITY;
                }
                for (int sse2 = 0; sse2 < 2; sse2++) {
                    packet_force_sse2(sse2);
                    packet_lanes pl;
                    (sse2 ? packet_lanes_sse2 : packet_lanes_avx2)(&ps.obj, &er, 0xff, false, &pl);
                    for (unsigned m = misses; m; m &= m - 1)
                        if (pl.box[__builtin_ctz(m)])
                            fail_msg("%s: camera %d: object lane %d named missed, but rays %#x meet its box", what, c,
                                     __builtin_ctz(m), pl.box[__builtin_ctz(m)]);
                    surface_interaction with[8], without[8];
                    packet_finish hits;
                    bool arrays;
                    unsigned found = scene_trace_packet_eye(&ps, &pe, misses, s, r, &er, 0xff, false, with, &hits, &arrays);
                    unsigned want = scene_trace_packet_eye(&ps, &pe, 0, s, r, &er, 0xff, false, without, &hits, &arrays);
                    assert_int_equal(found, want);
                    for (int i = 0; i < 8; i++)
                        if (found >> i & 1)
                            expect_same_hit(&with[i], &without[i], what);
                }
                packet_force_sse2(0);
            }
        }
    }
}

static void test_eye_misses(void **state)
{
    (void)state;
    const char *paths[] = {SHARED "/bench/povray/whitted.ray", PRISM_SOURCE_DIR "/scenes/whitted.ray",
                           SHARED "/scenes/sbt/scenes/box.ray", SHARED "/scenes/sbt/scenes/cylinder.ray",
                           SHARED "/scenes/sbt/scenes/reflection.ray", SHARED "/scenes/sbt/scenes/easy2.ray"};
    int named = 0, all = 0, read = 0;
    for (size_t i = 0; i < sizeof paths / sizeof paths[0]; i++) {
        scene *s = NULL;
        prism_error err = {0};
        if (prism_scene_load(paths[i], &s, &err) != PRISM_OK)
            continue;
        read++;
        check_eye_misses(s, paths[i], &named, &all);
        prism_scene_free(s);
    }
    if (!read)
        skip();
    /* (the scene's own camera over the Whitted scene alone names thousands) */
    if (named < 1000 || all < 100)
        fail_msg("only %d objects named missed, %d blocks with every object", named, all);
}

static void check_file(const char *path, bool course_ties)
{
    scene *s = NULL;
    prism_error err = {0};
    if (prism_scene_load(path, &s, &err) != PRISM_OK) {
        fprintf(stderr, "skipped: %s not readable\n", path);
        skip();
    }
    check_scene(s, course_ties, path);
    prism_scene_free(s);
}

static void test_whitted_benchmark(void **state)
{
    (void)state;
    check_file(SHARED "/bench/povray/whitted.ray", false);
}

static void test_own_scenes(void **state)
{
    (void)state;
    const char *names[] = {"whitted.ray", "prism.ray", "soft_shapes.ray", "caustic.ray", "rainbow.ray"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/scenes/%s", PRISM_SOURCE_DIR, names[i]);
        check_file(path, false);
    }
}

/* Meshes: the tree's order and the packet mesh kernel; --compat's ties. */
static void test_course_scenes(void **state)
{
    (void)state;
    /* trimesh2: vertex materials (resolved at each hit) */
    const char *names[] = {"polymesh/dragon1.ray", "polymesh/trimesh1.ray", "polymesh/trimesh2.ray",
                           "polymesh/z-polytest.ray", "cone.ray", "cylinder.ray", "box.ray", "reflection.ray",
                           "easy2.ray", "hitchcock.ray"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/scenes/sbt/scenes/%s", SHARED, names[i]);
        check_file(path, false);
        check_file(path, true);
    }
}

/* A scene from .ray text, prepared, with its packet view (flat). */
static scene *parse_flat(const char *text, const char *name, packet_scene *ps)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, name, &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    packet_scene_make(s, ps);
    assert_true(ps->flat);
    return s;
}

/* Exact ties and touching surfaces: two unit spheres that touch, a square
 * through both centres, a glass sphere inside a box. */
static void test_ties(void **state)
{
    (void)state;
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                       "point_light { position = (2, 5, 3); color = (1,1,1); }\n"
                       "translate(-1,0,0, sphere { material = { diffuse = (1,0,0); }; })\n"
                       "translate(1,0,0, sphere { material = { diffuse = (0,1,0); transmissive = (0.5,0.5,0.5); }; })\n"
                       "scale(4, square { material = { diffuse = (0,0,1); }; })\n"
                       "translate(0,0,-1, scale(4, square { material = { diffuse = (1,1,0); }; }))\n"
                       "translate(0,2,0, scale(1.5, box { material = { diffuse = (1,1,1); transmissive = (0.9,0.9,0.9); }; }))\n"
                       "translate(0,2,0, scale(0.5, sphere { material = { diffuse = (1,1,1); }; }))\n"
                       "translate(0,-2,0, cylinder { material = { diffuse = (1,1,1); }; })\n";
    packet_scene ps;
    scene *s = parse_flat(text, "ties.ray", &ps);
    check_scene(s, false, "ties");
    prism_scene_free(s);
}

/* A scene the lanes find and finish every closest hit of (analytic), from
 * .ray text: checked with and without --compat's ties. */
static scene *check_analytic_text(const char *text, const char *what, packet_scene *ps)
{
    scene *s = parse_flat(text, what, ps);
    assert_true(ps->analytic);
    check_scene(s, false, what);
    check_scene(s, true, what);
    return s;
}

/* Spheres and squares only (closest hits found and finished in the lanes,
 * packet_scene.analytic): touching spheres, a checkered sphere (its uv),
 * squares through their centres, rotated and unevenly scaled shapes, a
 * checkered floor. */
static void test_analytic(void **state)
{
    (void)state;
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0.3,1.5,6); viewdir = (0,-0.2,-1); updir = (0,1,0); }\n"
                       "point_light { position = (2, 5, 3); color = (1,1,1); }\n"
                       "translate(-1,0,0, sphere { material = { diffuse = checker((1,0,0), (0,0,1), 7); }; })\n"
                       "translate(1,0,0, sphere { material = { diffuse = (0,1,0); transmissive = (0.5,0.5,0.5); "
                       "index = 1.5; }; })\n"
                       "scale(4, square { material = { diffuse = (0,0,1); reflective = (0.3,0.3,0.3); }; })\n"
                       "translate(0,1.5,-1, rotate(1,1,0,0.7, scale(2,0.5,1.3, sphere { material = { "
                       "specular = (1,1,1); shininess = 30; diffuse = (0.2,0.2,0.2); }; })))\n"
                       "translate(0,2,0.5, rotate(0.2,1,0.3,1.1, scale(1.7,0.6,1, square { material = { "
                       "diffuse = (1,1,0); }; })))\n"
                       "translate(0,-1,0, rotate(1,0,0,-1.5707963267948966, scale(100,100,1, square { material = { "
                       "ambient = checker((0.1,0,0), (0,0.1,0), 300); diffuse = checker((0.9,0,0), (0,0.9,0), 300); "
                       "}; })))\n";
    packet_scene ps;
    scene *s = check_analytic_text(text, "analytic", &ps);
    /* Far origins straight at the first sphere's centre: o + t d rounds to
     * the centre itself, which the single test calls a miss (a zero-length
     * point); the shadow lanes, which skip the point, must too. */
    ray far[8];
    unsigned miss_far = 0;
    for (int i = 0; i < 8; i++) {
        double x = ldexp(1.0, 50 + i);
        far[i] = ray_make(v3(-1 + x, 0, 0), v3(-1, 0, 0));
        surface_interaction si;
        if (!scene_trace(s, &far[i], RAY_CAMERA, false, &si, NULL))
            miss_far |= 1u << i;
    }
    assert_int_not_equal(miss_far, 0); /* the case is there */
    double t_max[8];
    int start[8];
    bool inside[8];
    for (int i = 0; i < 8; i++)
        t_max[i] = INFINITY, start[i] = -1, inside[i] = false;
    rgb ans[8];
    packet_force_sse2(0);
    scene_shadow_packet(&ps, s, far, t_max, start, inside, 0xff, ans);
    for (int i = 0; i < 8; i++) {
        rgb w = scene_shadow(s, &far[i], t_max[i], start[i], inside[i], NULL);
        assert_memory_equal(&w, &ans[i], sizeof w);
    }
    packet_force_sse2(1);
    scene_shadow_packet(&ps, s, far, t_max, start, inside, 0xff, ans);
    for (int i = 0; i < 8; i++) {
        rgb w = scene_shadow(s, &far[i], t_max[i], start[i], inside[i], NULL);
        assert_memory_equal(&w, &ans[i], sizeof w);
    }
    packet_force_sse2(0);
    check_packet(&ps, s, far, 0xff, false, "analytic, far origins");
    prism_scene_free(s);
}

/* The shadow packets' glass walk (the lanes' sphere and square hits fed to
 * shadow_walk_hits): overlapping glass spheres of kt per crossing and of
 * kt^distance with distinct channels (the products' order shows), a glass
 * square, an opaque sphere; shadow rays from inside and outside the spheres
 * and from their surfaces, towards points (inside a sphere too) and to
 * infinity, every mask; the same bits as scene_shadow, AVX2 and SSE2. */
/* scene_shadow_packet on the rays in active, each answer against
 * scene_shadow's bit for bit (what and n name the packet in a failure);
 * the answers into ans. */
static void expect_shadows_single(const packet_scene *ps, const scene *s, const ray sr[8], const double t_max[8],
                                  const int start[8], const bool inside[8], unsigned active, const char *what, int n,
                                  rgb ans[8])
{
    scene_shadow_packet(ps, s, sr, t_max, start, inside, active, ans);
    for (unsigned m = active; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        rgb w = scene_shadow(s, &sr[i], t_max[i], start[i], inside[i], NULL);
        if (memcmp(&w, &ans[i], sizeof w))
            fail_msg("%s: packet %d lane %d (t_max %.17g): packet (%.17g %.17g %.17g), single (%.17g %.17g %.17g)",
                     what, n, i, t_max[i], ans[i].r, ans[i].g, ans[i].b, w.r, w.g, w.b);
    }
}

static void test_glass_walk(void **state)
{
    (void)state;
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                       "point_light { position = (2, 5, 3); color = (1,1,1); }\n"
                       "translate(0.7,0.2,0, scale(0.9, sphere { material = { diffuse = (0.1,0.1,0.1); "
                       "transmissive = (0.95,0.8,0.6); transmission = surface; index = 1.5; }; }))\n"
                       "translate(-0.4,0,0.3, scale(1.2,0.8,1, sphere { material = { diffuse = (0.1,0.1,0.1); "
                       "transmissive = (0.9,0.7,0.35); transmission = surface; index = 1.3; }; }))\n"
                       "translate(0.2,-0.6,-0.8, scale(0.7, sphere { material = { diffuse = (0.1,0.1,0.1); "
                       "transmissive = (0.5,0.6,0.7); transmission = distance; }; }))\n"
                       "translate(0,0.3,0.1, rotate(1,0.3,0,0.8, scale(3, square { material = { "
                       "diffuse = (0.2,0.2,0.2); transmissive = (0.8,0.9,0.7); transmission = surface; }; })))\n"
                       "translate(-1.5,1.2,-0.5, scale(0.4, sphere { material = { diffuse = (1,0,0); }; }))\n";
    packet_scene ps;
    scene *s = parse_flat(text, "glass.ray", &ps);
    assert_true(ps.analytic);
    int tinted = 0, twice = 0, n_rays = 0;
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (int n = 0; n < 4000; n++) {
            ray sr[8];
            double t_max[8];
            int start[8];
            bool inside[8];
            vec3 light = n % 3 ? random_point(s) : v3(0.7, 0.2, 0.1); /* (in the first sphere) */
            for (int i = 0; i < 8; i++) {
                vec3 org = random_point(s);
                start[i] = -1;
                inside[i] = false;
                if (n % 2) { /* from a surface, as shading leaves it */
                    surface_interaction si;
                    if (scene_trace(s, &(ray){org, random_dir()}, RAY_CAMERA, false, &si, NULL)) {
                        vec3 to = v3_normalize(v3_sub(light, si.hit.p));
                        org = offset_ray_origin(si.hit.p, si.hit.p_err, si.hit.ng, to);
                        start[i] = (int)si.hit.object;
                        inside[i] = v3_dot(to, si.hit.ng) < 0;
                    }
                }
                vec3 d = v3_sub(light, org);
                if (n % 5 == 4) { /* towards a light at infinity */
                    sr[i] = ray_make(org, v3_normalize(d));
                    t_max[i] = INFINITY;
                } else {
                    sr[i] = ray_make(org, v3_normalize(d));
                    t_max[i] = v3_length(d);
                }
            }
            unsigned active = n % 4 == 0 ? 0xff : (unsigned)n & 0xff;
            rgb w[8];
            expect_shadows_single(&ps, s, sr, t_max, start, inside, active, "glass walk", n, w);
            for (unsigned m = active; m; m &= m - 1) {
                int i = __builtin_ctz(m);
                n_rays++;
                tinted += w[i].r > 0 && w[i].r < 1;
                twice += w[i].r == 0.95 * 0.95 || w[i].g == 0.7 * 0.7;
            }
        }
    }
    packet_force_sse2(0);
    /* the cases are there: tinted answers, and two crossings of one sphere */
    assert_true(tinted > n_rays / 10);
    assert_true(twice > 100);
    prism_scene_free(s);
}

/* Shadow ray k aimed at 1 - 10^-(k mod 16) of the unit sphere's radius
 * off its centre (object o), across the ray, from outside or (inside) from
 * just past its entry; its length by k: the exit's t times 1 +- 1e-3 ..
 * 1e-12 or 1, infinite, or halfway to the exit. */
static void aim_near_the_exit(const scene *s, const object *o, uint32_t id, int k, bool inside, ray *sr,
                              double *t_max, int *start, bool *start_inside)
{
    static const double near_exit[] = {-1e-3, -1e-6, -1e-9, -1e-12, 0, 1e-12, 1e-9, 1e-6, 1e-3};
    vec3 u = random_dir();
    vec3 from = v3_scale(u, 2 + (k % 4 ? 3 : 500) * uniform());
    vec3 side = v3_normalize(v3_cross(u, v3(0.3, 0.5, 0.8)));
    double off = 1 - pow(10, -(double)(k % 16)) * (0.5 + 0.5 * uniform());
    vec3 org = xf_point(&o->xf, from);
    *sr = ray_make(org, v3_sub(xf_point(&o->xf, v3_scale(side, off)), org));
    if (k % 3 == 0)
        sr->dir = v3_normalize(sr->dir);
    *start = -1, *start_inside = false;
    object_hit in, out;
    double t_in = intersect_object(s, o, sr, INFINITY, &in, false);
    if (t_in == INFINITY) {
        *t_max = 10 * uniform();
        return;
    }
    ray past = ray_make(ray_at(sr, t_in), sr->dir); /* (the exit from the entry) */
    double exit = intersect_object(s, o, &past, INFINITY, &out, false);
    double t_exit = t_in + (exit < INFINITY ? exit : 0);
    if (inside) { /* the first crossing leaves */
        double skip = t_in + 1e-6 * (t_exit - t_in);
        sr->org = ray_at(sr, skip);
        t_exit -= skip;
        *start = (int)id, *start_inside = true;
    }
    int c = k % 11;
    *t_max = c < 9 ? t_exit * (1 + near_exit[c]) : c == 9 ? INFINITY : 0.5 * t_exit;
}

/* Shadow rays whose walk meets one kt-per-crossing sphere alone, their
 * crossings counted in lanes (shadow_sphere_crossings_*): aimed near its
 * rim, lights near the exit, inside the sphere and at infinity, rays from
 * outside and from just inside (aim_near_the_exit); a uniformly scaled
 * sphere (the regular groups' diagonal transform) and a rotated, stretched
 * one; AVX2 and SSE2: scene_shadow's answers bit for bit, both crossing
 * counts seen. */
static void test_crossed_sphere_exits(void **state)
{
    (void)state;
    const char *texts[2] = {
        "SBT-raytracer 1.0\ncamera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
        "translate(0.7,1.1,0, scale(0.9, sphere { material = { diffuse = (0.1,0.1,0.1); "
        "transmissive = (0.95,0.95,0.95); transmission = surface; index = 1.5; }; }))\n"
        "translate(-3,0.5,-2, scale(0.5, sphere { material = { diffuse = (1,0,0); }; }))\n",
        "SBT-raytracer 1.0\ncamera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
        "translate(-0.3,0.4,0.2, rotate(1,0.3,0.2,0.9, scale(0.8,1.3,0.6, sphere { material = { "
        "diffuse = (0.1,0.1,0.1); transmissive = (0.9,0.7,0.35); transmission = surface; index = 1.3; }; })))\n"
        "translate(3,-1,2, scale(0.5, sphere { material = { diffuse = (1,0,0); }; }))\n"};
    for (int t = 0; t < 2; t++) {
        packet_scene ps;
        scene *s = parse_flat(texts[t], "crossed.ray", &ps);
        int j = s->materials[s->objects[ps.id[0]].material].color[MAT_KT].r > 0 ? 0 : 1; /* the glass sphere's lane */
        assert_int_equal(ps.shadow.crossed_spheres, 1u << j);
        const object *o = &s->objects[ps.id[j]];
        const double kt = s->materials[o->material].color[MAT_KT].r;
        int once = 0, twice = 0;
        for (int q = 0; q < 6000; q++) { /* 3000 packets on AVX2, the same on SSE2 */
            packet_force_sse2(q >= 3000);
            struct { ray r[8]; double t_max[8]; int start[8]; bool inside[8]; } p;
            int n = q % 3000;
            for (int i = 0; i < 8; i++)
                aim_near_the_exit(s, o, ps.id[j], n * 8 + i, n % 2, &p.r[i], &p.t_max[i], &p.start[i], &p.inside[i]);
            unsigned active = n % 4 == 0 ? 0xff : (unsigned)(n * 37) & 0xff;
            rgb w[8];
            expect_shadows_single(&ps, s, p.r, p.t_max, p.start, p.inside, active, "crossed sphere", q, w);
            for (unsigned m = active; m; m &= m - 1)
                once += w[__builtin_ctz(m)].r == kt, twice += w[__builtin_ctz(m)].r == kt * kt;
        }
        packet_force_sse2(0);
        assert_true(once > 2000 && twice > 2000);
        prism_scene_free(s);
    }
}

/* Few enough spheres and squares for the lanes' walk (PACKET_WALK_MAX):
 * touching spheres, squares through their centres and along their meeting
 * plane, equal boxes (exact ties of entry and of t). */
static void test_analytic_walk(void **state)
{
    (void)state;
    const char *texts[] = {
        "SBT-raytracer 1.0\n"
        "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
        "translate(-1,0,0, sphere { material = { diffuse = (1,0,0); }; })\n"
        "translate(1,0,0, sphere { material = { diffuse = (0,1,0); }; })\n"
        "scale(4, square { material = { diffuse = (0,0,1); }; })\n"
        "rotate(0,1,0,1.5707963267948966, scale(4, square { material = { diffuse = (1,1,0); }; }))\n",
        "SBT-raytracer 1.0\n"
        "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
        "sphere { material = { diffuse = (1,0,0); }; }\n"
        "sphere { material = { diffuse = (0,1,0); }; }\n"
        "translate(0,0,1, scale(2, square { material = { diffuse = (0,0,1); }; }))\n",
        "SBT-raytracer 1.0\n"
        "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
        "scale(3, square { material = { diffuse = (0,0,1); }; })\n"
        "translate(0,0,0.5, scale(0.5, sphere { material = { diffuse = (1,0,0); }; }))\n",
        "SBT-raytracer 1.0\n"
        "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
        "translate(0.3,0.2,0, sphere { material = { diffuse = (1,0,0); }; })\n",
    };
    for (size_t k = 0; k < sizeof texts / sizeof texts[0]; k++) {
        packet_scene ps;
        scene *s = parse_flat(texts[k], "walk.ray", &ps);
        assert_true(ps.analytic);
        assert_true(ps.obj.n <= PACKET_WALK_MAX);
        check_scene(s, false, "analytic walk");
        prism_scene_free(s);
    }
}

/* Boxes in the lanes (box_lanes.h; packet_scene.analytic with spheres and
 * squares): rotated, unevenly scaled and touching boxes (exact ties of
 * entry, t and faces), a sphere inside a glass box, a box under a square's
 * plane, checkered boxes (their uv: box_intersect's for the physical
 * model, the course's for its own) and the course's textured boxes; closest hits and the shadow walk through glass boxes. */
static void test_boxes(void **state)
{
    (void)state;
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0.3,1.5,6); viewdir = (0,-0.2,-1); updir = (0,1,0); }\n"
                       "point_light { position = (2, 5, 3); color = (1,1,1); }\n"
                       "rotate(1,1,1,1.5, box { material = { diffuse = (0.8,0.8,0.3); transmissive = (0.5,0.6,0.7); "
                       "index = 1.3; }; })\n"
                       "scale(0.7, sphere { material = { diffuse = (0.5,0.5,0.9); transmissive = (0.9,0.9,0.9); "
                       "index = 1.8; }; })\n"
                       "translate(1,0,0, box { material = { diffuse = checker((1,0,0), (0,0,1), 0.25); }; })\n"
                       "translate(2,0,0, box { material = { diffuse = (0,1,0); }; })\n"
                       "translate(0.5,2,-1, rotate(0,1,0,0.6, box { material = { model = physical; "
                       "diffuse = checker((1,1,1), (0,0,0), 0.125); }; }))\n"
                       "translate(-1.5,1,0.2, rotate(0.3,1,0.2,0.9, scale(1.5,0.4,0.8, box { material = { "
                       "diffuse = (1,1,0); specular = (1,1,1); shininess = 20; }; })))\n"
                       "translate(0,-0.5,0, rotate(1,0,0,-1.5707963267948966, scale(10,10,1, square { material = { "
                       "diffuse = (0.9,0.9,0.9); }; })))\n"
                       "translate(-2,-1,-1, scale(2, box { material = { diffuse = (0.2,0.2,0.2); "
                       "transmissive = (0.8,0.7,0.6); transmission = distance; }; }))\n";
    packet_scene ps;
    prism_scene_free(check_analytic_text(text, "boxes", &ps));
    const char *names[] = {"sphere_box.ray", "texture_box.ray", "box_png.ray", "texture_box_png.ray"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/scenes/sbt/scenes/%s", SHARED, names[i]);
        check_file(path, true);
    }
}

/* Cylinders in the lanes (cylinder_lanes.h): open and capped, rotated and
 * unevenly scaled, a glass one (the shadow walk), a physical checkered one
 * (its uv), one standing on a box's face and one through a sphere; course
 * scenes with cylinders. */
static void test_cylinders(void **state)
{
    (void)state;
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0.3,1.5,6); viewdir = (0,-0.2,-1); updir = (0,1,0); }\n"
                       "point_light { position = (2, 5, 3); color = (1,1,1); }\n"
                       "rotate(1,0,0,-1.5707963267948966, cylinder { capped = false; material = { "
                       "diffuse = (0.8,0.3,0.3); }; })\n"
                       "translate(1.5,0,0, rotate(1,1,0,0.8, scale(0.5,0.7,2, cylinder { material = { "
                       "diffuse = (0.2,0.2,0.2); transmissive = (0.7,0.8,0.9); index = 1.4; }; })))\n"
                       "translate(-1.5,0.5,0, cylinder { material = { model = physical; "
                       "diffuse = checker((1,1,1), (0,0,0), 0.25); }; })\n"
                       "translate(0,-1,0, scale(3,1,3, box { material = { diffuse = (0.5,0.5,0.5); }; }))\n"
                       "translate(0,-0.5,1.5, rotate(1,0,0,-1.5707963267948966, scale(0.3,0.3,1, cylinder { "
                       "material = { diffuse = (0,1,0); }; })))\n"
                       "translate(-0.5,1.5,0.5, scale(0.6, sphere { material = { diffuse = (0,0,1); }; }))\n"
                       "translate(-0.5,1.5,0.5, rotate(0,1,0,0.4, scale(0.2,0.2,2, cylinder { capped = false; "
                       "material = { diffuse = (1,1,0); transmissive = (0.5,0.5,0.5); }; })))\n";
    packet_scene ps;
    prism_scene_free(check_analytic_text(text, "cylinders", &ps));
    const char *names[] = {"cylinder.ray", "simple/sphere_refract3.ray", "simple/cylinder_refract.ray",
                           "simple/box_cyl_transp_shadow.ray", "simple/texture_map.ray"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/scenes/sbt/scenes/%s", SHARED, names[i]);
        check_file(path, true);
    }
}

/* A coordinate that meets the box planes often: a plane of object lane j
 * (lo or hi on axis a), a point near the scene, or a signed zero. */
static double edge_coordinate(const packet_scene *ps, int a, const vec3 *near)
{
    double u = uniform();
    if (u < 0.35) {
        size_t j = (size_t)(uniform() * (double)ps->obj.n);
        return ps->obj.box[j][a + (uniform() < 0.5 ? 0 : 3)].v[0];
    }
    if (u < 0.4)
        return uniform() < 0.5 ? 0.0 : -0.0;
    return a == 0 ? near->x : a == 1 ? near->y : near->z;
}

/* The lanes' box tests (packet_lanes_*: which boxes each ray meets and where
 * it enters them, bit for bit) against object_bvh_flat_candidates (the
 * single ray's flat_slabs) on the rays that try them hardest: origins on
 * the boxes' planes, direction components of +0, -0, tiny and huge, rays
 * along the axes, finite and infinite t_max, shared and scattered origins,
 * every mask. */
static void check_box_lanes(const scene *s, bool regular, const char *what)
{
    packet_scene ps;
    packet_scene_make(s, &ps);
    if (!ps.flat)
        return;
    static packet_lanes pl;
    for (int sse2 = 0; sse2 < 2; sse2++) {
        if (!sse2 && !__builtin_cpu_supports("avx2"))
            continue;
        for (int n = 0; n < 20000; n++) {
            packet_rays pr;
            vec3 shared = random_point(s);
            ray r[8];
            double t_max[8];
            for (int i = 0; i < 8; i++) {
                vec3 near = n % 3 ? shared : random_point(s);
                vec3 o = n % 5 == 0 ? near
                                    : v3(edge_coordinate(&ps, 0, &near), edge_coordinate(&ps, 1, &near),
                                         edge_coordinate(&ps, 2, &near));
                vec3 d = random_dir();
                if (regular && uniform() < 0.3) { /* at a box's corner: entry and exit meet there (the widening) */
                    size_t j = (size_t)(uniform() * (double)ps.obj.n);
                    vec3 corner = v3(ps.obj.box[j][uniform() < 0.5 ? 0 : 3].v[0],
                                     ps.obj.box[j][uniform() < 0.5 ? 1 : 4].v[0],
                                     ps.obj.box[j][uniform() < 0.5 ? 2 : 5].v[0]);
                    vec3 to = v3_sub(corner, o);
                    if (v3_length2(to) > 1e-12 && v3_length2(to) < 1e12)
                        d = v3_normalize(to);
                }
                double c[3] = {d.x, d.y, d.z};
                for (int a = 0; a < 3; a++) {
                    double u = uniform();
                    if (regular) /* the lanes' regular groups (no zero, tiny down to 1e-290), a few others */
                        c[a] = u < 0.1 ? c[a] * 1e-280 : u < 0.15 ? c[a] * 1e-289 : u < 0.2 ? c[a] * 1e280
                               : u < 0.205 ? -0.0 : c[a];
                    else
                        c[a] = u < 0.1 ? 0.0 : u < 0.2 ? -0.0 : u < 0.25 ? c[a] * 1e-300 : u < 0.3 ? c[a] * 1e300 : c[a];
                }
                if (!(c[0] != 0 || c[1] != 0 || c[2] != 0))
                    c[n % 3] = n % 2 ? 1 : -1;
                r[i] = ray_make(o, v3(c[0], c[1], c[2]));
                t_max[i] = uniform() < 0.5 ? INFINITY : 0.1 + 30 * uniform();
                pr.o[0][i] = o.x, pr.o[1][i] = o.y, pr.o[2][i] = o.z;
                pr.d[0][i] = c[0], pr.d[1][i] = c[1], pr.d[2][i] = c[2];
                pr.tmax[i] = t_max[i];
            }
            unsigned active = n % 4 ? 0xff : (unsigned)(uniform() * 256);
            bool points = n % 2;
            if (sse2)
                packet_lanes_sse2(&ps.obj, &pr, active, points, &pl);
            else
                packet_lanes_avx2(&ps.obj, &pr, active, points, &pl);
            for (int i = 0; i < 8; i++) {
                if (!(active >> i & 1))
                    continue;
                uint32_t ids[OBJECT_BVH_FLAT_MAX];
                double entry[OBJECT_BVH_FLAT_MAX];
                size_t k = object_bvh_flat_candidates(s->accel->bvh, &r[i], t_max[i], ids, entry);
                unsigned met = 0;
                for (size_t q = 0; q < k; q++) {
                    int j = ps.lane_of_leaf[ids[q]];
                    met |= 1u << j;
                    if (memcmp(&entry[q], &pl.entry[j][i], sizeof(double)))
                        fail_msg("%s, %s lanes, packet %d ray %d, object lane %d: entry %a, the single ray's %a", what,
                                 sse2 ? "SSE2" : "AVX2", n, i, j, pl.entry[j][i], entry[q]);
                }
                for (size_t j = 0; j < ps.obj.n; j++) {
                    uint64_t bits;
                    memcpy(&bits, &pl.meets[j][i], sizeof bits);
                    bool lane = pl.box[j] >> i & 1;
                    if (lane != (bool)(met >> j & 1) || bits != (lane ? ~0ull : 0))
                        fail_msg("%s, %s lanes, packet %d ray %d (o %a %a %a, d %a %a %a, t_max %g), object lane %zu: "
                                 "the lanes %s its box, the single ray %s",
                                 what, sse2 ? "SSE2" : "AVX2", n, i, r[i].org.x, r[i].org.y, r[i].org.z, r[i].dir.x,
                                 r[i].dir.y, r[i].dir.z, t_max[i], j, lane ? "meet" : "miss",
                                 met >> j & 1 ? "meets it" : "misses it");
                }
            }
        }
    }
}

static void test_box_lanes(void **state)
{
    (void)state;
    const char *paths[] = {SHARED "/bench/povray/whitted.ray", SHARED "/scenes/sbt/scenes/hitchcock.ray",
                           SHARED "/scenes/sbt/scenes/sphere_box.ray", SHARED "/scenes/sbt/scenes/easy2.ray"};
    int done = 0;
    for (size_t p = 0; p < sizeof paths / sizeof paths[0]; p++) {
        scene *s = NULL;
        prism_error err = {0};
        if (prism_scene_load(paths[p], &s, &err) != PRISM_OK) {
            fprintf(stderr, "skipped: %s not readable\n", paths[p]);
            continue;
        }
        check_box_lanes(s, false, paths[p]);
        check_box_lanes(s, true, paths[p]);
        prism_scene_free(s);
        done++;
    }
    if (!done)
        skip();
}

/* closest_hit's walk as scene_trace.c runs it: candidates in object order,
 * stably sorted by entry, visited while they start at or before the
 * closest t so far. */
static int reference_walk(const packet_lanes *pl, size_t n, int i, double *t_out)
{
    size_t lane[PACKET_WALK_MAX], k = 0;
    double entry[PACKET_WALK_MAX];
    for (size_t j = 0; j < n; j++) {
        if (!(pl->box[j] >> i & 1))
            continue;
        size_t q = k++;
        for (; q > 0 && entry[q - 1] > pl->entry[j][i]; q--)
            lane[q] = lane[q - 1], entry[q] = entry[q - 1];
        lane[q] = j, entry[q] = pl->entry[j][i];
    }
    double t_max = INFINITY;
    int best = -1;
    for (size_t p = 0; p < k && entry[p] <= t_max; p++)
        if (pl->t[lane[p]][i] < t_max)
            t_max = pl->t[lane[p]][i], best = (int)lane[p];
    *t_out = t_max;
    return best;
}

/* The lanes' walk (packet_closest_*) against it, on entries and t drawn
 * from a few values (ties everywhere, hits before their box's entry as
 * rounding can give them, misses), every object count, random masks. */
static void test_walk_lanes(void **state)
{
    (void)state;
    const double values[] = {0, 0.5, 1, 1, 2, 3, INFINITY};
    static const char *const names[] = {"SSE2", "AVX2", "AVX-512"};
    for (int kind = 0; kind < 3; kind++) {
        if (kind == 1 && !__builtin_cpu_supports("avx2"))
            continue;
        if (kind == 2 && !(__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq"))) {
            fprintf(stderr, "skipping the AVX-512 walk: this CPU has no AVX-512F/DQ\n");
            continue;
        }
        for (int c = 0; c < 40000; c++) {
            packet_objects obj;
            memset(&obj, 0, sizeof obj);
            obj.n = 1 + (size_t)(uniform() * PACKET_WALK_MAX);
            static packet_lanes pl;
            for (size_t j = 0; j < obj.n; j++) {
                pl.box[j] = 0;
                for (int i = 0; i < 8; i++) {
                    bool meets = uniform() < 0.8;
                    pl.box[j] |= (uint8_t)(meets << i);
                    uint64_t bits = meets ? ~0ull : 0;
                    memcpy(&pl.meets[j][i], &bits, sizeof bits);
                    pl.entry[j][i] = values[(int)(uniform() * 6)];
                    pl.t[j][i] = values[(int)(uniform() * 7)];
                }
            }
            unsigned active = c % 4 ? 0xff : (unsigned)(uniform() * 256);
            _Alignas(32) double win[8], t[8];
            uint8_t wins[PACKET_WALK_MAX];
            memset(wins, 0xa5, sizeof wins); /* all set by the walk */
            unsigned hit = kind == 0   ? packet_closest_sse2(&obj, &pl, active, win, t, wins)
                           : kind == 1 ? packet_closest_avx2(&obj, &pl, active, win, t, wins)
                                       : packet_closest_avx512(&obj, &pl, active, win, t, wins);
            unsigned hit_ref = 0;
            uint8_t wins_ref[PACKET_WALK_MAX] = {0};
            for (int i = 0; i < 8; i++) {
                if (!(active >> i & 1))
                    continue;
                double t_ref;
                int ref = reference_walk(&pl, obj.n, i, &t_ref);
                if ((int)win[i] != ref || (ref >= 0 && t[i] != t_ref))
                    fail_msg("%s walk, %zu objects, lane %d: object %d t %g, the reference %d t %g",
                             names[kind], obj.n, i, (int)win[i], t[i], ref, t_ref);
                if (ref >= 0)
                    hit_ref |= 1u << i, wins_ref[ref] |= (uint8_t)(1u << i);
            }
            if (hit != hit_ref || memcmp(wins, wins_ref, sizeof wins))
                fail_msg("%s walk, %zu objects, active %#x: hit mask %#x, the reference %#x (or the winners' masks)",
                         names[kind], obj.n, active, hit, hit_ref);
        }
    }
}

static bool readable(const char *path)
{
    FILE *f = fopen(path, "r");
    if (f)
        fclose(f);
    return f != NULL;
}

/* Whole renders of path at w x h, spp, depth: packets off, eye packets
 * only, eye packets and the shadow rays ahead (the default), and the default
 * again on 2 threads: the same bytes. */
static void check_render_same_bytes(const char *path, int w, int h, int spp, int depth, bool compat)
{
    scene *s = NULL;
    prism_error lerr = {0};
    if (prism_scene_load(path, &s, &lerr) != PRISM_OK) {
        fprintf(stderr, "skipped: %s not readable\n", path);
        return;
    }
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = spp, opt.max_depth = depth, opt.n_threads = 1;
    opt.compat = compat;
    prism_image *img[4];
    prism_error err = {0};
    int modes[4][3] = {{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {1, 1, 2}};
    for (int m = 0; m < 4; m++) {
        render_packets(modes[m][0], modes[m][1]);
        opt.n_threads = modes[m][2];
        assert_int_equal(prism_render(s, &opt, &img[m], &err), PRISM_OK);
    }
    render_packets(1, 1);
    size_t bytes = 3 * sizeof(float) * (size_t)opt.width * opt.height;
    for (int m = 1; m < 4; m++)
        if (memcmp(img[0]->pixels, img[m]->pixels, bytes))
            fail_msg("%s: packet mode %d changes the image", path, m);
    for (int m = 0; m < 4; m++)
        prism_image_free(img[m]);
    prism_scene_free(s);
}

/* The Whitted scene (a point light through glass), Prism's own scenes and
 * course scenes (point and directional lights, transmissive occluders that
 * tint, several lights, --compat). */
static void test_render_same_bytes(void **state)
{
    (void)state;
    if (!readable(SHARED "/bench/povray/whitted.ray"))
        skip();
    check_render_same_bytes(SHARED "/bench/povray/whitted.ray", 77, 41, 4, 5, false);
    const char *course[] = {"sphere_box.ray", "trans.ray", "spheres.ray", "easy2.ray", "reflection.ray",
                            "hitchcock.ray", "simple/box_cyl_transp_shadow.ray", "simple/box_dist_atten.ray",
                            "simple/texture_map.ray", "torus/torii.ray", "quad/quad_ellipsoid.ray",
                            "soft/soft1.ray"};
    for (size_t i = 0; i < sizeof course / sizeof *course; i++) {
        char path[512];
        snprintf(path, sizeof path, SHARED "/scenes/sbt/scenes/%s", course[i]);
        check_render_same_bytes(path, 64, 48, 1, 5, true);
        check_render_same_bytes(path, 40, 30, 4, 3, false);
    }
}

/* Meshes: eye packets through the triangle kernel's packets (and, under
 * --compat, the course's tie rule per lane); shadows ahead for a
 * directional first light (dragon1), not for a point light (trimesh1);
 * meshes with analytic shapes (easy4, simple); one object alone (dragon1,
 * bunny.ply: the single-leaf walk); 4x2 packets clipped at odd sizes. */
static void test_render_meshes_same_bytes(void **state)
{
    (void)state;
    if (!readable(SHARED "/scenes/sbt/scenes/polymesh/dragon1.ray"))
        skip();
    const char *course[] = {"dragon1.ray", "trimesh1.ray", "trimesh3.ray", "easy4.ray", "simple.ray", "easy3.ray"};
    for (size_t i = 0; i < sizeof course / sizeof *course; i++) {
        char path[512];
        snprintf(path, sizeof path, SHARED "/scenes/sbt/scenes/polymesh/%s", course[i]);
        check_render_same_bytes(path, 61, 45, 1, 5, true);
        check_render_same_bytes(path, 37, 29, 4, 3, false);
    }
    check_render_same_bytes(SHARED "/data/meshes/bunny.ply", 45, 35, 4, 3, false);
}

/* --compat's tie rule in the packets: a square of two triangles sharing
 * the diagonal x = y, rays straight down exactly onto the diagonal, its
 * ends and the outer edges (the course's double test finds them on an
 * edge: a tie, decided by the whole course query), and beside them. */
/* Meshes' materials as the packets hand them out (by reference where the
 * hit resolves nothing): a textured mesh beside a plain one and a sphere,
 * the textured one resolved at each hit as scene_trace resolves it. */
static void test_mesh_materials(void **state)
{
    (void)state;
    if (!readable(SHARED "/scenes/sbt/scenes/skin1.bmp"))
        skip();
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                       "point_light { position = (2, 5, 3); color = (1,1,1); }\n"
                       "polymesh { points = ((-2,-1,0), (0,-1,0), (0,1,0), (-2,1,0));\n"
                       "  faces = ((0,1,2), (0,2,3)); texcoords = ((0,0), (1,0), (1,1), (0,1));\n"
                       "  material = { diffuse = map(\"skin1.bmp\"); }; }\n"
                       "polymesh { points = ((0,-1,-0.5), (2,-1,-0.5), (2,1,-0.5), (0,1,-0.5));\n"
                       "  faces = ((0,1,2), (0,2,3)); material = { diffuse = (0.2,0.4,0.6); }; }\n"
                       "translate(0,0,-2, sphere { material = { diffuse = (1,0,0); }; })\n";
    packet_scene ps;
    scene *s = parse_flat(text, SHARED "/scenes/sbt/scenes/mesh_materials.ray", &ps);
    assert_true(s->n_textures > 0);
    check_scene(s, false, "mesh_materials");
    check_scene(s, true, "mesh_materials");
    prism_scene_free(s);
}

/* Seven small meshes whose boxes overlap (two pairs close enough to share a
 * leaf) and a sphere: the eye packets' object lists from the lanes' box
 * tests (none met, one met alone or in a leaf of two, several met) against
 * the single ray's walk, with and without the course's ties. */
static void test_mesh_lists(void **state)
{
    (void)state;
    char text[4096];
    int at = snprintf(text, sizeof text, "SBT-raytracer 1.0\n"
                                         "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                                         "point_light { position = (2, 5, 3); color = (1,1,1); }\n");
    const double place[7][3] = {{-1.5, -1, 0}, {-1.4, -0.9, -0.05}, {0.2, 0.1, -0.5}, {0.9, 0.8, -1},
                                {1.0, 0.85, -1.02}, {-0.3, 1.1, 0.3}, {0.4, -1.2, 0.6}};
    for (int k = 0; k < 7; k++) {
        const double *c = place[k];
        at += snprintf(text + at, sizeof text - (size_t)at,
                       "polymesh { points = ((%g,%g,%g), (%g,%g,%g), (%g,%g,%g), (%g,%g,%g));\n"
                       "  faces = ((0,1,2), (0,2,3)); material = { diffuse = (0.%d,0.5,0.5); }; }\n",
                       c[0] - 0.6, c[1] - 0.5, c[2], c[0] + 0.6, c[1] - 0.5, c[2] + 0.2, c[0] + 0.6, c[1] + 0.5,
                       c[2] + 0.1 * k, c[0] - 0.6, c[1] + 0.5, c[2] - 0.1, k + 1);
    }
    snprintf(text + at, sizeof text - (size_t)at,
             "translate(0,0,-2, sphere { material = { diffuse = (1,0,0); }; })\n");
    packet_scene ps;
    scene *s = parse_flat(text, "mesh_lists.ray", &ps);
    assert_true(ps.lane_lists);
    assert_true(ps.own_leaf != (1u << ps.obj.n) - 1); /* some leaf holds two objects */
    check_scene(s, false, "mesh_lists");
    check_scene(s, true, "mesh_lists");
    /* Rays along z from origins on the objects' box planes in x or y: there
     * 1/d is infinite and (plane - o) / d not a number, so an object's box
     * met alone does not make the walk reach it (the short cut's finiteness
     * condition). */
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (size_t j = 0; j < ps.obj.n; j++)
            for (int a = 0; a < 2; a++)
                for (int side = 0; side < 2; side++) {
                    double plane = ps.obj.box[j][a + 3 * side].v[0];
                    ray r[8];
                    for (int i = 0; i < 8; i++) {
                        double o[3] = {0, 0, 6};
                        o[a] = plane, o[1 - a] = -2.2 + 0.55 * i + 0.01 * (double)j;
                        r[i] = ray_make(v3(o[0], o[1], o[2]), v3(0, 0, -1));
                    }
                    check_packet(&ps, s, r, 0xff, false, "mesh_lists on box planes");
                    check_packet(&ps, s, r, 0xff, true, "mesh_lists on box planes");
                }
    }
    packet_force_sse2(0);
    prism_scene_free(s);
}

/* packet_rays_finite against isfinite per ray: components of 0, -0, the
 * smallest subnormal, huge, infinite and NaN, in directions and origins. */
static void test_rays_finite(void **state)
{
    (void)state;
    const double odd[] = {0.0, -0.0, 4.9406564584124654e-324, 1e308, -1e308, INFINITY, -INFINITY, NAN, 1.0, -0.5};
    packet_scene ps;
    memset(&ps, 0, sizeof ps);
    ps.avx2 = __builtin_cpu_supports("avx2");
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (int n = 0; n < 2000; n++) {
            packet_rays pr;
            for (int c = 0; c < 3; c++)
                for (int i = 0; i < 8; i++) {
                    pr.o[c][i] = uniform() < 0.1 ? odd[(int)(uniform() * 10)] : uniform() - 0.5;
                    pr.d[c][i] = uniform() < 0.2 ? odd[(int)(uniform() * 10)] : uniform() - 0.5;
                }
            unsigned m = (unsigned)(uniform() * 256), want = 0;
            for (int i = 0; i < 8; i++) {
                bool all = m >> i & 1;
                for (int c = 0; c < 3; c++)
                    all = all && isfinite(1.0 / pr.d[c][i]) && isfinite(pr.o[c][i]);
                want |= (unsigned)all << i;
            }
            assert_int_equal(packet_rays_finite(&ps, &pr, m), want);
        }
    }
    packet_force_sse2(0);
}

static void test_compat_ties_packets(void **state)
{
    (void)state;
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                       "directional_light { direction = (0.3, -0.2, -1); color = (1,1,1); }\n"
                       "polymesh { points = ((-1,-1,0), (1,-1,0), (1,1,0), (-1,1,0));\n"
                       "  faces = ((0,1,2), (0,2,3)); material = { diffuse = (1,1,1); }; }\n"
                       "translate(0.5,0,-1, sphere { material = { diffuse = (1,0,0); }; })\n";
    packet_scene ps;
    scene *s = parse_flat(text, "tie_mesh.ray", &ps);
    const double at[] = {-1, -0.75, -0.5, -0.25, 0, 0.125, 0.25, 0.5, 0.75, 1};
    for (int sse2 = 0; sse2 < 2; sse2++) {
        packet_force_sse2(sse2);
        for (int n = 0; n < 400; n++) {
            ray r[8];
            for (int i = 0; i < 8; i++) {
                double a = at[(n + 3 * i) % 10], b = at[(7 * n + i) % 10];
                vec3 o = n % 4 == 0   ? v3(a, a, 3)              /* on the diagonal */
                         : n % 4 == 1 ? v3(a, i % 2 ? 1 : -1, 3) /* on an outer edge */
                         : n % 4 == 2 ? v3(a, b, 3)              /* grid points, some on edges */
                                      : v3(a + 1e-9 * (uniform() - 0.5), a, 3);
                r[i] = ray_make(o, v3(0, 0, -1));
            }
            unsigned active = n % 3 == 0 ? 0xff : (unsigned)(uniform() * 256);
            check_packet(&ps, s, r, active, true, "tie_mesh.ray");
            check_packet(&ps, s, r, active, false, "tie_mesh.ray");
        }
        /* Each lane its own direction (dyadic steps, so the ray still lands
         * exactly on its grid point): the ties see each lane's own ray in
         * object space, not a neighbour's. */
        for (int n = 0; n < 200; n++) {
            ray r[8];
            for (int i = 0; i < 8; i++) {
                double a = at[(n + 3 * i) % 10], b = at[(7 * n + i) % 10];
                vec3 d = v3(0.125 * ((n + i) % 5 - 2), 0.25 * ((3 * n + i) % 3 - 1), -1);
                r[i] = ray_make(v3(a - 3 * d.x, b - 3 * d.y, 3), d);
            }
            unsigned active = n % 3 == 0 ? 0xff : (unsigned)(uniform() * 256);
            check_packet(&ps, s, r, active, true, "tie_mesh.ray, tilted");
        }
    }
    packet_force_sse2(0);
    prism_scene_free(s);
}

/* A coordinate for the lanes' regular groups that meets the folded
 * objects' edge cases: an object's centre (its translation), a box plane,
 * +-0, or near the scene. */
static double regular_coordinate(const packet_scene *ps, int a, const vec3 *near)
{
    double u = uniform();
    size_t j = (size_t)(uniform() * (double)ps->obj.n);
    if (u < 0.2)
        return ps->obj.fwd[j][4 * a + 3].v[0];
    if (u < 0.3)
        return ps->obj.box[j][a + (uniform() < 0.5 ? 0 : 3)].v[0];
    if (u < 0.4)
        return uniform() < 0.5 ? 0.0 : -0.0;
    return a == 0 ? near->x : a == 1 ? near->y : near->z;
}

/* The closest hits and shadows of packets whose groups take the lanes'
 * regular path (slab_regular_lanes, object_ray_diag_lanes: scenes of
 * translated and scaled spheres), against the single ray: origins at the
 * objects' centres, on their boxes' planes and at +-0, directions aimed
 * at an object's centre with components at +-1e-280 and 1e-289, beside
 * irregular lanes (zero components) in some packets. */
static void test_regular_packets(void **state)
{
    (void)state;
    const char *paths[] = {SHARED "/bench/povray/whitted.ray", SHARED "/scenes/sbt/scenes/sphere_box.ray",
                           SHARED "/scenes/sbt/scenes/spheres.ray", SHARED "/scenes/sbt/scenes/reflection.ray"};
    int done = 0, eye_before = eye_packets;
    for (size_t f = 0; f < sizeof paths / sizeof paths[0]; f++) {
        scene *s = NULL;
        prism_error err = {0};
        if (prism_scene_load(paths[f], &s, &err) != PRISM_OK) {
            fprintf(stderr, "skipped: %s not readable\n", paths[f]);
            continue;
        }
        packet_scene ps;
        packet_scene_make(s, &ps);
        if (!ps.flat) {
            prism_scene_free(s);
            continue;
        }
        assert_true(ps.obj.boxes_ordered);
        for (int sse2 = 0; sse2 < 2; sse2++) {
            packet_force_sse2(sse2);
            for (int n = 0; n < 4000; n++) {
                ray r[8];
                vec3 shared = random_point(s), o;
                for (int i = 0; i < 8; i++) {
                    vec3 near = n % 3 ? shared : random_point(s);
                    if (i == 0 || n % 6 != 1) /* every sixth: one origin for the packet (the eye entry's) */
                        o = v3(regular_coordinate(&ps, 0, &near), regular_coordinate(&ps, 1, &near),
                               regular_coordinate(&ps, 2, &near));
                    size_t j = (size_t)(uniform() * (double)ps.obj.n);
                    vec3 at = v3(ps.obj.fwd[j][3].v[0], ps.obj.fwd[j][7].v[0], ps.obj.fwd[j][11].v[0]);
                    vec3 d = v3_sub(at, o);
                    if (!(v3_length2(d) > 1e-12) || n % 5 == 0)
                        d = random_dir();
                    d = v3_normalize(v3_add(d, v3_scale(random_dir(), 0.3 * uniform())));
                    double c[3] = {d.x, d.y, d.z};
                    for (int a = 0; a < 3; a++) {
                        double u = uniform();
                        c[a] = u < 0.1 ? copysign(1e-280, c[a]) : u < 0.13 ? -1e-289 : c[a];
                        if (n % 7 == 0 && i == 5 && a == 1)
                            c[a] = n % 2 ? 0.0 : -0.0; /* an irregular lane: its group the general way */
                    }
                    r[i] = ray_make(o, v3(c[0], c[1], c[2]));
                }
                unsigned active = n % 4 ? 0xff : (unsigned)(uniform() * 256);
                check_packet(&ps, s, r, active, false, paths[f]);
            }
        }
        packet_force_sse2(0);
        prism_scene_free(s);
        done++;
    }
    if (!done)
        skip();
    assert_true(eye_packets - eye_before > 1000); /* the case is there */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ties),
        cmocka_unit_test(test_mesh_materials),
        cmocka_unit_test(test_mesh_lists),
        cmocka_unit_test(test_rays_finite),
        cmocka_unit_test(test_analytic),
        cmocka_unit_test(test_analytic_walk),
        cmocka_unit_test(test_boxes),
        cmocka_unit_test(test_cylinders),
        cmocka_unit_test(test_glass_walk),
        cmocka_unit_test(test_crossed_sphere_exits),
        cmocka_unit_test(test_walk_lanes),
        cmocka_unit_test(test_box_lanes),
        cmocka_unit_test(test_regular_packets),
        cmocka_unit_test(test_eye_misses),
        cmocka_unit_test(test_whitted_benchmark),
        cmocka_unit_test(test_own_scenes),
        cmocka_unit_test(test_course_scenes),
        cmocka_unit_test(test_render_same_bytes),
        cmocka_unit_test(test_render_meshes_same_bytes),
        cmocka_unit_test(test_compat_ties_packets),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_torture.c - numerical torture of the whole tracer (issue 6): a closed
 * mesh shot from inside with millions of rays aimed exactly at its vertices
 * and along its edges (zero leaks, with and without spatial splits, at unit
 * scale and far from the origin); the built-in scene scaled by 1e-4 and 1e5
 * and moved 1e5 away (same image, PSNR >= 35 dB); rays parallel to box faces
 * and grazing triangle edges; degenerate triangles; a camera inside an
 * object; non-orthogonal, non-unit and zero-length camera vectors.
 * Unit-level shape tests live in tests/geometry/, BVH tests in tests/accel/. */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "render/scene_trace.h"
#include "scene/mesh.h"
#include "scene/ray_parser.h"
#include "scene/scene.h"

/* ---------------------------------------------------------------- helpers */

/* xorshift64* in [0, 1): a fixed seed, so that every run traces the same rays. */
#define RNG_SEED 0x9e3779b97f4a7c15ull
static double rnd(uint64_t *state)
{
    *state ^= *state >> 12;
    *state ^= *state << 25;
    *state ^= *state >> 27;
    return (double)((*state * 0x2545f4914f6cdd1dull) >> 11) * 0x1.0p-53;
}

static prism_image *render_opts(const prism_scene *s, int w, int h, int depth)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.max_depth = depth, opt.n_threads = 2;
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    return img;
}

/* Pixel values that are NaN, infinite or negative. */
static size_t bad_pixels(const prism_image *img)
{
    size_t bad = 0, n = 3 * (size_t)img->width * img->height;
    for (size_t i = 0; i < n; i++)
        bad += !(isfinite(img->pixels[i]) && img->pixels[i] >= 0);
    return bad;
}

static scene *parse_ok(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "torture.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

/* ------------------------------------------------- closed mesh from inside */

/* An icosahedron subdivided `levels` times, every vertex pushed to a random
 * radius in [0.8, 1.2]: closed, shared vertices (so watertight by
 * construction), star-shaped about the origin, nowhere axis-aligned. */
static mesh *bumpy_sphere(int levels, double scale, vec3 offset)
{
    uint64_t rng = RNG_SEED;
    const double t = (1 + sqrt(5.0)) / 2;
    double vs[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                        {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    static const uint32_t fs[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    size_t nv = 12, nt = 20, cap_v = 12, cap_t = 20;
    for (int l = 0; l < levels; l++)
        cap_t *= 4, cap_v += cap_t; /* generous: each level adds at most 3 vertices per face */
    double *v = malloc(cap_v * 3 * sizeof *v);
    uint32_t *f = malloc(cap_t * 3 * sizeof *f);
    assert_non_null(v);
    assert_non_null(f);
    memcpy(v, vs, sizeof vs);
    memcpy(f, fs, sizeof fs);
    for (int l = 0; l < levels; l++) {
        /* Midpoint of each edge, shared by its two faces: a linear scan of
         * the edges made so far is fine for the few thousand of them. */
        uint32_t *ea = malloc(nt * 3 * 3 * sizeof *ea);
        size_t ne = 0;
        uint32_t *nf = malloc(nt * 4 * 3 * sizeof *nf);
        assert_non_null(ea);
        assert_non_null(nf);
        for (size_t k = 0; k < nt; k++) {
            uint32_t m[3];
            for (int e = 0; e < 3; e++) {
                uint32_t a = f[3 * k + e], b = f[3 * k + (e + 1) % 3];
                uint32_t lo = a < b ? a : b, hi = a < b ? b : a, id = UINT32_MAX;
                for (size_t q = 0; q < ne && id == UINT32_MAX; q++)
                    if (ea[3 * q] == lo && ea[3 * q + 1] == hi)
                        id = ea[3 * q + 2];
                if (id == UINT32_MAX) {
                    id = (uint32_t)nv++;
                    for (int c = 0; c < 3; c++)
                        v[3 * id + c] = 0.5 * (v[3 * lo + c] + v[3 * hi + c]);
                    ea[3 * ne] = lo, ea[3 * ne + 1] = hi, ea[3 * ne + 2] = id, ne++;
                }
                m[e] = id;
            }
            const uint32_t *o = f + 3 * k;
            uint32_t quad[4][3] = {{o[0], m[0], m[2]}, {m[0], o[1], m[1]}, {m[2], m[1], o[2]}, {m[0], m[1], m[2]}};
            memcpy(nf + 12 * k, quad, sizeof quad);
        }
        free(ea);
        free(f);
        f = nf;
        nt *= 4;
    }
    mesh *me = mesh_create(nv, nt);
    assert_non_null(me);
    for (size_t i = 0; i < nv; i++) {
        vec3 p = v3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
        p = v3_scale(v3_normalize(p), scale * (0.8 + 0.4 * rnd(&rng)));
        me->positions[3 * i] = (float)(p.x + offset.x);
        me->positions[3 * i + 1] = (float)(p.y + offset.y);
        me->positions[3 * i + 2] = (float)(p.z + offset.z);
    }
    memcpy(me->indices, f, nt * 3 * sizeof *f);
    free(v);
    free(f);
    return me;
}

/* Rays from n_origins interior points (within 0.1 scale of the centre; every
 * face plane is at least ~0.75 scale away) to every vertex and to
 * `per_edge` points along every edge, the endpoints and the float midpoint
 * included. Returns the number of rays that found no triangle. */
static size_t leaks_from_inside(const mesh *me, int spatial, int n_origins, int per_edge, double scale, vec3 c,
                                size_t *n_rays)
{
    uint64_t rng = RNG_SEED + 1;
    prism_accel *acc = NULL;
    prism_error err = {0};
    prism_bvh_options bo = {spatial, 0};
    assert_int_equal(prism_accel_build(me, &bo, &acc, &err), PRISM_OK);
    /* Distinct edges: each appears in two faces; keep the one with a < b. */
    size_t n_edges = 0, cap = 3 * me->n_triangles;
    uint32_t *edges = malloc(cap * 2 * sizeof *edges);
    assert_non_null(edges);
    for (size_t k = 0; k < me->n_triangles; k++)
        for (int e = 0; e < 3; e++) {
            uint32_t a = me->indices[3 * k + e], b = me->indices[3 * k + (e + 1) % 3];
            if (a < b)
                edges[2 * n_edges] = a, edges[2 * n_edges + 1] = b, n_edges++;
        }
    size_t per_origin = me->n_vertices + n_edges * (size_t)per_edge, n = per_origin * (size_t)n_origins;
    prism_ray_record *rays = malloc(n * sizeof *rays);
    prism_hit_record *hits = malloc(n * sizeof *hits);
    uint8_t *occ = malloc(n);
    assert_non_null(rays);
    assert_non_null(hits);
    assert_non_null(occ);
    size_t r = 0;
    for (int o = 0; o < n_origins; o++) {
        float org[3];
        org[0] = (float)(c.x + (o ? 0.1 * scale * (2 * rnd(&rng) - 1) : 0));
        org[1] = (float)(c.y + (o ? 0.1 * scale * (2 * rnd(&rng) - 1) : 0));
        org[2] = (float)(c.z + (o ? 0.1 * scale * (2 * rnd(&rng) - 1) : 0));
        for (size_t i = 0; i < per_origin; i++) {
            float tgt[3];
            if (i < me->n_vertices) {
                memcpy(tgt, me->positions + 3 * i, sizeof tgt);
            } else {
                size_t e = (i - me->n_vertices) / (size_t)per_edge, j = (i - me->n_vertices) % (size_t)per_edge;
                const float *a = me->positions + 3 * edges[2 * e], *b = me->positions + 3 * edges[2 * e + 1];
                float s = j == 0 ? 0.5f : j == 1 ? 0.0f : j == 2 ? 1.0f : (float)rnd(&rng);
                for (int k = 0; k < 3; k++)
                    tgt[k] = a[k] + s * (b[k] - a[k]);
            }
            rays[r++] = (prism_ray_record){org[0], org[1], org[2], 0, tgt[0] - org[0], tgt[1] - org[1],
                                           tgt[2] - org[2], INFINITY};
        }
    }
    prism_accel_intersect(acc, rays, n, hits, 0);
    prism_accel_occluded(acc, rays, n, occ, 0);
    size_t leaks = 0;
    for (size_t i = 0; i < n; i++) {
        bool miss = hits[i].prim == UINT32_MAX;
        leaks += miss || !occ[i];
        if (!miss)
            assert_true(hits[i].prim < me->n_triangles && isfinite(hits[i].t) && hits[i].t > 0);
    }
    *n_rays = n;
    free(rays);
    free(hits);
    free(occ);
    free(edges);
    prism_accel_free(acc);
    return leaks;
}

static void check_no_leaks(double scale, vec3 offset)
{
    mesh *me = bumpy_sphere(4, scale, offset); /* 5120 triangles, 2562 vertices, 7680 edges */
    for (int spatial = 0; spatial <= 1; spatial++) {
        size_t n_rays = 0;
        size_t leaks = leaks_from_inside(me, spatial, 16, 8, scale, offset, &n_rays);
        print_message("scale %g offset %g, spatial splits %d: %zu rays, %zu leaks\n", scale, offset.x, spatial,
                      n_rays, leaks);
        assert_true(n_rays >= 1000000);
        assert_int_equal(leaks, 0);
    }
    mesh_free(me);
}

static void test_closed_mesh_traced_from_inside_through_vertices_and_edges_never_leaks(void **state)
{
    (void)state;
    check_no_leaks(1, v3(0, 0, 0));
}

/* Far out, float positions are coarse (ulp 1/128 at 1e5): the mesh is made
 * big enough (1e3) that it is still a surface, and the rays must still not
 * slip between triangles. */
static void test_closed_mesh_far_from_origin_never_leaks(void **state)
{
    (void)state;
    check_no_leaks(1e3, v3(1e5, -1e5, 1e5));
}

/* ------------------------------------------------- scaled built-in scene */

/* As in test_render_scene.c: p -> scale p + offset for every object, the
 * camera and the lights. That test also rescales kt to kt^(1/scale) so that
 * kt^distance absorbs the same over the scaled distances; at 1e-4 that is
 * 0.8^10000 = 1e-969, below the smallest double, so here both the reference
 * and the scaled scene use per-surface transmission (TRANSMIT_SURFACE), which
 * does not depend on distances: the images must agree for geometric reasons. */
static void per_surface_transmission(scene *s)
{
    for (size_t i = 0; i < s->n_materials; i++)
        s->materials[i].transmission = TRANSMIT_SURFACE;
}

static void transform_scene(scene *s, double scale, vec3 offset)
{
    transform S = xf_scale(v3(scale, scale, scale)), T = xf_translate(offset);
    transform ST = xf_compose(&T, &S);
    for (size_t i = 0; i < s->n_objects; i++)
        s->objects[i].xf = xf_compose(&ST, &s->objects[i].xf);
    s->camera.position = xf_point(&ST, s->camera.position);
    for (size_t i = 0; i < s->n_lights; i++)
        s->lights[i].position = xf_point(&ST, s->lights[i].position);
    prism_error err = {0};
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
}

static double psnr(const prism_image *a, const prism_image *b)
{
    double se = 0;
    size_t n = (size_t)a->width * a->height * 3;
    for (size_t i = 0; i < n; i++) {
        double x = fmin(1, fmax(0, a->pixels[i])), y = fmin(1, fmax(0, b->pixels[i]));
        se += (x - y) * (x - y);
    }
    double mse = se / (double)n;
    return mse > 0 ? 10 * log10(1 / mse) : INFINITY;
}

static void check_transformed(double scale, vec3 offset)
{
    prism_scene *ref, *s;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&ref, &err), PRISM_OK);
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    per_surface_transmission(ref);
    per_surface_transmission(s);
    transform_scene(s, scale, offset);
    prism_image *a = render_opts(ref, 160, 120, 5), *b = render_opts(s, 160, 120, 5);
    double p = psnr(a, b);
    print_message("scale %g offset (%g,%g,%g): PSNR %.1f dB\n", scale, offset.x, offset.y, offset.z, p);
    assert_int_equal(bad_pixels(b), 0);
    /* 35 dB: the bar. Acne (self-shadowing speckle) or light leaking
     * through the glass sphere costs far more than that. */
    assert_true(p >= 35);
    prism_image_free(a);
    prism_image_free(b);
    prism_scene_free(ref);
    prism_scene_free(s);
}

static void test_builtin_scene_scaled_by_1e_minus_4_renders_the_same(void **state)
{
    (void)state;
    check_transformed(1e-4, v3(0, 0, 0));
}

static void test_builtin_scene_scaled_by_1e5_renders_the_same(void **state)
{
    (void)state;
    check_transformed(1e5, v3(0, 0, 0));
}

static void test_builtin_scene_moved_1e5_away_renders_the_same(void **state)
{
    (void)state;
    check_transformed(1, v3(1e5, 1e5, -1e5));
}

/* Both at once: a scene 1e-4 across, 1e5 from the origin (doubles still
 * resolve it: 1e5 * 2^-52 = 2e-11, seven digits below its size). */
static void test_builtin_scene_scaled_by_1e_minus_4_and_moved_1e5_away_renders_the_same(void **state)
{
    (void)state;
    check_transformed(1e-4, v3(1e5, -1e5, 1e5));
}

/* -------------------------------------------------- boxes and triangles */

/* Rays whose origin lies exactly in the plane z = 0.5 of a unit box's face
 * and travel parallel to it: whatever they report must be finite; those a
 * float step outside the face miss, those a step inside hit the x faces. */
static void test_rays_parallel_to_box_faces_are_consistent(void **state)
{
    (void)state;
    scene *s = parse_ok("SBT-raytracer 1.0\nbox {}\n");
    const double in_face[3] = {0.5, nextafter(0.5, 1), nextafter(0.5, 0)};
    for (int k = 0; k < 3; k++) {
        for (int a = 0; a < 64; a++) {
            double y = -0.5 + a / 63.0; /* across the face, both edges included */
            ray r = ray_make(v3(-3, y, in_face[k]), v3(1, 0, 0));
            surface_hit h;
            bool hit = scene_intersect(s, &r, INFINITY, &h, NULL);
            if (k == 1)
                assert_false(hit);
            if (k == 2 && fabs(y) < 0.5)
                assert_true(hit);
            if (hit) {
                assert_true(isfinite(h.t) && h.t > 0);
                assert_true(v3_is_finite(h.ng) && fabs(v3_length(h.ng) - 1) < 1e-9);
                assert_true(v3_is_finite(h.p));
            }
        }
    }
    scene_free(s);
}

/* Two triangles sharing the edge x = y in the plane z = 0: vertical rays
 * through points of the shared edge (its end points too) hit exactly one of
 * them; rays lying in the plane (grazing, det = 0) report nothing broken. */
static void test_rays_on_shared_edge_hit_and_grazing_rays_are_finite(void **state)
{
    (void)state;
    scene *s = parse_ok("SBT-raytracer 1.0\n"
                        "trimesh { points = ((0,0,0), (1,0,0), (1,1,0), (0,1,0)); faces = ((0,1,2), (0,2,3)); }\n");
    for (int i = 0; i <= 1000; i++) {
        double t = i / 1000.0;
        ray down = ray_make(v3(t, t, 1), v3(0, 0, -1));
        surface_hit h;
        assert_true(scene_intersect(s, &down, INFINITY, &h, NULL));
        assert_true(fabs(h.t - 1) < 1e-6);
        ray up = ray_make(v3(t, t, -1), v3(0, 0, 1));
        assert_true(scene_intersect(s, &up, INFINITY, &h, NULL));
        /* In the plane z = 0, along the shared edge and across the quad. */
        ray graze[2] = {ray_make(v3(-1, -1, 0), v3_normalize(v3(1, 1, 0))), ray_make(v3(-1, t, 0), v3(1, 0, 0))};
        for (int g = 0; g < 2; g++)
            if (scene_intersect(s, &graze[g], INFINITY, &h, NULL))
                assert_true(isfinite(h.t) && v3_is_finite(h.ng) && v3_is_finite(h.ns));
    }
    scene_free(s);
}

/* A mesh whose triangles include a repeated vertex, three collinear
 * vertices and a point-sized one: the BVH builds, rays aimed at the
 * degenerate ones never report them, and the good triangle is still hit. */
static void test_degenerate_triangles_are_never_hit(void **state)
{
    (void)state;
    mesh *me = mesh_create(7, 4);
    assert_non_null(me);
    const float p[7][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 2, 0}, {3, 3, 0}, {4, 4, 0}, {5, 5, 5}};
    const uint32_t ix[4][3] = {{0, 1, 2}, {0, 0, 1}, {3, 4, 5}, {6, 6, 6}};
    memcpy(me->positions, p, sizeof p);
    memcpy(me->indices, ix, sizeof ix);
    for (int spatial = 0; spatial <= 1; spatial++) {
        prism_accel *acc = NULL;
        prism_error err = {0};
        prism_bvh_options bo = {spatial, 1};
        assert_int_equal(prism_accel_build(me, &bo, &acc, &err), PRISM_OK);
        prism_ray_record rays[5] = {
            {0.25f, 0.25f, 1, 0, 0, 0, -1, INFINITY},  /* the good triangle */
            {0.5f, 0, 1, 0, 0, 0, -1, INFINITY},       /* on the repeated-vertex one (and the good one's edge) */
            {3, 3, 1, 0, 0, 0, -1, INFINITY},          /* on the collinear one */
            {5, 5, 6, 0, 0, 0, -1, INFINITY},          /* at the point */
            {-1, -1, 0, 0, 1, 1, 0, INFINITY},         /* along the collinear one */
        };
        prism_hit_record hits[5];
        prism_accel_intersect(acc, rays, 5, hits, 1);
        assert_int_equal(hits[0].prim, 0);
        assert_true(fabs(hits[0].t - 1) < 1e-6);
        for (int i = 1; i < 5; i++)
            assert_true(hits[i].prim == 0 || hits[i].prim == UINT32_MAX);
        assert_int_equal(hits[2].prim, UINT32_MAX);
        assert_int_equal(hits[3].prim, UINT32_MAX);
        prism_accel_free(acc);
    }
    mesh_free(me);
    /* The .ray parser drops degenerate faces; what is left renders finite. */
    scene *s = parse_ok("SBT-raytracer 1.0\ncamera { position = (0.3,0.3,3); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                        "point_light { position = (0,0,5); color = (1,1,1); }\n"
                        "trimesh { points = ((0,0,0),(1,0,0),(0,1,0),(2,2,0),(3,3,0)); faces = ((0,1,2),(0,0,1),(0,3,4),(1,1,1));"
                        " gennormals; material = { diffuse = (1,1,1); }; }\n");
    prism_image *img = render_opts(s, 32, 32, 3);
    assert_int_equal(bad_pixels(img), 0);
    prism_image_free(img);
    scene_free(s);
}

/* ------------------------------------------------------------ cameras */

static void test_camera_inside_glass_sphere_renders_finite_pixels(void **state)
{
    (void)state;
    scene *s = parse_ok("SBT-raytracer 1.0\ncamera { position = (0,0,0); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                        "point_light { position = (0,4,4); color = (1,1,1); }\n"
                        "directional_light { direction = (0,-1,0); color = (0.5,0.5,0.5); }\n"
                        "scale(2, sphere { material = { diffuse = (0.2,0.2,0.2); transmissive = (0.8,0.9,0.8); "
                        "reflective = (0.1,0.1,0.1); index = 1.5; } })\n"
                        "box { material = { diffuse = (1,0,0); reflective = (0.5,0.5,0.5); } }\n"
                        "translate(0,0,-6, square { material = { diffuse = (0,1,0); } })\n");
    prism_image *img = render_opts(s, 48, 48, 8);
    assert_int_equal(bad_pixels(img), 0);
    /* Inside the box too: everything is behind one of its faces. */
    s->camera.position = v3(0.1, -0.2, 0.3);
    prism_image *img2 = render_opts(s, 48, 48, 8);
    assert_int_equal(bad_pixels(img2), 0);
    prism_image_free(img);
    prism_image_free(img2);
    scene_free(s);
}

/* The course renders non-unit, non-orthogonal camera vectors raw (FORMAT.md):
 * nothing is normalized, and nothing may turn into NaN either. */
static void test_non_orthogonal_and_non_unit_camera_vectors_render_finite_pixels(void **state)
{
    (void)state;
    static const char *const cams[] = {
        "camera { position = (0,1,5); viewdir = (0,0,-7); updir = (0.3,1,0.8); }",
        "camera { position = (0,1,5); viewdir = (0,-0.999,-0.001); updir = (0,1,0); }", /* nearly parallel */
        "camera { position = (0,1,5); viewdir = (1e-9,0,-1e-9); updir = (0,1e9,0); fov = 170; aspectratio = 40; }",
        "camera { position = (0,1,5); viewdir = (0,0,-1); updir = (0,1,0); fov = 0.001; }",
    };
    for (size_t i = 0; i < sizeof cams / sizeof cams[0]; i++) {
        char text[1024];
        snprintf(text, sizeof text,
                 "SBT-raytracer 1.0\n%s\npoint_light { position = (2,4,4); color = (1,1,1); }\n"
                 "sphere { material = { diffuse = (1,1,1); specular = (1,1,1); shininess = 30; } }\n"
                 "translate(0,-1,0, rotate(1,0,0,-1.5707963, scale(20, square { material = { diffuse = (0.5,0.5,0.5); } })))\n",
                 cams[i]);
        scene *s = parse_ok(text);
        prism_image *img = render_opts(s, 40, 30, 3);
        if (bad_pixels(img))
            fail_msg("%s: %zu bad pixel values", cams[i], bad_pixels(img));
        prism_image_free(img);
        scene_free(s);
    }
}

/* A zero-length viewdir or updir, or an updir parallel to viewdir, leaves the
 * image plane without a direction: a scene error at the camera, with file,
 * line and column, never a render of NaN. */
static void test_zero_length_or_parallel_camera_vectors_are_scene_errors(void **state)
{
    (void)state;
    static const struct {
        const char *camera;
        int line, col;
    } bad[] = {
        {"camera {\n  viewdir = (0,0,0);\n  updir = (0,1,0);\n}\n", 3, 13},
        {"camera {\n  viewdir = (0,0,-1);\n  updir = (0,0,0);\n}\n", 4, 11},
        {"camera {\n  viewdir = (0,0,-1);\n  updir = (0,0,3);\n}\n", 5, 1},
        {"camera {\n  updir = (1e-320,0,0);\n  viewdir = (0,0,-1);\n}\n", 3, 11},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char text[512];
        snprintf(text, sizeof text, "SBT-raytracer 1.0\n%ssphere {}\n", bad[i].camera);
        scene *s = NULL;
        prism_error err = {0};
        prism_status st = ray_parse_string(text, "cam.ray", &s, &err);
        if (st == PRISM_OK) {
            scene_free(s);
            fail_msg("camera %zu was accepted:\n%s", i, bad[i].camera);
        }
        assert_int_equal(st, PRISM_ERR_RANGE);
        assert_string_equal(err.file, "cam.ray");
        assert_int_equal(err.line, bad[i].line);
        assert_int_equal(err.col, bad[i].col);
    }
}

/* Mesh coordinates are capped at 1e12 by the loaders (tests/bad-input/
 * *_coord_too_large.*): the watertight triangle test forms products of three
 * coordinates relative to the ray origin in float, and 3 (2e12)^3 = 2.4e37
 * stays below FLT_MAX = 3.4e38. A quad at the cap builds (with and without
 * spatial splits) and is hit, also by a ray from near its far corner. */
static void test_mesh_at_the_coordinate_cap_builds_and_traces(void **state)
{
    (void)state;
    mesh *me = mesh_create(4, 2);
    assert_non_null(me);
    const float big = 1e12f;
    const float p[4][3] = {{-big, -big, 0}, {big, -big, 0}, {big, big, 0}, {-big, big, 0}};
    const uint32_t ix[2][3] = {{0, 1, 2}, {0, 2, 3}};
    memcpy(me->positions, p, sizeof p);
    memcpy(me->indices, ix, sizeof ix);
    for (int spatial = 0; spatial <= 1; spatial++) {
        prism_accel *acc = NULL;
        prism_error err = {0};
        prism_bvh_options bo = {spatial, 1};
        assert_int_equal(prism_accel_build(me, &bo, &acc, &err), PRISM_OK);
        prism_ray_record r[2] = {{1, 2, 5, 0, 0, 0, -1, INFINITY}, {-9e11f, 9e11f, -1e11f, 0, 0, 0, 1, INFINITY}};
        prism_hit_record h[2];
        prism_accel_intersect(acc, r, 2, h, 1);
        assert_true(h[0].prim < 2 && fabs(h[0].t - 5) < 1e-5);
        assert_true(h[1].prim < 2 && fabs(h[1].t - 1e11) < 1e5);
        prism_accel_free(acc);
    }
    mesh_free(me);
}

/* Meshes fuzz_ply found that break the BVH build (fuzz/regressions/): a
 * node whose centroids span a tiny (even denormal) extent makes the bins per
 * unit overflow to inf, and inf or NaN was converted to int. They must load,
 * build and trace; under UBSan (make asan) such a conversion aborts the test. */
static void test_fuzzed_meshes_with_degenerate_extents_build_and_trace(void **state)
{
    (void)state;
    static const char *const files[] = {"ply_bvh_bin_overflow_1.ply", "ply_bvh_bin_overflow_2.ply"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s/fuzz/regressions/%s", PRISM_SOURCE_DIR, files[i]);
        prism_mesh *me = NULL;
        prism_error err = {0};
        if (prism_mesh_load(path, &me, &err) != PRISM_OK) {
            /* Refusing the file is fine too, with a position. */
            assert_true(err.line > 0 || strstr(err.msg, "byte offset"));
            continue;
        }
        for (int spatial = 0; spatial <= 1; spatial++) {
            prism_accel *acc = NULL;
            prism_bvh_options bo = {spatial, 1};
            assert_int_equal(prism_accel_build(me, &bo, &acc, &err), PRISM_OK);
            const float *v = me->positions + 3 * (size_t)me->indices[0];
            prism_ray_record r = {v[0], v[1], v[2] + 1, 0, 0, 0, -1, INFINITY};
            prism_hit_record h;
            prism_accel_intersect(acc, &r, 1, &h, 1);
            assert_true(h.prim == UINT32_MAX || (h.prim < me->n_triangles && isfinite(h.t)));
            prism_accel_free(acc);
        }
        prism_mesh_free(me);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_closed_mesh_traced_from_inside_through_vertices_and_edges_never_leaks),
        cmocka_unit_test(test_closed_mesh_far_from_origin_never_leaks),
        cmocka_unit_test(test_builtin_scene_scaled_by_1e_minus_4_renders_the_same),
        cmocka_unit_test(test_builtin_scene_scaled_by_1e5_renders_the_same),
        cmocka_unit_test(test_builtin_scene_moved_1e5_away_renders_the_same),
        cmocka_unit_test(test_builtin_scene_scaled_by_1e_minus_4_and_moved_1e5_away_renders_the_same),
        cmocka_unit_test(test_rays_parallel_to_box_faces_are_consistent),
        cmocka_unit_test(test_rays_on_shared_edge_hit_and_grazing_rays_are_finite),
        cmocka_unit_test(test_degenerate_triangles_are_never_hit),
        cmocka_unit_test(test_camera_inside_glass_sphere_renders_finite_pixels),
        cmocka_unit_test(test_non_orthogonal_and_non_unit_camera_vectors_render_finite_pixels),
        cmocka_unit_test(test_zero_length_or_parallel_camera_vectors_are_scene_errors),
        cmocka_unit_test(test_mesh_at_the_coordinate_cap_builds_and_traces),
        cmocka_unit_test(test_fuzzed_meshes_with_degenerate_extents_build_and_trace),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

/* test_shadow.c - the shadow (any-hit) query: it stops at the first opaque
 * blocker, never looks past the light, and transmissive blockers tint the
 * light by kt^chord (course model) or kt per crossing (lecture model). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>

#include <cmocka.h>

#include "render/scene_trace.h"
#include "accel/object_bvh.h"
#include "render/scene_trace_private.h"
#include "scene/ray_parser.h"

static int add_sphere(scene *s, vec3 c, double r, int mat)
{
    object o = {0};
    o.kind = OBJ_SPHERE;
    transform t = xf_translate(c), k = xf_scale(v3(r, r, r));
    o.xf = xf_compose(&t, &k);
    o.material = (uint32_t)mat;
    return scene_add_object(s, &o);
}

static int add_material(scene *s, rgb kt, transmission_model model)
{
    material m = material_default();
    m.color[MAT_KT] = kt;
    m.transmission = model;
    return scene_add_material(s, &m);
}

static void prepare(scene *s)
{
    prism_error err = {0};
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
}

/* Ray from the origin along +x to a light at x = 100. */
static rgb shadow_to_light(const scene *s, trace_stats *st)
{
    ray r = ray_make(v3(0, 0, 0), v3(1, 0, 0));
    return scene_shadow(s, &r, 100, -1, false, st);
}

static void test_shadow_stops_at_first_of_many_opaque_blockers(void **state)
{
    (void)state;
    scene *s = scene_create();
    int opaque = add_material(s, rgb_gray(0), TRANSMIT_DISTANCE);
    for (int i = 0; i < 64; i++)
        add_sphere(s, v3(5 + i, 0, 0), 0.4, opaque);
    prepare(s);
    trace_stats shadow = {0};
    rgb t = shadow_to_light(s, &shadow);
    assert_true(rgb_is_black(t));
    /* All 64 spheres lie on the ray; the any-hit query stops in the first
     * leaf it reaches (at most 2 objects per leaf), whichever that is. */
    assert_true(shadow.object_tests >= 1 && shadow.object_tests <= 2);
    assert_int_equal(shadow.shadow_rays, 1);
    scene_free(s);
}

static void test_shadow_never_looks_past_the_light(void **state)
{
    (void)state;
    scene *s = scene_create();
    int opaque = add_material(s, rgb_gray(0), TRANSMIT_DISTANCE);
    for (int i = 0; i < 16; i++)
        add_sphere(s, v3(101 + 2 * i, 0, 0), 0.5, opaque); /* all beyond the light at x = 100 */
    prepare(s);
    trace_stats st = {0};
    rgb t = shadow_to_light(s, &st);
    assert_float_equal(t.r, 1, 0);
    assert_int_equal(st.object_tests, 0); /* the BVH root already lies beyond t_max */
    scene_free(s);
}

static void test_transmissive_sphere_tints_by_kt_to_the_chord(void **state)
{
    (void)state;
    scene *s = scene_create();
    int glass = add_material(s, rgb_make(0.5, 0.8, 0.9), TRANSMIT_DISTANCE);
    add_sphere(s, v3(10, 0, 0), 2, glass); /* chord along the axis: 4 */
    prepare(s);
    rgb t = shadow_to_light(s, NULL);
    /* relative 1e-9: the chord comes from two root solves in double */
    assert_float_equal(t.r, pow(0.5, 4), 1e-9);
    assert_float_equal(t.g, pow(0.8, 4), 1e-9);
    assert_float_equal(t.b, pow(0.9, 4), 1e-9);
    scene_free(s);
}

static void test_surface_model_tints_by_kt_per_crossing(void **state)
{
    (void)state;
    scene *s = scene_create();
    int glass = add_material(s, rgb_gray(0.5), TRANSMIT_SURFACE);
    add_sphere(s, v3(10, 0, 0), 2, glass);
    prepare(s);
    rgb t = shadow_to_light(s, NULL);
    assert_float_equal(t.r, 0.25, 1e-12); /* two crossings: kt^2 */
    scene_free(s);
}

static void test_shadow_from_inside_medium_counts_distance_to_exit(void **state)
{
    (void)state;
    scene *s = scene_create();
    int glass = add_material(s, rgb_gray(0.5), TRANSMIT_DISTANCE);
    add_sphere(s, v3(0, 0, 0), 3, glass); /* the origin is inside; exit at x = 3 */
    prepare(s);
    rgb t = shadow_to_light(s, NULL);
    assert_float_equal(t.r, pow(0.5, 3), 1e-9);
    scene_free(s);
}

static void test_light_inside_medium_counts_distance_from_entry(void **state)
{
    (void)state;
    scene *s = scene_create();
    int glass = add_material(s, rgb_gray(0.5), TRANSMIT_DISTANCE);
    add_sphere(s, v3(100, 0, 0), 3, glass); /* the light at x = 100 is inside; entry at 97 */
    prepare(s);
    rgb t = shadow_to_light(s, NULL);
    assert_float_equal(t.r, pow(0.5, 3), 1e-9);
    scene_free(s);
}

static void test_flat_transmissive_square_casts_no_distance_shadow(void **state)
{
    (void)state;
    scene *s = scene_create();
    int film = add_material(s, rgb_gray(0.5), TRANSMIT_DISTANCE);
    int sheet = add_material(s, rgb_gray(0.5), TRANSMIT_SURFACE);
    object o = {0};
    o.kind = OBJ_SQUARE;
    transform rot = xf_rotate(v3(0, 1, 0), M_PI / 2), mov = xf_translate(v3(10, 0, 0));
    o.xf = xf_compose(&mov, &rot);
    o.material = (uint32_t)film;
    scene_add_object(s, &o);
    prepare(s);
    rgb t = shadow_to_light(s, NULL);
    assert_float_equal(t.r, 1, 0); /* no thickness, nothing absorbed (FORMAT.md) */
    s->materials[0] = s->materials[sheet];
    t = shadow_to_light(s, NULL);
    assert_float_equal(t.r, 0.5, 1e-12);
    scene_free(s);
}

static void test_opaque_behind_transmissive_blocks(void **state)
{
    (void)state;
    scene *s = scene_create();
    int glass = add_material(s, rgb_gray(0.9), TRANSMIT_DISTANCE);
    int opaque = add_material(s, rgb_gray(0), TRANSMIT_DISTANCE);
    add_sphere(s, v3(10, 0, 0), 1, glass);
    add_sphere(s, v3(50, 0, 0), 1, opaque);
    prepare(s);
    assert_true(rgb_is_black(shadow_to_light(s, NULL)));
    scene_free(s);
}

/* A glass torus (about y, radii 0.5 and 0.25) across the ray's path along
 * its equator: the ray passes two tube chords of 0.5 each and the hole
 * between, so kt^distance absorbs over 1.0 (not the 1.5 of the outer
 * diameter) and kt per crossing counts four surfaces. */
static void test_torus_tints_by_its_two_chords(void **state)
{
    (void)state;
    for (int model = 0; model < 2; model++) {
        scene *s = scene_create();
        int glass = add_material(s, rgb_gray(0.5), model ? TRANSMIT_SURFACE : TRANSMIT_DISTANCE);
        object o = {0};
        o.kind = OBJ_TORUS;
        o.xf = xf_translate(v3(50, 0, 0));
        o.material = (uint32_t)glass;
        scene_add_object(s, &o);
        prepare(s);
        rgb t = shadow_to_light(s, NULL);
        double want = model ? 0.0625 : 0.5;
        assert_true(fabs(t.r - want) < 1e-12 && fabs(t.b - want) < 1e-12);
        /* From the near tube's core: 0.25 inside, then the far tube's 0.5; three crossings. */
        ray r = ray_make(v3(50 - 0.5, 0, 0), v3(1, 0, 0));
        rgb u = scene_shadow(s, &r, 50, -1, false, NULL);
        double want_in = model ? 0.125 : pow(0.5, 0.75);
        assert_true(fabs(u.g - want_in) < 1e-12);
        scene_free(s);
    }
}

static uint64_t rng = 0x2545f4914f6cdd1dull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

/* The shadow walk's early miss for squares (shadow_square_misses) says miss
 * only where square_intersect misses: random transforms, rays from the
 * plane's either side, in it, parallel to it, from points on it (offset
 * and not), t_max short and infinite, non-finite coordinates. */
static void test_square_early_miss_only_where_the_test_misses(void **state)
{
    (void)state;
    int said = 0, hits = 0;
    for (int n = 0; n < 200000; n++) {
        object o = {0};
        o.kind = OBJ_SQUARE;
        vec3 axis = v3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
        transform rot = xf_rotate(v3_length(axis) > 0 ? axis : v3(1, 0, 0), 6.3 * uniform());
        transform sc = xf_scale(v3(0.1 + 10 * uniform(), 0.1 + 10 * uniform(), 1));
        transform tr = xf_translate(v3(4 * uniform() - 2, 4 * uniform() - 2, 4 * uniform() - 2));
        transform rs = xf_compose(&rot, &sc);
        o.xf = n % 5 == 0 ? xf_identity() : xf_compose(&tr, &rs);
        vec3 org = v3(6 * uniform() - 3, 6 * uniform() - 3, 6 * uniform() - 3);
        vec3 dir = v3(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
        switch (n % 7) {
        case 0: org = xf_point(&o.xf, v3(uniform() - 0.5, uniform() - 0.5, 0)); break;     /* on it */
        case 1: org = xf_point(&o.xf, v3(uniform() - 0.5, uniform() - 0.5, 1e-12)); break; /* just off */
        case 2: dir = xf_vector(&o.xf, v3(uniform() - 0.5, uniform() - 0.5, 0)); break;   /* parallel */
        case 3: org.x = n % 2 ? INFINITY : NAN; break;
        case 4: dir = v3(0, 0, 0); break;
        default: break;
        }
        double t_max = n % 3 == 0 ? INFINITY : 10 * uniform();
        ray wr = ray_make(org, dir);
        ray q = ray_make(affine_point(&o.xf.inv, org), affine_vector(&o.xf.inv, dir));
        shape_hit h;
        bool hit = square_intersect(&q, t_max, &h);
        bool miss = shadow_square_misses(&o, &wr, t_max);
        if (miss && hit)
            fail_msg("case %d: early miss, but square_intersect hits at t %.17g", n, h.t);
        said += miss, hits += hit;
    }
    assert_true(said > 50000 && hits > 5000); /* both answers were asked for */
}

/* Two glass meshes of kt^distance (closed cubes, distinct kt per channel
 * and per mesh) on one ray: each absorbs over its own chord by its own kt,
 * from outside, from inside one (start_inside) and towards a light inside
 * the other; the same for rays reversed. */
static void test_meshes_absorb_each_by_its_own_kt(void **state)
{
    (void)state;
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                       "polymesh { material = { diffuse = (0.1,0.1,0.1); transmissive = (0.5,0.6,0.7); transmission = distance; }; "
                       "points = ((4,-1,-1),(4,-1,1),(4,1,-1),(4,1,1),(5,-1,-1),(5,-1,1),(5,1,-1),(5,1,1)); faces = ((0,1,3),(0,3,2),(4,6,7),(4,7,5),(0,4,5),(0,5,1),(2,3,7),(2,7,6),(0,2,6),(0,6,4),(1,5,7),(1,7,3)); }\n"
                       "polymesh { material = { diffuse = (0.1,0.1,0.1); transmissive = (0.9,0.8,0.3); transmission = distance; }; "
                       "points = ((7,-1,-1),(7,-1,1),(7,1,-1),(7,1,1),(9,-1,-1),(9,-1,1),(9,1,-1),(9,1,1)); faces = ((0,1,3),(0,3,2),(4,6,7),(4,7,5),(0,4,5),(0,5,1),(2,3,7),(2,7,6),(0,2,6),(0,6,4),(1,5,7),(1,7,3)); }\n";
    scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(ray_parse_string(text, "cubes.ray", &s, &err), PRISM_OK);
    prepare(s);
    const double kt1[3] = {0.5, 0.6, 0.7}, kt2[3] = {0.9, 0.8, 0.3};
    struct {
        double x0, t_max, dir, d1, d2;
        int start;
        bool inside;
    } cases[] = {
        {0, 100, 1, 1, 2, -1, false},   /* through both */
        {8, 100, 1, 0, 1, 1, true},     /* from inside the second */
        {0, 4.5, 1, 0.5, 0, -1, false}, /* to a light inside the first */
        {12, 100, -1, 1, 2, -1, false}, /* both, the other way */
        {4.25, 7, -1, 0.25, 0, 0, true},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        ray r = ray_make(v3(cases[c].x0, 0.1, 0.2), v3(cases[c].dir, 0, 0));
        rgb t = scene_shadow(s, &r, cases[c].t_max, cases[c].start, cases[c].inside, NULL);
        double got[3] = {t.r, t.g, t.b};
        for (int k = 0; k < 3; k++) {
            double want = pow(kt1[k], cases[c].d1) * pow(kt2[k], cases[c].d2);
            if (!(fabs(got[k] - want) < 1e-6)) /* (the mesh kernel's t is a float) */
                fail_msg("case %zu channel %d: %.17g, want %.17g", c, k, got[k], want);
        }
    }
    prism_scene_free(s);
}

/* ---- the lean any-hit pieces against the full tests they replace -------- */

static double between(double lo, double hi) { return lo + (hi - lo) * uniform(); }

/* A ray with awkward cases mixed in: axis-parallel directions, zero
 * components of either sign, origins on the faces' planes, origins far
 * (reach times far) aimed back at the cube. */
static ray awkward_ray(int i, double reach, double far)
{
    vec3 o = v3(between(-reach, reach), between(-reach, reach), between(-reach, reach));
    vec3 d = v3(between(-1, 1), between(-1, 1), between(-1, 1));
    switch (i % 11) {
    case 1: d.x = 0; break;
    case 2: d.y = -0.0, d.z = 0; break;
    case 3: o.x = 0.5; break;
    case 4: o.y = -0.5, d.y = 0; break;
    case 5: o = v3_scale(o, far); d = v3_add(v3_neg(o), d); break;
    case 6: d = v3(0, 0, i & 16 ? 1 : -1); break;
    case 7: o = v3(0.5, between(-0.5, 0.5), -0.5); break;
    default: break;
    }
    return ray_make(o, d);
}

static void test_box_side_is_box_intersect_without_the_rest(void **state)
{
    (void)state;
    int hits = 0;
    for (int i = 0; i < 400000; i++) {
        ray r = awkward_ray(i, i & 1 ? 0.8 : 3, 1e17);
        double t_max = i % 3 == 0 ? INFINITY : between(0, 6);
        shape_hit full, side;
        bool a = box_intersect(&r, t_max, &full), b = box_intersect_side(&r, t_max, &side);
        if (a != b)
            fail_msg("ray %d: box_intersect %d, box_intersect_side %d", i, a, b);
        if (!a)
            continue;
        hits++;
        if (memcmp(&full.t, &side.t, sizeof full.t) || memcmp(&full.n, &side.n, sizeof full.n) || full.part != side.part)
            fail_msg("ray %d: t %.17g / %.17g, part %d / %d", i, full.t, side.t, full.part, side.part);
    }
    assert_true(hits > 100000);
}

/* The tint of one transmissive object the plain way: full hits, the
 * object-space rays made anew for each question (the walk before it
 * learned to skip them). */
static rgb plain_tint(const scene *s, const ray *wr, double t_max)
{
    const object *o = &s->objects[0];
    const material *m = &s->materials[o->material];
    object_hit oh;
    if (intersect_object(s, o, wr, t_max, &oh, false) == INFINITY)
        return rgb_gray(1);
    rgb kt = m->color[MAT_KT];
    ray r_obj = xf_ray_to_object(&o->xf, wr);
    double t_end = t_max;
    if (!isfinite(t_end)) {
        aabb b = o->kind == OBJ_BOX ? box_bounds() : sphere_bounds();
        double t0, t1;
        t_end = aabb_intersect(&b, &r_obj, 0, INFINITY, &t0, &t1) ? 2 * t1 + 1 : 1;
    }
    bool in = v3_dot(r_obj.dir, oh.sh.n) < 0;
    ray back = ray_make(ray_at(wr, t_end), v3_neg(wr->dir));
    object_hit bh;
    if (m->transmission == TRANSMIT_SURFACE)
        return in && intersect_object(s, o, &back, t_end - oh.sh.t, &bh, false) < INFINITY ? rgb_mul(kt, kt) : kt;
    double chord = oh.sh.t;
    if (in) {
        double tb = intersect_object(s, o, &back, t_end, &bh, false);
        ray back_obj = xf_ray_to_object(&o->xf, &back);
        double t_exit = tb < INFINITY && v3_dot(back_obj.dir, bh.sh.n) < 0 ? t_end - tb : t_end;
        chord = fmax(0, t_exit - oh.sh.t);
    }
    return rgb_pow(kt, chord * v3_length(wr->dir));
}

/* A scene of one glass solid of the kind given, rotated about (1,1,1),
 * scaled unevenly and moved (sphere_box's placement). */
static scene *glass_solid(int kind, transmission_model model)
{
    scene *s = scene_create();
    int glass = add_material(s, rgb_make(0.5, 0.5, 0.7), model);
    object o = {0};
    o.kind = kind;
    transform rot = xf_rotate(v3(1, 1, 1), 1.5), sc = xf_scale(v3(0.707106781187, 0.9, 1.3));
    transform mv = xf_translate(v3(0.1, -0.2, 0.05)), rs = xf_compose(&rot, &sc);
    o.xf = xf_compose(&mv, &rs);
    o.material = (uint32_t)glass;
    scene_add_object(s, &o);
    prepare(s);
    return s;
}

/* sphere_box's two glass solids (a rotated box, a scaled sphere), each
 * alone, both transmission models, lights near and at infinity: the walk's
 * answer has the plain computation's bits on rays from inside, outside and
 * on the faces' planes. */
static void test_glass_tints_match_the_plain_computation(void **state)
{
    (void)state;
    for (int kind = 0; kind < 2; kind++)
        for (int model = 0; model < 2; model++) {
            scene *s = glass_solid(kind ? OBJ_BOX : OBJ_SPHERE, model ? TRANSMIT_SURFACE : TRANSMIT_DISTANCE);
            int tinted = 0, twice = 0;
            for (int i = 0; i < 60000; i++) {
                ray r = awkward_ray(i, i & 1 ? 0.6 : 2.5, 1e4); /* (1e17: the hierarchy's boxes decide) */
                double t_max = i % 2 ? INFINITY : between(0.1, 4);
                rgb want = plain_tint(s, &r, t_max), got = scene_shadow(s, &r, t_max, -1, false, NULL);
                if (memcmp(&want, &got, sizeof want))
                    fail_msg("%s %s ray %d: %.17g, want %.17g", kind ? "box" : "sphere", model ? "surface" : "distance",
                             i, got.r, want.r);
                tinted += want.r < 1;
                twice += want.r == 0.25;
            }
            assert_true(tinted > 10000);
            if (model)
                assert_true(twice > 1000);
            scene_free(s);
        }
}

/* A kt-per-crossing glass sphere (scaled, rotated, moved) on the edges of
 * the walk's twice-crossed short cut: rays grazing it (aimed at 1 - 10^-k
 * of its radius off the centre) and lights just before, at and just past
 * where the ray leaves it again: the walk's answer has the plain
 * computation's bits (the backward ray's). */
static void test_sphere_crossings_at_the_exit_and_grazing(void **state)
{
    (void)state;
    scene *s = glass_solid(OBJ_SPHERE, TRANSMIT_SURFACE);
    const object o = s->objects[0];
    const double near_exit[] = {-1e-3, -1e-6, -1e-9, -1e-12, 0, 1e-12, 1e-9, 1e-6, 1e-3};
    int twice = 0, once = 0;
    for (int i = 0; i < 20000; i++) {
        /* aimed at a point off the centre by 1 - 10^-k radii, across the ray */
        vec3 u = v3_normalize(v3(between(-1, 1), between(-1, 1), between(-1, 1)));
        vec3 from = v3_scale(u, between(2, i % 4 ? 5 : 500)), side = v3_normalize(v3_cross(u, v3(0.3, 0.5, 0.8)));
        double off = 1 - pow(10, -(double)(i % 16)) * between(0.5, 1);
        vec3 to_obj = v3_scale(side, off);
        ray r = ray_make(xf_point(&o.xf, from), v3_sub(xf_point(&o.xf, to_obj), xf_point(&o.xf, from)));
        if (i % 3 == 0)
            r.dir = v3_normalize(r.dir);
        object_hit in, out;
        if (intersect_object(s, &s->objects[0], &r, INFINITY, &in, false) == INFINITY)
            continue;
        ray past = ray_make(ray_at(&r, in.sh.t), r.dir); /* (the exit from the entry) */
        double exit = intersect_object(s, &s->objects[0], &past, INFINITY, &out, false);
        double t_exit = in.sh.t + (exit < INFINITY ? exit : 0);
        double t_max = t_exit * (1 + near_exit[i % 9]);
        rgb want = plain_tint(s, &r, t_max), got = scene_shadow(s, &r, t_max, -1, false, NULL);
        if (memcmp(&want, &got, sizeof want))
            fail_msg("ray %d (off %.17g, t_max %.17g): %.17g, want %.17g", i, off, t_max, got.r, want.r);
        twice += want.r == 0.25, once += want.r == 0.5;
    }
    assert_true(twice > 2000 && once > 2000);
    scene_free(s);
}

/* Opaque scenes of 1 to OBJECT_BVH_FLAT_MAX + 3 objects (spheres, boxes,
 * squares, cylinders under random transforms: the flat hierarchy's one-,
 * two- and many-lane box tests, AVX2 and SSE2, and the tree beyond it):
 * scene_shadow is black exactly where some object's own full test meets
 * the segment, else (1,1,1), on rays from inside, outside, on the objects'
 * surfaces and along the axes, lights near and at infinity. */
static void test_opaque_shadows_match_every_object_tested(void **state)
{
    (void)state;
    const size_t counts[] = {1, 2, 3, 4, 5, 8, 13, OBJECT_BVH_FLAT_MAX, OBJECT_BVH_FLAT_MAX + 3};
    int black = 0, white = 0;
    for (size_t c = 0; c < sizeof counts / sizeof counts[0]; c++) {
        scene *s = scene_create();
        int mat = add_material(s, rgb_gray(0), TRANSMIT_DISTANCE);
        for (size_t j = 0; j < counts[c]; j++) {
            object o = {0};
            const int kinds[4] = {OBJ_SPHERE, OBJ_BOX, OBJ_SQUARE, OBJ_CYLINDER};
            o.kind = kinds[j % 4];
            transform rot = xf_rotate(v3(between(-1, 1), between(-1, 1), 1), between(0, 3));
            transform sc = xf_scale(v3(between(0.2, 1), between(0.2, 1), between(0.2, 1)));
            transform mv = xf_translate(v3(between(-4, 4), between(-4, 4), between(-4, 4)));
            transform rs = xf_compose(&rot, &sc);
            o.xf = xf_compose(&mv, &rs);
            o.material = (uint32_t)mat;
            scene_add_object(s, &o);
        }
        prepare(s);
        for (int sse2 = 0; sse2 < 2; sse2++) {
            object_bvh_force_sse2(sse2);
            for (int i = 0; i < 20000; i++) {
                ray r = awkward_ray(i, 5, 1e3);
                if (i % 5 == 0) { /* from an object's surface, as shading sends them */
                    const object *o = &s->objects[(size_t)i / 5 % counts[c]];
                    ray in = ray_make(ray_at(&r, 0), v3_sub(xf_point(&o->xf, v3(0, 0, 0)), r.org));
                    object_hit oh;
                    if (intersect_object(s, o, &in, INFINITY, &oh, false) < INFINITY)
                        r.org = ray_at(&in, oh.sh.t);
                }
                double t_max = i % 3 ? INFINITY : between(0.01, 9);
                bool want_black = false;
                for (size_t j = 0; j < counts[c] && !want_black; j++) {
                    object_hit oh;
                    want_black = intersect_object(s, &s->objects[j], &r, t_max, &oh, false) < INFINITY;
                }
                rgb got = scene_shadow(s, &r, t_max, -1, false, NULL);
                rgb want = rgb_gray(want_black ? 0 : 1);
                if (memcmp(&got, &want, sizeof got))
                    fail_msg("%zu objects, ray %d (sse2 %d): %g, want %g", counts[c], i, sse2, got.r, want.r);
                black += want_black, white += !want_black;
            }
        }
        object_bvh_force_sse2(false);
        scene_free(s);
    }
    assert_true(black > 50000 && white > 50000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_torus_tints_by_its_two_chords),
        cmocka_unit_test(test_meshes_absorb_each_by_its_own_kt),
        cmocka_unit_test(test_shadow_stops_at_first_of_many_opaque_blockers),
        cmocka_unit_test(test_shadow_never_looks_past_the_light),
        cmocka_unit_test(test_transmissive_sphere_tints_by_kt_to_the_chord),
        cmocka_unit_test(test_surface_model_tints_by_kt_per_crossing),
        cmocka_unit_test(test_shadow_from_inside_medium_counts_distance_to_exit),
        cmocka_unit_test(test_light_inside_medium_counts_distance_from_entry),
        cmocka_unit_test(test_flat_transmissive_square_casts_no_distance_shadow),
        cmocka_unit_test(test_opaque_behind_transmissive_blocks),
        cmocka_unit_test(test_square_early_miss_only_where_the_test_misses),
        cmocka_unit_test(test_box_side_is_box_intersect_without_the_rest),
        cmocka_unit_test(test_glass_tints_match_the_plain_computation),
        cmocka_unit_test(test_sphere_crossings_at_the_exit_and_grazing),
        cmocka_unit_test(test_opaque_shadows_match_every_object_tested),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

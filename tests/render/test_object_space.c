/* test_object_space.c - the identity transform's short cuts
 * (render/object_space.h) give the general transform's bits: object_ray
 * against xf_ray_to_object and object_point_to_world against xf_point and
 * affine_point_error, on signed zeros, subnormals, huge, infinite and NaN
 * values; scene_prepare marks exactly the objects placed by no transform;
 * and whole queries (scene_trace, --compat's mesh ties, packets) on course
 * scenes with identity meshes give the same hits with the short cuts on
 * and off. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "accel/object_bvh.h"
#include "render/object_space.h"
#include "render/scene_trace.h"
#include "render/scene_trace_packet.h"
#include "render/scene_trace_private.h"
#include "scene/ray_parser.h"
#include "scene/scene_accel.h"

#define SHARED PRISM_SHARED_DIR

static uint64_t rng = 0x2545f4914f6cdd1dull;
static uint64_t next_bits(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return rng;
}
static double uniform(void) { return (double)(next_bits() >> 11) / 9007199254740992.0; }

/* A value of one of the kinds that decide signs and finiteness. */
static double edge_value(void)
{
    static const double special[] = {0.0,     -0.0,     1.0,      -1.0,     4.9e-324, -4.9e-324, 2.2e-308,
                                      1e300,   -1e300,   1.7e308,  INFINITY, -INFINITY, NAN,      0.5};
    uint64_t k = next_bits() % 4;
    if (k == 0)
        return special[next_bits() % (sizeof special / sizeof special[0])];
    if (k == 1) { /* any bit pattern */
        uint64_t b = next_bits();
        double d;
        memcpy(&d, &b, sizeof d);
        return d;
    }
    return (2 * uniform() - 1) * pow(10, (double)(next_bits() % 20) - 10);
}

static vec3 edge_vec(void) { return v3(edge_value(), edge_value(), edge_value()); }
static vec3 edge_err(void) { return v3(fabs(edge_value()), fabs(edge_value()), fabs(edge_value())); }

/* n doubles the same bits, any NaN for any NaN (which operand's NaN an
 * addition passes on is the compiler's choice, even for the same source). */
static void assert_same_bits(const void *a, const void *b, size_t n, const char *what, long k)
{
    const double *x = a, *y = b;
    for (size_t i = 0; i < n / sizeof(double); i++)
        if (!(isnan(x[i]) && isnan(y[i])) && memcmp(&x[i], &y[i], sizeof x[i]) != 0)
            fail_msg("%s differs at case %ld", what, k);
}

static void test_identity_arithmetic(void **state)
{
    (void)state;
    object o;
    memset(&o, 0, sizeof o);
    o.xf = xf_identity();
    o.xf_identity = true;
    for (long k = 0; k < 2000000; k++) {
        ray r = {edge_vec(), edge_vec()};
        ray a = object_ray(&o, &r), b = xf_ray_to_object(&o.xf, &r);
        assert_same_bits(&a, &b, sizeof a, "object_ray", k);
        vec3 p = edge_vec(), e = edge_err(), q, qe;
        object_point_to_world(&o, p, e, &q, &qe);
        vec3 q2 = xf_point(&o.xf, p), qe2 = affine_point_error(&o.xf.fwd, p, e);
        assert_same_bits(&q, &q2, sizeof q, "point", k);
        assert_same_bits(&qe, &qe2, sizeof qe, "point error", k);
    }
    /* every sign pattern of zeros, ones and a NaN */
    const double v[] = {0.0, -0.0, 1.0, -1.0, NAN};
    for (int i = 0; i < 5 * 5 * 5; i++)
        for (int j = 0; j < 5 * 5 * 5; j++) {
            ray r = {v3(v[i % 5], v[i / 5 % 5], v[i / 25]), v3(v[j % 5], v[j / 5 % 5], v[j / 25])};
            ray a = object_ray(&o, &r), b = xf_ray_to_object(&o.xf, &r);
            assert_same_bits(&a, &b, sizeof a, "object_ray (zeros)", i * 125 + j);
            vec3 e = v3(fabs(r.dir.x), fabs(r.dir.y), fabs(r.dir.z)), q, qe;
            object_point_to_world(&o, r.org, e, &q, &qe);
            vec3 q2 = xf_point(&o.xf, r.org), qe2 = affine_point_error(&o.xf.fwd, r.org, e);
            assert_same_bits(&q, &q2, sizeof q, "point (zeros)", i * 125 + j);
            assert_same_bits(&qe, &qe2, sizeof qe, "point error (zeros)", i * 125 + j);
        }
}

static scene *parse(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "object_space", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

static void test_prepare_marks_identity(void **state)
{
    (void)state;
    scene *s = parse("SBT-raytracer 1.0\n"
                     "camera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                     "sphere { material = { diffuse = (1,0,0); } }\n"
                     "translate(1,0,0, sphere { material = { diffuse = (0,1,0); } })\n"
                     "scale(2, box { material = { diffuse = (0,0,1); } })\n"
                     "polymesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,2)); "
                     "material = { diffuse = (1,1,1); } }\n");
    assert_int_equal(s->n_objects, 4);
    assert_true(s->objects[0].xf_identity);
    assert_false(s->objects[1].xf_identity);
    assert_false(s->objects[2].xf_identity);
    assert_true(s->objects[3].xf_identity);
    /* moved and prepared again: the mark follows */
    s->objects[0].xf = xf_translate(v3(0, 1, 0));
    prism_error err = {0};
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    assert_false(s->objects[0].xf_identity);
    prism_scene_free(s);
}

/* The short cuts as prepared (marks, single_mesh), or all off (NULL). */
static void set_marks(scene *s, const bool *marks, int64_t single_mesh)
{
    for (size_t i = 0; i < s->n_objects; i++)
        s->objects[i].xf_identity = marks ? marks[i] : false;
    s->accel->single_mesh = marks ? single_mesh : -1;
}

static void same_hit(const surface_interaction *a, const surface_interaction *b, const char *what, long k)
{
    const surface_hit *x = &a->hit, *y = &b->hit;
    assert_same_bits(&x->t, &y->t, sizeof x->t, what, k);
    assert_same_bits(&x->p, &y->p, sizeof x->p, what, k);
    assert_same_bits(&x->p_err, &y->p_err, sizeof x->p_err, what, k);
    assert_same_bits(&x->ng, &y->ng, sizeof x->ng, what, k);
    assert_same_bits(&x->ns, &y->ns, sizeof x->ns, what, k);
    assert_same_bits(&x->u, &y->u, sizeof x->u, what, k);
    assert_same_bits(&x->v, &y->v, sizeof x->v, what, k);
    if (x->object != y->object || x->prim != y->prim || x->part != y->part)
        fail_msg("%s: another object or triangle at case %ld", what, k);
}

/* Rays from around the scene's bounds (and along the axes, where zero
 * components decide signs): every query with the marks as prepared and with
 * them all off. */
static void check_scene_queries(const char *name)
{
    char path[512];
    snprintf(path, sizeof path, "%s/scenes/sbt/scenes/%s", SHARED, name);
    scene *s = NULL;
    prism_error err = {0};
    if (prism_scene_load(path, &s, &err) != PRISM_OK) {
        fprintf(stderr, "skipped: %s not readable\n", path);
        skip();
    }
    bool marks[64] = {false}, any = false;
    assert_true(s->n_objects <= 64);
    for (size_t i = 0; i < s->n_objects; i++)
        any |= marks[i] = s->objects[i].xf_identity;
    assert_true(any); /* the scene exercises the short cuts */
    int64_t single = s->accel->single_mesh;
    assert_int_equal(single >= 0, strstr(name, "dragon") != NULL); /* one mesh alone */
    aabb b = s->accel->world_bounds;
    vec3 c = v3_scale(v3_add(b.lo, b.hi), 0.5), ext = v3_sub(b.hi, b.lo);
    packet_scene ps;
    packet_scene_make(s, &ps);
    long hits = 0;
    for (long k = 0; k < 6000; k++) {
        ray r[SCENE_PACKET_SIZE];
        for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
            vec3 o = v3(c.x + ext.x * (1.2 * uniform() - 0.6), c.y + ext.y * (1.2 * uniform() - 0.6),
                        c.z + ext.z * (1.2 * uniform() - 0.6));
            vec3 d = v3_sub(v3(c.x + ext.x * (uniform() - 0.5), c.y + ext.y * (uniform() - 0.5),
                               c.z + ext.z * (uniform() - 0.5)),
                            o);
            if (k % 8 == 0) { /* along an axis, the other components zeros of either sign */
                int a = (int)(next_bits() % 3);
                double z[3] = {next_bits() & 1 ? 0.0 : -0.0, next_bits() & 1 ? 0.0 : -0.0,
                               next_bits() & 1 ? 0.0 : -0.0};
                z[a] = next_bits() & 1 ? 1.0 : -1.0;
                d = v3(z[0], z[1], z[2]);
                o = v3_sub(v3(c.x + ext.x * (uniform() - 0.5), c.y + ext.y * (uniform() - 0.5),
                              c.z + ext.z * (uniform() - 0.5)),
                           v3_scale(d, v3_length(ext)));
            }
            r[i] = ray_make(o, d);
        }
        for (int ties = 0; ties < 2; ties++) {
            surface_interaction a[SCENE_PACKET_SIZE], b2[SCENE_PACKET_SIZE];
            ray_kind kind = k % 3 == 0 ? RAY_REFRACTED : RAY_CAMERA;
            set_marks(s, marks, single);
            unsigned fa = 0, fb = 0;
            for (int i = 0; i < SCENE_PACKET_SIZE; i++)
                fa |= (unsigned)scene_trace(s, &r[i], kind, ties, &a[i], NULL) << i;
            set_marks(s, NULL, -1);
            for (int i = 0; i < SCENE_PACKET_SIZE; i++)
                fb |= (unsigned)scene_trace(s, &r[i], kind, ties, &b2[i], NULL) << i;
            if (fa != fb)
                fail_msg("%s: hit or miss differs at case %ld", name, k);
            for (unsigned m = fa; m; m &= m - 1) {
                same_hit(&a[__builtin_ctz(m)], &b2[__builtin_ctz(m)], name, k);
                hits++;
            }
            /* the packet's mesh lanes, marks on, against the single ray marks off */
            set_marks(s, marks, single);
            unsigned fp = scene_trace_packet(&ps, s, r, 0xff, kind, ties, a);
            if (fp != fb)
                fail_msg("%s: packet hit or miss differs at case %ld", name, k);
            for (unsigned m = fp; m; m &= m - 1)
                same_hit(&a[__builtin_ctz(m)], &b2[__builtin_ctz(m)], name, k);
        }
    }
    assert_true(hits > 1000);
    prism_scene_free(s);
}

static void test_course_mesh_scenes(void **state)
{
    (void)state;
    check_scene_queries("polymesh/dragon1.ray");
    check_scene_queries("polymesh/trimesh1.ray");
    check_scene_queries("polymesh/dragon5.ray");
    check_scene_queries("polymesh/easy4.ray"); /* identity meshes beside placed shapes */
    check_scene_queries("scene.ray");          /* a sphere at the origin */
}

/* --compat's edge ties through the one-mesh path: a square of two
 * triangles (one mesh, alone) and rays onto their shared diagonal, where
 * the course's double test ties on both and decides otherwise than the
 * single-precision kernel. */
static void test_single_mesh_ties(void **state)
{
    (void)state;
    scene *s = parse("SBT-raytracer 1.0\n"
                     "camera { position = (0.5,0.5,3); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                     "polymesh { points = ((0,0,0),(1,0,0),(1,1,0),(0,1,0)); faces = ((0,1,2),(0,2,3)); "
                     "material = { diffuse = (1,1,1); } }\n");
    assert_true(s->accel->single_mesh == 0);
    int differ = 0; /* rays where the tie rule changes the answer */
    for (int k = 1; k < 64; k++)
        for (int d = 0; d < 4; d++) {
            double a = k / 64.0;
            ray r = ray_make(v3(a, a, 1), v3(0, 0, -1));
            if (d) /* oblique, still through (a, a, 0) */
                r = ray_make(v3(a - 0.25 * d, a + 0.125 * d, 1), v3(0.25 * d, -0.125 * d, -1));
            for (int ties = 0; ties < 2; ties++) {
                surface_interaction x, y;
                s->accel->single_mesh = 0;
                bool fx = scene_trace(s, &r, RAY_CAMERA, ties, &x, NULL);
                s->accel->single_mesh = -1;
                bool fy = scene_trace(s, &r, RAY_CAMERA, ties, &y, NULL);
                assert_int_equal(fx, fy);
                if (fx)
                    same_hit(&x, &y, "diagonal", k * 8 + d * 2 + ties);
                if (ties) {
                    surface_interaction z;
                    differ += fy != scene_trace(s, &r, RAY_CAMERA, false, &z, NULL);
                }
            }
        }
    assert_true(differ > 0); /* the rays do reach the course's rule */
    prism_scene_free(s);
}

/* The one-mesh path's short cut past its box test (scene_single_box_takes):
 * wherever it is taken, object_bvh_flat_closest's test on that box passes
 * with entry 0 (the answer the path then assumes) and
 * object_bvh_flat_candidates lists leaf 0 alone (scene_shadow's); origins inside, on the
 * faces and corners of the box and just outside, directions with zero,
 * signed-zero, infinite and NaN components, t_max from -1 to infinity. */
static void check_single_box(scene *s)
{
    assert_true(s->accel->single_mesh >= 0);
    aabb b = s->accel->world_bounds;
    long taken = 0, n = 0;
    for (long k = 0; k < 400000; k++) {
        double o[3], d[3];
        for (int a = 0; a < 3; a++) {
            double lo = v3_get(b.lo, a), hi = v3_get(b.hi, a);
            uint64_t pick = next_bits() % 8;
            o[a] = pick == 0 ? lo : pick == 1 ? hi : pick == 2 ? nextafter(lo, -INFINITY)
                 : pick == 3 ? nextafter(hi, INFINITY) : lo + (hi - lo) * (1.1 * uniform() - 0.05);
            pick = next_bits() % 16;
            d[a] = pick == 0 ? 0.0 : pick == 1 ? -0.0 : pick == 2 ? INFINITY : pick == 3 ? -INFINITY
                 : pick == 4 ? NAN : 2 * uniform() - 1;
        }
        static const double tmax[] = {INFINITY, 1e300, 1.0, 1e-300, 0.0, -0.0, -1e-300, -1.0, NAN};
        double t_max = k % 2 ? INFINITY : tmax[next_bits() % (sizeof tmax / sizeof *tmax)];
        ray r = ray_make(v3(o[0], o[1], o[2]), v3(d[0], d[1], d[2]));
        n++;
        if (!scene_single_box_takes(s->accel, &r, t_max))
            continue;
        taken++;
        uint32_t id;
        double entry = -1;
        bool first;
        if (object_bvh_flat_closest(s->accel->bvh, &r, t_max, &id, &entry, &first) != 1 || !(entry <= t_max) ||
            entry != 0 || signbit(entry))
            fail_msg("case %ld: the short cut is taken where the box test gives entry %.17g (t_max %.17g)", k,
                     entry, t_max);
        /* scene_shadow's use: the candidate list it stands for is leaf 0 alone */
        uint32_t leaf = 99;
        if (object_bvh_flat_candidates(s->accel->bvh, &r, t_max, &leaf, &entry) != 1 || leaf != 0 ||
            s->accel_ids[0] != (uint32_t)s->accel->single_mesh)
            fail_msg("case %ld: the shadow walk's one candidate is not leaf 0", k);
    }
    assert_true(taken > n / 4 && taken < n); /* both sides are reached */
}

static void test_single_box_short_cut(void **state)
{
    (void)state;
    scene *s = parse("SBT-raytracer 1.0\n"
                     "camera { position = (0.5,0.5,3); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                     "polymesh { points = ((0,0,-0.5),(1,0,0),(1,1,0.25),(0,1,0)); faces = ((0,1,2),(0,2,3)); "
                     "material = { diffuse = (1,1,1); } }\n");
    check_single_box(s);
    prism_scene_free(s);
    char path[512];
    snprintf(path, sizeof path, "%s/scenes/sbt/scenes/polymesh/dragon1.ray", SHARED);
    prism_error err = {0};
    if (prism_scene_load(path, &s, &err) != PRISM_OK) {
        fprintf(stderr, "skipped: %s not readable\n", path);
        skip();
    }
    check_single_box(s);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_identity_arithmetic),
        cmocka_unit_test(test_prepare_marks_identity),
        cmocka_unit_test(test_course_mesh_scenes),
        cmocka_unit_test(test_single_mesh_ties),
        cmocka_unit_test(test_single_box_short_cut),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

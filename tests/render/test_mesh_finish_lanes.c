/* test_mesh_finish_lanes.c - mesh_finish_lanes against closest_finish (the
 * scalar finish_mesh_hit) bit for bit: meshes with and without vertex
 * normals, random and edge barycentrics, every count of lanes, degenerate
 * triangles, normals that cancel, and points that are not finite (the
 * lanes say so and leave them to the scalar finish). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "render/mesh_finish_lanes.h"
#include "render/scene_trace_private.h"
#include "scene/ray_parser.h"

static uint64_t rng = 0x2545f4914f6cdd1dull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}

static scene *parse_ok(const char *text)
{
    scene *s = NULL;
    prism_error err = {0};
    if (ray_parse_string(text, "finish.ray", &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    return s;
}

static void expect_same(const surface_hit *x, const surface_hit *y, const char *what, int lane)
{
    bool same = !memcmp(&x->t, &y->t, sizeof x->t) && !memcmp(&x->p, &y->p, sizeof x->p) &&
                !memcmp(&x->p_err, &y->p_err, sizeof x->p_err) && !memcmp(&x->ng, &y->ng, sizeof x->ng) &&
                !memcmp(&x->ns, &y->ns, sizeof x->ns) && !memcmp(&x->u, &y->u, sizeof x->u) &&
                !memcmp(&x->v, &y->v, sizeof x->v) && x->object == y->object && x->prim == y->prim &&
                !memcmp(&x->b1, &y->b1, sizeof x->b1) && !memcmp(&x->b2, &y->b2, sizeof x->b2) &&
                x->part == y->part && x->flat == y->flat && x->open == y->open && x->ns_turned == y->ns_turned;
    if (!same)
        fail_msg("%s: lane %d differs: p (%.17g %.17g %.17g) vs (%.17g %.17g %.17g), ns (%.17g %.17g %.17g) vs "
                 "(%.17g %.17g %.17g), turned %d vs %d",
                 what, lane, x->p.x, x->p.y, x->p.z, y->p.x, y->p.y, y->p.z, x->ns.x, x->ns.y, x->ns.z, y->ns.x,
                 y->ns.y, y->ns.z, x->ns_turned, y->ns_turned);
}

/* A barycentric pair: random inside, on the edges and corners, or a float
 * just past an edge (the kernel reports such u, v at exact ties). */
static void barycentrics(int k, float *u, float *v)
{
    switch (k % 6) {
    case 0: *u = (float)uniform(), *v = (float)(uniform() * (1 - *u)); break;
    case 1: *u = 0, *v = (float)uniform(); break;
    case 2: *u = (float)uniform(), *v = 1 - *u; break;
    case 3: *u = k % 4 ? 1.0f : 0.0f, *v = 0; break;
    case 4: *u = 0.5f, *v = 0; break; /* normals of the first and second vertex weighed equally */
    default: *u = nextafterf(0.5f, 1), *v = nextafterf(0.5f, 1); break;
    }
}

/* Every object of s that the lanes serve: hits in packets of 1 to 4 lanes
 * against closest_finish. Returns the lanes left undone. */
static unsigned check_scene(const scene *s, int packets, const char *what)
{
    unsigned undone_seen = 0;
    for (size_t id = 0; id < s->n_objects; id++) {
        const object *o = &s->objects[id];
        if (!mesh_finish_lanes_serve(s, o))
            continue;
        const mesh *m = s->meshes[o->mesh];
        for (int n = 0; n < packets; n++) {
            int lanes = 1 + n % 4;
            object_hit oh[4];
            const mesh_hit *mh[4];
            double t[4];
            surface_hit got[4], *h[4];
            memset(got, 0xa5, sizeof got);
            for (int k = 0; k < 4; k++) {
                memset(&oh[k], 0, sizeof oh[k]);
                oh[k].mh.prim = (uint32_t)(uniform() * (double)m->n_triangles);
                barycentrics(n + 7 * k, &oh[k].mh.u, &oh[k].mh.v);
                oh[k].mh.t = (float)(10 * uniform());
                t[k] = oh[k].mh.t;
                mh[k] = &oh[k].mh, h[k] = &got[k];
            }
            unsigned undone = mesh_finish_lanes(s, (uint32_t)id, mh, t, h, lanes);
            assert_int_equal(undone & ~((1u << lanes) - 1), 0);
            undone_seen |= undone;
            for (int k = 0; k < lanes; k++) {
                if (undone >> k & 1)
                    continue; /* the caller's scalar finish */
                surface_hit want;
                closest_finish(s, (uint32_t)id, &oh[k], t[k], &want);
                expect_same(&got[k], &want, what, k);
            }
        }
    }
    return undone_seen;
}

static void test_meshes(void **state)
{
    (void)state;
    if (!__builtin_cpu_supports("avx2"))
        skip();
    const char *text =
        "SBT-raytracer 1.0\n"
        "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
        /* flat shaded, one degenerate triangle (a line) */
        "polymesh { points = ((-1,-1,0), (1,-1,0.25), (1,1,-0.5), (-1,1,0.125), (2,2,2), (3,3,3), (4,4,4));\n"
        "  faces = ((0,1,2), (0,2,3), (4,5,6)); material = { diffuse = (1,1,1); }; }\n"
        /* smooth, normals that cancel between the first two vertices, and ones facing away */
        "polymesh { points = ((0.1,-1e-3,3), (1e5,2,3.5), (0.3,1e-7,-2), (-7,0.5,1));\n"
        "  faces = ((0,1,2), (0,2,3), (1,2,3));\n"
        "  normals = ((1,0,0), (-1,0,0), (0,0.6,0.8), (0,0,-1));\n"
        "  material = { diffuse = (1,1,1); }; }\n"
        "polymesh { points = ((-3,-3,1), (3,-3,1), (0,3,1.5));\n"
        "  faces = ((0,1,2)); gennormals; material = { diffuse = (1,1,1); }; }\n"
        /* placed by a transform: the scalar finish only */
        "translate(1,0,0, polymesh { points = ((0,0,0), (1,0,0), (0,1,0)); faces = ((0,1,2)); })\n";
    scene *s = parse_ok(text);
    int served = 0;
    for (size_t id = 0; id < s->n_objects; id++)
        served += mesh_finish_lanes_serve(s, &s->objects[id]);
    assert_int_equal(served, 3);
    assert_int_equal(check_scene(s, 4000, "meshes"), 0);
    prism_scene_free(s);
}

/* Vertices at infinity, NaN or near the float range (beyond what the parser
 * takes, written into the mesh after it): the lanes leave the hits whose
 * point or error box is not finite to the scalar finish (which takes the
 * transform's general path), and finish the rest bit for bit. */
static void test_huge(void **state)
{
    (void)state;
    if (!__builtin_cpu_supports("avx2"))
        skip();
    const char *text = "SBT-raytracer 1.0\n"
                       "camera { position = (0,0,6); viewdir = (0,0,-1); updir = (0,1,0); }\n"
                       "polymesh { points = ((-3,-3,3), (3,-3,3), (3,3,3), (1,2,3), (2,3,1), (3,1,2));\n"
                       "  faces = ((0,1,2), (0,1,3), (1,2,3), (3,4,5)); material = { diffuse = (1,1,1); }; }\n";
    scene *s = parse_ok(text);
    float *q = s->meshes[0]->positions;
    q[0] = INFINITY, q[4] = -INFINITY, q[8] = NAN;
    q[1] = 3e38f, q[3] = 3e38f, q[5] = -3e38f;
    assert_int_not_equal(check_scene(s, 2000, "huge"), 0);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_meshes),
        cmocka_unit_test(test_huge),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

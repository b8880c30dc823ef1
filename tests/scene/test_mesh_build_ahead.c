/* test_mesh_build_ahead.c - the meshes' trees built on a second thread
 * during the parse (scene/mesh_build_ahead.h) are byte for byte the trees a
 * build after the parse makes: many meshes of many sizes (one large enough
 * for the builder's own fork), the course's trimesh1 when ../shared is
 * there; a parse error with trees still being built frees cleanly; a scene
 * whose parse handed nothing over still gets its trees. */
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

#include "accel/mesh_bvh.h"
#include "accel/mesh_bvh_layout.h"
#include "scene/mesh_build_ahead.h"
#include "scene/ray_parser.h"
#include "scene/scene.h"

/* Two trees the same: the same nodes (boxes, leaf sizes) and leaves (the
 * same blocks, byte for byte) reached the same way from the root. Where the
 * nodes lie in memory may differ: a build that forks threads (8192
 * references or more) hands out node chunks in the order its threads ask
 * (mesh_bvh_build.c), so two builds of one mesh place them differently
 * already; what a ray meets does not depend on it. */
static void assert_same_subtree(const mesh_bvh *a, uint32_t ra, const mesh_bvh *b, uint32_t rb)
{
    if (ra == MBVH_EMPTY || rb == MBVH_EMPTY) {
        assert_int_equal(ra, rb);
        return;
    }
    assert_int_equal(ra & MBVH_LEAF_BIT, rb & MBVH_LEAF_BIT);
    if (ra & MBVH_LEAF_BIT) {
        assert_int_equal((ra >> MBVH_BLOCK_SHIFT) & 3, (rb >> MBVH_BLOCK_SHIFT) & 3);
        size_t nb = ((ra >> MBVH_BLOCK_SHIFT) & 3) + 1;
        assert_true((ra & MBVH_BLOCK_MASK) + nb <= a->n_blocks && (rb & MBVH_BLOCK_MASK) + nb <= b->n_blocks);
        assert_memory_equal(&a->blocks[ra & MBVH_BLOCK_MASK], &b->blocks[rb & MBVH_BLOCK_MASK],
                            nb * sizeof *a->blocks);
        return;
    }
    assert_true(ra < a->n_nodes && rb < b->n_nodes);
    if (a->width == 8) {
        const mbvh_node8 *na = &a->nodes8[ra], *nb = &b->nodes8[rb];
        assert_memory_equal(na->box, nb->box, sizeof na->box);
        assert_memory_equal(na->n_tris, nb->n_tris, sizeof na->n_tris);
        for (int k = 0; k < MBVH_WIDTH8; k++)
            assert_same_subtree(a, na->child[k], b, nb->child[k]);
    } else {
        const mbvh_node *na = &a->nodes[ra], *nb = &b->nodes[rb];
        assert_memory_equal(na->box, nb->box, sizeof na->box);
        assert_memory_equal(na->n_tris, nb->n_tris, sizeof na->n_tris);
        for (int k = 0; k < MBVH_WIDTH; k++)
            assert_same_subtree(a, na->child[k], b, nb->child[k]);
    }
}

/* m's tree against the one mesh_bvh_build makes now from the same mesh. */
static void assert_same_tree(const mesh *m)
{
    assert_non_null(m->bvh);
    prism_status st = PRISM_OK;
    mesh_bvh_options opt = {.spatial_splits = 0};
    mesh_bvh *fresh = mesh_bvh_build(m->positions, m->n_vertices, m->indices, m->n_triangles, &opt, &st);
    assert_non_null(fresh);
    const mesh_bvh *a = m->bvh;
    assert_int_equal(a->width, fresh->width);
    assert_int_equal(a->has_split_refs, fresh->has_split_refs);
    assert_memory_equal(a->lo, fresh->lo, sizeof a->lo);
    assert_memory_equal(a->hi, fresh->hi, sizeof a->hi);
    assert_memory_equal(&a->fused_slack_max, &fresh->fused_slack_max, sizeof a->fused_slack_max);
    assert_same_subtree(a, a->root, fresh, fresh->root);
    mesh_bvh_free(fresh);
}

typedef struct {
    char *s;
    size_t n, cap;
} text;

static void put(text *t, const char *fmt, ...)
{
    va_list ap;
    for (;;) {
        va_start(ap, fmt);
        int k = vsnprintf(t->s + t->n, t->cap - t->n, fmt, ap);
        va_end(ap);
        assert_true(k >= 0);
        if ((size_t)k < t->cap - t->n) {
            t->n += (size_t)k;
            return;
        }
        t->cap = 2 * t->cap + (size_t)k + 1;
        t->s = realloc(t->s, t->cap);
        assert_non_null(t->s);
    }
}

static uint64_t rng = 0x9e3779b97f4a7c15u;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) * 0x1p-53;
}

/* A grid of quads (two triangles each) over side x side cells, wavy and
 * jittered so the splits are not all ties, offset by off. */
static void grid_mesh(text *t, int side, double off)
{
    put(t, "polymesh {\n  points=(");
    for (int j = 0; j <= side; j++)
        for (int i = 0; i <= side; i++)
            put(t, "%s(%.6f,%.6f,%.6f)", i + j ? "," : "", off + (i + 0.3 * uniform()) / side,
                (j + 0.3 * uniform()) / side, 0.1 * sin(7.0 * i / side) * cos(5.0 * j / side) + off);
    put(t, ");\n  faces=(");
    for (int j = 0; j < side; j++)
        for (int i = 0; i < side; i++) {
            int a = j * (side + 1) + i, b = a + 1, c = a + side + 1, d = c + 1;
            put(t, "%s(%d,%d,%d),(%d,%d,%d)", i + j ? "," : "", a, b, d, a, d, c);
        }
    put(t, ");\n  material={ diffuse=(0.5,0.5,0.5); };\n}\n");
}

static text scene_text(const int *sides, int n)
{
    text t = {malloc(1024), 0, 1024};
    put(&t, "SBT-raytracer 1.0\ncamera { position=(0,0,3); viewdir=(0,0,-1); updir=(0,1,0); }\n"
            "point_light { position=(1,1,2); color=(1,1,1); }\n");
    for (int i = 0; i < n; i++)
        grid_mesh(&t, sides[i], 0.25 * i);
    return t;
}

/* Each mesh's tree, as the parse built it ahead, is the tree built after it. */
static void trees_built_ahead_are_the_trees(void **state)
{
    (void)state;
    /* 2 to 20,000 triangles; 100 x 100 = 20,000 forks inside the build (>= 8192 references). */
    const int sides[] = {1, 3, 10, 25, 2, 40, 100, 7, 16, 60, 5};
    const int n = (int)(sizeof sides / sizeof sides[0]);
    for (int round = 0; round < 3; round++) {
        text t = scene_text(sides, n);
        prism_scene *s = NULL;
        prism_error err = {0};
        assert_int_equal(prism_scene_load_ray_text(t.s, t.n, "ahead.ray", "", &s, &err), PRISM_OK);
        assert_int_equal(s->n_meshes, (size_t)n);
        assert_null(s->build_ahead);
        for (int i = 0; i < n; i++) {
            assert_int_equal(s->meshes[i]->n_triangles, (size_t)(2 * sides[i] * sides[i]));
            assert_same_tree(s->meshes[i]);
        }
        prism_scene_free(s);
        free(t.s);
    }
}

/* A parse that fails after handing meshes over frees them and their trees
 * (ASan sees any leak or use after free), and the error is the parser's. */
static void parse_error_with_trees_in_flight(void **state)
{
    (void)state;
    const int sides[] = {60, 60, 60, 30};
    text t = scene_text(sides, 4);
    put(&t, "sphere { material={ diffuse=(1,1,1); }; radius=oops; }\n");
    prism_scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(prism_scene_load_ray_text(t.s, t.n, "bad.ray", "", &s, &err), PRISM_ERR_PARSE);
    assert_null(s);
    assert_true(err.line > 0);
    free(t.s);
    /* Parsed but never prepared: scene_free waits for the builder itself. */
    text u = scene_text(sides, 4);
    scene *raw = NULL;
    assert_int_equal(ray_parse_buffer(u.s, u.n, "raw.ray", "", &raw, &err), PRISM_OK);
    scene_free(raw);
    free(u.s);
}

/* The builder on its own: trees of meshes queued in any order, finish
 * twice, and finish without a builder. */
static void builder_alone(void **state)
{
    (void)state;
    const int sides[] = {12, 1, 30, 4};
    text t = scene_text(sides, 4);
    scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(ray_parse_buffer(t.s, t.n, "alone.ray", "", &s, &err), PRISM_OK);
    mesh_build_ahead_finish(&s->build_ahead);
    mesh_build_ahead_finish(&s->build_ahead);
    assert_null(s->build_ahead);
    /* Trees dropped and built again through a fresh builder, last mesh first. */
    for (size_t i = 0; i < s->n_meshes; i++) {
        mesh_bvh_free(s->meshes[i]->bvh);
        s->meshes[i]->bvh = NULL;
    }
    mesh_build_ahead *b = NULL;
    for (size_t i = s->n_meshes; i-- > 0;)
        mesh_build_ahead_add(&b, s->meshes[i]);
    mesh_build_ahead_finish(&b);
    assert_null(b);
    for (size_t i = 0; i < s->n_meshes; i++)
        if (sysconf(_SC_NPROCESSORS_ONLN) > 1)
            assert_same_tree(s->meshes[i]);
    assert_int_equal(scene_prepare(s, &err), PRISM_OK);
    for (size_t i = 0; i < s->n_meshes; i++)
        assert_same_tree(s->meshes[i]);
    scene_free(s);
    free(t.s);
}

/* The course's trimesh1 (8 meshes, 4591 triangles), as prism render loads it. */
static void course_trimesh1(void **state)
{
    (void)state;
    const char *path = PRISM_SHARED_DIR "/scenes/sbt/scenes/polymesh/trimesh1.ray";
    if (access(path, R_OK) != 0) {
        print_message("skipped: %s not found (../shared absent)\n", path);
        skip();
    }
    prism_scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(prism_scene_load(path, &s, &err), PRISM_OK);
    assert_int_equal(s->n_meshes, 8);
    for (size_t i = 0; i < s->n_meshes; i++)
        assert_same_tree(s->meshes[i]);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(trees_built_ahead_are_the_trees),
        cmocka_unit_test(parse_error_with_trees_in_flight),
        cmocka_unit_test(builder_alone),
        cmocka_unit_test(course_trimesh1),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

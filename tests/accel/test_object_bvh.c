/* test_object_bvh.c - the object level (accel/object_bvh.h): the flat walks
 * of small hierarchies against the tree walk they replace and against a
 * scalar slab test, the same bits from the SSE2 and AVX2 box tests, and the
 * leaves that share their object's lane. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "accel/object_bvh.h"
#include "math/float_err.h"

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;

static double uniform(void)
{
    rng_state ^= rng_state << 13, rng_state ^= rng_state >> 7, rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static double range(double a, double b) { return a + (b - a) * uniform(); }

/* The walks' slab test written out once more, one box at a time. */
static bool ref_slab(const aabb *b, const ray *r, double t_max, double *entry)
{
    double lo[3] = {b->lo.x, b->lo.y, b->lo.z}, hi[3] = {b->hi.x, b->hi.y, b->hi.z};
    double o[3] = {r->org.x, r->org.y, r->org.z}, d[3] = {r->dir.x, r->dir.y, r->dir.z};
    double t0 = 0, t1 = t_max;
    for (int a = 0; a < 3; a++) {
        double inv = 1.0 / d[a];
        bool neg = inv < 0;
        double near = ((neg ? hi[a] : lo[a]) - o[a]) * inv;
        double far = ((neg ? lo[a] : hi[a]) - o[a]) * inv;
        far *= 1 + 2 * gamma_n(3);
        t0 = near > t0 ? near : t0;
        t1 = far < t1 ? far : t1;
    }
    *entry = t0;
    return t0 <= t1;
}

/* Scenes of a few boxes: random, duplicated, flat (zero extent on an axis),
 * touching along a plane, nested. */
static size_t make_boxes(aabb *b, size_t n, int kind)
{
    for (size_t i = 0; i < n; i++) {
        vec3 c = v3(range(-4, 4), range(-4, 4), range(-4, 4));
        vec3 e = v3(range(0.05, 2), range(0.05, 2), range(0.05, 2));
        if (kind == 1 && i % 3 == 2)
            b[i] = b[i - 1]; /* the same box twice */
        else
            b[i] = (aabb){v3_sub(c, e), v3_add(c, e)};
        if (kind == 2 && i % 2)
            b[i].hi.y = b[i].lo.y; /* flat */
        if (kind == 3) { /* a row of boxes meeting on planes x = i */
            b[i].lo.x = (double)i - 8, b[i].hi.x = (double)i - 7;
            b[i].lo.y = b[i].lo.z = -1, b[i].hi.y = b[i].hi.z = 1;
        }
        if (kind == 4 && i > 0) /* each inside the one before */
            b[i] = (aabb){v3_add(b[i - 1].lo, v3(0.1, 0.1, 0.1)), v3_sub(b[i - 1].hi, v3(0.05, 0.1, 0.05))};
    }
    return n;
}

/* Rays from outside and inside, with zero and negative-zero direction
 * components, and origins on the boxes' planes. */
static ray make_ray(const aabb *b, size_t n, int i)
{
    vec3 o = v3(range(-8, 8), range(-8, 8), range(-8, 8));
    vec3 target = v3(range(-4, 4), range(-4, 4), range(-4, 4));
    if (i % 5 == 1) /* at a box's corner plane */
        o.x = b[(size_t)i % n].lo.x;
    vec3 d = v3_sub(target, o);
    if (i % 7 == 3)
        d.y = 0;
    if (i % 11 == 4)
        d.z = -0.0;
    if (i % 13 == 6) { /* along an axis, from one of the boxes' planes on another */
        const aabb *bb = &b[(size_t)i % n];
        int along = i % 3, on = (i / 3) % 3;
        on = on == along ? (on + 1) % 3 : on;
        double sd = i % 2 ? 1 : -1;
        d = v3(along == 0 ? sd : 0, along == 1 ? sd : 0, along == 2 ? sd : 0);
        double plane = i % 4 < 2 ? v3_get(bb->lo, on) : v3_get(bb->hi, on);
        o = v3(on == 0 ? plane : o.x, on == 1 ? plane : o.y, on == 2 ? plane : o.z);
    }
    return ray_make(o, d);
}

/* The tree walk's visits with a made-up hit per object (at or after its own
 * box's entry, or none): returns the sequence of objects it visits whose own
 * box the ray meets (visits of the others cannot hit). */
typedef struct {
    const aabb *b;
    const double *hit_t;
    const ray *r;
    double t0;
    uint32_t seq[64];
    size_t n_seq;
} tree_ctx;

static bool tree_visit(void *vctx, uint32_t id, const ray *r, double *t_max)
{
    tree_ctx *c = vctx;
    double e;
    (void)r;
    if (!ref_slab(&c->b[id], c->r, c->t0, &e))
        return false;
    c->seq[c->n_seq++] = id;
    if (c->hit_t[id] < *t_max) {
        *t_max = c->hit_t[id];
        return true;
    }
    return false;
}

/* candidates: the objects whose own box the segment meets, in the build's
 * leaf order, with their entries bit for bit; returns how many. */
static size_t check_candidates(const object_bvh *bvh, const aabb *b, size_t n, const ray *r, double t_max)
{
    uint32_t ids[OBJECT_BVH_FLAT_MAX];
    double entry[OBJECT_BVH_FLAT_MAX];
    size_t kc = object_bvh_flat_candidates(bvh, r, t_max, ids, entry);
    uint64_t shadow = object_bvh_shadow_mask(bvh, r, t_max);
    const double *col;
    size_t stride;
    const uint32_t *leaves;
    assert_int_equal(object_bvh_flat_boxes(bvh, &col, &stride, &leaves), n);
    size_t q = 0;
    for (size_t l = 0; l < n; l++) {
        double e;
        if (!ref_slab(&b[leaves[l]], r, t_max, &e))
            continue;
        assert_true(q < kc);
        assert_int_equal(ids[q], leaves[l]);
        assert_memory_equal(&e, &entry[q], sizeof e);
        assert_true(shadow >> l & 1); /* the shadows' mask: bit l for leaf l */
        shadow &= ~(1ull << l);
        q++;
    }
    assert_int_equal(q, kc);
    assert_true(shadow == 0); /* and no other bit */
    return kc;
}

static void check_scene(const aabb *b, size_t n, int rays, size_t *taken_total)
{
    object_bvh *bvh = object_bvh_build(b, n);
    assert_non_null(bvh);
    assert_true(object_bvh_is_flat(bvh));
    double hit_t[OBJECT_BVH_FLAT_MAX];
    for (int i = 0; i < rays; i++) {
        ray r = make_ray(b, n, i);
        double t_max = i % 4 == 0 ? range(0.5, 12) : INFINITY;
        for (size_t j = 0; j < n; j++) {
            double e;
            bool own = ref_slab(&b[j], &r, t_max, &e);
            hit_t[j] = own && uniform() < 0.6 ? e + range(0, 3) : INFINITY;
            if (own && i % 9 == 0)
                hit_t[j] = e; /* a hit exactly at the box's entry */
        }
        tree_ctx tc = {b, hit_t, &r, t_max, {0}, 0};
        object_bvh_intersect(bvh, &r, t_max, tree_visit, &tc);

        for (int sse2 = 0; sse2 < 2; sse2++) {
            object_bvh_force_sse2(sse2);
            uint32_t ids[OBJECT_BVH_FLAT_MAX];
            double entry[OBJECT_BVH_FLAT_MAX];
            bool first[OBJECT_BVH_FLAT_MAX];
            size_t k = object_bvh_flat_closest(bvh, &r, t_max, ids, entry, first);
            if (object_bvh_flat_single(bvh)) { /* its own scalar path: the lanes' bits */
                double e;
                assert_int_equal(k, ref_slab(&b[0], &r, t_max, &e));
                if (k)
                    assert_memory_equal(&e, &entry[0], sizeof e);
            }
            /* the caller's rule (closest_hit): a leaf is taken when its entry
             * is at or before the closest hit so far */
            uint32_t seq[OBJECT_BVH_FLAT_MAX];
            size_t n_seq = 0;
            double t = t_max;
            bool take = false;
            for (size_t p = 0; p < k; p++) {
                double e;
                assert_true(ref_slab(&b[ids[p]], &r, t_max, &e)); /* only objects whose own box is met */
                if (first[p])
                    take = entry[p] <= t;
                if (!take)
                    continue;
                seq[n_seq++] = ids[p];
                if (hit_t[ids[p]] < t)
                    t = hit_t[ids[p]];
            }
            assert_int_equal(n_seq, tc.n_seq);
            for (size_t p = 0; p < n_seq; p++)
                assert_int_equal(seq[p], tc.seq[p]);
            *taken_total += n_seq;

            check_candidates(bvh, b, n, &r, t_max);
        }
        object_bvh_force_sse2(false);
    }
    object_bvh_free(bvh);
}

static void flat_walks_match_the_tree(void **state)
{
    (void)state;
    aabb b[OBJECT_BVH_FLAT_MAX];
    size_t taken = 0;
    for (int kind = 0; kind < 5; kind++)
        for (size_t n = 1; n <= OBJECT_BVH_FLAT_MAX; n++) {
            make_boxes(b, n, kind);
            check_scene(b, n, 400, &taken);
        }
    assert_true(taken > 10000); /* the walks did take many leaves */
}

/* The candidates come in the order of the build's ids, which is also the
 * tree's leaf order; flat_single holds for one box and only then. */
static void single_and_order(void **state)
{
    (void)state;
    aabb one = {v3(-1, -1, -1), v3(1, 2, 3)};
    object_bvh *bvh = object_bvh_build(&one, 1);
    assert_true(object_bvh_flat_single(bvh));
    uint32_t ids[OBJECT_BVH_FLAT_MAX];
    double entry[OBJECT_BVH_FLAT_MAX];
    bool first[OBJECT_BVH_FLAT_MAX];
    ray r = ray_make(v3(0, 0, -10), v3(0, 0, 1));
    assert_int_equal(object_bvh_flat_closest(bvh, &r, INFINITY, ids, entry, first), 1);
    assert_true(first[0]);
    assert_true(fabs(entry[0] - 9) < 1e-12);
    ray away = ray_make(v3(0, 0, -10), v3(0, 0, -1));
    assert_int_equal(object_bvh_flat_closest(bvh, &away, INFINITY, ids, entry, first), 0);
    /* rays aimed at the box's corners and edges, where the far side's
     * widening decides: the one-object path gives the lanes' answer */
    int grazing = 0;
    for (int i = 0; i < 20000; i++) {
        vec3 o = v3(range(-9, 9), range(-9, 9), range(-9, 9));
        vec3 c = v3(i & 1 ? one.hi.x : one.lo.x, i & 2 ? one.hi.y : one.lo.y, i & 4 ? one.hi.z : one.lo.z);
        if (i & 8)
            c.z = range(one.lo.z, one.hi.z); /* an edge */
        ray q = ray_make(o, v3_sub(c, o));
        double e, t_max = i % 3 ? INFINITY : range(0.5, 1.5);
        bool want = ref_slab(&one, &q, t_max, &e);
        double plain0 = 0, plain1 = t_max; /* the same test without the widening */
        for (int a = 0; a < 3; a++) {
            double inv = 1.0 / v3_get(q.dir, a), lo = v3_get(one.lo, a), hi = v3_get(one.hi, a);
            double near = ((inv < 0 ? hi : lo) - v3_get(q.org, a)) * inv, far = ((inv < 0 ? lo : hi) - v3_get(q.org, a)) * inv;
            plain0 = near > plain0 ? near : plain0;
            plain1 = far < plain1 ? far : plain1;
        }
        grazing += want && !(plain0 <= plain1);
        assert_int_equal(object_bvh_flat_closest(bvh, &q, t_max, ids, entry, first), want);
        if (want)
            assert_memory_equal(&e, &entry[0], sizeof e);
        assert_int_equal(object_bvh_flat_candidates(bvh, &q, t_max, ids, entry), want);
        if (want)
            assert_memory_equal(&e, &entry[0], sizeof e);
    }
    assert_true(grazing > 0); /* the widening did decide some */

    object_bvh_free(bvh);

    aabb two[2] = {one, {v3(4, 4, 4), v3(5, 5, 5)}};
    bvh = object_bvh_build(two, 2);
    assert_false(object_bvh_flat_single(bvh));
    object_bvh_free(bvh);

    /* a row of 16 unit boxes along x, looked at from both ends: the near
     * box first either way, each object once */
    aabb row[OBJECT_BVH_FLAT_MAX];
    make_boxes(row, OBJECT_BVH_FLAT_MAX, 3);
    bvh = object_bvh_build(row, OBJECT_BVH_FLAT_MAX);
    for (int dir = -1; dir <= 1; dir += 2) {
        ray q = ray_make(v3(-20.0 * dir, 0.25, 0.5), v3(dir, 0, 0));
        size_t k = object_bvh_flat_closest(bvh, &q, INFINITY, ids, entry, first);
        assert_int_equal(k, OBJECT_BVH_FLAT_MAX);
        assert_int_equal(ids[0], dir > 0 ? 0 : OBJECT_BVH_FLAT_MAX - 1);
        uint32_t seen = 0;
        for (size_t p = 0; p < k; p++)
            seen |= 1u << ids[p];
        assert_int_equal(seen, 0xffffu);
    }
    object_bvh_free(bvh);

    /* one more object: not flat, and the shadows' list says so */
    aabb many[OBJECT_BVH_FLAT_MAX + 1];
    make_boxes(many, OBJECT_BVH_FLAT_MAX + 1, 3);
    bvh = object_bvh_build(many, OBJECT_BVH_FLAT_MAX + 1);
    assert_false(object_bvh_is_flat(bvh));
    ray q = ray_make(v3(-20, 0.25, 0.5), v3(1, 0, 0));
    assert_true(object_bvh_shadow_mask(bvh, &q, INFINITY) == UINT64_MAX);
    object_bvh_free(bvh);
}

/* Rays lying in a box's face plane with a zero direction component there
 * (0 * inf = NaN in that slab, which the test must ignore), for two, three
 * and eight boxes (the candidates' two-lane and general paths): the
 * candidates against ref_slab bit for bit. */
static void rays_in_face_planes(void **state)
{
    (void)state;
    const size_t sizes[3] = {2, 3, 8};
    size_t met = 0;
    for (int si = 0; si < 3; si++) {
        size_t n = sizes[si];
        aabb b[8];
        make_boxes(b, n, 0);
        object_bvh *bvh = object_bvh_build(b, n);
        for (int i = 0; i < 6000; i++) {
            const aabb *bb = &b[(size_t)i % n];
            int on = i % 3, along = (on + 1 + (i / 3) % 2) % 3;
            double plane = (i / 6) % 2 ? v3_get(bb->hi, on) : v3_get(bb->lo, on);
            vec3 o = v3(range(-3, 3), range(-3, 3), range(-3, 3));
            o = v3(on == 0 ? plane : o.x, on == 1 ? plane : o.y, on == 2 ? plane : o.z);
            double sd = (i / 12) % 2 ? 1 : -1, zero = (i / 24) % 2 ? -0.0 : 0.0;
            vec3 d = v3(range(-1, 1), range(-1, 1), range(-1, 1));
            d = v3(on == 0 ? zero : along == 0 ? sd : d.x, on == 1 ? zero : along == 1 ? sd : d.y,
                   on == 2 ? zero : along == 2 ? sd : d.z);
            ray r = ray_make(o, d);
            met += check_candidates(bvh, b, n, &r, INFINITY);
        }
        object_bvh_free(bvh);
    }
    assert_true(met > 2000); /* many such rays do meet a box */
}

/* object_bvh_flat_root_packet against ref_slab on the root's box (the
 * union of all boxes, bit for bit) for packets of 8 rays, every mask of
 * active rays, SSE2 and AVX2; a ray whose root box is missed has an empty
 * object_bvh_flat_closest list. Rays with NaN and infinite components too
 * (the sign of a NaN must not pick a plane). */
static void root_packet_matches_the_slab_test(void **state)
{
    (void)state;
    size_t met = 0, missed = 0;
    for (int scene = 0; scene < 40; scene++) {
        size_t n = 2 + (size_t)scene % 9;
        aabb b[16];
        make_boxes(b, n, scene % 5);
        object_bvh *bvh = object_bvh_build(b, n);
        aabb root = b[0];
        for (size_t j = 1; j < n; j++)
            root = aabb_union(root, b[j]);
        for (int p = 0; p < 300; p++) {
            double o[3][8], d[3][8];
            ray r[8];
            for (int i = 0; i < 8; i++) {
                r[i] = make_ray(b, n, p * 8 + i);
                if ((p + i) % 17 == 5)
                    r[i].dir.x = (p % 2 ? -1 : 1) * NAN;
                if ((p + i) % 19 == 7)
                    r[i].dir.y = (p % 2 ? -1 : 1) * INFINITY;
                if ((p + i) % 23 == 9)
                    r[i].org.z = root.hi.z; /* on the root's plane */
                if ((p + i) % 3 == 2) { /* through a corner of the root: the widening decides */
                    int c = (p + i) % 8;
                    vec3 k = v3(c & 1 ? root.hi.x : root.lo.x, c & 2 ? root.hi.y : root.lo.y,
                                c & 4 ? root.hi.z : root.lo.z);
                    r[i].dir = v3_sub(k, r[i].org);
                }
                o[0][i] = r[i].org.x, o[1][i] = r[i].org.y, o[2][i] = r[i].org.z;
                d[0][i] = r[i].dir.x, d[1][i] = r[i].dir.y, d[2][i] = r[i].dir.z;
            }
            double t_max = p % 4 == 3 ? range(0.1, 3) : INFINITY;
            unsigned active = p % 5 == 4 ? (unsigned)(uniform() * 256) : 0xffu;
            unsigned want = 0;
            for (int i = 0; i < 8; i++) {
                double e;
                want |= (unsigned)ref_slab(&root, &r[i], t_max, &e) << i;
            }
            want &= active;
            for (int sse2 = 0; sse2 < 2; sse2++) {
                object_bvh_force_sse2(sse2);
                assert_int_equal(object_bvh_flat_root_packet(bvh, o, d, active, t_max), want);
            }
            object_bvh_force_sse2(false);
            for (int i = 0; i < 8; i++) {
                uint32_t ids[OBJECT_BVH_FLAT_MAX];
                double entry[OBJECT_BVH_FLAT_MAX];
                bool first[OBJECT_BVH_FLAT_MAX];
                size_t k = object_bvh_flat_closest(bvh, &r[i], t_max, ids, entry, first);
                if (!(want >> i & 1) && active >> i & 1)
                    assert_int_equal(k, 0), missed++;
                else if (active >> i & 1)
                    met++;
            }
        }
        object_bvh_free(bvh);
    }
    assert_true(met > 10000 && missed > 10000); /* both answers are common */
}

/* object_bvh_flat_closest's short cut (at most one object's own box met)
 * against the whole walk: the same lists bit for bit (ids, entries, first
 * flags), SSE2 and AVX2, for random, duplicated, flat, touching and nested
 * boxes (leaves of two objects whose entry is the leaf's own lane), rays
 * aimed at boxes' corners and through one box only, zero, tiny, infinite and
 * NaN direction components, infinite origins. */
static void closest_short_cut_matches_the_walk(void **state)
{
    (void)state;
    size_t one = 0, one_in_pair = 0, none = 0;
    for (int scene = 0; scene < 60; scene++) {
        size_t n = 2 + (size_t)scene % (OBJECT_BVH_FLAT_MAX - 1);
        aabb b[OBJECT_BVH_FLAT_MAX];
        make_boxes(b, n, scene % 5);
        object_bvh *bvh = object_bvh_build(b, n);
        for (int i = 0; i < 3000; i++) {
            ray r = make_ray(b, n, i);
            const aabb *bb = &b[(size_t)i % n];
            if (i % 4 == 1) { /* at a corner of one box: the widening decides */
                vec3 k = v3(i & 8 ? bb->hi.x : bb->lo.x, i & 16 ? bb->hi.y : bb->lo.y, i & 32 ? bb->hi.z : bb->lo.z);
                r.dir = v3_sub(k, r.org);
            } else if (i % 4 == 2) { /* into one box's middle from close by */
                vec3 c = v3_scale(v3_add(bb->lo, bb->hi), 0.5);
                r.org = v3_add(c, v3(range(-0.3, 0.3), range(-0.3, 0.3), range(-0.3, 0.3)));
                r.dir = v3(range(-1, 1), range(-1, 1), range(-1, 1));
            }
            if (i % 29 == 3)
                r.dir.x = 1e-310; /* 1/d infinite */
            if (i % 31 == 5)
                r.dir.y = (i % 2 ? -1 : 1) * INFINITY;
            if (i % 37 == 7)
                r.dir.z = NAN;
            if (i % 41 == 9)
                r.org.x = i % 2 ? INFINITY : -INFINITY;
            double t_max = i % 5 == 4 ? range(0.1, 6) : INFINITY;
            for (int sse2 = 0; sse2 < 2; sse2++) {
                object_bvh_force_sse2(sse2);
                uint32_t ids[OBJECT_BVH_FLAT_MAX], wids[OBJECT_BVH_FLAT_MAX];
                double entry[OBJECT_BVH_FLAT_MAX], wentry[OBJECT_BVH_FLAT_MAX];
                bool first[OBJECT_BVH_FLAT_MAX], wfirst[OBJECT_BVH_FLAT_MAX];
                size_t k = object_bvh_flat_closest(bvh, &r, t_max, ids, entry, first);
                size_t kw = object_bvh_flat_closest_walk(bvh, &r, t_max, wids, wentry, wfirst);
                assert_int_equal(k, kw);
                for (size_t p = 0; p < k; p++) {
                    assert_int_equal(ids[p], wids[p]);
                    assert_memory_equal(&entry[p], &wentry[p], sizeof entry[p]);
                    assert_int_equal(first[p], wfirst[p]);
                }
                if (sse2)
                    continue;
                none += k == 0;
                one += k == 1;
                if (k == 1) { /* is it in a leaf of two (its entry then the leaf's)? */
                    double e;
                    ref_slab(&b[ids[0]], &r, t_max, &e);
                    one_in_pair += memcmp(&e, &entry[0], sizeof e) != 0;
                }
            }
            object_bvh_force_sse2(false);
        }
        object_bvh_free(bvh);
    }
    assert_true(none > 10000 && one > 10000 && one_in_pair > 500);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(flat_walks_match_the_tree),
        cmocka_unit_test(single_and_order),
        cmocka_unit_test(rays_in_face_planes),
        cmocka_unit_test(root_packet_matches_the_slab_test),
        cmocka_unit_test(closest_short_cut_matches_the_walk),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

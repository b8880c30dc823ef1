/* geom_test_util.h - helpers shared by the geometry tests: a seeded RNG,
 * tolerance checks, and the spawned-ray (self-intersection) property harness.
 * Header-only and static: each test executable includes it once. The shapes
 * themselves are in src/geometry; the offsetting in src/math/float_err.c. */
#ifndef PRISM_GEOM_TEST_UTIL_H
#define PRISM_GEOM_TEST_UTIL_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "geometry/shape.h"
#include "math/float_err.h"

/* splitmix64: tiny, seedable, good enough to spread test rays. */
typedef struct {
    uint64_t s;
} test_rng;

static inline uint64_t rng_next(test_rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
/* Uniform in [0,1), 53 bits. */
static inline double rng_uniform(test_rng *r) { return (double)(rng_next(r) >> 11) * 0x1.0p-53; }
static inline double rng_range(test_rng *r, double lo, double hi) { return lo + (hi - lo) * rng_uniform(r); }
/* 10^uniform(lo_exp, hi_exp): spreads scales over many orders of magnitude. */
static inline double rng_log(test_rng *r, double lo_exp, double hi_exp) { return pow(10.0, rng_range(r, lo_exp, hi_exp)); }
static inline vec3 rng_unit_vector(test_rng *r)
{
    for (;;) {
        vec3 v = v3(rng_range(r, -1, 1), rng_range(r, -1, 1), rng_range(r, -1, 1));
        double l2 = v3_length2(v);
        if (l2 > 1e-6 && l2 <= 1)
            return v3_scale(v, 1 / sqrt(l2));
    }
}
static inline vec3 rng_in_box(test_rng *r, aabb b)
{
    return v3(rng_range(r, b.lo.x, b.hi.x), rng_range(r, b.lo.y, b.hi.y), rng_range(r, b.lo.z, b.hi.z));
}

/* |a - b| <= rel * max(|a|,|b|) + abs_tol */
static inline bool near_rel(double a, double b, double rel, double abs_tol)
{
    return fabs(a - b) <= rel * fmax(fabs(a), fabs(b)) + abs_tol;
}
static inline bool v3_near(vec3 a, vec3 b, double tol)
{
    return fabs(a.x - b.x) <= tol && fabs(a.y - b.y) <= tol && fabs(a.z - b.z) <= tol;
}

/* A shape under test, with whatever parameters it takes in ctx. */
typedef bool (*test_shape_fn)(const void *ctx, const ray *r, double t_max, shape_hit *hit);

typedef struct {
    int rays;            /* rays cast */
    int hits;            /* primary hits */
    int front_hits;      /* hits from outside (dot(d, n) < 0) */
    int reflect_rehits;  /* reflected ray from an outside hit found the shape again (must be 0) */
    int through_fail;    /* closed: continuing ray missed or re-hit the entry side; open: re-hit at all */
    int inward_fail;     /* closed: random inward ray missed the far side */
} spawn_stats;

/* Casts n seeded rays from origins between just outside the bounding sphere
 * and 1e4 bounding radii away, with |dir| from 1e-6 to 1e6, at random points
 * of the bounds. At each hit from outside it spawns, with offset_ray_origin:
 *  - the mirror reflection, which for a convex (or planar) shape can never
 *    meet it again;
 *  - the continuing ray d, pushed to the far side: a closed shape must then be
 *    hit again, from inside (dot(n, d) > 0); a planar one never again
 *    (SPAWN_OPEN checks reflections only);
 *  - closed only: a random direction into the shape, which must find a hit
 *    from inside as well. */
typedef enum {
    SPAWN_CLOSED, /* closed convex solid: all three properties */
    SPAWN_PLANAR, /* flat: hits from both sides; nothing spawned may hit again */
    SPAWN_OPEN    /* open convex surface (uncapped tube): reflections from outside only */
} spawn_mode;

static inline void spawn_test(test_shape_fn f, const void *ctx, aabb bounds, spawn_mode mode, uint64_t seed, int n,
                              spawn_stats *st)
{
    bool closed = mode == SPAWN_CLOSED;
    test_rng rng = {seed};
    vec3 centre = v3_scale(v3_add(bounds.lo, bounds.hi), 0.5);
    double radius = 0.5 * v3_length(v3_sub(bounds.hi, bounds.lo));
    for (int i = 0; i < n; i++) {
        st->rays++;
        double dist = radius * (1 + rng_log(&rng, -3, 4));
        vec3 org = v3_madd(centre, rng_unit_vector(&rng), dist);
        vec3 target = rng_in_box(&rng, bounds);
        vec3 dir = v3_scale(v3_sub(target, org), rng_log(&rng, -6, 6));
        ray r = ray_make(org, dir);
        shape_hit h;
        if (!f(ctx, &r, INFINITY, &h))
            continue;
        st->hits++;
        double dn = v3_dot(dir, h.n);
        if (mode != SPAWN_PLANAR && !(dn < 0))
            continue; /* grazing or from inside: the properties below assume outside */
        if (dn == 0)
            continue;
        st->front_hits++;
        vec3 refl = v3_madd(dir, h.n, -2 * dn);
        ray rr = ray_make(offset_ray_origin(h.p, h.p_err, h.n, refl), refl);
        shape_hit h2;
        if (f(ctx, &rr, INFINITY, &h2))
            st->reflect_rehits++;
        if (mode == SPAWN_OPEN)
            continue;
        ray rc = ray_make(offset_ray_origin(h.p, h.p_err, h.n, dir), dir);
        bool again = f(ctx, &rc, INFINITY, &h2);
        if (closed ? !(again && v3_dot(h2.n, dir) > 0) : again)
            st->through_fail++;
        if (closed) {
            vec3 w = rng_unit_vector(&rng);
            if (v3_dot(w, h.n) > 0)
                w = v3_neg(w);
            if (v3_dot(w, h.n) == 0)
                continue;
            w = v3_scale(w, rng_log(&rng, -6, 6));
            ray ri = ray_make(offset_ray_origin(h.p, h.p_err, h.n, w), w);
            if (!(f(ctx, &ri, INFINITY, &h2) && v3_dot(h2.n, w) > 0))
                st->inward_fail++;
        }
    }
}

static inline void spawn_report(const char *name, const spawn_stats *st)
{
    printf("# %s: %d rays, %d hits, %d from outside; reflect re-hits %d, through fails %d, inward fails %d\n", name,
           st->rays, st->hits, st->front_hits, st->reflect_rehits, st->through_fail, st->inward_fail);
}

#endif

/* box.c - the slab test for axis-aligned boxes and the unit cube [-0.5,0.5]^3.
 * Bounds of the other shapes live with them; BVH traversal in src/accel.
 * Source: the lecture (Ray Tracing II, "Ray-Box Intersection", Kay & Kajiya
 * slabs) with pbrt-v4's exit widening (Bounds3::IntersectP, section 6.8). */
#include <stdbool.h>

#include "shape.h"

#include "../math/float_err.h"

/* Ray parameter at which the ray crosses the plane x_axis = plane, given the
 * component's origin o and inverse direction inv. inv may be +-inf for a
 * subnormal direction: an origin exactly on the plane then gives 0*inf, which
 * we answer deliberately with 0 (the ray is on the plane now). */
static inline double slab_t(double plane, double o, double inv)
{
    double delta = plane - o;
    return delta == 0 ? 0.0 : delta * inv;
}

/* A ray with any non-finite component cannot meaningfully hit: NaN would make
 * every comparison false (a silent hit with NaN t), and an infinite origin or
 * direction would give inf-inf. */
static inline bool ray_is_finite(const ray *r)
{
    /* x - x is 0 for finite x and NaN for inf or NaN: the sum is 0 exactly
     * when all six are finite (v3_is_finite's answer without six branches). */
    const vec3 o = r->org, d = r->dir;
    return (o.x - o.x) + (o.y - o.y) + (o.z - o.z) + (d.x - d.x) + (d.y - d.y) + (d.z - d.z) == 0;
}

/* One axis of aabb_intersect: false when the ray misses the slab or the
 * interval so far. Written out per axis (no loop over v3_get) so the running
 * values stay in registers; the same operations in the same order. */
static inline __attribute__((always_inline)) bool aabb_slab(double o, double d, double lo, double hi, double *lo_t,
                                                           double *hi_t)
{
    /* An empty (or NaN) slab contains nothing; without this check the swap
     * below would turn lo > hi into an interval covering the whole ray. */
    if (!(lo <= hi))
        return false;
    /* Parallel to the slab (d is 0 or -0): 1/d = +-inf would give 0*inf =
     * NaN for an origin on a plane. Decide directly: inside iff the origin
     * lies in the closed slab, for every t (the interval stays as it was). */
    if (d == 0)
        return !(o < lo || o > hi);
    double inv = 1.0 / d;
    double tn = slab_t(lo, o, inv), tf = slab_t(hi, o, inv);
    if (tn > tf) {
        double tmp = tn;
        tn = tf;
        tf = tmp;
    }
    /* Each t carries 3 roundings (subtract, reciprocal, multiply); widening
     * the exit by 2*gamma(3) keeps a grazing true hit from being lost. */
    tf *= 1 + 2 * gamma_n(3);
    if (tn > *lo_t)
        *lo_t = tn;
    if (tf < *hi_t)
        *hi_t = tf;
    /* Boxes behind the origin end up here: their exit is below t_min. */
    return !(*lo_t > *hi_t);
}

bool aabb_intersect(const aabb *box, const ray *r, double t_min, double t_max, double *t0, double *t1)
{
    if (!ray_is_finite(r) || !(t_min <= t_max))
        return false;
    double lo_t = t_min, hi_t = t_max;
    if (!aabb_slab(r->org.x, r->dir.x, box->lo.x, box->hi.x, &lo_t, &hi_t) ||
        !aabb_slab(r->org.y, r->dir.y, box->lo.y, box->hi.y, &lo_t, &hi_t) ||
        !aabb_slab(r->org.z, r->dir.z, box->lo.z, box->hi.z, &lo_t, &hi_t))
        return false;
    *t0 = lo_t;
    *t1 = hi_t;
    return true;
}

aabb box_bounds(void)
{
    aabb b = {v3(-0.5, -0.5, -0.5), v3(0.5, 0.5, 0.5)};
    return b;
}

static inline double clamp01(double x) { return x < 0 ? 0 : x > 1 ? 1 : x; }
static inline double clamp_half(double x) { return x < -0.5 ? -0.5 : x > 0.5 ? 0.5 : x; }

/* One axis of box_intersect's slab loop: false when the ray is parallel to
 * the slab and outside it. Written out per axis (no loop over v3_get) so the
 * running values stay in registers; the same operations in the same order. */
static inline __attribute__((always_inline)) bool box_slab(double o, double d, int axis, double *t_near,
                                                          int *face_near, double *t_far, int *face_far)
{
    if (d == 0)
        return !(o < -0.5 || o > 0.5);
    double inv = 1.0 / d;
    double ta = slab_t(-0.5, o, inv), tb = slab_t(0.5, o, inv);
    int fa = 2 * axis, fb = 2 * axis + 1;
    if (ta > tb) {
        double tmp = ta;
        ta = tb;
        tb = tmp;
        fa = 2 * axis + 1;
        fb = 2 * axis;
    }
    if (ta > *t_near) {
        *t_near = ta;
        *face_near = fa;
    }
    if (tb < *t_far) {
        *t_far = tb;
        *face_far = fb;
    }
    return true;
}

/* The rest of a hit on face (shape.h's numbering) at t, given its point p
 * (on the face: the face's coordinate exact, the others clamped into it)
 * and p's error bound: the normal, uv and part. */
static inline __attribute__((always_inline)) void box_face_hit_inline(int face, double t, vec3 p, vec3 p_err,
                                                                      shape_hit *hit)
{
    int axis = face / 2;
    double c[3] = {p.x, p.y, p.z};
    double nv[3] = {0, 0, 0};
    nv[axis] = (face & 1) ? 1.0 : -1.0;
    /* The two other axes in increasing order (a, b): v = 0.5 + b, and u runs
     * along +a or -a, whichever makes u x v the outward normal (e_a x e_b is
     * +x, -y, +z for the x, y, z faces). */
    int a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
    bool u_along_a = ((face & 1) != 0) == (axis != 1);
    double u = u_along_a ? 0.5 + c[a] : 0.5 - c[a], v = 0.5 + c[b];
    hit->t = t;
    hit->p = p;
    hit->p_err = p_err;
    hit->n = v3(nv[0], nv[1], nv[2]);
    hit->u = clamp01(u);
    hit->v = clamp01(v);
    hit->part = face;
}

/* box_intersect's hit on face at t: the point on the face, its error
 * bound, then box_face_hit_inline. */
static inline __attribute__((always_inline)) void box_hit_at(const ray *r, double t, int face, shape_hit *hit)
{
    vec3 p = ray_at(r, t);
    /* t has 3 roundings; its uncertainty moves p along the ray. */
    vec3 err = v3_add(err_ray_point(r->org, r->dir, t), v3_scale(v3_abs(v3_scale(r->dir, t)), gamma_n(4)));
    /* The hit lies on the face plane exactly: set that coordinate so the
     * error along the normal is 0. The others are clamped into the face
     * (at an edge rounding may leave them an ulp outside); clamping into an
     * interval that holds the true value never increases the error. */
    int axis = face / 2;
    double c[3] = {clamp_half(p.x), clamp_half(p.y), clamp_half(p.z)};
    double e[3] = {err.x, err.y, err.z};
    c[axis] = (face & 1) ? 0.5 : -0.5;
    e[axis] = 0;
    box_face_hit_inline(face, t, v3(c[0], c[1], c[2]), v3(e[0], e[1], e[2]), hit);
}

/* The unit cube. Faces are numbered as in shape.h: 2*axis for the -face,
 * 2*axis+1 for the +face (-x,+x,-y,+y,-z,+z). Surface parameters per face:
 * seen from outside, (u, v, n) is right-handed on every face, so a texture
 * reads unmirrored on all six; v runs along the later of the two other axes:
 *   +x: (0.5+y, 0.5+z)   -x: (0.5-y, 0.5+z)
 *   +y: (0.5-x, 0.5+z)   -y: (0.5+x, 0.5+z)
 *   +z: (0.5+x, 0.5+y)   -z: (0.5-x, 0.5+y)
 * (The course renderer's convention differs on the y faces; the course
 * model applies it, render/course_model.c.) */
/* The cube's first crossing in (0, t_max): its face (-1: none) and *t_out. */
static inline __attribute__((always_inline)) int box_first_face(const ray *r, double t_max, double *t_out)
{
    if (!ray_is_finite(r) || !(t_max > 0))
        return -1;
    double t_near = -INFINITY, t_far = INFINITY;
    int face_near = -1, face_far = -1;
    if (!box_slab(r->org.x, r->dir.x, 0, &t_near, &face_near, &t_far, &face_far) ||
        !box_slab(r->org.y, r->dir.y, 1, &t_near, &face_near, &t_far, &face_far) ||
        !box_slab(r->org.z, r->dir.z, 2, &t_near, &face_near, &t_far, &face_far))
        return -1;
    /* The exit widened like aabb_intersect, so rounding at an edge never opens
     * a crack between two faces; the reported t is the unwidened one. (The
     * least exit widened is the least of the widened exits: rounding x * c
     * is monotonic in x for c > 0.) */
    double t_far_wide = t_far * (1 + 2 * gamma_n(3));
    /* face_near < 0: the ray is parallel to all three slabs (zero direction). */
    if (face_near < 0 || t_near > t_far_wide)
        return -1;
    if (t_near > 0 && t_near < t_max) {
        *t_out = t_near;
        return face_near;
    }
    if (t_far > 0 && t_far < t_max && t_near <= 0) {
        /* Origin inside (or on) the cube: the exit is the hit. */
        *t_out = t_far;
        return face_far;
    }
    return -1;
}

bool box_intersect(const ray *r, double t_max, shape_hit *hit)
{
    double t;
    int face = box_first_face(r, t_max, &t);
    if (face < 0)
        return false;
    /* The tail once per face: with the face a constant the other axes'
     * indices fold and the face axis' clamp and error are never computed. */
    switch (face) {
    case 0: box_hit_at(r, t, 0, hit); break;
    case 1: box_hit_at(r, t, 1, hit); break;
    case 2: box_hit_at(r, t, 2, hit); break;
    case 3: box_hit_at(r, t, 3, hit); break;
    case 4: box_hit_at(r, t, 4, hit); break;
    default: box_hit_at(r, t, 5, hit); break;
    }
    return true;
}

void box_face_hit(int face, double t, vec3 p, vec3 p_err, shape_hit *hit)
{
    switch (face) { /* (constant faces, as in box_intersect) */
    case 0: box_face_hit_inline(0, t, p, p_err, hit); break;
    case 1: box_face_hit_inline(1, t, p, p_err, hit); break;
    case 2: box_face_hit_inline(2, t, p, p_err, hit); break;
    case 3: box_face_hit_inline(3, t, p, p_err, hit); break;
    case 4: box_face_hit_inline(4, t, p, p_err, hit); break;
    default: box_face_hit_inline(5, t, p, p_err, hit); break;
    }
}

/* box_intersect's t and normal (and face) alone, the same bits: for shadow
 * rays, which ask only where the ray first crosses the cube and from which
 * side, not the point, its error bound or the surface parameters. */
bool box_intersect_side(const ray *r, double t_max, shape_hit *hit)
{
    double t;
    int face = box_first_face(r, t_max, &t);
    if (face < 0)
        return false;
    hit->t = t;
    double nv[3] = {0, 0, 0};
    nv[face / 2] = (face & 1) ? 1.0 : -1.0;
    hit->n = v3(nv[0], nv[1], nv[2]);
    hit->part = face;
    return true;
}

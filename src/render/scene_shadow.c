/* scene_shadow.c - shadow (any-hit) queries over the two-level hierarchy:
 * the light a segment lets through, blocked by opaque objects and tinted by
 * transmissive ones (kt per surface crossing or kt^distance inside). */
#include "scene_trace.h"

#include <float.h>
#include <math.h>

#include "../accel/mesh_bvh.h"
#include "../math/float_err.h"
#include "../scene/scene_accel.h"
#include "object_space.h"
#include "scene_trace_private.h"

/* ---- shadows ------------------------------------------------------------- */

typedef struct {
    const scene *s;
    double t_max;
    double dir_len;     /* |dir|: turns t into distance for kt^distance */
    rgb trans;          /* product of factors found so far */
    rgb log_trans;      /* mesh kt^distance terms, summed in log space */
    const material *mesh_mat; /* material of the mesh being filtered */
    const material *log_mat;  /* the material log_kt is of (NULL: none yet) */
    rgb log_kt;               /* len_log(kt, 1) per channel: len_log(kt, len) is len times it */
    int start_object;
    bool start_inside;
    bool blocked;
    trace_stats *stats;
} shadow_ctx;

/* len ln kt, kt floored at 1e-300 (NaN too, as fmax did); once per distinct channel. */
static double len_log(double kt, double len) { return len * log(kt > 1e-300 ? kt : 1e-300); }
static rgb rgb_len_log(rgb kt, double len) { return rgb_map_distinct(kt, len_log, len); }

/* rgb_len_log(m's kt, len) with the logarithms taken once a shadow ray and
 * material (1 * x = x, and the product commutes: the same bits). */
static inline rgb ctx_len_log(shadow_ctx *c, const material *m, double len)
{
    if (c->log_mat != m) {
        c->log_mat = m;
        c->log_kt = rgb_len_log(m->color[MAT_KT], 1);
    }
    return rgb_scale(c->log_kt, len);
}

/* k^n for the crossing counts of surface transmission: 1 and 2 by multiplying
 * (what pow gives for them, without the call). */
static inline rgb rgb_pow_crossings(rgb k, int n)
{
    if (n == 1)
        return k;
    if (n == 2)
        return rgb_mul(k, k);
    return rgb_pow(k, n);
}

/* intersect_object for shadow rays, which read only the hit's t and normal:
 * a box without its point, error bound and uv (box_intersect_side). */
static inline double shadow_intersect(const scene *s, const object *o, const ray *wr, double t_max, object_hit *oh)
{
    if (o->kind == OBJ_BOX) {
        ray r = object_ray(o, wr);
        return box_intersect_side(&r, t_max, &oh->sh) ? oh->sh.t : INFINITY;
    }
    return intersect_object(s, o, wr, t_max, oh, false);
}

/* Whether the object at hit point hit/normal is entered by the ray direction. */
static bool entering(const ray *r, vec3 n_obj) { return v3_dot(r->dir, n_obj) < 0; }

/* Where the shadow segment ends for chord purposes: the light, or for a
 * light at infinity a point past the object's bounds (a ray parameter
 * of infinity would turn the backward ray's origin into inf/NaN and the
 * chord into kt^inf = 0: directional lights through glass gave black). */
static double segment_end_obj(const shadow_ctx *c, const object *o, const ray *r_obj)
{
    if (isfinite(c->t_max))
        return c->t_max;
    aabb b;
    switch (o->kind) {
    case OBJ_SPHERE: b = sphere_bounds(); break;
    case OBJ_BOX: b = box_bounds(); break;
    case OBJ_CYLINDER: b = cylinder_bounds(); break;
    case OBJ_CONE: b = cone_bounds(o->r_bottom, o->r_top, o->height); break;
    case OBJ_TORUS: b = unit_torus_bounds(); break;
    case OBJ_QUADRIC: b = quadric_bounds(o->quadric); break;
    default: b = square_bounds(); break;
    }
    double t0, t1;
    if (!aabb_intersect(&b, r_obj, 0, INFINITY, &t0, &t1))
        return 1;
    return 2 * t1 + 1;
}

/* segment_end for the world ray wr (its object-space ray made here). */
static double segment_end(const shadow_ctx *c, const object *o, const ray *wr)
{
    if (isfinite(c->t_max))
        return c->t_max;
    ray r_obj = xf_ray_to_object(&o->xf, wr);
    return segment_end_obj(c, o, &r_obj);
}

/* The torus is not convex: a shadow segment may cross it four times. Its
 * crossings over (0, t_end) are walked one by one in object space (t is
 * the world ray's), the inside length summed between entries and exits;
 * first is the first crossing, which says whether the ray starts inside. */
static void walk_torus(const object *o, const ray *wr, double t_end, const shape_hit *first, int *crossings,
                       double *inside_t)
{
    ray q = xf_ray_to_object(&o->xf, wr);
    double t0 = 0;
    bool inside = !entering(&q, first->n);
    *crossings = 0, *inside_t = 0;
    shape_hit h;
    for (int i = 0; i < 8 && unit_torus_intersect(&q, t_end - t0, &h); i++) {
        if (inside)
            *inside_t += h.t;
        inside = entering(&q, h.n);
        (*crossings)++;
        vec3 org = offset_ray_origin(h.p, h.p_err, h.n, q.dir);
        t0 += v3_length(v3_sub(org, q.org)) / v3_length(q.dir);
        q.org = org;
    }
    if (inside)
        *inside_t += fmax(0, t_end - t0);
}

/* Whether tint_shape's backward ray (from the segment's end t_end back
 * along the ray) surely meets the unit sphere the ray entered at first
 * (object-space direction d): the ray leaves it again after the chord, and
 * that exit lies inside (first->t, t_end) by margins of 1e-6 t_end, far
 * beyond the backward solve's rounding, so its near root is inside
 * (0, t_end - first->t). Anything closer: the backward ray decides. */
static inline bool sphere_surely_left(const shape_hit *first, vec3 d, double t_end)
{
    double chord = sphere_chord(first->p, d), margin = 1e-6 * t_end;
    return chord > margin && t_end - first->t - chord > margin;
}

/* Tint by a transmissive analytic shape. Convex closed shapes give the chord
 * inside the solid from two first-hit tests: one from each end of the
 * segment; the torus walks its crossings (walk_torus). */
static inline __attribute__((always_inline)) void tint_shape(shadow_ctx *c, const object *o, const material *m, const ray *wr, const shape_hit *first)
{
    rgb kt = m->color[MAT_KT];
    if (o->kind == OBJ_TORUS) {
        int crossings;
        double inside_t;
        walk_torus(o, wr, segment_end(c, o, wr), first, &crossings, &inside_t);
        c->trans = rgb_mul(c->trans, m->transmission == TRANSMIT_SURFACE ? rgb_pow_crossings(kt, crossings)
                                                                         : rgb_pow(kt, inside_t * c->dir_len));
        return;
    }
    bool flat = o->kind == OBJ_SQUARE || o->kind == OBJ_PLANE;
    if (m->transmission == TRANSMIT_SURFACE) {
        /* kt a crossing: twice where the ray enters the solid and leaves it
         * again before the segment's end (the backward ray from there meets it) */
        vec3 d_obj = affine_vector(&o->xf.inv, wr->dir);
        if (!flat && v3_dot(d_obj, first->n) < 0) { /* (entering) */
            double t_end = segment_end(c, o, wr);
            if (o->kind == OBJ_SPHERE && sphere_surely_left(first, d_obj, t_end)) {
                c->trans = rgb_mul(c->trans, rgb_pow_crossings(kt, 2));
                return;
            }
            ray back = ray_make(ray_at(wr, t_end), v3_neg(wr->dir));
            object_hit oh;
            if (shadow_intersect(c->s, o, &back, t_end - first->t, &oh) < INFINITY) {
                c->trans = rgb_mul(c->trans, rgb_pow_crossings(kt, 2));
                return;
            }
        }
        c->trans = rgb_mul(c->trans, kt); /* (rgb_pow_crossings(kt, 1)) */
        return;
    }
    /* kt^distance: a zero-thickness surface has no inside to absorb in. */
    if (flat)
        return;
    double chord;
    /* (the object-space direction alone decides entering: the ray's own
     * transform, its origin and the segment's end only for an entering ray) */
    if (entering(&(ray){v3(0, 0, 0), affine_vector(&o->xf.inv, wr->dir)}, first->n)) {
        double t_end = c->t_max;
        if (!isfinite(t_end)) {
            ray r_obj = xf_ray_to_object(&o->xf, wr);
            t_end = segment_end_obj(c, o, &r_obj);
        }
        ray back = ray_make(ray_at(wr, t_end), v3_neg(wr->dir));
        object_hit oh;
        double tb = shadow_intersect(c->s, o, &back, t_end, &oh);
        /* The light end is outside iff the backward ray enters the solid. */
        double t_exit = (tb < INFINITY && entering(&(ray){v3(0, 0, 0), affine_vector(&o->xf.inv, back.dir)}, oh.sh.n))
                            ? t_end - tb
                            : t_end;
        chord = fmax(0, t_exit - first->t);
    } else {
        chord = first->t; /* the ray starts inside */
    }
    c->trans = rgb_mul(c->trans, rgb_pow(kt, chord * c->dir_len));
}

/* Mesh filter for kt at each surface crossing. */
static bool filter_mesh_surface(void *vctx, const mesh_hit *h)
{
    shadow_ctx *c = vctx;
    (void)h;
    c->trans = rgb_mul(c->trans, c->mesh_mat->color[MAT_KT]);
    return rgb_max(c->trans) <= 0;
}

typedef struct {
    shadow_ctx *c;
    const mesh *m;
    const object *o;
    ray r_obj;
} mesh_filter_ctx;

/* Mesh filter for kt^distance: each triangle hit is a crossing. An entry at
 * t contributes (T - t) ln kt and an exit -(T - t) ln kt, so hits in any
 * order sum to the absorbed length; a ray that starts inside adds T ln kt
 * (visit_shadow). T is t_max, or 0 for a light at infinity. */
static bool filter_mesh_distance(void *vctx, const mesh_hit *h)
{
    mesh_filter_ctx *f = vctx;
    shadow_ctx *c = f->c;
    const uint32_t *ix = f->m->indices + 3 * (size_t)h->prim;
    const float *q0 = f->m->positions + 3 * (size_t)ix[0], *q1 = f->m->positions + 3 * (size_t)ix[1],
                *q2 = f->m->positions + 3 * (size_t)ix[2];
    vec3 e1 = v3(q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]);
    vec3 e2 = v3(q2[0] - q0[0], q2[1] - q0[1], q2[2] - q0[2]);
    vec3 n = v3_cross(e1, e2);
    double sign = entering(&f->r_obj, n) ? 1 : -1;
    /* Any reference point gives the same sum over an entry and its exit;
     * the light's distance keeps an unmatched entry (light inside) right,
     * 0 keeps the sum finite for a light at infinity. */
    double t_ref = isfinite(c->t_max) ? c->t_max : 0;
    double len = (t_ref - h->t) * c->dir_len * sign;
    c->log_trans = rgb_add(c->log_trans, ctx_len_log(c, c->mesh_mat, len));
    return false;
}

/* Whether square_intersect surely misses: its plane crossing's t from the
 * object-space z alone (xf_ray_to_object's z row, the same operations), not
 * in (0, t_max), or no crossing. Where this says no, the whole test decides. */
static inline bool square_misses(const object *o, const ray *wr, double t_max)
{
    const double *m = o->xf.inv.m[2];
    double oz = m[0] * wr->org.x + m[1] * wr->org.y + m[2] * wr->org.z + m[3];
    double dz = m[0] * wr->dir.x + m[1] * wr->dir.y + m[2] * wr->dir.z;
    if (dz == 0)
        return true;
    double t = -oz / dz;
    return !(t > 0 && t < t_max);
}

bool shadow_square_misses(const object *o, const ray *wr, double t_max) { return square_misses(o, wr, t_max); }

static bool visit_shadow(void *vctx, uint32_t id, const ray *r, double t_max)
{
    shadow_ctx *c = vctx;
    const object *o = &c->s->objects[id];
    const material *m = &c->s->materials[o->material];
    if (o->light_surface)
        return false; /* a light's own surface casts no shadow */
    if (c->stats)
        c->stats->object_tests++;
    bool transmissive = material_is_transmissive(m);
    if (o->kind == OBJ_MESH) {
        const mesh *me = c->s->meshes[o->mesh];
        ray ro = xf_ray_to_object(&o->xf, r);
        float org[3], dir[3];
        to_float3(ro.org, org);
        to_float3(ro.dir, dir);
        float tfar = t_max < FLT_MAX ? (float)t_max : INFINITY;
        if (!transmissive)
            return c->blocked = mesh_bvh_occluded(me->bvh, org, dir, FLT_MIN, tfar, NULL, NULL);
        c->mesh_mat = m;
        if (m->transmission == TRANSMIT_SURFACE) {
            mesh_bvh_occluded(me->bvh, org, dir, FLT_MIN, tfar, filter_mesh_surface, c);
        } else {
            mesh_filter_ctx f = {c, me, o, ro};
            mesh_bvh_occluded(me->bvh, org, dir, FLT_MIN, tfar, filter_mesh_distance, &f);
            if ((int)id == c->start_object && c->start_inside) {
                double len = (isfinite(c->t_max) ? c->t_max : 0) * c->dir_len;
                c->log_trans = rgb_add(c->log_trans, ctx_len_log(c, m, len));
            }
        }
        return c->blocked = rgb_max(c->trans) <= 0;
    }
    if (o->kind == OBJ_SQUARE && square_misses(o, r, t_max))
        return false; /* (a shadow ray leaving a floor: its own square, behind it) */
    object_hit oh;
    if (shadow_intersect(c->s, o, r, t_max, &oh) == INFINITY)
        return false;
    if (!transmissive)
        return c->blocked = true;
    tint_shape(c, o, m, r, &oh.sh);
    return c->blocked = rgb_max(c->trans) <= 0;
}

/* visit_shadow for an analytic object whose first hit along r is known. */
static bool visit_shadow_hit(shadow_ctx *c, uint32_t id, const ray *r, const shape_hit *first)
{
    const object *o = &c->s->objects[id];
    const material *m = &c->s->materials[o->material];
    if (o->light_surface)
        return false;
    if (c->stats)
        c->stats->object_tests++;
    if (!material_is_transmissive(m))
        return c->blocked = true;
    tint_shape(c, o, m, r, first);
    return c->blocked = rgb_max(c->trans) <= 0;
}

static bool visit_shadow_leaf(void *vctx, uint32_t leaf, const ray *r, double t_max)
{
    shadow_ctx *c = vctx;
    return visit_shadow(vctx, c->s->accel_ids[leaf], r, t_max);
}

static inline __attribute__((always_inline)) rgb shadow_answer(const shadow_ctx *c);
static inline __attribute__((always_inline)) rgb walk_shadow(const scene *s, const ray *r, double t_max,
                                                              int start_object, bool start_inside,
                                                              const uint32_t *leaves, size_t k, uint32_t known_miss,
                                                              trace_stats *stats);

/* walk_shadow out of line over the leaves in bits 0-61 of met (bit i:
 * leaf i of object_bvh_flat_boxes, object_bvh_shadow_mask's order), or the
 * tree's walk (bit 62); bit 63 is start_inside. Six integer arguments, so
 * scene_shadow's calls are jumps and the rays that meet no box (most of a
 * mesh scene's) answer without the walk's frame. */
enum { MET_TREE = 62, MET_INSIDE = 63 };
static __attribute__((noinline)) rgb walk_shadow_met(const scene *s, const ray *r, double t_max, int start_object,
                                                     uint64_t met, trace_stats *stats)
{
    bool start_inside = met >> MET_INSIDE & 1;
    if (met >> MET_TREE & 1)
        return walk_shadow(s, r, t_max, start_object, start_inside, NULL, 0, 0, stats);
    const double *col;
    size_t stride;
    const uint32_t *leaf;
    object_bvh_flat_boxes(s->accel->bvh, &col, &stride, &leaf);
    uint32_t ids[OBJECT_BVH_FLAT_MAX];
    size_t k = 0;
    for (uint64_t m = met & ((1ull << MET_TREE) - 1); m; m &= m - 1)
        ids[k++] = leaf[__builtin_ctzll(m)];
    return walk_shadow(s, r, t_max, start_object, start_inside, ids, k, 0, stats);
}

rgb scene_shadow(const scene *s, const ray *r, double t_max, int start_object, bool start_inside,
                 trace_stats *stats)
{
    const scene_accel *a = s->accel;
    uint64_t met;
    if (a->single_mesh >= 0 && object_bvh_is_flat(a->bvh) && scene_single_box_takes(a, r, t_max))
        met = 1; /* its one box (leaf 0), surely met: rays leaving the mesh */
    else if ((met = object_bvh_shadow_mask(a->bvh, r, t_max)) == UINT64_MAX)
        met = 1ull << MET_TREE; /* not flat: the tree's walk */
    else if (met == 0 && a->n_unbounded == 0) {
        /* nothing in the way: the walk's answer, its starting (1,1,1) */
        if (stats)
            stats->shadow_rays++;
        return rgb_gray(1);
    }
    return walk_shadow_met(s, r, t_max, start_object, met | (uint64_t)start_inside << MET_INSIDE, stats);
}

/* The walk of scene_shadow: the unbounded objects, then the k candidate
 * leaves of a flat hierarchy (less those in known_miss) or, with leaves
 * NULL, the tree's walk. */

static inline __attribute__((always_inline)) rgb walk_shadow(const scene *s, const ray *r, double t_max,
                                                              int start_object, bool start_inside,
                                                              const uint32_t *leaves, size_t k, uint32_t known_miss,
                                                              trace_stats *stats)
{
    const scene_accel *a = s->accel;
    shadow_ctx c = {s, t_max, v3_length(r->dir), rgb_gray(1), rgb_gray(0), NULL, NULL, rgb_gray(0), start_object,
                    start_inside, false, stats};
    if (stats)
        stats->shadow_rays++;
    for (size_t i = 0; i < a->n_unbounded; i++)
        if (visit_shadow(&c, a->unbounded[i], r, t_max))
            return rgb_gray(0);
    if (!leaves)
        return object_bvh_occluded(a->bvh, r, t_max, visit_shadow_leaf, &c) ? rgb_gray(0) : shadow_answer(&c);
    for (size_t i = 0; i < k; i++)
        if (!(known_miss >> i & 1) && visit_shadow_leaf(&c, leaves[i], r, t_max))
            return rgb_gray(0);
    return shadow_answer(&c);
}

rgb shadow_walk(const scene *s, const ray *r, double t_max, int start_object, bool start_inside,
                const uint32_t *leaves, size_t k, uint32_t known_miss, trace_stats *stats)
{
    return walk_shadow(s, r, t_max, start_object, start_inside, leaves, k, known_miss, stats);
}

/* exp(fmin(0, x)) (an exp of -0 or +0 is 1 either way). */
static inline double exp_nonpositive(double x) { return exp(x < 0 ? x : 0); }

static inline __attribute__((always_inline)) rgb shadow_answer(const shadow_ctx *c)
{
    rgb lt = c->log_trans;
    if (lt.r == 0 && lt.g == 0 && lt.b == 0)
        return c->trans; /* no kt^distance mesh was crossed: exp(0) = 1 */
    /* Clamp at 0: rounding in the entry/exit sums must not amplify light
     * (NaN to 0 as fmin(0, x) did); exp once per distinct channel. */
    double r = exp_nonpositive(lt.r);
    double g = same_double_bits(lt.g, lt.r) ? r : exp_nonpositive(lt.g);
    double b = same_double_bits(lt.b, lt.r) ? r : same_double_bits(lt.b, lt.g) ? g : exp_nonpositive(lt.b);
    return rgb_mul(c->trans, rgb_make(r, g, b));
}

rgb shadow_walk_hits(const scene *s, const ray *r, double t_max, int start_object, bool start_inside,
                     const uint32_t *ids, const shape_hit *hits, size_t k, trace_stats *stats)
{
    shadow_ctx c = {s, t_max, v3_length(r->dir), rgb_gray(1), rgb_gray(0), NULL, NULL, rgb_gray(0), start_object,
                    start_inside, false, stats};
    if (stats)
        stats->shadow_rays++;
    for (size_t i = 0; i < k; i++)
        if (visit_shadow_hit(&c, ids[i], r, &hits[i]))
            return rgb_gray(0);
    return shadow_answer(&c);
}

rgb shadow_crossings_tint(const material *m, int crossings)
{
    /* visit_shadow_hit's tint_shape from scene_shadow's starting (1,1,1), then shadow_answer's */
    rgb trans = rgb_mul(rgb_gray(1), rgb_pow_crossings(m->color[MAT_KT], crossings));
    return rgb_max(trans) <= 0 ? rgb_gray(0) : trans;
}

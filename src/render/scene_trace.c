/* scene_trace.c - closest-hit queries over the two-level hierarchy: the
 * object BVH (accel/object_bvh.c) above unit shapes (geometry/) and mesh
 * BVHs (accel/mesh_bvh.h) in object space. The shadow queries over the same
 * hierarchy are in scene_shadow.c. */
#include "scene_trace.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "../accel/mesh_bvh.h"
#include "../math/float_err.h"
#include "../scene/scene_accel.h"
#include "course_model.h"
#include "object_space.h"
#include "scene_trace_private.h"

/* ---- one object ---------------------------------------------------------- */

/* intersect_object for a mesh, given the ray in object space. */
static inline __attribute__((always_inline)) double mesh_object_intersect(const scene *s, const object *o,
                                                                           const ray *r, double t_max,
                                                                           bool course_ties, mesh_hit *mh)
{
    if (course_ties)
        return course_mesh_intersect(s->meshes[o->mesh], r, t_max, mh) ? mh->t : INFINITY;
    float org[3], dir[3];
    to_float3(r->org, org);
    to_float3(r->dir, dir);
    /* FLT_MIN, not 0: a ray leaving a triangle starts off its plane, but
     * a t of exactly 0 would still be the surface it left. */
    float tfar = t_max < FLT_MAX ? (float)t_max : INFINITY;
    if (mesh_bvh_intersect(s->meshes[o->mesh]->bvh, org, dir, FLT_MIN, tfar, mh) && mh->t < t_max)
        return mh->t;
    return INFINITY;
}

double intersect_object(const scene *s, const object *o, const ray *wr, double t_max, object_hit *oh,
                               bool course_ties)
{
    ray r = object_ray(o, wr);
    bool hit = false;
    switch (o->kind) {
    case OBJ_SPHERE: hit = sphere_intersect_geometry(&r, t_max, &oh->sh); break; /* uv: closest_hit */
    case OBJ_BOX: hit = box_intersect(&r, t_max, &oh->sh); break;
    case OBJ_SQUARE: hit = square_intersect(&r, t_max, &oh->sh); break;
    case OBJ_PLANE: hit = plane_intersect(&r, t_max, &oh->sh); break;
    case OBJ_CYLINDER: hit = cylinder_intersect(&r, o->capped, t_max, &oh->sh); break;
    case OBJ_CONE:
        hit = s->materials[o->material].model == SHADING_COURSE
                  ? course_cone_intersect(o, &r, t_max, &oh->sh)
                  : cone_intersect(&r, o->r_bottom, o->r_top, o->height, o->capped, t_max, &oh->sh);
        break;
    case OBJ_TORUS: hit = unit_torus_intersect(&r, t_max, &oh->sh); break;
    case OBJ_QUADRIC: hit = quadric_intersect(&r, o->quadric, t_max, &oh->sh); break;
    case OBJ_DISK: hit = disk_intersect(&r, t_max, &oh->sh); break;
    case OBJ_MESH: return mesh_object_intersect(s, o, &r, t_max, course_ties, &oh->mh);
    }
    return hit ? oh->sh.t : INFINITY;
}

/* ---- closest hit --------------------------------------------------------- */

typedef struct {
    const scene *s;
    object_hit best;
    uint32_t best_object;
    double best_t;
    bool found;
    bool course_ties;
    trace_stats *stats;
} closest_ctx;

static bool visit_closest(void *vctx, uint32_t leaf, const ray *r, double *t_max)
{
    closest_ctx *c = vctx;
    uint32_t id = c->s->accel_ids[leaf];
    object_hit oh;
    if (c->stats)
        c->stats->object_tests++;
    double t = intersect_object(c->s, &c->s->objects[id], r, *t_max, &oh, c->course_ties);
    if (t < *t_max) {
        *t_max = t;
        c->best_t = t;
        c->best = oh;
        c->best_object = id;
        c->found = true;
        return true;
    }
    return false;
}

static void finish_mesh_hit(const scene *s, const object *o, const mesh_hit *mh, surface_hit *h)
{
    const mesh *m = s->meshes[o->mesh];
    const uint32_t *ix = m->indices + 3 * (size_t)mh->prim;
    const float *q0 = m->positions + 3 * (size_t)ix[0], *q1 = m->positions + 3 * (size_t)ix[1],
                *q2 = m->positions + 3 * (size_t)ix[2];
    vec3 p0 = v3(q0[0], q0[1], q0[2]), p1 = v3(q1[0], q1[1], q1[2]), p2 = v3(q2[0], q2[1], q2[2]);
    double b1 = mh->u, b2 = mh->v, b0 = 1 - b1 - b2;
    vec3 p = v3_add(v3_add(v3_scale(p0, b0), v3_scale(p1, b1)), v3_scale(p2, b2));
    /* The point lies on the triangle's plane up to double rounding; the next
     * ray's origin is rounded to float for the single-precision kernel, so
     * the error box is sized in float ulps (gamma_nf), pbrt-v4 style. */
    vec3 sum = v3_add(v3_add(v3_abs(v3_scale(p0, b0)), v3_abs(v3_scale(p1, b1))), v3_abs(v3_scale(p2, b2)));
    vec3 p_err = v3_scale(sum, gamma_nf(7));
    vec3 n = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
    object_point_to_world(o, p, p_err, &h->p, &h->p_err);
    h->ng = v3_normalize(xf_normal(&o->xf, n));
    h->ns = h->ng;
    h->ns_turned = false;
    if (m->normals) {
        const float *a = m->normals + 3 * (size_t)ix[0], *b = m->normals + 3 * (size_t)ix[1],
                    *c = m->normals + 3 * (size_t)ix[2];
        vec3 ns = v3(b0 * a[0] + b1 * b[0] + b2 * c[0], b0 * a[1] + b1 * b[1] + b2 * c[1],
                     b0 * a[2] + b1 * b[2] + b2 * c[2]);
        ns = v3_normalize(xf_normal(&o->xf, ns));
        h->ns_turned = false;
        if (v3_length2(ns) > 0) {
            h->ns_turned = v3_dot(ns, h->ng) < 0;
            h->ns = h->ns_turned ? v3_neg(ns) : ns;
        }
    }
    h->u = b1, h->v = b2;
    if (m->uvs) {
        const float *a = m->uvs + 2 * (size_t)ix[0], *b = m->uvs + 2 * (size_t)ix[1], *c = m->uvs + 2 * (size_t)ix[2];
        h->u = b0 * a[0] + b1 * b[0] + b2 * c[0];
        h->v = b0 * a[1] + b1 * b[1] + b2 * c[1];
    }
    h->prim = mh->prim;
    h->b1 = b1, h->b2 = b2;
    h->part = 0;
    h->flat = h->open = false;
}

static inline __attribute__((always_inline)) void finish_closest(const scene *s, uint32_t id, const object_hit *best,
                                                                  double t, surface_hit *hit);


static bool closest_hit(const scene *s, const ray *r, double t_max, bool course_ties, surface_hit *hit,
                        trace_stats *stats)
{
    const scene_accel *a = s->accel;
    if (a->single_mesh >= 0 && !stats) {
        /* One mesh and nothing else (every dragon scene): the flat walk's
         * one box, then the mesh, without the general walk's bookkeeping. */
        uint32_t leaf;
        double entry;
        bool first;
        if (!scene_single_box_takes(a, r, t_max) &&
            (!object_bvh_flat_closest(a->bvh, r, t_max, &leaf, &entry, &first) || !(entry <= t_max)))
            return false;
        uint32_t id = (uint32_t)a->single_mesh;
        const object *o = &s->objects[id];
        ray q = object_ray(o, r);
        mesh_hit mh;
        double t = mesh_object_intersect(s, o, &q, t_max, course_ties, &mh);
        if (!(t < t_max))
            return false;
        hit->object = id;
        hit->t = t;
        finish_mesh_hit(s, o, &mh, hit);
        return true;
    }
    closest_ctx c;
    c.best_object = 0;
    c.best_t = 0;
    c.found = false;
    c.s = s;
    c.course_ties = course_ties;
    c.stats = stats;
    if (object_bvh_is_flat(a->bvh) && s->n_meshes == 0) {
        /* Few analytic shapes (double precision: which object wins depends
         * on the order only at an exact tie): their boxes in one loop, then
         * the objects near first (stable, so equal entries keep leaf order). */
        uint32_t ids[OBJECT_BVH_FLAT_MAX];
        double entry[OBJECT_BVH_FLAT_MAX];
        size_t k = object_bvh_flat_candidates(a->bvh, r, t_max, ids, entry);
        for (size_t i = 1; i < k; i++) {
            uint32_t id = ids[i];
            double e = entry[i];
            size_t j = i;
            for (; j > 0 && entry[j - 1] > e; j--)
                ids[j] = ids[j - 1], entry[j] = entry[j - 1];
            ids[j] = id, entry[j] = e;
        }
        for (size_t i = 0; i < k && entry[i] <= t_max; i++)
            visit_closest(&c, ids[i], r, &t_max);
    } else if (object_bvh_is_flat(a->bvh)) {
        /* With meshes (their kernel is single precision, so near ties
         * depend on the order): the tree's visits in its order, all slab
         * tests in one loop. */
        uint32_t ids[OBJECT_BVH_FLAT_MAX];
        double entry[OBJECT_BVH_FLAT_MAX];
        bool first[OBJECT_BVH_FLAT_MAX];
        size_t k = object_bvh_flat_closest(a->bvh, r, t_max, ids, entry, first);
        bool take = false;
        for (size_t i = 0; i < k; i++) {
            if (first[i])
                take = entry[i] <= t_max;
            if (take)
                visit_closest(&c, ids[i], r, &t_max);
        }
    } else {
        object_bvh_intersect(a->bvh, r, t_max, visit_closest, &c);
    }
    if (c.found)
        t_max = c.best_t;
    for (size_t i = 0; i < a->n_unbounded; i++) {
        uint32_t id = a->unbounded[i];
        object_hit oh;
        if (stats)
            stats->object_tests++;
        double t = intersect_object(s, &s->objects[id], r, t_max, &oh, course_ties);
        if (t < t_max) {
            t_max = t;
            c.best = oh;
            c.best_object = id;
            c.found = true;
        }
    }
    if (!c.found)
        return false;
    finish_closest(s, c.best_object, &c.best, t_max, hit);
    return true;
}

static inline __attribute__((always_inline)) void finish_closest(const scene *s, uint32_t id, const object_hit *best,
                                                                  double t, surface_hit *hit)
{
    const object *o = &s->objects[id];
    hit->object = id;
    hit->t = t;
    if (o->kind == OBJ_MESH) {
        finish_mesh_hit(s, o, &best->mh, hit);
        return;
    }
    const shape_hit *sh = &best->sh;
    object_point_to_world(o, sh->p, sh->p_err, &hit->p, &hit->p_err);
    hit->ng = v3_normalize(xf_normal(&o->xf, sh->n));
    hit->ns = hit->ng;
    hit->ns_turned = false;
    hit->u = sh->u, hit->v = sh->v;
    if (o->kind == OBJ_SPHERE && material_has_maps(&s->materials[o->material]))
        sphere_uv(sh->p, &hit->u, &hit->v); /* only textures read uv */
    if (s->materials[o->material].model == SHADING_COURSE && course_shape_hit_applies(o))
        course_shape_hit(o, sh, hit);
    hit->prim = 0;
    hit->b1 = hit->b2 = 0;
    hit->part = sh->part;
    hit->flat = o->kind == OBJ_SQUARE || o->kind == OBJ_PLANE || o->kind == OBJ_DISK;
    hit->open = hit->flat || ((o->kind == OBJ_CYLINDER || o->kind == OBJ_CONE) && !o->capped) ||
                (o->kind == OBJ_QUADRIC && !quadric_is_closed(o->quadric));
}

void closest_finish(const scene *s, uint32_t id, const object_hit *best, double t, surface_hit *hit)
{
    finish_closest(s, id, best, t, hit);
}

/* Back faces passed before a hit is accepted anyway (a bound for
 * pathological input only: each pass leaves the face it met). */
#define MAX_HIDDEN_SKIPS 4096

bool scene_intersect(const scene *s, const ray *r, double t_max, surface_hit *hit, trace_stats *stats)
{
    return closest_hit(s, r, t_max, false, hit, stats);
}

/* by_reference: si->mat may be the scene's own material where nothing is
 * resolved at the hit (surface_material_ref), si->material then unwritten. */
static inline __attribute__((always_inline)) bool finish_trace(const scene *s, const ray *r, ray_kind kind,
                                                                bool course_ties, surface_interaction *si,
                                                                trace_stats *stats, bool by_reference)
{
    surface_hit *h = &si->hit;
    const object *o = &s->objects[h->object];
    if (course_may_hide(o) && s->materials[o->material].model == SHADING_COURSE && !course_sees(s, h, r->dir, kind)) {
        /* Continue past the hidden face; t_skip is the part of the ray
         * (units of |dir|) spent passing such faces. */
        double t_skip = 0;
        ray q = *r;
        for (int skips = 1;; skips++) {
            vec3 org = offset_ray_origin(h->p, h->p_err, h->ng, r->dir);
            t_skip += v3_length(v3_sub(org, q.org)) / v3_length(r->dir);
            q = ray_make(org, r->dir);
            if (!closest_hit(s, &q, INFINITY, course_ties, h, stats))
                return false;
            if (skips >= MAX_HIDDEN_SKIPS || s->materials[s->objects[h->object].material].model != SHADING_COURSE ||
                course_sees(s, h, r->dir, kind))
                break;
        }
        h->t += t_skip;
    }
    if (by_reference) {
        si->mat = surface_material_ref(s, h, &si->material);
    } else {
        surface_material(s, h, &si->material);
        si->mat = &si->material;
    }
    si->medium_inside = (int)h->object;
    si->medium_outside = -1;
    return true;
}

bool scene_trace(const scene *s, const ray *r, ray_kind kind, bool course_ties, surface_interaction *si,
                 trace_stats *stats)
{
    if (!closest_hit(s, r, INFINITY, course_ties, &si->hit, stats))
        return false;
    return finish_trace(s, r, kind, course_ties, si, stats, false);
}

bool scene_trace_finish(const scene *s, const ray *r, ray_kind kind, bool course_ties, surface_interaction *si,
                        trace_stats *stats)
{
    return finish_trace(s, r, kind, course_ties, si, stats, true);
}

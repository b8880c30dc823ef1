/* course_model.c - the course renderer's rules; see course_model.h and
 * docs/scene-format.md ("Renderer semantics") for the evidence of each. */
#include "course_model.h"

#include <float.h>
#include <math.h>

bool course_sees(const scene *s, const surface_hit *h, vec3 dir, ray_kind kind)
{
    /* Shadow rays (scene_shadow) are blocked from both sides, and analytic
     * shapes are seen from both sides by every ray. */
    const object *o = &s->objects[h->object];
    if (o->kind != OBJ_MESH || v3_dot(dir, h->ng) <= 0)
        return true;
    /* A ray inside a transmissive mesh must meet the faces it leaves by. */
    return kind == RAY_REFRACTED && material_is_transmissive(&s->materials[o->material]);
}

/* The course's shading normal where it differs in sign from h->ns, which
 * keeps "same side as ng": a smooth mesh's interpolated vertex normal as it
 * is, and the capped cone's top cap normal, which points along the ray from
 * either side. False where the course has no such normal. */
static bool course_shading_normal(const scene *s, const surface_hit *h, vec3 dir, vec3 *out)
{
    const object *o = &s->objects[h->object];
    if (o->kind == OBJ_CONE && o->capped && h->part == 2) {
        *out = v3_dot(dir, h->ns) > 0 ? h->ns : v3_neg(h->ns);
        return true;
    }
    if (o->kind != OBJ_MESH || !s->meshes[o->mesh]->normals)
        return false;
    *out = h->ns_turned ? v3_neg(h->ns) : h->ns;
    return true;
}

void course_side(const scene *s, const surface_interaction *si, vec3 dir, surface_side *out)
{
    const surface_hit *h = &si->hit;
    const object *o = &s->objects[h->object];
    vec3 ns = h->ns;
    bool course_ns = course_shading_normal(s, h, dir, &ns);
    /* By the shading normal: a smooth mesh seen past its shading terminator
     * counts as seen from inside. An open surface has no inside: a ray
     * always arrives from outside. */
    bool front = v3_dot(dir, ns) < 0;
    out->enter = front || h->open;
    out->N = front ? ns : v3_neg(ns);
    out->Ng = front ? h->ng : v3_neg(h->ng);
    /* A flat-shaded triangle is lit with its own normal (front =
     * counter-clockwise) from either side; other surfaces on the side seen. */
    bool one_sided = o->kind == OBJ_MESH && !s->meshes[o->mesh]->normals;
    out->N_light = one_sided ? ns : out->N;
    /* Opaque, seen from behind the course shading normal: no direct light. */
    out->lit = !(course_ns && !front && !material_is_transmissive(&si->material));
    /* No reflection from inside (an open surface reflects on both sides). */
    out->reflects = out->enter;
    out->tir_stays_inside = o->kind == OBJ_MESH;
}

rgb course_escape(rgb env, rgb kt)
{
    return rgb_make(kt.r > 0 ? env.r / kt.r : 0, kt.g > 0 ? env.g / kt.g : 0, kt.b > 0 ? env.b / kt.b : 0);
}

bool course_cone_intersect(const object *o, const ray *r, double t_max, shape_hit *hit)
{
    /* The decisions reuse the exact test of geometry/cone.c: a wall
     * crossing behind the origin is a hit of the reversed ray. So a ray
     * leaving a cone's wall never meets that cone again (an open cone lights
     * its inside wall), a ray inside a cone does not see it, and a ray
     * through both caps misses. */
    shape_hit side, h;
    ray back = ray_make(r->org, v3_neg(r->dir));
    if (cone_intersect(&back, o->r_bottom, o->r_top, o->height, false, INFINITY, &side))
        return false;
    if (!cone_intersect(r, o->r_bottom, o->r_top, o->height, false, INFINITY, &side))
        return false;
    if (o->capped && cone_intersect(r, o->r_bottom, o->r_top, o->height, true, side.t, &h) && h.part != 0)
        side = h;
    if (!(side.t < t_max))
        return false;
    *hit = side;
    return true;
}

/* Twice the gradient's axial part: its cones shade as if their sides were
 * steeper. (The radii are at least 1e-4, the .ray format's clamp.) */
static vec3 course_cone_normal(const object *o, vec3 p)
{
    double r0 = o->r_bottom, r1 = o->r_top;
    double k = (r1 - r0) / o->height, rz = r0 + k * p.z;
    return v3(p.x / rz, p.y / rz, -2 * k);
}

/* The course's box texture coordinates on face part at object point p. */
static void course_box_uv(int part, vec3 p, double *u, double *v)
{
    int axis = part / 2, a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
    double pa = v3_get(p, a), pb = v3_get(p, b);
    double cu = (part & 1) ? 0.5 + pa : 0.5 - pa, cv = 0.5 + pb;
    *u = cu < 0 ? 0 : cu > 1 ? 1 : cu;
    *v = cv < 0 ? 0 : cv > 1 ? 1 : cv;
}

void course_shape_hit(const object *o, const shape_hit *sh, surface_hit *hit)
{
    if (o->kind == OBJ_CONE && sh->part == 0)
        hit->ns = v3_normalize(xf_normal(&o->xf, course_cone_normal(o, sh->p)));
    else if (o->kind == OBJ_BOX)
        course_box_uv(sh->part, sh->p, &hit->u, &hit->v);
}

/* ---- --compat: the course renderer's arithmetic -------------------------- */

/* The course's plane hit and edge functions, shared by the full test and
 * the tie check so that both decide with the very same operations. False
 * where the ray is parallel to the plane. */
static inline __attribute__((always_inline)) bool course_edge_functions(vec3 p0, vec3 p1, vec3 p2, const ray *r, vec3 *n_out, double *t,
                                         double w[3])
{
    vec3 e1 = v3_sub(p1, p0), e2 = v3_sub(p2, p0);
    vec3 n = v3_cross(e1, e2);
    double denom = v3_dot(n, r->dir);
    if (denom == 0)
        return false;
    double th = v3_dot(n, v3_sub(p0, r->org)) / denom;
    vec3 p = ray_at(r, th);
    /* Edge functions: n . ((b - a) x (p - a)) for each edge a -> b. */
    w[2] = v3_dot(n, v3_cross(e1, v3_sub(p, p0)));
    w[0] = v3_dot(n, v3_cross(v3_sub(p2, p1), v3_sub(p, p1)));
    w[1] = v3_dot(n, v3_cross(v3_sub(p0, p2), v3_sub(p, p2)));
    *n_out = n;
    *t = th;
    return true;
}

course_tri_result course_triangle_test(vec3 p0, vec3 p1, vec3 p2, const ray *r, double *t, double *b1, double *b2)
{
    vec3 n;
    double th, w[3];
    if (!course_edge_functions(p0, p1, p2, r, &n, &th, w))
        return COURSE_TRI_MISS;
    if (w[0] < 0 || w[1] < 0 || w[2] < 0 || !(w[0] + w[1] + w[2] > 0))
        return COURSE_TRI_MISS;
    *t = th;
    double nn = v3_dot(n, n);
    *b1 = w[1] / nn;
    *b2 = w[2] / nn;
    return w[0] == 0 || w[1] == 0 || w[2] == 0 ? COURSE_TRI_TIE : COURSE_TRI_HIT;
}

bool course_triangle_tie(const float *q0, const float *q1, const float *q2, const ray *r)
{
    vec3 n;
    double th, w[3];
    if (!course_edge_functions(v3(q0[0], q0[1], q0[2]), v3(q1[0], q1[1], q1[2]), v3(q2[0], q2[1], q2[2]), r, &n,
                               &th, w))
        return false;
    /* A tie: inside or on every edge, on at least one, not degenerate. */
    return (w[0] == 0 || w[1] == 0 || w[2] == 0) && w[0] >= 0 && w[1] >= 0 && w[2] >= 0 &&
           w[0] + w[1] + w[2] > 0;
}

/* Whether the double test finds the BVH's hit h exactly on an edge. */
static bool is_course_tie(const mesh *m, const ray *r, const mesh_hit *h)
{
    const uint32_t *ix = m->indices + 3 * (size_t)h->prim;
    return course_triangle_tie(m->positions + 3 * (size_t)ix[0], m->positions + 3 * (size_t)ix[1],
                               m->positions + 3 * (size_t)ix[2], r);
}

typedef struct {
    const mesh *m;
    const ray *r;
    double t_max;
    mesh_hit best;
    bool found;
} course_mesh_ctx;

static bool course_candidate(void *vctx, const mesh_hit *h)
{
    course_mesh_ctx *c = vctx;
    if (is_course_tie(c->m, c->r, h))
        return false;
    if (!c->found || h->t < c->best.t || (h->t == c->best.t && h->prim < c->best.prim)) {
        c->best = *h;
        c->found = true;
    }
    return false; /* go on: every candidate is looked at */
}

bool course_mesh_intersect(const mesh *m, const ray *r, double t_max, mesh_hit *out)
{
    float org[3] = {(float)r->org.x, (float)r->org.y, (float)r->org.z};
    float dir[3] = {(float)r->dir.x, (float)r->dir.y, (float)r->dir.z};
    float tfar = t_max < FLT_MAX ? (float)t_max : INFINITY;
    /* The BVH's closest hit is the least (t, prim) of all its candidates:
     * unless it is a tie, it is also the least of those that are not, the
     * answer. Only a tie needs every candidate looked at (rare: the closest-
     * hit query keeps the tracing cost of the physical path). */
    mesh_hit h;
    if (!mesh_bvh_intersect(m->bvh, org, dir, FLT_MIN, tfar, &h))
        return false;
    if (!is_course_tie(m, r, &h)) {
        if (!(h.t < t_max))
            return false;
        *out = h;
        return true;
    }
    course_mesh_ctx c = {.m = m, .r = r, .t_max = t_max, .found = false};
    mesh_bvh_occluded(m->bvh, org, dir, FLT_MIN, tfar, course_candidate, &c);
    if (!c.found || !(c.best.t < t_max))
        return false;
    *out = c.best;
    return true;
}

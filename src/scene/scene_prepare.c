/* scene_prepare.c - builds the acceleration structures of a finished scene:
 * one mesh_bvh per mesh (object space), then the object BVH over world
 * bounds. Traversal is in render/scene_trace.c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../accel/mesh_bvh.h"
#include "../math/float_err.h"
#include "mesh_build_ahead.h"
#include "rain.h"
#include "scene_accel.h"

static aabb transform_box(const transform *xf, aabb b)
{
    aabb r = aabb_empty();
    for (int i = 0; i < 8; i++) {
        vec3 c = v3(i & 1 ? b.hi.x : b.lo.x, i & 2 ? b.hi.y : b.lo.y, i & 4 ? b.hi.z : b.lo.z);
        r = aabb_add_point(r, xf_point(xf, c));
    }
    /* Round outward: the corners were computed with rounding error. */
    vec3 pad = v3_scale(v3_max(v3_abs(r.lo), v3_abs(r.hi)), gamma_n(4));
    r.lo = v3_sub(r.lo, pad);
    r.hi = v3_add(r.hi, pad);
    return r;
}

aabb object_world_bounds(const scene *s, const object *o)
{
    aabb b;
    switch (o->kind) {
    case OBJ_SPHERE: b = sphere_bounds(); break;
    case OBJ_BOX: b = box_bounds(); break;
    case OBJ_SQUARE: b = square_bounds(); break;
    case OBJ_CYLINDER: b = cylinder_bounds(); break;
    case OBJ_CONE: b = cone_bounds(o->r_bottom, o->r_top, o->height); break;
    case OBJ_TORUS: b = unit_torus_bounds(); break;
    case OBJ_QUADRIC: b = quadric_bounds(o->quadric); break;
    case OBJ_DISK: b = disk_bounds(); break;
    case OBJ_MESH: {
        float lo[3], hi[3];
        mesh_bvh_bounds(s->meshes[o->mesh]->bvh, lo, hi);
        b.lo = v3(lo[0], lo[1], lo[2]);
        b.hi = v3(hi[0], hi[1], hi[2]);
        break;
    }
    case OBJ_PLANE:
    default: {
        aabb inf = {v3(-INFINITY, -INFINITY, -INFINITY), v3(INFINITY, INFINITY, INFINITY)};
        return inf;
    }
    }
    return transform_box(&o->xf, b);
}

void scene_accel_free(scene_accel *a)
{
    if (!a)
        return;
    object_bvh_free(a->bvh);
    free(a->unbounded);
    free(a);
}

prism_status scene_prepare(scene *s, prism_error *err)
{
    /* Preparing again (after moving objects) rebuilds the top level only. */
    scene_accel_free(s->accel);
    free(s->accel_ids);
    s->accel = NULL;
    s->accel_ids = NULL;
    /* The trees the parser handed over are built meanwhile (or being
     * built): wait for them, then build what is missing. */
    double t0 = scene_clock();
    mesh_build_ahead_finish(&s->build_ahead);
    for (size_t i = 0; i < s->n_meshes; i++) {
        mesh *m = s->meshes[i];
        if (m->bvh)
            continue;
        prism_status st = mesh_build_ahead_tree(m);
        if (st != PRISM_OK)
            return prism_set_error(err, st, NULL, 0, 0, "cannot build the BVH of mesh %zu", i);
    }
    double t1 = scene_clock();
    s->timings.bvh += t1 - t0;
    scene_accel *a = calloc(1, sizeof *a);
    aabb *boxes = malloc((s->n_objects ? s->n_objects : 1) * sizeof *boxes);
    uint32_t *ids = malloc((s->n_objects ? s->n_objects : 1) * sizeof *ids);
    if (a)
        a->unbounded = malloc((s->n_objects ? s->n_objects : 1) * sizeof(uint32_t));
    if (!a || !boxes || !ids || !a->unbounded) {
        free(boxes), free(ids), scene_accel_free(a);
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory preparing the scene");
    }
    /* Bounded objects go into the BVH; its leaves index ids[] back to objects. */
    size_t n_bounded = 0;
    a->world_bounds = aabb_empty();
    const transform identity = xf_identity();
    for (size_t i = 0; i < s->n_objects; i++) {
        object *o = &s->objects[i];
        o->xf_identity = memcmp(&o->xf, &identity, sizeof identity) == 0;
        aabb b = object_world_bounds(s, o);
        if (v3_is_finite(b.lo) && v3_is_finite(b.hi)) {
            boxes[n_bounded] = b;
            ids[n_bounded++] = (uint32_t)i;
            a->world_bounds = aabb_union(a->world_bounds, b);
        } else {
            a->unbounded[a->n_unbounded++] = (uint32_t)i;
        }
    }
    a->bvh = object_bvh_build(boxes, n_bounded);
    free(boxes);
    if (!a->bvh) {
        free(ids), scene_accel_free(a);
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory building the scene BVH");
    }
    a->single_mesh = -1;
    if (n_bounded == 1 && a->n_unbounded == 0 && s->objects[ids[0]].kind == OBJ_MESH &&
        object_bvh_is_flat(a->bvh) && object_bvh_flat_single(a->bvh))
        a->single_mesh = ids[0];
    /* The BVH reports positions in boxes[]; keep the map to object ids. */
    s->accel = a;
    s->accel_ids = ids;
    prism_status st = rain_prepare(s, err);
    s->timings.prepare += scene_clock() - t1;
    return st;
}

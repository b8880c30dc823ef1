/* scene_summary.c - prism_scene_get_info: what a loaded scene holds (objects by
 * kind, triangles, lights, materials, textures, bounds, camera), for
 * `prism info SCENE` and the CLI's warnings. Reads the scene; changes nothing. */
#include <math.h>
#include <string.h>

#include "scene.h"
#include "scene_accel.h"

const char *prism_object_kind_name(int kind)
{
    const char *name = kind >= 0 && kind < PRISM_MAX_OBJECT_KINDS ? object_kind_name((object_kind)kind) : "";
    /* Kinds the ray tree leaves unnamed (object_kind_name) still have a name here. */
    if (!name[0])
        name = kind == OBJ_TORUS ? "torus" : kind == OBJ_QUADRIC ? "quadric" : kind == OBJ_DISK ? "disk" : "";
    return name[0] ? name : "object";
}

static int positive(rgb c) { return c.r > 0 || c.g > 0 || c.b > 0; }

void prism_scene_get_info(const prism_scene *s, prism_scene_info *info)
{
    memset(info, 0, sizeof *info);
    if (!s)
        return;
    info->n_objects = s->n_objects;
    for (size_t i = 0; i < s->n_objects; i++) {
        const object *o = &s->objects[i];
        if ((int)o->kind >= 0 && o->kind < PRISM_MAX_OBJECT_KINDS)
            info->n_by_kind[o->kind]++;
        if (o->kind == OBJ_MESH && o->mesh < s->n_meshes)
            info->n_triangles += s->meshes[o->mesh]->n_triangles;
        if (o->material < s->n_materials && positive(s->materials[o->material].color[MAT_KE]))
            info->has_emission = 1;
    }
    info->n_lights = s->n_lights;
    for (size_t i = 0; i < s->n_lights; i++) {
        if (s->lights[i].kind == LIGHT_POINT)
            info->n_point_lights++;
        else if (s->lights[i].kind == LIGHT_DIRECTIONAL)
            info->n_directional_lights++;
        else if (s->lights[i].kind == LIGHT_SPOT)
            info->n_spot_lights++;
        else if (s->lights[i].kind == LIGHT_BEAM)
            info->n_beam_lights++;
        else if (s->lights[i].kind == LIGHT_AREA)
            info->n_area_lights++;
    }
    info->n_materials = s->n_materials;
    info->n_textures = s->n_textures;
    for (size_t i = 0; i < s->n_textures; i++)
        if (s->textures[i].kind == TEX_IMAGE)
            info->texture_bytes += (size_t)s->textures[i].width * (size_t)s->textures[i].height * 3 * sizeof(float);
    for (size_t i = 0; i < s->n_meshes; i++)
        info->mesh_bytes += mesh_memory_bytes(s->meshes[i]);
    info->has_ambient = positive(s->ambient);
    info->has_cubemap = s->has_cubemap;
    info->bounds_lo[0] = info->bounds_lo[1] = info->bounds_lo[2] = INFINITY;
    info->bounds_hi[0] = info->bounds_hi[1] = info->bounds_hi[2] = -INFINITY;
    if (s->accel) {
        aabb b = s->accel->world_bounds;
        double lo[3] = {b.lo.x, b.lo.y, b.lo.z}, hi[3] = {b.hi.x, b.hi.y, b.hi.z};
        memcpy(info->bounds_lo, lo, sizeof lo);
        memcpy(info->bounds_hi, hi, sizeof hi);
        info->n_unbounded = s->accel->n_unbounded;
    }
    const camera_desc *c = &s->camera;
    double eye[3] = {c->position.x, c->position.y, c->position.z};
    double look[3] = {c->look.x, c->look.y, c->look.z};
    double up[3] = {c->up.x, c->up.y, c->up.z};
    memcpy(info->eye, eye, sizeof eye);
    memcpy(info->look, look, sizeof look);
    memcpy(info->up, up, sizeof up);
    info->fov_deg = c->fov_deg > 0 ? c->fov_deg : 2 * atan(0.5) * 180 / M_PI;
    info->aspect = c->aspect;
}

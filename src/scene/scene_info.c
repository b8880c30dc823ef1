/* scene_info.c - the scene's contents for viewers (prism.h, "the scene's
 * contents"): objects with their placement and material, lights, camera,
 * mesh triangles. Read-only copies; the model stays private. */
#include <string.h>

#include "scene.h"

const char *object_kind_name(object_kind k)
{
    static const char *const names[] = {"sphere", "box", "square", "plane", "cylinder", "cone", "mesh"};
    return (unsigned)k < sizeof names / sizeof names[0] ? names[k] : "";
}

static void put3(double out[3], vec3 v) { out[0] = v.x, out[1] = v.y, out[2] = v.z; }
static void put_rgb(double out[3], rgb c) { out[0] = c.r, out[1] = c.g, out[2] = c.b; }

size_t prism_scene_object_count(const prism_scene *s) { return s->n_objects; }

int prism_scene_object(const prism_scene *s, size_t i, prism_object_info *out)
{
    if (i >= s->n_objects)
        return -1;
    const object *o = &s->objects[i];
    const material *m = &s->materials[o->material];
    memset(out, 0, sizeof *out);
    out->kind = object_kind_name(o->kind);
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 4; c++)
            out->to_world[4 * r + c] = o->xf.fwd.m[r][c];
    out->capped = o->capped;
    out->r_bottom = o->r_bottom, out->r_top = o->r_top, out->height = o->height;
    out->n_triangles = o->kind == OBJ_MESH ? s->meshes[o->mesh]->n_triangles : 0;
    out->line = o->line;
    out->material = (int)o->material;
    out->material_line = m->line;
    put_rgb(out->diffuse, m->color[MAT_KD]);
    put_rgb(out->specular, m->color[MAT_KS]);
    put_rgb(out->reflective, m->color[MAT_KR]);
    put_rgb(out->transmissive, m->color[MAT_KT]);
    out->index = m->scalar[MAT_INDEX];
    return 0;
}

size_t prism_scene_mesh_triangles(const prism_scene *s, size_t i, size_t first, size_t max, float *xyz)
{
    if (i >= s->n_objects || s->objects[i].kind != OBJ_MESH)
        return 0;
    const mesh *me = s->meshes[s->objects[i].mesh];
    size_t n = 0;
    for (size_t t = first; t < me->n_triangles && n < max; t++, n++)
        for (int v = 0; v < 3; v++)
            memcpy(xyz + 9 * n + 3 * v, me->positions + 3 * (size_t)me->indices[3 * t + v], 3 * sizeof *xyz);
    return n;
}

size_t prism_scene_light_count(const prism_scene *s) { return s->n_lights; }

int prism_scene_light(const prism_scene *s, size_t i, prism_light_info *out)
{
    if (i >= s->n_lights)
        return -1;
    const light *l = &s->lights[i];
    memset(out, 0, sizeof *out);
    out->directional = l->kind == LIGHT_DIRECTIONAL;
    put3(out->position, l->position);
    put3(out->direction, l->direction);
    put_rgb(out->color, l->color);
    return 0;
}

void prism_scene_camera(const prism_scene *s, prism_camera_info *out)
{
    put3(out->position, s->camera.position);
    put3(out->look, s->camera.look);
    put3(out->up, s->camera.up);
    out->fov_deg = s->camera.fov_deg;
    out->aspect = s->camera.aspect;
}

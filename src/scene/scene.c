/* scene.c - scene container: growth of the arrays, defaults and release.
 * Acceleration is built by scene_prepare (render/scene_trace.c owns traversal). */
#include "scene.h"
#include "mesh_build_ahead.h"
#include "rain.h"
#include "scene_accel.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

material material_default(void)
{
    material m;
    memset(&m, 0, sizeof m);
    m.scalar[MAT_SHININESS] = 0;
    m.scalar[MAT_INDEX] = 1;
    for (int i = 0; i < MAT_N_COLORS; i++)
        m.color_map[i] = -1;
    for (int i = 0; i < MAT_N_SCALARS; i++)
        m.scalar_map[i] = -1;
    m.index_outside = 1;
    m.model = SHADING_COURSE;
    m.fresnel = FRESNEL_NONE;
    m.transmission = TRANSMIT_DISTANCE;
    return m;
}

scene *scene_create(void)
{
    scene *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->camera.position = v3(0, 0, 0);
    s->camera.look = v3(0, 0, -1);
    s->camera.up = v3(0, 1, 0);
    s->camera.fov_deg = 0;
    s->camera.aspect = 1;
    for (int i = 0; i < 6; i++)
        s->cubemap[i] = -1;
    s->budget = memory_budget_make();
    return s;
}

/* Grows *arr to hold one more element of size elem; returns the slot or NULL. */
static void *grow(void **arr, size_t *n, size_t *cap, size_t elem)
{
    if (*n == *cap) {
        size_t ncap = *cap ? *cap * 2 : 16;
        if (ncap > SIZE_MAX / elem || ncap > (size_t)INT32_MAX)
            return NULL;
        void *p = realloc(*arr, ncap * elem);
        if (!p)
            return NULL;
        *arr = p;
        *cap = ncap;
    }
    return (char *)*arr + (*n)++ * elem;
}

#define SCENE_ADD(field, count, capacity, value)                                                   \
    do {                                                                                           \
        void *slot_ = grow((void **)&s->field, &s->count, &s->capacity, sizeof *s->field);         \
        if (!slot_)                                                                                \
            return -1;                                                                             \
        memcpy(slot_, (value), sizeof *s->field);                                                  \
        return (int)(s->count - 1);                                                                \
    } while (0)

int scene_add_material(scene *s, const material *m) { SCENE_ADD(materials, n_materials, cap_materials, m); }
/* An area light is also a surface that rays see: its disk, emitting the
 * light's colour (ke), which casts no shadow. A disk of radius 0 is a
 * point and has no surface. */
static int add_area_light_surface(scene *s, const light *l)
{
    if (!(l->radius > 0))
        return 0;
    object o;
    memset(&o, 0, sizeof o);
    o.kind = OBJ_DISK;
    o.light_surface = true;
    vec3 z = v3(0, 0, 1), axis = v3_cross(z, l->normal);
    double angle = atan2(v3_length(axis), v3_dot(z, l->normal));
    transform place = xf_translate(l->position);
    transform turn = v3_length2(axis) > 0 ? xf_rotate(axis, angle) : angle > 1 ? xf_rotate(v3(1, 0, 0), angle)
                                                                               : xf_identity();
    transform size = xf_scale(v3(l->radius, l->radius, l->radius));
    transform t = xf_compose(&place, &turn);
    o.xf = xf_compose(&t, &size);
    material m = material_default();
    m.color[MAT_KE] = l->color;
    int mid = scene_add_material(s, &m);
    if (mid < 0)
        return -1;
    o.material = (uint32_t)mid;
    return scene_add_object(s, &o) < 0 ? -1 : 0;
}

int scene_add_light(scene *s, const light *l)
{
    if (l->kind == LIGHT_AREA && add_area_light_surface(s, l) < 0)
        return -1;
    SCENE_ADD(lights, n_lights, cap_lights, l);
}
int scene_add_object(scene *s, const object *o) { SCENE_ADD(objects, n_objects, cap_objects, o); }
int scene_add_texture(scene *s, texture *t) { SCENE_ADD(textures, n_textures, cap_textures, t); }
int scene_add_mesh(scene *s, mesh *m) { SCENE_ADD(meshes, n_meshes, cap_meshes, &m); }

size_t mesh_memory_bytes(const mesh *m)
{
    size_t per_vertex = 3 + (m->normals ? 3 : 0) + (m->uvs ? 2 : 0) + (m->vertex_material ? 1 : 0);
    return m->n_vertices * per_vertex * 4 + m->n_triangles * 3 * sizeof(uint32_t);
}

prism_status scene_take_mesh_memory(scene *s, const mesh *m, const char *path, prism_error *err)
{
    char what[64];
    snprintf(what, sizeof what, "a mesh of %zu triangles", m->n_triangles);
    return memory_budget_take(&s->budget, mesh_memory_bytes(m), path, what, err);
}



void scene_free(scene *s)
{
    if (!s)
        return;
    mesh_build_ahead_finish(&s->build_ahead); /* before the meshes go */
    for (size_t i = 0; i < s->n_textures; i++)
        free(s->textures[i].texels);
    for (size_t i = 0; i < s->n_meshes; i++)
        mesh_free(s->meshes[i]);
    scene_accel_free(s->accel);
    free(s->accel_ids);
    rain_free(s);
    free(s->lights);
    free(s->materials);
    free(s->textures);
    free(s->objects);
    free(s->meshes);
    free(s);
}

void prism_scene_free(prism_scene *s) { scene_free(s); }

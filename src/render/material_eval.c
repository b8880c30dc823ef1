/* material_eval.c - the material seen at a hit: textures looked up at the
 * hit's (u,v) and, for meshes with per-vertex materials, the three vertex
 * materials blended barycentrically (as the course renderer does). */
#include "scene_trace.h"

static void blend(material *out, const material *a, const material *b, const material *c, double w0, double w1,
                  double w2)
{
    *out = *a;
    for (int i = 0; i < MAT_N_COLORS; i++) {
        rgb x = rgb_add(rgb_add(rgb_scale(a->color[i], w0), rgb_scale(b->color[i], w1)), rgb_scale(c->color[i], w2));
        out->color[i] = x;
    }
    for (int i = 0; i < MAT_N_SCALARS; i++)
        out->scalar[i] = a->scalar[i] * w0 + b->scalar[i] * w1 + c->scalar[i] * w2;
}

void surface_material(const scene *s, const surface_hit *hit, material *out)
{
    const object *o = &s->objects[hit->object];
    *out = s->materials[o->material];
    if (o->kind == OBJ_MESH) {
        const mesh *m = s->meshes[o->mesh];
        if (m->vertex_material) {
            const uint32_t *ix = m->indices + 3 * (size_t)hit->prim;
            blend(out, &s->materials[m->vertex_material[ix[0]]], &s->materials[m->vertex_material[ix[1]]],
                  &s->materials[m->vertex_material[ix[2]]], 1 - hit->b1 - hit->b2, hit->b1, hit->b2);
        }
    }
    if (!material_has_maps(out))
        return;
    for (int i = 0; i < MAT_N_COLORS; i++) {
        if (out->color_map[i] < 0)
            continue;
        /* One lookup per texture (a checker is often both ka and kd). */
        int j = 0;
        while (j < i && out->color_map[j] != out->color_map[i])
            j++;
        out->color[i] = j < i ? out->color[j] : texture_lookup(&s->textures[out->color_map[i]], hit->u, hit->v);
    }
    for (int i = 0; i < MAT_N_SCALARS; i++) {
        if (out->scalar_map[i] >= 0) {
            rgb c = texture_lookup(&s->textures[out->scalar_map[i]], hit->u, hit->v);
            double lum = 0.299 * c.r + 0.587 * c.g + 0.114 * c.b;
            out->scalar[i] = i == MAT_SHININESS ? 128 * lum : lum;
        }
    }
}

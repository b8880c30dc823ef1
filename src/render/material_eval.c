/* material_eval.c - the material seen at a hit: textures looked up at the
 * hit's (u,v) and, for meshes with per-vertex materials, the three vertex
 * materials blended barycentrically (as the course renderer does). */
#include "scene_trace.h"

#include "../scene/texture.h"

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

/* material_has_maps without its branches: some map id is >= 0 exactly when
 * the AND of all of them has its sign bit clear. */
static bool has_maps(const material *m)
{
    const int *c = m->color_map, *x = m->scalar_map;
    _Static_assert(MAT_N_COLORS == 6 && MAT_N_SCALARS == 2, "has_maps reads every map");
    return (c[0] & c[1] & c[2] & c[3] & c[4] & c[5] & x[0] & x[1]) >= 0;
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
    if (!has_maps(out))
        return;
    const int *map = out->color_map;
    /* bit i: colour i reads a texture (its id's sign bit clear) */
    unsigned mapped = ((~(unsigned)map[0] >> 31) | (~(unsigned)map[1] >> 31) << 1 | (~(unsigned)map[2] >> 31) << 2 |
                       (~(unsigned)map[3] >> 31) << 3 | (~(unsigned)map[4] >> 31) << 4 |
                       (~(unsigned)map[5] >> 31) << 5);
    int odd = -1; /* the parity of the last checker looked up, of size checks */
    double checks = 0;
    for (unsigned left = mapped; left; left &= left - 1) {
        int i = __builtin_ctz(left), id = map[i];
        /* One lookup per texture (a checker is often both ka and kd), and
         * one parity for checkers of one size (ka and kd as two checkers). */
        unsigned before = mapped & ((1u << i) - 1);
        while (before && map[__builtin_ctz(before)] != id)
            before &= before - 1;
        if (before) {
            out->color[i] = out->color[__builtin_ctz(before)];
            continue;
        }
        const texture *t = &s->textures[id];
        if (t->kind != TEX_CHECKER) {
            out->color[i] = texture_lookup(t, hit->u, hit->v);
            continue;
        }
        if (odd < 0 || checks != t->checks_per_unit)
            odd = texture_checker_odd(t, hit->u, hit->v), checks = t->checks_per_unit;
        out->color[i] = odd ? t->odd : t->even;
    }
    for (int i = 0; i < MAT_N_SCALARS; i++) {
        if (out->scalar_map[i] >= 0) {
            rgb c = texture_lookup(&s->textures[out->scalar_map[i]], hit->u, hit->v);
            double lum = 0.299 * c.r + 0.587 * c.g + 0.114 * c.b;
            out->scalar[i] = i == MAT_SHININESS ? 128 * lum : lum;
        }
    }
}

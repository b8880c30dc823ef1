/* material_eval.c - the material seen at a hit: textures looked up at the
 * hit's (u,v) and, for meshes with per-vertex materials, the three vertex
 * materials blended barycentrically (as the course renderer does). */
#include "scene_trace.h"

#include <math.h>
#include <stddef.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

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

/* Bit i for map i of m (the colours, then the scalars) that reads a
 * texture: the ids' sign bits clear. */
static inline unsigned map_bits(const material *m)
{
    _Static_assert(MAT_N_COLORS == 6 && MAT_N_SCALARS == 2, "map_bits reads every map");
#ifdef __SSE2__
    /* the eight ids lie in a row: two sign masks */
    _Static_assert(offsetof(material, scalar_map) == offsetof(material, color_map) + 6 * sizeof(int),
                   "color_map and scalar_map adjacent");
    const __m128i *ids = (const __m128i *)(const void *)m->color_map;
    unsigned neg = (unsigned)_mm_movemask_ps(_mm_castsi128_ps(_mm_loadu_si128(ids))) |
                   (unsigned)_mm_movemask_ps(_mm_castsi128_ps(_mm_loadu_si128(ids + 1))) << 4;
#else
    const int *c = m->color_map, *x = m->scalar_map;
    unsigned neg = (unsigned)c[0] >> 31 | ((unsigned)c[1] >> 31) << 1 | ((unsigned)c[2] >> 31) << 2 |
                   ((unsigned)c[3] >> 31) << 3 | ((unsigned)c[4] >> 31) << 4 | ((unsigned)c[5] >> 31) << 5 |
                   ((unsigned)x[0] >> 31) << 6 | ((unsigned)x[1] >> 31) << 7;
#endif
    return ~neg & 0xffu;
}

/* The mapped fields of out (bits of map_bits) looked up at the hit's uv. */
static __attribute__((noinline)) void resolve_maps(const scene *s, const surface_hit *hit, material *out, unsigned mapped)
{
    const int *map = out->color_map;
    bool odd = false; /* the parity of the last checker looked up, of size checks */
    double checks = NAN;
    for (unsigned left = mapped & 0x3f; left; left &= left - 1) {
        int i = __builtin_ctz(left), id = map[i];
        const texture *t = &s->textures[id];
        if (t->kind == TEX_CHECKER) {
            /* one parity for checkers of one size (ka and kd as two checkers) */
            if (!(checks == t->checks_per_unit))
                odd = texture_checker_odd(t, hit->u, hit->v), checks = t->checks_per_unit;
            out->color[i] = odd ? t->odd : t->even;
            continue;
        }
        /* one lookup per image (a texture is often both ka and kd) */
        unsigned before = mapped & ((1u << i) - 1);
        while (before && map[__builtin_ctz(before)] != id)
            before &= before - 1;
        out->color[i] = before ? out->color[__builtin_ctz(before)] : texture_lookup(t, hit->u, hit->v);
    }
    for (int i = 0; i < MAT_N_SCALARS; i++) {
        if (mapped >> (MAT_N_COLORS + i) & 1) {
            rgb c = texture_lookup(&s->textures[out->scalar_map[i]], hit->u, hit->v);
            double lum = 0.299 * c.r + 0.587 * c.g + 0.114 * c.b;
            out->scalar[i] = i == MAT_SHININESS ? 128 * lum : lum;
        }
    }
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
    unsigned mapped = map_bits(out);
    if (mapped)
        resolve_maps(s, hit, out, mapped);
}

bool material_checker_forms(const scene *s, const material *m, material out[2], const texture **checker)
{
    unsigned mapped = map_bits(m);
    if (!mapped || mapped >> MAT_N_COLORS)
        return false;
    const texture *first = NULL;
    out[0] = out[1] = *m;
    for (unsigned left = mapped; left; left &= left - 1) {
        int i = __builtin_ctz(left);
        const texture *t = &s->textures[m->color_map[i]];
        if (t->kind != TEX_CHECKER || (first && !(t->checks_per_unit == first->checks_per_unit)))
            return false;
        if (!first)
            first = t;
        out[0].color[i] = t->even, out[1].color[i] = t->odd;
    }
    *checker = first;
    return true;
}

const material *surface_material_ref(const scene *s, const surface_hit *hit, material *storage)
{
    const object *o = &s->objects[hit->object];
    const material *m = &s->materials[o->material];
    if ((o->kind == OBJ_MESH && s->meshes[o->mesh]->vertex_material) || map_bits(m) != 0) {
        surface_material(s, hit, storage);
        return storage;
    }
    return m;
}

/* texture.c - texture lookup (bilinear, wrapping; procedural checker) and
 * images decoded by io/image_read.c into TEX_IMAGE textures, a cache by path.
 * Conventions: u right, v up, v = 0 the bottom row; texel (i, j) sits at
 * (u, v) = (i / (W-1), j / (H-1)), so the outer texels lie on the edges of
 * [0,1]^2: the course renderer's mapping (it matches ref/ simple/texture_map
 * at 54.9 dB, against 35.8 dB with centres at (i + 0.5) / W). Texel indices
 * wrap outside [0,1]. */
#include "texture.h"
#include "../io/image_read.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Index in [0, n) of integer i taken modulo n (i may be negative). */
static int wrap_index(double i, int n)
{
    double m = fmod(i, (double)n);
    if (m < 0)
        m += n;
    int k = (int)m;
    return k >= n ? n - 1 : k; /* m may round up to n for tiny negative i */
}

static rgb texel(const texture *t, int x, int row_from_bottom)
{
    const float *p = t->texels + 3 * ((size_t)(t->height - 1 - row_from_bottom) * (size_t)t->width + (size_t)x);
    return rgb_make(p[0], p[1], p[2]);
}

bool texture_checker_odd_far(double a, double b)
{
    /* fmod keeps huge or negative sums exact. */
    double sum = floor(a) + floor(b);
    return fmod(sum, 2.0) != 0;
}

rgb texture_lookup(const texture *t, double u, double v)
{
    if (t->kind == TEX_CHECKER)
        return texture_checker_odd(t, u, v) ? t->odd : t->even;
    if (!t->texels || t->width <= 0 || t->height <= 0 || !isfinite(u) || !isfinite(v))
        return rgb_gray(0);
    /* Continuous texel coordinates: texel i at x = i. */
    double x = u * (t->width - 1), y = v * (t->height - 1);
    double x0 = floor(x), y0 = floor(y);
    double fx = x - x0, fy = y - y0;
    int xa = wrap_index(x0, t->width), xb = wrap_index(x0 + 1, t->width);
    int ya = wrap_index(y0, t->height), yb = wrap_index(y0 + 1, t->height);
    rgb c00 = texel(t, xa, ya), c10 = texel(t, xb, ya), c01 = texel(t, xa, yb), c11 = texel(t, xb, yb);
    rgb bottom = rgb_add(rgb_scale(c00, 1 - fx), rgb_scale(c10, fx));
    rgb top = rgb_add(rgb_scale(c01, 1 - fx), rgb_scale(c11, fx));
    return rgb_add(rgb_scale(bottom, 1 - fy), rgb_scale(top, fy));
}

int texture_load(scene *s, const char *path, prism_error *err)
{
    int w, h;
    float *texels;
    double t0 = scene_clock();
    prism_status st = image_read_rgb(path, &s->budget, &w, &h, &texels, err);
    s->timings.textures += scene_clock() - t0;
    if (st != PRISM_OK)
        return -1;
    texture t;
    memset(&t, 0, sizeof t);
    t.kind = TEX_IMAGE;
    t.width = w;
    t.height = h;
    t.texels = texels;
    int id = scene_add_texture(s, &t);
    if (id < 0) {
        free(texels);
        memory_budget_give(&s->budget, (size_t)w * (size_t)h * 3 * sizeof(float));
        prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory adding a texture");
    }
    return id;
}

void texture_cache_init(texture_cache *c) { memset(c, 0, sizeof *c); }

void texture_cache_free(texture_cache *c)
{
    for (size_t i = 0; i < c->n; i++)
        free(c->paths[i]);
    free(c->paths);
    free(c->ids);
    name_table_free(&c->index);
    memset(c, 0, sizeof *c);
}

static const char *cached_path(const void *user, uint32_t i) { return ((const texture_cache *)user)->paths[i]; }

int texture_cache_load(texture_cache *c, scene *s, const char *path, prism_error *err)
{
    long known = name_table_find(&c->index, path, cached_path, c);
    if (known >= 0)
        return c->ids[known];
    if (c->n == c->cap) {
        size_t ncap = c->cap ? 2 * c->cap : 8;
        char **np = realloc(c->paths, ncap * sizeof *np);
        if (!np)
            goto nomem;
        c->paths = np;
        int *ni = realloc(c->ids, ncap * sizeof *ni);
        if (!ni)
            goto nomem;
        c->ids = ni;
        c->cap = ncap;
    }
    char *copy = strdup(path);
    if (!copy)
        goto nomem;
    int id = texture_load(s, path, err);
    if (id < 0) {
        free(copy);
        return -1;
    }
    if (!name_table_insert(&c->index, copy, (uint32_t)c->n)) {
        free(copy);
        goto nomem;
    }
    c->paths[c->n] = copy;
    c->ids[c->n] = id;
    c->n++;
    return id;
nomem:
    prism_set_error(err, PRISM_ERR_NOMEM, path, 0, 0, "out of memory in the texture cache");
    return -1;
}

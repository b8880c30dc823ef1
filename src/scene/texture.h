/* texture.h - image textures for materials and the environment cube map:
 * PNG/BMP files decoded by io/image_read.h, and a path cache so that a file used by
 * many materials loads once. Lookup (texture_lookup) is declared in scene.h. */
#ifndef PRISM_TEXTURE_H
#define PRISM_TEXTURE_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "../base/name_table.h"
#include "../io/image_read.h"
#include "scene.h"

/* Largest accepted width or height, in texels. */
#define TEXTURE_MAX_SIDE IMAGE_MAX_SIDE

/* Loads a .png or .bmp file into a new TEX_IMAGE texture of s. Texels are the
 * stored values / 255 (or / 65535 for 16-bit PNG), no sRGB decoding: the
 * course renderer uses raw values. Returns the texture id, or -1 with *err
 * filled (PRISM_ERR_IO, PRISM_ERR_RANGE or PRISM_ERR_NOMEM). */
int texture_load(scene *s, const char *path, prism_error *err);

/* texture_checker_odd where u or v times the checks reaches 2^52. */
bool texture_checker_odd_far(double a, double b);

/* A TEX_CHECKER's square at (u, v): true for t->odd, false for t->even
 * (what texture_lookup picks). Checkers of one size share it. Inline: the
 * near case is a few instructions, on every hit of a checkered surface. */
static inline bool texture_checker_odd(const texture *t, double u, double v)
{
    /* Parity of floor(u c) + floor(v c). Below 2^52 floor is a truncation
     * and a step and the sum an exact integer: its parity is a bit. */
    double a = u * t->checks_per_unit, b = v * t->checks_per_unit;
    if (fabs(a) < 4503599627370496.0 && fabs(b) < 4503599627370496.0) {
        int64_t ia = (int64_t)a, ib = (int64_t)b;
        ia -= (double)ia > a;
        ib -= (double)ib > b;
        return ((ia + ib) & 1) != 0;
    }
    return texture_checker_odd_far(a, b);
}

/* Path -> texture id, owned by one loader run. */
typedef struct {
    char **paths;
    int *ids;
    size_t n, cap;
    name_table index; /* path -> position in paths */
} texture_cache;

void texture_cache_init(texture_cache *c);
void texture_cache_free(texture_cache *c);
/* texture_load through the cache: the same path string gives the same id. */
int texture_cache_load(texture_cache *c, scene *s, const char *path, prism_error *err);

#endif

/* environment.c - what a ray that escapes the scene sees: the cube map when
 * one is set (OpenGL face convention), else the background colour. */
#include "environment.h"

#include <math.h>

rgb environment_radiance(const scene *s, vec3 d)
{
    if (!s->has_cubemap)
        return s->background;
    vec3 a = v3_abs(d);
    int face;
    double sc, tc, ma;
    if (a.x >= a.y && a.x >= a.z) {
        face = d.x > 0 ? 0 : 1, ma = a.x;
        sc = d.x > 0 ? -d.z : d.z, tc = -d.y;
    } else if (a.y >= a.z) {
        face = d.y > 0 ? 2 : 3, ma = a.y;
        sc = d.x, tc = d.y > 0 ? d.z : -d.z;
    } else {
        face = d.z > 0 ? 4 : 5, ma = a.z;
        sc = d.z > 0 ? d.x : -d.x, tc = -d.y;
    }
    if (!(ma > 0) || s->cubemap[face] < 0)
        return s->background;
    double u = 0.5 * (sc / ma + 1), v_down = 0.5 * (tc / ma + 1);
    return texture_lookup(&s->textures[s->cubemap[face]], u, 1 - v_down);
}

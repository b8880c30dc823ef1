/* environment.c - what a ray that escapes the scene sees: the cube map when
 * one is set (OpenGL faces, left-handed), else the background colour, plus the
 * disks of directional lights that have an angular radius (a visible sun). */
#include "environment.h"

#include <math.h>

/* Radiance of the sun disks that d looks into: a light of irradiance E
 * spread evenly over a disk of solid angle 2 pi (1 - cos r) has radiance
 * E / (2 pi (1 - cos r)), so its shading and its disk agree. */
static rgb sun_disks(const scene *s, vec3 d)
{
    rgb L = rgb_gray(0);
    vec3 u = d;
    bool unit = false;
    for (size_t i = 0; i < s->n_lights; i++) {
        const light *li = &s->lights[i];
        if (li->kind != LIGHT_DIRECTIONAL || !(li->angular_radius > 0))
            continue;
        if (!unit) /* only where a sun is seen: most scenes have none */
            u = v3_normalize(d), unit = true;
        double c = cos(li->angular_radius);
        if (v3_dot(u, v3_neg(li->direction)) >= c)
            L = rgb_add(L, rgb_scale(li->color, 1 / (2 * M_PI * (1 - c))));
    }
    return L;
}

static rgb cube_or_background(const scene *s, vec3 d);

bool environment_is_background(const scene *s)
{
    if (s->has_cubemap)
        return false;
    for (size_t i = 0; i < s->n_lights; i++)
        if (s->lights[i].kind == LIGHT_DIRECTIONAL && s->lights[i].angular_radius > 0)
            return false;
    return true;
}

rgb environment_radiance(const scene *s, vec3 d) { return rgb_add(cube_or_background(s, d), sun_disks(s, d)); }

static rgb cube_or_background(const scene *s, vec3 d)
{
    if (!s->has_cubemap)
        return s->background;
    /* The faces follow the OpenGL convention in a left-handed frame (the
     * course's orientation_convention.png: standing inside, +z is in front
     * with +x to its right), so the right-handed world direction is looked
     * up with z negated. This is what the course renderer does: ref_cubemap/
     * matches only this way. */
    d.z = -d.z;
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

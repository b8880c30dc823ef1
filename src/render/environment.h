/* environment.h - radiance arriving along escaping rays (cube map or background). */
#ifndef PRISM_ENVIRONMENT_H
#define PRISM_ENVIRONMENT_H

#include "../scene/scene.h"

/* d need not be unit length. */
rgb environment_radiance(const scene *s, vec3 d);

/* Is environment_radiance the background colour plus black for every d (no
 * cube map, no directional light with a visible disk)? */
bool environment_is_background(const scene *s);

#endif

/* environment.h - radiance arriving along escaping rays (cube map or background). */
#ifndef PRISM_ENVIRONMENT_H
#define PRISM_ENVIRONMENT_H

#include "../scene/scene.h"

/* d need not be unit length. */
rgb environment_radiance(const scene *s, vec3 d);

#endif

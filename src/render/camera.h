/* camera.h - the pinhole camera: eye rays through the image plane.
 * Camera vectors are used raw, as the course renderer does (FORMAT.md):
 * direction = look + (x - 0.5) u + (y - 0.5) v for image coordinates x, y in
 * [0,1] with y up, u = (up x -look) h aspect, v = up h, h = 2 tan(fov/2). */
#ifndef PRISM_CAMERA_H
#define PRISM_CAMERA_H

#include "../math/ray.h"
#include "../scene/scene.h"

typedef struct {
    vec3 eye, look, u, v;
} camera;

/* The camera for opt's image (width, height, compat). The image's shape sets
 * the frame's, so that no image shape stretches the scene: the span the
 * scene's frame gives its shorter side goes to the image's shorter side
 * (pbrt's rule), which at the scene's own shape (the default size) is the
 * scene's frame exactly. Under opt->compat the course's rule holds instead:
 * the vertical span from fov and the horizontal from the scene's aspect,
 * whatever the image's shape, and the fov converted with the course's PI
 * (COURSE_PI in course_model.h), as --compat reproduces its rays. */
camera camera_make(const camera_desc *d, const prism_render_options *opt);
/* x, y in [0,1]: x to the right, y up. The direction is normalized. */
static inline ray camera_ray(const camera *c, double x, double y)
{
    vec3 dir = v3_add(c->look, v3_add(v3_scale(c->u, x - 0.5), v3_scale(c->v, y - 0.5)));
    return ray_make(c->eye, v3_normalize(dir));
}

#endif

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

/* compat: the field of view converted with the course's PI (COURSE_PI in
 * course_model.h), as --compat reproduces the course renderer's rays. */
camera camera_make(const camera_desc *d, bool compat);
/* x, y in [0,1]: x to the right, y up. The direction is normalized. */
ray camera_ray(const camera *c, double x, double y);

#endif

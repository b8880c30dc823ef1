/* camera.c - eye rays (Ray Tracing II, "For every pixel, construct a ray from the eye"). */
#include "camera.h"

#include <math.h>
#include <stdbool.h>

#include "course_model.h"

camera camera_make(const camera_desc *d, const prism_render_options *opt)
{
    /* --compat converts the field of view with the course's PI (COURSE_PI). */
    double pi = opt->compat ? COURSE_PI : M_PI;
    double h = d->fov_deg > 0 ? 2 * tan(d->fov_deg * pi / 360.0) : 1.0;
    /* The frame's extents in units of h: the scene's own (aspect wide, 1
     * high) when the image has the scene's shape (to the pixel: the default
     * size is rounded from the aspect) or under the course's rule. */
    double across = d->aspect, up = 1;
    double w = opt->width, ht = opt->height, image_aspect = w / ht;
    bool scene_shape = fabs(w - ht * d->aspect) <= 0.5 || fabs(ht - w / d->aspect) <= 0.5;
    if (!opt->compat && !scene_shape && image_aspect > 0 && d->aspect > 0) {
        double shorter = fmin(d->aspect, 1); /* the scene frame's shorter side */
        across = image_aspect >= 1 ? shorter * image_aspect : shorter;
        up = image_aspect >= 1 ? shorter : shorter / image_aspect;
    }
    camera c;
    c.eye = d->position;
    c.look = d->look;
    c.u = v3_scale(v3_cross(d->up, v3_neg(d->look)), h * across);
    c.v = v3_scale(d->up, h * up);
    return c;
}

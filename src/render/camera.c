/* camera.c - eye rays (Ray Tracing II, "For every pixel, construct a ray from the eye"). */
#include "camera.h"

#include <math.h>

#include "course_model.h"

camera camera_make(const camera_desc *d, bool compat)
{
    double pi = compat ? COURSE_PI : M_PI;
    double h = d->fov_deg > 0 ? 2 * tan(d->fov_deg * pi / 360.0) : 1.0;
    camera c;
    c.eye = d->position;
    c.look = d->look;
    c.u = v3_scale(v3_cross(d->up, v3_neg(d->look)), h * d->aspect);
    c.v = v3_scale(d->up, h);
    return c;
}

ray camera_ray(const camera *c, double x, double y)
{
    vec3 dir = v3_add(c->look, v3_add(v3_scale(c->u, x - 0.5), v3_scale(c->v, y - 0.5)));
    return ray_make(c->eye, v3_normalize(dir));
}

/* scene_view.c - prism_scene_set_view: the camera overrides of `prism render
 * --eye --look-at --up --fov`, applied to a loaded scene's camera. Given
 * vectors are orthonormalised (the course's raw, possibly skewed vectors
 * are the scene file's business, not an override's). */
#include <math.h>

#include "scene.h"

static vec3 v3_of(const double a[3]) { return v3(a[0], a[1], a[2]); }

prism_status prism_scene_set_view(prism_scene *s, const prism_view *v, prism_error *err)
{
    if (!s || !v)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "prism_scene_set_view: NULL argument");
    camera_desc c = s->camera;
    vec3 eye = v->has_eye ? v3_of(v->eye) : c.position;
    vec3 look = c.look;
    if (v->has_look_at) {
        look = v3_sub(v3_of(v->look_at), eye);
        if (!(v3_length(look) > 0))
            return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0,
                                   "the camera cannot look at the point it stands on (--eye equals --look-at)");
    }
    vec3 up = v->has_up ? v3_of(v->up) : c.up;
    if (!(v3_length(up) > 0))
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "the up vector has no length");
    if (v->has_fov && !(v->fov_deg > 0 && v->fov_deg < 180))
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "field of view %g outside (0, 180) degrees",
                               v->fov_deg);
    if (v->has_eye || v->has_look_at || v->has_up) {
        look = v3_normalize(look);
        vec3 ortho = v3_sub(up, v3_scale(look, v3_dot(up, look)));
        if (!(v3_length(ortho) > 1e-9 * v3_length(up)))
            return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0,
                                   "the up vector is parallel to the view direction: choose another --up");
        c.position = eye;
        c.look = look;
        c.up = v3_normalize(ortho);
    }
    if (v->has_fov)
        c.fov_deg = v->fov_deg;
    s->camera = c;
    return PRISM_OK;
}

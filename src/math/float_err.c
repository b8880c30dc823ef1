/* float_err.c - ray-origin offsetting from hit-point error bounds (pbrt-v4, Physically
 * Based Rendering 4th ed., section 6.8.6). */
#include "float_err.h"

vec3 offset_ray_origin(vec3 p, vec3 p_err, vec3 n, vec3 w)
{
    double len = v3_length(n);
    len = len > DBL_MIN ? len : DBL_MIN; /* fmax(len, DBL_MIN), NaN included */
    /* The error box projected on the unit normal. */
    double d = v3_dot(v3_abs(n), p_err) / len;
    /* Why 2x: the origin itself is later rounded and re-transformed into object
     * space; doubling keeps it outside the box after those roundings. */
    d *= 2.0;
    vec3 offset = v3_scale(n, d / len);
    if (v3_dot(w, n) < 0)
        offset = v3_neg(offset);
    vec3 po = v3_add(p, offset);
    /* Round away from p so the offset survives the final addition's rounding. */
    if (offset.x > 0) po.x = next_up(po.x); else if (offset.x < 0) po.x = next_down(po.x);
    if (offset.y > 0) po.y = next_up(po.y); else if (offset.y < 0) po.y = next_down(po.y);
    if (offset.z > 0) po.z = next_up(po.z); else if (offset.z < 0) po.z = next_down(po.z);
    return po;
}

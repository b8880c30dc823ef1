/* trace_pixel.c - prism_trace_pixel: one pixel sample traced again with the
 * recorder attached (ray_tree.h), with the frame's own sample positions and
 * integrator settings (pixel_sample.h); with caustics, the pixel's photon
 * gather too (ray_tree_caustics.c). */
#include <stdlib.h>

#include "../base/error.h"
#include "camera.h"
#include "pixel_sample.h"
#include "ray_tree.h"

prism_status prism_trace_pixel(const prism_scene *s, const prism_render_options *opt, int x, int y, int k,
                               prism_ray_tree **out, prism_error *err)
{
    *out = NULL;
    prism_status st = render_options_check(s, opt, err);
    if (st != PRISM_OK)
        return st;
    if (x < 0 || y < 0 || x >= opt->width || y >= opt->height)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "pixel (%d, %d) is outside the %dx%d image", x, y,
                               opt->width, opt->height);
    int strata = pixel_strata(opt);
    if (k < 0 || k >= strata * strata)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "sample %d outside 0..%d (%d samples per pixel)", k,
                               strata * strata - 1, strata * strata);
    ray_tree *t = ray_tree_create(s);
    if (!t)
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for a ray tree");
    whitted w = render_integrator(s, opt);
    w.tree = t;
    camera cam = camera_make(&s->camera, opt);
    rgb c = pixel_sample_radiance(&w, &cam, opt, strata, x, y, k);
    if (opt->caustics) {
        rgb caustic;
        st = ray_tree_add_caustics(t, s, opt, x, y, &caustic, err);
        if (st != PRISM_OK) {
            prism_ray_tree_free(t);
            return st;
        }
        c = rgb_add(c, caustic);
    }
    ray_tree_finish(t, c);
    *out = t;
    return PRISM_OK;
}

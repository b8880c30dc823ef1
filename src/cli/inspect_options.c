/* inspect_options.c - render options for the inspector's commands
 * (inspect_options.h). */
#include "inspect_options.h"
#include "output.h"

#include <string.h>

void inspect_options_default(inspect_options *io)
{
    prism_render_options d;
    prism_render_options_default(&d);
    memset(io, 0, sizeof *io);
    io->spp = d.spp;
    io->depth = d.max_depth;
    io->n_wavelengths = d.n_wavelengths;
    io->min_weight = d.min_weight;
}

prism_status inspect_load_scene(const char *path, const inspect_options *io, prism_scene **out, prism_error *err)
{
    prism_status st = prism_scene_load(path, out, err);
    if (st == PRISM_OK && io->cubemap)
        st = prism_scene_set_cubemap(*out, io->cubemap, err);
    return st;
}

int inspect_render_options(const prism_scene *scene, const inspect_options *io, prism_render_options *opt)
{
    prism_render_options_default(opt);
    int width = io->width, height = io->height;
    int status = output_image_size(scene, 0, &width, &height);
    if (status)
        return status;
    opt->width = width;
    opt->height = height;
    opt->spp = io->spp;
    opt->max_depth = io->depth;
    opt->compat = io->compat;
    opt->spectral = io->spectral;
    opt->n_wavelengths = io->n_wavelengths;
    opt->min_weight = io->min_weight;
    opt->caustics = io->caustics;
    opt->photons = io->photons;
    opt->passes = io->passes;
    opt->radius = io->radius;
    return 0;
}

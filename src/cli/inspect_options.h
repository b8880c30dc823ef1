/* inspect_options.h - the render options `prism trace-pixel` and `prism
 * serve` take, named and checked as `prism render` names them, and the
 * scene loading and image size they share (inspect_options.c). */
#ifndef PRISM_INSPECT_OPTIONS_H
#define PRISM_INSPECT_OPTIONS_H

#include "cli.h"
#include "prism.h"

typedef struct {
    int width, height;      /* 0: from the scene's aspect ratio, 512 wide */
    int spp, depth, compat, spectral, n_wavelengths;
    double min_weight;
    const char *cubemap;
    int caustics, passes;   /* render's photon options */
    long photons;
    double radius;
} inspect_options;

void inspect_options_default(inspect_options *io);

/* The option-table lines, as in render's table. */
#define INSPECT_RENDER_OPTIONS(io)                                                                                     \
    CLI_INT("width", 'w', "W", &(io).width, 1, 65536, "image width (default 512)"),                                   \
        CLI_INT("height", 'H', "H", &(io).height, 1, 65536, "image height (default: from the width and the aspect)"), \
        CLI_INT("spp", 's', "N", &(io).spp, 1, 65536, "samples per pixel, stratified (default 1)"),                   \
        CLI_INT("depth", 'd', "N", &(io).depth, 0, 64, "reflection/refraction recursion limit (default 5)"),          \
        CLI_FLAG("compat", 0, &(io).compat, "the course renderer: a ray through each pixel's lower-left corner"),     \
        CLI_STRING("cubemap", 0, "FACE", &(io).cubemap, "environment cube map; the other five faces are found by name"), \
        CLI_FLAG("spectral", 0, &(io).spectral, "trace every path spectrally (default: past dispersive surfaces)"),   \
        CLI_INT("wavelengths", 0, "N", &(io).n_wavelengths, 1, 64, "wavelengths per spectral bundle (default 16)"),   \
        CLI_DOUBLE("min-weight", 0, "W", &(io).min_weight, 0, 1, "cut paths whose weight is below W (default 1/256)"), \
        CLI_FLAG("caustics", 0, &(io).caustics, "add caustics by photon mapping (the pixel's gather joins the tree)"), \
        CLI_LONG("photons", 0, "N", &(io).photons, 1, 4294967296.0, "photons per pass (default 800000)"),              \
        CLI_INT("passes", 0, "N", &(io).passes, 1, 1000000, "photon passes (default 8)"),                             \
        CLI_POSITIVE("radius", 0, "R", &(io).radius, "starting gather radius in scene units (default: from the scene's size)")

/* Loads path (and the cube map). */
prism_status inspect_load_scene(const char *path, const inspect_options *io, prism_scene **out, prism_error *err);

/* prism_render_options for the scene: the image size from the aspect ratio
 * where not given. Returns 0, or 2 after one line when the size is absurd. */
int inspect_render_options(const prism_scene *scene, const inspect_options *io, prism_render_options *opt);

#endif

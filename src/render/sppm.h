/* sppm.h - caustics by stochastic progressive photon mapping (Hachisuka &
 * Jensen 2009). Each pass every pixel sends one jittered eye path through
 * mirrors and glass to its first diffuse hit (its visible point), the lights
 * send photons (photon_trace.h), and each visible point gathers the photons
 * within its pixel's radius; the pixel's photon count N, radius R and flux
 * tau then shrink as N' = N + alpha M, R' = R sqrt(N'/(N + M)),
 * tau' = (tau + Phi) (R'/R)^2 with alpha = 2/3, so the estimate
 * tau / (pi R^2 N_emitted) converges. The result is added to the Whitted
 * image, whose shadow rays do not pass glass while caustics are on (the light
 * through the glass arrives as photons instead). */
#ifndef PRISM_SPPM_H
#define PRISM_SPPM_H

#include "prism.h"
#include "../scene/scene.h"

#define SPPM_ALPHA (2.0 / 3.0)
#define SPPM_DEFAULT_PHOTONS 800000
#define SPPM_DEFAULT_PASSES 8

/* The radius a render starts from when opt->radius is 0: photons of a pass
 * spread over the scene's bounding sphere (diameter D) would put about 16
 * in a disk of this radius: D sqrt(16 / (pi N)). Where a pixel's first
 * gather finds more than SPPM_START_PHOTONS photons, its radius is first
 * narrowed to hold about that many. */
#define SPPM_START_PHOTONS 100
double sppm_default_radius(const scene *s, long photons_per_pass);
/* That count grows with the photons per pass beyond SPPM_START_BASE (100
 * per 200000, at most SPPM_START_MAX), so a pixel starts from the same
 * radius whether its photons come in many small passes or few large ones. */
#define SPPM_START_BASE 200000
#define SPPM_START_MAX 1024
int sppm_start_photons(long photons_per_pass);

/* One pixel's gather, for the inspector (ray_tree.h): point sppm_stats.probe
 * at one with x, y set (a pixel of the region) and sppm_render fills it. */
typedef struct {
    int x, y;
    bool visible;          /* the last pass found a visible point */
    vec3 point, normal;    /* that pass's visible point */
    double last_radius;    /* the radius it gathered in */
    uint64_t last_found;   /* photons found there */
    rgb last_flux;         /* their flux, times the eye path's weight */
    uint32_t last_pass;    /* that pass's number (its photons' hash key) */
    double radius, photons;/* R and N after the last pass */
    rgb flux;              /* tau */
    rgb value;             /* tau / (pi R^2 N_emitted): what the pixel gets */
} sppm_probe;

/* What a caustic render did, for tests and benchmarks. */
typedef struct {
    sppm_probe *probe;       /* NULL, or one pixel to report on (kept by sppm_render) */
    int passes;              /* passes completed */
    uint64_t photons_traced; /* photons emitted */
    uint64_t photons_stored;
    uint64_t photons_gathered; /* photon-visible point pairs within a radius */
    /* Wall and CPU (process) seconds in the phases: tracing photons, building
     * the search structure, eye paths and gathers. */
    double seconds_photons, seconds_build, seconds_gather;
    double cpu_photons, cpu_build, cpu_gather;
} sppm_stats;

/* Internal settings, for tests and benchmarks (renders use the defaults). */
typedef enum { SPPM_STORE_KDTREE, SPPM_STORE_GRID } sppm_store;
typedef struct {
    sppm_store store;            /* the photons' search structure */
    double lambda_lo, lambda_hi; /* the photons' wavelengths; 0, 0 = 380-780 nm */
} sppm_config;
#define SPPM_CONFIG_DEFAULT ((sppm_config){SPPM_STORE_KDTREE, 0, 0})

/* Adds the caustic radiance of the region x0..x1, y0..y1 of the image of
 * opt->width x opt->height into img (which holds the region). Passes are
 * numbered from first_pass (0 in renders): each pass's random numbers are
 * hashed from its number, so other first passes give independent renders. */
prism_status sppm_render(const scene *s, const prism_render_options *opt, int x0, int y0, int x1, int y1,
                         uint32_t first_pass, prism_image *img, sppm_stats *stats, prism_error *err);
/* The same with internal settings: the search structure, and a band of
 * wavelengths for the photons (a test renders each band of Newton's
 * spectrum on its own to find where it lands). */
prism_status sppm_render_config(const scene *s, const prism_render_options *opt, const sppm_config *cfg, int x0,
                                int y0, int x1, int y1, uint32_t first_pass, prism_image *img, sppm_stats *stats,
                                prism_error *err);

#endif

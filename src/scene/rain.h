/* rain.h - rain in the scene model: a box of water drops, seen as a participating medium
 * (docs/scene-format.md, "Rain"). Drops are far larger than the wavelength, so extinction is
 * grey and set by their geometric cross section (the diffracted half of the extinction
 * paradox stays within a fraction of a degree of the beam, inside the sun's disk, and is
 * counted as unscattered); the phase function comes from optics/droplet_phase.h. What a ray
 * sees of it is computed in render/medium.c. */
#ifndef PRISM_SCENE_RAIN_H
#define PRISM_SCENE_RAIN_H

#include "../optics/droplet_phase.h"
#include "scene.h"

/* Highest order a rain block may ask for, and its default. */
#define RAIN_DEFAULT_ORDERS 6
#define RAIN_DEFAULT_SAMPLES 8
#define RAIN_MAX_SAMPLES 256

/* What one light looks like scattered by the drops. */
typedef struct {
    const droplet_phase *phase; /* NULL: the light is not scattered (only directional lights are) */
    float *rgb;                 /* 3 x phase->n_bins: linear sRGB of E(lambda) p(theta, lambda) over the
                                 * table's wavelengths, E the light's colour as a spectrum */
} rain_light;

typedef struct rain_medium {
    vec3 lo, hi;       /* world-space box */
    double sigma;      /* extinction = scattering per unit length: density x pi r^2 */
    dispersion disp;   /* the drops' index of refraction */
    int max_order;     /* highest order p of the phase function */
    int samples;       /* stratified samples along each ray's path through the box */
    rain_light *lights;/* one per scene light, filled by rain_prepare */
} rain_medium;

/* Appends a medium (copied; its lights are built later). Returns its index or -1. */
int scene_add_rain(scene *s, const rain_medium *m);

/* Tabulates the phase functions (one per drop material, order and sun radius, shared
 * between media) and each light's colour table. Called by scene_prepare; preparing again
 * reuses the tables. */
prism_status rain_prepare(scene *s, prism_error *err);

/* Frees the media and the tables (scene_free). */
void rain_free(scene *s);

#endif

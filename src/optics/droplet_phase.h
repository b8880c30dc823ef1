/* droplet_phase.h - the phase function of a spherical drop in geometric optics,
 * tabulated by tracing a parallel beam through one sphere with Prism's own
 * interface code (refract_dir, reflect_dir, fresnel_amplitudes), per
 * wavelength, and binning the exit directions by scattering angle with their
 * Fresnel weights, order by order: p = 0 external reflection, 1 straight
 * through, 2 the primary bow (one internal reflection), 3 the secondary, ...
 * Then convolved with the sun's disk. Diffraction and Airy's wave corrections
 * are not modelled (see docs/scene-format.md, "Rain").
 * Sources: van de Hulst, Light Scattering by Small Particles (1957), ch. 12-13;
 * Sadeghi et al., "Physically-based simulation of rainbows", ACM TOG 31(1), 2012. */
#ifndef PRISM_OPTICS_DROPLET_PHASE_H
#define PRISM_OPTICS_DROPLET_PHASE_H

#include <stdbool.h>

#include "dispersion.h"

/* Highest order droplet_phase_build traces. */
#define DROPLET_MAX_ORDER 12

typedef struct {
    int first_order, last_order; /* orders p kept, 0 <= first <= last <= DROPLET_MAX_ORDER (default 0..6) */
    double sun_radius;           /* angular radius of the light's disk, radians (0: a point source) */
    int n_segments;              /* impact-parameter intervals (default 8192, equal incident power each) */
    double bin_width;            /* scattering-angle bin, radians (default 0.02 degrees) */
    double lambda_min, lambda_step; /* tabulated wavelengths lambda_min + k step, nm */
    int n_lambda;                /* default: 80 strata centres over [380, 780] nm, 382.5 .. 777.5 */
    bool absolute;               /* false (default): integrates to one over the sphere; true: the
                                  * fraction of the power incident on the drop's cross section,
                                  * per steradian (what the tests compare with van de Hulst) */
} droplet_phase_options;

typedef struct droplet_phase {
    droplet_phase_options opt; /* as used (defaults filled in) */
    dispersion disp;           /* the drop's material */
    int n_bins;                /* bins over [0, pi]; bin i is [i w, (i+1) w), w = opt.bin_width */
    float *table;              /* n_lambda x n_bins, per steradian, wavelength-major */
    /* Fraction of the power incident on the cross section that leaves in order p, per
     * wavelength: order_power[k * (DROPLET_MAX_ORDER + 1) + p]. Before normalisation. */
    double *order_power;
} droplet_phase;

void droplet_phase_options_default(droplet_phase_options *opt);

/* Tabulates the phase function of a sphere of material d (index relative to the outside,
 * taken as air) under opt (NULL: defaults). Returns false on out of memory or options out
 * of range, leaving *out zeroed. Deterministic; takes ~0.1 s for the defaults. */
bool droplet_phase_build(droplet_phase *out, const dispersion *d, const droplet_phase_options *opt);

void droplet_phase_free(droplet_phase *dp);

/* Phase function (per steradian) at scattering angle theta (radians, between the incident
 * and the scattered direction; pi is straight back) and wavelength lambda_nm: linear in
 * theta between bin centres and in lambda between tabulated wavelengths (clamped at the
 * ends). */
double droplet_phase_eval(const droplet_phase *dp, double lambda_nm, double theta);

/* One tabulated wavelength's row of n_bins values. */
static inline const float *droplet_phase_row(const droplet_phase *dp, int k)
{
    return dp->table + (long)k * dp->n_bins;
}

/* Do two option sets give the same table (the cache key, with the material)? */
bool droplet_phase_same(const droplet_phase *dp, const dispersion *d, const droplet_phase_options *opt);

/* Scattering angle of the Descartes (minimum-deviation) ray of order p >= 2 in a sphere of
 * relative index n, radians, or NAN where that order has no caustic. For choosing where the
 * impact parameters must be dense; the tests derive it separately. */
double droplet_descartes_angle(double n, int p);

#endif

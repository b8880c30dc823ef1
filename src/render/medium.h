/* medium.h - what rain (scene/rain.h) does to light travelling along a ray: the drops
 * scatter the directional lights' light towards the ray's origin (single scattering, with
 * the light's transmittance through the rain and its visibility by a shadow ray) and dim
 * what lies behind by exp(-tau). Multiple scattering is left out. The integrator calls
 * medium_radiance once per ray segment in air, and medium_transmittance for shadow rays. */
#ifndef PRISM_MEDIUM_H
#define PRISM_MEDIUM_H

#include "../math/color.h"
#include "../math/ray.h"
#include "../scene/scene.h"
#include "scene_trace.h"

/* Radiance arriving at r's origin along r when radiance `behind` arrives at r(t_end)
 * (t_end in units of |r.dir|; INFINITY when the ray leaves the scene): behind T(0, t_end)
 * plus the light the rain scatters into the ray over (0, t_end). lambda > 0: at that
 * wavelength (behind's channels all hold it, so does the result); 0: linear sRGB. jitter is
 * the pixel sample's random number in [0, 1) (the integrator's lambda_jitter): hashed here
 * into a dimension of its own, it places the stratified samples along each medium's segment.
 * With no rain on the segment, or optical depth 0, returns behind unchanged. No
 * allocation. */
rgb medium_radiance(const scene *s, const ray *r, double t_end, rgb behind, double lambda, double jitter,
                    trace_stats *stats);

/* One rain box's share of medium_radiance along r, for the inspector (ray_tree.h): where r
 * crosses it (t0..t1 in units of |r.dir|), its optical depth there, its samples, and the
 * light its drops scatter into r as seen from r's origin. */
typedef struct {
    size_t medium;
    double t0, t1, tau;
    int samples;
    rgb inscatter;
} medium_segment;

/* The segments medium_radiance sums (same arguments), in the order of s->media; writes at
 * most max and returns how many there are. Their inscatter sums to what medium_radiance adds
 * to behind e^(-sum tau). */
int medium_segments(const scene *s, const ray *r, double t_end, double lambda, double jitter, medium_segment *out,
                    int max);

/* The rain's (grey) transmittance along r over (0, t_max), t in units of |r.dir|. */
double medium_transmittance(const scene *s, const ray *r, double t_max);

#endif

/* fresnel.h - how much light a smooth dielectric interface reflects: exact unpolarised
 * Fresnel equations and Schlick's approximation. Directions are in reflect_refract.h.
 * Source: Ray Tracing II lecture (Fresnel term, Schlick); Born & Wolf, Principles of Optics 1.5. */
#ifndef PRISM_OPTICS_FRESNEL_H
#define PRISM_OPTICS_FRESNEL_H

#include <stdbool.h>

/* Fresnel amplitude coefficients for light incident from eta_i onto eta_t, with
 * cos_i = |cos| of the incidence angle (taken as absolute value, clamped to 1).
 * s = perpendicular (TE), p = parallel (TM) polarisation, with the sign convention
 * rs = (ni ci - nt ct)/(ni ci + nt ct), rp = (nt ci - ni ct)/(nt ci + ni ct),
 * ts = 2 ni ci/(ni ci + nt ct), tp = 2 ni ci/(nt ci + ni ct).
 * *cos_t gets the cosine of the transmitted angle. Any output pointer may be NULL.
 * Returns false (outputs untouched) at or past total internal reflection. */
bool fresnel_amplitudes(double cos_i, double eta_i, double eta_t,
                        double *rs, double *rp, double *ts, double *tp, double *cos_t);

/* Exact unpolarised reflectance (Rs + Rp)/2 for light from eta_i onto eta_t; cos_i is
 * |cos| of the incidence angle on the eta_i side. Returns 1 at or past the critical angle.
 * The transmitted fraction is 1 - R (no absorption at the interface). */
double fresnel_dielectric(double cos_i, double eta_i, double eta_t);

/* Normal-incidence reflectance R0 = ((eta_i - eta_t)/(eta_i + eta_t))^2. */
double fresnel_r0(double eta_i, double eta_t);

/* Schlick's approximation R0 + (1 - R0)(1 - c)^5. c is cos_i when eta_i <= eta_t and the
 * cosine of the transmitted angle when eta_i > eta_t: R is symmetric in the two sides of an
 * interface, and Schlick fits the curve seen from the rarer side, so leaving a dense medium
 * we evaluate it there. Returns 1 past the critical angle. */
double fresnel_schlick(double cos_i, double eta_i, double eta_t);

#endif

/* reflect_refract.h - mirror and refracted directions at a smooth interface (Snell's law).
 * How much light goes each way is in fresnel.h; index of refraction per wavelength in dispersion.h.
 * Source: Ray Tracing II lecture (mirror reflection, Snell-Descartes law, total internal reflection). */
#ifndef PRISM_OPTICS_REFLECT_REFRACT_H
#define PRISM_OPTICS_REFLECT_REFRACT_H

#include <math.h>
#include <stdbool.h>

#include "math/vec3.h"

/* Mirror of the incident direction d (travelling towards the surface) about the unit
 * normal n: d - 2 (d.n) n. Either orientation of n gives the same result; |result| = |d|. */
static inline vec3 reflect_dir(vec3 d, vec3 n)
{
    /* The normal component of d is negated, the tangential one kept; the sign
     * of n cancels because n appears twice. Inline: it is on every hit. */
    return v3_madd(d, n, -2.0 * v3_dot(d, n));
}

/* Refracted direction of the unit incident direction d through an interface with unit
 * normal n, going from index eta_i into eta_t (eta_i sin_i = eta_t sin_t). n may face either
 * way: it is flipped to the incident side (d.n <= 0) inside. Returns false, leaving *t_out
 * untouched, on total internal reflection (sin_t > 1); at exactly the critical angle the
 * result is the grazing (tangent) direction. On success *t_out is unit length, lies in the
 * plane of d and n, and points into the eta_t side. eta_i, eta_t > 0. */
static inline bool refract_dir(vec3 d, vec3 n, double eta_i, double eta_t, vec3 *t_out)
{
    double cos_i = -v3_dot(d, n);
    if (cos_i < 0) { /* n was on the transmitted side: use the incident-side normal */
        n = v3_neg(n);
        cos_i = -cos_i;
    }
    if (cos_i > 1) /* |d.n| may exceed 1 by rounding; keep sin^2 >= 0 */
        cos_i = 1;
    double eta = eta_i / eta_t;
    /* Snell: sin_t = eta sin_i, so sin_t^2 = eta^2 (1 - cos_i^2). */
    double sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if (sin2_t > 1.0)
        return false;
    double cos_t = sqrt(1.0 - sin2_t);
    /* Tangential part of t is eta times that of d (d + cos_i n); its normal part is
     * -cos_t n. Sum: eta d + (eta cos_i - cos_t) n, unit when d and n are. */
    vec3 t = v3_madd(v3_scale(d, eta), n, eta * cos_i - cos_t);
    /* Renormalise: d and n are unit only to rounding, and callers chain many refractions. */
    *t_out = v3_normalize(t);
    return true;
}


/* Critical angle in radians, asin(eta_t / eta_i), for light going from eta_i into eta_t.
 * Total internal reflection exists only when eta_i > eta_t; otherwise returns NAN (test
 * with isnan). */
double critical_angle(double eta_i, double eta_t);

#endif

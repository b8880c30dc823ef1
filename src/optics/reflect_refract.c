/* reflect_refract.c - mirror and Snell refraction directions; see reflect_refract.h.
 * Fresnel weights are in fresnel.c. Source: Ray Tracing II lecture; the vector form of
 * Snell's law is the one in pbrt-v4 (Refract, bxdfs.h), derived again below. */
#include "reflect_refract.h"

#include <math.h>

bool refract_dir(vec3 d, vec3 n, double eta_i, double eta_t, vec3 *t_out)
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

double critical_angle(double eta_i, double eta_t)
{
    if (!(eta_i > eta_t) || !(eta_t > 0))
        return NAN;
    return asin(eta_t / eta_i);
}

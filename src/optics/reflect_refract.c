/* reflect_refract.c - mirror and Snell refraction directions; see reflect_refract.h.
 * Fresnel weights are in fresnel.c. Source: Ray Tracing II lecture; the vector form of
 * Snell's law is the one in pbrt-v4 (Refract, bxdfs.h), derived again below. */
#include "reflect_refract.h"

#include <math.h>

double critical_angle(double eta_i, double eta_t)
{
    if (!(eta_i > eta_t) || !(eta_t > 0))
        return NAN;
    return asin(eta_t / eta_i);
}

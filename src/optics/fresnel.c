/* fresnel.c - exact dielectric Fresnel reflectance and Schlick's fit; see fresnel.h.
 * Directions are in reflect_refract.c. Source: Born & Wolf 1.5.2 (amplitude
 * coefficients); Schlick, "An Inexpensive BRDF Model", Computer Graphics Forum 13(3), 1994. */
#include "fresnel.h"

#include <math.h>
#include <stddef.h>

/* cos of the transmitted angle from Snell's law, or -1 at/past total internal reflection. */
static double transmitted_cos(double cos_i, double eta_i, double eta_t)
{
    double eta = eta_i / eta_t;
    double sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if (sin2_t >= 1.0)
        return -1.0;
    return sqrt(1.0 - sin2_t);
}

static double clamp_cos(double c)
{
    c = fabs(c);
    return c > 1.0 ? 1.0 : c;
}

bool fresnel_amplitudes(double cos_i, double eta_i, double eta_t,
                        double *rs, double *rp, double *ts, double *tp, double *cos_t)
{
    cos_i = clamp_cos(cos_i);
    double ct = transmitted_cos(cos_i, eta_i, eta_t);
    if (ct < 0)
        return false;
    double s_den = eta_i * cos_i + eta_t * ct;
    double p_den = eta_t * cos_i + eta_i * ct;
    if (rs) *rs = (eta_i * cos_i - eta_t * ct) / s_den;
    if (rp) *rp = (eta_t * cos_i - eta_i * ct) / p_den;
    if (ts) *ts = 2.0 * eta_i * cos_i / s_den;
    if (tp) *tp = 2.0 * eta_i * cos_i / p_den;
    if (cos_t) *cos_t = ct;
    return true;
}

double fresnel_dielectric(double cos_i, double eta_i, double eta_t)
{
    double rs, rp;
    if (!fresnel_amplitudes(cos_i, eta_i, eta_t, &rs, &rp, NULL, NULL, NULL))
        return 1.0;
    /* At grazing incidence both denominators vanish only if cos_i = ct = 0, which is the
     * TIR boundary handled above; otherwise rs, rp -> -1, 1 and R -> 1 smoothly. */
    return 0.5 * (rs * rs + rp * rp);
}

double fresnel_r0(double eta_i, double eta_t)
{
    double r = (eta_i - eta_t) / (eta_i + eta_t);
    return r * r;
}

double fresnel_schlick(double cos_i, double eta_i, double eta_t)
{
    double c = clamp_cos(cos_i);
    if (eta_i > eta_t) {
        c = transmitted_cos(c, eta_i, eta_t);
        if (c < 0)
            return 1.0;
    }
    double r0 = fresnel_r0(eta_i, eta_t);
    double m = 1.0 - c;
    double m2 = m * m;
    return r0 + (1.0 - r0) * m2 * m2 * m;
}

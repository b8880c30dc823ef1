/* dispersion.c - index of refraction versus wavelength; see dispersion.h.
 * The refraction itself is in reflect_refract.c. Coefficient sources are cited at the
 * catalogue below; the Abbe model is a two-term Cauchy fit through the d, F and C lines. */
#include "dispersion.h"

#include <math.h>
#include <string.h>

/* Daimon & Masumura, "Measurement of the refractive index of distilled water from the
 * near-infrared region to the ultraviolet region", Applied Optics 46(18), 3811-3820 (2007),
 * 20.0 C: n^2 - 1 = sum B_k L/(L - C_k), L = lambda^2 in um^2 (vacuum wavelength),
 * valid 0.182-1.129 um. That is the absolute index at the vacuum wavelength; the glass data
 * are relative to air at the air wavelength, as a renderer with air at n = 1 wants, so water
 * is converted with the index of standard air, 1.000273 (20 C, 101.325 kPa; it varies by
 * 7e-6 over the visible, far below the 1e-4 the catalogue is good for). */
#define N_AIR 1.000273
static const double water_b[4] = {5.684027565e-1, 1.726177391e-1, 2.086189578e-2, 1.130748688e-1};
static const double water_c[4] = {5.101829712e-3, 1.821153936e-2, 2.620722293e-2, 1.069792721e1};

double dispersion_index(const dispersion *d, double lambda_nm)
{
    double um = lambda_nm * 1e-3;
    double l2 = um * um;
    switch (d->kind) {
    case DISPERSION_NONE:
        return d->c[0] > 0 ? d->c[0] : 1.0;
    case DISPERSION_ABBE:
    case DISPERSION_CAUCHY:
        return d->c[0] + d->c[1] / l2;
    case DISPERSION_SELLMEIER: {
        double n2 = 1.0;
        for (int k = 0; k < 3; k++)
            n2 += d->c[k] * l2 / (l2 - d->c[k + 3]);
        return sqrt(n2);
    }
    case DISPERSION_WATER_DAIMON: {
        double vac = um * N_AIR;
        l2 = vac * vac;
        double n2 = 1.0;
        for (int k = 0; k < 4; k++)
            n2 += water_b[k] * l2 / (l2 - water_c[k]);
        return sqrt(n2) / N_AIR;
    }
    default:
        return 1.0;
    }
}

dispersion dispersion_constant(double n)
{
    dispersion d = {DISPERSION_NONE, {n, 0, 0, 0, 0, 0}};
    return d;
}

dispersion dispersion_from_abbe(double n_d, double V_d)
{
    if (!(V_d > 0) || !isfinite(V_d))
        return dispersion_constant(n_d);
    double lf = PRISM_LAMBDA_F * 1e-3, lc = PRISM_LAMBDA_C * 1e-3, ld = PRISM_LAMBDA_D * 1e-3;
    /* n_F - n_C = B (1/lf^2 - 1/lc^2) = (n_d - 1)/V_d fixes B; n(ld) = n_d fixes A. */
    double b = (n_d - 1.0) / (V_d * (1.0 / (lf * lf) - 1.0 / (lc * lc)));
    double a = n_d - b / (ld * ld);
    dispersion d = {DISPERSION_ABBE, {a, b, n_d, V_d, 0, 0}};
    return d;
}

double dispersion_abbe_number(const dispersion *d)
{
    double nf = dispersion_index(d, PRISM_LAMBDA_F);
    double nd = dispersion_index(d, PRISM_LAMBDA_D);
    double nc = dispersion_index(d, PRISM_LAMBDA_C);
    if (nf == nc)
        return INFINITY;
    return (nd - 1.0) / (nf - nc);
}

typedef struct {
    const char *name;
    dispersion model;
} glass_entry;

static const glass_entry catalogue[] = {
    /* Schott N-BK7 data sheet (Schott optical glass catalogue), Sellmeier B1..3, C1..3 (um^2). */
    {"BK7", {DISPERSION_SELLMEIER,
             {1.03961212, 0.231792344, 1.01046945, 0.00600069867, 0.0200179144, 103.560653}}},
    /* I. H. Malitson, "Interspecimen comparison of the refractive index of fused silica",
     * JOSA 55(10), 1205-1209 (1965): resonances at 0.0684043, 0.1162414, 9.896161 um. */
    {"fused_silica", {DISPERSION_SELLMEIER,
                      {0.6961663, 0.4079426, 0.8974794,
                       0.0684043 * 0.0684043, 0.1162414 * 0.1162414, 9.896161 * 9.896161}}},
    /* Schott SF11 data sheet (Schott optical glass catalogue). */
    {"SF11", {DISPERSION_SELLMEIER,
              {1.73759695, 0.313747346, 1.89878101, 0.013188707, 0.0623068142, 155.23629}}},
    /* Daimon & Masumura 2007, 20.0 C; coefficients in water_b/water_c above. */
    {"water", {DISPERSION_WATER_DAIMON, {0, 0, 0, 0, 0, 0}}},
    /* F. Peter, "Ueber Brechungsindizes und Absorptionskonstanten des Diamanten zwischen 644
     * und 226 mu", Z. Physik 15, 358-368 (1923): two-term Sellmeier, resonances 0.1750 and
     * 0.1060 um. */
    {"diamond", {DISPERSION_SELLMEIER, {0.3306, 4.3356, 0.0, 0.1750 * 0.1750, 0.1060 * 0.1060, 0.0}}},
};

bool dispersion_from_glass(const char *name, dispersion *out)
{
    if (!name || !out)
        return false;
    for (size_t i = 0; i < sizeof catalogue / sizeof catalogue[0]; i++) {
        if (strcmp(catalogue[i].name, name) == 0) {
            *out = catalogue[i].model;
            return true;
        }
    }
    return false;
}

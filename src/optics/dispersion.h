/* dispersion.h - index of refraction as a function of wavelength (Abbe, Cauchy, Sellmeier)
 * and a small catalogue of real glasses and liquids. Wavelength sampling is in spectrum.h.
 * Sources: Schott optical glass data sheets; Malitson 1965; Daimon & Masumura 2007; Peter 1923. */
#ifndef PRISM_OPTICS_DISPERSION_H
#define PRISM_OPTICS_DISPERSION_H

#include <stdbool.h>

/* Fraunhofer lines (nm) that define n_F, n_d, n_C and the Abbe number V_d. */
#define PRISM_LAMBDA_F 486.1327 /* hydrogen F */
#define PRISM_LAMBDA_D 587.5618 /* helium d */
#define PRISM_LAMBDA_C 656.2725 /* hydrogen C */

typedef enum {
    DISPERSION_NONE = 0,     /* constant: c[0] = n (0 or less reads as 1, so a zeroed struct is vacuum) */
    DISPERSION_ABBE = 1,     /* c[0] = A, c[1] = B (um^2) of a Cauchy fit; c[2] = n_d, c[3] = V_d as given */
    DISPERSION_CAUCHY = 2,   /* n = c[0] + c[1] / lambda_um^2 (c[1] in um^2) */
    DISPERSION_SELLMEIER = 3,/* n^2 = 1 + sum_k c[k] L/(L - c[k+3]), L = lambda_um^2, c[3..5] in um^2 */
    /* Daimon & Masumura 2007, distilled water at 20.0 C: a four-term Sellmeier, whose eight
     * coefficients do not fit in c[6], so they live in dispersion.c; c[] is unused. */
    DISPERSION_WATER_DAIMON = 4
} dispersion_kind;

typedef struct {
    int kind;    /* a dispersion_kind */
    double c[6]; /* coefficients, meaning per kind above */
} dispersion;

/* Index of refraction at lambda_nm, relative to air and at the wavelength in air (the
 * convention of glass catalogues; water is converted, see dispersion.c). Unknown kinds
 * return 1. */
double dispersion_index(const dispersion *d, double lambda_nm);

/* Cauchy model n = A + B/lambda^2 through n_d at the d line with n_F - n_C = (n_d - 1)/V_d:
 * B = (n_d - 1) / (V_d (1/lambda_F^2 - 1/lambda_C^2)), A = n_d - B/lambda_d^2 (lambda in um).
 * V_d <= 0 or non-finite gives a non-dispersive model with n = n_d. */
dispersion dispersion_from_abbe(double n_d, double V_d);

/* Constant index n (DISPERSION_NONE). */
dispersion dispersion_constant(double n);

/* V_d = (n_d - 1)/(n_F - n_C) recomputed from the model; INFINITY when n_F == n_C. */
double dispersion_abbe_number(const dispersion *d);

/* Catalogue: "BK7" (Schott N-BK7), "fused_silica" (Malitson), "SF11" (Schott SF11),
 * "water" (Daimon & Masumura, 20 C), "diamond" (Peter). Case-sensitive. Returns false and
 * leaves *out untouched for an unknown name or a NULL argument. */
bool dispersion_from_glass(const char *name, dispersion *out);

#endif

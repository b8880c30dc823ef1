/* spectrum.h - colour science for spectral transport: CIE 1931 matching functions, XYZ and
 * linear sRGB, RGB -> spectrum (Smits 1999), stratified wavelength bundles and their
 * conversion back to RGB, and CIELAB Delta E 1976. Index of refraction per wavelength is in
 * dispersion.h. Sources: Wyman, Sloan & Shirley, JCGT 2(2) 2013; Smits, JGT 4(4) 1999. */
#ifndef PRISM_OPTICS_SPECTRUM_H
#define PRISM_OPTICS_SPECTRUM_H

#include "math/color.h"

/* The visible range a bundle covers, nm. */
#define PRISM_LAMBDA_MIN 380.0
#define PRISM_LAMBDA_MAX 780.0

/* Largest bundle spectrum_bundle_to_rgb and the tests expect a caller to use; only a hint
 * for fixed-size arrays, nothing in this module depends on it. */
#define PRISM_MAX_WAVELENGTHS 64

/* What rgb_to_spectrum builds. */
enum {
    SPECTRUM_REFLECTANCE = 0, /* a surface albedo: the result is clamped to [0, 1] */
    SPECTRUM_ILLUMINANT = 1   /* an emitted radiance: clamped to >= 0 only */
};

/* CIE 1931 2-degree colour-matching functions at lambda_nm, from the multi-lobe piecewise-
 * Gaussian fit of Wyman, Sloan & Shirley, "Simple Analytic Approximations to the CIE XYZ
 * Color Matching Functions", JCGT 2(2), 1-11, 2013 (eq. 2 and its table). Defined for any
 * lambda (it decays to 0 outside the visible range). Any pointer may be NULL. */
void cie_xyz_bar(double lambda_nm, double *x, double *y, double *z);

/* Exact integrals of the three fitted functions over [PRISM_LAMBDA_MIN, PRISM_LAMBDA_MAX]
 * (nm), in closed form with erf. Any pointer may be NULL. */
void cie_xyz_bar_integrals(double *x_int, double *y_int, double *z_int);

/* CIE XYZ to linear sRGB (IEC 61966-2-1 primaries, D65 white; matrix from the primaries as
 * in Lindbloom's tables), and its inverse. Y = 1 is the luminance of rgb (1,1,1). */
rgb xyz_to_linear_srgb(double X, double Y, double Z);
void linear_srgb_to_xyz(rgb c, double *X, double *Y, double *Z);

/* Which basis spectra rgb_to_spectrum_basis blends. */
enum {
    SPECTRUM_BASIS_SRGB = 0,     /* Smits' method re-fitted to linear sRGB and our CMFs (default) */
    SPECTRUM_BASIS_SMITS1999 = 1 /* Smits' published 10-sample table, kept for comparison */
};

/* Value at lambda_nm of a spectrum whose colour is the linear-sRGB triple c, by the method of
 * Smits, "An RGB-to-Spectrum Conversion for Reflectances", Journal of Graphics Tools 4(4),
 * 11-22, 1999: spectrum = min * white + (mid - min) * (secondary of the two larger channels)
 * + (max - mid) * (primary of the largest), a piecewise-linear map, so a colour round-trips
 * exactly when the seven basis spectra do. Smits' published table was fitted for other
 * primaries and matching functions and misses sRGB green by Delta E76 ~18, so the default
 * basis is his construction (smoothest spectrum in [0, 1] with the target colour) re-solved
 * for linear sRGB, the Wyman fit and spectrum_bundle_to_rgb's white balance (see
 * tests/optics/gen_smits_srgb_basis.c). Smits publishes reflectance spectra only; they serve
 * lights too (kind SPECTRUM_ILLUMINANT, not clamped above), since the white basis is the
 * equal-energy spectrum that spectrum_bundle_to_rgb maps to (1, 1, 1). Negative components
 * of c are treated as 0; reflectances are clamped to [0, 1]. */
double rgb_to_spectrum(rgb c, double lambda_nm, int kind);
double rgb_to_spectrum_basis(rgb c, double lambda_nm, int kind, int basis);

/* n wavelengths stratified over [PRISM_LAMBDA_MIN, PRISM_LAMBDA_MAX): stratum k holds
 * lambda_k = MIN + (k + jitter01) (MAX - MIN)/n, one shared jitter in [0, 1) (values
 * outside are wrapped into it), ascending. Deterministic. n >= 1. */
void spectrum_sample_wavelengths(int n, double jitter01, double *lambda_out);

/* Linear sRGB of a bundle of n radiance samples at wavelengths drawn uniformly over
 * [MIN, MAX] (as spectrum_sample_wavelengths does): the Monte Carlo estimate
 * XYZ = (MAX - MIN)/n sum_k L_k (xbar, ybar, zbar)(lambda_k), divided by the integral of
 * ybar (so a constant spectrum 1 has Y = 1), then converted to linear sRGB and white-
 * balanced per channel (von Kries in RGB) so that the equal-energy spectrum 1 maps to
 * exactly (1, 1, 1). n <= 0 gives black. */
rgb spectrum_bundle_to_rgb(const double *lambda, const double *radiance, int n);

/* CIE 1976 colour difference between two linear-sRGB colours, through XYZ and CIELAB
 * with the D65 white of rgb (1,1,1) (Y = 1). */
double delta_e76(rgb a, rgb b);

#endif

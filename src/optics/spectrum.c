/* spectrum.c - CIE matching functions, sRGB, Smits RGB -> spectrum, wavelength bundles and
 * Delta E; see spectrum.h. Dispersion models are in dispersion.c. Sources: Wyman, Sloan &
 * Shirley, JCGT 2(2) 2013; Smits, JGT 4(4) 1999; CIE 15:2004 (CIELAB). */
#include "spectrum.h"

#include <math.h>

/* ---- CIE 1931 fit ---- */

/* One lobe of the Wyman-Sloan-Shirley fit: a Gaussian whose inverse width is inv_lo left
 * of the peak mu and inv_hi right of it (all in nm and 1/nm). */
typedef struct {
    double weight, mu, inv_lo, inv_hi;
} lobe;

/* Multi-lobe fit, JCGT 2(2) 2013, equation 2 and its coefficients (there given as widths
 * sigma; here 1/sigma). xbar has a small negative lobe near 501 nm. */
static const lobe x_lobes[3] = {
    {1.056, 599.8, 0.0264, 0.0323},
    {0.362, 442.0, 0.0624, 0.0374},
    {-0.065, 501.1, 0.0490, 0.0382},
};
static const lobe y_lobes[2] = {
    {0.821, 568.8, 0.0213, 0.0247},
    {0.286, 530.9, 0.0613, 0.0322},
};
static const lobe z_lobes[2] = {
    {1.217, 437.0, 0.0845, 0.0278},
    {0.681, 459.0, 0.0385, 0.0725},
};

static double lobes_eval(const lobe *l, int n, double lambda)
{
    double s = 0;
    for (int i = 0; i < n; i++) {
        double t = (lambda - l[i].mu) * (lambda < l[i].mu ? l[i].inv_lo : l[i].inv_hi);
        s += l[i].weight * exp(-0.5 * t * t);
    }
    return s;
}

void cie_xyz_bar(double lambda_nm, double *x, double *y, double *z)
{
    if (x) *x = lobes_eval(x_lobes, 3, lambda_nm);
    if (y) *y = lobes_eval(y_lobes, 2, lambda_nm);
    if (z) *z = lobes_eval(z_lobes, 2, lambda_nm);
}

/* Integral over [a, b] of exp(-(t tau)^2 / 2) with t = lambda - mu on one side of mu:
 * sqrt(pi/2)/tau (erf(tau (b - mu)/sqrt2) - erf(tau (a - mu)/sqrt2)). */
static double half_gauss_integral(double a, double b, double mu, double tau)
{
    const double k = sqrt(0.5);
    const double sqrt_half_pi = 1.2533141373155003; /* sqrt(pi/2); M_PI is not ISO C */
    return sqrt_half_pi / tau * (erf(tau * (b - mu) * k) - erf(tau * (a - mu) * k));
}

static double lobes_integral(const lobe *l, int n, double a, double b)
{
    double s = 0;
    for (int i = 0; i < n; i++) {
        double mu = l[i].mu;
        double lo = fmin(b, mu), hi = fmax(a, mu);
        double v = 0;
        if (a < lo) v += half_gauss_integral(a, lo, mu, l[i].inv_lo);
        if (hi < b) v += half_gauss_integral(hi, b, mu, l[i].inv_hi);
        s += l[i].weight * v;
    }
    return s;
}

void cie_xyz_bar_integrals(double *x_int, double *y_int, double *z_int)
{
    if (x_int) *x_int = lobes_integral(x_lobes, 3, PRISM_LAMBDA_MIN, PRISM_LAMBDA_MAX);
    if (y_int) *y_int = lobes_integral(y_lobes, 2, PRISM_LAMBDA_MIN, PRISM_LAMBDA_MAX);
    if (z_int) *z_int = lobes_integral(z_lobes, 2, PRISM_LAMBDA_MIN, PRISM_LAMBDA_MAX);
}

/* Integrals of the fit over [380, 780] nm, as cie_xyz_bar_integrals computes them in
 * closed form (test_spectrum checks the two agree); kept as constants because
 * spectrum_bundle_to_rgb runs once per camera sample. */
#define XBAR_INTEGRAL 106.713668655568
#define YBAR_INTEGRAL 106.943789384932
#define ZBAR_INTEGRAL 106.806303597270

/* ---- XYZ <-> linear sRGB ---- */

/* sRGB primaries (0.64,0.33), (0.30,0.60), (0.15,0.06) and white D65 (0.3127,0.3290),
 * normalised so Y = 1 at rgb (1,1,1); values as tabulated by B. Lindbloom. */
rgb xyz_to_linear_srgb(double X, double Y, double Z)
{
    return rgb_make(3.2404542 * X - 1.5371385 * Y - 0.4985314 * Z,
                    -0.9692660 * X + 1.8760108 * Y + 0.0415560 * Z,
                    0.0556434 * X - 0.2040259 * Y + 1.0572252 * Z);
}

void linear_srgb_to_xyz(rgb c, double *X, double *Y, double *Z)
{
    *X = 0.4124564 * c.r + 0.3575761 * c.g + 0.1804375 * c.b;
    *Y = 0.2126729 * c.r + 0.7151522 * c.g + 0.0721750 * c.b;
    *Z = 0.0193339 * c.r + 0.1191920 * c.g + 0.9503041 * c.b;
}

/* ---- Smits 1999 RGB -> spectrum ---- */

/* A set of seven basis spectra (white, cyan, magenta, yellow, red, green, blue) sampled at
 * n points evenly spaced over [lo, hi] nm, linearly interpolated, end values held outside. */
enum { S_WHITE, S_CYAN, S_MAGENTA, S_YELLOW, S_RED, S_GREEN, S_BLUE, S_COUNT };
typedef struct {
    int n;            /* samples per spectrum */
    double lo, hi;    /* nm of the first and last sample */
    const double *v;  /* S_COUNT rows of n values */
} basis_table;

/* Smits' published basis spectra, JGT 4(4) 1999: 10 samples from 380 to 720 nm. They were
 * fitted for other primaries and matching functions than ours; test_spectrum measures their
 * round trip (mean Delta E76 ~3.5, max ~18 for sRGB green), which is why they are not the
 * default. */
static const double smits1999[S_COUNT][10] = {
    {1.0000, 1.0000, 0.9999, 0.9993, 0.9992, 0.9998, 1.0000, 1.0000, 1.0000, 1.0000},
    {0.9710, 0.9426, 1.0007, 1.0007, 1.0007, 1.0007, 0.1564, 0.0000, 0.0000, 0.0000},
    {1.0000, 1.0000, 0.9685, 0.2229, 0.0000, 0.0458, 0.8369, 1.0000, 1.0000, 0.9959},
    {0.0001, 0.0000, 0.1088, 0.6651, 1.0000, 1.0000, 0.9996, 0.9586, 0.9685, 0.9840},
    {0.1012, 0.0515, 0.0000, 0.0000, 0.0000, 0.0000, 0.8325, 1.0149, 1.0149, 1.0149},
    {0.0000, 0.0000, 0.0273, 0.7937, 1.0000, 0.9418, 0.1719, 0.0000, 0.0000, 0.0025},
    {1.0000, 1.0000, 0.8916, 0.3323, 0.0000, 0.0000, 0.0003, 0.0369, 0.0483, 0.0496},
};

/* Smits' method re-run for our colour space: for each target (W, C, M, Y, R, G, B in linear
 * sRGB) the smoothest spectrum in [0, 1] (least sum of squared neighbour differences,
 * Smits section 3) whose spectrum_bundle_to_rgb colour is exactly the target, on 41 samples
 * 380-780 nm. Generated by tests/optics/gen_smits_srgb_basis.c (printed to 6 decimals);
 * test_spectrum checks every row round-trips to its target. */
static const double smits_srgb[S_COUNT][41] = {
    /* white */
    {1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     1.000000},
    /* cyan */
    {0.919814, 0.918791, 0.914998, 0.910719, 0.915429, 0.933997, 0.960923, 0.997159,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     1.000000, 1.000000, 1.000000, 1.000000, 0.833359, 0.437881, 0.085478, 0.000000,
     0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000,
     0.001164, 0.002650, 0.003588, 0.004049, 0.004241, 0.004313, 0.004336, 0.004343,
     0.004344},
    /* magenta */
    {1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     1.000000, 0.886835, 0.681140, 0.440206, 0.215957, 0.054148, 0.000000, 0.000000,
     0.000000, 0.000000, 0.014218, 0.144529, 0.347465, 0.575256, 0.781972, 0.930457,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     0.999933, 0.999730, 0.999588, 0.999516, 0.999485, 0.999473, 0.999470, 0.999469,
     0.999468},
    /* yellow */
    {0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.019451,
     0.090316, 0.206037, 0.352661, 0.512598, 0.670096, 0.811225, 0.921710, 0.987670,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 0.991138,
     0.980421, 0.971852, 0.966627, 0.964269, 0.963703, 0.963953, 0.964406, 0.964787,
     0.965031, 0.965163, 0.965226, 0.965253, 0.965263, 0.965267, 0.965268, 0.965269,
     0.965269},
    /* red */
    {0.080186, 0.081209, 0.085002, 0.089281, 0.084571, 0.066003, 0.039077, 0.002841,
     0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000,
     0.000000, 0.000000, 0.000000, 0.000000, 0.166641, 0.562119, 0.914522, 1.000000,
     1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000,
     0.998836, 0.997350, 0.996412, 0.995951, 0.995759, 0.995687, 0.995664, 0.995657,
     0.995656},
    /* green */
    {0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000,
     0.000000, 0.113165, 0.318860, 0.559794, 0.784043, 0.945852, 1.000000, 1.000000,
     1.000000, 1.000000, 0.985782, 0.855471, 0.652535, 0.424744, 0.218028, 0.069543,
     0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000,
     0.000067, 0.000270, 0.000412, 0.000484, 0.000515, 0.000527, 0.000530, 0.000531,
     0.000532},
    /* blue */
    {1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 1.000000, 0.980549,
     0.909684, 0.793963, 0.647339, 0.487402, 0.329904, 0.188775, 0.078290, 0.012330,
     0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.008862,
     0.019579, 0.028148, 0.033373, 0.035731, 0.036297, 0.036047, 0.035594, 0.035213,
     0.034969, 0.034837, 0.034774, 0.034747, 0.034737, 0.034733, 0.034732, 0.034731,
     0.034731}
};

static const basis_table tables[2] = {
    {41, 380.0, 780.0, &smits_srgb[0][0]},
    {10, 380.0, 720.0, &smits1999[0][0]},
};

/* Sample position of lambda in table t: index i and weight f of sample i + 1. */
static void basis_locate(const basis_table *t, double lambda, int *i, double *f)
{
    double u = (lambda - t->lo) * (t->n - 1) / (t->hi - t->lo);
    if (!(u > 0)) { *i = 0; *f = 0; return; } /* also catches NaN */
    if (u >= t->n - 1) { *i = t->n - 2; *f = 1; return; }
    *i = (int)u;
    *f = u - *i;
}

static double basis_at(const basis_table *t, int row, int i, double f)
{
    const double *v = t->v + row * t->n;
    return v[i] + f * (v[i + 1] - v[i]);
}

double rgb_to_spectrum_basis(rgb c, double lambda_nm, int kind, int basis)
{
    const basis_table *t = &tables[basis == SPECTRUM_BASIS_SMITS1999 ? 1 : 0];
    double r = fmax(c.r, 0), g = fmax(c.g, 0), b = fmax(c.b, 0);
    int i;
    double f;
    basis_locate(t, lambda_nm, &i, &f);
    double s;
    /* Smits: the smallest component is white; the gap to the middle one is the secondary
     * made of the two larger primaries; the rest is the largest primary. */
    if (r <= g && r <= b) {
        s = r * basis_at(t, S_WHITE, i, f);
        if (g <= b)
            s += (g - r) * basis_at(t, S_CYAN, i, f) + (b - g) * basis_at(t, S_BLUE, i, f);
        else
            s += (b - r) * basis_at(t, S_CYAN, i, f) + (g - b) * basis_at(t, S_GREEN, i, f);
    } else if (g <= r && g <= b) {
        s = g * basis_at(t, S_WHITE, i, f);
        if (r <= b)
            s += (r - g) * basis_at(t, S_MAGENTA, i, f) + (b - r) * basis_at(t, S_BLUE, i, f);
        else
            s += (b - g) * basis_at(t, S_MAGENTA, i, f) + (r - b) * basis_at(t, S_RED, i, f);
    } else {
        s = b * basis_at(t, S_WHITE, i, f);
        if (r <= g)
            s += (r - b) * basis_at(t, S_YELLOW, i, f) + (g - r) * basis_at(t, S_GREEN, i, f);
        else
            s += (g - b) * basis_at(t, S_YELLOW, i, f) + (r - g) * basis_at(t, S_RED, i, f);
    }
    s = fmax(s, 0);
    return kind == SPECTRUM_REFLECTANCE ? fmin(s, 1.0) : s;
}

double rgb_to_spectrum(rgb c, double lambda_nm, int kind)
{
    return rgb_to_spectrum_basis(c, lambda_nm, kind, SPECTRUM_BASIS_SRGB);
}

/* ---- wavelength bundles ---- */

void spectrum_sample_wavelengths(int n, double jitter01, double *lambda_out)
{
    double j = jitter01 - floor(jitter01); /* wrap into [0, 1) */
    if (!(j < 1.0)) /* floor rounding for tiny negative jitter can give exactly 1 */
        j = 0;
    double width = (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / n;
    for (int k = 0; k < n; k++)
        lambda_out[k] = PRISM_LAMBDA_MIN + (k + j) * width;
}

rgb spectrum_bundle_to_rgb(const double *lambda, const double *radiance, int n)
{
    if (n <= 0)
        return rgb_gray(0);
    double X = 0, Y = 0, Z = 0;
    for (int k = 0; k < n; k++) {
        double xb, yb, zb;
        cie_xyz_bar(lambda[k], &xb, &yb, &zb);
        X += radiance[k] * xb;
        Y += radiance[k] * yb;
        Z += radiance[k] * zb;
    }
    /* Uniform pdf 1/(MAX - MIN): estimate = (MAX - MIN)/n * sum; then / YBAR_INTEGRAL. */
    double s = (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / (n * YBAR_INTEGRAL);
    rgb c = xyz_to_linear_srgb(X * s, Y * s, Z * s);
    /* White balance: the equal-energy spectrum (XYZ = integrals / YBAR_INTEGRAL) is not D65,
     * so scale each channel by the reciprocal of its sRGB value. */
    rgb w = xyz_to_linear_srgb(XBAR_INTEGRAL / YBAR_INTEGRAL, 1.0, ZBAR_INTEGRAL / YBAR_INTEGRAL);
    return rgb_make(c.r / w.r, c.g / w.g, c.b / w.b);
}

/* ---- CIELAB ---- */

/* CIE 1976 f(t): cube root above (6/29)^3, linear below it. */
static double lab_f(double t)
{
    const double d = 6.0 / 29.0;
    return t > d * d * d ? cbrt(t) : t / (3 * d * d) + 4.0 / 29.0;
}

static void rgb_to_lab(rgb c, double lab[3])
{
    double X, Y, Z, Xn, Yn, Zn;
    linear_srgb_to_xyz(c, &X, &Y, &Z);
    /* The reference white is the matrix's own image of (1,1,1), so white is exactly a=b=0. */
    linear_srgb_to_xyz(rgb_gray(1), &Xn, &Yn, &Zn);
    double fx = lab_f(X / Xn), fy = lab_f(Y / Yn), fz = lab_f(Z / Zn);
    lab[0] = 116 * fy - 16;
    lab[1] = 500 * (fx - fy);
    lab[2] = 200 * (fy - fz);
}

double delta_e76(rgb a, rgb b)
{
    double la[3], lb[3];
    rgb_to_lab(a, la);
    rgb_to_lab(b, lb);
    double d0 = la[0] - lb[0], d1 = la[1] - lb[1], d2 = la[2] - lb[2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

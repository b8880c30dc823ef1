/* gen_smits_srgb_basis.c - regenerates the sRGB basis spectra table in src/optics/spectrum.c.
 * Not a test (CMake builds only test_*.c): build by hand, see the command below.
 * Method: Smits 1999, section 3 - each basis spectrum (white, cyan, magenta, yellow, red,
 * green, blue) is the smoothest spectrum (least sum of squared differences of neighbouring
 * samples) with values in [0, 1] whose colour is exactly the target, solved here as a
 * quadratic programme by a primal active-set method. The colour of a spectrum is what
 * spectrum_bundle_to_rgb computes (Wyman-Sloan-Shirley CMFs, sRGB, equal-energy white
 * balance), so every basis round-trips exactly and Smits' piecewise-linear blend of them
 * reproduces any in-gamut colour.
 *   cc -std=c11 -O2 -I src -I include tests/optics/gen_smits_srgb_basis.c \
 *      src/optics/spectrum.c -lm -o /tmp/gen && /tmp/gen
 */
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "optics/spectrum.h"

#define N 41            /* samples at 380, 390, ..., 780 nm, linearly interpolated */
#define NC 3            /* colour constraints */
#define STEP ((PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / (N - 1))

/* A[c][k]: channel c of the colour of the hat function around sample k. */
static double A[NC][N];

static void build_constraints(void)
{
    const int sub = 2000; /* quadrature points per interval: error far below the 1e-7 target */
    double wbl[NC] = {0};
    memset(A, 0, sizeof A);
    for (int k = 0; k < N - 1; k++) {
        for (int j = 0; j < sub; j++) {
            double u = (j + 0.5) / sub;
            double lambda = PRISM_LAMBDA_MIN + (k + u) * STEP;
            double l[1] = {lambda}, one[1] = {1.0};
            /* spectrum_bundle_to_rgb of a single unit sample is linear in the radiance, so it
             * gives the colour weight of this wavelength (times (MAX - MIN)). */
            rgb c = spectrum_bundle_to_rgb(l, one, 1);
            double w = STEP / sub / (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN);
            double cc[NC] = {c.r, c.g, c.b};
            for (int i = 0; i < NC; i++) {
                A[i][k] += (1 - u) * cc[i] * w;
                A[i][k + 1] += u * cc[i] * w;
                wbl[i] += cc[i] * w;
            }
        }
    }
    fprintf(stderr, "colour of flat 1: %.9f %.9f %.9f\n", wbl[0], wbl[1], wbl[2]);
}

/* Dense Gaussian elimination with partial pivoting; m <= N + NC. */
static int solve(int m, double M[][N + NC + 1])
{
    for (int c = 0; c < m; c++) {
        int p = c;
        for (int r = c + 1; r < m; r++)
            if (fabs(M[r][c]) > fabs(M[p][c])) p = r;
        if (fabs(M[p][c]) < 1e-300) return 0;
        for (int j = 0; j <= m; j++) { double t = M[c][j]; M[c][j] = M[p][j]; M[p][j] = t; }
        for (int r = 0; r < m; r++) {
            if (r == c) continue;
            double f = M[r][c] / M[c][c];
            for (int j = c; j <= m; j++) M[r][j] -= f * M[c][j];
        }
    }
    for (int r = 0; r < m; r++) M[r][m] /= M[r][r];
    return 1;
}

/* Q = D^T D for first differences. */
static double qentry(int i, int j)
{
    if (i == j) return (i == 0 || i == N - 1) ? 1 : 2;
    if (abs(i - j) == 1) return -1;
    return 0;
}

static int fit(const double target[NC], double s[N])
{
    int state[N] = {0}; /* 0 free, -1 at 0, +1 at 1 */
    double mu[NC] = {0};
    for (int iter = 0; iter < 10000; iter++) {
        int fr[N], nf = 0;
        for (int k = 0; k < N; k++) {
            if (state[k] == 0) fr[nf++] = k;
            else s[k] = state[k] > 0 ? 1 : 0;
        }
        static double M[N + NC][N + NC + 1];
        int m = nf + NC;
        memset(M, 0, sizeof M);
        for (int a = 0; a < nf; a++) {
            double rhs = 0;
            for (int k = 0; k < N; k++)
                if (state[k] != 0) rhs -= qentry(fr[a], k) * s[k];
            for (int b = 0; b < nf; b++) M[a][b] = qentry(fr[a], fr[b]);
            for (int c = 0; c < NC; c++) M[a][nf + c] = A[c][fr[a]];
            M[a][m] = rhs;
        }
        for (int c = 0; c < NC; c++) {
            double rhs = target[c];
            for (int k = 0; k < N; k++)
                if (state[k] != 0) rhs -= A[c][k] * s[k];
            for (int b = 0; b < nf; b++) M[nf + c][b] = A[c][fr[b]];
            M[nf + c][m] = rhs;
        }
        if (!solve(m, M)) return 0;
        for (int a = 0; a < nf; a++) s[fr[a]] = M[a][m];
        for (int c = 0; c < NC; c++) mu[c] = M[nf + c][m];
        /* Most violated bound among free variables: fix it. */
        int worst = -1;
        double wv = 1e-9; /* rounding of an exact bound value is not a violation */
        for (int a = 0; a < nf; a++) {
            double v = s[fr[a]] < 0 ? -s[fr[a]] : s[fr[a]] - 1;
            if (v > wv) { wv = v; worst = fr[a]; }
        }
        if (worst >= 0) {
            state[worst] = s[worst] < 0 ? -1 : 1;
            continue;
        }
        /* Lagrangian gradient at fixed variables: release the one whose bound pushes wrongly. */
        int rel = -1;
        double rv = 1e-12;
        for (int k = 0; k < N; k++) {
            if (state[k] == 0) continue;
            double g = 0;
            for (int j = 0; j < N; j++) g += qentry(k, j) * s[j];
            for (int c = 0; c < NC; c++) g += A[c][k] * mu[c];
            double v = state[k] < 0 ? -g : g; /* at 0 need g >= 0; at 1 need g <= 0 */
            if (v > rv) { rv = v; rel = k; }
        }
        if (rel < 0) return 1;
        state[rel] = 0;
    }
    return 0;
}

int main(void)
{
    static const char *names[7] = {"white", "cyan", "magenta", "yellow", "red", "green", "blue"};
    static const double targets[7][NC] = {
        {1, 1, 1}, {0, 1, 1}, {1, 0, 1}, {1, 1, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    build_constraints();
    for (int b = 0; b < 7; b++) {
        double s[N];
        if (!fit(targets[b], s)) { fprintf(stderr, "%s: no solution\n", names[b]); return 1; }
        printf("    /* %s */\n    {", names[b]);
        for (int k = 0; k < N; k++)
            printf("%.6f%s", fabs(s[k]) < 5e-7 ? 0.0 : s[k], k + 1 < N ? (k % 8 == 7 ? ",\n     " : ", ") : "},\n");
    }
    return 0;
}

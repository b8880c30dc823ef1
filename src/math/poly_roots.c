/* poly_roots.c - real roots in an interval by isolation between the
 * derivative's roots and safeguarded Newton (see poly_roots.h). Sources:
 * Higham, "Accuracy and Stability of Numerical Algorithms", 5.1 (Horner's
 * error bound); Press et al., "Numerical Recipes", rtsafe (the safeguard). */
#include "poly_roots.h"

#include <float.h>
#include <math.h>
#include <stddef.h>

#include "float_err.h"

double poly_eval(const double *c, int degree, double x, double *err)
{
    double p = c[degree], bound = fabs(c[degree]), ax = fabs(x);
    for (int i = degree - 1; i >= 0; i--) {
        p = p * x + c[i];
        bound = bound * ax + fabs(c[i]);
    }
    if (err)
        *err = gamma_n(2 * degree) * bound;
    return p;
}

/* A root of p in (a, b) where p(a) has sign sa and p(b) the other sign:
 * Newton steps kept inside the shrinking bracket, with bisection whenever
 * a step would leave it or would not halve the step before last (the
 * safeguard of Numerical Recipes' rtsafe), until the step is an ulp. */
static double refine(const double *c, const double *dc, int degree, double a, double b, double sa)
{
    double x = 0.5 * (a + b), dx = b - a, dx_old = dx;
    double f = poly_eval(c, degree, x, NULL), df = poly_eval(dc, degree - 1, x, NULL);
    for (int iter = 0; iter < 200 && f != 0; iter++) {
        if ((f > 0) == (sa > 0))
            a = x;
        else
            b = x;
        double xn = x - f / df;
        if (!(xn > a && xn < b) || fabs(2 * f) > fabs(dx_old * df)) {
            dx_old = dx;
            dx = 0.5 * (b - a);
            xn = a + dx;
        } else {
            dx_old = dx;
            dx = xn - x;
        }
        if (xn == x || xn <= a || xn >= b)
            return x;
        x = xn;
        if (fabs(dx) <= 2 * DBL_EPSILON * fabs(x))
            return x;
        f = poly_eval(c, degree, x, NULL);
        df = poly_eval(dc, degree - 1, x, NULL);
    }
    return x;
}

int poly_roots_in(const double *c, int degree, double lo, double hi, double *roots)
{
    while (degree > 0 && c[degree] == 0)
        degree--;
    if (degree <= 0 || !(lo <= hi))
        return 0;
    if (degree == 1) {
        double x = -c[0] / c[1];
        if (!(x >= lo && x <= hi))
            return 0;
        roots[0] = x;
        return 1;
    }
    /* Critical points split [lo, hi] into pieces where p is monotone. */
    double dc[POLY_MAX_DEGREE], crit[POLY_MAX_DEGREE];
    for (int i = 1; i <= degree; i++)
        dc[i - 1] = i * c[i];
    int n_crit = poly_roots_in(dc, degree - 1, lo, hi, crit);
    double pts[POLY_MAX_DEGREE + 2], vals[POLY_MAX_DEGREE + 2];
    int n_pts = 0;
    pts[n_pts++] = lo;
    for (int i = 0; i < n_crit; i++)
        if (crit[i] > pts[n_pts - 1] && crit[i] < hi)
            pts[n_pts++] = crit[i];
    pts[n_pts++] = hi;
    for (int i = 0; i < n_pts; i++) {
        double err;
        vals[i] = poly_eval(c, degree, pts[i], &err);
        /* At a critical point a value within the evaluation's error is a
         * double root (a tangent), which no sign change would reveal. */
        if (i > 0 && i < n_pts - 1 && fabs(vals[i]) <= err)
            vals[i] = 0;
    }
    int n = 0;
    for (int i = 0; i < n_pts; i++) {
        if (vals[i] == 0) {
            if (n == 0 || roots[n - 1] < pts[i])
                roots[n++] = pts[i];
        } else if (i + 1 < n_pts && vals[i + 1] != 0 && (vals[i] > 0) != (vals[i + 1] > 0)) {
            double x = refine(c, dc, degree, pts[i], pts[i + 1], vals[i]);
            if (n == 0 || roots[n - 1] < x)
                roots[n++] = x;
        }
        if (n == degree)
            break;
    }
    return n;
}

/* poly_roots.h - the real roots of a polynomial of degree <= 4 inside a
 * finite interval, for the torus (quartic) and the quadric (quadratic).
 * The roots are isolated by the roots of the derivative (between two
 * consecutive critical points a polynomial is monotone), each bracket is
 * then narrowed by Newton steps safeguarded by bisection to a few ulps.
 * Unlike Ferrari's closed form nothing cancels in the isolation: the
 * accuracy is that of evaluating the polynomial itself (measured in
 * tests/math/test_poly_roots.c against a long-double bisection). A
 * critical point where the polynomial is zero to within its evaluation
 * error is reported as a (double) root: the ray that grazes a surface. */
#ifndef PRISM_POLY_ROOTS_H
#define PRISM_POLY_ROOTS_H

enum { POLY_MAX_DEGREE = 4 };

/* c[0..degree] with c[i] the coefficient of x^i; c[degree] may be zero (the
 * degree is then lowered). Writes the distinct roots in [lo, hi] (lo <= hi,
 * both finite) to roots[] in increasing order and returns their number, at
 * most the degree. A polynomial that is identically zero has no roots. */
int poly_roots_in(const double *c, int degree, double lo, double hi, double *roots);

/* p(x) by Horner's rule; *err (unless NULL) receives a bound on the rounding
 * error of the evaluation, gamma(2 degree) * sum |c_i| |x|^i (Higham 5.1). */
double poly_eval(const double *c, int degree, double x, double *err);

#endif

/* triangle.c - the watertight ray/triangle test in double precision, for
 * single triangles given by their vertices. The single-precision mesh kernel
 * is in src/accel. Source: Woop, Benthin & Wald, "Watertight Ray/Triangle
 * Intersection", JCGT 2(1), 2013; error bounds from pbrt-v4 (section 6.8.4). */
#include <float.h>
#include <stdbool.h>

#include "shape.h"

#include "../math/float_err.h"

/* Watertightness rests on a shared edge giving exactly negated edge
 * functions in the two triangles, which a fused multiply-add breaks (it
 * rounds one product and not the other). GCC contracts only in GNU modes,
 * not under -std=c11; clang contracts within an expression unless told. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

/* The edge function a*b - c*d when the plain double result is exactly 0 and
 * the point may lie on the edge: the paper recomputes in higher precision so
 * the sign is exact. For float inputs double is exact; for double inputs the
 * products need 106 bits. A long double that wide (binary128) is used as is;
 * the x86 80-bit one (64 bits) is not exact, so there we use Kahan's
 * difference of products with fma, whose relative error is below 2 ulps
 * (Jeannerod, Louvet & Muller 2013): the sign is exact, and an exact zero
 * stays 0, which is all the test needs. */
static double edge_exact(double a, double b, double c, double d)
{
#if LDBL_MANT_DIG >= 106
    /* Exact products; the difference rounds to a correctly signed double. */
    return (double)((long double)a * b - (long double)c * d);
#else
    double cd = c * d;
    double err = fma(-c, d, cd);
    double dop = fma(a, b, -cd);
    return dop + err;
#endif
}

bool triangle_intersect(const ray *r, vec3 p0, vec3 p1, vec3 p2, double t_max, shape_hit *hit)
{
    if (!v3_is_finite(r->org) || !v3_is_finite(r->dir) || !(t_max > 0))
        return false;
    vec3 ng = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
    /* Zero area never hits (its plane, and so t, is undefined). */
    if (ng.x == 0 && ng.y == 0 && ng.z == 0)
        return false;
    /* kz: the dominant axis of dir, so the shear divides by the largest
     * component; kx, ky follow cyclically, swapped when dir[kz] < 0 to keep
     * the winding (it only matters for culling, which we do not do). */
    vec3 ad = v3_abs(r->dir);
    int kz = ad.x > ad.y ? (ad.x > ad.z ? 0 : 2) : (ad.y > ad.z ? 1 : 2);
    int kx = (kz + 1) % 3, ky = (kx + 1) % 3;
    double dz = v3_get(r->dir, kz);
    if (dz == 0)
        return false; /* zero direction */
    if (dz < 0) {
        int tmp = kx;
        kx = ky;
        ky = tmp;
    }
    double sx = v3_get(r->dir, kx) / dz, sy = v3_get(r->dir, ky) / dz, sz = 1.0 / dz;
    /* Vertices relative to the origin, permuted, and sheared so the ray is
     * +z: the triangle test becomes 2D at (0,0). */
    vec3 A = v3_sub(p0, r->org), B = v3_sub(p1, r->org), C = v3_sub(p2, r->org);
    double az = v3_get(A, kz), bz = v3_get(B, kz), cz = v3_get(C, kz);
    double ax = v3_get(A, kx) - sx * az, ay = v3_get(A, ky) - sy * az;
    double bx = v3_get(B, kx) - sx * bz, by = v3_get(B, ky) - sy * bz;
    double cx = v3_get(C, kx) - sx * cz, cy = v3_get(C, ky) - sy * cz;
    /* Edge functions. A shared edge evaluates to the exact negative in the
     * neighbour (same products, swapped), so the two never both reject. */
    double U = cx * by - cy * bx;
    double V = ax * cy - ay * cx;
    double W = bx * ay - by * ax;
    if (U == 0 || V == 0 || W == 0) {
        U = edge_exact(cx, by, cy, bx);
        V = edge_exact(ax, cy, ay, cx);
        W = edge_exact(bx, ay, by, ax);
    }
    /* No culling: all non-negative or all non-positive (zeros: on an edge). */
    if ((U < 0 || V < 0 || W < 0) && (U > 0 || V > 0 || W > 0))
        return false;
    double det = U + V + W;
    if (det == 0 || !isfinite(det))
        return false; /* seen edge-on, or a sliver whose projection vanished */
    az *= sz;
    bz *= sz;
    cz *= sz;
    double T = U * az + V * bz + W * cz;
    double inv_det = 1.0 / det;
    double t = T * inv_det;
    /* pbrt-v4's bound on the error of t: only accept t that is positive
     * beyond doubt, so a ray leaving the surface cannot find it again at a
     * tiny rounding-made t. */
    double max_zt = fmax(fabs(az), fmax(fabs(bz), fabs(cz)));
    double max_xt = fmax(fabs(ax), fmax(fabs(bx), fabs(cx)));
    double max_yt = fmax(fabs(ay), fmax(fabs(by), fabs(cy)));
    double delta_z = gamma_n(3) * max_zt;
    double delta_x = gamma_n(5) * (max_xt + max_zt);
    double delta_y = gamma_n(5) * (max_yt + max_zt);
    double delta_e = 2 * (gamma_n(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    double max_e = fmax(fabs(U), fmax(fabs(V), fabs(W)));
    double delta_t = 3 * (gamma_n(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * fabs(inv_det);
    if (!(t > delta_t && t < t_max))
        return false;
    double b0 = U * inv_det, b1 = V * inv_det, b2 = W * inv_det;
    /* The hit point from the barycentrics, not o + t d: its error does not
     * grow with the distance to the origin (pbrt-v4: gamma(7)). */
    vec3 s0 = v3_scale(p0, b0), s1 = v3_scale(p1, b1), s2 = v3_scale(p2, b2);
    hit->t = t;
    hit->p = v3_add(v3_add(s0, s1), s2);
    hit->p_err = v3_scale(v3_add(v3_add(v3_abs(s0), v3_abs(s1)), v3_abs(s2)), gamma_n(7));
    hit->n = v3_normalize(ng);
    hit->u = b1;
    hit->v = b2;
    hit->part = 0;
    return true;
}

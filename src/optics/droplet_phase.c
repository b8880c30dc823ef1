/* droplet_phase.c - tabulating a sphere's geometric-optics phase function; see droplet_phase.h.
 *
 * A parallel beam along +x meets the unit sphere at impact parameter b (height above the
 * axis); everything happens in the plane z = 0. For each b the ray is followed through the
 * sphere with refract_dir / reflect_dir, and at each interface fresnel_amplitudes gives the
 * s and p reflectances, so the power leaving in order p is
 *     eps_p(b) = mean over s, p of  R (p = 0),  (1 - R)^2 R^(p-1) (p >= 1).
 * Its exit direction's signed angle phi(b) from +x is the scattering angle up to folding.
 *
 * Binning: rather than drop samples into bins (noisy, worst at the rainbow's caustic), each
 * interval [b_j, b_j+1] of impact parameter is spread evenly over the interval of angle
 * [phi(b_j), phi(b_j+1)] it maps to. Its power is the trapezoid of eps(b) 2b db (incident
 * power over the disk of radius 1 is 1). Intervals are equal in b^2 (equal incident power)
 * and the Descartes impact parameters of orders 2.. are grid points, so that the angle map
 * turns back exactly at a grid point and the caustic's peak lands in its own bin. */
#include "droplet_phase.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fresnel.h"
#include "reflect_refract.h"
#include "spectrum.h"

void droplet_phase_options_default(droplet_phase_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->first_order = 0;
    opt->last_order = 6;
    opt->sun_radius = 0;
    opt->n_segments = 8192;
    opt->bin_width = 0.02 * M_PI / 180;
    opt->n_lambda = 80;
    opt->lambda_step = (PRISM_LAMBDA_MAX - PRISM_LAMBDA_MIN) / 80;
    opt->lambda_min = PRISM_LAMBDA_MIN + 0.5 * opt->lambda_step;
    opt->absolute = false;
}

double droplet_descartes_angle(double n, int p)
{
    if (p < 2 || !(n > 1))
        return NAN;
    double c2 = (n * n - 1) / ((double)p * p - 1); /* cos^2 of the incidence angle */
    if (!(c2 < 1))
        return NAN;
    double ti = acos(sqrt(c2)), tt = asin(sin(ti) / n);
    double D = 2 * (ti - tt) + (p - 1) * (M_PI - 2 * tt);
    return fabs(remainder(D, 2 * M_PI));
}

/* Adds density * (length of overlap) to each bin that [t1, t2] (0 <= t1 <= t2 <= pi) covers. */
static void deposit_range(double *hist, int n_bins, double w, double t1, double t2, double density)
{
    t1 = fmax(0, t1), t2 = fmin(M_PI, t2);
    if (!(t2 > t1))
        return;
    int i1 = (int)(t1 / w), i2 = (int)(t2 / w);
    if (i1 >= n_bins)
        i1 = n_bins - 1;
    if (i2 >= n_bins)
        i2 = n_bins - 1;
    if (i1 == i2) {
        hist[i1] += density * (t2 - t1);
        return;
    }
    hist[i1] += density * ((i1 + 1) * w - t1);
    for (int i = i1 + 1; i < i2; i++)
        hist[i] += density * w;
    hist[i2] += density * (t2 - i2 * w);
}

/* Scattering angle in [0, pi] of a signed exit angle phi (any real). */
static double fold(double phi) { return fabs(remainder(phi, 2 * M_PI)); }

/* Spreads power evenly over the angles between phi_a and phi_b (the shorter way round),
 * folded onto [0, pi]: the pieces between multiples of pi map monotonically. */
static void splat(double *hist, int n_bins, double w, double phi_a, double phi_b, double power)
{
    if (!(power > 0))
        return;
    /* Neighbouring impact parameters exit less than pi apart: unwrap by one turn at most. */
    double turn = phi_b - phi_a;
    if (turn > M_PI)
        phi_b -= 2 * M_PI;
    else if (turn < -M_PI)
        phi_b += 2 * M_PI;
    double lo = fmin(phi_a, phi_b), hi = fmax(phi_a, phi_b);
    if (!(hi - lo > 1e-12)) {
        int i = (int)(fold(lo) / w);
        hist[i < n_bins ? i : n_bins - 1] += power;
        return;
    }
    double density = power / (hi - lo);
    double k = floor(lo / M_PI);
    for (double a = lo; a < hi; k += 1) {
        double b = fmin(hi, (k + 1) * M_PI);
        if ((long)k % 2 == 0)
            deposit_range(hist, n_bins, w, a - k * M_PI, b - k * M_PI, density);
        else
            deposit_range(hist, n_bins, w, (k + 1) * M_PI - b, (k + 1) * M_PI - a, density);
        a = b;
    }
}

static double reflectance_s(double rs) { return rs * rs; }

/* Follows the ray of impact parameter b through a sphere of index n: for orders 0..last,
 * phi[p] the signed exit angle from +x and eps[p] the unpolarised power fraction. */
static void trace_impact(double b, double n, int last, double *phi, double *eps)
{
    vec3 d = v3(1, 0, 0);
    vec3 pos = v3(-sqrt(fmax(0, 1 - b * b)), b, 0); /* also the outward normal */
    double rs, rp, cos_i = -v3_dot(d, pos);
    double Rs = 1, Rp = 1;
    if (fresnel_amplitudes(cos_i, 1, n, &rs, &rp, NULL, NULL, NULL))
        Rs = reflectance_s(rs), Rp = reflectance_s(rp);
    vec3 out = reflect_dir(d, pos);
    phi[0] = atan2(out.y, out.x);
    eps[0] = 0.5 * (Rs + Rp);
    double cur_s = 1 - Rs, cur_p = 1 - Rp;
    vec3 t;
    if (!refract_dir(d, pos, 1, n, &t)) { /* a drop of lower index than the air: the rest is lost */
        for (int p = 1; p <= last; p++)
            phi[p] = phi[0], eps[p] = 0;
        return;
    }
    d = t;
    for (int p = 1; p <= last; p++) {
        /* The chord of the unit sphere from pos along d ends at t = -2 pos.d. */
        pos = v3_normalize(v3_madd(pos, d, -2 * v3_dot(pos, d)));
        cos_i = v3_dot(d, pos);
        Rs = 1, Rp = 1;
        if (fresnel_amplitudes(cos_i, n, 1, &rs, &rp, NULL, NULL, NULL) && refract_dir(d, pos, n, 1, &out)) {
            Rs = reflectance_s(rs), Rp = reflectance_s(rp);
            eps[p] = 0.5 * (cur_s * (1 - Rs) + cur_p * (1 - Rp));
        } else {
            out = reflect_dir(d, pos);
            eps[p] = 0;
        }
        phi[p] = atan2(out.y, out.x);
        cur_s *= Rs, cur_p *= Rp;
        d = reflect_dir(d, pos);
    }
}

/* Area of the part of a disk of radius r between x = a and x = b, over the disk's area. */
static double disk_strip(double r, double a, double b)
{
    a = fmax(-r, fmin(r, a)), b = fmax(-r, fmin(r, b));
    double F_b = 0.5 * (b * sqrt(r * r - b * b) + r * r * asin(b / r));
    double F_a = 0.5 * (a * sqrt(r * r - a * a) + r * r * asin(a / r));
    return 2 * (F_b - F_a) / (M_PI * r * r);
}

/* Convolves a per-steradian row with the sun's disk of angular radius r. For r far below
 * the scattering angle the disk's offset along the scattering angle is what matters, so the
 * kernel is the disk's profile across one axis (off by about r^2 / (2 tan theta) for larger
 * disks); bins beyond 0 and pi are mirrored (the function is symmetric about the axis). A
 * wide disk's kernel is applied in at most 129 taps, each weighting the exact mean of the row
 * over its bins (prefix sums), so a narrow caustic is never stepped over. scratch holds
 * 2 n_bins + 4 J + 1 doubles. */
static void convolve_disk(double *row, double *scratch, int n_bins, double w, double r)
{
    int J = (int)ceil(r / w + 0.5);
    if (J > n_bins)
        J = n_bins;
    int n_ext = n_bins + 2 * J, stride = J > 64 ? (J + 63) / 64 : 1;
    double *prefix = scratch, *out = scratch + n_ext + 1;
    prefix[0] = 0;
    for (int e = 0; e < n_ext; e++) {
        int m = e - J;
        m = m < 0 ? -m - 1 : m >= n_bins ? 2 * n_bins - 1 - m : m;
        prefix[e + 1] = prefix[e] + row[m];
    }
    double weight[2 * 64 + 3];
    int lo[2 * 64 + 3], hi[2 * 64 + 3], n_taps = 0;
    for (int j0 = -J; j0 <= J; j0 += stride) {
        int j1 = j0 + stride < J + 1 ? j0 + stride : J + 1;
        weight[n_taps] = disk_strip(r, (j0 - 0.5) * w, (j1 - 0.5) * w) / (j1 - j0);
        lo[n_taps] = j0 + J, hi[n_taps] = j1 + J;
        n_taps++;
    }
    for (int i = 0; i < n_bins; i++) {
        double s = 0;
        for (int t = 0; t < n_taps; t++)
            s += weight[t] * (prefix[i + hi[t]] - prefix[i + lo[t]]);
        out[i] = s;
    }
    memcpy(row, out, (size_t)n_bins * sizeof *row);
}

static bool options_valid(const droplet_phase_options *o)
{
    return o->first_order >= 0 && o->first_order <= o->last_order && o->last_order <= DROPLET_MAX_ORDER &&
           o->n_segments >= 1 && o->n_segments <= (1 << 24) && o->bin_width > 1e-6 && o->bin_width <= 0.1 &&
           o->n_lambda >= 1 && o->n_lambda <= 4096 && isfinite(o->lambda_min) && isfinite(o->lambda_step) &&
           o->sun_radius >= 0 && o->sun_radius <= M_PI / 2;
}

bool droplet_phase_build(droplet_phase *out, const dispersion *d, const droplet_phase_options *opt_in)
{
    memset(out, 0, sizeof *out);
    droplet_phase_options opt;
    if (opt_in)
        opt = *opt_in;
    else
        droplet_phase_options_default(&opt);
    if (!options_valid(&opt))
        return false;
    int n_bins = (int)ceil(M_PI / opt.bin_width);
    double w = M_PI / n_bins;
    int last = opt.last_order, n_ord = last + 1;
    /* Impact parameters: equal steps of b^2, plus room for the caustics of every wavelength. */
    int n_grid_max = opt.n_segments + 1 + n_ord;
    double *grid = malloc((size_t)n_grid_max * sizeof *grid);
    double *phi = malloc((size_t)n_grid_max * n_ord * sizeof *phi);
    double *eps = malloc((size_t)n_grid_max * n_ord * sizeof *eps);
    double *row = malloc((size_t)n_bins * sizeof *row), *solid = malloc((size_t)n_bins * sizeof *solid);
    double *tmp = malloc((2 * (size_t)n_bins + 4 * (size_t)n_bins + 8) * sizeof *tmp);
    out->table = malloc((size_t)opt.n_lambda * n_bins * sizeof *out->table);
    out->order_power = calloc((size_t)opt.n_lambda * (DROPLET_MAX_ORDER + 1), sizeof *out->order_power);
    bool ok = grid && phi && eps && row && solid && tmp && out->table && out->order_power;
    for (int i = 0; ok && i < n_bins; i++)
        solid[i] = 2 * M_PI * (cos(i * w) - cos((i + 1) * w));
    for (int k = 0; ok && k < opt.n_lambda; k++) {
        double lambda = opt.lambda_min + k * opt.lambda_step;
        double n = dispersion_index(d, lambda);
        int n_grid = 0;
        for (int j = 0; j <= opt.n_segments; j++)
            grid[n_grid++] = sqrt((double)j / opt.n_segments);
        for (int p = 2; p <= last; p++) {
            double c2 = n > 1 ? (n * n - 1) / ((double)p * p - 1) : 1;
            if (!(c2 < 1))
                continue;
            /* Insert the caustic's impact parameter in order (the grid is sorted). */
            double bd = sqrt(1 - c2);
            int j = n_grid++;
            for (; j > 0 && grid[j - 1] > bd; j--)
                grid[j] = grid[j - 1];
            grid[j] = bd;
        }
        for (int j = 0; j < n_grid; j++)
            trace_impact(grid[j], n, last, phi + (size_t)j * n_ord, eps + (size_t)j * n_ord);
        memset(row, 0, (size_t)n_bins * sizeof *row);
        double *power = out->order_power + (size_t)k * (DROPLET_MAX_ORDER + 1);
        for (int j = 0; j + 1 < n_grid; j++) {
            double area = grid[j + 1] * grid[j + 1] - grid[j] * grid[j];
            if (!(area > 0))
                continue;
            const double *pa = phi + (size_t)j * n_ord, *pb = pa + n_ord;
            const double *ea = eps + (size_t)j * n_ord, *eb = ea + n_ord;
            for (int p = 0; p <= last; p++) {
                double pw = 0.5 * (ea[p] + eb[p]) * area;
                power[p] += pw;
                if (p >= opt.first_order)
                    splat(row, n_bins, w, pa[p], pb[p], pw);
            }
        }
        /* Power per bin to power per steradian. */
        for (int i = 0; i < n_bins; i++)
            row[i] /= solid[i];
        if (opt.sun_radius > 0)
            convolve_disk(row, tmp, n_bins, w, opt.sun_radius);
        double integral = 0;
        for (int i = 0; i < n_bins; i++)
            integral += row[i] * solid[i];
        double scale = opt.absolute || !(integral > 0) ? 1 : 1 / integral;
        float *dst = out->table + (size_t)k * n_bins;
        for (int i = 0; i < n_bins; i++)
            dst[i] = (float)(row[i] * scale);
    }
    free(grid), free(phi), free(eps), free(row), free(solid), free(tmp);
    if (!ok) {
        droplet_phase_free(out);
        return false;
    }
    out->opt = opt;
    out->disp = *d;
    out->n_bins = n_bins;
    out->opt.bin_width = w;
    return true;
}

void droplet_phase_free(droplet_phase *dp)
{
    free(dp->table);
    free(dp->order_power);
    memset(dp, 0, sizeof *dp);
}

double droplet_phase_eval(const droplet_phase *dp, double lambda_nm, double theta)
{
    const droplet_phase_options *o = &dp->opt;
    double ul = o->lambda_step > 0 ? (lambda_nm - o->lambda_min) / o->lambda_step : 0;
    ul = fmax(0, fmin(o->n_lambda - 1, ul));
    int k0 = (int)ul, k1 = k0 + 1 < o->n_lambda ? k0 + 1 : k0;
    double fl = ul - k0;
    double u = fmax(0, fmin(dp->n_bins - 1, fmax(0, fmin(M_PI, theta)) / o->bin_width - 0.5));
    int i0 = (int)u, i1 = i0 + 1 < dp->n_bins ? i0 + 1 : i0;
    double f = u - i0;
    const float *r0 = droplet_phase_row(dp, k0), *r1 = droplet_phase_row(dp, k1);
    double a = r0[i0] + f * (r0[i1] - r0[i0]);
    double b = r1[i0] + f * (r1[i1] - r1[i0]);
    return a + fl * (b - a);
}

bool droplet_phase_same(const droplet_phase *dp, const dispersion *d, const droplet_phase_options *opt)
{
    const droplet_phase_options *a = &dp->opt;
    if (d->kind != dp->disp.kind)
        return false;
    for (int i = 0; i < 6; i++)
        if (d->c[i] != dp->disp.c[i])
            return false;
    int n_bins = (int)ceil(M_PI / opt->bin_width);
    return a->first_order == opt->first_order && a->last_order == opt->last_order &&
           a->sun_radius == opt->sun_radius && a->n_segments == opt->n_segments && n_bins == dp->n_bins &&
           a->lambda_min == opt->lambda_min && a->lambda_step == opt->lambda_step && a->n_lambda == opt->n_lambda &&
           a->absolute == opt->absolute;
}

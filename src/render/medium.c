/* medium.c - single scattering in rain; see medium.h.
 *
 * Along a segment of length l through a box of extinction sigma, a ray gathers
 *     S = int_0^l sigma e^(-sigma t) F(t) dt,   F(t) = sum over lights of p(theta) E T_sun(t) V(t),
 * theta the scattering angle (fixed per light for a directional light), E the light's
 * irradiance, T_sun the rain's transmittance towards the light and V its visibility past the
 * scene's objects (scene_shadow). The samples are stratified in the transmittance-weighted
 * measure u = 1 - e^(-sigma t), so S = (1 - e^(-sigma l)) mean F(t_k) needs no weights, and
 * sunlit rain with nothing in the way is integrated exactly. With several media each one's
 * samples are also dimmed by the others in front. */
#include "medium.h"

#include <math.h>
#include <string.h>

#include "../optics/spectrum.h"
#include "../scene/rain.h"
#include "sampler.h"

/* The part of the ray o + t d (t >= 0, d with reciprocal inv) inside the box, clipped to
 * [0, t_max]; false when empty. NaN from a ray in a face's plane is ignored by fmin/fmax. */
static bool box_span(const rain_medium *m, vec3 o, vec3 inv, double t_max, double *t0, double *t1)
{
    double a = 0, b = t_max;
    const double lo[3] = {m->lo.x, m->lo.y, m->lo.z}, hi[3] = {m->hi.x, m->hi.y, m->hi.z};
    const double org[3] = {o.x, o.y, o.z}, iv[3] = {inv.x, inv.y, inv.z};
    for (int k = 0; k < 3; k++) {
        double ta = (lo[k] - org[k]) * iv[k], tb = (hi[k] - org[k]) * iv[k];
        a = fmax(a, fmin(ta, tb));
        b = fmin(b, fmax(ta, tb));
    }
    *t0 = a, *t1 = b;
    return b > a;
}

static vec3 reciprocal(vec3 d) { return v3(1 / d.x, 1 / d.y, 1 / d.z); }

/* Optical depth of all media along o + t d over [0, t_max] (d unit), skipping medium skip. */
static double optical_depth(const scene *s, vec3 o, vec3 inv, double t_max, size_t skip)
{
    double tau = 0, a, b;
    for (size_t i = 0; i < s->n_media; i++)
        if (i != skip && s->media[i].sigma > 0 && box_span(&s->media[i], o, inv, t_max, &a, &b))
            tau += s->media[i].sigma * (b - a);
    return tau;
}

double medium_transmittance(const scene *s, const ray *r, double t_max)
{
    if (!s->n_media)
        return 1;
    double len = v3_length(r->dir);
    if (!(len > 0))
        return 1;
    vec3 d = v3_scale(r->dir, 1 / len);
    double tau = optical_depth(s, r->org, reciprocal(d), t_max * len, (size_t)-1);
    return tau > 0 ? exp(-tau) : 1;
}

/* The light's scattered colour at angle theta: the table's linear sRGB, or at one
 * wavelength E(lambda) p(theta, lambda). */
static rgb phase_colour(const rain_light *rl, const light *li, double theta, double lambda)
{
    const droplet_phase *dp = rl->phase;
    if (lambda > 0)
        return rgb_gray(rgb_to_spectrum(li->color, lambda, SPECTRUM_ILLUMINANT) *
                        droplet_phase_eval(dp, lambda, theta));
    double u = fmax(0, fmin(dp->n_bins - 1, theta / dp->opt.bin_width - 0.5));
    int i0 = (int)u, i1 = i0 + 1 < dp->n_bins ? i0 + 1 : i0;
    double f = u - i0;
    const float *a = rl->rgb + 3 * i0, *b = rl->rgb + 3 * i1;
    return rgb_make(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]));
}

/* The light medium i scatters into r (d its unit direction, inv the reciprocal) over its
 * span a..b (in distance along r), as seen from r's origin. */
static rgb medium_inscatter(const scene *s, size_t i, const ray *r, vec3 d, vec3 inv, double a, double b,
                            double lambda, double jitter, trace_stats *stats)
{
    const rain_medium *m = &s->media[i];
    rgb S = rgb_gray(0);
    if (!m->lights)
        return S;
    double tau = m->sigma * (b - a);
    double absorbed = -expm1(-tau); /* the share of the segment's light the drops take out */
    int n = m->samples;
    for (size_t l = 0; l < s->n_lights; l++) {
        const rain_light *rl = &m->lights[l];
        if (!rl->phase)
            continue;
        const light *li = &s->lights[l];
        double c = fmax(-1, fmin(1, -v3_dot(li->direction, d)));
        rgb p = phase_colour(rl, li, acos(c), lambda);
        if (rgb_is_black(p))
            continue;
        vec3 to_light = v3_neg(li->direction);
        vec3 inv_light = reciprocal(to_light);
        double sum = 0;
        rgb tinted = rgb_gray(0); /* samples whose light passes through transmissive objects */
        for (int k = 0; k < n; k++) {
            double u = (k + jitter) / n * absorbed;
            double t = a - log1p(-u) / m->sigma;
            vec3 x = v3_madd(r->org, d, t);
            ray sr = ray_make(x, to_light);
            rgb V = scene_shadow(s, &sr, INFINITY, -1, false, stats);
            if (rgb_is_black(V))
                continue;
            double T = exp(-optical_depth(s, x, inv_light, INFINITY, (size_t)-1));
            if (s->n_media > 1)
                T *= exp(-optical_depth(s, r->org, inv, t, i));
            if (V.r == 1 && V.g == 1 && V.b == 1)
                sum += T;
            else
                tinted = rgb_madd(tinted, lambda > 0 ? rgb_gray(rgb_to_spectrum(V, lambda, SPECTRUM_REFLECTANCE)) : V, rgb_gray(T));
        }
        rgb gathered = rgb_add(rgb_gray(sum), tinted);
        S = rgb_madd(S, rgb_mul(p, gathered), rgb_gray(absorbed / n));
    }
    return S;
}

/* The pixel sample's number, decorrelated from the wavelengths it also places. */
static double segment_jitter(double jitter)
{
    uint64_t bits;
    memcpy(&bits, &jitter, sizeof bits);
    return sample_1d(bits, 0, 0);
}

rgb medium_radiance(const scene *s, const ray *r, double t_end, rgb behind, double lambda, double jitter,
                    trace_stats *stats)
{
    if (!s->n_media)
        return behind;
    double len = v3_length(r->dir);
    if (!(len > 0))
        return behind;
    vec3 d = v3_scale(r->dir, 1 / len), inv = reciprocal(d);
    double t_max = t_end * len;
    jitter = segment_jitter(jitter);
    rgb S = rgb_gray(0);
    double tau_total = 0;
    for (size_t i = 0; i < s->n_media; i++) {
        const rain_medium *m = &s->media[i];
        double a, b;
        if (!(m->sigma > 0) || !box_span(m, r->org, inv, t_max, &a, &b))
            continue;
        tau_total += m->sigma * (b - a);
        S = rgb_add(S, medium_inscatter(s, i, r, d, inv, a, b, lambda, jitter, stats));
    }
    if (!(tau_total > 0))
        return rgb_add(behind, S);
    return rgb_add(rgb_scale(behind, exp(-tau_total)), S);
}

int medium_segments(const scene *s, const ray *r, double t_end, double lambda, double jitter, medium_segment *out,
                    int max)
{
    double len = v3_length(r->dir);
    if (!s->n_media || !(len > 0))
        return 0;
    vec3 d = v3_scale(r->dir, 1 / len), inv = reciprocal(d);
    jitter = segment_jitter(jitter);
    int n = 0;
    for (size_t i = 0; i < s->n_media; i++) {
        const rain_medium *m = &s->media[i];
        double a, b;
        if (!(m->sigma > 0) || !box_span(m, r->org, inv, t_end * len, &a, &b))
            continue;
        if (n < max)
            out[n] = (medium_segment){i, a / len, b / len, m->sigma * (b - a), m->lights ? m->samples : 0,
                                      medium_inscatter(s, i, r, d, inv, a, b, lambda, jitter, NULL)};
        n++;
    }
    return n;
}

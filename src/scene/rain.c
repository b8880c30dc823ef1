/* rain.c - the scene's rain media and their tables; see rain.h. */
#include "rain.h"

#include <stdlib.h>

#include "../optics/spectrum.h"

int scene_add_rain(scene *s, const rain_medium *m)
{
    if (s->n_media == s->cap_media) {
        size_t cap = s->cap_media ? 2 * s->cap_media : 4;
        rain_medium *a = realloc(s->media, cap * sizeof *a);
        if (!a)
            return -1;
        s->media = a, s->cap_media = cap;
    }
    rain_medium *dst = &s->media[s->n_media];
    *dst = *m;
    dst->lights = NULL;
    return (int)s->n_media++;
}

/* The scene's table for these drops and options, built on first use. */
static const droplet_phase *cached_phase(scene *s, const dispersion *d, const droplet_phase_options *o)
{
    for (size_t i = 0; i < s->n_phase_cache; i++)
        if (droplet_phase_same(s->phase_cache[i], d, o))
            return s->phase_cache[i];
    droplet_phase **grown = realloc(s->phase_cache, (s->n_phase_cache + 1) * sizeof *grown);
    if (!grown)
        return NULL;
    s->phase_cache = grown;
    droplet_phase *dp = malloc(sizeof *dp);
    if (!dp || !droplet_phase_build(dp, d, o)) {
        free(dp);
        return NULL;
    }
    s->phase_cache[s->n_phase_cache++] = dp;
    return dp;
}

/* rgb[i] = linear sRGB of the spectrum E(lambda_k) p_k(theta_i): spectrum_bundle_to_rgb is
 * linear in the radiances, so it is applied once per wavelength to a unit spike and the
 * bins are sums of those colours. */
static float *light_colour_table(const droplet_phase *dp, rgb light_colour)
{
    int nl = dp->opt.n_lambda, nb = dp->n_bins;
    float *out = calloc((size_t)nb * 3, sizeof *out);
    double *lambda = malloc((size_t)nl * sizeof *lambda), *spike = calloc((size_t)nl, sizeof *spike);
    rgb *basis = malloc((size_t)nl * sizeof *basis);
    if (!out || !lambda || !spike || !basis) {
        free(out), free(lambda), free(spike), free(basis);
        return NULL;
    }
    for (int k = 0; k < nl; k++)
        lambda[k] = dp->opt.lambda_min + k * dp->opt.lambda_step;
    for (int k = 0; k < nl; k++) {
        spike[k] = rgb_to_spectrum(light_colour, lambda[k], SPECTRUM_ILLUMINANT);
        basis[k] = spectrum_bundle_to_rgb(lambda, spike, nl);
        spike[k] = 0;
    }
    for (int k = 0; k < nl; k++) {
        const float *row = droplet_phase_row(dp, k);
        for (int i = 0; i < nb; i++) {
            out[3 * i] += (float)(basis[k].r * row[i]);
            out[3 * i + 1] += (float)(basis[k].g * row[i]);
            out[3 * i + 2] += (float)(basis[k].b * row[i]);
        }
    }
    free(lambda), free(spike), free(basis);
    return out;
}

static void free_lights(rain_medium *m, size_t n_lights)
{
    if (m->lights)
        for (size_t l = 0; l < n_lights; l++)
            free(m->lights[l].rgb);
    free(m->lights);
    m->lights = NULL;
}

prism_status rain_prepare(scene *s, prism_error *err)
{
    for (size_t i = 0; i < s->n_media; i++) {
        rain_medium *m = &s->media[i];
        free_lights(m, s->n_lights_prepared);
    }
    s->n_lights_prepared = s->n_lights;
    for (size_t i = 0; i < s->n_media; i++) {
        rain_medium *m = &s->media[i];
        m->lights = calloc(s->n_lights ? s->n_lights : 1, sizeof *m->lights);
        if (!m->lights)
            return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for the rain's light tables");
        for (size_t l = 0; l < s->n_lights; l++) {
            const light *li = &s->lights[l];
            if (li->kind != LIGHT_DIRECTIONAL)
                continue;
            droplet_phase_options o;
            droplet_phase_options_default(&o);
            o.last_order = m->max_order;
            o.sun_radius = li->angular_radius;
            const droplet_phase *dp = cached_phase(s, &m->disp, &o);
            float *rgb_table = dp ? light_colour_table(dp, li->color) : NULL;
            if (!rgb_table)
                return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0,
                                       "out of memory for the rain's phase function");
            m->lights[l].phase = dp;
            m->lights[l].rgb = rgb_table;
        }
    }
    return PRISM_OK;
}

void rain_free(scene *s)
{
    for (size_t i = 0; i < s->n_media; i++)
        free_lights(&s->media[i], s->n_lights_prepared);
    free(s->media);
    for (size_t i = 0; i < s->n_phase_cache; i++) {
        droplet_phase_free(s->phase_cache[i]);
        free(s->phase_cache[i]);
    }
    free(s->phase_cache);
    s->media = NULL, s->phase_cache = NULL;
    s->n_media = s->cap_media = s->n_phase_cache = 0;
}

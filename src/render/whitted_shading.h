/* whitted_shading.h - the shading of one hit that Whitted's recursion
 * (whitted.c) and its waves over a packet (whitted_waves.c) both run: the
 * environment a ray escapes to, local shading with shadow rays, the Fresnel
 * split and the mirror and refracted rays' set-up. Inline, so each caller
 * compiles its own specialisation (the plain path: no recorder, no
 * caustics, no rain, RGB). Private to src/render. */
#ifndef PRISM_WHITTED_SHADING_H
#define PRISM_WHITTED_SHADING_H

#include <math.h>

#include "../math/float_err.h"
#include "../math/int_pow.h"
#include "../optics/reflect_refract.h"
#include "../optics/spectrum.h"
#include "course_model.h"
#include "environment.h"
#include "lights.h"
#include "medium.h"
#include "ray_tree.h"
#include "surface_side.h"
#include "whitted.h"

/* A colour as seen at wavelength lambda (0: unchanged RGB). */
static inline rgb at_lambda(rgb c, double lambda, int kind)
{
    return lambda > 0 ? rgb_gray(rgb_to_spectrum(c, lambda, kind)) : c;
}

/* Interior index at lambda: the dispersion model where there is one. */
static inline double interior_index(const material *m, double lambda)
{
    if (lambda > 0 && m->disp.kind != DISPERSION_NONE)
        return dispersion_index(&m->disp, lambda);
    return m->scalar[MAT_INDEX];
}

/* The state a ray carries down the recursion. */
typedef struct {
    int depth;      /* generation: 0 for eye rays */
    rgb weight;     /* its contribution to the pixel so far */
    int medium;     /* the object whose inside it travels through, -1 for air */
    double lambda;  /* wavelength in nm, 0 for RGB */
    ray_kind kind;  /* what made it */
} path_state;

/* ---- where the shading model decides ------------------------------------ */

/* Radiance of a ray leaving the scene, after the rest of its path through
 * the medium it is in: kt^infinity physically (nothing, unless kt = 1),
 * kt^-1 in the course model. */
static inline rgb escape(const whitted *w, const ray *r, const path_state *ps)
{
    const scene *s = w->s;
    /* (environment_radiance adds the suns' black to the background) */
    rgb env = at_lambda(w->background_only ? rgb_add(s->background, rgb_gray(0)) : environment_radiance(s, r->dir),
                        ps->lambda, SPECTRUM_ILLUMINANT);
    if (ps->medium < 0)
        return env;
    const material *med = &s->materials[s->objects[ps->medium].material];
    if (med->transmission != TRANSMIT_DISTANCE)
        return env;
    rgb kt = at_lambda(med->color[MAT_KT], ps->lambda, SPECTRUM_REFLECTANCE);
    if (med->model == SHADING_COURSE)
        return course_escape(env, kt);
    return rgb_mul(env, rgb_make(kt.r >= 1, kt.g >= 1, kt.b >= 1));
}

/* The share of radiance carried back over distance d inside the path's
 * medium (Beer-Lambert, kt^distance). */
static inline rgb transmittance(const whitted *w, const path_state *ps, double d)
{
    if (ps->medium < 0)
        return rgb_gray(1);
    const material *med = &w->s->materials[w->s->objects[ps->medium].material];
    if (med->transmission != TRANSMIT_DISTANCE)
        return rgb_gray(1);
    rgb kt = at_lambda(med->color[MAT_KT], ps->lambda, SPECTRUM_REFLECTANCE);
    return rgb_pow(kt, d);
}

/* ---- local shading ------------------------------------------------------- */

/* With caustics on, light through glass arrives as photons (render/sppm.h):
 * the shadow ray r's light, blocked by any surface but an area light's own
 * disk (whitted.c). */
rgb whitted_caustic_shadow(const scene *s, const ray *r, double t_max, trace_stats *stats);

/* max(R.V, 0)^n, the Phong lobe (a whole n by multiplications: int_pow.h);
 * the power only where its value can matter: it is 0 behind the lobe
 * (n > 0) and unused without a specular colour (then any finite value
 * gives the same sum, so skip it for n >= 0 up to where rounding of R.V
 * just above 1 could still overflow). */
static inline bool phong_lobe_zero(double rv, double n, bool specular)
{
    return (!specular && n >= 0 && n <= 1e6) || (n > 0 && !(rv > 0));
}
static inline double phong_lobe(double rv, double n, bool specular)
{
    if (phong_lobe_zero(rv, n, specular)) /* (first: then rv is not needed) */
        return 0;
    return pow_whole(rv > 0 ? rv : 0, n);
}

#if defined(__GNUC__)
#define SPECIALISED static inline __attribute__((always_inline))
#else
#define SPECIALISED static inline
#endif

/* Whether light Il at distance factor f_dist adds nothing to L through any
 * finite shadow answer S: local_shading_at's term kd ndl + ks spec is 0 in
 * every channel, so S Il term f_dist is +-0, and L + (+-0) is L bit for bit
 * where no channel of L is -0 (Il and f_dist finite: no 0 * inf). Then the
 * shadow ray is not traced (an RGB plain path only). */
static inline bool lights_nothing(const material *m, vec3 N, vec3 Ldir, vec3 V, double ndl, rgb L, rgb Il,
                                  double f_dist)
{
    /* the lobe where phong_lobe gives 0 without its power (that is left to
     * shading: where R.V > 0 this says no, the lobe's rare underflow to 0
     * included) */
    vec3 R = reflect_dir(v3_neg(Ldir), N);
    if (!phong_lobe_zero(v3_dot(R, V), m->scalar[MAT_SHININESS], !rgb_is_black(m->color[MAT_KS])))
        return false;
    double spec = 0;
    rgb term = rgb_add(rgb_scale(m->color[MAT_KD], ndl), rgb_scale(m->color[MAT_KS], spec));
    return rgb_is_black(term) && isfinite(Il.r + Il.g + Il.b) && isfinite(f_dist) &&
           !(L.r == 0 && signbit(L.r)) && !(L.g == 0 && signbit(L.g)) && !(L.b == 0 && signbit(L.b));
}

/* surface_arrival with the course's side inline (the physical one a call). */
SPECIALISED void arrival_at(const scene *s, const surface_interaction *si, vec3 dir, surface_side *side)
{
    if (si->mat->model == SHADING_COURSE)
        course_side_at(s, si, dir, side);
    else
        surface_arrival(s, si, dir, side);
}

/* Whether local_shading_at, shading si (met by a ray along dir) in RGB,
 * certainly traces no shadow ray towards li along Ldir with distance factor
 * f_dist: the side is unlit, an opaque surface turns its normal away, or
 * the term is 0 (lights_nothing, with L its emission and ambient). The eye
 * packets' shadows ahead leave such rays out (whitted_shadows.c); shading
 * traces any ray it needs that was not traced ahead, so this only saves work. */
SPECIALISED bool shading_skips_light(const scene *s, const surface_interaction *si, vec3 dir, const light *li,
                                     vec3 Ldir, double f_dist)
{
    surface_side side;
    arrival_at(s, si, dir, &side);
    const material *m = si->mat;
    double ndl = v3_dot(side.N_light, Ldir);
    if (!side.lit || (!material_is_transmissive(m) && ndl <= 0))
        return true;
    rgb L = rgb_add(m->color[MAT_KE], rgb_mul(m->color[MAT_KA], s->ambient));
    return rgb_is_black(m->color[MAT_KD]) &&
           lights_nothing(m, side.N_light, Ldir, v3_neg(dir), fabs(ndl), L, li->color, f_dist);
}

/* The shadow ray from hit h towards li along Ldir (it leaves from the side
 * of the surface the light is on) into *sr, *t_max, and the light it lets
 * through; where the eye packets traced it ahead (render.c), its answer
 * from there: the same bits. */
SPECIALISED rgb shadow_towards(const whitted *w, const shadow_ahead *ahead, const surface_hit *h,
                               const offset_frame *of, const light *li, vec3 Ldir, ray *sr, double *t_max,
                               bool caustics)
{
    vec3 org = offset_frame_origin(of, h->ng, Ldir);
    *t_max = light_shadow_distance(li, org, Ldir);
    *sr = ray_make(org, Ldir);
    if (ahead && ahead->traced) {
        if (w->stats)
            w->stats->shadow_rays++;
        return ahead->answer;
    }
    bool inside = v3_dot(Ldir, h->ng) < 0 && !h->flat;
    return caustics ? whitted_caustic_shadow(w->s, sr, *t_max, w->stats)
                    : scene_shadow(w->s, sr, *t_max, (int)h->object, inside, w->stats);
}

/* Inlined twice by local_shading: for RGB (lambda = 0, every at_lambda
 * folds away) and for a wavelength. */
SPECIALISED rgb local_shading_at(const whitted *w, const shadow_ahead *aheads, const surface_interaction *si,
                                 const surface_side *side, const offset_frame *of, vec3 V, double lambda, bool plain)
{
    const scene *s = w->s;
    struct prism_ray_tree *tree = plain ? NULL : w->tree;
    bool caustics = !plain && w->caustics, media = !plain && s->n_media;
    const surface_hit *h = &si->hit;
    const material *m = si->mat;
    vec3 N = side->N_light;
    rgb ambient = rgb_mul(m->color[MAT_KA], at_lambda(s->ambient, lambda, SPECTRUM_ILLUMINANT));
    rgb L = rgb_add(m->color[MAT_KE], ambient);
    RAY_TREE_NOTE(tree, local(tree, m->color[MAT_KE], ambient));
    bool transmissive = material_is_transmissive(m);
    /* A surface with no diffuse or specular term reflects no light directly:
     * skip its shadow rays (clear glass, water drops). Only for speed. */
    if (!side->lit || (rgb_is_black(m->color[MAT_KD]) && rgb_is_black(m->color[MAT_KS]) &&
                       m->color_map[MAT_KD] < 0 && m->color_map[MAT_KS] < 0))
        return L;
    /* no diffuse term: a light may add nothing (lights_nothing) */
    const bool clear = plain && !media && !w->stats && rgb_is_black(m->color[MAT_KD]);
    for (size_t i = 0; i < s->n_lights; i++) {
        /* An area light is n point lights of colour I_L / n over its disk
         * (render/light_sample.h); any other light is its own one sample. */
        bool area = s->lights[i].kind == LIGHT_AREA;
        int n_samples = area ? light_sample_count(&s->lights[i], &w->light) : 1;
        for (int k = 0; k < n_samples; k++) {
            light sample_light;
            const light *li = area ? light_sample(&s->lights[i], (uint32_t)i, &w->light, k, &sample_light)
                                   : &s->lights[i];
            /* The eye packets' shadow ray towards this light, where render.c set it up ahead. */
            const shadow_ahead *ahead = area ? NULL : shadow_ahead_for(aheads, si, i);
            vec3 Ldir;
            double f_dist;
            if (!(ahead ? shadow_ahead_incident(ahead, &Ldir, &f_dist) : light_incident(li, h->p, &Ldir, &f_dist)))
                continue;
            double ndl = v3_dot(N, Ldir);
            if (transmissive)
                ndl = fabs(ndl);
            else if (ndl <= 0)
                continue;
            if (clear && !(ahead && ahead->traced) && lights_nothing(m, N, Ldir, V, ndl, L, li->color, f_dist))
                continue; /* its term is 0: the shadow ray cannot change L (clear glass with a tight lobe) */
            ray sr;
            double t_max;
            rgb S = shadow_towards(w, ahead, h, of, li, Ldir, &sr, &t_max, caustics);
            if (media)
                S = rgb_scale(S, medium_transmittance(s, &sr, t_max));
            if (rgb_is_black(S)) {
                RAY_TREE_NOTE(tree, shadow(tree, (int)i, &sr, t_max, S, S, S, S, ndl, 0, f_dist));
                continue;
            }
            S = at_lambda(S, lambda, SPECTRUM_REFLECTANCE);
            vec3 R = reflect_dir(v3_neg(Ldir), N);
            double rv = v3_dot(R, V);
            double spec = phong_lobe(rv, m->scalar[MAT_SHININESS], !rgb_is_black(m->color[MAT_KS]));
            rgb term = rgb_add(rgb_scale(m->color[MAT_KD], ndl), rgb_scale(m->color[MAT_KS], spec));
            rgb Il = at_lambda(li->color, lambda, SPECTRUM_ILLUMINANT);
            L = rgb_add(L, rgb_scale(rgb_mul(rgb_mul(S, Il), term), f_dist));
            RAY_TREE_NOTE(tree, shadow(tree, (int)i, &sr, t_max, S, Il, rgb_scale(m->color[MAT_KD], ndl),
                                          rgb_scale(m->color[MAT_KS], spec), ndl, rv, f_dist));
        }
    }
    return L;
}

/* ---- mirror and refracted rays ------------------------------------------- */

SPECIALISED bool worth_tracing(rgb weight, rgb w, double min_weight)
{
    return rgb_max(rgb_mul(weight, w)) >= min_weight && rgb_max(w) > 0;
}

/* The Fresnel split at a hit (optics/interface.h), at one wavelength (or
 * RGB): *ev, and the surface's optics seen from the side. */
SPECIALISED surface_optics scatter_event(const whitted *w, const ray *r, const material *m, const surface_side *side,
                                         double lambda, bool plain, interface_event *ev)
{
    struct prism_ray_tree *tree = plain ? NULL : w->tree;
    surface_optics so = surface_optics_of(m, side);
    double eta_out = m->index_outside, eta_in = interior_index(m, lambda);
    double eta_i = side->enter ? eta_out : eta_in, eta_t = side->enter ? eta_in : eta_out;
    interface_scatter(&so, r->dir, side->N, eta_i, eta_t, ev);
    RAY_TREE_NOTE(tree, split(tree, eta_i, eta_t, ev->w_reflect, ev->w_transmit, ev->tir));
    (void)tree;
    return so;
}

/* The mirror (refract false) or refracted ray of a hit along dir, of
 * Fresnel weight wt, and its state; tir: the mirror ray is total internal
 * reflection. */
SPECIALISED void child_ray(const surface_interaction *si, const surface_side *side, const offset_frame *of,
                           const path_state *ps, vec3 dir, rgb wt, bool refract, bool tir, double lambda, ray *out,
                           path_state *next)
{
    *out = ray_make(offset_frame_origin(of, side->Ng, dir), dir);
    path_state n = {ps->depth + 1, rgb_mul(ps->weight, wt), medium_after(si, side, refract, tir, ps->medium), lambda,
                    refract ? RAY_REFRACTED : RAY_MIRROR};
    *next = n;
}

/* The mirror and refracted rays a hit sends on, at one wavelength (or
 * RGB), each with its Fresnel weight (optics/interface.h), where worth
 * tracing: [0] the mirror ray, [1] the refracted ray. */
typedef struct {
    bool has[2];
    ray *r[2];           /* where the caller wants each ray written */
    path_state *next[2]; /* ... and its state */
    rgb w[2];
    bool tir;        /* the mirror ray is total internal reflection */
    bool tir_inside; /* ... staying inside, where the local shading counts again */
} scatter_rays;

SPECIALISED void scatter_rays_at(const whitted *w, const ray *r, const surface_interaction *si, const material *m,
                                 const surface_side *side, const offset_frame *of, const path_state *ps, bool plain,
                                 scatter_rays *sc)
{
    double lambda = plain ? 0 : ps->lambda;
    if (plain && m->fresnel == FRESNEL_NONE && !material_is_transmissive(m) &&
        !worth_tracing(ps->weight, side->reflects ? m->color[MAT_KR] : rgb_gray(0), w->min_weight)) {
        /* opaque, of a constant reflectance too weak to follow (a matte
         * floor): interface_scatter's answer, without its directions */
        sc->tir = sc->tir_inside = false;
        sc->has[0] = sc->has[1] = false;
        return;
    }
    interface_event ev;
    surface_optics so = scatter_event(w, r, m, side, lambda, plain, &ev);
    sc->tir = ev.tir;
    sc->tir_inside = ev.tir && side->tir_stays_inside;
    sc->has[0] = worth_tracing(ps->weight, ev.w_reflect, w->min_weight);
    if (sc->has[0]) {
        child_ray(si, side, of, ps, ev.reflected, ev.w_reflect, false, ev.tir, lambda, sc->r[0], sc->next[0]);
        sc->w[0] = ev.w_reflect;
    }
    sc->has[1] = so.transmissive && !ev.tir && worth_tracing(ps->weight, ev.w_transmit, w->min_weight);
    if (sc->has[1]) {
        child_ray(si, side, of, ps, ev.refracted, ev.w_transmit, true, false, lambda, sc->r[1], sc->next[1]);
        sc->w[1] = ev.w_transmit;
    }
}

/* The frame every ray of hit si leaves from, made into *own (the shadows
 * ahead keep none: their set-up makes it in lanes, and few hits that had
 * one are shaded here). */
SPECIALISED const offset_frame *hit_frame(const surface_interaction *si, offset_frame *own)
{
    *own = offset_frame_make(si->hit.p, si->hit.p_err, si->hit.ng);
    return own;
}

/* A dispersive interface met by an RGB path: the rest of the path as a
 * bundle of stratified wavelengths, each refracted by its own index, back
 * in RGB (whitted.c). */
rgb whitted_scatter_spectral(const whitted *w, const ray *r, const surface_interaction *si,
                             const surface_side *side, const offset_frame *of, const path_state *ps, rgb local);

#endif

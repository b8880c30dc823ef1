/* whitted.c - Whitted's recursion (Ray Tracing II, "Recursive Ray Tracing"):
 * find the surface a ray sees, shade it locally with shadow rays, then follow
 * the mirror and refracted rays, cut at a depth limit and once a path's
 * weight is negligible. trace() is the whole algorithm on one page; read it
 * against the lecture (or pbrt-v4's Integrator::Li).
 *
 * Local shading follows the course format (FORMAT.md): I = ke + ka Ia + sum
 * over lights of f_dist S I_L (kd max(N.L,0) + ks max(R.V,0)^n), Phong with
 * a raw exponent; a transmissive surface is also lit from behind. One code
 * path serves RGB and single wavelengths: at wavelength lambda every colour
 * becomes its spectral value, carried in all three channels (lambda = 0
 * means RGB).
 *
 * The integrator knows no shape: scene_trace() finishes every hit into a
 * surface_interaction (normals, uv, material, media), and the material's
 * shading model decides the rest in two named places, surface_arrival()
 * (surface_side.h) and escape() (the course renderer's rules are
 * course_model.h). Where the next
 * features plug in:
 *  - recording every ray of a pixel (inspect): the observer `w->tree`
 *    (ray_tree.h), NULL in normal renders, noted in trace() (begin, hit or
 *    miss, end), in local_shading (each shadow ray) and in scatter() (the
 *    split and each child ray);
 *  - area lights (soft): sampled per light in local_shading, at the shading
 *    point si->hit.p with side->N_light; scene_shadow is the visibility;
 *  - rain (render/medium.h): through_rain() at the end of every segment in
 *    air, a hit's or an escape's, dims what the ray brings by exp(-tau) and
 *    adds the sunlight the drops scatter into it; shadow rays take the
 *    rain's transmittance in local_shading;
 *  - photon gathering (photon): in trace() next to local_shading, at hits
 *    whose material is diffuse; photons are traced with the same optics
 *    (optics/interface.h: interface_scatter) and scene_trace().
 */
#include "whitted.h"

#include <math.h>
#include <stdatomic.h>

#include "../math/float_err.h"
#include "../optics/reflect_refract.h"
#include "../optics/spectrum.h"
#include "course_model.h"
#include "environment.h"
#include "lights.h"
#include "medium.h"
#include "ray_tree.h"
#include "surface_side.h"

/* A colour as seen at wavelength lambda (0: unchanged RGB). */
static rgb at_lambda(rgb c, double lambda, int kind)
{
    return lambda > 0 ? rgb_gray(rgb_to_spectrum(c, lambda, kind)) : c;
}

static void material_at_lambda(material *m, double lambda)
{
    if (lambda <= 0)
        return;
    for (int i = 0; i < MAT_N_COLORS; i++)
        m->color[i] = at_lambda(m->color[i], lambda, i == MAT_KE ? SPECTRUM_ILLUMINANT : SPECTRUM_REFLECTANCE);
}

/* Interior index at lambda: the dispersion model where there is one. */
static double interior_index(const material *m, double lambda)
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

/* *hit (unless NULL) tells whether r met a surface. */
static rgb trace(const whitted *w, const ray *r, const path_state *ps, bool *hit);
/* trace() for a plain path (path_is_plain): the same code compiled with no
 * recorder, no caustics, no rain and RGB, so none of their tests is made. */
static rgb trace_plain(const whitted *w, const ray *r, const path_state *ps, bool *hit);

/* Is this path plain: RGB, in a render without recorder, caustics or rain?
 * Its children stay plain, unless a dispersive interface splits it into
 * wavelengths (scatter_spectral, which takes the general path). */
static inline bool path_is_plain(const whitted *w, const path_state *ps)
{
    return !w->tree && !w->caustics && !w->s->n_media && !(ps->lambda > 0);
}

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
static rgb transmittance(const whitted *w, const path_state *ps, double d)
{
    if (ps->medium < 0)
        return rgb_gray(1);
    const material *med = &w->s->materials[w->s->objects[ps->medium].material];
    if (med->transmission != TRANSMIT_DISTANCE)
        return rgb_gray(1);
    rgb kt = at_lambda(med->color[MAT_KT], ps->lambda, SPECTRUM_REFLECTANCE);
    return rgb_pow(kt, d);
}

/* Radiance L arriving from r(t) (t = INFINITY for an escape) as seen from
 * r's origin through the scene's rain; paths inside an object see none. */
static rgb through_rain_slow(const whitted *w, const ray *r, const path_state *ps, double t, rgb L)
{
    rgb seen = medium_radiance(w->s, r, t, L, ps->lambda, w->lambda_jitter, w->stats);
    RAY_TREE_NOTE(w->tree, medium(w->tree, r, t, L, seen, ps->lambda, w->lambda_jitter));
    return seen;
}

static inline rgb through_rain(const whitted *w, const ray *r, const path_state *ps, double t, rgb L, bool plain)
{
    if (plain || ps->medium >= 0 || !w->s->n_media) /* (the tree notes no medium without rain either) */
        return L;
    return through_rain_slow(w, r, ps, t, L);
}

/* ---- local shading ------------------------------------------------------- */

/* With caustics on, light through glass arrives as photons (render/sppm.h):
 * a shadow ray is blocked by any surface, transmissive or not, except an
 * area light's own disk, which casts no shadow (passed, a few at most). */
static rgb caustic_shadow(const scene *s, const ray *r, double t_max, trace_stats *stats)
{
    surface_hit h;
    if (stats)
        stats->shadow_rays++;
    ray q = *r;
    for (int pass = 0; pass < 16 && scene_intersect(s, &q, t_max, &h, stats); pass++) {
        if (!s->objects[h.object].light_surface)
            return rgb_gray(0);
        vec3 org = offset_ray_origin(h.p, h.p_err, h.ng, q.dir);
        t_max -= v3_length(v3_sub(org, q.org)) / v3_length(q.dir);
        q.org = org;
    }
    return rgb_gray(1);
}

/* max(R.V, 0)^n, the Phong lobe; pow only where its value can matter: it
 * is 0 behind the lobe (n > 0) and unused without a specular colour (then
 * any finite value gives the same sum, so skip it for n >= 0 up to where
 * rounding of R.V just above 1 could still overflow). */
static double phong_lobe(double rv, double n, bool specular)
{
    if (n > 0 && !(rv > 0))
        return 0;
    if (!specular && n >= 0 && n <= 1e6)
        return 0;
    return pow(rv > 0 ? rv : 0, n);
}

#if defined(__GNUC__)
#define SPECIALISED static inline __attribute__((always_inline))
#else
#define SPECIALISED static inline
#endif

/* The shadow ray from hit h towards li along Ldir (it leaves from the side
 * of the surface the light is on) into *sr, *t_max, and the light it lets
 * through; or, where the eye packets traced it ahead (render.c), that ray
 * and its answer: the same bits. */
SPECIALISED rgb shadow_towards(const whitted *w, const shadow_ahead *ahead, const surface_hit *h,
                               const offset_frame *of, const light *li, vec3 Ldir, ray *sr, double *t_max,
                               bool caustics)
{
    if (ahead && ahead->traced) {
        *sr = ahead->r, *t_max = ahead->t_max;
        if (w->stats)
            w->stats->shadow_rays++;
        return ahead->answer;
    }
    vec3 org = offset_frame_origin(of, h->ng, Ldir);
    *t_max = light_shadow_distance(li, org, Ldir);
    *sr = ray_make(org, Ldir);
    bool inside = v3_dot(Ldir, h->ng) < 0 && !h->flat;
    return caustics ? caustic_shadow(w->s, sr, *t_max, w->stats)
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
    const material *m = &si->material;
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

SPECIALISED rgb local_shading(const whitted *w, const shadow_ahead *aheads, const surface_interaction *si,
                              const surface_side *side, const offset_frame *of, vec3 V, double lambda, bool plain)
{
    if (plain)
        return local_shading_at(w, aheads, si, side, of, V, 0, true);
    return lambda > 0 ? local_shading_at(w, aheads, si, side, of, V, lambda, false)
                      : local_shading_at(w, aheads, si, side, of, V, 0, false);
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

/* Mirror reflection and Snell refraction at a hit: scatter_rays_at's rays
 * traced and weighted. local is the hit's local shading, counted again
 * where the side asks for it at TIR. (Not through scatter_rays: the
 * struct's stores cost the recursion 0.3-1%.) */
SPECIALISED rgb scatter_at(const whitted *w, const ray *r, const surface_interaction *si, const material *m,
                           const surface_side *side, const offset_frame *of, const path_state *ps, rgb local,
                           bool plain)
{
    struct prism_ray_tree *tree = plain ? NULL : w->tree;
    double lambda = plain ? 0 : ps->lambda;
    interface_event ev;
    surface_optics so = scatter_event(w, r, m, side, lambda, plain, &ev);
    bool tir_inside = ev.tir && side->tir_stays_inside;
    rgb L = rgb_gray(0);
    if (worth_tracing(ps->weight, ev.w_reflect, w->min_weight)) {
        ray rr;
        path_state next;
        child_ray(si, side, of, ps, ev.reflected, ev.w_reflect, false, ev.tir, lambda, &rr, &next);
        bool hit;
        RAY_TREE_NOTE(tree, child(tree, ev.tir ? PRISM_RAY_TIR : PRISM_RAY_REFLECTED, ev.w_reflect));
        L = rgb_madd(L, ev.w_reflect, (plain ? trace_plain : trace)(w, &rr, &next, &hit));
        if (tir_inside && hit) {
            L = rgb_add(L, local);
            RAY_TREE_NOTE(tree, extra(tree, local));
        }
    }
    if (so.transmissive && !ev.tir && worth_tracing(ps->weight, ev.w_transmit, w->min_weight)) {
        ray tr;
        path_state next;
        child_ray(si, side, of, ps, ev.refracted, ev.w_transmit, true, false, lambda, &tr, &next);
        RAY_TREE_NOTE(tree, child(tree, PRISM_RAY_REFRACTED, ev.w_transmit));
        L = rgb_madd(L, ev.w_transmit, (plain ? trace_plain : trace)(w, &tr, &next, NULL));
    }
    return L;
}

/* scatter_at for any path (the spectral bundles call it per wavelength). */
static rgb scatter(const whitted *w, const ray *r, const surface_interaction *si, const material *m,
                   const surface_side *side, const offset_frame *of, const path_state *ps, rgb local)
{
    return scatter_at(w, r, si, m, side, of, ps, local, false);
}

static int bundle_size(const whitted *w)
{
    int n = w->n_wavelengths > 0 ? w->n_wavelengths : 16;
    return n > PRISM_MAX_WAVELENGTHS ? PRISM_MAX_WAVELENGTHS : n;
}

/* A dispersive interface met by an RGB path: from here on the path is a
 * bundle of stratified wavelengths, each refracted by its own index. */
static rgb scatter_spectral(const whitted *w, const ray *r, const surface_interaction *si,
                            const surface_side *side, const offset_frame *of, const path_state *ps, rgb local)
{
    int n = bundle_size(w);
    double lambdas[PRISM_MAX_WAVELENGTHS], values[PRISM_MAX_WAVELENGTHS];
    spectrum_sample_wavelengths(n, w->lambda_jitter, lambdas);
    RAY_TREE_NOTE(w->tree, bundle(w->tree, lambdas, n));
    path_state pk = *ps;
    pk.weight = rgb_gray(rgb_max(ps->weight));
    for (int k = 0; k < n; k++) {
        material mk = si->material;
        material_at_lambda(&mk, lambdas[k]);
        pk.lambda = lambdas[k];
        values[k] = scatter(w, r, si, &mk, side, of, &pk, rgb_gray(at_lambda(local, lambdas[k], SPECTRUM_ILLUMINANT).r)).r;
    }
    return spectrum_bundle_to_rgb(lambdas, values, n);
}

/* ---- the recursion ------------------------------------------------------- */

/* The frame every ray of hit si leaves from: made ahead with its shadow
 * ray (whitted_shadows_ahead), else made into *own. */
SPECIALISED const offset_frame *hit_frame(const shadow_ahead *aheads, const surface_interaction *si,
                                          offset_frame *own)
{
    if (aheads && aheads->si == si)
        return &aheads->of;
    *own = offset_frame_make(si->hit.p, si->hit.p_err, si->hit.ng);
    return own;
}

/* given (unless NULL) is the eye ray's surface found by the caller
 * (whitted_radiance_hit): *given is that surface, or NULL for none. It is
 * shaded where it lies, copied only to be resolved at a wavelength. */
SPECIALISED rgb trace_at(const whitted *w, const ray *r, const path_state *ps, bool *hit,
                         const surface_interaction *const *given, bool plain)
{
    struct prism_ray_tree *tree = plain ? NULL : w->tree;
    double lambda = plain ? 0 : ps->lambda;
    RAY_TREE_NOTE(tree, begin(tree, r, ps->depth, ps->weight, lambda));
    surface_interaction own;
    const surface_interaction *at = &own;
    bool found;
    if (given) {
        at = *given;
        found = at != NULL;
    } else {
        found = scene_trace(w->s, r, ps->kind, w->course_ties, &own, w->stats);
    }
    if (hit)
        *hit = found;
    if (!found) {
        rgb env = through_rain(w, r, ps, INFINITY, escape(w, r, ps), plain);
        RAY_TREE_NOTE(tree, miss(tree, env));
        return env;
    }
    if (lambda > 0) {
        if (at != &own)
            own = *at;
        material_at_lambda(&own.material, lambda);
        at = &own;
    }
    surface_side side;
    surface_arrival(w->s, at, r->dir, &side);
    RAY_TREE_NOTE(tree, hit(tree, &at->hit, side.N, side.Ng, side.enter));
    /* Every shadow, mirror and refracted ray of this hit leaves from it. */
    offset_frame own_frame;
    const offset_frame *of = hit_frame(w->shadows_ahead, at, &own_frame);
    rgb L = local_shading(w, w->shadows_ahead, at, &side, of, v3_neg(r->dir), lambda, plain);
    if (ps->depth < w->max_depth) {
        const material *m = &at->material;
        if (lambda <= 0 && m->disp.kind != DISPERSION_NONE && material_is_transmissive(m))
            L = rgb_add(L, scatter_spectral(w, r, at, &side, of, ps, L));
        else
            L = rgb_add(L, scatter_at(w, r, at, m, &side, of, ps, L, plain));
    }
    rgb absorption = rgb_gray(1);
    if (ps->medium >= 0) { /* (in air the product with 1 is L itself) */
        absorption = transmittance(w, ps, at->hit.t * v3_length(r->dir));
        L = rgb_mul(L, absorption);
    }
    L = through_rain(w, r, ps, at->hit.t, L, plain);
    RAY_TREE_NOTE(tree, end(tree, L, absorption));
    return L;
}

static rgb trace_from(const whitted *w, const ray *r, const path_state *ps, bool *hit,
                      const surface_interaction *const *given)
{
    return path_is_plain(w, ps) ? trace_at(w, r, ps, hit, given, true) : trace_at(w, r, ps, hit, given, false);
}

static rgb trace_plain(const whitted *w, const ray *r, const path_state *ps, bool *hit)
{
    return trace_at(w, r, ps, hit, NULL, true);
}

static rgb trace(const whitted *w, const ray *r, const path_state *ps, bool *hit)
{
    return trace_from(w, r, ps, hit, NULL);
}

rgb whitted_radiance(const whitted *w, const ray *r, int depth, rgb weight, int medium)
{
    path_state ps = {depth, weight, medium, 0, RAY_CAMERA};
    return trace(w, r, &ps, NULL);
}

rgb whitted_radiance_hit(const whitted *w, const ray *r, const surface_interaction *si)
{
    path_state ps = {0, rgb_gray(1), -1, 0, RAY_CAMERA};
    return trace_from(w, r, &ps, NULL, &si);
}

rgb whitted_radiance_spectral(const whitted *w, const ray *r)
{
    int n = bundle_size(w);
    double lambdas[PRISM_MAX_WAVELENGTHS], values[PRISM_MAX_WAVELENGTHS];
    spectrum_sample_wavelengths(n, w->lambda_jitter, lambdas);
    RAY_TREE_NOTE(w->tree, bundle(w->tree, lambdas, n));
    for (int k = 0; k < n; k++) {
        path_state ps = {0, rgb_gray(1), -1, lambdas[k], RAY_CAMERA};
        values[k] = trace(w, r, &ps, NULL).r;
    }
    return spectrum_bundle_to_rgb(lambdas, values, n);
}

/* ---- the recursion over a packet of eye hits ----------------------------- */

static atomic_int packet_recursion_off;

void whitted_packet_recursion(int on) { atomic_store(&packet_recursion_off, !on); }

bool whitted_packet_serves(const whitted *w)
{
    return !atomic_load_explicit(&packet_recursion_off, memory_order_relaxed) && !w->tree && !w->caustics &&
           !w->s->n_media && !w->stats;
}

/* The packet's recursion generation by generation: a wave is up to 8 rays
 * of one generation (of any lanes) and one kind, traced as one packet; each
 * hit is shaded as trace_at shades it, its mirror rays make one wave and its
 * refracted rays another (so no wave has more rays than the eye packet),
 * whose radiance comes back before the hits' own is summed, in trace_at's
 * order of operations: the same bits.
 * The secondary hits' shadow rays are shading's own: traced ahead as
 * packets they measured no faster (docs/performance.md, session 5). */
enum { WAVE_MAX = SCENE_PACKET_SIZE };

typedef struct {
    const whitted *w; /* per lane */
    const packet_scene *pk;
} wave_ctx;

/* The mirror or the refracted rays a wave sends on (one of each a hit at most). */
typedef struct {
    int n;
    ray r[WAVE_MAX];
    path_state ps[WAVE_MAX];
    int lane[WAVE_MAX];
} wave_rays;

/* What trace_at keeps of a hit while its children are traced. */
typedef struct {
    bool scattered;  /* below the depth limit: L = local + the children's sum */
    bool direct;     /* that sum was computed by the recursion, in sum */
    bool tir_inside; /* scatter_rays.tir_inside */
    bool absorbs;    /* inside a medium: L *= absorption */
    int child[2];    /* scatter_rays' rays in the next wave, -1: not traced */
    rgb w[2];
    rgb local, sum, absorption;
} wave_hit;

/* trace_at's plain path for ray r at surface si up to its children, which
 * go to *mirror and *refr (their indices there in h->child). */
static void wave_shade(const whitted *w, const ray *r, const path_state *ps, int lane, const surface_interaction *si,
                       const shadow_ahead *aheads, wave_hit *h, wave_rays *mirror, wave_rays *refr)
{
    surface_side side;
    surface_arrival(w->s, si, r->dir, &side);
    offset_frame own;
    const offset_frame *of = hit_frame(aheads, si, &own);
    rgb L = local_shading_at(w, aheads, si, &side, of, v3_neg(r->dir), 0, true);
    h->local = L;
    h->scattered = ps->depth < w->max_depth;
    h->direct = false;
    h->child[0] = h->child[1] = -1;
    if (h->scattered) {
        const material *m = &si->material;
        if (m->disp.kind != DISPERSION_NONE && material_is_transmissive(m)) {
            h->direct = true;
            h->sum = scatter_spectral(w, r, si, &side, of, ps, L);
        } else {
            scatter_rays sc;
            wave_rays *to[2] = {mirror, refr};
            for (int c = 0; c < 2; c++)
                sc.r[c] = &to[c]->r[to[c]->n], sc.next[c] = &to[c]->ps[to[c]->n];
            scatter_rays_at(w, r, si, m, &side, of, ps, true, &sc);
            h->tir_inside = sc.tir_inside;
            for (int c = 0; c < 2; c++)
                if (sc.has[c]) {
                    wave_rays *q = to[c];
                    h->child[c] = q->n;
                    q->lane[q->n++] = lane;
                    h->w[c] = sc.w[c];
                }
        }
    }
    h->absorbs = ps->medium >= 0;
    if (h->absorbs)
        h->absorption = transmittance(w, ps, si->hit.t * v3_length(r->dir));
}

/* Radiance out[k] along r[k] (k < n <= WAVE_MAX, of state ps[k], for lane
 * lane[k]) and whether it met a surface; given (unless NULL): the rays'
 * surfaces were found (bit k of given_found), with w[lane].shadows_ahead. */
static void wave_run(const wave_ctx *c, const ray *r, const path_state *ps, const int *lane, int n,
                     const surface_interaction *given, unsigned given_found, rgb *out, bool *hit)
{
    const whitted *w0 = &c->w[lane[0]];
    surface_interaction own[WAVE_MAX];
    const surface_interaction *si = given ? given : own;
    unsigned found = given_found;
    if (!given) {
        /* runs of one kind (one run but for a caller's mixed wave) */
        found = 0;
        for (int k0 = 0, k1; k0 < n; k0 = k1) {
            for (k1 = k0 + 1; k1 < n && k1 - k0 < SCENE_PACKET_SIZE && ps[k1].kind == ps[k0].kind; k1++)
                ;
            unsigned mask = (1u << (k1 - k0)) - 1;
            unsigned f = scene_trace_packet(c->pk, w0->s, r + k0, mask, ps[k0].kind, w0->course_ties, own + k0);
            found |= f << k0;
        }
    }
    wave_hit h[WAVE_MAX];
    wave_rays mirror, refr;
    mirror.n = refr.n = 0;
    for (int k = 0; k < n; k++) {
        hit[k] = found >> k & 1;
        const whitted *w = &c->w[lane[k]];
        if (hit[k])
            wave_shade(w, &r[k], &ps[k], lane[k], &si[k], given ? w->shadows_ahead : NULL, &h[k], &mirror, &refr);
        else
            out[k] = escape(w, &r[k], &ps[k]);
    }
    /* the next wave: the mirror rays, then the refracted rays */
    rgb cL[2 * WAVE_MAX];
    bool chit[2 * WAVE_MAX];
    if (mirror.n)
        wave_run(c, mirror.r, mirror.ps, mirror.lane, mirror.n, NULL, 0, cL, chit);
    int m0 = mirror.n; /* where the refracted rays' answers begin */
    if (refr.n)
        wave_run(c, refr.r, refr.ps, refr.lane, refr.n, NULL, 0, cL + m0, chit + m0);
    for (int k = 0; k < n; k++) {
        if (!hit[k])
            continue;
        const wave_hit *hk = &h[k];
        rgb L = hk->local;
        if (hk->scattered) {
            rgb S;
            if (hk->direct) {
                S = hk->sum;
            } else {
                S = rgb_gray(0);
                if (hk->child[0] >= 0) {
                    S = rgb_madd(S, hk->w[0], cL[hk->child[0]]);
                    if (hk->tir_inside && chit[hk->child[0]])
                        S = rgb_add(S, L);
                }
                if (hk->child[1] >= 0)
                    S = rgb_madd(S, hk->w[1], cL[m0 + hk->child[1]]);
            }
            L = rgb_add(L, S);
        }
        if (hk->absorbs)
            L = rgb_mul(L, hk->absorption);
        out[k] = L;
    }
}

void whitted_radiance_packet(const whitted w[SCENE_PACKET_SIZE], const packet_scene *pk,
                             const ray r[SCENE_PACKET_SIZE], const surface_interaction si[SCENE_PACKET_SIZE],
                             unsigned found, unsigned active, rgb out[SCENE_PACKET_SIZE])
{
    wave_ctx c = {w, pk};
    /* the active lanes are 0 .. n-1 (render.c's packets) */
    int n = __builtin_popcount(active);
    path_state ps[SCENE_PACKET_SIZE];
    int lane[SCENE_PACKET_SIZE];
    for (int i = 0; i < n; i++) {
        path_state p = {0, rgb_gray(1), -1, 0, RAY_CAMERA};
        ps[i] = p, lane[i] = i;
    }
    bool hit[SCENE_PACKET_SIZE];
    wave_run(&c, r, ps, lane, n, si, found, out, hit);
}

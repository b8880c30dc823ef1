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
 * The shading of a hit (local shading, the split, the child rays) is
 * whitted_shading.h, shared with the waves over packets (whitted_waves.c).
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

#include "course_lanes.h"
#include "whitted_shading.h"

static void material_at_lambda(material *m, double lambda)
{
    if (lambda <= 0)
        return;
    for (int i = 0; i < MAT_N_COLORS; i++)
        m->color[i] = at_lambda(m->color[i], lambda, i == MAT_KE ? SPECTRUM_ILLUMINANT : SPECTRUM_REFLECTANCE);
}

/* *hit (unless NULL) tells whether r met a surface. */
static rgb trace(const whitted *w, const ray *r, const path_state *ps, bool *hit);
/* trace() for a plain path (path_is_plain): the same code compiled with no
 * recorder, no caustics, no rain and RGB, so none of their tests is made. */
static rgb trace_plain(const whitted *w, const ray *r, const path_state *ps, bool *hit);

/* Is this path plain: RGB, in a render without recorder, caustics or rain?
 * Its children stay plain, unless a dispersive interface splits it into
 * wavelengths (whitted_scatter_spectral, which takes the general path). */
static inline bool path_is_plain(const whitted *w, const path_state *ps)
{
    return !w->tree && !w->caustics && !w->s->n_media && !(ps->lambda > 0);
}

/* ---- rain ---------------------------------------------------------------- */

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

/* A shadow ray is blocked by any surface, transmissive or not, except an
 * area light's own disk, which casts no shadow (passed, a few at most). */
rgb whitted_caustic_shadow(const scene *s, const ray *r, double t_max, trace_stats *stats)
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

SPECIALISED rgb local_shading(const whitted *w, const shadow_ahead *aheads, const surface_interaction *si,
                              const surface_side *side, const offset_frame *of, vec3 V, double lambda, bool plain)
{
    if (plain)
        return local_shading_at(w, aheads, si, side, of, V, 0, true);
    return lambda > 0 ? local_shading_at(w, aheads, si, side, of, V, lambda, false)
                      : local_shading_at(w, aheads, si, side, of, V, 0, false);
}

/* ---- mirror and refracted rays ------------------------------------------- */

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
    if (plain && m->fresnel == FRESNEL_NONE && !material_is_transmissive(m) &&
        !worth_tracing(ps->weight, side->reflects ? m->color[MAT_KR] : rgb_gray(0), w->min_weight))
        return rgb_gray(0); /* scatter_rays_at's matte short cut: no child ray, so no split to compute */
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

rgb whitted_scatter_spectral(const whitted *w, const ray *r, const surface_interaction *si,
                             const surface_side *side, const offset_frame *of, const path_state *ps, rgb local)
{
    int n = bundle_size(w);
    double lambdas[PRISM_MAX_WAVELENGTHS], values[PRISM_MAX_WAVELENGTHS];
    spectrum_sample_wavelengths(n, w->lambda_jitter, lambdas);
    RAY_TREE_NOTE(w->tree, bundle(w->tree, lambdas, n));
    path_state pk = *ps;
    pk.weight = rgb_gray(rgb_max(ps->weight));
    for (int k = 0; k < n; k++) {
        material mk = *si->mat;
        material_at_lambda(&mk, lambdas[k]);
        pk.lambda = lambdas[k];
        values[k] = scatter(w, r, si, &mk, side, of, &pk, rgb_gray(at_lambda(local, lambdas[k], SPECTRUM_ILLUMINANT).r)).r;
    }
    return spectrum_bundle_to_rgb(lambdas, values, n);
}

/* ---- the recursion ------------------------------------------------------- */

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
            own = *at, own.material = *at->mat;
        material_at_lambda(&own.material, lambda);
        own.mat = &own.material;
        at = &own;
    }
    surface_side side;
    surface_arrival(w->s, at, r->dir, &side);
    RAY_TREE_NOTE(tree, hit(tree, &at->hit, side.N, side.Ng, side.enter));
    /* Every shadow, mirror and refracted ray of this hit leaves from it. */
    offset_frame own_frame;
    const offset_frame *of = hit_frame(at, &own_frame);
    rgb L = local_shading(w, w->shadows_ahead, at, &side, of, v3_neg(r->dir), lambda, plain);
    if (ps->depth < w->max_depth) {
        const material *m = at->mat;
        if (lambda <= 0 && m->disp.kind != DISPERSION_NONE && material_is_transmissive(m))
            L = rgb_add(L, whitted_scatter_spectral(w, r, at, &side, of, ps, L));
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

/* The eye hits lanes[0 .. k-1] shaded in the course lanes: trace_at's answer,
 * its local shading plus the +0 of scatter_at's matte short cut where the
 * depth allows children (+0 turns a -0 channel into +0). */
static void radiance_lanes(const whitted w[], const packet_scene *pk, const ray r[], const surface_interaction si[],
                           const int lanes[], int k, rgb out[])
{
    const whitted *w0 = &w[lanes[0]];
    course_local_lanes(w0, pk, r, si, lanes, k, 0 < w0->max_depth, out);
}

void whitted_radiance_hits(const whitted w[SCENE_PACKET_SIZE], const packet_scene *pk,
                           const ray r[SCENE_PACKET_SIZE], const surface_interaction si[SCENE_PACKET_SIZE],
                           unsigned found, int n, rgb out[SCENE_PACKET_SIZE])
{
    if (n <= 0 || !course_lanes_serve(&w[0])) {
        for (int i = 0; i < n; i++)
            out[i] = whitted_radiance_hit(&w[i], &r[i], found >> i & 1 ? &si[i] : NULL);
        return;
    }
    /* (the lanes serve plain paths only: a miss is trace_at's escape alone) */
    const path_state eye = {0, rgb_gray(1), -1, 0, RAY_CAMERA};
    const material *served = NULL; /* the last material the lanes took: a packet's hits mostly share one */
    rgb miss = rgb_gray(0);        /* the last miss's escape: every eye ray's where only the background shows */
    bool miss_known = false;
    int lanes[COURSE_LANES], k = 0;
    for (int i = 0; i < n; i++) {
        if (!(found >> i & 1)) {
            if (!miss_known)
                miss = escape(&w[i], &r[i], &eye), miss_known = w[i].background_only;
            out[i] = miss;
        } else if ((si[i].mat == served || course_lanes_serve_material(&w[i], si[i].mat)) &&
                   course_lanes_serve_place(&w[i], &si[i])) {
            served = si[i].mat;
            lanes[k++] = i;
            if (k == COURSE_LANES)
                radiance_lanes(w, pk, r, si, lanes, k, out), k = 0;
        } else {
            out[i] = whitted_radiance_hit(&w[i], &r[i], &si[i]);
        }
    }
    if (k)
        radiance_lanes(w, pk, r, si, lanes, k, out);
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

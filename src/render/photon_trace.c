/* photon_trace.c - following photons from the lights; see photon_trace.h. */
#include "photon_trace.h"

#include <math.h>
#include <stdlib.h>

#include "../math/float_err.h"
#include "../scene/scene_accel.h"
#include "../optics/dispersion.h"
#include "../optics/reflect_refract.h"
#include "../optics/spectrum.h"
#include "sampler.h"
#include "scene_trace.h"
#include "surface_side.h"
#include "whitted.h"

void photon_list_free(photon_list *l)
{
    free(l->v);
    l->v = NULL;
    l->n = l->cap = 0;
}

static bool photon_list_push(photon_list *l, const photon *p)
{
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 1024;
        photon *v = realloc(l->v, cap * sizeof *v);
        if (!v)
            return false;
        l->v = v, l->cap = cap;
    }
    l->v[l->n++] = *p;
    return true;
}

enum { PILOT_PHOTONS = 1024 };

static bool specular(const material *m)
{
    return !rgb_is_black(m->color[MAT_KR]) || m->color_map[MAT_KR] >= 0 || material_is_transmissive(m);
}

/* The photon's random numbers for emission: direction (2), position on the
 * light (2), the target sphere (1). */
static void emission_numbers(uint64_t key, double u[5])
{
    for (int k = 0; k < 4; k++)
        u[k] = sample_1d(key, 0, (uint32_t)(2 + k));
    u[4] = sample_1d(key, 0, 6);
}

static ray emit(const photon_source *ps, const light *l, const double u[5], double *weight)
{
    return light_emit_aimed(l, &ps->bounds, ps->targets, ps->n_targets, u, weight);
}

/* The mean, over PILOT_PHOTONS photons of l (a fixed, hashed set), of their
 * weight where the first surface they meet is a mirror or glass; *mean_w is
 * the mean weight of all. */
static double specular_first_share(const photon_source *ps, const light *l, double *mean_w)
{
    double hits = 0, all = 0;
    for (uint64_t j = 0; j < PILOT_PHOTONS; j++) {
        uint64_t key = ((uint64_t)0xffffff << 40) | j;
        double u[5], w;
        emission_numbers(key, u);
        ray r = emit(ps, l, u, &w);
        if (!(w > 0) || !isfinite(w))
            continue;
        all += w;
        surface_hit h;
        if (!scene_intersect(ps->s, &r, INFINITY, &h, NULL))
            continue;
        material m;
        surface_material(ps->s, &h, &m);
        hits += specular(&m) ? w : 0;
    }
    *mean_w = all / PILOT_PHOTONS;
    return hits / PILOT_PHOTONS;
}

/* The bounding spheres of every object that can reflect or transmit light
 * (a mesh with materials per vertex counts if any of them can); none when
 * one of them is unbounded. */
static bool find_targets(photon_source *ps)
{
    const scene *s = ps->s;
    ps->targets = malloc((s->n_objects ? s->n_objects : 1) * sizeof *ps->targets);
    if (!ps->targets)
        return false;
    ps->n_targets = 0;
    for (size_t i = 0; i < s->n_objects; i++) {
        const object *o = &s->objects[i];
        if (o->light_surface)
            continue;
        bool spec = specular(&s->materials[o->material]);
        if (o->kind == OBJ_MESH && s->meshes[o->mesh]->vertex_material) {
            const mesh *me = s->meshes[o->mesh];
            for (size_t v = 0; v < me->n_vertices && !spec; v++)
                spec = specular(&s->materials[me->vertex_material[v]]);
        }
        if (!spec)
            continue;
        aabb bb = object_world_bounds(s, o);
        vec3 d = v3_sub(bb.hi, bb.lo);
        if (!(isfinite(d.x) && isfinite(d.y) && isfinite(d.z)) || d.x < 0) {
            ps->n_targets = 0; /* an unbounded mirror: no aiming */
            return true;
        }
        ps->targets[ps->n_targets++] = (aim_target){v3_scale(v3_add(bb.lo, bb.hi), 0.5), 0.5 * v3_length(d)};
    }
    return true;
}

bool photon_source_init(photon_source *ps, const scene *s, int max_depth)
{
    ps->s = s;
    ps->max_depth = max_depth;
    ps->observer = NULL;
    ps->bounds = light_bounds_of(s);
    ps->lambda_lo = PRISM_LAMBDA_MIN, ps->lambda_hi = PRISM_LAMBDA_MAX;
    ps->n_lights = 0;
    ps->targets = NULL, ps->n_targets = 0;
    ps->lights = malloc((s->n_lights + 1) * sizeof *ps->lights);
    ps->cdf = malloc((s->n_lights + 1) * sizeof *ps->cdf);
    ps->power = malloc((s->n_lights + 1) * sizeof *ps->power);
    if (!ps->lights || !ps->cdf || !ps->power || !find_targets(ps)) {
        photon_source_free(ps);
        return false;
    }
    double total = 0;
    ps->cdf[0] = 0;
    for (size_t i = 0; i < s->n_lights; i++) {
        const light *l = &s->lights[i];
        double p = light_power(l, &ps->bounds);
        /* Chosen by the power that can make caustics: the brightest channel
         * times the weighted share of pilot photons whose first hit is a
         * mirror or glass (plus a pilot photon's worth, so no light that
         * might is left out). */
        double mean_w, share = specular_first_share(ps, l, &mean_w);
        double choose = p * rgb_max(l->color) * (share + mean_w / PILOT_PHOTONS);
        if (!(choose > 0) || !isfinite(choose))
            continue;
        ps->lights[ps->n_lights] = l;
        ps->power[ps->n_lights] = p;
        total += choose;
        ps->cdf[++ps->n_lights] = total;
    }
    for (size_t i = 1; i <= ps->n_lights; i++)
        ps->cdf[i] /= total;
    return true;
}

void photon_source_free(photon_source *ps)
{
    free(ps->lights);
    free(ps->cdf);
    free(ps->power);
    free(ps->targets);
    ps->lights = NULL, ps->cdf = ps->power = NULL;
    ps->targets = NULL, ps->n_targets = 0;
    ps->n_lights = 0;
}

/* The photon's random number for (bounce, dim). */
static double rnd(uint64_t key, uint32_t bounce, uint32_t dim) { return sample_1d(key, bounce, dim); }

static bool has_diffuse(const material *m)
{
    return !rgb_is_black(m->color[MAT_KD]) || m->color_map[MAT_KD] >= 0;
}

static double reflectance_at(rgb c, double lambda) { return rgb_to_spectrum(c, lambda, SPECTRUM_REFLECTANCE); }

static double interior_index(const material *m, double lambda)
{
    return m->disp.kind != DISPERSION_NONE ? dispersion_index(&m->disp, lambda) : m->scalar[MAT_INDEX];
}

/* A photon in flight: RGB (lambda 0) until a dispersive surface. */
typedef struct {
    double lambda;  /* its stratum's wavelength, used from the first dispersive surface on */
    bool spectral;
    rgb power;      /* RGB power, or the spectral power in .r */
} flight;

/* The photon becomes its single wavelength: the light's colour and the
 * path's weight so far become their spectra at lambda. */
static void go_spectral(flight *f, rgb light_color)
{
    rgb c = rgb_mul(light_color, f->power);
    f->power = rgb_make(rgb_to_spectrum(c, f->lambda, SPECTRUM_ILLUMINANT), 0, 0);
    f->spectral = true;
}

static bool dispersive(const material *m)
{
    return m->disp.kind != DISPERSION_NONE && material_is_transmissive(m);
}

bool photon_trace_range(const photon_source *ps, uint32_t pass, uint64_t first, uint64_t count, uint64_t n_pass,
                        photon_list *out, photon_stats *stats)
{
    const scene *s = ps->s;
    if (!photon_source_any(ps))
        return true;
    for (uint64_t i = first; i < first + count; i++) {
        uint64_t key = ((uint64_t)pass << 40) | i; /* photon indices stay below 2^40 */
        /* Light by power, wavelength in this photon's stratum of the pass. */
        double ul = rnd(key, 0, 0);
        size_t li = 0;
        while (li + 1 < ps->n_lights && ps->cdf[li + 1] <= ul)
            li++;
        const light *l = ps->lights[li];
        double p_light = ps->cdf[li + 1] - ps->cdf[li];
        double u[5], weight;
        emission_numbers(key, u);
        ray r = emit(ps, l, u, &weight);
        /* In RGB, power holds the path's weight; the light's colour joins
         * it when stored (or as a spectrum at a dispersive surface). */
        flight f = {ps->lambda_lo + (i + rnd(key, 0, 1)) * (ps->lambda_hi - ps->lambda_lo) / n_pass, false,
                    rgb_gray(weight * ps->power[li] / p_light)};
        if (stats)
            stats->traced++;
        if (!(f.power.r > 0))
            continue;
        int medium = -1;   /* object whose inside the photon travels through */
        ray_kind kind = RAY_CAMERA; /* a photon leaving the light sees what an eye ray sees */
        double travelled = 0;
        for (int bounce = 0; bounce <= ps->max_depth; bounce++) {
            surface_interaction si;
            if (stats)
                stats->segments++;
            bool found = scene_trace(s, &r, kind, false, &si, NULL);
            if (ps->observer)
                ps->observer->segment(ps->observer, i, bounce, &r, found ? &si.hit : NULL,
                                      f.spectral ? rgb_gray(f.power.r) : rgb_mul(f.power, l->color),
                                      f.spectral ? f.lambda : 0);
            if (!found)
                break;
            const surface_hit h = si.hit;
            double seg = h.t * v3_length(r.dir);
            travelled += seg;
            if (medium >= 0) {
                const material *med = &s->materials[s->objects[medium].material];
                if (med->transmission == TRANSMIT_DISTANCE) {
                    rgb kt = med->color[MAT_KT];
                    if (f.spectral)
                        f.power.r *= pow(reflectance_at(kt, f.lambda), seg);
                    else
                        f.power = rgb_mul(f.power, rgb_make(pow(kt.r, seg), pow(kt.g, seg), pow(kt.b, seg)));
                }
            }
            material m = si.material;
            if (bounce > 0 && has_diffuse(&m)) {
                double att = light_photon_attenuation(l, travelled);
                rgb pw = f.spectral ? f.power : rgb_mul(f.power, l->color);
                photon ph = {{(float)h.p.x, (float)h.p.y, (float)h.p.z},
                             {(float)r.dir.x, (float)r.dir.y, (float)r.dir.z},
                             f.spectral ? (float)f.lambda : 0,
                             {(float)(pw.r * att), (float)(pw.g * att), (float)(pw.b * att)}};
                if (!photon_list_push(out, &ph))
                    return false;
                if (ps->observer)
                    ps->observer->stored(ps->observer, i, &ph);
                if (stats)
                    stats->stored++;
            }
            if (bounce == ps->max_depth)
                break;
            if (!f.spectral && dispersive(&m))
                go_spectral(&f, l->color);
            /* The specular split (at the photon's wavelength once spectral),
             * with the eye path's side rules and optics (surface_side.h,
             * optics/interface.h). */
            surface_side side;
            surface_arrival(s, &si, r.dir, &side);
            if (f.spectral)
                for (int c = MAT_KS; c < MAT_N_COLORS; c++)
                    m.color[c] = rgb_gray(reflectance_at(m.color[c], f.lambda));
            surface_optics so = surface_optics_of(&m, &side);
            double eta_out = m.index_outside, eta_in = f.spectral ? interior_index(&m, f.lambda) : m.scalar[MAT_INDEX];
            double eta_i = side.enter ? eta_out : eta_in, eta_t = side.enter ? eta_in : eta_out;
            interface_event ev;
            interface_scatter(&so, r.dir, side.N, eta_i, eta_t, &ev);
            rgb w_r = ev.w_reflect, w_t = ev.w_transmit;
            /* Russian roulette on the brightest channel: survive with
             * probability min(1, total), then reflect or transmit in
             * proportion; the power is divided by the probability, so for a
             * grey split it stays constant where total <= 1. */
            double wr = rgb_max(w_r), wt = rgb_max(w_t), total = wr + wt;
            if (!(total > 0))
                break;
            double survive = fmin(1, total);
            double uc = rnd(key, (uint32_t)bounce + 1, 0);
            if (uc >= survive)
                break;
            bool reflect = uc < survive * (wr / total);
            double p_choice = survive * (reflect ? wr : wt) / total;
            f.power = rgb_scale(rgb_mul(f.power, reflect ? w_r : w_t), 1 / p_choice);
            vec3 d = reflect ? ev.reflected : ev.refracted;
            r = ray_make(offset_ray_origin(h.p, h.p_err, side.Ng, d), d);
            medium = medium_after(&si, &side, !reflect, ev.tir, medium);
            kind = reflect ? RAY_MIRROR : RAY_REFRACTED;
        }
    }
    return true;
}

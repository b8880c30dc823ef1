/* photon_trace.h - photons from the lights through mirrors and glass
 * (Jensen 2001, ch. 5-6; caustic paths L S+ D). Each photon carries one
 * wavelength, stratified over 380-780 nm across a pass, so a dispersive
 * surface bends each by its own index; it is followed with the eye path's
 * optics (Snell, total internal reflection, whitted_split's Fresnel per
 * material) and stored where it meets a diffuse surface after at least one
 * specular bounce. Photons that reach a diffuse surface straight from the
 * light are not stored: shadow rays carry that light. Random numbers are
 * hashed from (pass, photon index, bounce), so the photons of a pass do not
 * depend on which thread traced them. */
#ifndef PRISM_PHOTON_TRACE_H
#define PRISM_PHOTON_TRACE_H

#include <stddef.h>
#include <stdint.h>

#include "../scene/scene.h"
#include "lights.h"
#include "scene_trace.h"

/* A stored photon. Like the eye path, a photon is RGB until it meets a
 * dispersive surface: all wavelengths of a path through mirrors and
 * non-dispersive glass go the same way, so it carries the light's colour
 * (lambda 0, power = RGB power) and adds no colour noise. At its first
 * dispersive surface it becomes the single wavelength of its stratum
 * (lambda > 0, power[0] = spectral power at lambda: the light's spectrum
 * there times the path's weight so far, as spectra). Powers are the light's
 * power (lights.h) over the probability of having chosen the light; a pass's
 * estimate divides the sum by the number of photons emitted. */
typedef struct {
    float p[3];
    float wi[3];   /* unit, the way the photon travelled when it arrived */
    float lambda;  /* nm, or 0 for an RGB photon */
    float power[3];
} photon;

typedef struct {
    photon *v;
    size_t n, cap;
} photon_list;

void photon_list_free(photon_list *l);

/* An observer of the photons traced, for the inspector (ray_tree.h), NULL
 * in renders: segment() for every straight piece a photon travels (h NULL
 * when it leaves the scene; power as photon.power would hold it there,
 * but for the light's distance attenuation),
 * stored() for every photon stored. */
typedef struct photon_observer {
    void (*segment)(struct photon_observer *o, uint64_t index, int bounce, const ray *r, const surface_hit *h,
                    rgb power, double lambda);
    void (*stored)(struct photon_observer *o, uint64_t index, const photon *p);
} photon_observer;

/* What photon_trace needs, prepared once per render. */
typedef struct {
    const scene *s;
    int max_depth;          /* specular bounces followed */
    light_bounds bounds;
    size_t n_lights;        /* lights that emit photons */
    const light **lights;
    double *cdf;            /* light choice by power, n_lights + 1 entries */
    double *power;          /* light_power of each */
    aim_target *targets;    /* bounding spheres of the mirrors and glass (lights.h); */
    size_t n_targets;       /* none when one is unbounded: photons are then not aimed */
    /* The band the pass's wavelengths are stratified over: 380-780 nm, or a
     * narrower one for tests that follow one band (sppm_config). */
    double lambda_lo, lambda_hi;
    photon_observer *observer; /* NULL (photon_source_init) but in the inspector */
} photon_source;

/* Returns false when out of memory (or with no light that emits). */
bool photon_source_init(photon_source *ps, const scene *s, int max_depth);
void photon_source_free(photon_source *ps);
/* Whether some light emits photons. */
static inline bool photon_source_any(const photon_source *ps) { return ps->n_lights > 0; }

/* Traces photons [first, first + count) of a pass of n_pass photons,
 * appending what they store to out. Returns false when out of memory. */
typedef struct {
    uint64_t traced;   /* photons emitted */
    uint64_t stored;   /* photons stored */
    uint64_t segments; /* rays traced */
} photon_stats;

bool photon_trace_range(const photon_source *ps, uint32_t pass, uint64_t first, uint64_t count, uint64_t n_pass,
                        photon_list *out, photon_stats *stats);

#endif

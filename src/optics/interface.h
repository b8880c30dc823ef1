/* interface.h - what a ray does at a smooth surface, as one decision the
 * integrator and a photon tracer share: the mirror and Snell directions,
 * total internal reflection, and how the ray's weight is split between the
 * two (constant kr/kt, Schlick or exact Fresnel). Source: Ray Tracing II
 * ("Fresnel", "Total internal reflection", "Recursive Ray Tracing"). */
#ifndef PRISM_OPTICS_INTERFACE_H
#define PRISM_OPTICS_INTERFACE_H

#include <math.h>
#include <stdbool.h>

#include "math/color.h"
#include "math/vec3.h"
#include "reflect_refract.h"

typedef enum {
    FRESNEL_NONE,    /* constant kr and kt */
    FRESNEL_SCHLICK, /* R(theta) = R0 + (1-R0)(1-cos)^5 */
    FRESNEL_EXACT    /* unpolarized dielectric Fresnel equations */
} fresnel_mode;

/* The optical description of one surface at one wavelength (or RGB). */
typedef struct {
    fresnel_mode fresnel;
    rgb kr;            /* constant reflectance; with Fresnel on an opaque surface, R0 per channel */
    rgb kt;            /* transmittance taken at the surface (1 where it is absorbed along the path) */
    bool transmissive; /* light passes into the interior */
} surface_optics;

/* Reflection and transmission weights at incidence cosine cos_i (>= 0)
 * going from index eta_i to eta_t. With Fresnel on a transmissive surface
 * *w_reflect + *w_transmit = 1 exactly (before kt). At total internal
 * reflection (tir) nothing is transmitted: with Fresnel everything is
 * reflected, with constant weights the transmitted share kt joins kr. */
void whitted_split(const surface_optics *o, double cos_i, double eta_i, double eta_t, bool tir, rgb *w_reflect,
                   rgb *w_transmit);

/* One ray (unit dir) meeting the surface with unit normal N on its own side. */
typedef struct {
    vec3 reflected;  /* mirror direction */
    vec3 refracted;  /* Snell direction; (0,0,0) when opaque or at TIR */
    bool tir;        /* total internal reflection */
    rgb w_reflect, w_transmit;
} interface_event;

/* Inline so that a caller using only some of the outputs pays for those. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void interface_scatter(const surface_optics *o, vec3 dir, vec3 N, double eta_i, double eta_t,
                                     interface_event *ev)
{
    double c = fabs(v3_dot(dir, N)), cos_i = c < 1 ? c : 1; /* fmin(1, c), NaN giving 1, without the call */
    ev->refracted = v3(0, 0, 0);
    ev->tir = o->transmissive && !refract_dir(dir, N, eta_i, eta_t, &ev->refracted);
    ev->reflected = reflect_dir(dir, N);
    if (o->fresnel == FRESNEL_NONE && !ev->tir) { /* whitted_split's constant weights, without the call */
        ev->w_reflect = o->kr;
        ev->w_transmit = o->transmissive ? o->kt : rgb_gray(0);
        return;
    }
    whitted_split(o, cos_i, eta_i, eta_t, ev->tir, &ev->w_reflect, &ev->w_transmit);
}

#endif

/* lights.h - what each kind of light sends: the direction and strength of
 * its light at a surface point (for the shadow rays of direct lighting), and
 * photons leaving it (for caustics, render/photon_trace.h). Point and spot
 * lights are positions with an intensity, directional lights and beams carry
 * an irradiance across their direction. */
#ifndef PRISM_LIGHTS_H
#define PRISM_LIGHTS_H

#include <math.h>
#include <stdbool.h>

#include "../math/ray.h"
#include "../scene/scene.h"

/* Light of l arriving at p: *to_light (unit) points towards the light and
 * *scale is the course's distance attenuation f (point, spot) times the
 * spot's cone profile; a beam gives 1 inside its aperture's prism of light.
 * Returns false where l sends nothing to p. */
bool light_incident_any(const light *l, vec3 p, vec3 *to_light, double *scale);

/* The course's distance attenuation: 1 / (a + b d + c d^2) where that is below 1, else 1. */
static inline double light_course_attenuation(const light *l, double dist)
{
    double denom = l->atten_const + l->atten_linear * dist + l->atten_quad * dist * dist;
    return denom > 1 ? 1 / denom : 1;
}

/* The direction to a light with a position and its attenuation at p (the
 * point light's whole answer; the spot's before its cone). */
static inline bool light_incident_from(const light *l, vec3 p, vec3 *to_light, double *scale)
{
    vec3 to = v3_sub(l->position, p);
    double dist = v3_length(to);
    if (!(dist > 0))
        return false;
    *to_light = v3_scale(to, 1 / dist);
    *scale = light_course_attenuation(l, dist);
    return true;
}

/* light_incident_any, with the point light (the common case) inline. */
static inline bool light_incident(const light *l, vec3 p, vec3 *to_light, double *scale)
{
    if (l->kind != LIGHT_POINT)
        return light_incident_any(l, p, to_light, scale);
    return light_incident_from(l, p, to_light, scale) && *scale > 0;
}

/* Length of the shadow ray from org towards the light along to_light:
 * the distance to a point or spot light, to a beam's aperture plane, or
 * infinity for a directional light. */
static inline double light_shadow_distance(const light *l, vec3 org, vec3 to_light)
{
    (void)to_light;
    switch (l->kind) {
    case LIGHT_POINT:
    case LIGHT_AREA:
    case LIGHT_SPOT: return v3_length(v3_sub(l->position, org));
    case LIGHT_BEAM: return fmax(0, v3_dot(v3_sub(org, l->position), l->direction));
    default: return INFINITY;
    }
}

/* The spot's profile at cos_angle off its axis: 1 inside the inner cone, 0
 * outside the outer, smoothstep in cos between. */
double light_spot_profile(const light *l, double cos_angle);

/* Where photons leave from: the sphere around the scene's bounded objects,
 * which directional lights cover with a disk. */
typedef struct {
    vec3 centre;
    double radius;
} light_bounds;

light_bounds light_bounds_of(const scene *s);

/* The light's power per unit of its colour's spectrum (W for colour 1):
 * 4 pi for a point light, the profile-weighted solid angle of a spot, the
 * aperture's area for a beam, the covering disk's area for a directional
 * light. Intensities and irradiances multiply it per wavelength. */
double light_power(const light *l, const light_bounds *b);

/* A photon leaving l from four uniform numbers in [0,1): its ray (unit
 * direction) and its share of light_power (1 where the light emits
 * uniformly, the cone profile over a spot's solid angle). */
ray light_emit(const light *l, const light_bounds *b, const double u[4], double *weight);

/* Photons aimed at what can make a caustic: the bounding spheres of the
 * mirrors and glass (photon_trace.h). A photon whose first hit is a diffuse
 * surface is never stored, and every direction whose first hit is a mirror
 * or glass lies inside one of the spheres' cones (or disks, for a
 * directional light), so a light may send its photons into those alone.
 * light_emit_aimed picks a sphere in proportion to its solid angle (its
 * disk's area) and a direction uniformly inside its cone; the pdf of a
 * direction is then (cones holding it) / (sum of the cones' solid angles),
 * and *weight is the light's emission over that pdf, as a share of
 * light_power like light_emit's. Where aiming cannot win (the origin inside
 * a sphere, or cones covering half the sky) it falls back to light_emit.
 * Beams are never aimed (their aperture already is). u has five numbers:
 * u[4] picks the sphere. */
typedef struct {
    vec3 centre;
    double radius;
} aim_target;

ray light_emit_aimed(const light *l, const light_bounds *b, const aim_target *t, size_t n_targets, const double u[5],
                     double *weight);

/* What the course's attenuation does to a photon that has travelled dist
 * from a point or spot light: f(dist) dist^2, so that photons, whose density
 * falls as 1/dist^2, deposit the irradiance I f(dist) cos that the shadow
 * rays give (1 for the physical default f = 1/d^2 beyond unit distance).
 * 1 for directional lights and beams. */
double light_photon_attenuation(const light *l, double dist);

#endif

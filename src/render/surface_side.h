/* surface_side.h - how a ray meets a surface, by the material's shading
 * model: the side it arrives from, the normals to shade and offset with,
 * and the surface's optics as seen from there. The one place the model is
 * chosen for a hit; the eye paths (whitted.c) and the photon and visible-
 * point paths (photon_trace.c, sppm.c) all take their side rules from it. */
#ifndef PRISM_SURFACE_SIDE_H
#define PRISM_SURFACE_SIDE_H

#include <stdbool.h>

#include "../optics/interface.h"
#include "scene_trace.h"

typedef struct {
    vec3 N;         /* shading normal turned to the side the ray comes from */
    vec3 Ng;        /* geometric normal on that side (ray offsets) */
    vec3 N_light;   /* the normal lights are evaluated with */
    bool enter;     /* a refracted ray goes into the medium (inside) */
    bool lit;       /* lights contribute to the local shading */
    bool reflects;  /* the kr term applies on this side */
    bool tir_stays_inside; /* at TIR the reflected ray stays in the medium and
                              the local shading counts again where it lands */
} surface_side;

/* The physical rules decide the side by the geometric normal and shade on
 * the side seen; the course's are course_side (course_model.h). dir need
 * not be unit length. */
void surface_arrival(const scene *s, const surface_interaction *si, vec3 dir, surface_side *side);

/* The optics of material m (at the wavelength it was resolved for) seen
 * from that side. */
static inline surface_optics surface_optics_of(const material *m, const surface_side *side)
{
    surface_optics o = {m->fresnel, side->reflects ? m->color[MAT_KR] : rgb_gray(0),
                        m->transmission == TRANSMIT_SURFACE ? m->color[MAT_KT] : rgb_gray(1),
                        material_is_transmissive(m)};
    return o;
}

/* The medium a ray continues in after the event: refracted, it crosses to
 * the other side; reflected, it stays (also inside at TIR where the side
 * asks for it). */
static inline int medium_after(const surface_interaction *si, const surface_side *side, bool refracted, bool tir,
                               int medium)
{
    if (refracted)
        return side->enter ? si->medium_inside : si->medium_outside;
    return tir && side->tir_stays_inside ? si->medium_inside : medium;
}

#endif

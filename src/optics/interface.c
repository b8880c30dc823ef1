/* interface.c - the Whitted split of a ray's weight at a smooth surface;
 * see interface.h. */
#include "interface.h"

#include "fresnel.h"
#include "math/int_pow.h"

void whitted_split(const surface_optics *o, double cos_i, double eta_i, double eta_t, bool tir, rgb *w_reflect,
                   rgb *w_transmit)
{
    if (o->fresnel == FRESNEL_NONE) {
        *w_reflect = o->kr;
        *w_transmit = o->transmissive ? o->kt : rgb_gray(0);
    } else if (!o->transmissive) {
        /* Opaque: Schlick with R0 = kr per channel (both modes; a conductor's
         * exact Fresnel needs a complex index the format does not have). */
        double f = int_pow(1 - cos_i, 5);
        *w_reflect = rgb_add(o->kr, rgb_scale(rgb_sub(rgb_gray(1), o->kr), f));
        *w_transmit = rgb_gray(0);
    } else {
        double F = o->fresnel == FRESNEL_EXACT ? fresnel_dielectric(cos_i, eta_i, eta_t)
                                               : fresnel_schlick(cos_i, eta_i, eta_t);
        *w_reflect = rgb_gray(F);
        *w_transmit = rgb_mul(rgb_gray(1 - F), o->kt);
    }
    if (tir) {
        /* What would have been transmitted is reflected. */
        if (o->fresnel == FRESNEL_NONE)
            *w_reflect = rgb_add(*w_reflect, *w_transmit);
        else
            *w_reflect = rgb_gray(1);
        *w_transmit = rgb_gray(0);
    }
}

/* scene_packet_ahead.c - the eye hits' first shadow rays set up ahead of
 * shading and traced as a packet (whitted_shadows_ahead, whitted.h): for a
 * point light the set-up runs in SIMD lanes (packet_ahead_*, the same
 * operations as the single-ray code), otherwise hit by hit. */
#include <math.h>

#include "../math/float_err.h"
#include "lights.h"
#include "scene_packet_lanes.h"
#include "whitted.h"

/* Does shading ask this hit for direct light at all? (local_shading_at's test) */
static bool reflects_direct(const material *mat)
{
    return !(rgb_is_black(mat->color[MAT_KD]) && rgb_is_black(mat->color[MAT_KS]) && mat->color_map[MAT_KD] < 0 &&
             mat->color_map[MAT_KS] < 0);
}

/* Shading's own shadow ray of an opaque surface lit from behind is none. */
static bool lit_from_behind(const material *mat, double dn, double de)
{
    return !material_is_transmissive(mat) && (de < 0 ? dn <= 0 : dn >= 0);
}

/* The point light's set-up of the hits in want, in lanes; returns the lanes
 * that shade with a shadow ray (into sr, t_max, start, inside). */
static unsigned point_light_lanes(const packet_scene *pk, const light *li, size_t light_index,
                                  const ray r[SCENE_PACKET_SIZE], const surface_interaction si[SCENE_PACKET_SIZE],
                                  unsigned want, shadow_ahead ahead[SCENE_PACKET_SIZE], ray sr[SCENE_PACKET_SIZE],
                                  double t_max[SCENE_PACKET_SIZE], int start[SCENE_PACKET_SIZE],
                                  bool inside[SCENE_PACKET_SIZE])
{
    packet_ahead_in in;
    packet_ahead_out out;
    int first = __builtin_ctz(want);
    for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
        const surface_hit *h = &si[want >> i & 1 ? i : first].hit;
        in.p[0][i] = h->p.x, in.p[1][i] = h->p.y, in.p[2][i] = h->p.z;
        in.e[0][i] = h->p_err.x, in.e[1][i] = h->p_err.y, in.e[2][i] = h->p_err.z;
        in.n[0][i] = h->ng.x, in.n[1][i] = h->ng.y, in.n[2][i] = h->ng.z;
    }
    const double lc[6] = {li->position.x, li->position.y, li->position.z,
                          li->atten_const, li->atten_linear, li->atten_quad};
    if (packet_lanes_avx2_chosen(pk))
        packet_ahead_avx2(&in, lc, &out);
    else
        packet_ahead_sse2(&in, lc, &out);
    unsigned traced = 0;
    for (unsigned m = want; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        const surface_hit *h = &si[i].hit;
        shadow_ahead *a = &ahead[i];
        a->si = &si[i];
        a->light = light_index;
        a->traced = false;
        a->of.p = h->p, a->of.p_err = h->p_err, a->of.n = h->ng;
        a->of.offset = v3(out.offset[0][i], out.offset[1][i], out.offset[2][i]);
        a->to_light = v3(out.to_light[0][i], out.to_light[1][i], out.to_light[2][i]);
        a->scale = out.scale[i];
        /* light_incident: a distance, and light arriving */
        a->incident = out.dist[i] > 0 && a->scale > 0;
        if (!a->incident)
            continue;
        double dn = out.dn[i];
        if (lit_from_behind(&si[i].material, dn, v3_dot(h->ng, r[i].dir)))
            continue;
        vec3 org;
        if (out.scalar >> i & 1) {
            org = offset_frame_origin(&a->of, h->ng, a->to_light);
            t_max[i] = light_shadow_distance(li, org, a->to_light);
        } else {
            org = v3(out.org[0][i], out.org[1][i], out.org[2][i]);
            t_max[i] = out.t_max[i];
        }
        sr[i] = ray_make(org, a->to_light);
        start[i] = (int)h->object;
        inside[i] = dn < 0 && !h->flat;
        traced |= 1u << i;
    }
    return traced;
}

void whitted_shadows_ahead(const scene *s, const packet_scene *pk, int light_index, const ray r[SCENE_PACKET_SIZE],
                           const surface_interaction si[SCENE_PACKET_SIZE], unsigned found,
                           shadow_ahead ahead[SCENE_PACKET_SIZE])
{
    const light *li = &s->lights[light_index];
    ray sr[SCENE_PACKET_SIZE];
    double t_max[SCENE_PACKET_SIZE];
    int start[SCENE_PACKET_SIZE];
    bool inside[SCENE_PACKET_SIZE];
    unsigned lit = 0;
    for (unsigned m = found; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        if (reflects_direct(&si[i].material)) /* else shading asks for no direct light */
            lit |= 1u << i;
    }
    if (!lit)
        return;
    unsigned want = 0;
    if (li->kind == LIGHT_POINT) {
        want = point_light_lanes(pk, li, (size_t)light_index, r, si, lit, ahead, sr, t_max, start, inside);
    } else {
        for (unsigned m = lit; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            const surface_hit *h = &si[i].hit;
            shadow_ahead *a = &ahead[i];
            a->si = &si[i];
            a->light = (size_t)light_index;
            a->traced = false;
            a->of = offset_frame_make(h->p, h->p_err, h->ng); /* what shading leaves from */
            a->incident = light_incident(li, h->p, &a->to_light, &a->scale);
            if (!a->incident)
                continue;
            vec3 Ldir = a->to_light;
            double dn = v3_dot(h->ng, Ldir);
            if (lit_from_behind(&si[i].material, dn, v3_dot(h->ng, r[i].dir)))
                continue;
            vec3 org = offset_frame_origin(&a->of, h->ng, Ldir);
            sr[i] = ray_make(org, Ldir);
            t_max[i] = light_shadow_distance(li, org, Ldir);
            start[i] = (int)h->object;
            inside[i] = dn < 0 && !h->flat;
            want |= 1u << i;
        }
    }
    if (!want)
        return;
    rgb answer[SCENE_PACKET_SIZE];
    scene_shadow_packet(pk, s, sr, t_max, start, inside, want, answer);
    for (unsigned m = want; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        shadow_ahead *a = &ahead[i];
        a->traced = true;
        a->r = sr[i], a->t_max = t_max[i], a->answer = answer[i];
    }
}

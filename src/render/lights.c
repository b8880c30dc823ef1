/* lights.c - light arriving at a point, and photons leaving a light; see
 * lights.h. */
#include "lights.h"

#include <math.h>

#include "../scene/scene_accel.h"
#include "light_sample.h"

double light_spot_profile(const light *l, double cos_angle)
{
    if (cos_angle >= l->cos_inner)
        return 1;
    if (cos_angle <= l->cos_outer)
        return 0;
    double t = (cos_angle - l->cos_outer) / (l->cos_inner - l->cos_outer);
    return t * t * (3 - 2 * t);
}

/* The beam's second aperture axis. */
static vec3 slit_v(const light *l) { return v3_cross(l->direction, l->slit_u); }

static bool in_aperture(const light *l, vec3 lateral)
{
    if (l->beam_radius > 0)
        return v3_length2(lateral) <= l->beam_radius * l->beam_radius;
    return fabs(v3_dot(lateral, l->slit_u)) <= 0.5 * l->slit_w && fabs(v3_dot(lateral, slit_v(l))) <= 0.5 * l->slit_h;
}

bool light_incident_any(const light *l, vec3 p, vec3 *to_light, double *scale)
{
    switch (l->kind) {
    case LIGHT_POINT:
    case LIGHT_AREA: /* its centre; shading takes its samples (light_sample.h) */
    case LIGHT_SPOT: {
        if (!light_incident_from(l, p, to_light, scale))
            return false;
        if (l->kind == LIGHT_SPOT)
            *scale *= light_spot_profile(l, -v3_dot(*to_light, l->direction));
        return *scale > 0;
    }
    case LIGHT_DIRECTIONAL:
        *to_light = v3_neg(l->direction);
        *scale = 1;
        return true;
    case LIGHT_BEAM: {
        vec3 q = v3_sub(p, l->position);
        double along = v3_dot(q, l->direction);
        if (!(along > 0) || !in_aperture(l, v3_madd(q, l->direction, -along)))
            return false;
        *to_light = v3_neg(l->direction);
        *scale = 1;
        return true;
    }
    }
    return false;
}


light_bounds light_bounds_of(const scene *s)
{
    light_bounds b = {v3(0, 0, 0), 1};
    const scene_accel *a = s->accel;
    if (a && a->world_bounds.lo.x <= a->world_bounds.hi.x) {
        b.centre = v3_scale(v3_add(a->world_bounds.lo, a->world_bounds.hi), 0.5);
        b.radius = fmax(1e-6, 0.5 * v3_length(v3_sub(a->world_bounds.hi, a->world_bounds.lo)));
    }
    return b;
}

/* A spot's emission, integrated over its cone: 2 pi times the integral of
 * the profile over cos from cos_outer to 1 (closed form for the smoothstep:
 * the edge band contributes half its width). */
static double spot_solid_angle(const light *l)
{
    return 2 * M_PI * ((1 - l->cos_inner) + 0.5 * (l->cos_inner - l->cos_outer));
}

double light_power(const light *l, const light_bounds *b)
{
    switch (l->kind) {
    case LIGHT_POINT:
    case LIGHT_AREA: return 4 * M_PI;
    case LIGHT_SPOT: return spot_solid_angle(l);
    case LIGHT_DIRECTIONAL: return M_PI * b->radius * b->radius;
    case LIGHT_BEAM:
        return l->beam_radius > 0 ? M_PI * l->beam_radius * l->beam_radius : l->slit_w * l->slit_h;
    }
    return 0;
}

/* Two unit vectors completing the unit w to a right-handed frame. */
static void frame_of(vec3 w, vec3 *a, vec3 *c)
{
    vec3 h = fabs(w.x) > 0.5 ? v3(0, 1, 0) : v3(1, 0, 0);
    *a = v3_normalize(v3_cross(h, w));
    *c = v3_cross(w, *a);
}

/* Direction at angle acos(cos_t) around the axis w, azimuth 2 pi u. */
static vec3 around(vec3 w, double cos_t, double u)
{
    vec3 a, c;
    frame_of(w, &a, &c);
    double sin_t = sqrt(fmax(0, 1 - cos_t * cos_t)), phi = 2 * M_PI * u;
    return v3_add(v3_scale(w, cos_t), v3_add(v3_scale(a, sin_t * cos(phi)), v3_scale(c, sin_t * sin(phi))));
}

/* A directional light's photon direction (spread over a visible sun's
 * disk by u[2], u[3]) and a frame *a, *c across it. */
static vec3 sun_direction(const light *l, const double u[4], vec3 *a, vec3 *c)
{
    vec3 d = l->direction;
    if (l->angular_radius > 0)
        d = around(d, 1 - u[2] * (1 - cos(l->angular_radius)), u[3]);
    frame_of(d, a, c);
    return d;
}

ray light_emit(const light *l, const light_bounds *b, const double u[4], double *weight)
{
    *weight = 1;
    switch (l->kind) {
    case LIGHT_POINT:
        return ray_make(l->position, around(v3(0, 0, 1), 1 - 2 * u[0], u[1]));
    case LIGHT_AREA: /* a point light spread over its disk, uniformly by area */
        return ray_make(light_disk_point(l, u[2], u[3]), around(v3(0, 0, 1), 1 - 2 * u[0], u[1]));
    case LIGHT_SPOT: {
        /* Uniform over the outer cone; the profile weights the photon. */
        double cos_t = 1 - u[0] * (1 - l->cos_outer);
        *weight = light_spot_profile(l, cos_t) * 2 * M_PI * (1 - l->cos_outer) / spot_solid_angle(l);
        return ray_make(l->position, around(l->direction, cos_t, u[1]));
    }
    case LIGHT_DIRECTIONAL: {
        vec3 a, c, d = sun_direction(l, u, &a, &c);
        double r = b->radius * sqrt(u[0]), phi = 2 * M_PI * u[1];
        vec3 org = v3_madd(b->centre, d, -2 * b->radius);
        org = v3_add(org, v3_add(v3_scale(a, r * cos(phi)), v3_scale(c, r * sin(phi))));
        return ray_make(org, d);
    }
    case LIGHT_BEAM: {
        vec3 off;
        if (l->beam_radius > 0) {
            vec3 a, c;
            frame_of(l->direction, &a, &c);
            double r = l->beam_radius * sqrt(u[0]), phi = 2 * M_PI * u[1];
            off = v3_add(v3_scale(a, r * cos(phi)), v3_scale(c, r * sin(phi)));
        } else {
            off = v3_add(v3_scale(l->slit_u, (u[0] - 0.5) * l->slit_w), v3_scale(slit_v(l), (u[1] - 0.5) * l->slit_h));
        }
        return ray_make(v3_add(l->position, off), l->direction);
    }
    }
    return ray_make(v3(0, 0, 0), v3(0, 0, 1));
}

double light_photon_attenuation(const light *l, double dist)
{
    if (l->kind != LIGHT_POINT && l->kind != LIGHT_SPOT && l->kind != LIGHT_AREA)
        return 1;
    return light_course_attenuation(l, dist) * dist * dist;
}

/* A cone of directions from an origin towards one target sphere. */
typedef struct {
    vec3 axis;
    double cos_max, solid_angle;
} aim_cone;

enum { AIM_MAX_TARGETS = 64 };

/* The cones from org; false when org is inside a sphere (no cone). */
static bool cones_from(vec3 org, const aim_target *t, size_t n, aim_cone *c, double *total)
{
    *total = 0;
    for (size_t i = 0; i < n; i++) {
        vec3 to = v3_sub(t[i].centre, org);
        double d = v3_length(to);
        if (!(d > t[i].radius * (1 + 1e-9)))
            return false;
        double sin_max = t[i].radius / d;
        c[i].axis = v3_scale(to, 1 / d);
        c[i].cos_max = sqrt(fmax(0, 1 - sin_max * sin_max));
        c[i].solid_angle = 2 * M_PI * (1 - c[i].cos_max);
        *total += c[i].solid_angle;
    }
    return true;
}

/* Index j with cdf weights w: the first whose running sum passes u * total. */
static size_t pick(const double *w, size_t n, double total, double u)
{
    double at = u * total, sum = 0;
    for (size_t i = 0; i + 1 < n; i++) {
        sum += w[i];
        if (at < sum)
            return i;
    }
    return n - 1;
}

/* A direction from org into one of the cones, and its pdf's inverse
 * (total / cones holding it); false when aiming does not pay. */
static bool aim_direction(vec3 org, const aim_target *t, size_t n, const double u[5], vec3 *dir, double *inv_pdf)
{
    aim_cone c[AIM_MAX_TARGETS];
    double w[AIM_MAX_TARGETS], total;
    if (!cones_from(org, t, n, c, &total) || !(total < 2 * M_PI))
        return false;
    for (size_t i = 0; i < n; i++)
        w[i] = c[i].solid_angle;
    size_t j = pick(w, n, total, u[4]);
    *dir = around(c[j].axis, 1 - u[0] * (1 - c[j].cos_max), u[1]);
    int holding = 1; /* its own cone, whatever rounding says */
    for (size_t i = 0; i < n; i++)
        holding += i != j && v3_dot(*dir, c[i].axis) >= c[i].cos_max;
    *inv_pdf = total / holding;
    return true;
}

ray light_emit_aimed(const light *l, const light_bounds *b, const aim_target *t, size_t n_targets, const double u[5],
                     double *weight)
{
    if (n_targets == 0 || n_targets > AIM_MAX_TARGETS)
        return light_emit(l, b, u, weight);
    vec3 dir;
    double inv_pdf;
    switch (l->kind) {
    case LIGHT_POINT:
    case LIGHT_AREA: {
        vec3 org = l->kind == LIGHT_AREA ? light_disk_point(l, u[2], u[3]) : l->position;
        if (!aim_direction(org, t, n_targets, u, &dir, &inv_pdf))
            return light_emit(l, b, u, weight);
        *weight = inv_pdf / (4 * M_PI);
        return ray_make(org, dir);
    }
    case LIGHT_SPOT: {
        if (!aim_direction(l->position, t, n_targets, u, &dir, &inv_pdf))
            return light_emit(l, b, u, weight);
        *weight = light_spot_profile(l, v3_dot(dir, l->direction)) * inv_pdf / spot_solid_angle(l);
        return ray_make(l->position, dir);
    }
    case LIGHT_DIRECTIONAL: {
        /* The spheres' shadows on a plane across the light's direction. */
        vec3 a, c, d = sun_direction(l, u, &a, &c);
        double w[AIM_MAX_TARGETS], total = 0;
        for (size_t i = 0; i < n_targets; i++)
            total += w[i] = M_PI * t[i].radius * t[i].radius;
        if (!(total < M_PI * b->radius * b->radius))
            return light_emit(l, b, u, weight);
        size_t j = pick(w, n_targets, total, u[4]);
        vec3 cj = v3_sub(t[j].centre, b->centre);
        double r = t[j].radius * sqrt(u[0]), phi = 2 * M_PI * u[1];
        double x = v3_dot(cj, a) + r * cos(phi), y = v3_dot(cj, c) + r * sin(phi);
        int holding = 1;
        for (size_t i = 0; i < n_targets; i++) {
            vec3 ci = v3_sub(t[i].centre, b->centre);
            double dx = x - v3_dot(ci, a), dy = y - v3_dot(ci, c);
            holding += i != j && dx * dx + dy * dy <= t[i].radius * t[i].radius;
        }
        *weight = total / holding / (M_PI * b->radius * b->radius);
        vec3 org = v3_madd(b->centre, d, -2 * b->radius);
        return ray_make(v3_add(org, v3_add(v3_scale(a, x), v3_scale(c, y))), d);
    }
    case LIGHT_BEAM: break;
    }
    return light_emit(l, b, u, weight);
}

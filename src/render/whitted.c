/* whitted.c - shading at a hit and the recursion. Local shading follows the
 * course format (FORMAT.md): I = ke + ka Ia + sum over lights of
 * f_dist S I_L (kd max(N.L,0) + ks max(R.V,0)^n), Phong with a raw exponent;
 * a transmissive surface is also lit from behind. Reflection and refraction
 * weights come from whitted_split. One code path serves RGB and single
 * wavelengths: at wavelength lambda every colour becomes its spectral value,
 * carried in all three channels (lambda = 0 means RGB). The course model's
 * side rules (shading-normal sign, unseen back faces) are listed in
 * docs/scene-format.md, "Renderer semantics". */
#include "whitted.h"

#include <math.h>

#include "../math/float_err.h"
#include "../optics/fresnel.h"
#include "../optics/reflect_refract.h"
#include "../optics/spectrum.h"
#include "environment.h"
#include "lights.h"
#include "ray_tree.h"

void whitted_split(const material *m, double cos_i, double eta_i, double eta_t, bool tir, rgb *w_reflect,
                   rgb *w_transmit)
{
    bool transmissive = material_is_transmissive(m);
    rgb kr = m->color[MAT_KR];
    /* Absorption is applied along the path (kt^distance) or here (constant kt). */
    rgb kt_surface = m->transmission == TRANSMIT_SURFACE ? m->color[MAT_KT] : rgb_gray(1);
    if (m->fresnel == FRESNEL_NONE) {
        *w_reflect = kr;
        *w_transmit = transmissive ? kt_surface : rgb_gray(0);
    } else if (!transmissive) {
        /* Opaque: Schlick with R0 = kr per channel (both modes; a conductor's
         * exact Fresnel needs a complex index the format does not have). */
        double f = pow(1 - cos_i, 5);
        *w_reflect = rgb_add(kr, rgb_scale(rgb_sub(rgb_gray(1), kr), f));
        *w_transmit = rgb_gray(0);
    } else {
        double F = m->fresnel == FRESNEL_EXACT ? fresnel_dielectric(cos_i, eta_i, eta_t)
                                               : fresnel_schlick(cos_i, eta_i, eta_t);
        *w_reflect = rgb_gray(F);
        *w_transmit = rgb_mul(rgb_gray(1 - F), kt_surface);
    }
    if (tir) {
        /* Total internal reflection: what would have been transmitted is reflected. */
        if (m->fresnel == FRESNEL_NONE)
            *w_reflect = rgb_add(*w_reflect, *w_transmit);
        else
            *w_reflect = rgb_gray(1);
        *w_transmit = rgb_gray(0);
    }
}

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

/* What made a ray: the course model decides by it which mesh faces the ray
 * can see (course_invisible). */
typedef enum { RAY_CAMERA, RAY_MIRROR, RAY_REFRACTED } ray_kind;

/* *hit (unless NULL) tells whether r met a surface. */
static rgb trace(const whitted *w, const ray *r, int depth, rgb weight, int medium, double lambda, ray_kind kind,
                 bool *hit);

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

static rgb local_shading(const whitted *w, const surface_hit *h, const material *m, vec3 N, vec3 V, bool lit,
                         double lambda)
{
    const scene *s = w->s;
    rgb ambient = rgb_mul(m->color[MAT_KA], at_lambda(s->ambient, lambda, SPECTRUM_ILLUMINANT));
    rgb L = rgb_add(m->color[MAT_KE], ambient);
    RAY_TREE_NOTE(w->tree, local(w->tree, m->color[MAT_KE], ambient));
    bool transmissive = material_is_transmissive(m);
    /* A surface with no diffuse or specular term reflects no light directly:
     * skip its shadow rays (clear glass, water drops). Only for speed. */
    if (!lit || (rgb_is_black(m->color[MAT_KD]) && rgb_is_black(m->color[MAT_KS]) && m->color_map[MAT_KD] < 0 &&
                 m->color_map[MAT_KS] < 0))
        return L;
    for (size_t i = 0; i < s->n_lights; i++) {
        /* An area light is n point lights of colour I_L / n over its disk
         * (render/light_sample.h); any other light is its own one sample. */
        int n_samples = light_sample_count(&s->lights[i], &w->light);
        for (int k = 0; k < n_samples; k++) {
            light sample_light;
            const light *li = light_sample(&s->lights[i], (uint32_t)i, &w->light, k, &sample_light);
            vec3 Ldir;
            double f_dist;
            if (!light_incident(li, h->p, &Ldir, &f_dist))
                continue;
            double ndl = v3_dot(N, Ldir);
            if (transmissive)
                ndl = fabs(ndl);
            else if (ndl <= 0)
                continue;
            /* Shadow ray: leaves from the side of the surface the light is on. */
            vec3 org = offset_ray_origin(h->p, h->p_err, h->ng, Ldir);
            double t_max = light_shadow_distance(li, org, Ldir);
            ray sr = ray_make(org, Ldir);
            bool inside = v3_dot(Ldir, h->ng) < 0 && !h->flat;
            rgb S = w->caustics ? caustic_shadow(s, &sr, t_max, w->stats)
                                : scene_shadow(s, &sr, t_max, (int)h->object, inside, w->stats);
            if (rgb_is_black(S)) {
                RAY_TREE_NOTE(w->tree, shadow(w->tree, (int)i, &sr, t_max, S, S, S, S, ndl, 0, f_dist));
                continue;
            }
            S = at_lambda(S, lambda, SPECTRUM_REFLECTANCE);
            vec3 R = reflect_dir(v3_neg(Ldir), N);
            double rv = v3_dot(R, V);
            double spec = pow(rv > 0 ? rv : 0, m->scalar[MAT_SHININESS]);
            rgb term = rgb_add(rgb_scale(m->color[MAT_KD], ndl), rgb_scale(m->color[MAT_KS], spec));
            rgb Il = at_lambda(li->color, lambda, SPECTRUM_ILLUMINANT);
            L = rgb_add(L, rgb_scale(rgb_mul(rgb_mul(S, Il), term), f_dist));
            RAY_TREE_NOTE(w->tree, shadow(w->tree, (int)i, &sr, t_max, S, Il, rgb_scale(m->color[MAT_KD], ndl),
                                          rgb_scale(m->color[MAT_KS], spec), ndl, rv, f_dist));
        }
    }
    return L;
}

/* The course's shading normal where it differs in sign from surface_hit.ns
 * (which keeps the invariant "same side as ng" for the physically based
 * models), or false where they agree:
 *  - a smooth-shaded mesh: the interpolated vertex normal as it is, not
 *    turned to the side of the triangle's winding;
 *  - the top cap of a capped cone: the course's cone code gives it the
 *    normal that points along the ray, from either side (its bottom cap's
 *    faces the ray). */
static bool course_shading_normal(const scene *s, const surface_hit *h, const ray *r, vec3 *out)
{
    const object *o = &s->objects[h->object];
    if (o->kind == OBJ_CONE && o->capped) {
        /* Object-space normal of the hit, n_obj ~ fwd^T ng (ng ~ inv^T n_obj). */
        const affine *f = &o->xf.fwd;
        vec3 g = h->ng;
        vec3 n = v3(f->m[0][0] * g.x + f->m[1][0] * g.y + f->m[2][0] * g.z,
                    f->m[0][1] * g.x + f->m[1][1] * g.y + f->m[2][1] * g.z,
                    f->m[0][2] * g.x + f->m[1][2] * g.y + f->m[2][2] * g.z);
        bool axial = fabs(n.x) + fabs(n.y) <= 1e-9 * fabs(n.z);
        if (!axial || !(affine_point(&o->xf.inv, h->p).z > 0.5 * o->height))
            return false;
        *out = v3_dot(r->dir, h->ns) > 0 ? h->ns : v3_neg(h->ns);
        return true;
    }
    if (o->kind != OBJ_MESH || !s->meshes[o->mesh]->normals)
        return false;
    const mesh *m = s->meshes[o->mesh];
    const uint32_t *ix = m->indices + 3 * (size_t)h->prim;
    double b1 = h->b1, b2 = h->b2, b0 = 1 - b1 - b2;
    const float *a = m->normals + 3 * (size_t)ix[0], *b = m->normals + 3 * (size_t)ix[1],
                *c = m->normals + 3 * (size_t)ix[2];
    vec3 nv = v3(b0 * a[0] + b1 * b[0] + b2 * c[0], b0 * a[1] + b1 * b[1] + b2 * c[1],
                 b0 * a[2] + b1 * b[2] + b2 * c[2]);
    /* The same vector as h->ns up to sign: only the sign is taken from it. */
    *out = v3_dot(xf_normal(&o->xf, nv), h->ns) < 0 ? v3_neg(h->ns) : h->ns;
    return true;
}

/* Back faces passed before a hit is accepted anyway (a bound for
 * pathological input only: each pass leaves the face it met). */
#define MAX_BACKFACE_SKIPS 4096

/* The course model does not see a mesh from behind (the clockwise side of
 * its triangles) except along refracted rays into a transmissive mesh, which
 * must meet the faces they leave by: eye and mirror rays (total internal
 * reflections too) pass through every mesh's back faces, refracted rays an
 * opaque mesh's. Shadow rays (scene_shadow) are blocked from both sides. */
static bool course_invisible(const scene *s, const surface_hit *h, vec3 dir, ray_kind kind)
{
    const object *o = &s->objects[h->object];
    if (o->kind != OBJ_MESH)
        return false;
    const material *m = &s->materials[o->material];
    return m->fresnel == FRESNEL_NONE && (kind != RAY_REFRACTED || !material_is_transmissive(m)) &&
           v3_dot(dir, h->ng) > 0;
}

static bool worth_tracing(rgb weight, rgb w, double min_weight)
{
    return rgb_max(rgb_mul(weight, w)) >= min_weight && rgb_max(w) > 0;
}

/* Mirror reflection and Snell refraction at a hit, at one wavelength (or RGB).
 * local is the hit's local shading (counted again in one course case below). */
static rgb reflect_refract(const whitted *w, const ray *r, const surface_hit *h, const material *m, vec3 N,
                           vec3 Ng, bool enter, int depth, rgb weight, int medium, double lambda, rgb local)
{
    bool transmissive = material_is_transmissive(m);
    double eta_out = m->index_outside, eta_in = interior_index(m, lambda);
    double eta_i = enter ? eta_out : eta_in, eta_t = enter ? eta_in : eta_out;
    double cos_i = fmin(1, fabs(v3_dot(r->dir, N)));
    vec3 T = v3(0, 0, 0);
    bool tir = transmissive && !refract_dir(r->dir, N, eta_i, eta_t, &T);
    rgb w_r, w_t, L = rgb_gray(0);
    if (m->fresnel == FRESNEL_NONE && !enter) {
        /* The course model reflects only off the outside of a surface: from
         * the inside (or the back of an open surface) there is no kr term,
         * and total internal reflection carries just the transmitted share. */
        material outside_only = *m;
        outside_only.color[MAT_KR] = rgb_gray(0);
        whitted_split(&outside_only, cos_i, eta_i, eta_t, tir, &w_r, &w_t);
    } else {
        whitted_split(m, cos_i, eta_i, eta_t, tir, &w_r, &w_t);
    }
    RAY_TREE_NOTE(w->tree, split(w->tree, eta_i, eta_t, w_r, w_t, tir));
    /* Total internal reflection off a mesh in the course model: the reflected
     * ray stays inside the mesh (also when the ray arrived from outside past
     * the shading terminator, so leaving the scene it gets the course's
     * kt^-1, see trace), and when it meets a surface the point's own local
     * shading is counted a second time (docs/scene-format.md). */
    bool course_mesh_tir = tir && m->fresnel == FRESNEL_NONE && w->s->objects[h->object].kind == OBJ_MESH;
    if (worth_tracing(weight, w_r, w->min_weight)) {
        vec3 Rd = reflect_dir(r->dir, N);
        ray rr = ray_make(offset_ray_origin(h->p, h->p_err, Ng, Rd), Rd);
        bool hit;
        RAY_TREE_NOTE(w->tree, child(w->tree, tir ? PRISM_RAY_TIR : PRISM_RAY_REFLECTED, w_r));
        rgb Lr = trace(w, &rr, depth + 1, rgb_mul(weight, w_r), course_mesh_tir ? (int)h->object : medium, lambda,
                       RAY_MIRROR, &hit);
        L = rgb_madd(L, w_r, Lr);
        if (course_mesh_tir && hit) {
            L = rgb_add(L, local);
            RAY_TREE_NOTE(w->tree, extra(w->tree, local));
        }
    }
    if (transmissive && !tir && worth_tracing(weight, w_t, w->min_weight)) {
        ray tr = ray_make(offset_ray_origin(h->p, h->p_err, Ng, T), T);
        /* Entering puts the ray inside this object; leaving puts it in air
         * (the format has no medium stack). */
        int next_medium = enter ? (int)h->object : -1;
        RAY_TREE_NOTE(w->tree, child(w->tree, PRISM_RAY_REFRACTED, w_t));
        L = rgb_madd(L, w_t, trace(w, &tr, depth + 1, rgb_mul(weight, w_t), next_medium, lambda, RAY_REFRACTED, NULL));
    }
    return L;
}

static int bundle_size(const whitted *w)
{
    int n = w->n_wavelengths > 0 ? w->n_wavelengths : 16;
    return n > PRISM_MAX_WAVELENGTHS ? PRISM_MAX_WAVELENGTHS : n;
}

static rgb trace(const whitted *w, const ray *r, int depth, rgb weight, int medium, double lambda, ray_kind kind,
                 bool *hit)
{
    const scene *s = w->s;
    surface_hit h;
    const material *med = medium >= 0 ? &s->materials[s->objects[medium].material] : NULL;
    rgb kt_medium = med ? at_lambda(med->color[MAT_KT], lambda, SPECTRUM_REFLECTANCE) : rgb_gray(1);
    bool absorbing = med && med->transmission == TRANSMIT_DISTANCE;
    /* t_skip: the part of the ray (units of |dir|) spent passing through
     * back faces that the course model does not see. */
    double t_skip = 0;
    ray q = *r;
    RAY_TREE_NOTE(w->tree, begin(w->tree, r, depth, weight, lambda));
    for (int skips = 0;; skips++) {
        if (!scene_intersect(s, &q, INFINITY, &h, w->stats)) {
            if (hit)
                *hit = false;
            rgb env = at_lambda(environment_radiance(s, r->dir), lambda, SPECTRUM_ILLUMINANT);
            if (absorbing && med->fresnel == FRESNEL_NONE) {
                /* The course renderer weights a ray leaving the scene from
                 * inside a medium by kt^t with its miss distance t = -1. */
                env = rgb_make(kt_medium.r > 0 ? env.r / kt_medium.r : 0, kt_medium.g > 0 ? env.g / kt_medium.g : 0,
                               kt_medium.b > 0 ? env.b / kt_medium.b : 0);
            } else if (absorbing) { /* an infinite path through an absorbing medium: kt^inf */
                env = rgb_mul(env, rgb_make(kt_medium.r >= 1, kt_medium.g >= 1, kt_medium.b >= 1));
            }
            RAY_TREE_NOTE(w->tree, miss(w->tree, env));
            return env;
        }
        if (skips >= MAX_BACKFACE_SKIPS || !course_invisible(s, &h, r->dir, kind))
            break;
        vec3 org = offset_ray_origin(h.p, h.p_err, h.ng, r->dir);
        t_skip += v3_length(v3_sub(org, q.org)) / v3_length(r->dir);
        q = ray_make(org, r->dir);
    }
    if (hit)
        *hit = true;
    h.t += t_skip;
    material m;
    surface_material(s, &h, &m);
    material_at_lambda(&m, lambda);
    vec3 V = v3_neg(r->dir);
    /* Which side the ray arrives from: by the geometric normal, except in
     * the course model (Fresnel none), which decides by the shading normal,
     * so that a smooth-shaded mesh seen past its shading terminator counts
     * as seen from inside, and where an open surface (square, plane, a
     * cylinder or cone without caps) has no inside: its normal faces the
     * ray, so a ray always arrives from outside. */
    const object *ob = &s->objects[h.object];
    bool open_surface = h.flat || ((ob->kind == OBJ_CYLINDER || ob->kind == OBJ_CONE) && !ob->capped);
    vec3 ns_course;
    bool course_ns = m.fresnel == FRESNEL_NONE && course_shading_normal(s, &h, r, &ns_course);
    if (course_ns)
        h.ns = ns_course;
    bool front = v3_dot(r->dir, m.fresnel == FRESNEL_NONE ? h.ns : h.ng) < 0;
    bool enter = front || (m.fresnel == FRESNEL_NONE && open_surface);
    /* Shade with the normal on the viewer's side. */
    vec3 N = front ? h.ns : v3_neg(h.ns);
    vec3 Ng = front ? h.ng : v3_neg(h.ng);
    RAY_TREE_NOTE(w->tree, hit(w->tree, &h, N, Ng, enter));
    /* A flat-shaded triangle keeps its own normal (front = counter-clockwise)
     * for lighting whichever side it is seen from, as in the course: its back
     * is lit by the lights in front of it. Every other surface is lit on the
     * side it is seen from. */
    bool one_sided = ob->kind == OBJ_MESH && !s->meshes[ob->mesh]->normals;
    /* An opaque smooth-shaded mesh or cone top cap seen from behind its
     * course shading normal gets no direct light (shell 30.8 -> 96 dB). */
    bool lit = !(course_ns && !front && !material_is_transmissive(&m));
    rgb L = local_shading(w, &h, &m, one_sided ? h.ns : N, V, lit, lambda);

    if (depth < w->max_depth) {
        if (lambda <= 0 && m.disp.kind != DISPERSION_NONE && material_is_transmissive(&m)) {
            /* A dispersive interface: from here on the path is a bundle of
             * stratified wavelengths, each refracted by its own index. */
            int n = bundle_size(w);
            double lambdas[PRISM_MAX_WAVELENGTHS], values[PRISM_MAX_WAVELENGTHS];
            spectrum_sample_wavelengths(n, w->lambda_jitter, lambdas);
            RAY_TREE_NOTE(w->tree, bundle(w->tree, lambdas, n));
            material base;
            surface_material(s, &h, &base);
            rgb wgt = rgb_gray(rgb_max(weight));
            for (int k = 0; k < n; k++) {
                material mk = base;
                material_at_lambda(&mk, lambdas[k]);
                values[k] = reflect_refract(w, r, &h, &mk, N, Ng, enter, depth, wgt, medium, lambdas[k],
                                            rgb_gray(at_lambda(L, lambdas[k], SPECTRUM_ILLUMINANT).r)).r;
            }
            L = rgb_add(L, spectrum_bundle_to_rgb(lambdas, values, n));
        } else {
            L = rgb_add(L, reflect_refract(w, r, &h, &m, N, Ng, enter, depth, weight, medium, lambda, L));
        }
    }
    rgb absorption = rgb_gray(1);
    if (absorbing) {
        double d = h.t * v3_length(r->dir);
        absorption = rgb_make(pow(kt_medium.r, d), pow(kt_medium.g, d), pow(kt_medium.b, d));
        L = rgb_mul(L, absorption);
    }
    RAY_TREE_NOTE(w->tree, end(w->tree, L, absorption));
    return L;
}

rgb whitted_radiance(const whitted *w, const ray *r, int depth, rgb weight, int medium)
{
    return trace(w, r, depth, weight, medium, 0, RAY_CAMERA, NULL);
}

rgb whitted_radiance_spectral(const whitted *w, const ray *r)
{
    int n = bundle_size(w);
    double lambdas[PRISM_MAX_WAVELENGTHS], values[PRISM_MAX_WAVELENGTHS];
    spectrum_sample_wavelengths(n, w->lambda_jitter, lambdas);
    RAY_TREE_NOTE(w->tree, bundle(w->tree, lambdas, n));
    for (int k = 0; k < n; k++)
        values[k] = trace(w, r, 0, rgb_gray(1), -1, lambdas[k], RAY_CAMERA, NULL).r;
    return spectrum_bundle_to_rgb(lambdas, values, n);
}

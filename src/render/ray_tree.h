/* ray_tree.h - the inspector's recorder: an optional observer of the
 * integrator that writes down every ray of one pixel sample (prism.h,
 * prism_trace_pixel). The integrator holds a NULL pointer in normal renders
 * and calls the hooks below only when it is set (RAY_TREE_NOTE). The hooks
 * record raw numbers; ray_tree_finish turns them into each ray's throughput
 * and contribution, so the contributions sum to the sample's colour. */
#ifndef PRISM_RAY_TREE_H
#define PRISM_RAY_TREE_H

#include <stdbool.h>

#include "../math/color.h"
#include "../math/ray.h"
#include "../scene/scene.h"
#include "scene_trace.h"

typedef struct prism_ray_tree ray_tree;

/* One hook call when the integrator has a recorder, nothing otherwise. */
#define RAY_TREE_NOTE(tree, call)                                                                                      \
    do {                                                                                                               \
        if (__builtin_expect((tree) != NULL, 0))                                                                       \
            ray_tree_##call;                                                                                           \
    } while (0)

ray_tree *ray_tree_create(const scene *s);

/* The next ray begun is a child of the current one, of this kind, and its
 * radiance enters the current ray's sum with this factor (R, T, kr, kt). */
void ray_tree_child(ray_tree *t, prism_ray_kind kind, rgb factor);
/* A ray starts (eye ray when no child is pending). */
void ray_tree_begin(ray_tree *t, const ray *r, int depth, rgb weight, double lambda);
/* The current ray met a surface; N and Ng face the ray's side. */
void ray_tree_hit(ray_tree *t, const surface_hit *h, vec3 N, vec3 Ng, bool enter);
/* Its local terms without lights: emission ke and ka times the ambient light. */
void ray_tree_local(ray_tree *t, rgb emission, rgb ambient);
/* A shadow ray from the current hit towards light i (t_max: the light's
 * distance, or infinity), its transmittance S, the light's colour I and the
 * material's kd (N.L) and ks (R.V)^n: the light adds S I f_dist (kd_term + ks_term). */
void ray_tree_shadow(ray_tree *t, int light, const ray *sr, double t_max, rgb S, rgb I, rgb kd_term, rgb ks_term,
                     double n_dot_l, double r_dot_v, double f_dist);
/* The reflect/refract split at the current hit. */
void ray_tree_split(ray_tree *t, double n1, double n2, rgb w_reflect, rgb w_transmit, bool tir);
/* A term the current ray adds besides its children's and its own local
 * terms (the course model's second count of a point's local shading after a
 * total internal reflection off a mesh); it belongs with the last child. */
void ray_tree_extra(ray_tree *t, rgb extra);
/* The current ray (or, with none, the eye) continues as a bundle of
 * wavelengths; their values become RGB by spectrum_bundle_to_rgb. */
void ray_tree_bundle(ray_tree *t, const double *lambdas, int n);
/* Rain along the current ray up to t_end: radiance `behind` from its end
 * arrives as `seen` (dimmed, plus the light the drops scatter in), at
 * wavelength lambda (0: RGB) with the sample's jitter (medium.h). Each rain
 * box it crosses becomes a child of kind PRISM_RAY_MEDIUM. */
void ray_tree_medium(ray_tree *t, const ray *r, double t_end, rgb behind, rgb seen, double lambda, double jitter);
/* The current ray escaped with radiance env, and ends. */
void ray_tree_miss(ray_tree *t, rgb env);
/* The current ray ends returning L, which includes absorption A along it. */
void ray_tree_end(ray_tree *t, rgb L, rgb absorption);

/* After the eye ray, with caustics (ray_tree_caustics.c): the pixel's
 * photon gather and the photon paths that reached it, as PRISM_RAY_PHOTON
 * nodes. A node of the given kind under parent (-1 when the tree is full);
 * own is what it adds to the sample, as is (a gather's value). */
int ray_tree_add(ray_tree *t, int parent, prism_ray_kind kind, rgb own);
prism_ray_node *ray_tree_at(ray_tree *t, int i);
/* Fills a node's hit fields from a surface hit. */
void ray_tree_set_hit(ray_tree *t, int i, const surface_hit *h, double t_distance);

/* The pixel's caustics (opt->caustics): its SPPM estimate made again for
 * this pixel, added as a gather node (*value: what it adds to each sample)
 * with the paths of the last pass's photons it gathered below it. */
prism_status ray_tree_add_caustics(ray_tree *t, const scene *s, const prism_render_options *opt, int x, int y,
                                   rgb *value, prism_error *err);

/* After the eye ray: computes throughputs and contributions; radiance is
 * the sample's colour as the integrator returned it (with caustics, plus
 * the gather's value). */
void ray_tree_finish(ray_tree *t, rgb radiance);

#endif

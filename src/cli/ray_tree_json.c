/* ray_tree_json.c - ray trees and scenes as JSON (ray_tree_json.h). The
 * field names are the schema of docs/inspector.md; infinite distances are
 * written as null. */
#include "ray_tree_json.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Adders that remember a failed allocation in *ok instead of checking each. */
static cJSON *add_vec(cJSON *obj, const char *name, const double *v, int n, int *ok)
{
    cJSON *a = cJSON_AddArrayToObject(obj, name);
    for (int i = 0; a && i < n; i++) {
        cJSON *x = isfinite(v[i]) ? cJSON_CreateNumber(v[i]) : cJSON_CreateNull();
        if (!x || !cJSON_AddItemToArray(a, x)) {
            cJSON_Delete(x);
            *ok = 0;
            return a;
        }
    }
    if (!a)
        *ok = 0;
    return a;
}

static void add_num(cJSON *obj, const char *name, double v, int *ok)
{
    if (!(isfinite(v) ? cJSON_AddNumberToObject(obj, name, v) : cJSON_AddNullToObject(obj, name)))
        *ok = 0;
}

static void add_bool(cJSON *obj, const char *name, int v, int *ok)
{
    if (!cJSON_AddBoolToObject(obj, name, v != 0))
        *ok = 0;
}

static void add_str(cJSON *obj, const char *name, const char *v, int *ok)
{
    if (!cJSON_AddStringToObject(obj, name, v))
        *ok = 0;
}

static cJSON *add_obj(cJSON *obj, const char *name, int *ok)
{
    cJSON *o = cJSON_AddObjectToObject(obj, name);
    if (!o)
        *ok = 0;
    return o;
}

static cJSON *ray_json(const prism_ray_tree *tree, size_t i, int *ok)
{
    const prism_ray_node *n = prism_ray_tree_node(tree, i);
    cJSON *r = cJSON_CreateObject();
    if (!r) {
        *ok = 0;
        return NULL;
    }
    add_num(r, "id", (double)i, ok);
    add_num(r, "parent", n->parent, ok);
    add_str(r, "kind", prism_ray_kind_name(n->kind), ok);
    add_num(r, "depth", n->depth, ok);
    if (n->wavelength > 0)
        add_num(r, "wavelength", n->wavelength, ok);
    else if (!cJSON_AddNullToObject(r, "wavelength"))
        *ok = 0;
    add_vec(r, "origin", n->origin, 3, ok);
    add_vec(r, "direction", n->direction, 3, ok);
    add_vec(r, "weight", n->weight, 3, ok);
    add_vec(r, "factor", n->factor, 3, ok);
    add_num(r, "t", n->t, ok);
    if (n->hit) {
        cJSON *h = add_obj(r, "hit", ok);
        if (h) {
            add_num(h, "object", n->object, ok);
            add_str(h, "object_kind", n->object_kind, ok);
            add_num(h, "object_line", n->object_line, ok);
            add_num(h, "material", n->material, ok);
            add_num(h, "material_line", n->material_line, ok);
            add_vec(h, "point", n->point, 3, ok);
            add_vec(h, "geometric_normal", n->geometric_normal, 3, ok);
            add_vec(h, "shading_normal", n->shading_normal, 3, ok);
            add_bool(h, "entering", n->entering, ok);
        }
    } else if (!cJSON_AddNullToObject(r, "hit")) {
        *ok = 0;
    }
    if (n->kind != PRISM_RAY_SHADOW && n->hit) {
        add_vec(r, "emission", n->emission, 3, ok);
        add_vec(r, "ambient", n->ambient, 3, ok);
    }
    int split = n->n1 > 0 && (n->fresnel_r[0] > 0 || n->fresnel_r[1] > 0 || n->fresnel_r[2] > 0 ||
                              n->fresnel_t[0] > 0 || n->fresnel_t[1] > 0 || n->fresnel_t[2] > 0);
    if (split) { /* the hit reflects or refracts */
        cJSON *f = add_obj(r, "interface", ok);
        if (f) {
            add_num(f, "n1", n->n1, ok);
            add_num(f, "n2", n->n2, ok);
            add_vec(f, "fresnel_r", n->fresnel_r, 3, ok);
            add_vec(f, "fresnel_t", n->fresnel_t, 3, ok);
            add_bool(f, "tir", n->tir, ok);
        }
    }
    if (n->kind == PRISM_RAY_SHADOW) {
        cJSON *l = add_obj(r, "light", ok);
        if (l) {
            add_num(l, "index", n->light, ok);
            add_vec(l, "transmittance", n->transmittance, 3, ok);
            add_vec(l, "diffuse", n->diffuse, 3, ok);
            add_vec(l, "specular", n->specular, 3, ok);
            add_num(l, "n_dot_l", n->n_dot_l, ok);
            add_num(l, "r_dot_v", n->r_dot_v, ok);
            add_num(l, "attenuation", n->attenuation, ok);
        }
    }
    if (n->kind == PRISM_RAY_MEDIUM || n->medium_transmittance < 1 || n->inscatter[0] != 0 ||
        n->inscatter[1] != 0 || n->inscatter[2] != 0) {
        cJSON *m = add_obj(r, "medium", ok);
        if (m) {
            add_num(m, "transmittance", n->medium_transmittance, ok);
            add_vec(m, "inscatter", n->inscatter, 3, ok);
            if (n->kind == PRISM_RAY_MEDIUM) {
                add_num(m, "index", n->medium_index, ok);
                add_num(m, "optical_depth", n->optical_depth, ok);
                add_num(m, "samples", n->medium_samples, ok);
            }
        }
    }
    if (n->kind == PRISM_RAY_PHOTON) {
        cJSON *p = add_obj(r, "photon", ok);
        if (p && n->photon_role == PRISM_PHOTON_GATHER) {
            add_str(p, "role", "gather", ok);
            add_num(p, "passes", n->gather_passes, ok);
            add_num(p, "photons_per_pass", (double)n->photons_per_pass, ok);
            add_num(p, "radius", n->gather_radius, ok);
            add_num(p, "photons", n->gather_photons, ok);
            add_vec(p, "flux", n->gather_flux, 3, ok);
            add_vec(p, "value", n->gather_value, 3, ok);
            add_num(p, "last_radius", n->last_radius, ok);
            add_num(p, "last_found", (double)n->last_found, ok);
            add_vec(p, "last_flux", n->last_flux, 3, ok);
            add_num(p, "paths", n->paths_shown, ok);
            add_num(p, "paths_found", (double)n->paths_found, ok);
        } else if (p) {
            add_str(p, "role", "segment", ok);
            add_num(p, "index", (double)n->photon_index, ok);
            add_num(p, "pass", n->photon_pass, ok);
            add_num(p, "bounce", n->photon_bounce, ok);
            add_vec(p, "power", n->photon_power, 3, ok);
        }
    }
    add_vec(r, "radiance", n->radiance, 3, ok);
    add_vec(r, "throughput", n->throughput, 3, ok);
    add_vec(r, "contribution", n->contribution, 3, ok);
    return r;
}

cJSON *ray_tree_json(const prism_ray_tree *tree, const prism_render_options *opt, int x, int y, int k)
{
    int ok = 1;
    cJSON *root = cJSON_CreateObject();
    if (!root)
        return NULL;
    add_str(root, "schema", PRISM_RAY_TREE_SCHEMA, &ok);
    cJSON *px = add_obj(root, "pixel", &ok);
    if (px) {
        add_num(px, "x", x, &ok);
        add_num(px, "y", y, &ok);
        add_num(px, "sample", k, &ok);
        add_num(px, "samples", prism_pixel_sample_count(opt), &ok);
    }
    cJSON *o = add_obj(root, "options", &ok);
    if (o) {
        add_num(o, "width", opt->width, &ok);
        add_num(o, "height", opt->height, &ok);
        add_num(o, "spp", opt->spp, &ok);
        add_num(o, "depth", opt->max_depth, &ok);
        add_num(o, "min_weight", opt->min_weight, &ok);
        add_bool(o, "compat", opt->compat, &ok);
        add_bool(o, "spectral", opt->spectral, &ok);
        add_num(o, "wavelengths", opt->n_wavelengths, &ok);
        add_bool(o, "caustics", opt->caustics, &ok);
        if (opt->caustics) {
            add_num(o, "photons", (double)opt->photons, &ok);
            add_num(o, "passes", opt->passes, &ok);
            add_num(o, "radius", opt->radius, &ok);
        }
    }
    double c[3];
    prism_ray_tree_radiance(tree, c);
    add_vec(root, "radiance", c, 3, &ok);
    add_bool(root, "truncated", prism_ray_tree_truncated(tree), &ok);
    cJSON *rays = cJSON_AddArrayToObject(root, "rays");
    if (!rays)
        ok = 0;
    for (size_t i = 0; ok && i < prism_ray_tree_count(tree); i++) {
        cJSON *r = ray_json(tree, i, &ok);
        if (r && !cJSON_AddItemToArray(rays, r)) {
            cJSON_Delete(r);
            ok = 0;
        }
    }
    if (!ok) {
        cJSON_Delete(root);
        return NULL;
    }
    return root;
}

cJSON *scene_json(const prism_scene *scene, size_t max_triangles)
{
    int ok = 1;
    cJSON *root = cJSON_CreateObject();
    if (!root)
        return NULL;
    add_str(root, "schema", PRISM_SCENE_SCHEMA, &ok);
    prism_camera_info cam;
    prism_scene_camera(scene, &cam);
    cJSON *c = add_obj(root, "camera", &ok);
    if (c) {
        add_vec(c, "position", cam.position, 3, &ok);
        add_vec(c, "look", cam.look, 3, &ok);
        add_vec(c, "up", cam.up, 3, &ok);
        add_num(c, "fov", cam.fov_deg, &ok);
        add_num(c, "aspect", cam.aspect, &ok);
    }
    cJSON *lights = cJSON_AddArrayToObject(root, "lights");
    if (!lights)
        ok = 0;
    for (size_t i = 0; ok && i < prism_scene_light_count(scene); i++) {
        prism_light_info li;
        prism_scene_light(scene, i, &li);
        cJSON *l = cJSON_CreateObject();
        if (!l || !cJSON_AddItemToArray(lights, l)) {
            cJSON_Delete(l);
            ok = 0;
            break;
        }
        add_str(l, "kind", li.directional ? "directional" : "point", &ok);
        add_vec(l, li.directional ? "direction" : "position", li.directional ? li.direction : li.position, 3, &ok);
        add_vec(l, "color", li.color, 3, &ok);
    }
    cJSON *objects = cJSON_AddArrayToObject(root, "objects");
    if (!objects)
        ok = 0;
    size_t budget = max_triangles;
    for (size_t i = 0; ok && i < prism_scene_object_count(scene); i++) {
        prism_object_info oi;
        prism_scene_object(scene, i, &oi);
        cJSON *o = cJSON_CreateObject();
        if (!o || !cJSON_AddItemToArray(objects, o)) {
            cJSON_Delete(o);
            ok = 0;
            break;
        }
        add_num(o, "id", (double)i, &ok);
        add_str(o, "kind", oi.kind, &ok);
        add_num(o, "line", oi.line, &ok);
        add_num(o, "material", oi.material, &ok);
        add_num(o, "material_line", oi.material_line, &ok);
        add_vec(o, "to_world", oi.to_world, 12, &ok);
        add_bool(o, "capped", oi.capped, &ok);
        if (!strcmp(oi.kind, "cone")) {
            add_num(o, "r_bottom", oi.r_bottom, &ok);
            add_num(o, "r_top", oi.r_top, &ok);
            add_num(o, "height", oi.height, &ok);
        }
        add_vec(o, "diffuse", oi.diffuse, 3, &ok);
        add_vec(o, "specular", oi.specular, 3, &ok);
        add_vec(o, "reflective", oi.reflective, 3, &ok);
        add_vec(o, "transmissive", oi.transmissive, 3, &ok);
        add_num(o, "index", oi.index, &ok);
        if (oi.n_triangles) {
            add_num(o, "n_triangles", (double)oi.n_triangles, &ok);
            size_t n = oi.n_triangles < budget ? oi.n_triangles : budget;
            float *xyz = n ? malloc(n * 9 * sizeof *xyz) : NULL;
            if (n && !xyz) {
                ok = 0;
                break;
            }
            n = prism_scene_mesh_triangles(scene, i, 0, n, xyz);
            budget -= n;
            cJSON *tri = cJSON_AddArrayToObject(o, "triangles");
            for (size_t k = 0; tri && ok && k < 9 * n; k++) {
                cJSON *x = cJSON_CreateNumber(xyz[k]);
                if (!x || !cJSON_AddItemToArray(tri, x)) {
                    cJSON_Delete(x);
                    ok = 0;
                }
            }
            if (!tri)
                ok = 0;
            free(xyz);
        }
    }
    if (!ok) {
        cJSON_Delete(root);
        return NULL;
    }
    return root;
}

/* ray_tree_caustics.c - the caustic part of a pixel's ray tree (ray_tree.h).
 * The pixel's SPPM estimate (sppm.h) is made again for this one pixel, with
 * a probe that reports its gather: that value is what the render adds to the
 * pixel, so it joins the tree as a PRISM_RAY_PHOTON node and the sum rule
 * still holds. Then the photons of the last pass are traced again with an
 * observer (photon_trace.h): a photon's random numbers are hashed from its
 * pass and index, so the same photons come out, and those stored within the
 * last gather's radius (on the side the eye sees, as the gather counts
 * them) become chains of segment nodes from their light to the point. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../base/error.h"
#include "photon_trace.h"
#include "ray_tree.h"
#include "sppm.h"

#define CAUSTIC_MAX_PATHS 24
#define CAUSTIC_MAX_SEGMENTS 66 /* bounces 0..max_depth (64) and one more */

typedef struct {
    ray r;
    bool hit;
    surface_hit h;
    rgb power;
    double lambda;
} path_segment;

typedef struct {
    photon_observer base; /* first: the observer's callbacks get this */
    const sppm_probe *probe;
    uint64_t index;       /* the photon in flight */
    int n;
    path_segment seg[CAUSTIC_MAX_SEGMENTS];
    uint64_t found;       /* photons stored within the radius */
    int n_paths;
    uint64_t path_index[CAUSTIC_MAX_PATHS];
    int path_len[CAUSTIC_MAX_PATHS];
    path_segment (*paths)[CAUSTIC_MAX_SEGMENTS];
} path_recorder;

static void on_segment(photon_observer *o, uint64_t index, int bounce, const ray *r, const surface_hit *h,
                       rgb power, double lambda)
{
    path_recorder *pr = (path_recorder *)o;
    if (bounce == 0 || index != pr->index)
        pr->index = index, pr->n = 0;
    if (pr->n >= CAUSTIC_MAX_SEGMENTS)
        return;
    path_segment *s = &pr->seg[pr->n++];
    s->r = *r;
    s->hit = h != NULL;
    if (h)
        s->h = *h;
    s->power = power;
    s->lambda = lambda;
}

/* The gather's test (sppm.c, photon_kdtree.c): within the radius of the
 * visible point, arriving on the side the eye sees. */
static void on_stored(photon_observer *o, uint64_t index, const photon *p)
{
    path_recorder *pr = (path_recorder *)o;
    const sppm_probe *q = pr->probe;
    double dx = p->p[0] - q->point.x, dy = p->p[1] - q->point.y, dz = p->p[2] - q->point.z;
    if (dx * dx + dy * dy + dz * dz > q->last_radius * q->last_radius)
        return;
    if (p->wi[0] * q->normal.x + p->wi[1] * q->normal.y + p->wi[2] * q->normal.z >= 0)
        return;
    pr->found++;
    if (pr->n_paths < CAUSTIC_MAX_PATHS && index == pr->index) {
        memcpy(pr->paths[pr->n_paths], pr->seg, (size_t)pr->n * sizeof *pr->seg);
        pr->path_len[pr->n_paths] = pr->n;
        pr->path_index[pr->n_paths++] = index;
    }
}

static bool has_diffuse(const material *m)
{
    return !rgb_is_black(m->color[MAT_KD]) || m->color_map[MAT_KD] >= 0;
}

/* The tree's ray whose diffuse hit is nearest the visible point (the eye
 * ray when none has one). */
static int gather_parent(ray_tree *t, const scene *s, vec3 p)
{
    int best = 0;
    double best_d = INFINITY;
    for (int i = 0; ray_tree_at(t, i); i++) {
        const prism_ray_node *n = ray_tree_at(t, i);
        if (!n->hit || n->kind == PRISM_RAY_SHADOW || n->kind == PRISM_RAY_MEDIUM || n->kind == PRISM_RAY_PHOTON ||
            !has_diffuse(&s->materials[n->material]))
            continue;
        double d = v3_length(v3_sub(v3(n->point[0], n->point[1], n->point[2]), p));
        if (d < best_d)
            best_d = d, best = i;
    }
    return best;
}

static void put3(double out[3], vec3 v) { out[0] = v.x, out[1] = v.y, out[2] = v.z; }
static void put_rgb(double out[3], rgb c) { out[0] = c.r, out[1] = c.g, out[2] = c.b; }

/* One photon's path as a chain of segment nodes under the gather. */
static void add_path(ray_tree *t, int gather, const path_recorder *pr, int k)
{
    int parent = gather;
    for (int j = 0; j < pr->path_len[k]; j++) {
        const path_segment *sg = &pr->paths[k][j];
        int c = ray_tree_add(t, parent, PRISM_RAY_PHOTON, rgb_gray(0));
        if (c < 0)
            return;
        prism_ray_node *n = ray_tree_at(t, c);
        double len = v3_length(sg->r.dir);
        n->photon_role = PRISM_PHOTON_SEGMENT;
        n->photon_index = (long)pr->path_index[k];
        n->photon_pass = (int)pr->probe->last_pass;
        n->photon_bounce = j;
        n->depth = j;
        n->wavelength = sg->lambda;
        put_rgb(n->photon_power, sg->power);
        put_rgb(n->weight, rgb_gray(1));
        put3(n->origin, sg->r.org);
        put3(n->direction, v3_scale(sg->r.dir, 1 / len));
        if (sg->hit) {
            ray_tree_set_hit(t, c, &sg->h, sg->h.t * len);
            vec3 ng = v3_dot(sg->h.ng, sg->r.dir) > 0 ? v3_neg(sg->h.ng) : sg->h.ng;
            vec3 ns = v3_dot(sg->h.ns, sg->r.dir) > 0 ? v3_neg(sg->h.ns) : sg->h.ns;
            put3(n->geometric_normal, ng);
            put3(n->shading_normal, ns);
            n->entering = v3_dot(sg->r.dir, sg->h.ng) < 0;
        }
        parent = c;
    }
}

prism_status ray_tree_add_caustics(ray_tree *t, const scene *s, const prism_render_options *opt, int x, int y,
                                   rgb *value, prism_error *err)
{
    *value = rgb_gray(0);
    sppm_probe probe;
    memset(&probe, 0, sizeof probe);
    probe.x = x, probe.y = y;
    sppm_stats stats;
    memset(&stats, 0, sizeof stats);
    stats.probe = &probe;
    prism_image *img = prism_image_create(1, 1);
    if (!img)
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for a pixel");
    prism_status st = sppm_render(s, opt, x, y, x + 1, y + 1, 0, img, &stats, err);
    prism_image_free(img);
    if (st != PRISM_OK)
        return st;
    *value = probe.value;
    long per_pass = opt->photons > 0 ? opt->photons : SPPM_DEFAULT_PHOTONS;

    int g = ray_tree_add(t, gather_parent(t, s, probe.point), PRISM_RAY_PHOTON, probe.value);
    if (g < 0)
        return PRISM_OK; /* the tree is full: marked truncated */
    prism_ray_node *n = ray_tree_at(t, g);
    n->photon_role = PRISM_PHOTON_GATHER;
    n->depth = ray_tree_at(t, n->parent) ? ray_tree_at(t, n->parent)->depth : 0;
    put3(n->origin, probe.point);
    put3(n->direction, probe.normal);
    n->t = probe.last_radius; /* drawn as a line as long as the radius, along the normal */
    put_rgb(n->weight, rgb_gray(1));
    put_rgb(n->radiance, probe.value);
    n->gather_passes = stats.passes;
    n->photons_per_pass = per_pass;
    n->gather_radius = probe.radius;
    n->gather_photons = probe.photons;
    put_rgb(n->gather_flux, probe.flux);
    put_rgb(n->gather_value, probe.value);
    n->last_radius = probe.last_radius;
    n->last_found = (long)probe.last_found;
    put_rgb(n->last_flux, probe.last_flux);
    if (!probe.visible || !probe.last_found || !stats.passes)
        return PRISM_OK;

    /* The last pass's photons again, recording the paths of those it gathered. */
    path_recorder *pr = calloc(1, sizeof *pr);
    if (pr)
        pr->paths = malloc(CAUSTIC_MAX_PATHS * sizeof *pr->paths);
    photon_source src;
    if (!pr || !pr->paths || !photon_source_init(&src, s, opt->max_depth)) {
        if (pr)
            free(pr->paths);
        free(pr);
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for the photon paths");
    }
    pr->base.segment = on_segment;
    pr->base.stored = on_stored;
    pr->probe = &probe;
    pr->index = UINT64_MAX;
    src.observer = &pr->base;
    photon_list list = {0};
    bool ok = photon_trace_range(&src, probe.last_pass, 0, (uint64_t)per_pass, (uint64_t)per_pass, &list, NULL);
    photon_list_free(&list);
    photon_source_free(&src);
    if (ok) {
        n = ray_tree_at(t, g);
        n->paths_shown = pr->n_paths;
        n->paths_found = (long)pr->found;
        for (int k = 0; k < pr->n_paths; k++)
            add_path(t, g, pr, k);
    }
    free(pr->paths);
    free(pr);
    return ok ? PRISM_OK : prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for the photon paths");
}

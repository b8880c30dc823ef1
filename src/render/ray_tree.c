/* ray_tree.c - the inspector's recorder (ray_tree.h). Rays are stored in the
 * order they start, so a parent always comes before its children, and
 * ray_tree_finish can carry throughputs down in one pass:
 *   result(ray) = A (own + sum over children f_c result_c + extras)
 * with A the absorption along the ray and f_c a child's factor (Fresnel R or
 * T, kr, kt). A child entering a wavelength bundle is also weighted by its
 * wavelength's share of spectrum_bundle_to_rgb, which is linear in the
 * values. */
#include "ray_tree.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../optics/spectrum.h"
#include "medium.h"

/* Enough for any tree the weight cut-off leaves at the default settings;
 * bounds the memory of a pathological one (about 60 MB). */
#define RAY_TREE_MAX_NODES 150000
#define RAY_TREE_MAX_STACK 256

typedef struct {
    rgb own;        /* local terms: ke + ka Ia (hits), environment (misses), light terms (shadow rays) */
    rgb extra;      /* added in the parent's sum besides factor * radiance */
    rgb absorption; /* along the ray */
    double medium_T; /* the rain's transmittance along the ray */
    rgb behind;     /* with rain: the radiance at the ray's far end, before it */
    rgb inscatter;  /* the light the rain scatters into the ray */
    rgb segments_inscatter; /* the part of inscatter its PRISM_RAY_MEDIUM children carry */
    bool in_medium;
    bool as_is;     /* own is added to the sample as is (a photon gather) */
    int bundle, k;  /* wavelength bundle this ray enters the spectrum by, its index there; -1 */
    rgb M;          /* the weight of its radiance in the sample (set by ray_tree_finish) */
} node_terms;

typedef struct {
    int n;
    double lambdas[PRISM_MAX_WAVELENGTHS];
} bundle;

typedef struct {
    int node;   /* -1: the ray was not recorded (tree full) */
    int bundle; /* wavelength bundle begun at this ray, -1 */
} frame;

struct prism_ray_tree {
    const scene *s;
    prism_ray_node *nodes;
    node_terms *terms;
    size_t n, cap;
    bundle *bundles;
    int n_bundles, cap_bundles;
    int root_bundle;
    frame stack[RAY_TREE_MAX_STACK];
    int depth;
    bool pending;
    prism_ray_kind pending_kind;
    rgb pending_factor;
    int last_finished;
    bool truncated, failed;
    rgb radiance;
};

static void put3(double out[3], vec3 v) { out[0] = v.x, out[1] = v.y, out[2] = v.z; }
static void put_rgb(double out[3], rgb c) { out[0] = c.r, out[1] = c.g, out[2] = c.b; }
static rgb get_rgb(const double c[3]) { return rgb_make(c[0], c[1], c[2]); }

ray_tree *ray_tree_create(const scene *s)
{
    ray_tree *t = calloc(1, sizeof *t);
    if (!t)
        return NULL;
    t->s = s;
    t->root_bundle = -1;
    t->last_finished = -1;
    return t;
}

void prism_ray_tree_free(prism_ray_tree *t)
{
    if (!t)
        return;
    free(t->nodes);
    free(t->terms);
    free(t->bundles);
    free(t);
}

const char *prism_ray_kind_name(prism_ray_kind kind)
{
    static const char *const names[] = {"eye", "shadow", "reflected", "refracted", "tir", "medium", "photon"};
    return (unsigned)kind < sizeof names / sizeof names[0] ? names[kind] : "unknown";
}

/* A fresh node with parent, or -1 when the tree is full. */
static int new_node(ray_tree *t, int parent)
{
    if (t->n >= RAY_TREE_MAX_NODES) {
        t->truncated = true;
        return -1;
    }
    if (t->n == t->cap) {
        size_t cap = t->cap ? 2 * t->cap : 64;
        prism_ray_node *nn = realloc(t->nodes, cap * sizeof *nn);
        if (nn)
            t->nodes = nn;
        node_terms *nt = realloc(t->terms, cap * sizeof *nt);
        if (nt)
            t->terms = nt;
        if (!nn || !nt) {
            t->failed = t->truncated = true;
            return -1;
        }
        t->cap = cap;
    }
    int i = (int)t->n++;
    prism_ray_node *n = &t->nodes[i];
    memset(n, 0, sizeof *n);
    n->parent = parent;
    n->object = n->material = n->light = -1;
    n->object_kind = "";
    n->t = INFINITY;
    put_rgb(n->factor, rgb_gray(1));
    t->terms[i] = (node_terms){rgb_gray(0), rgb_gray(0), rgb_gray(1), 1, rgb_gray(0), rgb_gray(0), rgb_gray(0),
                               false, false, -1, -1, rgb_gray(0)};
    n->medium_transmittance = 1;
    n->medium_index = -1;
    n->photon_index = -1;
    return i;
}

static int current(const ray_tree *t) { return t->depth > 0 ? t->stack[t->depth - 1].node : -1; }

void ray_tree_child(ray_tree *t, prism_ray_kind kind, rgb factor)
{
    t->pending = true;
    t->pending_kind = kind;
    t->pending_factor = factor;
}

void ray_tree_begin(ray_tree *t, const ray *r, int depth, rgb weight, double lambda)
{
    prism_ray_kind kind = t->pending ? t->pending_kind : PRISM_RAY_EYE;
    rgb factor = t->pending ? t->pending_factor : rgb_gray(1);
    t->pending = false;
    if (t->depth >= RAY_TREE_MAX_STACK) { /* deeper than any allowed depth: cannot happen */
        t->truncated = true;
        return;
    }
    int parent = current(t);
    int i = t->depth > 0 && parent < 0 ? -1 : new_node(t, parent);
    t->stack[t->depth++] = (frame){i, -1};
    if (i < 0)
        return;
    prism_ray_node *n = &t->nodes[i];
    n->kind = kind;
    n->depth = depth;
    n->wavelength = lambda;
    put3(n->origin, r->org);
    put3(n->direction, r->dir);
    put_rgb(n->weight, weight);
    put_rgb(n->factor, factor);
    /* A ray at one wavelength whose parent was RGB (or the eye) starts a
     * bundle member: find its index among the bundle's wavelengths. */
    if (lambda > 0 && (parent < 0 || t->nodes[parent].wavelength <= 0)) {
        int b = parent < 0 ? t->root_bundle : t->stack[t->depth - 2].bundle;
        if (b >= 0)
            for (int k = 0; k < t->bundles[b].n; k++)
                if (t->bundles[b].lambdas[k] == lambda) {
                    t->terms[i].bundle = b;
                    t->terms[i].k = k;
                    break;
                }
    }
}

void ray_tree_set_hit(ray_tree *t, int i, const surface_hit *h, double t_distance)
{
    prism_ray_node *n = &t->nodes[i];
    const object *o = &t->s->objects[h->object];
    n->hit = 1;
    n->t = t_distance;
    n->object = (int)h->object;
    n->material = (int)o->material;
    n->object_line = o->line;
    n->material_line = t->s->materials[o->material].line;
    n->object_kind = object_kind_name(o->kind);
    put3(n->point, h->p);
}

void ray_tree_hit(ray_tree *t, const surface_hit *h, vec3 N, vec3 Ng, bool enter)
{
    int i = current(t);
    if (i < 0)
        return;
    prism_ray_node *n = &t->nodes[i];
    ray_tree_set_hit(t, i, h, h->t * v3_length(v3(n->direction[0], n->direction[1], n->direction[2])));
    put3(n->geometric_normal, Ng);
    put3(n->shading_normal, N);
    n->entering = enter;
}

void ray_tree_local(ray_tree *t, rgb emission, rgb ambient)
{
    int i = current(t);
    if (i < 0)
        return;
    put_rgb(t->nodes[i].emission, emission);
    put_rgb(t->nodes[i].ambient, ambient);
    t->terms[i].own = rgb_add(t->terms[i].own, rgb_add(emission, ambient));
}

void ray_tree_shadow(ray_tree *t, int light, const ray *sr, double t_max, rgb S, rgb I, rgb kd_term, rgb ks_term,
                     double n_dot_l, double r_dot_v, double f_dist)
{
    rgb diffuse = rgb_scale(rgb_mul(rgb_mul(S, I), kd_term), f_dist);
    rgb specular = rgb_scale(rgb_mul(rgb_mul(S, I), ks_term), f_dist);
    int parent = current(t);
    if (parent < 0)
        return;
    int i = new_node(t, parent);
    if (i < 0)
        return;
    prism_ray_node *n = &t->nodes[i], *p = &t->nodes[parent];
    n->kind = PRISM_RAY_SHADOW;
    n->depth = p->depth;
    n->wavelength = p->wavelength;
    put3(n->origin, sr->org);
    put3(n->direction, sr->dir);
    memcpy(n->weight, p->weight, sizeof n->weight);
    n->light = light;
    put_rgb(n->transmittance, S);
    put_rgb(n->diffuse, diffuse);
    put_rgb(n->specular, specular);
    put_rgb(n->radiance, rgb_add(diffuse, specular));
    n->n_dot_l = n_dot_l;
    n->r_dot_v = r_dot_v;
    n->attenuation = f_dist;
    t->terms[i].own = rgb_add(diffuse, specular);
    /* Where it is first blocked or tinted, for display (the shadow query
     * itself does not say). */
    surface_hit h;
    double len = v3_length(sr->dir);
    if (scene_intersect(t->s, sr, t_max, &h, NULL)) {
        ray_tree_set_hit(t, i, &h, h.t * len);
        put3(n->geometric_normal, h.ng);
        put3(n->shading_normal, h.ns);
        n->entering = v3_dot(sr->dir, h.ng) < 0;
    } else {
        n->t = t_max * len;
    }
}

void ray_tree_split(ray_tree *t, double n1, double n2, rgb w_reflect, rgb w_transmit, bool tir)
{
    int i = current(t);
    if (i < 0)
        return;
    prism_ray_node *n = &t->nodes[i];
    n->n1 = n1;
    n->n2 = n2;
    put_rgb(n->fresnel_r, w_reflect);
    put_rgb(n->fresnel_t, w_transmit);
    n->tir = tir;
}

void ray_tree_extra(ray_tree *t, rgb extra)
{
    if (t->last_finished >= 0)
        t->terms[t->last_finished].extra = rgb_add(t->terms[t->last_finished].extra, extra);
}

void ray_tree_bundle(ray_tree *t, const double *lambdas, int n)
{
    if (n > PRISM_MAX_WAVELENGTHS)
        n = PRISM_MAX_WAVELENGTHS;
    if (t->n_bundles == t->cap_bundles) {
        int cap = t->cap_bundles ? 2 * t->cap_bundles : 4;
        bundle *nb = realloc(t->bundles, (size_t)cap * sizeof *nb);
        if (!nb) {
            t->failed = t->truncated = true;
            return;
        }
        t->bundles = nb;
        t->cap_bundles = cap;
    }
    int b = t->n_bundles++;
    t->bundles[b].n = n;
    memcpy(t->bundles[b].lambdas, lambdas, (size_t)n * sizeof *lambdas);
    if (t->depth > 0)
        t->stack[t->depth - 1].bundle = b;
    else
        t->root_bundle = b;
}

static void pop(ray_tree *t, rgb L, rgb absorption)
{
    if (t->depth == 0)
        return;
    int i = t->stack[--t->depth].node;
    t->last_finished = i;
    if (i < 0)
        return;
    put_rgb(t->nodes[i].radiance, L);
    t->terms[i].absorption = absorption;
}

/* Rain boxes one ray can cross, recorded as segments (more are still summed). */
#define RAY_TREE_MAX_SEGMENTS 16

void ray_tree_medium(ray_tree *t, const ray *r, double t_end, rgb behind, rgb seen, double lambda, double jitter)
{
    int i = current(t);
    if (i < 0 || !t->s->n_media)
        return;
    node_terms *nt = &t->terms[i];
    /* medium_radiance is affine in what lies behind: seen = T behind + S. */
    nt->medium_T = medium_transmittance(t->s, r, t_end);
    nt->behind = behind;
    nt->inscatter = rgb_sub(seen, rgb_scale(behind, nt->medium_T));
    nt->in_medium = true;
    t->nodes[i].medium_transmittance = nt->medium_T;
    put_rgb(t->nodes[i].inscatter, nt->inscatter);
    /* Each box's segment, its single scattering as its own node. */
    medium_segment seg[RAY_TREE_MAX_SEGMENTS];
    int n = medium_segments(t->s, r, t_end, lambda, jitter, seg, RAY_TREE_MAX_SEGMENTS);
    double len = v3_length(r->dir);
    for (int k = 0; k < n && k < RAY_TREE_MAX_SEGMENTS; k++) {
        int c = new_node(t, i);
        if (c < 0)
            break;
        prism_ray_node *m = &t->nodes[c], *p = &t->nodes[i];
        m->kind = PRISM_RAY_MEDIUM;
        m->depth = p->depth;
        m->wavelength = p->wavelength;
        put3(m->origin, v3_madd(r->org, r->dir, seg[k].t0));
        put3(m->direction, v3_scale(r->dir, 1 / len));
        memcpy(m->weight, p->weight, sizeof m->weight);
        m->t = (seg[k].t1 - seg[k].t0) * len;
        m->optical_depth = seg[k].tau;
        m->medium_transmittance = exp(-seg[k].tau);
        m->medium_index = (int)seg[k].medium;
        m->medium_samples = seg[k].samples;
        put_rgb(m->inscatter, seg[k].inscatter);
        put_rgb(m->radiance, seg[k].inscatter);
        t->terms[c].own = seg[k].inscatter;
        t->terms[i].segments_inscatter = rgb_add(t->terms[i].segments_inscatter, seg[k].inscatter);
        if (k == n - 1) /* all of them recorded: they carry all of it (to rounding) */
            t->terms[i].segments_inscatter = nt->inscatter;
    }
}

void ray_tree_miss(ray_tree *t, rgb env)
{
    int i = current(t);
    if (i >= 0)
        t->terms[i].own = t->terms[i].in_medium ? t->terms[i].behind : env;
    pop(t, env, rgb_gray(1));
}

void ray_tree_end(ray_tree *t, rgb L, rgb absorption) { pop(t, L, absorption); }

/* Wavelength k's share of spectrum_bundle_to_rgb (a linear map). */
static rgb bundle_basis(const bundle *b, int k)
{
    double values[PRISM_MAX_WAVELENGTHS] = {0};
    values[k] = 1;
    return spectrum_bundle_to_rgb(b->lambdas, values, b->n);
}

int ray_tree_add(ray_tree *t, int parent, prism_ray_kind kind, rgb own)
{
    int i = new_node(t, parent);
    if (i < 0)
        return -1;
    t->nodes[i].kind = kind;
    t->terms[i].own = own;
    t->terms[i].as_is = true;
    return i;
}

prism_ray_node *ray_tree_at(ray_tree *t, int i) { return i >= 0 && (size_t)i < t->n ? &t->nodes[i] : NULL; }

void ray_tree_finish(ray_tree *t, rgb radiance)
{
    t->radiance = radiance;
    for (size_t i = 0; i < t->n; i++) {
        prism_ray_node *n = &t->nodes[i];
        node_terms *nt = &t->terms[i];
        if (nt->as_is) { /* a photon gather's value, or a photon's path (own 0) */
            put_rgb(n->throughput, rgb_gray(rgb_max(nt->own) != 0));
            put_rgb(n->contribution, nt->own);
            continue;
        }
        rgb ctx = n->parent >= 0 ? get_rgb(t->nodes[n->parent].throughput) : rgb_gray(1);
        if (n->kind == PRISM_RAY_MEDIUM) { /* its light enters where its parent's radiance does */
            ctx = t->terms[n->parent].M;
            put_rgb(n->throughput, ctx);
            put_rgb(n->contribution, rgb_mul(ctx, nt->own));
            continue;
        }
        if (nt->bundle >= 0)
            ctx = rgb_mul(ctx, bundle_basis(&t->bundles[nt->bundle], nt->k));
        /* radiance = T_rain (A (own + children)) + inscatter, weighted by M in the parent */
        rgb M = n->kind == PRISM_RAY_SHADOW ? ctx : rgb_mul(ctx, get_rgb(n->factor));
        rgb T = n->kind == PRISM_RAY_SHADOW ? ctx : rgb_scale(rgb_mul(M, nt->absorption), nt->medium_T);
        nt->M = M;
        put_rgb(n->throughput, T);
        rgb c = rgb_add(rgb_mul(T, nt->own), rgb_mul(ctx, nt->extra));
        /* the rain's light: in the medium children, but for what they could not hold */
        put_rgb(n->contribution, rgb_add(c, rgb_mul(M, rgb_sub(nt->inscatter, nt->segments_inscatter))));
    }
}

size_t prism_ray_tree_count(const prism_ray_tree *t) { return t->n; }

const prism_ray_node *prism_ray_tree_node(const prism_ray_tree *t, size_t i)
{
    return i < t->n ? &t->nodes[i] : NULL;
}

void prism_ray_tree_radiance(const prism_ray_tree *t, double out[3]) { put_rgb(out, t->radiance); }

int prism_ray_tree_truncated(const prism_ray_tree *t) { return t->truncated; }

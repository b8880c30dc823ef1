/* sppm.c - the passes of stochastic progressive photon mapping; see sppm.h.
 * Work is split into items (photon chunks, image rows), the jobs of parallel
 * loops (base/parallel.h); every item writes only its own output, and the
 * photon chunks are joined in chunk order, so the bytes do not depend on the
 * number of threads. */
#include "sppm.h"

#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../base/error.h"
#include "../base/parallel.h"
#include "../math/float_err.h"
#include "../optics/reflect_refract.h"
#include "../optics/spectrum.h"
#include "camera.h"
#include "photon_grid.h"
#include "photon_kdtree.h"
#include "photon_trace.h"
#include "sampler.h"
#include "scene_trace.h"
#include "surface_side.h"
#include "whitted.h"

enum { PHOTON_CHUNK = 8192 };

static double clock_seconds(clockid_t id)
{
    struct timespec t;
    clock_gettime(id, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
static double now_seconds(void) { return clock_seconds(CLOCK_MONOTONIC); }
static double cpu_seconds(void) { return clock_seconds(CLOCK_PROCESS_CPUTIME_ID); }

/* ---- visible points ----------------------------------------------------- */

typedef struct {
    vec3 p, n;  /* n: shading normal on the side the eye path arrived from */
    rgb kd;     /* diffuse reflectance at the point */
    rgb beta;   /* the eye path's weight up to it */
} visible_point;

static bool has_diffuse(const material *m)
{
    return !rgb_is_black(m->color[MAT_KD]) || m->color_map[MAT_KD] >= 0;
}

/* The eye path r to its first diffuse hit. At a mirror or glass surface it
 * goes one way, reflected or transmitted, chosen in proportion to the split's
 * weights (and weighted by their inverse), with the same side rules as
 * photon_trace.c. Glass refracts it at its RGB index (n_d for a dispersive
 * glass): caustics seen through a dispersive glass are placed at n_d. */
static bool find_visible_point(const scene *s, ray r, int max_depth, uint64_t key, visible_point *vp)
{
    rgb beta = rgb_gray(1);
    int medium = -1;
    ray_kind kind = RAY_CAMERA;
    for (int depth = 0; depth <= max_depth; depth++) {
        surface_interaction si;
        if (!scene_trace(s, &r, kind, false, &si, NULL))
            return false;
        const surface_hit h = si.hit;
        if (medium >= 0) {
            const material *med = &s->materials[s->objects[medium].material];
            if (med->transmission == TRANSMIT_DISTANCE) {
                double d = h.t * v3_length(r.dir);
                rgb kt = med->color[MAT_KT];
                beta = rgb_mul(beta, rgb_make(pow(kt.r, d), pow(kt.g, d), pow(kt.b, d)));
            }
        }
        const material *m = &si.material;
        surface_side side;
        surface_arrival(s, &si, r.dir, &side);
        if (has_diffuse(m)) {
            vp->p = h.p, vp->n = side.N, vp->kd = m->color[MAT_KD], vp->beta = beta;
            return true;
        }
        if (depth == max_depth)
            return false;
        surface_optics so = surface_optics_of(m, &side);
        double eta_out = m->index_outside, eta_in = m->scalar[MAT_INDEX];
        double eta_i = side.enter ? eta_out : eta_in, eta_t = side.enter ? eta_in : eta_out;
        interface_event ev;
        interface_scatter(&so, r.dir, side.N, eta_i, eta_t, &ev);
        rgb w_r = ev.w_reflect, w_t = ev.w_transmit;
        double pr = rgb_max(w_r), pt = rgb_max(w_t);
        if (!(pr + pt > 0))
            return false;
        double p_reflect = pr / (pr + pt);
        bool reflect = sample_1d(key, (uint32_t)depth, 7) < p_reflect;
        beta = rgb_mul(beta, reflect ? rgb_scale(w_r, 1 / p_reflect) : rgb_scale(w_t, 1 / (1 - p_reflect)));
        vec3 d = reflect ? ev.reflected : ev.refracted;
        r = ray_make(offset_ray_origin(h.p, h.p_err, side.Ng, d), d);
        medium = medium_after(&si, &side, !reflect, ev.tir, medium);
        kind = reflect ? RAY_MIRROR : RAY_REFRACTED;
    }
    return false;
}

/* ---- the render --------------------------------------------------------- */

typedef struct {
    double r, n;   /* radius, accumulated photon count */
    double tau[3]; /* flux, rescaled as the radius shrinks */
} pixel_state;

typedef struct {
    const scene *s;
    const prism_render_options *opt;
    camera cam;
    int x0, y0, x1, y1;
    uint32_t pass;
    /* photons */
    photon_source src;
    uint64_t n_photons;
    photon_list *chunks;
    photon_stats *chunk_stats;
    atomic_int out_of_memory;
    sppm_store store;
    int start_photons; /* a pixel's first radius holds this many (sppm.h) */
    photon_kdtree tree;
    photon_grid grid;
    /* pixels */
    pixel_state *px;
    uint64_t *row_gathered;
    sppm_probe *probe;
} sppm_ctx;

static void trace_chunk(void *vctx, size_t chunk, int worker)
{
    (void)worker;
    sppm_ctx *c = vctx;
    uint64_t first = (uint64_t)chunk * PHOTON_CHUNK;
    uint64_t count = c->n_photons - first < PHOTON_CHUNK ? c->n_photons - first : PHOTON_CHUNK;
    if (!photon_trace_range(&c->src, c->pass, first, count, c->n_photons, &c->chunks[chunk], &c->chunk_stats[chunk]))
        atomic_store(&c->out_of_memory, 1);
}

typedef struct {
    const visible_point *vp;
    bool gray;
    double phi[3];
    uint64_t m;
} gather_acc;

static void gather_one(void *user, const gather_photon *q)
{
    gather_acc *a = user;
    /* Only light arriving on the side the eye sees. */
    if (q->wi[0] * a->vp->n.x + q->wi[1] * a->vp->n.y + q->wi[2] * a->vp->n.z >= 0)
        return;
    /* The diffuse reflectance: per channel for an RGB photon, its spectrum
     * at the wavelength of a spectral one. */
    double k[3] = {a->vp->kd.r, a->vp->kd.g, a->vp->kd.b};
    if (q->lambda > 0 && !a->gray)
        k[0] = k[1] = k[2] = rgb_to_spectrum(a->vp->kd, q->lambda, SPECTRUM_REFLECTANCE);
    a->phi[0] += k[0] * q->rgb[0];
    a->phi[1] += k[1] * q->rgb[1];
    a->phi[2] += k[2] * q->rgb[2];
    a->m++;
}

static void count_one(void *user, const gather_photon *q)
{
    (void)user, (void)q;
}

static size_t gather(const sppm_ctx *c, vec3 p, double r, size_t limit, photon_visit_fn visit, void *user)
{
    return c->store == SPPM_STORE_GRID ? photon_grid_gather(&c->grid, p, r, limit, visit, user)
                                       : photon_kdtree_gather(&c->tree, p, r, limit, visit, user);
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : (x > y);
}

/* The grid's cube edge for a pass: the median radius of the pixels that
 * have gathered photons (their radii are the ones that shrink), or the
 * starting radius before any has. */
static double grid_edge(const sppm_ctx *c, size_t n_px, double r0)
{
    double *r = malloc((n_px ? n_px : 1) * sizeof *r);
    size_t m = 0;
    if (!r)
        return r0;
    for (size_t i = 0; i < n_px; i++)
        if (c->px[i].n > 0)
            r[m++] = c->px[i].r;
    double e = r0;
    if (m) {
        qsort(r, m, sizeof *r, by_value);
        e = r[m / 2];
    }
    free(r);
    return e;
}

/* The probed pixel's gather of this pass (sppm_probe). */
static void note_probe(sppm_probe *p, uint32_t pass, const visible_point *vp, double r, const gather_acc *a)
{
    p->visible = vp != NULL;
    p->last_pass = pass;
    p->last_found = vp ? a->m : 0;
    p->last_radius = r;
    if (vp) {
        p->point = vp->p, p->normal = vp->n;
        p->last_flux = rgb_mul(vp->beta, rgb_make(a->phi[0], a->phi[1], a->phi[2]));
    }
}

static void gather_row(void *vctx, size_t row, int worker)
{
    (void)worker;
    sppm_ctx *c = vctx;
    const int W = c->opt->width, H = c->opt->height;
    int py = c->y0 + (int)row;
    uint64_t gathered = 0;
    for (int px = c->x0; px < c->x1; px++) {
        pixel_state *st = &c->px[(size_t)row * (c->x1 - c->x0) + (px - c->x0)];
        uint64_t pixel_id = (uint64_t)py * (uint64_t)W + (uint64_t)px;
        uint64_t key = hash_mix64(pixel_id ^ ((uint64_t)c->pass << 40));
        double x = (px + sample_1d(key, 0, 0)) / W, y = ((H - 1 - py) + sample_1d(key, 0, 1)) / H;
        visible_point vp;
        bool probed = c->probe && px == c->probe->x && py == c->probe->y;
        if (!find_visible_point(c->s, camera_ray(&c->cam, x, y), c->opt->max_depth, key, &vp)) {
            if (probed)
                note_probe(c->probe, c->pass, NULL, st->r, NULL);
            continue;
        }
        gather_acc a = {&vp, vp.kd.r == vp.kd.g && vp.kd.g == vp.kd.b, {0, 0, 0}, 0};
        if (st->n == 0) {
            /* A pixel's first photons: where they are dense, start from the
             * radius that holds about c->start_photons of them, so bright
             * caustics are not blurred by the scene-wide starting radius (nor
             * slowed by gathering all of them). The tree finds that radius
             * at once (the distance to the that-many-th nearest photon); on
             * the grid the radius is halved while more than 4x that many are
             * found, then narrowed as if they were spread evenly. */
            if (c->store == SPPM_STORE_KDTREE) {
                st->r = photon_kdtree_kth_distance(&c->tree, vp.p, st->r, c->start_photons);
            } else {
                size_t m;
                while ((m = gather(c, vp.p, st->r, 4 * (size_t)c->start_photons, count_one, &a)) ==
                       4 * (size_t)c->start_photons)
                    st->r *= 0.5;
                if (m > (size_t)c->start_photons)
                    st->r *= sqrt((double)c->start_photons / (double)m);
            }
        }
        gather(c, vp.p, st->r, 0, gather_one, &a);
        if (probed)
            note_probe(c->probe, c->pass, &vp, st->r, &a);
        gathered += a.m;
        if (a.m == 0)
            continue;
        double n_new = st->n + SPPM_ALPHA * (double)a.m;
        double shrink2 = n_new / (st->n + (double)a.m);
        double b[3] = {vp.beta.r, vp.beta.g, vp.beta.b};
        for (int k = 0; k < 3; k++)
            st->tau[k] = (st->tau[k] + b[k] * a.phi[k]) * shrink2;
        st->r *= sqrt(shrink2);
        st->n = n_new;
    }
    c->row_gathered[row] = gathered;
}

int sppm_start_photons(long photons_per_pass)
{
    double k = SPPM_START_PHOTONS * fmax(1, (double)photons_per_pass / SPPM_START_BASE);
    return k < SPPM_START_MAX ? (int)k : SPPM_START_MAX;
}

double sppm_default_radius(const scene *s, long photons_per_pass)
{
    light_bounds b = light_bounds_of(s);
    double n = photons_per_pass > 0 ? (double)photons_per_pass : SPPM_DEFAULT_PHOTONS;
    return 2 * b.radius * sqrt(16 / (M_PI * n));
}

static void free_chunks(sppm_ctx *c, size_t n_chunks)
{
    if (c->chunks)
        for (size_t i = 0; i < n_chunks; i++)
            photon_list_free(&c->chunks[i]);
}

prism_status sppm_render(const scene *s, const prism_render_options *opt, int x0, int y0, int x1, int y1,
                         uint32_t first_pass, prism_image *img, sppm_stats *stats, prism_error *err)
{
    const sppm_config cfg = SPPM_CONFIG_DEFAULT;
    return sppm_render_config(s, opt, &cfg, x0, y0, x1, y1, first_pass, img, stats, err);
}

prism_status sppm_render_config(const scene *s, const prism_render_options *opt, const sppm_config *cfg, int x0,
                                int y0, int x1, int y1, uint32_t first_pass, prism_image *img, sppm_stats *stats,
                                prism_error *err)
{
    long n_photons = opt->photons > 0 ? opt->photons : SPPM_DEFAULT_PHOTONS;
    int passes = opt->passes > 0 ? opt->passes : SPPM_DEFAULT_PASSES;
    if (n_photons > ((long)1 << 32))
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "photons per pass %ld outside 1..2^32", n_photons);
    if (opt->radius < 0 || !isfinite(opt->radius))
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "gather radius %g is not a positive number",
                               opt->radius);
    sppm_stats st_local = {0};
    if (!stats)
        stats = &st_local;
    sppm_probe *probe = stats->probe;
    memset(stats, 0, sizeof *stats);
    stats->probe = probe;
    sppm_ctx c;
    memset(&c, 0, sizeof c);
    c.s = s, c.opt = opt;
    c.cam = camera_make(&s->camera, opt);
    c.x0 = x0, c.y0 = y0, c.x1 = x1, c.y1 = y1;
    c.n_photons = (uint64_t)n_photons;
    c.store = cfg->store;
    c.start_photons = sppm_start_photons(n_photons);
    c.probe = probe && probe->x >= x0 && probe->x < x1 && probe->y >= y0 && probe->y < y1 ? probe : NULL;
    if (!photon_source_init(&c.src, s, opt->max_depth))
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for the photon lights");
    if (cfg->lambda_hi > cfg->lambda_lo && cfg->lambda_lo > 0)
        c.src.lambda_lo = cfg->lambda_lo, c.src.lambda_hi = cfg->lambda_hi;
    if (!photon_source_any(&c.src)) {
        photon_source_free(&c.src);
        return PRISM_OK; /* no light to send photons: no caustics */
    }
    size_t n_px = (size_t)(x1 - x0) * (size_t)(y1 - y0), rows = (size_t)(y1 - y0);
    size_t n_chunks = (size_t)((c.n_photons + PHOTON_CHUNK - 1) / PHOTON_CHUNK);
    c.px = malloc(n_px * sizeof *c.px);
    c.row_gathered = malloc(rows * sizeof *c.row_gathered);
    c.chunks = calloc(n_chunks, sizeof *c.chunks);
    c.chunk_stats = calloc(n_chunks, sizeof *c.chunk_stats);
    photon *merged = NULL;
    prism_status status = PRISM_OK;
    if (!c.px || !c.row_gathered || !c.chunks || !c.chunk_stats) {
        status = prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for the photon map");
        goto done;
    }
    double r0 = opt->radius > 0 ? opt->radius : sppm_default_radius(s, n_photons);
    for (size_t i = 0; i < n_px; i++)
        c.px[i] = (pixel_state){r0, 0, {0, 0, 0}};
    int n_threads = parallel_thread_count(opt->n_threads);
    double t_start = now_seconds();
    if (opt->progress)
        opt->progress(opt->progress_user, 0, passes);
    for (int pass = 0; pass < passes; pass++) {
        if (opt->cancel && atomic_load(opt->cancel)) {
            status = prism_set_error(err, PRISM_ERR_INTERRUPTED, NULL, 0, 0, "render interrupted");
            goto done;
        }
        c.pass = first_pass + (uint32_t)pass;
        double t0 = now_seconds(), u0 = cpu_seconds();
        memset(c.chunk_stats, 0, n_chunks * sizeof *c.chunk_stats);
        for (size_t i = 0; i < n_chunks; i++)
            c.chunks[i].n = 0;
        parallel_for(n_chunks, n_threads, trace_chunk, &c);
        size_t total = 0;
        for (size_t i = 0; i < n_chunks; i++) {
            total += c.chunks[i].n;
            stats->photons_traced += c.chunk_stats[i].traced;
            stats->photons_stored += c.chunk_stats[i].stored;
        }
        free(merged);
        merged = malloc((total ? total : 1) * sizeof *merged);
        if (atomic_load(&c.out_of_memory) || !merged) {
            status = prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for the photons of a pass");
            goto done;
        }
        for (size_t i = 0, at = 0; i < n_chunks; i++) {
            memcpy(merged + at, c.chunks[i].v, c.chunks[i].n * sizeof *merged);
            at += c.chunks[i].n;
        }
        double tb = now_seconds(), ub = cpu_seconds();
        bool built = c.store == SPPM_STORE_GRID ? photon_grid_build(&c.grid, merged, total, grid_edge(&c, n_px, r0))
                                                : photon_kdtree_build(&c.tree, merged, total);
        if (!built) {
            status = prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for the photon tree");
            goto done;
        }
        double t1 = now_seconds(), u1 = cpu_seconds();
        parallel_for(rows, n_threads, gather_row, &c);
        for (size_t i = 0; i < rows; i++)
            stats->photons_gathered += c.row_gathered[i];
        double t2 = now_seconds(), u2 = cpu_seconds();
        stats->seconds_photons += tb - t0, stats->cpu_photons += ub - u0;
        stats->seconds_build += t1 - tb, stats->cpu_build += u1 - ub;
        stats->seconds_gather += t2 - t1, stats->cpu_gather += u2 - u1;
        stats->passes = pass + 1;
        if (opt->progress)
            opt->progress(opt->progress_user, pass + 1, passes);
        /* A time budget: no pass is started that would, taking as long as
         * the last one, end after it (the first pass always runs). */
        if (opt->time_limit > 0 && t2 - t_start + (t2 - t0) > opt->time_limit)
            break;
    }
    /* L = tau / (pi R^2 N_emitted), added to the Whitted image. */
    double emitted = (double)stats->passes * (double)c.n_photons;
    for (size_t i = 0; i < n_px; i++) {
        const pixel_state *p = &c.px[i];
        double norm = 1 / (M_PI * p->r * p->r * emitted);
        if (c.probe && i == (size_t)(c.probe->y - y0) * (size_t)(x1 - x0) + (size_t)(c.probe->x - x0)) {
            c.probe->radius = p->r, c.probe->photons = p->n;
            c.probe->flux = rgb_make(p->tau[0], p->tau[1], p->tau[2]);
            c.probe->value = rgb_scale(c.probe->flux, norm);
        }
        float *dst = img->pixels + 3 * i;
        for (int k = 0; k < 3; k++) {
            double v = dst[k] + p->tau[k] * norm;
            dst[k] = v > 0 ? (v < FLT_MAX ? (float)v : FLT_MAX) : 0;
        }
    }
done:
    free(merged);
    free_chunks(&c, n_chunks);
    free(c.chunks);
    free(c.chunk_stats);
    photon_kdtree_free(&c.tree);
    photon_grid_free(&c.grid);
    free(c.px);
    free(c.row_gathered);
    photon_source_free(&c.src);
    return status;
}

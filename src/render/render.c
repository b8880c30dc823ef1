/* render.c - the frame: 32x32 tiles as the jobs of one parallel loop
 * (base/parallel.h), N stratified samples per pixel with a box filter,
 * per-pixel seeding so the bytes do not depend on the thread count. */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "../base/parallel.h"
#include "../math/float_err.h"
#include "../scene/scene.h"
#include "camera.h"
#include "lights.h"
#include "pixel_sample.h"
#include "render_bands.h"
#include "scene_packet_lanes.h"
#include "scene_trace_packet.h"
#include "sppm.h"
#include "whitted.h"

enum { TILE = 32 };

static atomic_int packets_off, shadows_ahead_off;

void render_packets(int eye, int shadows)
{
    atomic_store(&packets_off, !eye);
    atomic_store(&shadows_ahead_off, !shadows);
}

void prism_render_options_default(prism_render_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->width = 1280;
    opt->height = 960;
    opt->spp = 1;
    opt->max_depth = 5;
    opt->min_weight = 1.0 / 256;
    opt->n_threads = 0;
    opt->n_wavelengths = 16;
    opt->light_samples = LIGHT_SAMPLES_DEFAULT;
}

double prism_scene_aspect(const prism_scene *s) { return s->camera.aspect; }

typedef struct {
    const scene *s;
    const prism_render_options *opt;
    camera cam;
    whitted integ;
    prism_image *img;
    int x0, y0, x1, y1;       /* region */
    int tiles_x, n_tiles;
    int strata;               /* samples per pixel = strata^2 */
    bool packets;             /* eye rays of 8 pixels at a time (render_packet) */
    int packet_cols;          /* a packet's pixels: 8 of one row, or 4 of 2 rows */
    packet_scene packet;
    packet_eye eye;           /* the eye packets' shared terms (packet_eye_make) */
    int shadow_light;         /* the light whose shadow rays the packets trace ahead, -1: none */
    bool packet_recursion;    /* the eye hits' recursion as packets too (whitted_radiance_packet) */
    atomic_int cancelled;
    pthread_mutex_t progress_lock;
    int tiles_done;
    /* Band by band (render_bands): no img; band b's rows (band_rows of them,
     * a whole number of tile rows) in band_buf[b] from its first tile to its
     * last, then handed to band_fn and the buffer kept for a later band. */
    render_band_fn band_fn;
    void *band_user;
    int band_rows, n_bands;
    float **band_buf;
    atomic_int *band_tiles_left;
    float **spare; /* buffers no band holds now, n_spare of them (room for n_bands) */
    int n_spare;
    atomic_int out_of_memory;
    pthread_mutex_t band_lock;
} frame;

/* Where a tile's pixels go: the pixel (x0, y0) and a row's floats. */
typedef struct {
    float *at;
    size_t stride;
    int x0, y0;
} tile_film;

static inline float *film_at(const tile_film *tf, int px, int py)
{
    return tf->at + (size_t)(py - tf->y0) * tf->stride + 3 * (size_t)(px - tf->x0);
}

/* The pixel's value from the sum of its samples. */
static void render_pixel(frame *f, const tile_film *tf, int px, int py)
{
    rgb sum = rgb_gray(0);
    int n = f->strata;
    for (int k = 0; k < n * n; k++)
        sum = rgb_add(sum, pixel_sample_radiance(&f->integ, &f->cam, f->opt, n, px, py, k));
    pixel_store_row(film_at(tf, px, py), &sum, 1, 1.0 / (n * n));
}

/* What a tile's packets keep from one to the next: the lanes' integrator
 * settings (each pointing at its lane's shadow answers), the rays as records
 * and as lanes, and the camera's set-up (pixel_packet_frame). */
typedef struct {
    whitted integ[SCENE_PACKET_SIZE];
    ray r[SCENE_PACKET_SIZE];
    packet_rays pr;
    shadow_ahead ahead[SCENE_PACKET_SIZE];
    pixel_packet pp;
} eye_packets;

/* The nx x ny pixels from (x0, y0) (nx * ny <= 8; lane i is pixel x0 + i % nx
 * of row y0 + i / nx): sample k of every pixel as one packet of eye rays, and
 * their first shadow rays as another; then each sample is shaded from its
 * hit. The same sums in the same order as render_pixel, so the same bytes. */
static void render_packet(frame *f, const tile_film *tf, eye_packets *ep, int x0, int y0, int nx, int ny)
{
    rgb sum[SCENE_PACKET_SIZE];
    int n = f->strata, lanes = nx * ny;
    unsigned active = (1u << lanes) - 1;
    whitted *integ = ep->integ;
    ray *r = ep->r;
    packet_rays *pr = &ep->pr;
    shadow_ahead *ahead = ep->ahead;
    pixel_packet_at(&ep->pp, x0, nx, y0, ny, integ);
    /* The objects no sample of these pixels can meet: every ray's image x
     * is in (x0 + [0, nx]) / W - 0.5, its y (from the bottom) likewise
     * (pixel_sample_setup), here widened by a hundredth of a pixel. */
    const double W = f->opt->width, H = f->opt->height, pad = 0.01;
    const double xr[2] = {(x0 - pad) / W - 0.5, (x0 + nx + pad) / W - 0.5};
    const double yr[2] = {(H - y0 - ny - pad) / H - 0.5, (H - y0 + pad) / H - 0.5};
    const unsigned misses = packet_eye_misses(&f->eye, xr, yr);
    for (int k = 0; k < n * n; k++) {
        pixel_packet_sample(&ep->pp, k, r, integ, pr);
        surface_interaction si[SCENE_PACKET_SIZE];
        packet_finish hits; /* the hits as arrays, where the packet hands them out */
        bool arrays;
        unsigned found = scene_trace_packet_eye(&f->packet, &f->eye, misses, f->s, r, pr, active, f->integ.course_ties, si,
                                                &hits, &arrays);
        for (int i = 0; i < SCENE_PACKET_SIZE; i++) /* (every lane: a loop of known length, unrolled) */
            ahead[i].si = NULL;
        if (f->shadow_light >= 0)
            whitted_shadows_ahead(f->s, &f->packet, f->shadow_light, r, pr, si, arrays ? &hits : NULL, found, ahead);
        /* The first sample's radiance is the sum itself: 0 + L is L but for
         * the sign of a zero, which the film's clamp stores as 0 either way. */
        rgb L[SCENE_PACKET_SIZE], *out = k == 0 ? sum : L;
        if (f->packet_recursion)
            whitted_radiance_packet(integ, &f->packet, r, pr, si, arrays ? &hits : NULL, found, active, out);
        else
            whitted_radiance_hits(integ, &f->packet, r, si, found, lanes, out);
        if (k > 0)
            for (int i = 0; i < lanes; i++)
                sum[i] = rgb_add(sum[i], L[i]);
    }
    pixel_packet_store(&ep->pp, film_at(tf, x0, y0), tf->stride, sum, 1.0 / (n * n));
}

/* Rows ty .. ey-1, columns tx .. ex-1 of a tile as packets of f->packet_cols
 * pixels of 8 / f->packet_cols rows (fewer at the tile's edges), which share
 * one set-up of their lanes (eye_packets). */
static void render_tile_packets(frame *f, const tile_film *tf, int tx, int ty, int ex, int ey)
{
    int cols = f->packet_cols, rows = SCENE_PACKET_SIZE / cols;
    eye_packets ep;
    for (int i = 0; i < SCENE_PACKET_SIZE; i++) {
        ep.integ[i] = f->integ;
        ep.integ[i].shadows_ahead = &ep.ahead[i];
    }
    pixel_packet_frame(&ep.pp, &f->integ, &f->cam, f->opt, f->strata, SCENE_PACKET_SIZE, ep.r, ep.integ, &ep.pr);
    for (int y = ty; y < ey; y += rows)
        for (int x = tx; x < ex; x += cols)
            render_packet(f, tf, &ep, x, y, ex - x < cols ? ex - x : cols, ey - y < rows ? ey - y : rows);
}

/* A buffer for a band's rows: a spare one, or a new one (NULL: out of memory). */
static float *band_take(frame *f)
{
    if (f->n_spare > 0)
        return f->spare[--f->n_spare];
    return malloc((size_t)f->band_rows * (size_t)(f->x1 - f->x0) * 3 * sizeof(float));
}

/* The tile's place in band b's buffer, which its first tile takes. */
static bool band_film(frame *f, int b, int ty, tile_film *tf)
{
    pthread_mutex_lock(&f->band_lock);
    if (!f->band_buf[b])
        f->band_buf[b] = band_take(f);
    float *buf = f->band_buf[b];
    pthread_mutex_unlock(&f->band_lock);
    if (!buf)
        return false;
    tf->at = buf + (size_t)(ty - f->y0 - b * f->band_rows) * tf->stride;
    return true;
}

/* The tile's part of band b is done: the band's last tile hands the rows
 * over and gives the buffer back (the fetch_sub orders the other tiles'
 * writes before the hand-over). */
static void band_tile_done(frame *f, int b, int worker)
{
    if (atomic_fetch_sub(&f->band_tiles_left[b], 1) != 1)
        return;
    f->band_fn(f->band_user, b, f->band_buf[b], worker);
    pthread_mutex_lock(&f->band_lock);
    f->spare[f->n_spare++] = f->band_buf[b];
    f->band_buf[b] = NULL;
    pthread_mutex_unlock(&f->band_lock);
}

static void render_tile(void *ctx, size_t tile, int worker)
{
    frame *f = ctx;
    if (atomic_load(&f->cancelled))
        return;
    if (f->opt->cancel && atomic_load_explicit(f->opt->cancel, memory_order_relaxed)) {
        atomic_store(&f->cancelled, 1);
        return;
    }
    int t = (int)tile;
    int tx = f->x0 + (t % f->tiles_x) * TILE, ty = f->y0 + (t / f->tiles_x) * TILE;
    int ex = tx + TILE < f->x1 ? tx + TILE : f->x1, ey = ty + TILE < f->y1 ? ty + TILE : f->y1;
    tile_film tf = {NULL, 3 * (size_t)(f->x1 - f->x0), f->x0, ty};
    int band = f->band_fn ? (ty - f->y0) / f->band_rows : 0;
    if (!f->band_fn) {
        tf.at = f->img->pixels + (size_t)(ty - f->y0) * tf.stride;
    } else if (!band_film(f, band, ty, &tf)) {
        atomic_store(&f->out_of_memory, 1);
        atomic_store(&f->cancelled, 1);
        return;
    }
    if (f->packets)
        render_tile_packets(f, &tf, tx, ty, ex, ey);
    else
        for (int y = ty; y < ey; y++)
            for (int x = tx; x < ex; x++)
                render_pixel(f, &tf, x, y);
    if (f->band_fn)
        band_tile_done(f, band, worker);
    pthread_mutex_lock(&f->progress_lock);
    f->tiles_done++;
    if (f->opt->progress && !f->opt->caustics) /* with caustics, progress counts passes (sppm.c) */
        f->opt->progress(f->opt->progress_user, f->tiles_done, f->n_tiles);
    pthread_mutex_unlock(&f->progress_lock);
}

/* The frame of a render: the options checked, the camera, the integrator
 * and the packets' set-up. */
static prism_status frame_setup(frame *f, const scene *s, const prism_render_options *opt, prism_error *err)
{
    prism_status st = render_options_check(s, opt, err);
    if (st != PRISM_OK)
        return st;
    int x0 = 0, y0 = 0, x1 = opt->width, y1 = opt->height;
    if (opt->region[0] || opt->region[1] || opt->region[2] || opt->region[3]) {
        x0 = opt->region[0], y0 = opt->region[1], x1 = opt->region[2], y1 = opt->region[3];
        if (x0 < 0 || y0 < 0 || x1 > opt->width || y1 > opt->height || x0 >= x1 || y0 >= y1)
            return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "region %d,%d,%d,%d is not inside %dx%d", x0,
                                   y0, x1, y1, opt->width, opt->height);
    }
    memset(f, 0, sizeof *f);
    f->s = s;
    f->opt = opt;
    f->cam = camera_make(&s->camera, opt);
    f->integ = render_integrator(s, opt);
    f->x0 = x0, f->y0 = y0, f->x1 = x1, f->y1 = y1;
    f->tiles_x = (x1 - x0 + TILE - 1) / TILE;
    f->n_tiles = f->tiles_x * ((y1 - y0 + TILE - 1) / TILE);
    f->strata = pixel_strata(opt);
    /* Eye packets for flat hierarchies (<= 16 objects), meshes included,
     * not for spectral paths (they trace their eye ray per wavelength,
     * whitted.c). The eye hits' first shadow rays towards the first point or
     * directional light go ahead of shading as packets too: without meshes
     * (the lanes test every shape), and with meshes only for a directional
     * light, whose parallel rays stay coherent in the triangle kernel (point
     * lights' measured a loss there: docs/performance.md, "Renderer packets
     * (session 4)"); not with caustics, whose shadow rays stop at glass. */
    packet_scene_make(s, &f->packet);
    packet_eye_make(&f->packet, f->cam.eye, &f->eye); /* (pixel_packet_begin's origin of every eye ray) */
    packet_eye_aim(&f->packet, &f->eye, f->cam.look, f->cam.u, f->cam.v, opt->width, opt->height);
    f->packets = f->packet.flat && !opt->spectral && !atomic_load(&packets_off);
    /* With meshes 4x2 pixels: more of a packet's rays meet the same mesh
     * nodes than 8 of one row do; without, one row sets up in one call. */
    f->packet_cols = s->n_meshes ? 4 : 8;
    f->shadow_light = -1;
    for (size_t i = 0; f->packets && !atomic_load(&shadows_ahead_off) && !opt->caustics && i < s->n_lights; i++)
        if (s->lights[i].kind == LIGHT_POINT || s->lights[i].kind == LIGHT_DIRECTIONAL) {
            if (s->n_meshes == 0 || s->lights[i].kind == LIGHT_DIRECTIONAL)
                f->shadow_light = (int)i;
            break;
        }
    /* The recursion over packets without meshes: with them the refracted
     * rays diverge in the triangle kernel's packets and lost (dragon4 -6%,
     * docs/performance.md "Whitted's scene: secondary packets (session 5)"). */
    f->packet_recursion = f->packets && s->n_meshes == 0 && whitted_packet_serves(&f->integ);
    atomic_init(&f->cancelled, 0);
    atomic_init(&f->out_of_memory, 0);
    return PRISM_OK;
}

/* Every tile of the frame, on opt->n_threads threads. */
static void frame_run(frame *f)
{
    pthread_mutex_init(&f->progress_lock, NULL);
    parallel_for((size_t)f->n_tiles, f->opt->n_threads, render_tile, f);
    pthread_mutex_destroy(&f->progress_lock);
}

prism_status prism_render(const prism_scene *s, const prism_render_options *opt, prism_image **out,
                          prism_error *err)
{
    *out = NULL;
    frame f;
    prism_status st = frame_setup(&f, s, opt, err);
    if (st != PRISM_OK)
        return st;
    f.img = prism_image_create(f.x1 - f.x0, f.y1 - f.y0);
    if (!f.img)
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for a %dx%d image", f.x1 - f.x0,
                               f.y1 - f.y0);
    frame_run(&f);
    if (atomic_load(&f.cancelled)) {
        prism_image_free(f.img);
        return prism_set_error(err, PRISM_ERR_INTERRUPTED, NULL, 0, 0, "render interrupted");
    }
    if (opt->caustics) {
        st = sppm_render(s, opt, f.x0, f.y0, f.x1, f.y1, 0, f.img, NULL, err);
        if (st != PRISM_OK) {
            prism_image_free(f.img);
            return st;
        }
    }
    *out = f.img;
    return PRISM_OK;
}

prism_status render_bands(const scene *s, const prism_render_options *opt, int band_rows, render_band_fn fn,
                          void *user, prism_error *err)
{
    if (opt->caustics || band_rows <= 0 || band_rows % TILE)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0,
                               "render_bands: no caustics, and bands of whole tile rows");
    frame f;
    prism_status st = frame_setup(&f, s, opt, err);
    if (st != PRISM_OK)
        return st;
    f.band_fn = fn, f.band_user = user, f.band_rows = band_rows;
    int height = f.y1 - f.y0, tile_rows = (height + TILE - 1) / TILE, per_band = band_rows / TILE;
    f.n_bands = (height + band_rows - 1) / band_rows;
    f.band_buf = calloc((size_t)f.n_bands, sizeof *f.band_buf);
    f.spare = calloc((size_t)f.n_bands, sizeof *f.spare);
    f.band_tiles_left = malloc((size_t)f.n_bands * sizeof *f.band_tiles_left);
    if (!f.band_buf || !f.spare || !f.band_tiles_left) {
        free(f.band_buf), free(f.spare), free(f.band_tiles_left);
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for a %dx%d image's bands",
                               f.x1 - f.x0, height);
    }
    for (int b = 0; b < f.n_bands; b++) {
        int rows_of_tiles = (b + 1) * per_band < tile_rows ? per_band : tile_rows - b * per_band;
        atomic_init(&f.band_tiles_left[b], rows_of_tiles * f.tiles_x);
    }
    pthread_mutex_init(&f.band_lock, NULL);
    frame_run(&f);
    pthread_mutex_destroy(&f.band_lock);
    for (int b = 0; b < f.n_bands; b++)
        free(f.band_buf[b]); /* (only where the render stopped) */
    for (int i = 0; i < f.n_spare; i++)
        free(f.spare[i]);
    free(f.band_buf), free(f.spare), free(f.band_tiles_left);
    if (atomic_load(&f.out_of_memory))
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for a %dx%d image's bands",
                               f.x1 - f.x0, height);
    if (atomic_load(&f.cancelled))
        return prism_set_error(err, PRISM_ERR_INTERRUPTED, NULL, 0, 0, "render interrupted");
    return PRISM_OK;
}

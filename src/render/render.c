/* render.c - the frame: 32x32 tiles as the jobs of one parallel loop
 * (base/parallel.h), N stratified samples per pixel with a box filter,
 * per-pixel seeding so the bytes do not depend on the thread count. */
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "../base/parallel.h"
#include "../scene/scene.h"
#include "camera.h"
#include "pixel_sample.h"
#include "sppm.h"
#include "whitted.h"

enum { TILE = 32 };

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
    atomic_int cancelled;
    pthread_mutex_t progress_lock;
    int tiles_done;
} frame;

static void render_pixel(frame *f, int px, int py)
{
    rgb sum = rgb_gray(0);
    int n = f->strata;
    for (int k = 0; k < n * n; k++)
        sum = rgb_add(sum, pixel_sample_radiance(&f->integ, &f->cam, f->opt, n, px, py, k));
    sum = rgb_scale(sum, 1.0 / (n * n));
    /* The film stores floats: NaN is black, anything larger is the largest float. */
    double c[3] = {sum.r, sum.g, sum.b};
    for (int k = 0; k < 3; k++)
        c[k] = c[k] > 0 ? (c[k] < FLT_MAX ? c[k] : FLT_MAX) : 0;
    sum = rgb_make(c[0], c[1], c[2]);
    float *dst = f->img->pixels + 3 * ((size_t)(py - f->y0) * f->img->width + (px - f->x0));
    dst[0] = (float)sum.r, dst[1] = (float)sum.g, dst[2] = (float)sum.b;
}

static void render_tile(void *ctx, size_t tile, int worker)
{
    (void)worker;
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
    for (int y = ty; y < ey; y++)
        for (int x = tx; x < ex; x++)
            render_pixel(f, x, y);
    pthread_mutex_lock(&f->progress_lock);
    f->tiles_done++;
    if (f->opt->progress && !f->opt->caustics) /* with caustics, progress counts passes (sppm.c) */
        f->opt->progress(f->opt->progress_user, f->tiles_done, f->n_tiles);
    pthread_mutex_unlock(&f->progress_lock);
}

prism_status prism_render(const prism_scene *s, const prism_render_options *opt, prism_image **out,
                          prism_error *err)
{
    *out = NULL;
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
    frame f;
    memset(&f, 0, sizeof f);
    f.s = s;
    f.opt = opt;
    f.cam = camera_make(&s->camera, opt);
    f.integ = render_integrator(s, opt);
    f.x0 = x0, f.y0 = y0, f.x1 = x1, f.y1 = y1;
    f.tiles_x = (x1 - x0 + TILE - 1) / TILE;
    f.n_tiles = f.tiles_x * ((y1 - y0 + TILE - 1) / TILE);
    f.strata = pixel_strata(opt);
    f.img = prism_image_create(x1 - x0, y1 - y0);
    if (!f.img)
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for a %dx%d image", x1 - x0,
                               y1 - y0);
    atomic_init(&f.cancelled, 0);
    pthread_mutex_init(&f.progress_lock, NULL);
    parallel_for((size_t)f.n_tiles, opt->n_threads, render_tile, &f);
    pthread_mutex_destroy(&f.progress_lock);
    if (atomic_load(&f.cancelled)) {
        prism_image_free(f.img);
        return prism_set_error(err, PRISM_ERR_INTERRUPTED, NULL, 0, 0, "render interrupted");
    }
    if (opt->caustics) {
        prism_status st = sppm_render(s, opt, x0, y0, x1, y1, 0, f.img, NULL, err);
        if (st != PRISM_OK) {
            prism_image_free(f.img);
            return st;
        }
    }
    *out = f.img;
    return PRISM_OK;
}

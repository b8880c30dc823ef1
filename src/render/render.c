/* render.c - the frame: tiles handed out from a shared atomic counter to
 * worker threads, N stratified samples per pixel with a box filter, per-pixel
 * seeding so the bytes do not depend on the thread count. */
#include <float.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../scene/scene.h"
#include "camera.h"
#include "sampler.h"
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
    atomic_int next_tile;
    atomic_int cancelled;
    pthread_mutex_t progress_lock;
    int tiles_done;
} frame;

static void render_pixel(frame *f, int px, int py)
{
    const int W = f->opt->width, H = f->opt->height;
    rgb sum = rgb_gray(0);
    uint64_t pixel_id = (uint64_t)py * (uint64_t)W + (uint64_t)px;
    int n = f->strata;
    for (int sy = 0; sy < n; sy++) {
        for (int sx = 0; sx < n; sx++) {
            double jx, jy;
            if (f->opt->compat) {
                jx = 0, jy = 0; /* the course renderer: the pixel's lower-left corner */
            } else {
                uint32_t k = (uint32_t)(sy * n + sx);
                jx = (sx + sample_1d(pixel_id, k, 0)) / n;
                jy = (sy + sample_1d(pixel_id, k, 1)) / n;
                if (n == 1)
                    jx = jy = 0.5; /* one sample: the pixel centre */
            }
            /* y counted from the bottom row, as the camera expects */
            double x = (px + jx) / W;
            double y = ((H - 1 - py) + jy) / H;
            ray r = camera_ray(&f->cam, x, y);
            /* Each sample jitters its own wavelength bundle: a copy of the
             * integrator settings carries it (no shared mutable state). */
            whitted integ = f->integ;
            integ.lambda_jitter = sample_1d(pixel_id, (uint32_t)(sy * n + sx), 2);
            rgb c = f->opt->spectral ? whitted_radiance_spectral(&integ, &r) : whitted_radiance(&integ, &r, 0, rgb_gray(1), -1);
            sum = rgb_add(sum, c);
        }
    }
    sum = rgb_scale(sum, 1.0 / (n * n));
    /* The film stores floats: NaN is black, anything larger is the largest float. */
    double c[3] = {sum.r, sum.g, sum.b};
    for (int k = 0; k < 3; k++)
        c[k] = c[k] > 0 ? (c[k] < FLT_MAX ? c[k] : FLT_MAX) : 0;
    sum = rgb_make(c[0], c[1], c[2]);
    float *dst = f->img->pixels + 3 * ((size_t)(py - f->y0) * f->img->width + (px - f->x0));
    dst[0] = (float)sum.r, dst[1] = (float)sum.g, dst[2] = (float)sum.b;
}

static void *worker(void *arg)
{
    frame *f = arg;
    for (;;) {
        if (f->opt->cancel && *f->opt->cancel) {
            atomic_store(&f->cancelled, 1);
            break;
        }
        int t = atomic_fetch_add(&f->next_tile, 1);
        if (t >= f->n_tiles)
            break;
        int tx = f->x0 + (t % f->tiles_x) * TILE, ty = f->y0 + (t / f->tiles_x) * TILE;
        int ex = tx + TILE < f->x1 ? tx + TILE : f->x1, ey = ty + TILE < f->y1 ? ty + TILE : f->y1;
        for (int y = ty; y < ey; y++)
            for (int x = tx; x < ex; x++)
                render_pixel(f, x, y);
        pthread_mutex_lock(&f->progress_lock);
        f->tiles_done++;
        if (f->opt->progress)
            f->opt->progress(f->opt->progress_user, f->tiles_done, f->n_tiles);
        pthread_mutex_unlock(&f->progress_lock);
    }
    return NULL;
}

static int default_threads(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int)n : 1;
}

prism_status prism_render(const prism_scene *s, const prism_render_options *opt, prism_image **out,
                          prism_error *err)
{
    *out = NULL;
    if (opt->width <= 0 || opt->height <= 0 || opt->width > 65536 || opt->height > 65536)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "image size %dx%d is outside 1..65536",
                               opt->width, opt->height);
    if ((double)opt->width * opt->height > (double)(1 << 28))
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0,
                               "image of %dx%d pixels is over the limit of 2^28 pixels (3 GiB of film)", opt->width,
                               opt->height);
    if (opt->spp < 1 || opt->spp > 65536)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "samples per pixel %d outside 1..65536", opt->spp);
    if (opt->max_depth < 0 || opt->max_depth > 64)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "depth %d outside 0..64", opt->max_depth);
    if (opt->n_wavelengths < 0 || opt->n_wavelengths > 64)
        return prism_set_error(err, PRISM_ERR_RANGE, NULL, 0, 0, "wavelengths %d outside 1..64", opt->n_wavelengths);
    if (!s->accel)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "scene was not prepared");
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
    f.cam = camera_make(&s->camera);
    f.integ.s = s;
    f.integ.max_depth = opt->max_depth;
    f.integ.min_weight = opt->min_weight;
    f.integ.stats = NULL;
    f.integ.n_wavelengths = opt->n_wavelengths;
    f.x0 = x0, f.y0 = y0, f.x1 = x1, f.y1 = y1;
    f.tiles_x = (x1 - x0 + TILE - 1) / TILE;
    f.n_tiles = f.tiles_x * ((y1 - y0 + TILE - 1) / TILE);
    f.strata = opt->compat ? 1 : (int)fmax(1, floor(sqrt((double)opt->spp) + 0.5));
    f.img = prism_image_create(x1 - x0, y1 - y0);
    if (!f.img)
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory for a %dx%d image", x1 - x0,
                               y1 - y0);
    atomic_init(&f.next_tile, 0);
    atomic_init(&f.cancelled, 0);
    pthread_mutex_init(&f.progress_lock, NULL);
    int n_threads = opt->n_threads > 0 ? opt->n_threads : default_threads();
    if (n_threads > 256)
        n_threads = 256;
    pthread_t threads[256];
    int started = 0;
    for (int i = 1; i < n_threads; i++) {
        if (pthread_create(&threads[started], NULL, worker, &f) != 0)
            break; /* fewer threads is still a correct render */
        started++;
    }
    worker(&f);
    for (int i = 0; i < started; i++)
        pthread_join(threads[i], NULL);
    pthread_mutex_destroy(&f.progress_lock);
    if (atomic_load(&f.cancelled)) {
        prism_image_free(f.img);
        return prism_set_error(err, PRISM_ERR_INTERRUPTED, NULL, 0, 0, "render interrupted");
    }
    *out = f.img;
    return PRISM_OK;
}

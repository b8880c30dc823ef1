/* caustics.c - benchmark of the caustic renderer (src/render/sppm.h), run by
 * bench/caustics.sh:
 *   caustics rate SCENE W H PHOTONS PASSES THREADS [kdtree|grid]
 *       photons traced and photon-visible point pairs gathered per second,
 *       and the search structure's build and gather time per pass;
 *   caustics rmse SCENE W H PHOTONS PASSES THREADS REF.pfm TARGET
 *       passes and seconds until the caustic image's RMSE against REF.pfm
 *       (the caustic part alone, from `caustics ref`) falls below TARGET;
 *   caustics ref SCENE W H PHOTONS PASSES THREADS OUT.pfm
 *       the caustic part alone, from passes independent of the others'. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "render/sppm.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static sppm_config cfg;

static prism_image *caustic_image(const scene *s, prism_render_options *opt, uint32_t first, sppm_stats *st)
{
    prism_image *img = prism_image_create(opt->width, opt->height);
    prism_error err = {0};
    if (!img || sppm_render_config(s, opt, &cfg, 0, 0, opt->width, opt->height, first, img, st, &err) != PRISM_OK) {
        fprintf(stderr, "caustics: %s\n", err.msg);
        exit(1);
    }
    return img;
}

static double rmse(const prism_image *a, const prism_image *b)
{
    double sum = 0;
    size_t n = (size_t)3 * a->width * a->height;
    for (size_t i = 0; i < n; i++) {
        double d = (double)a->pixels[i] - b->pixels[i];
        sum += d * d;
    }
    return sqrt(sum / n);
}

int main(int argc, char **argv)
{
    if (argc < 8) {
        fprintf(stderr, "usage: caustics rate|rmse|ref SCENE W H PHOTONS PASSES THREADS [REF.pfm TARGET | OUT.pfm]\n");
        return 2;
    }
    prism_scene *s;
    prism_error err = {0};
    if (prism_scene_load(argv[2], &s, &err) != PRISM_OK) {
        fprintf(stderr, "%s: %s\n", argv[2], err.msg);
        return 2;
    }
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = atoi(argv[3]), opt.height = atoi(argv[4]);
    opt.photons = atol(argv[5]), opt.passes = atoi(argv[6]), opt.n_threads = atoi(argv[7]);
    opt.caustics = 1;
    sppm_stats st = {0};
    cfg = SPPM_CONFIG_DEFAULT;
    if (!strcmp(argv[1], "rate")) {
        if (argc >= 9 && !strcmp(argv[8], "grid"))
            cfg.store = SPPM_STORE_GRID;
        double t0 = now();
        prism_image *img = caustic_image(s, &opt, 0, &st);
        double t = now() - t0, k = 1.0 / st.passes;
        /* Rates per CPU second would hide a lost core; they are per wall
         * second, with the CPU seconds beside them (a loaded machine shows
         * CPU << threads x wall). */
        printf("threads %d, %s: %d passes in %.2f s wall; traced %.3f Mphotons/s (%.2f s wall, %.2f s CPU), stored "
               "%.1f%%, gathered %.2f M photon-pixel pairs/s (%.2f s wall, %.2f s CPU); per pass: build %.1f ms "
               "wall %.1f ms CPU, eye paths + gather %.1f ms wall %.1f ms CPU\n",
               opt.n_threads, cfg.store == SPPM_STORE_GRID ? "grid" : "kdtree", st.passes, t,
               st.photons_traced / st.seconds_photons * 1e-6, st.seconds_photons, st.cpu_photons,
               100.0 * st.photons_stored / st.photons_traced, st.photons_gathered / st.seconds_gather * 1e-6,
               st.seconds_gather, st.cpu_gather, 1e3 * k * st.seconds_build, 1e3 * k * st.cpu_build,
               1e3 * k * st.seconds_gather, 1e3 * k * st.cpu_gather);
        prism_image_free(img);
    } else if (!strcmp(argv[1], "ref") && argc >= 9) {
        prism_image *img = caustic_image(s, &opt, 100000, &st);
        if (prism_image_write(img, argv[8], 0, &err) != PRISM_OK) {
            fprintf(stderr, "%s: %s\n", argv[8], err.msg);
            return 1;
        }
        prism_image_free(img);
    } else if (!strcmp(argv[1], "rmse") && argc >= 10) {
        prism_image *ref;
        if (prism_image_read_pfm(argv[8], &ref, &err) != PRISM_OK) {
            fprintf(stderr, "%s: %s\n", argv[8], err.msg);
            return 1;
        }
        double target = atof(argv[9]);
        /* K passes for K = 1, 2, 4, ...: each a render of its own (SPPM's
         * estimate after K passes depends on K only through its passes). */
        for (int k = 1; k <= opt.passes; k *= 2) {
            prism_render_options o = opt;
            o.passes = k;
            double t0 = now();
            prism_image *img = caustic_image(s, &o, 0, &st);
            double t = now() - t0, e = rmse(img, ref);
            printf("%4d passes: %.2f s, RMSE %.5f%s\n", k, t, e, e < target ? "  <- below target" : "");
            prism_image_free(img);
            if (e < target)
                break;
        }
        prism_image_free(ref);
    } else {
        fprintf(stderr, "caustics: unknown mode '%s' or missing arguments\n", argv[1]);
        return 2;
    }
    prism_scene_free(s);
    return 0;
}

/* main.c - the `prism` command: argument parsing, progress, exit codes.
 * A client of include/prism.h only. Exit status: 0 success, 1 runtime
 * failure (I/O), 2 usage or bad input, 130 interrupted. */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "prism.h"
#include "commands.h"
#include "mpi_render.h"

static volatile int g_cancel; /* set by SIGINT/SIGTERM; the renderer polls it per tile */

static void on_signal(int sig)
{
    (void)sig;
    g_cancel = 1;
}

static const char usage_text[] =
    "usage: prism render [SCENE] [-o FILE] [--width W] [--height H] [--spp N] [--depth N]\n"
    "                    [--threads N] [--compat] [--cubemap FACE] [--region X0,Y0,X1,Y1]\n"
    "                    [--spectral] [--wavelengths N] [--min-weight W] [--quiet]\n"
    "       prism trace-rays MESH RAYS -o OUT [--occluded] [--repeat N] [--threads N] [--spatial-splits]\n"
    "       prism info MESH\n"
    "       prism merge PART.pfm... -o FILE\n"
    "       prism --help | --version\n"
    "\n"
    "render     renders SCENE (.ray, .ply, .obj) or, without one, the built-in Whitted scene.\n"
    "           -o FILE      output image, by extension: .png .ppm .pfm (default prism.png)\n"
    "           --width W    image width (default 1280 built-in, 512 for scene files)\n"
    "           --height H   image height (default: width / the scene's aspect ratio)\n"
    "           --spp N      samples per pixel, stratified (default 1)\n"
    "           --depth N    reflection/refraction recursion limit (default 5)\n"
    "           --threads N  worker threads (default: all cores)\n"
    "           --compat     reproduce the course renderer: one ray per pixel through its\n"
    "                        lower-left corner, linear 8-bit output\n"
    "           --cubemap F  environment cube map; F is one face, the other five are found by name\n"
    "           --region R   render only pixels X0<=x<X1, Y0<=y<Y1 (for .pfm parts)\n"
    "           --spectral   trace every path spectrally (default: only past dispersive surfaces)\n"
    "           --wavelengths N  wavelengths per spectral bundle (default 16)\n"
    "           --min-weight W   do not trace rays whose path weight is below W (default 1/256)\n"
    "           --quiet      no progress bar\n"
    "trace-rays traces a ray-set file against a mesh (see docs)\n"
    "info       prints a mesh's BVH statistics\n";

static int usage_error(const char *fmt, const char *arg)
{
    fprintf(stderr, "prism: ");
    fprintf(stderr, fmt, arg);
    fprintf(stderr, " (try 'prism --help')\n");
    return 2;
}

/* Parses a whole non-negative int in [lo, hi]; returns 0 on success. */
static int parse_int(const char *s, int lo, int hi, int *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi)
        return -1;
    *out = (int)v;
    return 0;
}

typedef struct {
    int quiet;
    struct timespec start;
    int last_shown;
    double last_time; /* seconds since start at the last redraw */
} progress_state;

static double seconds_since(const struct timespec *t0)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - t0->tv_sec) + 1e-9 * (double)(now.tv_nsec - t0->tv_nsec);
}

static void show_progress(void *user, int done, int total)
{
    progress_state *p = user;
    int permille = (int)(1000.0 * done / total);
    double el = seconds_since(&p->start);
    /* Redraw at most ten times a second: a terminal is slower than tiles. */
    if (done != total && (permille == p->last_shown || el - p->last_time < 0.1))
        return;
    p->last_shown = permille;
    p->last_time = el;
    double eta = done > 0 ? el * (total - done) / done : 0;
    int width = 40, fill = (int)((double)width * done / total);
    char bar[64];
    for (int i = 0; i < width; i++)
        bar[i] = i < fill ? '#' : '.';
    bar[width] = 0;
    fprintf(stderr, "\r[%s] %5.1f%%  elapsed %6.1fs  eta %6.1fs", bar, permille / 10.0, el, eta);
    if (done == total)
        fputc('\n', stderr);
    fflush(stderr);
}

static int parse_region(const char *s, int r[4])
{
    char tail;
    return sscanf(s, "%d,%d,%d,%d%c", &r[0], &r[1], &r[2], &r[3], &tail) == 4 ? 0 : -1;
}

static int cmd_render(int argc, char **argv)
{
    const char *scene_path = NULL, *out_path = "prism.png", *cubemap = NULL;
    prism_render_options opt;
    prism_render_options_default(&opt);
    int width = 0, height = 0, quiet = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
#define NEED_VALUE()                                                                                                   \
    do {                                                                                                               \
        if (!val)                                                                                                      \
            return usage_error("option %s needs a value", a);                                                       \
        i++;                                                                                                           \
    } while (0)
        if (!strcmp(a, "-o") || !strcmp(a, "--output")) {
            NEED_VALUE();
            out_path = val;
        } else if (!strcmp(a, "--width")) {
            NEED_VALUE();
            if (parse_int(val, 1, 65536, &width))
                return usage_error("--width wants an integer in 1..65536, not '%s'", val);
        } else if (!strcmp(a, "--height")) {
            NEED_VALUE();
            if (parse_int(val, 1, 65536, &height))
                return usage_error("--height wants an integer in 1..65536, not '%s'", val);
        } else if (!strcmp(a, "--spp")) {
            NEED_VALUE();
            if (parse_int(val, 1, 65536, &opt.spp))
                return usage_error("--spp wants an integer in 1..65536, not '%s'", val);
        } else if (!strcmp(a, "--depth")) {
            NEED_VALUE();
            if (parse_int(val, 0, 64, &opt.max_depth))
                return usage_error("--depth wants an integer in 0..64, not '%s'", val);
        } else if (!strcmp(a, "--threads")) {
            NEED_VALUE();
            if (parse_int(val, 1, 256, &opt.n_threads))
                return usage_error("--threads wants an integer in 1..256, not '%s'", val);
        } else if (!strcmp(a, "--cubemap")) {
            NEED_VALUE();
            cubemap = val;
        } else if (!strcmp(a, "--region")) {
            NEED_VALUE();
            if (parse_region(val, opt.region))
                return usage_error("--region wants X0,Y0,X1,Y1, not '%s'", val);
        } else if (!strcmp(a, "--wavelengths")) {
            NEED_VALUE();
            if (parse_int(val, 1, 64, &opt.n_wavelengths))
                return usage_error("--wavelengths wants an integer in 1..64, not '%s'", val);
        } else if (!strcmp(a, "--min-weight")) {
            NEED_VALUE();
            char *end;
            opt.min_weight = strtod(val, &end);
            if (*end || end == val || !(opt.min_weight >= 0 && opt.min_weight <= 1))
                return usage_error("--min-weight wants a number in 0..1, not '%s'", val);
        } else if (!strcmp(a, "--caustics")) {
            opt.caustics = 1;
        } else if (!strcmp(a, "--photons")) {
            NEED_VALUE();
            char *end;
            double v = strtod(val, &end);
            if (*end || end == val || !(v >= 1 && v <= 4294967296.0) || v != floor(v))
                return usage_error("--photons wants an integer in 1..2^32, not '%s'", val);
            opt.photons = (long)v;
        } else if (!strcmp(a, "--passes")) {
            NEED_VALUE();
            if (parse_int(val, 1, 1000000, &opt.passes))
                return usage_error("--passes wants an integer in 1..1000000, not '%s'", val);
        } else if (!strcmp(a, "--radius") || !strcmp(a, "--time")) {
            NEED_VALUE();
            char *end;
            double v = strtod(val, &end);
            if (*end || end == val || !(v > 0 && v < 1e300))
                return usage_error(a[2] == 'r' ? "--radius wants a number > 0, not '%s'"
                                               : "--time wants a number of seconds > 0, not '%s'",
                                   val);
            if (a[2] == 'r')
                opt.radius = v;
            else
                opt.time_limit = v;
        } else if (!strcmp(a, "--spectral")) {
            opt.spectral = 1;
        } else if (!strcmp(a, "--compat")) {
            opt.compat = 1;
        } else if (!strcmp(a, "--quiet") || !strcmp(a, "-q")) {
            quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            return usage_error("unknown option '%s'", a);
        } else if (!scene_path) {
            scene_path = a;
        } else {
            return usage_error("only one scene may be given; '%s' is extra", a);
        }
#undef NEED_VALUE
    }

    if (!prism_image_format_known(out_path))
        return usage_error("cannot write '%s': the output must end in .png, .ppm or .pfm", out_path);
    prism_error err = {0};
    prism_scene *scene = NULL;
    prism_status st = scene_path ? prism_scene_load(scene_path, &scene, &err) : prism_scene_create_default(&scene, &err);
    char msg[1200];
    if (st == PRISM_OK && cubemap)
        st = prism_scene_set_cubemap(scene, cubemap, &err);
    if (st != PRISM_OK) {
        prism_error_format(&err, msg, sizeof msg);
        prism_scene_free(scene);
        if (mpi_requested())
            return mpi_scene_failed(msg);
        fprintf(stderr, "%s\n", msg);
        return st == PRISM_ERR_NOMEM ? 1 : 2;
    }
    double aspect = prism_scene_aspect(scene);
    if (!(aspect > 0) || !isfinite(aspect))
        aspect = 1;
    /* Sizes derived from the aspect ratio are checked in double before they
     * become ints: an absurd ratio is an error, not an overflow. */
    double w = width ? width : scene_path ? 512 : (height ? floor(height * aspect + 0.5) : 1280);
    double h = height ? height : floor(w / aspect + 0.5);
    if (!(w >= 1 && w <= 65536 && h >= 1 && h <= 65536)) {
        fprintf(stderr, "prism: the scene's aspect ratio %g gives a %.0fx%.0f image; sizes must be 1..65536 "
                        "(use --width and --height)\n", aspect, w, h);
        prism_scene_free(scene);
        return 2;
    }
    width = (int)w;
    height = (int)h;
    opt.width = width;
    opt.height = height;

    progress_state ps = {quiet, {0, 0}, -1, -1};
    clock_gettime(CLOCK_MONOTONIC, &ps.start);
    if (!quiet && isatty(STDERR_FILENO)) {
        opt.progress = show_progress;
        opt.progress_user = &ps;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    opt.cancel = &g_cancel;

    if (mpi_requested()) {
        int rc = mpi_render(scene, &opt, out_path, quiet);
        prism_scene_free(scene);
        return rc;
    }
    prism_image *img = NULL;
    st = prism_render(scene, &opt, &img, &err);
    int code = 0;
    if (st == PRISM_OK)
        st = region_write(img, &opt, out_path, &err);
    if (st != PRISM_OK) {
        if (opt.progress)
            fputc('\n', stderr);
        prism_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "prism: %s\n", msg);
        code = st == PRISM_ERR_INTERRUPTED ? 130 : st == PRISM_ERR_IO ? 1 : 2;
    }
    prism_image_free(img);
    prism_scene_free(scene);
    return code;
}

int main(int argc, char **argv)
{
    /* No arguments: do something useful, render the built-in scene. */
    if (argc < 2)
        return cmd_render(1, (char *[]){"render", NULL});
    const char *cmd = argv[1];
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
        fputs(usage_text, stdout);
        return 0;
    }
    if (!strcmp(cmd, "--version")) {
        printf("prism %s\n", prism_version());
        return 0;
    }
    if (!strcmp(cmd, "render"))
        return cmd_render(argc - 1, argv + 1);
    if (!strcmp(cmd, "trace-rays"))
        return cmd_trace_rays(argc - 1, argv + 1);
    if (!strcmp(cmd, "info"))
        return cmd_info(argc - 1, argv + 1);
    if (!strcmp(cmd, "merge"))
        return cmd_merge(argc - 1, argv + 1);
    return usage_error("unknown command '%s'", cmd);
}

/* cmd_render.c - `prism render`: options, the output checked before any work,
 * progress on a terminal, and what was written. A client of prism.h only.
 * An option is one line in the table in cmd_render(); its value lands in
 * prism_render_options or in the locals below it. */
#include <math.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "merge.h"
#include "mpi_render.h"
#include "output.h"
#include "prism.h"

static atomic_int g_cancel; /* set by SIGINT/SIGTERM (lock-free, so signal-safe); the renderer polls it per tile */

static void on_signal(int sig)
{
    (void)sig;
    atomic_store(&g_cancel, 1);
}

typedef struct {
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

/* What a user would want to know before looking at a black picture. */
/* Stratified sampling takes a square number of samples: another --spp is
 * rounded to the nearest square, and --compat takes one ray per pixel. Both
 * are said, so that nobody waits for (or believes in) samples not taken. */
static void say_samples(const prism_render_options *opt)
{
    if (opt->compat) {
        if (opt->spp != 1)
            cli_warn("--compat traces one ray through each pixel's lower-left corner: --spp %d is ignored", opt->spp);
        return;
    }
    int n = prism_pixel_sample_count(opt), side = (int)floor(sqrt((double)n) + 0.5);
    if (n != opt->spp)
        cli_warn("--spp %d is not a square: taking %d sample%s per pixel (the nearest square, %d x %d strata)",
                 opt->spp, n, n == 1 ? "" : "s", side, side);
}

static void warn_about_scene(const prism_scene *scene, const char *scene_path)
{
    prism_scene_info info;
    prism_scene_get_info(scene, &info);
    const char *name = !scene_path ? "the built-in scene" : !strcmp(scene_path, "-") ? "<stdin>" : scene_path;
    if (info.n_lights == 0)
        cli_warn("%s has no lights: %s", name,
                 info.has_ambient || info.has_emission
                     ? "only ambient light and emissive surfaces will show"
                     : "nothing but the background will show (no ambient light or emission either)");
    if (info.n_objects == 0)
        cli_warn("%s has no objects: the image is the background only", name);
}

/* PRISM_TIMINGS=1 (any value but 0 or empty): one line on standard error
 * saying where the run's time went, in seconds (docs/performance.md, "Course
 * scenes"). startup is the CPU time the process had used when the command
 * began (dynamic linking, library constructors); the scene's phases are the
 * library's (prism_scene_get_timings); render (trace and shade) and write
 * are the wall time of prism_render and of writing the image (a PNG is
 * encoded and written as the render goes: render is then both, write 0);
 * total is wall time from the command's start. */
static int timings_wanted(void)
{
    const char *v = getenv("PRISM_TIMINGS");
    return v && v[0] && strcmp(v, "0") != 0;
}

static double cpu_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void print_timings(double startup_cpu, const struct timespec *start, const prism_scene *scene, double render,
                          double write)
{
    prism_scene_timings t;
    prism_scene_get_timings(scene, &t);
    fprintf(stderr,
            "timings: startup %.4f read %.4f parse %.4f meshes %.4f textures %.4f bvh %.4f prepare %.4f "
            "render %.4f write %.4f total %.4f (cpu %.4f)\n",
            startup_cpu, t.read, t.parse, t.meshes, t.textures, t.bvh, t.prepare, render, write,
            seconds_since(start), cpu_seconds());
}

static const char render_details[] =
    "SCENE is a course scene (.ray), a mesh (.ply, .obj) framed by a default camera\n"
    "and light, or - for a .ray scene on standard input. Without SCENE the built-in\n"
    "Whitted scene is rendered.\n"
    "\n"
    "FILE's extension or --format chooses the format: .png, .ppm and .jpg/.jpeg\n"
    "hold 8-bit sRGB, .pfm linear float RGB, .exr (OpenEXR) linear half RGB, or\n"
    "float with --float. - is standard output (PNG unless --format says otherwise).\n"
    "FILE is checked before the scene is read: a missing directory, a directory, a\n"
    "place where no file can be created, an unknown extension or an option for\n"
    "another format is refused at once. FILE appears whole or not at all.\n"
    "\n"
    "SIZE (--memory-limit) is bytes with an optional K, M, G or T (powers of 1024):\n"
    "the budget for all decoded textures and meshes of the scene together (default\n"
    "4G, or half the physical memory when that is less).\n"
    "\n"
    "Exit status: 0 written, 1 the machine failed (disk full, out of memory),\n"
    "2 bad options or bad input, 130 interrupted (an existing FILE is kept).\n";

int cmd_render(int argc, char **argv)
{
    double startup_cpu = cpu_seconds();
    struct timespec cmd_start;
    clock_gettime(CLOCK_MONOTONIC, &cmd_start);
    const char *out_path = NULL, *cubemap = NULL, *format = NULL;
    prism_render_options opt;
    prism_render_options_default(&opt);
    int width = 0, height = 0, quiet = 0, quality = 0, exr_float = 0;
    size_t memory_limit = 0;
    /* Camera overrides: NaN until given (the parsers accept finite numbers only). */
    prism_view view = {0, 0, 0, 0, {NAN, 0, 0}, {NAN, 0, 0}, {NAN, 0, 0}, NAN};
    const cli_option options[] = {
        CLI_STRING("output", 'o', "FILE", &out_path, "output image (default: SCENE's name with .png, or prism.png)"),
        CLI_STRING("format", 'f', "FMT", &format, "png, ppm, pfm, exr or jpeg, whatever FILE's extension says"),
        CLI_INT("quality", 0, "N", &quality, 1, 100, "JPEG quality (default 90)"),
        CLI_FLAG("float", 0, &exr_float, "OpenEXR: 32-bit float channels (default 16-bit half)"),
        CLI_INT("width", 'w', "W", &width, 1, 65536, "image width (default 1280 built-in, 512 scene files)"),
        CLI_INT("height", 'H', "H", &height, 1, 65536, "image height (default: W / the scene's aspect ratio)"),
        CLI_INT("spp", 's', "N", &opt.spp, 1, 65536, "samples per pixel, stratified (default 1)"),
        CLI_INT("depth", 'd', "N", &opt.max_depth, 0, 64, "reflection/refraction recursion limit (default 5)"),
        CLI_INT("threads", 'j', "N", &opt.n_threads, 1, 256, "worker threads (default: all cores)"),
        CLI_CUSTOM("eye", 0, "X,Y,Z", view.eye, cli_parse_vec3, "camera position (overrides the scene's)"),
        CLI_CUSTOM("look-at", 0, "X,Y,Z", view.look_at, cli_parse_vec3, "point the camera looks at"),
        CLI_CUSTOM("up", 0, "X,Y,Z", view.up, cli_parse_vec3, "camera up direction"),
        CLI_DOUBLE("fov", 0, "DEG", &view.fov_deg, 0.01, 179.99, "vertical field of view of the scene's frame"),
        CLI_FLAG("compat", 0, &opt.compat, "the course renderer's rules: one ray through each pixel's lower-left corner, linear 8-bit output"),
        CLI_STRING("cubemap", 0, "FACE", &cubemap, "environment cube map; the other five faces are found by name"),
        CLI_CUSTOM("region", 0, "X0,Y0,X1,Y1", opt.region, cli_parse_int4, "render only X0<=x<X1, Y0<=y<Y1 (for .pfm parts)"),
        CLI_FLAG("spectral", 0, &opt.spectral, "trace every path spectrally (default: only past dispersive surfaces)"),
        CLI_INT("wavelengths", 0, "N", &opt.n_wavelengths, 1, 64, "wavelengths per spectral bundle (default 16)"),
        CLI_INT("light-samples", 0, "N", &opt.light_samples, 1, 4096, "shadow rays per area light at each shading point (default 16)"),
        CLI_DOUBLE("min-weight", 0, "W", &opt.min_weight, 0, 1, "cut paths whose weight is below W (default 1/256)"),
        CLI_FLAG("caustics", 0, &opt.caustics, "add caustics by spectral progressive photon mapping"),
        CLI_LONG("photons", 0, "N", &opt.photons, 1, 4294967296.0, "photons per pass (default 800000)"),
        CLI_INT("passes", 0, "N", &opt.passes, 1, 1000000, "photon passes (default 8)"),
        CLI_POSITIVE("radius", 0, "R", &opt.radius, "starting gather radius in scene units (default: from the scene's size)"),
        CLI_POSITIVE("time", 0, "S", &opt.time_limit, "stop photon passes after S seconds (the last whole pass)"),
        CLI_CUSTOM("memory-limit", 0, "SIZE", &memory_limit, cli_parse_size,
                   "budget for decoded textures and meshes together (default 4G)"),
        CLI_FLAG("quiet", 'q', &quiet, "no progress bar and no closing line"),
        CLI_END,
    };
    const cli_command cmd = {"render", "[SCENE]", "Renders SCENE, or the built-in scene, to an image.", render_details,
                             options, 0, 1};
    int first;
    int status = cli_parse(&cmd, argc, argv, &first);
    if (status != CLI_CONTINUE)
        return status;
    const char *scene_path = first < argc ? argv[first] : NULL;
    say_samples(&opt);

    /* Everything that can be refused without reading the scene is refused now. */
    char default_out[4096];
    if (!out_path)
        out_path = output_default_name(scene_path, default_out, sizeof default_out);
    output_target out;
    if ((status = output_check(&cmd, out_path, format, quality, exr_float, &out)) != 0)
        return status;
    prism_set_memory_limit(memory_limit);

    prism_error err = {0};
    prism_scene *scene = NULL;
    prism_status st = !scene_path              ? prism_scene_create_default(&scene, &err)
                      : !strcmp(scene_path, "-") ? output_load_stdin_scene(&scene, &err)
                                                : prism_scene_load(scene_path, &scene, &err);
    if (st == PRISM_OK && cubemap)
        st = prism_scene_set_cubemap(scene, cubemap, &err);
    view.has_eye = !isnan(view.eye[0]);
    view.has_look_at = !isnan(view.look_at[0]);
    view.has_up = !isnan(view.up[0]);
    view.has_fov = !isnan(view.fov_deg);
    if (st == PRISM_OK && (view.has_eye || view.has_look_at || view.has_up || view.has_fov))
        st = prism_scene_set_view(scene, &view, &err);
    if (st != PRISM_OK) {
        prism_scene_free(scene);
        if (mpi_requested()) {
            char msg[1200];
            prism_error_format(&err, msg, sizeof msg);
            return mpi_scene_failed(msg);
        }
        cli_report(&err);
        return cli_exit_status(st, 0);
    }
    if (!mpi_requested())
        warn_about_scene(scene, scene_path);
    if ((status = output_image_size(scene, !scene_path, &width, &height)) != 0) {
        prism_scene_free(scene);
        return status;
    }
    opt.width = width;
    opt.height = height;

    progress_state ps = {{0, 0}, -1, -1};
    clock_gettime(CLOCK_MONOTONIC, &ps.start);
    int on_terminal = !quiet && isatty(STDERR_FILENO);
    if (on_terminal) {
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
        prism_image_write_options wo;
        output_write_options(&out, &opt, &wo);
        int rc = mpi_render(scene, &opt, &wo, out_path, quiet);
        prism_scene_free(scene);
        return rc;
    }
    prism_image *img = NULL;
    struct timespec t_render;
    clock_gettime(CLOCK_MONOTONIC, &t_render);
    /* A PNG to a file or to standard output is encoded as the render goes
     * (output_streams); a FIFO or a device is opened only once the image exists. */
    bool streamed = output_streams(&out, &opt);
    st = streamed ? output_render_write(&out, scene, &opt, &err) : prism_render(scene, &opt, &img, &err);
    double render_s = seconds_since(&t_render), write_s = 0;
    if (st == PRISM_OK && !streamed) {
        struct timespec t_write;
        clock_gettime(CLOCK_MONOTONIC, &t_write);
        st = output_write(&out, img, &opt, &err);
        write_s = seconds_since(&t_write);
    }
    if (st == PRISM_OK && timings_wanted())
        print_timings(startup_cpu, &cmd_start, scene, render_s, write_s);
    if (st != PRISM_OK) {
        if (opt.progress)
            fputc('\n', stderr);
        cli_report(&err);
    } else if (on_terminal) {
        int n = opt.compat ? 1 : (int)fmax(1, floor(sqrt((double)opt.spp) + 0.5));
        int w = opt.width, h = opt.height; /* (the image's size, or its region's) */
        if (region_is_set(&opt))
            w = opt.region[2] - opt.region[0], h = opt.region[3] - opt.region[1];
        fprintf(stderr, "wrote %s (%d x %d, %d spp, %.1f s)\n", out.is_stdout ? "standard output" : out_path, w, h,
                n * n, seconds_since(&ps.start));
    }
    prism_image_free(img);
    prism_scene_free(scene);
    return cli_exit_status(st, 1);
}

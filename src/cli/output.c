/* output.c - output targets checked before the work, and written after it
 * (output.h). The check creates and removes a probe file in the target's
 * directory: only that proves a file can be made there (permissions, a
 * read-only mount, an exhausted inode table), and it costs microseconds. */
#include "output.h"

#include <errno.h>
#include <math.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "merge.h"

/* The image size: given, or derived from the scene's aspect ratio (width
 * alone or height alone keeps the scene's shape). Returns 0, or 2 after
 * printing why the size is impossible. */
int output_image_size(const prism_scene *scene, int builtin, int *width, int *height)
{
    double aspect = prism_scene_aspect(scene);
    if (!(aspect > 0) || !isfinite(aspect))
        aspect = 1;
    /* Sizes derived from the aspect ratio are checked in double before they
     * become ints: an absurd ratio is an error, not an overflow. */
    double w = *width, h = *height;
    if (!w && !h)
        w = builtin ? 1280 : 512;
    if (!w)
        w = floor(h * aspect + 0.5);
    if (!h)
        h = floor(w / aspect + 0.5);
    if (!(w >= 1 && w <= 65536 && h >= 1 && h <= 65536)) {
        cli_error("the scene's aspect ratio %g gives a %.0fx%.0f image; sizes must be 1..65536 "
                  "(use --width and --height)", aspect, w, h);
        return CLI_EXIT_USAGE;
    }
    *width = (int)w;
    *height = (int)h;
    return 0;
}

const char *output_default_name(const char *scene_path, char *buf, size_t size)
{
    if (!scene_path || !strcmp(scene_path, "-")) {
        snprintf(buf, size, "prism.png");
        return buf;
    }
    const char *base = strrchr(scene_path, '/');
    base = base ? base + 1 : scene_path;
    const char *dot = strrchr(base, '.');
    size_t n = dot && dot != base ? (size_t)(dot - base) : strlen(base);
    if (n == 0)
        snprintf(buf, size, "prism.png");
    else
        snprintf(buf, size, "%.*s.png", (int)n, base);
    return buf;
}

int output_check_file(const char *path, int *is_stream)
{
    *is_stream = 0;
    if (!path[0]) {
        cli_error("the output file name is empty");
        return CLI_EXIT_USAGE;
    }
    struct stat sb;
    if (stat(path, &sb) == 0) {
        if (S_ISDIR(sb.st_mode)) {
            cli_error("%s: cannot write the output there: it is a directory", path);
            return CLI_EXIT_USAGE;
        }
        if (S_ISFIFO(sb.st_mode) || S_ISCHR(sb.st_mode)) {
            /* /dev/null, a named pipe: written in place, never replaced by a rename. */
            *is_stream = 1;
            return 0;
        }
        if (!S_ISREG(sb.st_mode)) {
            cli_error("%s: cannot write the output there: not a regular file", path);
            return CLI_EXIT_USAGE;
        }
    }
    size_t len = strlen(path);
    char *dir = malloc(len + 2), *probe = malloc(len + 64);
    if (!dir || !probe) {
        free(dir);
        free(probe);
        cli_error("out of memory");
        return CLI_EXIT_FAILURE;
    }
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(dir, len + 2, ".");
    else if (slash == path)
        snprintf(dir, len + 2, "/");
    else
        snprintf(dir, len + 2, "%.*s", (int)(slash - path), path);
    int status = 0;
    if (stat(dir, &sb) != 0) {
        cli_error("%s: cannot write the output there: directory %s: %s", path, dir, strerror(errno));
        status = CLI_EXIT_USAGE;
    } else if (!S_ISDIR(sb.st_mode)) {
        cli_error("%s: cannot write the output there: %s is not a directory", path, dir);
        status = CLI_EXIT_USAGE;
    } else {
        snprintf(probe, len + 64, "%s/.prism-probe-%ld", dir, (long)getpid());
        int fd = open(probe, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
        if (fd < 0 && errno == EEXIST) { /* a probe left by a killed run of the same pid: retry once */
            unlink(probe);
            fd = open(probe, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
        }
        if (fd < 0) {
            cli_error("%s: cannot write the output there: %s", path, strerror(errno));
            status = errno == ENOSPC || errno == EDQUOT || errno == EIO ? CLI_EXIT_FAILURE : CLI_EXIT_USAGE;
        } else {
            close(fd);
            unlink(probe);
        }
    }
    free(dir);
    free(probe);
    return status;
}

/* The encoder settings against the chosen format. */
static int check_settings(const cli_command *cmd, const output_target *out)
{
    if (out->jpeg_quality && out->format != PRISM_FORMAT_JPEG)
        return cli_usage_error(cmd, "--quality applies to JPEG output (.jpg, --format jpeg) only, not to %s",
                               prism_image_format_name(out->format));
    if (out->exr_float && out->format != PRISM_FORMAT_EXR)
        return cli_usage_error(cmd, "--float applies to OpenEXR output (.exr, --format exr) only, not to %s",
                               prism_image_format_name(out->format));
    return 0;
}

int output_check(const cli_command *cmd, const char *path, const char *format_name, int jpeg_quality, int exr_float,
                 output_target *out)
{
    memset(out, 0, sizeof *out);
    out->path = path;
    out->jpeg_quality = jpeg_quality;
    out->exr_float = exr_float;
    out->is_stdout = !strcmp(path, "-");
    if (format_name) {
        out->format = prism_image_format_from_name(format_name);
        if (out->format < 0 || strchr(format_name, '.'))
            return cli_usage_error(cmd, "unknown image format '%s' (use png, ppm, pfm, exr or jpeg)", format_name);
    } else {
        out->format = out->is_stdout ? PRISM_FORMAT_PNG : prism_image_format_from_name(path);
    }
    if (out->is_stdout) {
        out->is_stream = 1;
        if (isatty(STDOUT_FILENO)) {
            cli_error("will not write a binary image to a terminal; redirect standard output or use -o FILE");
            return CLI_EXIT_USAGE;
        }
        return check_settings(cmd, out);
    }
    int status = output_check_file(path, &out->is_stream);
    if (status)
        return status;
    if (out->format < 0 && !out->is_stream) {
        const char *dot = strrchr(path, '.');
        const char *slash = strrchr(path, '/');
        if (dot && (!slash || dot > slash))
            return cli_usage_error(cmd, "%s: unknown image format '%s' (use .png, .ppm, .pfm, .exr or .jpg, or --format)",
                                   path,
                                   dot);
        return cli_usage_error(cmd, "%s: no extension to choose the image format by (use .png, .ppm, .pfm, .exr "
                               "or .jpg, or --format)", path);
    }
    if (out->format < 0)
        out->format = PRISM_FORMAT_PNG;
    return check_settings(cmd, out);
}

void output_write_options(const output_target *out, const prism_render_options *opt, prism_image_write_options *wo)
{
    prism_image_write_options_default(wo);
    wo->format = out->format;
    wo->compat_quantize = opt->compat;
    wo->jpeg_quality = out->jpeg_quality;
    wo->exr_float = out->exr_float;
    wo->n_threads = opt->n_threads;
}

prism_status output_write(const output_target *out, const prism_image *img, const prism_render_options *opt,
                          prism_error *err)
{
    prism_image_write_options wo;
    output_write_options(out, opt, &wo);
    if (out->is_stdout)
        return prism_image_write_stream(img, stdout, "standard output", &wo, err);
    if (out->is_stream) {
        FILE *fp = fopen(out->path, "wb");
        if (!fp) {
            snprintf(err->file, sizeof err->file, "%s", out->path);
            snprintf(err->msg, sizeof err->msg, "cannot write: %s", strerror(errno));
            err->code = PRISM_ERR_IO;
            return PRISM_ERR_IO;
        }
        prism_status st = prism_image_write_stream(img, fp, out->path, &wo, err);
        if (fclose(fp) != 0 && st == PRISM_OK) {
            snprintf(err->file, sizeof err->file, "%s", out->path);
            snprintf(err->msg, sizeof err->msg, "cannot write: %s", strerror(errno));
            st = err->code = PRISM_ERR_IO;
        }
        return st;
    }
    if (region_is_set(opt) && out->format == PRISM_FORMAT_PFM &&
        prism_image_format_from_name(out->path) == PRISM_FORMAT_PFM)
        return region_write(img, opt, &wo, out->path, err);
    return prism_image_write_with(img, out->path, &wo, err);
}

bool output_streams(const output_target *out, const prism_render_options *opt)
{
    return out->format == PRISM_FORMAT_PNG && (out->is_stdout || !out->is_stream) && !opt->caustics;
}

prism_status output_render_write(const output_target *out, const prism_scene *scene, const prism_render_options *opt,
                                 prism_error *err)
{
    prism_image_write_options wo;
    output_write_options(out, opt, &wo);
    if (out->is_stdout)
        return prism_render_write(scene, opt, &wo, "standard output", stdout, err);
    return prism_render_write(scene, opt, &wo, out->path, NULL, err);
}

/* Larger than any scene the parser accepts, so its own size check speaks. */
enum { STDIN_SCENE_MAX = 1 << 30 };

prism_status output_load_stdin_scene(prism_scene **scene, prism_error *err)
{
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        if (n == cap) {
            if (cap >= STDIN_SCENE_MAX)
                break;
            char *bigger = realloc(buf, cap * 2);
            if (!bigger) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = bigger;
            cap *= 2;
        }
        ssize_t k = read(STDIN_FILENO, buf + n, cap - n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k < 0) {
            int e = errno;
            free(buf);
            snprintf(err->file, sizeof err->file, "standard input");
            snprintf(err->msg, sizeof err->msg, "cannot read the scene: %s", strerror(e));
            return err->code = PRISM_ERR_IO;
        }
        if (k == 0)
            break;
        n += (size_t)k;
    }
    if (!buf) {
        snprintf(err->file, sizeof err->file, "standard input");
        snprintf(err->msg, sizeof err->msg, "out of memory reading the scene");
        return err->code = PRISM_ERR_NOMEM;
    }
    prism_status st = prism_scene_load_ray_text(buf, n, "<stdin>", "", scene, err);
    free(buf);
    return st;
}

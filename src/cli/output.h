/* output.h - where a command's output goes, checked before the work starts
 * (output.c): the default name after the scene, the format, and a probe that
 * the file can be created there; then the write itself, to a file (whole or
 * not at all), to standard output or to a device. */
#ifndef PRISM_CLI_OUTPUT_H
#define PRISM_CLI_OUTPUT_H

#include <stdbool.h>
#include <stddef.h>

#include "cli.h"

#include "prism.h"

typedef struct {
    const char *path; /* as given; "-" for standard output */
    int format;       /* prism_image_format */
    int is_stream;    /* standard output, a FIFO or a device: written in place, not through a temporary file */
    int is_stdout;
    int jpeg_quality; /* 0: the default (90) */
    int exr_float;    /* OpenEXR: float channels, not half */
} output_target;

/* The image size for a scene: width and height as given (0: not given), the
 * missing one from the scene's aspect ratio; neither: 1280 wide for the
 * built-in scene, 512 for scene files. Returns 0, or 2 after one line. */
int output_image_size(const prism_scene *scene, int builtin, int *width, int *height);

/* The default output for a scene: its file name with .png in the working
 * directory ("scenes/box.ray" -> "box.png"); "prism.png" without a scene or
 * for standard input. Returns buf. */
const char *output_default_name(const char *scene_path, char *buf, size_t size);

/* Checks that a new file can be written at path: its directory exists and
 * takes a new file (probed), path is not a directory. Prints one line and
 * returns 2 if not; 0 when fine. *is_stream is set for an existing FIFO or
 * device (written in place). */
int output_check_file(const char *path, int *is_stream);

/* output_check_file plus the image format: format_name ("png", ...) or
 * path's extension; "-" is standard output (PNG by default, never a
 * terminal). The encoder settings must suit the format: a quality (> 0) only
 * for JPEG, exr_float only for OpenEXR. Returns 0 with *out filled, or 2
 * after one line. */
int output_check(const cli_command *cmd, const char *path, const char *format_name, int jpeg_quality, int exr_float,
                 output_target *out);

/* The write options of a checked target for a render with opt. */
void output_write_options(const output_target *out, const prism_render_options *opt, prism_image_write_options *wo);

/* Writes a render (a region part with its record when opt->region is set
 * and the target is a .pfm file). */
prism_status output_write(const output_target *out, const prism_image *img, const prism_render_options *opt,
                          prism_error *err);

/* Whether the render goes straight into the file (output_render_write): a
 * PNG to a path or to standard output, without caustics. */
bool output_streams(const output_target *out, const prism_render_options *opt);
/* Renders scene and writes it as it goes (prism_render_write). */
prism_status output_render_write(const output_target *out, const prism_scene *scene, const prism_render_options *opt,
                                 prism_error *err);

/* Reads a .ray scene from standard input (files it names are found from the
 * working directory). */
prism_status output_load_stdin_scene(prism_scene **scene, prism_error *err);

#endif

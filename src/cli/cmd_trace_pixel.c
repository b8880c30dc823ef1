/* cmd_trace_pixel.c - `prism trace-pixel SCENE X Y`: why a pixel has its
 * colour. Prints the ray tree of one pixel sample (prism_trace_pixel) as an
 * indented tree, or as JSON (docs/inspector.md). Takes render's options, so
 * the tree is the one that render traces. A client of prism.h only. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "inspect_options.h"
#include "prism.h"
#include "ray_tree_json.h"

static void print_rgb(FILE *out, const char *label, const double c[3])
{
    fprintf(out, "%s(%.6g, %.6g, %.6g)", label, c[0], c[1], c[2]);
}

static void print_vec(FILE *out, const char *label, const double v[3])
{
    fprintf(out, "%s(%.4f, %.4f, %.4f)", label, v[0], v[1], v[2]);
}

static double maxc(const double c[3]) { return fmax(c[0], fmax(c[1], c[2])); }

static int is_gray(const double c[3]) { return c[0] == c[1] && c[1] == c[2]; }

/* A colour that is gray in one number, else three. */
static void print_value(FILE *out, const char *label, const double c[3])
{
    if (is_gray(c))
        fprintf(out, "%s%.6g", label, c[0]);
    else
        print_rgb(out, label, c);
}

static void indent(FILE *out, int level)
{
    for (int i = 0; i < level; i++)
        fputs("  ", out);
}

static void print_children(FILE *out, const prism_ray_tree *t, size_t i, int level);

/* A rain box's segment of its parent: the light its drops scatter in. */
static void print_medium(FILE *out, const prism_ray_node *n, size_t i, int level)
{
    indent(out, level);
    fprintf(out, "#%zu medium: rain box %d\n", i, n->medium_index);
    indent(out, level + 1);
    print_vec(out, "enters at ", n->origin);
    fprintf(out, ", %.6g through the rain, optical depth %.6g, transmittance %.6g\n", n->t, n->optical_depth,
            n->medium_transmittance);
    indent(out, level + 1);
    fprintf(out, "single scattering: %d samples towards the sun", n->medium_samples);
    print_value(out, ", scattered in ", n->inscatter);
    print_value(out, ", contributes ", n->contribution);
    fputc('\n', out);
}

/* The pixel's caustic gather, or one segment of a photon's path to it. */
static void print_photon(FILE *out, const prism_ray_node *n, size_t i, int level)
{
    indent(out, level);
    if (n->photon_role == PRISM_PHOTON_GATHER) {
        fprintf(out, "#%zu photon gather (caustics): %d passes of %ld photons\n", i, n->gather_passes,
                n->photons_per_pass);
        indent(out, level + 1);
        print_vec(out, "visible point ", n->origin);
        print_vec(out, " N ", n->direction);
        fputc('\n', out);
        indent(out, level + 1);
        fprintf(out, "last pass: %ld photons within radius %.6g", n->last_found, n->last_radius);
        print_value(out, ", flux ", n->last_flux);
        fprintf(out, "; traced again, %ld land there: %d of their paths below\n", n->paths_found, n->paths_shown);
        indent(out, level + 1);
        fprintf(out, "after all passes: radius R %.6g, photons N %.6g", n->gather_radius, n->gather_photons);
        print_value(out, ", flux tau ", n->gather_flux);
        fputc('\n', out);
        indent(out, level + 1);
        print_value(out, "tau / (pi R^2 N_emitted) = ", n->gather_value);
        print_value(out, ", contributes ", n->contribution);
        fputc('\n', out);
        return;
    }
    fprintf(out, "#%zu photon %ld of pass %d, bounce %d", i, n->photon_index, n->photon_pass, n->photon_bounce);
    if (n->wavelength > 0)
        fprintf(out, " at %.1f nm", n->wavelength);
    print_value(out, ", power ", n->photon_power);
    fputc('\n', out);
    indent(out, level + 1);
    print_vec(out, "from ", n->origin);
    print_vec(out, " dir ", n->direction);
    if (n->hit) {
        fprintf(out, "\n");
        indent(out, level + 1);
        fprintf(out, "hits %s #%d", n->object_kind, n->object);
        if (n->object_line)
            fprintf(out, " (line %d; material line %d)", n->object_line, n->material_line);
        fprintf(out, " at t = %.6g", n->t);
        print_vec(out, ", point ", n->point);
    }
    fputc('\n', out);
}

static void print_node(FILE *out, const prism_ray_tree *t, size_t i, int level)
{
    const prism_ray_node *n = prism_ray_tree_node(t, i);
    if (n->kind == PRISM_RAY_MEDIUM || n->kind == PRISM_RAY_PHOTON) {
        if (n->kind == PRISM_RAY_MEDIUM)
            print_medium(out, n, i, level);
        else
            print_photon(out, n, i, level);
        print_children(out, t, i, level);
        return;
    }
    indent(out, level);
    fprintf(out, "#%zu %s", i, prism_ray_kind_name(n->kind));
    if (n->wavelength > 0)
        fprintf(out, " at %.1f nm", n->wavelength);
    if (n->kind == PRISM_RAY_SHADOW)
        fprintf(out, " to light %d", n->light);
    else if (n->kind != PRISM_RAY_EYE)
        print_value(out, ", factor ", n->factor);
    print_value(out, ", weight ", n->weight);
    fputc('\n', out);

    indent(out, level + 1);
    print_vec(out, "from ", n->origin);
    print_vec(out, " dir ", n->direction);
    fputc('\n', out);

    indent(out, level + 1);
    if (!n->hit && n->kind == PRISM_RAY_SHADOW) {
        fprintf(out, "reaches the light unobstructed");
        if (isfinite(n->t))
            fprintf(out, " (distance %.6g)", n->t);
    } else if (!n->hit) {
        fputs("misses everything: sees the background", out);
    } else {
        fprintf(out, "%s %s #%d", n->kind == PRISM_RAY_SHADOW ? "meets" : "hits", n->object_kind, n->object);
        if (n->object_line)
            fprintf(out, " (line %d; material line %d)", n->object_line, n->material_line);
        fprintf(out, " at t = %.6g, %s", n->t, n->entering ? "from outside" : "from inside");
        fputc('\n', out);
        indent(out, level + 1);
        print_vec(out, "point ", n->point);
        print_vec(out, " Ng ", n->geometric_normal);
        print_vec(out, " N ", n->shading_normal);
    }
    fputc('\n', out);

    if (n->kind == PRISM_RAY_SHADOW) {
        indent(out, level + 1);
        print_value(out, "transmittance ", n->transmittance);
        fprintf(out, ", N.L %.4f, R.V %.4f, attenuation %.4g\n", n->n_dot_l, n->r_dot_v, n->attenuation);
        indent(out, level + 1);
        print_value(out, "diffuse ", n->diffuse);
        print_value(out, ", specular ", n->specular);
        fputc('\n', out);
    } else if (n->hit) {
        indent(out, level + 1);
        print_value(out, "emission ", n->emission);
        print_value(out, ", ambient ", n->ambient);
        fputc('\n', out);
        if (n->n1 > 0 && (maxc(n->fresnel_r) > 0 || maxc(n->fresnel_t) > 0)) {
            indent(out, level + 1);
            fprintf(out, "interface n1 %.6g -> n2 %.6g", n->n1, n->n2);
            print_value(out, ", R ", n->fresnel_r);
            print_value(out, ", T ", n->fresnel_t);
            if (n->tir)
                fputs(", total internal reflection", out);
            fputc('\n', out);
        }
    }
    if (n->medium_transmittance < 1 || maxc(n->inscatter) > 0) {
        indent(out, level + 1);
        fprintf(out, "through rain: transmittance %.6g", n->medium_transmittance);
        print_value(out, ", scattered in ", n->inscatter);
        fputc('\n', out);
    }
    indent(out, level + 1);
    print_value(out, "radiance ", n->radiance);
    print_value(out, ", contributes ", n->contribution);
    fputc('\n', out);
    print_children(out, t, i, level);
}

static void print_children(FILE *out, const prism_ray_tree *t, size_t i, int level)
{
    for (size_t c = i + 1; c < prism_ray_tree_count(t); c++)
        if (prism_ray_tree_node(t, c)->parent == (int)i)
            print_node(out, t, c, level + 1);
}

static void print_tree(FILE *out, const char *scene, const prism_ray_tree *t, const prism_render_options *opt, int x,
                       int y, int k)
{
    double c[3];
    prism_ray_tree_radiance(t, c);
    fprintf(out, "%s, pixel (%d, %d) of %dx%d, sample %d of %d: ", scene, x, y, opt->width, opt->height, k,
            prism_pixel_sample_count(opt));
    print_rgb(out, "colour ", c);
    fprintf(out, "\n%zu rays; each ray's contribution is what its own terms add to the colour.\n",
            prism_ray_tree_count(t));
    if (prism_ray_tree_truncated(t))
        fputs("(the tree is truncated: it has more rays than the recorder keeps)\n", out);
    for (size_t i = 0; i < prism_ray_tree_count(t); i++)
        if (prism_ray_tree_node(t, i)->parent < 0)
            print_node(out, t, i, 0);
}

static const char trace_pixel_details[] =
    "X counts from the left, Y from the top, as in the image. The tree is the one\n"
    "'prism render' traces for that pixel with the same options; its rays'\n"
    "contributions sum to the sample's colour. --json writes the schema of\n"
    "docs/inspector.md.\n";

int cmd_trace_pixel(int argc, char **argv)
{
    inspect_options io;
    inspect_options_default(&io);
    int sample = 0, json = 0;
    const cli_option options[] = {
        INSPECT_RENDER_OPTIONS(io),
        CLI_INT("sample", 'k', "K", &sample, 0, 65535, "which of the pixel's samples (default 0)"),
        CLI_FLAG("json", 0, &json, "JSON instead of text (docs/inspector.md)"),
        CLI_END,
    };
    const cli_command cmd = {"trace-pixel", "SCENE X Y", "Prints the ray tree of one pixel sample: why it has its colour.",
                             trace_pixel_details, options, 3, 3};
    int first;
    int status = cli_parse(&cmd, argc, argv, &first);
    if (status != CLI_CONTINUE)
        return status;
    const char *scene_path = argv[first];
    int x, y;
    char *end;
    long lx = strtol(argv[first + 1], &end, 10);
    if (*end || end == argv[first + 1] || lx < 0 || lx > 65535)
        return cli_usage_error(&cmd, "X wants a pixel column 0..65535, not '%s'", argv[first + 1]);
    long ly = strtol(argv[first + 2], &end, 10);
    if (*end || end == argv[first + 2] || ly < 0 || ly > 65535)
        return cli_usage_error(&cmd, "Y wants a pixel row 0..65535, not '%s'", argv[first + 2]);
    x = (int)lx, y = (int)ly;

    prism_error err = {0};
    prism_scene *scene = NULL;
    prism_status st = inspect_load_scene(scene_path, &io, &scene, &err);
    if (st != PRISM_OK) {
        prism_scene_free(scene);
        cli_report(&err);
        return cli_exit_status(st, 0);
    }
    prism_render_options opt;
    if ((status = inspect_render_options(scene, &io, &opt)) != 0) {
        prism_scene_free(scene);
        return status;
    }
    if (x >= opt.width || y >= opt.height) {
        prism_scene_free(scene);
        return cli_usage_error(&cmd, "pixel (%d, %d) is outside the %dx%d image", x, y, opt.width, opt.height);
    }
    int n = prism_pixel_sample_count(&opt);
    if (sample >= n) {
        prism_scene_free(scene);
        return cli_usage_error(&cmd, "--sample %d: the pixel has samples 0..%d at these options", sample, n - 1);
    }
    prism_ray_tree *tree = NULL;
    st = prism_trace_pixel(scene, &opt, x, y, sample, &tree, &err);
    if (st != PRISM_OK) {
        prism_scene_free(scene);
        cli_report(&err);
        return cli_exit_status(st, 0);
    }
    int rc = CLI_EXIT_OK;
    if (json) {
        cJSON *j = ray_tree_json(tree, &opt, x, y, sample);
        char *text = j ? cJSON_Print(j) : NULL;
        if (!text) {
            cli_error("out of memory for the JSON of %zu rays", prism_ray_tree_count(tree));
            rc = CLI_EXIT_FAILURE;
        } else {
            fputs(text, stdout);
            fputc('\n', stdout);
        }
        free(text);
        cJSON_Delete(j);
    } else {
        print_tree(stdout, scene_path, tree, &opt, x, y, sample);
    }
    if (fflush(stdout) != 0 || ferror(stdout)) {
        cli_error("cannot write the tree to standard output");
        rc = CLI_EXIT_FAILURE;
    }
    prism_ray_tree_free(tree);
    prism_scene_free(scene);
    return rc;
}

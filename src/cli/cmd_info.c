/* cmd_info.c - `prism info`: what a scene holds and what rendering it will
 * cost, or a mesh's size and the statistics of its BVH (nodes, depth, SAH
 * cost, memory, references added by spatial splits). A client of prism.h
 * only.
 *
 * The cost is measured, not guessed: the ray trees of pixel samples spread
 * evenly over the frame (prism_trace_pixel, the render's own paths) are
 * counted by kind and scaled to every sample of the image. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

#include <cjson/cJSON.h>

#include "cli.h"
#include "commands.h"
#include "output.h"
#include "prism.h"

static int is_mesh_path(const char *path)
{
    size_t n = strlen(path);
    return n > 4 && (!strcasecmp(path + n - 4, ".ply") || !strcasecmp(path + n - 4, ".obj"));
}

static int mesh_info(const char *path, int spatial)
{
    prism_error err;
    memset(&err, 0, sizeof err);
    prism_mesh *mesh = NULL;
    prism_accel *accel = NULL;
    prism_status st = prism_mesh_load(path, &mesh, &err);
    if (st == PRISM_OK) {
        prism_bvh_options bo = {spatial, 0};
        st = prism_accel_build(mesh, &bo, &accel, &err);
    }
    if (st != PRISM_OK) {
        cli_report(&err);
        prism_mesh_free(mesh);
        return cli_exit_status(st, 0);
    }
    prism_accel_stats s;
    prism_accel_get_stats(accel, &s);
    size_t nt = s.n_triangles;
    printf("mesh:            %s\n", path);
    printf("triangles:       %zu\n", nt);
    printf("vertices:        %zu\n", prism_mesh_vertex_count(mesh));
    printf("bvh nodes:       %zu (inner nodes, 4 or 8 children)\n", s.n_nodes);
    printf("bvh leaves:      %zu\n", s.n_leaves);
    printf("bvh depth:       %d\n", s.max_depth);
    printf("sah cost:        %.3f\n", s.sah_cost);
    printf("bytes:           %zu (%.1f per triangle)\n", s.bytes, nt ? (double)s.bytes / (double)nt : 0.0);
    printf("references:      %zu (%zu added by spatial splits)\n", s.n_references,
           s.n_references > nt ? s.n_references - nt : (size_t)0);
    prism_accel_free(accel);
    prism_mesh_free(mesh);
    return 0;
}

/* Rays a render traces, by kind, estimated from sampled ray trees. */
enum { COST_EYE, COST_SHADOW, COST_REFLECTED, COST_REFRACTED, COST_TIR, COST_KINDS };
static const char *const cost_names[COST_KINDS] = {"eye", "shadow", "reflected", "refracted", "tir"};

typedef struct {
    double rays[COST_KINDS]; /* for the whole image */
    double total;
    size_t samples;          /* ray trees traced for the estimate */
    size_t truncated;        /* of them, trees past the recorder's limit (more rays than counted) */
    long long image_samples; /* width x height x samples per pixel */
} render_cost;

/* At most 64 x 48 samples, evenly over the frame (pixel centres of a coarse
 * grid), each pixel's sample index cycling through the strata. */
static prism_status estimate_cost(const prism_scene *scene, const prism_render_options *opt, render_cost *c,
                                  prism_error *err)
{
    memset(c, 0, sizeof *c);
    int spp = prism_pixel_sample_count(opt);
    int nx = opt->width < 64 ? opt->width : 64, ny = opt->height < 48 ? opt->height : 48;
    double counted[COST_KINDS] = {0};
    for (int j = 0; j < ny; j++)
        for (int i = 0; i < nx; i++) {
            int x = (int)((i + 0.5) * opt->width / nx), y = (int)((j + 0.5) * opt->height / ny);
            prism_ray_tree *tree = NULL;
            prism_status st = prism_trace_pixel(scene, opt, x, y, (int)(c->samples % (size_t)spp), &tree, err);
            if (st != PRISM_OK)
                return st;
            size_t n = prism_ray_tree_count(tree);
            /* Medium nodes are stretches of their parent ray, not rays of their own. */
            for (size_t k = 0; k < n; k++)
                switch (prism_ray_tree_node(tree, k)->kind) {
                case PRISM_RAY_EYE: counted[COST_EYE]++; break;
                case PRISM_RAY_SHADOW: counted[COST_SHADOW]++; break;
                case PRISM_RAY_REFLECTED: counted[COST_REFLECTED]++; break;
                case PRISM_RAY_REFRACTED: counted[COST_REFRACTED]++; break;
                case PRISM_RAY_TIR: counted[COST_TIR]++; break;
                default: break;
                }
            c->truncated += prism_ray_tree_truncated(tree) != 0;
            prism_ray_tree_free(tree);
            c->samples++;
        }
    c->image_samples = (long long)opt->width * opt->height * spp;
    double scale = (double)c->image_samples / (double)c->samples;
    for (int k = 0; k < COST_KINDS; k++) {
        c->rays[k] = counted[k] * scale;
        c->total += c->rays[k];
    }
    return PRISM_OK;
}

/* "1.23 M", "456 k", "789": a count in words of its size. */
static const char *count_words(double n, char *buf, size_t size)
{
    if (n >= 1e9)
        snprintf(buf, size, "%.2f G", n / 1e9);
    else if (n >= 1e6)
        snprintf(buf, size, "%.2f M", n / 1e6);
    else if (n >= 1e4)
        snprintf(buf, size, "%.0f k", n / 1e3);
    else
        snprintf(buf, size, "%.0f", n);
    return buf;
}

static const char *bytes_words(double n, char *buf, size_t size)
{
    if (n >= 1 << 30)
        snprintf(buf, size, "%.1f GiB", n / (1 << 30));
    else if (n >= 1 << 20)
        snprintf(buf, size, "%.1f MiB", n / (1 << 20));
    else if (n >= 1 << 10)
        snprintf(buf, size, "%.1f KiB", n / (1 << 10));
    else
        snprintf(buf, size, "%.0f bytes", n);
    return buf;
}

typedef struct {
    const char *path;
    prism_scene_info si;
    prism_render_options opt;
    render_cost cost;
    size_t primitives, limit;
} scene_report;

static void print_text(const scene_report *r)
{
    const prism_scene_info *s = &r->si;
    char a[32], b[32], list[512];
    printf("scene:        %s\n", r->path);
    size_t used = 0;
    list[0] = 0;
    for (int k = 0; k < PRISM_MAX_OBJECT_KINDS; k++)
        if (s->n_by_kind[k]) {
            int n = snprintf(list + used, sizeof list - used, "%s%zu %s", used ? ", " : "", s->n_by_kind[k],
                             prism_object_kind_name(k));
            if (n > 0 && (size_t)n < sizeof list - used)
                used += (size_t)n;
        }
    printf("objects:      %zu%s%s%s\n", s->n_objects, used ? " (" : "", list, used ? ")" : "");
    printf("triangles:    %zu\n", s->n_triangles);
    printf("primitives:   %zu (shapes, and the triangles of meshes)\n", r->primitives);
    static const char *const light_kinds[] = {"point", "directional", "spot", "beam", "area"};
    size_t by_light[5] = {s->n_point_lights, s->n_directional_lights, s->n_spot_lights, s->n_beam_lights,
                          s->n_area_lights};
    used = 0;
    list[0] = 0;
    for (int k = 0; k < 5; k++)
        if (by_light[k]) {
            int n = snprintf(list + used, sizeof list - used, "%s%zu %s", used ? ", " : "", by_light[k],
                             light_kinds[k]);
            if (n > 0 && (size_t)n < sizeof list - used)
                used += (size_t)n;
        }
    printf("lights:       %zu%s%s%s%s%s\n", s->n_lights, used ? " (" : "", list, used ? ")" : "",
           s->has_ambient ? ", ambient light" : "", s->has_emission ? ", emissive surfaces" : "");
    printf("materials:    %zu\n", s->n_materials);
    printf("textures:     %zu%s\n", s->n_textures, s->has_cubemap ? " (with a cube map)" : "");
    printf("memory:       %s of textures and %s of meshes decoded (limit %s)\n",
           bytes_words((double)s->texture_bytes, a, sizeof a), bytes_words((double)s->mesh_bytes, b, sizeof b),
           bytes_words((double)r->limit, list, sizeof list));
    if (s->bounds_lo[0] <= s->bounds_hi[0])
        printf("bounds:       (%g, %g, %g) .. (%g, %g, %g)", s->bounds_lo[0], s->bounds_lo[1], s->bounds_lo[2],
               s->bounds_hi[0], s->bounds_hi[1], s->bounds_hi[2]);
    else
        printf("bounds:       none");
    if (s->n_unbounded)
        printf(", and %zu unbounded object%s (planes)", s->n_unbounded, s->n_unbounded == 1 ? "" : "s");
    printf("\n");
    printf("camera:       eye (%g, %g, %g), looking (%g, %g, %g), up (%g, %g, %g), fov %.4g deg\n", s->eye[0],
           s->eye[1], s->eye[2], s->look[0], s->look[1], s->look[2], s->up[0], s->up[1], s->up[2], s->fov_deg);
    int spp = prism_pixel_sample_count(&r->opt);
    printf("image:        %d x %d, %d sample%s per pixel, depth %d\n", r->opt.width, r->opt.height, spp,
           spp == 1 ? "" : "s", r->opt.max_depth);
    const render_cost *c = &r->cost;
    printf("render cost:  %s rays:", count_words(c->total, a, sizeof a));
    for (int k = 0; k < COST_KINDS; k++)
        if (c->rays[k] > 0 || k < 2)
            printf("%s %s %s", k ? "," : "", count_words(c->rays[k], a, sizeof a), cost_names[k]);
    printf("\n              (%.1f per sample; measured on %zu sampled paths", c->total / (double)c->image_samples,
           c->samples);
    if (c->truncated)
        printf(", %zu of them longer than recorded", c->truncated);
    printf(")\n");
}

static int print_json(const scene_report *r)
{
    const prism_scene_info *s = &r->si;
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "scene", r->path);
    cJSON *objects = cJSON_AddObjectToObject(j, "objects");
    cJSON_AddNumberToObject(objects, "total", (double)s->n_objects);
    for (int k = 0; k < PRISM_MAX_OBJECT_KINDS; k++)
        if (s->n_by_kind[k])
            cJSON_AddNumberToObject(objects, prism_object_kind_name(k), (double)s->n_by_kind[k]);
    cJSON_AddNumberToObject(j, "triangles", (double)s->n_triangles);
    cJSON_AddNumberToObject(j, "primitives", (double)r->primitives);
    cJSON *lights = cJSON_AddObjectToObject(j, "lights");
    cJSON_AddNumberToObject(lights, "total", (double)s->n_lights);
    cJSON_AddNumberToObject(lights, "point", (double)s->n_point_lights);
    cJSON_AddNumberToObject(lights, "directional", (double)s->n_directional_lights);
    cJSON_AddNumberToObject(lights, "spot", (double)s->n_spot_lights);
    cJSON_AddNumberToObject(lights, "beam", (double)s->n_beam_lights);
    cJSON_AddNumberToObject(lights, "area", (double)s->n_area_lights);
    cJSON_AddBoolToObject(lights, "ambient", s->has_ambient);
    cJSON_AddBoolToObject(lights, "emission", s->has_emission);
    cJSON_AddNumberToObject(j, "materials", (double)s->n_materials);
    cJSON_AddNumberToObject(j, "textures", (double)s->n_textures);
    cJSON_AddBoolToObject(j, "cubemap", s->has_cubemap);
    cJSON *mem = cJSON_AddObjectToObject(j, "memory");
    cJSON_AddNumberToObject(mem, "texture_bytes", (double)s->texture_bytes);
    cJSON_AddNumberToObject(mem, "mesh_bytes", (double)s->mesh_bytes);
    cJSON_AddNumberToObject(mem, "limit_bytes", (double)r->limit);
    cJSON *bounds = cJSON_AddObjectToObject(j, "bounds");
    if (s->bounds_lo[0] <= s->bounds_hi[0]) {
        cJSON_AddItemToObject(bounds, "min", cJSON_CreateDoubleArray(s->bounds_lo, 3));
        cJSON_AddItemToObject(bounds, "max", cJSON_CreateDoubleArray(s->bounds_hi, 3));
    }
    cJSON_AddNumberToObject(bounds, "unbounded", (double)s->n_unbounded);
    cJSON *cam = cJSON_AddObjectToObject(j, "camera");
    cJSON_AddItemToObject(cam, "eye", cJSON_CreateDoubleArray(s->eye, 3));
    cJSON_AddItemToObject(cam, "look", cJSON_CreateDoubleArray(s->look, 3));
    cJSON_AddItemToObject(cam, "up", cJSON_CreateDoubleArray(s->up, 3));
    cJSON_AddNumberToObject(cam, "fov_deg", s->fov_deg);
    cJSON_AddNumberToObject(cam, "aspect", s->aspect);
    cJSON *image = cJSON_AddObjectToObject(j, "image");
    cJSON_AddNumberToObject(image, "width", r->opt.width);
    cJSON_AddNumberToObject(image, "height", r->opt.height);
    cJSON_AddNumberToObject(image, "spp", prism_pixel_sample_count(&r->opt));
    cJSON_AddNumberToObject(image, "depth", r->opt.max_depth);
    cJSON *cost = cJSON_AddObjectToObject(j, "cost");
    cJSON_AddNumberToObject(cost, "rays", floor(r->cost.total + 0.5));
    for (int k = 0; k < COST_KINDS; k++)
        cJSON_AddNumberToObject(cost, cost_names[k], floor(r->cost.rays[k] + 0.5));
    cJSON_AddNumberToObject(cost, "samples", (double)r->cost.image_samples);
    cJSON_AddNumberToObject(cost, "sampled_paths", (double)r->cost.samples);
    cJSON_AddNumberToObject(cost, "truncated_paths", (double)r->cost.truncated);
    char *text = cJSON_Print(j);
    cJSON_Delete(j);
    if (!text) {
        cli_error("out of memory");
        return CLI_EXIT_FAILURE;
    }
    puts(text);
    cJSON_free(text);
    return 0;
}

static const char info_details[] =
    "For a .ray scene (or - for one on standard input): its objects by kind,\n"
    "triangles, lights by kind, materials, textures, decoded memory, bounds,\n"
    "camera, the image size a render would have (as 'prism render' derives it)\n"
    "and what the render will cost: the rays it traces by kind, measured on up to\n"
    "64 x 48 paths spread over the frame and scaled to every sample (caustic\n"
    "photons not included). For a mesh (.ply, .obj): its size and its BVH.\n";

int cmd_info(int argc, char **argv)
{
    int spatial = 0, json = 0, width = 0, height = 0;
    size_t memory_limit = 0;
    prism_render_options opt;
    prism_render_options_default(&opt);
    const cli_option options[] = {
        CLI_FLAG("json", 0, &json, "print the scene's description as JSON"),
        CLI_INT("width", 'w', "W", &width, 1, 65536, "image width of the render to cost (as prism render)"),
        CLI_INT("height", 'H', "H", &height, 1, 65536, "image height of the render to cost"),
        CLI_INT("spp", 's', "N", &opt.spp, 1, 65536, "samples per pixel of the render to cost (default 1)"),
        CLI_INT("depth", 'd', "N", &opt.max_depth, 0, 64, "recursion limit of the render to cost (default 5)"),
        CLI_CUSTOM("memory-limit", 0, "SIZE", &memory_limit, cli_parse_size,
                   "budget for decoded textures and meshes together (default 4G)"),
        CLI_FLAG("spatial-splits", 0, &spatial, "meshes: build an SBVH (split references of straddling triangles)"),
        CLI_END,
    };
    const cli_command cmd = {"info", "SCENE|MESH",
                             "Describes a scene (objects, lights, bounds, camera, what a render costs) or a mesh "
                             "(its size and BVH).",
                             info_details, options, 1, 1};
    int first;
    int status = cli_parse(&cmd, argc, argv, &first);
    if (status != CLI_CONTINUE)
        return status;
    const char *path = argv[first];
    prism_set_memory_limit(memory_limit);
    if (is_mesh_path(path)) {
        if (json)
            return cli_usage_error(&cmd, "--json describes scenes; for a mesh's BVH leave it out");
        return mesh_info(path, spatial);
    }
    prism_error err;
    memset(&err, 0, sizeof err);
    prism_scene *scene = NULL;
    prism_status st = !strcmp(path, "-") ? output_load_stdin_scene(&scene, &err) : prism_scene_load(path, &scene, &err);
    if (st != PRISM_OK) {
        cli_report(&err);
        return cli_exit_status(st, 0);
    }
    scene_report r;
    memset(&r, 0, sizeof r);
    r.path = !strcmp(path, "-") ? "<stdin>" : path;
    prism_scene_get_info(scene, &r.si);
    r.limit = prism_memory_limit();
    size_t mesh_objects = 0;
    for (int k = 0; k < PRISM_MAX_OBJECT_KINDS; k++)
        if (!strcmp(prism_object_kind_name(k), "mesh"))
            mesh_objects += r.si.n_by_kind[k];
    r.primitives = r.si.n_objects - mesh_objects + r.si.n_triangles;
    if ((status = output_image_size(scene, 0, &width, &height)) != 0) {
        prism_scene_free(scene);
        return status;
    }
    opt.width = width;
    opt.height = height;
    r.opt = opt;
    st = estimate_cost(scene, &opt, &r.cost, &err);
    prism_scene_free(scene);
    if (st != PRISM_OK) {
        cli_report(&err);
        return cli_exit_status(st, 0);
    }
    if (json)
        return print_json(&r);
    print_text(&r);
    return 0;
}

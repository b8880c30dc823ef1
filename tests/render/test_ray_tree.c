/* test_ray_tree.c - the inspector's ray trees (prism_trace_pixel):
 *  - the sum rule: on every scene in scenes/ and every course scene in
 *    ../shared, at several pixels and with several option sets (default,
 *    --compat, 4 spp at depth 3, --spectral), the rays' contributions add
 *    up to the sample's colour within 1e-6, and the samples' mean is the
 *    pixel prism_render writes for that pixel's region;
 *  - a pixel looking through a glass sphere at a mirror has the chain
 *    eye -> refracted -> refracted -> reflected, with Snell's indices, a
 *    Fresnel split that sums to one, and the scene file's lines;
 *  - a ray inside glass hitting its surface beyond the critical angle is
 *    recorded as total internal reflection with R = 1;
 *  - rain: each rain box a ray crosses is a medium node on the ray, whose
 *    single scattering is its contribution, and the sum rule holds (one and
 *    two boxes, scenes/rainbow.ray);
 *  - caustics (scenes/caustic.ray, scenes/newton.ray): with photon mapping on,
 *    the trees' mean is the pixel of a whole prism_render within 1e-6; the
 *    photon gather's value is what it contributes; the photons of its last
 *    pass traced again and found within its radius are as many as the gather
 *    found, and each path shown runs from the light through mirrors or glass
 *    to a point within the radius. */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "prism.h"

static double max3(const double a[3]) { return fmax(fabs(a[0]), fmax(fabs(a[1]), fabs(a[2]))); }

typedef struct {
    const char *name;
    int compat, spp, depth, spectral, n_wavelengths;
} option_set;

static const option_set option_sets[] = {
    {"default", 0, 1, 5, 0, 16},
    {"compat", 1, 1, 5, 0, 16},
    {"spp4-depth3", 0, 4, 3, 0, 16},
    {"spectral", 0, 1, 4, 1, 4},
};

enum { W = 40, H = 30 };

static int n_checked;

/* The sum rule at pixel (x, y) of s with options o; returns 0 when it
 * holds, printing the first difference otherwise. */
static int check_pixel_size(const char *label, const prism_scene *s, const option_set *o, int x, int y, int w, int h)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.spp = o->spp, opt.max_depth = o->depth, opt.compat = o->compat;
    opt.spectral = o->spectral, opt.n_wavelengths = o->n_wavelengths, opt.n_threads = 1;
    opt.region[0] = x, opt.region[1] = y, opt.region[2] = x + 1, opt.region[3] = y + 1;
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
    int n = prism_pixel_sample_count(&opt);
    double mean[3] = {0, 0, 0};
    int bad = 0;
    for (int k = 0; k < n; k++) {
        prism_ray_tree *t = NULL;
        assert_int_equal(prism_trace_pixel(s, &opt, x, y, k, &t, &err), PRISM_OK);
        assert_false(prism_ray_tree_truncated(t));
        double c[3], sum[3] = {0, 0, 0};
        prism_ray_tree_radiance(t, c);
        size_t count = prism_ray_tree_count(t);
        assert_true(count >= 1);
        assert_int_equal(prism_ray_tree_node(t, 0)->kind, PRISM_RAY_EYE);
        for (size_t i = 0; i < count; i++) {
            const prism_ray_node *nd = prism_ray_tree_node(t, i);
            assert_true(nd->parent < (int)i); /* parents come first */
            for (int ch = 0; ch < 3; ch++)
                sum[ch] += nd->contribution[ch];
        }
        for (int ch = 0; ch < 3; ch++) {
            if (!(fabs(sum[ch] - c[ch]) <= 1e-6 * fmax(1, fabs(c[ch])))) {
                fprintf(stderr, "%s %s (%d,%d) sample %d channel %d: contributions sum to %.9g, sample is %.9g\n",
                        label, o->name, x, y, k, ch, sum[ch], c[ch]);
                bad = 1;
            }
            mean[ch] += c[ch] / n;
        }
        prism_ray_tree_free(t);
    }
    for (int ch = 0; ch < 3; ch++) {
        double film = mean[ch] > 0 ? (mean[ch] < 3.4e38 ? mean[ch] : 3.4e38) : 0;
        if (!(fabs(film - img->pixels[ch]) <= 1e-6 * fmax(1, fabs(film)))) {
            fprintf(stderr, "%s %s (%d,%d) channel %d: trees give %.9g, render %.9g\n", label, o->name, x, y, ch, film,
                    (double)img->pixels[ch]);
            bad = 1;
        }
    }
    prism_image_free(img);
    n_checked++;
    return bad;
}

static int check_pixel(const char *label, const prism_scene *s, const option_set *o, int x, int y)
{
    return check_pixel_size(label, s, o, x, y, W, H);
}

/* Pixels spread over the image: its centre and a 3x3 lattice. */
static const int pixels[][2] = {{20, 15}, {6, 5}, {20, 5}, {33, 5}, {6, 15}, {33, 15}, {6, 25}, {20, 25}, {33, 25}};

static int check_scene(const char *path)
{
    prism_scene *s = NULL;
    prism_error err = {0};
    prism_status st = path ? prism_scene_load(path, &s, &err) : prism_scene_create_default(&s, &err);
    if (st != PRISM_OK) {
        prism_scene_free(s);
        return 0; /* scenes that need what this machine lacks are not this test's business */
    }
    const char *label = path ? path : "built-in";
    int bad = 0;
    for (size_t o = 0; o < sizeof option_sets / sizeof option_sets[0]; o++)
        for (size_t p = 0; p < sizeof pixels / sizeof pixels[0]; p++)
            bad |= check_pixel(label, s, &option_sets[o], pixels[p][0], pixels[p][1]);
    prism_scene_free(s);
    return bad;
}

static int is_ray_file(const char *name)
{
    size_t n = strlen(name);
    return n > 4 && strcmp(name + n - 4, ".ray") == 0;
}

static int check_dir(const char *dir, int recurse)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    int bad = 0;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.')
            continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        struct stat sb;
        if (stat(path, &sb) != 0)
            continue;
        if (S_ISDIR(sb.st_mode) && recurse)
            bad |= check_dir(path, 1);
        else if (S_ISREG(sb.st_mode) && is_ray_file(e->d_name) && strcmp(e->d_name, "rainbow.ray") != 0)
            bad |= check_scene(path);
    }
    closedir(d);
    return bad;
}

static void test_sum_rule_on_every_scene(void **state)
{
    (void)state;
    int bad = check_scene(NULL);
    bad |= check_dir(PRISM_SOURCE_DIR "/scenes", 0);
    int own = n_checked;
    struct stat sb;
    if (stat(PRISM_SHARED_DIR "/scenes/sbt/scenes", &sb) == 0)
        bad |= check_dir(PRISM_SHARED_DIR "/scenes/sbt/scenes", 1);
    else
        fprintf(stderr, "note: %s absent, the course scenes are skipped\n", PRISM_SHARED_DIR "/scenes/sbt/scenes");
    fprintf(stderr, "sum rule checked at %d pixel/option pairs (%d on Prism's own scenes)\n", n_checked, own);
    assert_true(own >= 3 * 4 * 9);
    assert_false(bad);
}

/* A scene file in a temp dir; returns its path (static). */
static const char *write_scene(const char *text)
{
    static char path[256];
    snprintf(path, sizeof path, "/tmp/prism_test_ray_tree_%ld.ray", (long)getpid());
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs(text, fp);
    fclose(fp);
    return path;
}

/* The camera looks down -z through a glass sphere (line 9) at a mirror
 * sphere (line 13) behind it. */
static const char glass_mirror_scene[] =
    "SBT-raytracer 1.0\n"                                                       /* 1 */
    "camera { position = (0, 0, 0); viewdir = (0, 0, -1); updir = (0, 1, 0);\n" /* 2 */
    "  fov = 30; aspectratio = 1; }\n"                                          /* 3 */
    "point_light { position = (0, 10, 0); color = (1, 1, 1);\n"                 /* 4 */
    "  constant_attenuation_coeff = 1; linear_attenuation_coeff = 0;\n"         /* 5 */
    "  quadratic_attenuation_coeff = 0; }\n"                                    /* 6 */
    "ambient_light { color = (0.1, 0.1, 0.1); }\n"                              /* 7 */
    "translate(0, 0, -4,\n"                                                     /* 8 */
    "  sphere { material = { transmissive = (1, 1, 1); index = 1.5;\n"          /* 9 */
    "    fresnel = exact; specular = (0.5, 0.5, 0.5); shininess = 50; }\n"      /* 10 */
    "  });\n"                                                                   /* 11 */
    "translate(0, 0, -10, scale(2,\n"                                           /* 12 */
    "  sphere { material = { reflective = (0.9, 0.9, 0.9);\n"                   /* 13 */
    "    diffuse = (0.2, 0.2, 0.2); } }));\n";                                  /* 14 */

static const prism_ray_node *heaviest_child(const prism_ray_tree *t, int parent)
{
    const prism_ray_node *best = NULL;
    for (size_t i = 0; i < prism_ray_tree_count(t); i++) {
        const prism_ray_node *n = prism_ray_tree_node(t, i);
        if (n->parent == parent && n->kind != PRISM_RAY_SHADOW && (!best || max3(n->factor) > max3(best->factor)))
            best = n;
    }
    return best;
}

static int index_of(const prism_ray_tree *t, const prism_ray_node *n)
{
    return (int)(n - prism_ray_tree_node(t, 0));
}

static void test_glass_in_front_of_a_mirror(void **state)
{
    (void)state;
    const char *path = write_scene(glass_mirror_scene);
    prism_scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(prism_scene_load(path, &s, &err), PRISM_OK);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 41, opt.height = 41, opt.max_depth = 6;
    prism_ray_tree *t = NULL;
    /* Just off the axis, so that the path is not exactly retro-reflected. */
    assert_int_equal(prism_trace_pixel(s, &opt, 21, 20, 0, &t, &err), PRISM_OK);
    const prism_ray_node *eye = prism_ray_tree_node(t, 0);
    assert_int_equal(eye->kind, PRISM_RAY_EYE);
    assert_true(eye->hit);
    assert_int_equal(eye->object, 0);
    assert_string_equal(eye->object_kind, "sphere");
    assert_int_equal(eye->object_line, 9);
    assert_int_equal(eye->material_line, 9);
    assert_true(eye->entering);
    assert_true(fabs(eye->t - 3) < 0.01); /* the sphere's front at z = -3 */
    assert_true(fabs(eye->n1 - 1) < 1e-12 && fabs(eye->n2 - 1.5) < 1e-12);
    /* exact Fresnel on clear glass: R + T = 1, R near normal incidence about 4% */
    assert_true(fabs(eye->fresnel_r[0] + eye->fresnel_t[0] - 1) < 1e-12);
    assert_true(eye->fresnel_r[0] > 0.03 && eye->fresnel_r[0] < 0.05);
    /* Snell at the entry: n1 sin(i) = n2 sin(t) */
    const prism_ray_node *in = heaviest_child(t, 0);
    assert_non_null(in);
    assert_int_equal(in->kind, PRISM_RAY_REFRACTED);
    const double *N = eye->shading_normal, *d0 = eye->direction, *d1 = in->direction;
    double ci = -(N[0] * d0[0] + N[1] * d0[1] + N[2] * d0[2]), ct = -(N[0] * d1[0] + N[1] * d1[1] + N[2] * d1[2]);
    assert_true(fabs(sqrt(1 - ci * ci) - 1.5 * sqrt(1 - ct * ct)) < 1e-9);
    assert_true(in->hit && in->object == 0 && !in->entering);
    assert_true(fabs(in->n1 - 1.5) < 1e-12 && fabs(in->n2 - 1) < 1e-12);
    const prism_ray_node *out = heaviest_child(t, index_of(t, in));
    assert_non_null(out);
    assert_int_equal(out->kind, PRISM_RAY_REFRACTED);
    assert_true(out->hit && out->object == 1 && out->entering);
    assert_int_equal(out->object_line, 13);
    const prism_ray_node *mirror = heaviest_child(t, index_of(t, out));
    assert_non_null(mirror);
    assert_int_equal(mirror->kind, PRISM_RAY_REFLECTED);
    assert_true(fabs(mirror->factor[0] - 0.9) < 1e-12); /* the mirror's kr */
    /* the mirror's hit casts a shadow ray to the light, blocked by nothing */
    int found_shadow = 0;
    for (size_t i = 0; i < prism_ray_tree_count(t); i++) {
        const prism_ray_node *n = prism_ray_tree_node(t, i);
        if (n->kind == PRISM_RAY_SHADOW && n->parent == index_of(t, out)) {
            found_shadow = 1;
            assert_int_equal(n->light, 0);
            assert_true(n->n_dot_l > 0);
        }
    }
    assert_true(found_shadow);
    prism_ray_tree_free(t);
    prism_scene_free(s);
    unlink(path);
}

/* From inside a glass sphere, a ray meeting the surface at 60 degrees
 * (beyond the critical angle asin(1/1.5) = 41.8) is totally reflected. */
static void test_total_internal_reflection_is_recorded(void **state)
{
    (void)state;
    /* The camera sits inside the sphere, off centre, looking across it. */
    const char *path = write_scene("SBT-raytracer 1.0\n"
                                   "camera { position = (0, 0.866, 0); viewdir = (1, 0, 0); updir = (0, 1, 0);\n"
                                   "  fov = 1; aspectratio = 1; }\n"
                                   "sphere { material = { transmissive = (1, 1, 1); index = 1.5; fresnel = exact; } }\n");
    prism_scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(prism_scene_load(path, &s, &err), PRISM_OK);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 1, opt.height = 1, opt.max_depth = 2;
    prism_ray_tree *t = NULL;
    assert_int_equal(prism_trace_pixel(s, &opt, 0, 0, 0, &t, &err), PRISM_OK);
    const prism_ray_node *eye = prism_ray_tree_node(t, 0);
    assert_true(eye->hit && !eye->entering && eye->tir);
    assert_true(fabs(eye->fresnel_r[0] - 1) < 1e-12 && eye->fresnel_t[0] == 0);
    const prism_ray_node *c = heaviest_child(t, 0);
    assert_non_null(c);
    assert_int_equal(c->kind, PRISM_RAY_TIR);
    for (size_t i = 0; i < prism_ray_tree_count(t); i++)
        assert_int_not_equal(prism_ray_tree_node(t, i)->kind, PRISM_RAY_REFRACTED);
    prism_ray_tree_free(t);
    prism_scene_free(s);
    unlink(path);
}

/* The course model's total internal reflection inside a mesh counts the
 * point's local shading a second time (docs/scene-format.md): a term of the
 * parent's sum that is neither its own nor a child's radiance. A glass cube
 * seen from just above its top face reflects totally off its far side, and
 * the reflected ray, which sees no back faces, meets the floor. */
static void test_course_mesh_tir_term_is_in_the_sum(void **state)
{
    (void)state;
    const char *path = write_scene(
        "SBT-raytracer 1.0\n"
        "camera { position = (0, 1.6, 5); viewdir = (0, -0.6, -5); updir = (0, 1, 0); fov = 40; aspectratio = 1; }\n"
        "point_light { position = (3, 6, 2); color = (1, 1, 1); }\n"
        "ambient_light { color = (0.3, 0.3, 0.3); }\n"
        "trimesh { points = ((-1,-1,-1), (1,-1,-1), (1,1,-1), (-1,1,-1), (-1,-1,1), (1,-1,1), (1,1,1), (-1,1,1));\n"
        "  faces = ((0,2,1), (0,3,2), (4,5,6), (4,6,7), (0,1,5), (0,5,4), (3,7,6), (3,6,2), (0,4,7), (0,7,3),\n"
        "           (1,2,6), (1,6,5));\n"
        "  material = { transmissive = (0.9, 0.9, 0.9); index = 1.5; diffuse = (0.3, 0.2, 0.1); ambient = (0.2, 0.2, 0.2);\n"
        "               specular = (0.4, 0.4, 0.4); shininess = 20; } }\n"
        "translate(0, -1.5, 0, rotate(1, 0, 0, -1.5707963, scale(20, 20, 1,\n"
        "  square { material = { diffuse = (0.5, 0.5, 0.5); ambient = (0.1, 0.1, 0.1); } })));\n");
    prism_scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(prism_scene_load(path, &s, &err), PRISM_OK);
    int bad = 0, mesh_tir = 0;
    for (int y = 0; y < 24; y += 2)
        for (int x = 0; x < 24; x += 2) {
            prism_render_options opt;
            prism_render_options_default(&opt);
            opt.width = 24, opt.height = 24, opt.max_depth = 6;
            prism_ray_tree *t = NULL;
            assert_int_equal(prism_trace_pixel(s, &opt, x, y, 0, &t, &err), PRISM_OK);
            for (size_t i = 0; i < prism_ray_tree_count(t); i++) {
                const prism_ray_node *n = prism_ray_tree_node(t, i);
                if (n->kind == PRISM_RAY_TIR && n->hit && !strcmp(prism_ray_tree_node(t, (size_t)n->parent)->object_kind, "mesh"))
                    mesh_tir++;
            }
            prism_ray_tree_free(t);
        }
    /* The sum rule against the render, on the same pixels. */
    for (int y = 0; y < 24; y += 2)
        for (int x = 0; x < 24; x += 2) {
            option_set os = {"course-mesh", 0, 1, 6, 0, 16};
            bad |= check_pixel_size(path, s, &os, x, y, 24, 24);
        }
    fprintf(stderr, "%d totally reflected rays inside the mesh hit something\n", mesh_tir);
    assert_true(mesh_tir > 0);
    assert_false(bad);
    prism_scene_free(s);
    unlink(path);
}

/* The medium nodes of t: each is a piece of its parent ray (same direction,
 * starting on it), e^-tau is its transmittance, its light is its
 * contribution weighted as its parent's radiance, and a ray's segments
 * carry all of its rain light. Returns how many there are. */
static int check_medium_nodes(const prism_ray_tree *t, int sunlit)
{
    int count = 0;
    size_t n = prism_ray_tree_count(t);
    for (size_t i = 0; i < n; i++) {
        const prism_ray_node *r = prism_ray_tree_node(t, i);
        double sum[3] = {0, 0, 0};
        int segments = 0;
        for (size_t j = i + 1; j < n; j++) {
            const prism_ray_node *m = prism_ray_tree_node(t, j);
            if (m->parent != (int)i || m->kind != PRISM_RAY_MEDIUM)
                continue;
            segments++;
            assert_true(r->kind != PRISM_RAY_SHADOW && r->kind != PRISM_RAY_MEDIUM);
            double along = 0;
            for (int k = 0; k < 3; k++) {
                assert_true(fabs(m->direction[k] - r->direction[k]) < 1e-12);
                along += (m->origin[k] - r->origin[k]) * r->direction[k];
            }
            for (int k = 0; k < 3; k++)
                assert_true(fabs(r->origin[k] + along * r->direction[k] - m->origin[k]) < 1e-6 * fmax(1, along));
            assert_true(along >= -1e-9 && m->t > 0);
            assert_true(!r->hit || along + m->t <= r->t * (1 + 1e-9) + 1e-9);
            assert_true(fabs(m->medium_transmittance - exp(-m->optical_depth)) < 1e-12);
            assert_true(m->medium_samples > 0 || !sunlit);
            for (int k = 0; k < 3; k++) {
                sum[k] += m->inscatter[k];
                double want = m->throughput[k] * m->inscatter[k];
                assert_true(fabs(m->contribution[k] - want) <= 1e-12 * fmax(1, fabs(want)));
            }
        }
        count += segments;
        if (segments)
            for (int k = 0; k < 3; k++)
                assert_true(fabs(sum[k] - r->inscatter[k]) <= 1e-9 * fmax(1, fabs(r->inscatter[k])));
        if (sunlit && segments)
            assert_true(max3(sum) > 0);
    }
    return count;
}

/* A scene from text (its file's path in *path). */
static prism_scene *load_text_scene(const char **path, const char *text)
{
    *path = write_scene(text);
    prism_scene *s = NULL;
    prism_error err = {0};
    if (prism_scene_load(*path, &s, &err) != PRISM_OK)
        fail_msg("%s:%d:%d: %s", err.file, err.line, err.col, err.msg);
    return s;
}

/* check_medium_nodes on sample 0 of pixel (x, y) at w x h and this depth. */
static int medium_nodes_at(const prism_scene *s, int w, int h, int depth, int x, int y, int sunlit)
{
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = w, opt.height = h, opt.max_depth = depth;
    prism_ray_tree *t = NULL;
    prism_error err = {0};
    assert_int_equal(prism_trace_pixel(s, &opt, x, y, 0, &t, &err), PRISM_OK);
    int n = check_medium_nodes(t, sunlit);
    prism_ray_tree_free(t);
    return n;
}

/* Rain (render/medium.h) between the camera and a floor: each segment in
 * air dims what lies behind it and adds the sunlight its drops scatter in. */
static void test_rain_segments_are_in_the_sum(void **state)
{
    (void)state;
    const char *path = NULL;
    prism_scene *s = load_text_scene(
        &path,
        "SBT-raytracer 1.0\n"
        "camera { position = (0, 1, 6); viewdir = (0, -0.2, -1); updir = (0, 1, 0); fov = 50; aspectratio = 1; }\n"
        "directional_light { direction = (0.3, -0.5, -1); color = (1, 1, 1); }\n"
        "rain { min = (-20, -1, -20); max = (20, 10, 4); optical_depth = 0.4; index = 1.333; }\n"
        "translate(0, 0, -2, sphere { material = { diffuse = (0.6, 0.6, 0.6); reflective = (0.3, 0.3, 0.3); } });\n"
        "translate(0, -1, 0, rotate(1, 0, 0, -1.5707963, scale(40, 40, 1,\n"
        "  square { material = { diffuse = (0.4, 0.5, 0.3); } })));\n");
    int bad = 0, in_rain = 0;
    const option_set sets[] = {{"rain", 0, 1, 3, 0, 16}, {"rain-spectral", 0, 1, 2, 1, 4}};
    for (size_t o = 0; o < 2; o++)
        for (int y = 1; y < 16; y += 3)
            for (int x = 1; x < 16; x += 3) {
                bad |= check_pixel_size(path, s, &sets[o], x, y, 16, 16);
                in_rain += medium_nodes_at(s, 16, 16, 5, x, y, 1);
            }
    fprintf(stderr, "%d rays crossed rain\n", in_rain);
    assert_true(in_rain > 0);
    assert_false(bad);
    prism_scene_free(s);
    unlink(path);
}

/* Two rain boxes one behind the other: a ray through both has two medium
 * nodes, and their light sums to the ray's; scenes/rainbow.ray too. */
static void test_two_rain_boxes_and_the_rainbow(void **state)
{
    (void)state;
    const char *path = NULL;
    prism_scene *s = load_text_scene(
        &path,
        "SBT-raytracer 1.0\n"
        "camera { position = (0, 1, 6); viewdir = (0, -0.1, -1); updir = (0, 1, 0); fov = 50; aspectratio = 1; }\n"
        "directional_light { direction = (0.3, -0.5, -1); color = (1, 1, 1); }\n"
        "rain { min = (-20, -1, -2); max = (20, 10, 4); optical_depth = 0.3; index = 1.333; }\n"
        "rain { min = (-20, -1, -12); max = (20, 10, -6); optical_depth = 0.5; index = 1.333; }\n"
        "translate(0, 0, -20, scale(40, 40, 1, square { material = { diffuse = (0.4, 0.5, 0.3); } }));\n");
    prism_error err = {0};
    const option_set set = {"two-boxes", 0, 1, 3, 0, 16};
    int bad = 0, two = 0;
    for (int y = 2; y < 16; y += 4)
        for (int x = 2; x < 16; x += 4) {
            bad |= check_pixel_size(path, s, &set, x, y, 16, 16);
            prism_render_options opt;
            prism_render_options_default(&opt);
            opt.width = 16, opt.height = 16, opt.max_depth = 3;
            prism_ray_tree *t = NULL;
            assert_int_equal(prism_trace_pixel(s, &opt, x, y, 0, &t, &err), PRISM_OK);
            check_medium_nodes(t, 1);
            int of_eye = 0;
            for (size_t i = 1; i < prism_ray_tree_count(t); i++)
                of_eye += prism_ray_tree_node(t, i)->parent == 0 && prism_ray_tree_node(t, i)->kind == PRISM_RAY_MEDIUM;
            two += of_eye == 2;
            prism_ray_tree_free(t);
        }
    assert_true(two > 0);
    prism_scene_free(s);
    unlink(path);
    /* The README's rainbow: rain 600 m away, the sun behind the camera. */
    assert_int_equal(prism_scene_load(PRISM_SOURCE_DIR "/scenes/rainbow.ray", &s, &err), PRISM_OK);
    const option_set rb = {"rainbow", 0, 1, 3, 0, 16};
    int in_rain = 0;
    for (int y = 2; y < 23; y += 5)
        for (int x = 3; x < 40; x += 9) {
            bad |= check_pixel_size("scenes/rainbow.ray", s, &rb, x, y, 40, 23);
            in_rain += medium_nodes_at(s, 40, 23, 3, x, y, 0);
        }
    fprintf(stderr, "rainbow: %d medium segments\n", in_rain);
    assert_true(in_rain > 0);
    prism_scene_free(s);
    assert_false(bad);
}

/* The photon nodes of a caustic tree (see the file's comment); returns
 * whether it has a gather that found photons. */
static int check_photon_nodes(const prism_scene *s, const prism_ray_tree *t)
{
    int gathers = 0, found = 0;
    size_t n = prism_ray_tree_count(t);
    for (size_t i = 0; i < n; i++) {
        const prism_ray_node *g = prism_ray_tree_node(t, i);
        if (g->kind != PRISM_RAY_PHOTON || g->photon_role != PRISM_PHOTON_GATHER)
            continue;
        gathers++;
        assert_true(g->parent >= 0);
        for (int k = 0; k < 3; k++) {
            assert_true(g->contribution[k] == g->gather_value[k]);
            double want = g->gather_flux[k] / (M_PI * g->gather_radius * g->gather_radius *
                                               (double)g->gather_passes * (double)g->photons_per_pass);
            if (!(fabs(g->gather_value[k] - want) <= 1e-9 * fmax(1e-12, fabs(want))))
                fail_msg("gather value %.9g, tau / (pi R^2 N_emitted) %.9g (R %g, passes %d, photons %ld)",
                         g->gather_value[k], want, g->gather_radius, g->gather_passes, g->photons_per_pass);
        }
        assert_int_equal(g->paths_found, g->last_found);
        assert_int_equal(g->paths_shown, g->last_found < 24 ? g->last_found : 24);
        found += g->last_found > 0;
        /* each path: from a light, through specular surfaces, to the gather */
        int paths = 0;
        for (size_t j = i + 1; j < n; j++) {
            const prism_ray_node *p = prism_ray_tree_node(t, j);
            if (p->parent != (int)i)
                continue;
            assert_int_equal(p->kind, PRISM_RAY_PHOTON);
            assert_int_equal(p->photon_role, PRISM_PHOTON_SEGMENT);
            assert_int_equal(p->photon_bounce, 0);
            paths++;
            const prism_ray_node *last = p;
            int bounces = 0;
            for (size_t q = j + 1; q < n; q++) {
                const prism_ray_node *c = prism_ray_tree_node(t, q);
                if (c->parent != index_of(t, last))
                    continue;
                assert_true(last->hit);
                prism_object_info oi;
                prism_scene_object(s, (size_t)last->object, &oi);
                assert_true(max3(oi.reflective) > 0 || max3(oi.transmissive) > 0); /* specular on the way */
                assert_int_equal(c->photon_bounce, last->photon_bounce + 1);
                for (int k = 0; k < 3; k++) /* it leaves where the last one hit (offset off the surface) */
                    if (!(fabs(c->origin[k] - last->point[k]) < 1e-4 * fmax(1, fabs(last->point[k]))))
                        fail_msg("photon %ld bounce %d leaves from %.9g, not %.9g", c->photon_index, c->photon_bounce,
                                 c->origin[k], last->point[k]);
                last = c;
                bounces++;
            }
            assert_true(bounces >= 1 && last->hit);
            double d2 = 0;
            for (int k = 0; k < 3; k++)
                d2 += pow(last->point[k] - g->origin[k], 2);
            assert_true(sqrt(d2) <= g->last_radius * (1 + 1e-6) + 1e-6);
        }
        assert_int_equal(paths, g->paths_shown);
    }
    assert_true(gathers <= 1);
    return found;
}

/* Caustics: every sample's tree holds the pixel's gather, and their mean is
 * the pixel of a whole render (not a region: the gather of one pixel is the
 * one the full image makes). */
static void test_caustics_are_in_the_tree(void **state)
{
    (void)state;
    static const char *const scenes[] = {"caustic.ray", "newton.ray"};
    int total_found = 0, bad = 0;
    for (size_t sc = 0; sc < 2; sc++) {
        char path[512];
        snprintf(path, sizeof path, "%s/scenes/%s", PRISM_SOURCE_DIR, scenes[sc]);
        prism_scene *s = NULL;
        prism_error err = {0};
        assert_int_equal(prism_scene_load(path, &s, &err), PRISM_OK);
        prism_render_options opt;
        prism_render_options_default(&opt);
        opt.width = 48, opt.height = 27, opt.caustics = 1, opt.photons = 20000, opt.passes = 3, opt.spp = 4;
        prism_image *img = NULL;
        assert_int_equal(prism_render(s, &opt, &img, &err), PRISM_OK);
        /* the brightest pixels (the caustics) and a lattice */
        int px[16][2], np = 0;
        for (int y = 3; y < 27; y += 8)
            for (int x = 4; x < 48; x += 14)
                px[np][0] = x, px[np][1] = y, np++;
        float top = -1;
        for (int y = 0; y < 27; y++)
            for (int x = 0; x < 48; x++) {
                const float *v = img->pixels + 3 * ((size_t)y * 48 + x);
                if (v[0] + v[1] + v[2] > top)
                    top = v[0] + v[1] + v[2], px[np][0] = x, px[np][1] = y;
            }
        np++;
        int n = prism_pixel_sample_count(&opt);
        for (int p = 0; p < np; p++) {
            int x = px[p][0], y = px[p][1];
            double mean[3] = {0, 0, 0};
            for (int k = 0; k < n; k++) {
                prism_ray_tree *t = NULL;
                assert_int_equal(prism_trace_pixel(s, &opt, x, y, k, &t, &err), PRISM_OK);
                assert_false(prism_ray_tree_truncated(t));
                double c[3], sum[3] = {0, 0, 0};
                prism_ray_tree_radiance(t, c);
                for (size_t i = 0; i < prism_ray_tree_count(t); i++)
                    for (int ch = 0; ch < 3; ch++)
                        sum[ch] += prism_ray_tree_node(t, i)->contribution[ch];
                for (int ch = 0; ch < 3; ch++) {
                    if (!(fabs(sum[ch] - c[ch]) <= 1e-6 * fmax(1, fabs(c[ch])))) {
                        fprintf(stderr, "%s (%d,%d) sample %d: sum %.9g, sample %.9g\n", path, x, y, k, sum[ch], c[ch]);
                        bad = 1;
                    }
                    mean[ch] += c[ch] / n;
                }
                if (k == 0)
                    total_found += check_photon_nodes(s, t);
                prism_ray_tree_free(t);
            }
            const float *v = img->pixels + 3 * ((size_t)y * 48 + x);
            for (int ch = 0; ch < 3; ch++) {
                double film = mean[ch] > 0 ? mean[ch] : 0;
                if (!(fabs(film - v[ch]) <= 1e-6 * fmax(1, fabs(film)))) {
                    fprintf(stderr, "%s (%d,%d) channel %d: trees %.9g, render %.9g\n", path, x, y, ch, film, v[ch]);
                    bad = 1;
                }
            }
        }
        prism_image_free(img);
        prism_scene_free(s);
    }
    fprintf(stderr, "caustics: %d pixels whose gather found photons\n", total_found);
    assert_true(total_found >= 2);
    assert_false(bad);
}

static void test_bad_pixel_and_sample_are_range_errors(void **state)
{
    (void)state;
    prism_scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 8, opt.height = 6, opt.spp = 4;
    prism_ray_tree *t = NULL;
    assert_int_equal(prism_trace_pixel(s, &opt, 8, 0, 0, &t, &err), PRISM_ERR_RANGE);
    assert_null(t);
    prism_error e2 = {0};
    assert_int_equal(prism_trace_pixel(s, &opt, 0, 0, 4, &t, &e2), PRISM_ERR_RANGE);
    assert_non_null(strstr(e2.msg, "sample 4"));
    prism_error e3 = {0};
    assert_int_equal(prism_trace_pixel(s, &opt, 0, -1, 0, &t, &e3), PRISM_ERR_RANGE);
    prism_scene_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_glass_in_front_of_a_mirror),
        cmocka_unit_test(test_total_internal_reflection_is_recorded),
        cmocka_unit_test(test_course_mesh_tir_term_is_in_the_sum),
        cmocka_unit_test(test_rain_segments_are_in_the_sum),
        cmocka_unit_test(test_two_rain_boxes_and_the_rainbow),
        cmocka_unit_test(test_caustics_are_in_the_tree),
        cmocka_unit_test(test_bad_pixel_and_sample_are_range_errors),
        cmocka_unit_test(test_sum_rule_on_every_scene),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

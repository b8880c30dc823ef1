/* test_trace_pixel.c - `prism trace-pixel` as a user runs it:
 *  - --json follows docs/inspector.md: every field there, of its type, on
 *    every ray, with kinds from the list and parents before children;
 *  - the rays' contributions in the JSON sum to the sample's colour within
 *    1e-6, and that colour is the pixel `prism render --region` writes with
 *    the same options (.pfm), for several pixels and option sets;
 *  - through a glass sphere at a mirror: eye -> refracted -> refracted ->
 *    reflected, the mirror lit by a shadow ray;
 *  - the text tree names the objects with their scene lines;
 *  - usage errors are one line with status 2. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>

#include <cjson/cJSON.h>
#include <cmocka.h>

#include "cli/proc_util.h"
#include "prism.h"

static char dir[256], out_path[300], err_path[300];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "trace-pixel");
    snprintf(out_path, sizeof out_path, "%s/out.txt", dir);
    snprintf(err_path, sizeof err_path, "%s/err.txt", dir);
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

/* Runs prism with args (a shell word list), stdout to out_path; returns the status. */
static int run(const char *args)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "timeout 60 %s %s >%s 2>%s </dev/null", PRISM_BIN, args, out_path, err_path);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* The whole of a file (malloc'd). */
static char *slurp_all(const char *path)
{
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    long n = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    assert_non_null(buf);
    assert_int_equal(fread(buf, 1, (size_t)n, fp), (size_t)n);
    buf[n] = 0;
    fclose(fp);
    return buf;
}

static cJSON *run_json(const char *args)
{
    char full[2048];
    snprintf(full, sizeof full, "%s --json", args);
    int rc = run(full);
    if (rc != 0)
        fprintf(stderr, "prism %s: %d %s\n", full, rc, pu_slurp(err_path));
    assert_int_equal(rc, 0);
    char *text = slurp_all(out_path);
    cJSON *j = cJSON_Parse(text);
    free(text);
    assert_non_null(j);
    return j;
}

static const cJSON *field(const cJSON *o, const char *name)
{
    const cJSON *f = cJSON_GetObjectItemCaseSensitive(o, name);
    if (!f)
        fail_msg("missing field '%s'", name);
    return f;
}

static double number(const cJSON *o, const char *name)
{
    const cJSON *f = field(o, name);
    assert_true(cJSON_IsNumber(f));
    return f->valuedouble;
}

/* A vector field: n numbers (or null for an infinite one when nulls). */
static void vec(const cJSON *o, const char *name, int n, double *out)
{
    const cJSON *a = field(o, name);
    assert_true(cJSON_IsArray(a));
    assert_int_equal(cJSON_GetArraySize(a), n);
    for (int i = 0; i < n; i++) {
        const cJSON *x = cJSON_GetArrayItem(a, i);
        assert_true(cJSON_IsNumber(x));
        if (out)
            out[i] = x->valuedouble;
    }
}

static int is_kind(const char *k)
{
    static const char *const kinds[] = {"eye", "shadow", "reflected", "refracted", "tir", "medium", "photon"};
    for (size_t i = 0; i < 7; i++)
        if (!strcmp(k, kinds[i]))
            return 1;
    return 0;
}

/* Checks the schema of docs/inspector.md; returns the sum of the contributions. */
static void check_schema(const cJSON *j, double sum[3], double colour[3])
{
    assert_string_equal(field(j, "schema")->valuestring, "prism-ray-tree/2");
    const cJSON *px = field(j, "pixel");
    number(px, "x"), number(px, "y"), number(px, "sample"), number(px, "samples");
    const cJSON *o = field(j, "options");
    number(o, "width"), number(o, "height"), number(o, "spp"), number(o, "depth"), number(o, "min_weight");
    number(o, "wavelengths");
    assert_true(cJSON_IsBool(field(o, "compat")) && cJSON_IsBool(field(o, "spectral")));
    vec(j, "radiance", 3, colour);
    assert_true(cJSON_IsBool(field(j, "truncated")));
    const cJSON *rays = field(j, "rays");
    assert_true(cJSON_IsArray(rays));
    assert_true(cJSON_GetArraySize(rays) >= 1);
    sum[0] = sum[1] = sum[2] = 0;
    int id = 0;
    const cJSON *r;
    cJSON_ArrayForEach(r, rays)
    {
        assert_int_equal((int)number(r, "id"), id);
        int parent = (int)number(r, "parent");
        assert_true(parent >= -1 && parent < id);
        const char *kind = field(r, "kind")->valuestring;
        assert_non_null(kind);
        assert_true(is_kind(kind));
        assert_true((parent < 0) == !strcmp(kind, "eye"));
        number(r, "depth");
        const cJSON *wl = field(r, "wavelength");
        assert_true(cJSON_IsNull(wl) || (cJSON_IsNumber(wl) && wl->valuedouble >= 380 && wl->valuedouble <= 780));
        double d[3];
        vec(r, "origin", 3, NULL);
        vec(r, "direction", 3, d);
        assert_true(fabs(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - 1) < 1e-9);
        vec(r, "weight", 3, NULL);
        vec(r, "factor", 3, NULL);
        const cJSON *t = field(r, "t"), *hit = field(r, "hit");
        assert_true(cJSON_IsNull(t) || cJSON_IsNumber(t));
        if (cJSON_IsObject(hit)) {
            assert_true(cJSON_IsNumber(t) && t->valuedouble > 0);
            number(hit, "object"), number(hit, "object_line"), number(hit, "material"), number(hit, "material_line");
            assert_true(cJSON_IsString(field(hit, "object_kind")));
            vec(hit, "point", 3, NULL);
            vec(hit, "geometric_normal", 3, NULL);
            vec(hit, "shading_normal", 3, NULL);
            assert_true(cJSON_IsBool(field(hit, "entering")));
        } else {
            assert_true(cJSON_IsNull(hit));
        }
        if (!strcmp(kind, "shadow")) {
            const cJSON *l = field(r, "light");
            number(l, "index"), number(l, "n_dot_l"), number(l, "r_dot_v"), number(l, "attenuation");
            vec(l, "transmittance", 3, NULL), vec(l, "diffuse", 3, NULL), vec(l, "specular", 3, NULL);
        } else if (cJSON_IsObject(hit)) {
            vec(r, "emission", 3, NULL), vec(r, "ambient", 3, NULL);
        }
        if (!strcmp(kind, "medium")) {
            const cJSON *m = field(r, "medium");
            number(m, "index"), number(m, "optical_depth"), number(m, "samples"), number(m, "transmittance");
            vec(m, "inscatter", 3, NULL);
            assert_true(cJSON_IsNumber(t) && cJSON_IsNull(hit));
        }
        if (!strcmp(kind, "photon")) {
            const cJSON *p = field(r, "photon");
            const char *role = field(p, "role")->valuestring;
            assert_non_null(role);
            if (!strcmp(role, "gather")) {
                number(p, "passes"), number(p, "photons_per_pass"), number(p, "radius"), number(p, "photons");
                number(p, "last_radius"), number(p, "last_found"), number(p, "paths"), number(p, "paths_found");
                vec(p, "flux", 3, NULL), vec(p, "value", 3, NULL), vec(p, "last_flux", 3, NULL);
            } else {
                assert_string_equal(role, "segment");
                number(p, "index"), number(p, "pass"), number(p, "bounce");
                vec(p, "power", 3, NULL);
            }
        }
        const cJSON *f = cJSON_GetObjectItemCaseSensitive(r, "interface");
        if (f) {
            number(f, "n1"), number(f, "n2");
            vec(f, "fresnel_r", 3, NULL), vec(f, "fresnel_t", 3, NULL);
            assert_true(cJSON_IsBool(field(f, "tir")));
        }
        double c[3];
        vec(r, "radiance", 3, NULL);
        vec(r, "throughput", 3, NULL);
        vec(r, "contribution", 3, c);
        for (int k = 0; k < 3; k++)
            sum[k] += c[k];
        id++;
    }
}

/* The pixel (x, y) as `prism render --region` writes it with the same options. */
static void rendered_pixel(const char *scene, const char *opts, int x, int y, double out[3])
{
    char args[2048], pfm[400];
    snprintf(pfm, sizeof pfm, "%s/px.pfm", dir);
    snprintf(args, sizeof args, "render %s %s --region %d,%d,%d,%d -o %s -q", scene, opts, x, y, x + 1, y + 1, pfm);
    assert_int_equal(run(args), 0);
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_image_read_pfm(pfm, &img, &err), PRISM_OK);
    assert_int_equal(img->width, 1);
    for (int k = 0; k < 3; k++)
        out[k] = img->pixels[k];
    prism_image_free(img);
}

/* The tree j of `args` has the schema, its contributions sum to its colour,
 * and that is the pixel `prism render --region` writes (1e-6). */
static void check_sum_rule(const cJSON *j, const char *args, const char *scene, const char *opts, int x, int y)
{
    double sum[3], colour[3], px[3];
    check_schema(j, sum, colour);
    rendered_pixel(scene, opts, x, y, px);
    for (int k = 0; k < 3; k++) {
        assert_true(fabs(sum[k] - colour[k]) <= 1e-6 * fmax(1, fabs(colour[k])));
        double film = colour[k] > 0 ? colour[k] : 0;
        if (!(fabs(film - px[k]) <= 1e-6 * fmax(1, film)))
            fail_msg("%s: channel %d tree %.9g, render %.9g", args, k, film, px[k]);
    }
}

static void test_json_schema_and_sum_rule(void **state)
{
    (void)state;
    const char *scenes[] = {PRISM_SOURCE_DIR "/scenes/whitted.ray", PRISM_SOURCE_DIR "/scenes/prism.ray"};
    const char *option_sets[] = {"--width 64", "--width 64 --compat", "--width 64 --depth 2",
                                 "--width 64 --spectral --wavelengths 4"};
    const int pixels[][2] = {{20, 30}, {32, 24}, {45, 20}, {10, 40}};
    int checked = 0;
    for (size_t s = 0; s < 2; s++)
        for (size_t o = 0; o < 4; o++)
            for (size_t p = 0; p < 4; p++) {
                char args[1024];
                snprintf(args, sizeof args, "trace-pixel %s %d %d %s", scenes[s], pixels[p][0], pixels[p][1],
                         option_sets[o]);
                cJSON *j = run_json(args);
                check_sum_rule(j, args, scenes[s], option_sets[o], pixels[p][0], pixels[p][1]);
                cJSON_Delete(j);
                checked++;
            }
    assert_int_equal(checked, 32);
}

/* How many rays of a kind (and, for photons, a role) the tree has. */
static int count_kind(const cJSON *j, const char *kind, const char *role)
{
    int n = 0;
    const cJSON *r;
    cJSON_ArrayForEach(r, field(j, "rays"))
    {
        if (strcmp(field(r, "kind")->valuestring, kind) != 0)
            continue;
        if (role && strcmp(field(field(r, "photon"), "role")->valuestring, role) != 0)
            continue;
        n++;
    }
    return n;
}

/* Caustics and rain through the JSON: the photon gather and its paths, the
 * rain's segments; the sum rule against `render --region` with the same
 * options (1e-6). */
static void test_json_photons_and_rain(void **state)
{
    (void)state;
    const char *caustic = PRISM_SOURCE_DIR "/scenes/caustic.ray", *rainbow = PRISM_SOURCE_DIR "/scenes/rainbow.ray";
    const char *copt = "--width 64 --caustics --photons 20000 --passes 3";
    const struct {
        const char *scene, *opts;
        int x, y;
    } cases[] = {{caustic, copt, 16, 23}, {caustic, copt, 17, 24}, {caustic, copt, 32, 20}, {caustic, copt, 40, 30},
                 {rainbow, "--width 64", 20, 10}, {rainbow, "--width 64", 40, 14}, {rainbow, "--width 64 --spectral --wavelengths 4", 30, 12}};
    int gathers_with_paths = 0, segments = 0, media = 0;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[1024];
        snprintf(args, sizeof args, "trace-pixel %s %d %d %s", cases[i].scene, cases[i].x, cases[i].y, cases[i].opts);
        cJSON *j = run_json(args);
        check_sum_rule(j, args, cases[i].scene, cases[i].opts, cases[i].x, cases[i].y);
        if (cases[i].scene == caustic) {
            assert_int_equal(count_kind(j, "photon", "gather"), 1);
            int seg = count_kind(j, "photon", "segment");
            gathers_with_paths += seg > 0;
            segments += seg;
        } else {
            assert_int_equal(count_kind(j, "photon", NULL), 0);
            media += count_kind(j, "medium", NULL);
        }
        cJSON_Delete(j);
    }
    fprintf(stderr, "%d gathers with photon paths (%d segments), %d rain segments\n", gathers_with_paths, segments,
            media);
    assert_true(gathers_with_paths >= 1);
    assert_true(media >= 3);
}

static const char glass_mirror[] =
    "SBT-raytracer 1.0\n"
    "camera { position = (0, 0, 0); viewdir = (0, 0, -1); updir = (0, 1, 0); fov = 30; aspectratio = 1; }\n"
    "point_light { position = (0, 10, 0); color = (1, 1, 1); }\n"
    "translate(0, 0, -4, sphere { material = { transmissive = (1, 1, 1); index = 1.5; fresnel = exact; } });\n"
    "translate(0, 0, -10, scale(2, sphere { material = { reflective = (0.9, 0.9, 0.9); diffuse = (0.2, 0.2, 0.2); } }));\n";

/* The child of ray `parent` with the largest factor (not a shadow ray). */
static const cJSON *main_child(const cJSON *rays, int parent)
{
    const cJSON *best = NULL, *r;
    double best_f = -1;
    cJSON_ArrayForEach(r, rays)
    {
        if ((int)number(r, "parent") != parent || !strcmp(field(r, "kind")->valuestring, "shadow"))
            continue;
        double f[3];
        vec(r, "factor", 3, f);
        if (f[0] > best_f)
            best = r, best_f = f[0];
    }
    return best;
}

static void test_glass_then_mirror_chain(void **state)
{
    (void)state;
    char scene[400];
    snprintf(scene, sizeof scene, "%s/glass_mirror.ray", dir);
    FILE *fp = fopen(scene, "w");
    assert_non_null(fp);
    fputs(glass_mirror, fp);
    fclose(fp);
    char args[600];
    snprintf(args, sizeof args, "trace-pixel %s 21 20 --width 41 --height 41", scene);
    cJSON *j = run_json(args);
    const cJSON *rays = field(j, "rays");
    const char *chain[] = {"eye", "refracted", "refracted", "reflected"};
    const int objects[] = {0, 0, 1, -2 /* anything */};
    int id = -1;
    const cJSON *r = NULL;
    for (int i = 0; i < 4; i++) {
        r = i == 0 ? cJSON_GetArrayItem(rays, 0) : main_child(rays, id);
        assert_non_null(r);
        assert_string_equal(field(r, "kind")->valuestring, chain[i]);
        if (objects[i] >= -1) {
            const cJSON *hit = field(r, "hit");
            assert_true(cJSON_IsObject(hit));
            assert_int_equal((int)number(hit, "object"), objects[i]);
        }
        if (i == 2) { /* the mirror is lit: a shadow ray from its hit */
            int found = 0;
            const cJSON *s;
            cJSON_ArrayForEach(s, rays) found |= (int)number(s, "parent") == (int)number(r, "id") &&
                                                 !strcmp(field(s, "kind")->valuestring, "shadow");
            assert_true(found);
        }
        id = (int)number(r, "id");
    }
    cJSON_Delete(j);

    /* The text tree says the same in words. */
    snprintf(args, sizeof args, "trace-pixel %s 21 20 --width 41 --height 41", scene);
    assert_int_equal(run(args), 0);
    const char *text = pu_slurp(out_path);
    assert_non_null(strstr(text, "#0 eye"));
    assert_non_null(strstr(text, "hits sphere #0 (line 4;"));
    assert_non_null(strstr(text, "hits sphere #1 (line 5;"));
    assert_non_null(strstr(text, "refracted"));
    assert_non_null(strstr(text, "interface n1 1 -> n2 1.5"));
    assert_non_null(strstr(text, "shadow to light 0"));
}

static int lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

static void test_usage_errors(void **state)
{
    (void)state;
    const char *bad[] = {
        "trace-pixel",
        "trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray 1",
        "trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray 64 0 --width 64",
        "trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray 0 -1 --width 64",
        "trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray x 0",
        "trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray 0 0 --sample 4 --spp 4 --width 8",
        "trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray 0 0 --sample 1 --compat --spp 4 --width 8",
        "trace-pixel /nonexistent/scene.ray 0 0",
        "trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray 0 0 --depth 65",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int rc = run(bad[i]);
        if (rc != 2)
            fprintf(stderr, "%s -> %d\n", bad[i], rc);
        assert_int_equal(rc, 2);
        assert_int_equal(lines(pu_slurp(err_path)), 1);
        assert_int_equal(pu_slurp(out_path)[0], 0);
    }
    /* The last sample is fine. */
    assert_int_equal(run("trace-pixel " PRISM_SOURCE_DIR "/scenes/whitted.ray 0 0 --sample 3 --spp 4 --width 8"), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_usage_errors),
        cmocka_unit_test(test_glass_then_mirror_chain),
        cmocka_unit_test(test_json_photons_and_rain),
        cmocka_unit_test(test_json_schema_and_sum_rule),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

/* test_render_write.c - prism_render_write (render/render_write.c): a PNG
 * encoded band by band as the render finishes them is the file
 * prism_render + prism_image_write_with write, byte for byte: the built-in
 * scene and course scenes (a mesh among them), one band and several, a
 * last band of a few rows, a region, --compat, 1 to 3 threads, to a path
 * and to a stream; the other formats and caustics take the two calls and
 * give their bytes; a stopped render writes nothing (no file, no temporary
 * file); bad arguments are refused before the render. */
#include <dirent.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <cmocka.h>

#include "cli/proc_util.h"
#include "prism.h"

#define SHARED PRISM_SHARED_DIR

static char dir[256];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "rw");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

static void same_file(const char *a, const char *b, const char *what)
{
    if (!pu_same_bytes(a, b))
        fail_msg("%s: %s and %s differ", what, a, b);
}

static prism_scene *default_scene(void)
{
    prism_scene *s = NULL;
    prism_error err = {0};
    assert_int_equal(prism_scene_create_default(&s, &err), PRISM_OK);
    return s;
}

/* The render written by the two calls to want, by prism_render_write to
 * got (a path), and to got's stream twin: the same bytes. */
static void check_same(const prism_scene *s, const prism_render_options *opt, int compat, const char *ext,
                       const char *what)
{
    char want[300], got[300], streamed[300];
    snprintf(want, sizeof want, "%s/want.%s", dir, ext);
    snprintf(got, sizeof got, "%s/got.%s", dir, ext);
    snprintf(streamed, sizeof streamed, "%s/stream.%s", dir, ext);
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    wo.compat_quantize = compat;
    prism_error err = {0};
    prism_image *img = NULL;
    assert_int_equal(prism_render(s, opt, &img, &err), PRISM_OK);
    assert_int_equal(prism_image_write_with(img, want, &wo, &err), PRISM_OK);
    prism_image_free(img);
    remove(got);
    if (prism_render_write(s, opt, &wo, got, NULL, &err) != PRISM_OK)
        fail_msg("%s: %s", what, err.msg);
    same_file(want, got, what);
    FILE *fp = fopen(streamed, "wb");
    assert_non_null(fp);
    wo.format = prism_image_format_from_name(streamed);
    assert_int_equal(prism_render_write(s, opt, &wo, streamed, fp, &err), PRISM_OK);
    fclose(fp);
    same_file(want, streamed, what);
}

static void png_same_bytes(void **state)
{
    (void)state;
    prism_scene *def = default_scene();
    prism_error err = {0};
    /* sizes: one band; several, the last a few rows; narrow and tall (one band of many rows) */
    const int sizes[][3] = {{64, 48, 1}, {333, 250, 4}, {200, 161, 1}, {7, 300, 2}};
    for (size_t z = 0; z < sizeof sizes / sizeof sizes[0]; z++)
        for (int threads = 1; threads <= 3; threads++) {
            prism_render_options opt;
            prism_render_options_default(&opt);
            opt.width = sizes[z][0], opt.height = sizes[z][1], opt.spp = sizes[z][2], opt.n_threads = threads;
            char what[128];
            snprintf(what, sizeof what, "built-in scene %dx%d, %d spp, %d threads", opt.width, opt.height, opt.spp,
                     threads);
            check_same(def, &opt, 0, "png", what);
        }
    /* a region: its own width, bands counted from its top */
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 320, opt.height = 240, opt.n_threads = 2;
    const int region[4] = {10, 20, 300, 230};
    memcpy(opt.region, region, sizeof region);
    check_same(def, &opt, 0, "png", "built-in scene, region 10,20,300,230");
    prism_scene_free(def);

    /* course scenes with the course's rules: spheres, boxes, a mesh */
    const char *course[] = {SHARED "/scenes/sbt/scenes/simple/box.ray",
                            SHARED "/scenes/sbt/scenes/polymesh/trimesh1.ray"};
    for (size_t c = 0; c < sizeof course / sizeof course[0]; c++) {
        prism_scene *s = NULL;
        if (prism_scene_load(course[c], &s, &err) != PRISM_OK) {
            fprintf(stderr, "skipped: %s not readable (../shared absent?)\n", course[c]);
            continue;
        }
        prism_render_options o;
        prism_render_options_default(&o);
        o.width = 256, o.height = 256, o.compat = 1, o.n_threads = 2;
        check_same(s, &o, 1, "png", course[c]);
        prism_scene_free(s);
    }
}

/* Formats other than PNG, and caustics, go through the whole image: the same bytes. */
static void other_formats_and_caustics(void **state)
{
    (void)state;
    prism_scene *def = default_scene();
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 80, opt.height = 60;
    const char *ext[] = {"ppm", "pfm", "exr", "jpg"};
    for (size_t i = 0; i < sizeof ext / sizeof ext[0]; i++)
        check_same(def, &opt, 0, ext[i], ext[i]);
    opt.caustics = 1, opt.photons = 20000, opt.passes = 2;
    check_same(def, &opt, 0, "png", "caustics");
    prism_scene_free(def);
}

static int files_in_dir(void)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    for (struct dirent *e; (e = readdir(d));)
        n += strcmp(e->d_name, ".") && strcmp(e->d_name, "..");
    closedir(d);
    return n;
}

/* A render stopped before it ends writes nothing at all. */
static void stopped_render_writes_nothing(void **state)
{
    (void)state;
    pu_rmtree(dir);
    assert_int_equal(mkdir(dir, 0700), 0);
    prism_scene *def = default_scene();
    prism_error err = {0};
    atomic_int stop = 1;
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 200, opt.height = 150, opt.cancel = &stop;
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    char path[300];
    snprintf(path, sizeof path, "%s/never.png", dir);
    assert_int_equal(prism_render_write(def, &opt, &wo, path, NULL, &err), PRISM_ERR_INTERRUPTED);
    char stream[300];
    snprintf(stream, sizeof stream, "%s/stream.png", dir);
    FILE *fp = fopen(stream, "wb");
    assert_non_null(fp);
    wo.format = PRISM_FORMAT_PNG;
    assert_int_equal(prism_render_write(def, &opt, &wo, stream, fp, &err), PRISM_ERR_INTERRUPTED);
    fclose(fp);
    struct stat st;
    assert_int_equal(stat(stream, &st), 0);
    assert_int_equal(st.st_size, 0); /* not a byte */
    remove(stream);
    assert_int_equal(files_in_dir(), 0); /* no never.png, no temporary file */
    prism_scene_free(def);
}

static void bad_arguments(void **state)
{
    (void)state;
    prism_scene *def = default_scene();
    prism_error err = {0};
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 32, opt.height = 24;
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    assert_int_equal(prism_render_write(def, &opt, &wo, NULL, NULL, &err), PRISM_ERR_INVALID_ARG);
    char path[300];
    snprintf(path, sizeof path, "%s/x.gif", dir);
    memset(&err, 0, sizeof err); /* (the first error recorded wins) */
    assert_int_equal(prism_render_write(def, &opt, &wo, path, NULL, &err), PRISM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.msg, "gif"));
    snprintf(path, sizeof path, "%s/x.png", dir);
    opt.region[0] = 10, opt.region[1] = 10, opt.region[2] = 5, opt.region[3] = 20; /* x1 < x0 */
    memset(&err, 0, sizeof err);
    assert_int_equal(prism_render_write(def, &opt, &wo, path, NULL, &err), PRISM_ERR_RANGE);
    assert_false(pu_exists(path));
    prism_scene_free(def);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(png_same_bytes),
        cmocka_unit_test(other_formats_and_caustics),
        cmocka_unit_test(stopped_render_writes_nothing),
        cmocka_unit_test(bad_arguments),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

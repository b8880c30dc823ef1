/* test_merge.c - region renders and `prism merge` (src/cli/merge.c): parts
 * rendered with --region merge into bytes identical to the whole render, in
 * every output format, and merge refuses parts that do not tile the frame.
 * Runs the built binary (PRISM_BIN); the region invariance is also checked
 * directly through the library. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "cli/proc_util.h"
#include "prism.h"

#define W "160"
#define H "120"

typedef struct {
    char dir[256];
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    pu_tempdir(f->dir, sizeof f->dir, "merge");
    *state = f;
    return f->dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    fixture *f = *state;
    pu_rmtree(f->dir);
    free(f);
    return 0;
}

static const char *in_dir(const fixture *f, const char *name) { return pu_path_in(f->dir, name); }

/* prism render [--compat] [--region R] -o out, the built-in scene at 160x120, 4 spp. */
static int render(const char *region, const char *out, int compat)
{
    char *argv[16];
    int n = 0;
    argv[n++] = PRISM_BIN, argv[n++] = "render", argv[n++] = "--width", argv[n++] = W, argv[n++] = "--height",
    argv[n++] = H, argv[n++] = "--spp", argv[n++] = "4", argv[n++] = "--quiet";
    if (compat)
        argv[n++] = "--compat";
    if (region)
        argv[n++] = "--region", argv[n++] = (char *)region;
    argv[n++] = "-o", argv[n++] = (char *)out, argv[n] = NULL;
    return pu_run(argv, NULL, NULL, 120);
}

/* prism merge parts... -o out, stderr to err. */
static int merge(char **parts, int n_parts, const char *out, const char *err)
{
    char *argv[32];
    int n = 0;
    argv[n++] = PRISM_BIN, argv[n++] = "merge";
    for (int i = 0; i < n_parts; i++)
        argv[n++] = parts[i];
    argv[n++] = "-o", argv[n++] = (char *)out, argv[n] = NULL;
    return pu_run(argv, NULL, err, 60);
}

/* Three parts with edges off the 32-pixel tile grid: a 100x50 top-left, a
 * 60x50 top-right and the 160x70 bottom strip tile 160x120 exactly. */
static const char *const regions[3] = {"0,0,100,50", "100,0,160,50", "0,50,160,120"};

static void render_parts(const fixture *f, char **parts, int compat)
{
    for (int i = 0; i < 3; i++) {
        char name[64];
        snprintf(name, sizeof name, "part%d.pfm", i);
        parts[i] = strdup(in_dir(f, name));
        assert_int_equal(render(regions[i], parts[i], compat), 0);
    }
}

static void free_parts(char **parts, int n)
{
    for (int i = 0; i < n; i++)
        free(parts[i]);
}

static void test_region_render_pixels_equal_whole_render_pixels(void **state)
{
    (void)state;
    /* The library seeds each pixel by its index in the whole frame, so a region's
     * pixels are bit-identical to the same pixels of the whole render. The region
     * is off the tile grid on every side. */
    prism_error err = {0};
    prism_scene *scene = NULL;
    assert_int_equal(prism_scene_create_default(&scene, &err), PRISM_OK);
    prism_render_options opt;
    prism_render_options_default(&opt);
    opt.width = 160, opt.height = 120, opt.spp = 4, opt.n_threads = 2;
    prism_image *whole = NULL, *part = NULL;
    assert_int_equal(prism_render(scene, &opt, &whole, &err), PRISM_OK);
    const int r[4] = {13, 7, 101, 77};
    memcpy(opt.region, r, sizeof r);
    opt.n_threads = 1;
    assert_int_equal(prism_render(scene, &opt, &part, &err), PRISM_OK);
    assert_int_equal(part->width, r[2] - r[0]);
    assert_int_equal(part->height, r[3] - r[1]);
    for (int y = r[1]; y < r[3]; y++)
        assert_memory_equal(part->pixels + 3 * (size_t)(y - r[1]) * part->width,
                            whole->pixels + 3 * ((size_t)y * whole->width + r[0]), sizeof(float) * 3 * part->width);
    prism_image_free(whole), prism_image_free(part), prism_scene_free(scene);
}

static void test_region_part_is_plain_pfm_of_region_size_with_record(void **state)
{
    fixture *f = *state;
    const char *part = in_dir(f, "p.pfm");
    assert_int_equal(render("100,0,160,50", part, 0), 0);
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_image_read_pfm(part, &img, &err), PRISM_OK);
    assert_int_equal(img->width, 60);
    assert_int_equal(img->height, 50);
    prism_image_free(img);
    char side[600];
    snprintf(side, sizeof side, "%s.region", part);
    const char *rec = pu_slurp(side);
    assert_non_null(strstr(rec, "frame 160 120\n"));
    assert_non_null(strstr(rec, "region 100 0 160 50\n"));
}

static void test_merge_of_three_parts_equals_whole_render_in_pfm_png_ppm(void **state)
{
    fixture *f = *state;
    char *parts[3];
    render_parts(f, parts, 0);
    const char *ext[3] = {"pfm", "png", "ppm"};
    for (int i = 0; i < 3; i++) {
        char whole[32], merged[32];
        snprintf(whole, sizeof whole, "whole.%s", ext[i]);
        snprintf(merged, sizeof merged, "merged.%s", ext[i]);
        assert_int_equal(render(NULL, in_dir(f, whole), 0), 0);
        assert_int_equal(merge(parts, 3, in_dir(f, merged), NULL), 0);
        assert_true(pu_same_bytes(in_dir(f, whole), in_dir(f, merged)));
    }
    free_parts(parts, 3);
}

static void test_merge_of_compat_parts_quantises_like_compat_render(void **state)
{
    fixture *f = *state;
    char *parts[3];
    render_parts(f, parts, 1);
    assert_int_equal(render(NULL, in_dir(f, "whole.png"), 1), 0);
    assert_int_equal(merge(parts, 3, in_dir(f, "merged.png"), NULL), 0);
    assert_true(pu_same_bytes(in_dir(f, "whole.png"), in_dir(f, "merged.png")));
    free_parts(parts, 3);
}

/* Runs merge on parts, expects exit 2, no output, and `needle` in stderr. */
static void expect_merge_error(const fixture *f, char **parts, int n, const char *needle)
{
    const char *out = in_dir(f, "bad.png"), *err = in_dir(f, "err.txt");
    assert_int_equal(merge(parts, n, out, err), 2);
    assert_false(pu_exists(out));
    const char *msg = pu_slurp(err);
    if (!strstr(msg, needle))
        fail_msg("stderr '%s' lacks '%s'", msg, needle);
}

static void test_merge_with_a_missing_part_reports_the_gap(void **state)
{
    fixture *f = *state;
    char *parts[3];
    render_parts(f, parts, 0);
    char *two[2] = {parts[0], parts[2]}; /* the top-right 100,0,160,50 is missing */
    expect_merge_error(f, two, 2, "no part covers pixels 100,0,160,50");
    free_parts(parts, 3);
}

static void test_merge_with_overlapping_parts_reports_the_overlap(void **state)
{
    fixture *f = *state;
    char *parts[4];
    render_parts(f, parts, 0);
    parts[3] = strdup(in_dir(f, "extra.pfm"));
    assert_int_equal(render("90,40,110,60", parts[3], 0), 0);
    /* the extra part meets part0 in 90..100 x 40..50 */
    expect_merge_error(f, parts, 4, "overlap in pixels 90,40,100,50");
    free_parts(parts, 4);
}

/* The three parts, the last rendered again with one more flag: merge must
 * refuse them as parts of different render commands, naming the flag. */
static void expect_refused_with_flag(const fixture *f, char *flag, char *value, const char *needle)
{
    char *parts[3];
    render_parts(f, parts, 0);
    char *argv[] = {PRISM_BIN, "render", "--width", W,  "--height", H,        flag, value, "--quiet",
                    "--region", "0,50,160,120", "-o",  parts[2], NULL};
    assert_int_equal(pu_run(argv, NULL, NULL, 120), 0);
    expect_merge_error(f, parts, 3, needle);
    expect_merge_error(f, parts, 3, "parts must come from one render command");
    free_parts(parts, 3);
}

static void test_merge_of_parts_with_different_spp_is_refused(void **state)
{
    expect_refused_with_flag(*state, "--spp", "9", "--spp 9");
}

/* --light-samples changes the pixels of scenes with area lights (the default
 * scene has none, but the record cannot know that), so it is part of the
 * render command the record pins down. */
static void test_merge_of_parts_with_different_light_samples_is_refused(void **state)
{
    expect_refused_with_flag(*state, "--light-samples", "4", "--light-samples 4");
}

/* A record of the first format (no light-samples or caustics lines) says too
 * little to be merged safely. */
static void test_merge_of_a_version_1_record_is_refused(void **state)
{
    fixture *f = *state;
    char *parts[3];
    render_parts(f, parts, 0);
    char side[4096];
    snprintf(side, sizeof side, "%s.region", parts[1]);
    FILE *fp = fopen(side, "w");
    assert_non_null(fp);
    fprintf(fp, "prism-region 1\nframe 160 120\nregion 100 0 160 50\nspp 1\ndepth 5\nmin-weight 0x1p-8\n"
                "spectral 0\nwavelengths 16\ncompat 0\nfnv1a64 0000000000000000\n");
    fclose(fp);
    expect_merge_error(f, parts, 3, "version 2 expected");
    free_parts(parts, 3);
}

static void test_merge_of_a_pfm_without_region_record_is_refused(void **state)
{
    fixture *f = *state;
    char *parts[3];
    render_parts(f, parts, 0);
    char side[600];
    snprintf(side, sizeof side, "%s.region", parts[1]);
    assert_int_equal(remove(side), 0);
    expect_merge_error(f, parts, 3, "region record");
    free_parts(parts, 3);
}

static void test_merge_of_a_part_rewritten_after_its_record_is_refused(void **state)
{
    fixture *f = *state;
    char *parts[3];
    render_parts(f, parts, 0);
    /* part1 rewritten by a plain PFM write with one value changed (same
     * size, so only the record's pixel hash can tell). */
    prism_error err = {0};
    prism_image *img = NULL;
    assert_int_equal(prism_image_read_pfm(parts[1], &img, &err), PRISM_OK);
    img->pixels[0] += 1.0f;
    assert_int_equal(prism_image_write(img, parts[1], 0, &err), PRISM_OK);
    prism_image_free(img);
    expect_merge_error(f, parts, 3, "do not match its region record");
    free_parts(parts, 3);
}

static void test_merge_without_output_is_a_usage_error(void **state)
{
    fixture *f = *state;
    char *argv[] = {PRISM_BIN, "merge", "a.pfm", NULL};
    const char *err = in_dir(f, "err.txt");
    assert_int_equal(pu_run(argv, NULL, err, 30), 2);
    assert_non_null(strstr(pu_slurp(err), "-o FILE is required"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_region_render_pixels_equal_whole_render_pixels),
        cmocka_unit_test_setup_teardown(test_region_part_is_plain_pfm_of_region_size_with_record, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_of_three_parts_equals_whole_render_in_pfm_png_ppm, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_merge_of_compat_parts_quantises_like_compat_render, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_with_a_missing_part_reports_the_gap, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_with_overlapping_parts_reports_the_overlap, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_of_parts_with_different_spp_is_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_of_parts_with_different_light_samples_is_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_of_a_version_1_record_is_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_of_a_pfm_without_region_record_is_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_merge_of_a_part_rewritten_after_its_record_is_refused, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_merge_without_output_is_a_usage_error, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}

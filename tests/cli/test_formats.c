/* test_formats.c - `prism render -o x.exr` and `-o x.jpg` (issue 22, item 5):
 * the built-in scene rendered once per format. The float EXR, read back
 * with OpenEXR's own decoder, equals the PFM to the last bit; the half EXR
 * is within half precision of it; the JPEG decodes to the right size within
 * 35 dB PSNR of the PNG at the default quality; standard output carries the
 * same EXR bytes as a file; and --quality / --float are refused, before the
 * render, for formats they do not apply to. */
#include <math.h>
#include <png.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include <cmocka.h>

#include "cli/proc_util.h"
#include "io/exr_read.h"
#include "io/jpeg_read.h"
#include "prism.h"

static char dir[256];
static char err_text[65536];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "formats");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

#define run(...) pu_prism_in(dir, NULL, err_text, sizeof err_text, __VA_ARGS__)

static const char *in_dir(const char *name) { return pu_path_in(dir, name); }

#define RENDER "render -q -w 320 -H 240"

static void test_float_exr_equals_the_pfm_bit_for_bit(void **state)
{
    (void)state;
    assert_int_equal(run(RENDER " -o f.pfm"), 0);
    assert_int_equal(run(RENDER " --float -o f.exr"), 0);
    prism_image *pfm = NULL;
    prism_error err = {0};
    assert_int_equal(prism_image_read_pfm(in_dir("f.pfm"), &pfm, &err), PRISM_OK);
    int w = 0, h = 0, type = 0, n = 0;
    float *px = exr_read_rgb(in_dir("f.exr"), &w, &h, &type, &n);
    assert_non_null(px);
    assert_int_equal(w, 320);
    assert_int_equal(h, 240);
    assert_int_equal(type, EXR_PIXEL_FLOAT);
    assert_memory_equal(px, pfm->pixels, sizeof(float) * 320 * 240 * 3);

    /* Half: every value within half precision of the float one, and not all equal to it. */
    assert_int_equal(run(RENDER " -o h.exr"), 0);
    float *half = exr_read_rgb(in_dir("h.exr"), &w, &h, &type, &n);
    assert_non_null(half);
    assert_int_equal(type, EXR_PIXEL_HALF);
    size_t bad = 0, differ = 0;
    for (int i = 0; i < 320 * 240 * 3; i++) {
        bad += !exr_within_half(pfm->pixels[i], half[i]);
        differ += pfm->pixels[i] != half[i];
    }
    assert_int_equal(bad, 0);
    assert_true(differ > 0);

    /* Standard output: the same bytes as the file. */
    assert_int_equal(run(RENDER " --float -o - --format exr > s.exr"), 0);
    assert_true(pu_same_bytes(in_dir("f.exr"), in_dir("s.exr")));
    free(px);
    free(half);
    prism_image_free(pfm);
}

static unsigned char *read_png_rgb(const char *path, int *w, int *h)
{
    png_image im;
    memset(&im, 0, sizeof im);
    im.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&im, path))
        return NULL;
    im.format = PNG_FORMAT_RGB;
    unsigned char *px = malloc(PNG_IMAGE_SIZE(im));
    if (!px || !png_image_finish_read(&im, NULL, px, 0, NULL)) {
        free(px);
        png_image_free(&im);
        return NULL;
    }
    *w = (int)im.width;
    *h = (int)im.height;
    return px;
}

static void test_jpeg_decodes_close_to_the_png(void **state)
{
    (void)state;
    assert_int_equal(run(RENDER " -o r.png"), 0);
    assert_int_equal(run(RENDER " -o r.jpg"), 0);
    assert_int_equal(run(RENDER " --quality 40 -o r40.jpeg"), 0);
    int pw, ph, jw, jh, comp;
    unsigned char *png = read_png_rgb(in_dir("r.png"), &pw, &ph);
    unsigned char *jpg = jpeg_read_rgb(in_dir("r.jpg"), &jw, &jh, &comp);
    unsigned char *j40 = jpeg_read_rgb(in_dir("r40.jpeg"), &jw, &jh, &comp);
    assert_non_null(png);
    assert_non_null(jpg);
    assert_non_null(j40);
    assert_int_equal(pw, 320);
    assert_int_equal(ph, 240);
    assert_int_equal(jw, 320);
    assert_int_equal(jh, 240);
    double psnr = rgb8_psnr(png, jpg, 320 * 240 * 3), psnr40 = rgb8_psnr(png, j40, 320 * 240 * 3);
    print_message("JPEG against the PNG: %.2f dB at the default quality, %.2f dB at 40\n", psnr, psnr40);
    assert_true(psnr >= 35);
    assert_true(psnr40 < psnr);
    free(png);
    free(jpg);
    free(j40);
}

static void expect_usage(const char *args, const char *word)
{
    int st = run("%s", args);
    if (st != 2 || !strstr(err_text, word))
        print_error("prism %s: status %d, stderr: %s", args, st, err_text);
    assert_int_equal(st, 2);
    assert_int_equal(pu_count_lines(err_text), 1);
    assert_non_null(strstr(err_text, word));
}

static void test_encoder_options_are_checked_before_the_render(void **state)
{
    (void)state;
    /* The dragon's size would take minutes; the refusals must come at once. */
    expect_usage("render -w 16384 -H 16384 --quality 80 -o x.png", "--quality applies to JPEG");
    expect_usage("render -w 16384 -H 16384 --float -o x.jpg", "--float applies to OpenEXR");
    expect_usage("render --quality 0 -o x.jpg", "--quality wants a whole number in 1..100");
    expect_usage("render --quality 101 -o x.jpg", "--quality");
    expect_usage("render --format tga -o x.png", "use png, ppm, pfm, exr or jpeg");
    expect_usage("render -o x.tiff", "use .png, .ppm, .pfm, .exr or .jpg");
    assert_false(pu_exists(in_dir("x.png")));
    assert_false(pu_exists(in_dir("x.jpg")));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_float_exr_equals_the_pfm_bit_for_bit),
        cmocka_unit_test(test_jpeg_decodes_close_to_the_png),
        cmocka_unit_test(test_encoder_options_are_checked_before_the_render),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

/* test_image_exr.c - OpenEXR output (src/io/image_exr.c), read back with
 * OpenEXR's own decoder (exr_read.h): float channels hold the image to the
 * last bit (equal to the PFM of the same image), half channels within half
 * precision; sizes that do not fill the last chunk of 16 lines; standard
 * output and a full device (the cause named, nothing left behind). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "cli/proc_util.h"

#include "io/exr_read.h"
#include "io/image_io.h"
#include "prism.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "exr");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

/* Values a render holds and some it should not but may: zero, negatives,
 * tiny (half subnormal) and huge (past half's range) radiance, one NaN, and
 * a smooth gradient with every mantissa bit in use. */
static prism_image *test_image(int w, int h)
{
    prism_image *img = prism_image_create(w, h);
    uint32_t x = 12345;
    for (int i = 0; i < w * h * 3; i++) {
        x = x * 1664525u + 1013904223u;
        float f = (float)(x >> 8) / 16777216.0f; /* [0, 1) */
        switch (i % 7) {
        case 0: img->pixels[i] = f * 3.0f; break;
        case 1: img->pixels[i] = f * 1e-5f; break;       /* half subnormals */
        case 2: img->pixels[i] = f * 1e5f; break;        /* past 65504: inf in half */
        case 3: img->pixels[i] = -f; break;
        default: img->pixels[i] = (float)i / (float)(w * h * 3);
        }
    }
    img->pixels[0] = 0;
    img->pixels[4] = NAN;
    return img;
}

static void write_exr(const prism_image *img, const char *path, int use_float)
{
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    wo.exr_float = use_float;
    prism_error err = {0};
    prism_status st = prism_image_write_with(img, path, &wo, &err);
    if (st != PRISM_OK)
        print_error("%s: %s\n", path, err.msg);
    assert_int_equal(st, PRISM_OK);
}

static void test_float_exr_equals_the_pfm_to_the_last_bit(void **state)
{
    (void)state;
    /* 37 x 23: the last ZIP chunk holds 7 of its 16 lines. */
    prism_image *img = test_image(37, 23);
    char exr[300], pfm[300];
    snprintf(exr, sizeof exr, "%s/f.exr", dir);
    snprintf(pfm, sizeof pfm, "%s/f.pfm", dir);
    write_exr(img, exr, 1);
    prism_error err = {0};
    assert_int_equal(prism_image_write(img, pfm, 0, &err), PRISM_OK);
    prism_image *from_pfm = NULL;
    assert_int_equal(prism_image_read_pfm(pfm, &from_pfm, &err), PRISM_OK);
    int w = 0, h = 0, type = 0, n = 0;
    float *px = exr_read_rgb(exr, &w, &h, &type, &n);
    assert_non_null(px);
    assert_int_equal(w, 37);
    assert_int_equal(h, 23);
    assert_int_equal(n, 3);
    assert_int_equal(type, EXR_PIXEL_FLOAT);
    assert_memory_equal(px, from_pfm->pixels, sizeof(float) * 37 * 23 * 3);
    assert_memory_equal(px, img->pixels, sizeof(float) * 37 * 23 * 3);
    free(px);
    prism_image_free(from_pfm);
    prism_image_free(img);
}

static void test_half_exr_is_within_half_precision(void **state)
{
    (void)state;
    prism_image *img = test_image(64, 40);
    char exr[300];
    snprintf(exr, sizeof exr, "%s/h.exr", dir);
    write_exr(img, exr, 0);
    int w = 0, h = 0, type = 0, n = 0;
    float *px = exr_read_rgb(exr, &w, &h, &type, &n);
    assert_non_null(px);
    assert_int_equal(w, 64);
    assert_int_equal(h, 40);
    assert_int_equal(n, 3);
    assert_int_equal(type, EXR_PIXEL_HALF);
    size_t bad = 0, exact = 0;
    for (int i = 0; i < w * h * 3; i++) {
        if (!exr_within_half(img->pixels[i], px[i])) {
            if (bad++ < 5)
                print_error("texel %d: %.9g stored as %.9g\n", i, img->pixels[i], px[i]);
        }
        exact += img->pixels[i] == px[i];
    }
    assert_int_equal(bad, 0);
    assert_true(exact < (size_t)(w * h * 3)); /* it is half, not float */
    /* Half of a float file's size or less: 2 bytes a channel, not 4. */
    char exr_f[300];
    snprintf(exr_f, sizeof exr_f, "%s/h_float.exr", dir);
    write_exr(img, exr_f, 1);
    struct stat sh, sf;
    assert_int_equal(stat(exr, &sh), 0);
    assert_int_equal(stat(exr_f, &sf), 0);
    assert_true(sh.st_size < sf.st_size);
    free(px);
    prism_image_free(img);
}

/* A stream: standard output or a pipe cannot seek, so the file is whole in memory first. */
static void test_exr_through_a_pipe_is_the_same_file(void **state)
{
    (void)state;
    prism_image *img = test_image(20, 33);
    char a[300], b[300], cmd[700];
    snprintf(a, sizeof a, "%s/p_file.exr", dir);
    snprintf(b, sizeof b, "%s/p_pipe.exr", dir);
    write_exr(img, a, 1);
    snprintf(cmd, sizeof cmd, "cat > %s", b);
    FILE *pipe = popen(cmd, "w");
    assert_non_null(pipe);
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    wo.format = PRISM_FORMAT_EXR;
    wo.exr_float = 1;
    prism_error err = {0};
    assert_int_equal(prism_image_write_stream(img, pipe, "pipe", &wo, &err), PRISM_OK);
    assert_int_equal(pclose(pipe), 0);
    snprintf(cmd, sizeof cmd, "cmp -s %s %s", a, b);
    assert_int_equal(system(cmd), 0);
    prism_image_free(img);
}

static void test_full_device_names_the_cause(void **state)
{
    (void)state;
    FILE *full = fopen("/dev/full", "wb");
    if (!full) {
        print_message("no /dev/full: skipped\n");
        return;
    }
    prism_image *img = test_image(300, 200);
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    wo.format = PRISM_FORMAT_EXR;
    prism_error err = {0};
    assert_int_equal(prism_image_write_stream(img, full, "/dev/full", &wo, &err), PRISM_ERR_IO);
    fclose(full);
    assert_non_null(strstr(err.msg, "No space left on device"));
    prism_image_free(img);
}

static void test_extension_and_name_choose_exr(void **state)
{
    (void)state;
    assert_int_equal(prism_image_format_from_name("x.exr"), PRISM_FORMAT_EXR);
    assert_int_equal(prism_image_format_from_name("X.EXR"), PRISM_FORMAT_EXR);
    assert_int_equal(prism_image_format_from_name("exr"), PRISM_FORMAT_EXR);
    assert_string_equal(prism_image_format_name(PRISM_FORMAT_EXR), "exr");
    /* No temporary file is left next to the written one. */
    prism_image *img = test_image(5, 5);
    char path[300], cmd[400];
    snprintf(path, sizeof path, "%s/sub", dir);
    mkdir(path, 0700);
    snprintf(path, sizeof path, "%s/sub/t.exr", dir);
    write_exr(img, path, 0);
    snprintf(cmd, sizeof cmd, "test $(ls -A %s/sub | wc -l) -eq 1", dir);
    assert_int_equal(system(cmd), 0);
    prism_image_free(img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_float_exr_equals_the_pfm_to_the_last_bit),
        cmocka_unit_test(test_half_exr_is_within_half_precision),
        cmocka_unit_test(test_exr_through_a_pipe_is_the_same_file),
        cmocka_unit_test(test_full_device_names_the_cause),
        cmocka_unit_test(test_extension_and_name_choose_exr),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

/* test_image_jpeg.c - JPEG output (src/io/image_jpeg.c), decoded back with
 * libjpeg (jpeg_read.h): the size and colour are right, the pixels are the
 * PNG/PPM writers' sRGB codes within what the quality allows (PSNR against
 * the PPM of the same image), quality orders size and fidelity, --compat's
 * quantisation applies, and a write error names its cause. */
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

#include "io/image_io.h"
#include "io/jpeg_read.h"
#include "prism.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "jpeg");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

/* Something like a render: smooth shading, a hard-edged disc, a checker. */
static prism_image *picture(int w, int h)
{
    prism_image *img = prism_image_create(w, h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            float *p = img->pixels + 3 * ((size_t)y * w + x);
            double u = (double)x / w, v = (double)y / h;
            double r = hypot(u - 0.5, v - 0.45);
            int check = ((int)(u * 8) + (int)(v * 6)) & 1;
            if (r < 0.25) {
                double s = 1 - r / 0.25;
                p[0] = (float)(0.9 * s), p[1] = (float)(0.3 * s), p[2] = (float)(0.1 + 0.2 * s);
            } else {
                p[0] = p[1] = p[2] = check ? 0.6f : 0.08f;
                p[2] += (float)(0.2 * v);
            }
        }
    return img;
}

static unsigned char *srgb_codes(const prism_image *img, int compat)
{
    unsigned char *px = malloc((size_t)img->width * img->height * 3);
    for (int y = 0; y < img->height; y++)
        image_encode_row(img, y, compat, px + (size_t)y * img->width * 3);
    return px;
}

static double write_and_measure(const prism_image *img, const char *name, int quality, int compat, long *bytes)
{
    char path[300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    wo.jpeg_quality = quality;
    wo.compat_quantize = compat;
    prism_error err = {0};
    assert_int_equal(prism_image_write_with(img, path, &wo, &err), PRISM_OK);
    int w = 0, h = 0, comp = 0;
    unsigned char *back = jpeg_read_rgb(path, &w, &h, &comp);
    assert_non_null(back);
    assert_int_equal(w, img->width);
    assert_int_equal(h, img->height);
    assert_int_equal(comp, 3);
    unsigned char *want = srgb_codes(img, compat);
    double psnr = rgb8_psnr(want, back, (size_t)w * h * 3);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    *bytes = (long)st.st_size;
    free(want);
    free(back);
    return psnr;
}

static void test_default_quality_is_faithful(void **state)
{
    (void)state;
    prism_image *img = picture(161, 97); /* not multiples of the 8 x 8 blocks */
    long bytes;
    double psnr = write_and_measure(img, "d.jpg", 0, 0, &bytes);
    print_message("quality 90 (default): %.2f dB, %ld bytes\n", psnr, bytes);
    assert_true(psnr >= 35);
    prism_image_free(img);
}

static void test_quality_orders_size_and_fidelity(void **state)
{
    (void)state;
    prism_image *img = picture(200, 150);
    long b20, b60, b98;
    double p20 = write_and_measure(img, "q20.jpeg", 20, 0, &b20);
    double p60 = write_and_measure(img, "q60.jpeg", 60, 0, &b60);
    double p98 = write_and_measure(img, "q98.jpeg", 98, 0, &b98);
    print_message("quality 20: %.2f dB %ld B; 60: %.2f dB %ld B; 98: %.2f dB %ld B\n", p20, b20, p60, b60, p98, b98);
    assert_true(p20 < p60 && p60 < p98);
    assert_true(b20 < b60 && b60 < b98);
    assert_true(p98 >= 40);
    prism_image_free(img);
}

static void test_compat_quantisation_is_encoded(void **state)
{
    (void)state;
    prism_image *img = picture(64, 64);
    long bytes;
    /* Against the course's codes it is faithful; the sRGB codes differ by far more than JPEG's error. */
    double with_compat = write_and_measure(img, "c.jpg", 95, 1, &bytes);
    assert_true(with_compat >= 35);
    char path[300];
    snprintf(path, sizeof path, "%s/c.jpg", dir);
    int w, h, comp;
    unsigned char *back = jpeg_read_rgb(path, &w, &h, &comp);
    unsigned char *srgb = srgb_codes(img, 0);
    assert_true(rgb8_psnr(srgb, back, (size_t)w * h * 3) < 25);
    free(back);
    free(srgb);
    prism_image_free(img);
}

static void test_names_and_errors(void **state)
{
    (void)state;
    assert_int_equal(prism_image_format_from_name("a.jpg"), PRISM_FORMAT_JPEG);
    assert_int_equal(prism_image_format_from_name("a.JPEG"), PRISM_FORMAT_JPEG);
    assert_int_equal(prism_image_format_from_name("jpg"), PRISM_FORMAT_JPEG);
    assert_string_equal(prism_image_format_name(PRISM_FORMAT_JPEG), "jpeg");
    prism_image *img = picture(400, 300);
    prism_image_write_options wo;
    prism_image_write_options_default(&wo);
    wo.format = PRISM_FORMAT_JPEG;
    prism_error err = {0};
    FILE *full = fopen("/dev/full", "wb");
    if (full) {
        assert_int_equal(prism_image_write_stream(img, full, "/dev/full", &wo, &err), PRISM_ERR_IO);
        fclose(full);
        assert_non_null(strstr(err.msg, "No space left on device"));
    }
    wo.jpeg_quality = 101;
    memset(&err, 0, sizeof err);
    FILE *null = fopen("/dev/null", "wb");
    assert_int_equal(prism_image_write_stream(img, null, "/dev/null", &wo, &err), PRISM_ERR_INVALID_ARG);
    fclose(null);
    assert_non_null(strstr(err.msg, "quality"));
    prism_image_free(img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_quality_is_faithful),
        cmocka_unit_test(test_quality_orders_size_and_fidelity),
        cmocka_unit_test(test_compat_quantisation_is_encoded),
        cmocka_unit_test(test_names_and_errors),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

/* test_image_io.c - image writers: formats by extension, PFM round trip,
 * the course's quantisation, and no half-written or stray files on failure. */
#include <float.h>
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
#include "prism.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "io");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

static prism_image *gradient(int w, int h)
{
    prism_image *img = prism_image_create(w, h);
    for (int i = 0; i < w * h * 3; i++)
        img->pixels[i] = (float)i / (float)(w * h * 3) * 1.5f - 0.1f;
    return img;
}

static int count_files(void)
{
    char cmd[300];
    snprintf(cmd, sizeof cmd, "ls -A %s | wc -l", dir);
    FILE *p = popen(cmd, "r");
    int n = -1;
    if (p) {
        if (fscanf(p, "%d", &n) != 1)
            n = -1;
        pclose(p);
    }
    return n;
}

static void test_pfm_round_trip_is_exact(void **state)
{
    (void)state;
    prism_image *img = gradient(7, 5);
    char path[300];
    snprintf(path, sizeof path, "%s/a.pfm", dir);
    prism_error err = {0};
    assert_int_equal(prism_image_write(img, path, 0, &err), PRISM_OK);
    prism_image *back = NULL;
    assert_int_equal(prism_image_read_pfm(path, &back, &err), PRISM_OK);
    assert_int_equal(back->width, 7);
    assert_int_equal(back->height, 5);
    assert_memory_equal(img->pixels, back->pixels, 7 * 5 * 3 * sizeof(float));
    prism_image_free(img);
    prism_image_free(back);
}

static void test_ppm_compat_stores_floor_255_clamped(void **state)
{
    (void)state;
    prism_image *img = prism_image_create(3, 1);
    float v[9] = {0.5f, 1.7f, -0.2f, 0.999f, 0.0031f, 0.2f, 1.0f / 255, 0, 0};
    memcpy(img->pixels, v, sizeof v);
    char path[300];
    snprintf(path, sizeof path, "%s/c.ppm", dir);
    prism_error err = {0};
    assert_int_equal(prism_image_write(img, path, 1, &err), PRISM_OK);
    FILE *fp = fopen(path, "rb");
    char magic[3];
    int w, h, maxv;
    assert_int_equal(fscanf(fp, "%2s %d %d %d", magic, &w, &h, &maxv), 4);
    fgetc(fp);
    unsigned char px[9];
    assert_int_equal(fread(px, 1, 9, fp), 9);
    fclose(fp);
    /* floor(255 c) after clamping: 127, 255, 0, 254, 0, 51, 1 */
    unsigned char want[7] = {127, 255, 0, 254, 0, 51, 1};
    assert_memory_equal(px, want, 7);
    /* sRGB encoding without compat: 0.5 linear -> 0.7354 -> 188 */
    assert_int_equal(prism_image_write(img, path, 0, &err), PRISM_OK);
    fp = fopen(path, "rb");
    assert_int_equal(fscanf(fp, "%2s %d %d %d", magic, &w, &h, &maxv), 4);
    fgetc(fp);
    assert_int_equal(fread(px, 1, 9, fp), 9);
    fclose(fp);
    assert_int_equal(px[0], 188);
    prism_image_free(img);
}

static void test_png_has_signature_and_no_temp_file_remains(void **state)
{
    (void)state;
    prism_image *img = gradient(16, 9);
    char path[300];
    snprintf(path, sizeof path, "%s/b.png", dir);
    int before = count_files();
    prism_error err = {0};
    assert_int_equal(prism_image_write(img, path, 0, &err), PRISM_OK);
    FILE *fp = fopen(path, "rb");
    unsigned char sig[8];
    assert_int_equal(fread(sig, 1, 8, fp), 8);
    fclose(fp);
    assert_memory_equal(sig, "\x89PNG\r\n\x1a\n", 8);
    assert_int_equal(count_files(), before + 1);
    prism_image_free(img);
}

static void test_unknown_extension_is_rejected_without_a_file(void **state)
{
    (void)state;
    prism_image *img = gradient(2, 2);
    char path[300];
    snprintf(path, sizeof path, "%s/x.tga", dir);
    int before = count_files();
    prism_error err = {0};
    assert_int_equal(prism_image_write(img, path, 0, &err), PRISM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.msg, ".tga"));
    assert_int_equal(count_files(), before);
    prism_image_free(img);
}

static void test_unwritable_directory_reports_io_error(void **state)
{
    (void)state;
    prism_image *img = gradient(2, 2);
    prism_error err = {0};
    assert_int_equal(prism_image_write(img, "/nonexistent-dir/x.png", 0, &err), PRISM_ERR_IO);
    assert_string_equal(err.file, "/nonexistent-dir/x.png");
    prism_image_free(img);
}

static void test_truncated_pfm_is_a_parse_error(void **state)
{
    (void)state;
    char path[300];
    snprintf(path, sizeof path, "%s/t.pfm", dir);
    FILE *fp = fopen(path, "wb");
    fputs("PF\n4 4\n-1.0\n", fp);
    float f[5] = {0};
    fwrite(f, sizeof f[0], 5, fp);
    fclose(fp);
    prism_image *img = NULL;
    prism_error err = {0};
    assert_int_equal(prism_image_read_pfm(path, &img, &err), PRISM_ERR_PARSE);
    assert_null(img);
}

/* The writers' sRGB table gives exactly the transfer curve's codes: every
 * float within 4096 ulps of each of the 255 code steps (where a table could
 * be off), a million spread over (0, 1] by bit pattern, and the edges. The
 * anchor: code 128 starts at sRGB 127.5/255, linear 0.2140411. */
static void test_srgb_table_matches_the_transfer_curve(void **state)
{
    (void)state;
    size_t checked = 0, wrong = 0;
    uint32_t one_bits;
    float one = 1.0f;
    memcpy(&one_bits, &one, 4);
    uint32_t prev = 0;
    for (uint32_t b = 1; b <= one_bits; b += one_bits / 1000000) {
        float c;
        memcpy(&c, &b, 4);
        wrong += image_srgb_byte(c) != image_srgb_byte_exact(c);
        checked++;
        /* At a step of the exact code, sweep +-4096 ulps around it. */
        unsigned char code = image_srgb_byte_exact(c);
        if (b > 1 && code != prev) {
            uint32_t lo = b > one_bits / 1000000 + 4096 ? b - one_bits / 1000000 - 4096 : 1;
            for (uint32_t q = lo; q <= b + 4096; q++) {
                float x;
                memcpy(&x, &q, 4);
                wrong += image_srgb_byte(x) != image_srgb_byte_exact(x);
                checked++;
            }
        }
        prev = code;
    }
    assert_true(checked > 1000000);
    assert_int_equal(wrong, 0);
    assert_int_equal(image_srgb_byte(0.0f), 0);
    assert_int_equal(image_srgb_byte(-1.0f), 0);
    assert_int_equal(image_srgb_byte(NAN), 0);
    assert_int_equal(image_srgb_byte(1.0f), 255);
    assert_int_equal(image_srgb_byte(INFINITY), 255);
    assert_int_equal(image_srgb_byte(0.2141f), 128); /* sRGB 0.5 = 127.5/255 is linear 0.21404 */
    assert_int_equal(image_srgb_byte(0.2140f), 127);
}

/* The rule image_io.h states for compat rows, one value at a time. */
static unsigned char compat_byte(float c)
{
    double v = c > 0 ? (c < 1 ? c : 1) : 0;
    return (unsigned char)(255 * v);
}

static uint64_t rng_state = 88172645463325252ull;
static uint64_t rng(void)
{
    rng_state ^= rng_state << 13, rng_state ^= rng_state >> 7, rng_state ^= rng_state << 17;
    return rng_state;
}

/* The compat rows (SIMD for 16 values at a time, then one by one) against
 * the rule clamp to [0, 1], then (unsigned char)(255 v) in double. */
static void test_compat_rows_are_floor_255_of_the_clamped_value(void **state)
{
    (void)state;
    const float special[] = {NAN, -NAN, INFINITY, -INFINITY, -0.0f, 0.0f, 1.0f, 0.99999994f, 1.0000001f, FLT_MIN,
                             -FLT_MIN, 1e-45f, 0.5f, 1.0f / 255, 2.0f / 255, 254.0f / 255, 127.5f / 255};
    const int n_special = (int)(sizeof special / sizeof special[0]);
    for (int w = 1; w <= 40; w += 3) {
        prism_image *img = prism_image_create(w, 200);
        for (int i = 0; i < w * 200 * 3; i++) {
            uint64_t r = rng();
            if (r % 3 == 0)
                img->pixels[i] = special[(r >> 8) % (uint64_t)n_special];
            else if (r % 3 == 1) /* next to k / 255, where truncation turns */
                img->pixels[i] = nextafterf((float)((r >> 8) % 256) / 255.0f, (r >> 20) & 1 ? 2.0f : -1.0f);
            else {
                uint32_t bits = (uint32_t)(r >> 32);
                memcpy(&img->pixels[i], &bits, 4); /* any float at all */
            }
        }
        unsigned char *row = malloc((size_t)w * 3);
        for (int y = 0; y < 200; y++) {
            image_encode_row(img, y, 1, row);
            for (int i = 0; i < w * 3; i++) {
                float c = img->pixels[(size_t)y * w * 3 + i];
                if (row[i] != compat_byte(c))
                    fail_msg("width %d, value %a: %d, want %d", w, (double)c, row[i], compat_byte(c));
            }
        }
        free(row);
        prism_image_free(img);
    }
}

/* sRGB rows (8 values at a time in AVX2 where the CPU has it, the rest one
 * by one) against the transfer curve itself: every float within 300 ulps
 * of each code step, floats of any bits, values spread over (0, 1) and the
 * special ones, in rows of many widths. */
static void test_srgb_rows_match_the_transfer_curve(void **state)
{
    (void)state;
    const float special[] = {NAN, -NAN, INFINITY, -INFINITY, -0.0f, 0.0f, 1.0f, 0.99999994f, 1.0000001f, FLT_MIN,
                             -FLT_MIN, 1e-45f, 0.5f, 0.0031308f, 0.04045f, 0.2140411f, 1e-30f, 3.0f};
    const int n_special = (int)(sizeof special / sizeof special[0]);
    enum { NEAR = 300 };
    float *near = malloc(sizeof(float) * 255 * (2 * NEAR + 1));
    int n_near = 0;
    for (int k = 1; k < 256; k++) {
        double v = (k - 0.5) / 255;
        float g = (float)(v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4));
        uint32_t gb;
        memcpy(&gb, &g, 4);
        for (int d = -NEAR; d <= NEAR; d++) {
            uint32_t b = gb + (uint32_t)d;
            memcpy(&near[n_near++], &b, 4);
        }
    }
    size_t checked = 0;
    for (int w = 1; w <= 61; w += 4) {
        prism_image *img = prism_image_create(w, 120);
        for (int i = 0; i < w * 120 * 3; i++) {
            uint64_t r = rng();
            uint32_t bits = (uint32_t)(r >> 32);
            switch (r % 4) {
            case 0: img->pixels[i] = special[(r >> 8) % (uint64_t)n_special]; break;
            case 1: img->pixels[i] = near[(r >> 8) % (uint64_t)n_near]; break;
            default:
                if (r % 4 == 2)
                    bits %= 0x3f800001u; /* a float of [0, 1] */
                memcpy(&img->pixels[i], &bits, 4);
            }
        }
        unsigned char *row = malloc((size_t)w * 3);
        for (int y = 0; y < 120; y++) {
            image_encode_row(img, y, 0, row);
            for (int i = 0; i < w * 3; i++, checked++) {
                float c = img->pixels[(size_t)y * w * 3 + i];
                if (row[i] != image_srgb_byte_exact(c))
                    fail_msg("width %d, value %a: %d, want %d", w, (double)c, row[i], image_srgb_byte_exact(c));
            }
        }
        free(row);
        prism_image_free(img);
    }
    /* every float next to every step, in one long row */
    prism_image *img = prism_image_create(n_near / 3, 1);
    memcpy(img->pixels, near, sizeof(float) * (size_t)(n_near / 3 * 3));
    unsigned char *row = malloc((size_t)n_near);
    image_encode_row(img, 0, 0, row);
    for (int i = 0; i < n_near / 3 * 3; i++, checked++)
        if (row[i] != image_srgb_byte_exact(near[i]))
            fail_msg("value %a: %d, want %d", (double)near[i], row[i], image_srgb_byte_exact(near[i]));
    free(row);
    prism_image_free(img);
    free(near);
    assert_true(checked > 300000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_srgb_table_matches_the_transfer_curve),
        cmocka_unit_test(test_srgb_rows_match_the_transfer_curve),
        cmocka_unit_test(test_pfm_round_trip_is_exact),
        cmocka_unit_test(test_ppm_compat_stores_floor_255_clamped),
        cmocka_unit_test(test_png_has_signature_and_no_temp_file_remains),
        cmocka_unit_test(test_unknown_extension_is_rejected_without_a_file),
        cmocka_unit_test(test_unwritable_directory_reports_io_error),
        cmocka_unit_test(test_truncated_pfm_is_a_parse_error),
        cmocka_unit_test(test_compat_rows_are_floor_255_of_the_clamped_value),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

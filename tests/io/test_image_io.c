/* test_image_io.c - image writers: formats by extension, PFM round trip,
 * the course's quantisation, and no half-written or stray files on failure. */
#include <float.h>
#include <math.h>
#include <png.h>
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

/* The reference: the image as libpng writes it with the encoder's settings
 * (zlib level 3, the Sub filter, sRGB chunks unless compat), rows encoded
 * one value at a time by the rules image_io.h states. */
typedef struct {
    unsigned char *data;
    size_t n, cap;
} membuf;

static void mem_write(png_structp png, png_bytep data, size_t n)
{
    membuf *m = png_get_io_ptr(png);
    if (m->n + n > m->cap) {
        m->cap = (m->n + n) * 2;
        m->data = realloc(m->data, m->cap);
    }
    memcpy(m->data + m->n, data, n);
    m->n += n;
}

static void mem_flush(png_structp png) { (void)png; }

static unsigned char compat_byte(float c)
{
    double v = c > 0 ? (c < 1 ? c : 1) : 0;
    return (unsigned char)(255 * v);
}

static membuf libpng_reference(const prism_image *img, int compat)
{
    membuf m = {0};
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    unsigned char *row = malloc((size_t)img->width * 3);
    assert_non_null(row);
    if (setjmp(png_jmpbuf(png)))
        fail_msg("libpng failed on the reference");
    png_set_write_fn(png, &m, mem_write, mem_flush);
    png_set_IHDR(png, info, (png_uint_32)img->width, (png_uint_32)img->height, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (!compat)
        png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    png_set_compression_level(png, 3);
    png_set_filter(png, 0, PNG_FILTER_SUB);
    png_write_info(png, info);
    for (int y = 0; y < img->height; y++) {
        const float *src = img->pixels + (size_t)y * img->width * 3;
        for (int i = 0; i < img->width * 3; i++)
            row[i] = compat ? compat_byte(src[i]) : image_srgb_byte(src[i]);
        png_write_row(png, row);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(row);
    return m;
}

static uint64_t rng_state = 88172645463325252ull;
static uint64_t rng(void)
{
    rng_state ^= rng_state << 13, rng_state ^= rng_state >> 7, rng_state ^= rng_state << 17;
    return rng_state;
}

/* kind 0: smooth gradient; 1: noise with NaN, infinities, negatives; 2: flat; 3: blocks (long matches) */
static prism_image *test_image(int w, int h, int kind)
{
    prism_image *img = prism_image_create(w, h);
    for (int i = 0; i < w * h * 3; i++) {
        float v;
        switch (kind) {
        case 0: v = (float)i / (float)(w * h * 3) * 1.5f - 0.1f; break;
        case 1: {
            uint64_t r = rng();
            v = (r & 15) == 0 ? NAN : (r & 15) == 1 ? INFINITY : (r & 15) == 2 ? -0.0f
                : (float)((double)(r >> 11) / 9007199254740992.0 * 1.4 - 0.2);
            break;
        }
        case 2: v = 0.3f; break;
        default: v = (float)(((i / 3) % w / 16 + (i / 3) / w / 16) % 5) / 4.0f;
        }
        img->pixels[i] = v;
    }
    return img;
}

static void test_png_is_the_bytes_libpng_writes(void **state)
{
    (void)state;
    /* 1-wide (no filter), 1-high, tiny (windowBits cut, header rewritten),
     * and sizes whose data spans many 8 KiB IDAT chunks. */
    const int sizes[][2] = {{1, 1}, {1, 7}, {7, 1}, {2, 1}, {3, 200}, {200, 3}, {16, 9}, {64, 64}, {91, 77}, {512, 300}};
    char path[300];
    snprintf(path, sizeof path, "%s/same.png", dir);
    int compared = 0;
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++)
        for (int kind = 0; kind < 4; kind++)
            for (int compat = 0; compat < 2; compat++) {
                prism_image *img = test_image(sizes[s][0], sizes[s][1], kind);
                prism_error err = {0};
                assert_int_equal(prism_image_write(img, path, compat, &err), PRISM_OK);
                membuf want = libpng_reference(img, compat);
                FILE *fp = fopen(path, "rb");
                assert_non_null(fp);
                unsigned char *got = malloc(want.n + 1);
                size_t n = fread(got, 1, want.n + 1, fp);
                fclose(fp);
                if (n != want.n || memcmp(got, want.data, n) != 0)
                    fail_msg("%dx%d kind %d compat %d: %zu bytes, libpng %zu", sizes[s][0], sizes[s][1], kind, compat,
                             n, want.n);
                compared++;
                free(got);
                free(want.data);
                prism_image_free(img);
            }
    assert_int_equal(compared, 80);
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_srgb_table_matches_the_transfer_curve),
        cmocka_unit_test(test_pfm_round_trip_is_exact),
        cmocka_unit_test(test_ppm_compat_stores_floor_255_clamped),
        cmocka_unit_test(test_png_has_signature_and_no_temp_file_remains),
        cmocka_unit_test(test_unknown_extension_is_rejected_without_a_file),
        cmocka_unit_test(test_unwritable_directory_reports_io_error),
        cmocka_unit_test(test_truncated_pfm_is_a_parse_error),
        cmocka_unit_test(test_png_is_the_bytes_libpng_writes),
        cmocka_unit_test(test_compat_rows_are_floor_255_of_the_clamped_value),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

/* test_png_bands.c - the PNG writer's banded deflate (io/image_png.c): for
 * images of one row or column, odd sizes, a full frame (8 bands) and a
 * wide one of a few rows (one band), the file holds exactly the encoded
 * rows (its IDAT stream inflated by zlib, which checks the combined
 * Adler-32; and libpng's reader agrees), its chunks' CRCs are right, and 1,
 * 2 or 3 threads write the same bytes; and the bands handed in one by one
 * (image_png_band, as prism_render_write does), last first and by changing
 * workers, write those bytes too. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "cli/proc_util.h"
#include "io/image_io.h"
#include "prism.h"

static char dir[256];

static int setup(void **state)
{
    (void)state;
    pu_tempdir(dir, sizeof dir, "png");
    return dir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    pu_rmtree(dir);
    return 0;
}

static unsigned char *slurp(const char *path, size_t *n)
{
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    fseek(fp, 0, SEEK_END);
    *n = (size_t)ftell(fp);
    fseek(fp, 0, SEEK_SET);
    unsigned char *d = malloc(*n);
    assert_int_equal(fread(d, 1, *n, fp), *n);
    fclose(fp);
    return d;
}

static uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* The rows the file holds: chunks walked (CRC checked), IDAT inflated,
 * the Sub filter undone; the caller frees. */
static int idat_chunks; /* in the last file file_rows read */

static unsigned char *file_rows(const unsigned char *d, size_t n, int w, int h)
{
    idat_chunks = 0;
    assert_memory_equal(d, "\x89PNG\r\n\x1a\n", 8);
    unsigned char *z = malloc(n);
    size_t zn = 0, pos = 8;
    int seen_end = 0;
    while (pos + 12 <= n) {
        uint32_t len = be32(d + pos);
        assert_true(pos + 12 + len <= n);
        assert_int_equal(crc32(crc32(0, NULL, 0), d + pos + 4, len + 4), be32(d + pos + 8 + len));
        if (!memcmp(d + pos + 4, "IHDR", 4)) {
            assert_int_equal(be32(d + pos + 8), (uint32_t)w);
            assert_int_equal(be32(d + pos + 12), (uint32_t)h);
        } else if (!memcmp(d + pos + 4, "IDAT", 4)) {
            memcpy(z + zn, d + pos + 8, len), zn += len;
            idat_chunks++;
        } else if (!memcmp(d + pos + 4, "IEND", 4)) {
            seen_end = 1;
        }
        pos += 12 + len;
    }
    assert_true(seen_end);
    assert_int_equal(pos, n);
    size_t stride = (size_t)w * 3 + 1;
    uLongf raw_n = (uLongf)(stride * (size_t)h + 1);
    unsigned char *raw = malloc(raw_n);
    assert_int_equal(uncompress(raw, &raw_n, z, (uLong)zn), Z_OK); /* checks the Adler-32 */
    assert_int_equal(raw_n, stride * (size_t)h);
    unsigned char *rows = malloc(stride * (size_t)h);
    for (int y = 0; y < h; y++) {
        const unsigned char *f = raw + stride * (size_t)y;
        unsigned char *r = rows + (size_t)y * w * 3;
        assert_int_equal(f[0], 1); /* Sub */
        for (size_t i = 0; i < (size_t)w * 3; i++)
            r[i] = (unsigned char)(f[1 + i] + (i >= 3 ? r[i - 3] : 0));
    }
    free(z);
    free(raw);
    return rows;
}

static prism_image *test_image(int w, int h, unsigned seed)
{
    prism_image *img = prism_image_create(w, h);
    uint32_t x = seed * 2654435761u + 1;
    for (size_t i = 0; i < (size_t)w * h * 3; i++) {
        x ^= x << 13, x ^= x >> 17, x ^= x << 5;
        /* smooth runs (long matches) with noise (literals), some out of [0, 1] */
        img->pixels[i] = (i / 97) % 3 ? (float)(x % 1000) / 800.0f - 0.1f : (float)((i / 3) % 64) / 63.0f;
    }
    return img;
}

static void rows_threads_and_libpng_agree(void **state)
{
    (void)state;
    const int sizes[][2] = {{1, 1}, {1, 2}, {2, 1}, {3, 3}, {17, 5}, {5, 17}, {256, 1}, {1, 257}, {300, 201},
                            {512, 512}, {64, 1000}, {30000, 3}};
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        int w = sizes[s][0], h = sizes[s][1];
        prism_image *img = test_image(w, h, (unsigned)s);
        for (int compat = 0; compat < 2; compat++) {
            unsigned char *first = NULL;
            size_t first_n = 0;
            for (int threads = 1; threads <= 3; threads++) {
                char path[300];
                snprintf(path, sizeof path, "%s/t%d.png", dir, threads);
                prism_image_write_options wo;
                prism_image_write_options_default(&wo);
                wo.compat_quantize = compat;
                wo.n_threads = threads;
                prism_error err = {0};
                assert_int_equal(prism_image_write_with(img, path, &wo, &err), PRISM_OK);
                size_t n;
                unsigned char *d = slurp(path, &n);
                if (!first) {
                    first = d, first_n = n;
                    unsigned char *rows = file_rows(d, n, w, h), *want = malloc((size_t)w * 3);
                    /* the 512x512 image's stream is longer than one chunk holds (256 KiB) */
                    if (w == 512)
                        assert_true(idat_chunks >= 2);
                    for (int y = 0; y < h; y++) {
                        image_encode_row(img, y, compat, want);
                        assert_memory_equal(rows + (size_t)y * w * 3, want, (size_t)w * 3);
                    }
                    /* libpng's own reader takes the file and gives the same bytes */
                    png_image pi;
                    memset(&pi, 0, sizeof pi);
                    pi.version = PNG_IMAGE_VERSION;
                    assert_true(png_image_begin_read_from_file(&pi, path));
                    pi.format = PNG_FORMAT_RGB;
                    unsigned char *lp = malloc(PNG_IMAGE_SIZE(pi));
                    assert_true(png_image_finish_read(&pi, NULL, lp, 0, NULL));
                    if (compat) /* no sRGB chunk: the bytes as stored */
                        assert_memory_equal(lp, rows, (size_t)w * h * 3);
                    free(lp);
                    free(rows);
                    free(want);
                } else {
                    assert_int_equal(n, first_n);
                    assert_memory_equal(d, first, n);
                    free(d);
                }
            }
            free(first);
        }
        prism_image_free(img);
    }
}

/* The bands handed in last first, each by another worker number, then
 * written to a stream: prism_image_write_with's bytes. */
static void bands_in_any_order(void **state)
{
    (void)state;
    const int sizes[][2] = {{1, 1}, {5, 17}, {300, 201}, {512, 512}, {64, 1000}, {1280, 97}};
    for (size_t s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
        int w = sizes[s][0], h = sizes[s][1];
        prism_image *img = test_image(w, h, 7u + (unsigned)s);
        for (int compat = 0; compat < 2; compat++) {
            char path[300], streamed[300];
            snprintf(path, sizeof path, "%s/whole.png", dir);
            snprintf(streamed, sizeof streamed, "%s/bands.png", dir);
            prism_image_write_options wo;
            prism_image_write_options_default(&wo);
            wo.compat_quantize = compat;
            prism_error err = {0};
            assert_int_equal(prism_image_write_with(img, path, &wo, &err), PRISM_OK);
            int rows = image_png_band_rows(w);
            assert_true(rows > 0 && rows % 32 == 0 && (size_t)rows * ((size_t)w * 3 + 1) >= (64 << 10));
            image_png *e = image_png_begin(w, h, compat);
            assert_non_null(e);
            int n = image_png_bands(e);
            assert_int_equal(n, (h + rows - 1) / rows);
            for (int b = n - 1; b >= 0; b--)
                image_png_band(e, b, img->pixels + (size_t)b * rows * w * 3, (n - b) % 3);
            FILE *fp = fopen(streamed, "wb");
            assert_non_null(fp);
            image_sink k = {fp, 0};
            assert_int_equal(image_png_finish(e, &k, streamed, &err), PRISM_OK);
            assert_int_equal(k.failed_errno, 0);
            fclose(fp);
            image_png_free(e);
            size_t na, nb;
            unsigned char *a = slurp(path, &na), *b = slurp(streamed, &nb);
            assert_int_equal(na, nb);
            assert_memory_equal(a, b, na);
            free(a), free(b);
        }
        prism_image_free(img);
    }
}

/* A band never handed in: the encoder refuses to write a file of holes. */
static void missing_band_fails(void **state)
{
    (void)state;
    prism_image *img = test_image(40, 5000, 3);
    image_png *e = image_png_begin(40, 5000, 0);
    assert_non_null(e);
    int rows = image_png_band_rows(40), n = image_png_bands(e);
    assert_true(n >= 2);
    for (int b = 1; b < n; b++)
        image_png_band(e, b, img->pixels + (size_t)b * rows * 40 * 3, 0);
    char path[300];
    snprintf(path, sizeof path, "%s/holes.png", dir);
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    image_sink k = {fp, 0};
    prism_error err = {0};
    assert_int_not_equal(image_png_finish(e, &k, path, &err), PRISM_OK);
    fclose(fp);
    image_png_free(e);
    prism_image_free(img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(rows_threads_and_libpng_agree),
        cmocka_unit_test(bands_in_any_order),
        cmocka_unit_test(missing_band_fails),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}

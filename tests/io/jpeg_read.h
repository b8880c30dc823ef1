/* jpeg_read.h - decoding a JPEG file with libjpeg and comparing 8-bit RGB
 * images by PSNR, for the tests of image_jpeg.c and `prism render -o
 * x.jpg`. Header-only. */
#ifndef PRISM_TESTS_JPEG_READ_H
#define PRISM_TESTS_JPEG_READ_H

#include <math.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>

#include <jpeglib.h>

typedef struct {
    struct jpeg_error_mgr pub;
    jmp_buf jump;
} jpeg_read_failure;

static void jpeg_read_on_error(j_common_ptr c) { longjmp(((jpeg_read_failure *)c->err)->jump, 1); }

/* The file's pixels as 8-bit RGB rows, top first (malloc'ed); NULL when it
 * does not decode. *components is what the file holds (3 for colour). */
static unsigned char *jpeg_read_rgb(const char *path, int *width, int *height, int *components)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return NULL;
    struct jpeg_decompress_struct d;
    jpeg_read_failure f;
    unsigned char *volatile px = NULL;
    d.err = jpeg_std_error(&f.pub);
    f.pub.error_exit = jpeg_read_on_error;
    if (setjmp(f.jump)) {
        jpeg_destroy_decompress(&d);
        fclose(fp);
        free(px);
        return NULL;
    }
    jpeg_create_decompress(&d);
    jpeg_stdio_src(&d, fp);
    jpeg_read_header(&d, TRUE);
    *components = d.num_components;
    d.out_color_space = JCS_RGB;
    jpeg_start_decompress(&d);
    *width = (int)d.output_width;
    *height = (int)d.output_height;
    px = malloc((size_t)d.output_width * d.output_height * 3);
    while (px && d.output_scanline < d.output_height) {
        JSAMPROW row = px + (size_t)d.output_scanline * d.output_width * 3;
        jpeg_read_scanlines(&d, &row, 1);
    }
    jpeg_finish_decompress(&d);
    jpeg_destroy_decompress(&d);
    fclose(fp);
    return px;
}

/* Peak signal-to-noise ratio of b against a (n bytes of 8-bit samples), dB. */
static double rgb8_psnr(const unsigned char *a, const unsigned char *b, size_t n)
{
    double se = 0;
    for (size_t i = 0; i < n; i++) {
        double d = (double)a[i] - (double)b[i];
        se += d * d;
    }
    double mse = se / (double)n;
    return mse > 0 ? 10 * log10(255.0 * 255.0 / mse) : INFINITY;
}

#endif

/* image_io.h - internals of the image writers (image_io.c, image_exr.c,
 * image_jpeg.c) shared among them and with their tests. */
#ifndef PRISM_IMAGE_IO_H
#define PRISM_IMAGE_IO_H

#include <stdio.h>

#include "prism.h"

/* 8-bit sRGB code of a linear value: round(255 srgb(c)), 0 for c <= 0 or
 * NaN, 255 from 1 up. _exact evaluates the transfer curve; the other reads
 * the threshold table the writers use. They agree on every float. */
unsigned char image_srgb_byte_exact(float c);
unsigned char image_srgb_byte(float c);

/* An output stream that keeps the first failed write's errno (every later
 * write is skipped), so the caller can name the cause. */
typedef struct image_sink {
    FILE *fp;
    int failed_errno; /* 0 while every write succeeded */
} image_sink;

void image_sink_write(image_sink *k, const void *data, size_t n);
/* Row y of img as 8-bit RGB: sRGB codes, or with compat the course's floor(255 clamp(c)). */
void image_encode_row(const prism_image *img, int y, int compat, unsigned char *row);
/* The same for a row of width pixels at src (3 floats a pixel). */
void image_encode_floats(const float *src, int width, int compat, unsigned char *row);

/* An encoder writing into a sink; PRISM_OK when only the sink failed. */
typedef prism_status (*image_encode_fn)(image_sink *k, void *ctx, const char *name, prism_error *err);
/* fn(ctx) into fp, flushed; a failed write named by its errno. */
prism_status image_encode_stream(FILE *fp, const char *name, image_encode_fn fn, void *ctx, prism_error *err);
/* fn(ctx) into path through a temporary file renamed into place: whole or
 * not at all, no temporary file left on any error. */
prism_status image_encode_file(const char *path, image_encode_fn fn, void *ctx, prism_error *err);
/* wo with the format of path's extension where wo->format is -1; an
 * unknown one is an error naming the extension. */
prism_status image_write_options_for(const char *path, const prism_image_write_options *wo,
                                     prism_image_write_options *out, prism_error *err);
/* The format and JPEG quality in their ranges. */
prism_status image_write_options_check(const prism_image_write_options *wo, const char *name, prism_error *err);

/* PNG (image_png.c). The rows go in bands of image_png_band_rows(width)
 * rows (a multiple of 32), the last one shorter: image_png_begin, then
 * image_png_band once for each band (from any thread, worker being the
 * caller's number below PARALLEL_MAX_THREADS, one band at a time a
 * worker), then image_png_finish writes the file. The same bytes for the
 * same pixels whoever hands the bands in, in whatever order. */
typedef struct image_png image_png;
int image_png_band_rows(int width);
image_png *image_png_begin(int width, int height, int compat); /* NULL: out of memory */
int image_png_bands(const image_png *e);
/* Band band's rows (3 floats a pixel, width pixels a row, one row after the other). */
void image_png_band(image_png *e, int band, const float *rows, int worker);
prism_status image_png_finish(image_png *e, image_sink *k, const char *name, prism_error *err);
void image_png_free(image_png *e);
/* The whole image in bands on n_threads threads. */
prism_status image_write_png(image_sink *k, const prism_image *img, int compat, int n_threads, const char *name,
                             prism_error *err);

/* The encoders of image_exr.c and image_jpeg.c. Each returns PRISM_OK when
 * only the sink failed (the caller names its errno), else the error. */
prism_status image_write_exr(image_sink *k, const prism_image *img, int use_float, const char *name,
                             prism_error *err);
prism_status image_write_jpeg(image_sink *k, const prism_image *img, int compat, int quality, const char *name,
                              prism_error *err);

#endif

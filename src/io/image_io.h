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

/* The encoders of image_exr.c and image_jpeg.c. Each returns PRISM_OK when
 * only the sink failed (the caller names its errno), else the error. */
prism_status image_write_exr(image_sink *k, const prism_image *img, int use_float, const char *name,
                             prism_error *err);
prism_status image_write_jpeg(image_sink *k, const prism_image *img, int compat, int quality, const char *name,
                              prism_error *err);

#endif

/* image_io.h - internals of image_io.c shared with its tests. */
#ifndef PRISM_IMAGE_IO_H
#define PRISM_IMAGE_IO_H

/* 8-bit sRGB code of a linear value: round(255 srgb(c)), 0 for c <= 0 or
 * NaN, 255 from 1 up. _exact evaluates the transfer curve; the other reads
 * the threshold table the writers use. They agree on every float. */
unsigned char image_srgb_byte_exact(float c);
unsigned char image_srgb_byte(float c);

#endif

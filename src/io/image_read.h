/* image_read.h - reading image files (image_read.c): PNG and BMP decoded
 * into float RGB for textures and cube maps. Writing is prism_image_write
 * (image_io.c). */
#ifndef PRISM_IMAGE_READ_H
#define PRISM_IMAGE_READ_H

#include "prism.h"
#include "../base/memory_budget.h"

/* Largest accepted width or height, in pixels. */
#define IMAGE_MAX_SIDE 16384

/* Decodes the .png or .bmp file at path into *texels (malloc'ed, 3 floats per
 * pixel, the top row first): the stored values / 255 (or / 65535 for 16-bit
 * PNG), no sRGB decoding (the course renderer uses raw values). The texels'
 * bytes are taken from budget (NULL: no budget) once the header gives the
 * size, before decoding. Errors: PRISM_ERR_IO (unreadable, not an image),
 * PRISM_ERR_PARSE (a broken container), PRISM_ERR_RANGE (too large),
 * PRISM_ERR_LIMIT (past the budget), PRISM_ERR_NOMEM. */
prism_status image_read_rgb(const char *path, memory_budget *budget, int *width, int *height, float **texels,
                            prism_error *err);

#endif

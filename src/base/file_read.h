/* file_read.h - reading an input file whole (scene, mesh or texture). */
#ifndef PRISM_FILE_READ_H
#define PRISM_FILE_READ_H

#include <stddef.h>

#include "prism.h"

/* Reads the regular file at path into a NUL-terminated malloc'ed buffer
 * (*size excludes the NUL). A FIFO or device is refused: it could block or
 * never end. what names the file's role in messages ("scene", "mesh",
 * "texture"); a file larger than max_bytes is a PRISM_ERR_RANGE error. */
prism_status read_regular_file(const char *path, const char *what, size_t max_bytes, char **data, size_t *size,
                               prism_error *err);

#endif

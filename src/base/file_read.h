/* file_read.h - reading an input file whole (scene, mesh or texture). */
#ifndef PRISM_FILE_READ_H
#define PRISM_FILE_READ_H

#include <stdbool.h>
#include <stddef.h>

#include "prism.h"

/* Reads the regular file at path into a NUL-terminated malloc'ed buffer
 * (*size excludes the NUL). A FIFO or device is refused: it could block or
 * never end. what names the file's role in messages ("scene", "mesh",
 * "texture"); a file larger than max_bytes is a PRISM_ERR_RANGE error. */
prism_status read_regular_file(const char *path, const char *what, size_t max_bytes, char **data, size_t *size,
                               prism_error *err);

/* A whole input file, read-only: mapped from the page cache where it can
 * be, else read as read_regular_file reads it; NUL-terminated either way
 * (data[size] == 0). The same checks and messages as read_regular_file.
 * Release with file_view_close. */
typedef struct {
    const char *data;
    size_t size;
    bool mapped;
} file_view;

prism_status file_view_open(const char *path, const char *what, size_t max_bytes, file_view *v, prism_error *err);
void file_view_close(file_view *v);

#endif

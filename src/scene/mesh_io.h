/* mesh_io.h - triangle-mesh file loaders (ply.c, obj.c) and their shared
 * file reader (mesh_api.c). The public entry is prism_mesh_load in prism.h.
 * Polygons are fan-triangulated in file order (shared/formats/rays.md). */
#ifndef PRISM_MESH_IO_H
#define PRISM_MESH_IO_H

#include <stddef.h>

#include "prism.h"
#include "mesh.h"

/* Reads a whole file into a NUL-terminated malloc'ed buffer (*size excludes the NUL). */
prism_status mesh_read_file(const char *path, char **data, size_t *size, prism_error *err);

/* Parse a file image; name is used in error messages only. On success *out
 * is a new mesh (positions, indices, and normals/uvs when the file has them). */
prism_status ply_parse(const char *name, const char *data, size_t size, mesh **out, prism_error *err);
prism_status obj_parse(const char *name, const char *data, size_t size, mesh **out, prism_error *err);

prism_status ply_load(const char *path, mesh **out, prism_error *err);
prism_status obj_load(const char *path, mesh **out, prism_error *err);

#endif

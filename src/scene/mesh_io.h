/* mesh_io.h - triangle-mesh file parsers (ply.c, obj.c). The public entry,
 * which reads the file (file_read.h) and picks one, is prism_mesh_load.
 * Polygons are fan-triangulated in file order (shared/formats/rays.md). */
#ifndef PRISM_MESH_IO_H
#define PRISM_MESH_IO_H

#include <stddef.h>

#include "prism.h"
#include "mesh.h"

#define MESH_MAX_FILE_BYTES ((size_t)1 << 40) /* far past any mesh that fits in memory */

/* Parse a file image; name is used in error messages only. On success *out
 * is a new mesh (positions, indices, and normals/uvs when the file has them). */
prism_status ply_parse(const char *name, const char *data, size_t size, mesh **out, prism_error *err);
prism_status obj_parse(const char *name, const char *data, size_t size, mesh **out, prism_error *err);

#endif

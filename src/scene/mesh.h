/* mesh.h - triangle meshes as loaded from .ray trimeshes, PLY and OBJ files.
 * Positions are single precision (the kernel's format); attributes are
 * optional and read only for the final hit. The BVH over the triangles is
 * built by accel/ and owned by the mesh. */
#ifndef PRISM_MESH_H
#define PRISM_MESH_H

#include <stddef.h>
#include <stdint.h>

#include "prism.h"

struct mesh_bvh;

typedef struct prism_mesh {
    size_t n_vertices;
    size_t n_triangles;
    float *positions;          /* 3 * n_vertices */
    uint32_t *indices;         /* 3 * n_triangles, each < n_vertices */
    float *normals;            /* 3 * n_vertices, or NULL: shading normals */
    float *uvs;                /* 2 * n_vertices, or NULL */
    uint32_t *vertex_material; /* n_vertices scene material ids, or NULL (per-vertex materials) */
    struct mesh_bvh *bvh;      /* built by scene_prepare (mesh_bvh_build); NULL until then */
} prism_mesh;

typedef prism_mesh mesh;

/* Allocates the arrays for the given counts (attributes NULL); NULL on
 * overflow or out of memory. */
mesh *mesh_create(size_t n_vertices, size_t n_triangles);
void mesh_free(mesh *m);
/* Per-vertex normals = normalized sum of adjacent face normals (area weighted). */
int mesh_generate_normals(mesh *m);

#endif

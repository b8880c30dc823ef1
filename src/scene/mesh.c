/* mesh.c - mesh storage: allocation, release and generated vertex normals.
 * Loaders (ply.c, obj.c, the .ray trimesh) fill these arrays. */
#include "mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../accel/mesh_bvh.h"
#include "../base/big_malloc.h"

mesh *mesh_create(size_t n_vertices, size_t n_triangles)
{
    if (n_vertices > SIZE_MAX / (3 * sizeof(float)) || n_triangles > SIZE_MAX / (3 * sizeof(uint32_t)))
        return NULL;
    mesh *m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    m->n_vertices = n_vertices;
    m->n_triangles = n_triangles;
    m->positions = big_malloc((n_vertices ? n_vertices : 1) * 3 * sizeof(float));
    m->indices = malloc((n_triangles ? n_triangles : 1) * 3 * sizeof(uint32_t));
    if (!m->positions || !m->indices) {
        mesh_free(m);
        return NULL;
    }
    return m;
}

void mesh_free(mesh *m)
{
    if (!m)
        return;
    if (m->bvh)
        mesh_bvh_free(m->bvh);
    free(m->positions);
    free(m->indices);
    free(m->normals);
    free(m->uvs);
    free(m->vertex_material);
    free(m);
}

int mesh_generate_normals(mesh *m)
{
    float *n = calloc(m->n_vertices ? m->n_vertices * 3 : 1, sizeof(float));
    if (!n)
        return -1;
    for (size_t t = 0; t < m->n_triangles; t++) {
        const uint32_t *ix = m->indices + 3 * t;
        const float *a = m->positions + 3 * ix[0], *b = m->positions + 3 * ix[1], *c = m->positions + 3 * ix[2];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        /* Unnormalized cross product: its length weights each face by area. */
        double fn[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        for (int k = 0; k < 3; k++)
            for (int j = 0; j < 3; j++)
                n[3 * ix[k] + j] += (float)fn[j];
    }
    for (size_t v = 0; v < m->n_vertices; v++) {
        float *p = n + 3 * v;
        double len = sqrt((double)p[0] * p[0] + (double)p[1] * p[1] + (double)p[2] * p[2]);
        if (len > 0)
            for (int j = 0; j < 3; j++)
                p[j] = (float)(p[j] / len);
    }
    free(m->normals);
    m->normals = n;
    return 0;
}

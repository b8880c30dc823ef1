/* fuzz_common.h - checks shared by the libFuzzer targets: invariants that a
 * loader's result or error must satisfy. A violated invariant aborts, which
 * libFuzzer records as a crash with its input. Built only by fuzz/build.sh. */
#ifndef PRISM_FUZZ_COMMON_H
#define PRISM_FUZZ_COMMON_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "prism.h"
#include "scene/mesh.h"

/* Aborts with a message naming the broken invariant. */
#define FUZZ_CHECK(cond, ...)                                                                                          \
    do {                                                                                                               \
        if (!(cond)) {                                                                                                 \
            fprintf(stderr, "fuzz invariant failed: %s: ", #cond);                                                   \
            fprintf(stderr, __VA_ARGS__);                                                                              \
            fputc('\n', stderr);                                                                                       \
            abort();                                                                                                   \
        }                                                                                                              \
    } while (0)

/* PRISM_FUZZ_BVH=0 in the environment keeps the mesh BVH (src/accel) out of
 * the runs, to fuzz the loaders past a known accelerator bug. */
static inline int fuzz_bvh_enabled(void)
{
    const char *e = getenv("PRISM_FUZZ_BVH");
    return !(e && e[0] == '0');
}

/* A failed load must say why (a non-empty message) and where (the file name
 * given), and its status must be one a loader may return. */
static inline void fuzz_check_error(prism_status st, const prism_error *err, const char *name)
{
    FUZZ_CHECK(st == err->code, "status %d but error code %d (%s)", (int)st, (int)err->code, err->msg);
    FUZZ_CHECK(st == PRISM_ERR_PARSE || st == PRISM_ERR_RANGE || st == PRISM_ERR_IO || st == PRISM_ERR_NOMEM ||
                   st == PRISM_ERR_INVALID_ARG,
               "unexpected status %d", (int)st);
    FUZZ_CHECK(err->msg[0] != '\0', "empty error message");
    FUZZ_CHECK(strcmp(err->file, name) == 0, "error names file '%s', not '%s' (%s)", err->file, name, err->msg);
}

/* A loaded mesh: every index in range, every coordinate finite. */
static inline void fuzz_check_mesh(const mesh *m)
{
    FUZZ_CHECK(m != NULL, "OK without a mesh");
    FUZZ_CHECK(m->n_vertices == 0 || m->positions, "no positions");
    for (size_t i = 0; i < 3 * m->n_vertices; i++)
        FUZZ_CHECK(isfinite(m->positions[i]), "position %zu not finite", i / 3);
    for (size_t i = 0; i < 3 * m->n_triangles; i++)
        FUZZ_CHECK(m->indices[i] < m->n_vertices, "index %u of triangle %zu >= %zu vertices", m->indices[i], i / 3,
                   m->n_vertices);
    if (m->normals)
        for (size_t i = 0; i < 3 * m->n_vertices; i++)
            FUZZ_CHECK(isfinite(m->normals[i]), "normal %zu not finite", i / 3);
    if (m->uvs)
        for (size_t i = 0; i < 2 * m->n_vertices; i++)
            FUZZ_CHECK(isfinite(m->uvs[i]), "uv %zu not finite", i / 2);
}

/* Builds the BVH of a loaded mesh and traces a few rays from its bounding
 * box centre and from outside: hits must lie in [tnear, tfar] on a real
 * triangle. Exercises the accelerator on whatever geometry a file can hold. */
static inline void fuzz_trace_mesh(const mesh *m, int spatial_splits)
{
    /* Small meshes only: the BVH build dominates the time otherwise. */
    if (m->n_triangles == 0 || m->n_triangles > 256 || !fuzz_bvh_enabled())
        return;
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < m->n_vertices; i++)
        for (int k = 0; k < 3; k++) {
            float v = m->positions[3 * i + k];
            lo[k] = v < lo[k] ? v : lo[k];
            hi[k] = v > hi[k] ? v : hi[k];
        }
    prism_error err;
    memset(&err, 0, sizeof err);
    prism_bvh_options bo = {spatial_splits, 1};
    prism_accel *acc = NULL;
    prism_status st = prism_accel_build(m, &bo, &acc, &err);
    if (st != PRISM_OK) {
        FUZZ_CHECK(st == PRISM_ERR_NOMEM || st == PRISM_ERR_RANGE, "BVH build failed with %d: %s", (int)st, err.msg);
        return;
    }
    enum { N = 14 };
    static const float dirs[N][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},   {0, -1, 0},  {0, 0, 1},
                                     {0, 0, -1}, {1, 1, 1},  {-1, 1, -1}, {1, -1, 1},  {0.3f, 0.2f, -0.9f},
                                     {1, 1, 0},  {0, 1, 1},  {1, 0, 1},   {-0.5f, -0.5f, 0.7f}};
    prism_ray_record rays[2 * N];
    for (int i = 0; i < N; i++) {
        float c[3];
        for (int k = 0; k < 3; k++)
            c[k] = 0.5f * lo[k] + 0.5f * hi[k];
        rays[i] = (prism_ray_record){c[0], c[1], c[2], 0, dirs[i][0], dirs[i][1], dirs[i][2], INFINITY};
        /* Aimed at the first vertex of triangle i from along -dir, through vertices and edges. */
        const float *v = m->positions + 3 * (size_t)m->indices[3 * ((size_t)i % m->n_triangles)];
        rays[N + i] = (prism_ray_record){v[0] - dirs[i][0], v[1] - dirs[i][1], v[2] - dirs[i][2], 0,
                                         dirs[i][0], dirs[i][1], dirs[i][2], 1e30f};
    }
    prism_hit_record hits[2 * N];
    uint8_t occ[2 * N];
    prism_accel_intersect(acc, rays, 2 * N, hits, 1);
    prism_accel_occluded(acc, rays, 2 * N, occ, 1);
    for (int i = 0; i < 2 * N; i++) {
        if (hits[i].prim == 0xffffffffu) {
            FUZZ_CHECK(isinf(hits[i].t), "miss with t = %g", (double)hits[i].t);
            continue;
        }
        FUZZ_CHECK(hits[i].prim < m->n_triangles, "hit prim %u of %zu", hits[i].prim, m->n_triangles);
        FUZZ_CHECK(hits[i].t >= rays[i].tnear && hits[i].t <= rays[i].tfar, "hit t %g outside [%g, %g]",
                   (double)hits[i].t, (double)rays[i].tnear, (double)rays[i].tfar);
        FUZZ_CHECK(occ[i], "ray %d hits triangle %u at t %g but is not occluded", i, hits[i].prim, (double)hits[i].t);
    }
    prism_accel_free(acc);
}

/* A mesh parser's signature (scene/mesh_io.h). */
typedef prism_status (*fuzz_mesh_parser)(const char *name, const char *data, size_t size, mesh **out,
                                         prism_error *err);

/* One input to a mesh parser, NUL-terminated as read_regular_file gives a
 * file: a failure must be a well-formed error (naming a line when
 * lines_required: text formats), a success a valid mesh whose BVH traces. */
static inline void fuzz_mesh_input(const uint8_t *data, size_t size, const char *name, fuzz_mesh_parser parse,
                                   int lines_required)
{
    char *buf = malloc(size + 1);
    if (!buf)
        return;
    memcpy(buf, data, size);
    buf[size] = '\0';
    prism_error err;
    memset(&err, 0, sizeof err);
    mesh *m = NULL;
    prism_status st = parse(name, buf, size, &m, &err);
    if (st != PRISM_OK) {
        fuzz_check_error(st, &err, name);
        FUZZ_CHECK(m == NULL, "failed parse returned a mesh");
        FUZZ_CHECK(!lines_required || err.line >= 1 || st == PRISM_ERR_NOMEM || st == PRISM_ERR_RANGE,
                   "error without a line: %s", err.msg);
    } else {
        fuzz_check_mesh(m);
        fuzz_trace_mesh(m, size & 1);
        mesh_free(m);
    }
    free(buf);
}

#endif

/* mesh_api.c - the public mesh and ray-kernel API of prism.h (prism_mesh_*,
 * prism_accel_*): file dispatch to ply.c/obj.c, and batch tracing of ray
 * records over the triangle BVH of accel/mesh_bvh.h on the thread pool. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "../accel/mesh_bvh.h"
#include "../accel/mesh_bvh_packet.h"
#include "../accel/mesh_bvh_stream.h"
#include "mesh.h"
#include "../base/file_read.h"
#include "mesh_io.h"
#include "../base/error.h"
#include "../base/parallel.h"

/* A mesh file parsed by parse: one reader for both formats. */
static prism_status load_with(const char *path,
                              prism_status (*parse)(const char *, const char *, size_t, mesh **, prism_error *),
                              mesh **out, prism_error *err)
{
    file_view v;
    prism_status st = file_view_open(path, "mesh", MESH_MAX_FILE_BYTES, &v, err);
    if (st)
        return st;
    st = parse(path, v.data, v.size, out, err);
    file_view_close(&v);
    return st;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcasecmp(s + a - b, suffix) == 0;
}

prism_status prism_mesh_load(const char *path, prism_mesh **out, prism_error *err)
{
    if (!path || !out)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, path, 0, 0, "no path or output");
    *out = NULL;
    if (ends_with(path, ".ply"))
        return load_with(path, ply_parse, out, err);
    if (ends_with(path, ".obj"))
        return load_with(path, obj_parse, out, err);
    return prism_set_error(err, PRISM_ERR_INVALID_ARG, path, 0, 0, "unknown mesh format (want .ply or .obj)");
}

void prism_mesh_free(prism_mesh *m) { mesh_free(m); }
size_t prism_mesh_triangle_count(const prism_mesh *m) { return m ? m->n_triangles : 0; }
size_t prism_mesh_vertex_count(const prism_mesh *m) { return m ? m->n_vertices : 0; }

struct prism_accel {
    mesh_bvh *bvh; /* owned */
};

prism_status prism_accel_build(const prism_mesh *m, const prism_bvh_options *opt, prism_accel **out, prism_error *err)
{
    if (!m || !out)
        return prism_set_error(err, PRISM_ERR_INVALID_ARG, NULL, 0, 0, "no mesh or output");
    *out = NULL;
    prism_accel *a = calloc(1, sizeof *a);
    if (!a)
        return prism_set_error(err, PRISM_ERR_NOMEM, NULL, 0, 0, "out of memory");
    mesh_bvh_options o = {.spatial_splits = opt ? opt->spatial_splits : 0, .n_threads = opt ? opt->n_threads : 0};
    prism_status st = PRISM_OK;
    a->bvh = mesh_bvh_build(m->positions, m->n_vertices, m->indices, m->n_triangles, &o, &st);
    if (!a->bvh) {
        free(a);
        return prism_set_error(err, st, NULL, 0, 0, "BVH build failed: %s", prism_status_string(st));
    }
    *out = a;
    return PRISM_OK;
}

void prism_accel_free(prism_accel *a)
{
    if (!a)
        return;
    mesh_bvh_free(a->bvh);
    free(a);
}

void prism_accel_get_stats(const prism_accel *a, prism_accel_stats *stats) { mesh_bvh_stats(a->bvh, stats); }

/* ---- batch tracing ---- */

#define CHUNK 1024 /* rays per work item: large enough to amortize the atomic */
/* Any-hit packets: the kernel regroups windows of several scanlines by
 * origin (mesh_bvh_packet_order.h), which needs work items of several
 * windows. */
#define OCCLUDED_PACKETS_CHUNK 32768

/* How a batch of records is traced: ray by ray, as packets of consecutive
 * records (coherent rays), or as streams (incoherent rays). */
typedef enum { BATCH_SINGLE, BATCH_PACKETS, BATCH_STREAM } batch_mode;

typedef struct {
    const mesh_bvh *bvh;
    const prism_ray_record *rays;
    size_t n;
    prism_hit_record *hits;
    uint8_t *occ;
    batch_mode mode;
    size_t chunk; /* records per work item */
} batch;

/* n <= PRISM_PACKET_SIZE records through the packet kernel. */
static void trace_packet(const mesh_bvh *bvh, const prism_ray_record *rays, unsigned active, prism_hit_record *hits,
                         uint8_t *occ)
{
    mesh_ray8 p;
    _Static_assert(sizeof(prism_ray_record) == 8 * sizeof(float), "records are 8 floats");
    if (active == (1u << MESH_PACKET_SIZE) - 1) {
        mesh_ray8_load(&p, &rays->ox, MESH_PACKET_SIZE);
    } else {
        memset(&p, 0, sizeof p);
        for (unsigned m = active; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            const prism_ray_record *r = &rays[i];
            p.org[0][i] = r->ox, p.org[1][i] = r->oy, p.org[2][i] = r->oz;
            p.dir[0][i] = r->dx, p.dir[1][i] = r->dy, p.dir[2][i] = r->dz;
            p.tnear[i] = r->tnear, p.tfar[i] = r->tfar;
        }
    }
    if (hits) {
        mesh_hit h[MESH_PACKET_SIZE];
        unsigned hit = mesh_bvh_intersect_packet(bvh, &p, active, h);
        for (unsigned m = active; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            hits[i].t = (hit >> i) & 1 ? h[i].t : INFINITY;
            hits[i].prim = (hit >> i) & 1 ? h[i].prim : 0xffffffffu;
        }
    } else {
        unsigned o = mesh_bvh_occluded_packet(bvh, &p, active);
        for (unsigned m = active; m; m &= m - 1) {
            int i = __builtin_ctz(m);
            occ[i] = (o >> i) & 1;
        }
    }
}

static void trace_range(batch *b, size_t i0, size_t i1)
{
    if (b->mode != BATCH_SINGLE) {
        _Static_assert(sizeof(prism_hit_record) == sizeof(mesh_hit_record) &&
                           offsetof(prism_hit_record, prim) == offsetof(mesh_hit_record, prim),
                       "hit records have one layout");
        const float *rec = &b->rays[i0].ox;
        bool stream = b->mode == BATCH_STREAM;
        if (b->hits)
            (stream ? mesh_bvh_intersect_stream : mesh_bvh_intersect_records)(b->bvh, rec, i1 - i0,
                                                                             (mesh_hit_record *)(b->hits + i0));
        else
            (stream ? mesh_bvh_occluded_stream : mesh_bvh_occluded_records)(b->bvh, rec, i1 - i0, b->occ + i0);
        return;
    }
    for (size_t i = i0; i < i1; i++) {
        const prism_ray_record *r = &b->rays[i];
        const float o[3] = {r->ox, r->oy, r->oz}, d[3] = {r->dx, r->dy, r->dz};
        if (b->hits) {
            mesh_hit h;
            if (mesh_bvh_intersect(b->bvh, o, d, r->tnear, r->tfar, &h)) {
                b->hits[i].t = h.t;
                b->hits[i].prim = h.prim;
            } else {
                b->hits[i].t = INFINITY;
                b->hits[i].prim = 0xffffffffu;
            }
        } else {
            b->occ[i] = mesh_bvh_occluded(b->bvh, o, d, r->tnear, r->tfar, NULL, NULL) ? 1 : 0;
        }
    }
}

static void batch_job(void *ctx, size_t job, int worker)
{
    (void)worker;
    batch *b = ctx;
    size_t i0 = job * b->chunk, i1 = i0 + b->chunk < b->n ? i0 + b->chunk : b->n;
    trace_range(b, i0, i1);
}

static void run_batch(const prism_accel *a, const prism_ray_record *rays, size_t n, prism_hit_record *hits,
                      uint8_t *occ, batch_mode mode, int n_threads)
{
    batch b = {a->bvh, rays, n, hits, occ, mode, occ && mode == BATCH_PACKETS ? OCCLUDED_PACKETS_CHUNK : CHUNK};
    n_threads = parallel_thread_count(n_threads);
    if (n_threads > 64)
        n_threads = 64;
    parallel_for((n + b.chunk - 1) / b.chunk, n_threads, batch_job, &b);
}

void prism_accel_intersect(const prism_accel *a, const prism_ray_record *rays, size_t n, prism_hit_record *hits,
                           int n_threads)
{
    run_batch(a, rays, n, hits, NULL, BATCH_SINGLE, n_threads);
}

void prism_accel_occluded(const prism_accel *a, const prism_ray_record *rays, size_t n, uint8_t *occluded,
                          int n_threads)
{
    run_batch(a, rays, n, NULL, occluded, BATCH_SINGLE, n_threads);
}

void prism_accel_intersect_packet(const prism_accel *a, const prism_ray_record *rays, unsigned active,
                                  prism_hit_record *hits)
{
    trace_packet(a->bvh, rays, active & ((1u << PRISM_PACKET_SIZE) - 1), hits, NULL);
}

void prism_accel_occluded_packet(const prism_accel *a, const prism_ray_record *rays, unsigned active,
                                 uint8_t *occluded)
{
    trace_packet(a->bvh, rays, active & ((1u << PRISM_PACKET_SIZE) - 1), NULL, occluded);
}

void prism_accel_intersect_packets(const prism_accel *a, const prism_ray_record *rays, size_t n,
                                   prism_hit_record *hits, int n_threads)
{
    run_batch(a, rays, n, hits, NULL, BATCH_PACKETS, n_threads);
}

void prism_accel_occluded_packets(const prism_accel *a, const prism_ray_record *rays, size_t n, uint8_t *occluded,
                                  int n_threads)
{
    run_batch(a, rays, n, NULL, occluded, BATCH_PACKETS, n_threads);
}

void prism_accel_intersect_stream(const prism_accel *a, const prism_ray_record *rays, size_t n, prism_hit_record *hits,
                                  int n_threads)
{
    run_batch(a, rays, n, hits, NULL, BATCH_STREAM, n_threads);
}

void prism_accel_occluded_stream(const prism_accel *a, const prism_ray_record *rays, size_t n, uint8_t *occluded,
                                  int n_threads)
{
    run_batch(a, rays, n, NULL, occluded, BATCH_STREAM, n_threads);
}

int prism_accel_packet_width(const prism_accel *a) { return mesh_bvh_packet_width(a->bvh); }

/* embree_trace.c - the reference tracer for bench/: the same ray files as
 * `prism trace-rays`, traced by Embree 3 (rtcIntersect1 / rtcOccluded1 in a
 * single-threaded loop, default device, RTC_BUILD_QUALITY_MEDIUM scene).
 * Prints the same key=value line. Mesh loading uses prism's loader. */
#include <embree3/rtcore.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "prism.h"
#include "scene/mesh.h"

typedef struct {
    float ox, oy, oz, tnear, dx, dy, dz, tfar;
} ray_rec;

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* CPU time of this thread (tracing is single-threaded by default): on a shared
 * machine it ignores time spent descheduled. */
static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    const char *mesh_path = NULL, *rays_path = NULL, *out_path = NULL;
    int occluded = 0, repeat = 1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-o") && i + 1 < argc)
            out_path = argv[++i];
        else if (!strcmp(argv[i], "--occluded"))
            occluded = 1;
        else if (!strcmp(argv[i], "--repeat") && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else if (!mesh_path)
            mesh_path = argv[i];
        else
            rays_path = argv[i];
    }
    if (!mesh_path || !rays_path || !out_path || repeat < 1) {
        fprintf(stderr, "usage: embree_trace MESH RAYS -o OUT [--occluded] [--repeat N]\n");
        return 2;
    }
    prism_error err;
    memset(&err, 0, sizeof err);
    prism_mesh *m;
    if (prism_mesh_load(mesh_path, &m, &err)) {
        char msg[1200];
        prism_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "embree_trace: %s\n", msg);
        return 1;
    }
    FILE *f = fopen(rays_path, "rb");
    if (!f)
        return 1;
    fseek(f, 0, SEEK_END);
    size_t n = (size_t)ftell(f) / sizeof(ray_rec);
    rewind(f);
    ray_rec *rays = malloc(n * sizeof *rays + 1);
    if (fread(rays, sizeof *rays, n, f) != n)
        return 1;
    fclose(f);

    /* EMBREE_CONFIG passes a device configuration, e.g. "verbose=2" for
     * Embree's own build statistics (SAH cost, leaf fill). */
    RTCDevice dev = rtcNewDevice(getenv("EMBREE_CONFIG"));
    double t0 = now_s();
    RTCScene scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    float *vb = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                        m->n_vertices);
    memcpy(vb, m->positions, m->n_vertices * 3 * sizeof(float));
    unsigned *ib = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                           m->n_triangles);
    memcpy(ib, m->indices, m->n_triangles * 3 * sizeof(unsigned));
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene);
    double build_s = now_s() - t0;

    size_t rec = occluded ? 1 : 8;
    unsigned char *out = malloc(n * rec + 1);
    double best = 0, best_cpu = 0;
    for (int r = 0; r < repeat; r++) {
        double s = now_s(), sc = cpu_s();
        struct RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        for (size_t i = 0; i < n; i++) {
            const ray_rec *q = &rays[i];
            if (occluded) {
                struct RTCRay ray = {q->ox, q->oy, q->oz, q->tnear, q->dx, q->dy, q->dz, 0, q->tfar, -1u, 0, 0};
                rtcOccluded1(scene, &ctx, &ray);
                out[i] = ray.tfar == -INFINITY;
            } else {
                struct RTCRayHit rh;
                rh.ray = (struct RTCRay){q->ox, q->oy, q->oz, q->tnear, q->dx, q->dy, q->dz, 0, q->tfar, -1u, 0, 0};
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
                rtcIntersect1(scene, &ctx, &rh);
                float t = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? INFINITY : rh.ray.tfar;
                uint32_t p = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? 0xffffffffu : rh.hit.primID;
                memcpy(out + 8 * i, &t, 4);
                memcpy(out + 8 * i + 4, &p, 4);
            }
        }
        double dt = now_s() - s, dc = cpu_s() - sc;
        if (r == 0 || dt < best)
            best = dt;
        if (r == 0 || dc < best_cpu)
            best_cpu = dc;
    }
    f = fopen(out_path, "wb");
    if (!f || fwrite(out, 1, n * rec, f) != n * rec)
        return 1;
    fclose(f);
    printf("triangles=%zu rays=%zu build_ms=%.2f trace_ms=%.2f trace_cpu_ms=%.2f repeat=%d mrays_per_s=%.3f kind=%s threads=1\n",
           m->n_triangles, n, 1e3 * build_s, 1e3 * best, 1e3 * best_cpu, repeat, best > 0 ? (double)n / best * 1e-6 : 0.0,
           occluded ? "occluded" : "closest");
    rtcReleaseScene(scene);
    rtcReleaseDevice(dev);
    free(out);
    free(rays);
    prism_mesh_free(m);
    return 0;
}

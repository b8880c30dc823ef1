/* cmd_trace_rays.c - `prism trace-rays`: traces a ray-set file (shared/formats/rays.md)
 * against a mesh with the public kernel API and times build and trace.
 * A client of prism.h only; the kernel is accel/mesh_bvh via prism_accel_*. */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "prism.h"
#include "commands.h"

static const char usage[] =
    "usage: prism trace-rays MESH RAYS -o OUT [--occluded] [--repeat N] [--threads N] [--spatial-splits]";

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

static int bad_usage(const char *what, const char *arg)
{
    /* One line: what went wrong, then the usage. */
    fprintf(stderr, "prism trace-rays: %s%s%s; %s\n", what, arg ? " " : "", arg ? arg : "", usage);
    return 2;
}

static int parse_count(const char *s, int lo, int hi, int *out)
{
    char *e;
    errno = 0;
    long v = strtol(s, &e, 10);
    if (errno || e == s || *e || v < lo || v > hi)
        return -1;
    *out = (int)v;
    return 0;
}

/* Reads the whole ray file; records are little-endian float32 (the host order on x86-64/arm64). */
static int read_rays(const char *path, prism_ray_record **rays, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "prism trace-rays: %s: %s\n", path, strerror(errno));
        return 1;
    }
    long len = -1;
    if (fseek(f, 0, SEEK_END) == 0)
        len = ftell(f);
    rewind(f);
    if (len < 0 || len % (long)sizeof(prism_ray_record) != 0) {
        fprintf(stderr, "prism trace-rays: %s: size is not a multiple of %zu bytes\n", path,
                sizeof(prism_ray_record));
        fclose(f);
        return 2;
    }
    *n = (size_t)len / sizeof(prism_ray_record);
    *rays = malloc(*n ? *n * sizeof **rays : 1);
    if (!*rays || fread(*rays, sizeof **rays, *n, f) != *n) {
        fprintf(stderr, "prism trace-rays: %s: %s\n", path, *rays ? "read error" : "out of memory");
        free(*rays);
        *rays = NULL;
        fclose(f);
        return 1;
    }
    fclose(f);
    return 0;
}

/* Writes data to path via path.tmp and rename, so OUT appears whole or not at all. */
static int write_atomic(const char *path, const void *data, size_t size)
{
    size_t len = strlen(path);
    char *tmp = malloc(len + 5);
    if (!tmp)
        return 1;
    memcpy(tmp, path, len);
    memcpy(tmp + len, ".tmp", 5);
    FILE *f = fopen(tmp, "wb");
    int ok = f && fwrite(data, 1, size, f) == size;
    if (f && fclose(f) != 0)
        ok = 0;
    if (ok && rename(tmp, path) != 0)
        ok = 0;
    if (!ok) {
        fprintf(stderr, "prism trace-rays: %s: %s\n", path, strerror(errno));
        remove(tmp);
    }
    free(tmp);
    return ok ? 0 : 1;
}

int cmd_trace_rays(int argc, char **argv)
{
    const char *mesh_path = NULL, *rays_path = NULL, *out_path = NULL;
    int occluded = 0, repeat = 1, n_threads = 1, spatial = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-o")) {
            if (++i >= argc)
                return bad_usage("-o needs a file", NULL);
            out_path = argv[i];
        } else if (!strcmp(a, "--occluded")) {
            occluded = 1;
        } else if (!strcmp(a, "--spatial-splits")) {
            spatial = 1;
        } else if (!strcmp(a, "--repeat")) {
            if (++i >= argc || parse_count(argv[i], 1, 1000000, &repeat))
                return bad_usage("--repeat needs a count >= 1", NULL);
        } else if (!strcmp(a, "--threads")) {
            if (++i >= argc || parse_count(argv[i], 0, 1024, &n_threads))
                return bad_usage("--threads needs a count >= 0", NULL);
        } else if (a[0] == '-' && a[1]) {
            return bad_usage("unknown option", a);
        } else if (!mesh_path) {
            mesh_path = a;
        } else if (!rays_path) {
            rays_path = a;
        } else {
            return bad_usage("unexpected argument", a);
        }
    }
    if (!mesh_path || !rays_path || !out_path)
        return bad_usage("needs MESH, RAYS and -o OUT", NULL);

    prism_error err;
    memset(&err, 0, sizeof err);
    char msg[1200];
    prism_mesh *mesh = NULL;
    prism_accel *accel = NULL;
    prism_ray_record *rays = NULL;
    void *out = NULL;
    int code = 0;
    size_t n = 0;

    prism_status st = prism_mesh_load(mesh_path, &mesh, &err);
    if (st != PRISM_OK) {
        prism_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "prism trace-rays: %s\n", msg);
        code = st == PRISM_ERR_IO ? 1 : 2;
        goto done;
    }
    if ((code = read_rays(rays_path, &rays, &n)) != 0)
        goto done;
    /* The build uses every core: that is what Embree's default build does too. */
    prism_bvh_options bo = {spatial, 0};
    double t0 = now_s();
    st = prism_accel_build(mesh, &bo, &accel, &err);
    double build_s = now_s() - t0;
    if (st != PRISM_OK) {
        prism_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "prism trace-rays: %s: %s\n", mesh_path, msg);
        code = 1;
        goto done;
    }
    size_t rec = occluded ? 1 : sizeof(prism_hit_record);
    out = malloc(n ? n * rec : 1);
    if (!out) {
        fprintf(stderr, "prism trace-rays: out of memory\n");
        code = 1;
        goto done;
    }
    double best = 0, best_cpu = 0;
    for (int r = 0; r < repeat; r++) {
        double s = now_s(), sc = cpu_s();
        if (occluded)
            prism_accel_occluded(accel, rays, n, out, n_threads);
        else
            prism_accel_intersect(accel, rays, n, out, n_threads);
        double dt = now_s() - s, dc = cpu_s() - sc;
        if (r == 0 || dt < best)
            best = dt;
        if (r == 0 || dc < best_cpu)
            best_cpu = dc;
    }
    if ((code = write_atomic(out_path, out, n * rec)) != 0)
        goto done;
    printf("triangles=%zu rays=%zu build_ms=%.2f trace_ms=%.2f trace_cpu_ms=%.2f repeat=%d mrays_per_s=%.3f kind=%s threads=%d%s\n",
           prism_mesh_triangle_count(mesh), n, 1e3 * build_s, 1e3 * best, 1e3 * best_cpu, repeat,
           best > 0 ? (double)n / best * 1e-6 : 0.0, occluded ? "occluded" : "closest", n_threads,
           spatial ? " spatial_splits=1" : "");
done:
    free(out);
    free(rays);
    prism_accel_free(accel);
    prism_mesh_free(mesh);
    return code;
}

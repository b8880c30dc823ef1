/* cmd_trace_rays.c - `prism trace-rays`: traces a ray-set file (shared/formats/rays.md)
 * against a mesh with the public kernel API and times build and trace.
 * A client of prism.h only; the kernel is accel/mesh_bvh via prism_accel_*. */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "prism.h"
#include "cli.h"
#include "commands.h"
#include "output.h"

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

/* Reads the whole ray file; records are little-endian float32 (the host order on x86-64/arm64). */
static int read_rays(const char *path, prism_ray_record **rays, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        cli_error("%s: cannot open the ray file: %s", path, strerror(errno));
        return CLI_EXIT_USAGE;
    }
    long len = -1;
    if (fseek(f, 0, SEEK_END) == 0)
        len = ftell(f);
    rewind(f);
    if (len < 0 || len % (long)sizeof(prism_ray_record) != 0) {
        cli_error("%s: a ray file's size is a multiple of %zu bytes; this one is not", path,
                  sizeof(prism_ray_record));
        fclose(f);
        return CLI_EXIT_USAGE;
    }
    *n = (size_t)len / sizeof(prism_ray_record);
    *rays = malloc(*n ? *n * sizeof **rays : 1);
    if (!*rays || fread(*rays, sizeof **rays, *n, f) != *n) {
        cli_error("%s: %s", path, *rays ? "read error" : "out of memory");
        free(*rays);
        *rays = NULL;
        fclose(f);
        return CLI_EXIT_FAILURE;
    }
    fclose(f);
    return 0;
}

/* Writes data to path via a temporary file and rename, so OUT appears whole
 * or not at all; a FIFO or a device (/dev/null) is written in place. */
static int write_atomic(const char *path, const void *data, size_t size, int is_stream)
{
    size_t len = strlen(path);
    char *tmp = malloc(len + 32);
    if (!tmp) {
        cli_error("out of memory");
        return CLI_EXIT_FAILURE;
    }
    snprintf(tmp, len + 32, "%s.tmp%ld", path, (long)getpid());
    const char *target = is_stream ? path : tmp;
    errno = 0;
    FILE *f = fopen(target, "wb");
    int e = 0;
    if (!f || fwrite(data, 1, size, f) != size)
        e = errno ? errno : EIO;
    if (f && fclose(f) != 0 && !e)
        e = errno;
    if (!e && !is_stream && rename(tmp, path) != 0)
        e = errno;
    if (e) {
        cli_error("%s: cannot write: %s", path, strerror(e));
        if (!is_stream)
            remove(tmp);
    }
    free(tmp);
    return e ? CLI_EXIT_FAILURE : 0;
}

int cmd_trace_rays(int argc, char **argv)
{
    const char *out_path = NULL;
    int occluded = 0, repeat = 1, n_threads = 1, spatial = 0, packets = 0, stream = 0;
    const cli_option options[] = {
        CLI_STRING("output", 'o', "OUT", &out_path, "hit records (or occlusion bytes) to write (required)"),
        CLI_FLAG("occluded", 0, &occluded, "any-hit (shadow) queries: one byte per ray"),
        CLI_INT("repeat", 'r', "N", &repeat, 1, 1000000, "trace N times and report the fastest (default 1)"),
        CLI_INT("threads", 'j', "N", &n_threads, 0, 1024, "tracing threads, 0 = all cores (default 1)"),
        CLI_FLAG("spatial-splits", 0, &spatial, "build an SBVH (split references of straddling triangles)"),
        CLI_FLAG("packets", 0, &packets, "trace 16 (AVX-512) or 8 consecutive rays at a time as a packet (coherent rays)"),
        CLI_FLAG("stream", 0, &stream, "incoherent rays as streams (any-hit: 32 rays of one direction octant)"),
        CLI_END,
    };
    const cli_command cmd = {
        "trace-rays", "MESH RAYS",
        "Traces a ray-set file (shared/formats/rays.md) against MESH and times the BVH build and the tracing.",
        "Prints one line of measurements on standard output. The BVH build uses every\ncore.\n", options, 2, 2};
    int first;
    int status = cli_parse(&cmd, argc, argv, &first);
    if (status != CLI_CONTINUE)
        return status;
    const char *mesh_path = argv[first], *rays_path = argv[first + 1];
    if (!out_path)
        return cli_usage_error(&cmd, "trace-rays needs -o OUT");
    if (stream && packets)
        return cli_usage_error(&cmd, "--stream and --packets exclude each other");
    int is_stream;
    if ((status = output_check_file(out_path, &is_stream)) != 0)
        return status;

    prism_error err;
    memset(&err, 0, sizeof err);
    prism_mesh *mesh = NULL;
    prism_accel *accel = NULL;
    prism_ray_record *rays = NULL;
    void *out = NULL;
    int code = 0;
    size_t n = 0;

    prism_status st = prism_mesh_load(mesh_path, &mesh, &err);
    if (st != PRISM_OK) {
        cli_report(&err);
        code = cli_exit_status(st, 0);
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
        cli_report(&err);
        code = cli_exit_status(st, 0);
        goto done;
    }
    size_t rec = occluded ? 1 : sizeof(prism_hit_record);
    out = malloc(n ? n * rec : 1);
    if (!out) {
        cli_error("out of memory for %zu hit records", n);
        code = 1;
        goto done;
    }
    double best = 0, best_cpu = 0;
    for (int r = 0; r < repeat; r++) {
        double s = now_s(), sc = cpu_s();
        if (occluded)
            (stream    ? prism_accel_occluded_stream
             : packets ? prism_accel_occluded_packets
                       : prism_accel_occluded)(accel, rays, n, out, n_threads);
        else
            (stream    ? prism_accel_intersect_stream
             : packets ? prism_accel_intersect_packets
                       : prism_accel_intersect)(accel, rays, n, out, n_threads);
        double dt = now_s() - s, dc = cpu_s() - sc;
        if (r == 0 || dt < best)
            best = dt;
        if (r == 0 || dc < best_cpu)
            best_cpu = dc;
    }
    if ((code = write_atomic(out_path, out, n * rec, is_stream)) != 0)
        goto done;
    char pk[32] = "";
    if (packets)
        snprintf(pk, sizeof pk, " packets=%d", prism_accel_packet_width(accel));
    if (stream)
        snprintf(pk, sizeof pk, " stream=%d", occluded ? 32 : 16);
    printf("triangles=%zu rays=%zu build_ms=%.2f trace_ms=%.2f trace_cpu_ms=%.2f repeat=%d mrays_per_s=%.3f kind=%s threads=%d%s%s\n",
           prism_mesh_triangle_count(mesh), n, 1e3 * build_s, 1e3 * best, 1e3 * best_cpu, repeat,
           best > 0 ? (double)n / best * 1e-6 : 0.0, occluded ? "occluded" : "closest", n_threads,
           spatial ? " spatial_splits=1" : "", pk);
done:
    free(out);
    free(rays);
    prism_accel_free(accel);
    prism_mesh_free(mesh);
    return code;
}

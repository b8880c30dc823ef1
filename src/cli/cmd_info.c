/* cmd_info.c - `prism info`: a mesh's size and the statistics of its BVH
 * (nodes, depth, SAH cost, memory, references added by spatial splits).
 * A client of prism.h only. */
#include <stdio.h>
#include <string.h>

#include "prism.h"
#include "commands.h"

static const char usage[] = "usage: prism info MESH [--spatial-splits]";

int cmd_info(int argc, char **argv)
{
    const char *path = NULL;
    int spatial = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--spatial-splits")) {
            spatial = 1;
        } else if (argv[i][0] == '-' && argv[i][1]) {
            fprintf(stderr, "prism info: unknown option %s; %s\n", argv[i], usage);
            return 2;
        } else if (!path) {
            path = argv[i];
        } else {
            fprintf(stderr, "prism info: unexpected argument %s; %s\n", argv[i], usage);
            return 2;
        }
    }
    if (!path) {
        fprintf(stderr, "prism info: needs a MESH; %s\n", usage);
        return 2;
    }
    prism_error err;
    memset(&err, 0, sizeof err);
    char msg[1200];
    prism_mesh *mesh = NULL;
    prism_accel *accel = NULL;
    prism_status st = prism_mesh_load(path, &mesh, &err);
    if (st == PRISM_OK) {
        prism_bvh_options bo = {spatial, 0};
        st = prism_accel_build(mesh, &bo, &accel, &err);
    }
    if (st != PRISM_OK) {
        prism_error_format(&err, msg, sizeof msg);
        fprintf(stderr, "prism info: %s\n", msg);
        prism_mesh_free(mesh);
        return st == PRISM_ERR_IO ? 1 : 2;
    }
    prism_accel_stats s;
    prism_accel_get_stats(accel, &s);
    size_t nt = s.n_triangles;
    printf("mesh:            %s\n", path);
    printf("triangles:       %zu\n", nt);
    printf("vertices:        %zu\n", prism_mesh_vertex_count(mesh));
    printf("bvh nodes:       %zu (inner nodes, 4 or 8 children)\n", s.n_nodes);
    printf("bvh leaves:      %zu\n", s.n_leaves);
    printf("bvh depth:       %d\n", s.max_depth);
    printf("sah cost:        %.3f\n", s.sah_cost);
    printf("bytes:           %zu (%.1f per triangle)\n", s.bytes, nt ? (double)s.bytes / (double)nt : 0.0);
    printf("references:      %zu (%zu added by spatial splits)\n", s.n_references,
           s.n_references > nt ? s.n_references - nt : (size_t)0);
    prism_accel_free(accel);
    prism_mesh_free(mesh);
    return 0;
}

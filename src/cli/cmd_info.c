/* cmd_info.c - `prism info`: a mesh's size and the statistics of its BVH
 * (nodes, depth, SAH cost, memory, references added by spatial splits).
 * A client of prism.h only. */
#include <stdio.h>
#include <string.h>

#include "prism.h"
#include "cli.h"
#include "commands.h"

int cmd_info(int argc, char **argv)
{
    int spatial = 0;
    const cli_option options[] = {
        CLI_FLAG("spatial-splits", 0, &spatial, "build an SBVH (split references of straddling triangles)"),
        CLI_END,
    };
    const cli_command cmd = {"info", "MESH", "Prints a mesh's size and the statistics of its BVH.", NULL, options, 1,
                             1};
    int first;
    int status = cli_parse(&cmd, argc, argv, &first);
    if (status != CLI_CONTINUE)
        return status;
    const char *path = argv[first];
    prism_error err;
    memset(&err, 0, sizeof err);
    prism_mesh *mesh = NULL;
    prism_accel *accel = NULL;
    prism_status st = prism_mesh_load(path, &mesh, &err);
    if (st == PRISM_OK) {
        prism_bvh_options bo = {spatial, 0};
        st = prism_accel_build(mesh, &bo, &accel, &err);
    }
    if (st != PRISM_OK) {
        cli_report(&err);
        prism_mesh_free(mesh);
        return cli_exit_status(st, 0);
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

/* fuzz_ply.c - libFuzzer target for the PLY loader (scene/ply.c): parse a
 * NUL-terminated copy of the input as mesh_read_file would give it, check the
 * mesh's invariants, build its BVH and trace a few rays. Built by fuzz/build.sh. */
#include <stdint.h>

#include "fuzz_common.h"
#include "scene/mesh_io.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char name[] = "fuzz.ply";
    char *buf = malloc(size + 1);
    if (!buf)
        return 0;
    memcpy(buf, data, size);
    buf[size] = '\0';
    prism_error err;
    memset(&err, 0, sizeof err);
    mesh *m = NULL;
    prism_status st = ply_parse(name, buf, size, &m, &err);
    if (st != PRISM_OK) {
        fuzz_check_error(st, &err, name);
        FUZZ_CHECK(m == NULL, "failed parse returned a mesh");
    } else {
        fuzz_check_mesh(m);
        fuzz_trace_mesh(m, size & 1);
        mesh_free(m);
    }
    free(buf);
    return 0;
}

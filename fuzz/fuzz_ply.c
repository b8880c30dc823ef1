/* fuzz_ply.c - libFuzzer target for the PLY loader (scene/ply.c): parse a
 * NUL-terminated copy of the input as read_regular_file would give it, check the
 * mesh's invariants, build its BVH and trace a few rays. Built by fuzz/build.sh. */
#include <stdint.h>

#include "fuzz_common.h"
#include "scene/mesh_io.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_mesh_input(data, size, "fuzz.ply", ply_parse, 0);
    return 0;
}

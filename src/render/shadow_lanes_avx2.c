/* shadow_lanes_avx2.c - the shadow packets' lanes (shadow_lanes_kernel.h)
 * for AVX2: 4 rays an instruction, chosen at run time. */
#define LANES_AVX2
#define SHADOW_LANES_NAME shadow_lanes_avx2
#define SHADOW_CROSSINGS_NAME shadow_sphere_crossings_avx2
#include "shadow_lanes_kernel.h"

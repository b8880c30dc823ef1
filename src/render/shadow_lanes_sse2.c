/* shadow_lanes_sse2.c - the shadow packets' lanes (shadow_lanes_kernel.h)
 * for SSE2, the x86-64 baseline: 2 rays an instruction. */
#define SHADOW_LANES_NAME shadow_lanes_sse2
#define SHADOW_CROSSINGS_NAME shadow_sphere_crossings_sse2
#include "shadow_lanes_kernel.h"

/* scene_packet_sse2.c - the packet lanes (scene_packet_kernel.h) for SSE2,
 * the x86-64 baseline: 2 rays an instruction. */
#define PACKET_LANES_NAME packet_lanes_sse2
#define PACKET_FINISH_NAME packet_finish_sse2
#define PACKET_CLOSEST_NAME packet_closest_sse2
#define PACKET_HITS_NAME packet_hits_sse2
#define PACKET_HITS_EYE_NAME packet_hits_eye_sse2
#define PACKET_CAMERA_NAME packet_camera_sse2
#include "scene_packet_kernel.h"

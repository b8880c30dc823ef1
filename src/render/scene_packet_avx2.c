/* scene_packet_avx2.c - the packet lanes (scene_packet_kernel.h) for AVX2:
 * 4 rays an instruction, chosen at run time (scene_trace_packet.c). */
#define LANES_AVX2
#define PACKET_LANES_NAME packet_lanes_avx2
#define PACKET_FINISH_NAME packet_finish_avx2
#define PACKET_CLOSEST_NAME packet_closest_avx2
#define PACKET_HITS_NAME packet_hits_avx2
#define PACKET_HITS_EYE_NAME packet_hits_eye_avx2
#define PACKET_CAMERA_NAME packet_camera_avx2
#include "scene_packet_kernel.h"

/* scene_packet_avx512.c - the packet lanes (scene_packet_kernel.h) for
 * AVX-512 (F and DQ): the whole packet of 8 rays an instruction, chosen at
 * run time (scene_trace_packet.c). */
#define LANES_AVX512
#define PACKET_LANES_NAME packet_lanes_avx512
#define PACKET_FINISH_NAME packet_finish_avx512
#define PACKET_CLOSEST_NAME packet_closest_avx512
#define PACKET_HITS_NAME packet_hits_avx512
#define PACKET_HITS_EYE_NAME packet_hits_eye_avx512
#define PACKET_CAMERA_NAME packet_camera_avx512
#include "scene_packet_kernel.h"

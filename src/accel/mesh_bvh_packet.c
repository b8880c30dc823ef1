/* mesh_bvh_packet.c - dispatch of the packet queries: the 16-lane AVX-512
 * packet traversal (mesh_bvh_packet16_avx512.c) where the BVH runs its
 * AVX-512 compilation, the AVX2 or AVX-512VL compilation of the 8-lane one
 * (mesh_bvh_packet8.h) on other 8-wide BVHs, else ray by ray through the
 * single-ray queries (the SSE2 fallback: a 4-wide BVH means the CPU has no
 * AVX2). */
#include <math.h>
#include <stdatomic.h>
#include <string.h>

#include "mesh_bvh_packet_private.h"

static atomic_int force_single;
static atomic_int max_width = 16;

void mesh_bvh_packet_force_single(int on) { atomic_store(&force_single, on ? 1 : 0); }
void mesh_bvh_packet_max_width(int lanes) { atomic_store(&max_width, lanes >= 16 ? 16 : 8); }
static atomic_int sort_mode;
void mesh_bvh_packet_sort_mode(int mode) { atomic_store(&sort_mode, mode > 0 ? 1 : mode < 0 ? -1 : 0); }
int mesh_bvh_packet_sorting(void) { return atomic_load_explicit(&sort_mode, memory_order_relaxed); }

bool mesh_bvh_packet_is_simd(const mesh_bvh *bvh)
{
#ifdef MBVH_HAVE_AVX2_PATH
    return bvh->width == 8 && !atomic_load_explicit(&force_single, memory_order_relaxed);
#else
    (void)bvh;
    return false;
#endif
}

int mesh_bvh_packet_width(const mesh_bvh *bvh)
{
    if (!mesh_bvh_packet_is_simd(bvh))
        return 1;
    return bvh->avx512 && atomic_load_explicit(&max_width, memory_order_relaxed) == 16 ? 16 : 8;
}

void mesh_ray8_load(mesh_ray8 *rays, const float *records, unsigned n)
{
#ifdef MBVH_HAVE_AVX2_PATH
    if (n == MESH_PACKET_SIZE && mesh_bvh_have_avx2()) {
        mbvh_ray8_load_records_avx2(records, rays);
        return;
    }
#endif
    mesh_ray8_load_lanes(rays, records, n);
}

unsigned mesh_bvh_intersect_packet(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active,
                                   mesh_hit hits[MESH_PACKET_SIZE])
{
    active &= (1u << MESH_PACKET_SIZE) - 1;
#ifdef MBVH_HAVE_AVX2_PATH
    if (mesh_bvh_packet_is_simd(bvh))
        return bvh->avx512 ? mbvh_intersect_packet8_avx512(bvh, rays, active, hits)
                           : mbvh_intersect_packet8_avx2(bvh, rays, active, hits);
#endif
    unsigned found = 0;
    for (unsigned m = active; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        const float o[3] = {rays->org[0][i], rays->org[1][i], rays->org[2][i]};
        const float d[3] = {rays->dir[0][i], rays->dir[1][i], rays->dir[2][i]};
        if (mesh_bvh_intersect(bvh, o, d, rays->tnear[i], rays->tfar[i], &hits[i]))
            found |= 1u << i;
    }
    return found;
}

unsigned mesh_bvh_occluded_packet(const mesh_bvh *bvh, const mesh_ray8 *rays, unsigned active)
{
    active &= (1u << MESH_PACKET_SIZE) - 1;
#ifdef MBVH_HAVE_AVX2_PATH
    if (mesh_bvh_packet_is_simd(bvh))
        return bvh->avx512 ? mbvh_occluded_packet8_avx512(bvh, rays, active)
                           : mbvh_occluded_packet8_avx2(bvh, rays, active);
#endif
    unsigned occ = 0;
    for (unsigned m = active; m; m &= m - 1) {
        int i = __builtin_ctz(m);
        const float o[3] = {rays->org[0][i], rays->org[1][i], rays->org[2][i]};
        const float d[3] = {rays->dir[0][i], rays->dir[1][i], rays->dir[2][i]};
        if (mesh_bvh_occluded(bvh, o, d, rays->tnear[i], rays->tfar[i], NULL, NULL))
            occ |= 1u << i;
    }
    return occ;
}

/* A 16-ray packet as two of 8 (lanes 8..15 shifted down). */
static void split16(const mesh_ray16 *R, int h, mesh_ray8 *P)
{
    for (int a = 0; a < 3; a++) {
        memcpy(P->org[a], R->org[a] + h, sizeof P->org[a]);
        memcpy(P->dir[a], R->dir[a] + h, sizeof P->dir[a]);
    }
    memcpy(P->tnear, R->tnear + h, sizeof P->tnear);
    memcpy(P->tfar, R->tfar + h, sizeof P->tfar);
}

unsigned mesh_bvh_intersect_packet16(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active,
                                     mesh_hit hits[MESH_PACKET16_SIZE])
{
    active &= (1u << MESH_PACKET16_SIZE) - 1;
#ifdef MBVH_HAVE_AVX2_PATH
    if (mesh_bvh_packet_width(bvh) == 16)
        return mbvh_intersect_packet16_avx512(bvh, rays, active, hits);
#endif
    unsigned found = 0;
    for (int h = 0; h < MESH_PACKET16_SIZE; h += MESH_PACKET_SIZE) {
        mesh_ray8 P;
        split16(rays, h, &P);
        found |= mesh_bvh_intersect_packet(bvh, &P, (active >> h) & 0xffu, hits + h) << h;
    }
    return found;
}

unsigned mesh_bvh_occluded_packet16(const mesh_bvh *bvh, const mesh_ray16 *rays, unsigned active)
{
    active &= (1u << MESH_PACKET16_SIZE) - 1;
#ifdef MBVH_HAVE_AVX2_PATH
    if (mesh_bvh_packet_width(bvh) == 16)
        return mbvh_occluded_packet16_avx512(bvh, rays, active);
#endif
    unsigned occ = 0;
    for (int h = 0; h < MESH_PACKET16_SIZE; h += MESH_PACKET_SIZE) {
        mesh_ray8 P;
        split16(rays, h, &P);
        occ |= mesh_bvh_occluded_packet(bvh, &P, (active >> h) & 0xffu) << h;
    }
    return occ;
}

void mesh_bvh_intersect_records(const mesh_bvh *bvh, const float *records, size_t n, mesh_hit_record *out)
{
#ifdef MBVH_HAVE_AVX2_PATH
    if (mesh_bvh_packet_width(bvh) == 16) {
        mbvh_intersect_records16_avx512(bvh, records, n, out);
        return;
    }
    if (mesh_bvh_packet_is_simd(bvh)) {
        (bvh->avx512 ? mbvh_intersect_records_avx512 : mbvh_intersect_records_avx2)(bvh, records, n, out);
        return;
    }
#endif
    for (size_t i = 0; i < n; i++) {
        const float *r = records + 8 * i;
        const float o[3] = {r[0], r[1], r[2]}, d[3] = {r[4], r[5], r[6]};
        mesh_hit h;
        int hit = mesh_bvh_intersect(bvh, o, d, r[3], r[7], &h);
        out[i].t = hit ? h.t : INFINITY;
        out[i].prim = hit ? h.prim : 0xffffffffu;
    }
}

void mesh_bvh_occluded_records(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out)
{
#ifdef MBVH_HAVE_AVX2_PATH
    if (mesh_bvh_packet_width(bvh) == 16) {
        mbvh_occluded_records16_avx512(bvh, records, n, out);
        return;
    }
    if (mesh_bvh_packet_is_simd(bvh)) {
        (bvh->avx512 ? mbvh_occluded_records_avx512 : mbvh_occluded_records_avx2)(bvh, records, n, out);
        return;
    }
#endif
    for (size_t i = 0; i < n; i++) {
        const float *r = records + 8 * i;
        const float o[3] = {r[0], r[1], r[2]}, d[3] = {r[4], r[5], r[6]};
        out[i] = mesh_bvh_occluded(bvh, o, d, r[3], r[7], NULL, NULL) ? 1 : 0;
    }
}

void mesh_bvh_occluded_stream(const mesh_bvh *bvh, const float *records, size_t n, uint8_t *out)
{
#ifdef MBVH_HAVE_AVX2_PATH
    if (mesh_bvh_packet_is_simd(bvh)) {
        mbvh_occluded_stream_avx2(bvh, records, n, out);
        return;
    }
#endif
    mesh_bvh_occluded_records(bvh, records, n, out); /* ray by ray here */
}

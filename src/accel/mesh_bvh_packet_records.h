/* mesh_bvh_packet_records.h - the records loops over the packet traversal
 * (mesh_bvh_packet_kernel.h, which includes this at its end, PK_LANES rays
 * wide): ray records in, hit records or occlusion bytes out, PK_LANES
 * consecutive records a packet, or, for divergent any-hit records, packets
 * regrouped by origin (mesh_bvh_packet_order.h). */
#ifndef PRISM_MESH_BVH_PACKET_RECORDS_H
#define PRISM_MESH_BVH_PACKET_RECORDS_H

/* n records, PK_LANES consecutive ones at a time, to (t, prim) records. */
static PK_FN ALWAYS_INLINE void pk_intersect_records(const mesh_bvh *bvh, const float *rec, size_t n,
                                                     mesh_hit_record *out)
{
    pk_rays R;
    mesh_hit h[PK_LANES];
    for (size_t i = 0; i < n; i += PK_LANES, rec += 8 * PK_LANES, out += PK_LANES) {
        size_t k = n - i < PK_LANES ? n - i : PK_LANES;
        PKS_START;
        unsigned f = pk_intersect(bvh, &R, pk_load_next(rec, k, &R), h, 0);
        PKS(pks_cyc_all[0] += __rdtsc() - pks_t0);
        for (size_t j = 0; j < k; j++) {
            int hit = (f >> j) & 1;
            out[j].t = hit ? h[j].t : INFINITY;
            out[j].prim = hit ? h[j].prim : 0xffffffffu;
        }
    }
}

/* The records loops below are each a function of their own: inlined into
 * one, their copies of the traversal compiled worse (bunny and Sponza
 * shadow rays 2-4% slower). */
#define PK_LOOP_FN static PK_FN __attribute__((noinline))

/* n records as they come, PK_LANES at a time. */
PK_LOOP_FN void pk_occluded_run(const mesh_bvh *bvh, const float *rec, size_t n, uint8_t *out)
{
    pk_rays R;
    for (size_t i = 0; i < n; i += PK_LANES, rec += 8 * PK_LANES, out += PK_LANES) {
        size_t k = n - i < PK_LANES ? n - i : PK_LANES;
        PKS_START;
        unsigned o = pk_occluded(bvh, &R, pk_load_next(rec, k, &R));
        PKS(pks_cyc_all[1] += __rdtsc() - pks_t0);
        for (size_t j = 0; j < k; j++)
            out[j] = (uint8_t)((o >> j) & 1);
    }
}

#if PK_SORT_WINDOW
#include "mesh_bvh_packet_order.h"
enum { PK_RUN = 4, PK_RUNS = PK_SORT_WINDOW / PK_RUN, PK_PACKET_RUNS = PK_LANES / PK_RUN };

/* k <= PK_LANES records rec[ids[0..k-1]] as one packet (through a copy:
 * the few packets of a window that are not PK_PACKET_RUNS whole runs). */
PK_LOOP_FN void pk_occluded_gathered(const mesh_bvh *bvh, const float *rec, const uint16_t *ids,
                                                     size_t k, uint8_t *out)
{
    _Alignas(64) float pack[8 * PK_LANES];
    pk_rays R;
    for (size_t j = 0; j < k; j++)
        memcpy(pack + 8 * j, rec + 8 * (size_t)ids[j], 8 * sizeof(float));
    unsigned o = pk_occluded(bvh, &R, pk_load_next(pack, k, &R));
    for (size_t j = 0; j < k; j++)
        out[ids[j]] = (uint8_t)((o >> j) & 1);
}

/* n <= PK_SORT_WINDOW records regrouped by origin (mesh_bvh_packet_order.h):
 * runs of PK_RUN consecutive records (neighbours on a scanline) sorted by
 * the first one's key, PK_PACKET_RUNS nearby runs a packet (about 4 x 4
 * pixels where the records are rows of pixels), loaded straight from the
 * records. */
PK_LOOP_FN void pk_occluded_sorted(const mesh_bvh *bvh, const float *rec, size_t n, uint8_t *out)
{
    uint32_t key[PK_RUNS];
    uint16_t order[PK_RUNS], tmp[PK_RUNS], ids[PK_LANES];
    PKS_START;
    const size_t runs = (n + PK_RUN - 1) / PK_RUN, whole = n / PK_RUN;
    pko_keys(rec, runs, 8 * PK_RUN, key);
    pko_sort(key, runs, order, tmp);
    PKS(pks_cyc_sort += __rdtsc() - pks_t0);
    pk_rays R;
    size_t k = 0;
    for (size_t q = 0; q < runs; q += PK_PACKET_RUNS) {
        int full = q + PK_PACKET_RUNS <= runs;
        for (int j = 0; j < PK_PACKET_RUNS && full; j++)
            full = order[q + j] < whole;
        if (full) {
            const float *run[PK_PACKET_RUNS];
            for (int j = 0; j < PK_PACKET_RUNS; j++)
                run[j] = rec + 8 * PK_RUN * (size_t)order[q + j];
            for (int h = 0; h < PK_LANES; h += 8)
                pk_transpose4x2(run[h / PK_RUN], run[h / PK_RUN + 1], 8, R.org[0] + h, R.org[1] + h, R.org[2] + h,
                                R.tnear + h, R.dir[0] + h, R.dir[1] + h, R.dir[2] + h, R.tfar + h);
            PKS_CLOCK(pks_tp);
            unsigned o = pk_occluded(bvh, &R, (unsigned)((1ull << PK_LANES) - 1));
            PKS(pks_cyc_all[1] += __rdtsc() - pks_tp);
            for (int j = 0; j < PK_PACKET_RUNS; j++) {
                /* the run's PK_RUN (4) bytes: bit i of the nibble to byte i */
                uint32_t b = (o >> (PK_RUN * j)) & 15u;
                b = (b | b << 7 | b << 14 | b << 21) & 0x01010101u;
                memcpy(out + (size_t)order[q + j] * PK_RUN, &b, PK_RUN);
            }
            continue;
        }
        /* the window's last runs and its short one, PK_LANES records at a time */
        for (size_t e = q; e < runs && e < q + PK_PACKET_RUNS; e++) {
            size_t r0 = (size_t)order[e] * PK_RUN, r1 = r0 + PK_RUN < n ? r0 + PK_RUN : n;
            for (size_t r = r0; r < r1; r++)
                ids[k++] = (uint16_t)r;
        }
        if (k > PK_LANES - PK_RUN || q + PK_PACKET_RUNS >= runs) {
            size_t m = k < PK_LANES ? k : PK_LANES;
            pk_occluded_gathered(bvh, rec, ids, m, out);
            memmove(ids, ids + m, (k - m) * sizeof *ids);
            k -= m;
        }
    }
    if (k)
        pk_occluded_gathered(bvh, rec, ids, k, out);
}

/* The first PK_SORT_PROBE records as they come: their packets' node visits. */
PK_LOOP_FN unsigned pk_occluded_probe(const mesh_bvh *bvh, const float *rec, uint8_t *out)
{
    pk_rays R;
    unsigned nodes = 0;
    for (size_t i = 0; i < PK_SORT_PROBE; i += PK_LANES) {
        unsigned o = pk_occluded_n(bvh, &R, pk_load_next(rec + 8 * i, PK_LANES, &R), &nodes);
        for (size_t j = 0; j < PK_LANES; j++)
            out[i + j] = (uint8_t)((o >> j) & 1);
    }
    return nodes;
}
#endif

/* n records to occlusion bytes. Where PK_SORT_WINDOW is set, the first
 * PK_SORT_PROBE go as they come, counting their packets' node visits; if
 * those are more than PK_SORT_NODES a packet (divergent packets: the
 * dragon's 10.6-15.4 in each work item, the bunny's 6.2-10.3, Sponza's
 * 1.0-9.8), the rest go in
 * windows regrouped by origin (pk_occluded_sorted), else as they come.
 * Sorting costs about as much as it saves on the bunny and more on Sponza,
 * whose packets already share their nodes. */
static PK_FN ALWAYS_INLINE void pk_occluded_records(const mesh_bvh *bvh, const float *rec, size_t n, uint8_t *out)
{
#if PK_SORT_WINDOW
    const int mode = mesh_bvh_packet_sorting();
    if (mode > 0 || (mode == 0 && n >= 2 * PK_SORT_PROBE)) {
        int sort = 1;
        if (mode == 0) {
            unsigned nodes = pk_occluded_probe(bvh, rec, out);
#ifdef PK_STATS
            fprintf(stderr, "pko probe %.2f nodes a packet\n", (double)nodes / (PK_SORT_PROBE / PK_LANES));
#endif
            rec += 8 * PK_SORT_PROBE;
            out += PK_SORT_PROBE;
            n -= PK_SORT_PROBE;
            sort = (double)nodes > PK_SORT_NODES * (PK_SORT_PROBE / PK_LANES);
        }
        if (sort) {
            for (size_t i = 0; i < n; i += PK_SORT_WINDOW)
                pk_occluded_sorted(bvh, rec + 8 * i, n - i < PK_SORT_WINDOW ? n - i : PK_SORT_WINDOW, out + i);
            return;
        }
    }
#endif
    pk_occluded_run(bvh, rec, n, out);
}

#endif

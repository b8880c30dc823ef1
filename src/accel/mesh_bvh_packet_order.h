/* mesh_bvh_packet_order.h - the any-hit records of a window regrouped into
 * packets of nearby rays (private to src/accel; included by
 * mesh_bvh_packet_kernel.h where the lanes header sets PK_SORT_WINDOW).
 *
 * Consecutive records of a ray file or a renderer's scanline are a strip of
 * pixels: 16 of them span 16 pixels of one row. Sorting a window of several
 * rows by the Morton code of the ray origins (direction octant first) makes
 * packets of about 4 x 4 neighbouring origins, which share more of the tree
 * (dragon shadow rays: 13.2 -> 11.6 node and 9.2 -> 6.6 leaf visits a
 * packet). An any-hit answer is the ray's own whatever the order, so the
 * answers stay the single-ray query's, bit for bit; only the order of work
 * changes. As Embree's ray streams group rays (rtcOccluded1M sorts by
 * octant), and Pharr et al. 1997 / Garanzha and Loop 2010 on ray sorting. */
#ifndef PRISM_MESH_BVH_PACKET_ORDER_H
#define PRISM_MESH_BVH_PACKET_ORDER_H

#include <math.h>
#include <stdint.h>
#include <string.h>

/* The 8 low bits of each lane spread to every third bit. */
static PK_FN ALWAYS_INLINE __m256i pko_spread3(__m256i x)
{
    x = _mm256_and_si256(_mm256_or_si256(x, _mm256_slli_epi32(x, 16)), _mm256_set1_epi32(0x030000ff));
    x = _mm256_and_si256(_mm256_or_si256(x, _mm256_slli_epi32(x, 8)), _mm256_set1_epi32(0x0300f00f));
    x = _mm256_and_si256(_mm256_or_si256(x, _mm256_slli_epi32(x, 4)), _mm256_set1_epi32(0x030c30c3));
    x = _mm256_and_si256(_mm256_or_si256(x, _mm256_slli_epi32(x, 2)), _mm256_set1_epi32(0x09249249));
    return x;
}

/* One axis of 8 origins on the grid: cells 0..255 (NaN and out of range
 * clamped). */
static PK_FN ALWAYS_INLINE __m256i pko_cell(__m256 v, __m256 lo, __m256 scale)
{
    __m256i c = _mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(v, lo), scale)); /* NaN: INT_MIN */
    return _mm256_min_epi32(_mm256_max_epi32(c, _mm256_setzero_si256()), _mm256_set1_epi32(255));
}

/* Keys of the n <= 65536 records rec, rec + stride, ... (floats apart): direction
 * octant in bits 24-26, then the Morton code of the origin on a grid of
 * cubic cells, 256 across the window's largest extent (so a flat window of
 * a few rows still gets square blocks). */
static PK_FN ALWAYS_INLINE void pko_keys(const float *rec, size_t n, size_t stride, uint32_t *key)
{
    __m256 lo = _mm256_set1_ps(INFINITY), hi = _mm256_set1_ps(-INFINITY);
    for (size_t i = 0; i < n; i++) {
        __m256 r = _mm256_loadu_ps(rec + stride * i);
        lo = _mm256_min_ps(lo, r);
        hi = _mm256_max_ps(hi, r);
    }
    _Alignas(32) float l[8], h[8];
    _mm256_store_ps(l, lo);
    _mm256_store_ps(h, hi);
    float ext = 0.0f;
    for (int a = 0; a < 3; a++)
        ext = h[a] - l[a] > ext ? h[a] - l[a] : ext;
    const __m256 scale = _mm256_set1_ps(ext > 0.0f && ext < INFINITY ? 255.0f / ext : 0.0f);
    const __m256 lx = _mm256_set1_ps(l[0]), ly = _mm256_set1_ps(l[1]), lz = _mm256_set1_ps(l[2]);
    _Alignas(32) float last[64];
    for (size_t i = 0; i < n; i += 8) {
        _Alignas(32) float row[8][8];
        const float *r8 = rec + stride * i;
        size_t st = stride;
        if (n - i < 8) { /* the tail, padded with copies of its last record */
            for (size_t j = 0; j < 8; j++)
                memcpy(last + 8 * j, rec + stride * (i + (j < n - i ? j : n - i - 1)), 8 * sizeof(float));
            r8 = last;
            st = 8;
        }
        pk_transpose4x2(r8, r8 + 4 * st, st, row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7]);
        __m256i code = _mm256_or_si256(
            _mm256_or_si256(pko_spread3(pko_cell(_mm256_load_ps(row[0]), lx, scale)),
                            _mm256_slli_epi32(pko_spread3(pko_cell(_mm256_load_ps(row[1]), ly, scale)), 1)),
            _mm256_slli_epi32(pko_spread3(pko_cell(_mm256_load_ps(row[2]), lz, scale)), 2));
        __m256i oct = _mm256_or_si256(
            _mm256_or_si256(_mm256_slli_epi32(_mm256_srli_epi32(_mm256_castps_si256(_mm256_load_ps(row[4])), 31), 24),
                            _mm256_slli_epi32(_mm256_srli_epi32(_mm256_castps_si256(_mm256_load_ps(row[5])), 31), 25)),
            _mm256_slli_epi32(_mm256_srli_epi32(_mm256_castps_si256(_mm256_load_ps(row[6])), 31), 26));
        _Alignas(32) uint32_t k8[8];
        _mm256_store_si256((__m256i *)k8, _mm256_or_si256(code, oct));
        memcpy(key + i, k8, (n - i < 8 ? n - i : 8) * sizeof(uint32_t));
    }
}

/* order[0..n-1]: 0..n-1 sorted by key (27 bits), stably: LSD radix, 9 bits
 * a pass, a pass whose digit is the same for all skipped. The input of each
 * pass is read as four quarters, each with its own bucket offsets, so that
 * runs of equal digits (keys of nearby rays) make four independent chains
 * of counter updates instead of one. tmp: n entries. */
#define PKO_DIGIT 9
#define PKO_BUCKETS (1 << PKO_DIGIT)
static ALWAYS_INLINE void pko_sort(const uint32_t *key, size_t n, uint16_t *order, uint16_t *tmp)
{
    uint32_t off[4][PKO_BUCKETS];
    for (size_t i = 0; i < n; i++)
        order[i] = (uint16_t)i;
    uint16_t *src = order, *dst = tmp;
    const size_t q = n / 4; /* quarters 0-2: q entries each, the last the rest */
    for (int d = 0; d < 3; d++) {
        const int sh = PKO_DIGIT * d;
        memset(off, 0, sizeof off);
        for (size_t i = 0; i < q; i++)
            for (int k = 0; k < 4; k++)
                off[k][key[src[k * q + i]] >> sh & (PKO_BUCKETS - 1)]++;
        for (size_t i = 4 * q; i < n; i++)
            off[3][key[src[i]] >> sh & (PKO_BUCKETS - 1)]++;
        if (off[0][key[src[0]] >> sh & (PKO_BUCKETS - 1)] + off[1][key[src[0]] >> sh & (PKO_BUCKETS - 1)] +
                off[2][key[src[0]] >> sh & (PKO_BUCKETS - 1)] + off[3][key[src[0]] >> sh & (PKO_BUCKETS - 1)] ==
            n)
            continue;
        uint32_t sum = 0;
        for (int b = 0; b < PKO_BUCKETS; b++)
            for (int k = 0; k < 4; k++) {
                uint32_t c = off[k][b];
                off[k][b] = sum;
                sum += c;
            }
        for (size_t i = 0; i < q; i++)
            for (int k = 0; k < 4; k++) {
                uint16_t j = src[k * q + i];
                dst[off[k][key[j] >> sh & (PKO_BUCKETS - 1)]++] = j;
            }
        for (size_t i = 4 * q; i < n; i++) {
            uint16_t j = src[i];
            dst[off[3][key[j] >> sh & (PKO_BUCKETS - 1)]++] = j;
        }
        uint16_t *t = src;
        src = dst;
        dst = t;
    }
    if (src != order)
        memcpy(order, src, n * sizeof *order);
}

#endif

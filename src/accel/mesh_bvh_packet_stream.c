/* mesh_bvh_packet_stream.c - any-hit queries for a stream of incoherent
 * rays: up to 32 rays of one direction octant traverse the 8-wide BVH
 * together, each node fetched once for all of them and tested against each
 * ray on its 8 children at once (the single-ray box test), a 32-bit mask of
 * rays per stack entry; each ray leaves the stream at its first hit. After
 * Embree's incoherent occlusion streams (rtcOccluded1M without the coherent
 * flag: octant sorting into streams of 32 rays) and Tsakok 2009 /
 * Fuetterling et al. 2015 on ray streams.
 *
 * The answers are the single-ray query's: each ray meets the same box tests
 * (node8_hit_fused / node8_hit with its own constants) and the same leaf test
 * (leaf_any8), only in another order across rays, and an any-hit answer does
 * not depend on the order. */
#include "mesh_bvh_packet8.h"
#include "mesh_bvh_packet_private.h"

#ifdef MBVH_HAVE_AVX2_PATH
#define STREAM_MAX 32

typedef struct {
    tray r;
    tray8 q;
    __m256 tfar_v; /* tfar (+ slack for the fused test) */
    float tnear, tfar;
    int fused;
} stream_ray;

typedef struct {
    uint32_t ref, mask;
} stream_entry;

/* The rays ids[0..k-1] of one octant through the BVH together. */
static AVX2_FN void stream_trace(const mesh_bvh *bvh, const float *rec, const uint32_t *ids, int k, uint8_t *out,
                                 stream_ray *S)
{
    uint32_t all = 0;
    for (int j = 0; j < k; j++) {
        const float *r = rec + 8 * (size_t)ids[j];
        stream_ray *s = &S[j];
        if (!ray8_setup_direct(&s->q, &s->r, r, r + 4, r[3], r[7]))
            continue; /* unusable: misses, as in the single-ray query */
        s->fused = fused_setup(bvh, &s->q, &s->r);
        s->tnear = r[3];
        s->tfar = r[7];
        s->tfar_v = _mm256_set1_ps(r[7] + (s->fused ? _mm256_cvtss_f32(s->q.slack) : 0.0f));
        all |= 1u << j;
    }
    uint32_t done = 0;
    stream_entry stack[MBVH_STACK_SIZE];
    int sp = 0;
    uint32_t ref = bvh->root, cur = all;
    if (!all || ref == MBVH_EMPTY)
        return;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            const mbvh_node8 *n = &bvh->nodes8[ref];
            __m256i acc = _mm256_setzero_si256();
            for (uint32_t m = cur; m; m &= m - 1) {
                int j = __builtin_ctz(m);
                stream_ray *s = &S[j];
                __m256 tnv, hitv;
                if (s->fused)
                    node8_hit_fused(n, &s->q, s->tfar_v, &tnv, &hitv);
                else
                    node8_hit(n, &s->q, s->tfar_v, &tnv, &hitv);
                acc = _mm256_or_si256(acc, _mm256_and_si256(_mm256_castps_si256(hitv), _mm256_set1_epi32((int)(1u << j))));
            }
            unsigned cm = ~(unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(acc, _mm256_setzero_si256()))) & 0xffu;
            if (cm) {
                _Alignas(32) uint32_t masks[8];
                _mm256_store_si256((__m256i *)masks, acc);
                int c0 = __builtin_ctz(cm);
                for (unsigned v = cm & (cm - 1); v; v &= v - 1) {
                    int c = __builtin_ctz(v);
                    stack[sp].ref = n->child[c];
                    stack[sp].mask = masks[c];
                    sp++;
                }
                if (cm & (cm - 1))
                    prefetch_ref(bvh, n->child[31 - __builtin_clz(cm)]);
                ref = n->child[c0];
                cur = masks[c0];
                continue;
            }
        } else if (ref != MBVH_EMPTY) {
            for (uint32_t m = cur; m; m &= m - 1) {
                int j = __builtin_ctz(m);
                stream_ray *s = &S[j];
                if (leaf_any8(bvh, ref, &s->r, &s->q, s->tnear, s->tfar, NULL, NULL)) {
                    done |= 1u << j;
                    out[ids[j]] = 1;
                }
            }
            if (done == all)
                return;
        }
        for (;;) {
            if (sp == 0)
                return;
            sp--;
            cur = stack[sp].mask & ~done;
            if (cur) {
                ref = stack[sp].ref;
                break;
            }
        }
    }
}

/* n records: each into the stream of its direction octant, a stream traced
 * when it holds STREAM_MAX rays, the rest at the end. */
AVX2_FN void mbvh_occluded_stream_avx2(const mesh_bvh *bvh, const float *rec, size_t n, uint8_t *out)
{
    uint32_t ids[8][STREAM_MAX];
    int cnt[8] = {0};
    stream_ray S[STREAM_MAX];
    for (size_t i = 0; i < n; i++) {
        out[i] = 0;
        const float *r = rec + 8 * i;
        int oct = (r[4] < 0) | (r[5] < 0) << 1 | (r[6] < 0) << 2;
        ids[oct][cnt[oct]++] = (uint32_t)i;
        if (cnt[oct] == STREAM_MAX) {
            stream_trace(bvh, rec, ids[oct], STREAM_MAX, out, S);
            cnt[oct] = 0;
        }
    }
    for (int o = 0; o < 8; o++)
        if (cnt[o])
            stream_trace(bvh, rec, ids[o], cnt[o], out, S);
}
#endif

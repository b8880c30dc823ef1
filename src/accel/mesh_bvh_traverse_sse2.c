/* mesh_bvh_traverse_sse2.c - the 4-wide queries (SSE2, every x86-64 CPU):
 * closest hit, any hit, and the filtered any-hit query on a BVH with spatial
 * splits, which visits hits in (t, prim) order for every node width. */
#include "mesh_bvh_traverse.h"

bool mbvh_intersect4(const mesh_bvh *bvh, const float org[3], const float dir[3], float tnear, float tfar,
                     mesh_hit *hit)
{
    tray r;
    if (!ray_setup(&r, org, dir, tnear, tfar))
        return false;
    return closest(bvh, &r, tnear, tfar, hit, 0, 0, 0);
}

/* Any hit. Each triangle appears in one leaf unless the BVH has spatial
 * splits, so without them a filter sees each triangle at most once. */
static bool anyhit(const mesh_bvh *bvh, tray *r, float tnear, float tfar, mesh_hit_filter filter, void *ctx)
{
    uint32_t stack[MBVH_STACK_SIZE];
    int sp = 0;
    uint32_t ref = bvh->root;
    __m128 tfar_v = _mm_set1_ps(tfar);
    if (ref == MBVH_EMPTY)
        return false;
    for (;;) {
        if (!(ref & MBVH_LEAF_BIT)) {
            const mbvh_node *n = &bvh->nodes[ref];
            __m128 tnv;
            int m = node_hit(n, r, tfar_v, &tnv);
            if (m) {
                int i0 = __builtin_ctz(m);
                m &= m - 1;
                while (m) {
                    int i = __builtin_ctz(m);
                    m &= m - 1;
                    stack[sp++] = n->child[i];
                }
                ref = n->child[i0];
                continue;
            }
        } else if (ref != MBVH_EMPTY) {
            if (leaf_any(bvh, ref, r, tnear, tfar, filter, ctx))
                return true;
        }
        if (sp == 0)
            return false;
        ref = stack[--sp];
    }
}

bool mbvh_occluded_general(const mesh_bvh *bvh, const float org[3], const float dir[3], float tnear, float tfar,
                           mesh_hit_filter filter, void *ctx, bool simple)
{
    tray r;
    if (!ray_setup(&r, org, dir, tnear, tfar))
        return false;
    if (simple)
        return anyhit(bvh, &r, tnear, tfar, filter, ctx);
    /* Spatial splits put a triangle in several leaves whose boxes may
     * overlap, so a clipped-interval rule cannot promise one call per
     * triangle. Instead visit hits in strictly increasing (t, prim) order:
     * each step is a closest-hit query after the previous key, and every
     * reference of a triangle yields the same (t, prim), so each triangle is
     * offered exactly once. Cost: one traversal per rejected hit. */
    mesh_hit h;
    int have_key = 0;
    float key_t = 0;
    uint32_t key_prim = 0;
    for (;;) {
        bool more;
#ifdef MBVH_HAVE_AVX2_PATH
        if (bvh->width == 8)
            more = mbvh_closest8_keyed_avx2(bvh, org, dir, tnear, tfar, &h, have_key, key_t, key_prim);
        else
#endif
            more = closest(bvh, &r, tnear, tfar, &h, have_key, key_t, key_prim);
        if (!more)
            break;
        if (filter(ctx, &h))
            return true;
        have_key = 1;
        key_t = h.t;
        key_prim = h.prim;
    }
    return false;
}

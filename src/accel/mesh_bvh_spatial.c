/* mesh_bvh_spatial.c - spatial splits (Stich, Friedrich, Dietrich 2009,
 * "Spatial splits in BVHs"): a triangle's reference clipped to a slab, and
 * chopped binning along the longest axis. The references a spatial split
 * makes are written by split_refs (mesh_bvh_partition.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mesh_bvh_build_private.h"

/* Bounds of (triangle ref->id) ∩ {a <= x_axis <= b} ∩ ref's box. The
 * crossing points are computed in double and moved outward by an ulp or two so
 * the box never loses a sliver of the triangle. Returns 0 when empty. */
int clip_ref(const bctx *c, const bref *ref, int axis, float a, float b, box3 *out)
{
    const uint32_t *ix = c->idx + 3 * (size_t)ref->id;
    const float *v[3] = {c->pos + 3 * (size_t)ix[0], c->pos + 3 * (size_t)ix[1], c->pos + 3 * (size_t)ix[2]};
    box3 r = box_empty();
    for (int i = 0; i < 3; i++) {
        const float *p = v[i], *q = v[(i + 1) % 3];
        if (p[axis] >= a && p[axis] <= b)
            box_grow_pt(&r, p);
        float planes[2] = {a, b};
        for (int k = 0; k < 2; k++) {
            float s = planes[k];
            if ((p[axis] < s && q[axis] > s) || (p[axis] > s && q[axis] < s)) {
                double w = ((double)s - p[axis]) / ((double)q[axis] - p[axis]);
                float lo[3], hi[3];
                for (int j = 0; j < 3; j++) {
                    if (j == axis) {
                        lo[j] = hi[j] = s;
                    } else {
                        /* At least one ulp outward (|f| * 2^-23 >= 1 ulp), FLT_MIN for f = 0. */
                        float f = (float)(p[j] + w * ((double)q[j] - p[j]));
                        float step = fabsf(f) * 0x1p-23f + FLT_MIN;
                        lo[j] = f - step;
                        hi[j] = f + step;
                    }
                }
                box_grow_pt(&r, lo);
                box_grow_pt(&r, hi);
            }
        }
    }
    for (int k = 0; k < 3; k++) {
        r.lo[k] = r.lo[k] > ref->lo[k] ? r.lo[k] : ref->lo[k];
        r.hi[k] = r.hi[k] < ref->hi[k] ? r.hi[k] : ref->hi[k];
    }
    if (r.lo[axis] < a)
        r.lo[axis] = a;
    if (r.hi[axis] > b)
        r.hi[axis] = b;
    *out = r;
    return box_valid(&r);
}

/* Binned spatial split (chopped binning, Stich 2009 section 4). */
float find_spatial_split(const bctx *c, const bset *s, split *sp)
{
    float best = INFINITY;
    /* Only the longest axis: chopped binning clips every straddling
     * triangle per bin, and the other axes rarely win (build time 3x). */
    int la = 0;
    for (int a = 1; a < 3; a++)
        if (s->b.hi[a] - s->b.lo[a] > s->b.hi[la] - s->b.lo[la])
            la = a;
    for (int a = la; a == la; a++) {
        float ext = s->b.hi[a] - s->b.lo[a];
        if (!(ext > 0))
            continue;
        float scale = (float)N_SPATIAL_BINS / ext, width = ext / N_SPATIAL_BINS;
        size_t enter[N_SPATIAL_BINS] = {0}, leave[N_SPATIAL_BINS] = {0};
        box3 bb[N_SPATIAL_BINS];
        for (int i = 0; i < N_SPATIAL_BINS; i++)
            bb[i] = box_empty();
        for (size_t i = 0; i < s->n; i++) {
            const bref *r = s->r + i;
            int b0 = sp_bin(r->lo[a], s->b.lo[a], scale), b1 = sp_bin(r->hi[a], s->b.lo[a], scale);
            enter[b0]++;
            leave[b1]++;
            if (b0 == b1) {
                box_grow_ref(&bb[b0], r);
                continue;
            }
            for (int b = b0; b <= b1; b++) {
                float pa = b == 0 ? -INFINITY : s->b.lo[a] + width * b;
                float pb = b == N_SPATIAL_BINS - 1 ? INFINITY : s->b.lo[a] + width * (b + 1);
                box3 cl;
                if (clip_ref(c, r, a, pa, pb, &cl))
                    box_grow_box(&bb[b], &cl);
            }
        }
        float rarea[N_SPATIAL_BINS];
        size_t rcount[N_SPATIAL_BINS];
        box3 acc = box_empty();
        size_t cn = 0;
        for (int i = N_SPATIAL_BINS - 1; i > 0; i--) {
            box_grow_box(&acc, &bb[i]);
            cn += leave[i];
            rarea[i] = box_area(&acc);
            rcount[i] = cn;
        }
        acc = box_empty();
        cn = 0;
        for (int i = 1; i < N_SPATIAL_BINS; i++) {
            box_grow_box(&acc, &bb[i - 1]);
            cn += enter[i - 1];
            if (cn == 0 || rcount[i] == 0)
                continue;
            float cost = box_area(&acc) * blocks_of(cn) + rarea[i] * blocks_of(rcount[i]);
            if (cost < best) {
                best = cost;
                sp->kind = SPLIT_SPATIAL;
                sp->axis = a;
                sp->bin = i;
                sp->scale = scale;
                sp->origin = s->b.lo[a];
                sp->pos = s->b.lo[a] + width * i;
                sp->n_left = cn;
                sp->n_right = rcount[i];
            }
        }
    }
    return best;
}

/* photon_kdtree.c - the photons' kd-tree; see photon_kdtree.h. */
#include "photon_kdtree.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../optics/spectrum.h"

void photon_kdtree_free(photon_kdtree *t)
{
    free(t->v);
    free(t->axis);
    memset(t, 0, sizeof *t);
}

static void swap(gather_photon *a, gather_photon *b)
{
    gather_photon t = *a;
    *a = *b;
    *b = t;
}

/* Reorders v[lo..hi) so that v[k] is the element a sort on `axis` would put
 * there, smaller-or-equal ones before it: selection with a three-way
 * partition (< pivot, = pivot, > pivot), so runs of equal coordinates end
 * it at once; pivot by the median of three, so it is deterministic. */
static void select_kth(gather_photon *v, size_t lo, size_t hi, size_t k, int axis)
{
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        float a = v[lo].p[axis], b = v[mid].p[axis], c = v[hi - 1].p[axis];
        float pivot = a < b ? (b < c ? b : (a < c ? c : a)) : (a < c ? a : (b < c ? c : b));
        size_t lt = lo, i = lo, gt = hi; /* [lo,lt) < pivot, [lt,i) = pivot, [gt,hi) > pivot */
        while (i < gt) {
            float x = v[i].p[axis];
            if (x < pivot)
                swap(&v[lt++], &v[i++]);
            else if (x > pivot)
                swap(&v[i], &v[--gt]);
            else
                i++;
        }
        if (k < lt)
            hi = lt;
        else if (k >= gt)
            lo = gt;
        else
            return;
    }
}

static void build(photon_kdtree *t, size_t lo, size_t hi)
{
    while (hi - lo > 1) {
        float mn[3] = {t->v[lo].p[0], t->v[lo].p[1], t->v[lo].p[2]}, mx[3] = {mn[0], mn[1], mn[2]};
        for (size_t i = lo + 1; i < hi; i++)
            for (int a = 0; a < 3; a++) {
                float x = t->v[i].p[a];
                mn[a] = x < mn[a] ? x : mn[a];
                mx[a] = x > mx[a] ? x : mx[a];
            }
        int axis = 0;
        for (int a = 1; a < 3; a++)
            if (mx[a] - mn[a] > mx[axis] - mn[axis])
                axis = a;
        size_t mid = lo + (hi - lo) / 2;
        select_kth(t->v, lo, hi, mid, axis);
        t->axis[mid] = (uint8_t)axis;
        build(t, lo, mid);
        lo = mid + 1; /* the upper half in this loop: recursion depth log2(n) */
    }
    if (hi - lo == 1)
        t->axis[lo] = 3; /* a leaf */
}

bool photon_kdtree_build(photon_kdtree *t, const photon *ph, size_t n)
{
    photon_kdtree_free(t);
    t->v = malloc((n ? n : 1) * sizeof *t->v);
    t->axis = malloc(n ? n : 1);
    if (!t->v || !t->axis) {
        photon_kdtree_free(t);
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        const photon *p = &ph[i];
        rgb c = rgb_make(p->power[0], p->power[1], p->power[2]);
        if (p->lambda > 0) {
            double lambda = p->lambda, one = 1;
            c = rgb_scale(spectrum_bundle_to_rgb(&lambda, &one, 1), p->power[0]);
        }
        gather_photon q = {{p->p[0], p->p[1], p->p[2]}, p->lambda, {(float)c.r, (float)c.g, (float)c.b},
                           {p->wi[0], p->wi[1], p->wi[2]}};
        t->v[i] = q;
    }
    t->n = n;
    build(t, 0, n);
    return true;
}

typedef struct {
    const photon_kdtree *t;
    double q[3], r2;
    photon_visit_fn visit;
    void *user;
    size_t found, limit;
} query;

static void found(query *g, const gather_photon *p)
{
    g->visit(g->user, p);
    g->found++;
}

static void gather(query *g, size_t lo, size_t hi)
{
    while (lo < hi && g->found < g->limit) {
        size_t mid = lo + (hi - lo) / 2;
        const gather_photon *p = &g->t->v[mid];
        double dx = p->p[0] - g->q[0], dy = p->p[1] - g->q[1], dz = p->p[2] - g->q[2];
        int axis = g->t->axis[mid];
        if (axis == 3) {
            if (dx * dx + dy * dy + dz * dz <= g->r2)
                found(g, p);
            return;
        }
        double d = g->q[axis] - p->p[axis];
        /* The lower half first, then this photon, then the upper half: one
         * fixed order whatever the query point. */
        bool lower = d <= 0 || d * d <= g->r2, upper = d >= 0 || d * d <= g->r2;
        if (lower)
            gather(g, lo, mid);
        if (dx * dx + dy * dy + dz * dz <= g->r2 && g->found < g->limit)
            found(g, p);
        if (!upper)
            return;
        lo = mid + 1;
    }
}

size_t photon_kdtree_gather(const photon_kdtree *t, vec3 p, double r, size_t limit, photon_visit_fn visit,
                            void *user)
{
    query g = {t, {p.x, p.y, p.z}, r * r, visit, user, 0, limit > 0 ? limit : SIZE_MAX};
    gather(&g, 0, t->n);
    return g.found;
}

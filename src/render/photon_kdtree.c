/* photon_kdtree.c - the photons' kd-tree; see photon_kdtree.h. */
#include "photon_kdtree.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../optics/spectrum.h"

gather_photon gather_photon_of(const photon *p)
{
    rgb c = rgb_make(p->power[0], p->power[1], p->power[2]);
    if (p->lambda > 0) {
        double lambda = p->lambda, one = 1;
        c = rgb_scale(spectrum_bundle_to_rgb(&lambda, &one, 1), p->power[0]);
    }
    return (gather_photon){{p->p[0], p->p[1], p->p[2]}, p->lambda, {(float)c.r, (float)c.g, (float)c.b},
                           {p->wi[0], p->wi[1], p->wi[2]}};
}

void photon_kdtree_free(photon_kdtree *t)
{
    free(t->v);
    for (int a = 0; a < 3; a++)
        free(t->xyz[a]);
    free(t->nodes);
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

/* Node `at` over v[lo..hi): its bounds, then a split at the median of the
 * widest axis unless it is small enough for a leaf. */
static void build(photon_kdtree *t, size_t at, size_t lo, size_t hi)
{
    kd_node *nd = &t->nodes[at];
    float mn[3] = {t->v[lo].p[0], t->v[lo].p[1], t->v[lo].p[2]}, mx[3] = {mn[0], mn[1], mn[2]};
    for (size_t i = lo + 1; i < hi; i++)
        for (int a = 0; a < 3; a++) {
            float x = t->v[i].p[a];
            mn[a] = x < mn[a] ? x : mn[a];
            mx[a] = x > mx[a] ? x : mx[a];
        }
    memcpy(nd->lo, mn, sizeof mn);
    memcpy(nd->hi, mx, sizeof mx);
    nd->start = (uint32_t)lo, nd->count = (uint32_t)(hi - lo), nd->left = 0;
    if (hi - lo <= KD_LEAF)
        return;
    int axis = 0;
    for (int a = 1; a < 3; a++)
        if (mx[a] - mn[a] > mx[axis] - mn[axis])
            axis = a;
    size_t mid = lo + (hi - lo) / 2;
    select_kth(t->v, lo, hi, mid, axis);
    size_t left = t->n_nodes;
    t->n_nodes += 2;
    nd->left = (uint32_t)left;
    build(t, left, lo, mid);
    build(t, left + 1, mid, hi);
}

bool photon_kdtree_build(photon_kdtree *t, const photon *ph, size_t n)
{
    photon_kdtree_free(t);
    /* Halving from n down to leaves of KD_LEAF / 2 .. KD_LEAF photons makes
     * fewer than 4 n / KD_LEAF + 1 nodes. */
    size_t max_nodes = 4 * n / KD_LEAF + 2;
    t->v = malloc((n ? n : 1) * sizeof *t->v);
    t->nodes = malloc(max_nodes * sizeof *t->nodes);
    for (int a = 0; a < 3; a++)
        t->xyz[a] = malloc((n ? n : 1) * sizeof *t->xyz[a]);
    if (!t->v || !t->nodes || !t->xyz[0] || !t->xyz[1] || !t->xyz[2] || n >= UINT32_MAX) {
        photon_kdtree_free(t);
        return false;
    }
    for (size_t i = 0; i < n; i++)
        t->v[i] = gather_photon_of(&ph[i]);
    t->n = n;
    if (n == 0)
        return true;
    t->n_nodes = 1;
    build(t, 0, 0, n);
    for (size_t i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            t->xyz[a][i] = t->v[i].p[a];
    return true;
}

/* Squared distance from q to the node's box (0 inside), in float, branch
 * free. */
static inline float box_distance2(const kd_node *nd, const float q[3])
{
    float d2 = 0;
    for (int a = 0; a < 3; a++) {
        float below = nd->lo[a] - q[a], above = q[a] - nd->hi[a];
        float d = below > above ? below : above;
        d = d > 0 ? d : 0;
        d2 += d * d;
    }
    return d2;
}

size_t photon_kdtree_gather(const photon_kdtree *t, vec3 p, double r, size_t limit, photon_visit_fn visit,
                            void *user)
{
    if (t->n == 0)
        return 0;
    const double q[3] = {p.x, p.y, p.z}, r2 = r * r;
    /* Boxes are tested in float against a radius grown by more than the
     * float rounding of the coordinates, so no box holding a photon within
     * r is skipped; the photons themselves are tested exactly. */
    const float qf[3] = {(float)p.x, (float)p.y, (float)p.z};
    double big = fmax(fabs(p.x), fmax(fabs(p.y), fabs(p.z)));
    for (int a = 0; a < 3; a++) {
        double lo = fabs(t->nodes[0].lo[a]), hi = fabs(t->nodes[0].hi[a]);
        big = fmax(big, fmax(lo, hi));
    }
    const float rb = (float)(r + 1e-6 * big + 1e-30), rb2 = rb * rb;
    if (limit == 0)
        limit = SIZE_MAX;
    size_t found = 0;
    uint32_t stack[64]; /* the tree is balanced: depth below 40 for 2^32 photons */
    int top = 0;
    const kd_node *nd = &t->nodes[0];
    if (box_distance2(nd, qf) > rb2)
        return 0;
    for (;;) {
        if (nd->left) {
            /* Both children's boxes are tested here; the first is visited
             * first, the second waits on the stack. */
            const kd_node *a = &t->nodes[nd->left], *b = a + 1;
            bool in_a = box_distance2(a, qf) <= rb2, in_b = box_distance2(b, qf) <= rb2;
            if (in_a) {
                if (in_b)
                    stack[top++] = nd->left + 1;
                nd = a;
                continue;
            }
            if (in_b) {
                nd = b;
                continue;
            }
        } else {
            /* A leaf: the distance tests first (one vectorisable loop over
             * the SoA positions), then the visits in order. */
            const uint32_t s = nd->start, c = nd->count;
            const float *x = t->xyz[0] + s, *y = t->xyz[1] + s, *z = t->xyz[2] + s;
            unsigned char in[KD_LEAF];
            for (uint32_t i = 0; i < c; i++) {
                double dx = x[i] - q[0], dy = y[i] - q[1], dz = z[i] - q[2];
                in[i] = dx * dx + dy * dy + dz * dz <= r2;
            }
            for (uint32_t i = 0; i < c; i++)
                if (in[i]) {
                    visit(user, &t->v[s + i]);
                    if (++found == limit)
                        return found;
                }
        }
        if (top == 0)
            return found;
        nd = &t->nodes[stack[--top]];
    }
}

/* A max-heap of the k smallest squared distances seen. */
static void heap_push(float *h, int *n, int k, float d2)
{
    if (*n < k) {
        int i = (*n)++;
        while (i > 0 && h[(i - 1) / 2] < d2) {
            h[i] = h[(i - 1) / 2];
            i = (i - 1) / 2;
        }
        h[i] = d2;
        return;
    }
    if (d2 >= h[0])
        return;
    int i = 0; /* replace the largest, sift down */
    for (;;) {
        int c = 2 * i + 1;
        if (c >= k)
            break;
        if (c + 1 < k && h[c + 1] > h[c])
            c++;
        if (h[c] <= d2)
            break;
        h[i] = h[c];
        i = c;
    }
    h[i] = d2;
}

double photon_kdtree_kth_distance(const photon_kdtree *t, vec3 p, double r, int k)
{
    enum { K_MAX = 1024 };
    if (t->n < (size_t)k || k <= 0 || k > K_MAX)
        return r;
    float heap[K_MAX];
    int n = 0;
    const float qf[3] = {(float)p.x, (float)p.y, (float)p.z};
    float bound2 = (float)(r * r);
    uint32_t stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const kd_node *nd = &t->nodes[stack[--top]];
        if (box_distance2(nd, qf) > bound2)
            continue;
        if (nd->left) {
            /* the nearer child first, so the bound shrinks sooner */
            const kd_node *a = &t->nodes[nd->left], *b = a + 1;
            bool a_first = box_distance2(a, qf) <= box_distance2(b, qf);
            stack[top++] = a_first ? nd->left + 1 : nd->left;
            stack[top++] = a_first ? nd->left : nd->left + 1;
            continue;
        }
        for (uint32_t i = nd->start; i < nd->start + nd->count; i++) {
            float dx = t->xyz[0][i] - qf[0], dy = t->xyz[1][i] - qf[1], dz = t->xyz[2][i] - qf[2];
            float d2 = dx * dx + dy * dy + dz * dz;
            if (d2 <= bound2) {
                heap_push(heap, &n, k, d2);
                if (n == k)
                    bound2 = heap[0];
            }
        }
    }
    return n == k ? sqrt((double)heap[0]) : r;
}

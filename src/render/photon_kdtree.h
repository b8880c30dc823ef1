/* photon_kdtree.h - the search structures over a pass's stored photons for
 * fixed-radius gathers, rebuilt each pass: a kd-tree (Jensen 2001, ch. 6)
 * and a hash grid (photon_grid.h), both behind the same gather call. The
 * kd-tree splits at the median of the widest axis down to leaves of at most
 * KD_LEAF photons and keeps each node's bounding box, so a query prunes
 * empty space by boxes and tests a leaf's positions (stored apart, SoA) in
 * one short loop. It serves the radii of all pixels alike, wide ones where
 * photons are sparse and narrow ones in a bright caustic. The build and the
 * traversal order are deterministic, so every sum over a gather is the same
 * for any thread count. A spectral photon's power is converted to linear
 * sRGB through the CIE path of the spectral eye renderer
 * (spectrum_bundle_to_rgb of one sample); that conversion is linear, so a
 * gather sums colours. */
#ifndef PRISM_PHOTON_KDTREE_H
#define PRISM_PHOTON_KDTREE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "../math/vec3.h"
#include "photon_trace.h"

typedef struct {
    float p[3];
    float lambda; /* 0 for an RGB photon */
    float rgb[3]; /* RGB power, or spectral power * (cmf(lambda) in linear sRGB) */
    float wi[3];
} gather_photon;

/* A stored photon as gathers see it (the CIE conversion above). */
gather_photon gather_photon_of(const photon *p);

enum { KD_LEAF = 8 };

typedef struct {
    float lo[3], hi[3];   /* bounds of the node's photons */
    uint32_t start, count; /* its photons, [start, start + count) in tree order */
    uint32_t left;         /* first child (the second follows it); 0 for a leaf */
} kd_node;

typedef struct {
    gather_photon *v; /* tree order */
    float *xyz[3];    /* their positions, one array per axis */
    kd_node *nodes;
    size_t n, n_nodes;
} photon_kdtree;

/* Builds the tree over the photons (replacing what t held). Returns false
 * when out of memory (t is then empty). */
bool photon_kdtree_build(photon_kdtree *t, const photon *ph, size_t n);
void photon_kdtree_free(photon_kdtree *t);

/* Calls visit for every photon within radius r of p, in tree order, and
 * returns how many; with limit > 0 it stops after `limit` of them. */
typedef void (*photon_visit_fn)(void *user, const gather_photon *ph);
size_t photon_kdtree_gather(const photon_kdtree *t, vec3 p, double r, size_t limit, photon_visit_fn visit,
                            void *user);

/* The distance from p to its k-th nearest photon, if at least k lie within
 * r of p (up to float rounding); r otherwise. */
double photon_kdtree_kth_distance(const photon_kdtree *t, vec3 p, double r, int k);

#endif

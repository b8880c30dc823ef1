/* photon_kdtree.h - a balanced kd-tree over a pass's stored photons for
 * fixed-radius gathers (Jensen 2001, ch. 6), rebuilt each pass. Unlike a
 * hash grid with one cell size, it serves the radii of all pixels alike,
 * wide ones where photons are sparse and narrow ones in a bright caustic.
 * The tree is implicit: the photons are reordered so that each subrange's
 * median (on the axis of its widest extent) sits at its middle. The build
 * and the traversal order are deterministic, so every sum over a gather is
 * the same for any thread count. A spectral photon's power is converted to
 * linear sRGB through the CIE path of the spectral eye renderer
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

typedef struct {
    gather_photon *v; /* tree order */
    uint8_t *axis;    /* split axis of the node at each index */
    size_t n;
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

#endif

/* photon_grid.h - a hash grid over a pass's stored photons, the other
 * search structure beside the kd-tree (photon_kdtree.h), with the same
 * gather. Space is cut into cubes of one edge; the photons are sorted by
 * their cube (stably, so each cube keeps them in stored order), and an
 * open-addressing table maps each occupied cube to its run of photons. A
 * gather of radius r visits the cubes its box overlaps in a fixed order, so
 * it is as deterministic as the tree's; it is fast where r is near the edge
 * and slow where r is many edges wide (the many cubes of one query) or where
 * a cube holds far more photons than a gather needs. Measured against the
 * tree in docs/caustics.md. */
#ifndef PRISM_PHOTON_GRID_H
#define PRISM_PHOTON_GRID_H

#include "photon_kdtree.h"

typedef struct {
    uint64_t key;          /* the packed cube coordinates; 0 for an empty slot */
    uint32_t start, count; /* its photons */
} grid_cell;

typedef struct {
    gather_photon *v; /* sorted by cube */
    float *xyz[3];
    grid_cell *table;
    size_t n, mask;   /* table size - 1 (a power of two) */
    double edge, inv_edge;
} photon_grid;

/* Builds the grid with cubes of the given edge (> 0) over the photons.
 * Returns false when out of memory (g is then empty). */
bool photon_grid_build(photon_grid *g, const photon *ph, size_t n, double edge);
void photon_grid_free(photon_grid *g);

/* As photon_kdtree_gather: every photon within r of p, cube by cube. */
size_t photon_grid_gather(const photon_grid *g, vec3 p, double r, size_t limit, photon_visit_fn visit, void *user);

#endif

/* photon_grid.h - a hash grid over a pass's stored photons for fixed-radius
 * gathers (Hachisuka & Jensen 2009 use one; pbrt-v4's SPPM hashes the
 * visible points instead). Built by a counting sort on the cell's hash, so
 * the order of the photons in a cell, and so every sum over them, is the
 * order they were stored in: the same for any thread count. A spectral
 * photon's power is converted to linear sRGB through the CIE path of the
 * spectral eye renderer (spectrum_bundle_to_rgb of one sample); that
 * conversion is linear, so a gather sums colours. */
#ifndef PRISM_PHOTON_GRID_H
#define PRISM_PHOTON_GRID_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "../math/vec3.h"
#include "photon_trace.h"

typedef struct {
    float p[3];
    float lambda; /* 0 for an RGB photon */
    float rgb[3]; /* RGB power, or spectral power * (cmf(lambda) in linear sRGB), see above */
    float wi[3];
} grid_photon;

typedef struct {
    double cell;        /* cell edge length */
    uint32_t mask;      /* hash table size - 1 */
    uint32_t *start;    /* mask + 2 entries: cell bucket b holds [start[b], start[b+1]) */
    uint64_t *cell_key; /* per sorted photon: its packed cell coordinates */
    grid_photon *v;
    size_t n;
} photon_grid;

/* Builds the grid of cell size `cell` over the photons (replacing what g
 * held). Returns false when out of memory (g is then empty). */
bool photon_grid_build(photon_grid *g, const photon *ph, size_t n, double cell);
void photon_grid_free(photon_grid *g);

/* Calls visit for every photon within radius r of p, in grid order. */
typedef void (*photon_visit_fn)(void *user, const grid_photon *ph);
void photon_grid_gather(const photon_grid *g, vec3 p, double r, photon_visit_fn visit, void *user);

#endif

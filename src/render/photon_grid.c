/* photon_grid.c - the photons' hash grid; see photon_grid.h. */
#include "photon_grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../optics/spectrum.h"

/* Cell coordinates are packed 21 bits each (offset to unsigned): a scene
 * spans far fewer than 2^21 cells of a gather radius along an axis; outside
 * that coordinates wrap, which only costs distance tests. */
static uint64_t pack_cell(int64_t x, int64_t y, int64_t z)
{
    const uint64_t m = (1u << 21) - 1;
    return ((uint64_t)x & m) | (((uint64_t)y & m) << 21) | (((uint64_t)z & m) << 42);
}

static uint32_t cell_hash(uint64_t key, uint32_t mask)
{
    key ^= key >> 31;
    key *= 0x7fb5d329728ea185ull;
    key ^= key >> 27;
    key *= 0x81dadef4bc2dd44dull;
    key ^= key >> 33;
    return (uint32_t)key & mask;
}

static int64_t cell_of(double x, double cell) { return (int64_t)floor(x / cell); }

void photon_grid_free(photon_grid *g)
{
    free(g->start);
    free(g->cell_key);
    free(g->v);
    memset(g, 0, sizeof *g);
}

bool photon_grid_build(photon_grid *g, const photon *ph, size_t n, double cell)
{
    photon_grid_free(g);
    size_t size = 1024;
    while (size < 2 * n && size < ((size_t)1 << 31))
        size *= 2;
    g->cell = cell;
    g->mask = (uint32_t)(size - 1);
    g->start = calloc(size + 1, sizeof *g->start);
    g->cell_key = malloc((n ? n : 1) * sizeof *g->cell_key);
    g->v = malloc((n ? n : 1) * sizeof *g->v);
    uint32_t *bucket = malloc((n ? n : 1) * sizeof *bucket);
    uint64_t *keys = malloc((n ? n : 1) * sizeof *keys);
    if (!g->start || !g->cell_key || !g->v || !bucket || !keys) {
        free(bucket);
        free(keys);
        photon_grid_free(g);
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        keys[i] = pack_cell(cell_of(ph[i].p[0], cell), cell_of(ph[i].p[1], cell), cell_of(ph[i].p[2], cell));
        bucket[i] = cell_hash(keys[i], g->mask);
        g->start[bucket[i] + 1]++;
    }
    for (size_t b = 0; b < size; b++)
        g->start[b + 1] += g->start[b];
    /* Stable placement: a bucket's photons keep their stored order. */
    uint32_t *fill = malloc(size * sizeof *fill);
    if (!fill) {
        free(bucket);
        free(keys);
        photon_grid_free(g);
        return false;
    }
    memcpy(fill, g->start, size * sizeof *fill);
    for (size_t i = 0; i < n; i++) {
        size_t j = fill[bucket[i]]++;
        const photon *p = &ph[i];
        rgb c = rgb_make(p->power[0], p->power[1], p->power[2]);
        if (p->lambda > 0) {
            double lambda = p->lambda, one = 1;
            c = rgb_scale(spectrum_bundle_to_rgb(&lambda, &one, 1), p->power[0]);
        }
        grid_photon q = {{p->p[0], p->p[1], p->p[2]}, p->lambda, {(float)c.r, (float)c.g, (float)c.b},
                         {p->wi[0], p->wi[1], p->wi[2]}};
        g->v[j] = q;
        g->cell_key[j] = keys[i];
    }
    g->n = n;
    free(fill);
    free(bucket);
    free(keys);
    return true;
}

void photon_grid_gather(const photon_grid *g, vec3 p, double r, photon_visit_fn visit, void *user)
{
    if (!g->n)
        return;
    int64_t lo[3] = {cell_of(p.x - r, g->cell), cell_of(p.y - r, g->cell), cell_of(p.z - r, g->cell)};
    int64_t hi[3] = {cell_of(p.x + r, g->cell), cell_of(p.y + r, g->cell), cell_of(p.z + r, g->cell)};
    double r2 = r * r;
    for (int64_t z = lo[2]; z <= hi[2]; z++)
        for (int64_t y = lo[1]; y <= hi[1]; y++)
            for (int64_t x = lo[0]; x <= hi[0]; x++) {
                uint64_t key = pack_cell(x, y, z);
                uint32_t b = cell_hash(key, g->mask);
                for (uint32_t j = g->start[b]; j < g->start[b + 1]; j++) {
                    if (g->cell_key[j] != key)
                        continue; /* another cell in the same bucket */
                    const grid_photon *q = &g->v[j];
                    double dx = q->p[0] - p.x, dy = q->p[1] - p.y, dz = q->p[2] - p.z;
                    if (dx * dx + dy * dy + dz * dz <= r2)
                        visit(user, q);
                }
            }
}
